//! The force loop: one pass over the pair list calls the contact kernel and writes per-pair
//! results, a second pass gathers them per particle in a fixed order.
//!
//! Both passes write only to their own slot (a pair, a particle), so the parallel run is
//! bit-identical to the serial one for any thread count: no atomics, no reduction whose
//! order depends on scheduling.

use crate::boundary::LeesEdwards;
use crate::contact::{self, ContactLaw, PairInput, PairOutput};
use crate::neighbours::PairList;
use crate::state::{Particles, Role};
use rayon::prelude::*;

/// Serial or rayon-parallel execution of the same code.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Execution {
    Serial,
    Parallel,
}

/// Work items per task in serial runs (sizes the scratch buffers).
const CHUNK: usize = 2048;

/// Length of the pieces a parallel pass is cut into: one piece per thread, so that each
/// thread keeps working on the same particles (and their pairs, which are ordered by their
/// first particle) from pass to pass and step to step, and the data stays in its core's
/// cache. Results do not depend on it: every pair and particle is computed on its own.
pub fn piece_len(len: usize) -> usize {
    len.div_ceil(rayon::current_num_threads().max(1)).max(256)
}

/// Run `f(k, piece_k)` with piece k on pool thread k (rayon::broadcast), so that a thread
/// handles the same piece in every pass; returns the results in piece order. Pieces beyond
/// the thread count (none with [`piece_len`]) run on the calling thread.
pub fn on_pinned_threads<T: Send, R: Send>(pieces: Vec<T>, f: impl Fn(usize, T) -> R + Sync) -> Vec<R> {
    use std::sync::Mutex;
    let count = pieces.len();
    let slots: Vec<Mutex<Option<T>>> = pieces.into_iter().map(|p| Mutex::new(Some(p))).collect();
    let results: Vec<Mutex<Option<R>>> = (0..count).map(|_| Mutex::new(None)).collect();
    let run = |k: usize| {
        let piece = slots[k].lock().map(|mut g| g.take()).ok().flatten();
        if let Some(piece) = piece {
            let r = f(k, piece);
            if let Ok(mut g) = results[k].lock() {
                *g = Some(r);
            }
        }
    };
    let threads = rayon::current_num_threads();
    rayon::broadcast(|ctx| {
        let mut k = ctx.index();
        while k < count {
            run(k);
            k += threads;
        }
    });
    results.into_iter().filter_map(|m| m.into_inner().ok().flatten()).collect()
}

/// Compute all pair forces and the per-particle force and torque sums.
pub fn compute(
    p: &mut Particles,
    b: &LeesEdwards,
    list: &mut PairList,
    law: &ContactLaw,
    dt: f64,
    advance_history: bool,
    out: &mut Vec<PairOutput>,
    exec: Execution,
) {
    compute_pairs(p, b, list, law, dt, advance_history, out, exec);
    gather(p, list, out, exec);
}

/// Pass 1: the contact kernel on every listed pair, results into `out` (one per pair).
pub fn compute_pairs(
    p: &Particles,
    b: &LeesEdwards,
    list: &mut PairList,
    law: &ContactLaw,
    dt: f64,
    advance_history: bool,
    out: &mut Vec<PairOutput>,
    exec: Execution,
) {
    let m = list.len();
    out.resize(m, PairOutput::default());
    let n = p.len();
    // equal lengths up front: one bounds check per particle index covers all six arrays
    let (x, y, vx, vy, om, rad) = (&p.x[..n], &p.y[..n], &p.vx[..n], &p.vy[..n], &p.omega[..n], &p.radius[..n]);
    let (li, lj, imx, imy) = (&list.i[..m], &list.j[..m], &list.image_x[..m], &list.image_y[..m]);
    let lx = b.lx;
    let off = b.offset;
    let ly = b.ly;
    let vjump = b.shear_rate * b.ly;
    let frictionless = law.is_frictionless();
    let piece = match exec {
        Execution::Serial => CHUNK,
        Execution::Parallel => piece_len(m),
    };
    let work = &mut list.work;
    work.resize(m, piece);
    let pair_chunk = |base: usize, outs: &mut [PairOutput], springs: &mut [[f64; 2]], w: &mut ChunkBuf| {
        let k = outs.len();
        let (li, lj) = (&li[base..base + k], &lj[base..base + k]);
        let (imx, imy) = (&imx[base..base + k], &imy[base..base + k]);
        let springs = &mut springs[..k];
        if frictionless {
            for q in 0..k {
                let (a, c) = (li[q] as usize, lj[q] as usize);
                let input = PairInput {
                    dx: x[a] - x[c] - (imx[q] * lx + imy[q] * off),
                    dy: y[a] - y[c] - imy[q] * ly,
                    dvx: vx[a] - vx[c] - imy[q] * vjump,
                    dvy: vy[a] - vy[c],
                    omega_i: om[a],
                    omega_j: om[c],
                    radius_i: rad[a],
                    radius_j: rad[c],
                };
                outs[q] = contact::frictionless(law, &input);
            }
            return;
        }
        // 1: geometry of every pair; the touching ones packed into the work arrays
        // (branch-free compaction), the others get a zero result and spring
        let ChunkBuf { idx, dx: bx, dy: by, dvx: bvx, dvy: bvy, wi, wj, ri, rj, s0, s1, fx, fy, ti, tj, sliding } = w;
        let (idx, bx, by, bvx, bvy) = (&mut idx[..k], &mut bx[..k], &mut by[..k], &mut bvx[..k], &mut bvy[..k]);
        let (wi, wj, ri, rj, s0, s1) = (&mut wi[..k], &mut wj[..k], &mut ri[..k], &mut rj[..k], &mut s0[..k], &mut s1[..k]);
        let mut t = 0usize;
        for q in 0..k {
            let (a, c) = (li[q] as usize, lj[q] as usize);
            let dx = x[a] - x[c] - (imx[q] * lx + imy[q] * off);
            let dy = y[a] - y[c] - imy[q] * ly;
            let radsum = rad[a] + rad[c];
            let touching = !(dx * dx + dy * dy >= radsum * radsum);
            idx[t] = q as u32;
            bx[t] = dx;
            by[t] = dy;
            bvx[t] = vx[a] - vx[c] - imy[q] * vjump;
            bvy[t] = vy[a] - vy[c];
            wi[t] = om[a];
            wj[t] = om[c];
            ri[t] = rad[a];
            rj[t] = rad[c];
            s0[t] = springs[q][0];
            s1[t] = springs[q][1];
            springs[q] = [0.0, 0.0];
            outs[q] = PairOutput::default();
            t += touching as usize;
        }
        // 2: the contact law on the packed touching pairs, straight-line code
        let (bx, by, bvx, bvy, wi, wj, ri, rj) = (&bx[..t], &by[..t], &bvx[..t], &bvy[..t], &wi[..t], &wj[..t], &ri[..t], &rj[..t]);
        let packed = contact::Packed { dx: bx, dy: by, dvx: bvx, dvy: bvy, omega_i: wi, omega_j: wj, radius_i: ri, radius_j: rj };
        let (s0, s1) = (&mut s0[..t], &mut s1[..t]);
        let res = contact::PackedOut { fx: &mut fx[..t], fy: &mut fy[..t], torque_i: &mut ti[..t], torque_j: &mut tj[..t], sliding: &mut sliding[..t] };
        if advance_history {
            contact::frictional_packed::<true>(law, &packed, s0, s1, dt, res);
        } else {
            contact::frictional_packed::<false>(law, &packed, s0, s1, dt, res);
        }
        // 3: results back to their pairs
        for u in 0..t {
            let q = idx[u] as usize;
            outs[q] = PairOutput { fx: fx[u], fy: fy[u], torque_i: ti[u], torque_j: tj[u], touching: true, sliding: sliding[u] };
            springs[q] = [s0[u], s1[u]];
        }
    };
    match exec {
        Execution::Serial => out
            .chunks_mut(piece)
            .zip(list.spring.chunks_mut(piece))
            .zip(work.bufs.iter_mut())
            .enumerate()
            .for_each(|(c, ((o, s), w))| pair_chunk(c * piece, o, s, w)),
        Execution::Parallel => {
            let pieces: Vec<_> = out.chunks_mut(piece).zip(list.spring.chunks_mut(piece)).zip(work.bufs.iter_mut()).collect();
            on_pinned_threads(pieces, |c, ((o, s), w)| pair_chunk(c * piece, o, s, w));
        }
    }
}

/// Scratch arrays of the pair pass (the packed touching pairs), kept between steps so the
/// step loop does not allocate: one CHUNK-long buffer per rayon task.
#[derive(Clone, Debug, Default)]
pub struct PairWork {
    bufs: Vec<ChunkBuf>,
    piece: usize,
}

#[derive(Clone, Debug, Default)]
pub struct ChunkBuf {
    idx: Vec<u32>,
    dx: Vec<f64>,
    dy: Vec<f64>,
    dvx: Vec<f64>,
    dvy: Vec<f64>,
    wi: Vec<f64>,
    wj: Vec<f64>,
    ri: Vec<f64>,
    rj: Vec<f64>,
    s0: Vec<f64>,
    s1: Vec<f64>,
    fx: Vec<f64>,
    fy: Vec<f64>,
    ti: Vec<f64>,
    tj: Vec<f64>,
    sliding: Vec<bool>,
}

impl PairWork {
    /// Enough buffers for m pairs.
    pub fn resize(&mut self, m: usize, piece: usize) {
        let want = m.div_ceil(piece);
        if self.piece != piece {
            self.bufs.clear();
            self.piece = piece;
        }
        while self.bufs.len() < want {
            let z = || vec![0.0; piece];
            self.bufs.push(ChunkBuf {
                idx: vec![0; piece],
                dx: z(),
                dy: z(),
                dvx: z(),
                dvy: z(),
                wi: z(),
                wj: z(),
                ri: z(),
                rj: z(),
                s0: z(),
                s1: z(),
                fx: z(),
                fy: z(),
                ti: z(),
                tj: z(),
                sliding: vec![false; piece],
            });
        }
    }

    pub fn heap_bytes(&self) -> usize {
        self.bufs.len() * self.piece * (4 + 14 * 8 + 1) + self.bufs.capacity() * std::mem::size_of::<ChunkBuf>()
    }
}

/// The sums of particle a's pair results, in incidence (pair) order: force on i is +F, on j
/// -F. Branch-free: the side bit flips the sign bit (x + (-f) is x - f exactly in IEEE) and
/// picks the torque slot.
#[inline(always)]
fn sum_for(inc: &[u32], pairs: &[PairOutput]) -> (f64, f64, f64) {
    let (mut sx, mut sy, mut st) = (0.0, 0.0, 0.0);
    for &e in inc {
        let o = &pairs[(e >> 1) as usize];
        let side = (e & 1) as u64;
        let sign = side << 63;
        sx += f64::from_bits(o.fx.to_bits() ^ sign);
        sy += f64::from_bits(o.fy.to_bits() ^ sign);
        st += if side == 0 { o.torque_i } else { o.torque_j };
    }
    (sx, sy, st)
}

/// Sum the pair results onto particles in incidence (pair) order.
pub fn gather(p: &mut Particles, list: &PairList, pairs: &[PairOutput], exec: Execution) {
    let (start, inc) = (&list.incidence_start[..p.len() + 1], &list.incidence[..]);
    let particle_chunk = |base: usize, fx: &mut [f64], fy: &mut [f64], tq: &mut [f64]| {
        let k = fx.len();
        let (fy, tq) = (&mut fy[..k], &mut tq[..k]);
        for q in 0..k {
            let a = base + q;
            let (sx, sy, st) = sum_for(&inc[start[a] as usize..start[a + 1] as usize], pairs);
            fx[q] = sx;
            fy[q] = sy;
            tq[q] = st;
        }
    };
    match exec {
        Execution::Serial => particle_chunk(0, &mut p.fx, &mut p.fy, &mut p.torque),
        Execution::Parallel => {
            let piece = piece_len(p.len());
            p.fx.par_chunks_mut(piece)
                .zip(p.fy.par_chunks_mut(piece))
                .zip(p.torque.par_chunks_mut(piece))
                .enumerate()
                .for_each(|(c, ((fx, fy), tq))| particle_chunk(c * piece, fx, fy, tq))
        }
    }
}

/// Pass 2 fused with the closing half kick of velocity Verlet: gather particle k's force and
/// torque, then v += dt/2 F/m, omega += dt/2 T/I for bulk particles (the arithmetic of
/// [`crate::integrator::second_half`]). Returns false if a velocity or spin is not finite.
pub fn gather_and_kick(p: &mut Particles, list: &PairList, pairs: &[PairOutput], dt: f64, exec: Execution) -> bool {
    let n = p.len();
    let (start, inc) = (&list.incidence_start[..n + 1], &list.incidence[..]);
    let dtf = 0.5 * dt;
    let (mass, inf, rad, role) = (&p.mass[..n], &p.inertia_factor[..n], &p.radius[..n], &p.role[..n]);
    let chunk = |base: usize, fx: &mut [f64], fy: &mut [f64], tq: &mut [f64], vx: &mut [f64], vy: &mut [f64], om: &mut [f64]| -> bool {
        let k = fx.len();
        let (fy, tq, vx, vy, om) = (&mut fy[..k], &mut tq[..k], &mut vx[..k], &mut vy[..k], &mut om[..k]);
        let (mass, inf, rad, role) = (&mass[base..base + k], &inf[base..base + k], &rad[base..base + k], &role[base..base + k]);
        let mut finite = true;
        for q in 0..k {
            let a = base + q;
            let (sx, sy, st) = sum_for(&inc[start[a] as usize..start[a + 1] as usize], pairs);
            fx[q] = sx;
            fy[q] = sy;
            tq[q] = st;
            if role[q] == Role::Bulk {
                let dtfm = dtf / mass[q];
                vx[q] += dtfm * sx;
                vy[q] += dtfm * sy;
                let dtirotate = (dtf / inf[q]) / (rad[q] * rad[q] * mass[q]);
                om[q] += dtirotate * st;
            }
            // v * 0 is 0 for finite v, NaN otherwise (the test of Simulation::check_finite)
            finite &= vx[q] * 0.0 + vy[q] * 0.0 + om[q] * 0.0 == 0.0;
        }
        finite
    };
    match exec {
        Execution::Serial => chunk(0, &mut p.fx, &mut p.fy, &mut p.torque, &mut p.vx, &mut p.vy, &mut p.omega),
        Execution::Parallel => {
            let piece = piece_len(n);
            let pieces: Vec<_> = p
                .fx
                .chunks_mut(piece)
                .zip(p.fy.chunks_mut(piece))
                .zip(p.torque.chunks_mut(piece))
                .zip(p.vx.chunks_mut(piece))
                .zip(p.vy.chunks_mut(piece))
                .zip(p.omega.chunks_mut(piece))
                .collect();
            on_pinned_threads(pieces, |c, (((((fx, fy), tq), vx), vy), om)| chunk(c * piece, fx, fy, tq, vx, vy, om))
                .into_iter()
                .all(|ok| ok)
        }
    }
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
