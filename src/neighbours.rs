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

/// The Verlet pair list with the per-pair contact history (and, for the reference force
/// routine only, the per-particle incidence).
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
    /// order, for particle k in `incidence[incidence_start[k]..incidence_start[k + 1]]`. Made on
    /// demand ([`PairList::ensure_incidence`]) by the reference force routine, the only reader: a
    /// build no longer makes it (it took 140-170 us of a 1.1-1.6 ms build on the race's scene).
    pub incidence_start: Vec<u32>,
    pub incidence: Vec<u32>,
    /// (list build, pairs, particles) the incidence was made for.
    incidence_for: Option<(u64, usize, usize)>,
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
        let Some(reference) = self.displacement_reference(p.len(), b) else {
            return true;
        };
        self.rebuild_due(max_displacement2(&p.x, &p.y, reference), reference.2)
    }

    /// Positions at the last build and the strain since, dgamma = (offset - offset0) / L_y,
    /// at the box state `b`; None if the list was not built for `n` particles.
    pub fn displacement_reference(&self, n: usize, b: &LeesEdwards) -> Option<(&[f64], &[f64], f64)> {
        if self.x0.len() != n {
            return None;
        }
        Some((&self.x0, &self.y0, b.strain_since(self.offset0)))
    }

    /// The criterion 2 max|u| + |dgamma| r_list > skin from max |u|^2.
    pub fn rebuild_due(&self, max_u2: f64, dgamma: f64) -> bool {
        rebuild_due(max_u2, dgamma, self.r_list, self.skin)
    }

    /// Wrap particles into the box, then build the list and carry the springs over, on the
    /// calling thread ([`PairList::rebuild_on`] with one thread).
    pub fn rebuild(&mut self, p: &mut Particles, b: &mut LeesEdwards) {
        self.rebuild_on(p, b, 1);
    }

    /// [`PairList::rebuild`] with the cell search and the springs' carry-over split over
    /// `threads` threads (`team::on_threads`, the step's kept helpers), each taking a
    /// range of the sorted particles and their pairs: the pairs come out in the order of their
    /// i either way, so the list is the same for any thread count. The cell keys, the sort and
    /// the permutation stay on the calling thread.
    pub fn rebuild_on(&mut self, p: &mut Particles, b: &mut LeesEdwards, threads: usize) {
        let (old_i, old_j, old_spring) = (std::mem::take(&mut self.i), std::mem::take(&mut self.j), std::mem::take(&mut self.spring));
        b.wrap_all(&mut p.x, &mut p.y, &mut p.vx);
        b.wrap_offset();
        self.r_list = 2.0 * p.max_radius() + self.skin;
        let ncx = (b.lx / self.r_list).floor() as usize;
        let ncy = (b.ly / self.r_list).floor() as usize;
        let n = p.len();
        let skin = self.skin;
        let (found, spring) = if ncx >= 3 && ncy >= 3 {
            // over the slices, not by index: no bounds checks, and a disk's two divisions in one
            // vector instruction (48 -> 17-32 us a build on the race's scene)
            let mut keys: Vec<u32> = p.x.iter().zip(&p.y).map(|(&x, &y)| cell_key(x, y, b, ncx, ncy)).collect();
            let (start, by_cell) = counting_sort(&keys, ncx * ncy);
            let mut order = None;
            let members = if self.sort_particles {
                // stable reorder by cell: afterwards a cell's particles are one index range
                if by_cell.iter().enumerate().any(|(a, &k)| a != k as usize) {
                    let sorted: Vec<usize> = by_cell.iter().map(|&k| k as usize).collect();
                    p.permute(&sorted);
                    keys = sorted.iter().map(|&k| keys[k]).collect();
                    order = Some(sorted);
                }
                None
            } else {
                Some(&by_cell[..])
            };
            let (p, b): (&Particles, &LeesEdwards) = (p, b);
            let cells = Cells { ncx, ncy, keys: &keys, start: &start, members };
            let old = OldPairs::new(&old_i, &old_j, &old_spring, order.as_deref(), n);
            // the caller's thread count already leaves out threads that cost more than they save
            // ([`crate::forces::Execution::threads_for`])
            let pieces = threads.clamp(1, n.max(1));
            let ranges: Vec<std::ops::Range<usize>> = (0..pieces).map(|t| t * n / pieces..(t + 1) * n / pieces).collect();
            let parts = crate::team::on_threads(ranges, &|t, range| {
                // the first piece's arrays become the list's: room for all of it, as one search
                let mut found = Found::with_capacity(PAIRS_PER_PARTICLE * if t == 0 { n } else { range.len() });
                cells.search(p, b, skin, range, &mut found);
                let mut spring = Vec::with_capacity(found.i.capacity());
                spring.extend(old.springs_of(&found));
                (found, spring)
            });
            let mut parts = parts.into_iter();
            let Some((mut found, mut spring)) = parts.next() else { unreachable!("at least one piece") };
            for (f, s) in parts {
                found.append(&f);
                spring.extend_from_slice(&s);
            }
            (found, spring)
        } else {
            let found = search_brute_force(p, b, skin);
            let old = OldPairs::new(&old_i, &old_j, &old_spring, None, n);
            let spring = old.springs_of(&found).collect();
            (found, spring)
        };
        (self.i, self.j, self.image_x, self.image_y) = (found.i, found.j, found.image_x, found.image_y);
        self.spring = spring;
        self.x0 = p.x.clone();
        self.y0 = p.y.clone();
        self.offset0 = b.offset;
        self.builds += 1;
    }

    /// Make the per-particle incidence of `n` particles unless it is already that of this list
    /// build.
    pub fn ensure_incidence(&mut self, n: usize) {
        if self.incidence_for != Some((self.builds, self.i.len(), n)) {
            self.build_incidence(n);
        }
    }

    /// Make the per-particle incidence of `n` particles from the pair arrays.
    pub fn build_incidence(&mut self, n: usize) {
        let start = bucket_starts(self.i.iter().chain(&self.j).copied(), n);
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
        self.incidence_for = Some((self.builds, self.i.len(), n));
    }
}

/// A capacity hint, a little above the 3.2 listed pairs per disk of a dense packing at the
/// default skin.
const PAIRS_PER_PARTICLE: usize = 4;

/// The pairs a search found, in list order.
#[derive(Default)]
struct Found {
    i: Vec<u32>,
    j: Vec<u32>,
    image_x: Vec<f64>,
    image_y: Vec<f64>,
}

impl Found {
    fn with_capacity(pairs: usize) -> Self {
        Found { i: Vec::with_capacity(pairs), j: Vec::with_capacity(pairs), image_x: Vec::with_capacity(pairs), image_y: Vec::with_capacity(pairs) }
    }

    /// The pairs of `more` after these.
    fn append(&mut self, more: &Found) {
        self.i.extend_from_slice(&more.i);
        self.j.extend_from_slice(&more.j);
        self.image_x.extend_from_slice(&more.image_x);
        self.image_y.extend_from_slice(&more.image_y);
    }

    /// List the pair (a, c) with displacement (dx, dy) to c's image `im` if it is within the
    /// list cutoff (only one image can be: each periodic side exceeds twice the cutoff).
    #[inline]
    // the search's loop variables passed as they are, in its hot loop
    #[allow(clippy::too_many_arguments)]
    fn push_if_within(&mut self, p: &Particles, skin: f64, a: usize, c: usize, dx: f64, dy: f64, im: Image) {
        let cut = p.radius[a] + p.radius[c] + skin;
        if dx * dx + dy * dy < cut * cut {
            self.i.push(a as u32);
            self.j.push(c as u32);
            self.image_x.push(im.nx as f64);
            self.image_y.push(im.ny as f64);
        }
    }

    /// [`Found::push_if_within`] for the particles `range` (all with image `im`, shift (sx,
    /// sy)), in order. Without a branch on the test: about one in three is within, and the
    /// mispredicted branch was the search's largest cost.
    #[inline]
    #[allow(clippy::too_many_arguments)]
    fn push_within(&mut self, p: &Particles, skin: f64, a: usize, (xa, ya): (f64, f64), range: std::ops::Range<usize>, (sx, sy): (f64, f64), im: Image) {
        let (x, y, radius) = (&p.x[range.clone()], &p.y[range.clone()], &p.radius[range.clone()]);
        let more = range.len();
        self.i.reserve(more);
        self.j.reserve(more);
        self.image_x.reserve(more);
        self.image_y.reserve(more);
        let (ra, nx, ny) = (p.radius[a], im.nx as f64, im.ny as f64);
        let mut len = self.i.len();
        for (u, m) in range.enumerate() {
            let (dx, dy) = (xa - x[u] - sx, ya - y[u] - sy);
            let cut = ra + radius[u] + skin;
            // SAFETY: len < the length before the loop + `more`, within the capacity reserved
            unsafe {
                *self.i.as_mut_ptr().add(len) = a as u32;
                *self.j.as_mut_ptr().add(len) = m as u32;
                *self.image_x.as_mut_ptr().add(len) = nx;
                *self.image_y.as_mut_ptr().add(len) = ny;
            }
            len += (dx * dx + dy * dy < cut * cut) as usize;
        }
        // SAFETY: the first len entries of each are written (the reserved ones by the loop)
        unsafe {
            self.i.set_len(len);
            self.j.set_len(len);
            self.image_x.set_len(len);
            self.image_y.set_len(len);
        }
    }
}

/// Every pair by minimum image (boxes too small for three cells a side).
fn search_brute_force(p: &Particles, b: &LeesEdwards, skin: f64) -> Found {
    let mut found = Found::default();
    for a in 0..p.len() {
        for c in a + 1..p.len() {
            let (dx, dy, im) = b.minimum_image(p.x[a] - p.x[c], p.y[a] - p.y[c]);
            found.push_if_within(p, skin, a, c, dx, dy, im);
        }
    }
    found
}

/// The cell grid of a build: each particle's [`cell_key`] and the cells' starts in the
/// particles ordered by cell. With `members` None the particles are in cell order (as the sort
/// leaves them), so a cell's particles are one index range; otherwise `members` lists them by
/// cell.
struct Cells<'a> {
    ncx: usize,
    ncy: usize,
    keys: &'a [u32],
    start: &'a [u32],
    members: Option<&'a [u32]>,
}

impl Cells<'_> {
    /// The listed pairs (a, m > a) of the particles a in `range`, after those in `found`. Each a
    /// meets its neighbours in the same order: rows below to above, columns left to right, m
    /// ascending.
    fn search(&self, p: &Particles, b: &LeesEdwards, skin: f64, range: std::ops::Range<usize>, found: &mut Found) {
        let (ncx, ncy, start) = (self.ncx, self.ncy, self.start);
        let wx = b.lx / ncx as f64;
        for a in range {
            let (xa, ya) = (p.x[a], p.y[a]);
            let cy = (self.keys[a] as usize / ncx) as isize;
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
                let xc = xa - ny * b.offset;
                // the column of xc (a's own in its row) and one either side: cells at least
                // r_list wide hold every particle within r_list of xc there (also with the
                // column off by one in rounding); the extra column finds no pair, so the list is
                // the one of the columns (xc -+ r_list) / wx, without their two divisions
                let centre = if ny == 0.0 { (self.keys[a] as usize % ncx) as isize } else { (xc / wx).floor() as isize };
                // the three columns (ncx >= 3) wrapped into the box: a run up to the box's right
                // side and, if it wraps, one from column 0 with the next image; the cells of a
                // run share their image and so their shift
                let (column, nx) = wrap_column(centre - 1, ncx);
                let inside = 3.min(ncx - column);
                for (columns, nx) in [(column..column + inside, nx), (0..3 - inside, nx + 1)] {
                    if columns.is_empty() {
                        continue;
                    }
                    let im = Image { nx, ny: ny as i32 };
                    let (sx, sy) = b.shift(im);
                    match self.members {
                        // particles sorted by cell: a run's cells are one index range, left to
                        // right and m ascending; those above a are a suffix (with most runs
                        // before a's cell empty of them)
                        None => {
                            let from = start[cell_index(row as usize, columns.start, ncx)] as usize;
                            let to = start[cell_index(row as usize, columns.end - 1, ncx) + 1] as usize;
                            found.push_within(p, skin, a, (xa, ya), from.max(a + 1)..to.max(a + 1), (sx, sy), im);
                        }
                        Some(members) => {
                            let mut near = |m: usize| {
                                let (dx, dy) = (xa - p.x[m] - sx, ya - p.y[m] - sy);
                                found.push_if_within(p, skin, a, m, dx, dy, im);
                            };
                            for column in columns {
                                let c = cell_index(row as usize, column, ncx);
                                let cell = &members[start[c] as usize..start[c + 1] as usize];
                                cell[cell.partition_point(|&m| m as usize <= a)..].iter().for_each(|&m| near(m as usize));
                            }
                        }
                    }
                }
            }
        }
    }
}

/// Column `c` wrapped into [0, ncx) and its image number: `c` Euclid-divided by `ncx`, without
/// an integer division in the usual case (a search starts at most one box width outside).
#[inline]
fn wrap_column(c: isize, ncx: usize) -> (usize, i32) {
    let n = ncx as isize;
    match c {
        c if (0..n).contains(&c) => (c as usize, 0),
        c if (-n..0).contains(&c) => ((c + n) as usize, -1),
        c if (n..2 * n).contains(&c) => ((c - n) as usize, 1),
        c => (c.rem_euclid(n) as usize, c.div_euclid(n) as i32),
    }
}

/// The previous list's pairs, looked up by the particles' new indices (a particle keeps its
/// identity through the sort, so its springs follow it). That list was sorted by its i < j,
/// so the old pair of two particles is among the pairs of the smaller of their old indices:
/// `j[start[k]..start[k + 1]]` for old index k, a handful of pairs. (The index this replaced
/// sorted the nonzero old springs by new index first: 280-300 us of a 1.2-1.4 ms build on the
/// race's scene, and its lookups as long as these.)
struct OldPairs<'a> {
    start: Vec<u32>,
    j: &'a [u32],
    spring: &'a [[f64; 2]],
    /// New index -> old index (None: unchanged).
    old_index: Option<&'a [usize]>,
}

impl<'a> OldPairs<'a> {
    /// From the old pairs (old indices, sorted by i) and the map new index -> old index of `n` particles.
    fn new(i: &[u32], j: &'a [u32], spring: &'a [[f64; 2]], old_index: Option<&'a [usize]>, n: usize) -> Self {
        debug_assert!(i.windows(2).all(|w| w[0] <= w[1]), "a list is sorted by i");
        OldPairs { start: bucket_starts(i.iter().copied(), n), j, spring, old_index }
    }

    /// The springs of the new pairs `found`, in order ([`OldPairs::spring_of`]).
    fn springs_of<'f>(&'f self, found: &'f Found) -> impl Iterator<Item = [f64; 2]> + 'f {
        found.i.iter().zip(&found.j).map(|(&a, &c)| self.spring_of(a, c))
    }

    /// The spring of the new pair (a, c), oriented a-c: the old pair's, turned round if the sort
    /// swapped the two's order; zero for a pair that was not listed or had no spring (+0, also
    /// where the old one was -0 or turned round).
    #[inline]
    fn spring_of(&self, a: u32, c: u32) -> [f64; 2] {
        let (oa, oc) = self.old_index.map_or((a, c), |o| (o[a as usize] as u32, o[c as usize] as u32));
        let (lo, hi) = (oa.min(oc), oa.max(oc));
        let (from, to) = (self.start[lo as usize] as usize, self.start[lo as usize + 1] as usize);
        match (from..to).find(|&e| self.j[e] == hi).and_then(|e| self.spring.get(e)) {
            Some(&s) if s != [0.0, 0.0] => {
                if oa < oc {
                    s
                } else {
                    [-s[0], -s[1]]
                }
            }
            _ => [0.0, 0.0],
        }
    }
}

/// max_k |u_k|^2 with u = r - r0 - dgamma y0 e_x, the non-affine displacement since the
/// reference positions (x0, y0) taken at strain offset dgamma ago (see the module header).
pub fn max_displacement2(x: &[f64], y: &[f64], (x0, y0, dgamma): (&[f64], &[f64], f64)) -> f64 {
    let k = x.len();
    let (y, x0, y0) = (&y[..k], &x0[..k], &y0[..k]);
    let mut max_u2: f64 = 0.0;
    for q in 0..k {
        let ux = x[q] - x0[q] - dgamma * y0[q];
        let uy = y[q] - y0[q];
        max_u2 = max_u2.max(ux * ux + uy * uy);
    }
    max_u2
}

/// The rebuild criterion 2 max|u| + |dgamma| r_list > skin, from max |u|^2.
pub fn rebuild_due(max_u2: f64, dgamma: f64, r_list: f64, skin: f64) -> bool {
    2.0 * max_u2.sqrt() + dgamma.abs() * r_list > skin
}

/// The cell of a (wrapped) position, numbered row by row, each row left to right.
fn cell_key(x: f64, y: f64, b: &LeesEdwards, ncx: usize, ncy: usize) -> u32 {
    let cx = ((x / (b.lx / ncx as f64)).floor() as usize).min(ncx - 1);
    let cy = ((y / (b.ly / ncy as f64)).floor() as usize).min(ncy - 1);
    cell_index(cy, cx, ncx) as u32
}

/// Row-major cells: as the pair pass walks a row's particles to the right, their partners in
/// the row above (which the sort puts one row further on in memory) also run forward, so both
/// of the pass's streams through the records ascend. Serpentine order (odd rows right to
/// left, consecutive cells adjacent) made the upper stream descend: row-major runs 1.10-1.13x
/// as fast at 32000 disks and 1.16-1.29x at 512000 (1 and 2 threads), the same at 8000.
fn cell_index(row: usize, column: usize, ncx: usize) -> usize {
    row * ncx + column
}

/// Stable counting sort of `keys` (each < `buckets`): the start of each bucket in sorted order
/// (`buckets + 1` entries) and the items' indices in that order.
fn counting_sort(keys: &[u32], buckets: usize) -> (Vec<u32>, Vec<u32>) {
    let start = bucket_starts(keys.iter().copied(), buckets);
    let mut fill = start.clone();
    let mut order = vec![0u32; keys.len()];
    for (k, &c) in keys.iter().enumerate() {
        order[fill[c as usize] as usize] = k as u32;
        fill[c as usize] += 1;
    }
    (start, order)
}

/// Where each of `buckets` buckets begins when `keys` (each < `buckets`) are laid out by
/// bucket, then the total: `buckets + 1` entries.
fn bucket_starts(keys: impl Iterator<Item = u32>, buckets: usize) -> Vec<u32> {
    let mut start = vec![0u32; buckets + 1];
    for c in keys {
        start[c as usize + 1] += 1;
    }
    for c in 0..buckets {
        start[c + 1] += start[c];
    }
    start
}

#[cfg(test)]
mod tests {
    use super::{search_brute_force, wrap_column, Found, PairList};

    /// (i, j, n_x, n_y) of every pair, sorted: the set a search found.
    fn pair_set(f: &Found) -> Vec<(u32, u32, i64, i64)> {
        let mut v: Vec<_> = (0..f.i.len()).map(|k| (f.i[k], f.j[k], f.image_x[k] as i64, f.image_y[k] as i64)).collect();
        v.sort();
        v
    }

    #[test]
    fn the_cell_search_finds_the_brute_force_pairs_sorted_or_not() {
        // sheared boxes (the search runs around x_a - n_y offset across y) and skins up to
        // a cell width of 2.3, so that a row's columns wrap across x in every box
        for (offset, skin) in [(0.0, 0.3), (3.7, 0.5), (11.2, 0.9)] {
            let (p, mut b) = crate::prepare::random_packing(300, 0.8, 3).unwrap();
            b.offset = offset;
            for sort in [true, false] {
                let (mut q, mut bq) = (p.clone(), b.clone());
                let mut list = PairList::new(skin);
                list.sort_particles = sort;
                list.rebuild(&mut q, &mut bq);
                let found = Found { i: list.i.clone(), j: list.j.clone(), image_x: list.image_x.clone(), image_y: list.image_y.clone() };
                let brute = search_brute_force(&q, &bq, skin);
                assert!(brute.i.len() > 500 && brute.image_y.iter().any(|&n| n != 0.0) && brute.image_x.iter().any(|&n| n != 0.0));
                assert_eq!(pair_set(&found), pair_set(&brute), "offset {offset}, skin {skin}, sorted {sort}");
            }
        }
    }

    #[test]
    fn springs_follow_their_particles_through_the_sort() {
        // the straightforward carry-over: each spring by the unordered pair of particle ids,
        // oriented from the lower id; a pair not listed before, or with a zero spring, gets +0
        let (mut p, mut b) = crate::prepare::random_packing(400, 0.8, 5).unwrap();
        let mut list = PairList::new(0.5);
        list.rebuild(&mut p, &mut b);
        // some springs zero, some -0, the rest distinct values
        for (k, s) in list.spring.iter_mut().enumerate() {
            *s = match k % 5 {
                0 => [0.0, 0.0],
                1 => [-0.0, -0.0],
                _ => [0.01 * k as f64, -0.003 * k as f64],
            };
        }
        let mut by_ids = std::collections::HashMap::new();
        for k in 0..list.len() {
            let (a, c) = (p.id[list.i[k] as usize], p.id[list.j[k] as usize]);
            let s = list.spring[k];
            by_ids.insert((a.min(c), a.max(c)), if a < c { s } else { [-s[0], -s[1]] });
        }
        // move the disks enough that the sort reorders them and the list changes
        for k in 0..p.len() {
            p.x[k] += 0.4 * ((k * 7919 % 13) as f64 / 13.0 - 0.5);
            p.y[k] += 0.4 * ((k * 104729 % 11) as f64 / 11.0 - 0.5);
        }
        let ids_before = p.id.clone();
        list.rebuild(&mut p, &mut b);
        assert_ne!(p.id, ids_before, "the sort must reorder the disks");
        let (mut carried, mut turned) = (0, 0);
        for k in 0..list.len() {
            let (a, c) = (p.id[list.i[k] as usize], p.id[list.j[k] as usize]);
            let expected = match by_ids.get(&(a.min(c), a.max(c))) {
                Some(s) if *s != [0.0, 0.0] => {
                    carried += 1;
                    turned += usize::from(a > c);
                    if a < c { *s } else { [-s[0], -s[1]] }
                }
                _ => [0.0, 0.0],
            };
            let bits = |s: [f64; 2]| s.map(f64::to_bits);
            assert_eq!(bits(list.spring[k]), bits(expected), "pair {k} (ids {a}, {c})");
        }
        assert!(carried > 300 && turned > 10, "{carried} springs carried, {turned} turned round");
    }

    #[test]
    fn a_wrapped_column_is_the_euclidean_division() {
        for ncx in [3usize, 4, 7, 61] {
            let n = ncx as isize;
            for c in -3 * n..3 * n {
                assert_eq!(wrap_column(c, ncx), (c.rem_euclid(n) as usize, c.div_euclid(n) as i32), "column {c}, {ncx} columns");
            }
        }
    }
}
