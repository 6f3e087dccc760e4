//! Analytic two-disk collisions: the engine against the closed forms of SPEC sections 2 and 7.
//!
//! Equal unit masses: m_eff = 1/2, so delta(t) = v0 e^-t sin t and F_n = v0 e^-t cos t; the
//! contact lasts pi and e_n = exp(-pi). Tangential (sticking) motion has 1/m_t = 6 for any
//! diameters (a^2/I = 2 for a uniform disk of mass 1), x'' = -6 x - 6 x'.

use fricjam::collide::{collide, CollisionSetup};
use fricjam::contact::ContactLaw;
use std::f64::consts::PI;

// the collision's eight numbers, in the order the tests state them
#[allow(clippy::too_many_arguments)]
fn setup(d1: f64, d2: f64, vn: f64, vt: f64, w1: f64, w2: f64, mu: f64, dt: f64) -> CollisionSetup {
    CollisionSetup {
        d1,
        d2,
        vn,
        vt,
        omega1: w1,
        omega2: w2,
        law: ContactLaw { mu, ..ContactLaw::default() },
        dt,
    }
}

const DTS: [f64; 6] = [0.05, 0.025, 0.0125, 0.00625, 0.003125, 0.0015625];

#[test]
fn head_on_contact_time_converges_as_dt_squared() {
    let err: Vec<f64> = DTS
        .iter()
        .map(|&dt| collide(&setup(1.0, 1.0, 1e-3, 0.0, 0.0, 0.0, 2.0, dt)).unwrap().contact_time - PI)
        .collect();
    for w in err.windows(2) {
        // halving dt must divide an O(dt^2) error by 4; 3.5..4.5 leaves room for the O(dt^3) term
        let ratio = w[0] / w[1];
        assert!((3.5..4.5).contains(&ratio), "errors {err:?}");
    }
}

#[test]
fn head_on_restitution_converges_as_dt() {
    let target = (-PI).exp();
    for &dt in &DTS {
        let r = collide(&setup(1.0, 1.0, 1e-3, 0.0, 0.0, 0.0, 2.0, dt)).unwrap();
        let rel = (r.e_n / target - 1.0).abs();
        // O(dt): the damping force jumps at contact start and end, and a step that straddles
        // a jump misplaces up to gamma/m_eff dt = 2 dt of relative impulse; 3 dt bounds all
        // six step sizes (measured 1.5 dt .. 2.5 dt, depending on where the end falls)
        assert!(rel < 3.0 * dt, "dt {dt}: e_n {} vs {target}", r.e_n);
        assert!(r.e_t.is_none());
    }
    // SPEC 7 quotes -7.4 %, -4.5 %, -3.1 % at 0.05, 0.025, 0.0125: the same numbers to 0.1 %
    for (dt, quoted) in [(0.05, -0.074), (0.025, -0.045), (0.0125, -0.031)] {
        let r = collide(&setup(1.0, 1.0, 1e-3, 0.0, 0.0, 0.0, 2.0, dt)).unwrap();
        assert!((r.e_n / target - 1.0 - quoted).abs() < 1e-3, "dt {dt}: {}", r.e_n / target - 1.0);
    }
}

#[test]
fn unequal_disks_keep_the_equal_mass_normal_law() {
    // masses are 1 whatever the diameter, so m_eff = 1/2 and the normal motion is unchanged
    let r = collide(&setup(0.7, 1.0, 1e-3, 0.0, 0.0, 0.0, 2.0, 0.003125)).unwrap();
    // O(dt^2) error of the contact time at this dt is 1.2e-5 (see the convergence test)
    assert!((r.contact_time - PI).abs() < 2e-5);
    assert!((r.e_n / (-PI).exp() - 1.0).abs() < 3.0 * 0.003125);
    // momentum exchange along x only, total momentum conserved to round-off
    assert!((r.v1[0] + r.v2[0] - 1e-3).abs() < 1e-15);
}

/// Closed form of a contact that slides throughout: J_t = mu integral |F_n| dt (SPEC 7).
fn sliding_impulse(mu: f64, v0: f64) -> f64 {
    mu * v0 * (1.0 + 2.0 * (-PI / 2.0).exp() - (-PI).exp()) / 2.0
}

/// Outgoing state of a sliding collision: v1, v2, omega1, omega2 (fixed normal -x from 2 to 1).
fn sliding_closed_form(d1: f64, d2: f64, v0: f64, vt: f64, w1: f64, w2: f64, mu: f64) -> ([f64; 2], [f64; 2], f64, f64) {
    let jn = v0 * (1.0 + (-PI).exp()) / 2.0;
    let jt = sliding_impulse(mu, v0);
    let (a1, a2) = (d1 / 2.0, d2 / 2.0);
    let (i1, i2) = (d1 * d1 / 8.0, d2 * d2 / 8.0);
    // n = (-1, 0); contact-point tangential velocity along y: g_y = vt + (a1 w1 + a2 w2)
    // (n x w e_z = (n_y w, -n_x w) = (0, w))
    let gy = vt + a1 * w1 + a2 * w2;
    let s = gy.signum();
    // friction on disk 1 is -s J_t e_y; torque on i is -a_i (n x F_t) = -a_i (n_x F_y) = a_i F_y
    let f1y = -s * jt;
    (
        [v0 - jn, vt + f1y],
        [jn, -f1y],
        w1 + a1 * f1y / i1,
        w2 + a2 * f1y / i2,
    )
}

#[test]
fn oblique_sliding_collision_matches_closed_form() {
    // v0 = 1e-5 and vt = 2e-4: the line of centres turns by ~ vt pi / d = 6e-4 rad, so the
    // fixed-normal closed form holds to ~1e-3; dt = 1e-3 keeps the O(dt) jump error at ~3e-3
    for (d1, d2, w1, w2) in [(1.0, 1.0, 0.0, 0.0), (0.7, 1.0, 1e-4, -2e-4), (1.0, 0.8, 3e-4, 0.0)] {
        let (v0, vt, mu) = (1e-5, 2e-4, 2.0);
        let r = collide(&setup(d1, d2, v0, vt, w1, w2, mu, 1e-3)).unwrap();
        let (v1, v2, o1, o2) = sliding_closed_form(d1, d2, v0, vt, w1, w2, mu);
        let jt = sliding_impulse(mu, v0);
        // tolerances: 5e-3 of the tangential impulse (turning 1e-3 + O(dt) 3e-3)
        let tol = 5e-3 * jt;
        assert!((r.v1[1] - v1[1]).abs() < tol, "{d1} {d2}: v1y {} vs {}", r.v1[1], v1[1]);
        assert!((r.v2[1] - v2[1]).abs() < tol, "v2y {} vs {}", r.v2[1], v2[1]);
        assert!((r.omega1 - o1).abs() < tol * 4.0 / d1, "omega1 {} vs {o1}", r.omega1);
        assert!((r.omega2 - o2).abs() < tol * 4.0 / d2, "omega2 {} vs {o2}", r.omega2);
        // normal: e_n within the O(dt) bound 3 dt
        assert!((r.v1[0] - v1[0]).abs() < 3e-3 * v0 + 1e-3 * v0, "v1x {} vs {}", r.v1[0], v1[0]);
        // the contact-point velocity closed form (e_t from the outgoing state above)
        let gy_in = vt + d1 / 2.0 * w1 + d2 / 2.0 * w2;
        let gy_out = v1[1] - v2[1] + d1 / 2.0 * o1 + d2 / 2.0 * o2;
        let et = r.e_t.unwrap();
        assert!((et - (-gy_out / gy_in)).abs() < 6.0 * tol / gy_in.abs(), "e_t {et} vs {}", -gy_out / gy_in);
    }
}

#[test]
fn sliding_impulse_is_1_316_mu_times_net_normal_impulse() {
    // SPEC 7: mu |F_n| includes the attractive phase, so J_t / (mu J_n) = 1.316, not 1
    let ratio = sliding_impulse(1.0, 1.0) / ((1.0 + (-PI).exp()) / 2.0);
    assert!((ratio - 1.3157).abs() < 1e-4);
    let (v0, vt, mu) = (1e-5, 2e-4, 2.0);
    let r = collide(&setup(1.0, 1.0, v0, vt, 0.0, 0.0, mu, 1e-3)).unwrap();
    let jt = vt - r.v1[1];
    let jn = v0 - r.v1[0];
    // O(dt) = 3e-3 and turning 1e-3 relative
    assert!((jt / (mu * jn) - ratio).abs() < 5e-3 * ratio, "{}", jt / (mu * jn));
}

/// Sticking tangential relaxation: x'' = -6 x - 6 x', x(0) = 0, x'(0) = g0.
fn sticking_velocity_ratio(t: f64) -> f64 {
    let (l1, l2) = (-3.0 + 3f64.sqrt(), -3.0 - 3f64.sqrt());
    (l1 * (l1 * t).exp() - l2 * (l2 * t).exp()) / (l1 - l2)
}

#[test]
fn sticking_contact_relaxes_as_overdamped_oscillator() {
    // mu = 1e6: pure sticking is impossible at finite mu (the cone closes as F_n -> 0, SPEC 7)
    for (d1, d2, w1, w2) in [(1.0, 1.0, 0.0, 0.0), (0.7, 1.0, 2e-4, 1e-4)] {
        let (v0, vt) = (1e-5, 1e-4);
        let r = collide(&setup(d1, d2, v0, vt, w1, w2, 1e6, 1e-3)).unwrap();
        let g_in = vt + d1 / 2.0 * w1 + d2 / 2.0 * w2;
        let et_expected = -sticking_velocity_ratio(r.contact_time);
        let et = r.e_t.unwrap();
        // e_t ~ 7e-3 is the small remainder of an overdamped decay: O(dt) error of the
        // tangential damping jump at contact start, 1e-3 dt x rate 6 -> absolute 1e-3
        assert!((et - et_expected).abs() < 1e-3, "{d1} {d2}: e_t {et} vs {et_expected}");
        // the tangential impulse follows: J_t = (g_in - g_out)/6 shared by both disks
        let jt = (g_in * (1.0 + et)) / 6.0;
        assert!((vt - r.v1[1] - jt).abs() < 1e-3 * g_in, "J_t {} vs {jt}", vt - r.v1[1]);
        // friction on disk 1 is -J e_y; spins change by a_i F_y / I_i = -4 J / d_i on both
        assert!((r.omega1 - w1 + 4.0 * jt / d1).abs() < 4e-3 * g_in / d1, "{} vs {}", r.omega1 - w1, -4.0 * jt / d1);
        assert!((r.omega2 - w2 + 4.0 * jt / d2).abs() < 4e-3 * g_in / d2);
    }
}

#[test]
fn frictionless_limit_leaves_tangential_motion_alone() {
    let (v0, vt) = (1e-3, 5e-4);
    let r = collide(&setup(1.0, 0.7, v0, vt, 1e-3, -2e-3, 0.0, 0.01)).unwrap();
    // no torque at all: the spins pass through bit for bit
    assert_eq!((r.omega1, r.omega2), (1e-3, -2e-3));
    // only the turning normal (angle <= vt pi / d = 1.6e-3 rad) gives the normal impulse
    // (<= v0) a y component
    assert!((r.v1[1] - vt).abs() < 1.6e-3 * v0);
    // momentum: round-off of ~300 steps on values ~5e-4 (5e-4 x 2e-16 x 300 x a few)
    assert!((r.v1[1] + r.v2[1] - vt).abs() < 1e-16);
    // the contact-point velocity is untouched: e_t = -1 exactly up to the normal's turn
    // (contact lasts pi with relative tangential speed 5e-4: the normal turns 1.6e-3 rad)
    assert!((r.e_t.unwrap() + 1.0).abs() < 1e-2);
}

#[test]
fn huge_mu_approaches_sticking_and_small_mu_pure_sliding() {
    // as mu grows, e_t approaches the sticking value; at small mu, J_t = mu int |F_n|
    let (v0, vt) = (1e-5, 1e-4);
    let stick = collide(&setup(1.0, 1.0, v0, vt, 0.0, 0.0, 1e6, 1e-3)).unwrap();
    let big = collide(&setup(1.0, 1.0, v0, vt, 0.0, 0.0, 1e3, 1e-3)).unwrap();
    // at mu = 1e3 the cone only binds when |F_n| < |F_t|/1e3, i.e. in the last ~1e-3 of pi
    assert!((stick.e_t.unwrap() - big.e_t.unwrap()).abs() < 1e-3);
    let small = collide(&setup(1.0, 1.0, v0, vt, 0.0, 0.0, 0.01, 1e-3)).unwrap();
    let jt = vt - small.v1[1];
    let expected = sliding_impulse(0.01, v0);
    // O(dt) jump error 3e-3 relative
    assert!((jt / expected - 1.0).abs() < 5e-3, "{jt} vs {expected}");
}

#[test]
fn collide_rejects_bad_input_with_the_argument_named() {
    let mut s = setup(1.0, 1.0, -1.0, 0.0, 0.0, 0.0, 2.0, 0.05);
    let e = collide(&s).unwrap_err().to_string();
    assert!(e.contains("vn"), "{e}");
    s.vn = 1e-3;
    s.dt = 0.3;
    let e = collide(&s).unwrap_err().to_string();
    assert!(e.contains("dt") && e.contains("0.29"), "{e}");
    s.dt = 0.05;
    s.law.mu = -1.0;
    assert!(collide(&s).unwrap_err().to_string().contains("mu"));
}

#[test]
fn sticking_spring_follows_the_overdamped_oscillator_in_time() {
    // x(t) = g0 (e^{l1 t} - e^{l2 t}) / (l1 - l2), l = -3 +- sqrt 3 (1/m_t = 6, beta_t = 3)
    let (l1, l2) = (-3.0 + 3f64.sqrt(), -3.0 - 3f64.sqrt());
    let (v0, vt, dt) = (1e-5, 1e-4, 1e-3);
    let mut sim = setup(1.0, 0.8, v0, vt, 0.0, 0.0, 1e6, dt).simulation().unwrap();
    let (mut worst, mut peak): (f64, f64) = (0.0, 0.0);
    for _ in 0..2500 {
        sim.step().unwrap();
        let t = sim.time;
        // the spring is the history of pair 1-2; its tangential (y) part is the displacement
        let xi = sim.list.spring[0][1].abs();
        let expected = vt * ((l1 * t).exp() - (l2 * t).exp()) / (l1 - l2);
        worst = worst.max((xi - expected).abs());
        peak = peak.max(expected);
    }
    // relative to the peak: O(dt) = 1e-3 x rate 6 from the damping jump at contact start, and
    // the turn of the normal (vt pi / d ~ 4e-4 rad); 1e-2 leaves a factor ~1.5 over both
    assert!(worst < 1e-2 * peak, "worst {worst:e} of peak {peak:e}");
}
