//! Neighbour search: a cell list builds a Verlet (half) pair list with a skin; the pair list
//! also owns the contact history (one tangential spring per listed pair).
//!
//! A pair stores the image code of j fixed at the build (see [`crate::boundary`]), so the
//! displacement r_i - r_j - shift(image) stays continuous until the next build. The list is
//! rebuilt when 2 max|u| + |delta gamma| r_list > skin (SPEC section 7), u being each
//! particle's non-affine displacement since the build: the affine part of a pair's motion is
//! bounded by |delta gamma| r_list, the rest by the two particles' own excursions.
//!
//! Springs are keyed by particle ids, not indices or images, and are carried across builds;
//! a pair's spring is stored once, oriented i-j, so xi_ji = -xi_ij holds exactly.

use crate::boundary::{Image, LeesEdwards};
use crate::state::Particles;

/// The Verlet pair list with the per-pair contact history and the per-particle incidence.
#[derive(Clone, Debug, Default)]
pub struct PairList {
    pub i: Vec<u32>,
    pub j: Vec<u32>,
    /// j's image code as f64 (n_x, n_y), fixed between builds.
    pub image_x: Vec<f64>,
    pub image_y: Vec<f64>,
    /// Tangential spring xi of each pair, oriented i-j.
    pub spring: Vec<[f64; 2]>,
    /// Per particle, the pairs it belongs to: entries `(pair << 1) | (1 if it is j)`, in pair
    /// order, for particle k in `incidence[incidence_start[k]..incidence_start[k + 1]]`.
    pub incidence_start: Vec<u32>,
    pub incidence: Vec<u32>,
    /// The list covers pairs with |r_ij| < a_i + a_j + skin.
    pub skin: f64,
    /// Largest listed distance, 2 a_max + skin.
    pub r_list: f64,
    /// Positions and offset at the last build (for the displacement criterion).
    pub x0: Vec<f64>,
    pub y0: Vec<f64>,
    pub offset0: f64,
    pub builds: u64,
    /// Reorder particles by cell at each build, for memory locality in the force loop.
    pub sort_particles: bool,
    /// Scratch of the force pass (no allocation in the step loop).
    pub work: crate::forces::PairWork,
}

impl PairList {
    pub fn new(skin: f64) -> Self {
        PairList {
            skin,
            sort_particles: true,
            ..Default::default()
        }
    }

    pub fn len(&self) -> usize {
        self.i.len()
    }

    pub fn is_empty(&self) -> bool {
        self.i.is_empty()
    }

    /// Heap bytes of the list's arrays (Vec capacities).
    pub fn heap_bytes(&self) -> usize {
        fn cap<T>(v: &Vec<T>) -> usize {
            v.capacity() * std::mem::size_of::<T>()
        }
        cap(&self.i) + cap(&self.j) + cap(&self.image_x) + cap(&self.image_y) + cap(&self.spring)
            + cap(&self.incidence_start) + cap(&self.incidence) + cap(&self.x0) + cap(&self.y0)
            + self.work.heap_bytes()
    }

    #[inline]
    pub fn image(&self, k: usize) -> Image {
        Image {
            nx: self.image_x[k] as i32,
            ny: self.image_y[k] as i32,
        }
    }

    /// Does the displacement criterion ask for a rebuild?
    pub fn needs_rebuild(&self, p: &Particles, b: &LeesEdwards) -> bool {
        let Some((x0, y0, dgamma)) = self.displacement_reference(p.len(), b) else {
            return true;
        };
        let mut max_u2: f64 = 0.0;
        for k in 0..p.len() {
            let ux = p.x[k] - x0[k] - dgamma * y0[k];
            let uy = p.y[k] - y0[k];
            max_u2 = max_u2.max(ux * ux + uy * uy);
        }
        self.rebuild_due(max_u2, dgamma)
    }

    /// Positions at the last build and the strain since, dgamma = (offset - offset0) / L_y,
    /// at the box state `b`; None if the list was not built for `n` particles.
    pub fn displacement_reference(&self, n: usize, b: &LeesEdwards) -> Option<(&[f64], &[f64], f64)> {
        if self.x0.len() != n {
            return None;
        }
        Some((&self.x0, &self.y0, (b.offset - self.offset0) / b.ly))
    }

    /// The criterion 2 max|u| + |dgamma| r_list > skin from max |u|^2.
    pub fn rebuild_due(&self, max_u2: f64, dgamma: f64) -> bool {
        rebuild_due(max_u2, dgamma, self.r_list, self.skin)
    }

    /// Wrap particles into the box, then build the list and carry the springs over.
    pub fn rebuild(&mut self, p: &mut Particles, b: &mut LeesEdwards) {
        let old = self.springs_by_id(p);
        b.wrap_all(&mut p.x, &mut p.y, &mut p.vx);
        b.wrap_offset();
        self.r_list = 2.0 * p.max_radius() + self.skin;
        self.i.clear();
        self.j.clear();
        self.image_x.clear();
        self.image_y.clear();
        let ncx = (b.lx / self.r_list).floor() as usize;
        let ncy = (b.ly / self.r_list).floor() as usize;
        if ncx >= 3 && ncy >= 3 {
            if self.sort_particles {
                sort_by_cell(p, b, ncx, ncy);
            }
            self.build_cells(p, b, ncx, ncy);
        } else {
            self.build_brute_force(p, b);
        }
        self.spring = old.carry(&self.i, &self.j, &p.id);
        self.build_incidence(p.len());
        self.x0 = p.x.clone();
        self.y0 = p.y.clone();
        self.offset0 = b.offset;
        self.builds += 1;
    }

    /// The nonzero springs by particle id, to carry over a build.
    fn springs_by_id(&self, p: &Particles) -> SpringsById {
        SpringsById::new(&self.i, &self.j, &self.spring, &p.id)
    }

    fn push_if_near(&mut self, p: &Particles, b: &LeesEdwards, a: usize, c: usize) {
        let (dx, dy, im) = b.minimum_image(p.x[a] - p.x[c], p.y[a] - p.y[c]);
        self.push_if_within(p, a, c, dx, dy, im);
    }

    /// List the pair (a, c) with displacement (dx, dy) to c's image `im` if it is within the
    /// list cutoff (only one image can be: each periodic side exceeds twice the cutoff).
    #[inline]
    fn push_if_within(&mut self, p: &Particles, a: usize, c: usize, dx: f64, dy: f64, im: Image) {
        let cut = p.radius[a] + p.radius[c] + self.skin;
        if dx * dx + dy * dy < cut * cut {
            self.i.push(a as u32);
            self.j.push(c as u32);
            self.image_x.push(im.nx as f64);
            self.image_y.push(im.ny as f64);
        }
    }

    fn build_brute_force(&mut self, p: &Particles, b: &LeesEdwards) {
        for a in 0..p.len() {
            for c in a + 1..p.len() {
                self.push_if_near(p, b, a, c);
            }
        }
    }

    fn build_cells(&mut self, p: &Particles, b: &LeesEdwards, ncx: usize, ncy: usize) {
        let (wx, wy) = (b.lx / ncx as f64, b.ly / ncy as f64);
        let cell_x = |x: f64| ((x / wx).floor() as isize).rem_euclid(ncx as isize) as usize;
        let cell_y = |y: f64| ((y / wy).floor() as isize).clamp(0, ncy as isize - 1) as usize;
        // counting sort of particles into cells
        let mut start = vec![0u32; ncx * ncy + 1];
        let cell_of: Vec<usize> = (0..p.len())
            .map(|k| cell_y(p.y[k]) * ncx + cell_x(p.x[k]))
            .collect();
        for &c in &cell_of {
            start[c + 1] += 1;
        }
        for c in 0..ncx * ncy {
            start[c + 1] += start[c];
        }
        let mut fill = start.clone();
        let mut members = vec![0u32; p.len()];
        for (k, &c) in cell_of.iter().enumerate() {
            members[fill[c] as usize] = k as u32;
            fill[c] += 1;
        }
        for a in 0..p.len() {
            let cy = cell_y(p.y[a]) as isize;
            for dyc in -1isize..=1 {
                let mut row = cy + dyc;
                // j's image across y sits at x_j + n_y offset: search around x_a - n_y offset
                let mut ny = 0.0;
                if row < 0 {
                    if !b.periodic_y {
                        continue;
                    }
                    row += ncy as isize;
                    ny = -1.0;
                } else if row >= ncy as isize {
                    if !b.periodic_y {
                        continue;
                    }
                    row -= ncy as isize;
                    ny = 1.0;
                }
                let xc = p.x[a] - ny * b.offset;
                let first = ((xc - self.r_list) / wx).floor() as isize;
                let last = ((xc + self.r_list) / wx).floor() as isize;
                for cx in first..=last {
                    let c = row as usize * ncx + cx.rem_euclid(ncx as isize) as usize;
                    // the cell's image: its particles' images near a are shifted by this
                    let im = Image { nx: cx.div_euclid(ncx as isize) as i32, ny: ny as i32 };
                    let (sx, sy) = b.shift(im);
                    for &m in &members[start[c] as usize..start[c + 1] as usize] {
                        let m = m as usize;
                        if m > a {
                            let (dx, dy) = (p.x[a] - p.x[m] - sx, p.y[a] - p.y[m] - sy);
                            self.push_if_within(p, a, m, dx, dy, im);
                        }
                    }
                }
            }
        }
    }

    /// Rebuild the per-particle incidence from the pair arrays (also used after a restore).
    pub fn build_incidence(&mut self, n: usize) {
        let mut start = vec![0u32; n + 1];
        for k in 0..self.i.len() {
            start[self.i[k] as usize + 1] += 1;
            start[self.j[k] as usize + 1] += 1;
        }
        for k in 0..n {
            start[k + 1] += start[k];
        }
        let mut fill = start.clone();
        let mut inc = vec![0u32; 2 * self.i.len()];
        for k in 0..self.i.len() {
            let (a, c) = (self.i[k] as usize, self.j[k] as usize);
            inc[fill[a] as usize] = (k as u32) << 1;
            fill[a] += 1;
            inc[fill[c] as usize] = ((k as u32) << 1) | 1;
            fill[c] += 1;
        }
        self.incidence_start = start;
        self.incidence = inc;
    }
}

/// The nonzero springs of a list by particle id, oriented from the smaller id to the larger:
/// for id k, the entries `other[start[k]..start[k + 1]]` with their springs (a counting sort,
/// no hashing; a disk has a handful of contacts).
struct SpringsById {
    start: Vec<u32>,
    other: Vec<u32>,
    spring: Vec<[f64; 2]>,
}

impl SpringsById {
    fn new(li: &[u32], lj: &[u32], springs: &[[f64; 2]], id: &[u32]) -> Self {
        let n = id.iter().max().map_or(0, |&m| m as usize + 1);
        let key = |k: usize| {
            let (ia, ja) = (id[li[k] as usize], id[lj[k] as usize]);
            let s = springs[k];
            if ia < ja { (ia, ja, s) } else { (ja, ia, [-s[0], -s[1]]) }
        };
        let live = |k: usize| springs[k] != [0.0, 0.0];
        let mut start = vec![0u32; n + 1];
        for k in (0..springs.len()).filter(|&k| live(k)) {
            start[key(k).0 as usize + 1] += 1;
        }
        for k in 0..n {
            start[k + 1] += start[k];
        }
        let total = start[n] as usize;
        let (mut other, mut spring) = (vec![0u32; total], vec![[0.0; 2]; total]);
        let mut fill = start.clone();
        for k in (0..springs.len()).filter(|&k| live(k)) {
            let (lo, hi, s) = key(k);
            let at = fill[lo as usize] as usize;
            other[at] = hi;
            spring[at] = s;
            fill[lo as usize] += 1;
        }
        SpringsById { start, other, spring }
    }

    /// The springs of the pairs (i, j) (particle indices; ids from `id`), oriented i-j; zero
    /// for a pair without one.
    fn carry(&self, li: &[u32], lj: &[u32], id: &[u32]) -> Vec<[f64; 2]> {
        (0..li.len())
            .map(|k| {
                let (ia, ja) = (id[li[k] as usize], id[lj[k] as usize]);
                let (lo, hi) = (ia.min(ja), ia.max(ja));
                let Some(r) = self.start.get(lo as usize..lo as usize + 2) else { return [0.0, 0.0] };
                match (r[0] as usize..r[1] as usize).find(|&e| self.other[e] == hi) {
                    Some(e) if ia < ja => self.spring[e],
                    Some(e) => [-self.spring[e][0], -self.spring[e][1]],
                    None => [0.0, 0.0],
                }
            })
            .collect()
    }
}

/// The rebuild criterion 2 max|u| + |dgamma| r_list > skin, from max |u|^2.
pub fn rebuild_due(max_u2: f64, dgamma: f64, r_list: f64, skin: f64) -> bool {
    2.0 * max_u2.sqrt() + dgamma.abs() * r_list > skin
}

/// Stable reorder of the particles by the cell (row-major) that holds them.
fn sort_by_cell(p: &mut Particles, b: &LeesEdwards, ncx: usize, ncy: usize) {
    let (wx, wy) = (b.lx / ncx as f64, b.ly / ncy as f64);
    let key: Vec<usize> = (0..p.len())
        .map(|k| {
            let cx = ((p.x[k] / wx).floor() as usize).min(ncx - 1);
            let cy = ((p.y[k] / wy).floor() as usize).min(ncy - 1);
            // serpentine rows keep consecutive cells adjacent
            let cx = if cy % 2 == 0 { cx } else { ncx - 1 - cx };
            cy * ncx + cx
        })
        .collect();
    let mut order: Vec<usize> = (0..p.len()).collect();
    order.sort_by_key(|&k| key[k]);
    if order.iter().enumerate().any(|(a, &k)| a != k) {
        p.permute(&order);
    }
}
