//! The force loop: one pass over the pair list calls the contact kernel and adds each pair's
//! force and torques onto its two particles in pair order (each particle's sums in one 32-byte
//! [`ForceSum`], one 256-bit add a pair end); a second pass finishes the sums of the few
//! particles whose pairs belong to more than one thread, and kicks.
//!
//! The sum of a particle's pair forces is always taken in the order of the pairs (the
//! incidence order of [`PairList`]): pairs are listed with i < j and sorted by i, so a serial
//! scatter in pair order adds them in exactly that order. In a parallel region
//! ([`crate::team`]) thread t owns the particles [a_t, a_t+1) and the pairs whose i lies
//! there; a particle that is the j of another thread's pair (a "halo" particle, along the
//! piece boundaries) gets each of its contributions in its own slot instead, and its owner
//! sums them in pair order once those threads have finished their pass. So the result is
//! bit-identical for any thread count, with no reduction whose order depends on scheduling.
//!
//! Non-touching pairs add +0 or -0, which leaves a running sum that starts at +0 unchanged
//! (such a sum is never -0), so adding them costs no bit; they are added anyway (no
//! unpredictable branch, and each halo slot is written every step).
//!
//! Layout for speed: the pair pass reads one 64-byte [`Kinematics`] record per particle (one
//! cache line instead of six arrays), works in stack blocks of [`BLOCK`] pairs (geometry,
//! then a straight-line kernel over the block that vectorises, then the scatter), and leaves
//! the rare Coulomb rescale (three divisions and a square root) to an exact pass over the few
//! pairs that may slide. On AVX2 builds (`target-cpu=native` here) the `lanes` module does the
//! geometry and the kernel a register of pairs at a time, reading the records directly (4 x 4
//! transposes instead of the block's input arrays): eight pairs in 512-bit registers where the
//! build has AVX-512 (F and DQ), then four in 256-bit ones, one kernel written once for both
//! widths (`lanes::Lanes`); the exact pass takes four flagged pairs at a time. Each performs
//! the same IEEE operations in the same order, so its bits are those of the generic kernels.
//! (On the Zen 5 machine of the thirty-first to thirty-fifth sessions the eight-pair kernel
//! made one-thread steps of 8000 disks 1.23-1.29x faster than four pairs; an AVX-512 kernel of
//! the eleventh session had been 9 % slower on that session's machine. The divider is not
//! what bounds the pass: a 1/r from a single-precision seed and two Newton steps in place of
//! the square root and the two divisions made it about 12 % slower (docs/speed-log.md,
//! eighteenth session); the chain of dependent operations per pair counts more, and a wider
//! register carries more pairs down one chain.)
//! Per-pair results ([`PairOutput`]) are recorded only when asked (the last step of a run,
//! before measurements).

use crate::boundary::LeesEdwards;
use crate::contact::{self, ContactLaw, PairInput, PairOutput};
use crate::neighbours::PairList;
use crate::state::{Particles, Role};
use std::sync::atomic::{AtomicU64, Ordering};

/// Serial or multi-threaded execution of the same code ([`crate::team`]); the results are
/// the same bits either way.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Execution {
    Serial,
    /// The pool's threads where the job is large enough ([`Execution::threads_for`]).
    Parallel,
    /// The pool's threads whatever the size (tests of the parallel path on small systems).
    AllThreads,
}

impl Execution {
    /// Threads a step uses: 1, or the rayon pool's size (`--threads`, `RAYON_NUM_THREADS`).
    pub fn threads(self) -> usize {
        match self {
            Execution::Serial => 1,
            Execution::Parallel | Execution::AllThreads => rayon::current_num_threads().max(1),
        }
    }

    /// Threads for `steps` steps of `n` particles: [`Execution::threads`], but one where a
    /// second thread costs more than it saves (results do not depend on it): at least
    /// [`MIN_PARTICLES_PER_THREAD`] particles per thread and [`MIN_PARALLEL_WORK`] atom-steps
    /// per call, since starting the helper threads costs about 0.1 ms and the halo grows as the
    /// pieces shrink.
    pub fn threads_for(self, n: usize, steps: u64) -> usize {
        if self == Execution::AllThreads {
            return self.threads();
        }
        let most = (n / MIN_PARTICLES_PER_THREAD).max(1);
        if (n as u64).saturating_mul(steps) < MIN_PARALLEL_WORK {
            1
        } else {
            self.threads().min(most)
        }
    }
}

/// See [`Execution::threads_for`]: with N = 2000 two threads ran at 21-27 M atom-steps/s and
/// one at 28-30 M (`fricjam bench --scaling` when the bound was set).
pub const MIN_PARTICLES_PER_THREAD: usize = 2000;

/// See [`Execution::threads_for`]: about 4 ms of work, forty times the start of a thread.
pub const MIN_PARALLEL_WORK: u64 = 100_000;

/// An f64 that several threads may write and read in a parallel region (each slot by one
/// writer between two synchronisations of the team). Relaxed atomic loads and stores are plain
/// moves on x86 and ARM; the team's barrier and pass signals (release and acquire) order them.
#[derive(Debug, Default)]
#[repr(transparent)]
pub struct SharedF64(AtomicU64);

impl SharedF64 {
    #[inline(always)]
    pub fn get(&self) -> f64 {
        f64::from_bits(self.0.load(Ordering::Relaxed))
    }
    #[inline(always)]
    pub fn set(&self, v: f64) {
        self.0.store(v.to_bits(), Ordering::Relaxed)
    }
}

impl Clone for SharedF64 {
    fn clone(&self) -> Self {
        SharedF64(AtomicU64::new(self.0.load(Ordering::Relaxed)))
    }
}

/// One particle's state as the pair pass reads it, in one cache line: written by the particle's
/// owner after the drift, read by every pair.
#[derive(Clone, Debug, Default)]
#[repr(C, align(64))]
pub struct Kinematics {
    pub x: SharedF64,
    pub y: SharedF64,
    pub vx: SharedF64,
    pub vy: SharedF64,
    pub omega: SharedF64,
    pub radius: SharedF64,
    /// The half-kick factors of the region's run ([`ParticlePiece::kick_factors`]), in the
    /// line's last 16 bytes: the close reads them with the motion it loads from the line.
    pub kick_v: SharedF64,
    pub kick_omega: SharedF64,
}

impl Kinematics {
    /// x, y, vx, vy in one load (a 256-bit vector where the target has one). The record must
    /// not be written concurrently: in a parallel region its owner writes it only in the pass
    /// over its particles (the step's opening), which the team's barrier and pass signals
    /// separate from the pair passes that read it, or, for a particle no other thread reads,
    /// in its own pair pass after its last pair ([`crate::team`]).
    #[inline(always)]
    pub fn position_velocity(&self) -> [f64; 4] {
        // SAFETY: the four fields are consecutive f64-sized atomics at the start of a
        // repr(C) record; a plain read of them is not a data race (see above), and an AtomicU64
        // has the size and bit validity of an f64
        unsafe { std::ptr::read(self as *const Kinematics as *const [f64; 4]) }
    }

    #[inline(always)]
    pub fn store(&self, x: f64, y: f64, vx: f64, vy: f64, omega: f64, radius: f64) {
        self.x.set(x);
        self.y.set(y);
        self.vx.set(vx);
        self.vy.set(vy);
        self.omega.set(omega);
        self.radius.set(radius);
    }
}

/// One particle's force and torque sums as a pair pass adds them (in pair order), in one
/// 32-byte slot whose fourth lane stays zero: a pair adds onto each of its particles with one
/// 256-bit load, add and store instead of three of each into three arrays (the same IEEE
/// additions lane by lane). The pass's and the close's copy of the forces; the particle arrays
/// get them at the end of a pass or region ([`ParticlePiece::store_forces`]).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
#[repr(C, align(32))]
pub struct ForceSum {
    pub fx: f64,
    pub fy: f64,
    pub torque: f64,
    /// Zero, the lane the 256-bit add carries along.
    zero: f64,
}

impl ForceSum {
    /// Add (fx, fy, torque) onto the sums.
    #[inline(always)]
    pub fn add(&mut self, fx: f64, fy: f64, torque: f64) {
        #[cfg(all(target_arch = "x86_64", target_feature = "avx2"))]
        // SAFETY: AVX2 is enabled for the whole build; the slot is 32-byte aligned and four f64
        unsafe {
            use std::arch::x86_64::{_mm256_add_pd, _mm256_load_pd, _mm256_set_pd, _mm256_store_pd};
            let at = std::ptr::from_mut(self).cast::<f64>();
            _mm256_store_pd(at, _mm256_add_pd(_mm256_load_pd(at), _mm256_set_pd(0.0, torque, fy, fx)));
        }
        #[cfg(not(all(target_arch = "x86_64", target_feature = "avx2")))]
        {
            self.fx += fx;
            self.fy += fy;
            self.torque += torque;
        }
    }
}

/// Scratch of the force passes, kept between steps so that the step loop does not allocate:
/// the kinematics records and the force sums (one each per particle) and, for a parallel
/// region, the halo targets.
#[derive(Clone, Debug, Default)]
pub struct PairWork {
    pub kin: Vec<Kinematics>,
    pub sums: Vec<ForceSum>,
    pub targets: Targets,
    /// The threads' contact candidates, kept from one run to the next.
    pub contact: ContactCandidates,
    /// How the particles are cut among a region's threads, from their measured speed.
    pub cut: crate::team::ThreadCut,
}

/// Each thread's contact candidates ([`contact_candidates`]) with the positions and box
/// offset they were chosen at, valid for one list build and one cut into threads (`key`:
/// build, pairs, the pieces' starts); whether they still hold is decided from the positions.
#[derive(Clone, Debug, Default)]
pub struct ContactCandidates {
    pub key: (u64, usize, Vec<usize>),
    pub lists: Vec<CandidatePairs>,
    pub x: Vec<f64>,
    pub y: Vec<f64>,
    pub offset: Option<f64>,
}

impl PairWork {
    /// Size the kinematics records and force sums for n particles.
    pub fn resize(&mut self, n: usize) {
        self.kin.resize_with(n, Kinematics::default);
        self.sums.resize(n, ForceSum::default());
    }

    pub fn heap_bytes(&self) -> usize {
        self.kin.capacity() * std::mem::size_of::<Kinematics>() + self.sums.capacity() * std::mem::size_of::<ForceSum>() + self.targets.heap_bytes()
            + (self.contact.x.capacity() + self.contact.y.capacity()) * 8
            + self.contact.lists.iter().map(CandidatePairs::heap_bytes).sum::<usize>()
    }
}

/// Marks a target code that is a halo slot rather than a particle.
pub const SLOT: u32 = 1 << 31;

/// Where each pair's two contributions go when the pairs are cut among threads: per pair,
/// for side i and side j, either a particle's index within its owner's piece or `SLOT | s`,
/// the halo slot s (three [`SharedF64`], force x, force y, torque, sign applied). The halo
/// particles are both ends of every pair across two pieces; a halo particle's slots are
/// consecutive, in pair order, from `halo_start[a]`, so the order in which its pairs are
/// computed does not matter.
#[derive(Clone, Debug, Default)]
pub struct Targets {
    pub code: Vec<[u32; 2]>,
    pub halo_start: Vec<u32>,
    /// The halo particles, ascending (those with slots).
    pub halo: Vec<u32>,
    pub slots: Vec<SharedF64>,
    /// (list build, pairs) and the pieces' starts these were made for.
    key: (u64, usize),
    starts: Vec<usize>,
    /// Scratch of [`Targets::prepare`]: each particle's piece, whether it is a halo particle,
    /// and a halo particle's number of pairs (then its next free slot).
    owner: Vec<u32>,
    is_halo: Vec<bool>,
    degree: Vec<u32>,
}

impl Targets {
    /// The targets for `list` with the particle pieces `starts[t]..starts[t + 1]` (reused if
    /// the list and the cut have not changed).
    pub fn prepare(&mut self, list: &PairList, starts: &[usize]) {
        let (m, n) = (list.len(), starts.last().copied().unwrap_or(0));
        let key = (list.builds, m);
        if self.key == key && self.starts == starts && self.code.len() == m {
            return;
        }
        // each particle's piece, looked up (a search per pair end doubled the time of this)
        self.owner.clear();
        self.owner.resize(n, 0);
        for (t, w) in starts.windows(2).enumerate() {
            self.owner[w[0]..w[1]].fill(t as u32);
        }
        // slices, not the Vecs through `self` (the compiler reloaded a Vec's pointer after every
        // store), and only the halo particles' pairs counted (counting every pair's ends was a
        // chain of stores to the same i): on the race's scene 137 -> 119 us a build the least of
        // 20000, 195 -> 160 the mean
        let (pairs_i, pairs_j) = (&list.i[..m], &list.j[..m]);
        let owner = &self.owner[..];
        self.is_halo.clear();
        self.is_halo.resize(n, false);
        let halo = &mut self.is_halo[..];
        for (&a, &c) in pairs_i.iter().zip(pairs_j) {
            if owner[a as usize] != owner[c as usize] {
                halo[a as usize] = true;
                halo[c as usize] = true;
            }
        }
        // the halo particles' pairs, counted (only theirs have slots: a few percent of the disks)
        self.degree.clear();
        self.degree.resize(n, 0);
        let degree = &mut self.degree[..];
        for (&a, &c) in pairs_i.iter().zip(pairs_j) {
            let (a, c) = (a as usize, c as usize);
            if halo[a] {
                degree[a] += 1;
            }
            if halo[c] {
                degree[c] += 1;
            }
        }
        self.halo.clear();
        self.halo.extend((0..n as u32).filter(|&a| halo[a as usize]));
        self.halo_start.clear();
        self.halo_start.reserve(n + 1);
        let mut next = 0;
        self.halo_start.push(next);
        for &d in &degree[..] {
            next += d;
            self.halo_start.push(next);
        }
        // each halo particle's next free slot, in its count's place
        for &a in &self.halo {
            degree[a as usize] = self.halo_start[a as usize];
        }
        let fill = degree;
        self.code.resize(m, [0, 0]);
        let target = |a: u32, fill: &mut [u32]| -> u32 {
            let a = a as usize;
            if halo[a] {
                fill[a] += 1;
                SLOT | (fill[a] - 1)
            } else {
                (a - starts[owner[a] as usize]) as u32
            }
        };
        for ((code, &a), &c) in self.code.iter_mut().zip(pairs_i).zip(pairs_j) {
            *code = [target(a, fill), target(c, fill)];
        }
        let slots = 3 * self.halo_start[n] as usize;
        self.slots.resize_with(slots, SharedF64::default);
        self.key = key;
        self.starts.clear();
        self.starts.extend_from_slice(starts);
    }

    pub fn heap_bytes(&self) -> usize {
        self.code.capacity() * 8 + (self.halo_start.capacity() + self.halo.capacity() + self.owner.capacity() + self.degree.capacity()) * 4 + self.slots.capacity() * 8 + self.is_halo.capacity()
    }
}

/// What the pair pass reads besides the kinematics: the list's pair arrays and the box.
pub struct PairContext<'a> {
    pub i: &'a [u32],
    pub j: &'a [u32],
    pub image_x: &'a [f64],
    pub image_y: &'a [f64],
    pub lx: f64,
    pub ly: f64,
    pub offset: f64,
    /// Velocity jump across the y boundary, gamma_dot L_y.
    pub vjump: f64,
    pub law: ContactLaw,
    pub dt: f64,
    pub advance_history: bool,
    /// Ask for the lines of the j particles `PREFETCH_PAIRS` pairs ahead (`prefetch_targets`):
    /// set for systems beyond the last-level cache ([`crate::simulation::Tuning::prefetch_from`]).
    pub prefetch: bool,
}

impl<'a> PairContext<'a> {
    pub fn new(list: &'a PairList, b: &LeesEdwards, law: &ContactLaw, dt: f64, advance_history: bool) -> Self {
        PairContext {
            i: &list.i,
            j: &list.j,
            image_x: &list.image_x,
            image_y: &list.image_y,
            lx: b.lx,
            ly: b.ly,
            offset: b.offset,
            vjump: b.shear_rate * b.ly,
            law: *law,
            dt,
            advance_history,
            prefetch: false,
        }
    }
}

/// A pair's image number along x or y as the pair pass reads it: f64 in the list, i8 in the
/// dense candidates (a small integer either way; i8 makes a candidate 14 bytes smaller).
pub trait ImageCode: Copy + Send + Sync {
    fn value(self) -> f64;
    /// Four consecutive codes as a vector of f64.
    #[cfg(all(target_arch = "x86_64", target_feature = "avx2"))]
    fn load4(codes: &[Self]) -> std::arch::x86_64::__m256d;
}

impl ImageCode for f64 {
    #[inline(always)]
    fn value(self) -> f64 {
        self
    }
    #[cfg(all(target_arch = "x86_64", target_feature = "avx2"))]
    #[inline(always)]
    fn load4(codes: &[f64]) -> std::arch::x86_64::__m256d {
        let codes = &codes[..4];
        // SAFETY: four f64 in bounds (checked above); AVX2 is enabled (cfg)
        unsafe { std::arch::x86_64::_mm256_loadu_pd(codes.as_ptr()) }
    }
}

impl ImageCode for i8 {
    #[inline(always)]
    fn value(self) -> f64 {
        self as f64
    }
    #[cfg(all(target_arch = "x86_64", target_feature = "avx2"))]
    #[inline(always)]
    fn load4(codes: &[i8]) -> std::arch::x86_64::__m256d {
        use std::arch::x86_64::*;
        let four = i32::from_le_bytes([codes[0], codes[1], codes[2], codes[3]].map(|c| c as u8));
        // SAFETY: register operations only; AVX2 is enabled (cfg)
        unsafe { _mm256_cvtepi32_pd(_mm_cvtepi8_epi32(_mm_cvtsi32_si128(four))) }
    }
}

/// The pairs of one pair pass, as parallel arrays: the particles, the image codes, the halo
/// target codes ([`Targets`]; empty where all targets are i - base and j - base) and each pair's
/// index in the record (`None`: its position).
#[derive(Clone, Copy)]
pub struct PairSet<'a, T: ImageCode = f64> {
    pub i: &'a [u32],
    pub j: &'a [u32],
    pub image_x: &'a [T],
    pub image_y: &'a [T],
    pub code: &'a [[u32; 2]],
    pub index: Option<&'a [u32]>,
    /// The j of the pairs the pass runs after this set's last, as far as known (only for the
    /// prefetch: a set cut into blocks asks for the next block's lines before it starts).
    pub ahead: &'a [u32],
}

impl<'a> PairSet<'a> {
    /// Every pair of the list, in order, with no halo codes.
    pub fn all(list: &'a PairList) -> Self {
        PairSet { i: &list.i, j: &list.j, image_x: &list.image_x, image_y: &list.image_y, code: &[], index: None, ahead: &[] }
    }
}

impl<'a, T: ImageCode> PairSet<'a, T> {
    pub fn len(&self) -> usize {
        self.i.len()
    }

    pub fn is_empty(&self) -> bool {
        self.i.is_empty()
    }

    /// The pairs [start, end) of the set (their record index stays the set's; the set's pairs
    /// after them are what follows them).
    pub fn block(&self, start: usize, end: usize) -> PairSet<'a, T> {
        let code = if self.code.is_empty() { self.code } else { &self.code[start..end] };
        let ahead = if end < self.len() { &self.j[end..] } else { self.ahead };
        PairSet { i: &self.i[start..end], j: &self.j[start..end], image_x: &self.image_x[start..end], image_y: &self.image_y[start..end], code, index: self.index.map(|x| &x[start..end]), ahead }
    }
}

/// One thread's contact candidates ([`contact_candidates`]) copied out of the list into dense
/// arrays, so that the pair pass reads them in sequence: their index in the thread's pair range,
/// particles, image codes, halo codes and, during a region, their springs (the list's springs
/// hold them between regions: [`CandidatePairs::load_springs`], [`CandidatePairs::store_springs`]).
/// The candidates are the first [`CandidatePairs::len`] entries; the arrays are kept as long as
/// the last range, so that a choice writes in place.
#[derive(Clone, Debug, Default)]
pub struct CandidatePairs {
    len: usize,
    /// The candidates from here on cross to a higher piece (j beyond the thread's particles);
    /// the others come first. Each part is in list order.
    crossing_from: usize,
    /// The crossing ones' indices in the range while a choice runs.
    crossing: Vec<u32>,
    /// Whether `code` holds the candidates' halo codes (the last choice had them).
    coded: bool,
    /// The longest run of the candidates before `crossing_from` none of which has a halo slot
    /// (empty without codes): the pass leaves their codes out, so that each of their blocks
    /// scatters straight without looking at the codes (the same sums).
    slot_free: std::ops::Range<usize>,
    pub index: Vec<u32>,
    pub i: Vec<u32>,
    pub j: Vec<u32>,
    pub image_x: Vec<i8>,
    pub image_y: Vec<i8>,
    pub code: Vec<[u32; 2]>,
    pub spring: Vec<[f64; 2]>,
}

impl CandidatePairs {
    /// No candidates (the storage stays).
    pub fn clear(&mut self) {
        (self.len, self.crossing_from) = (0, 0);
    }

    /// Where the candidates that cross to a higher piece begin (they run to [`CandidatePairs::len`]).
    pub fn crossing_from(&self) -> usize {
        self.crossing_from
    }

    /// The longest run of candidates without a halo slot ([`CandidatePairs::slot_free`]'s field).
    pub fn slot_free(&self) -> std::ops::Range<usize> {
        self.slot_free.clone()
    }

    /// Room for `k` entries in every array (`code` only `with_code`).
    fn make_room(&mut self, k: usize, with_code: bool) {
        if self.index.len() < k {
            self.index.resize(k, 0);
            self.i.resize(k, 0);
            self.j.resize(k, 0);
            self.image_x.resize(k, 0);
            self.image_y.resize(k, 0);
            self.spring.resize(k, [0.0; 2]);
        }
        if with_code && self.code.len() < k {
            self.code.resize(k, [0; 2]);
        }
    }

    pub fn len(&self) -> usize {
        self.len
    }

    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// The candidates as a pair set, and their springs.
    pub fn pairs_and_springs(&mut self) -> (PairSet<'_, i8>, &mut [[f64; 2]]) {
        let n = self.len;
        let code = if self.coded { &self.code[..n] } else { &[] };
        (PairSet { i: &self.i[..n], j: &self.j[..n], image_x: &self.image_x[..n], image_y: &self.image_y[..n], code, index: Some(&self.index[..n]), ahead: &[] }, &mut self.spring[..n])
    }

    /// Take the candidates' springs from the range's springs.
    pub fn load_springs(&mut self, springs: &[[f64; 2]]) {
        for (&q, s) in self.index[..self.len].iter().zip(&mut self.spring[..self.len]) {
            *s = springs[q as usize];
        }
    }

    /// Put the candidates' springs back into the range's springs.
    pub fn store_springs(&self, springs: &mut [[f64; 2]]) {
        for (&q, s) in self.index[..self.len].iter().zip(&self.spring[..self.len]) {
            springs[q as usize] = *s;
        }
    }

    pub fn heap_bytes(&self) -> usize {
        self.index.capacity() * 12 + self.image_x.capacity() * 2 + self.code.capacity() * 8 + self.spring.capacity() * 16
    }
}

/// Pairs per stack block of the pair pass: small enough that the block's arrays stay in L1.
pub const BLOCK: usize = 64;
const _: () = assert!(BLOCK <= 64, "a block's flags are the bits of a u64");

/// A cache line on the stack: one in a function's frame ([`align_frame!`]) makes the compiler
/// align the frame to 64 bytes, and with it every 256-bit spill slot to 32 and every 512-bit
/// one to 64 (aligned moves in the disassembly).
#[repr(C, align(64))]
pub(crate) struct FrameAnchor(pub(crate) u8);

/// Aligns the calling function's stack frame to a cache line, so that its 256-bit register
/// spills never straddle two lines, whatever the depth it is called at. Without it the kept
/// helper thread's pair pass ran slower than the calling thread's: a load from a spill slot
/// that a line-crossing store had just written waited for the store (docs/speed-log.md,
/// twenty-ninth session).
macro_rules! align_frame {
    () => {
        let anchor = $crate::forces::FrameAnchor(0);
        std::hint::black_box(&anchor);
    };
}
pub(crate) use align_frame;

/// Stack arrays of one block: inputs and results, each array on cache lines of its own, so that
/// the register groups' 256-bit loads and stores of four pairs never straddle two lines.
#[repr(C, align(64))]
pub struct Block {
    dx: [f64; BLOCK],
    dy: [f64; BLOCK],
    dvx: [f64; BLOCK],
    dvy: [f64; BLOCK],
    wi: [f64; BLOCK],
    wj: [f64; BLOCK],
    ri: [f64; BLOCK],
    rj: [f64; BLOCK],
    s0: [f64; BLOCK],
    s1: [f64; BLOCK],
    n0: [f64; BLOCK],
    n1: [f64; BLOCK],
    fx: [f64; BLOCK],
    fy: [f64; BLOCK],
    ti: [f64; BLOCK],
    tj: [f64; BLOCK],
    /// The generic kernel's flags, one per pair.
    touching: [bool; BLOCK],
    check: [bool; BLOCK],
    /// The block's flags as bit masks (pair u at bit u): touching, and flagged for the exact
    /// kernel (after it: sliding).
    touching_bits: u64,
    check_bits: u64,
}

impl Default for Block {
    fn default() -> Self {
        Block::new()
    }
}

impl Block {
    pub fn new() -> Self {
        let z = [0.0; BLOCK];
        Block { dx: z, dy: z, dvx: z, dvy: z, wi: z, wj: z, ri: z, rj: z, s0: z, s1: z, n0: z, n1: z, fx: z, fy: z, ti: z, tj: z, touching: [false; BLOCK], check: [false; BLOCK], touching_bits: 0, check_bits: 0 }
    }
}

/// Where a pair pass adds its results: the force sums of the particles [base, base + len) (the
/// calling thread's piece), and the halo slots.
pub struct Accumulator<'a> {
    pub base: usize,
    pub sums: &'a mut [ForceSum],
    pub slots: &'a [SharedF64],
    /// Where the x forces of the pairs across the top wall go (the stress protocol), if any.
    pub wall: Option<WallTap<'a>>,
}

/// Marks a pair that does not join the top wall to the rest ([`WallTap`]).
pub const NOT_CROSSING: u32 = u32::MAX;

/// The pair pass's tap for the top wall's force ([`crate::walls::CrossPairs`]): per pair of the
/// pass's range (by record index), the slot that receives its x force on i, or
/// [`NOT_CROSSING`]. A pair left out of the pass writes nothing: the caller zeroes its slot.
#[derive(Clone, Copy)]
pub struct WallTap<'a> {
    pub slot_of: &'a [u32],
    pub slots: &'a [SharedF64],
}

impl WallTap<'_> {
    #[inline(always)]
    fn write(&self, index: usize, fx: f64) {
        let s = self.slot_of[index];
        if s != NOT_CROSSING {
            self.slots[s as usize].set(fx);
        }
    }
}

impl Accumulator<'_> {
    #[inline(always)]
    fn add(&mut self, target: u32, fx: f64, fy: f64, torque: f64) {
        if target & SLOT == 0 {
            self.sums[target as usize].add(fx, fy, torque);
        } else {
            let s = 3 * (target & !SLOT) as usize;
            let s = &self.slots[s..s + 3];
            s[0].set(fx);
            s[1].set(fy);
            s[2].set(torque);
        }
    }

    /// Add a pair's force (fx, fy) on i and its torques: +F and t_i onto i, -F and t_j onto j;
    /// `code` its [`Targets`] codes, `None` for targets i - base and j - base.
    #[inline(always)]
    fn add_pair(&mut self, code: Option<[u32; 2]>, i: u32, j: u32, o: &PairOutput) {
        let [ti, tj] = code.unwrap_or([i - self.base as u32, j - self.base as u32]);
        self.add(ti, o.fx, o.fy, o.torque_i);
        self.add(tj, -o.fx, -o.fy, o.torque_j);
    }

    /// [`Accumulator::add_pair`] for the pairs of a block (`pairs`, the block's part of the
    /// set), in pair order; without halo codes a straight scatter.
    #[inline(always)]
    fn add_block<T: ImageCode>(&mut self, b: &Block, pairs: &PairSet<T>) {
        let len = pairs.len().min(BLOCK);
        let (i, j, code) = (&pairs.i[..len], &pairs.j[..len], pairs.code);
        // a block without halo targets (most blocks) scatters straight: its targets are then
        // i - base and j - base, as without codes
        if !code.is_empty() {
            let code = &code[..len];
            let slotted = code.iter().enumerate().fold(0u64, |bits, (u, c)| bits | ((((c[0] | c[1]) & SLOT != 0) as u64) << u));
            if slotted != 0 {
                // a pair with a halo slot writes it every step (touching or not); the others,
                // as below, only when they touch
                let mut due = slotted | b.touching_bits;
                while due != 0 {
                    let u = due.trailing_zeros() as usize;
                    due &= due - 1;
                    let o = PairOutput { fx: b.fx[u], fy: b.fy[u], torque_i: b.ti[u], torque_j: b.tj[u], touching: true, sliding: false };
                    self.add_pair(Some(code[u]), i[u], j[u], &o);
                }
                return;
            }
        }
        let sums = &mut *self.sums;
        let base = self.base;
        // the touching pairs only: the others' results are +0 (the kernel masks them), and
        // adding +0 or -0 leaves a sum that starts at +0 as it is, so skipping them changes no
        // bit (a frozen pass: 124 -> 122 us)
        let mut touching = b.touching_bits;
        while touching != 0 {
            let u = touching.trailing_zeros() as usize;
            touching &= touching - 1;
            let (a, c) = (i[u] as usize - base, j[u] as usize - base);
            sums[a].add(b.fx[u], b.fy[u], b.ti[u]);
            sums[c].add(-b.fx[u], -b.fy[u], b.tj[u]);
        }
    }

    /// Zero the halo slots of a pair with target codes `code` (a pair left out of the pass adds
    /// nothing, so its slots must hold zeros, which leave a sum unchanged).
    fn clear_slots(&mut self, code: [u32; 2]) {
        for t in code {
            if t & SLOT != 0 {
                let s = 3 * (t & !SLOT) as usize;
                self.slots[s..s + 3].iter().for_each(|v| v.set(0.0));
            }
        }
    }
}

/// The pairs of `range` that can touch before the particles have moved by the contact skin
/// `skin` ([`crate::neighbours::rebuild_due`] with it): those with |r_ij| < a_i + a_j + skin,
/// copied in order into `out` with their springs (`springs` and `code` are the range's; `code`
/// empty with one thread), those whose j lies beyond `acc`'s particles (crossing to a higher
/// piece) after the others ([`CandidatePairs::crossing_from`]). The pairs left out do not touch
/// until then, so the kernel would give them zero force and a zero spring: their springs are
/// zeroed here and their halo slots cleared, and the pair pass may leave them out without
/// changing a bit. The caller has stored the
/// previous candidates' springs back. The test runs a block at a time (`near_bits`), the
/// copies follow its bits: per pair this was once a scalar loop that cost about as much as the
/// kernel itself.
#[allow(clippy::too_many_arguments)]
pub fn contact_candidates(c: &PairContext, kin: &[Kinematics], range: std::ops::Range<usize>, skin: f64, springs: &mut [[f64; 2]], code: &[[u32; 2]], acc: &mut Accumulator, out: &mut CandidatePairs) {
    // a pair whose j lies beyond the accumulator's particles crosses to a higher piece
    let piece_end = (acc.base + acc.sums.len()) as u32;
    let k = range.len();
    let springs = &mut springs[..k];
    let (li, lj, imx, imy) = (&c.i[range.clone()], &c.j[range.clone()], &c.image_x[range.clone()], &c.image_y[range]);
    let with_code = !code.is_empty();
    out.make_room(k, with_code);
    // a block's test first (vectorised, no store), then its candidates copied by their bits: a
    // branch per pair on the test would be mispredicted for about one pair in four
    let source = Source { i: li, j: lj, image_x: imx, image_y: imy, code };
    let mut len = 0;
    out.crossing.clear();
    for start in (0..k).step_by(BLOCK) {
        let end = k.min(start + BLOCK);
        let near = near_bits(c, kin, &li[start..end], &lj[start..end], &imx[start..end], &imy[start..end], skin);
        let mut chosen = near;
        while chosen != 0 {
            let q = start + chosen.trailing_zeros() as usize;
            chosen &= chosen - 1;
            if lj[q] >= piece_end {
                out.crossing.push(q as u32);
            } else {
                source.copy(out, len, q, springs);
                len += 1;
            }
        }
        let mut left_out = !near & (u64::MAX >> (BLOCK - (end - start)));
        while left_out != 0 {
            let q = start + left_out.trailing_zeros() as usize;
            left_out &= left_out - 1;
            springs[q] = [0.0, 0.0];
            if with_code {
                acc.clear_slots(code[q]);
            }
        }
    }
    // the crossing ones after the others (their springs are untouched by the zeroing above)
    out.crossing_from = len;
    let crossing = std::mem::take(&mut out.crossing);
    for &q in &crossing {
        source.copy(out, len, q as usize, springs);
        len += 1;
    }
    out.crossing = crossing;
    (out.len, out.coded) = (len, with_code);
    out.slot_free = if with_code { longest_slot_free(&out.code[..out.crossing_from]) } else { 0..0 };
}

/// The longest run of `code` with no halo slot on either side.
fn longest_slot_free(code: &[[u32; 2]]) -> std::ops::Range<usize> {
    let (mut best, mut from) = (0..0, 0);
    for (q, c) in code.iter().enumerate() {
        if (c[0] | c[1]) & SLOT != 0 {
            if q - from > best.len() {
                best = from..q;
            }
            from = q + 1;
        }
    }
    if code.len().saturating_sub(from) > best.len() {
        best = from..code.len();
    }
    best
}

/// `pairs[start..end]` in up to three parts for `pass`, the part inside `free` (no pair with a
/// halo slot) with its codes left out: its blocks then scatter straight, which is the same
/// arithmetic as through the codes.
pub fn by_slot_free<'a>(pairs: &PairSet<'a, i8>, start: usize, end: usize, free: &std::ops::Range<usize>, mut pass: impl FnMut(PairSet<'a, i8>, std::ops::Range<usize>)) {
    let (a, b) = (free.start.clamp(start, end), free.end.clamp(start, end));
    if a >= b {
        pass(pairs.block(start, end), start..end);
        return;
    }
    if start < a {
        pass(pairs.block(start, a), start..a);
    }
    pass(PairSet { code: &[], ..pairs.block(a, b) }, a..b);
    if b < end {
        pass(pairs.block(b, end), b..end);
    }
}

/// The list's pairs of a choice ([`contact_candidates`]), and their halo codes (or none).
struct Source<'a> {
    i: &'a [u32],
    j: &'a [u32],
    image_x: &'a [f64],
    image_y: &'a [f64],
    code: &'a [[u32; 2]],
}

impl Source<'_> {
    /// The pair q as candidate number `at` (a call per candidate: inlined, it costs a few
    /// stores instead of a call).
    #[inline(always)]
    fn copy(&self, out: &mut CandidatePairs, at: usize, q: usize, springs: &[[f64; 2]]) {
        (out.index[at], out.i[at], out.j[at]) = (q as u32, self.i[q], self.j[q]);
        (out.image_x[at], out.image_y[at]) = (image_code(self.image_x[q]), image_code(self.image_y[q]));
        out.spring[at] = springs[q];
        if !self.code.is_empty() {
            out.code[at] = self.code[q];
        }
    }
}

/// On AVX2 builds, `$group` with `$v` a register type ([`lanes::Lanes`]) over the whole
/// registers of pairs among the first `$k`: u = 0, 8, 16, ... with `$v` the eight-pair
/// [`lanes::Octet`] on AVX-512 builds, then four at a time with [`lanes::Quad`]. The number of
/// pairs done, the rest being for the generic code (0, and `$group` not compiled, on other
/// builds).
macro_rules! register_groups {
    ($k:expr, |$u:ident, $v:ident| $group:expr) => {{
        #[cfg(not(all(target_arch = "x86_64", target_feature = "avx2")))]
        let done = {
            let _ = $k;
            0
        };
        #[cfg(all(target_arch = "x86_64", target_feature = "avx2"))]
        let done = {
            let k = $k;
            #[cfg(target_feature = "avx512dq")]
            let octets = {
                type $v = lanes::Octet;
                let grouped = k / 8 * 8;
                for $u in (0..grouped).step_by(8) {
                    $group;
                }
                grouped
            };
            #[cfg(not(target_feature = "avx512dq"))]
            let octets = 0;
            type $v = lanes::Quad;
            let grouped = k / lanes::WIDTH * lanes::WIDTH;
            for $u in (octets..grouped).step_by(lanes::WIDTH) {
                $group;
            }
            grouped
        };
        done
    }};
}

/// Panics unless every particle of the pairs (i, j) has a record in `kin`: the register groups
/// read records without a check of their own, so a block is checked once here (a vectorised
/// maximum; a check a record cost about 4 % of a one-thread step).
#[inline(always)]
fn assert_records(kin: &[Kinematics], i: &[u32], j: &[u32]) {
    let top = |a: &[u32]| a.iter().fold(0, |m, &x| m.max(x));
    let top = top(i).max(top(j));
    assert!(i.is_empty() && j.is_empty() || (top as usize) < kin.len(), "a pair of particle {top}, beyond the {} records", kin.len());
}

/// Bit u set when pair u of these (at most [`BLOCK`]) is closer than a_i + a_j + skin: the
/// geometry of [`pair_input`], operation for operation (four pairs at a time on AVX2 builds).
#[inline(always)]
fn near_bits(c: &PairContext, kin: &[Kinematics], i: &[u32], j: &[u32], imx: &[f64], imy: &[f64], skin: f64) -> u64 {
    let k = i.len().min(BLOCK);
    let (i, j, imx, imy) = (&i[..k], &j[..k], &imx[..k], &imy[..k]);
    assert_records(kin, i, j);
    let mut bits = 0;
    // SAFETY: AVX2 builds only; the group's slices are checked, its particles just above
    let from = register_groups!(k, |u, V| bits |= unsafe { lanes::near_group::<V>(c, kin, &i[u..], &j[u..], &imx[u..], &imy[u..], skin) } << u);
    for u in from..k {
        let p = pair_input(c, kin, i[u], j[u], imx[u], imy[u]);
        let cut = p.radius_i + p.radius_j + skin;
        bits |= ((p.dx * p.dx + p.dy * p.dy < cut * cut) as u64) << u;
    }
    bits
}

/// A listed image number as a candidate's code (exact: image numbers are small integers).
#[inline(always)]
fn image_code(n: f64) -> i8 {
    let code = n as i8;
    assert!(code as f64 == n, "image number {n} does not fit a candidate's i8 code");
    code
}

/// The pair pass over the pairs of `pairs` (all with i in the accumulator's piece): the contact
/// kernel on each, the springs (`springs`, one per pair of the set) updated, the results added
/// onto the particles ([`Accumulator`], whose force arrays the caller has zeroed), and, if
/// `record` is not empty, each pair's result stored there at its index (the caller zeroes the
/// rest).
pub fn pair_piece<T: ImageCode>(c: &PairContext, kin: &[Kinematics], pairs: &PairSet<T>, springs: &mut [[f64; 2]], acc: &mut Accumulator, record: &mut [PairOutput]) {
    pair_piece_in(c, kin, pairs, springs, acc, record, &mut Block::new());
}

/// [`pair_piece`] with the caller's scratch block, for a pass that goes in many short calls.
pub fn pair_piece_in<T: ImageCode>(c: &PairContext, kin: &[Kinematics], pairs: &PairSet<T>, springs: &mut [[f64; 2]], acc: &mut Accumulator, record: &mut [PairOutput], b: &mut Block) {
    align_frame!();
    let count = pairs.len();
    let springs = &mut springs[..count];
    let recording = !record.is_empty();
    let mut start = 0;
    while start < count {
        let end = count.min(start + BLOCK);
        let block = pairs.block(start, end);
        if c.prefetch {
            // the pairs PREFETCH_PAIRS on: the set's own, then those after it
            let (from, to) = (start + PREFETCH_PAIRS, end + PREFETCH_PAIRS);
            prefetch_targets(kin, acc, &pairs.j[count.min(from)..count.min(to)]);
            let beyond = pairs.ahead.len();
            prefetch_targets(kin, acc, &pairs.ahead[from.saturating_sub(count).min(beyond)..to.saturating_sub(count).min(beyond)]);
        }
        let index_of = |u: usize| block.index.map_or(start + u, |x| x[u] as usize);
        let len = block.len();
        // the register groups and the exact redo below read the records unchecked
        assert_records(kin, block.i, block.j);
        if c.law.is_frictionless() {
            for u in 0..len {
                let input = pair_input(c, kin, block.i[u], block.j[u], block.image_x[u].value(), block.image_y[u].value());
                let o = contact::frictionless(&c.law, &input);
                // every pair, touching or not: a halo slot must be written each step
                acc.add_pair(block.code.get(u).copied(), block.i[u], block.j[u], &o);
                if let Some(tap) = acc.wall {
                    tap.write(index_of(u), o.fx);
                }
                if recording {
                    record[index_of(u)] = o;
                }
            }
            start = end;
            continue;
        }
        let bs = &mut springs[start..end];
        frictional_block(c, kin, b, &block, bs);
        // 3: the pairs that may slide through the exact kernel (rare: about one group of four
        // in ten has one), then every result onto its particles (and the record)
        let mut flagged = b.check_bits;
        #[cfg(all(target_arch = "x86_64", target_feature = "avx2"))]
        while flagged != 0 {
            // four flagged pairs at a time, the last one repeated to fill a group (it then
            // writes the same results twice)
            let mut us = [0usize; lanes::WIDTH];
            for l in 0..lanes::WIDTH {
                us[l] = if flagged != 0 { flagged.trailing_zeros() as usize } else { us[l - 1] };
                flagged &= flagged.wrapping_sub(1);
            }
            // SAFETY: AVX2 builds only; the positions are the block's, its particles checked
            let sliding = unsafe {
                if c.advance_history {
                    lanes::exact_group::<true, T>(c, kin, b, us, &block, bs)
                } else {
                    lanes::exact_group::<false, T>(c, kin, b, us, &block, bs)
                }
            };
            for (l, &u) in us.iter().enumerate() {
                if sliding >> l & 1 == 0 {
                    b.check_bits &= !(1 << u);
                }
            }
        }
        // elsewhere one at a time
        #[cfg(not(all(target_arch = "x86_64", target_feature = "avx2")))]
        while flagged != 0 {
            let u = flagged.trailing_zeros() as usize;
            flagged &= flagged - 1;
            // the kernel left such a pair's spring as it was; its input again, bit for bit
            let p = pair_input(c, kin, block.i[u], block.j[u], block.image_x[u].value(), block.image_y[u].value());
            let mut spring = bs[u];
            let o = contact::frictional(&c.law, &p, &mut spring, c.dt, c.advance_history);
            bs[u] = spring;
            (b.fx[u], b.fy[u], b.ti[u], b.tj[u]) = (o.fx, o.fy, o.torque_i, o.torque_j);
            if !o.sliding {
                b.check_bits &= !(1 << u);
            }
        }
        acc.add_block(b, &block);
        if let Some(tap) = acc.wall {
            (0..len).for_each(|u| tap.write(index_of(u), b.fx[u]));
        }
        if recording {
            let bit = |mask: u64, u: usize| mask >> u & 1 != 0;
            for u in 0..len {
                // after the fix-up, the check bits are the sliding flags
                record[index_of(u)] = PairOutput { fx: b.fx[u], fy: b.fy[u], torque_i: b.ti[u], torque_j: b.tj[u], touching: bit(b.touching_bits, u), sliding: bit(b.check_bits, u) };
            }
        }
        start = end;
    }
}

/// How far ahead of its block the pair pass asks for its pairs' lines: two blocks. At 512000
/// disks one and eight blocks gained less (docs/speed-log.md, thirty-third session).
const PREFETCH_PAIRS: usize = 2 * BLOCK;

/// Ask for the cache lines that the pairs with these j will read and add to: each j's record
/// and force sums (two lines; a hint, no value changes). The j of the next cell row are first met a row
/// of particles ahead of their i; beyond the last-level cache their records and sums come from
/// memory, and the hardware's prefetchers, which follow the pass's streams, do not ask for them
/// (the pass's loads of records took a third of its samples at 512000 disks).
#[inline(always)]
fn prefetch_targets(kin: &[Kinematics], acc: &Accumulator, j: &[u32]) {
    #[cfg(target_arch = "x86_64")]
    {
        use std::arch::x86_64::{_mm_prefetch, _MM_HINT_T0};
        // addresses by wrapping arithmetic, unchecked: a j beyond the piece (a crossing pair,
        // summed in slots) names a line the pass does not need, which costs a wasted request
        let records = kin.as_ptr();
        let sums = acc.sums.as_ptr().wrapping_sub(acc.base);
        for &q in j {
            let q = q as usize;
            // SAFETY: a prefetch neither reads nor writes memory, and faults on no address
            unsafe {
                _mm_prefetch::<_MM_HINT_T0>(records.wrapping_add(q).cast());
                _mm_prefetch::<_MM_HINT_T0>(sums.wrapping_add(q).cast());
            }
        }
    }
    #[cfg(not(target_arch = "x86_64"))]
    let _ = (kin, acc, j);
}

#[inline(always)]
fn pair_input(c: &PairContext, kin: &[Kinematics], a: u32, b: u32, imx: f64, imy: f64) -> PairInput {
    let (ka, kb) = (&kin[a as usize], &kin[b as usize]);
    let (pa, pb) = (ka.position_velocity(), kb.position_velocity());
    // (a - b) - shift lane by lane, one vector operation each; dvy - 0 is dvy (also for -0)
    let shift = [imx * c.lx + imy * c.offset, imy * c.ly, imy * c.vjump, 0.0];
    let d: [f64; 4] = std::array::from_fn(|l| pa[l] - pb[l] - shift[l]);
    PairInput {
        dx: d[0],
        dy: d[1],
        dvx: d[2],
        dvy: d[3],
        omega_i: ka.omega.get(),
        omega_j: kb.omega.get(),
        radius_i: ka.radius.get(),
        radius_j: kb.radius.get(),
    }
}

/// Steps 1 and 2 of one block of at most [`BLOCK`] frictional pairs (the block's part of the
/// set: particles, image codes, springs): geometry, then the kernel. The block gets each pair's
/// forces, torques and flags; the springs of the pairs that stick (or do not touch) are
/// updated, those of the flagged pairs left for the exact kernel.
#[inline(always)]
fn frictional_block<T: ImageCode>(c: &PairContext, kin: &[Kinematics], b: &mut Block, pairs: &PairSet<T>, springs: &mut [[f64; 2]]) {
    let k = pairs.len().min(BLOCK);
    let (i, j, imx, imy, springs) = (&pairs.i[..k], &pairs.j[..k], &pairs.image_x[..k], &pairs.image_y[..k], &mut springs[..k]);
    (b.touching_bits, b.check_bits) = (0, 0);
    // groups of four pairs in 256-bit registers, the rest below
    // SAFETY: AVX2 builds only; u + 4 <= k, within the set and the springs; the caller
    // checked the block's particles (assert_records)
    let from = register_groups!(k, |u, V| unsafe {
        if c.advance_history {
            lanes::sticking_group::<V, true, T>(c, kin, b, u, pairs, springs)
        } else {
            lanes::sticking_group::<V, false, T>(c, kin, b, u, pairs, springs)
        }
    });
    // 1: geometry of every pair into the block; no store address depends on a loaded value, so
    // the (cache-missing) loads of many pairs are in flight together
    for u in from..k {
        let p = pair_input(c, kin, i[u], j[u], imx[u].value(), imy[u].value());
        b.dx[u] = p.dx;
        b.dy[u] = p.dy;
        b.dvx[u] = p.dvx;
        b.dvy[u] = p.dvy;
        b.wi[u] = p.omega_i;
        b.wj[u] = p.omega_j;
        b.ri[u] = p.radius_i;
        b.rj[u] = p.radius_j;
        b.s0[u] = springs[u][0];
        b.s1[u] = springs[u][1];
    }
    // 2: the contact law on the whole block, straight-line code, non-touching pairs masked
    if c.advance_history {
        sticking_kernel::<true>(&c.law, c.dt, b, from, k);
    } else {
        sticking_kernel::<false>(&c.law, c.dt, b, from, k);
    }
    // u indexes five arrays of the block alike
    #[allow(clippy::needless_range_loop)]
    for u in from..k {
        if !b.check[u] {
            springs[u] = [b.n0[u], b.n1[u]];
        }
        b.touching_bits |= (b.touching[u] as u64) << u;
        b.check_bits |= (b.check[u] as u64) << u;
    }
}

/// The factor of the conservative stick test (see [`sticking_kernel`]).
const STICK_MARGIN: f64 = 1.0 - 1e-9;

/// [`contact::frictional`] on the pairs of a block, assuming they stick, with a flag on each
/// touching pair that might slide. Bit for bit the arithmetic of the kernel for a pair that
/// sticks, and zero force and spring for a pair that does not touch (selected, not branched).
/// The Coulomb test |F_t| > mu |F_n| is replaced by a conservative test on the squares (no
/// square root): a pair passes it only if |F_t|^2 < mu^2 F_n^2 (1 - 1e-9) with the right side
/// a normal number, which bounds the rounding of both squares and of the square root well
/// inside the 1e-9 margin, so a pair not flagged does not slide. Flagged pairs (and any
/// non-finite case) are redone by the exact kernel.
#[inline(always)]
fn sticking_kernel<const ADVANCE: bool>(law: &ContactLaw, dt: f64, b: &mut Block, from: usize, k: usize) {
    let ContactLaw { kn, kt, gamma_n, gamma_t, mu } = *law;
    let margin = STICK_MARGIN;
    let k = k.min(BLOCK);
    for q in from..k {
        let (dx, dy) = (b.dx[q], b.dy[q]);
        let rsq = dx * dx + dy * dy;
        let radsum = b.ri[q] + b.rj[q];
        let touching = !(rsq >= radsum * radsum);
        let r = rsq.sqrt();
        let rinv = 1.0 / r;
        let rsqinv = 1.0 / rsq;
        let vnnr = b.dvx[q] * dx + b.dvy[q] * dy;
        let vt1 = b.dvx[q] - dx * vnnr * rsqinv;
        let vt2 = b.dvy[q] - dy * vnnr * rsqinv;
        let wr3 = (b.ri[q] * b.wi[q] + b.rj[q] * b.wj[q]) * rinv;
        let damp = gamma_n * vnnr * rsqinv;
        let ccel = kn * (radsum - r) * rinv - damp;
        let vtr1 = vt1 + dy * wr3;
        let vtr2 = vt2 - dx * wr3;
        let (mut a0, mut a1) = (b.s0[q], b.s1[q]);
        if ADVANCE {
            a0 += vtr1 * dt;
            a1 += vtr2 * dt;
        }
        let rsht = (a0 * dx + a1 * dy) * rsqinv;
        if ADVANCE {
            a0 -= rsht * dx;
            a1 -= rsht * dy;
        }
        let fs1 = -(kt * a0 + gamma_t * vtr1);
        let fs2 = -(kt * a1 + gamma_t * vtr2);
        let fnorm = mu * (ccel * r).abs();
        let limit = fnorm * fnorm * margin;
        let sticks = (fs1 * fs1 + fs2 * fs2) < limit && limit >= f64::MIN_POSITIVE;
        let tor3 = rinv * (dx * fs2 - dy * fs1);
        let keep = |v: f64| if touching { v } else { 0.0 };
        b.touching[q] = touching;
        b.check[q] = touching & !sticks;
        b.n0[q] = keep(a0);
        b.n1[q] = keep(a1);
        b.fx[q] = keep(dx * ccel + fs1);
        b.fy[q] = keep(dy * ccel + fs2);
        b.ti[q] = keep(-b.ri[q] * tor3);
        b.tj[q] = keep(-b.rj[q] * tor3);
    }
}

/// [`sticking_kernel`] on four pairs at a time in 256-bit registers (AVX2), their geometry read
/// straight from the kinematics records: the same IEEE operations in the same order lane by
/// lane (no fused multiply-add), so the same bits, without the block's input arrays.
#[cfg(all(target_arch = "x86_64", target_feature = "avx2"))]
mod lanes {
    use super::{Block, ContactLaw, ForceSum, ImageCode, Kinematics, PairContext, PairSet, STICK_MARGIN};
    use std::arch::x86_64::*;

    pub const WIDTH: usize = 4;

    /// The first four f64 of record k (x, y, vx, vy) and the next two (omega, radius); the
    /// caller has checked k (no check a record here: those cost about 4 % of a one-thread step).
    #[inline(always)]
    unsafe fn record(kin: &[Kinematics], k: u32) -> (__m256d, __m128d) {
        // SAFETY (caller): k < kin.len() ([`super::assert_records`]); no thread writes a record
        // during a pair pass (see Kinematics::position_velocity); the record is 64-byte
        // aligned and holds six f64
        let p = (kin.get_unchecked(k as usize) as *const Kinematics).cast::<f64>();
        (_mm256_load_pd(p), _mm_load_pd(p.add(4)))
    }

    /// Lane l of the result is lane `l` of the four records' differences (x, y, vx, vy): the
    /// 4 x 4 transpose of `d`.
    #[inline(always)]
    unsafe fn transpose(d: [__m256d; 4]) -> [__m256d; 4] {
        let t0 = _mm256_unpacklo_pd(d[0], d[1]);
        let t1 = _mm256_unpackhi_pd(d[0], d[1]);
        let t2 = _mm256_unpacklo_pd(d[2], d[3]);
        let t3 = _mm256_unpackhi_pd(d[2], d[3]);
        [_mm256_permute2f128_pd(t0, t2, 0x20), _mm256_permute2f128_pd(t1, t3, 0x20), _mm256_permute2f128_pd(t0, t2, 0x31), _mm256_permute2f128_pd(t1, t3, 0x31)]
    }

    /// (omega, radius) of four records as the vectors of the four omegas and the four radii.
    #[inline(always)]
    unsafe fn omega_radius(w: [__m128d; 4]) -> (__m256d, __m256d) {
        let a02 = _mm256_insertf128_pd(_mm256_castpd128_pd256(w[0]), w[2], 1);
        let a13 = _mm256_insertf128_pd(_mm256_castpd128_pd256(w[1]), w[3], 1);
        (_mm256_unpacklo_pd(a02, a13), _mm256_unpackhi_pd(a02, a13))
    }

    /// The records' x, y, vx, vy and omega from the arrays, four particles at a time (a 4 x 4
    /// transpose, one 256-bit store per record); returns how many it stored (a multiple of 4).
    #[inline(always)]
    pub unsafe fn store_motion(records: &[Kinematics], x: &[f64], y: &[f64], vx: &[f64], vy: &[f64], omega: &[f64]) -> usize {
        let k = records.len().min(x.len()).min(y.len()).min(vx.len()).min(vy.len()).min(omega.len());
        let grouped = k / WIDTH * WIDTH;
        for q in (0..grouped).step_by(WIDTH) {
            // SAFETY (caller): no other thread reads or writes these records now (they are
            // written only in the pass over their owner's particles, between the team's
            // synchronisations)
            let load = |a: &[f64]| _mm256_loadu_pd(a[q..q + WIDTH].as_ptr());
            let rows = transpose([load(x), load(y), load(vx), load(vy)]);
            for (l, row) in rows.into_iter().enumerate() {
                let r = &records[q + l];
                _mm256_store_pd((r as *const Kinematics).cast::<f64>().cast_mut(), row);
                r.omega.set(omega[q + l]);
            }
        }
        grouped
    }

    /// [`super::store_records`] four particles at a time (two 4 x 4 transposes, two 256-bit
    /// stores a record); returns how many it stored (a multiple of 4).
    #[inline(always)]
    pub unsafe fn store_records(records: &[Kinematics], fields: [&[f64]; 8]) -> usize {
        let k = fields.iter().fold(records.len(), |k, a| k.min(a.len()));
        let grouped = k / WIDTH * WIDTH;
        for q in (0..grouped).step_by(WIDTH) {
            // SAFETY (caller): no other thread reads or writes these records now (as in
            // store_motion); a record is 64-byte aligned
            let load = |f: usize| _mm256_loadu_pd(fields[f][q..q + WIDTH].as_ptr());
            let motion = transpose([load(0), load(1), load(2), load(3)]);
            let rest = transpose([load(4), load(5), load(6), load(7)]);
            for l in 0..WIDTH {
                let r = (&records[q + l] as *const Kinematics).cast::<f64>().cast_mut();
                _mm256_store_pd(r, motion[l]);
                _mm256_store_pd(r.add(4), rest[l]);
            }
        }
        grouped
    }

    /// The inverse of [`store_motion`], with the kick factors: x, y, vx, vy, omega and the
    /// factors of the records into `motion`, four particles at a time (two 4 x 4 transposes);
    /// returns how many it loaded (a multiple of 4).
    #[inline(always)]
    pub unsafe fn load_motion(records: &[Kinematics], mut motion: [&mut [f64]; 7]) -> usize {
        let k = motion.iter().fold(records.len(), |k, a| k.min(a.len()));
        let grouped = k / WIDTH * WIDTH;
        for q in (0..grouped).step_by(WIDTH) {
            // SAFETY (caller): no other thread writes these records now (as in store_motion)
            let load = |l: usize, half: usize| _mm256_load_pd((&records[q + l] as *const Kinematics).cast::<f64>().add(4 * half));
            let first = transpose([load(0, 0), load(1, 0), load(2, 0), load(3, 0)]);
            let [om, _radius, kick_v, kick_omega] = transpose([load(0, 1), load(1, 1), load(2, 1), load(3, 1)]);
            for (a, v) in motion.iter_mut().zip(first.into_iter().chain([om, kick_v, kick_omega])) {
                _mm256_storeu_pd(a[q..q + WIDTH].as_mut_ptr(), v);
            }
        }
        grouped
    }

    /// [`super::take_sums`] (`ZERO`) and [`super::copy_sums`] four particles at a time (a 4 x 4
    /// transpose); returns how many it took (a multiple of 4). The first `k` slots from `sums`
    /// are read, and with `ZERO` zeroed.
    #[inline(always)]
    pub unsafe fn sums_into<const ZERO: bool>(sums: *mut ForceSum, k: usize, fx: &mut [f64], fy: &mut [f64], torque: &mut [f64]) -> usize {
        let k = k.min(fx.len()).min(fy.len()).min(torque.len());
        let grouped = k / WIDTH * WIDTH;
        for q in (0..grouped).step_by(WIDTH) {
            // a slot is 32-byte aligned and holds four f64; q + 3 < k
            let base = sums.add(q);
            let at = |l: usize| base.add(l).cast::<f64>();
            let [sx, sy, st, _] = transpose([_mm256_load_pd(at(0)), _mm256_load_pd(at(1)), _mm256_load_pd(at(2)), _mm256_load_pd(at(3))]);
            if ZERO {
                for l in 0..WIDTH {
                    _mm256_store_pd(at(l), _mm256_setzero_pd());
                }
            }
            _mm256_storeu_pd(fx[q..q + WIDTH].as_mut_ptr(), sx);
            _mm256_storeu_pd(fy[q..q + WIDTH].as_mut_ptr(), sy);
            _mm256_storeu_pd(torque[q..q + WIDTH].as_mut_ptr(), st);
        }
        grouped
    }

    /// The arithmetic of the register kernels at one width, lane by lane the IEEE operations of
    /// the generic kernels (no fused multiply-add): [`Quad`], four pairs in 256-bit registers
    /// (AVX2), and [`Octet`], eight in 512-bit ones (AVX-512). Each impl exists only where the
    /// build enables its instructions for the whole program, which makes its intrinsics sound.
    pub trait Lanes: Copy {
        /// Pairs a register holds.
        const WIDTH: usize;
        /// One flag a lane: a vector of all-ones or all-zeros lanes, or a mask register.
        type Mask: Copy;
        fn splat(v: f64) -> Self;
        fn add(self, b: Self) -> Self;
        fn sub(self, b: Self) -> Self;
        fn mul(self, b: Self) -> Self;
        fn div(self, b: Self) -> Self;
        fn sqrt(self) -> Self;
        /// The sign bit flipped (-a).
        fn neg(self) -> Self;
        /// The sign bit cleared (|a|).
        fn abs(self) -> Self;
        /// Lanes where !(a >= b), NaN included (the generic kernel's `touching`).
        fn not_ge(self, b: Self) -> Self::Mask;
        /// Lanes where a < b, and where a >= b; neither for NaN.
        fn lt(self, b: Self) -> Self::Mask;
        fn ge(self, b: Self) -> Self::Mask;
        fn both(m: Self::Mask, n: Self::Mask) -> Self::Mask;
        /// m and not n.
        fn but_not(m: Self::Mask, n: Self::Mask) -> Self::Mask;
        /// Lane l's flag at bit l.
        fn bits(m: Self::Mask) -> u64;
        /// The lanes of `self` where `m`, +0 in the others.
        fn keep(self, m: Self::Mask) -> Self;
        /// The lanes of `other` where `m`, of `self` in the others.
        fn replaced(self, m: Self::Mask, other: Self) -> Self;
        /// Into to[..WIDTH].
        fn store(self, to: &mut [f64]);
        /// The geometry of the pairs (i[l], j[l]) with image numbers (imx[l], imy[l]), l < WIDTH:
        /// (record_i - record_j) - shift, and the two spins and radii.
        ///
        /// # Safety
        /// Every i[l] and j[l] has a record in `kin` ([`super::assert_records`]); no thread writes
        /// a record during a pair pass.
        unsafe fn geometry<T: ImageCode>(c: &PairContext, kin: &[Kinematics], i: &[u32], j: &[u32], imx: &[T], imy: &[T]) -> Geometry<Self>;
        /// The springs of WIDTH pairs as the vector of their s0 and that of their s1.
        fn load_springs(springs: &[[f64; 2]]) -> (Self, Self);
        /// The inverse of `load_springs`.
        fn store_springs(springs: &mut [[f64; 2]], s0: Self, s1: Self);
    }

    /// Four pairs in 256-bit registers.
    pub type Quad = __m256d;

    // SAFETY (every unsafe block of the impl): AVX2 is enabled for the whole build (cfg of the
    // module), and each load or store is of a slice checked to hold WIDTH values
    impl Lanes for Quad {
        const WIDTH: usize = WIDTH;
        type Mask = __m256d;
        #[inline(always)]
        fn splat(v: f64) -> Self {
            unsafe { _mm256_set1_pd(v) }
        }
        #[inline(always)]
        fn add(self, b: Self) -> Self {
            unsafe { _mm256_add_pd(self, b) }
        }
        #[inline(always)]
        fn sub(self, b: Self) -> Self {
            unsafe { _mm256_sub_pd(self, b) }
        }
        #[inline(always)]
        fn mul(self, b: Self) -> Self {
            unsafe { _mm256_mul_pd(self, b) }
        }
        #[inline(always)]
        fn div(self, b: Self) -> Self {
            unsafe { _mm256_div_pd(self, b) }
        }
        #[inline(always)]
        fn sqrt(self) -> Self {
            unsafe { _mm256_sqrt_pd(self) }
        }
        #[inline(always)]
        fn neg(self) -> Self {
            unsafe { _mm256_xor_pd(self, _mm256_set1_pd(-0.0)) }
        }
        #[inline(always)]
        fn abs(self) -> Self {
            unsafe { _mm256_andnot_pd(_mm256_set1_pd(-0.0), self) }
        }
        #[inline(always)]
        fn not_ge(self, b: Self) -> Self::Mask {
            unsafe { _mm256_cmp_pd(self, b, _CMP_NGE_UQ) }
        }
        #[inline(always)]
        fn lt(self, b: Self) -> Self::Mask {
            unsafe { _mm256_cmp_pd(self, b, _CMP_LT_OQ) }
        }
        #[inline(always)]
        fn ge(self, b: Self) -> Self::Mask {
            unsafe { _mm256_cmp_pd(self, b, _CMP_GE_OQ) }
        }
        #[inline(always)]
        fn both(m: Self::Mask, n: Self::Mask) -> Self::Mask {
            unsafe { _mm256_and_pd(m, n) }
        }
        #[inline(always)]
        fn but_not(m: Self::Mask, n: Self::Mask) -> Self::Mask {
            unsafe { _mm256_andnot_pd(n, m) }
        }
        #[inline(always)]
        fn bits(m: Self::Mask) -> u64 {
            unsafe { _mm256_movemask_pd(m) as u64 }
        }
        #[inline(always)]
        fn keep(self, m: Self::Mask) -> Self {
            unsafe { _mm256_and_pd(m, self) }
        }
        #[inline(always)]
        fn replaced(self, m: Self::Mask, other: Self) -> Self {
            unsafe { _mm256_blendv_pd(self, other, m) }
        }
        #[inline(always)]
        fn store(self, to: &mut [f64]) {
            unsafe { _mm256_storeu_pd(to[..WIDTH].as_mut_ptr(), self) }
        }
        #[inline(always)]
        unsafe fn geometry<T: ImageCode>(c: &PairContext, kin: &[Kinematics], i: &[u32], j: &[u32], imx: &[T], imy: &[T]) -> Geometry<Self> {
            let (add, sub, mul) = (Quad::add, Quad::sub, Quad::mul);
            let splat = Quad::splat;
            let ri_rec = [record(kin, i[0]), record(kin, i[1]), record(kin, i[2]), record(kin, i[3])];
            let rj_rec = [record(kin, j[0]), record(kin, j[1]), record(kin, j[2]), record(kin, j[3])];
            let [ddx, ddy, ddvx, ddvy] = transpose(std::array::from_fn(|l| sub(ri_rec[l].0, rj_rec[l].0)));
            let (nx, ny) = (T::load4(imx), T::load4(imy));
            let (wi, rad_i) = omega_radius(std::array::from_fn(|l| ri_rec[l].1));
            let (wj, rad_j) = omega_radius(std::array::from_fn(|l| rj_rec[l].1));
            Geometry {
                dx: sub(ddx, add(mul(nx, splat(c.lx)), mul(ny, splat(c.offset)))),
                dy: sub(ddy, mul(ny, splat(c.ly))),
                dvx: sub(ddvx, mul(ny, splat(c.vjump))),
                dvy: sub(ddvy, splat(0.0)),
                wi,
                wj,
                rad_i,
                rad_j,
            }
        }
        #[inline(always)]
        fn load_springs(springs: &[[f64; 2]]) -> (Self, Self) {
            let sp = springs[..WIDTH].as_ptr().cast::<f64>();
            unsafe {
                let (l0, l1) = (_mm256_loadu_pd(sp), _mm256_loadu_pd(sp.add(4)));
                (_mm256_permute4x64_pd(_mm256_unpacklo_pd(l0, l1), SWAP_MIDDLE), _mm256_permute4x64_pd(_mm256_unpackhi_pd(l0, l1), SWAP_MIDDLE))
            }
        }
        #[inline(always)]
        fn store_springs(springs: &mut [[f64; 2]], s0: Self, s1: Self) {
            let sp = springs[..WIDTH].as_mut_ptr().cast::<f64>();
            unsafe {
                let (n0, n1) = (_mm256_permute4x64_pd(s0, SWAP_MIDDLE), _mm256_permute4x64_pd(s1, SWAP_MIDDLE));
                _mm256_storeu_pd(sp, _mm256_unpacklo_pd(n0, n1));
                _mm256_storeu_pd(sp.add(4), _mm256_unpackhi_pd(n0, n1));
            }
        }
    }

    /// Lanes 0 1 2 3 -> 0 2 1 3: with the unpacks, the interleaved springs [s0, s1] of four
    /// pairs to and from the vectors of their s0 and s1.
    const SWAP_MIDDLE: i32 = 0b11_01_10_00;

    /// Eight pairs in 512-bit registers.
    #[cfg(target_feature = "avx512dq")]
    pub type Octet = __m512d;

    // SAFETY (every unsafe block of the impl): AVX-512 F and DQ are enabled for the whole build
    // (cfg), and each load or store is of a slice checked to hold 8 values
    #[cfg(target_feature = "avx512dq")]
    impl Lanes for Octet {
        const WIDTH: usize = 8;
        type Mask = __mmask8;
        #[inline(always)]
        fn splat(v: f64) -> Self {
            unsafe { _mm512_set1_pd(v) }
        }
        #[inline(always)]
        fn add(self, b: Self) -> Self {
            unsafe { _mm512_add_pd(self, b) }
        }
        #[inline(always)]
        fn sub(self, b: Self) -> Self {
            unsafe { _mm512_sub_pd(self, b) }
        }
        #[inline(always)]
        fn mul(self, b: Self) -> Self {
            unsafe { _mm512_mul_pd(self, b) }
        }
        #[inline(always)]
        fn div(self, b: Self) -> Self {
            unsafe { _mm512_div_pd(self, b) }
        }
        #[inline(always)]
        fn sqrt(self) -> Self {
            unsafe { _mm512_sqrt_pd(self) }
        }
        #[inline(always)]
        fn neg(self) -> Self {
            unsafe { _mm512_xor_pd(self, _mm512_set1_pd(-0.0)) }
        }
        #[inline(always)]
        fn abs(self) -> Self {
            unsafe { _mm512_andnot_pd(_mm512_set1_pd(-0.0), self) }
        }
        #[inline(always)]
        fn not_ge(self, b: Self) -> Self::Mask {
            unsafe { _mm512_cmp_pd_mask(self, b, _CMP_NGE_UQ) }
        }
        #[inline(always)]
        fn lt(self, b: Self) -> Self::Mask {
            unsafe { _mm512_cmp_pd_mask(self, b, _CMP_LT_OQ) }
        }
        #[inline(always)]
        fn ge(self, b: Self) -> Self::Mask {
            unsafe { _mm512_cmp_pd_mask(self, b, _CMP_GE_OQ) }
        }
        #[inline(always)]
        fn both(m: Self::Mask, n: Self::Mask) -> Self::Mask {
            m & n
        }
        #[inline(always)]
        fn but_not(m: Self::Mask, n: Self::Mask) -> Self::Mask {
            m & !n
        }
        #[inline(always)]
        fn bits(m: Self::Mask) -> u64 {
            m as u64
        }
        #[inline(always)]
        fn keep(self, m: Self::Mask) -> Self {
            unsafe { _mm512_maskz_mov_pd(m, self) }
        }
        #[inline(always)]
        fn replaced(self, m: Self::Mask, other: Self) -> Self {
            unsafe { _mm512_mask_blend_pd(m, self, other) }
        }
        #[inline(always)]
        fn store(self, to: &mut [f64]) {
            unsafe { _mm512_storeu_pd(to[..8].as_mut_ptr(), self) }
        }
        /// Two quads' geometry side by side (the same operations lane by lane).
        #[inline(always)]
        unsafe fn geometry<T: ImageCode>(c: &PairContext, kin: &[Kinematics], i: &[u32], j: &[u32], imx: &[T], imy: &[T]) -> Geometry<Self> {
            let lo = Quad::geometry(c, kin, &i[..4], &j[..4], &imx[..4], &imy[..4]);
            let hi = Quad::geometry(c, kin, &i[4..8], &j[4..8], &imx[4..8], &imy[4..8]);
            let wide = |lo: __m256d, hi: __m256d| _mm512_insertf64x4(_mm512_castpd256_pd512(lo), hi, 1);
            Geometry {
                dx: wide(lo.dx, hi.dx),
                dy: wide(lo.dy, hi.dy),
                dvx: wide(lo.dvx, hi.dvx),
                dvy: wide(lo.dvy, hi.dvy),
                wi: wide(lo.wi, hi.wi),
                wj: wide(lo.wj, hi.wj),
                rad_i: wide(lo.rad_i, hi.rad_i),
                rad_j: wide(lo.rad_j, hi.rad_j),
            }
        }
        #[inline(always)]
        fn load_springs(springs: &[[f64; 2]]) -> (Self, Self) {
            let sp = springs[..8].as_ptr().cast::<f64>();
            unsafe {
                let (l0, l1) = (_mm512_loadu_pd(sp), _mm512_loadu_pd(sp.add(8)));
                (_mm512_permutex2var_pd(l0, _mm512_set_epi64(14, 12, 10, 8, 6, 4, 2, 0), l1), _mm512_permutex2var_pd(l0, _mm512_set_epi64(15, 13, 11, 9, 7, 5, 3, 1), l1))
            }
        }
        #[inline(always)]
        fn store_springs(springs: &mut [[f64; 2]], s0: Self, s1: Self) {
            let sp = springs[..8].as_mut_ptr().cast::<f64>();
            unsafe {
                _mm512_storeu_pd(sp, _mm512_permutex2var_pd(s0, _mm512_set_epi64(11, 3, 10, 2, 9, 1, 8, 0), s1));
                _mm512_storeu_pd(sp.add(8), _mm512_permutex2var_pd(s0, _mm512_set_epi64(15, 7, 14, 6, 13, 5, 12, 4), s1));
            }
        }
    }

    /// A register's pairs' geometry, lane by lane the operations of [`super::pair_input`].
    #[derive(Clone, Copy)]
    pub struct Geometry<V> {
        dx: V,
        dy: V,
        dvx: V,
        dvy: V,
        wi: V,
        wj: V,
        rad_i: V,
        rad_j: V,
    }

    /// The bits of the pairs (i[l], j[l]), l < V::WIDTH, closer than a_i + a_j + skin, as
    /// [`super::near_bits`] computes them.
    #[inline(always)]
    pub unsafe fn near_group<V: Lanes>(c: &PairContext, kin: &[Kinematics], i: &[u32], j: &[u32], imx: &[f64], imy: &[f64], skin: f64) -> u64 {
        let w = V::WIDTH;
        let g = V::geometry(c, kin, &i[..w], &j[..w], &imx[..w], &imy[..w]);
        let rsq = g.dx.mul(g.dx).add(g.dy.mul(g.dy));
        let cut = g.rad_i.add(g.rad_j).add(V::splat(skin));
        V::bits(rsq.lt(cut.mul(cut)))
    }

    /// The kernel of a register's pairs up to the Coulomb test, shared by [`sticking_group`]
    /// and [`exact_group`]: the operations of [`contact::frictional`] in its order.
    struct Stick<V> {
        rsq: V,
        radsum: V,
        rinv: V,
        ccel: V,
        vtr1: V,
        vtr2: V,
        /// The spring, advanced and projected.
        a0: V,
        a1: V,
        /// Its squared length after the advance, before the projection (LAMMPS's shrmag^2).
        shr2: V,
        fs1: V,
        fs2: V,
        fnorm: V,
    }

    #[inline(always)]
    fn stick<V: Lanes, const ADVANCE: bool>(c: &PairContext, g: &Geometry<V>, s0: V, s1: V) -> Stick<V> {
        let (add, sub, mul, div) = (V::add, V::sub, V::mul, V::div);
        let splat = V::splat;
        let Geometry { dx, dy, dvx, dvy, wi, wj, rad_i, rad_j } = *g;
        let ContactLaw { kn, kt, gamma_n, gamma_t, mu } = c.law;
        let rsq = add(mul(dx, dx), mul(dy, dy));
        let radsum = add(rad_i, rad_j);
        let r = rsq.sqrt();
        let rinv = div(splat(1.0), r);
        let rsqinv = div(splat(1.0), rsq);
        let vnnr = add(mul(dvx, dx), mul(dvy, dy));
        let vt1 = sub(dvx, mul(mul(dx, vnnr), rsqinv));
        let vt2 = sub(dvy, mul(mul(dy, vnnr), rsqinv));
        let wr3 = mul(add(mul(rad_i, wi), mul(rad_j, wj)), rinv);
        let damp = mul(mul(splat(gamma_n), vnnr), rsqinv);
        let ccel = sub(mul(mul(splat(kn), sub(radsum, r)), rinv), damp);
        let vtr1 = add(vt1, mul(dy, wr3));
        let vtr2 = sub(vt2, mul(dx, wr3));
        let (mut a0, mut a1) = (s0, s1);
        if ADVANCE {
            a0 = add(a0, mul(vtr1, splat(c.dt)));
            a1 = add(a1, mul(vtr2, splat(c.dt)));
        }
        let shr2 = add(mul(a0, a0), mul(a1, a1));
        let rsht = mul(add(mul(a0, dx), mul(a1, dy)), rsqinv);
        if ADVANCE {
            a0 = sub(a0, mul(rsht, dx));
            a1 = sub(a1, mul(rsht, dy));
        }
        let fs1 = add(mul(splat(kt), a0), mul(splat(gamma_t), vtr1)).neg();
        let fs2 = add(mul(splat(kt), a1), mul(splat(gamma_t), vtr2)).neg();
        let fnorm = mul(splat(mu), mul(ccel, r).abs());
        Stick { rsq, radsum, rinv, ccel, vtr1, vtr2, a0, a1, shr2, fs1, fs2, fnorm }
    }

    /// [`contact::frictional`] on the four pairs at block positions `us` (touching ones, their
    /// springs as they were): lane by lane its operations, so its bits. Writes their results
    /// and springs; returns the sliding ones as bits l of `us[l]`.
    #[inline(always)]
    pub unsafe fn exact_group<const ADVANCE: bool, T: ImageCode>(c: &PairContext, kin: &[Kinematics], b: &mut Block, us: [usize; 4], pairs: &PairSet<T>, springs: &mut [[f64; 2]]) -> i32 {
        let (add, sub, mul, div) = (Quad::add, Quad::sub, Quad::mul, Quad::div);
        let splat = Quad::splat;
        let (i, j) = (us.map(|u| pairs.i[u]), us.map(|u| pairs.j[u]));
        let (imx, imy) = (us.map(|u| pairs.image_x[u]), us.map(|u| pairs.image_y[u]));
        let g = Quad::geometry(c, kin, &i, &j, &imx, &imy);
        let s0 = _mm256_set_pd(springs[us[3]][0], springs[us[2]][0], springs[us[1]][0], springs[us[0]][0]);
        let s1 = _mm256_set_pd(springs[us[3]][1], springs[us[2]][1], springs[us[1]][1], springs[us[0]][1]);
        let Stick { rinv, ccel, vtr1, vtr2, a0, a1, shr2, fs1, fs2, fnorm, .. } = stick::<Quad, ADVANCE>(c, &g, s0, s1);
        let (Geometry { dx, dy, rad_i, rad_j, .. }, ContactLaw { kt, gamma_t, .. }) = (g, c.law);
        let fs = add(mul(fs1, fs1), mul(fs2, fs2)).sqrt();
        let sliding = _mm256_cmp_pd(fs, fnorm, _CMP_GT_OQ);
        let has_spring = _mm256_cmp_pd(shr2, splat(0.0), _CMP_NEQ_UQ);
        let scale = div(fnorm, fs);
        let g1 = div(mul(splat(gamma_t), vtr1), splat(kt));
        let g2 = div(mul(splat(gamma_t), vtr2), splat(kt));
        let rescale = _mm256_and_pd(sliding, has_spring);
        let n0 = _mm256_blendv_pd(a0, sub(mul(scale, add(a0, g1)), g1), rescale);
        let n1 = _mm256_blendv_pd(a1, sub(mul(scale, add(a1, g2)), g2), rescale);
        // rescaled, zero (sliding without a spring) or as they were
        let limited = |f| _mm256_blendv_pd(_mm256_blendv_pd(f, splat(0.0), sliding), mul(f, scale), rescale);
        let (fs1, fs2) = (limited(fs1), limited(fs2));
        let tor3 = mul(rinv, sub(mul(dx, fs2), mul(dy, fs1)));
        let mut out = [[0.0f64; 4]; 6];
        for (o, v) in out.iter_mut().zip([add(mul(dx, ccel), fs1), add(mul(dy, ccel), fs2), mul(rad_i.neg(), tor3), mul(rad_j.neg(), tor3), n0, n1]) {
            _mm256_storeu_pd(o.as_mut_ptr(), v);
        }
        for (l, &u) in us.iter().enumerate() {
            (b.fx[u], b.fy[u], b.ti[u], b.tj[u]) = (out[0][l], out[1][l], out[2][l], out[3][l]);
            springs[u] = [out[4][l], out[5][l]];
        }
        _mm256_movemask_pd(sliding)
    }

    /// Steps 1 and 2 of [`super::frictional_block`] for the pairs [u, u + V::WIDTH) of the
    /// block. The caller has checked that u + V::WIDTH is within `pairs` and `springs` and that
    /// every particle of `pairs` has a record ([`super::assert_records`]).
    #[inline(always)]
    pub unsafe fn sticking_group<V: Lanes, const ADVANCE: bool, T: ImageCode>(c: &PairContext, kin: &[Kinematics], b: &mut Block, u: usize, pairs: &PairSet<T>, springs: &mut [[f64; 2]]) {
        let w = V::WIDTH;
        debug_assert!(u + w <= pairs.len().min(springs.len()));
        // SAFETY (caller): u + w is within every array of the set and within the springs
        let (i, j) = (pairs.i.get_unchecked(u..u + w), pairs.j.get_unchecked(u..u + w));
        let (imx, imy) = (pairs.image_x.get_unchecked(u..u + w), pairs.image_y.get_unchecked(u..u + w));
        let springs = springs.get_unchecked_mut(u..u + w);
        let g = V::geometry(c, kin, i, j, imx, imy);
        let (s0, s1) = V::load_springs(springs);

        // the kernel, operation for operation as sticking_kernel
        let Stick { rsq, radsum, rinv, ccel, a0, a1, fs1, fs2, fnorm, .. } = stick::<V, ADVANCE>(c, &g, s0, s1);
        let Geometry { dx, dy, rad_i, rad_j, .. } = g;
        let touching = rsq.not_ge(radsum.mul(radsum));
        let limit = fnorm.mul(fnorm).mul(V::splat(STICK_MARGIN));
        let below = fs1.mul(fs1).add(fs2.mul(fs2)).lt(limit);
        let sticks = V::both(below, limit.ge(V::splat(f64::MIN_POSITIVE)));
        let tor3 = rinv.mul(dx.mul(fs2).sub(dy.mul(fs1)));
        let check = V::but_not(touching, sticks);
        dx.mul(ccel).add(fs1).keep(touching).store(&mut b.fx[u..]);
        dy.mul(ccel).add(fs2).keep(touching).store(&mut b.fy[u..]);
        rad_i.neg().mul(tor3).keep(touching).store(&mut b.ti[u..]);
        rad_j.neg().mul(tor3).keep(touching).store(&mut b.tj[u..]);
        b.touching_bits |= V::bits(touching) << u;
        b.check_bits |= V::bits(check) << u;
        // the new springs, the flagged pairs' old ones kept for the exact kernel
        V::store_springs(springs, a0.keep(touching).replaced(check, s0), a1.keep(touching).replaced(check, s1));
    }
}

/// The sums of a halo particle's slots, in pair order.
#[inline(always)]
fn slot_sum(slots: &[SharedF64], from: usize, to: usize) -> (f64, f64, f64) {
    let (mut sx, mut sy, mut st) = (0.0, 0.0, 0.0);
    for s in slots[3 * from..3 * to].chunks_exact(3) {
        sx += s[0].get();
        sy += s[1].get();
        st += s[2].get();
    }
    (sx, sy, st)
}

/// The records `records[q]` of particles with these positions, velocities and spins: what the
/// pair pass reads after a drift. The radii stay (a region's start stored them,
/// [`crate::integrator::start_piece`], and they do not change within a region).
pub fn store_motion(records: &[Kinematics], x: &[f64], y: &[f64], vx: &[f64], vy: &[f64], omega: &[f64]) {
    let k = records.len();
    let (x, y, vx, vy, om) = (&x[..k], &y[..k], &vx[..k], &vy[..k], &omega[..k]);
    #[cfg(not(all(target_arch = "x86_64", target_feature = "avx2")))]
    let from = 0;
    #[cfg(all(target_arch = "x86_64", target_feature = "avx2"))]
    // SAFETY: AVX2 is enabled for the whole build; the slices above bound every index
    let from = unsafe { lanes::store_motion(records, x, y, vx, vy, om) };
    for q in from..k {
        let r = &records[q];
        r.x.set(x[q]);
        r.y.set(y[q]);
        r.vx.set(vx[q]);
        r.vy.set(vy[q]);
        r.omega.set(om[q]);
    }
}

/// The whole records `records[q]` from `fields`: x, y, vx, vy, omega, radius, kick_v and
/// kick_omega, each at least as long as `records`.
pub fn store_records(records: &[Kinematics], fields: [&[f64]; 8]) {
    let k = records.len();
    let fields = fields.map(|a| &a[..k]);
    #[cfg(not(all(target_arch = "x86_64", target_feature = "avx2")))]
    let from = 0;
    #[cfg(all(target_arch = "x86_64", target_feature = "avx2"))]
    // SAFETY: AVX2 is enabled for the whole build; the slices above bound every index
    let from = unsafe { lanes::store_records(records, fields) };
    let [x, y, vx, vy, om, rad, kick_v, kick_omega] = fields;
    for q in from..k {
        records[q].store(x[q], y[q], vx[q], vy[q], om[q], rad[q]);
        records[q].kick_v.set(kick_v[q]);
        records[q].kick_omega.set(kick_omega[q]);
    }
}

/// The inverse of [`store_motion`], with the kick factors: each record's x, y, vx, vy,
/// omega, kick_v and kick_omega into the seven arrays of `motion`, in that order.
pub fn load_motion(records: &[Kinematics], motion: [&mut [f64]; 7]) {
    let k = records.len();
    // mutated only by the AVX2 path
    #[allow(unused_mut)]
    let mut motion = motion.map(|a| &mut a[..k]);
    #[cfg(not(all(target_arch = "x86_64", target_feature = "avx2")))]
    let from = 0;
    #[cfg(all(target_arch = "x86_64", target_feature = "avx2"))]
    // SAFETY: AVX2 is enabled for the whole build; the slices above bound every index
    let from = unsafe { lanes::load_motion(records, motion.each_mut().map(|a| &mut a[..])) };
    let [x, y, vx, vy, om, kick_v, kick_omega] = motion;
    for q in from..k {
        let r = &records[q];
        let [rx, ry, rvx, rvy] = r.position_velocity();
        (x[q], y[q], vx[q], vy[q], om[q], kick_v[q], kick_omega[q]) = (rx, ry, rvx, rvy, r.omega.get(), r.kick_v.get(), r.kick_omega.get());
    }
}

/// The force sums into the arrays of `forces` (fx, fy, torque; at least as long), and the sums
/// zeroed: the close takes them in the arrays its loop vectorises over and leaves them ready
/// for the next pair pass.
pub fn take_sums(sums: &mut [ForceSum], forces: [&mut [f64]; 3]) {
    let k = sums.len();
    let [fx, fy, tq] = forces.map(|a| &mut a[..k]);
    #[cfg(not(all(target_arch = "x86_64", target_feature = "avx2")))]
    let from = 0;
    #[cfg(all(target_arch = "x86_64", target_feature = "avx2"))]
    // SAFETY: AVX2 is enabled for the whole build; the slices above bound every index, and the
    // sums are borrowed mutably
    let from = unsafe { lanes::sums_into::<true>(sums.as_mut_ptr(), k, fx, fy, tq) };
    for q in from..k {
        (fx[q], fy[q], tq[q]) = (sums[q].fx, sums[q].fy, sums[q].torque);
        sums[q] = ForceSum::default();
    }
}

/// The force sums into the arrays of `forces` (fx, fy, torque; at least as long), the sums as
/// they were.
pub fn copy_sums(sums: &[ForceSum], forces: [&mut [f64]; 3]) {
    let k = sums.len();
    let [fx, fy, tq] = forces.map(|a| &mut a[..k]);
    #[cfg(not(all(target_arch = "x86_64", target_feature = "avx2")))]
    let from = 0;
    #[cfg(all(target_arch = "x86_64", target_feature = "avx2"))]
    // SAFETY: AVX2 is enabled for the whole build; the slices above bound every index; without
    // ZERO nothing is written through the pointer
    let from = unsafe { lanes::sums_into::<false>(sums.as_ptr().cast_mut(), k, fx, fy, tq) };
    for q in from..k {
        (fx[q], fy[q], tq[q]) = (sums[q].fx, sums[q].fy, sums[q].torque);
    }
}

/// A thread's range of the particle arrays, [base, base + len), for the per-particle passes.
pub struct ParticlePiece<'a> {
    pub base: usize,
    pub x: &'a mut [f64],
    pub y: &'a mut [f64],
    pub vx: &'a mut [f64],
    pub vy: &'a mut [f64],
    pub omega: &'a mut [f64],
    pub fx: &'a mut [f64],
    pub fy: &'a mut [f64],
    pub torque: &'a mut [f64],
    /// The force sums the pair pass adds onto and the close reads ([`ForceSum`]); the three
    /// arrays above get them at the end ([`ParticlePiece::store_forces`]).
    pub sums: &'a mut [ForceSum],
    pub mass: &'a [f64],
    pub inertia_factor: &'a [f64],
    pub radius: &'a [f64],
    pub role: &'a [Role],
}

impl<'a> ParticlePiece<'a> {
    /// The whole of `p` as one piece, with `sums` (one per particle) for its force sums.
    pub fn whole(p: &'a mut Particles, sums: &'a mut [ForceSum]) -> Self {
        assert_eq!(sums.len(), p.len(), "one force sum per particle");
        ParticlePiece {
            base: 0,
            x: &mut p.x,
            y: &mut p.y,
            vx: &mut p.vx,
            vy: &mut p.vy,
            omega: &mut p.omega,
            fx: &mut p.fx,
            fy: &mut p.fy,
            torque: &mut p.torque,
            sums,
            mass: &p.mass,
            inertia_factor: &p.inertia_factor,
            radius: &p.radius,
            role: &p.role,
        }
    }

    /// The half-kick factors of velocity Verlet for this piece's particles `range` (local
    /// indices), dtf / m and (dtf / inertia factor) / (r^2 m) with dtf = dt/2 (LAMMPS
    /// `nve/sphere`), into `kick_v` and `kick_omega` (one each a particle of the range): the same
    /// IEEE values the integrator would compute each step, computed once for a run of steps. A
    /// wall disk's are zero: forces do not move it (a kick adds +-0 to its velocity, which is +0
    /// or a nonzero wall velocity, so it stays as it is), and the drift moves it at the velocity
    /// its wall gives it. A region's start puts them into the piece's kinematics records
    /// ([`crate::integrator::start_piece`]), where the closes and openings of its steps read them.
    pub fn kick_factors(&self, dt: f64, range: std::ops::Range<usize>, kick_v: &mut [f64], kick_omega: &mut [f64]) {
        let dtf = 0.5 * dt;
        let k = range.len();
        let (mass, inf, rad, role) = (&self.mass[range.clone()], &self.inertia_factor[range.clone()], &self.radius[range.clone()], &self.role[range]);
        let (kick_v, kick_omega) = (&mut kick_v[..k], &mut kick_omega[..k]);
        // both factors for every particle, then the choice (a division that is not kept traps
        // nothing): with no branch around them, and plain arrays to write, the divisions
        // vectorise (into the records' atomics they did not: 35 of a one-step region's 190 us on
        // one thread of the race's scene)
        for q in 0..k {
            let (m, i, r) = (mass[q], inf[q], rad[q]);
            let factors = [dtf / m, (dtf / i) / (r * r * m)];
            let [v, omega] = if role[q] == Role::Bulk { factors } else { [0.0, 0.0] };
            kick_v[q] = v;
            kick_omega[q] = omega;
        }
    }

    /// The whole records of this piece's particles `range` (local indices): the motion and
    /// radius from the arrays, the kick factors from `kick_v` and `kick_omega` (one each a
    /// particle of the range).
    pub fn store_records(&self, kin: &[Kinematics], range: std::ops::Range<usize>, kick_v: &[f64], kick_omega: &[f64]) {
        let records = &kin[self.base + range.start..self.base + range.end];
        let fields = [&self.x[range.clone()], &self.y[range.clone()], &self.vx[range.clone()], &self.vy[range.clone()], &self.omega[range.clone()], &self.radius[range], kick_v, kick_omega];
        store_records(records, fields);
    }

    /// Cut `p` into the consecutive pieces `starts[t]..starts[t + 1]` (ascending, from 0 to the
    /// particle count).
    pub fn split(p: &'a mut Particles, sums: &'a mut [ForceSum], starts: &[usize]) -> Vec<Self> {
        let mut out = Vec::with_capacity(starts.len().saturating_sub(1));
        let mut rest = ParticlePiece::whole(p, sums);
        for w in starts.windows(2) {
            let (head, tail) = rest.split_at(w[1] - w[0]);
            out.push(head);
            rest = tail;
        }
        out
    }

    fn split_at(self, k: usize) -> (Self, Self) {
        let (x0, x1) = self.x.split_at_mut(k);
        let (y0, y1) = self.y.split_at_mut(k);
        let (vx0, vx1) = self.vx.split_at_mut(k);
        let (vy0, vy1) = self.vy.split_at_mut(k);
        let (w0, w1) = self.omega.split_at_mut(k);
        let (fx0, fx1) = self.fx.split_at_mut(k);
        let (fy0, fy1) = self.fy.split_at_mut(k);
        let (t0, t1) = self.torque.split_at_mut(k);
        let (s0, s1) = self.sums.split_at_mut(k);
        let (m0, m1) = self.mass.split_at(k);
        let (i0, i1) = self.inertia_factor.split_at(k);
        let (r0, r1) = self.radius.split_at(k);
        let (o0, o1) = self.role.split_at(k);
        (
            ParticlePiece { base: self.base, x: x0, y: y0, vx: vx0, vy: vy0, omega: w0, fx: fx0, fy: fy0, torque: t0, sums: s0, mass: m0, inertia_factor: i0, radius: r0, role: o0 },
            ParticlePiece { base: self.base + k, x: x1, y: y1, vx: vx1, vy: vy1, omega: w1, fx: fx1, fy: fy1, torque: t1, sums: s1, mass: m1, inertia_factor: i1, radius: r1, role: o1 },
        )
    }

    pub fn len(&self) -> usize {
        self.x.len()
    }

    pub fn is_empty(&self) -> bool {
        self.x.is_empty()
    }

    /// Store this piece's kinematics records.
    pub fn store_kinematics(&self, kin: &[Kinematics]) {
        let k = self.len();
        let (x, y, vx, vy, om, rad) = (&self.x[..k], &self.y[..k], &self.vx[..k], &self.vy[..k], &self.omega[..k], &self.radius[..k]);
        for (q, r) in kin[self.base..self.base + k].iter().enumerate() {
            r.store(x[q], y[q], vx[q], vy[q], om[q], rad[q]);
        }
    }

    /// This piece's motion (x, y, vx, vy, omega) from its kinematics records: in a region of
    /// steps the records hold it ([`crate::integrator::close_and_open`]), the arrays again
    /// from the region's end.
    pub fn load_motion(&mut self, kin: &[Kinematics]) {
        let records = &kin[self.base..self.base + self.len()];
        for (q, r) in records.iter().enumerate() {
            let [x, y, vx, vy] = r.position_velocity();
            (self.x[q], self.y[q], self.vx[q], self.vy[q], self.omega[q]) = (x, y, vx, vy, r.omega.get());
        }
    }

    /// This piece's positions from its kinematics records, into `xs` and `ys`.
    pub fn positions_from(&self, kin: &[Kinematics], xs: &mut [f64], ys: &mut [f64]) {
        for ((r, x), y) in kin[self.base..self.base + self.len()].iter().zip(xs).zip(ys) {
            (*x, *y) = (r.x.get(), r.y.get());
        }
    }

    /// Zero this piece's force sums (before a pair pass adds onto them).
    pub fn clear_forces(&mut self) {
        self.sums.fill(ForceSum::default());
    }

    /// This piece's force sums into its force and torque arrays (at the end of a pass or
    /// region, for what reads the particles).
    pub fn store_forces(&mut self) {
        let k = self.len();
        copy_sums(&self.sums[..k], [&mut self.fx[..k], &mut self.fy[..k], &mut self.torque[..k]]);
    }

    /// The accumulator of a pair pass onto this piece.
    pub fn accumulator<'b>(&'b mut self, slots: &'b [SharedF64]) -> Accumulator<'b> {
        Accumulator { base: self.base, sums: self.sums, slots, wall: None }
    }

    /// Ask for the lines that this piece's halo close will touch (a hint; no value changes):
    /// its halo slots, which a lower piece's thread has just written, and its halo records,
    /// which that thread has read and this one is about to write, so that both move to this
    /// core while the pair pass goes on instead of at the close.
    pub fn prefetch_halo(particles: std::ops::Range<usize>, halo_start: &[u32], halo: &[u32], slots: &[SharedF64], kin: &[Kinematics]) {
        #[cfg(target_arch = "x86_64")]
        {
            use std::arch::x86_64::{_mm_prefetch, _MM_HINT_ET0, _MM_HINT_T1};
            let (base, end) = (particles.start, particles.end);
            let line = 64 / std::mem::size_of::<SharedF64>();
            let mine = &slots[3 * halo_start[base] as usize..3 * halo_start[end] as usize];
            for s in mine.iter().step_by(line) {
                // SAFETY: a prefetch of a valid address neither reads nor writes memory
                unsafe { _mm_prefetch::<_MM_HINT_T1>(std::ptr::from_ref(s).cast()) };
            }
            let (b, e) = (halo.partition_point(|&a| (a as usize) < base), halo.partition_point(|&a| (a as usize) < end));
            for &a in &halo[b..e] {
                // SAFETY: as above; the record is one cache line
                unsafe { _mm_prefetch::<_MM_HINT_ET0>(std::ptr::from_ref(&kin[a as usize]).cast()) };
            }
        }
        #[cfg(not(target_arch = "x86_64"))]
        let _ = (particles, halo_start, halo, slots, kin);
    }

    /// Finish the sums of this piece's halo particles (of `halo`, all pieces' in ascending
    /// order; empty when there are none) from their slots, in pair order; before the closing
    /// kick ([`crate::integrator::close_piece`]).
    pub fn gather_halo(&mut self, halo_start: &[u32], halo: &[u32], slots: &[SharedF64]) {
        let k = self.len();
        let sums = &mut self.sums[..k];
        let (base, end) = (self.base as u32, (self.base + k) as u32);
        let mine = &halo[halo.partition_point(|&a| a < base)..halo.partition_point(|&a| a < end)];
        for &a in mine {
            let s = &mut sums[(a - base) as usize];
            (s.fx, s.fy, s.torque) = slot_sum(slots, halo_start[a as usize] as usize, halo_start[a as usize + 1] as usize);
        }
    }
}

/// Compute all pair forces (recorded in `out`, one per pair) and the per-particle force and
/// torque sums at the current state, serially (the set-up and one-off evaluations; steps go
/// through [`crate::team`]).
pub fn compute(p: &mut Particles, b: &LeesEdwards, list: &mut PairList, law: &ContactLaw, dt: f64, advance_history: bool, out: &mut Vec<PairOutput>) {
    let (n, m) = (p.len(), list.len());
    out.resize(m, PairOutput::default());
    let mut work = std::mem::take(&mut list.work);
    work.resize(n);
    let mut springs = std::mem::take(&mut list.spring);
    let ctx = PairContext::new(list, b, law, dt, advance_history);
    let mut piece = ParticlePiece::whole(p, &mut work.sums);
    piece.store_kinematics(&work.kin);
    piece.clear_forces();
    pair_piece(&ctx, &work.kin, &PairSet::all(list), &mut springs, &mut piece.accumulator(&[]), out);
    piece.store_forces();
    list.spring = springs;
    list.work = work;
}

/// The straightforward force routine the optimised path is tested against bit for bit
/// (tests/optimised.rs): serial, indexed, [`contact::frictional_reference`] and a branchy
/// gather, as the engine was first written.
pub fn compute_reference(
    p: &mut Particles,
    b: &LeesEdwards,
    list: &mut PairList,
    law: &ContactLaw,
    dt: f64,
    advance_history: bool,
    out: &mut Vec<PairOutput>,
) {
    out.resize(list.len(), PairOutput::default());
    list.ensure_incidence(p.len());
    // q indexes the list's arrays and the output alike
    #[allow(clippy::needless_range_loop)]
    for q in 0..list.len() {
        let (a, c) = (list.i[q] as usize, list.j[q] as usize);
        let input = PairInput {
            dx: p.x[a] - p.x[c] - (list.image_x[q] * b.lx + list.image_y[q] * b.offset),
            dy: p.y[a] - p.y[c] - list.image_y[q] * b.ly,
            dvx: p.vx[a] - p.vx[c] - list.image_y[q] * (b.shear_rate * b.ly),
            dvy: p.vy[a] - p.vy[c],
            omega_i: p.omega[a],
            omega_j: p.omega[c],
            radius_i: p.radius[a],
            radius_j: p.radius[c],
        };
        out[q] = if law.is_frictionless() {
            contact::frictionless(law, &input)
        } else {
            contact::frictional_reference(law, &input, &mut list.spring[q], dt, advance_history)
        };
    }
    for a in 0..p.len() {
        let (mut sx, mut sy, mut st) = (0.0, 0.0, 0.0);
        for &e in &list.incidence[list.incidence_start[a] as usize..list.incidence_start[a + 1] as usize] {
            let o = &out[(e >> 1) as usize];
            if e & 1 == 0 {
                sx += o.fx;
                sy += o.fy;
                st += o.torque_i;
            } else {
                sx -= o.fx;
                sy -= o.fy;
                st += o.torque_j;
            }
        }
        p.fx[a] = sx;
        p.fy[a] = sy;
        p.torque[a] = st;
    }
}

/// Reference O(N^2) forces over all minimum-image pairs (for tests), history not advanced:
/// `spring_of(id_i, id_j)` gives the spring of a pair oriented i-j.
pub fn brute_force(
    p: &Particles,
    b: &LeesEdwards,
    law: &ContactLaw,
    spring_of: impl Fn(u32, u32) -> [f64; 2],
) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
    let n = p.len();
    let (mut fx, mut fy, mut tq) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
    for a in 0..n {
        for c in a + 1..n {
            let (dx, dy, im) = b.minimum_image(p.x[a] - p.x[c], p.y[a] - p.y[c]);
            let input = PairInput {
                dx,
                dy,
                dvx: p.vx[a] - p.vx[c] - b.velocity_shift(im),
                dvy: p.vy[a] - p.vy[c],
                omega_i: p.omega[a],
                omega_j: p.omega[c],
                radius_i: p.radius[a],
                radius_j: p.radius[c],
            };
            let mut spring = spring_of(p.id[a], p.id[c]);
            let o = if law.is_frictionless() {
                contact::frictionless(law, &input)
            } else {
                contact::frictional(law, &input, &mut spring, 0.0, false)
            };
            fx[a] += o.fx;
            fy[a] += o.fy;
            tq[a] += o.torque_i;
            fx[c] -= o.fx;
            fy[c] -= o.fy;
            tq[c] += o.torque_j;
        }
    }
    (fx, fy, tq)
}

#[cfg(all(test, target_arch = "x86_64", target_feature = "avx2"))]
mod tests {
    use super::*;

    /// A block of random pairs among 40 records: records, i, j, image numbers, springs.
    type Sample = (Vec<Kinematics>, Vec<u32>, Vec<u32>, Vec<f64>, Vec<f64>, Vec<[f64; 2]>);

    fn sample_block() -> Sample {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        let n = 40;
        let kin: Vec<Kinematics> = (0..n)
            .map(|_| {
                let r = Kinematics::default();
                let radius = if rng.gen_bool(0.5) { 0.5 } else { 0.7 };
                r.store(rng.gen_range(0.0..2.5), rng.gen_range(0.0..2.5), rng.gen_range(-1.0..1.0), rng.gen_range(-1.0..1.0), rng.gen_range(-2.0..2.0), radius);
                r
            })
            .collect();
        // a coincident pair: r = 0
        kin[1].store(kin[0].x.get(), kin[0].y.get(), 0.3, -0.2, 0.1, 0.5);
        let mut i: Vec<u32> = (0..BLOCK).map(|_| rng.gen_range(0..n as u32)).collect();
        let mut j: Vec<u32> = i.iter().map(|&a| (a + rng.gen_range(1..n as u32)) % n as u32).collect();
        (i[5], j[5]) = (0, 1);
        let image = |rng: &mut rand_chacha::ChaCha8Rng| if rng.gen_bool(0.8) { 0.0 } else { rng.gen_range(-1..=1) as f64 };
        let imx: Vec<f64> = (0..BLOCK).map(|_| image(&mut rng)).collect();
        let imy: Vec<f64> = (0..BLOCK).map(|_| image(&mut rng)).collect();
        let springs: Vec<[f64; 2]> = (0..BLOCK).map(|u| if u % 5 == 0 { [0.0, 0.0] } else { [rng.gen_range(-0.5..0.5), rng.gen_range(-0.5..0.5)] }).collect();
        (kin, i, j, imx, imy, springs)
    }

    fn same(a: f64, b: f64) -> bool {
        a.to_bits() == b.to_bits() || (a.is_nan() && b.is_nan())
    }

    /// The paper's law (unit constants, mu = 2) and one whose constants round in every product.
    fn laws() -> [ContactLaw; 2] {
        [ContactLaw::default(), ContactLaw { kn: 1.3, kt: 0.37, gamma_n: 0.7, gamma_t: 0.45, mu: 0.6 }]
    }

    fn context(law: ContactLaw, advance_history: bool) -> PairContext<'static> {
        PairContext { i: &[], j: &[], image_x: &[], image_y: &[], lx: 2.5, ly: 2.5, offset: 0.4, vjump: 0.05, law, dt: 0.05, advance_history, prefetch: false }
    }

    /// Both kernels, the register groups (quads, and octets on AVX-512 builds) and the generic
    /// block kernel, on one block of random pairs (overlapping and apart, across images, springs from zero to far beyond the
    /// Coulomb cone, one pair at zero distance): the same bits, NaNs alike.
    #[test]
    fn register_groups_give_the_generic_kernels_bits() {
        let (kin, i, j, imx, imy, springs) = sample_block();
        let pairs = PairSet { i: &i, j: &j, image_x: &imx, image_y: &imy, code: &[], index: None, ahead: &[] };
        for (law, advance) in laws().into_iter().flat_map(|law| [(law, true), (law, false)]) {
            let c = context(law, advance);
            // the register groups at each width the build has, with the list's f64 image numbers
            // and the candidates' i8 codes, all the same bits
            fn groups<V: lanes::Lanes, T: ImageCode>(c: &PairContext, kin: &[Kinematics], pairs: &PairSet<T>, springs: &[[f64; 2]]) -> (Block, Vec<[f64; 2]>) {
                let (mut block, mut springs) = (Block::new(), springs.to_vec());
                (block.touching_bits, block.check_bits) = (0, 0);
                for u in (0..BLOCK).step_by(V::WIDTH) {
                    // SAFETY: the width's instructions are enabled (cfg); no other thread touches
                    // the records; u + WIDTH <= BLOCK, and the sample's 40 records hold every index
                    unsafe {
                        if c.advance_history {
                            lanes::sticking_group::<V, true, T>(c, kin, &mut block, u, pairs, &mut springs)
                        } else {
                            lanes::sticking_group::<V, false, T>(c, kin, &mut block, u, pairs, &mut springs)
                        }
                    }
                }
                (block, springs)
            }
            let (code_x, code_y): (Vec<i8>, Vec<i8>) = (imx.iter().map(|&n| image_code(n)).collect(), imy.iter().map(|&n| image_code(n)).collect());
            let coded = PairSet { i: &i, j: &j, image_x: &code_x, image_y: &code_y, code: &[], index: None, ahead: &[] };
            let (lanes_block, lanes_springs) = groups::<lanes::Quad, f64>(&c, &kin, &pairs, &springs);
            #[allow(unused_mut)]
            let mut others = vec![("quads, i8 codes", groups::<lanes::Quad, i8>(&c, &kin, &coded, &springs))];
            #[cfg(target_feature = "avx512dq")]
            others.extend([("octets, f64 codes", groups::<lanes::Octet, f64>(&c, &kin, &pairs, &springs)), ("octets, i8 codes", groups::<lanes::Octet, i8>(&c, &kin, &coded, &springs))]);
            for (name, (other_block, other_springs)) in &others {
                assert_eq!((other_block.touching_bits, other_block.check_bits), (lanes_block.touching_bits, lanes_block.check_bits), "{name}");
                for u in 0..BLOCK {
                    for (a, b) in [(other_block.fx[u], lanes_block.fx[u]), (other_block.fy[u], lanes_block.fy[u]), (other_block.ti[u], lanes_block.ti[u]), (other_block.tj[u], lanes_block.tj[u]), (other_springs[u][0], lanes_springs[u][0]), (other_springs[u][1], lanes_springs[u][1])] {
                        assert!(same(a, b), "{name} against quads with f64 codes, pair {u}");
                    }
                }
            }
            // the generic kernel on the whole block
            let mut generic = Block::new();
            for u in 0..BLOCK {
                let p = pair_input(&c, &kin, i[u], j[u], imx[u], imy[u]);
                (generic.dx[u], generic.dy[u], generic.dvx[u], generic.dvy[u]) = (p.dx, p.dy, p.dvx, p.dvy);
                (generic.wi[u], generic.wj[u], generic.ri[u], generic.rj[u]) = (p.omega_i, p.omega_j, p.radius_i, p.radius_j);
                (generic.s0[u], generic.s1[u]) = (springs[u][0], springs[u][1]);
            }
            if advance {
                sticking_kernel::<true>(&c.law, c.dt, &mut generic, 0, BLOCK);
            } else {
                sticking_kernel::<false>(&c.law, c.dt, &mut generic, 0, BLOCK);
            }
            for u in 0..BLOCK {
                let bit = |mask: u64| mask >> u & 1 != 0;
                assert_eq!(bit(lanes_block.touching_bits), generic.touching[u], "touching, pair {u}");
                assert_eq!(bit(lanes_block.check_bits), generic.check[u], "flag, pair {u}");
                for (name, a, b) in [("fx", lanes_block.fx[u], generic.fx[u]), ("fy", lanes_block.fy[u], generic.fy[u]), ("ti", lanes_block.ti[u], generic.ti[u]), ("tj", lanes_block.tj[u], generic.tj[u])] {
                    assert!(same(a, b), "{name} of pair {u}: {a:e} against {b:e}");
                }
                let expected = if generic.check[u] { springs[u] } else { [generic.n0[u], generic.n1[u]] };
                assert!(same(lanes_springs[u][0], expected[0]) && same(lanes_springs[u][1], expected[1]), "spring of pair {u}");
            }
            // the sample has every case
            let count = |f: &dyn Fn(usize) -> bool| (0..BLOCK).filter(|&u| f(u)).count();
            assert!(count(&|u| generic.touching[u] && !generic.check[u]) > 0, "no sticking pair");
            assert!(count(&|u| !generic.touching[u]) > 0, "no pair apart");
            assert!(count(&|u| generic.check[u]) > 0, "no pair flagged for the exact kernel");
        }
    }

    /// The candidates' test a block at a time ([`near_bits`]: octets, then quads, then single
    /// pairs) against the pair-by-pair inequality, on blocks that end in each part.
    #[test]
    fn near_bits_are_the_pairwise_test() {
        let (kin, i, j, imx, imy, _) = sample_block();
        let c = context(ContactLaw::default(), true);
        for skin in [0.0, 0.05, 0.3] {
            for k in [BLOCK, BLOCK - 4, BLOCK - 3, 3] {
                let expected = (0..k).fold(0u64, |bits, u| {
                    let p = pair_input(&c, &kin, i[u], j[u], imx[u], imy[u]);
                    let cut = p.radius_i + p.radius_j + skin;
                    bits | ((p.dx * p.dx + p.dy * p.dy < cut * cut) as u64) << u
                });
                assert_eq!(near_bits(&c, &kin, &i[..k], &j[..k], &imx[..k], &imy[..k], skin), expected, "skin {skin}, {k} pairs");
                assert!(expected != 0 && expected.count_ones() < k as u32 || k == 3, "skin {skin}, {k} pairs: a block with pairs near and far");
            }
        }
    }

    /// The pass leaves the codes out of the longest run of candidates without a halo slot and
    /// keeps them everywhere else: the parts cover the range once, in order, and only the run
    /// inside it goes without codes.
    #[test]
    fn the_slot_free_run_is_the_longest_and_only_it_goes_without_codes() {
        let slot = |s: u32| SLOT | s;
        // slots at 0, 3 and 9 (either side); the longest run without is 4..9
        let code: Vec<[u32; 2]> = (0..12u32).map(|q| match q { 0 => [slot(0), 1], 3 => [2, slot(1)], 9 => [slot(2), slot(3)], _ => [q, q + 1] }).collect();
        assert_eq!(longest_slot_free(&code), 4..9);
        assert_eq!(longest_slot_free(&code[..3]), 1..3);
        assert_eq!(longest_slot_free(&[]), 0..0);
        assert_eq!(longest_slot_free(&code[3..4]), 0..0);
        let i: Vec<u32> = (0..12).collect();
        let images = vec![0i8; 12];
        let pairs = PairSet { i: &i, j: &i, image_x: &images, image_y: &images, code: &code, index: None, ahead: &[] };
        for (start, end) in [(0, 12), (5, 7), (0, 5), (8, 12), (9, 12), (0, 0)] {
            let mut parts = Vec::new();
            by_slot_free(&pairs, start, end, &(4..9), |set, r| {
                assert_eq!(set.len(), r.len());
                assert_eq!(set.i.first().copied(), i.get(r.start).copied().filter(|_| !r.is_empty()));
                parts.push((r, set.code.is_empty()));
            });
            let covered: Vec<usize> = parts.iter().flat_map(|(r, _)| r.clone()).collect();
            assert_eq!(covered, (start..end).collect::<Vec<_>>(), "{start}..{end}: {parts:?}");
            for (r, uncoded) in parts.iter().filter(|(r, _)| !r.is_empty()) {
                assert_eq!(*uncoded, r.start >= 4 && r.end <= 9, "{start}..{end}: {parts:?}");
            }
        }
    }

    /// The register groups read records unchecked, so a pass must refuse a pair whose particle
    /// has no record (a panic, not a read beyond the array).
    #[test]
    #[should_panic(expected = "beyond the 40 records")]
    fn a_pair_beyond_the_records_panics() {
        let (kin, i, mut j, imx, imy, mut springs) = sample_block();
        j[9] = kin.len() as u32;
        let pairs = PairSet { i: &i, j: &j, image_x: &imx, image_y: &imy, code: &[], index: None, ahead: &[] };
        let mut sums = vec![ForceSum::default(); kin.len() + 1];
        let mut acc = Accumulator { base: 0, sums: &mut sums, slots: &[], wall: None };
        pair_piece(&context(ContactLaw::default(), true), &kin, &pairs, &mut springs, &mut acc, &mut []);
    }

    /// The exact kernel four pairs at a time ([`lanes::exact_group`]) against
    /// [`contact::frictional`] on every touching pair of a random block (the coincident pair,
    /// sticking, sliding with and without a spring; groups padded by repeating a pair): the same
    /// bits, NaNs alike, and the same sliding flags.
    #[test]
    fn exact_groups_give_the_exact_kernels_bits() {
        let (kin, i, j, imx, imy, springs) = sample_block();
        let pairs = PairSet { i: &i, j: &j, image_x: &imx, image_y: &imy, code: &[], index: None, ahead: &[] };
        for (law, advance) in laws().into_iter().flat_map(|law| [(law, true), (law, false)]) {
            let c = context(law, advance);
            let touches = |u: usize| {
                let p = pair_input(&c, &kin, i[u], j[u], imx[u], imy[u]);
                let radsum = p.radius_i + p.radius_j;
                !(p.dx * p.dx + p.dy * p.dy >= radsum * radsum)
            };
            let touching: Vec<usize> = (0..BLOCK).filter(|&u| touches(u)).collect();
            let (mut block, mut lanes_springs) = (Block::new(), springs.clone());
            let mut sliding = [false; BLOCK];
            for group in touching.chunks(lanes::WIDTH) {
                let us: [usize; lanes::WIDTH] = std::array::from_fn(|l| group[l.min(group.len() - 1)]);
                // SAFETY: AVX2 is enabled (cfg); no other thread touches the records; the sample's 40
                // records hold every index
                let bits = unsafe {
                    if advance {
                        lanes::exact_group::<true, f64>(&c, &kin, &mut block, us, &pairs, &mut lanes_springs)
                    } else {
                        lanes::exact_group::<false, f64>(&c, &kin, &mut block, us, &pairs, &mut lanes_springs)
                    }
                };
                us.iter().enumerate().for_each(|(l, &u)| sliding[u] = bits >> l & 1 != 0);
            }
            let (mut cases, mut checked) = ([0usize; 3], 0);
            for u in 0..BLOCK {
                let p = pair_input(&c, &kin, i[u], j[u], imx[u], imy[u]);
                let mut spring = springs[u];
                let o = contact::frictional(&c.law, &p, &mut spring, c.dt, advance);
                if !o.touching {
                    continue;
                }
                checked += 1;
                assert!(touching.contains(&u), "pair {u} touches");
                assert_eq!(sliding[u], o.sliding, "sliding flag of pair {u}");
                for (name, a, b) in [("fx", block.fx[u], o.fx), ("fy", block.fy[u], o.fy), ("ti", block.ti[u], o.torque_i), ("tj", block.tj[u], o.torque_j), ("s0", lanes_springs[u][0], spring[0]), ("s1", lanes_springs[u][1], spring[1])] {
                    assert!(same(a, b), "{name} of pair {u}: {a:e} against {b:e}");
                }
                // sticking; sliding, the spring rescaled; sliding without a spring (zero force)
                let without_spring = !advance && springs[u] == [0.0, 0.0];
                cases[if !o.sliding { 0 } else if without_spring { 2 } else { 1 }] += 1;
            }
            assert_eq!(checked, touching.len(), "the touching pairs");
            assert!(cases[0] > 0 && cases[1] > 0 && (advance || cases[2] > 0), "every case ({law:?}, advance {advance}): {cases:?}");
        }
    }
}

#[cfg(test)]
mod target_tests {
    use super::{Targets, SLOT};
    use crate::neighbours::PairList;

    /// The halo targets against their definition, for several cuts in turn on one `Targets`
    /// (its scratch reused): a halo particle is one with a pair that joins two pieces; its pairs'
    /// ends go to its consecutive slots from `halo_start`, in pair order; every other end to its
    /// index within its piece.
    #[test]
    fn halo_targets_follow_their_definition_for_every_cut() {
        let (mut p, mut b) = crate::prepare::random_packing(600, 0.8, 11).unwrap();
        let mut list = PairList::new(0.5);
        list.rebuild(&mut p, &mut b);
        let (n, m) = (p.len(), list.len());
        let mut targets = Targets::default();
        for starts in [vec![0, 250, n], vec![0, n], vec![0, 150, 320, 410, n], vec![0, 251, n]] {
            targets.prepare(&list, &starts);
            let piece = |a: usize| starts.windows(2).position(|w| (w[0]..w[1]).contains(&a)).unwrap();
            let crossing = |k: usize| piece(list.i[k] as usize) != piece(list.j[k] as usize);
            let halo: Vec<bool> = (0..n).map(|a| (0..m).any(|k| (list.i[k] as usize == a || list.j[k] as usize == a) && crossing(k))).collect();
            let expected_halo: Vec<u32> = (0..n as u32).filter(|&a| halo[a as usize]).collect();
            assert_eq!(targets.halo, expected_halo, "cut {starts:?}");
            assert!(starts.len() == 2 || expected_halo.len() > 20, "cut {starts:?}: {} halo particles", expected_halo.len());
            assert_eq!(targets.code.len(), m);
            let mut next: Vec<u32> = targets.halo_start[..n].to_vec();
            for (k, code) in targets.code.iter().enumerate() {
                for (side, a) in [list.i[k], list.j[k]].into_iter().enumerate() {
                    let a = a as usize;
                    let expected = if halo[a] {
                        next[a] += 1;
                        SLOT | (next[a] - 1)
                    } else {
                        (a - starts[piece(a)]) as u32
                    };
                    assert_eq!(code[side], expected, "cut {starts:?}, pair {k}, side {side}");
                }
            }
            // every particle's slots used up exactly, none for the others
            for a in 0..n {
                let end = if halo[a] { next[a] } else { targets.halo_start[a] };
                assert_eq!(targets.halo_start[a + 1], end, "cut {starts:?}, particle {a}");
            }
            assert_eq!(targets.slots.len(), 3 * targets.halo_start[n] as usize);
        }
    }
}

#[cfg(test)]
mod motion_tests {
    use super::{load_motion, store_motion, Kinematics};

    /// The close's round trip through the records: what `store_motion` writes, `load_motion`
    /// reads back exactly, with the radius and the kick factors untouched by the store, for
    /// lengths in and beyond the four-particle groups (the tails go through the scalar path).
    #[test]
    fn the_motion_goes_through_the_records_unchanged() {
        for k in [0, 1, 3, 4, 5, 8, 11] {
            let value = |field: usize, q: usize| (10 * field + q) as f64 + 0.25;
            let records: Vec<Kinematics> = (0..k).map(|_| Kinematics::default()).collect();
            for (q, r) in records.iter().enumerate() {
                r.store(-1.0, -1.0, -1.0, -1.0, -1.0, value(5, q));
                r.kick_v.set(value(6, q));
                r.kick_omega.set(value(7, q));
            }
            let arrays: Vec<Vec<f64>> = (0..5).map(|field| (0..k).map(|q| value(field, q)).collect()).collect();
            store_motion(&records, &arrays[0], &arrays[1], &arrays[2], &arrays[3], &arrays[4]);
            let mut back = vec![vec![f64::NAN; k]; 7];
            let [a, b, c, d, e, f, g] = &mut back[..] else { unreachable!() };
            load_motion(&records, [a, b, c, d, e, f, g].map(|v| &mut v[..]));
            // x, y, vx, vy, omega, then the two kick factors (the radius, field 5, is not loaded)
            for (field, got) in [0, 1, 2, 3, 4, 6, 7].into_iter().zip(&back) {
                let want: Vec<f64> = (0..k).map(|q| value(field, q)).collect();
                assert_eq!(got, &want, "field {field}, {k} records");
            }
            assert!(records.iter().enumerate().all(|(q, r)| r.radius.get() == value(5, q)), "the radii, {k} records");
        }
    }

    /// A region's start writes every field of every record: what `store_records` writes over
    /// records holding other values comes back field by field, in and beyond the groups of four.
    #[test]
    fn store_records_writes_every_field() {
        for k in [0, 1, 3, 4, 5, 8, 11] {
            let value = |field: usize, q: usize| (10 * field + q) as f64 + 0.5;
            let records: Vec<Kinematics> = (0..k).map(|_| Kinematics::default()).collect();
            for r in &records {
                r.store(-1.0, -1.0, -1.0, -1.0, -1.0, -1.0);
                r.kick_v.set(-1.0);
                r.kick_omega.set(-1.0);
            }
            let fields: Vec<Vec<f64>> = (0..8).map(|field| (0..k).map(|q| value(field, q)).collect()).collect();
            super::store_records(&records, std::array::from_fn(|f| &fields[f][..]));
            for (q, r) in records.iter().enumerate() {
                let [x, y, vx, vy] = r.position_velocity();
                let got = [x, y, vx, vy, r.omega.get(), r.radius.get(), r.kick_v.get(), r.kick_omega.get()];
                let want: Vec<f64> = (0..8).map(|field| value(field, q)).collect();
                assert_eq!(got.to_vec(), want, "record {q} of {k}");
            }
        }
    }
}
