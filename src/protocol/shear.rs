//! One strain-controlled measurement: prepare, start with the streaming profile, shear for
//! a waiting strain, then sample stress, pressure and contacts over a measuring strain.

use crate::contact::ContactLaw;
use crate::measure;
use crate::prepare;
use crate::simulation::{Simulation, DEFAULT_SKIN};
use crate::stats;
use crate::{Error, Result};
use std::time::Instant;

/// Default time step: 0.05 = 0.3 m_t/gamma_t (m_t/gamma_t = 1/6 is the fastest, tangential,
/// relaxation time of a sticking contact; SPEC section 7) and t_c / 63. `fricjam bench
/// --accuracy` shows its error budget.
pub const DEFAULT_DT: f64 = 0.05;

/// Number of blocks for standard errors (SPEC section 7: at least 20).
pub const BLOCKS: usize = 20;

#[derive(Clone, Debug)]
pub struct ShearRequest {
    pub n: usize,
    pub phi: f64,
    pub rate: f64,
    pub strain_wait: f64,
    pub strain_measure: f64,
    pub seed: u64,
    pub dt: f64,
    pub law: ContactLaw,
}

#[derive(Clone, Debug, serde::Serialize)]
pub struct ShearSummary {
    pub sigma_mean: f64,
    pub sigma_sem: f64,
    pub sigma_plateau: bool,
    pub pressure_mean: f64,
    pub z_mean: f64,
    pub sliding_fraction: f64,
    pub temperature_mean: f64,
    pub steps: u64,
    pub list_builds: u64,
    pub pairs_listed: usize,
    pub samples: usize,
    pub prepare_s: f64,
    pub wall_s: f64,
    pub atom_steps_per_s: f64,
    pub threads: usize,
}

impl ShearRequest {
    pub fn validate(&self) -> Result<()> {
        prepare::check_phi(self.phi)?;
        prepare::paper_diameters(self.n)?;
        if !(self.rate > 0.0 && self.rate.is_finite()) {
            return Err(Error::invalid("rate", self.rate, "the strain rate must be > 0"));
        }
        if !(self.strain_wait >= 0.0 && self.strain_wait.is_finite()) {
            return Err(Error::invalid("strain-wait", self.strain_wait, "must be >= 0"));
        }
        if !(self.strain_measure > 0.0 && self.strain_measure.is_finite()) {
            return Err(Error::invalid("strain-measure", self.strain_measure, "must be > 0"));
        }
        if !(self.law.mu >= 0.0) {
            return Err(Error::invalid("mu", self.law.mu, "must be >= 0"));
        }
        Ok(())
    }
}

/// Sample every this many steps, so the measuring window has about 400 samples: 20 blocks of
/// 20 for the standard error, while the (serial) measurements stay a few per cent of the cost.
fn sample_interval(measure_steps: u64) -> u64 {
    (measure_steps / 400).max(1)
}

pub fn run(req: &ShearRequest) -> Result<ShearSummary> {
    req.validate()?;
    let t0 = Instant::now();
    let (mut particles, mut boundary) = prepare::random_packing(req.n, req.phi, req.seed)?;
    boundary.shear_rate = req.rate;
    prepare::impose_profile(&mut particles, req.rate);
    let mut sim = Simulation::new(particles, boundary, req.law, req.dt, DEFAULT_SKIN)?;
    let prepare_s = t0.elapsed().as_secs_f64();
    let t1 = Instant::now();
    let steps_for = |strain: f64| (strain / (req.rate * req.dt)).round() as u64;
    sim.run(steps_for(req.strain_wait))?;
    let measure_steps = steps_for(req.strain_measure).max(1);
    let every = sample_interval(measure_steps);
    let (mut sigma, mut pressure, mut z, mut sliding, mut temp) =
        (Vec::new(), Vec::new(), Vec::new(), Vec::new(), Vec::new());
    sim.run_sampled(measure_steps, every, |sim| {
        let s = measure::stress(sim);
        let c = measure::contacts(sim);
        sigma.push(s.shear());
        pressure.push(s.pressure());
        z.push(c.z);
        sliding.push(c.sliding_fraction);
        temp.push(measure::temperature(sim));
        Ok(())
    })?;
    let wall_s = t1.elapsed().as_secs_f64();
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len().max(1) as f64;
    let me = stats::mean_error(&sigma, BLOCKS);
    Ok(ShearSummary {
        sigma_mean: me.mean,
        sigma_sem: me.sem,
        sigma_plateau: me.plateau,
        pressure_mean: mean(&pressure),
        z_mean: mean(&z),
        sliding_fraction: mean(&sliding),
        temperature_mean: mean(&temp),
        steps: sim.step,
        list_builds: sim.list.builds,
        pairs_listed: sim.list.len(),
        samples: sigma.len(),
        prepare_s,
        wall_s,
        atom_steps_per_s: req.n as f64 * sim.step as f64 / wall_s,
        threads: rayon::current_num_threads(),
    })
}
