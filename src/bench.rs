//! `fricjam bench`: throughput of the engine on a prepared sheared scene, raced against LAMMPS
//! on the same scene; the cost against N (`--scaling`); and speed against error over dt
//! (`--accuracy`); the stress protocol's step between walls, engine against serial step
//! (`--walls`). Everything here prints figures; nothing is a timed test.
//!
//! The race: one prepared state (random packing, relaxed, streaming profile imposed) is run
//! by the engine and, written as a scene JSON, by `reference/bench.py` on 1 and 2 MPI ranks.
//! Both sample sigma = -P_xy (kinetic part from peculiar velocities) every 100 steps at steps
//! 100, 200, ..., N, so the mean stresses are comparable (they are means of different chaotic
//! trajectories from one start: equal within their scatter, not bit for bit).

use crate::boundary::LeesEdwards;
use crate::collide::{collide, CollisionSetup};
use crate::contact::ContactLaw;
use crate::forces::Execution;
use crate::measure;
use crate::prepare;
use crate::scene::Scene;
use crate::simulation::{Simulation, DEFAULT_SKIN};
use crate::state::Particles;
use crate::stats;
use crate::walls::{WallSystem, DEFAULT_WALL_THICKNESS};
use crate::{Error, Result};
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Stress samples every this many steps (as reference/bench.py's default).
pub const SAMPLE_EVERY: u64 = 100;

/// The fewest steps of a race: two stress samples, the fewest that give an error of the mean.
pub const RACE_MIN_STEPS: u64 = 2 * SAMPLE_EVERY;

#[derive(Clone, Debug, serde::Serialize)]
pub struct BenchRequest {
    pub n: usize,
    pub phi: f64,
    pub rate: f64,
    pub dt: f64,
    pub steps: u64,
    pub seed: u64,
    pub mu: f64,
    pub skin: f64,
}

impl BenchRequest {
    pub fn validate(&self) -> Result<()> {
        prepare::check_phi(self.phi)?;
        prepare::paper_diameters(self.n)?;
        if !(self.rate >= 0.0 && self.rate.is_finite()) {
            return Err(Error::invalid("rate", self.rate, "the strain rate must be finite and >= 0"));
        }
        if !(self.dt > 0.0 && self.dt.is_finite()) {
            return Err(Error::invalid("dt", self.dt, "must be > 0"));
        }
        if self.steps == 0 {
            return Err(Error::invalid("steps", self.steps, "must be >= 1"));
        }
        if !(self.mu >= 0.0 && self.mu.is_finite()) {
            return Err(Error::invalid("mu", self.mu, "must be finite and >= 0"));
        }
        if !(self.skin > 0.0 && self.skin.is_finite()) {
            return Err(Error::invalid("skin", self.skin, "must be > 0"));
        }
        Ok(())
    }

    pub fn law(&self) -> ContactLaw {
        ContactLaw {
            mu: self.mu,
            ..ContactLaw::default()
        }
    }
}

/// The prepared scene: random packing at phi, relaxed, with the streaming profile.
pub fn prepare_scene(req: &BenchRequest) -> Result<Simulation> {
    req.validate()?;
    let (p, b) = prepare::random_packing(req.n, req.phi, req.seed)?;
    start(p, b, req)
}

fn start(mut p: Particles, mut b: LeesEdwards, req: &BenchRequest) -> Result<Simulation> {
    b.shear_rate = req.rate;
    prepare::impose_profile(&mut p, req.rate);
    Simulation::new(p, b, req.law(), req.dt, req.skin)
}

/// What one engine run measured.
#[derive(Clone, Debug, serde::Serialize)]
pub struct EngineRun {
    pub steps: u64,
    pub wall_s: f64,
    /// CPU seconds of the process (user + system, all threads, 10 ms ticks) during the run:
    /// about threads x wall_s when the machine is not shared.
    pub cpu_s: f64,
    pub atom_steps_per_s: f64,
    pub sigma_mean: f64,
    pub sigma_sem: f64,
    pub samples: usize,
    pub list_builds: u64,
    pub pairs_listed: usize,
    /// FNV-1a hash of the final positions, velocities, spins, forces and ids: equal hashes
    /// for different thread counts show the runs are bit-identical.
    pub state_hash: String,
    /// Each thread's busy and waiting microseconds a step inside the run's parallel regions
    /// ([`crate::team::ThreadAccount`]; the list builds and samples between them not counted).
    pub thread_busy_wait_us_per_step: Option<Vec<[f64; 2]>>,
}

/// Run `steps` steps, sampling sigma every [`SAMPLE_EVERY`] steps; the wall time includes
/// the samples (about 1 % of the steps) but not the preparation.
pub fn run_engine(sim: &mut Simulation, steps: u64) -> Result<EngineRun> {
    let mut tally = Tally::new(sim, steps);
    tally.run(sim, steps)?;
    Ok(tally.finish(sim))
}

/// Steps of one turn when two engine runs alternate ([`race`]): a multiple of
/// [`SAMPLE_EVERY`], so each run samples at the same steps as in one piece.
pub const TURN_STEPS: u64 = 500;

/// An engine run in progress: its samples and the clocks of the stretches run so far.
struct Tally {
    steps: u64,
    wall_s: f64,
    cpu_s: f64,
    sigma: Vec<f64>,
    builds0: u64,
    account0: crate::team::ThreadAccount,
}

impl Tally {
    fn new(sim: &Simulation, steps: u64) -> Self {
        let account0 = sim.list.work.cut.account.clone();
        Tally { steps: 0, wall_s: 0.0, cpu_s: 0.0, sigma: Vec::with_capacity((steps / SAMPLE_EVERY) as usize + 1), builds0: sim.list.builds, account0 }
    }

    /// Run `steps` more steps, timed.
    fn run(&mut self, sim: &mut Simulation, steps: u64) -> Result<()> {
        let cpu0 = process_cpu_s();
        let t = Instant::now();
        let sigma = &mut self.sigma;
        sim.run_sampled(steps, SAMPLE_EVERY, |s| {
            sigma.push(measure::stress(s).shear());
            Ok(())
        })?;
        self.wall_s += t.elapsed().as_secs_f64();
        self.cpu_s += process_cpu_s() - cpu0;
        self.steps += steps;
        Ok(())
    }

    fn finish(self, sim: &Simulation) -> EngineRun {
        let me = stats::mean_error(&self.sigma, stats_blocks(self.sigma.len()));
        EngineRun {
            steps: self.steps,
            wall_s: self.wall_s,
            cpu_s: self.cpu_s,
            atom_steps_per_s: sim.particles.len() as f64 * self.steps as f64 / self.wall_s,
            sigma_mean: me.mean,
            sigma_sem: me.sem,
            samples: self.sigma.len(),
            list_builds: sim.list.builds - self.builds0,
            pairs_listed: sim.list.len(),
            state_hash: state_hash(sim),
            thread_busy_wait_us_per_step: sim.list.work.cut.account.per_step_since(&self.account0),
        }
    }
}

/// Two engine runs of `steps` steps each (`a` on the pool's threads, `b` on one, say), taking
/// turns of [`TURN_STEPS`]: each turn of one sits next to a turn of the other, so a drift of
/// the machine's speed over the minutes falls on both alike and their ratio is fair. After
/// each pair of turns, a turn of `threads` independent copies of `b` at once, one thread each
/// (`copies_turn`), then [`machine_speedup`], [`machine_throughput_speedup`] and
/// [`copies_speedup`] on `threads` threads.
/// The pairs alternate their order (a then b, then b then a): the turn right after the probes
/// may run slower (on the Zen 3 machine with the engine of 8c52cb6, in one process, 24 pairs
/// of turns with both probes between them, the threaded turn first gave the lower two-thread
/// speed-up in 6 of 7 runs, by 0.04-0.12), so each run takes that place in half of its turns.
pub fn run_engines_in_turns(a: &mut Simulation, b: &mut Simulation, steps: u64, threads: usize) -> Result<Turns> {
    let (mut ta, mut tb) = (Tally::new(a, steps), Tally::new(b, steps));
    let (mut done, mut probes, mut throughput_probes, mut copies) = (0, Vec::new(), Vec::new(), Vec::new());
    let mut free: Vec<Simulation> = (0..threads).map(|_| b.clone().with_execution(Execution::Serial)).collect();
    let (mut free_s, mut by_turn) = (0.0, Vec::new());
    while done < steps {
        let turn = TURN_STEPS.min(steps - done);
        let (wa, wb) = (ta.wall_s, tb.wall_s);
        let (account_a, account_b) = (a.list.work.cut.account.clone(), b.list.work.cut.account.clone());
        if probes.len() % 2 == 0 {
            ta.run(a, turn)?;
            tb.run(b, turn)?;
        } else {
            tb.run(b, turn)?;
            ta.run(a, turn)?;
        }
        let (turn_a, turn_b) = (ta.wall_s - wa, tb.wall_s - wb);
        let copies_s = copies_turn(&mut free, turn)?;
        free_s += copies_s;
        probes.push(machine_speedup(threads));
        let throughput = machine_throughput_speedup(threads);
        throughput_probes.push(throughput);
        by_turn.push(TurnRecord {
            thread_speedup: turn_b / turn_a,
            copies_speedup: threads as f64 * turn_b / copies_s,
            machine_throughput_speedup: throughput,
            busy_wait_us_per_step: a.list.work.cut.account.per_step_since(&account_a).unwrap_or_default(),
            one_thread_busy_us_per_step: b.list.work.cut.account.per_step_since(&account_b).and_then(|t| t.first().map(|t| t[0])),
        });
        copies.push(copies_speedup(b, threads, COPY_STEPS)?);
        done += turn;
    }
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len().max(1) as f64;
    Ok(Turns {
        copies_in_turns_speedup: threads as f64 * tb.wall_s / free_s,
        a: ta.finish(a),
        b: tb.finish(b),
        machine_speedup: mean(&probes),
        machine_throughput_speedup: mean(&throughput_probes),
        copies_speedup: mean(&copies),
        by_turn,
    })
}

/// One pair of turns of [`run_engines_in_turns`], with the turn of copies after it: where a
/// low speed-up came from. Where both threads' busy time a step nearly doubles while their
/// waits stay small and the one-thread turn beside it keeps its pace, the two threads shared
/// one core's time for that turn (on a virtual machine, its two CPUs on one physical core).
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize)]
pub struct TurnRecord {
    /// The one-thread turn's wall time over the threaded turn's.
    pub thread_speedup: f64,
    /// `threads` x the one-thread turn's wall time over the turn of copies' wall time.
    pub copies_speedup: f64,
    /// [`machine_throughput_speedup`] right after the copies.
    pub machine_throughput_speedup: f64,
    /// Each thread's `[busy, waiting]` microseconds a step inside the threaded turn's regions
    /// (empty if the account started anew in the turn).
    pub busy_wait_us_per_step: Vec<[f64; 2]>,
    /// The one-thread turn's busy microseconds a step inside its regions.
    pub one_thread_busy_us_per_step: Option<f64>,
}

/// What [`run_engines_in_turns`] measured.
pub struct Turns {
    pub a: EngineRun,
    pub b: EngineRun,
    /// The means of the probes after each pair of turns.
    pub machine_speedup: f64,
    pub machine_throughput_speedup: f64,
    pub copies_speedup: f64,
    /// threads x (b's wall time) / (the copies' turns' wall time): what `threads` independent
    /// one-thread copies of `b` gave over `b` alone in the same turns, timed as `b` is (each
    /// turn to the last copy's end, the samples included): the engine's ceiling measured the
    /// way the engine is.
    pub copies_in_turns_speedup: f64,
    /// Each pair of turns in detail, in order; its `thread_speedup` is the wall time of `b` over
    /// that of `a` (a's speed-up in that pair): how much the machine moved during the runs.
    pub by_turn: Vec<TurnRecord>,
}

/// One turn of `copies` (one-thread engines) at once, each on a new thread of its own, run as
/// [`Tally::run`] runs a turn (its stress samples included): the wall seconds from their common
/// start to the last one's end. A copy's failure is returned.
fn copies_turn(copies: &mut [Simulation], steps: u64) -> Result<f64> {
    let failure = std::sync::Mutex::new(None);
    let seconds = seconds_at_once(copies.iter_mut().collect(), |c| c, |c| {
        let mut tally = Tally::new(c, steps);
        if let Err(e) = tally.run(c, steps) {
            failure.lock().unwrap_or_else(|p| p.into_inner()).get_or_insert(e);
        }
    });
    match failure.into_inner().unwrap_or_else(|p| p.into_inner()) {
        Some(e) => Err(e),
        None => Ok(seconds),
    }
}

/// Steps of each run of [`copies_speedup`]: a tenth of a turn. With both probes after each pair
/// of turns, a threaded race takes about half as long again as its engine runs (measured on
/// the development machine: 1.9 s of probes beside 3.3 s of turns), all outside the timings.
pub const COPY_STEPS: u64 = TURN_STEPS / 10;

/// Steps each copy of [`copies_speedup`] runs on its own thread before it is timed, so that its
/// data is in that core's caches, as the engine's pieces are in a running region.
const COPY_WARM_STEPS: u64 = 20;

/// The wall seconds of `work` on each of `threads` new threads at once, from a common start
/// after each thread's `setup` to the last one's end: the spawn, the set-up and the join are
/// not timed (on the development machine a spawn and join cost about 0.2 ms, several percent
/// of a probe of a few ms, which made two threads look slower than they are).
fn seconds_on_threads<S>(threads: usize, setup: impl Fn() -> S + Sync, work: impl Fn(&mut S) + Sync) -> f64 {
    seconds_at_once(vec![(); threads], |()| setup(), work)
}

/// As [`seconds_on_threads`], one thread for each of `inputs`, whose state `setup` makes from
/// its input on that thread.
fn seconds_at_once<T: Send, S>(inputs: Vec<T>, setup: impl Fn(T) -> S + Sync, work: impl Fn(&mut S) + Sync) -> f64 {
    let start = std::sync::Barrier::new(inputs.len());
    let ends: Vec<f64> = std::thread::scope(|s| {
        let handles: Vec<_> = inputs
            .into_iter()
            .map(|input| {
                let (start, setup, work) = (&start, &setup, &work);
                s.spawn(move || {
                    let mut state = setup(input);
                    start.wait();
                    let t = Instant::now();
                    work(&mut state);
                    t.elapsed().as_secs_f64()
                })
            })
            .collect();
        handles.into_iter().map(|h| h.join().unwrap_or_else(|e| std::panic::resume_unwind(e))).collect()
    });
    ends.into_iter().fold(0.0, f64::max)
}

/// threads x t(1) / t(threads) from `seconds(n)` on n threads, each time the least of
/// `rounds`, taken alternately so that a drift of the machine falls on both alike.
fn speedup_of(threads: usize, rounds: usize, seconds: impl Fn(usize) -> f64) -> f64 {
    let (mut one, mut many) = (f64::INFINITY, f64::INFINITY);
    for _ in 0..rounds {
        one = one.min(seconds(1));
        many = many.min(seconds(threads));
    }
    threads as f64 * one / many
}

/// What `threads` threads give over one on this very scene when they share nothing: `threads`
/// independent one-thread copies of `sim` run `steps` steps at once, one thread each, against
/// one copy alone (on a thread of its own too), each copy made and warmed on its thread
/// (`COPY_WARM_STEPS`, 20 steps) before the common start. This is the ceiling of the engine's thread
/// speed-up on this machine now (the same work and data per core, no barriers, no halo); the
/// engine's own speed-up falls short of it by what its synchronisation and shared data cost.
/// A copy's failure (a state gone non-finite) is returned.
pub fn copies_speedup(sim: &Simulation, threads: usize, steps: u64) -> Result<f64> {
    let failure = std::sync::Mutex::new(None);
    let keep_failure = |run: Result<()>| {
        if let Err(e) = run {
            failure.lock().unwrap_or_else(|p| p.into_inner()).get_or_insert(e);
        }
    };
    let setup = || {
        let mut c = sim.clone();
        c.execution = Execution::Serial;
        keep_failure(c.run(COPY_WARM_STEPS));
        c
    };
    let work = |c: &mut Simulation| keep_failure(c.run(steps));
    let speedup = speedup_of(threads, 2, |n| seconds_on_threads(n, setup, work));
    match failure.into_inner().unwrap_or_else(|p| p.into_inner()) {
        Some(e) => Err(e),
        None => Ok(speedup),
    }
}

/// Rounds of the probe's arithmetic: a few ms on one core of the development machine.
const PROBE_ROUNDS: usize = 200_000;

/// The probe's fixed register arithmetic (no memory traffic beyond L1, no sharing): 32 short
/// chains, each round's values stored and reloaded, so it waits on latencies and leaves most of
/// a core's floating-point units idle; two threads on one physical core still run it at nearly
/// full speed each.
fn probe_work() {
    let mut a = [1.0f64; 32];
    for _ in 0..PROBE_ROUNDS {
        for v in a.iter_mut() {
            *v = *v * 0.999_999_9 + 1e-9;
        }
        a = std::hint::black_box(a);
    }
}

/// Rounds of the throughput probe: about 2 ms on one core of the Zen 5 machine.
const THROUGHPUT_PROBE_ROUNDS: usize = 600_000;

/// Arithmetic that keeps a core's floating-point units busy: 128 independent chains (16 AVX-512
/// or 32 AVX2 registers), nothing beyond L1, no sharing. Two threads on two cores run it at full
/// speed each; two on one physical core (the host's SMT siblings, which a guest is not told of)
/// share its units. On the Zen 5 machine, in the two races where two copies of the race's scene
/// at once gave only 1.33 and 1.38x one, this probe gave 1.14 and 1.20x while [`probe_work`] gave
/// 1.81 and 1.84x (thirty-first session, docs/speed-log.md).
fn throughput_probe_work() {
    let mut a = std::hint::black_box([1.0f64; 128]);
    let (m, c) = std::hint::black_box((0.999_999_9, 1e-9));
    for _ in 0..THROUGHPUT_PROBE_ROUNDS {
        for v in a.iter_mut() {
            *v = *v * m + c;
        }
    }
    std::hint::black_box(a);
}

/// As [`machine_speedup`], on `throughput_probe_work`: what `threads` threads give over one
/// where each needs a whole core's arithmetic.
pub fn machine_throughput_speedup(threads: usize) -> f64 {
    speedup_of(threads, 3, |n| seconds_on_threads(n, || (), |_| throughput_probe_work()))
}

/// What `threads` threads of independent arithmetic give over one on this machine now:
/// threads x t(1) / t(threads), `threads` on free cores. It tells a thread speed-up the engine
/// could not reach (cores shared with other guests of a virtual machine, or throttled) from
/// one it lost itself. Each time is the least of three, taken alternately, so that a
/// scheduler tick in one probe does not count.
pub fn machine_speedup(threads: usize) -> f64 {
    speedup_of(threads, 3, |n| seconds_on_threads(n, || (), |_| probe_work()))
}

/// utime + stime of this process from /proc/self/stat, seconds (NaN if unavailable).
pub fn process_cpu_s() -> f64 {
    let Ok(s) = std::fs::read_to_string("/proc/self/stat") else {
        return f64::NAN;
    };
    // fields after the parenthesised command name; utime and stime are fields 14 and 15
    let rest = &s[s.rfind(')').map_or(0, |k| k + 1)..];
    let f: Vec<&str> = rest.split_whitespace().collect();
    let tick = |i: usize| f.get(i).and_then(|v| v.parse::<f64>().ok()).unwrap_or(f64::NAN);
    (tick(11) + tick(12)) / 100.0
}

fn stats_blocks(samples: usize) -> usize {
    (samples / 5).clamp(2, 20)
}

/// FNV-1a over the bits of the state, in index order.
pub fn state_hash(sim: &Simulation) -> String {
    let p = &sim.particles;
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    let mut eat = |v: u64| {
        for byte in v.to_le_bytes() {
            h ^= byte as u64;
            h = h.wrapping_mul(0x0100_0000_01b3);
        }
    };
    for a in [&p.x, &p.y, &p.vx, &p.vy, &p.omega, &p.fx, &p.fy, &p.torque] {
        a.iter().for_each(|x| eat(x.to_bits()));
    }
    p.id.iter().for_each(|&i| eat(i as u64));
    format!("{h:016x}")
}

/// What one reference/bench.py run reported.
#[derive(Clone, Debug, serde::Serialize)]
pub struct LammpsRun {
    pub ranks: usize,
    pub atom_steps_per_s: f64,
    pub loop_s: f64,
    pub sigma_mean: f64,
    pub samples: usize,
}

/// The folder holding bench.py: ./reference if present, else the crate's own.
pub fn reference_dir() -> PathBuf {
    let here = PathBuf::from("reference");
    if here.join("bench.py").exists() {
        return here;
    }
    Path::new(env!("CARGO_MANIFEST_DIR")).join("reference")
}

/// Run LAMMPS on `scene` for `steps` steps on `ranks` MPI ranks via reference/bench.py, with
/// `neighbor skin bin`.
pub fn run_lammps(scene: &Path, steps: u64, ranks: usize, skin: f64) -> Result<LammpsRun> {
    let script = reference_dir().join("bench.py");
    let out = std::process::Command::new("python3")
        .arg(&script)
        .arg(scene)
        .args(["--steps", &steps.to_string(), "--ranks", &ranks.to_string()])
        .args(["--sample-every", &SAMPLE_EVERY.to_string(), "--skin", &skin.to_string(), "--json"])
        .output()
        .map_err(|e| Error::Other(format!("cannot run python3 {}: {e}", script.display())))?;
    if !out.status.success() {
        return Err(Error::Other(format!(
            "{} --ranks {ranks} failed ({}): {} (is the LAMMPS venv set up? reference/setup_venv.sh)",
            script.display(),
            out.status,
            String::from_utf8_lossy(&out.stderr).trim()
        )));
    }
    let text = String::from_utf8_lossy(&out.stdout);
    let v: serde_json::Value = serde_json::from_str(text.trim().lines().last().unwrap_or(""))
        .map_err(|e| Error::Other(format!("bench.py printed no JSON ({e}): {text}")))?;
    let num = |k: &str| v.get(k).and_then(|x| x.as_f64()).unwrap_or(f64::NAN);
    Ok(LammpsRun {
        ranks,
        atom_steps_per_s: num("atom_steps_per_s"),
        loop_s: num("loop_s"),
        sigma_mean: num("sigma_mean"),
        samples: num("n_samples") as usize,
    })
}

/// A rank count's two LAMMPS runs in the race, before and after the engine's.
#[derive(Clone, Debug)]
struct LammpsPair {
    ranks: usize,
    /// The mean of the two runs' throughputs.
    atom_steps_per_s: f64,
    before_after: [f64; 2],
    /// Both runs' mean shear stress (the same input on the same ranks).
    sigma_before_after: [f64; 2],
}

impl LammpsPair {
    fn of(before: LammpsRun, after: &LammpsRun) -> Self {
        let both = [before.atom_steps_per_s, after.atom_steps_per_s];
        LammpsPair {
            ranks: before.ranks,
            atom_steps_per_s: 0.5 * (both[0] + both[1]),
            before_after: both,
            sigma_before_after: [before.sigma_mean, after.sigma_mean],
        }
    }
}

/// The race's scene for LAMMPS, in a folder of its own that goes when this does.
struct LammpsScene {
    dir: PathBuf,
    path: PathBuf,
}

impl LammpsScene {
    fn write(sim: &Simulation, req: &BenchRequest) -> Result<Self> {
        let dir = std::env::temp_dir().join(format!("fricjam-bench-{}", std::process::id()));
        std::fs::create_dir_all(&dir)?;
        let scene = LammpsScene { path: dir.join("bench_scene.json"), dir };
        Scene::from_simulation(sim, "bench_scene", "fricjam bench: prepared sheared packing", req.steps, req.steps).save(&scene.path)?;
        Ok(scene)
    }
}

impl Drop for LammpsScene {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.dir);
    }
}

/// The race: LAMMPS on 1 and 2 ranks, the engine, and LAMMPS on 2 and 1 ranks again, all from
/// the same prepared state.
#[derive(Clone, Debug, serde::Serialize)]
pub struct Race {
    pub n: usize,
    pub steps: u64,
    pub threads: usize,
    /// The Verlet skin of both codes (LAMMPS `neighbor skin bin`).
    pub skin: f64,
    pub engine_atom_steps_per_s: f64,
    pub engine_sigma_mean: f64,
    pub engine_sigma_sem: f64,
    pub engine_wall_s: f64,
    pub engine_cpu_s: f64,
    pub engine_list_builds: u64,
    pub engine_pairs_listed: usize,
    pub engine_state_hash: String,
    pub lammps_1rank_atom_steps_per_s: Option<f64>,
    pub lammps_2rank_atom_steps_per_s: Option<f64>,
    /// Each rank count's throughput in its run before the engine's and in its run after; the
    /// `_atom_steps_per_s` figures above are their means.
    pub lammps_1rank_before_after: Option<[f64; 2]>,
    pub lammps_2rank_before_after: Option<[f64; 2]>,
    /// The mean shear stress of the run before the engine's, and of both runs (the same input
    /// on the same ranks: equal where LAMMPS is deterministic, as it was in every race so far).
    pub lammps_1rank_sigma_mean: Option<f64>,
    pub lammps_2rank_sigma_mean: Option<f64>,
    pub lammps_1rank_sigma_before_after: Option<[f64; 2]>,
    pub lammps_2rank_sigma_before_after: Option<[f64; 2]>,
    pub ratio_vs_best_lammps: Option<f64>,
    /// With more than one thread: the same scene on one thread in the same invocation, in
    /// turns with the threaded run ([`run_engines_in_turns`]), and the threaded run's speed-up
    /// over it. Equal state hashes show the two runs are bit-identical.
    pub engine_1thread_atom_steps_per_s: Option<f64>,
    pub engine_1thread_state_hash: Option<String>,
    pub thread_speedup: Option<f64>,
    /// The speed-up in each pair of turns, in order (`thread_speedup` is that of their sums):
    /// its spread is the machine's drift during the race. Empty on one thread.
    pub thread_speedup_by_turns: Vec<f64>,
    /// Each pair of turns in detail, in order: the speed-up, the copies' turn after it and the
    /// threads' busy and waiting time ([`TurnRecord`]). Empty on one thread.
    pub turns: Vec<TurnRecord>,
    /// [`machine_speedup`] after each pair of turns, averaged: what the machine itself gave
    /// `threads` threads over one meanwhile.
    pub machine_thread_speedup: Option<f64>,
    /// [`machine_throughput_speedup`] after each pair of turns, averaged: the same where each
    /// thread needs a whole core's arithmetic (below the one above where the machine's two
    /// CPUs share a physical core).
    pub machine_throughput_thread_speedup: Option<f64>,
    /// [`copies_speedup`] after each pair of turns, averaged: what `threads` independent
    /// copies of this scene gave over one meanwhile, each figure the least of two short runs
    /// each way (the ceiling of `thread_speedup` in the machine's quiet moments).
    pub copies_thread_speedup: Option<f64>,
    /// `threads` independent one-thread copies of this scene at once, a turn of them after
    /// each pair of turns, over the one-thread run (`Turns::copies_in_turns_speedup`): the
    /// ceiling of `thread_speedup` timed the way it is.
    pub copies_in_turns_thread_speedup: Option<f64>,
    /// Each thread's first particle, then N, in the threaded run's last region: the cut follows
    /// the threads' measured speeds ([`crate::team::ThreadCut`]).
    pub engine_thread_cut: Vec<usize>,
    /// Each thread's `[busy, waiting]` microseconds a step inside the engine's parallel regions
    /// (the list builds and samples between them not counted), and the one-thread run's busy
    /// microseconds a step: where the threads' speed-up goes.
    pub engine_thread_busy_wait_us_per_step: Option<Vec<[f64; 2]>>,
    pub engine_1thread_busy_us_per_step: Option<f64>,
    pub prepare_s: f64,
}

pub fn race(req: &BenchRequest, against_lammps: bool, threads: usize) -> Result<Race> {
    if req.steps < RACE_MIN_STEPS {
        return Err(Error::invalid(
            "steps",
            req.steps,
            format!("the race samples the stress every {SAMPLE_EVERY} steps and needs two samples for a mean with an error: give at least {RACE_MIN_STEPS} (e.g. --steps 10000)"),
        ));
    }
    let t0 = Instant::now();
    let mut sim = prepare_scene(req)?;
    if threads == 1 {
        sim.execution = Execution::Serial;
    }
    let prepare_s = t0.elapsed().as_secs_f64();
    // LAMMPS runs before the engine (1 rank, then 2) and after it (2, then 1) on the prepared
    // scene: each rank count's two runs sit symmetrically around the engine's, so a linear
    // drift of the machine falls on both codes alike (the mean of the two is reported)
    let scene = if against_lammps { Some(LammpsScene::write(&sim, req)?) } else { None };
    let lammps_pass = |ranks: [usize; 2]| -> Result<Vec<LammpsRun>> {
        let Some(scene) = &scene else { return Ok(Vec::new()) };
        // LAMMPS lists with the engine's skin: both are fastest near it (README, "Time step and skin")
        ranks.iter().map(|&r| run_lammps(&scene.path, req.steps, r, req.skin)).collect()
    };
    let before = lammps_pass([1, 2])?;
    let (e, single) = if threads > 1 {
        let mut one = sim.clone();
        one.execution = Execution::Serial;
        let turns = run_engines_in_turns(&mut sim, &mut one, req.steps, threads)?;
        let probes = ([turns.machine_speedup, turns.machine_throughput_speedup], turns.copies_speedup, turns.copies_in_turns_speedup, turns.by_turn);
        (turns.a, Some((turns.b, probes)))
    } else {
        (run_engine(&mut sim, req.steps)?, None)
    };
    let after = lammps_pass([2, 1])?;
    drop(scene);
    let lammps: Vec<LammpsPair> = before.into_iter().filter_map(|b| after.iter().find(|a| a.ranks == b.ranks).map(|a| LammpsPair::of(b, a))).collect();
    let (single, probes) = single.unzip();
    let one_busy = single.as_ref().and_then(|s| s.thread_busy_wait_us_per_step.as_ref()).and_then(|t| t.first()).map(|t| t[0]);
    let (machine, machine_throughput, copies, copies_in_turns, turn_records) = match probes {
        Some(([m, mt], c, ct, t)) => (Some(m), Some(mt), Some(c), Some(ct), t),
        None => (None, None, None, None, Vec::new()),
    };
    let best = lammps.iter().map(|l| l.atom_steps_per_s).fold(f64::NAN, f64::max);
    let get = |r: usize, f: fn(&LammpsPair) -> f64| lammps.iter().find(|l| l.ranks == r).map(f);
    let get_both = |r: usize, f: fn(&LammpsPair) -> [f64; 2]| lammps.iter().find(|l| l.ranks == r).map(f);
    Ok(Race {
        n: req.n,
        steps: req.steps,
        threads,
        skin: req.skin,
        engine_atom_steps_per_s: e.atom_steps_per_s,
        engine_sigma_mean: e.sigma_mean,
        engine_sigma_sem: e.sigma_sem,
        engine_wall_s: e.wall_s,
        engine_cpu_s: e.cpu_s,
        engine_list_builds: e.list_builds,
        engine_pairs_listed: e.pairs_listed,
        engine_state_hash: e.state_hash,
        lammps_1rank_atom_steps_per_s: get(1, |l| l.atom_steps_per_s),
        lammps_2rank_atom_steps_per_s: get(2, |l| l.atom_steps_per_s),
        lammps_1rank_before_after: get_both(1, |l| l.before_after),
        lammps_2rank_before_after: get_both(2, |l| l.before_after),
        lammps_1rank_sigma_before_after: get_both(1, |l| l.sigma_before_after),
        lammps_2rank_sigma_before_after: get_both(2, |l| l.sigma_before_after),
        lammps_1rank_sigma_mean: get(1, |l| l.sigma_before_after[0]),
        lammps_2rank_sigma_mean: get(2, |l| l.sigma_before_after[0]),
        ratio_vs_best_lammps: if against_lammps { Some(e.atom_steps_per_s / best) } else { None },
        engine_1thread_atom_steps_per_s: single.as_ref().map(|s| s.atom_steps_per_s),
        thread_speedup: single.as_ref().map(|s| e.atom_steps_per_s / s.atom_steps_per_s),
        thread_speedup_by_turns: turn_records.iter().map(|t| t.thread_speedup).collect(),
        turns: turn_records,
        engine_1thread_state_hash: single.map(|s| s.state_hash),
        machine_thread_speedup: machine,
        machine_throughput_thread_speedup: machine_throughput,
        copies_thread_speedup: copies,
        copies_in_turns_thread_speedup: copies_in_turns,
        engine_thread_cut: sim.list.work.cut.starts().to_vec(),
        engine_thread_busy_wait_us_per_step: e.thread_busy_wait_us_per_step.clone(),
        engine_1thread_busy_us_per_step: one_busy,
        prepare_s,
    })
}

/// Steps between two samples of the stress protocol at its defaults (sample_interval 1, dt
/// 0.05): the engine's stretches in [`walls`].
pub const WALL_STRETCH: u64 = 20;

/// `--walls SIGMA`: the stress protocol's step. The prepared scene is cut into rough walls
/// with sigma on the top wall ([`WallSystem::from_sheared`]), then run in the engine's regions
/// ([`WallSystem::run`], in stretches of [`WALL_STRETCH`] steps as the protocol runs them) and
/// by the serial step ([`WallSystem::step`]), in turns of [`TURN_STEPS`] so that the
/// machine's drift falls on both alike.
#[derive(Clone, Debug, serde::Serialize)]
pub struct WallsBench {
    pub n: usize,
    pub n_bulk: usize,
    pub sigma: f64,
    pub steps: u64,
    pub threads: usize,
    pub engine_atom_steps_per_s: f64,
    pub serial_atom_steps_per_s: f64,
    /// engine over serial, in the same invocation.
    pub speedup: f64,
    /// [`state_hash`] of both at the end (equal: bit-identical), and the top wall's state.
    pub engine_state_hash: String,
    pub serial_state_hash: String,
    pub same_wall: bool,
    /// gamma_dot = V / h at the end, and the list builds on the way.
    pub shear_rate_end: f64,
    pub list_builds: u64,
}

pub fn walls(req: &BenchRequest, sigma: f64, threads: usize) -> Result<WallsBench> {
    let mut sim = prepare_scene(req)?;
    sim.execution = if threads == 1 { Execution::Serial } else { Execution::Parallel };
    let mut engine = WallSystem::from_sheared(sim, DEFAULT_WALL_THICKNESS, sigma)?;
    let mut serial = engine.clone();
    let builds0 = engine.sim.list.builds;
    let (mut engine_s, mut serial_s, mut done) = (0.0, 0.0, 0);
    let mut trace = Vec::new();
    while done < req.steps {
        let turn = TURN_STEPS.min(req.steps - done);
        let t = Instant::now();
        let mut left = turn;
        while left > 0 {
            let stretch = WALL_STRETCH.min(left);
            trace.clear();
            engine.run(stretch, &mut trace)?;
            left -= stretch;
        }
        engine_s += t.elapsed().as_secs_f64();
        let t = Instant::now();
        for _ in 0..turn {
            serial.step()?;
        }
        serial_s += t.elapsed().as_secs_f64();
        done += turn;
    }
    let atom_steps = req.n as f64 * req.steps as f64;
    let wall_bits = |w: &WallSystem| [w.velocity, w.displacement, w.wall_force].map(f64::to_bits);
    Ok(WallsBench {
        n: req.n,
        n_bulk: engine.geometry.n_bulk,
        sigma,
        steps: req.steps,
        threads,
        engine_atom_steps_per_s: atom_steps / engine_s,
        serial_atom_steps_per_s: atom_steps / serial_s,
        speedup: serial_s / engine_s,
        engine_state_hash: state_hash(&engine.sim),
        serial_state_hash: state_hash(&serial.sim),
        same_wall: wall_bits(&engine) == wall_bits(&serial),
        shear_rate_end: engine.shear_rate(),
        list_builds: engine.sim.list.builds - builds0,
    })
}

/// One row of `--scaling`.
#[derive(Clone, Debug, serde::Serialize)]
pub struct ScalingRow {
    pub n: usize,
    /// Steps timed in all rounds together (rounds x repeats x window).
    pub steps: u64,
    /// How many times a round runs the window (from the warmed state each time), so that a
    /// round times about as many atom-steps at every size ([`ScalingPlan::window_repeats`]).
    pub window_repeats: u64,
    /// The best round's throughput (the least disturbed by the machine's drift).
    pub atom_steps_per_s: f64,
    /// Each round's throughput, in order.
    pub rounds_atom_steps_per_s: Vec<f64>,
    /// Heap bytes of the simulation state (Vec capacities) per particle.
    pub bytes_per_particle: f64,
    /// List builds in one run of the window (the same in every repeat).
    pub list_builds: u64,
    pub pairs_per_particle: f64,
    /// Seconds to prepare the size and run its warm-up.
    pub prepare_s: f64,
    /// State hash at the window's end: the same for every repeat of every round.
    pub window_state_hash: String,
    /// Whether the pair pass prefetched at this size, and whether it closed the particles
    /// (the sweep) ([`crate::team::beyond_cache_from`]).
    pub prefetch: bool,
    pub sweep: bool,
}

pub const SCALING_N: [usize; 5] = [2000, 8000, 32000, 128000, 512000];

/// Rounds of `--scaling`: each round runs every size once, so that a drift of the machine's
/// speed over the minutes (±15 % on the development machine) falls on all sizes alike; the
/// order alternates ([`scaling_order`]). Odd, so that the rounds' ratios have a middle one.
pub const SCALING_ROUNDS: usize = 5;

/// The order in which round `round` (from 0) runs `count` sizes: ascending in even rounds,
/// descending in odd ones, so that a drift within a round favours the small sizes in one
/// round and the large ones in the next.
pub fn scaling_order(round: usize, count: usize) -> Vec<usize> {
    if round.is_multiple_of(2) {
        (0..count).collect()
    } else {
        (0..count).rev().collect()
    }
}

/// Throughput at N = `small` over throughput at N = `large` in a `--scaling` run.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct ScalingRatio {
    /// Round by round (the two measured in the same round, seconds apart), in round order.
    pub by_round: Vec<f64>,
    /// The middle one of `by_round`.
    pub median_of_rounds: f64,
    /// From each size's best round.
    pub best_rounds: f64,
}

/// The [`ScalingRatio`] of sizes `small` and `large`; `None` unless both are in `rows`.
pub fn scaling_ratio(rows: &[ScalingRow], small: usize, large: usize) -> Option<ScalingRatio> {
    let row = |n: usize| rows.iter().find(|r| r.n == n);
    let (a, b) = (row(small)?, row(large)?);
    let by_round: Vec<f64> = a.rounds_atom_steps_per_s.iter().zip(&b.rounds_atom_steps_per_s).map(|(x, y)| x / y).collect();
    let (_, median_of_rounds, _) = spread(&by_round)?;
    Some(ScalingRatio { by_round, median_of_rounds, best_rounds: a.atom_steps_per_s / b.atom_steps_per_s })
}

/// Least, median (the upper one of an even count) and most of `v`, if any.
pub fn spread(v: &[f64]) -> Option<(f64, f64, f64)> {
    let mut s = v.to_vec();
    s.sort_by(f64::total_cmp);
    Some((*s.first()?, s[s.len() / 2], *s.last()?))
}

/// Steps every size runs, untimed, before its window. From the relaxed start the first list
/// build comes at about 900 steps and the contact number rises from 2.2 to 2.7 by 1000 (the
/// race's scene, and its tiles, which follow the same trajectory); timed from the start, the
/// largest sizes ran only that transient, without a build, while 8000 disks ran 18750 steps
/// with 96 (before the nineteenth session).
pub const SCALING_WARMUP_STEPS: u64 = 1000;

/// Steps of the timed window after the warm-up: every round runs every size over this same
/// stretch of its trajectory, from a copy of the warmed state, so all sizes are timed on the
/// same physics (two list builds of the race scene's trajectory fall in it).
pub const SCALING_WINDOW_STEPS: u64 = 500;

/// How [`scaling_with`] measures: warm-up and window steps, rounds, and the atom-steps a
/// round times at each size (at least).
#[derive(Clone, Copy, Debug, serde::Serialize)]
pub struct ScalingPlan {
    pub warmup_steps: u64,
    pub window_steps: u64,
    pub rounds: usize,
    pub atom_steps_per_round: f64,
}

/// The plan of `fricjam bench --scaling`: about 3e7 atom-steps a round and size (about a
/// second), so a round's time is well above the machine's millisecond jitter.
pub const SCALING_PLAN: ScalingPlan = ScalingPlan { warmup_steps: SCALING_WARMUP_STEPS, window_steps: SCALING_WINDOW_STEPS, rounds: SCALING_ROUNDS, atom_steps_per_round: 3e7 };

impl ScalingPlan {
    /// Runs of the window a round times for n particles: enough for
    /// [`ScalingPlan::atom_steps_per_round`], at least one (512000 disks: one window of 2.6e8).
    pub fn window_repeats(&self, n: usize) -> u64 {
        (self.atom_steps_per_round / (n as f64 * self.window_steps as f64)).ceil().max(1.0) as u64
    }
}

/// Throughput against N ([`scaling_with`] and [`SCALING_PLAN`]).
pub fn scaling(req: &BenchRequest, sizes: &[usize], serial: bool) -> Result<Vec<ScalingRow>> {
    scaling_with(req, sizes, serial, SCALING_PLAN)
}

/// Throughput against N. N = 2000 and 8000 are prepared directly; larger N tile the relaxed
/// periodic 8000-disk packing k x k times (still relaxed and periodic; preparing 512000 disks
/// by steepest descent would dominate the run), then the list sort gives the same locality.
/// Every size is prepared and sheared for the plan's warm-up first; then the plan's rounds, in
/// the order of [`scaling_order`], each time every size over the same window of steps from a
/// copy of its warmed state ([`ScalingPlan::window_repeats`] times); each row keeps its
/// rounds' throughputs in round order. A repeat that ends in another state than the first is
/// an error (the engine is deterministic).
pub fn scaling_with(req: &BenchRequest, sizes: &[usize], serial: bool, plan: ScalingPlan) -> Result<Vec<ScalingRow>> {
    let mut base: Option<(Particles, LeesEdwards)> = None;
    let mut runs = Vec::new();
    for &n in sizes {
        let t0 = Instant::now();
        let (p, b) = if n <= 8000 || n % 8000 != 0 || !is_square(n / 8000) {
            prepare::random_packing(n, req.phi, req.seed)?
        } else {
            if base.is_none() {
                base = Some(prepare::random_packing(8000, req.phi, req.seed)?);
            }
            let (bp, bb) = base.as_ref().unwrap();
            tile(bp, bb, (n / 8000).isqrt())
        };
        let mut sim = start(p, b, &BenchRequest { n, ..req.clone() })?;
        if serial {
            sim.execution = Execution::Serial;
        }
        sim.run(plan.warmup_steps)?;
        runs.push(WarmedSize { sim, prepare_s: t0.elapsed().as_secs_f64(), rounds: Vec::new(), window: None });
    }
    for round in 0..plan.rounds {
        for k in scaling_order(round, runs.len()) {
            let size = &mut runs[k];
            let repeats = plan.window_repeats(size.sim.particles.len());
            let (mut atom_steps, mut wall_s) = (0.0, 0.0);
            for _ in 0..repeats {
                let mut copy = size.sim.clone();
                let e = run_engine(&mut copy, plan.window_steps)?;
                match &size.window {
                    Some((hash, _)) if *hash != e.state_hash => {
                        return Err(Error::Other(format!("bench --scaling: N = {} ended its window in state {} after {hash} before: the engine is not deterministic", copy.particles.len(), e.state_hash)));
                    }
                    Some(_) => {}
                    None => size.window = Some((e.state_hash.clone(), e.list_builds)),
                }
                atom_steps += (e.steps * copy.particles.len() as u64) as f64;
                wall_s += e.wall_s;
            }
            size.rounds.push(atom_steps / wall_s);
        }
    }
    Ok(runs
        .into_iter()
        .map(|WarmedSize { sim, prepare_s, rounds, window }| {
            let n = sim.particles.len();
            let repeats = plan.window_repeats(n);
            let (window_state_hash, list_builds) = window.unwrap_or_default();
            ScalingRow {
                n,
                steps: plan.window_steps * repeats * plan.rounds as u64,
                window_repeats: repeats,
                atom_steps_per_s: rounds.iter().copied().fold(0.0, f64::max),
                rounds_atom_steps_per_s: rounds,
                bytes_per_particle: sim.heap_bytes() as f64 / n as f64,
                list_builds,
                pairs_per_particle: sim.list.len() as f64 / n as f64,
                prepare_s,
                window_state_hash,
                prefetch: sim.prefetches(),
                sweep: sim.closes_in_sweep(),
            }
        })
        .collect())
}

/// One size of [`scaling_with`]: its warmed state, its rounds' throughputs and, once run, the
/// state hash and list builds of its window.
struct WarmedSize {
    sim: Simulation,
    prepare_s: f64,
    rounds: Vec<f64>,
    window: Option<(String, u64)>,
}

fn is_square(k: usize) -> bool {
    k.isqrt() * k.isqrt() == k
}

/// k x k periodic copies of an unsheared packing (offset 0), ids renumbered.
pub fn tile(p: &Particles, b: &LeesEdwards, k: usize) -> (Particles, LeesEdwards) {
    assert!(b.offset.rem_euclid(b.lx) == 0.0, "tiling needs an unsheared box");
    let (mut x, mut y, mut d) = (Vec::new(), Vec::new(), Vec::new());
    for ty in 0..k {
        for tx in 0..k {
            for i in 0..p.len() {
                x.push(p.x[i].rem_euclid(b.lx) + tx as f64 * b.lx);
                y.push(p.y[i].rem_euclid(b.ly) + ty as f64 * b.ly);
                d.push(p.diameter(i));
            }
        }
    }
    (
        Particles::from_positions(x, y, &d),
        LeesEdwards::new(k as f64 * b.lx, k as f64 * b.ly, 0.0),
    )
}

/// Peak resident memory of this process (VmHWM), bytes, if /proc says.
pub fn peak_rss_bytes() -> Option<u64> {
    let s = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = s.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kb: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb * 1024)
}

/// dt values of `--accuracy`.
pub const ACCURACY_DT: [f64; 5] = [0.2, 0.1, 0.05, 0.025, 0.0125];

/// One row of `--accuracy`; `None` marks a run that went unstable (or was rejected).
#[derive(Clone, Debug, serde::Serialize)]
pub struct AccuracyRow {
    pub dt: f64,
    /// (e_n - exp(-pi)) / exp(-pi), head-on collision of two unit disks (SPEC 7).
    pub e_n_rel_error: Option<f64>,
    /// (t_c - pi) / pi.
    pub contact_time_rel_error: Option<f64>,
    /// max_t |E(t) - E(0)| / E(0), frictionless undamped gas over T = 200.
    pub energy_drift: Option<f64>,
    pub sigma_mean: Option<f64>,
    pub sigma_sem: Option<f64>,
    /// sigma_mean - sigma_0 with sigma_0 the dt -> 0 extrapolation (below).
    pub sigma_error: Option<f64>,
    pub atom_steps_per_s: Option<f64>,
    /// "ok" or why the sheared scene has no figures ("unstable: ...").
    pub sheared_status: String,
}

#[derive(Clone, Debug, serde::Serialize)]
pub struct Accuracy {
    pub rows: Vec<AccuracyRow>,
    /// Richardson extrapolation of sigma to dt -> 0 from the two smallest dt, assuming the
    /// O(dt) error of the restitution (SPEC 7): sigma_0 = 2 sigma(dt/2) - sigma(dt).
    pub sigma_extrapolated: Option<f64>,
    pub sigma_extrapolated_sem: Option<f64>,
    pub sheared_scene: String,
}

/// Above this dt a dense frictional packing has an unstable spin mode (between 0.10 and
/// 0.12, SPEC section 7), hidden by the Coulomb cone: the run stays finite but wrong, so
/// `--accuracy` reports the sheared scene there as unstable instead of a stress.
pub const MANY_CONTACT_DT_LIMIT: f64 = 0.11;

/// The fixed sheared scene of `--accuracy`.
pub const ACCURACY_SCENE: (usize, f64, f64, f64, f64) = (1024, 0.80, 1e-2, 0.5, 1.5);

pub fn accuracy(seed: u64) -> Result<Accuracy> {
    let (n, phi, rate, strain_wait, strain_measure) = ACCURACY_SCENE;
    let (p0, b0) = prepare::random_packing(n, phi, seed)?;
    let mut rows = Vec::new();
    for &dt in &ACCURACY_DT {
        let head_on = CollisionSetup {
            d1: 1.0,
            d2: 1.0,
            vn: 1e-3,
            vt: 0.0,
            omega1: 0.0,
            omega2: 0.0,
            law: ContactLaw::default(),
            dt,
        };
        let (e_n_rel_error, contact_time_rel_error) = match collide(&head_on) {
            Ok(c) => {
                let en = (-std::f64::consts::PI).exp();
                (Some((c.e_n - en) / en), Some((c.contact_time - std::f64::consts::PI) / std::f64::consts::PI))
            }
            Err(_) => (None, None),
        };
        let energy_drift = gas_energy_drift(dt, seed).ok();
        let req = BenchRequest {
            n,
            phi,
            rate,
            dt,
            steps: 1,
            seed,
            mu: 2.0,
            skin: DEFAULT_SKIN,
        };
        let sheared = (|| -> Result<(stats::MeanError, f64)> {
            if dt > MANY_CONTACT_DT_LIMIT {
                return Err(Error::Other(format!(
                    "dt > {MANY_CONTACT_DT_LIMIT}, the many-contact spin-mode limit (SPEC 7)"
                )));
            }
            let mut sim = start(p0.clone(), b0.clone(), &req)?;
            let steps_for = |strain: f64| (strain / (rate * dt)).round() as u64;
            sim.run(steps_for(strain_wait))?;
            let every = (steps_for(strain_measure) / 2000).max(1);
            let mut sigma = Vec::new();
            let t = Instant::now();
            let steps = steps_for(strain_measure);
            sim.run_sampled(steps, every, |s| {
                sigma.push(measure::stress(s).shear());
                Ok(())
            })?;
            let speed = n as f64 * steps as f64 / t.elapsed().as_secs_f64();
            // a spin instability can grow without reaching infinity: bound the spin energy
            let e = measure::energies(&sim);
            if !(e.rotational <= 1e3 * (e.translational_peculiar + 1e-12) + 1.0) {
                return Err(Error::Other(format!("rotational energy {:.3e}", e.rotational)));
            }
            Ok((stats::mean_error(&sigma, 20), speed))
        })();
        let (sm, ss, speed, status) = match sheared {
            Ok((me, s)) => (Some(me.mean), Some(me.sem), Some(s), "ok".to_string()),
            Err(e) => (None, None, None, format!("unstable: {}", first_words(&e.to_string()))),
        };
        rows.push(AccuracyRow {
            dt,
            e_n_rel_error,
            contact_time_rel_error,
            energy_drift,
            sigma_mean: sm,
            sigma_sem: ss,
            sigma_error: None,
            atom_steps_per_s: speed,
            sheared_status: status,
        });
    }
    let k = rows.len();
    let (mut s0, mut e0) = (None, None);
    if let (Some(a), Some(ea), Some(b), Some(eb)) =
        (rows[k - 1].sigma_mean, rows[k - 1].sigma_sem, rows[k - 2].sigma_mean, rows[k - 2].sigma_sem)
    {
        s0 = Some(2.0 * a - b);
        e0 = Some((4.0 * ea * ea + eb * eb).sqrt());
        for r in rows.iter_mut() {
            r.sigma_error = r.sigma_mean.map(|s| s - 2.0 * a + b);
        }
    }
    Ok(Accuracy {
        rows,
        sigma_extrapolated: s0,
        sigma_extrapolated_sem: e0,
        sheared_scene: format!(
            "N = {n}, phi = {phi}, rate = {rate}, mu = 2, seed {seed}: strain {strain_wait} waited, {strain_measure} measured"
        ),
    })
}

fn first_words(s: &str) -> String {
    s.chars().take(90).collect()
}

/// Worst relative total-energy error of a frictionless undamped gas (256 disks, phi 0.7,
/// random velocities of order 0.1) over T = 200.
pub fn gas_energy_drift(dt: f64, seed: u64) -> Result<f64> {
    use rand::{Rng, SeedableRng};
    let (mut p, b) = prepare::random_packing(256, 0.7, seed)?;
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed ^ 0x5eed);
    for k in 0..p.len() {
        p.vx[k] = 0.2 * (rng.gen::<f64>() - 0.5);
        p.vy[k] = 0.2 * (rng.gen::<f64>() - 0.5);
    }
    let law = ContactLaw {
        mu: 0.0,
        gamma_n: 0.0,
        gamma_t: 0.0,
        ..ContactLaw::default()
    };
    let mut sim = Simulation::new(p, b, law, dt, DEFAULT_SKIN)?.with_execution(Execution::Serial);
    let energy = |s: &Simulation| {
        let e = measure::energies(s);
        e.translational_lab + e.rotational + e.elastic
    };
    let e0 = energy(&sim);
    let mut worst: f64 = 0.0;
    for _ in 0..(200.0 / dt).round() as u64 {
        sim.step()?;
        worst = worst.max((energy(&sim) - e0).abs() / e0);
    }
    Ok(worst)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row(n: usize, rounds: &[f64]) -> ScalingRow {
        ScalingRow { n, steps: 0, window_repeats: 1, atom_steps_per_s: 0.0, rounds_atom_steps_per_s: rounds.to_vec(), bytes_per_particle: 0.0, list_builds: 0, pairs_per_particle: 0.0, prepare_s: 0.0, window_state_hash: String::new(), prefetch: false, sweep: false }
    }

    #[test]
    fn scaling_rounds_alternate_their_order() {
        assert_eq!(scaling_order(0, 3), vec![0, 1, 2]);
        assert_eq!(scaling_order(1, 3), vec![2, 1, 0]);
        assert_eq!(scaling_order(2, 3), vec![0, 1, 2]);
        // over each pair of rounds every size has the same mean place in a round (the fifth
        // round, ascending, is the odd one)
        let mean_place = |k: usize| (0..SCALING_ROUNDS - 1).map(|r| scaling_order(r, 5).iter().position(|&x| x == k).unwrap()).sum::<usize>();
        assert!((0..5).all(|k| mean_place(k) == mean_place(0)));
    }

    #[test]
    fn scaling_ratio_divides_the_same_rounds() {
        let mut rows = [row(8000, &[40.0, 30.0, 45.0]), row(2000, &[1.0, 1.0, 1.0]), row(512000, &[20.0, 25.0, 30.0])];
        (rows[0].atom_steps_per_s, rows[2].atom_steps_per_s) = (45.0, 30.0);
        let r = scaling_ratio(&rows, 8000, 512000).unwrap();
        assert_eq!(r, ScalingRatio { by_round: vec![2.0, 1.2, 1.5], median_of_rounds: 1.5, best_rounds: 1.5 });
        assert_eq!(scaling_ratio(&rows, 8000, 128000), None);
    }

    #[test]
    fn every_round_times_the_same_window_after_the_warm_up() {
        let req = BenchRequest { n: 2000, phi: 0.8, rate: 1e-3, dt: 0.05, steps: 0, seed: 1, mu: 2.0, skin: DEFAULT_SKIN };
        // two repeats of a 40-step window a round
        let plan = ScalingPlan { warmup_steps: 50, window_steps: 40, rounds: 3, atom_steps_per_round: 2.0 * 2000.0 * 40.0 };
        let rows = scaling_with(&req, &[2000], true, plan).unwrap();
        let r = &rows[0];
        assert_eq!((r.n, r.window_repeats, r.steps, r.rounds_atom_steps_per_s.len()), (2000, 2, 3 * 2 * 40, 3));
        // the window is steps 50..90 of the prepared scene, as one run from the start gives them
        let (p, b) = prepare::random_packing(2000, req.phi, req.seed).unwrap();
        let mut sim = start(p, b, &req).unwrap().with_execution(Execution::Serial);
        sim.run(plan.warmup_steps).unwrap();
        let builds0 = sim.list.builds;
        let e = run_engine(&mut sim, plan.window_steps).unwrap();
        assert_eq!((r.window_state_hash.as_str(), r.list_builds), (e.state_hash.as_str(), sim.list.builds - builds0));
        assert_eq!(SCALING_PLAN.window_repeats(512000), 1);
        assert_eq!(SCALING_PLAN.window_repeats(8000), 8);
    }
}
