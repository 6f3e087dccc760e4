//! Statistics of time series: means with standard errors from block averages.
//!
//! Samples of a sheared system are correlated; the standard error of the mean is taken from
//! the scatter of B >= 20 block means (SPEC section 7). A plateau check compares the error
//! with B and B/2 blocks: if halving the number of blocks raises the error by more than the
//! statistical scatter of the estimate allows, the blocks are too short and `plateau` is false.

#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize)]
pub struct MeanError {
    pub mean: f64,
    /// Standard error of the mean from block averages.
    pub sem: f64,
    pub blocks: usize,
    /// The error estimate did not grow significantly when the blocks were doubled in length.
    pub plateau: bool,
}

/// Standard error from `blocks` equal blocks (trailing samples that do not fill a block are
/// dropped from the error estimate, not from the mean).
fn block_sem(x: &[f64], blocks: usize) -> f64 {
    if blocks < 2 {
        return f64::NAN;
    }
    let len = x.len() / blocks;
    if len == 0 {
        return f64::NAN;
    }
    let means: Vec<f64> = (0..blocks)
        .map(|b| x[b * len..(b + 1) * len].iter().sum::<f64>() / len as f64)
        .collect();
    let m = means.iter().sum::<f64>() / blocks as f64;
    let var = means.iter().map(|v| (v - m) * (v - m)).sum::<f64>() / (blocks - 1) as f64;
    (var / blocks as f64).sqrt()
}

/// Mean and block-averaged standard error with `blocks` blocks (at least 20 recommended).
pub fn mean_error(x: &[f64], blocks: usize) -> MeanError {
    let mean = if x.is_empty() {
        f64::NAN
    } else {
        x.iter().sum::<f64>() / x.len() as f64
    };
    let blocks = blocks.min(x.len());
    let sem = block_sem(x, blocks);
    let sem_long = block_sem(x, blocks / 2);
    // relative scatter of an error estimate from B blocks is about 1/sqrt(2(B-1))
    let tolerance = 1.0 + 2.0 / (2.0 * (blocks as f64 / 2.0 - 1.0).max(1.0)).sqrt();
    let plateau = sem.is_finite() && sem_long.is_finite() && sem_long <= tolerance * sem.max(1e-300);
    MeanError {
        mean,
        sem,
        blocks,
        plateau,
    }
}

/// Least-squares line y = a + b x with standard errors of a and b from the residuals
/// (unweighted) or from given errors of y (weighted).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct LineFit {
    pub intercept: f64,
    pub slope: f64,
    pub intercept_err: f64,
    pub slope_err: f64,
    pub covariance: f64,
}

pub fn fit_line(x: &[f64], y: &[f64], yerr: Option<&[f64]>) -> Option<LineFit> {
    let n = x.len();
    if n < 2 || y.len() != n {
        return None;
    }
    let w: Vec<f64> = match yerr {
        Some(e) => e.iter().map(|s| 1.0 / (s * s)).collect(),
        None => vec![1.0; n],
    };
    let (mut s, mut sx, mut sy, mut sxx, mut sxy) = (0.0, 0.0, 0.0, 0.0, 0.0);
    for k in 0..n {
        s += w[k];
        sx += w[k] * x[k];
        sy += w[k] * y[k];
        sxx += w[k] * x[k] * x[k];
        sxy += w[k] * x[k] * y[k];
    }
    let det = s * sxx - sx * sx;
    if det == 0.0 || !det.is_finite() {
        return None;
    }
    let slope = (s * sxy - sx * sy) / det;
    let intercept = (sxx * sy - sx * sxy) / det;
    // unweighted: scale the covariance by the residual variance
    let scale = if yerr.is_some() {
        1.0
    } else if n > 2 {
        (0..n)
            .map(|k| (y[k] - intercept - slope * x[k]).powi(2))
            .sum::<f64>()
            / (n - 2) as f64
    } else {
        f64::NAN
    };
    Some(LineFit {
        intercept,
        slope,
        intercept_err: (scale * sxx / det).sqrt(),
        slope_err: (scale * s / det).sqrt(),
        covariance: -scale * sx / det,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn block_error_of_white_noise_matches_sigma_over_sqrt_n() {
        // deterministic pseudo-noise: a linear congruential sequence, uniform on (-0.5, 0.5)
        let mut s: u64 = 12345;
        let x: Vec<f64> = (0..40000)
            .map(|_| {
                s = s.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
                (s >> 11) as f64 / (1u64 << 53) as f64 - 0.5
            })
            .collect();
        let me = mean_error(&x, 40);
        let expected = (1.0f64 / 12.0).sqrt() / (x.len() as f64).sqrt();
        // an error estimate from 40 blocks scatters by ~1/sqrt(78) = 11 %; allow 3 of those
        assert!((me.sem / expected - 1.0).abs() < 0.34, "{} vs {}", me.sem, expected);
        assert!(me.plateau);
    }

    #[test]
    fn line_fit_recovers_exact_line() {
        let x = [0.0, 1.0, 2.0, 3.0];
        let y: Vec<f64> = x.iter().map(|v| 2.0 - 0.5 * v).collect();
        let f = fit_line(&x, &y, None).unwrap();
        // exact data: only round-off remains
        assert!((f.slope + 0.5).abs() < 1e-14 && (f.intercept - 2.0).abs() < 1e-14);
    }
}
