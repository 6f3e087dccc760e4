//! The force loop: one pass over the pair list calls the contact kernel and writes per-pair
//! results, a second pass gathers them per particle in a fixed order.
//!
//! Both passes write only to their own slot (a pair, a particle), so the parallel run is
//! bit-identical to the serial one for any thread count: no atomics, no reduction whose
//! order depends on scheduling.

use crate::boundary::LeesEdwards;
use crate::contact::{self, ContactLaw, PairInput, PairOutput};
use crate::neighbours::PairList;
use crate::state::Particles;
use rayon::prelude::*;

/// Serial or rayon-parallel execution of the same code.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Execution {
    Serial,
    Parallel,
}

/// Work items per rayon task: large enough that scheduling costs stay small.
const CHUNK: usize = 2048;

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
    out.resize(list.len(), PairOutput::default());
    {
        let p = &*p;
        let (li, lj, imx, imy) = (&list.i, &list.j, &list.image_x, &list.image_y);
        let frictionless = law.is_frictionless();
        let lx = b.lx;
        let off = b.offset;
        let ly = b.ly;
        let vjump = b.shear_rate * b.ly;
        let pair_chunk = |base: usize, outs: &mut [PairOutput], springs: &mut [[f64; 2]]| {
            for (k, (o, s)) in outs.iter_mut().zip(springs.iter_mut()).enumerate() {
                let q = base + k;
                let (a, c) = (li[q] as usize, lj[q] as usize);
                let input = PairInput {
                    dx: p.x[a] - p.x[c] - (imx[q] * lx + imy[q] * off),
                    dy: p.y[a] - p.y[c] - imy[q] * ly,
                    dvx: p.vx[a] - p.vx[c] - imy[q] * vjump,
                    dvy: p.vy[a] - p.vy[c],
                    omega_i: p.omega[a],
                    omega_j: p.omega[c],
                    radius_i: p.radius[a],
                    radius_j: p.radius[c],
                };
                *o = if frictionless {
                    contact::frictionless(law, &input)
                } else {
                    contact::frictional(law, &input, s, dt, advance_history)
                };
            }
        };
        match exec {
            Execution::Serial => pair_chunk(0, out, &mut list.spring),
            Execution::Parallel => out
                .par_chunks_mut(CHUNK)
                .zip(list.spring.par_chunks_mut(CHUNK))
                .enumerate()
                .for_each(|(c, (o, s))| pair_chunk(c * CHUNK, o, s)),
        }
    }
    gather(p, list, out, exec);
}

/// Sum the pair results onto particles in incidence (pair) order.
fn gather(p: &mut Particles, list: &PairList, pairs: &[PairOutput], exec: Execution) {
    let (start, inc) = (&list.incidence_start, &list.incidence);
    let particle_chunk = |base: usize, fx: &mut [f64], fy: &mut [f64], tq: &mut [f64]| {
        for k in 0..fx.len() {
            let a = base + k;
            let (mut sx, mut sy, mut st) = (0.0, 0.0, 0.0);
            for &e in &inc[start[a] as usize..start[a + 1] as usize] {
                let o = &pairs[(e >> 1) as usize];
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
            fx[k] = sx;
            fy[k] = sy;
            tq[k] = st;
        }
    };
    match exec {
        Execution::Serial => particle_chunk(0, &mut p.fx, &mut p.fy, &mut p.torque),
        Execution::Parallel => p
            .fx
            .par_chunks_mut(CHUNK)
            .zip(p.fy.par_chunks_mut(CHUNK))
            .zip(p.torque.par_chunks_mut(CHUNK))
            .enumerate()
            .for_each(|(c, ((fx, fy), tq))| particle_chunk(c * CHUNK, fx, fy, tq)),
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
