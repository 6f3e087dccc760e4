//! Gates of the stress-controlled protocol (SPEC sections 4 and 7, issue 7): the bulk stress
//! profile of a steady flowing state equals the imposed stress, a jammed packing under zero
//! stress stays at rest, a wall dragging one disk follows the hand calculation, bad input is
//! rejected with a message naming the field, a small run's summary is pinned by a snapshot,
//! a sweep resumes without recomputing finished points, and a point whose run fails is
//! recorded while the sweep goes on.

use fricjam::contact::ContactLaw;
use fricjam::forces::{self, Execution};
use fricjam::protocol::shear::DEFAULT_DT;
use fricjam::protocol::stress::{self, PointSelection, PointSpec, StartRate, StressProtocol};
use fricjam::state::{Particles, Role};
use fricjam::stats;
use fricjam::walls::{self, WallSystem};

fn law() -> ContactLaw {
    ContactLaw::default()
}

/// A protocol for small, fast test runs.
fn small_protocol(sigma: Vec<f64>, t_run: f64) -> StressProtocol {
    StressProtocol {
        sigma,
        start_rate: StartRate::Uniform(1e-3),
        start_strain: 0.05,
        t_run,
        jam_window: t_run / 6.0,
        sample_interval: 1.0,
        profile_interval: 50.0,
        profile_bins: 4,
        ..StressProtocol::default()
    }
}

#[test]
fn steady_flow_bulk_stress_profile_equals_imposed_sigma() {
    // phi = 0.70 is far below jamming: it flows at any stress, and reaches a steady state fast
    let (n, phi, sigma) = (256, 0.70, 2e-3);
    let p = StressProtocol {
        start_rate: StartRate::Uniform(1e-2),
        start_strain: 0.5,
        ..small_protocol(vec![sigma], 1e4)
    };
    let start = stress::start_state(n, phi, 11, &law(), DEFAULT_DT, &p).unwrap();
    let mut ws = WallSystem::from_sheared(start, p.wall_thickness, sigma).unwrap();
    let bins = 4;
    let steps_between = 20; // one sample per time unit
    for _ in 0..1000 * steps_between {
        ws.step().unwrap(); // 1000 time units of transient
    }
    let (v0, t0) = (ws.velocity, ws.sim.time);
    let (mut gap_sigma, mut wall_sigma) = (Vec::new(), Vec::new());
    let mut per_bin = vec![Vec::new(); bins];
    for _ in 0..4000 {
        for _ in 0..steps_between {
            ws.step().unwrap();
        }
        let b = walls::bulk_sample(&ws, bins);
        gap_sigma.push(b.sigma);
        wall_sigma.push(-ws.wall_force / ws.geometry.lx);
        assert_eq!(b.sigma_profile.len(), bins);
        for (bin, s) in per_bin.iter_mut().zip(&b.sigma_profile) {
            bin.push(*s);
        }
    }
    ws.check_contained().unwrap();
    assert!(ws.shear_rate() > 1e-4, "phi = 0.70 must flow, gamma_dot = {}", ws.shear_rate());
    // the wall's own balance is Newton's law: sigma L T + int F dt = M dV (exact up to the
    // sampling of F, so it only checks the bookkeeping)
    let drift = ws.geometry.top_mass * (ws.velocity - v0) / (ws.geometry.lx * (ws.sim.time - t0));
    let w = stats::mean_error(&wall_sigma, 20);
    // 4 standard errors: a false alarm once in ~1e4 runs of a correct engine
    assert!((w.mean + drift - sigma).abs() < 4.0 * w.sem, "wall: {} + {} vs {} (sem {})", w.mean, drift, sigma, w.sem);
    // the gate: the bulk profile carries the imposed stress (momentum balance of the material
    // above each plane). Tolerance: 4 block standard errors (false alarm ~1e-4 per bin) plus
    // the momentum change of the material above a plane over the window, bounded by the wall's
    // (the bulk's mean velocity changes less than the wall's) and 2 %.
    let g = stats::mean_error(&gap_sigma, 20);
    let tol = |sem: f64| 4.0 * sem + drift.abs() + 0.02 * sigma;
    assert!((g.mean - sigma).abs() < tol(g.sem), "gap: {} +- {} vs {}", g.mean, g.sem, sigma);
    for (k, v) in per_bin.iter().enumerate() {
        let b = stats::mean_error(v, 20);
        assert!((b.mean - sigma).abs() < tol(b.sem), "slab {k}: {} +- {} vs {}", b.mean, b.sem, sigma);
    }
}

/// Every bit of a wall system's state: disks, springs, contact flags and the top wall.
fn wall_bits(ws: &WallSystem) -> Vec<u64> {
    let p = &ws.sim.particles;
    let mut v: Vec<u64> = Vec::new();
    for a in [&p.x, &p.y, &p.vx, &p.vy, &p.omega, &p.fx, &p.fy, &p.torque] {
        v.extend(a.iter().map(|x| x.to_bits()));
    }
    v.extend(p.id.iter().map(|&i| i as u64));
    v.extend(ws.sim.list.spring.iter().flat_map(|s| [s[0].to_bits(), s[1].to_bits()]));
    v.extend(ws.sim.pair_forces.iter().map(|o| (o.touching as u64) | ((o.sliding as u64) << 1) | (o.fx.to_bits() << 2)));
    v.extend([ws.velocity, ws.displacement, ws.wall_force, ws.sim.time, ws.sim.boundary.offset].map(f64::to_bits));
    v.push(ws.sim.list.builds);
    v
}

#[test]
fn engine_regions_move_the_top_wall_as_the_serial_step_bit_for_bit() {
    // a flowing packing (phi 0.78 under a plastic-branch stress): the wall moves, the list is
    // rebuilt, contacts slide; frictional and frictionless kernels
    let pool = rayon::ThreadPoolBuilder::new().num_threads(3).build().unwrap();
    for (mu, sigma) in [(2.0, 3e-3), (0.0, 1e-3)] {
        let law = ContactLaw { mu, ..law() };
        let p = small_protocol(vec![sigma], 100.0);
        let start = stress::start_state(512, 0.78, 5, &law, DEFAULT_DT, &p).unwrap();
        let mut base = WallSystem::from_sheared(start, p.wall_thickness, sigma).unwrap();
        // a skin below the default's, so that the run rebuilds the list several times (the
        // criterion with it is stricter than the built list needs until the next build)
        base.sim.list.skin = 0.3;
        let (v0, builds0) = (base.velocity, base.sim.list.builds);
        let mut reference = base.clone();
        let mut serial = base.clone();
        serial.sim.execution = Execution::Serial;
        let mut parallel = base;
        parallel.sim.execution = Execution::AllThreads;
        let (mut serial_trace, mut parallel_trace, mut reference_trace) = (Vec::new(), Vec::new(), Vec::new());
        for block in 0..25 {
            for _ in 0..40 {
                reference.step().unwrap();
                reference_trace.push([reference.velocity, reference.displacement]);
            }
            serial.run(40, &mut serial_trace).unwrap();
            pool.install(|| parallel.run(40, &mut parallel_trace)).unwrap();
            let r = wall_bits(&reference);
            assert!(wall_bits(&serial) == r, "mu {mu}: 1 thread differs from the serial step by block {block}");
            assert!(wall_bits(&parallel) == r, "mu {mu}: 3 threads differ from the serial step by block {block}");
        }
        let trace_bits = |t: &[[f64; 2]]| t.iter().flat_map(|s| s.map(f64::to_bits)).collect::<Vec<u64>>();
        assert_eq!(trace_bits(&serial_trace), trace_bits(&reference_trace), "mu {mu}: the traces differ");
        assert_eq!(trace_bits(&parallel_trace), trace_bits(&reference_trace), "mu {mu}: the traces differ");
        // the case is not trivial: the wall changed speed, moved, the list was rebuilt
        assert!(reference.velocity != v0 && reference.displacement > 0.1, "mu {mu}: V {} -> {}, moved {}", v0, reference.velocity, reference.displacement);
        assert!(reference.sim.list.builds >= builds0 + 3, "mu {mu}: {} builds", reference.sim.list.builds - builds0);
        assert_eq!(reference.sim.list.builds, parallel.sim.list.builds);
    }
}

#[test]
fn list_forces_of_a_flowing_wall_system_equal_brute_force() {
    // the list's criterion measures the disks' motion from the wall's affine shear
    // (TopWall::follow): no contact may be missed between builds while the wall carries the
    // packing along many skins; checked against all pairs every 25 steps
    let sigma = 2e-2;
    let p = small_protocol(vec![sigma], 100.0);
    let start = stress::start_state(256, 0.75, 5, &law(), DEFAULT_DT, &p).unwrap();
    let mut ws = WallSystem::from_sheared(start, p.wall_thickness, sigma).unwrap();
    let builds0 = ws.sim.list.builds;
    let mut trace = Vec::new();
    for block in 0..60 {
        ws.run(25, &mut trace).unwrap();
        let mut probe = ws.sim.clone();
        probe.compute_forces(false);
        let (fx, fy, tq) = forces::brute_force(&ws.sim.particles, &ws.sim.boundary, &ws.sim.law, |a, b| ws.sim.spring_between(a, b));
        for k in 0..ws.sim.particles.len() {
            // round-off: the same pair terms summed in a different order
            let tol = 1e-13;
            let f = &probe.particles;
            assert!((f.fx[k] - fx[k]).abs() < tol && (f.fy[k] - fy[k]).abs() < tol && (f.torque[k] - tq[k]).abs() < tol, "block {block} particle {k}");
        }
    }
    let skin = ws.sim.list.skin;
    assert!(ws.displacement > 20.0 * skin, "the wall moved only {}", ws.displacement);
    assert!(ws.sim.list.builds > builds0, "no list build");
}

#[test]
fn jammed_packing_under_zero_stress_stays_at_rest() {
    // phi = 0.84 is above frictionless random close packing: a relaxed packing is jammed. The
    // steepest-descent relaxation stops with residual forces, so it first settles with the
    // full dynamics (friction on) in the periodic box for 1000 time units; the walls are cut
    // from that static packing (cutting changes no bulk contact: the layers are thicker than a
    // contact).
    let p = StressProtocol {
        start_rate: StartRate::Uniform(0.0),
        start_strain: 0.0,
        stop_when_jammed: false,
        ..small_protocol(vec![0.0], 3000.0)
    };
    let mut start = stress::start_state(256, 0.84, 3, &law(), DEFAULT_DT, &p).unwrap();
    start.run(20_000).unwrap();
    let spec = PointSpec {
        index: 0,
        phi: 0.84,
        sigma: 0.0,
        sample: 0,
        seed: 3,
    };
    let r = stress::run_point(start, &spec, &p).unwrap().finished().unwrap();
    let s = &r.series;
    let max_after = |t0: f64| {
        s.t.iter().zip(&s.gamma_dot).filter(|(t, _)| **t >= t0).fold(0.0f64, |m, (_, g)| m.max(g.abs()))
    };
    let max_strain = s.strain.iter().fold(0.0f64, |m, g| m.max(g.abs()));
    // Cutting the walls frees the packing's small residual shear stress: the top wall takes
    // a kick (measured max |gamma_dot| 2.7e-6, strain ~1e-5) and rings down into its static
    // balance. "At rest" means: it goes nowhere (strain < 1e-4, i.e. a displacement of
    // ~1e-3 d over the gap), the ringing decays (30x by t = 1500, measured), and the criterion
    // calls it jammed well before t_run.
    assert!(max_strain < 1e-4, "max |strain| = {max_strain:e}");
    assert!(max_after(1500.0) < 1e-7 && max_after(1500.0) < 0.1 * max_after(0.0), "late max |gamma_dot| = {:e}", max_after(1500.0));
    assert!(r.jammed && r.tau_jam < 1000.0, "tau_jam = {} (jammed {})", r.tau_jam, r.jammed);
    eprintln!("max |gamma_dot| {:e}, after 1500: {:e}; max strain {max_strain:e}; tau_jam {}", max_after(0.0), max_after(1500.0), r.tau_jam);
}

/// Bottom wall: one disk far away; top wall: one disk at (5, 10); `bulk`: an optional bulk disk.
fn two_disk_walls(bulk: Option<(f64, f64)>, sigma: f64, dt: f64) -> WallSystem {
    let (mut x, mut y, mut d) = (vec![1.0, 5.0], vec![0.5, 10.0], vec![1.0, 1.0]);
    if let Some((bx, by)) = bulk {
        x.push(bx);
        y.push(by);
        d.push(1.0);
    }
    let mut p = Particles::from_positions(x, y, &d);
    p.role[0] = Role::WallFixed;
    p.role[1] = Role::WallMoving;
    WallSystem::new(p, 20.0, 12.0, law(), dt, 0.3, sigma, 0.0).unwrap()
}

#[test]
fn free_top_wall_accelerates_as_sigma_l_over_m() {
    // no contact: V = sigma L t / M is exact for velocity Verlet (constant force)
    let mut ws = two_disk_walls(None, 1e-3, DEFAULT_DT);
    for _ in 0..200 {
        ws.step().unwrap();
    }
    let t = ws.sim.time;
    let expected = 1e-3 * 20.0 * t / 1.0;
    // 200 additions of dt/2 F/M: round-off only
    assert!((ws.velocity - expected).abs() < 1e-14, "{} vs {}", ws.velocity, expected);
    assert!((ws.displacement - 0.5 * 0.02 * t * t).abs() < 1e-12);
    assert!((ws.shear_rate() - expected / 9.5).abs() < 1e-15);
}

#[test]
fn top_wall_dragging_one_disk_matches_hand_calculation() {
    // The top wall (one disk, M = 1) touches a bulk disk (m = 1) on its right at zero overlap,
    // both at rest; the force F = sigma L = 0.02 pushes the wall into it along x. Only the
    // normal spring-dashpot acts (no tangential slip: both move along the line of centres).
    // With delta the overlap and mu = M m / (M + m) = 1/2:
    //   delta'' + (gamma/mu) delta' + (k/mu) delta = F/M, i.e. delta'' + 2 delta' + 2 delta = 0.02,
    //   delta = 0.01 (1 - e^-t (cos t + sin t)),
    // and momentum M V + m v = F t with V - v = delta' gives V(t) = (F t + m delta')/(M + m)
    //   = 0.01 (t + e^-t sin t).
    let exact_v = |t: f64| 0.01 * (t + (-t).exp() * t.sin());
    let exact_delta = |t: f64| 0.01 * (1.0 - (-t).exp() * (t.cos() + t.sin()));
    let mut errors = Vec::new();
    for dt in [0.05, 0.025] {
        let mut ws = two_disk_walls(Some((6.0, 10.0)), 1e-3, dt);
        let steps = (10.0 / dt).round() as usize;
        let mut max_err: f64 = 0.0;
        for _ in 0..steps {
            ws.step().unwrap();
            max_err = max_err.max((ws.velocity - exact_v(ws.sim.time)).abs());
        }
        let p = &ws.sim.particles;
        let k = p.role.iter().position(|r| *r == Role::Bulk).unwrap();
        let w = p.role.iter().position(|r| *r == Role::WallMoving).unwrap();
        let delta = 1.0 - (p.x[k] - p.x[w]);
        let t = ws.sim.time;
        // the overlap (scale 0.01) to 5e-4 relative at dt = 0.05 (measured 2.5e-5 relative)
        assert!((delta - exact_delta(t)).abs() < 5e-6, "dt {dt}: delta {delta} vs {}", exact_delta(t));
        // first order in dt: the damping force is evaluated at the half-step velocity (LAMMPS
        // nve/sphere order, SPEC 7), for the disk and the wall alike; measured 1.5e-3 dt
        assert!(max_err < 2e-3 * dt, "dt {dt}: max |V - V_exact| = {max_err:e}");
        assert!(p.vy[k].abs() < 1e-15 && p.vy[w] == 0.0);
        errors.push(max_err);
    }
    // first order: halving dt halves the error (measured ratio 1.96)
    assert!((errors[0] / errors[1] - 2.0).abs() < 0.3, "errors {errors:?}");
}

fn expect_err(r: fricjam::Result<()>, parts: &[&str]) {
    let msg = r.expect_err("must be rejected").to_string();
    for p in parts {
        assert!(msg.contains(p), "message {msg:?} lacks {p:?}");
    }
}

#[test]
fn bad_input_names_the_field_and_the_range() {
    let ok = StressProtocol::default();
    assert!(ok.validate_for(1024, &[0.7975]).is_ok());
    // a gap too small for the wall layers
    let thick = StressProtocol {
        wall_thickness: 3.0,
        ..StressProtocol::default()
    };
    expect_err(thick.validate_for(64, &[0.7975]), &["stress.wall_thickness", "bulk layer", ">= 4 d_max"]);
    // negative stress
    let neg = StressProtocol {
        sigma: vec![1e-3, -1e-4],
        ..StressProtocol::default()
    };
    expect_err(neg.validate(), &["stress.sigma", "-0.0001", ">= 0"]);
    // phi that cannot fit
    expect_err(ok.validate_for(1024, &[0.95]), &["phi", "0.95", "hexagonal close packing"]);
    // a threshold that would call slow inertial flow jammed
    let slow = StressProtocol {
        sigma: vec![1e-9],
        ..StressProtocol::default()
    };
    expect_err(slow.validate(), &["stress.jam_threshold", "slow inertial flow would be called jammed"]);
    assert!(StressProtocol {
        sigma: vec![1e-7],
        ..StressProtocol::default()
    }
    .warnings()
    .iter()
    .any(|w| w.contains("within 10x")));
    // walls thinner than a diameter
    let thin = StressProtocol {
        wall_thickness: 0.5,
        ..StressProtocol::default()
    };
    expect_err(thin.validate(), &["stress.wall_thickness", "must be >= 1"]);
    // a window as long as the run
    let window = StressProtocol {
        jam_window: 4e4,
        ..StressProtocol::default()
    };
    expect_err(window.validate(), &["stress.jam_window", "must be < t_run"]);
    // unknown keys in the [stress] section
    let text = "[system]\nn = 256\nphi = [0.8]\n[stress]\nsigma = [1e-3]\ntrun = 5\n";
    let e = fricjam::cli::stress_cmd::StressConfig::parse(text, "test.toml").unwrap_err().to_string();
    assert!(e.contains("unknown field `trun`"), "{e}");
    let avg = StressProtocol {
        jam_average: -1.0,
        ..StressProtocol::default()
    };
    expect_err(avg.validate(), &["stress.jam_average", "must be in [0, t_run"]);
    // a bad shard
    expect_err(PointSelection::Shard { k: 3, m: 3 }.validate(10), &["points", "3/3"]);
}

#[test]
fn shards_partition_the_points() {
    let total = 17;
    let mut seen = vec![0; total];
    for k in 0..5 {
        for (i, count) in seen.iter_mut().enumerate() {
            if (PointSelection::Shard { k, m: 5 }).contains(i, total) {
                *count += 1;
            }
        }
    }
    assert!(seen.iter().all(|&c| c == 1), "{seen:?}");
}

fn summary_text(r: &stress::SweepReport) -> String {
    // 4 significant digits: the run is deterministic (bitwise, any thread count), so this only
    // keeps the snapshot readable
    let mut s = String::from("point phi sigma sample jammed tau_jam gamma_dot_flow sigma_bulk_flow pressure_flow z_flow\n");
    for p in &r.summary.records {
        s += &format!(
            "{} {} {:.3e} {} {} {:.4e} {:.4e} {:.4e} {:.4e} {:.4e}\n",
            p.index, p.phi, p.sigma, p.sample, p.jammed, p.tau_jam, p.gamma_dot_flow, p.sigma_bulk_flow, p.pressure_flow, p.z_flow
        );
    }
    for c in &r.summary.grid {
        s += &format!("grid {} {:.3e} samples {} jammed {} tau_mean {:.4e}\n", c.phi, c.sigma, c.samples_done, c.jammed, c.tau_jam_mean);
    }
    s
}

/// N = 128 at phi = 0.7975, master seed 5.
fn small_sweep(p: &StressProtocol) -> stress::Sweep<'_> {
    static LAW: std::sync::LazyLock<ContactLaw> = std::sync::LazyLock::new(ContactLaw::default);
    stress::Sweep { n: 128, phis: &[0.7975], law: &LAW, dt: DEFAULT_DT, seed: 5, protocol: p }
}

fn sweep(dir: &std::path::Path, sel: PointSelection) -> stress::SweepReport {
    let p = small_protocol(vec![1e-4, 3e-3], 300.0);
    stress::run_sweep(&small_sweep(&p), dir, "test = true", sel).unwrap()
}

#[test]
fn small_run_summary_snapshot() {
    let dir = tempfile::tempdir().unwrap();
    let r = sweep(dir.path(), PointSelection::All);
    assert_eq!(r.computed, vec![0, 1]);
    insta::assert_snapshot!("stress_small_run_summary", summary_text(&r));
    // every output carries the provenance
    let f = hdf5::File::open(dir.path().join("points").join("phi_0.7975_sigma_1.000e-4_s0.h5")).unwrap();
    for a in ["seed", "config", "git_revision", "machine", "pool_threads", "point_key"] {
        assert!(f.attr(a).is_ok(), "attribute {a} missing");
    }
    let g = f.group("phi_0.7975_sigma_1.000e-4_s0").unwrap();
    for a in ["tau_jam", "gamma_dot_flow", "gamma_dot_flow_drift", "gamma_dot_flow_steady"] {
        assert!(g.attr(a).is_ok(), "point attribute {a} missing");
    }
    let start_rate = small_protocol(vec![1e-4], 300.0).start_rate.at(0.7975).unwrap();
    assert_eq!(g.attr("start_rate").unwrap().read_scalar::<f64>().unwrap(), start_rate);
    assert!(r.summary.records.iter().all(|p| p.gamma_dot_flow_steady.is_some()));
    assert!(dir.path().join("summary.csv").exists() && dir.path().join("summary.h5").exists());
}

#[test]
fn killed_sweep_resumes_without_recomputing() {
    let dir = tempfile::tempdir().unwrap();
    // a partial sweep: only point 1 (as if the sweep had been killed after it)
    let first = sweep(dir.path(), PointSelection::One(1));
    assert_eq!((first.computed.clone(), first.summary.records.len()), (vec![1], 1));
    let f1 = dir.path().join("points").join("phi_0.7975_sigma_3.000e-3_s0.h5");
    let mtime = std::fs::metadata(&f1).unwrap().modified().unwrap();
    std::thread::sleep(std::time::Duration::from_millis(20));
    let second = sweep(dir.path(), PointSelection::All);
    assert_eq!((second.computed.clone(), second.skipped.clone()), (vec![0], vec![1]));
    assert_eq!(std::fs::metadata(&f1).unwrap().modified().unwrap(), mtime, "finished point rewritten");
    // the resumed sweep gives exactly what an uninterrupted one gives
    let fresh_dir = tempfile::tempdir().unwrap();
    let fresh = sweep(fresh_dir.path(), PointSelection::All);
    assert_eq!(second.summary.records, fresh.summary.records);
    // a finished point from a different configuration is never silently reused
    let other = StressProtocol {
        jam_threshold: 2e-6,
        ..small_protocol(vec![1e-4, 3e-3], 300.0)
    };
    let e = stress::run_sweep(&small_sweep(&other), dir.path(), "", PointSelection::All).unwrap_err();
    assert!(e.to_string().contains("different configuration"), "{e}");
}

/// With walls one d_max thick, N = 128 at phi = 0.7975 (seed 5, `small_protocol`), this stress
/// drives bulk disk 84 behind the bottom wall at step 4560 (found by trying 2e-2 .. 2e-1).
const ESCAPE_SIGMA: f64 = 5e-2;

#[test]
fn a_failed_point_is_recorded_and_the_sweep_goes_on() {
    // walls one d_max thick under a stress far above the plastic branch's: a bulk disk is
    // driven through the thin layer, which the wall check reports; the other point flows
    let p = StressProtocol {
        wall_thickness: 1.0,
        ..small_protocol(vec![1e-4, ESCAPE_SIGMA], 300.0)
    };
    let run = |dir: &std::path::Path| stress::run_sweep(&small_sweep(&p), dir, "test = true", PointSelection::All).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let r = run(dir.path());
    assert_eq!(r.computed, vec![0, 1]);
    assert_eq!(r.summary.records.iter().map(|x| x.index).collect::<Vec<_>>(), vec![0], "the flowing point is finished");
    assert_eq!(r.summary.failed.len(), 1, "{:?}", r.summary.failed);
    let f = &r.summary.failed[0];
    assert_eq!((f.index, f.sigma), (1, ESCAPE_SIGMA));
    assert!(f.message.contains("escaped behind a wall") && f.message.contains("stress.wall_thickness"), "{}", f.message);
    assert!(f.t_end > 0.0 && f.t_end < p.t_run, "stopped at t = {}", f.t_end);
    let cell = r.summary.grid.iter().find(|c| c.sigma == ESCAPE_SIGMA).unwrap();
    assert_eq!((cell.samples_done, cell.samples_failed), (0, 1));
    // its file carries the provenance, the message and the series up to the failure
    let spec = small_sweep(&p).points().remove(1);
    let file = hdf5::File::open(dir.path().join("points").join(spec.failure_file_name())).unwrap();
    for a in ["seed", "config", "git_revision", "machine", "pool_threads", "point_key"] {
        assert!(file.attr(a).is_ok(), "attribute {a} missing");
    }
    let g = file.group(&spec.group_name()).unwrap();
    let t: Vec<f64> = g.dataset("t").unwrap().read_raw().unwrap();
    assert!(!t.is_empty() && *t.last().unwrap() <= f.t_end, "{t:?}");
    assert!(!dir.path().join("points").join(spec.file_name()).exists(), "no finished file for a failed point");
    let csv = std::fs::read_to_string(dir.path().join("summary_failed.csv")).unwrap();
    assert_eq!(csv.lines().count(), 2, "{csv}");
    // a rerun skips both (the failure would repeat: the run is deterministic)
    let again = run(dir.path());
    assert_eq!((again.computed.clone(), again.skipped.clone()), (vec![], vec![0, 1]));
    assert_eq!((again.summary.records.clone(), again.summary.failed.clone()), (r.summary.records.clone(), r.summary.failed.clone()));
}
