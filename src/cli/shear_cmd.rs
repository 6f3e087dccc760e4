//! `fricjam shear`: one strain-controlled measurement at a single rate.

use crate::contact::ContactLaw;
use crate::protocol::shear::{self, ShearRequest, DEFAULT_DT};
use clap::Args;

#[derive(Args, Debug)]
pub struct ShearArgs {
    #[arg(long, default_value_t = 8000)]
    pub n: usize,
    #[arg(long, allow_hyphen_values = true)]
    pub phi: f64,
    #[arg(long, allow_hyphen_values = true)]
    pub rate: f64,
    #[arg(long, default_value_t = 1.0, allow_hyphen_values = true)]
    pub strain_wait: f64,
    #[arg(long, default_value_t = 2.0, allow_hyphen_values = true)]
    pub strain_measure: f64,
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Time step; the default is 0.3 m_t/gamma_t, see README "Time step".
    #[arg(long, default_value_t = DEFAULT_DT, allow_hyphen_values = true)]
    pub dt: f64,
    #[arg(long, default_value_t = 2.0, allow_hyphen_values = true)]
    pub mu: f64,
    #[arg(long)]
    pub json: bool,
}

pub fn run(a: ShearArgs) -> crate::Result<()> {
    let req = ShearRequest {
        n: a.n,
        phi: a.phi,
        rate: a.rate,
        strain_wait: a.strain_wait,
        strain_measure: a.strain_measure,
        seed: a.seed,
        dt: a.dt,
        law: ContactLaw {
            mu: a.mu,
            ..ContactLaw::default()
        },
    };
    let s = shear::run(&req)?;
    if a.json {
        super::print_json(&s)
    } else {
        println!("sigma            {:.6e} +- {:.2e}", s.sigma_mean, s.sigma_sem);
        println!("pressure         {:.6e}", s.pressure_mean);
        println!("z                {:.4}", s.z_mean);
        println!("sliding fraction {:.4}", s.sliding_fraction);
        println!("steps            {}", s.steps);
        println!("wall             {:.2} s ({:.3e} atom-steps/s, {} threads)", s.wall_s, s.atom_steps_per_s, s.threads);
        Ok(())
    }
}
