//! Fit of eq. (1) to measured flow curves of several packing fractions.
//!
//! Modes:
//! - `CriticalB` (the paper's fit): b = b_c(phi_c) = (3/2) a0^(2/3) (phi_eta - phi_c)^(4/3) c^(1/3)
//!   with phi_c and phi_eta held fixed at measured values; a0 and c are fitted. The reported
//!   errors are conditional on those fixed phi_c, phi_eta.
//! - `FreeB`: a0, b and c fitted (phi_eta fixed); phi_c follows from b with a propagated error.
//!
//! The data are stresses measured at imposed rates, so the fit is of gamma_dot(sigma) with the
//! stress error carried onto the rate ("effective variance"):
//! var_i = (d gamma_dot/d sigma)^2 sem_i^2 + (1/2) (d^2 gamma_dot/d sigma^2)^2 sem_i^4.
//! The first term is SPEC 7's variance; the second is the next order of the same Gaussian
//! propagation and keeps a point near a turning point (d gamma_dot/d sigma = 0) from getting
//! infinite weight. The variances depend on the parameters, so the fit is iterated: weights
//! from the current parameters, a Levenberg-Marquardt fit with them fixed, repeat until the
//! parameters stop changing. Parameters are fitted as ln a0, ln c (positive by construction);
//! the covariance is transformed back exactly (Jacobian of the map at the optimum).

use serde::Serialize;

use super::fit::{curve_fit, CurveModel, FitError, FitResult};
use crate::model::{Coefficients, ModelParams};

/// One measured point: stress (with standard error) at an imposed rate and packing fraction.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct FlowPoint {
    pub phi: f64,
    pub gamma_dot: f64,
    pub sigma: f64,
    pub sigma_sem: f64,
}

/// What is held fixed in the model fit.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub enum FitMode {
    /// b = b_c(phi_c) with phi_c and phi_eta fixed; fit a0, c (the paper's fit)
    CriticalB { phi_c: f64, phi_eta: f64 },
    /// fit a0, b, c with phi_eta fixed
    FreeB { phi_eta: f64 },
}

/// The fitted model with uncertainties (see `fit` for the `err` / `err_stat` convention).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ModelFit {
    pub mode: FitMode,
    pub params: ModelParams,
    pub a0_err: f64,
    pub c_err: f64,
    /// zero in `CriticalB` mode, where b is not a free parameter (it follows from a0, c)
    pub b_err: f64,
    pub a0_err_stat: f64,
    pub b_err_stat: f64,
    pub c_err_stat: f64,
    /// phi_c implied by b (the fixed value in `CriticalB` mode) and its error (0 there)
    pub phi_c: f64,
    pub phi_c_err: f64,
    pub chi2_red: f64,
    pub n_points: usize,
    /// effective-variance iterations used
    pub iterations: usize,
}

/// Internal parameters: (ln a0, ln c) or (ln a0, b, ln c).
struct FlowModel {
    mode: FitMode,
}

impl FlowModel {
    fn params(&self, p: &[f64]) -> ModelParams {
        match self.mode {
            FitMode::CriticalB { phi_c, phi_eta } => {
                let (a0, c) = (p[0].exp(), p[1].exp());
                let b = 1.5 * a0.powf(2.0 / 3.0) * (phi_eta - phi_c).powf(4.0 / 3.0) * c.cbrt();
                ModelParams { a0, b, c, phi_eta }
            }
            FitMode::FreeB { phi_eta } => ModelParams {
                a0: p[0].exp(),
                b: p[1],
                c: p[2].exp(),
                phi_eta,
            },
        }
    }
}

impl CurveModel<FlowPoint> for FlowModel {
    fn n_params(&self) -> usize {
        match self.mode {
            FitMode::CriticalB { .. } => 2,
            FitMode::FreeB { .. } => 3,
        }
    }
    fn eval(&self, x: &FlowPoint, p: &[f64]) -> Option<(f64, Vec<f64>)> {
        if !p.iter().all(|v| v.is_finite()) {
            return None;
        }
        let m = self.params(p);
        let co = m.at(x.phi);
        let s = x.sigma.max(0.0);
        let (a_term, b_term, c_term) = (co.a * s.sqrt(), m.b * s, m.c * s * s);
        let y = a_term - b_term + c_term;
        let grad = match self.mode {
            // b ∝ a0^(2/3) c^(1/3): d b / d ln a0 = (2/3) b, d b / d ln c = (1/3) b
            FitMode::CriticalB { .. } => vec![a_term - 2.0 / 3.0 * b_term, c_term - b_term / 3.0],
            FitMode::FreeB { .. } => vec![a_term, -s, c_term],
        };
        Some((y, grad))
    }
}

/// Standard error of gamma_dot from the stress error at sigma (effective variance, see header).
fn rate_error(co: &Coefficients, sigma: f64, sem: f64) -> f64 {
    let s = sigma.max(f64::MIN_POSITIVE);
    let (d1, d2) = (co.d_gamma_dot(s), co.d2_gamma_dot(s));
    (d1 * d1 * sem * sem + 0.5 * d2 * d2 * sem.powi(4)).sqrt()
}

/// Start values: the weighted linear least-squares solution of the `FreeB` problem (eq. 1 is
/// linear in a0, b, c at fixed phi_eta). Its weights need d gamma_dot / d sigma before any
/// parameters are known, so it is taken from the data: the log-slope
/// n = d ln gamma_dot / d ln sigma between the neighbouring rates of the same phi (clamped to
/// [1/4, 100]), giving err(gamma_dot) = n gamma_dot / sigma * sem. Points near a yield stress
/// (n large) then get the small weight they deserve.
fn linear_start(points: &[FlowPoint], phi_eta: f64) -> Option<(f64, f64, f64)> {
    let mut order: Vec<usize> = (0..points.len()).collect();
    order.sort_by(|&i, &j| {
        points[i]
            .phi
            .total_cmp(&points[j].phi)
            .then(points[i].gamma_dot.total_cmp(&points[j].gamma_dot))
    });
    let mut ata = nalgebra::Matrix3::<f64>::zeros();
    let mut atb = nalgebra::Vector3::<f64>::zeros();
    for (k, &i) in order.iter().enumerate() {
        let pt = points[i];
        let same = |j: &&usize| points[**j].phi == pt.phi && points[**j].gamma_dot != pt.gamma_dot;
        let prev = order[..k]
            .iter()
            .rev()
            .find(same)
            .map(|&j| points[j])
            .unwrap_or(pt);
        let next = order[k + 1..]
            .iter()
            .find(same)
            .map(|&j| points[j])
            .unwrap_or(pt);
        let n = ((next.gamma_dot / prev.gamma_dot).ln() / (next.sigma / prev.sigma).ln()).abs();
        let n = if n.is_finite() {
            n.clamp(0.25, 100.0)
        } else {
            1.0
        };
        let s = pt.sigma;
        let err = n * pt.gamma_dot / s * pt.sigma_sem;
        let w = 1.0 / (err * err);
        let d = phi_eta - pt.phi;
        let row = nalgebra::Vector3::new(d.abs() * d * s.sqrt(), -s, s * s);
        ata += row * row.transpose() * w;
        atb += row * (pt.gamma_dot * w);
    }
    let sol = ata.try_inverse()? * atb;
    Some((sol[0], sol[1], sol[2]))
}

fn validate(points: &[FlowPoint]) -> Result<(), FitError> {
    for (i, p) in points.iter().enumerate() {
        if !(p.sigma > 0.0
            && p.sigma.is_finite()
            && p.gamma_dot > 0.0
            && p.sigma_sem > 0.0
            && p.sigma_sem.is_finite())
        {
            return Err(FitError(format!(
                "point {i} (phi {}, gamma_dot {}, sigma {}, sigma_sem {}) needs sigma > 0, gamma_dot > 0, sigma_sem > 0",
                p.phi, p.gamma_dot, p.sigma, p.sigma_sem
            )));
        }
    }
    Ok(())
}

/// Fit eq. (1) to the points in the given mode.
pub fn fit_model(points: &[FlowPoint], mode: FitMode) -> Result<ModelFit, FitError> {
    validate(points)?;
    let phi_eta = match mode {
        FitMode::CriticalB { phi_c, phi_eta } => {
            if !(phi_c < phi_eta && phi_c > 0.0 && phi_eta < 1.0) {
                return Err(FitError(format!(
                    "need 0 < phi_c < phi_eta < 1, got phi_c {phi_c}, phi_eta {phi_eta}"
                )));
            }
            phi_eta
        }
        FitMode::FreeB { phi_eta } => phi_eta,
    };
    let model = FlowModel { mode };
    let (a0_lin, b_lin, c_lin) =
        linear_start(points, phi_eta).unwrap_or((f64::NAN, f64::NAN, f64::NAN));
    let mut p: Vec<f64> = match mode {
        // start from the b-free fit: it is linear in its parameters, so it cannot get lost
        FitMode::CriticalB { .. } => {
            let free = fit_model(points, FitMode::FreeB { phi_eta })?;
            vec![free.params.a0.ln(), free.params.c.ln()]
        }
        FitMode::FreeB { .. } => {
            if !(a0_lin > 0.0 && c_lin > 0.0) {
                return Err(FitError(format!(
                    "the linear start has a0 = {a0_lin:.3e}, c = {c_lin:.3e}: the data do not look like eq. (1) with a0, c > 0"
                )));
            }
            vec![a0_lin.ln(), b_lin.max(0.0), c_lin.ln()]
        }
    };
    let ys: Vec<f64> = points.iter().map(|p| p.gamma_dot).collect();
    let mut result: Option<FitResult> = None;
    let mut iterations = 0;
    for it in 1..=50 {
        iterations = it;
        let m = model.params(&p);
        let errs: Vec<f64> = points
            .iter()
            .map(|pt| rate_error(&m.at(pt.phi), pt.sigma, pt.sigma_sem))
            .collect();
        let fit = curve_fit(&model, points, &ys, &errs, &p)?;
        let change = fit
            .params
            .iter()
            .zip(&p)
            .map(|(new, old)| (new - old).abs())
            .fold(0.0, f64::max);
        p = fit.params.clone();
        result = Some(fit);
        // ln-parameters: an absolute change of 1e-10 is a relative change of 1e-10
        if change < 1e-10 {
            break;
        }
    }
    let fit = result.ok_or_else(|| FitError("no fit iteration ran".into()))?;
    let params = model.params(&fit.params);
    // back to linear parameters: d a0 = a0 d ln a0, d c = c d ln c
    let (i_c, b_err, b_err_stat) = match mode {
        FitMode::CriticalB { .. } => (1, 0.0, 0.0),
        FitMode::FreeB { .. } => (2, fit.err[1], fit.err_stat[1]),
    };
    if params.b < 0.0 {
        return Err(FitError(format!(
            "the fit wants b = {} < 0, outside the model (b >= 0)",
            params.b
        )));
    }
    let (phi_c, phi_c_err) = match mode {
        FitMode::CriticalB { phi_c, .. } => (phi_c, 0.0),
        FitMode::FreeB { .. } => {
            // phi_eta - phi_c = (2b/3)^(3/4) c^(-1/4) a0^(-1/2)
            let delta = params.phi_eta - params.phi_c();
            let g = [0.5 * delta, -0.75 * delta / params.b, 0.25 * delta];
            (params.phi_c(), fit.propagate(&g).1)
        }
    };
    Ok(ModelFit {
        mode,
        params,
        a0_err: params.a0 * fit.err[0],
        c_err: params.c * fit.err[i_c],
        b_err,
        a0_err_stat: params.a0 * fit.err_stat[0],
        b_err_stat,
        c_err_stat: params.c * fit.err_stat[i_c],
        phi_c,
        phi_c_err,
        chi2_red: fit.chi2_red,
        n_points: points.len(),
        iterations,
    })
}
