//! Preparation of a random packing: the paper's four diameters in equal numbers, uniform
//! random positions from a seeded stream, then relaxed by steepest descent of the elastic
//! energy (frictionless, no dynamics) so that the start has no pathological overlaps.
//! Deterministic for a given seed (serial, ChaCha stream independent of platform).

use crate::boundary::LeesEdwards;
use crate::contact::ContactLaw;
use crate::forces::Execution;
use crate::simulation::Simulation;
use crate::state::Particles;
use crate::{Error, Result};
use rand::{Rng, SeedableRng};

/// Diameters of the paper's mixture (SPEC section 1), each a quarter of the particles.
pub const PAPER_DIAMETERS: [f64; 4] = [0.7, 0.8, 0.9, 1.0];

/// Densest packing of equal disks, pi / (2 sqrt 3): no phi above it can be packed.
pub const MAX_PACKING_FRACTION: f64 = 0.906_899_682_117_108_9;

/// Relaxation stops when the largest overlap is below this fraction of the smallest diameter
/// (soft disks at phi > phi_J keep finite overlaps; then the iteration cap ends it).
pub const RELAX_OVERLAP_TOLERANCE: f64 = 1e-3;

pub fn paper_diameters(n: usize) -> Result<Vec<f64>> {
    if n == 0 || !n.is_multiple_of(4) {
        return Err(Error::invalid(
            "n",
            n,
            "must be a positive multiple of 4 (the paper's four diameters 0.7, 0.8, 0.9, 1.0 in equal numbers)",
        ));
    }
    Ok((0..n).map(|k| PAPER_DIAMETERS[k % 4]).collect())
}

/// Side L of the square box that gives packing fraction phi: sum(pi d^2/4) / L^2 = phi.
pub fn box_side(diameters: &[f64], phi: f64) -> f64 {
    let area: f64 = diameters.iter().map(|d| std::f64::consts::PI * d * d / 4.0).sum();
    (area / phi).sqrt()
}

pub fn check_phi(phi: f64) -> Result<()> {
    if !(phi > 0.0 && phi < MAX_PACKING_FRACTION) {
        return Err(Error::invalid(
            "phi",
            phi,
            format!("must be in (0, {MAX_PACKING_FRACTION:.4}) (hexagonal close packing)"),
        ));
    }
    Ok(())
}

/// N disks at packing fraction phi in a square Lees-Edwards box, relaxed, at rest.
pub fn random_packing(n: usize, phi: f64, seed: u64) -> Result<(Particles, LeesEdwards)> {
    check_phi(phi)?;
    let diameters = paper_diameters(n)?;
    let side = box_side(&diameters, phi);
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let x: Vec<f64> = (0..n).map(|_| rng.gen::<f64>() * side).collect();
    let y: Vec<f64> = (0..n).map(|_| rng.gen::<f64>() * side).collect();
    let particles = Particles::from_positions(x, y, &diameters);
    let boundary = LeesEdwards::new(side, side, 0.0);
    let (particles, boundary) = relax(particles, boundary, 20_000)?;
    Ok((particles, boundary))
}

/// Steepest descent x += alpha F of the frictionless elastic energy, at most `max_iter` steps.
pub fn relax(particles: Particles, boundary: LeesEdwards, max_iter: usize) -> Result<(Particles, LeesEdwards)> {
    let law = ContactLaw {
        mu: 0.0,
        gamma_n: 0.0,
        gamma_t: 0.0,
        ..ContactLaw::default()
    };
    // alpha = 0.2 < 2 / (k z_max) keeps the descent stable for up to ~8 contacts per disk
    let alpha = 0.2;
    let d_min = 2.0 * particles.radius.iter().cloned().fold(f64::INFINITY, f64::min);
    let mut sim = Simulation::new(particles, boundary, law, 0.1, 0.3)?.with_execution(Execution::Serial);
    for _ in 0..max_iter {
        let mut max_overlap: f64 = 0.0;
        crate::measure::for_each_contact(&sim, |c| {
            let p = &sim.particles;
            let o = p.radius[c.i] + p.radius[c.j] - (c.dx * c.dx + c.dy * c.dy).sqrt();
            max_overlap = max_overlap.max(o);
        });
        if max_overlap < RELAX_OVERLAP_TOLERANCE * d_min {
            break;
        }
        let p = &mut sim.particles;
        for k in 0..p.len() {
            // cap the move at 0.1 so coincident centres (huge forces) cannot jump far
            let (mx, my) = (alpha * p.fx[k], alpha * p.fy[k]);
            let m = (mx * mx + my * my).sqrt();
            let s = if m > 0.1 { 0.1 / m } else { 1.0 };
            p.x[k] += s * mx;
            p.y[k] += s * my;
        }
        sim.refresh_list();
        sim.compute_forces(false);
    }
    let Simulation {
        mut particles,
        boundary,
        ..
    } = sim;
    particles.fx.iter_mut().for_each(|v| *v = 0.0);
    particles.fy.iter_mut().for_each(|v| *v = 0.0);
    particles.torque.iter_mut().for_each(|v| *v = 0.0);
    Ok((particles, boundary))
}

/// Impose the streaming profile v = gamma_dot (y - y_lo) e_x (SPEC section 3).
pub fn impose_profile(p: &mut Particles, shear_rate: f64) {
    for k in 0..p.len() {
        p.vx[k] = shear_rate * p.y[k];
        p.vy[k] = 0.0;
        p.omega[k] = 0.0;
    }
}
