//! Scenes: one JSON description of a small run, read by the engine and by the LAMMPS driver
//! (`reference/driver.py`; the format is documented in reference/SCENES.md).
//!
//! Scene ids are LAMMPS atom ids (>= 1); the engine's particle ids are their positions in the
//! scene's arrays (0-based), so `scene id = ids[engine id]`.

use crate::boundary::LeesEdwards;
use crate::contact::ContactLaw;
use crate::simulation::Simulation;
use crate::state::Particles;
use crate::{Error, Result};
use serde::{Deserialize, Serialize};
use std::path::Path;

#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct SceneBox {
    pub lx: f64,
    pub ly: f64,
}

#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct SceneParticles {
    pub id: Vec<i64>,
    pub x: Vec<f64>,
    pub y: Vec<f64>,
    pub vx: Vec<f64>,
    pub vy: Vec<f64>,
    pub omega: Vec<f64>,
    pub diameter: Vec<f64>,
}

#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct Scene {
    pub name: String,
    #[serde(default)]
    pub description: String,
    #[serde(rename = "box")]
    pub box_: SceneBox,
    pub shear_rate: f64,
    #[serde(default)]
    pub initial_strain: f64,
    pub contact: ContactLaw,
    pub dt: f64,
    pub steps: u64,
    pub output_every: u64,
    pub particles: SceneParticles,
}

impl Scene {
    pub fn load(path: &Path) -> Result<Scene> {
        let text = std::fs::read_to_string(path)
            .map_err(|e| Error::data(path.display(), format!("cannot read scene: {e}")))?;
        let scene: Scene = serde_json::from_str(&text)
            .map_err(|e| Error::data(path.display(), format!("not a valid scene (see reference/SCENES.md): {e}")))?;
        scene.validate().map_err(|e| Error::data(path.display(), e.to_string()))?;
        Ok(scene)
    }

    pub fn save(&self, path: &Path) -> Result<()> {
        let text = serde_json::to_string_pretty(self).map_err(|e| Error::Other(e.to_string()))?;
        crate::io::write_atomically(path, text.as_bytes())
    }

    pub fn validate(&self) -> Result<()> {
        let p = &self.particles;
        let n = p.id.len();
        for (name, len) in [
            ("particles.x", p.x.len()),
            ("particles.y", p.y.len()),
            ("particles.vx", p.vx.len()),
            ("particles.vy", p.vy.len()),
            ("particles.omega", p.omega.len()),
            ("particles.diameter", p.diameter.len()),
        ] {
            if len != n {
                return Err(Error::invalid(name, format!("{len} entries"), format!("must have as many entries as particles.id ({n})")));
            }
        }
        if n == 0 {
            return Err(Error::invalid("particles.id", "[]", "a scene needs at least one particle"));
        }
        if !(self.box_.lx > 0.0 && self.box_.ly > 0.0) {
            return Err(Error::invalid("box", format!("{} x {}", self.box_.lx, self.box_.ly), "lx and ly must be > 0"));
        }
        if p.diameter.iter().any(|&d| !(d > 0.0)) {
            return Err(Error::invalid("particles.diameter", "a value <= 0", "diameters must be > 0"));
        }
        if self.output_every == 0 {
            return Err(Error::invalid("output_every", 0, "must be >= 1"));
        }
        if !(self.dt.is_finite() && self.dt > 0.0) {
            return Err(Error::invalid("dt", self.dt, "must be finite and > 0"));
        }
        for (name, v) in [("shear_rate", self.shear_rate), ("initial_strain", self.initial_strain)] {
            if !v.is_finite() {
                return Err(Error::invalid(name, v, "must be finite"));
            }
        }
        for (name, values) in [("particles.x", &p.x), ("particles.y", &p.y), ("particles.vx", &p.vx), ("particles.vy", &p.vy), ("particles.omega", &p.omega)] {
            if let Some(k) = values.iter().position(|v| !v.is_finite()) {
                return Err(Error::invalid(&format!("{name}[{k}]"), values[k], "must be finite"));
            }
        }
        // LAMMPS and the comparison both match particles by id
        let mut ids = p.id.clone();
        ids.sort_unstable();
        if let Some(w) = ids.windows(2).find(|w| w[0] == w[1]) {
            return Err(Error::invalid("particles.id", w[0], "ids must be distinct (each appears once)"));
        }
        self.contact.validate()
    }

    /// The scene's initial state as an engine run (LAMMPS conventions: springs not advanced
    /// in the initial force evaluation).
    pub fn simulation(&self, skin: f64) -> Result<Simulation> {
        let p = &self.particles;
        let mut particles = Particles::from_positions(p.x.clone(), p.y.clone(), &p.diameter);
        particles.vx = p.vx.clone();
        particles.vy = p.vy.clone();
        particles.omega = p.omega.clone();
        let mut b = LeesEdwards::new(self.box_.lx, self.box_.ly, self.shear_rate);
        b.offset = self.initial_strain * self.box_.ly;
        Simulation::new(particles, b, self.contact, self.dt, skin)
    }

    /// A scene from an engine state (positions wrapped, ids 1..N in engine id order).
    pub fn from_simulation(sim: &Simulation, name: &str, description: &str, steps: u64, output_every: u64) -> Scene {
        let p = &sim.particles;
        let by_id = p.index_of_id();
        let b = &sim.boundary;
        let mut sp = SceneParticles {
            id: Vec::new(),
            x: Vec::new(),
            y: Vec::new(),
            vx: Vec::new(),
            vy: Vec::new(),
            omega: Vec::new(),
            diameter: Vec::new(),
        };
        for (id, &k) in by_id.iter().enumerate() {
            let (mut x, mut y, mut vx) = (p.x[k], p.y[k], p.vx[k]);
            b.wrap(&mut x, &mut y, &mut vx);
            sp.id.push(id as i64 + 1);
            sp.x.push(x);
            sp.y.push(y);
            sp.vx.push(vx);
            sp.vy.push(p.vy[k]);
            sp.omega.push(p.omega[k]);
            sp.diameter.push(p.diameter(k));
        }
        Scene {
            name: name.to_string(),
            description: description.to_string(),
            box_: SceneBox { lx: b.lx, ly: b.ly },
            shear_rate: b.shear_rate,
            initial_strain: b.offset.rem_euclid(b.lx) / b.ly,
            contact: sim.law,
            dt: sim.dt,
            steps,
            output_every,
            particles: sp,
        }
    }
}

/// How to write a many-body scene with the engine (`fricjam scene generate`): a relaxed random
/// packing of the paper's mixture, the streaming profile imposed, `preshear_steps` of engine
/// dynamics so that contacts, springs-in-flight velocities and spins exist, then the state as
/// a scene. The Lees-Edwards offset at the end of the pre-shear is `initial_strain * ly`
/// (mod lx): the packing is relaxed again at the shifted start offset, so no overlap is
/// created by moving the boundary.
#[derive(Clone, Debug)]
pub struct SceneRequest {
    pub name: String,
    pub n: usize,
    pub phi: f64,
    pub rate: f64,
    pub mu: f64,
    pub seed: u64,
    pub dt: f64,
    pub initial_strain: f64,
    pub preshear_steps: u64,
    pub steps: u64,
    pub output_every: u64,
}

pub fn generate(req: &SceneRequest) -> Result<Scene> {
    let (mut p, mut b) = crate::prepare::random_packing(req.n, req.phi, req.seed)?;
    if !req.initial_strain.is_finite() {
        return Err(Error::invalid("initial-strain", req.initial_strain, "must be finite"));
    }
    let start = (req.initial_strain - req.rate * req.preshear_steps as f64 * req.dt) * b.ly;
    b.offset = start.rem_euclid(b.lx);
    if b.offset != 0.0 {
        let relaxed = crate::prepare::relax(p, b, 20_000)?;
        p = relaxed.0;
        b = relaxed.1;
    }
    b.shear_rate = req.rate;
    crate::prepare::impose_profile(&mut p, req.rate);
    let law = ContactLaw { mu: req.mu, ..ContactLaw::default() };
    let mut sim = Simulation::new(p, b, law, req.dt, crate::simulation::DEFAULT_SKIN)?;
    sim.run(req.preshear_steps)?;
    let description = format!(
        "{} disks (paper mixture 0.7/0.8/0.9/1.0), phi = {}, gamma_dot = {}, mu = {}, seed {}: relaxed random packing, streaming profile, {} engine steps of pre-shear; written by `fricjam scene generate` (fricjam {})",
        req.n, req.phi, req.rate, req.mu, req.seed, req.preshear_steps, crate::io::git_revision()
    );
    let mut scene = Scene::from_simulation(&sim, &req.name, &description, req.steps, req.output_every);
    // from_simulation computes offset/ly; keep the requested value when it is the same offset
    let want = req.initial_strain * scene.box_.ly;
    if (want.rem_euclid(scene.box_.lx) - sim.boundary.offset.rem_euclid(sim.boundary.lx)).abs() < 1e-9 {
        scene.initial_strain = req.initial_strain;
    }
    scene.validate()?;
    Ok(scene)
}

#[cfg(test)]
mod tests {
    use super::Scene;
    use std::path::Path;

    fn chain() -> Scene {
        Scene::load(&Path::new(env!("CARGO_MANIFEST_DIR")).join("fixtures/scenes/chain3.json")).unwrap()
    }

    #[test]
    fn a_scene_that_cannot_run_names_its_field() {
        let mut cases: Vec<(Scene, &str)> = Vec::new();
        let mut s = chain();
        s.dt = 0.0;
        cases.push((s, "dt"));
        let mut s = chain();
        s.particles.vx[1] = f64::NAN;
        cases.push((s, "particles.vx[1]"));
        let mut s = chain();
        s.particles.id[2] = s.particles.id[0];
        cases.push((s, "particles.id"));
        let mut s = chain();
        s.shear_rate = f64::INFINITY;
        cases.push((s, "shear_rate"));
        for (scene, field) in cases {
            let e = scene.validate().unwrap_err().to_string();
            assert!(e.contains(&format!("invalid {field} ")), "{field}: {e}");
        }
        chain().validate().unwrap();
    }
}
