//! Measurements: read-only functions of a [`Simulation`]'s state after a force evaluation.
//! Nothing here mutates the state.
//!
//! Conventions (SPEC sections 3 and 7): P_ab = (1/A) [sum_i m v'_ia v'_ib + sum_pairs
//! r_ij,a F_ij,b] with v' the velocity minus the streaming profile gamma_dot (y - y_lo) e_x and
//! r_ij = r_i - r_j, F_ij the force on i; sigma = -P_xy; p = (P_xx + P_yy)/2; z = 2 N_c / N;
//! the kinetic temperature is translational, T = sum m |v'|^2 / (2 N).

use crate::simulation::Simulation;
use crate::state::Role;

/// Components of a 2D stress tensor.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize)]
pub struct Tensor2 {
    pub xx: f64,
    pub xy: f64,
    pub yx: f64,
    pub yy: f64,
}

impl Tensor2 {
    fn add(&self, o: &Tensor2) -> Tensor2 {
        Tensor2 {
            xx: self.xx + o.xx,
            xy: self.xy + o.xy,
            yx: self.yx + o.yx,
            yy: self.yy + o.yy,
        }
    }
}

/// Kinetic and contact parts of the pressure tensor, per unit area.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize)]
pub struct Stress {
    pub kinetic: Tensor2,
    pub contact: Tensor2,
}

impl Stress {
    pub fn total(&self) -> Tensor2 {
        self.kinetic.add(&self.contact)
    }
    /// Shear stress sigma = -P_xy.
    pub fn shear(&self) -> f64 {
        -self.total().xy
    }
    /// Pressure p = (P_xx + P_yy) / 2.
    pub fn pressure(&self) -> f64 {
        let t = self.total();
        0.5 * (t.xx + t.yy)
    }
}

/// Pressure tensor over the whole box (bulk particles' kinetic part, all contacts).
pub fn stress(sim: &Simulation) -> Stress {
    let p = &sim.particles;
    let b = &sim.boundary;
    let area = b.lx * b.ly;
    let mut kin = Tensor2::default();
    for k in 0..p.len() {
        if p.role[k] != Role::Bulk {
            continue;
        }
        let vx = p.vx[k] - b.streaming_vx(p.y[k]);
        let vy = p.vy[k];
        kin.xx += p.mass[k] * vx * vx;
        kin.xy += p.mass[k] * vx * vy;
        kin.yy += p.mass[k] * vy * vy;
    }
    kin.yx = kin.xy;
    // every listed pair, without a branch on touching (a branch per pair was mispredicted
    // for about one in three and cost half the sample): one that does not touch has zero
    // force and adds +-0, which leaves every sum as it was, so this is the sum over the
    // contacts in pair order ([`for_each_contact`]) bit for bit; the images as the list stores
    // them, f64 (converting them to an Image and back was 60 % of the sample: 118 -> 45 us on
    // the race's scene)
    let mut con = Tensor2::default();
    let list = &sim.list;
    let pairs = list.i.iter().zip(&list.j).zip(list.image_x.iter().zip(&list.image_y));
    for (o, ((&i, &j), (&nx, &ny))) in sim.pair_forces.iter().zip(pairs) {
        let (i, j) = (i as usize, j as usize);
        let (sx, sy) = b.shift_of(nx, ny);
        let (dx, dy) = (p.x[i] - p.x[j] - sx, p.y[i] - p.y[j] - sy);
        con.xx += dx * o.fx;
        con.xy += dx * o.fy;
        con.yx += dy * o.fx;
        con.yy += dy * o.fy;
    }
    let scale = |t: Tensor2| Tensor2 {
        xx: t.xx / area,
        xy: t.xy / area,
        yx: t.yx / area,
        yy: t.yy / area,
    };
    Stress {
        kinetic: scale(kin),
        contact: scale(con),
    }
}

/// One touching pair as seen by measurements.
#[derive(Clone, Copy, Debug)]
pub struct Contact {
    /// Index of the pair in the pair list (its spring is `sim.list.spring[pair]`).
    pub pair: usize,
    pub i: usize,
    pub j: usize,
    pub dx: f64,
    pub dy: f64,
    pub fx: f64,
    pub fy: f64,
    pub sliding: bool,
}

/// Visit every touching pair of the last force evaluation.
pub fn for_each_contact(sim: &Simulation, mut f: impl FnMut(&Contact)) {
    let p = &sim.particles;
    let b = &sim.boundary;
    let list = &sim.list;
    for (k, o) in sim.pair_forces.iter().enumerate() {
        if !o.touching {
            continue;
        }
        let (i, j) = (list.i[k] as usize, list.j[k] as usize);
        let (sx, sy) = b.shift_of(list.image_x[k], list.image_y[k]);
        f(&Contact {
            pair: k,
            i,
            j,
            dx: p.x[i] - p.x[j] - sx,
            dy: p.y[i] - p.y[j] - sy,
            fx: o.fx,
            fy: o.fy,
            sliding: o.sliding,
        });
    }
}

/// Contact statistics of the last force evaluation.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize)]
pub struct ContactStats {
    pub contacts: usize,
    pub sliding: usize,
    /// z = 2 N_c / N.
    pub z: f64,
    /// Mean contact number of the particles with >= 2 contacts (rattlers excluded).
    pub z_no_rattlers: f64,
    /// Fraction of contacts on which the Coulomb rescale acted this step.
    pub sliding_fraction: f64,
}

pub fn contacts(sim: &Simulation) -> ContactStats {
    let n = sim.particles.len();
    let mut per_particle = vec![0u32; n];
    let (mut nc, mut ns) = (0usize, 0usize);
    // the touching pairs of [`for_each_contact`], counted without a branch on touching (one
    // pair in three does not touch, and the branch was mispredicted)
    let list = &sim.list;
    for (k, o) in sim.pair_forces.iter().enumerate() {
        let touching = o.touching as usize;
        nc += touching;
        ns += touching & o.sliding as usize;
        per_particle[list.i[k] as usize] += touching as u32;
        per_particle[list.j[k] as usize] += touching as u32;
    }
    let (sum_nr, count_nr) = per_particle
        .iter()
        .filter(|&&c| c >= 2)
        .fold((0u64, 0u64), |(s, m), &c| (s + c as u64, m + 1));
    ContactStats {
        contacts: nc,
        sliding: ns,
        z: 2.0 * nc as f64 / n.max(1) as f64,
        z_no_rattlers: if count_nr > 0 { sum_nr as f64 / count_nr as f64 } else { 0.0 },
        sliding_fraction: if nc > 0 { ns as f64 / nc as f64 } else { 0.0 },
    }
}

/// Kinetic energies of the bulk particles.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize)]
pub struct Energies {
    /// sum 1/2 m |v|^2 in the lab frame.
    pub translational_lab: f64,
    /// sum 1/2 m |v'|^2 with v' relative to the streaming profile.
    pub translational_peculiar: f64,
    /// sum 1/2 I omega^2.
    pub rotational: f64,
    /// Elastic energy stored in the contacts, sum 1/2 k_n delta^2 + 1/2 k_t |xi|^2.
    pub elastic: f64,
    /// Translational kinetic temperature T = sum m |v'|^2 / (2 N).
    pub temperature: f64,
}

pub fn energies(sim: &Simulation) -> Energies {
    let p = &sim.particles;
    let mut e = Energies::default();
    for k in 0..p.len() {
        if p.role[k] != Role::Bulk {
            continue;
        }
        let m = p.mass[k];
        e.translational_lab += 0.5 * m * (p.vx[k] * p.vx[k] + p.vy[k] * p.vy[k]);
        e.rotational += 0.5 * p.inertia(k) * p.omega[k] * p.omega[k];
    }
    for_each_contact(sim, |c| {
        let overlap = p.radius[c.i] + p.radius[c.j] - (c.dx * c.dx + c.dy * c.dy).sqrt();
        e.elastic += crate::contact::elastic_energy(&sim.law, overlap, sim.list.spring[c.pair]);
    });
    let n_bulk;
    (e.translational_peculiar, n_bulk) = peculiar_energy(sim);
    e.temperature = temperature_of(e.translational_peculiar, n_bulk);
    e
}

/// The translational kinetic temperature of the bulk particles, [`Energies::temperature`],
/// without the other sums of [`energies`] (the protocols sample only this, every few steps,
/// and the elastic energy's pass over the contacts was 0.4 of a sample).
pub fn temperature(sim: &Simulation) -> f64 {
    let (peculiar, n_bulk) = peculiar_energy(sim);
    temperature_of(peculiar, n_bulk)
}

/// sum 1/2 m |v'|^2 over the bulk particles, v' relative to the streaming profile, and their
/// count.
fn peculiar_energy(sim: &Simulation) -> (f64, usize) {
    let p = &sim.particles;
    let b = &sim.boundary;
    let (mut sum, mut n_bulk) = (0.0, 0usize);
    for k in 0..p.len() {
        if p.role[k] != Role::Bulk {
            continue;
        }
        n_bulk += 1;
        let vx = p.vx[k] - b.streaming_vx(p.y[k]);
        sum += 0.5 * p.mass[k] * (vx * vx + p.vy[k] * p.vy[k]);
    }
    (sum, n_bulk)
}

/// T = sum m |v'|^2 / (2 N) from sum 1/2 m |v'|^2 and N.
fn temperature_of(peculiar: f64, n_bulk: usize) -> f64 {
    2.0 * peculiar / (2.0 * n_bulk.max(1) as f64)
}

/// Total linear momentum and angular momentum about the origin, spins included (bulk only).
pub fn momenta(sim: &Simulation) -> ([f64; 2], f64) {
    let p = &sim.particles;
    let (mut px, mut py, mut l) = (0.0, 0.0, 0.0);
    for k in 0..p.len() {
        let m = p.mass[k];
        px += m * p.vx[k];
        py += m * p.vy[k];
        l += m * (p.x[k] * p.vy[k] - p.y[k] * p.vx[k]) + p.inertia(k) * p.omega[k];
    }
    ([px, py], l)
}

/// Mean v_x in `bins` slabs of y (the velocity profile), bulk particles only.
pub fn velocity_profile(sim: &Simulation, bins: usize) -> Vec<f64> {
    let p = &sim.particles;
    let ly = sim.boundary.ly;
    let mut sum = vec![0.0; bins];
    let mut count = vec![0usize; bins];
    for k in 0..p.len() {
        if p.role[k] != Role::Bulk {
            continue;
        }
        let y = p.y[k].rem_euclid(ly);
        let bin = ((y / ly * bins as f64) as usize).min(bins - 1);
        // the lab velocity of the wrapped image
        let vx = p.vx[k] - sim.boundary.shear_rate * (p.y[k] - y);
        sum[bin] += vx;
        count[bin] += 1;
    }
    sum.iter()
        .zip(&count)
        .map(|(s, &c)| if c > 0 { s / c as f64 } else { f64::NAN })
        .collect()
}
