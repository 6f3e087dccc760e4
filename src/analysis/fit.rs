//! Weighted least squares: a generic Levenberg-Marquardt curve fit (crate `levenberg-marquardt`
//! on nalgebra) and a weighted straight line with its zero crossing.
//!
//! Uncertainty convention, used by every fit in `analysis`:
//! - `err_stat`: from the covariance (J^T W J)^-1 at the optimum, i.e. trusting the input
//!   standard errors (what the errors alone imply);
//! - `err`: `err_stat` times max(1, sqrt(chi2_red)), i.e. inflated when the data scatter more
//!   than their errors say (model not exact, errors underestimated); never deflated, because
//!   chi2_red < 1 from few points is weak evidence that the errors are too large. With zero
//!   degrees of freedom `err = err_stat`.

// `!(x > 0.0)` is used on purpose: it also rejects NaN
#![allow(clippy::neg_cmp_op_on_partial_ord)]

use levenberg_marquardt::{LeastSquaresProblem, LevenbergMarquardt};
use nalgebra::{storage::Owned, DMatrix, DVector, Dyn};
use serde::Serialize;

/// A fit that could not be done, with the reason.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{0}")]
pub struct FitError(pub String);

/// The outcome of a weighted fit.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FitResult {
    pub params: Vec<f64>,
    /// covariance from (J^T W J)^-1, trusting the input errors
    pub covariance: Vec<Vec<f64>>,
    pub err_stat: Vec<f64>,
    /// err_stat * max(1, sqrt(chi2_red))
    pub err: Vec<f64>,
    pub chi2: f64,
    pub dof: usize,
    /// chi2 / dof (NaN for dof = 0)
    pub chi2_red: f64,
}

impl FitResult {
    fn from_covariance(params: Vec<f64>, cov: DMatrix<f64>, chi2: f64, n_points: usize) -> Self {
        let dof = n_points.saturating_sub(params.len());
        let chi2_red = if dof > 0 { chi2 / dof as f64 } else { f64::NAN };
        let inflate = if dof > 0 {
            chi2_red.sqrt().max(1.0)
        } else {
            1.0
        };
        let err_stat: Vec<f64> = (0..params.len())
            .map(|i| cov[(i, i)].max(0.0).sqrt())
            .collect();
        let err = err_stat.iter().map(|e| e * inflate).collect();
        let covariance = (0..params.len())
            .map(|i| (0..params.len()).map(|j| cov[(i, j)]).collect())
            .collect();
        Self {
            params,
            covariance,
            err_stat,
            err,
            chi2,
            dof,
            chi2_red,
        }
    }

    /// The factor by which `err` exceeds `err_stat`.
    pub fn inflation(&self) -> f64 {
        if self.dof > 0 {
            self.chi2_red.sqrt().max(1.0)
        } else {
            1.0
        }
    }

    /// Standard error (inflated like `err`) of a derived quantity with gradient `g` in the
    /// parameters, by linear propagation with the full covariance.
    pub fn propagate(&self, g: &[f64]) -> (f64, f64) {
        let mut var = 0.0;
        for (i, gi) in g.iter().enumerate() {
            for (j, gj) in g.iter().enumerate() {
                var += gi * self.covariance[i][j] * gj;
            }
        }
        let stat = var.max(0.0).sqrt();
        (stat, stat * self.inflation())
    }
}

/// A model y(x; p) with its gradient in p, evaluated pointwise.
pub trait CurveModel<X> {
    fn n_params(&self) -> usize;
    /// value and gradient d y / d p at x; `None` if p is outside the model's domain
    fn eval(&self, x: &X, p: &[f64]) -> Option<(f64, Vec<f64>)>;
}

struct Problem<'a, X, M: CurveModel<X>> {
    model: &'a M,
    xs: &'a [X],
    ys: &'a [f64],
    errs: &'a [f64],
    p: DVector<f64>,
}

impl<X, M: CurveModel<X>> LeastSquaresProblem<f64, Dyn, Dyn> for Problem<'_, X, M> {
    type ResidualStorage = Owned<f64, Dyn>;
    type JacobianStorage = Owned<f64, Dyn, Dyn>;
    type ParameterStorage = Owned<f64, Dyn>;

    fn set_params(&mut self, p: &DVector<f64>) {
        self.p.copy_from(p);
    }
    fn params(&self) -> DVector<f64> {
        self.p.clone()
    }
    fn residuals(&self) -> Option<DVector<f64>> {
        let mut r = DVector::zeros(self.xs.len());
        for (i, x) in self.xs.iter().enumerate() {
            let (y, _) = self.model.eval(x, self.p.as_slice())?;
            r[i] = (y - self.ys[i]) / self.errs[i];
        }
        Some(r)
    }
    fn jacobian(&self) -> Option<DMatrix<f64>> {
        let n = self.model.n_params();
        let mut j = DMatrix::zeros(self.xs.len(), n);
        for (i, x) in self.xs.iter().enumerate() {
            let (_, g) = self.model.eval(x, self.p.as_slice())?;
            for k in 0..n {
                j[(i, k)] = g[k] / self.errs[i];
            }
        }
        Some(j)
    }
}

/// Minimise sum ((y(x_i; p) - y_i) / err_i)^2 from the start `p0` with Levenberg-Marquardt.
pub fn curve_fit<X, M: CurveModel<X>>(
    model: &M,
    xs: &[X],
    ys: &[f64],
    errs: &[f64],
    p0: &[f64],
) -> Result<FitResult, FitError> {
    let n = model.n_params();
    if p0.len() != n || xs.len() != ys.len() || ys.len() != errs.len() {
        return Err(FitError("internal: inconsistent fit input lengths".into()));
    }
    if xs.len() < n {
        return Err(FitError(format!(
            "{} points cannot determine {n} parameters",
            xs.len()
        )));
    }
    if let Some(i) = errs.iter().position(|e| !(e.is_finite() && *e > 0.0)) {
        return Err(FitError(format!(
            "point {i} has error {} (must be finite and > 0)",
            errs[i]
        )));
    }
    let problem = Problem {
        model,
        xs,
        ys,
        errs,
        p: DVector::from_column_slice(p0),
    };
    if problem.residuals().is_none() {
        return Err(FitError(
            "start parameters are outside the model's domain".into(),
        ));
    }
    let (problem, report) = LevenbergMarquardt::new()
        .with_patience(400)
        .minimize(problem);
    if !report.termination.was_successful() {
        return Err(FitError(format!(
            "Levenberg-Marquardt did not converge: {:?}",
            report.termination
        )));
    }
    let r = problem
        .residuals()
        .ok_or_else(|| FitError("optimum outside the model's domain".into()))?;
    let j = problem
        .jacobian()
        .ok_or_else(|| FitError("optimum outside the model's domain".into()))?;
    let cov = (j.transpose() * &j).try_inverse().ok_or_else(|| {
        FitError("singular normal matrix: the data do not determine all parameters".into())
    })?;
    Ok(FitResult::from_covariance(
        problem.p.as_slice().to_vec(),
        cov,
        r.norm_squared(),
        xs.len(),
    ))
}

/// A weighted straight line y = slope (x - x_mean) + y_mean_fit and where it crosses y = 0.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct LineFit {
    pub slope: f64,
    pub intercept: f64,
    /// the zero crossing x0 = -intercept / slope
    pub zero: f64,
    /// its standard error (`err` convention of this module)
    pub zero_err: f64,
    pub zero_err_stat: f64,
    pub slope_err: f64,
    pub chi2_red: f64,
    pub n_points: usize,
}

/// Weighted linear fit of y against x (weights 1/err^2). Centred on the weighted mean of x so
/// that slope and offset are uncorrelated; the zero crossing's error is propagated from both.
pub fn line_fit(xs: &[f64], ys: &[f64], errs: &[f64]) -> Result<LineFit, FitError> {
    if xs.len() < 2 {
        return Err(FitError(format!(
            "{} points are too few for a straight line (need 2)",
            xs.len()
        )));
    }
    if let Some(i) = errs.iter().position(|e| !(e.is_finite() && *e > 0.0)) {
        return Err(FitError(format!(
            "point {i} has error {} (must be finite and > 0)",
            errs[i]
        )));
    }
    let w: Vec<f64> = errs.iter().map(|e| 1.0 / (e * e)).collect();
    let sw: f64 = w.iter().sum();
    let x_mean = xs.iter().zip(&w).map(|(x, w)| x * w).sum::<f64>() / sw;
    let sxx: f64 = xs
        .iter()
        .zip(&w)
        .map(|(x, w)| w * (x - x_mean).powi(2))
        .sum();
    if !(sxx > 0.0) {
        return Err(FitError("all points at the same x: no slope".into()));
    }
    let slope = xs
        .iter()
        .zip(ys)
        .zip(&w)
        .map(|((x, y), w)| w * (x - x_mean) * y)
        .sum::<f64>()
        / sxx;
    let offset = ys.iter().zip(&w).map(|(y, w)| w * y).sum::<f64>() / sw;
    let (var_slope, var_offset) = (1.0 / sxx, 1.0 / sw);
    let chi2: f64 = xs
        .iter()
        .zip(ys)
        .zip(&w)
        .map(|((x, y), w)| w * (y - offset - slope * (x - x_mean)).powi(2))
        .sum();
    let dof = xs.len() - 2;
    let chi2_red = if dof > 0 { chi2 / dof as f64 } else { f64::NAN };
    let inflate = if dof > 0 {
        chi2_red.sqrt().max(1.0)
    } else {
        1.0
    };
    let zero = x_mean - offset / slope;
    // x0 = x_mean - offset / slope with independent offset and slope
    let zero_err_stat =
        (var_offset / slope.powi(2) + offset.powi(2) * var_slope / slope.powi(4)).sqrt();
    Ok(LineFit {
        slope,
        intercept: offset - slope * x_mean,
        zero,
        zero_err: zero_err_stat * inflate,
        zero_err_stat,
        slope_err: var_slope.sqrt() * inflate,
        chi2_red,
        n_points: xs.len(),
    })
}

/// y = A |x - x0|^e with x0 outside the data on a given side, fitted in the parameters
/// (ln A, u, e) with x0 = x_min - exp(u) (side `Above`: data above x0) or x_max + exp(u)
/// (`Below`), so that every trial step stays in the domain.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Side {
    /// the data lie at x > x0 (e.g. the stress jump above phi_c)
    Above,
    /// the data lie at x < x0 (e.g. gamma_dot_sigma below phi_sigma)
    Below,
}

struct PowerLaw {
    side: Side,
    anchor: f64,
}

impl PowerLaw {
    fn x0(&self, u: f64) -> f64 {
        match self.side {
            Side::Above => self.anchor - u.exp(),
            Side::Below => self.anchor + u.exp(),
        }
    }
}

impl CurveModel<f64> for PowerLaw {
    fn n_params(&self) -> usize {
        3
    }
    fn eval(&self, x: &f64, p: &[f64]) -> Option<(f64, Vec<f64>)> {
        let (ln_a, u, e) = (p[0], p[1], p[2]);
        let d = (x - self.x0(u)).abs();
        if !(d > 0.0) || !p.iter().all(|v| v.is_finite()) {
            return None;
        }
        let y = (ln_a + e * d.ln()).exp();
        // dd/du = exp(u) on both sides (x0 moves away from the data as u grows)
        let dd_du = u.exp();
        Some((y, vec![y, y * e / d * dd_du, y * d.ln()]))
    }
}

/// The result of a power-law fit with a free exponent.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PowerLawFit {
    pub amplitude: f64,
    pub x0: f64,
    pub x0_err: f64,
    pub exponent: f64,
    pub exponent_err: f64,
    pub chi2_red: f64,
    pub n_points: usize,
}

/// Fit y = A |x - x0|^e (A > 0, free e, x0 on `side` of the data) starting from x0_guess and
/// e_guess. Needs at least 4 points (3 parameters and one degree of freedom).
pub fn power_law_fit(
    xs: &[f64],
    ys: &[f64],
    errs: &[f64],
    side: Side,
    x0_guess: f64,
    e_guess: f64,
) -> Result<PowerLawFit, FitError> {
    if xs.len() < 4 {
        return Err(FitError(format!(
            "{} points are too few for a free-exponent fit (need 4)",
            xs.len()
        )));
    }
    if ys.iter().any(|y| !(*y > 0.0)) {
        return Err(FitError("a power law needs y > 0 at every point".into()));
    }
    let anchor = match side {
        Side::Above => xs.iter().cloned().fold(f64::INFINITY, f64::min),
        Side::Below => xs.iter().cloned().fold(f64::NEG_INFINITY, f64::max),
    };
    let model = PowerLaw { side, anchor };
    // a guess on the wrong side of the data is moved just outside it
    let span = xs.iter().cloned().fold(f64::NEG_INFINITY, f64::max)
        - xs.iter().cloned().fold(f64::INFINITY, f64::min);
    let gap = match side {
        Side::Above => anchor - x0_guess,
        Side::Below => x0_guess - anchor,
    };
    let u0 = gap.max(1e-3 * span.max(1e-12)).ln();
    let x0 = model.x0(u0);
    // amplitude from the weighted mean of ln y - e ln d
    let ln_a0 = xs
        .iter()
        .zip(ys)
        .map(|(x, y)| y.ln() - e_guess * (x - x0).abs().ln())
        .sum::<f64>()
        / xs.len() as f64;
    let fit = curve_fit(&model, xs, ys, errs, &[ln_a0, u0, e_guess])?;
    let (ln_a, u, e) = (fit.params[0], fit.params[1], fit.params[2]);
    let (_, x0_err) = fit.propagate(&[0.0, u.exp(), 0.0]);
    Ok(PowerLawFit {
        amplitude: ln_a.exp(),
        x0: model.x0(u),
        x0_err,
        exponent: e,
        exponent_err: fit.err[2],
        chi2_red: fit.chi2_red,
        n_points: xs.len(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn exact_line_has_exact_zero() {
        let xs = [0.0, 1.0, 2.0, 3.0];
        let ys: Vec<f64> = xs.iter().map(|x| 2.0 * x - 3.0).collect();
        let f = line_fit(&xs, &ys, &[0.1; 4]).unwrap();
        // exact data: round-off only
        assert!((f.zero - 1.5).abs() < 1e-14 && (f.slope - 2.0).abs() < 1e-14);
        // error of the zero for unit-weight-like data: sigma_y / slope * sqrt(1/n + (x0 - xbar)^2 / sxx)
        let expected = 0.1 / 2.0 * (0.25f64 + 0.0).sqrt();
        assert!(
            (f.zero_err_stat - expected).abs() < 1e-14,
            "{}",
            f.zero_err_stat
        );
    }

    #[test]
    fn exact_power_law_is_recovered() {
        let xs = [0.80, 0.81, 0.82, 0.83, 0.85];
        let ys: Vec<f64> = xs
            .iter()
            .map(|x: &f64| 3.0 * (x - 0.79f64).powf(0.5))
            .collect();
        let errs: Vec<f64> = ys.iter().map(|y| 0.01 * y).collect();
        let f = power_law_fit(&xs, &ys, &errs, Side::Above, 0.795, 1.0).unwrap();
        // noise-free data: the optimiser's tolerance, not statistics
        assert!(
            (f.x0 - 0.79).abs() < 1e-8 && (f.exponent - 0.5).abs() < 1e-6,
            "{f:?}"
        );
    }
}
