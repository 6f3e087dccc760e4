//! Particle state as a structure of arrays, laid out for the vectorised force loop.
//!
//! Index order may differ from identity: `id` is the stable name of a particle (contact
//! history and all output are keyed by it). Masses are 1 and I = m d^2 / 8 (SPEC section 1)
//! unless a scene says otherwise; the engine only ever uses the stored inverses.

/// What the integrator does with a particle.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum Role {
    /// Free: velocity Verlet in translation and rotation.
    Bulk = 0,
    /// Part of the rigid bottom wall: never moves.
    WallFixed = 1,
    /// Part of the rigid top wall: moves in x with the wall's velocity, no spin.
    WallMoving = 2,
}

#[derive(Clone, Debug, Default)]
pub struct Particles {
    pub id: Vec<u32>,
    pub x: Vec<f64>,
    pub y: Vec<f64>,
    pub vx: Vec<f64>,
    pub vy: Vec<f64>,
    pub omega: Vec<f64>,
    pub radius: Vec<f64>,
    pub mass: Vec<f64>,
    /// I / (m r^2): 1/2 for a uniform disk (LAMMPS `nve/sphere disc`).
    pub inertia_factor: Vec<f64>,
    pub fx: Vec<f64>,
    pub fy: Vec<f64>,
    pub torque: Vec<f64>,
    pub role: Vec<Role>,
}

impl Particles {
    /// Uniform disks of mass 1 with the given diameters, at rest.
    pub fn from_positions(x: Vec<f64>, y: Vec<f64>, diameter: &[f64]) -> Self {
        let n = x.len();
        assert_eq!(y.len(), n);
        assert_eq!(diameter.len(), n);
        Particles {
            id: (0..n as u32).collect(),
            x,
            y,
            vx: vec![0.0; n],
            vy: vec![0.0; n],
            omega: vec![0.0; n],
            radius: diameter.iter().map(|d| 0.5 * d).collect(),
            mass: vec![1.0; n],
            inertia_factor: vec![0.5; n],
            fx: vec![0.0; n],
            fy: vec![0.0; n],
            torque: vec![0.0; n],
            role: vec![Role::Bulk; n],
        }
    }

    pub fn len(&self) -> usize {
        self.x.len()
    }

    pub fn is_empty(&self) -> bool {
        self.x.is_empty()
    }

    pub fn diameter(&self, i: usize) -> f64 {
        2.0 * self.radius[i]
    }

    pub fn inertia(&self, i: usize) -> f64 {
        self.inertia_factor[i] * self.mass[i] * self.radius[i] * self.radius[i]
    }

    pub fn max_radius(&self) -> f64 {
        self.radius.iter().cloned().fold(0.0, f64::max)
    }

    /// Sum of disk areas, pi sum r^2.
    pub fn disk_area(&self) -> f64 {
        self.radius.iter().map(|r| std::f64::consts::PI * r * r).sum()
    }

    /// Index of each id (ids are 0..n, a permutation).
    pub fn index_of_id(&self) -> Vec<usize> {
        let mut idx = vec![usize::MAX; self.len()];
        for (i, &id) in self.id.iter().enumerate() {
            idx[id as usize] = i;
        }
        idx
    }

    /// Reorder all arrays by `order` (new index k holds old particle `order[k]`).
    pub fn permute(&mut self, order: &[usize]) {
        fn apply<T: Copy>(v: &mut Vec<T>, order: &[usize]) {
            let old = std::mem::take(v);
            *v = order.iter().map(|&k| old[k]).collect();
        }
        apply(&mut self.id, order);
        apply(&mut self.x, order);
        apply(&mut self.y, order);
        apply(&mut self.vx, order);
        apply(&mut self.vy, order);
        apply(&mut self.omega, order);
        apply(&mut self.radius, order);
        apply(&mut self.mass, order);
        apply(&mut self.inertia_factor, order);
        apply(&mut self.fx, order);
        apply(&mut self.fy, order);
        apply(&mut self.torque, order);
        apply(&mut self.role, order);
    }
}
