//! Velocity Verlet for translation and rotation, in the order of LAMMPS `fix nve/sphere
//! disc`: half kick of v and omega, drift of x, (forces), half kick. The forces of a step see
//! the new positions and the half-step velocities. Only [`Role::Bulk`] particles are moved;
//! walls are moved by their protocol.

use crate::forces::{Kinematics, ParticlePiece};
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

/// [`first_half`] on one thread's piece (with its kick factors), fused with the neighbour-list displacement measure
/// and the store of the kinematics records the pair pass reads: after the drift, returns
/// max_k |u_k|^2 with u = r - r0 - dgamma y0 e_x (see [`crate::neighbours`]) over the piece,
/// or 0 when `reference` is None. Same arithmetic as `first_half` followed by
/// `PairList::needs_rebuild`; max is order-independent, so any cut into pieces agrees.
pub fn first_half_piece(p: &mut ParticlePiece, dt: f64, reference: Option<(&[f64], &[f64], f64)>, kin: &[Kinematics]) -> f64 {
    let k = p.len();
    let (x, y, vx, vy, om) = (&mut p.x[..k], &mut p.y[..k], &mut p.vx[..k], &mut p.vy[..k], &mut p.omega[..k]);
    let (fx, fy, tq) = (&p.fx[..k], &p.fy[..k], &p.torque[..k]);
    let (role, factors) = (&p.role[..k], &p.kick[..k]);
    for q in 0..k {
        if role[q] != Role::Bulk {
            continue;
        }
        let [dtfm, dtirotate] = factors[q];
        vx[q] += dtfm * fx[q];
        vy[q] += dtfm * fy[q];
        x[q] += dt * vx[q];
        y[q] += dt * vy[q];
        om[q] += dtirotate * tq[q];
    }
    p.store_kinematics(kin);
    match reference {
        Some((x0, y0, dgamma)) => {
            let r = p.base..p.base + k;
            crate::neighbours::max_displacement2(p.x, p.y, (&x0[r.clone()], &y0[r], dgamma))
        }
        None => 0.0,
    }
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
