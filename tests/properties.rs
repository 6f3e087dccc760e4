//! Property tests of the contact kernel and the force loop over random pair geometries:
//! Newton's third law, momentum balance, the exact angular-momentum deficit of the d/2
//! torque arm, objectivity, and Lees-Edwards image invariance.

use fricjam::boundary::LeesEdwards;
use fricjam::contact::{frictional, ContactLaw, PairInput};
use fricjam::forces::Execution;
use fricjam::simulation::Simulation;
use fricjam::state::Particles;
use proptest::prelude::*;

fn law(mu: f64) -> ContactLaw {
    ContactLaw { mu, ..ContactLaw::default() }
}

prop_compose! {
    /// A touching pair: r_ij at a random angle with overlap up to 10 % of the contact distance.
    fn touching_pair()(angle in 0.0..std::f64::consts::TAU, ri in 0.35..0.5f64, rj in 0.35..0.5f64,
                       squeeze in 0.0..0.1f64, dvx in -1.0..1.0f64, dvy in -1.0..1.0f64,
                       wi in -1.0..1.0f64, wj in -1.0..1.0f64, sx in -0.05..0.05f64, sy in -0.05..0.05f64)
                      -> (PairInput, [f64; 2]) {
        let r = (ri + rj) * (1.0 - squeeze);
        (PairInput { dx: r * angle.cos(), dy: r * angle.sin(), dvx, dvy, omega_i: wi, omega_j: wj, radius_i: ri, radius_j: rj },
         [sx, sy])
    }
}

fn swapped(p: &PairInput) -> PairInput {
    PairInput {
        dx: -p.dx,
        dy: -p.dy,
        dvx: -p.dvx,
        dvy: -p.dvy,
        omega_i: p.omega_j,
        omega_j: p.omega_i,
        radius_i: p.radius_j,
        radius_j: p.radius_i,
    }
}

fn rotate(v: [f64; 2], c: f64, s: f64) -> [f64; 2] {
    [c * v[0] - s * v[1], s * v[0] + c * v[1]]
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(512))]

    /// Evaluating the pair from j's side gives exactly the opposite force, the same torques,
    /// and the opposite spring: the kernel is antisymmetric bit for bit.
    #[test]
    fn newton_third_law_and_antisymmetric_springs((p, s) in touching_pair(), mu in prop_oneof![Just(0.1), Just(2.0), Just(1e6)]) {
        let l = law(mu);
        let (mut s_ij, mut s_ji) = (s, [-s[0], -s[1]]);
        let a = frictional(&l, &p, &mut s_ij, 0.05, true);
        let b = frictional(&l, &swapped(&p), &mut s_ji, 0.05, true);
        prop_assert_eq!(a.fx, -b.fx);
        prop_assert_eq!(a.fy, -b.fy);
        prop_assert_eq!(a.torque_i, b.torque_j);
        prop_assert_eq!(a.torque_j, b.torque_i);
        prop_assert_eq!(s_ij, [-s_ji[0], -s_ji[1]]);
        prop_assert_eq!(a.sliding, b.sliding);
        // Coulomb: |F_t| <= mu |F_n| (up to round-off of the rescale)
        let (n, f) = ([p.dx, p.dy], [a.fx, a.fy]);
        let r = (n[0] * n[0] + n[1] * n[1]).sqrt();
        let fnorm = (f[0] * n[0] + f[1] * n[1]) / r;
        let ft = (f[0] * n[1] - f[1] * n[0]) / r;
        prop_assert!(ft.abs() <= mu * fnorm.abs() * (1.0 + 1e-12) + 1e-15);
    }

    /// Objectivity (SPEC 7): rotating positions, velocities and the spring of a static
    /// configuration rotates the force and leaves the torques unchanged.
    #[test]
    fn objectivity((p, s) in touching_pair(), theta in 0.0..std::f64::consts::TAU) {
        let l = law(2.0);
        let (c, sn) = (theta.cos(), theta.sin());
        let mut s0 = s;
        let a = frictional(&l, &p, &mut s0, 0.05, true);
        let r = rotate([p.dx, p.dy], c, sn);
        let v = rotate([p.dvx, p.dvy], c, sn);
        let q = PairInput { dx: r[0], dy: r[1], dvx: v[0], dvy: v[1], ..p };
        let mut s1 = rotate(s, c, sn);
        let b = frictional(&l, &q, &mut s1, 0.05, true);
        let fa = rotate([a.fx, a.fy], c, sn);
        // round-off: forces are O(1) sums of a dozen products of O(1) numbers
        let tol = 1e-13;
        prop_assert!((fa[0] - b.fx).abs() < tol && (fa[1] - b.fy).abs() < tol);
        prop_assert!((a.torque_i - b.torque_i).abs() < tol && (a.torque_j - b.torque_j).abs() < tol);
        let sa = rotate(s0, c, sn);
        prop_assert!((sa[0] - s1[0]).abs() < tol && (sa[1] - s1[1]).abs() < tol);
    }
}

/// A small isolated cluster in a big box (no periodic crossing).
fn cluster(seed: u64, n: usize) -> Simulation {
    use rand::{Rng, SeedableRng};
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let mut x = Vec::new();
    let mut y = Vec::new();
    let d: Vec<f64> = (0..n).map(|k| [0.7, 0.8, 0.9, 1.0][k % 4]).collect();
    for _ in 0..n {
        x.push(20.0 + rng.gen::<f64>() * 0.35 * n as f64);
        y.push(20.0 + rng.gen::<f64>() * 0.35 * n as f64);
    }
    let mut p = Particles::from_positions(x, y, &d);
    for k in 0..n {
        p.vx[k] = rng.gen::<f64>() - 0.5;
        p.vy[k] = rng.gen::<f64>() - 0.5;
        p.omega[k] = rng.gen::<f64>() - 0.5;
    }
    let b = LeesEdwards::new(60.0, 60.0, 0.0);
    Simulation::new(p, b, law(2.0), 0.02, 0.3).unwrap().with_execution(Execution::Serial)
}

#[test]
fn momentum_balance_and_exact_angular_momentum_deficit() {
    for seed in 0..20 {
        let mut sim = cluster(seed, 12);
        for _ in 0..30 {
            sim.step().unwrap();
            let p = &sim.particles;
            let fsum: (f64, f64) = (p.fx.iter().sum(), p.fy.iter().sum());
            // round-off: sums of ~20 O(0.1) forces
            assert!(fsum.0.abs() < 1e-14 && fsum.1.abs() < 1e-14, "{fsum:?}");
            // dL/dt = sum r x F + tau = -sum_contacts delta (n x F_t) (SPEC 7)
            let mut dl = 0.0;
            for k in 0..p.len() {
                dl += p.x[k] * p.fy[k] - p.y[k] * p.fx[k] + p.torque[k];
            }
            let mut deficit = 0.0;
            fricjam::measure::for_each_contact(&sim, |c| {
                let r = (c.dx * c.dx + c.dy * c.dy).sqrt();
                let (nx, ny) = (c.dx / r, c.dy / r);
                let delta = p.radius[c.i] + p.radius[c.j] - r;
                // n x F (the normal part drops out)
                deficit -= delta * (nx * c.fy - ny * c.fx);
            });
            // round-off: r x F with |r| ~ 25 multiplies the force round-off by 25
            assert!((dl - deficit).abs() < 1e-12, "seed {seed}: {dl} vs {deficit}");
        }
    }
}

#[test]
fn lees_edwards_image_shift_changes_no_force() {
    use fricjam::prepare;
    for (offset, rate) in [(0.0, 0.1), (3.7, 1e-3), (11.2, 0.5)] {
        let (mut p, mut b) = prepare::random_packing(64, 0.8, 7).unwrap();
        b.shear_rate = rate;
        b.offset = offset;
        prepare::impose_profile(&mut p, rate);
        let mut sim = Simulation::new(p.clone(), b.clone(), law(2.0), 0.05, 0.3).unwrap();
        sim.run(20).unwrap();
        // same state, one particle moved to an image; then evaluate from scratch (no springs)
        let fresh = |p: Particles, b: LeesEdwards| {
            let mut s = Simulation::new(p, b, law(2.0), 0.05, 0.3).unwrap();
            s.list.sort_particles = false;
            s.compute_forces(false);
            s
        };
        let base = fresh(sim.particles.clone(), sim.boundary.clone());
        // the test needs contacts, some of them across the sheared boundary
        let stats = fricjam::measure::contacts(&base);
        assert!(stats.contacts > 20, "{stats:?}");
        assert!(base.list.image_y.iter().any(|&n| n != 0.0));
        for k in [0usize, 13, 40] {
            for ny in [-1.0, 1.0] {
                let mut q = sim.particles.clone();
                let bb = &sim.boundary;
                q.x[k] += ny * bb.offset + 2.0 * bb.lx;
                q.y[k] += ny * bb.ly;
                q.vx[k] += ny * bb.shear_rate * bb.ly;
                let moved = fresh(q, bb.clone());
                let (bi, mi) = (base.particles.index_of_id(), moved.particles.index_of_id());
                for id in 0..64 {
                    let (a, c) = (bi[id], mi[id]);
                    // round-off: coordinates shifted by ~L = 10 lose ~L eps ~ 2e-15 absolute
                    let tol = 1e-12;
                    assert!((base.particles.fx[a] - moved.particles.fx[c]).abs() < tol);
                    assert!((base.particles.fy[a] - moved.particles.fy[c]).abs() < tol);
                    assert!((base.particles.torque[a] - moved.particles.torque[c]).abs() < tol);
                }
            }
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    /// Lees-Edwards image invariance over random pairs straddling the sliding boundary: moving
    /// particle k by (n_x L + n_y offset, n_y L) with v_x += n_y gamma_dot L, at any offset,
    /// changes no force or torque.
    #[test]
    fn lees_edwards_image_invariance_of_random_pairs(
        offset in 0.0..8.0f64, rate in -1.0..1.0f64, x0 in 0.0..8.0f64, angle in 0.0..std::f64::consts::TAU,
        squeeze in 0.0..0.2f64, nx in -2i32..=2, ny in prop_oneof![Just(-1i32), Just(1i32)], k in 0usize..2,
        wi in -1.0..1.0f64, wj in -1.0..1.0f64)
    {
        let (lx, ly) = (8.0, 8.0);
        let r = 0.85 * (1.0 - squeeze);
        // particle 0 near the top; particle 1 touches it, stored across the boundary when its
        // contact position lies above the box (then it is seen through the sheared image)
        let (xa, ya) = (x0, ly - 0.3);
        let (x_img, y_img) = (xa + r * angle.cos(), ya + r * angle.sin().abs());
        let (xb, yb) = if y_img >= ly { ((x_img - offset).rem_euclid(lx), y_img - ly) } else { (x_img.rem_euclid(lx), y_img) };
        let mut p = Particles::from_positions(vec![xa, xb], vec![ya, yb], &[0.8, 0.9]);
        p.omega = vec![wi, wj];
        p.vx = vec![rate * ya, rate * yb];
        let mut b = LeesEdwards::new(lx, ly, rate);
        b.offset = offset;
        let eval = |p: Particles| {
            let mut s = Simulation::new(p, b.clone(), law(2.0), 0.05, 0.3).unwrap().with_execution(Execution::Serial);
            s.list.sort_particles = false;
            s.compute_forces(false);
            let idx = s.particles.index_of_id();
            (0..2).map(|id| (s.particles.fx[idx[id]], s.particles.fy[idx[id]], s.particles.torque[idx[id]])).collect::<Vec<_>>()
        };
        let base = eval(p.clone());
        prop_assert!(base[0].0 != 0.0 || base[0].1 != 0.0, "the pair must touch");
        let mut q = p.clone();
        q.x[k] += nx as f64 * lx + ny as f64 * offset;
        q.y[k] += ny as f64 * ly;
        q.vx[k] += ny as f64 * rate * ly;
        let moved = eval(q);
        for id in 0..2 {
            // round-off: coordinates shifted by up to ~3 L = 24 carry ~24 eps ~ 5e-15
            let tol = 1e-12;
            prop_assert!((base[id].0 - moved[id].0).abs() < tol);
            prop_assert!((base[id].1 - moved[id].1).abs() < tol);
            prop_assert!((base[id].2 - moved[id].2).abs() < tol);
        }
    }
}
