//! Rough walls for stress-controlled shear (SPEC sections 4 and 7): the geometry, the
//! equation of motion of the top wall, and read-only measurements in the bulk between the
//! walls. The protocol around it (start state, time series, tau_jam, sweeps) lives in
//! [`crate::protocol::stress`].
//!
//! Choices (each is a documented default, not physics from the paper):
//! - **Layer thickness.** From a Lees-Edwards packing of N disks at packing fraction phi in an
//!   L x L box (phi counts all N disks over L^2, SPEC 7) the disks with centre y < t become the
//!   bottom wall and those with y >= L - t the top wall, t = `thickness` d_max with the default
//!   [`DEFAULT_WALL_THICKNESS`] = 1.5: a layer one and a half of the largest diameters deep is
//!   about two disks thick, so a bulk disk rarely fits through at phi ~ 0.8 (a
//!   bulk disk that still gets behind a wall stops the point, which the sweep records as
//!   failed, [`WallSystem::check_contained`]; at the highest stresses thicker layers hold),
//!   while keeping most of the disks in the bulk. The box becomes periodic in x only
//!   (`periodic_y = false`); contacts that went across y = 0 / L are dropped.
//! - **Gap.** The gap h runs between the walls' mean centre lines, y_t - y_b (SPEC 7); the
//!   shear rate is gamma_dot = V / h with V the top wall's velocity, bottom wall at rest.
//! - **Wall mass.** The top wall is one rigid body of mass M = sum of its disks' masses
//!   (SPEC 7; M ~ 1.5 L phi / <pi d^2/4> ~ 2.6 L for the paper's mixture), moving in x only.
//!   Its disks do not spin and keep their relative positions; y is fixed (constant gap, constant
//!   phi). A lighter wall would make the driven body stiffer than the packing it shears; a
//!   heavier one would add inertia that the paper's setup does not have.
//! - **Equation of motion.** M dV/dt = sigma L_x + F_bulk,x, F_bulk,x the x force of all disks
//!   that are not part of the top wall on its disks (its internal contacts cancel and are left
//!   out exactly). Integrated in the same velocity-Verlet order as the disks (LAMMPS
//!   nve/sphere): half kick V += dt/2 (F/M), drift every top-wall disk by V dt (their v_x is set
//!   to V, so contacts see the wall's half-step velocity as they see the disks'), forces,
//!   half kick. With no bulk contact this is exact: V = V0 + sigma L_x t / M.
//!
//! [`WallSystem::step`] is this step the straightforward way (serial passes over all pairs);
//! [`WallSystem::run`] takes many steps in the engine's parallel regions ([`crate::team`]),
//! bit for bit the same on any number of threads: there the wall's disks drift at V with zero
//! kick factors, and F_bulk,x is the sum of the slots that the pair pass fills for the pairs
//! joining the top wall to the rest ([`CrossPairs`]), in list order as in [`top_wall_force`].
//! In both, the box offset (which no pair sees without images across y) follows the wall,
//! dx L_y / h per step ([`TopWall::follow`]), so the list is rebuilt when the disks have moved
//! enough relative to the wall's shear, not when the wall has carried them along.
//!
//! Measurements ([`bulk_sample`]) are slab averages over the bulk between the innermost wall
//! centres (planes through a wall layer would cut its rigid-body constraint forces): a contact's virial r_ij F_ij
//! is shared among the slabs its branch vector crosses, in proportion to the length inside
//! each (the Irving-Kirkwood / method-of-planes average), and the kinetic part uses
//! velocities relative to the slab's mean v_x. The shear stress is sigma = -P_yx: the x force
//! per length that the material below a horizontal plane exerts on the material above, i.e.
//! the x-momentum flux in y. That is the component the wall's momentum balance fixes; -P_xy
//! differs from it by the torques the walls absorb (wall disks do not spin) and is recorded
//! alongside.

use crate::boundary::LeesEdwards;
use crate::integrator;
use crate::simulation::Simulation;
use crate::state::{Particles, Role};
use crate::{Error, Result};

/// Default wall layer thickness in units of the largest diameter (see the module header).
pub const DEFAULT_WALL_THICKNESS: f64 = 1.5;

/// Where the walls are and what they weigh.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct WallGeometry {
    pub lx: f64,
    /// Mean centre line of the bottom wall's disks.
    pub y_bottom: f64,
    /// Mean centre line of the top wall's disks.
    pub y_top: f64,
    /// h = y_top - y_bottom.
    pub gap: f64,
    /// Lowest bottom-wall centre and highest top-wall centre: a bulk disk beyond them escaped.
    pub y_min: f64,
    pub y_max: f64,
    /// Highest bottom-wall centre and lowest top-wall centre: the measuring region between
    /// them is crossed by no bond internal to a wall (see [`bulk_sample`]).
    pub y_inner_bottom: f64,
    pub y_inner_top: f64,
    pub n_bottom: usize,
    pub n_top: usize,
    pub n_bulk: usize,
    /// Mass of the top wall, the sum of its disks' masses.
    pub top_mass: f64,
}

impl WallGeometry {
    /// Geometry of particles whose roles are already set.
    pub fn of(p: &Particles, lx: f64) -> Result<Self> {
        let (mut sb, mut nb, mut st, mut nt, mut m) = (0.0, 0usize, 0.0, 0usize, 0.0);
        let (mut y_min, mut y_max) = (f64::INFINITY, f64::NEG_INFINITY);
        let (mut y_ib, mut y_it) = (f64::NEG_INFINITY, f64::INFINITY);
        for k in 0..p.len() {
            match p.role[k] {
                Role::WallFixed => {
                    sb += p.y[k];
                    nb += 1;
                    y_min = y_min.min(p.y[k]);
                    y_ib = y_ib.max(p.y[k]);
                }
                Role::WallMoving => {
                    st += p.y[k];
                    nt += 1;
                    m += p.mass[k];
                    y_max = y_max.max(p.y[k]);
                    y_it = y_it.min(p.y[k]);
                }
                Role::Bulk => {}
            }
        }
        if nb == 0 || nt == 0 {
            return Err(Error::invalid(
                "walls",
                format!("{nb} bottom, {nt} top disks"),
                "each wall needs at least one disk",
            ));
        }
        let (y_bottom, y_top) = (sb / nb as f64, st / nt as f64);
        if y_it <= y_ib {
            return Err(Error::invalid(
                "gap",
                y_it - y_ib,
                "the lowest top-wall disk must lie above the highest bottom-wall disk",
            ));
        }
        Ok(WallGeometry {
            lx,
            y_bottom,
            y_top,
            gap: y_top - y_bottom,
            y_min,
            y_max,
            y_inner_bottom: y_ib,
            y_inner_top: y_it,
            n_bottom: nb,
            n_top: nt,
            n_bulk: p.len() - nb - nt,
            top_mass: m,
        })
    }
}

/// A packing between a resting bottom wall and a top wall driven by the stress sigma.
#[derive(Clone, Debug)]
pub struct WallSystem {
    pub sim: Simulation,
    pub geometry: WallGeometry,
    /// Imposed shear stress; the driving force is sigma L_x e_x.
    pub sigma: f64,
    /// Velocity V of the top wall (x).
    pub velocity: f64,
    /// Distance the top wall has moved since the start.
    pub displacement: f64,
    /// x force on the top wall from everything else, at the last force evaluation.
    pub wall_force: f64,
}

impl WallSystem {
    /// Walls from particles whose roles are set, in a box [0, lx) x [0, ly) periodic in x only.
    /// The top wall starts with velocity `top_velocity`, the bottom wall at rest; bulk
    /// velocities are taken as given.
    // the geometry of the walls and the law, each a plain number
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        mut particles: Particles,
        lx: f64,
        ly: f64,
        law: crate::contact::ContactLaw,
        dt: f64,
        skin: f64,
        sigma: f64,
        top_velocity: f64,
    ) -> Result<Self> {
        if !(sigma.is_finite() && sigma >= 0.0) {
            return Err(Error::invalid("sigma", sigma, "the imposed shear stress must be finite and >= 0"));
        }
        let geometry = WallGeometry::of(&particles, lx)?;
        set_wall_velocities(&mut particles, top_velocity);
        let mut boundary = LeesEdwards::new(lx, ly, 0.0);
        boundary.periodic_y = false;
        let sim = Simulation::new(particles, boundary, law, dt, skin)?;
        Ok(Self::assemble(sim, geometry, sigma, top_velocity))
    }

    /// The wall system around a simulation whose forces are evaluated: the top wall moving at
    /// `top_velocity`, not yet displaced, with the bulk's force on it measured.
    fn assemble(sim: Simulation, geometry: WallGeometry, sigma: f64, top_velocity: f64) -> Self {
        let wall_force = top_wall_force(&sim);
        WallSystem {
            sim,
            geometry,
            sigma,
            velocity: top_velocity,
            displacement: 0.0,
            wall_force,
        }
    }

    /// Freeze walls into a Lees-Edwards-sheared packing (see the module header): disks with
    /// y < t are the bottom wall, y >= L - t the top wall, t = `thickness` d_max. Velocities
    /// go to the frame of the bottom wall (v_x -= gamma_dot y_b); the top wall takes the
    /// streaming velocity at its centre line, gamma_dot h, so the flow profile carries over.
    /// Contact springs of pairs that stay neighbours are kept.
    pub fn from_sheared(mut sim: Simulation, thickness: f64, sigma: f64) -> Result<Self> {
        if !(sigma.is_finite() && sigma >= 0.0) {
            return Err(Error::invalid("sigma", sigma, "the imposed shear stress must be finite and >= 0"));
        }
        let rate = sim.boundary.shear_rate;
        let ly = sim.boundary.ly;
        {
            let b = sim.boundary.clone();
            let p = &mut sim.particles;
            b.wrap_all(&mut p.x, &mut p.y, &mut p.vx);
        }
        let t = thickness * 2.0 * sim.particles.max_radius();
        {
            let p = &mut sim.particles;
            for k in 0..p.len() {
                p.role[k] = if p.y[k] < t {
                    Role::WallFixed
                } else if p.y[k] >= ly - t {
                    Role::WallMoving
                } else {
                    Role::Bulk
                };
            }
        }
        let geometry = WallGeometry::of(&sim.particles, sim.boundary.lx)?;
        let top_velocity = rate * geometry.gap;
        {
            let p = &mut sim.particles;
            for k in 0..p.len() {
                if p.role[k] == Role::Bulk {
                    p.vx[k] -= rate * geometry.y_bottom;
                }
            }
            set_wall_velocities(p, top_velocity);
        }
        sim.boundary.periodic_y = false;
        sim.boundary.shear_rate = 0.0;
        sim.boundary.offset = 0.0;
        // image codes across y are no longer valid: rebuild now (springs carry over by id)
        sim.list.rebuild(&mut sim.particles, &mut sim.boundary);
        sim.compute_forces(false);
        Ok(Self::assemble(sim, geometry, sigma, top_velocity))
    }

    /// gamma_dot = V / h.
    pub fn shear_rate(&self) -> f64 {
        self.velocity / self.geometry.gap
    }

    /// The top wall's equation of motion with the current velocity, displacement and force.
    pub fn top_wall(&self) -> TopWall {
        TopWall {
            drive: self.sigma * self.geometry.lx,
            inv_mass: 1.0 / self.geometry.top_mass,
            velocity: self.velocity,
            displacement: self.displacement,
            wall_force: self.wall_force,
            offset_per_distance: self.sim.boundary.ly / self.geometry.gap,
        }
    }

    /// Keep the state of the wall's equation of motion after steps ([`WallSystem::top_wall`]).
    fn store_top_wall(&mut self, wall: &TopWall) {
        (self.velocity, self.displacement, self.wall_force) = (wall.velocity, wall.displacement, wall.wall_force);
    }

    /// `steps` velocity-Verlet steps of disks and top wall in the engine's parallel regions
    /// ([`Simulation::run_with_wall`]): [`WallSystem::step`] `steps` times, bit for bit, on any
    /// number of threads. After each step, `[V, displacement]` is appended to `trace`.
    pub fn run(&mut self, steps: u64, trace: &mut Vec<[f64; 2]>) -> Result<()> {
        let mut wall = self.top_wall();
        let result = self.sim.run_with_wall(steps, &mut wall, trace);
        self.store_top_wall(&wall);
        result
    }

    /// One velocity-Verlet step of disks and top wall (see the module header), the
    /// straightforward way (serial passes over all pairs): what [`WallSystem::run`] must equal.
    pub fn step(&mut self) -> Result<()> {
        let dt = self.sim.dt;
        let mut wall = self.top_wall();
        integrator::first_half(&mut self.sim.particles, dt);
        wall.half_kick(dt);
        let dx = wall.drift(dt);
        {
            let p = &mut self.sim.particles;
            for k in 0..p.len() {
                if p.role[k] == Role::WallMoving {
                    p.x[k] += dx;
                    p.vx[k] = wall.velocity;
                }
            }
        }
        self.sim.boundary.advance(dt);
        wall.follow(&mut self.sim.boundary, dx);
        self.sim.refresh_list();
        self.sim.compute_forces(true);
        wall.wall_force = top_wall_force(&self.sim);
        integrator::second_half(&mut self.sim.particles, dt);
        wall.half_kick(dt);
        set_wall_velocities(&mut self.sim.particles, wall.velocity);
        self.store_top_wall(&wall);
        self.sim.step += 1;
        self.sim.time += dt;
        self.sim.check_finite()
    }

    /// An error if a bulk disk got behind a wall (through a hole in the layer).
    pub fn check_contained(&self) -> Result<()> {
        let p = &self.sim.particles;
        let g = &self.geometry;
        for k in 0..p.len() {
            if p.role[k] == Role::Bulk && (p.y[k] < g.y_min || p.y[k] > g.y_max) {
                return Err(Error::Other(format!(
                    "bulk disk id {} at y = {:.3} escaped behind a wall (walls span y in [{:.3}, {:.3}]) at step {}: use thicker wall layers (stress.wall_thickness)",
                    p.id[k], p.y[k], g.y_min, g.y_max, self.sim.step
                )));
            }
        }
        Ok(())
    }
}

/// Bottom wall at rest, top wall at velocity v (x), no spin.
fn set_wall_velocities(p: &mut Particles, v: f64) {
    for k in 0..p.len() {
        match p.role[k] {
            Role::WallFixed => {
                p.vx[k] = 0.0;
                p.vy[k] = 0.0;
                p.omega[k] = 0.0;
            }
            Role::WallMoving => {
                p.vx[k] = v;
                p.vy[k] = 0.0;
                p.omega[k] = 0.0;
            }
            Role::Bulk => {}
        }
    }
}

/// The top wall as a rigid body driven by sigma L_x (the module header's equation of motion):
/// the arithmetic that [`WallSystem::step`] and the engine's regions ([`crate::team`]) share.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TopWall {
    /// sigma L_x.
    pub drive: f64,
    /// 1 / M.
    pub inv_mass: f64,
    /// V: at a step's end, or (between a step's opening and its forces) at the half step.
    pub velocity: f64,
    /// Distance moved since the start.
    pub displacement: f64,
    /// F_bulk,x at the last force evaluation ([`top_wall_force`]).
    pub wall_force: f64,
    /// L_y / h: how far the box offset moves per distance the wall moves ([`TopWall::follow`]).
    pub offset_per_distance: f64,
}

impl TopWall {
    /// V += dt/2 (sigma L_x + F_bulk,x) / M.
    #[inline]
    pub fn half_kick(&mut self, dt: f64) {
        self.velocity += 0.5 * dt * (self.drive + self.wall_force) * self.inv_mass;
    }

    /// The drift of the wall's disks, dx = V dt (added to the displacement).
    #[inline]
    pub fn drift(&mut self, dt: f64) -> f64 {
        let dx = dt * self.velocity;
        self.displacement += dx;
        dx
    }

    /// Move the box offset with the wall's drift dx, by dx L_y / h. Without images across y
    /// the offset changes no pair's geometry; what it does is give the displacement criteria
    /// of the list and the contact candidates ([`crate::neighbours`]) the wall's strain since
    /// their reference, dgamma = dD / h, so that they measure each disk's motion from the
    /// wall's affine shear, as under Lees-Edwards: the bound holds for any dgamma, and this
    /// one leaves the wall disks and a linear flow profile (almost) at rest.
    #[inline]
    pub fn follow(&self, b: &mut LeesEdwards, dx: f64) {
        b.offset += dx * self.offset_per_distance;
    }
}

/// The listed pairs that join a top-wall disk to a disk that is not one, numbered in list
/// order: each such pair's slot, into which the pair pass writes its x force (on i)
/// ([`crate::forces::WallTap`]); [`CrossPairs::wall_force`] sums them in that order, as
/// [`top_wall_force`] does.
#[derive(Debug, Default)]
pub struct CrossPairs {
    /// Per listed pair: its slot, or [`crate::forces::NOT_CROSSING`].
    pub slot_of: Vec<u32>,
    /// Per slot: its pair's index in the list, and whether i is the wall disk (+F) or j (-F).
    pub pair: Vec<u32>,
    pub wall_is_i: Vec<bool>,
    pub slots: Vec<crate::forces::SharedF64>,
}

impl CrossPairs {
    pub fn of(list: &crate::neighbours::PairList, role: &[Role]) -> Self {
        let mut c = CrossPairs::default();
        for k in 0..list.len() {
            let (ti, tj) = (role[list.i[k] as usize] == Role::WallMoving, role[list.j[k] as usize] == Role::WallMoving);
            if ti != tj {
                c.slot_of.push(c.pair.len() as u32);
                c.pair.push(k as u32);
                c.wall_is_i.push(ti);
            } else {
                c.slot_of.push(crate::forces::NOT_CROSSING);
            }
        }
        c.slots.resize_with(c.pair.len(), Default::default);
        c
    }

    /// The slots of the pairs `pairs` (a range of list indices).
    pub fn slots_of(&self, pairs: std::ops::Range<usize>) -> std::ops::Range<usize> {
        let at = |k: usize| self.pair.partition_point(|&p| (p as usize) < k);
        at(pairs.start)..at(pairs.end)
    }

    /// F_bulk,x from the slots: the pairs in list order, as [`top_wall_force`] (a pair that
    /// does not touch holds +0, which leaves the sum as it is: it never is -0).
    pub fn wall_force(&self) -> f64 {
        let mut f = 0.0;
        for (s, &wall_is_i) in self.slots.iter().zip(&self.wall_is_i) {
            if wall_is_i {
                f += s.get();
            } else {
                f -= s.get();
            }
        }
        f
    }
}

/// x force on the top wall from the disks that are not part of it (internal pairs excluded,
/// so they cancel exactly rather than to round-off).
pub fn top_wall_force(sim: &Simulation) -> f64 {
    let p = &sim.particles;
    let mut f = 0.0;
    for (k, o) in sim.pair_forces.iter().enumerate() {
        if !o.touching {
            continue;
        }
        let (i, j) = (sim.list.i[k] as usize, sim.list.j[k] as usize);
        let (ti, tj) = (p.role[i] == Role::WallMoving, p.role[j] == Role::WallMoving);
        if ti && !tj {
            f += o.fx;
        } else if tj && !ti {
            f -= o.fx;
        }
    }
    f
}

/// One instantaneous measurement in the bulk between the walls (see [`bulk_sample`]).
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize)]
pub struct BulkSample {
    /// sigma = -P_yx averaged over the measuring region (the x-momentum flux across
    /// horizontal planes).
    pub sigma: f64,
    /// -P_xy over the gap (differs from `sigma` by the torques the walls absorb).
    pub sigma_xy: f64,
    /// p = (P_xx + P_yy) / 2 over the gap.
    pub pressure: f64,
    /// Contacts per bulk disk (contacts with walls included).
    pub z: f64,
    /// Translational kinetic temperature of the bulk, relative to the slab mean flow.
    pub temperature: f64,
    /// Per slab of the gap: -P_yx.
    pub sigma_profile: Vec<f64>,
    /// Per slab: mean v_x of the bulk disks whose centres lie in it (NaN if none).
    pub vx_profile: Vec<f64>,
}

/// Slab-averaged stress and flow profile over `bins` equal slabs of the measuring region
/// [highest bottom-wall centre, lowest top-wall centre] (see the module header for the
/// weighting). Only there is every horizontal plane crossed by physical contacts alone: a
/// plane through a rough wall layer also cuts the wall's rigid-body constraint forces, which
/// no contact carries (measured: averaging over [y_b, y_t] instead reads ~9 % low at N = 256).
/// Read-only.
pub fn bulk_sample(ws: &WallSystem, bins: usize) -> BulkSample {
    let bins = bins.max(1);
    let sim = &ws.sim;
    let p = &sim.particles;
    let g = &ws.geometry;
    let y0 = g.y_inner_bottom;
    let h = (g.y_inner_top - g.y_inner_bottom) / bins as f64;
    let bin_of = |y: f64| -> Option<usize> {
        let u = (y - y0) / h;
        if u >= 0.0 && u < bins as f64 {
            Some(u as usize)
        } else {
            None
        }
    };
    // flow profile first: the kinetic stress uses velocities relative to it
    let (mut sum_vx, mut count) = (vec![0.0; bins], vec![0usize; bins]);
    for k in 0..p.len() {
        if p.role[k] != Role::Bulk {
            continue;
        }
        if let Some(b) = bin_of(p.y[k]) {
            sum_vx[b] += p.vx[k];
            count[b] += 1;
        }
    }
    let vx_profile: Vec<f64> = sum_vx
        .iter()
        .zip(&count)
        .map(|(s, &c)| if c > 0 { s / c as f64 } else { f64::NAN })
        .collect();
    // per slab: xx, xy, yx, yy
    let mut t = vec![[0.0f64; 4]; bins];
    let (mut kin_sum, mut n_bulk) = (0.0, 0usize);
    for k in 0..p.len() {
        if p.role[k] != Role::Bulk {
            continue;
        }
        n_bulk += 1;
        if let Some(b) = bin_of(p.y[k]) {
            let vx = p.vx[k] - vx_profile[b];
            let vy = p.vy[k];
            let m = p.mass[k];
            t[b][0] += m * vx * vx;
            t[b][1] += m * vx * vy;
            t[b][2] += m * vx * vy;
            t[b][3] += m * vy * vy;
            kin_sum += m * (vx * vx + vy * vy);
        }
    }
    let mut contacts_of_bulk = 0usize;
    crate::measure::for_each_contact(sim, |c| {
        let (ri, rj) = (p.role[c.i], p.role[c.j]);
        contacts_of_bulk += (ri == Role::Bulk) as usize + (rj == Role::Bulk) as usize;
        if ri == rj && ri != Role::Bulk {
            return; // internal to a rigid wall
        }
        let v = [c.dx * c.fx, c.dx * c.fy, c.dy * c.fx, c.dy * c.fy];
        let yi = p.y[c.i];
        let yj = yi - c.dy;
        let (lo, hi) = (yi.min(yj), yi.max(yj));
        if hi - lo < 1e-12 {
            if let Some(b) = bin_of(yi) {
                for a in 0..4 {
                    t[b][a] += v[a];
                }
            }
            return;
        }
        let first = (((lo - y0) / h).floor().max(0.0)) as usize;
        let last = (((hi - y0) / h).floor().min(bins as f64 - 1.0)).max(-1.0);
        if last < 0.0 {
            return;
        }
        // b is the bin's number in its edges as much as an index
        #[allow(clippy::needless_range_loop)]
        for b in first..=(last as usize) {
            let (s0, s1) = (y0 + b as f64 * h, y0 + (b + 1) as f64 * h);
            let len = hi.min(s1) - lo.max(s0);
            if len > 0.0 {
                let w = len / (hi - lo);
                for a in 0..4 {
                    t[b][a] += w * v[a];
                }
            }
        }
    });
    let area = g.lx * h;
    let sigma_profile: Vec<f64> = t.iter().map(|s| -s[2] / area).collect();
    let mean = |f: &dyn Fn(&[f64; 4]) -> f64| t.iter().map(f).sum::<f64>() / (bins as f64 * area);
    BulkSample {
        sigma: -mean(&|s| s[2]),
        sigma_xy: -mean(&|s| s[1]),
        pressure: 0.5 * (mean(&|s| s[0]) + mean(&|s| s[3])),
        z: contacts_of_bulk as f64 / n_bulk.max(1) as f64,
        temperature: kin_sum / (2.0 * n_bulk.max(1) as f64),
        sigma_profile,
        vx_profile,
    }
}
