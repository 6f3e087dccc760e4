//! The two-disk collision experiment behind `fricjam collide` and the analytic gates.
//!
//! Two disks of mass 1 just touch at t = 0: disk 1 at the origin with velocity (v_n, v_t) and
//! spin w_1, disk 2 at ((d_1 + d_2)/2, 0) at rest with spin w_2 (SPEC section 7, `collide`
//! conventions). n points from disk 2 to disk 1; the contact-point velocity is
//! g = v_1 - v_2 + n x (a_1 w_1 + a_2 w_2); e_n = -g_n,out / g_n,in and e_t = -g_t,out / g_t,in
//! on the normal at separation; the contact time is the duration of delta > 0, with the end
//! located by linear interpolation of delta between steps (O(dt^2)).

use crate::boundary::LeesEdwards;
use crate::contact::ContactLaw;
use crate::forces::Execution;
use crate::neighbours::PairList;
use crate::simulation::Simulation;
use crate::state::Particles;
use crate::{Error, Result};

#[derive(Clone, Copy, Debug)]
pub struct CollisionSetup {
    pub d1: f64,
    pub d2: f64,
    pub vn: f64,
    pub vt: f64,
    pub omega1: f64,
    pub omega2: f64,
    pub law: ContactLaw,
    pub dt: f64,
}

#[derive(Clone, Debug, serde::Serialize)]
pub struct CollisionResult {
    pub contact_time: f64,
    pub e_n: f64,
    /// None when the incoming tangential contact velocity is zero.
    pub e_t: Option<f64>,
    pub v1: [f64; 2],
    pub v2: [f64; 2],
    pub omega1: f64,
    pub omega2: f64,
    pub steps: u64,
    pub dt: f64,
}

/// Box side: large enough that the pair never meets its periodic images.
const BOX: f64 = 50.0;

impl CollisionSetup {
    pub fn validate(&self) -> Result<()> {
        for (name, d) in [("d1", self.d1), ("d2", self.d2)] {
            if !(d > 0.0 && d <= 10.0) {
                return Err(Error::invalid(name, d, "must be in (0, 10]"));
            }
        }
        if !(self.vn > 0.0 && self.vn.is_finite()) {
            return Err(Error::invalid("vn", self.vn, "the approach speed must be > 0"));
        }
        for (name, v) in [("vt", self.vt), ("omega1", self.omega1), ("omega2", self.omega2)] {
            if !v.is_finite() {
                return Err(Error::invalid(name, v, "must be finite"));
            }
        }
        if self.law.mu < 0.0 {
            return Err(Error::invalid("mu", self.law.mu, "must be >= 0"));
        }
        Ok(())
    }

    /// The pair in its box, ready to run.
    pub fn simulation(&self) -> Result<Simulation> {
        self.validate()?;
        let c = BOX / 2.0;
        let mut p = Particles::from_positions(
            vec![c, c + 0.5 * (self.d1 + self.d2)],
            vec![c, c],
            &[self.d1, self.d2],
        );
        p.vx[0] = self.vn;
        p.vy[0] = self.vt;
        p.omega[0] = self.omega1;
        p.omega[1] = self.omega2;
        let b = LeesEdwards::new(BOX, BOX, 0.0);
        // the experiment addresses the disks by index 0 and 1: no reordering
        let mut list = PairList::new(0.3);
        list.sort_particles = false;
        Ok(Simulation::with_list(p, b, self.law, self.dt, list)?.with_execution(Execution::Serial))
    }
}

fn overlap(sim: &Simulation) -> (f64, [f64; 2]) {
    let p = &sim.particles;
    let (dx, dy) = (p.x[0] - p.x[1], p.y[0] - p.y[1]);
    let r = (dx * dx + dy * dy).sqrt();
    (p.radius[0] + p.radius[1] - r, [dx / r, dy / r])
}

/// Contact-point velocity g (normal, tangential components) on the normal n.
fn contact_velocity(
    v1: [f64; 2],
    v2: [f64; 2],
    w1: f64,
    w2: f64,
    a1: f64,
    a2: f64,
    n: [f64; 2],
) -> (f64, f64) {
    let w = a1 * w1 + a2 * w2;
    // n x (w e_z) = (n_y w, -n_x w)
    let g = [v1[0] - v2[0] + n[1] * w, v1[1] - v2[1] - n[0] * w];
    let t = [-n[1], n[0]];
    (g[0] * n[0] + g[1] * n[1], g[0] * t[0] + g[1] * t[1])
}

pub fn collide(setup: &CollisionSetup) -> Result<CollisionResult> {
    let mut sim = setup.simulation()?;
    let (v1_in, v2_in) = ([setup.vn, setup.vt], [0.0, 0.0]);
    let (a1, a2) = (0.5 * setup.d1, 0.5 * setup.d2);
    let max_steps = (1000.0 / setup.dt).ceil() as u64;
    let mut prev = overlap(&sim).0;
    let mut touched = false;
    loop {
        sim.step()?;
        let (delta, n) = overlap(&sim);
        if delta > 0.0 {
            touched = true;
        } else if touched {
            // linear interpolation of delta between the last two steps
            let t_end = sim.time - setup.dt * (-delta) / (prev - delta);
            let p = &sim.particles;
            let (v1, v2) = ([p.vx[0], p.vy[0]], [p.vx[1], p.vy[1]]);
            let (gn_in, gt_in) = contact_velocity(v1_in, v2_in, setup.omega1, setup.omega2, a1, a2, n);
            let (gn_out, gt_out) = contact_velocity(v1, v2, p.omega[0], p.omega[1], a1, a2, n);
            return Ok(CollisionResult {
                contact_time: t_end,
                e_n: -gn_out / gn_in,
                e_t: if gt_in != 0.0 { Some(-gt_out / gt_in) } else { None },
                v1,
                v2,
                omega1: p.omega[0],
                omega2: p.omega[1],
                steps: sim.step,
                dt: setup.dt,
            });
        }
        prev = delta;
        if sim.step >= max_steps {
            return Err(Error::Other(format!(
                "the disks did not separate within {} time units",
                max_steps as f64 * setup.dt
            )));
        }
    }
}
