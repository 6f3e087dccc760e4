//! Cross-checks of the engine against the LAMMPS fixtures (`fricjam validate`, issue 3).
//!
//! A scene (`fixtures/scenes/NAME.json`) is run by the engine and compared with what LAMMPS
//! did with it (`fixtures/lammps/NAME.h5`; layout and the timing of every dataset within a
//! LAMMPS step: reference/SCENES.md 3-4). Each comparison is a [`Check`] with its tolerance
//! and a one-line reason for it; known, explained deviations are [`Kind::Deviation`] checks:
//! they pass only while the deviation is present and inside its stated bound, so a deviation
//! that disappears is reported (XPASS) and fails like any other check.
//!
//! What is compared (tolerances: the `TOL_*` constants below, each with its reason):
//! - few-body scenes (pairs, chain): positions, velocities, spins, forces and torques at
//!   every frame, the engine run from frame 0 (= the scene);
//! - many-body scenes: forces and torques on identical states (frame 0 always; every frame for
//!   mu = 0, where no spring history is needed: x(n), v(n) - dt/2 f(n), the tilt
//!   `xy_force[n]`); the trajectory with the engine's opt-in LAMMPS tilt lag
//!   ([`Simulation::lammps_tilt_lag`]) until round-off growth is visible (the divergence step:
//!   the first frame with max |dr| > [`DIVERGENCE_THRESHOLD`]); and, for the engine's default
//!   timing (no lag), time averages of shear stress, pressure and coordination number within
//!   their block-averaged standard errors.
//!
//! Nothing here runs LAMMPS; `--live` (src/cli/validate_cmd.rs) regenerates the fixtures
//! first and passes their paths in.

use crate::boundary::LeesEdwards;
use crate::measure;
use crate::scene::Scene;
use crate::simulation::{Simulation, DEFAULT_SKIN};
use crate::state::Particles;
use crate::stats;
use crate::{Error, Result};
use std::path::{Path, PathBuf};

/// A trajectory has diverged once the largest position difference exceeds this: far above
/// round-off (1e-15 of the box) and far below any physical length (overlaps ~1e-2).
pub const DIVERGENCE_THRESHOLD: f64 = 1e-8;

/// Scenes with at most this many disks are compared step by step to round-off over the whole
/// run (no chaos: the few-body dynamics do not amplify round-off).
pub const FEW_BODY_MAX: usize = 8;

const EPS: f64 = f64::EPSILON;

/// Few-body scenes: the engine evaluates LAMMPS's expressions in LAMMPS's operation order, so
/// every frame agrees to round-off: a few ulps of the largest magnitude of each observable per
/// operation chain (64 eps), which the non-chaotic few-body dynamics does not amplify.
pub const FEW_BODY_ULPS: f64 = 64.0;

/// Identical-state forces: each per-particle force is a sum of <= 8 pair terms, each term in
/// LAMMPS's operation order; the sums may run in another order (<= 8 ulps of max |f|), and the
/// engine wraps positions into its box (x -/+ lx, x -/+ offset: <= 2 ulps of lx in a
/// displacement, times k_n, and in the damping term times gamma_n |dv| / r): 32 eps of
/// (max |f| + k_n lx) bounds both with room.
pub const FORCE_ULPS: f64 = 32.0;

/// Many-body trajectories at the first frame: round-off (eps lx ~ 1e-15, grown by < 1e4 in
/// one output interval) is well below it; any physical difference (the tilt lag alone gives
/// >= 1e-5 there) is well above.
pub const TOL_FIRST_FRAME: f64 = 1e-11;

/// Number of blocks for the standard errors of time averages (SPEC 7: >= 20).
pub const BLOCKS: usize = 20;

/// Time averages agree if they differ by less than this many combined standard errors
/// (sqrt(sem_engine^2 + sem_lammps^2)); 3 standard errors: a 0.3 % false alarm for one
/// Gaussian comparison, and the check is deterministic (the same fixtures every run).
pub const STAT_SIGMAS: f64 = 3.0;

/// A comparison and its outcome.
#[derive(Clone, Debug, serde::Serialize)]
pub struct Check {
    pub scene: String,
    pub observable: String,
    pub engine: f64,
    pub lammps: f64,
    pub difference: f64,
    pub kind: Kind,
    /// Why the tolerance (or the deviation and its bound) is what it is.
    pub reason: String,
    pub pass: bool,
}

#[derive(Clone, Debug, serde::Serialize)]
#[serde(tag = "type", rename_all = "snake_case")]
pub enum Kind {
    /// Must agree: |difference| <= tolerance.
    Agreement { tolerance: f64 },
    /// A known deviation: present (difference > `present_above`) and within its bound
    /// (difference <= `bound`). If it is absent the check fails (XPASS).
    Deviation { present_above: f64, bound: f64 },
    /// A lower bound: the value (e.g. a divergence step) must be >= `minimum`.
    AtLeast { minimum: f64 },
}

impl Check {
    fn agreement(scene: &str, observable: &str, engine: f64, lammps: f64, difference: f64, tolerance: f64, reason: &str) -> Check {
        Check {
            scene: scene.to_string(),
            observable: observable.to_string(),
            engine,
            lammps,
            difference,
            kind: Kind::Agreement { tolerance },
            reason: reason.to_string(),
            pass: difference.abs() <= tolerance,
        }
    }
    // one argument per field of the check it builds
    #[allow(clippy::too_many_arguments)]
    fn deviation(scene: &str, observable: &str, engine: f64, lammps: f64, difference: f64, present_above: f64, bound: f64, reason: &str) -> Check {
        Check {
            scene: scene.to_string(),
            observable: observable.to_string(),
            engine,
            lammps,
            difference,
            kind: Kind::Deviation { present_above, bound },
            reason: reason.to_string(),
            pass: difference.abs() > present_above && difference.abs() <= bound,
        }
    }
    fn at_least(scene: &str, observable: &str, value: f64, minimum: f64, reason: &str) -> Check {
        Check {
            scene: scene.to_string(),
            observable: observable.to_string(),
            engine: value,
            lammps: f64::NAN,
            difference: f64::NAN,
            kind: Kind::AtLeast { minimum },
            reason: reason.to_string(),
            pass: value >= minimum,
        }
    }

    /// PASS / FAIL, XFAIL (a known deviation, present and bounded) / XPASS (it disappeared).
    pub fn verdict(&self) -> &'static str {
        match (&self.kind, self.pass) {
            (Kind::Deviation { present_above, .. }, false) if self.difference.abs() <= *present_above => "XPASS",
            (Kind::Deviation { .. }, true) => "XFAIL",
            (_, true) => "PASS",
            (_, false) => "FAIL",
        }
    }

    pub fn tolerance_text(&self) -> String {
        match &self.kind {
            Kind::Agreement { tolerance } => format!("<= {tolerance:.2e}"),
            Kind::Deviation { present_above, bound } => format!("({present_above:.1e}, {bound:.1e}]"),
            Kind::AtLeast { minimum } => format!(">= {minimum}"),
        }
    }
}

/// A LAMMPS fixture read back (reference/SCENES.md 3). Per-atom arrays are `[frame][atom]`,
/// atoms in ascending id order.
#[derive(Clone, Debug)]
pub struct Fixture {
    pub path: PathBuf,
    pub n: usize,
    pub frames: usize,
    pub step: Vec<i64>,
    pub id: Vec<i64>,
    pub x: Vec<f64>,
    pub y: Vec<f64>,
    pub vx: Vec<f64>,
    pub vy: Vec<f64>,
    pub omega: Vec<f64>,
    pub fx: Vec<f64>,
    pub fy: Vec<f64>,
    pub torque: Vec<f64>,
    pub xy: Vec<f64>,
    pub xy_force: Vec<f64>,
    pub sigma: Vec<f64>,
    pub pressure: Vec<f64>,
    pub n_contacts: Vec<i64>,
    pub lx: f64,
    pub ly: f64,
    pub dt: f64,
    pub shear_rate: f64,
}

fn read_i64(g: &hdf5::Group, name: &str, file: &Path) -> Result<Vec<i64>> {
    g.dataset(name)
        .and_then(|d| d.read_raw::<i64>())
        .map_err(|e| Error::data(file.display(), format!("dataset {name}: {e}")))
}

impl Fixture {
    pub fn load(path: &Path) -> Result<Fixture> {
        if !path.exists() {
            return Err(Error::data(
                path.display(),
                "no such fixture (make it with reference/regenerate.sh NAME, or run `fricjam validate --live`)",
            ));
        }
        let f = hdf5::File::open(path).map_err(|e| Error::data(path.display(), format!("not a readable HDF5 fixture: {e}")))?;
        let g: &hdf5::Group = &f;
        let rd = |name: &str| crate::io::read_f64(g, name, path);
        let step = read_i64(g, "step", path)?;
        let id = read_i64(g, "id", path)?;
        let (frames, n) = (step.len(), id.len());
        let fx = Fixture {
            path: path.to_path_buf(),
            n,
            frames,
            x: rd("x")?,
            y: rd("y")?,
            vx: rd("vx")?,
            vy: rd("vy")?,
            omega: rd("omega")?,
            fx: rd("fx")?,
            fy: rd("fy")?,
            torque: rd("torque")?,
            xy: rd("xy")?,
            xy_force: rd("xy_force")?,
            sigma: rd("sigma")?,
            pressure: rd("pressure")?,
            n_contacts: read_i64(g, "n_contacts", path)?,
            lx: crate::io::read_attr_f64(g, "lx", path)?,
            ly: crate::io::read_attr_f64(g, "ly", path)?,
            dt: crate::io::read_attr_f64(g, "dt", path)?,
            shear_rate: crate::io::read_attr_f64(g, "shear_rate", path)?,
            step,
            id,
        };
        for (name, len, want) in [
            ("x", fx.x.len(), frames * n),
            ("y", fx.y.len(), frames * n),
            ("vx", fx.vx.len(), frames * n),
            ("vy", fx.vy.len(), frames * n),
            ("omega", fx.omega.len(), frames * n),
            ("fx", fx.fx.len(), frames * n),
            ("fy", fx.fy.len(), frames * n),
            ("torque", fx.torque.len(), frames * n),
            ("xy", fx.xy.len(), frames),
            ("xy_force", fx.xy_force.len(), frames),
            ("sigma", fx.sigma.len(), frames),
            ("pressure", fx.pressure.len(), frames),
            ("n_contacts", fx.n_contacts.len(), frames),
        ] {
            if len != want {
                return Err(Error::data(path.display(), format!("dataset {name} has {len} values, expected {want} (frames x atoms = {frames} x {n})")));
            }
        }
        Ok(fx)
    }

    /// Check that the fixture belongs to `scene`; returns, per engine id k (scene position
    /// k), the fixture's atom index.
    pub fn match_scene(&self, scene: &Scene) -> Result<Vec<usize>> {
        let p = self.path.display();
        let sp = &scene.particles;
        if sp.id.len() != self.n {
            return Err(Error::data(p, format!("has {} atoms, scene {} has {} particles", self.n, scene.name, sp.id.len())));
        }
        for (name, a, b) in [
            ("lx", self.lx, scene.box_.lx),
            ("ly", self.ly, scene.box_.ly),
            ("dt", self.dt, scene.dt),
            ("shear_rate", self.shear_rate, scene.shear_rate),
        ] {
            if a != b {
                return Err(Error::data(p, format!("attribute {name} = {a} but the scene says {b}: stale fixture, regenerate it")));
            }
        }
        let k = scene.output_every as i64;
        let want = scene.steps / scene.output_every + 1;
        if self.frames as u64 != want || self.step.iter().enumerate().any(|(f, &s)| s != f as i64 * k) {
            return Err(Error::data(p, format!("dataset step does not hold the frames 0, {k}, ..., {} of the scene: stale fixture, regenerate it", scene.steps)));
        }
        sp.id
            .iter()
            .map(|id| {
                self.id
                    .binary_search(id)
                    .map_err(|_| Error::data(self.path.display(), format!("dataset id lacks the scene's particle id {id}")))
            })
            .collect()
    }

    fn at(&self, a: &[f64], frame: usize, atom: usize) -> f64 {
        a[frame * self.n + atom]
    }
}

/// The engine at a fixture frame: positions x(n); velocities and spins v(n) (full step) or,
/// with `half_step`, v(n) - dt/2 f(n)/m and omega(n) - dt/2 tau(n)/I (what the forces of
/// step n saw); Lees-Edwards offset `offset`. Forces are evaluated as in LAMMPS's setup
/// (springs zero and not advanced).
fn engine_at_frame(scene: &Scene, fix: &Fixture, map: &[usize], frame: usize, half_step: bool, offset: f64, skin: f64) -> Result<Simulation> {
    let n = map.len();
    let dtf = 0.5 * scene.dt;
    let (mut x, mut y) = (Vec::with_capacity(n), Vec::with_capacity(n));
    let (mut vx, mut vy, mut om) = (Vec::with_capacity(n), Vec::with_capacity(n), Vec::with_capacity(n));
    for (k, &j) in map.iter().enumerate() {
        x.push(fix.at(&fix.x, frame, j));
        y.push(fix.at(&fix.y, frame, j));
        let (mut a, mut b, mut w) = (fix.at(&fix.vx, frame, j), fix.at(&fix.vy, frame, j), fix.at(&fix.omega, frame, j));
        if half_step {
            let r = 0.5 * scene.particles.diameter[k];
            // the integrator's own expressions (mass 1, I = m r^2 / 2), run backwards
            a -= dtf * fix.at(&fix.fx, frame, j);
            b -= dtf * fix.at(&fix.fy, frame, j);
            w -= (dtf / 0.5) / (r * r) * fix.at(&fix.torque, frame, j);
        }
        vx.push(a);
        vy.push(b);
        om.push(w);
    }
    let mut p = Particles::from_positions(x, y, &scene.particles.diameter);
    p.vx = vx;
    p.vy = vy;
    p.omega = om;
    let mut b = LeesEdwards::new(scene.box_.lx, scene.box_.ly, scene.shear_rate);
    b.offset = offset;
    Simulation::new(p, b, scene.contact, scene.dt, skin)
}

/// Largest |engine - LAMMPS| of fx, fy, torque at one frame (engine's last force evaluation).
fn force_difference(sim: &Simulation, fix: &Fixture, map: &[usize], frame: usize) -> (f64, f64, f64) {
    let idx = sim.particles.index_of_id();
    let p = &sim.particles;
    let (mut df, mut dt, mut fmax) = (0.0f64, 0.0f64, 0.0f64);
    for (k, &j) in map.iter().enumerate() {
        let e = idx[k];
        let (lx, ly, lt) = (fix.at(&fix.fx, frame, j), fix.at(&fix.fy, frame, j), fix.at(&fix.torque, frame, j));
        df = df.max((p.fx[e] - lx).abs()).max((p.fy[e] - ly).abs());
        dt = dt.max((p.torque[e] - lt).abs());
        fmax = fmax.max(lx.abs()).max(ly.abs()).max(lt.abs());
    }
    (df, dt, fmax)
}

/// Per-frame differences of a trajectory.
#[derive(Clone, Debug, Default)]
struct FrameDiff {
    dr: f64,
    dv: f64,
    dw: f64,
    df: f64,
    dt: f64,
}

/// Largest |engine - LAMMPS| of positions (through the nearest Lees-Edwards image: the two
/// codes wrap at different steps), velocities (with the image's velocity jump), spins, forces.
/// The images are those of the box the last forces saw: with the tilt lag both codes wrap a
/// disk across y with the offset one step behind, so a disk wrapped by one code only is
/// displaced by that offset's image, not by the current one's (one step's gamma_dot ly dt).
fn state_difference(sim: &Simulation, fix: &Fixture, map: &[usize], frame: usize) -> FrameDiff {
    let idx = sim.particles.index_of_id();
    let p = &sim.particles;
    let mut b = sim.boundary.clone();
    if sim.lammps_tilt_lag {
        b.advance(-sim.dt);
    }
    let b = &b;
    let mut d = FrameDiff::default();
    for (k, &j) in map.iter().enumerate() {
        let e = idx[k];
        let (ddx, ddy, im) = b.minimum_image(p.x[e] - fix.at(&fix.x, frame, j), p.y[e] - fix.at(&fix.y, frame, j));
        d.dr = d.dr.max(ddx.abs()).max(ddy.abs());
        let dvx = p.vx[e] - fix.at(&fix.vx, frame, j) - b.velocity_shift(im);
        d.dv = d.dv.max(dvx.abs()).max((p.vy[e] - fix.at(&fix.vy, frame, j)).abs());
        d.dw = d.dw.max((p.omega[e] - fix.at(&fix.omega, frame, j)).abs());
    }
    let (df, dt, _) = force_difference(sim, fix, map, frame);
    d.df = df;
    d.dt = dt;
    d
}

/// The engine run from fixture frame 0, compared at every frame.
struct Trajectory {
    diffs: Vec<FrameDiff>,
    sigma: Vec<f64>,
    pressure: Vec<f64>,
    z: Vec<f64>,
    contacts: Vec<i64>,
    /// Listed pairs at exactly r^2 = (a_i + a_j)^2 (counted by LAMMPS, not by the engine).
    exact_touch: Vec<i64>,
}

/// Pairs at exactly zero overlap, r^2 == (a_i + a_j)^2, in the engine's state.
fn exactly_touching(sim: &Simulation) -> i64 {
    let p = &sim.particles;
    let l = &sim.list;
    (0..l.len())
        .filter(|&k| {
            let (i, j) = (l.i[k] as usize, l.j[k] as usize);
            let (sx, sy) = sim.boundary.shift(l.image(k));
            let (dx, dy) = (p.x[i] - p.x[j] - sx, p.y[i] - p.y[j] - sy);
            let r = p.radius[i] + p.radius[j];
            dx * dx + dy * dy == r * r
        })
        .count() as i64
}

fn run_trajectory(scene: &Scene, fix: &Fixture, map: &[usize], lag: bool, law: Option<crate::contact::ContactLaw>, skin: f64) -> Result<Trajectory> {
    let mut sc = scene.clone();
    if let Some(l) = law {
        sc.contact = l;
    }
    let mut sim = engine_at_frame(&sc, fix, map, 0, false, fix.xy_force[0], skin)?;
    sim.lammps_tilt_lag = lag;
    let mut t = Trajectory { diffs: Vec::new(), sigma: Vec::new(), pressure: Vec::new(), z: Vec::new(), contacts: Vec::new(), exact_touch: Vec::new() };
    let record = |sim: &Simulation, frame: usize, t: &mut Trajectory| {
        t.diffs.push(state_difference(sim, fix, map, frame));
        let s = measure::stress(sim);
        t.sigma.push(s.shear());
        t.pressure.push(s.pressure());
        let c = measure::contacts(sim);
        t.z.push(c.z);
        t.contacts.push(c.contacts as i64);
        t.exact_touch.push(exactly_touching(sim));
    };
    record(&sim, 0, &mut t);
    for n in 1..=scene.steps {
        sim.step()?;
        if n % scene.output_every == 0 {
            record(&sim, (n / scene.output_every) as usize, &mut t);
        }
    }
    Ok(t)
}

fn max_of<'a>(it: impl Iterator<Item = &'a FrameDiff>, f: impl Fn(&FrameDiff) -> f64) -> f64 {
    it.map(f).fold(0.0, f64::max)
}

/// All checks of one scene against one fixture.
pub fn validate_scene(scene_path: &Path, fixture_path: &Path) -> Result<Vec<Check>> {
    validate_scene_with_skin(scene_path, fixture_path, DEFAULT_SKIN)
}

/// [`validate_scene`] with the engine's pair list built with this Verlet skin (the checks hold
/// for any skin: it changes when the engine rebuilds and wraps, and the order of its sums).
pub fn validate_scene_with_skin(scene_path: &Path, fixture_path: &Path, skin: f64) -> Result<Vec<Check>> {
    let scene = Scene::load(scene_path)?;
    let fix = Fixture::load(fixture_path)?;
    let map = fix.match_scene(&scene)?;
    if scene.particles.id.len() <= FEW_BODY_MAX {
        few_body(&scene, &fix, &map, skin)
    } else {
        many_body(&scene, &fix, &map, skin)
    }
}

/// Largest |value| of a per-atom fixture dataset over all frames (the scale of round-off).
fn scale_of(a: &[f64]) -> f64 {
    a.iter().fold(0.0f64, |m, v| m.max(v.abs()))
}

fn few_body(scene: &Scene, fix: &Fixture, map: &[usize], skin: f64) -> Result<Vec<Check>> {
    let name = &scene.name;
    let mut out = Vec::new();
    // frame 0 = the scene exactly (orthogonal box; read_data values written with repr)
    let sp = &scene.particles;
    let mut d0 = 0.0f64;
    for (k, &j) in map.iter().enumerate() {
        for (a, b) in [(sp.x[k], &fix.x), (sp.y[k], &fix.y), (sp.vx[k], &fix.vx), (sp.vy[k], &fix.vy), (sp.omega[k], &fix.omega)] {
            d0 = d0.max((a - fix.at(b, 0, j)).abs());
        }
    }
    out.push(Check::agreement(name, "frame 0 = scene (x, v, omega)", f64::NAN, f64::NAN, d0, 0.0, "orthogonal box: read_data of repr-written values is exact"));

    let t = run_trajectory(scene, fix, map, false, None, skin)?;
    let pos_scale = fix.lx.max(fix.ly);
    let v_scale = scale_of(&fix.vx).max(scale_of(&fix.vy));
    let w_scale = scale_of(&fix.omega);
    let f_scale = scale_of(&fix.fx).max(scale_of(&fix.fy));
    let tq_scale = scale_of(&fix.torque);
    let reason = "64 ulps of the observable's largest magnitude: same expressions in LAMMPS's order, no chaos to amplify round-off";
    for (obs, scale, get) in [
        ("positions, all frames", pos_scale, (|d: &FrameDiff| d.dr) as fn(&FrameDiff) -> f64),
        ("velocities, all frames", v_scale, |d: &FrameDiff| d.dv),
        ("spins, all frames", w_scale, |d: &FrameDiff| d.dw),
        ("forces, all frames", f_scale, |d: &FrameDiff| d.df),
        ("torques, all frames", tq_scale, |d: &FrameDiff| d.dt),
    ] {
        let d = max_of(t.diffs.iter(), get);
        out.push(Check::agreement(name, obs, f64::NAN, scale, d, FEW_BODY_ULPS * EPS * scale, reason));
    }

    // contact counts: LAMMPS's contact/atom counts r^2 <= R^2, the force (and the engine) r^2 < R^2
    let with_touch = (0..fix.frames).map(|f| (t.contacts[f] + t.exact_touch[f] - fix.n_contacts[f]).abs()).max().unwrap_or(0);
    out.push(Check::agreement(name, "n_contacts + pairs at r = a_i+a_j, all frames", f64::NAN, f64::NAN, with_touch as f64, 0.0, "integer counts: the engine's r < R plus its exactly touching pairs is LAMMPS's r <= R"));
    let worst = (0..fix.frames).max_by_key(|&f| (t.contacts[f] - fix.n_contacts[f]).abs()).unwrap_or(0);
    let touching = t.exact_touch.iter().cloned().max().unwrap_or(0);
    if touching > 0 {
        out.push(Check::deviation(
            name,
            &format!("XFAIL n_contacts (LAMMPS counts r <= a_i+a_j), worst step {}", fix.step[worst]),
            t.contacts[worst] as f64,
            fix.n_contacts[worst] as f64,
            (t.contacts[worst] - fix.n_contacts[worst]) as f64,
            0.0,
            touching as f64,
            "the scene starts at exactly zero overlap: LAMMPS counts the touching pairs the force ignores",
        ));
    }
    if scene.contact.mu >= 1e4 {
        // LAMMPS rejects mu > 1e4 (checked live), so sticking scenes use 1e4 where SPEC 7 asks
        // for 1e6: the substitution is harmless only if the cone never acts
        let mut law = scene.contact;
        law.mu = 1e6;
        let t6 = run_trajectory(scene, fix, map, false, Some(law), skin)?;
        let d = max_of(t6.diffs.iter(), |d| d.dr.max(d.dv).max(d.dw).max(d.df).max(d.dt));
        out.push(Check::agreement(
            name,
            "engine with mu = 1e6 (SPEC 7) = LAMMPS with mu = 1e4",
            f64::NAN,
            f64::NAN,
            d,
            FEW_BODY_ULPS * EPS * pos_scale,
            "the Coulomb cone is never reached in this scene, so mu = 1e4 stands in for 1e6 exactly",
        ));
    }
    Ok(out)
}

/// Largest force change the tilt lag can cause: a contact across the y boundary is displaced
/// by delta = gamma_dot ly dt in x; its normal spring-dashpot force changes by at most
/// k_n delta (1 + overlap/r) + gamma_n |dv| delta / r < 2 k_n delta, and a disk has at most 6
/// such contacts.
fn lag_force_bound(scene: &Scene) -> f64 {
    12.0 * scene.contact.kn * (scene.shear_rate * scene.box_.ly * scene.dt).abs()
}

fn many_body(scene: &Scene, fix: &Fixture, map: &[usize], skin: f64) -> Result<Vec<Check>> {
    let name = &scene.name;
    let mut out = Vec::new();
    let sheared = scene.shear_rate != 0.0;
    let force_tol = |fmax: f64| FORCE_ULPS * EPS * (fmax + scene.contact.kn * fix.lx);
    let force_reason = "32 eps (max|f| + k_n lx): pair sums in another order (<= 8 terms) and positions wrapped by the engine";

    // identical state, frame 0: LAMMPS setup (v(0), springs zero and not advanced)
    let sim0 = engine_at_frame(scene, fix, map, 0, false, fix.xy_force[0], skin)?;
    let (df, dt, fmax) = force_difference(&sim0, fix, map, 0);
    out.push(Check::agreement(name, "forces, frame 0 (identical state)", f64::NAN, fmax, df, force_tol(fmax), force_reason));
    if !scene.contact.is_frictionless() {
        out.push(Check::agreement(name, "torques, frame 0 (identical state)", f64::NAN, fmax, dt, force_tol(fmax), force_reason));
    }

    // identical state at every frame, frictionless only (no spring history needed)
    if scene.contact.is_frictionless() {
        let (mut worst, mut worst_lag, mut fmax_all) = (0.0f64, 0.0f64, 0.0f64);
        for f in 0..fix.frames {
            let sim = engine_at_frame(scene, fix, map, f, f > 0, fix.xy_force[f], skin)?;
            let (df, _, fmax) = force_difference(&sim, fix, map, f);
            worst = worst.max(df);
            fmax_all = fmax_all.max(fmax);
            if sheared && f > 0 {
                // the engine's default timing: the frame's own offset xy[n]
                let sim = engine_at_frame(scene, fix, map, f, true, fix.xy[f], skin)?;
                worst_lag = worst_lag.max(force_difference(&sim, fix, map, f).0);
            }
        }
        out.push(Check::agreement(name, "forces, every frame (identical state, xy_force)", f64::NAN, fmax_all, worst, force_tol(fmax_all), force_reason));
        if sheared {
            out.push(Check::deviation(
                name,
                "XFAIL forces, every frame, with the frame's tilt xy (no lag)",
                f64::NAN,
                f64::NAN,
                worst_lag,
                force_tol(fmax_all),
                lag_force_bound(scene),
                "LAMMPS's forces of step n use the tilt of step n-1; bound 12 k_n gamma_dot ly dt (<= 6 boundary contacts of < 2 k_n delta each)",
            ));
        }
    }

    // trajectory with the LAMMPS tilt lag: agreement until round-off growth is visible
    let lag = run_trajectory(scene, fix, map, true, None, skin)?;
    let k = scene.output_every as f64;
    let diverged = lag.diffs.iter().position(|d| d.dr > DIVERGENCE_THRESHOLD);
    let div_step = diverged.map(|f| f as f64 * k).unwrap_or(scene.steps as f64 + k);
    let upto = diverged.unwrap_or(lag.diffs.len());
    let first = lag.diffs.get(1).cloned().unwrap_or_default();
    // the fastest linear growth rate the contact network can have (for the divergence bound):
    // lambda_max = sqrt(z_max (2 k_n + 6 k_t)), z_max = 6 contacts, k/m_eff = 2 k_n normal,
    // k_t/m_t = 6 k_t tangential (SPEC 2)
    let kt = if scene.contact.is_frictionless() { 0.0 } else { scene.contact.kt };
    let lambda_max = (6.0 * (2.0 * scene.contact.kn + 6.0 * kt)).sqrt();
    let seed = EPS * fix.lx;
    out.push(Check::agreement(
        name,
        &format!("positions at step {} (lag mode, from frame 0)", k),
        f64::NAN,
        f64::NAN,
        first.dr,
        TOL_FIRST_FRAME,
        "separates round-off (eps lx ~ 1e-15, grown < 1e4x in one frame) from physics (the lag alone gives >= 1e-5)",
    ));
    let min_div = ((DIVERGENCE_THRESHOLD / seed).ln() / lambda_max / scene.dt).floor();
    out.push(Check::at_least(
        name,
        &format!("divergence step (max|dr| > {DIVERGENCE_THRESHOLD:.0e}, lag mode)"),
        div_step,
        min_div,
        "round-off cannot reach 1e-8 before ln(1e-8/(eps lx))/lambda_max; an earlier jump is a real difference",
    ));
    let fmax = scale_of(&fix.fx).max(scale_of(&fix.fy));
    let df_before = max_of(lag.diffs[..upto].iter(), |d| d.df.max(d.dt));
    out.push(Check::agreement(
        name,
        "forces+torques before divergence (lag mode)",
        f64::NAN,
        fmax,
        df_before,
        // forces follow positions: k_n (1 + 6) times the position threshold, plus round-off
        7.0 * scene.contact.kn.max(scene.contact.kt) * DIVERGENCE_THRESHOLD + force_tol(fmax),
        "before divergence |dr| <= 1e-8, so |df| <= 6 contacts x k 1e-8 (+ k|dv|) plus round-off",
    ));

    // the engine's default timing (no lag): a different trajectory from step 1 on
    let def = run_trajectory(scene, fix, map, false, None, skin)?;
    if sheared {
        let def_div = def.diffs.iter().position(|d| d.dr > DIVERGENCE_THRESHOLD).map(|f| f as f64 * k).unwrap_or(scene.steps as f64 + k);
        out.push(Check::deviation(
            name,
            "XFAIL divergence step without the tilt lag (engine) vs with it",
            def_div,
            div_step,
            div_step - def_div,
            0.0,
            div_step,
            "without the lag a contact across y sees an offset larger by gamma_dot ly dt: the trajectory leaves LAMMPS's earlier",
        ));
    }
    // time averages over frames 1.. of the default engine vs LAMMPS
    let nn = scene.particles.id.len() as f64;
    let lz: Vec<f64> = fix.n_contacts.iter().map(|&c| 2.0 * c as f64 / nn).collect();
    for (obs, e, l) in [
        ("<sigma> (engine default timing)", &def.sigma, &fix.sigma),
        ("<pressure> (engine default timing)", &def.pressure, &fix.pressure),
        ("<z> (engine default timing)", &def.z, &lz),
    ] {
        let me = stats::mean_error(&e[1..], BLOCKS);
        let ml = stats::mean_error(&l[1..], BLOCKS);
        let sem = (me.sem * me.sem + ml.sem * ml.sem).sqrt();
        out.push(Check::agreement(
            name,
            obs,
            me.mean,
            ml.mean,
            me.mean - ml.mean,
            STAT_SIGMAS * sem,
            &format!("3 combined standard errors from {BLOCKS} block means (plateau: engine {}, LAMMPS {})", me.plateau, ml.plateau),
        ));
    }
    Ok(out)
}

/// The table of `fricjam validate`.
pub fn table(checks: &[Check]) -> String {
    let fmt = |v: f64| if v.is_nan() { "-".to_string() } else { format!("{v:.6e}") };
    let mut s = format!("{:<36} {:<62} {:>13} {:>13} {:>11} {:>19} {}\n", "scene", "observable", "engine", "LAMMPS", "difference", "tolerance", "verdict");
    for c in checks {
        s += &format!(
            "{:<36} {:<62} {:>13} {:>13} {:>11} {:>19} {}\n",
            c.scene,
            c.observable,
            fmt(c.engine),
            fmt(c.lammps),
            if c.difference.is_nan() { "-".to_string() } else { format!("{:.3e}", c.difference) },
            c.tolerance_text(),
            c.verdict()
        );
    }
    s
}

/// Scene files to validate: the named ones (a name or a path) or every scene in `dir`.
pub fn scene_paths(dir: &Path, names: &[String]) -> Result<Vec<PathBuf>> {
    if names.is_empty() {
        let mut v: Vec<PathBuf> = std::fs::read_dir(dir)
            .map_err(|e| Error::data(dir.display(), format!("cannot list scenes: {e}")))?
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| p.extension().is_some_and(|x| x == "json"))
            .collect();
        v.sort();
        return Ok(v);
    }
    Ok(names
        .iter()
        .map(|n| {
            let p = PathBuf::from(n);
            if p.extension().is_some_and(|x| x == "json") || p.components().count() > 1 {
                p
            } else {
                dir.join(format!("{n}.json"))
            }
        })
        .collect())
}
