//! The engine: particles, box, contact law and pair list advanced together one time step at a
//! time. A step is: half kick and drift ([`crate::integrator`]), advance the Lees-Edwards
//! offset, rebuild the pair list if the displacement criterion asks, compute forces
//! ([`crate::forces`]), half kick, check that the state is finite.

use crate::boundary::LeesEdwards;
use crate::contact::{ContactLaw, PairOutput};
use crate::forces::{self, Execution};
use crate::integrator;
use crate::team;
use crate::neighbours::PairList;
use crate::state::{Particles, Role};
use crate::walls::TopWall;
use crate::{Error, Result};

/// Default Verlet skin: chosen by measurement in `fricjam bench` (see README, "Time step and skin").
pub const DEFAULT_SKIN: f64 = 0.5;

#[derive(Clone, Debug)]
pub struct Simulation {
    pub particles: Particles,
    pub boundary: LeesEdwards,
    pub law: ContactLaw,
    pub dt: f64,
    pub step: u64,
    pub time: f64,
    pub list: PairList,
    /// Results of the last force evaluation, one per listed pair.
    pub pair_forces: Vec<PairOutput>,
    pub execution: Execution,
    /// Opt-in LAMMPS timing of the box tilt (default off): advance the Lees-Edwards offset
    /// after the force computation instead of before it, so that the forces of step n see the
    /// offset of step n-1, as LAMMPS `fix deform` (end_of_step) does (reference/SCENES.md 4).
    /// Only for exact trajectory cross-checks against LAMMPS (`fricjam validate`); the default
    /// uses the offset of the current positions.
    pub lammps_tilt_lag: bool,
    /// How the step runs where that changes no bit: the sweep and the prefetch.
    pub tuning: Tuning,
}

/// Settings of the step that change its speed and none of its bits (tests lower them to run
/// those paths on small systems).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Tuning {
    /// Systems of at least this many particles close their particles inside the pair pass
    /// ([`crate::team::beyond_cache_from`] by default, from the last-level cache).
    pub close_in_sweep_from: usize,
    /// Pairs of such a pair pass between two looks at which particles it has completed
    /// ([`crate::team::SWEEP_PAIRS`] by default).
    pub sweep_pairs: usize,
    /// Systems of at least this many particles prefetch their pairs' lines in the pair pass
    /// ([`crate::team::beyond_cache_from`] by default).
    pub prefetch_from: usize,
}

impl Default for Tuning {
    fn default() -> Self {
        let beyond_cache = crate::team::beyond_cache_from();
        Tuning { close_in_sweep_from: beyond_cache, sweep_pairs: crate::team::SWEEP_PAIRS, prefetch_from: beyond_cache }
    }
}

impl Simulation {
    /// Set up: wrap, build the list and evaluate the initial forces without advancing the
    /// tangential springs (as LAMMPS's setup).
    pub fn new(
        particles: Particles,
        boundary: LeesEdwards,
        law: ContactLaw,
        dt: f64,
        skin: f64,
    ) -> Result<Self> {
        Self::with_list(particles, boundary, law, dt, PairList::new(skin))
    }

    /// As [`Simulation::new`] with a configured (empty) pair list.
    pub fn with_list(
        particles: Particles,
        boundary: LeesEdwards,
        law: ContactLaw,
        dt: f64,
        list: PairList,
    ) -> Result<Self> {
        let skin = list.skin;
        law.validate()?;
        check_time_step(&law, &particles, dt)?;
        if !(skin > 0.0 && skin.is_finite()) {
            return Err(Error::invalid("skin", skin, "must be > 0"));
        }
        let min_side = boundary.lx.min(if boundary.periodic_y { boundary.ly } else { f64::INFINITY });
        if 2.0 * (2.0 * particles.max_radius() + skin) >= min_side {
            return Err(Error::invalid(
                "box",
                format!("{} x {}", boundary.lx, boundary.ly),
                "each periodic side must exceed twice the largest diameter plus the skin",
            ));
        }
        let mut sim = Simulation {
            particles,
            boundary,
            law,
            dt,
            step: 0,
            time: 0.0,
            list,
            pair_forces: Vec::new(),
            execution: Execution::Parallel,
            lammps_tilt_lag: false,
            tuning: Tuning::default(),
        };
        sim.list.rebuild(&mut sim.particles, &mut sim.boundary);
        sim.compute_forces(false);
        Ok(sim)
    }

    /// Whether this system's pair pass prefetches (at least [`Tuning::prefetch_from`]
    /// particles): the one rule the step and `fricjam bench` both read.
    pub fn prefetches(&self) -> bool {
        self.particles.len() >= self.tuning.prefetch_from
    }

    /// Whether this system closes its particles inside the pair pass (at least
    /// [`Tuning::close_in_sweep_from`] particles), read as [`Simulation::prefetches`].
    pub fn closes_in_sweep(&self) -> bool {
        self.particles.len() >= self.tuning.close_in_sweep_from
    }

    pub fn with_execution(mut self, exec: Execution) -> Self {
        self.execution = exec;
        self
    }

    /// Evaluate all forces at the current state; springs advance only if `advance_history`.
    pub fn compute_forces(&mut self, advance_history: bool) {
        forces::compute(&mut self.particles, &self.boundary, &mut self.list, &self.law, self.dt, advance_history, &mut self.pair_forces);
    }

    /// Rebuild the pair list now if the skin criterion asks for it.
    pub fn refresh_list(&mut self) {
        if self.list.needs_rebuild(&self.particles, &self.boundary) {
            self.list.rebuild(&mut self.particles, &mut self.boundary);
        }
    }

    /// One velocity-Verlet step (see [`Simulation::run`]).
    pub fn step(&mut self) -> Result<()> {
        self.run(1)
    }

    /// One step the straightforward way (separate serial passes, the reference force
    /// routine): what [`Simulation::step`] must equal bit for bit (tests/optimised.rs).
    pub fn step_reference(&mut self) -> Result<()> {
        integrator::first_half(&mut self.particles, self.dt);
        if !self.lammps_tilt_lag {
            self.boundary.advance(self.dt);
        }
        self.refresh_list();
        forces::compute_reference(
            &mut self.particles,
            &self.boundary,
            &mut self.list,
            &self.law,
            self.dt,
            true,
            &mut self.pair_forces,
        );
        if self.lammps_tilt_lag {
            self.boundary.advance(self.dt);
        }
        integrator::second_half(&mut self.particles, self.dt);
        self.step += 1;
        self.time += self.dt;
        self.check_finite()
    }

    /// `steps` velocity-Verlet steps, in parallel regions of [`crate::team`] on
    /// [`Execution::threads_for`] threads: the fused passes of [`Simulation::step_reference`],
    /// bit for bit. Call it with many steps at once where possible: a region starts its helper
    /// threads once (tens of microseconds) and then runs step after step with spin barriers.
    pub fn run(&mut self, steps: u64) -> Result<()> {
        self.run_driven(steps, None)
    }

    /// [`Simulation::run`] with a top wall driven by a stress ([`crate::walls`]): its disks
    /// (`Role::WallMoving`) move with it, and `[V, displacement]` is appended to `trace` after
    /// each step; [`crate::walls::WallSystem::step`] bit for bit.
    pub fn run_with_wall(&mut self, steps: u64, wall: &mut TopWall, trace: &mut Vec<[f64; 2]>) -> Result<()> {
        self.run_driven(steps, Some((wall, trace)))
    }

    fn run_driven(&mut self, steps: u64, mut wall: Option<(&mut TopWall, &mut Vec<[f64; 2]>)>) -> Result<()> {
        let threads = self.execution.threads_for(self.particles.len(), steps);
        let (mut left, mut mid) = (steps, false);
        while left > 0 {
            let region = team::run_region(self, left, threads, mid, wall.as_mut().map(|(w, t)| (&mut **w, &mut **t)));
            for _ in 0..region.steps {
                self.step += 1;
                self.time += self.dt;
            }
            left -= region.steps;
            self.boundary = region.boundary;
            match region.exit {
                team::Exit::Done => {}
                team::Exit::NonFinite => return self.check_finite(),
                team::Exit::Rebuild => {
                    // the region's box is the interrupted step's (advanced unless the tilt lags)
                    self.list.rebuild_on(&mut self.particles, &mut self.boundary, threads);
                    mid = true;
                }
            }
        }
        Ok(())
    }

    /// `steps` steps with `sample(self)` after every `every`-th, each stretch between samples
    /// one [`Simulation::run`] (so one parallel region, not one per step).
    pub fn run_sampled(&mut self, steps: u64, every: u64, mut sample: impl FnMut(&Simulation) -> Result<()>) -> Result<()> {
        let every = every.max(1);
        let mut done = 0;
        while done < steps {
            let chunk = (every - done % every).min(steps - done);
            self.run(chunk)?;
            done += chunk;
            if done % every == 0 {
                sample(self)?;
            }
        }
        Ok(())
    }

    /// Change the imposed strain rate, shifting bulk velocities to the new streaming profile
    /// (SPEC section 3): without the shift the boundary's velocity jump changes at once while
    /// the bulk keeps the old profile, a shock that drives soft disks through each other.
    pub fn set_shear_rate(&mut self, rate: f64, shift_velocities: bool) {
        let old = self.boundary.shear_rate;
        if shift_velocities {
            let p = &mut self.particles;
            for k in 0..p.len() {
                if p.role[k] == Role::Bulk {
                    p.vx[k] += (rate - old) * p.y[k];
                }
            }
        }
        self.boundary.shear_rate = rate;
    }

    /// The first particle with a non-finite position, velocity or spin, as an error.
    pub fn check_finite(&self) -> Result<()> {
        let p = &self.particles;
        let sum: f64 = p.vx.iter().chain(&p.vy).chain(&p.omega).map(|v| v * 0.0).sum();
        if sum == 0.0 {
            return Ok(());
        }
        for k in 0..p.len() {
            for (what, v) in [
                ("position", p.x[k] + p.y[k]),
                ("velocity", p.vx[k] + p.vy[k]),
                ("angular velocity", p.omega[k]),
                ("force", p.fx[k] + p.fy[k] + p.torque[k]),
            ] {
                if !v.is_finite() {
                    return Err(Error::NonFinite {
                        step: self.step,
                        particle: k,
                        id: p.id[k],
                        what,
                    });
                }
            }
        }
        Ok(())
    }

    /// Heap bytes held by the state, the pair list and the per-pair results (Vec capacities).
    pub fn heap_bytes(&self) -> usize {
        fn cap<T>(v: &Vec<T>) -> usize {
            v.capacity() * std::mem::size_of::<T>()
        }
        let p = &self.particles;
        let l = &self.list;
        cap(&p.id) + cap(&p.x) + cap(&p.y) + cap(&p.vx) + cap(&p.vy) + cap(&p.omega)
            + cap(&p.radius) + cap(&p.mass) + cap(&p.inertia_factor) + cap(&p.fx) + cap(&p.fy)
            + cap(&p.torque) + cap(&p.role)
            + l.heap_bytes()
            + cap(&self.pair_forces)
    }

    /// Spring of the pair with ids (a, b), oriented a-b (zero if not listed).
    pub fn spring_between(&self, a: u32, b: u32) -> [f64; 2] {
        let p = &self.particles;
        for k in 0..self.list.len() {
            let (ia, ib) = (p.id[self.list.i[k] as usize], p.id[self.list.j[k] as usize]);
            let s = self.list.spring[k];
            if ia == a && ib == b {
                return s;
            }
            if ia == b && ib == a {
                return [-s[0], -s[1]];
            }
        }
        [0.0, 0.0]
    }
}

/// Stability limits of the two-body normal and tangential (sticking) modes under the
/// velocity-Verlet scheme, for the lightest pair present (SPEC section 7).
pub fn time_step_limits(law: &ContactLaw, p: &Particles) -> (f64, f64) {
    let mut normal = f64::INFINITY;
    let mut tangential = f64::INFINITY;
    // the smallest and largest disks bound the effective masses (masses may differ)
    let mut kinds: Vec<(f64, f64, f64)> = (0..p.len())
        .map(|k| (p.mass[k], p.radius[k], p.inertia(k)))
        .collect();
    kinds.sort_by(|a, b| a.partial_cmp(b).unwrap_or(std::cmp::Ordering::Equal));
    kinds.dedup();
    if kinds.len() > 16 {
        // many distinct kinds: the extremes bound the effective masses
        let last = kinds[kinds.len() - 1];
        kinds = vec![kinds[0], last];
    }
    for a in &kinds {
        for b in &kinds {
            let inv_m = 1.0 / a.0 + 1.0 / b.0;
            let inv_mt = inv_m + a.1 * a.1 / a.2 + b.1 * b.1 / b.2;
            normal = normal.min(integrator::stability_limit(law.kn * inv_m, law.gamma_n * inv_m));
            if !law.is_frictionless() {
                tangential = tangential
                    .min(integrator::stability_limit(law.kt * inv_mt, law.gamma_t * inv_mt));
            }
        }
    }
    (normal, tangential)
}

/// dt must be below the two-body stability limit (the tangential one when friction is on).
pub fn check_time_step(law: &ContactLaw, p: &Particles, dt: f64) -> Result<()> {
    let (normal, tangential) = time_step_limits(law, p);
    let limit = normal.min(tangential);
    if !(dt > 0.0 && dt < limit) {
        return Err(Error::invalid(
            "dt",
            dt,
            format!(
                "must be in (0, {limit:.4}): the two-body stability limit of velocity Verlet for these k, gamma, m, I (normal {normal:.4}, tangential {tangential:.4})"
            ),
        ));
    }
    Ok(())
}
