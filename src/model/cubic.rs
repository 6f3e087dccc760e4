//! Real roots of the depressed cubic x^3 + p x + q = 0 with p < 0 (or p = 0).
//!
//! Eq. (1) of the paper becomes a depressed cubic in x = sigma^(1/2): gamma_dot = x (c x^3 - b x + a),
//! and 2 x d gamma_dot/d sigma = 4 c x^3 - 2 b x + a. Both are solved here with the trigonometric
//! (three real roots) or hyperbolic (one real root) form, then polished by guarded Newton steps.
//! Near a double root the roots are only determined to about sqrt(eps): that is the problem's
//! conditioning, not the method's.

use std::f64::consts::PI;

/// Evaluate x^3 + p x + q.
fn eval(p: f64, q: f64, x: f64) -> f64 {
    (x * x + p) * x + q
}

/// Newton steps on x^3 + p x + q that are kept only while they reduce the residual; they
/// stop at a (near-)double root where the derivative 3 x^2 + p vanishes.
fn polish(p: f64, q: f64, mut x: f64) -> f64 {
    for _ in 0..3 {
        let f = eval(p, q, x);
        let df = 3.0 * x * x + p;
        if f == 0.0 || df == 0.0 {
            break;
        }
        let candidate = x - f / df;
        if eval(p, q, candidate).abs() < f.abs() {
            x = candidate;
        } else {
            break;
        }
    }
    x
}

/// The argument of arccos in the trigonometric solution, (3q / 2p) sqrt(-3/p); p < 0.
fn trig_argument(p: f64, q: f64) -> f64 {
    (1.5 * q / p) * (-3.0 / p).sqrt()
}

/// All three real roots, ascending, for p < 0 when the caller knows that three real roots exist
/// mathematically (possibly a double one). The arccos argument is clamped to [-1, 1] because
/// rounding can push a true double root to a tiny negative discriminant.
pub fn three_real_roots(p: f64, q: f64) -> [f64; 3] {
    debug_assert!(p < 0.0);
    let r = 2.0 * (-p / 3.0).sqrt();
    let theta = trig_argument(p, q).clamp(-1.0, 1.0).acos() / 3.0;
    let mut roots = [0.0; 3];
    for (k, root) in roots.iter_mut().enumerate() {
        *root = polish(p, q, r * (theta - 2.0 * PI * k as f64 / 3.0).cos());
    }
    roots.sort_by(|x, y| x.total_cmp(y));
    roots
}

/// The largest real root for p <= 0 (a cubic with positive leading coefficient always has one).
pub fn largest_real_root(p: f64, q: f64) -> f64 {
    if p == 0.0 {
        return (-q).cbrt();
    }
    debug_assert!(p < 0.0);
    let arg = trig_argument(p, q);
    let r = 2.0 * (-p / 3.0).sqrt();
    let x = if arg.abs() <= 1.0 {
        r * (arg.acos() / 3.0).cos()
    } else if q < 0.0 {
        // one real root, positive: hyperbolic form
        r * (arg.acosh() / 3.0).cosh()
    } else {
        // one real root, negative
        -r * ((-arg).acosh() / 3.0).cosh()
    };
    polish(p, q, x)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn three_roots_of_a_product() {
        // (x + 3)(x - 1)(x - 2) = x^3 - 7x + 6
        let r = three_real_roots(-7.0, 6.0);
        // well separated simple roots: a few ulp
        for (got, want) in r.iter().zip([-3.0, 1.0, 2.0]) {
            assert!((got - want).abs() < 1e-14, "{got} vs {want}");
        }
        assert!((largest_real_root(-7.0, 6.0) - 2.0).abs() < 1e-14);
    }

    #[test]
    fn single_real_roots() {
        // (x - 2)(x^2 + 2x + 5) = x^3 + x - 10: p > 0 is not our case; use (x-3)(x^2+3x+1)
        // = x^3 - 8x - 3 has three real roots; (x - 2)(x^2 + 2x + 2) = x^3 - 2x - 4 has one.
        assert!((largest_real_root(-2.0, -4.0) - 2.0).abs() < 1e-14);
        // (x + 2)(x^2 - 2x + 2) = x^3 - 2x + 4: single negative root
        assert!((largest_real_root(-2.0, 4.0) + 2.0).abs() < 1e-14);
        assert!((largest_real_root(0.0, -8.0) - 2.0).abs() < 1e-15);
    }
}
