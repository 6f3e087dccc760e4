//! The optimised step (fused passes, blocked kernel, scatter with halo slots, multi-step
//! parallel regions, the close inside the pair pass, the pair pass's prefetch) must equal the straightforward one (`Simulation::step_reference`: serial separate passes,
//! `contact::frictional_reference`, branchy gather) bit for bit, over sheared frictional runs
//! with many list rebuilds, sliding contacts and Lees-Edwards crossings.

use fricjam::contact::ContactLaw;
use fricjam::forces::Execution;
use fricjam::prepare;
use fricjam::simulation::Simulation;
use fricjam::team::CutMode;

fn sheared(n: usize, phi: f64, rate: f64, mu: f64, seed: u64) -> Simulation {
    let (mut p, mut b) = prepare::random_packing(n, phi, seed).unwrap();
    b.shear_rate = rate;
    prepare::impose_profile(&mut p, rate);
    let law = ContactLaw { mu, ..ContactLaw::default() };
    Simulation::new(p, b, law, 0.05, 0.3).unwrap()
}

fn bits(sim: &Simulation) -> Vec<u64> {
    let p = &sim.particles;
    let mut v: Vec<u64> = Vec::new();
    for a in [&p.x, &p.y, &p.vx, &p.vy, &p.omega, &p.fx, &p.fy, &p.torque] {
        v.extend(a.iter().map(|x| x.to_bits()));
    }
    v.extend(p.id.iter().map(|&i| i as u64));
    v.extend(sim.list.spring.iter().flat_map(|s| [s[0].to_bits(), s[1].to_bits()]));
    v.extend(sim.pair_forces.iter().map(|o| (o.touching as u64) | ((o.sliding as u64) << 1)));
    v
}

#[test]
fn optimised_step_equals_reference_step_bit_for_bit() {
    // mu 2 (many sliding contacts), mu 1e6 (sticking) and mu 0 (frictionless kernel)
    // the last case runs with LAMMPS's tilt lag (box advanced after the forces)
    for (mu, rate, lag) in [(2.0, 0.05, false), (1e6, 0.02, false), (0.0, 0.05, false), (2.0, 0.05, true)] {
        let mut base = sheared(512, 0.82, rate, mu, 7);
        base.lammps_tilt_lag = lag;
        let mut reference = base.clone().with_execution(Execution::Serial);
        let mut serial = base.clone().with_execution(Execution::Serial);
        let mut parallel = base.clone().with_execution(Execution::AllThreads);
        // the pair pass's prefetch (team::beyond_cache_from, off below the last-level cache's
        // size), on 3 threads and on 1: a hint, so only the path's own slips could show
        parallel.tuning.prefetch_from = 0;
        // the close inside the pair pass (the sweep, from the same size), on 3 threads and on
        // 1, with and without the prefetch; its looks every 64 pairs instead of
        // team::SWEEP_PAIRS, so that each piece's pass has many (about 430 and 1300 pairs)
        let mut swept = base.clone().with_execution(Execution::AllThreads);
        swept.tuning.close_in_sweep_from = 0;
        swept.tuning.sweep_pairs = 64;
        let mut swept_serial = base.clone().with_execution(Execution::Serial);
        swept_serial.tuning.close_in_sweep_from = 0;
        swept_serial.tuning.sweep_pairs = 64;
        swept_serial.tuning.prefetch_from = 0;
        // a lopsided cut among the threads (the default one follows their measured speeds)
        let mut lopsided = base.clone().with_execution(Execution::AllThreads);
        lopsided.list.work.cut.mode = CutMode::Shares(vec![0.15, 0.6, 0.25]);
        let pool = rayon::ThreadPoolBuilder::new().num_threads(3).build().unwrap();
        let (mut sliding_seen, mut checked) = (0usize, 0usize);
        for block in 0..30 {
            for _ in 0..40 {
                reference.step_reference().unwrap();
                serial.step().unwrap();
            }
            // 40 steps in one call: parallel regions over many steps, ended by list builds
            pool.install(|| parallel.run(40).unwrap());
            pool.install(|| swept.run(40).unwrap());
            swept_serial.run(40).unwrap();
            pool.install(|| lopsided.run(40).unwrap());
            let r = bits(&reference);
            assert!(bits(&serial) == r, "mu {mu}: serial optimised differs at block {block}");
            assert!(bits(&parallel) == r, "mu {mu}: parallel optimised differs at block {block}");
            assert!(bits(&swept) == r, "mu {mu}: parallel, closing in the pair pass, differs at block {block}");
            assert!(bits(&swept_serial) == r, "mu {mu}: one thread, closing in the pair pass, differs at block {block}");
            assert!(bits(&lopsided) == r, "mu {mu}: parallel with a lopsided cut differs at block {block}");
            sliding_seen += reference.pair_forces.iter().filter(|o| o.sliding).count();
            checked += 1;
        }
        assert!(reference.list.builds > 10, "only {} builds", reference.list.builds);
        assert_eq!(reference.list.builds, serial.list.builds);
        if mu == 2.0 && !lag {
            assert!(sliding_seen > 100, "{sliding_seen} sliding contacts seen");
        }
        assert!(checked == 30 && fricjam::measure::contacts(&reference).contacts > 200);
    }
}

#[test]
fn optimised_kernel_equals_reference_kernel_on_random_inputs() {
    use fricjam::contact::{frictional, frictional_reference, PairInput};
    use rand::{Rng, SeedableRng};
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
    let mut u = |a: f64| a * (2.0 * rng.gen::<f64>() - 1.0);
    let mut sliding = 0;
    for k in 0..200_000 {
        let p = PairInput {
            dx: u(1.0),
            dy: u(1.0),
            dvx: u(0.5),
            dvy: u(0.5),
            omega_i: u(1.0),
            omega_j: u(1.0),
            radius_i: 0.35 + u(0.15).abs(),
            radius_j: 0.35 + u(0.15).abs(),
        };
        let law = ContactLaw { mu: [2.0, 0.1, 1e6][k % 3], ..ContactLaw::default() };
        // springs zero in a tenth of the cases (the |xi| = 0 branch)
        let s = if k % 10 == 0 { [0.0, 0.0] } else { [u(0.3), u(0.3)] };
        for advance in [true, false] {
            let (mut s1, mut s2) = (s, s);
            let a = frictional(&law, &p, &mut s1, 0.05, advance);
            let b = frictional_reference(&law, &p, &mut s2, 0.05, advance);
            let same = |x: f64, y: f64| x.to_bits() == y.to_bits();
            assert!(
                same(a.fx, b.fx) && same(a.fy, b.fy) && same(a.torque_i, b.torque_i) && same(a.torque_j, b.torque_j),
                "case {k}: {a:?} vs {b:?}"
            );
            assert!(a.touching == b.touching && a.sliding == b.sliding, "case {k}");
            assert!(same(s1[0], s2[0]) && same(s1[1], s2[1]), "case {k}: springs");
            sliding += a.sliding as usize;
        }
    }
    assert!(sliding > 10_000, "{sliding}");
}

/// `measure::stress` sums over every listed pair without a branch on touching; the pairs that
/// do not touch must then add nothing, so that it equals the sum over the contacts
/// (`measure::for_each_contact`) bit for bit, after every step of a sheared run.
#[test]
fn stress_over_all_pairs_equals_stress_over_contacts_bit_for_bit() {
    for mu in [2.0, 0.0] {
        let mut sim = sheared(512, 0.82, 0.05, mu, 11);
        let area = sim.boundary.lx * sim.boundary.ly;
        for _ in 0..200 {
            sim.step().unwrap();
            assert!(sim.pair_forces.iter().all(|o| o.touching || (o.fx == 0.0 && o.fy == 0.0)), "a pair that does not touch has a force");
            let mut con = [0.0f64; 4];
            fricjam::measure::for_each_contact(&sim, |c| {
                con[0] += c.dx * c.fx;
                con[1] += c.dx * c.fy;
                con[2] += c.dy * c.fx;
                con[3] += c.dy * c.fy;
            });
            let s = fricjam::measure::stress(&sim).contact;
            let got = [s.xx, s.xy, s.yx, s.yy];
            for (g, c) in got.iter().zip(con) {
                assert_eq!(g.to_bits(), (c / area).to_bits(), "mu {mu}: contact stress differs");
            }
        }
    }
}

#[test]
fn branch_free_contact_counts_and_the_lone_temperature_equal_their_straightforward_forms() {
    for mu in [2.0, 0.0] {
        let mut sim = sheared(512, 0.82, 0.05, mu, 13);
        let mut sliding_seen = 0;
        for _ in 0..200 {
            sim.step().unwrap();
            // the counts over the contacts visited one by one
            let n = sim.particles.len();
            let (mut nc, mut ns, mut per_particle) = (0usize, 0usize, vec![0u32; n]);
            fricjam::measure::for_each_contact(&sim, |c| {
                nc += 1;
                ns += c.sliding as usize;
                per_particle[c.i] += 1;
                per_particle[c.j] += 1;
            });
            let stats = fricjam::measure::contacts(&sim);
            assert_eq!((stats.contacts, stats.sliding), (nc, ns), "mu {mu}");
            let rattler_free: Vec<u32> = per_particle.into_iter().filter(|&c| c >= 2).collect();
            let z_no_rattlers = rattler_free.iter().map(|&c| c as f64).sum::<f64>() / rattler_free.len() as f64;
            assert_eq!(stats.z_no_rattlers.to_bits(), z_no_rattlers.to_bits(), "mu {mu}");
            sliding_seen += ns;
            // T = sum m |v'|^2 / (2 N) over the bulk, v' relative to the streaming profile
            let (p, b) = (&sim.particles, &sim.boundary);
            let bulk: Vec<usize> = (0..n).filter(|&k| p.role[k] == fricjam::state::Role::Bulk).collect();
            let peculiar = bulk.iter().fold(0.0, |sum, &k| {
                let vx = p.vx[k] - b.streaming_vx(p.y[k]);
                sum + 0.5 * p.mass[k] * (vx * vx + p.vy[k] * p.vy[k])
            });
            let temperature = 2.0 * peculiar / (2.0 * bulk.len() as f64);
            assert_eq!(fricjam::measure::temperature(&sim).to_bits(), temperature.to_bits(), "mu {mu}");
            assert_eq!(fricjam::measure::energies(&sim).temperature.to_bits(), temperature.to_bits(), "mu {mu}");
        }
        assert!(mu == 0.0 || sliding_seen > 0, "no sliding contact seen");
    }
}
