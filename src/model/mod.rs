//! The phenomenological flow-curve model of Grob, Heussinger, Zippelius (PRE 89, 050201(R), 2014),
//! their eq. (1):
//!
//! ```text
//! gamma_dot(sigma) = a sigma^(1/2) - b sigma + c sigma^2,   a(phi) = a0 |phi_eta - phi| (phi_eta - phi)
//! ```
//!
//! What lives here: pure functions of the model (closed forms for the critical point, the
//! yield stress and phi_sigma; the classification of one flow curve into stable, unstable,
//! no-flow and metastable parts; the phase diagram of Fig. 5; an ideal strain-controlled sweep).
//! What does not: fitting to data (`crate::analysis`), figures (`crate::plot`, `crate::cli`).
//!
//! Conventions (SPEC 5 and 7): b >= 0, c > 0, a0 > 0, 0 < phi < 1. With b = b_c(phi_c) the
//! three packing fractions obey phi_c < phi_sigma < phi_eta and
//! phi_eta - phi_sigma = (phi_eta - phi_c) / 2^(1/4). The frictionless limit is b = 0, where
//! phi_c = phi_sigma = phi_eta (= phi_rcp = 0.8433 in the paper).
//!
//! Many formulas are solved in x = sigma^(1/2), where gamma_dot = x (c x^3 - b x + a) and
//! 2 x d gamma_dot/d sigma = 4 c x^3 - 2 b x + a are depressed cubics (`cubic`).

// `!(x > 0.0)` is used on purpose: it also rejects NaN
#![allow(clippy::neg_cmp_op_on_partial_ord)]

pub mod cubic;
pub mod phase_diagram;

pub use phase_diagram::{phase_diagram, PhaseDiagramRow};

use serde::Serialize;

/// Relative tolerance of `a` at the yield-stress onset (see `Coefficients::yield_stress`).
pub const ONSET_REL_TOL: f64 = 1e-12;

/// Frictionless random close packing, the paper's phi_rcp (used for phi_eta when b = 0).
pub const PHI_RCP: f64 = 0.8433;

/// An argument outside its allowed range. `name` is the parameter's name as in the paper
/// (`a`, `c`, `phi_eta`, ...); the CLI turns it into the flag name.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{name} = {value} is not allowed: it must be {allowed}")]
pub struct ModelError {
    pub name: &'static str,
    pub value: f64,
    pub allowed: &'static str,
}

fn require(
    name: &'static str,
    value: f64,
    ok: bool,
    allowed: &'static str,
) -> Result<(), ModelError> {
    if ok && value.is_finite() {
        Ok(())
    } else {
        Err(ModelError {
            name,
            value,
            allowed,
        })
    }
}

/// Check a packing fraction, named for the message.
pub fn check_phi(name: &'static str, phi: f64) -> Result<(), ModelError> {
    require(name, phi, phi > 0.0 && phi < 1.0, "in (0, 1)")
}

/// The coefficients of eq. (1) at one packing fraction. `a` may have either sign; c > 0, b >= 0.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Coefficients {
    pub a: f64,
    pub b: f64,
    pub c: f64,
}

impl Coefficients {
    pub fn new(a: f64, b: f64, c: f64) -> Result<Self, ModelError> {
        require("a", a, true, "finite")?;
        require("b", b, b >= 0.0, ">= 0 (b = 0 is the frictionless limit)")?;
        require("c", c, c > 0.0, "> 0")?;
        Ok(Self { a, b, c })
    }

    /// Eq. (1): gamma_dot(sigma) for sigma >= 0.
    pub fn gamma_dot(&self, sigma: f64) -> f64 {
        self.a * sigma.sqrt() - self.b * sigma + self.c * sigma * sigma
    }

    /// d gamma_dot / d sigma = a / (2 sqrt(sigma)) - b + 2 c sigma (sigma > 0).
    pub fn d_gamma_dot(&self, sigma: f64) -> f64 {
        0.5 * self.a / sigma.sqrt() - self.b + 2.0 * self.c * sigma
    }

    /// d^2 gamma_dot / d sigma^2 = -a / (4 sigma^(3/2)) + 2 c (sigma > 0).
    pub fn d2_gamma_dot(&self, sigma: f64) -> f64 {
        -0.25 * self.a / (sigma * sigma.sqrt()) + 2.0 * self.c
    }

    /// Sum of the magnitudes of the three terms of eq. (1): the scale against which a
    /// rounding-level residual of gamma_dot is judged.
    pub fn gamma_dot_scale(&self, sigma: f64) -> f64 {
        (self.a * sigma.sqrt()).abs() + self.b * sigma + self.c * sigma * sigma
    }

    /// The value of `a` at which this (b, c) has its critical point: b = b_c(a), i.e.
    /// a_c = (2b/3)^(3/2) / c^(1/2) (inverse of b_c = (3/2) a^(2/3) c^(1/3), paper after eq. 1).
    pub fn a_critical(&self) -> f64 {
        (2.0 * self.b / 3.0).powf(1.5) / self.c.sqrt()
    }

    /// The value of `a` at which the yield stress first appears, a_sigma = a_c / sqrt(2)
    /// (paper: a(phi_c) = sqrt(2) a(phi_sigma)); equivalently a_sigma = 2 (b/3)^(3/2) / c^(1/2).
    pub fn a_yield_onset(&self) -> f64 {
        2.0 * (self.b / 3.0).powf(1.5) / self.c.sqrt()
    }

    /// Yield stress: the stress below which (and above the low-stress branch) gamma_dot <= 0,
    /// i.e. the larger positive root of gamma_dot(sigma) = 0. `None` where the flow curve has no
    /// zero at positive stress (no yield stress).
    ///
    /// At the onset (a = a_sigma, the double root) this is sigma_yield = (a / 2c)^(2/3) (paper);
    /// above phi_sigma it is the larger root, NOT that formula (SPEC 7). For b = 0 it is
    /// (-a/c)^(2/3) for a <= 0. `a` up to 1e-12 relative above a_sigma counts as the double
    /// root: a(phi) at phi = phi_sigma carries the rounding of phi_eta - phi (relative
    /// ~ eps / (phi_eta - phi) ~ 1e-14, doubled by the square), so a(phi_sigma) lands on either side.
    pub fn yield_stress(&self) -> Option<f64> {
        if self.b == 0.0 {
            return (self.a <= 0.0).then(|| (-self.a / self.c).powf(2.0 / 3.0));
        }
        let onset = self.a_yield_onset();
        if self.a > onset * (1.0 + ONSET_REL_TOL) {
            return None;
        }
        // c x^3 - b x + a = 0, x = sigma^(1/2): for 0 < a <= a_sigma three real roots (two
        // positive; at the onset a double one, which rounding may turn complex, hence the
        // clamped form), for a <= 0 the largest root is the only positive one
        let (p, q) = (-self.b / self.c, self.a / self.c);
        let x = if self.a > 0.0 {
            cubic::three_real_roots(p, q)[2]
        } else {
            cubic::largest_real_root(p, q)
        };
        Some(x * x)
    }

    /// The stress interval where gamma_dot < 0 (no flow): (x1^2, x2^2) with x1 < x2 the positive
    /// roots of c x^3 - b x + a, or (0, x2^2) for a <= 0.
    pub fn no_flow_interval(&self) -> Option<(f64, f64)> {
        let upper = self.yield_stress()?;
        if self.a <= 0.0 {
            return Some((0.0, upper));
        }
        // 0 < a <= a_sigma: three real roots, the middle one is x1
        let roots = cubic::three_real_roots(-self.b / self.c, self.a / self.c);
        Some((roots[1] * roots[1], upper))
    }

    /// The stress interval where d gamma_dot / d sigma < 0 (unstable): the positive roots of
    /// 4 c x^3 - 2 b x + a, which exist for a < a_c; its lower end is 0 for a <= 0.
    pub fn unstable_interval(&self) -> Option<(f64, f64)> {
        let (p, q) = (-0.5 * self.b / self.c, 0.25 * self.a / self.c);
        if self.a <= 0.0 {
            let x = cubic::largest_real_root(p, q);
            return (x > 0.0).then_some((0.0, x * x));
        }
        if self.b == 0.0 || self.a >= self.a_critical() {
            return None;
        }
        let roots = cubic::three_real_roots(p, q);
        Some((roots[1] * roots[1], roots[2] * roots[2]))
    }

    /// The whole flow-curve structure at these coefficients.
    pub fn flow_curve(&self) -> FlowCurve {
        FlowCurve::new(*self)
    }
}

/// Closed forms of the critical point (paper, after eq. 1): the vertical inflection point
/// d gamma_dot/d sigma = d^2 gamma_dot/d sigma^2 = 0.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct CriticalPoint {
    /// b_c = (3/2) a^(2/3) c^(1/3)
    pub b_c: f64,
    /// sigma_c = (1/4) (a/c)^(2/3)
    pub sigma_c: f64,
    /// gamma_dot_c = (3/16) a^(4/3) / c^(1/3)
    pub gamma_dot_c: f64,
}

/// The critical point for given a > 0 and c > 0.
pub fn critical_point(a: f64, c: f64) -> Result<CriticalPoint, ModelError> {
    require(
        "a",
        a,
        a > 0.0,
        "> 0 (a critical point needs a > 0, i.e. phi < phi_eta)",
    )?;
    require("c", c, c > 0.0, "> 0")?;
    Ok(CriticalPoint {
        b_c: 1.5 * a.powf(2.0 / 3.0) * c.cbrt(),
        sigma_c: 0.25 * (a / c).powf(2.0 / 3.0),
        gamma_dot_c: 3.0 / 16.0 * a.powf(4.0 / 3.0) / c.cbrt(),
    })
}

/// Model parameters across packing fractions: a(phi) = a0 |phi_eta - phi| (phi_eta - phi),
/// b and c independent of phi (paper: "we take c to be independent of phi").
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ModelParams {
    pub a0: f64,
    pub b: f64,
    pub c: f64,
    pub phi_eta: f64,
}

impl ModelParams {
    pub fn new(a0: f64, b: f64, c: f64, phi_eta: f64) -> Result<Self, ModelError> {
        require("a0", a0, a0 > 0.0, "> 0")?;
        require("b", b, b >= 0.0, ">= 0 (b = 0 is the frictionless limit)")?;
        require("c", c, c > 0.0, "> 0")?;
        check_phi("phi_eta", phi_eta)?;
        Ok(Self { a0, b, c, phi_eta })
    }

    /// The paper's choice b = b_c(phi_c) = (3/2) a0^(2/3) (phi_eta - phi_c)^(4/3) c^(1/3) (SPEC 7),
    /// so that the critical point sits at phi_c.
    pub fn frictional(a0: f64, c: f64, phi_eta: f64, phi_c: f64) -> Result<Self, ModelError> {
        check_phi("phi_c", phi_c)?;
        check_phi("phi_eta", phi_eta)?;
        require("phi_c", phi_c, phi_c < phi_eta, "< phi_eta")?;
        let b = b_critical(a0, c, phi_eta, phi_c)?;
        Self::new(a0, b, c, phi_eta)
    }

    /// The frictionless limit b = 0 with phi_eta = phi_rcp.
    pub fn frictionless(a0: f64, c: f64, phi_rcp: f64) -> Result<Self, ModelError> {
        Self::new(a0, 0.0, c, phi_rcp)
    }

    /// a(phi) = a0 |phi_eta - phi| (phi_eta - phi)
    pub fn a(&self, phi: f64) -> f64 {
        let d = self.phi_eta - phi;
        self.a0 * d.abs() * d
    }

    /// The coefficients of eq. (1) at phi.
    pub fn at(&self, phi: f64) -> Coefficients {
        Coefficients {
            a: self.a(phi),
            b: self.b,
            c: self.c,
        }
    }

    /// The packing fraction with a(phi) = a_target >= 0 below phi_eta.
    fn phi_of_a(&self, a_target: f64) -> f64 {
        self.phi_eta - (a_target / self.a0).sqrt()
    }

    /// phi_c, where b = b_c(a(phi_c)); phi_eta for b = 0 (the frictionless limit).
    pub fn phi_c(&self) -> f64 {
        self.phi_of_a(self.at(self.phi_eta).a_critical())
    }

    /// phi_sigma, where the yield stress first appears: a(phi_c) = sqrt(2) a(phi_sigma), i.e.
    /// phi_eta - phi_sigma = (phi_eta - phi_c) / 2^(1/4). phi_eta for b = 0.
    pub fn phi_sigma(&self) -> f64 {
        phi_sigma_from(self.phi_eta, self.phi_c())
    }

    /// The yield stress at phi_sigma: sigma_yield = (a / 2c)^(2/3) (paper). Zero for b = 0.
    pub fn sigma_yield_at_onset(&self) -> f64 {
        let a = self.a(self.phi_sigma()).max(0.0);
        (a / (2.0 * self.c)).powf(2.0 / 3.0)
    }

    /// The critical point at phi_c (`None` for b = 0, where it sits at sigma = 0).
    pub fn critical(&self) -> Option<CriticalPoint> {
        critical_point(self.a(self.phi_c()), self.c).ok()
    }
}

/// b_c(phi_c) = (3/2) a0^(2/3) (phi_eta - phi_c)^(4/3) c^(1/3): b such that the critical point is
/// at phi_c (SPEC 7).
pub fn b_critical(a0: f64, c: f64, phi_eta: f64, phi_c: f64) -> Result<f64, ModelError> {
    require("a0", a0, a0 > 0.0, "> 0")?;
    require("c", c, c > 0.0, "> 0")?;
    require("phi_c", phi_c, phi_c < phi_eta, "< phi_eta")?;
    Ok(1.5 * a0.powf(2.0 / 3.0) * (phi_eta - phi_c).powf(4.0 / 3.0) * c.cbrt())
}

/// phi_sigma implied by the model: phi_eta - (phi_eta - phi_c) / 2^(1/4) (SPEC 7). With the
/// paper's phi_c = 0.7925-0.795 and phi_eta = 0.819 this is 0.7967-0.7988, not 0.8003.
pub fn phi_sigma_from(phi_eta: f64, phi_c: f64) -> f64 {
    phi_eta - (phi_eta - phi_c) / 2f64.powf(0.25)
}

/// Which monotone branch of a flow curve.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum Branch {
    /// the only branch (phi <= phi_c, or b = 0 below phi_eta)
    Single,
    /// the low-stress (inertial) branch, 0 < sigma < lower end of the unstable interval
    Lower,
    /// the high-stress (plastic) branch above the unstable/no-flow region
    Upper,
}

/// What eq. (1) says about a stress sigma at fixed phi.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum Regime {
    /// stable flow whose gamma_dot is reached on no other stable branch
    Stable(Branch),
    /// stable flow whose gamma_dot is also reached on the other stable branch
    Metastable(Branch),
    /// d gamma_dot / d sigma < 0 with gamma_dot >= 0: jammed in the model
    Unstable,
    /// gamma_dot < 0: no flow at all
    NoFlow,
}

/// The structure of one flow curve: where it is stable, unstable, not flowing and metastable.
/// Intervals are in sigma, open at both ends.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct FlowCurve {
    pub coefficients: Coefficients,
    /// d gamma_dot / d sigma < 0
    pub unstable: Option<(f64, f64)>,
    /// gamma_dot < 0
    pub no_flow: Option<(f64, f64)>,
    /// unstable or no flow: the model's jammed interval (paper: "the jammed state has to be
    /// identified with the unstable region")
    pub jammed: Option<(f64, f64)>,
    /// metastable part of the lower branch: gamma_dot >= lowest flowing rate of the upper branch
    pub metastable_lower: Option<(f64, f64)>,
    /// metastable part of the upper branch: gamma_dot <= highest rate of the lower branch
    pub metastable_upper: Option<(f64, f64)>,
    /// the rate at which a decreasing sweep leaves the upper branch (gamma_dot_sigma of the
    /// paper): the upper branch's lowest flowing rate; 0 above phi_sigma; `None` without hysteresis
    pub gamma_dot_drop: Option<f64>,
    /// the rate at which an increasing sweep leaves the lower branch; `None` without lower branch
    /// or without hysteresis
    pub gamma_dot_rise: Option<f64>,
}

impl FlowCurve {
    pub fn new(coefficients: Coefficients) -> Self {
        let unstable = coefficients.unstable_interval();
        let no_flow = coefficients.no_flow_interval();
        let jammed = match (unstable, no_flow) {
            (None, None) => None,
            (Some(u), None) => Some(u),
            (None, Some(n)) => Some(n),
            (Some(u), Some(n)) => Some((u.0.min(n.0), u.1.max(n.1))),
        };
        let mut curve = Self {
            coefficients,
            unstable,
            no_flow,
            jammed,
            metastable_lower: None,
            metastable_upper: None,
            gamma_dot_drop: None,
            gamma_dot_rise: None,
        };
        // two stable branches exist when the jammed interval starts above sigma = 0
        if let Some((lower_end, upper_start)) = jammed.filter(|j| j.0 > 0.0) {
            let gd = |s| coefficients.gamma_dot(s);
            let rise = gd(lower_end); // top of the lower branch (> 0: it lies below x1)
                                      // bottom of the flowing upper branch: exactly 0 where it starts at a yield stress
                                      // (gamma_dot there is a rounding-level residual)
            let drop = if no_flow.is_some() {
                0.0
            } else {
                gd(upper_start)
            };
            curve.gamma_dot_rise = Some(rise);
            curve.gamma_dot_drop = Some(drop);
            curve.metastable_lower = Some(match curve.sigma_on_branch(drop, Branch::Lower) {
                Some(s) if drop > 0.0 => (s, lower_end),
                _ => (0.0, lower_end),
            });
            curve.metastable_upper = curve
                .sigma_on_branch(rise, Branch::Upper)
                .map(|s| (upper_start, s));
        }
        curve
    }

    /// The stress interval of a branch (upper end `f64::INFINITY`), `None` if absent.
    pub fn branch_interval(&self, branch: Branch) -> Option<(f64, f64)> {
        match (branch, self.jammed) {
            (Branch::Single, None) => Some((0.0, f64::INFINITY)),
            (Branch::Lower, Some(j)) if j.0 > 0.0 => Some((0.0, j.0)),
            (Branch::Upper, Some(j)) => Some((j.1, f64::INFINITY)),
            _ => None,
        }
    }

    /// The branches that exist, lowest stress first.
    pub fn branches(&self) -> Vec<Branch> {
        [Branch::Single, Branch::Lower, Branch::Upper]
            .into_iter()
            .filter(|b| self.branch_interval(*b).is_some())
            .collect()
    }

    /// The stress on a stable branch at which the rate is gamma_dot (> 0), by bisection in
    /// x = sigma^(1/2), where gamma_dot increases monotonically on the branch. `None` if the
    /// branch does not reach that rate.
    pub fn sigma_on_branch(&self, gamma_dot: f64, branch: Branch) -> Option<f64> {
        let (lo, hi) = self.branch_interval(branch)?;
        let co = self.coefficients;
        let f = |x: f64| co.gamma_dot(x * x) - gamma_dot;
        let mut x_lo = lo.sqrt();
        let mut x_hi = if hi.is_finite() {
            hi.sqrt()
        } else {
            // grow an upper bracket: gamma_dot ~ c sigma^2 eventually
            let mut x = (x_lo * 2.0).max((gamma_dot / co.c).powf(0.25)).max(1e-300);
            while f(x) < 0.0 {
                x *= 2.0;
                if !x.is_finite() {
                    return None;
                }
            }
            x
        };
        if !(gamma_dot > 0.0) || f(x_lo) > 0.0 || f(x_hi) < 0.0 {
            return None;
        }
        // bisection to adjacent floats (at most ~1100 halvings of an f64 interval)
        for _ in 0..2000 {
            let mid = 0.5 * (x_lo + x_hi);
            if mid <= x_lo || mid >= x_hi {
                break;
            }
            if f(mid) < 0.0 {
                x_lo = mid;
            } else {
                x_hi = mid;
            }
        }
        Some(0.5 * (x_lo + x_hi)).map(|x| x * x)
    }

    /// Classify a stress sigma > 0 on this flow curve. Boundaries belong to the stable side.
    pub fn classify(&self, sigma: f64) -> Regime {
        let inside = |iv: Option<(f64, f64)>| iv.is_some_and(|(lo, hi)| sigma > lo && sigma < hi);
        if inside(self.no_flow) {
            return Regime::NoFlow;
        }
        if inside(self.unstable) {
            return Regime::Unstable;
        }
        if self.jammed.is_none() {
            return Regime::Stable(Branch::Single);
        }
        let branch = if self
            .branch_interval(Branch::Lower)
            .is_some_and(|(_, hi)| sigma <= hi)
        {
            Branch::Lower
        } else {
            Branch::Upper
        };
        let meta = match branch {
            Branch::Lower => self.metastable_lower,
            _ => self.metastable_upper,
        };
        if meta.is_some_and(|(lo, hi)| sigma >= lo && sigma <= hi) {
            Regime::Metastable(branch)
        } else {
            Regime::Stable(branch)
        }
    }

    /// The stress jump of an ideal sweep: max over gamma_dot of sigma_down - sigma_up, where the
    /// decreasing sweep is on the upper branch and the increasing one on the lower branch
    /// (SPEC 7). Zero without two branches. Evaluated on a dense grid of rates in the
    /// hysteresis window refined by golden-section search.
    pub fn stress_jump(&self) -> f64 {
        let (Some(drop), Some(rise)) = (self.gamma_dot_drop, self.gamma_dot_rise) else {
            return 0.0;
        };
        let gap = |gd: f64| match (
            self.sigma_on_branch(gd, Branch::Upper),
            self.sigma_on_branch(gd, Branch::Lower),
        ) {
            (Some(u), Some(l)) => u - l,
            _ => f64::NEG_INFINITY,
        };
        let lo = drop.max(rise * 1e-12);
        let n = 400;
        let grid: Vec<f64> = (0..=n)
            .map(|i| lo + (rise - lo) * i as f64 / n as f64)
            .collect();
        let (i_best, _) = grid.iter().enumerate().map(|(i, g)| (i, gap(*g))).fold(
            (0, f64::NEG_INFINITY),
            |acc, x| if x.1 > acc.1 { x } else { acc },
        );
        let (mut left, mut right) = (grid[i_best.saturating_sub(1)], grid[(i_best + 1).min(n)]);
        let golden = 0.5 * (5f64.sqrt() - 1.0);
        for _ in 0..100 {
            let m1 = right - golden * (right - left);
            let m2 = left + golden * (right - left);
            if gap(m1) < gap(m2) {
                left = m1;
            } else {
                right = m2;
            }
        }
        gap(0.5 * (left + right)).max(gap(grid[i_best])).max(0.0)
    }
}

/// One measured point of an ideal strain-controlled sweep.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct SweepPoint {
    pub gamma_dot: f64,
    pub sigma: f64,
    pub branch: Branch,
}

/// The ideal (noise-free) strain-controlled protocol of SPEC 3 on eq. (1): a decreasing sweep
/// that starts on the upper (or single) branch and stays there while it flows, then an
/// increasing sweep that starts from the state the decreasing one ended in. Rates must be > 0.
pub fn ideal_sweep(
    curve: &FlowCurve,
    rates_down: &[f64],
    rates_up: &[f64],
) -> (Vec<SweepPoint>, Vec<SweepPoint>) {
    let start = if curve.jammed.is_some() {
        Branch::Upper
    } else {
        Branch::Single
    };
    let mut branch = start;
    let visit = |rates: &[f64], branch: &mut Branch| -> Vec<SweepPoint> {
        rates
            .iter()
            .filter_map(|&gd| {
                let sigma = curve.sigma_on_branch(gd, *branch).or_else(|| {
                    // the current branch ends: jump to the other stable branch at the same rate
                    let other = if *branch == Branch::Upper {
                        Branch::Lower
                    } else {
                        Branch::Upper
                    };
                    let s = curve.sigma_on_branch(gd, other)?;
                    *branch = other;
                    Some(s)
                })?;
                Some(SweepPoint {
                    gamma_dot: gd,
                    sigma,
                    branch: *branch,
                })
            })
            .collect()
    };
    let down = visit(rates_down, &mut branch);
    let up = visit(rates_up, &mut branch);
    (down, up)
}

/// `n` log-spaced values from `lo` to `hi` (inclusive, both > 0).
pub fn log_space(lo: f64, hi: f64, n: usize) -> Vec<f64> {
    if n < 2 {
        return vec![lo];
    }
    let (l0, l1) = (lo.ln(), hi.ln());
    (0..n)
        .map(|i| (l0 + (l1 - l0) * i as f64 / (n - 1) as f64).exp())
        .collect()
}
