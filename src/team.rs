//! The step driver: many velocity-Verlet steps in one parallel region.
//!
//! A region runs on the calling thread and `threads - 1` helper threads, which are kept from
//! one region to the next and spin a while before they sleep (`on_threads`; a new thread for
//! each region cost about 150 us of its 10 ms). Each thread owns one
//! fixed range of the particles and one of the pairs for the whole region (so its data stays
//! in its core's cache); the cut follows the threads' measured speeds from one list build to
//! the next ([`ThreadCut`]). A step is two passes, with one spin barrier a step:
//!
//! 1. after the barrier, the pair pass over its contact candidates ([`forces::pair_piece`]),
//!    after choosing them again when the particles have moved enough
//!    ([`forces::contact_candidates`]): first the candidates that cross to a higher piece,
//!    then a signal (`PassSignals`), then the others (halfway through them, once the threads
//!    below have signalled, a prefetch of the lines of its halo slots and records, which those
//!    threads wrote or read: without it the halo close of thread 1 took 3 µs a step longer);
//! 2. once the threads below it have signalled (thread 0 does not wait), its halo particles'
//!    slot sums, the closing half kick of the step and, in the same loop over its particles,
//!    the opening of the next step: half kick and drift, their
//!    [`Kinematics`](crate::forces::Kinematics) records, and the largest displacements since
//!    the list build and since the candidates were chosen ([`integrator::close_piece`]).
//!
//! From its first opening to its end a region's motion lives in the records (the close reads
//! and writes nothing else of it); each thread writes its piece's motion back into the
//! particle arrays as the region ends (its last step closes on the arrays).
//!
//! A pair belongs to the piece of its i and has j > i, so only lower pieces write a piece's
//! halo slots and read its halo records, and only in their crossing pairs: a thread need not
//! wait for the pieces above it, nor for the rest of the lower pieces' passes. Both ends of a
//! crossing pair are halo particles, whose sums are their slots in pair order, so running the
//! crossing pairs first changes no bit; every other particle meets its pairs in list order.
//! The maxima and finite flags that the barrier publishes come in two sets used in turn, so a
//! thread that runs ahead into its close does not overwrite what a slower one is still reading. With a top wall, whose force sums every thread's cross pairs, a full
//! barrier follows the pair pass.
//!
//! In a system of at least `Tuning::close_in_sweep_from` particles (by default those beyond
//! the last-level cache, [`beyond_cache_from`]), each piece does pass 2 for its interior
//! particles inside pass 1, every [`SWEEP_PAIRS`] pairs (the sweep): the pairs run
//! in order of i and always have j > i, so a particle before the next pair's i has all its
//! forces, and is closed and opened while its data is still in cache; its halo particles, with
//! the short interior runs among them (`piece_runs`), follow the pass signals. Other threads
//! read only halo records, so moving an interior particle early is not visible to them.
//!
//! Every pair and particle is computed by the same arithmetic whoever owns it, so the result
//! is bit-identical for any thread count. A region ends when its steps are done, when the
//! displacement criterion asks for a list build (done by the caller between regions, its cell
//! search and spring carry-over split over the same threads by `on_threads`, after which the
//! caller resumes the step at its pair pass), or when a state is not finite (read after
//! the next barrier, so a region that stops there has also opened the next step). Spin
//! barriers cost well under a microsecond; a thread wake-up per pass (a thread pool's
//! fork-join) costs tens. A wait spins only while the threads it waits for run on other CPUs:
//! where one was last seen on the waiter's own CPU (a helper woken onto its caller's CPU), the
//! waiter yields at once, and a helper first moves itself to another CPU
//! ([`SpinBarrier::wait_as`]).

use crate::boundary::LeesEdwards;
use crate::contact::PairOutput;
use crate::forces::{self, CandidatePairs, ContactCandidates, PairContext, ParticlePiece, SharedF64, WallTap};
use crate::integrator::{self, Displacements};
use crate::neighbours;
use crate::simulation::Simulation;
use crate::state::Role;
use crate::walls::{CrossPairs, TopWall};
use std::sync::atomic::{AtomicBool, AtomicU32, AtomicUsize, Ordering};

/// The contact skin: each thread's pair pass covers only the listed pairs closer than
/// a_i + a_j + CONTACT_SKIN ([`forces::contact_candidates`]), chosen again when the particles
/// have moved enough to use it up (the list's criterion with this skin). The others cannot
/// touch before then; leaving them out changes no bit. Chosen by measurement (README).
pub const CONTACT_SKIN: f64 = 0.05;

/// Why a region ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Exit {
    /// All steps done.
    Done,
    /// The next step's opening is done and the list must be rebuilt before its pair pass.
    Rebuild,
    /// The last step left a non-finite velocity or spin.
    NonFinite,
}

/// What a region did: steps completed, why it stopped, and the box after the last completed
/// step (for [`Exit::Rebuild`], the box the interrupted step's forces see).
#[derive(Clone, Debug)]
pub struct Region {
    pub steps: u64,
    pub exit: Exit,
    pub boundary: LeesEdwards,
}

/// How a region's particles are cut among its threads: thread t owns the particles
/// `starts[t]..starts[t + 1]` and the pairs whose i lies there. The cut changes no bit (every
/// pair and particle is computed by the same arithmetic whoever owns it), so it follows the
/// threads' measured speed: at each new list build, when the contact candidates and halo
/// targets are made anew anyway, each thread's share moves halfway towards the one that would
/// have given every thread the same busy time since the last cut (`rebalanced`). Until the
/// pass's frames were aligned (`forces::align_frame!`) the kept helper thread ran its pairs 4-25 %
/// slower than the calling thread (docs/speed-log.md, fifteenth and twenty-ninth sessions); a
/// virtual core still slows at times.
#[derive(Clone, Debug, Default)]
pub struct ThreadCut {
    /// Each thread's first particle, then the particle count (threads + 1 entries).
    starts: Vec<usize>,
    /// The list build the cut was last looked at for.
    build: u64,
    /// Each thread's busy seconds (its region time less its waits for the others) and the
    /// steps they cover, since the cut was made.
    busy_s: Vec<f64>,
    steps: u64,
    /// How the cut is made.
    pub mode: CutMode,
    /// Where the regions' time went, thread by thread, since the simulation was made.
    pub account: ThreadAccount,
}

/// Each thread's busy seconds (its region time less its waits) and waiting seconds (for the
/// other threads: the barrier, the pass signals), summed over the regions run so far, and their
/// steps; started anew when the thread count changes. `fricjam bench` reports it per step, so
/// that a threaded run's loss splits into the threads' waits and their own time.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ThreadAccount {
    pub busy_s: Vec<f64>,
    pub wait_s: Vec<f64>,
    pub steps: u64,
    /// How many times it started anew.
    pub restarts: u64,
}

impl ThreadAccount {
    fn add(&mut self, busy_s: &[f64], wait_s: &[f64], steps: u64) {
        if self.busy_s.len() != busy_s.len() {
            let restarts = self.restarts + 1;
            *self = ThreadAccount { busy_s: vec![0.0; busy_s.len()], wait_s: vec![0.0; busy_s.len()], steps: 0, restarts };
        }
        self.busy_s.iter_mut().zip(busy_s).for_each(|(total, b)| *total += b);
        self.wait_s.iter_mut().zip(wait_s).for_each(|(total, w)| *total += w);
        self.steps += steps;
    }

    /// Each thread's `[busy, waiting]` microseconds a step since `earlier` (an earlier copy of
    /// this account); `None` if it started anew since or no step ran.
    pub fn per_step_since(&self, earlier: &ThreadAccount) -> Option<Vec<[f64; 2]>> {
        // a copy taken before the first region counts from zero
        let fresh = ThreadAccount::default();
        let earlier = match self.restarts.checked_sub(earlier.restarts) {
            Some(0) => earlier,
            Some(1) if earlier.busy_s.is_empty() => &fresh,
            _ => return None,
        };
        let steps = self.steps.checked_sub(earlier.steps).filter(|&s| s > 0)?;
        let before = |v: &[f64], t: usize| v.get(t).copied().unwrap_or(0.0);
        let us = |now: f64, then: f64| (now - then) * 1e6 / steps as f64;
        Some((0..self.busy_s.len()).map(|t| [us(self.busy_s[t], before(&earlier.busy_s, t)), us(self.wait_s[t], before(&earlier.wait_s, t))]).collect())
    }
}

/// How [`ThreadCut`] cuts.
#[derive(Clone, Debug, Default, PartialEq)]
pub enum CutMode {
    /// From the threads' measured speeds.
    #[default]
    Measured,
    /// Equal shares (for comparisons).
    Even,
    /// These shares of the particles, one per thread, aligned to `CUT_ALIGN` (for tests: the
    /// result must not depend on them).
    Shares(Vec<f64>),
}

/// Steps measured before a cut may move (a few list builds' worth of noise averages out over
/// the halfway moves).
const REBALANCE_MIN_STEPS: u64 = 50;

/// The largest share a measured cut gives a thread, and the smallest, as a factor of the even
/// share: a bound against a freak measurement (on the development machine the measured cut
/// moved up to a third from even while one of its virtual cores was slowed).
const MAX_SHARE: f64 = 1.4;
const MIN_SHARE: f64 = 0.6;

/// Cuts fall on multiples of this many particles: one cache line of a piece's f64 arrays, so no
/// line of them is written by two threads.
const CUT_ALIGN: usize = 8;

impl ThreadCut {
    /// The cut of `n` particles among `threads` threads for a region on list build `build`.
    fn starts_for(&mut self, n: usize, threads: usize, build: u64) -> Vec<usize> {
        let valid = self.starts.len() == threads + 1 && self.starts.last() == Some(&n);
        if let CutMode::Shares(shares) = &self.mode {
            let starts = shares_cut(n, threads, shares);
            self.restart(starts, build);
        } else if !valid || self.mode == CutMode::Even {
            self.restart(even_cut(n, threads), build);
        } else if build != self.build {
            // a new list: its candidates and targets are new whatever the cut
            if self.steps >= REBALANCE_MIN_STEPS {
                let next = rebalanced(&self.starts, &self.busy_s);
                self.restart(next, build);
            }
            self.build = build;
        }
        self.starts.clone()
    }

    /// Each thread's first particle, then the particle count, of the last region's cut.
    pub fn starts(&self) -> &[usize] {
        &self.starts
    }

    fn restart(&mut self, starts: Vec<usize>, build: u64) {
        self.busy_s = vec![0.0; starts.len().saturating_sub(1)];
        (self.starts, self.build, self.steps) = (starts, build, 0);
    }

    /// Add a region's busy seconds per thread and its steps.
    fn record(&mut self, busy_s: &[f64], steps: u64) {
        if busy_s.len() == self.busy_s.len() {
            self.busy_s.iter_mut().zip(busy_s).for_each(|(total, b)| *total += b);
            self.steps += steps;
        }
    }
}

/// `threads` pieces of ceil(n / threads) particles, the last one shorter.
fn even_cut(n: usize, threads: usize) -> Vec<usize> {
    let piece = n.div_ceil(threads.max(1)).max(1);
    (0..=threads).map(|t| (t * piece).min(n)).collect()
}

/// The cut of `n` particles among `threads` threads in proportion to `shares` (the even cut
/// if they are not one positive share per thread), aligned to [`CUT_ALIGN`], each thread with
/// at least one particle where there are enough.
fn shares_cut(n: usize, threads: usize, shares: &[f64]) -> Vec<usize> {
    let total: f64 = shares.iter().sum();
    if shares.len() != threads || !shares.iter().all(|s| s.is_finite() && *s > 0.0) || n < threads {
        return even_cut(n, threads);
    }
    starts_of(shares.iter().map(|share| n as f64 * share / total), n, threads, 1)
}

/// The starts of pieces of `lens` particles (one per thread but the last, which takes the
/// rest) among `threads` threads, each end rounded to a multiple of [`CUT_ALIGN`] and kept at
/// least `least` particles from its neighbours and the ends (`n >= threads * least`).
fn starts_of(lens: impl Iterator<Item = f64>, n: usize, threads: usize, least: usize) -> Vec<usize> {
    let mut starts = vec![0];
    let mut end = 0.0;
    for (t, len) in lens.take(threads.saturating_sub(1)).enumerate() {
        end += len;
        let aligned = (end / CUT_ALIGN as f64).round() as usize * CUT_ALIGN;
        starts.push(aligned.clamp(starts[t] + least, n - least * (threads - 1 - t)));
    }
    starts.push(n);
    starts
}

/// The cut after `starts`, whose threads were busy for `busy_s`: each share moves halfway
/// towards n s_t / sum(s) with s_t = (its particles) / (its busy time), the shares that would
/// have taken the same time at the measured speeds, each thread's but the last's bounded by
/// [`MIN_SHARE`] and [`MAX_SHARE`] of the even share, and aligned to [`CUT_ALIGN`]. Unchanged for
/// too few particles to cut at that alignment or without a measurement.
fn rebalanced(starts: &[usize], busy_s: &[f64]) -> Vec<usize> {
    let threads = starts.len().saturating_sub(1);
    let n = starts.last().copied().unwrap_or(0);
    let lens: Vec<f64> = starts.windows(2).map(|w| (w[1] - w[0]) as f64).collect();
    let measured = busy_s.len() == threads && busy_s.iter().all(|b| b.is_finite() && *b > 0.0) && lens.iter().all(|&l| l > 0.0);
    if threads < 2 || n < 4 * CUT_ALIGN * threads || !measured {
        return starts.to_vec();
    }
    let speed: Vec<f64> = lens.iter().zip(busy_s).map(|(l, b)| l / b).collect();
    let total: f64 = speed.iter().sum();
    let even = n as f64 / threads as f64;
    let moved = lens.iter().zip(&speed).map(|(&len, s)| (len + 0.5 * (n as f64 * s / total - len)).clamp(MIN_SHARE * even, MAX_SHARE * even));
    // at least one aligned block for each thread
    starts_of(moved, n, threads, CUT_ALIGN)
}

/// A thread's time spent waiting for the others in a region.
#[derive(Default)]
struct Waits(std::time::Duration);

impl Waits {
    fn timed(&mut self, wait: impl FnOnce()) {
        let t = std::time::Instant::now();
        wait();
        self.0 += t.elapsed();
    }
}

/// A reusable barrier for a fixed number of threads that spins (then yields, so that an
/// oversubscribed machine still progresses). If a thread panics inside a region, the others
/// panic at their next wait instead of spinning forever.
pub struct SpinBarrier {
    parties: usize,
    arrived: AtomicUsize,
    generation: AtomicUsize,
    poisoned: AtomicBool,
    /// Each party's CPU when it last began a wait as that party ([`SpinBarrier::wait_as`]),
    /// [`NO_CPU`] if not known.
    cpus: Vec<AtomicU32>,
}

impl SpinBarrier {
    pub fn new(parties: usize) -> Self {
        let cpus = (0..parties).map(|_| AtomicU32::new(NO_CPU)).collect();
        SpinBarrier { parties, arrived: AtomicUsize::new(0), generation: AtomicUsize::new(0), poisoned: AtomicBool::new(false), cpus }
    }

    /// Wait until all parties have called `wait`; writes before it are visible after it.
    pub fn wait(&self) {
        self.wait_spinning(SPIN_LIMIT);
    }

    /// [`SpinBarrier::wait`] by party `party` (0..parties), which yields the core at once
    /// instead of spinning when another party was last seen on its CPU
    /// (`SpinBarrier::spin_limit_for`).
    pub fn wait_as(&self, party: usize) {
        self.wait_spinning(self.spin_limit_for(party));
    }

    /// The spins a wait of `party` may take before it yields: none when another party began
    /// its last wait on the CPU this one runs on now, since spinning there only keeps that
    /// party from running; a helper (party 1 and up, not the caller's own thread) first tries
    /// to move to another CPU ([`move_off`]) and then spins unless it shares that one too. A
    /// thread woken for a region may land on the CPU of the thread that woke it (the other
    /// busy for a moment) and stay there for a while: with the engine of 8c52cb6 the two
    /// threads of such a region (in the race's turns on the Zen 3 machine, 3-14 regions of
    /// about 220 in 30 turns) waited 380-435 us a step between them, mostly in spins of 20000
    /// pauses (about 0.5 ms there) before each yield; yielding at once, 150-200 us (each waits
    /// for the other's work); with the move as well, 24-48 us.
    fn spin_limit_for(&self, party: usize) -> u32 {
        let shared = match self.shared_cpu(party, current_cpu()) {
            // where it lands, it may share a CPU again (more threads than CPUs)
            Some(mine) if party > 0 && move_off(mine) => self.shared_cpu(party, current_cpu()),
            shared => shared,
        };
        if shared.is_some() {
            0
        } else {
            SPIN_LIMIT
        }
    }

    /// Note that `party` begins a wait on CPU `cpu`; that CPU if another party began its last
    /// wait there.
    fn shared_cpu(&self, party: usize, cpu: Option<u32>) -> Option<u32> {
        let mine = cpu?;
        self.cpus[party].store(mine, Ordering::Relaxed);
        self.cpus.iter().enumerate().any(|(p, other)| p != party && other.load(Ordering::Relaxed) == mine).then_some(mine)
    }

    /// As [`SpinBarrier::wait`], yielding the core from the start: for the wait until newly
    /// started threads arrive, which the scheduler may have queued on the waiter's own core.
    pub fn wait_yielding(&self) {
        self.wait_spinning(0);
    }

    fn wait_spinning(&self, spin_limit: u32) {
        if self.parties <= 1 {
            return;
        }
        let generation = self.generation.load(Ordering::Acquire);
        if self.arrived.fetch_add(1, Ordering::AcqRel) + 1 == self.parties {
            self.arrived.store(0, Ordering::Relaxed);
            self.generation.fetch_add(1, Ordering::Release);
            return;
        }
        self.spin_until(spin_limit, || self.generation.load(Ordering::Acquire) != generation);
    }

    /// Spin (`spin_limit` times, then yield) until `done`; panics if a thread of the region
    /// has panicked.
    fn spin_until(&self, spin_limit: u32, done: impl Fn() -> bool) {
        let mut spins = 0u32;
        while !done() {
            if self.poisoned.load(Ordering::Relaxed) {
                panic!("another thread of the parallel region panicked");
            }
            if spins < spin_limit {
                std::hint::spin_loop();
                spins += 1;
            } else {
                std::thread::yield_now();
            }
        }
    }
}

/// Spins of a wait before it yields the core (an oversubscribed machine still progresses).
const SPIN_LIMIT: u32 = 20_000;

/// Move the calling thread off CPU `cpu` where its affinity allows another, and give it back
/// its affinity (the kernel moves a thread at once when its CPU leaves its set; it then stays
/// where it was put). False if it could not be moved.
fn move_off(cpu: u32) -> bool {
    #[cfg(target_os = "linux")]
    {
        let size = std::mem::size_of::<libc::cpu_set_t>();
        // SAFETY: the sets are plain bit arrays of the size passed; pid 0 is the calling thread
        unsafe {
            let mut own: libc::cpu_set_t = std::mem::zeroed();
            if (cpu as usize) >= libc::CPU_SETSIZE as usize || libc::sched_getaffinity(0, size, &mut own) != 0 || !libc::CPU_ISSET(cpu as usize, &own) {
                return false;
            }
            let mut others = own;
            libc::CPU_CLR(cpu as usize, &mut others);
            if libc::CPU_COUNT(&others) == 0 {
                return false;
            }
            let moved = libc::sched_setaffinity(0, size, &others) == 0;
            // back to its own set (which it had a moment ago, so this cannot fail for a reason
            // the first call did not)
            libc::sched_setaffinity(0, size, &own);
            moved && current_cpu() != Some(cpu)
        }
    }
    #[cfg(not(target_os = "linux"))]
    {
        let _ = cpu;
        false
    }
}

/// A party's CPU not yet seen.
const NO_CPU: u32 = u32::MAX;

/// The CPU the calling thread runs on now, where the system tells (Linux); `None` elsewhere.
fn current_cpu() -> Option<u32> {
    #[cfg(target_os = "linux")]
    {
        // SAFETY: sched_getcpu takes no arguments and only returns a number (-1 on failure)
        let cpu = unsafe { libc::sched_getcpu() };
        u32::try_from(cpu).ok()
    }
    #[cfg(not(target_os = "linux"))]
    {
        None
    }
}

/// Poisons the barrier when its thread unwinds.
struct PoisonOnPanic<'a>(&'a SpinBarrier);

impl Drop for PoisonOnPanic<'_> {
    fn drop(&mut self) {
        if std::thread::panicking() {
            self.0.poisoned.store(true, Ordering::Relaxed);
        }
    }
}

/// Each thread's count of pair passes whose crossing pairs are done, one cache line each. A
/// pair belongs to the piece of its i and has j > i, so the halo slots of a piece are written by
/// the crossing pairs of the pieces below it and by its own pass: a thread gathers (and closes,
/// which rewrites the halo records the lower pieces read) once the threads below it have done
/// their crossing pairs, which come first in their pass; thread 0 goes straight on to its
/// close. The barrier at the top of a step still joins everyone (the next pass rewrites the
/// slots; the rebuild decision needs every thread's maxima).
struct PassSignals {
    finished: Vec<PaddedCount>,
}

#[repr(align(128))]
#[derive(Default)]
struct PaddedCount(AtomicUsize);

impl PassSignals {
    fn new(threads: usize) -> Self {
        PassSignals { finished: (0..threads).map(|_| PaddedCount::default()).collect() }
    }

    /// Thread `k` has done the crossing pairs of its `passes`-th pair pass, which it runs first
    /// (their slot writes are then visible to the threads above it, and it reads their halo
    /// records no more this step): publish it.
    fn crossing_done(&self, k: usize, passes: usize) {
        self.finished[k].0.store(passes, Ordering::Release);
    }

    /// Whether every thread below `k` has done the crossing pairs of its `passes`-th pass.
    fn below_done(&self, k: usize, passes: usize) -> bool {
        self.finished[..k].iter().all(|lower| lower.0.load(Ordering::Acquire) >= passes)
    }

    /// Wait until every thread below `k` has done the crossing pairs of its `passes`-th pass
    /// (panics, as the barrier does, if a thread of the region has panicked).
    fn wait_below(&self, k: usize, passes: usize, barrier: &SpinBarrier) {
        let spin_limit = barrier.spin_limit_for(k);
        for lower in &self.finished[..k] {
            barrier.spin_until(spin_limit, || lower.0.load(Ordering::Acquire) >= passes);
        }
    }
}

/// Reference positions (a piece's) and the box offset they were taken at.
type Reference<'a> = Option<(&'a [f64], &'a [f64], f64)>;

/// What the opening of a step whose forces see `forces_box` measures displacements from.
fn opening<'a>(forces_box: &LeesEdwards, list: Reference<'a>, candidates: Reference<'a>) -> integrator::Opening<'a> {
    let strain = |(x, y, offset): (&'a [f64], &'a [f64], f64)| (x, y, forces_box.strain_since(offset));
    integrator::Opening { list: list.map(strain), candidates: candidates.map(strain) }
}

/// Run up to `steps` steps of `sim` on `threads` threads. With `resume_mid`, the first step's
/// opening was done before the caller rebuilt the list (in the box that the region ended with,
/// the one that step's forces see): the region starts it at the pair pass. The caller updates `sim.step`,
/// `sim.time` and `sim.boundary` from the result.
///
/// With `wall`, a top wall driven by a stress moves its disks ([`crate::walls::WallSystem::step`]
/// is the order of operations): its half kicks and drift come before the disks' opening and
/// after the pair pass, its force is the sum of the cross pairs' slots in list order (so every
/// thread computes the same), and thread 0 appends `[V, displacement]` to the trace after each
/// step. The wall is updated in place; after an [`Exit::Rebuild`] its velocity is the half
/// step's, as the resumed step expects.
pub fn run_region(sim: &mut Simulation, steps: u64, threads: usize, resume_mid: bool, wall: Option<(&mut TopWall, &mut Vec<[f64; 2]>)>) -> Region {
    // a region always completes its first step (the loop below has no test before it)
    assert!(steps > 0, "a region runs at least one step");
    let threads = threads.max(1);
    let n = sim.particles.len();
    let m = sim.list.len();
    sim.pair_forces.resize(m, PairOutput::default());
    let mut spring = std::mem::take(&mut sim.list.spring);
    let mut work = std::mem::take(&mut sim.list.work);
    work.resize(n);
    let list = &sim.list;
    // thread t: particles [starts[t], starts[t + 1]), and the pairs whose i lies there
    let starts = work.cut.starts_for(n, threads, list.builds);
    let first_pair = |a: usize| list.i.partition_point(|&i| (i as usize) < a);
    let pair_ranges: Vec<std::ops::Range<usize>> = starts.windows(2).map(|w| first_pair(w[0])..first_pair(w[1])).collect();
    if threads > 1 {
        work.targets.prepare(list, &starts);
    }
    let (kin, targets) = (&work.kin[..], &work.targets);
    let (halo_start, halo_particles, slots): (&[u32], &[u32], &[SharedF64]) = if threads > 1 { (&targets.halo_start, &targets.halo, &targets.slots) } else { (&[], &[], &[]) };
    let (law, dt, lag) = (sim.law, sim.dt, sim.lammps_tilt_lag);
    let start_box = sim.boundary.clone();
    let reference_xy = (list.x0.len() == n).then_some((&list.x0[..], &list.y0[..], list.offset0));
    let (r_list, skin) = (list.r_list, list.skin);
    let (sweep_close, sweep_pairs) = (sim.closes_in_sweep(), sim.tuning.sweep_pairs.max(1));
    let prefetch = sim.prefetches();

    // the pairs that join the top wall to the rest, whose forces move it
    let cross = wall.as_ref().map(|_| CrossPairs::of(list, &sim.particles.role));
    let wall_start: Option<TopWall> = wall.as_ref().map(|(w, _)| **w);

    let particle_pieces = ParticlePiece::split(&mut sim.particles, &mut work.sums, &starts);
    let mut pair_pieces = Vec::with_capacity(threads);
    let mut contact_pieces: Vec<(CandidatePairs, &mut [f64], &mut [f64])> = Vec::with_capacity(threads);
    let (mut springs_rest, mut record_rest) = (&mut spring[..], &mut sim.pair_forces[..]);
    for r in &pair_ranges {
        let (s, s_rest) = springs_rest.split_at_mut(r.len());
        let (o, o_rest) = record_rest.split_at_mut(r.len());
        let code: &[[u32; 2]] = if threads > 1 { &targets.code[r.clone()] } else { &[] };
        pair_pieces.push((r.clone(), s, o, code));
        (springs_rest, record_rest) = (s_rest, o_rest);
    }

    // the contact candidates of the last run, if they were made for this list and cut
    let mut contact = std::mem::take(&mut work.contact);
    let key = (list.builds, m, starts.clone());
    if contact.key != key || contact.lists.len() != threads || contact.x.len() != n || contact.y.len() != n {
        // no candidates for the new list or cut; each thread's arrays are kept for its next choice
        let mut lists = std::mem::take(&mut contact.lists);
        lists.resize_with(threads, CandidatePairs::default);
        lists.iter_mut().for_each(CandidatePairs::clear);
        contact = ContactCandidates { key, lists, x: vec![0.0; n], y: vec![0.0; n], offset: None };
    }
    let contact_offset = contact.offset;
    let mut lists = std::mem::take(&mut contact.lists).into_iter();
    let (mut x_rest, mut y_rest) = (&mut contact.x[..], &mut contact.y[..]);
    for w in starts.windows(2) {
        let len = w[1] - w[0];
        let (xs, xr) = std::mem::take(&mut x_rest).split_at_mut(len);
        let (ys, yr) = std::mem::take(&mut y_rest).split_at_mut(len);
        (x_rest, y_rest) = (xr, yr);
        contact_pieces.push((lists.next().unwrap_or_default(), xs, ys));
    }

    let barrier = SpinBarrier::new(threads);
    let signals = PassSignals::new(threads);
    // each thread's displacement maxima and finite flag, in two sets used in turn, step by
    // step: a thread may write the next step's while a slower one still reads this step's
    // (between the barrier at the top of a step and its decision), never two steps ahead
    let shared = || (0..threads).map(|_| SharedF64::default()).collect::<Vec<_>>();
    let flags = || (0..threads).map(|_| AtomicBool::new(true)).collect::<Vec<_>>();
    let (max_u2, max_s2, finite) = ([shared(), shared()], [shared(), shared()], [flags(), flags()]);

    type Pairs<'a> = (std::ops::Range<usize>, &'a mut [[f64; 2]], &'a mut [PairOutput], &'a [[u32; 2]]);
    type Contact<'a> = (CandidatePairs, &'a mut [f64], &'a mut [f64]);
    type Wall = (Option<TopWall>, Vec<[f64; 2]>);
    let worker = |k: usize, mut piece: ParticlePiece, (range, springs, record, code): Pairs, (mut candidates, xs, ys): Contact| -> (Region, CandidatePairs, Option<f64>, Wall, [f64; 2]) {
        let _guard = PoisonOnPanic(&barrier);
        // the top wall (every thread advances its own copy alike) and this piece's disks of it
        let mut top = wall_start;
        let mut trace = Vec::new();
        let movers: Vec<usize> = if top.is_some() { (0..piece.len()).filter(|&q| piece.role[q] == Role::WallMoving).collect() } else { Vec::new() };
        let tap = cross.as_ref().map(|c| WallTap { slot_of: &c.slot_of[range.clone()], slots: &c.slots });
        let my_wall_slots = cross.as_ref().map(|c| &c.slots[c.slots_of(range.clone())]);
        // the wall's velocity for its disks, in the arrays (the region's first opening reads
        // them) and in the records (the closes do)
        let set_velocity = |piece: &mut ParticlePiece, movers: &[usize], v: f64| {
            for &q in movers {
                piece.vx[q] = v;
                kin[piece.base + q].vx.set(v);
            }
        };
        // the wall's half kick and drift, dx = V dt: its disks move at V in the opening (zero
        // kick factors), x + dt V, as WallSystem::step's x + dx; the step's boxes follow it
        let open_wall = |piece: &mut ParticlePiece, top: &mut TopWall, boxes: &mut (LeesEdwards, LeesEdwards)| {
            top.half_kick(dt);
            let dx = top.drift(dt);
            set_velocity(piece, &movers, top.velocity);
            top.follow(&mut boxes.0, dx);
            top.follow(&mut boxes.1, dx);
        };
        // the candidates' springs live in their dense arrays during the region
        candidates.load_springs(springs);
        // all threads running before the first spin wait (a new thread may wait in the queue of
        // a spinning one's core for milliseconds)
        barrier.wait_yielding();
        // this thread's busy time in the region: all of it but its waits for the others
        let clock = std::time::Instant::now();
        let mut waits = Waits::default();
        // a step's boxes: the one its forces (and the list criterion) see, and the one after it
        let plan = |b: &LeesEdwards| {
            let mut next = b.clone();
            next.advance(dt);
            let forces_box = if lag { b.clone() } else { next.clone() };
            (forces_box, next)
        };
        let pieces = piece.base..piece.base + piece.len();
        let (early, late) = if sweep_close { piece_runs(halo_start, piece.base, piece.len()) } else { Default::default() };
        let mut scratch = forces::Block::new();
        // this thread's contact candidates, with the positions and offset they were chosen at
        let mut offset_s = contact_offset;
        let piece_reference = reference_xy.map(|(x0, y0, offset0)| (&x0[pieces.clone()], &y0[pieces.clone()], offset0));
        let mut b = start_box.clone();
        let mut done = 0;
        // this thread's pair passes so far in the region
        let mut passes = 0;
        // the current step's boxes and its opening's displacements
        let (mut boxes, mut moved) = if resume_mid {
            // pass 1 was done before the list was rebuilt (particles sorted, wrapped): refresh
            // the records
            integrator::start_piece(&mut piece, dt, None, kin);
            let next = if lag { plan(&b).1 } else { b.clone() };
            ((b.clone(), next), None)
        } else {
            let mut boxes = plan(&b);
            if let Some(top) = top.as_mut() {
                open_wall(&mut piece, top, &mut boxes);
            }
            let moved = integrator::start_piece(&mut piece, dt, Some(&opening(&boxes.0, piece_reference, offset_s.map(|o| (&xs[..], &ys[..], o)))), kin);
            (boxes, moved)
        };
        // the sweep's closes share one scratch stretch
        let mut stretch = Box::<integrator::CloseStretch>::default();
        // the forces are zeroed by the close of the step before (not at the region's start)
        let mut forces_zeroed = false;
        // the set of maxima and flags this step's barrier publishes
        let mut turn = 0;
        let region = loop {
            let (max_u2, max_s2, this_turn) = (&max_u2[turn], &max_s2[turn], turn);
            if let Some(m) = moved {
                max_u2[k].set(m.list);
                max_s2[k].set(m.candidates);
            }
            waits.timed(|| barrier.wait_as(k));
            // the closes of this step publish into the other set
            turn ^= 1;
            let finite_now = &finite[this_turn];
            let (forces_box, next_box) = &boxes;
            let mut choose_candidates = true;
            if moved.is_some() {
                // every thread decides alike, from the shared flags and maxima
                if finite_now.iter().any(|f| !f.load(Ordering::Relaxed)) {
                    // the last step left a non-finite velocity (this step's opening is done);
                    // the motion of the region's steps is in the records (integrator::close_piece)
                    piece.load_motion(kin);
                    break Region { steps: done, exit: Exit::NonFinite, boundary: b };
                }
                let u2 = max_u2.iter().map(SharedF64::get).fold(0.0, f64::max);
                let list_strain = reference_xy.map(|(_, _, offset0)| forces_box.strain_since(offset0));
                if list_strain.is_none_or(|dgamma| neighbours::rebuild_due(u2, dgamma, r_list, skin)) {
                    piece.load_motion(kin);
                    break Region { steps: done, exit: Exit::Rebuild, boundary: forces_box.clone() };
                }
                let s2 = max_s2.iter().map(SharedF64::get).fold(0.0, f64::max);
                let dgamma_s = offset_s.map_or(f64::INFINITY, |o| forces_box.strain_since(o));
                choose_candidates = neighbours::rebuild_due(s2, dgamma_s, r_list, CONTACT_SKIN);
            }
            // the per-pair results are kept for the last step (what measurements read)
            let last = done + 1 == steps;
            let mut ctx = PairContext::new(list, forces_box, &law, dt, true);
            ctx.prefetch = prefetch;
            if !forces_zeroed {
                piece.clear_forces();
            }
            if choose_candidates {
                candidates.store_springs(springs);
                forces::contact_candidates(&ctx, kin, range.clone(), CONTACT_SKIN, springs, code, &mut piece.accumulator(slots), &mut candidates);
                // a cross pair left out writes no force: its slot holds zero
                my_wall_slots.iter().flat_map(|s| s.iter()).for_each(|s| s.set(0.0));
                piece.positions_from(kin, xs, ys);
                offset_s = Some(forces_box.offset);
            }
            let record: &mut [PairOutput] = if last {
                record.fill(PairOutput::default());
                &mut record[..]
            } else {
                &mut []
            };
            // the candidates crossing to a higher piece come last; the pass does them first
            let crossing = candidates.crossing_from();
            let candidates_free = candidates.slot_free();
            let (pairs, candidate_springs) = candidates.pairs_and_springs();
            let all = pairs.len();
            // the other candidates follow the crossing ones
            let crossing_first = forces::PairSet { ahead: &pairs.j[..crossing], ..pairs.block(crossing, all) };
            if let (false, None, Some(_), Some(o), true) = (last, top.as_ref(), piece_reference, offset_s, sweep_close) {
                // the pair pass with the close of this step and the opening of the next behind
                // it (Lees-Edwards: the next step's box does not depend on the forces)
                let upcoming = plan(next_box);
                let next = opening(&upcoming.0, piece_reference, Some((&xs[..], &ys[..], o)));
                let (Some(list_reference), Some(candidate_reference)) = (next.list, next.candidates) else { unreachable!("both references given") };
                let motion = &mut *stretch;
                let mut close = |piece: &mut ParticlePiece, run: std::ops::Range<usize>, (ok, moved): (bool, Displacements)| {
                    let (f, m) = integrator::close_and_open(piece, dt, list_reference, candidate_reference, kin, run, motion);
                    (ok && f, moved.max(m))
                };
                let mut closed = (true, Displacements { list: 0.0, candidates: 0.0 });
                forces::pair_piece_in(&ctx, kin, &crossing_first, &mut candidate_springs[crossing..], &mut piece.accumulator(slots), &mut [], &mut scratch);
                signals.crossing_done(k, passes + 1);
                let mut sweep = Sweep::new(&early);
                let count = crossing;
                let mut start = 0;
                loop {
                    let end = count.min(start + sweep_pairs);
                    let mut acc = piece.accumulator(slots);
                    forces::by_slot_free(&pairs, start, end, &candidates_free, |set, r| forces::pair_piece_in(&ctx, kin, &set, &mut candidate_springs[r], &mut acc, &mut [], &mut scratch));
                    // pairs run in order of i, and j > i: the particles before the next pair's
                    // i have all their pairs done
                    let complete = if end < count { pairs.i[end] as usize - piece.base } else { piece.len() };
                    while let Some(run) = sweep.next_upto(complete) {
                        closed = close(&mut piece, run, closed);
                    }
                    if end == count {
                        break;
                    }
                    start = end;
                }
                passes += 1;
                waits.timed(|| signals.wait_below(k, passes, &barrier));
                piece.gather_halo(halo_start, halo_particles, slots);
                for run in &late {
                    closed = close(&mut piece, run.clone(), closed);
                }
                done += 1;
                b = next_box.clone();
                boxes = upcoming;
                finite[turn][k].store(closed.0, Ordering::Relaxed);
                moved = Some(closed.1);
                forces_zeroed = true;
                continue;
            }
            let mine = piece.base..piece.base + piece.len();
            let mut acc = piece.accumulator(slots);
            acc.wall = tap;
            forces::pair_piece_in(&ctx, kin, &crossing_first, &mut candidate_springs[crossing..], &mut acc, &mut *record, &mut scratch);
            if top.is_none() {
                signals.crossing_done(k, passes + 1);
            }
            // halfway, the lower threads have mostly done their crossing pairs: this piece's
            // halo lines can come over while the second half runs
            let half = if k > 0 && top.is_none() { crossing / 2 } else { 0 };
            let mut pass = |set: forces::PairSet<i8>, r: std::ops::Range<usize>| forces::pair_piece_in(&ctx, kin, &set, &mut candidate_springs[r], &mut acc, record, &mut scratch);
            forces::by_slot_free(&pairs, 0, half, &candidates_free, &mut pass);
            if half > 0 && signals.below_done(k, passes + 1) {
                ParticlePiece::prefetch_halo(mine, halo_start, halo_particles, slots, kin);
            }
            forces::by_slot_free(&pairs, half, crossing, &candidates_free, &mut pass);
            passes += 1;
            if top.is_some() {
                // the wall's force sums every thread's cross pairs
                waits.timed(|| barrier.wait_as(k));
            } else {
                waits.timed(|| signals.wait_below(k, passes, &barrier));
            }
            piece.gather_halo(halo_start, halo_particles, slots);
            if let (Some(top), Some(cross)) = (top.as_mut(), &cross) {
                top.wall_force = cross.wall_force();
                top.half_kick(dt);
                if k == 0 {
                    trace.push([top.velocity, top.displacement]);
                }
            }
            done += 1;
            b = next_box.clone();
            if last {
                if let Some(top) = &top {
                    set_velocity(&mut piece, &movers, top.velocity);
                }
                let (ok, _) = integrator::close_piece(&mut piece, dt, None, kin);
                finite[turn][k].store(ok, Ordering::Relaxed);
                waits.timed(|| barrier.wait_as(k));
                let exit = if finite[turn].iter().all(|f| f.load(Ordering::Relaxed)) { Exit::Done } else { Exit::NonFinite };
                break Region { steps: done, exit, boundary: b };
            }
            // close this step and open the next in one pass
            boxes = plan(&b);
            if let Some(top) = top.as_mut() {
                open_wall(&mut piece, top, &mut boxes);
            }
            let (ok, next_moved) = integrator::close_piece(&mut piece, dt, Some(&opening(&boxes.0, piece_reference, offset_s.map(|o| (&xs[..], &ys[..], o)))), kin);
            finite[turn][k].store(ok, Ordering::Relaxed);
            moved = next_moved;
            forces_zeroed = true;
        };
        candidates.store_springs(springs);
        // the region's forces into the particle arrays (the first opening of the next reads them)
        piece.store_forces();
        let busy_s = clock.elapsed().saturating_sub(waits.0).as_secs_f64();
        (region, candidates, offset_s, (top, trace), [busy_s, waits.0.as_secs_f64()])
    };

    let args: Vec<_> = particle_pieces.into_iter().zip(pair_pieces).zip(contact_pieces).map(|((piece, pairs), cand)| (piece, pairs, cand)).collect();
    let mut results = on_threads(args, &|k, (piece, pairs, cand)| worker(k, piece, pairs, cand)).into_iter();
    let Some((result, my_list, offset, (top, trace), [my_busy_s, my_wait_s])) = results.next() else { unreachable!("at least one piece per thread") };
    let (mut lists, mut busy_s, mut wait_s) = (vec![my_list], vec![my_busy_s], vec![my_wait_s]);
    for (theirs, list, _, their_wall, [their_busy_s, their_wait_s]) in results {
        debug_assert_eq!((theirs.steps, theirs.exit, their_wall.0), (result.steps, result.exit, top));
        lists.push(list);
        busy_s.push(their_busy_s);
        wait_s.push(their_wait_s);
    }
    work.cut.record(&busy_s, result.steps);
    work.cut.account.add(&busy_s, &wait_s, result.steps);
    if let (Some((w, t)), Some(top)) = (wall, top) {
        *w = top;
        t.extend(trace);
    }
    contact.lists = lists;
    contact.offset = offset;
    work.contact = contact;
    sim.list.spring = spring;
    sim.list.work = work;
    result
}

/// `f(k, a)` for each argument `a = args[k]`, `f(0, ..)` on the calling thread and the others
/// on helper threads that are kept for the next call (in order, like `std::thread::scope` with
/// one spawn each). Starting and joining a thread for each region cost about 150 us a region
/// on the development machine (2 threads: spawn 50, start 45, join 60-100), against the
/// region's 10 ms. Calls that find the helpers in use (tests running side by side) start
/// threads of their own. A panic in any `f` is resumed on the caller after all have returned.
pub(crate) fn on_threads<A: Send, R: Send>(args: Vec<A>, f: &(dyn Fn(usize, A) -> R + Sync)) -> Vec<R> {
    let threads = args.len();
    let mut args = args.into_iter();
    let Some(first) = args.next() else { return Vec::new() };
    if threads == 1 {
        return vec![f(0, first)];
    }
    // a panic passed on from an earlier call poisons the lock; its helpers are sound
    let mut kept = match KEPT_HELPERS.try_lock() {
        Ok(kept) => kept,
        Err(std::sync::TryLockError::Poisoned(p)) => p.into_inner(),
        Err(std::sync::TryLockError::WouldBlock) => return std::thread::scope(|s| {
            let others: Vec<_> = (1..).zip(args).map(|(k, a)| s.spawn(move || f(k, a))).collect();
            let mut out = vec![f(0, first)];
            out.extend(others.into_iter().map(|h| h.join().unwrap_or_else(|e| std::panic::resume_unwind(e))));
            out
        }),
    };
    while kept.len() < threads - 1 {
        kept.push(Helper::start());
    }
    let (done, finished) = std::sync::mpsc::channel::<(usize, std::thread::Result<R>)>();
    for (k, a) in (1..).zip(args) {
        let done = done.clone();
        let job: Box<dyn FnOnce() + Send + '_> = Box::new(move || {
            let r = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| f(k, a)));
            // the receiver waits for this message, so it is still there
            let _ = done.send((k, r));
        });
        // SAFETY: every job sent here reports on `finished`, and this function receives all of
        // the reports before it returns or resumes a panic (the caller's own work runs under
        // catch_unwind), so nothing that a job borrows ends before the job has
        let job: Job = unsafe { std::mem::transmute::<Box<dyn FnOnce() + Send + '_>, Job>(job) };
        kept[k - 1].run(job);
    }
    let mine = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| f(0, first)));
    let mut out: Vec<Option<R>> = (0..threads).map(|_| None).collect();
    let mut failed = None;
    for _ in 1..threads {
        // spin first: the helpers end their regions together with this thread
        let (k, r) = spin_recv(&finished);
        match r {
            Ok(v) => out[k] = Some(v),
            Err(e) => failed = Some(e),
        }
    }
    drop(kept);
    match (mine, failed) {
        (Err(e), _) | (Ok(_), Some(e)) => std::panic::resume_unwind(e),
        (Ok(v), None) => out[0] = Some(v),
    }
    out.into_iter().map(|r| r.expect("every thread reported")).collect()
}

/// A job for a kept helper thread.
type Job = Box<dyn FnOnce() + Send + 'static>;

/// The helper threads [`on_threads`] keeps between calls.
static KEPT_HELPERS: std::sync::Mutex<Vec<Helper>> = std::sync::Mutex::new(Vec::new());

/// A kept thread that runs the jobs sent to it, one after another.
struct Helper {
    jobs: std::sync::mpsc::Sender<Job>,
}

impl Helper {
    fn start() -> Self {
        let (jobs, incoming) = std::sync::mpsc::channel::<Job>();
        std::thread::spawn(move || {
            // spin a while after a job: the next region usually follows within a sample
            while let Some(job) = spin_recv_or_end(&incoming) {
                job();
            }
        });
        Helper { jobs }
    }

    fn run(&self, job: Job) {
        // a helper only ends when its sender is dropped, so this cannot fail; were it to, a
        // panic here would unwind past the jobs already sent, which borrow the caller's frame
        if self.jobs.send(job).is_err() {
            eprintln!("fricjam: a kept helper thread is gone");
            std::process::abort();
        }
    }
}

/// Receive from `r`, spinning up to [`SPIN_LIMIT`] times before blocking.
fn spin_recv<T>(r: &std::sync::mpsc::Receiver<T>) -> T {
    spin_recv_or_end(r).expect("every sender reports before it is dropped")
}

/// As [`spin_recv`]; `None` once every sender is gone.
fn spin_recv_or_end<T>(r: &std::sync::mpsc::Receiver<T>) -> Option<T> {
    for _ in 0..SPIN_LIMIT {
        match r.try_recv() {
            Ok(v) => return Some(v),
            Err(std::sync::mpsc::TryRecvError::Disconnected) => return None,
            Err(std::sync::mpsc::TryRecvError::Empty) => std::hint::spin_loop(),
        }
    }
    r.recv().ok()
}

/// The heap bytes a particle of the race's scene takes (`fricjam bench --scaling --json`,
/// `bytes_per_particle`: 605 on one thread since the force sums of the thirty-fifth session,
/// 573 before), rounded up.
const STATE_BYTES_PER_PARTICLE: usize = 608;

/// The last-level cache assumed where Linux does not give one: the size of the machines' L3
/// that these figures come from.
const ASSUMED_LAST_LEVEL_CACHE: usize = 32 << 20;

/// The systems whose state outgrows the last-level cache (CPU 0's, from sysfs;
/// `ASSUMED_LAST_LEVEL_CACHE` where there is none): 55188 particles and more with a 32 MiB
/// L3. From there on, by default, the pair pass prefetches ([`PairContext::prefetch`]) and
/// closes each particle as soon as its pairs are done, while its record and forces are in
/// cache, instead of in a pass of its own (the sweep). The bits are the same either way. In
/// turns in one process on the Zen 5 machine of the thirty-third and thirty-fourth sessions
/// (32 MiB L3; medians of 8-12 rounds, docs/speed-log.md):
/// - prefetching over not, one thread: 1.09-1.14x at 512000 disks, 1.22-1.24x at 72000 and
///   128000, but 0.96x at 32000 and at 8000, whose state the cache holds;
/// - the sweep over the plain close, both prefetching: one thread 1.12-1.18x at 512000, 1.08x at
///   128000, 1.07x at 72000, 1.01-1.03x at 32000 and 8000; two threads 1.13x at 512000, 1.09x at
///   128000, 0.99x at 72000, 1.01x at 32000 and 1.00x at 8000 (0.95x and 0.89x before the short
///   interior runs among the halo closed late, `piece_runs`). Within the cache it gains
///   nothing, so it stays off there.
pub fn beyond_cache_from() -> usize {
    crate::io::Machine::this().last_level_cache_bytes().unwrap_or(ASSUMED_LAST_LEVEL_CACHE) / STATE_BYTES_PER_PARTICLE
}

/// Pairs of a sweep's pair pass between two looks at which particles it has completed (about
/// 800 disks: their records, forces and candidates fit the L2). Against 256 pairs, in turns in
/// one process at 512000 disks on one thread: 1.02-1.19x with 1024 and 0.97-1.03x between 1024,
/// 2048 and 4096 (docs/speed-log.md).
pub const SWEEP_PAIRS: usize = 32 * forces::BLOCK;

/// A piece's particles (local indices) in runs: the early ones, interior particles whose forces
/// the piece's own pair pass completes in order, and the late ones, closed after the pass's
/// barrier, which hold every halo particle (its forces are the slot sums gathered there).
/// Other threads read the records of halo particles only, so the owner may move an interior
/// particle as soon as its pairs are done; the closes' flags and maxima combine alike in any
/// order, so where a particle goes changes no bit. The halo particles lie scattered over the
/// rows of cells next to the cut (about every other disk there at 8000 disks), so an interior
/// run shorter than [`EARLY_RUN_MIN`] goes with its halo neighbours into one late run.
fn piece_runs(halo_start: &[u32], base: usize, len: usize) -> (Vec<std::ops::Range<usize>>, Vec<std::ops::Range<usize>>) {
    let is_halo = |q: usize| !halo_start.is_empty() && halo_start[base + q] < halo_start[base + q + 1];
    let mut late: Vec<std::ops::Range<usize>> = Vec::new();
    for q in (0..len).filter(|&q| is_halo(q)) {
        match late.last_mut() {
            Some(run) if q - run.end < EARLY_RUN_MIN => run.end = q + 1,
            _ => late.push(q..q + 1),
        }
    }
    let mut early = Vec::with_capacity(late.len() + 1);
    let mut from = 0;
    for run in &late {
        if from < run.start {
            early.push(from..run.start);
        }
        from = run.end;
    }
    if from < len {
        early.push(from..len);
    }
    (early, late)
}

/// Interior particles between two halo particles of a piece closer than this close after the
/// pass with them, not in the sweep: each close call costs about as much as a few dozen disks'
/// close (at 8000 disks on two threads the scattered halo cut the sweep's closes into about 200
/// calls a step of 2-40 disks).
const EARLY_RUN_MIN: usize = 64;

/// The early runs of a piece ([`piece_runs`]), handed out in order up to a growing bound.
struct Sweep<'a> {
    runs: &'a [std::ops::Range<usize>],
    /// Early particles before this are handed out.
    done: usize,
}

impl<'a> Sweep<'a> {
    fn new(runs: &'a [std::ops::Range<usize>]) -> Self {
        Sweep { runs, done: 0 }
    }

    /// The next range of early particles before `bound` not yet handed out, if any.
    fn next_upto(&mut self, bound: usize) -> Option<std::ops::Range<usize>> {
        while let Some(run) = self.runs.first() {
            let (from, to) = (run.start.max(self.done), run.end.min(bound));
            if run.end <= bound {
                self.runs = &self.runs[1..];
            }
            if from < to {
                self.done = to;
                return Some(from..to);
            }
            if run.end > bound {
                return None;
            }
        }
        None
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::atomic::AtomicU64;

    #[test]
    fn piece_runs_put_every_halo_particle_late_and_short_gaps_with_them() {
        // a piece of 400 from particle 100 on; halo (a slot or more) at these local indices
        let halo = [0, 2, 5, 40, 200, 201, 399];
        let (base, len) = (100, 400);
        let mut halo_start = vec![0u32];
        for q in 0..base + len {
            let slots = u32::from(q >= base && halo.contains(&(q - base)));
            halo_start.push(halo_start[q] + slots);
        }
        let (early, late) = piece_runs(&halo_start, base, len);
        // gaps of 1, 2 and 34 interior disks join the first late run; 159 and 197 do not
        assert_eq!(late, vec![0..41, 200..202, 399..400]);
        assert_eq!(early, vec![41..200, 202..399]);
        // together they cover the piece once, and no early particle is a halo one
        let mut all: Vec<usize> = early.iter().chain(&late).flat_map(|r| r.clone()).collect();
        all.sort_unstable();
        assert_eq!(all, (0..len).collect::<Vec<_>>());
        assert!(early.iter().flat_map(|r| r.clone()).all(|q| !halo.contains(&q)));
        // one thread: no halo, one early run
        let (early, late) = piece_runs(&[], 0, 10);
        assert!(early.len() == 1 && early[0] == (0..10) && late.is_empty());
    }

    #[test]
    fn barrier_orders_phases_across_threads() {
        // each round every thread adds to its own counter, then after the barrier checks that
        // all counters reached the round: a missing or early release would show a lag
        let threads = 3;
        let barrier = SpinBarrier::new(threads);
        let counters: Vec<AtomicU64> = (0..threads).map(|_| AtomicU64::new(0)).collect();
        std::thread::scope(|s| {
            for k in 0..threads {
                let (barrier, counters) = (&barrier, &counters);
                s.spawn(move || {
                    for round in 1..=2000u64 {
                        counters[k].store(round, Ordering::Relaxed);
                        barrier.wait();
                        assert!(counters.iter().all(|c| c.load(Ordering::Relaxed) >= round));
                        barrier.wait();
                    }
                });
            }
        });
    }

    #[test]
    fn a_thread_sees_the_work_of_the_threads_below_it_after_their_signal() {
        // each round every thread writes its cell, signals and waits for the threads below it,
        // checks their cells; the barrier ends the round as the top of a step does
        let threads = 3;
        let (barrier, signals) = (SpinBarrier::new(threads), PassSignals::new(threads));
        let cells: Vec<AtomicU64> = (0..threads).map(|_| AtomicU64::new(0)).collect();
        std::thread::scope(|s| {
            for k in 0..threads {
                let (barrier, signals, cells) = (&barrier, &signals, &cells);
                s.spawn(move || {
                    // a failed check releases the others (a test failure, not a hang)
                    let _guard = PoisonOnPanic(barrier);
                    for round in 1..=2000usize {
                        cells[k].store(round as u64, Ordering::Relaxed);
                        signals.crossing_done(k, round);
                        signals.wait_below(k, round, barrier);
                        assert!(cells[..k].iter().all(|c| c.load(Ordering::Relaxed) >= round as u64), "thread {k}, round {round}");
                        barrier.wait();
                    }
                });
            }
        });
    }

    /// The kept helpers give each call's results in order, see the caller's borrowed data,
    /// pass a helper's panic on to the caller and still serve the calls after it, also from
    /// several callers at once (those that find them in use start threads of their own).
    #[test]
    fn kept_helpers_run_every_call_in_order_and_survive_a_panic() {
        let data: Vec<u64> = (0..100).collect();
        let sum = |k: usize, (from, to): (usize, usize)| -> u64 { data[from..to].iter().sum::<u64>() + 1000 * k as u64 };
        for threads in [1, 2, 3, 2] {
            let args: Vec<(usize, usize)> = (0..threads).map(|k| (k * 100 / threads, (k + 1) * 100 / threads)).collect();
            let expected: Vec<u64> = args.iter().enumerate().map(|(k, &a)| sum(k, a)).collect();
            assert_eq!(on_threads(args, &sum), expected);
        }
        let failed = std::panic::catch_unwind(|| on_threads(vec![0u8, 1, 2], &|k, _| if k == 2 { panic!("deliberate") } else { k }));
        assert!(failed.is_err());
        assert_eq!(on_threads(vec![5usize, 6, 7], &|k, a| a * 10 + k), vec![50, 61, 72]);
        std::thread::scope(|s| {
            let callers: Vec<_> = (0..4).map(|c| s.spawn(move || (0..50).map(|r| on_threads(vec![c, r], &|k, a| a + k).iter().sum::<usize>()).sum::<usize>())).collect();
            for (c, h) in callers.into_iter().enumerate() {
                assert_eq!(h.join().unwrap(), (0..50).map(|r| c + r + 1).sum::<usize>());
            }
        });
    }

    #[test]
    fn a_wait_sees_another_party_last_seen_on_its_cpu() {
        let barrier = SpinBarrier::new(3);
        // no party seen yet, or the CPU unknown: apart
        assert_eq!(barrier.shared_cpu(0, Some(4)), None);
        assert_eq!(barrier.shared_cpu(1, None), None);
        // party 1 begins a wait on party 0's CPU: shared, for either
        assert_eq!(barrier.shared_cpu(1, Some(4)), Some(4));
        assert_eq!(barrier.shared_cpu(0, Some(4)), Some(4));
        // party 0 moves away: apart again, whatever party 2 does elsewhere
        assert_eq!(barrier.shared_cpu(0, Some(5)), None);
        assert_eq!(barrier.shared_cpu(2, Some(6)), None);
        assert_eq!(barrier.shared_cpu(1, Some(6)), Some(6));
        // the caller's own thread (party 0) yields at once where it shares its CPU; it is never moved
        let here = current_cpu();
        let alone = SpinBarrier::new(2);
        assert_eq!(alone.spin_limit_for(0), SPIN_LIMIT);
        if here.is_some() && here == current_cpu() {
            alone.cpus[1].store(here.unwrap_or(NO_CPU), Ordering::Relaxed);
            // (unless the test thread moved in between, which only makes this spin)
            let limit = alone.spin_limit_for(0);
            assert!(limit == 0 || current_cpu() != here, "{limit}");
        }
    }

    #[test]
    fn a_cut_moves_halfway_to_equal_busy_times_within_its_bounds() {
        // thread 1 took twice as long a particle: equal times need 2/3 : 1/3, halfway is 7/12
        assert_eq!(rebalanced(&[0, 6000, 12000], &[1.0, 2.0]), vec![0, 7000, 12000]);
        // equal speeds keep the cut; a cut lands on a multiple of CUT_ALIGN
        assert_eq!(rebalanced(&[0, 4000, 8000], &[1.0, 1.0]), vec![0, 4000, 8000]);
        assert_eq!(rebalanced(&[0, 4000, 8000], &[1.0, 1.001])[1] % CUT_ALIGN, 0);
        // a freak measurement is bounded by MAX_SHARE of the even share
        assert_eq!(rebalanced(&[0, 4000, 8000], &[1.0, 100.0]), vec![0, 5600, 8000]);
        // no measurement, or too few particles: unchanged
        assert_eq!(rebalanced(&[0, 4000, 8000], &[0.0, 1.0]), vec![0, 4000, 8000]);
        assert_eq!(rebalanced(&[0, 30, 60], &[1.0, 2.0]), vec![0, 30, 60]);
        // three threads: the fast first one gains, the slow last one loses
        let next = rebalanced(&[0, 3000, 6000, 9000], &[1.0, 1.5, 2.0]);
        assert!(next[1] > 3000 && next[2] - next[1] < 3000 && next[2] > 6000 - 3000 / 2, "{next:?}");
    }

    #[test]
    fn a_cut_moves_only_at_a_new_list_build_after_enough_steps() {
        let mut cut = ThreadCut::default();
        assert_eq!(cut.starts_for(8000, 2, 1), vec![0, 4000, 8000]);
        cut.record(&[1.0, 2.0], REBALANCE_MIN_STEPS);
        // the same build: the candidates and targets of this cut still hold
        assert_eq!(cut.starts_for(8000, 2, 1), vec![0, 4000, 8000]);
        let moved = cut.starts_for(8000, 2, 2);
        assert!(moved[1] > 4000, "{moved:?}");
        // too few steps since: the next build keeps it
        cut.record(&[1.0, 3.0], REBALANCE_MIN_STEPS - 1);
        assert_eq!(cut.starts_for(8000, 2, 3), moved);
        // another thread count or particle count starts even
        assert_eq!(cut.starts_for(8000, 3, 3), vec![0, 2667, 5334, 8000]);
        cut.mode = CutMode::Shares(vec![1.0, 3.0]);
        assert_eq!(cut.starts_for(8000, 2, 3), vec![0, 2000, 8000]);
        cut.mode = CutMode::Even;
        cut.record(&[1.0, 3.0], 1000);
        assert_eq!(cut.starts_for(8000, 2, 4), vec![0, 4000, 8000]);
    }

    #[test]
    fn an_account_gives_the_time_a_step_since_an_earlier_copy_and_starts_anew_with_the_threads() {
        let mut a = ThreadAccount::default();
        let fresh = a.clone();
        a.add(&[1.0, 2.0], &[0.5, 0.25], 1000);
        // busy and waiting microseconds a step, thread by thread (round-off only)
        let close = |x: &[[f64; 2]], y: &[[f64; 2]]| x.len() == y.len() && x.iter().zip(y).all(|(p, q)| (p[0] - q[0]).abs() < 1e-9 && (p[1] - q[1]).abs() < 1e-9);
        assert!(close(&a.per_step_since(&fresh).unwrap(), &[[1000.0, 500.0], [2000.0, 250.0]]));
        let mid = a.clone();
        a.add(&[3.0, 1.0], &[0.0, 1.0], 500);
        assert!(close(&a.per_step_since(&mid).unwrap(), &[[6000.0, 0.0], [2000.0, 2000.0]]));
        // no step since: nothing to say
        assert_eq!(a.per_step_since(&a.clone()), None);
        // another thread count starts anew: the earlier copy no longer applies
        a.add(&[1.0, 1.0, 1.0], &[0.0, 0.0, 0.0], 100);
        assert_eq!(a.per_step_since(&mid), None);
        assert_eq!(a.busy_s.len(), 3);
    }

    #[test]
    fn a_panicking_thread_releases_the_others() {
        let barrier = SpinBarrier::new(2);
        let outcome = std::thread::scope(|s| {
            let waiter = s.spawn(|| {
                let _guard = PoisonOnPanic(&barrier);
                barrier.wait();
            });
            let failing = s.spawn(|| {
                let _guard = PoisonOnPanic(&barrier);
                panic!("deliberate");
            });
            (waiter.join().is_err(), failing.join().is_err())
        });
        assert_eq!(outcome, (true, true), "the waiter must panic instead of spinning forever");
    }
}
