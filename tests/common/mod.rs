//! Synthetic strain-controlled flow curves from eq. (1) with seeded Gaussian noise, and a
//! writer of run files in the analysis' HDF5 layout.

#![allow(dead_code)]

use std::path::{Path, PathBuf};

use fricjam::analysis::{write_run, RunData, Sweep};
use fricjam::model::{ideal_sweep, log_space, ModelParams};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Paper-like parameters: phi_c in the middle of the paper's 0.7925-0.795, phi_eta = 0.819;
/// a0 = c = 100 put gamma_dot_c near 1e-3 (the paper gives no a0, c).
pub fn paper_like() -> ModelParams {
    ModelParams::frictional(100.0, 100.0, 0.819, 0.79375).unwrap()
}

/// Standard normal deviates (Box-Muller) from a seeded, platform-independent stream.
pub struct Gauss(ChaCha8Rng);

impl Gauss {
    pub fn new(seed: u64) -> Self {
        Self(ChaCha8Rng::seed_from_u64(seed))
    }
    pub fn next(&mut self) -> f64 {
        let u1: f64 = 1.0 - self.0.gen::<f64>(); // in (0, 1]
        let u2: f64 = self.0.gen();
        (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
    }
}

/// A down sweep from `hi` to `lo` at `per_decade` rates a decade and the up sweep back, with
/// stress errors `rel_sem * sigma` and, if `noise` is given, the stresses scattered by them.
pub fn synthetic_run(
    params: &ModelParams,
    phi: f64,
    lo: f64,
    hi: f64,
    per_decade: usize,
    rel_sem: f64,
    noise: Option<&mut Gauss>,
) -> RunData {
    let n = ((hi / lo).log10() * per_decade as f64).round() as usize + 1;
    let down_rates: Vec<f64> = log_space(hi, lo, n);
    let up_rates: Vec<f64> = down_rates.iter().rev().cloned().collect();
    let curve = params.at(phi).flow_curve();
    let (down, up) = ideal_sweep(&curve, &down_rates, &up_rates);
    let mut noise = noise;
    let mut to_sweep = |pts: &[fricjam::model::SweepPoint]| {
        let g: Vec<f64> = pts.iter().map(|p| p.gamma_dot).collect();
        let sem: Vec<f64> = pts.iter().map(|p| rel_sem * p.sigma).collect();
        let s: Vec<f64> = pts
            .iter()
            .zip(&sem)
            .map(|(p, e)| p.sigma + noise.as_mut().map_or(0.0, |gs| e * gs.next()))
            .collect();
        Sweep::from_stress(g, s, sem)
    };
    let down = to_sweep(&down);
    let up = to_sweep(&up);
    RunData {
        path: PathBuf::from(format!("synthetic_phi{phi}.h5")),
        phi,
        seed: 0,
        git_revision: "test".into(),
        config: "[synthetic]\n".into(),
        down,
        up,
    }
}

/// Write runs to `dir` and return their paths.
pub fn write_runs(dir: &Path, runs: &[RunData]) -> Vec<PathBuf> {
    runs.iter()
        .enumerate()
        .map(|(i, r)| {
            let p = dir.join(format!("run{i}.h5"));
            write_run(&p, r).unwrap();
            p
        })
        .collect()
}
