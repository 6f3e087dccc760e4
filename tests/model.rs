//! The phenomenological model (eq. 1): closed forms against independent numerics, the flow-curve
//! classification, the phase diagram (insta snapshots) and the `fricjam model` commands.

mod common;

use fricjam::cli::model_cmd::{self, CriticalArgs, FigureArgs, ModelArgs, ModelCommand, YieldArgs};
use fricjam::model::{
    self, critical_point, ideal_sweep, log_space, phi_sigma_from, Branch, Coefficients,
    ModelParams, Regime, PHI_RCP,
};
use proptest::prelude::*;

/// Root of a monotone increasing function on [lo, hi] by bisection to adjacent floats: an
/// independent check that shares nothing with the closed forms or the cubic solver.
fn bisect(f: impl Fn(f64) -> f64, mut lo: f64, mut hi: f64) -> f64 {
    assert!(f(lo) < 0.0 && f(hi) > 0.0, "no bracket");
    loop {
        let mid = 0.5 * (lo + hi);
        if mid <= lo || mid >= hi {
            return mid;
        }
        if f(mid) < 0.0 {
            lo = mid
        } else {
            hi = mid
        }
    }
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs()
}

// closed forms vs numerics: 1e-12 relative (SPEC/issue gate); the problems are well conditioned,
// so the only error is a few ulp of rounding in powf/cbrt and in the bisection's last step
const CLOSED_FORM_TOL: f64 = 1e-12;

fn check_critical_point(a: f64, c: f64) {
    let cp = critical_point(a, c).unwrap();
    // independent: gamma_dot'' = 2c - a / (4 sigma^3/2) is increasing in sigma, its zero is sigma_c
    let d2 = |s: f64| 2.0 * c - 0.25 * a / (s * s.sqrt());
    let s_star = bisect(d2, cp.sigma_c * 1e-3, cp.sigma_c * 1e3);
    assert!(
        rel(s_star, cp.sigma_c) < CLOSED_FORM_TOL,
        "sigma_c {s_star} vs {}",
        cp.sigma_c
    );
    // gamma_dot' = 0 there fixes b
    let b_star = 0.5 * a / s_star.sqrt() + 2.0 * c * s_star;
    assert!(
        rel(b_star, cp.b_c) < CLOSED_FORM_TOL,
        "b_c {b_star} vs {}",
        cp.b_c
    );
    let co = Coefficients::new(a, cp.b_c, c).unwrap();
    assert!(rel(co.gamma_dot(s_star), cp.gamma_dot_c) < CLOSED_FORM_TOL);
    // vertical inflection point at the closed forms: both derivatives vanish relative to the
    // size of their terms (a / 2 sqrt(sigma) ~ b for the first, 2c for the second)
    let d1 = co.d_gamma_dot(cp.sigma_c) / cp.b_c;
    let d2c = co.d2_gamma_dot(cp.sigma_c) / (2.0 * c);
    assert!(
        d1.abs() < CLOSED_FORM_TOL && d2c.abs() < CLOSED_FORM_TOL,
        "{d1} {d2c}"
    );
}

#[test]
fn critical_point_is_a_vertical_inflection_point() {
    for (a, c) in [(0.06376, 100.0), (1.0, 1.0), (3e-4, 2.5e3), (42.0, 0.01)] {
        check_critical_point(a, c);
    }
}

#[test]
fn critical_point_separates_monotonic_from_unstable() {
    let (a, c) = (0.06, 100.0);
    let b_c = critical_point(a, c).unwrap().b_c;
    // just below b_c the curve is monotonic, just above it has an unstable interval
    assert!(Coefficients::new(a, b_c * (1.0 - 1e-6), c)
        .unwrap()
        .unstable_interval()
        .is_none());
    let (lo, hi) = Coefficients::new(a, b_c * (1.0 + 1e-6), c)
        .unwrap()
        .unstable_interval()
        .unwrap();
    let sc = critical_point(a, c).unwrap().sigma_c;
    assert!(lo < sc && sc < hi);
}

#[test]
fn phi_sigma_relation_and_paper_numbers() {
    let p = common::paper_like();
    let (pc, ps) = (p.phi_c(), p.phi_sigma());
    // a(phi_c) = sqrt(2) a(phi_sigma) (paper)
    assert!(rel(p.a(pc), 2f64.sqrt() * p.a(ps)) < CLOSED_FORM_TOL);
    // the fixed phi_c round-trips through b = b_c(phi_c)
    assert!((pc - 0.79375).abs() < 1e-14, "{pc}"); // a few ulp of 0.8 through powf and sqrt
    assert!(pc < ps && ps < p.phi_eta);
    // SPEC 7: the paper's phi_c range and phi_eta imply 0.7967-0.7988, not 0.8003
    assert!((phi_sigma_from(0.819, 0.7925) - 0.796717).abs() < 1e-6); // 6 printed digits
    assert!((phi_sigma_from(0.819, 0.795) - 0.798818).abs() < 1e-6);
    assert!(phi_sigma_from(0.819, 0.795) < 0.8003 - 1e-3);
}

#[test]
fn yield_formula_through_double_root() {
    let p = common::paper_like();
    let ps = p.phi_sigma();
    let co = p.at(ps);
    let s_y = p.sigma_yield_at_onset();
    // equal to b / (3c), the double root of c x^3 - b x + a in x^2
    assert!(rel(s_y, p.b / (3.0 * p.c)) < CLOSED_FORM_TOL);
    // gamma_dot = 0 and d gamma_dot / d sigma = 0 there: evaluations, so rounding level
    // relative to the size of the terms (gamma_dot_scale, and b for the derivative)
    assert!((co.gamma_dot(s_y) / co.gamma_dot_scale(s_y)).abs() < CLOSED_FORM_TOL);
    assert!((co.d_gamma_dot(s_y) / p.b).abs() < CLOSED_FORM_TOL);
    // the root finder at a double root: a perturbation eps of a moves the roots by ~sqrt(eps),
    // so it agrees with the closed form only to ~1e-8; 1e-7 leaves a factor for the conditioning
    let numeric = co.yield_stress().expect("yield stress exists at phi_sigma");
    assert!(rel(numeric, s_y) < 1e-7, "{numeric} vs {s_y}");
    // below phi_sigma there is none, above it the larger root is above the onset value
    assert!(p.at(ps - 1e-6).yield_stress().is_none());
    let above = p.at(ps + 1e-4).yield_stress().unwrap();
    assert!(above > s_y);
    assert!(
        p.at(ps + 1e-4).gamma_dot(above).abs() < 1e-12 * p.at(ps + 1e-4).gamma_dot_scale(above)
    );
}

#[test]
fn yield_above_phi_sigma_is_larger_root_not_onset_formula() {
    let p = common::paper_like();
    let co = p.at(0.81);
    let y = co.yield_stress().unwrap();
    let onset_formula = (co.a / (2.0 * co.c)).powf(2.0 / 3.0);
    // SPEC 7: the onset formula does not hold away from phi_sigma (differs by > 10 % here)
    assert!(rel(onset_formula, y) > 0.1);
    // y is a root, and gamma_dot > 0 just above it (it is the upper edge of no flow)
    assert!(co.gamma_dot(y).abs() < CLOSED_FORM_TOL * co.gamma_dot_scale(y));
    assert!(co.gamma_dot(y * (1.0 + 1e-6)) > 0.0 && co.gamma_dot(y * (1.0 - 1e-6)) < 0.0);
}

#[test]
fn frictionless_limit() {
    let p = ModelParams::frictionless(100.0, 100.0, PHI_RCP).unwrap();
    assert_eq!(p.phi_c(), PHI_RCP);
    assert_eq!(p.phi_sigma(), PHI_RCP);
    assert!(p.at(PHI_RCP - 1e-3).yield_stress().is_none());
    let co = p.at(0.86);
    let y = co.yield_stress().unwrap();
    // (-a/c)^(2/3): a simple root, rounding level
    assert!(rel(y, (-co.a / co.c).powf(2.0 / 3.0)) < CLOSED_FORM_TOL);
    assert!(co.gamma_dot(y).abs() < CLOSED_FORM_TOL * co.gamma_dot_scale(y));
    // no metastability for b = 0, and monotonic flow below phi_rcp
    let fc = co.flow_curve();
    assert!(fc.metastable_lower.is_none() && fc.metastable_upper.is_none());
    assert_eq!(fc.jammed, Some((0.0, y)));
    assert!(p.at(0.84).flow_curve().jammed.is_none());
}

#[test]
fn classification_between_phi_c_and_phi_sigma() {
    let p = common::paper_like();
    let phi = 0.5 * (p.phi_c() + p.phi_sigma());
    let fc = p.at(phi).flow_curve();
    let co = fc.coefficients;
    let (u_lo, u_hi) = fc.unstable.unwrap();
    assert!(fc.no_flow.is_none());
    assert_eq!(fc.jammed, Some((u_lo, u_hi)));
    // turning points: d gamma_dot / d sigma = 0 (term size ~ b)
    assert!((co.d_gamma_dot(u_lo) / p.b).abs() < CLOSED_FORM_TOL);
    assert!((co.d_gamma_dot(u_hi) / p.b).abs() < CLOSED_FORM_TOL);
    let (m_lo, m_lo_end) = fc.metastable_lower.unwrap();
    let (m_up_start, m_hi) = fc.metastable_upper.unwrap();
    assert_eq!((m_lo_end, m_up_start), (u_lo, u_hi));
    // metastable ends: the rate of the other branch's turning point; bisection to adjacent
    // floats of x = sigma^1/2 leaves ~1e-15 relative in the rate
    let drop = fc.gamma_dot_drop.unwrap();
    let rise = fc.gamma_dot_rise.unwrap();
    assert!(rel(co.gamma_dot(m_lo), drop) < 1e-12 && rel(co.gamma_dot(m_hi), rise) < 1e-12);
    assert!(drop < rise);
    let mid = |a: f64, b: f64| 0.5 * (a + b);
    assert_eq!(fc.classify(0.5 * m_lo), Regime::Stable(Branch::Lower));
    assert_eq!(
        fc.classify(mid(m_lo, u_lo)),
        Regime::Metastable(Branch::Lower)
    );
    assert_eq!(fc.classify(mid(u_lo, u_hi)), Regime::Unstable);
    assert_eq!(
        fc.classify(mid(u_hi, m_hi)),
        Regime::Metastable(Branch::Upper)
    );
    assert_eq!(fc.classify(2.0 * m_hi), Regime::Stable(Branch::Upper));
    assert_eq!(
        p.at(p.phi_c() - 1e-3).flow_curve().classify(1e-3),
        Regime::Stable(Branch::Single)
    );
}

#[test]
fn classification_above_phi_sigma_and_phi_eta() {
    let p = common::paper_like();
    let fc = p.at(0.81).flow_curve();
    let (n_lo, n_hi) = fc.no_flow.unwrap();
    let (u_lo, _) = fc.unstable.unwrap();
    // jammed from the start of the unstable branch up to the yield stress
    assert_eq!(fc.jammed, Some((u_lo, n_hi)));
    assert!(u_lo < n_lo);
    assert_eq!(fc.classify(0.5 * (n_lo + n_hi)), Regime::NoFlow);
    assert_eq!(fc.classify(0.5 * (u_lo + n_lo)), Regime::Unstable);
    // the whole inertial branch is metastable: the upper branch flows down to gamma_dot = 0
    assert_eq!(fc.gamma_dot_drop, Some(0.0));
    assert_eq!(fc.metastable_lower, Some((0.0, u_lo)));
    assert_eq!(fc.classify(1e-3 * u_lo), Regime::Metastable(Branch::Lower));
    // above phi_eta: no inertial branch at all
    let fe = p.at(0.825).flow_curve();
    assert_eq!(fe.jammed.map(|j| j.0), Some(0.0));
    assert_eq!(fe.branches(), vec![Branch::Upper]);
    assert!(fe.metastable_lower.is_none() && fe.metastable_upper.is_none());
}

#[test]
fn ideal_sweep_shows_hysteresis_between_phi_c_and_phi_sigma() {
    let p = common::paper_like();
    let fc = p.at(0.796).flow_curve();
    let rates = log_space(1e-1, 1e-6, 101);
    let up: Vec<f64> = rates.iter().rev().cloned().collect();
    let (down, upsweep) = ideal_sweep(&fc, &rates, &up);
    let drop = fc.gamma_dot_drop.unwrap();
    for pt in &down {
        let expected = if pt.gamma_dot >= drop {
            Branch::Upper
        } else {
            Branch::Lower
        };
        assert_eq!(pt.branch, expected, "down at {}", pt.gamma_dot);
    }
    let rise = fc.gamma_dot_rise.unwrap();
    for pt in &upsweep {
        let expected = if pt.gamma_dot <= rise {
            Branch::Lower
        } else {
            Branch::Upper
        };
        assert_eq!(pt.branch, expected, "up at {}", pt.gamma_dot);
    }
    // the model's jump is real and of the size of the metastable window
    assert!(fc.stress_jump() > 0.1 * fc.jammed.unwrap().1);
    // below phi_c there is no loop
    assert_eq!(p.at(0.79).flow_curve().stress_jump(), 0.0);
}

#[test]
fn bad_parameters_are_errors_naming_the_parameter() {
    let e = critical_point(1.0, -1.0).unwrap_err();
    assert_eq!(e.name, "c");
    assert!(
        e.to_string().contains("c = -1") && e.to_string().contains("> 0"),
        "{e}"
    );
    assert_eq!(critical_point(0.0, 1.0).unwrap_err().name, "a");
    assert_eq!(critical_point(f64::NAN, 1.0).unwrap_err().name, "a");
    assert_eq!(
        ModelParams::frictional(100.0, 100.0, 1.5, 0.79)
            .unwrap_err()
            .name,
        "phi_eta"
    );
    assert_eq!(
        ModelParams::frictional(100.0, 100.0, 0.819, -0.1)
            .unwrap_err()
            .name,
        "phi_c"
    );
    assert_eq!(
        ModelParams::frictional(100.0, 100.0, 0.819, 0.83)
            .unwrap_err()
            .name,
        "phi_c"
    );
    assert_eq!(
        ModelParams::frictional(-1.0, 100.0, 0.819, 0.79)
            .unwrap_err()
            .name,
        "a0"
    );
    assert_eq!(Coefficients::new(1.0, -0.5, 1.0).unwrap_err().name, "b");
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 256, .. ProptestConfig::default() })]

    /// Closed forms over random positive a, c (eight decades each).
    #[test]
    fn critical_point_closed_forms(log_a in -4.0f64..4.0, log_c in -4.0f64..4.0) {
        check_critical_point(10f64.powf(log_a), 10f64.powf(log_c));
    }

    /// Onset of the yield stress at a = a_sigma = a_c / sqrt(2) for random b, c; and the
    /// intervals agree with the signs of gamma_dot and its derivative on a sample.
    #[test]
    fn yield_onset_and_interval_signs(log_b in -3.0f64..3.0, log_c in -3.0f64..3.0, frac in 0.0f64..1.5) {
        let (b, c) = (10f64.powf(log_b), 10f64.powf(log_c));
        let a_c = Coefficients::new(1.0, b, c).unwrap().a_critical();
        let a_sigma = a_c / 2f64.sqrt();
        let co = Coefficients::new(a_sigma, b, c).unwrap();
        prop_assert!((co.a_yield_onset() - a_sigma).abs() < 1e-13 * a_sigma); // two formulas, few ulp
        // 1e-6 relative away from the onset is far beyond rounding: the answer is unambiguous
        prop_assert!(Coefficients::new(a_sigma * (1.0 + 1e-6), b, c).unwrap().yield_stress().is_none());
        prop_assert!(Coefficients::new(a_sigma * (1.0 - 1e-6), b, c).unwrap().yield_stress().is_some());
        let co = Coefficients::new(frac * a_c, b, c).unwrap();
        let fc = co.flow_curve();
        let s_max = 4.0 * b / c; // beyond every root: gamma_dot' > 0 for sigma > b / (2c)
        for s in log_space(s_max * 1e-9, s_max, 300) {
            let inside = |iv: Option<(f64, f64)>, tol: f64| iv.is_some_and(|(l, h)| s > l * (1.0 + tol) && s < h * (1.0 - tol));
            let outside = |iv: Option<(f64, f64)>, tol: f64| iv.is_none_or(|(l, h)| s < l * (1.0 - tol) || s > h * (1.0 + tol));
            // 1e-9 relative margin keeps samples off the interval ends, where the sign is rounding
            if inside(fc.no_flow, 1e-9) { prop_assert!(co.gamma_dot(s) < 0.0); }
            if outside(fc.no_flow, 1e-9) { prop_assert!(co.gamma_dot(s) > 0.0); }
            if inside(fc.unstable, 1e-9) { prop_assert!(co.d_gamma_dot(s) < 0.0); }
            if outside(fc.unstable, 1e-9) { prop_assert!(co.d_gamma_dot(s) > 0.0); }
        }
    }
}

/// Round to `digits` significant digits for platform-stable snapshots (powf/cbrt may differ by
/// an ulp between libms; 6 digits are far above that).
fn sig(v: Option<f64>, digits: usize) -> String {
    match v {
        None => "-".into(),
        Some(0.0) => "0".into(),
        Some(x) => format!("{:.*e}", digits - 1, x),
    }
}

fn table(params: &ModelParams, phis: &[f64]) -> String {
    let mut s =
        String::from("phi       jammed_lower jammed_upper metastable_lower metastable_upper\n");
    for r in model::phase_diagram(params, phis) {
        s.push_str(&format!(
            "{:.6}  {:>12} {:>12} {:>16} {:>16}\n",
            r.phi,
            sig(r.jammed_lower, 6),
            sig(r.jammed_upper, 6),
            sig(r.metastable_lower, 6),
            sig(r.metastable_upper, 6)
        ));
    }
    s
}

#[test]
fn phase_diagram_snapshot_frictional() {
    let p = common::paper_like();
    let mut phis: Vec<f64> = (0..=18).map(|i| 0.785 + 0.0025 * i as f64).collect();
    phis.extend([p.phi_c() + 1e-4, p.phi_sigma(), p.phi_eta]);
    phis.sort_by(|a, b| a.total_cmp(b));
    insta::assert_snapshot!(table(&p, &phis));
}

#[test]
fn phase_diagram_snapshot_frictionless() {
    let p = ModelParams::frictionless(100.0, 100.0, PHI_RCP).unwrap();
    let phis: Vec<f64> = (0..=10).map(|i| 0.83 + 0.005 * i as f64).collect();
    insta::assert_snapshot!(table(&p, &phis));
}

#[test]
fn phase_diagram_kink_at_phi_sigma() {
    let p = common::paper_like();
    let ps = p.phi_sigma();
    let h = 1e-5;
    let rows = model::phase_diagram(&p, &[ps - 2.0 * h, ps - h, ps + h, ps + 2.0 * h]);
    let up: Vec<f64> = rows.iter().map(|r| r.jammed_upper.unwrap()).collect();
    let (left, right) = ((up[1] - up[0]) / h, (up[3] - up[2]) / h);
    // the yield-stress side is much steeper (it starts with infinite slope at the double root)
    assert!(right > 5.0 * left.abs(), "slopes {left} {right}");
    // the red curve is continuous through the kink: the unstable edge equals the yield stress
    // at phi_sigma (both are the double root; ~sqrt(eps) there, see yield test)
    let at = model::phase_diagram(&p, &[ps])[0];
    assert!(rel(at.jammed_upper.unwrap(), p.sigma_yield_at_onset()) < 1e-7);
}

fn run_model(cmd: ModelCommand) -> Result<String, String> {
    let mut out = Vec::new();
    model_cmd::execute(ModelArgs { command: cmd }, &mut out)?;
    Ok(String::from_utf8(out).unwrap())
}

#[test]
fn cli_critical_json() {
    let text = run_model(ModelCommand::Critical(CriticalArgs {
        a: 0.06,
        c: 100.0,
        json: true,
    }))
    .unwrap();
    let v: serde_json::Value = serde_json::from_str(&text).unwrap();
    let cp = critical_point(0.06, 100.0).unwrap();
    // JSON round-trips f64 exactly
    assert_eq!(v["b_c"].as_f64(), Some(cp.b_c));
    assert_eq!(v["sigma_c"].as_f64(), Some(cp.sigma_c));
    assert_eq!(v["gamma_dot_c"].as_f64(), Some(cp.gamma_dot_c));
    assert_eq!(v.as_object().unwrap().len(), 3);
}

#[test]
fn cli_yield_json() {
    let args = YieldArgs {
        a0: 100.0,
        c: 100.0,
        phi_eta: 0.819,
        phi_c: 0.79375,
        phi: None,
        json: true,
    };
    let v: serde_json::Value =
        serde_json::from_str(&run_model(ModelCommand::Yield(args)).unwrap()).unwrap();
    let p = common::paper_like();
    assert_eq!(v["phi_sigma"].as_f64(), Some(p.phi_sigma()));
    assert_eq!(v["sigma_yield"].as_f64(), Some(p.sigma_yield_at_onset()));
    assert_eq!(v.as_object().unwrap().len(), 2);
}

#[test]
fn cli_bad_input_names_the_flag() {
    let e = run_model(ModelCommand::Critical(CriticalArgs {
        a: 1.0,
        c: -2.0,
        json: false,
    }))
    .unwrap_err();
    assert!(e.starts_with("--c = -2") && e.contains("> 0"), "{e}");
    let e = run_model(ModelCommand::Critical(CriticalArgs {
        a: 0.0,
        c: 1.0,
        json: false,
    }))
    .unwrap_err();
    assert!(e.starts_with("--a = 0") && e.contains("> 0"), "{e}");
    let args = YieldArgs {
        a0: 100.0,
        c: 100.0,
        phi_eta: 1.3,
        phi_c: 0.79,
        phi: None,
        json: true,
    };
    let e = run_model(ModelCommand::Yield(args)).unwrap_err();
    assert!(
        e.starts_with("--phi-eta = 1.3") && e.contains("(0, 1)"),
        "{e}"
    );
    let args = YieldArgs {
        a0: 100.0,
        c: 100.0,
        phi_eta: 0.819,
        phi_c: 0.79,
        phi: Some(0.0),
        json: true,
    };
    let e = run_model(ModelCommand::Yield(args)).unwrap_err();
    assert!(e.starts_with("--phi = 0") && e.contains("(0, 1)"), "{e}");
}

#[test]
fn cli_binary_exit_codes() {
    let bin = env!("CARGO_BIN_EXE_fricjam");
    let out = std::process::Command::new(bin)
        .args(["model", "critical", "--a", "1", "--c", "-1"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("--c = -1"));
    let out = std::process::Command::new(bin)
        .args(["model", "critical", "--a", "1", "--c", "1", "--json"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(0));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert!((v["b_c"].as_f64().unwrap() - 1.5).abs() < 1e-15); // (3/2) 1^(2/3) 1^(1/3)
}

#[test]
fn cli_figures_write_csv_png_svg() {
    let dir = tempfile::tempdir().unwrap();
    let fig = FigureArgs {
        a0: 100.0,
        c: 100.0,
        phi_eta: 0.819,
        phi_c: 0.79375,
        phi_rcp: PHI_RCP,
        out: dir.path().into(),
    };
    run_model(ModelCommand::FlowCurves(fig.clone())).unwrap();
    run_model(ModelCommand::PhaseDiagram(fig.clone())).unwrap();
    for stem in ["fig2_model_flow_curves", "fig5_model_phase_diagram"] {
        for ext in ["csv", "png", "svg"] {
            let p = dir.path().join(format!("{stem}.{ext}"));
            assert!(
                std::fs::metadata(&p)
                    .map(|m| m.len() > 500)
                    .unwrap_or(false),
                "{}",
                p.display()
            );
        }
    }
    let csv = std::fs::read_to_string(dir.path().join("fig5_model_phase_diagram.csv")).unwrap();
    assert!(
        csv.starts_with("panel,phi,jammed_lower,jammed_upper,metastable_lower,metastable_upper\n")
    );
    let bad = FigureArgs { c: -1.0, ..fig };
    assert!(run_model(ModelCommand::FlowCurves(bad))
        .unwrap_err()
        .starts_with("--c = -1"));
}
