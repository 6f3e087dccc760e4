//! Velocity Verlet for translation and rotation, in the order of LAMMPS `fix nve/sphere
//! disc`: half kick of v and omega, drift of x, (forces), half kick. The forces of a step see
//! the new positions and the half-step velocities. The serial passes move only [`Role::Bulk`]
//! particles (walls are moved by their protocol); the engine's passes over a thread's piece
//! ([`start_piece`], [`close_piece`]) move all alike, a wall disk with zero kick factors
//! ([`ParticlePiece::kick_factors`]), so that it drifts at the velocity its wall gave it.

use crate::forces::{load_motion, store_motion, take_sums, Kinematics, ParticlePiece};
use crate::state::{Particles, Role};

/// v += dt/2 F/m, x += dt v, omega += dt/2 T/I.
pub fn first_half(p: &mut Particles, dt: f64) {
    let dtf = 0.5 * dt;
    for k in 0..p.len() {
        if p.role[k] != Role::Bulk {
            continue;
        }
        let dtfm = dtf / p.mass[k];
        p.vx[k] += dtfm * p.fx[k];
        p.vy[k] += dtfm * p.fy[k];
        p.x[k] += dt * p.vx[k];
        p.y[k] += dt * p.vy[k];
        // LAMMPS: dtirotate = (dtf / inertia) / (r^2 m)
        let dtirotate = (dtf / p.inertia_factor[k]) / (p.radius[k] * p.radius[k] * p.mass[k]);
        p.omega[k] += dtirotate * p.torque[k];
    }
}

/// v += dt/2 F/m, omega += dt/2 T/I.
pub fn second_half(p: &mut Particles, dt: f64) {
    let dtf = 0.5 * dt;
    for k in 0..p.len() {
        if p.role[k] != Role::Bulk {
            continue;
        }
        let dtfm = dtf / p.mass[k];
        p.vx[k] += dtfm * p.fx[k];
        p.vy[k] += dtfm * p.fy[k];
        let dtirotate = (dtf / p.inertia_factor[k]) / (p.radius[k] * p.radius[k] * p.mass[k]);
        p.omega[k] += dtirotate * p.torque[k];
    }
}

/// Where the opening of a step measures displacements from (each a piece-long slice of
/// reference positions and the strain since they were taken, see [`crate::neighbours`]): the
/// list build, and the choice of the contact candidates; `None` where there is none yet.
#[derive(Clone, Copy, Default)]
pub struct Opening<'a> {
    pub list: Option<(&'a [f64], &'a [f64], f64)>,
    pub candidates: Option<(&'a [f64], &'a [f64], f64)>,
}

/// The displacements a step's opening found: max_k |u_k|^2 over the piece since the list build
/// (0 without a reference) and since the candidates were chosen (infinite without one). Max is
/// order-independent, so any cut into pieces agrees.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Displacements {
    pub list: f64,
    pub candidates: f64,
}

/// A region's start on one thread's piece: the kick factors of its steps
/// ([`ParticlePiece::kick_factors`]) and, with `opening`, the opening of its first step
/// ([`first_half`] with those factors), then the whole kinematics records the pair pass reads,
/// stretch by stretch in one pass; with `opening`, the displacements. Without it (the first
/// step's opening was done before a list build) the records only.
pub fn start_piece(p: &mut ParticlePiece, dt: f64, opening: Option<&Opening>, kin: &[Kinematics]) -> Option<Displacements> {
    let k = p.len();
    let (mut kick_v, mut kick_omega) = ([0.0; CLOSE_STRETCH], [0.0; CLOSE_STRETCH]);
    for from in (0..k).step_by(CLOSE_STRETCH) {
        let to = k.min(from + CLOSE_STRETCH);
        let (kick_v, kick_omega) = (&mut kick_v[..to - from], &mut kick_omega[..to - from]);
        p.kick_factors(dt, from..to, kick_v, kick_omega);
        if opening.is_some() {
            let (x, y, vx, vy, om) = (&mut p.x[from..to], &mut p.y[from..to], &mut p.vx[from..to], &mut p.vy[from..to], &mut p.omega[from..to]);
            let (fx, fy, tq) = (&p.fx[from..to], &p.fy[from..to], &p.torque[from..to]);
            for q in 0..to - from {
                let (dtfm, dtirotate) = (kick_v[q], kick_omega[q]);
                vx[q] += dtfm * fx[q];
                vy[q] += dtfm * fy[q];
                x[q] += dt * vx[q];
                y[q] += dt * vy[q];
                om[q] += dtirotate * tq[q];
            }
        }
        p.store_records(kin, from..to, kick_v, kick_omega);
    }
    opening.map(|o| displacements(p, o))
}

/// The close of a step on one thread's piece ([`second_half`] with the piece's kick factors,
/// after the halo sums) and, with `next`, the opening of the next step (as [`start_piece`]'s) in the
/// same pass: the same operations on each particle in the same order, one pass over the arrays
/// instead of two. The motion comes from the piece's kinematics records, which hold it in a
/// region of steps (the usual case, [`close_and_open`], leaves the arrays as they were at the
/// region's start; [`ParticlePiece::load_motion`] brings them up to date), and goes back into
/// them; without `next` (a region's last step) the close is on the arrays, which then hold the
/// motion at the region's end. Returns whether every velocity and spin is finite after the close, and the next
/// step's displacements (`None` without `next`). With `next` the forces and torques are left
/// zeroed, ready for the next pair pass.
pub fn close_piece(p: &mut ParticlePiece, dt: f64, next: Option<&Opening>, kin: &[Kinematics]) -> (bool, Option<Displacements>) {
    let k = p.len();
    if let Some(&Opening { list: Some(list), candidates: Some(candidates) }) = next {
        let (finite, moved) = close_and_open(p, dt, list, candidates, kin, 0..k, &mut CloseStretch::default());
        return (finite, Some(moved));
    }
    // a region's last step (or no reference yet): on the arrays, which then hold the motion
    // and the forces; stretch by stretch, the motion and kick factors from the records in 4 x 4
    // transposes, so that the loop vectorises (it read the records' atomics one by one: 60 of a
    // one-step region's 190 us on one thread of the race's scene, with the loads and the forces)
    p.store_forces();
    let records = &kin[p.base..p.base + k];
    let open = next.is_some();
    let mut bad = 0u8;
    let (mut kick_v, mut kick_omega) = ([0.0; CLOSE_STRETCH], [0.0; CLOSE_STRETCH]);
    for from in (0..k).step_by(CLOSE_STRETCH) {
        let to = k.min(from + CLOSE_STRETCH);
        let (x, y, vx, vy, om) = (&mut p.x[from..to], &mut p.y[from..to], &mut p.vx[from..to], &mut p.vy[from..to], &mut p.omega[from..to]);
        let (kick_v, kick_omega) = (&mut kick_v[..to - from], &mut kick_omega[..to - from]);
        load_motion(&records[from..to], [&mut *x, &mut *y, &mut *vx, &mut *vy, &mut *om, &mut *kick_v, &mut *kick_omega]);
        let (fx, fy, tq) = (&p.fx[from..to], &p.fy[from..to], &p.torque[from..to]);
        for q in 0..to - from {
            let (dtfm, dtirotate) = (kick_v[q], kick_omega[q]);
            vx[q] += dtfm * fx[q];
            vy[q] += dtfm * fy[q];
            om[q] += dtirotate * tq[q];
            // v * 0 is 0 for finite v, NaN otherwise (the test of Simulation::check_finite)
            bad |= (vx[q] * 0.0 + vy[q] * 0.0 + om[q] * 0.0 != 0.0) as u8;
            if open {
                vx[q] += dtfm * fx[q];
                vy[q] += dtfm * fy[q];
                x[q] += dt * vx[q];
                y[q] += dt * vy[q];
                om[q] += dtirotate * tq[q];
            }
        }
    }
    if open {
        p.clear_forces();
    }
    (bad == 0, next.map(|o| finish_opening(p, o, kin)))
}

/// Particles per stretch of [`close_and_open`]: its arrays and force sums (18 f64 a particle) and records
/// (a line each) stay in the L1 cache until the records are stored.
const CLOSE_STRETCH: usize = 256;

/// The usual case of [`close_piece`], both references there, on the piece's particles
/// `range` (local indices; the references are piece-long): one loop that vectorises, for the
/// close, the opening, both displacement maxima (the arithmetic of
/// [`crate::neighbours::max_displacement2`]), with one read of each array; stretch by stretch,
/// the motion from the records and the forces from their sums (zeroed there for the next pair
/// pass, [`take_sums`]) into stack arrays, and the motion back into the records. The particle arrays of the motion are neither read
/// nor written: beyond the caches they would cost about 120 bytes a particle-step (read,
/// written, and the written lines' fills). The team closes a piece in several ranges as its
/// pair pass completes them ([`crate::team`]); the flag and the maxima of the ranges combine by
/// `&&` and `max`, so any cut gives the bits of one call on the whole piece.
pub fn close_and_open(p: &mut ParticlePiece, dt: f64, (x0, y0, strain0): (&[f64], &[f64], f64), (xs, ys, strains): (&[f64], &[f64], f64), kin: &[Kinematics], range: std::ops::Range<usize>, motion: &mut CloseStretch) -> (bool, Displacements) {
    crate::forces::align_frame!();
    let k = p.len();
    let sums = &mut p.sums[..k];
    let (x0, y0, xs, ys) = (&x0[..k], &y0[..k], &xs[..k], &ys[..k]);
    // the region's start stored the radii and the kick factors (start_piece)
    let records = &kin[p.base..p.base + k];
    // the maxima as bit patterns: a sum of squares is +0, positive or NaN, and the bits of
    // non-negative doubles order as their values; an integer max vectorises, f64::max does not
    let (mut bad, mut list, mut candidates) = (0u8, 0u64, 0u64);
    for from in range.clone().step_by(CLOSE_STRETCH) {
        let to = range.end.min(from + CLOSE_STRETCH);
        let len = to - from;
        let CloseStretch { x, y, vx, vy, omega, kick_v, kick_omega, fx, fy, torque } = &mut *motion;
        let [x, y, vx, vy, om, kick_v, kick_omega, fx, fy, tq] = [x, y, vx, vy, omega, kick_v, kick_omega, fx, fy, torque].map(|a| &mut a[..len]);
        load_motion(&records[from..to], [&mut *x, &mut *y, &mut *vx, &mut *vy, &mut *om, &mut *kick_v, &mut *kick_omega]);
        take_sums(&mut sums[from..to], [&mut *fx, &mut *fy, &mut *tq]);
        let (x0, y0, xs, ys) = (&x0[from..to], &y0[from..to], &xs[from..to], &ys[from..to]);
        for q in 0..len {
            let (dtfm, dtirotate) = (kick_v[q], kick_omega[q]);
            let (f_x, f_y, t) = (fx[q], fy[q], tq[q]);
            let (mut vxq, mut vyq, mut omq) = (vx[q] + dtfm * f_x, vy[q] + dtfm * f_y, om[q] + dtirotate * t);
            bad |= (vxq * 0.0 + vyq * 0.0 + omq * 0.0 != 0.0) as u8;
            vxq += dtfm * f_x;
            vyq += dtfm * f_y;
            omq += dtirotate * t;
            let (xq, yq) = (x[q] + dt * vxq, y[q] + dt * vyq);
            (vx[q], vy[q], om[q], x[q], y[q]) = (vxq, vyq, omq, xq, yq);
            let (ux, uy) = (xq - x0[q] - strain0 * y0[q], yq - y0[q]);
            list = list.max((ux * ux + uy * uy).to_bits());
            let (ux, uy) = (xq - xs[q] - strains * ys[q], yq - ys[q]);
            candidates = candidates.max((ux * ux + uy * uy).to_bits());
        }
        store_motion(&records[from..to], x, y, vx, vy, om);
    }
    (bad == 0, Displacements { list: f64::from_bits(list), candidates: f64::from_bits(candidates) })
}

/// One stretch's motion for [`close_and_open`], each array on cache lines of its own: scratch
/// whose contents do not carry from one call to the next. A caller that closes a piece in many
/// short ranges (the sweep, [`crate::team`]) keeps one, as its zeroing costs as much as a
/// short range's close.
#[repr(C, align(64))]
pub struct CloseStretch {
    x: [f64; CLOSE_STRETCH],
    y: [f64; CLOSE_STRETCH],
    vx: [f64; CLOSE_STRETCH],
    vy: [f64; CLOSE_STRETCH],
    omega: [f64; CLOSE_STRETCH],
    kick_v: [f64; CLOSE_STRETCH],
    kick_omega: [f64; CLOSE_STRETCH],
    fx: [f64; CLOSE_STRETCH],
    fy: [f64; CLOSE_STRETCH],
    torque: [f64; CLOSE_STRETCH],
}

impl Default for CloseStretch {
    fn default() -> Self {
        CloseStretch { x: [0.0; CLOSE_STRETCH], y: [0.0; CLOSE_STRETCH], vx: [0.0; CLOSE_STRETCH], vy: [0.0; CLOSE_STRETCH], omega: [0.0; CLOSE_STRETCH], kick_v: [0.0; CLOSE_STRETCH], kick_omega: [0.0; CLOSE_STRETCH], fx: [0.0; CLOSE_STRETCH], fy: [0.0; CLOSE_STRETCH], torque: [0.0; CLOSE_STRETCH] }
    }
}

impl Displacements {
    /// The maxima of two parts of a piece.
    pub fn max(self, other: Displacements) -> Displacements {
        let max = |a: f64, b: f64| f64::from_bits(a.to_bits().max(b.to_bits()));
        Displacements { list: max(self.list, other.list), candidates: max(self.candidates, other.candidates) }
    }
}

fn finish_opening(p: &ParticlePiece, opening: &Opening, kin: &[Kinematics]) -> Displacements {
    p.store_kinematics(kin);
    displacements(p, opening)
}

/// The displacements of the piece's positions from the opening's references.
fn displacements(p: &ParticlePiece, opening: &Opening) -> Displacements {
    let max_u2 = |r: Option<(&[f64], &[f64], f64)>, none: f64| r.map_or(none, |r| crate::neighbours::max_displacement2(p.x, p.y, r));
    Displacements { list: max_u2(opening.list, 0.0), candidates: max_u2(opening.candidates, f64::INFINITY) }
}

/// Largest stable time step of the scheme above for a damped mode x'' = -w2 x - c x'
/// with the damping evaluated at the half-step velocity (SPEC section 7): the largest dt
/// whose amplification matrix has spectral radius <= 1, found by bisection.
pub fn stability_limit(w2: f64, c: f64) -> f64 {
    let radius = |dt: f64| {
        // state (x, v, a) -> next state, one step of the scheme
        let step = |s: [f64; 3]| {
            let vh = s[1] + 0.5 * dt * s[2];
            let x = s[0] + dt * vh;
            let a = -w2 * x - c * vh;
            [x, vh + 0.5 * dt * a, a]
        };
        let cols = [step([1.0, 0.0, 0.0]), step([0.0, 1.0, 0.0]), step([0.0, 0.0, 1.0])];
        let m = nalgebra::Matrix3::from_fn(|r, col| cols[col][r]);
        m.complex_eigenvalues()
            .iter()
            .map(|z| z.norm())
            .fold(0.0, f64::max)
    };
    let (mut lo, mut hi) = (1e-6, 1e-6);
    while radius(hi) <= 1.0 + 1e-12 {
        lo = hi;
        hi *= 2.0;
        if hi > 1e6 {
            return f64::INFINITY;
        }
    }
    for _ in 0..100 {
        let mid = 0.5 * (lo + hi);
        if radius(mid) <= 1.0 + 1e-12 {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    lo
}
