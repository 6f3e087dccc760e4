//! The three packing fractions read off strain-controlled flow curves (paper and SPEC 7):
//!
//! - phi_c, onset of hysteresis: Delta sigma(phi) = max over matched rates of
//!   sigma_down - sigma_up. In the model Delta sigma ~ (phi - phi_c)^(1/2) (mean-field), so
//!   Delta sigma^2 is fitted linear in phi; its zero is phi_c. A fit with the exponent free
//!   is reported as a check.
//! - phi_sigma: gamma_dot_sigma, the rate at which the decreasing sweep drops from the upper
//!   branch, fitted as gamma_dot_sigma = A (phi_sigma - phi) (the model gives this slope at
//!   phi_sigma: the envelope theorem makes the branch minimum linear in a).
//! - phi_eta: eta = sigma / gamma_dot^2 in the inertial regime, eta ~ (phi_eta - phi)^-4, so
//!   eta^(-1/4) is fitted linear in phi (slope^2 = a0 in the model); exponent-free check.
//!
//! Per-run quantities and their errors:
//! - Delta sigma: sigma_down - sigma_up at the maximising rate, error sqrt(sem_d^2 + sem_u^2).
//!   A run counts as hysteretic when Delta sigma > `significance` errors (default 5: a maximum
//!   over ~30 matched rates of pure noise exceeds 3 errors with a few per cent probability).
//! - gamma_dot_sigma: the drop lies between the last rate on the upper branch and the first on
//!   the lower one; it is taken as the midpoint with the standard deviation of a uniform
//!   distribution over that interval, width / sqrt(12).
//! - eta: the error-weighted mean of sigma / gamma_dot^2 over the `n_inertial` lowest rates of
//!   the last branch of the decreasing sweep, each with log-slope d ln sigma / d ln gamma_dot
//!   of at least `min_bagnold_slope` (Bagnold: 2) towards the nearest point at least 3 times
//!   higher in rate. Finite rates bias eta
//!   upward (eq. 1: relative bias ~ 2 b sigma^(1/2) / a), so the lowest rates are used.

use serde::Serialize;

use super::fit::{line_fit, power_law_fit, LineFit, PowerLawFit, Side};
use super::io::{RunData, Sweep};

/// Thresholds of the extraction (documented in the module header).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct TransitionOptions {
    /// a stress jump or drop is real when larger than this many standard errors
    pub significance: f64,
    /// a decreasing-sweep step steeper than this log-slope is the drop (steeper than Bagnold's 2)
    pub min_drop_slope: f64,
    /// local log-slope that counts as inertial (Bagnold 2)
    pub min_bagnold_slope: f64,
    /// how many of the lowest inertial rates enter eta
    pub n_inertial: usize,
}

impl Default for TransitionOptions {
    fn default() -> Self {
        Self {
            significance: 5.0,
            min_drop_slope: 3.0,
            min_bagnold_slope: 1.8,
            n_inertial: 3,
        }
    }
}

/// A value with its standard error.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Measured {
    pub value: f64,
    pub err: f64,
}

/// What one run contributes.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RunSummary {
    pub path: String,
    pub phi: f64,
    pub n_down: usize,
    pub n_up: usize,
    /// max over matched rates of sigma_down - sigma_up (None without an up sweep)
    pub stress_jump: Option<Measured>,
    /// the rate at which the decreasing sweep drops (None: no drop in the measured range)
    pub gamma_dot_sigma: Option<Measured>,
    /// inertial eta = sigma / gamma_dot^2 (None: no inertial points)
    pub eta: Option<Measured>,
    /// the largest rate of the inertial branch, the stress protocol's start rate (SPEC 4;
    /// [`largest_inertial_rate`])
    pub largest_inertial_rate: Option<f64>,
}

/// A sweep's points sorted by decreasing rate.
fn sorted_desc(s: &Sweep) -> Vec<(f64, f64, f64)> {
    let mut v: Vec<(f64, f64, f64)> = (0..s.len())
        .map(|i| (s.gamma_dot[i], s.sigma[i], s.sigma_sem[i]))
        .collect();
    v.sort_by(|a, b| b.0.total_cmp(&a.0));
    v
}

/// Delta sigma = max over rates present in both sweeps of sigma_down - sigma_up.
pub fn stress_jump(run: &RunData) -> Option<Measured> {
    // equal rates up to rounding in how the protocol computed them
    let matched = |a: f64, b: f64| (a / b).ln().abs() < 1e-6;
    let mut best: Option<Measured> = None;
    for i in 0..run.down.len() {
        for j in 0..run.up.len() {
            if matched(run.down.gamma_dot[i], run.up.gamma_dot[j]) {
                let d = run.down.sigma[i] - run.up.sigma[j];
                let e = run.down.sigma_sem[i].hypot(run.up.sigma_sem[j]);
                if best.is_none_or(|b| d > b.value) {
                    best = Some(Measured { value: d, err: e });
                }
            }
        }
    }
    best
}

/// Index i of the drop between points i and i+1 of the decreasing sweep, if any.
fn drop_index(points: &[(f64, f64, f64)], opts: &TransitionOptions) -> Option<usize> {
    let mut best: Option<(usize, f64)> = None;
    for i in 0..points.len().saturating_sub(1) {
        let (g0, s0, e0) = points[i];
        let (g1, s1, e1) = points[i + 1];
        if !(s0 > 0.0 && s1 > 0.0) {
            continue;
        }
        let slope = (s0 / s1).ln() / (g0 / g1).ln();
        let significant = s0 - s1 > opts.significance * e0.hypot(e1);
        if slope > opts.min_drop_slope && significant && best.is_none_or(|b| slope > b.1) {
            best = Some((i, slope));
        }
    }
    best.map(|b| b.0)
}

/// The start rate of the stress-controlled protocol (SPEC 4): the largest rate of the inertial
/// branch of the decreasing sweep.
/// - Below a drop (a step between neighbouring rates steeper than `min_drop_slope` and
///   significant), the first rate: the sweep falls from the upper branch onto the inertial one
///   there. Unlike gamma_dot_sigma, a step counts here even without a resolved loop (at N =
///   8000, phi = 0.79 the stress falls 19x between neighbouring rates with the up sweep
///   within 3 errors): steep and continuous or discontinuous, the flow below it is inertial.
/// - Without one, the sweep is walked up from its lowest rate; a rate is inertial while the
///   log-slope d ln sigma / d ln gamma_dot from the nearest rate at least 3 times lower (as
///   for eta: not the noise of neighbouring points) is at least `min_bagnold_slope`, and the
///   last rate that passes is the answer.
///
/// None: no rate passes (a yield-stress plateau, or fewer rates than a factor 3 spans).
pub fn largest_inertial_rate(run: &RunData, opts: &TransitionOptions) -> Option<f64> {
    largest_inertial_rate_of(&sorted_desc(&run.down), opts)
}

/// [`largest_inertial_rate`] of a decreasing sweep already sorted by decreasing rate.
fn largest_inertial_rate_of(down: &[(f64, f64, f64)], opts: &TransitionOptions) -> Option<f64> {
    if let Some(i) = drop_index(down, opts) {
        return Some(down[i + 1].0);
    }
    let mut largest = None;
    for k in (0..down.len()).rev() {
        let (g, s, _) = down[k];
        let Some(&(g_low, s_low, _)) = down[k + 1..].iter().find(|p| p.0 * 3.0 <= g) else {
            continue;
        };
        if !(s > 0.0 && s_low > 0.0) || (s / s_low).ln() / (g / g_low).ln() < opts.min_bagnold_slope {
            break;
        }
        largest = Some(g);
    }
    largest
}

/// Summarise one run (see the module header for the definitions).
pub fn summarize(run: &RunData, opts: &TransitionOptions) -> RunSummary {
    let jump = stress_jump(run);
    let hysteretic = jump.map(|j| j.value > opts.significance * j.err);
    let down = sorted_desc(&run.down);
    // with an up sweep, a drop without hysteresis is a steep continuous curve, not a drop
    let drop = if hysteretic == Some(false) {
        None
    } else {
        drop_index(&down, opts)
    };
    let gamma_dot_sigma = drop.map(|i| {
        let (hi, lo) = (down[i].0, down[i + 1].0);
        Measured {
            value: 0.5 * (hi + lo),
            err: (hi - lo) / 12f64.sqrt(),
        }
    });
    // inertial points: the last branch of the decreasing sweep, lowest rates first
    let branch = &down[drop.map_or(0, |i| i + 1)..];
    let mut etas: Vec<Measured> = Vec::new();
    for k in (0..branch.len()).rev() {
        if etas.len() >= opts.n_inertial {
            break;
        }
        let (g, s, e) = branch[k];
        // local slope towards the next higher rate on the branch
        // the nearest point at least a factor 3 higher in rate, so that the slope is not
        // dominated by the noise of neighbouring points
        let Some(&(g_up, s_up, _)) = branch[..k].iter().rev().find(|p| p.0 >= 3.0 * g) else {
            break;
        };
        if !(s > 0.0 && s_up > 0.0 && e > 0.0) {
            break;
        }
        let slope = (s_up / s).ln() / (g_up / g).ln();
        if slope < opts.min_bagnold_slope {
            break;
        }
        etas.push(Measured {
            value: s / (g * g),
            err: e / (g * g),
        });
    }
    let eta = (!etas.is_empty()).then(|| {
        let w: f64 = etas.iter().map(|m| m.err.powi(-2)).sum();
        let value = etas.iter().map(|m| m.value * m.err.powi(-2)).sum::<f64>() / w;
        Measured {
            value,
            err: w.powf(-0.5),
        }
    });
    RunSummary {
        path: run.path.display().to_string(),
        phi: run.phi,
        n_down: run.down.len(),
        n_up: run.up.len(),
        stress_jump: jump,
        gamma_dot_sigma,
        eta,
        largest_inertial_rate: largest_inertial_rate_of(&down, opts),
    }
}

/// A packing fraction from a linear zero crossing, with the exponent-free check.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TransitionEstimate {
    pub value: f64,
    pub err: f64,
    pub line: LineFit,
    /// the phi values that entered the fit
    pub phis: Vec<f64>,
    /// free-exponent power law (None with fewer than 4 points or if it fails)
    pub free_exponent: Option<PowerLawFit>,
    /// why the free-exponent fit is missing, if it is
    pub free_exponent_note: Option<String>,
}

fn estimate(
    phis: Vec<f64>,
    line_y: Vec<f64>,
    line_err: Vec<f64>,
    raw: &[Measured],
    side: Side,
    exponent_guess: f64,
) -> Result<TransitionEstimate, String> {
    let line = line_fit(&phis, &line_y, &line_err).map_err(|e| e.0)?;
    let ys: Vec<f64> = raw.iter().map(|m| m.value).collect();
    let es: Vec<f64> = raw.iter().map(|m| m.err).collect();
    let (free_exponent, free_exponent_note) =
        match power_law_fit(&phis, &ys, &es, side, line.zero, exponent_guess) {
            Ok(f) => (Some(f), None),
            Err(e) => (None, Some(e.0)),
        };
    Ok(TransitionEstimate {
        value: line.zero,
        err: line.zero_err,
        line,
        phis,
        free_exponent,
        free_exponent_note,
    })
}

/// phi_c from the stress jumps of the hysteretic runs: Delta sigma^2 linear in phi.
pub fn phi_c(
    summaries: &[RunSummary],
    opts: &TransitionOptions,
) -> Result<TransitionEstimate, String> {
    let pts: Vec<(f64, Measured)> = summaries
        .iter()
        .filter_map(|s| {
            s.stress_jump
                .filter(|j| j.value > opts.significance * j.err)
                .map(|j| (s.phi, j))
        })
        .collect();
    if pts.len() < 2 {
        return Err(format!(
            "phi_c needs >= 2 runs with a significant stress jump (> {} errors between up and down sweeps), found {}",
            opts.significance,
            pts.len()
        ));
    }
    let phis = pts.iter().map(|p| p.0).collect();
    let y = pts.iter().map(|p| p.1.value.powi(2)).collect();
    // d(D^2) = 2 D dD
    let e = pts.iter().map(|p| 2.0 * p.1.value * p.1.err).collect();
    let raw: Vec<Measured> = pts.iter().map(|p| p.1).collect();
    estimate(phis, y, e, &raw, Side::Above, 0.5)
}

/// phi_sigma from the drop rates: gamma_dot_sigma linear in phi.
pub fn phi_sigma(summaries: &[RunSummary]) -> Result<TransitionEstimate, String> {
    let pts: Vec<(f64, Measured)> = summaries
        .iter()
        .filter_map(|s| s.gamma_dot_sigma.map(|g| (s.phi, g)))
        .collect();
    if pts.len() < 2 {
        return Err(format!(
            "phi_sigma needs >= 2 runs whose decreasing sweep drops from the upper branch, found {}",
            pts.len()
        ));
    }
    let phis = pts.iter().map(|p| p.0).collect();
    let raw: Vec<Measured> = pts.iter().map(|p| p.1).collect();
    let y = raw.iter().map(|m| m.value).collect();
    let e = raw.iter().map(|m| m.err).collect();
    estimate(phis, y, e, &raw, Side::Below, 1.0)
}

/// phi_eta from the inertial viscosities: eta^(-1/4) linear in phi.
pub fn phi_eta(summaries: &[RunSummary]) -> Result<TransitionEstimate, String> {
    let pts: Vec<(f64, Measured)> = summaries
        .iter()
        .filter_map(|s| s.eta.map(|m| (s.phi, m)))
        .collect();
    if pts.len() < 2 {
        return Err(format!(
            "phi_eta needs >= 2 runs with inertial (Bagnold) points, found {}",
            pts.len()
        ));
    }
    let phis = pts.iter().map(|p| p.0).collect();
    let y = pts.iter().map(|p| p.1.value.powf(-0.25)).collect();
    // d(eta^-1/4) = (1/4) eta^(-5/4) d eta
    let e = pts
        .iter()
        .map(|p| 0.25 * p.1.value.powf(-1.25) * p.1.err)
        .collect();
    let raw: Vec<Measured> = pts.iter().map(|p| p.1).collect();
    estimate(phis, y, e, &raw, Side::Below, -4.0)
}
