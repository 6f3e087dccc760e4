//! `fricjam collide`: one two-disk collision (see [`crate::collide`]).

use crate::collide::{collide, CollisionSetup};
use crate::contact::ContactLaw;
use crate::protocol::shear::DEFAULT_DT;
use clap::Args;

#[derive(Args, Debug)]
pub struct CollideArgs {
    #[arg(long, allow_hyphen_values = true)]
    pub d1: f64,
    #[arg(long, allow_hyphen_values = true)]
    pub d2: f64,
    /// Approach speed (> 0).
    #[arg(long, allow_hyphen_values = true)]
    pub vn: f64,
    #[arg(long, default_value_t = 0.0, allow_hyphen_values = true)]
    pub vt: f64,
    #[arg(long, default_value_t = 0.0, allow_hyphen_values = true)]
    pub omega1: f64,
    #[arg(long, default_value_t = 0.0, allow_hyphen_values = true)]
    pub omega2: f64,
    #[arg(long, default_value_t = 2.0, allow_hyphen_values = true)]
    pub mu: f64,
    #[arg(long, default_value_t = DEFAULT_DT)]
    pub dt: f64,
    #[arg(long)]
    pub json: bool,
}

pub fn run(a: CollideArgs) -> crate::Result<()> {
    let setup = CollisionSetup {
        d1: a.d1,
        d2: a.d2,
        vn: a.vn,
        vt: a.vt,
        omega1: a.omega1,
        omega2: a.omega2,
        law: ContactLaw {
            mu: a.mu,
            ..ContactLaw::default()
        },
        dt: a.dt,
    };
    let r = collide(&setup)?;
    if a.json {
        super::print_json(&r)
    } else {
        println!("contact time     {:.6}", r.contact_time);
        println!("e_n              {:.6}", r.e_n);
        match r.e_t {
            Some(e) => println!("e_t              {e:.6}"),
            None => println!("e_t              (no incoming tangential velocity)"),
        }
        println!("v1               ({:.6e}, {:.6e})", r.v1[0], r.v1[1]);
        println!("v2               ({:.6e}, {:.6e})", r.v2[0], r.v2[1]);
        println!("omega1, omega2   {:.6e}, {:.6e}", r.omega1, r.omega2);
        Ok(())
    }
}
