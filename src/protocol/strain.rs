//! The strain-controlled protocol (SPEC section 3): for each packing fraction, prepare a
//! packing, start with the streaming profile of the first rate, then for each rate of the
//! schedule shift the velocities to the new profile, wait `wait_strain`, and measure over
//! `measure_strain`; the configuration is carried from rate to rate, down and back up.
//!
//! Results are never lost: after every rate the result file (HDF5) and the CSV summary are
//! rewritten through a rename, and a checkpoint holding the complete state is written at
//! every rate's end and every `checkpoint_every_steps` inside a rate. `--resume` continues
//! from the checkpoint and gives the same results bit for bit.

use crate::checkpoint;
use crate::config::{Branch, RunConfig, StrainConfig};
use crate::io::{self, h5err};
use crate::measure;
use crate::prepare;
use crate::simulation::Simulation;
use crate::stats;
use crate::{Error, Result};
use std::path::{Path, PathBuf};

/// Summary of one rate.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize)]
pub struct RatePoint {
    pub branch: String,
    pub gamma_dot: f64,
    pub sigma: f64,
    pub sigma_sem: f64,
    pub sigma_plateau: bool,
    pub pressure: f64,
    pub pressure_sem: f64,
    pub z: f64,
    pub z_no_rattlers: f64,
    pub sliding_fraction: f64,
    pub temperature: f64,
    /// Bagnold viscosity eta = sigma / gamma_dot^2.
    pub eta: f64,
    pub steps: u64,
}

/// The time series behind one rate, and the velocity profile averaged over it.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct RateSeries {
    pub time: Vec<f64>,
    pub sigma: Vec<f64>,
    pub pressure: Vec<f64>,
    pub z: Vec<f64>,
    pub z_no_rattlers: Vec<f64>,
    pub sliding_fraction: Vec<f64>,
    pub temperature: Vec<f64>,
    pub profile_sum: Vec<f64>,
}

impl RateSeries {
    fn columns(&self) -> [(&'static str, &Vec<f64>); 8] {
        [
            ("time", &self.time),
            ("sigma", &self.sigma),
            ("pressure", &self.pressure),
            ("z", &self.z),
            ("z_no_rattlers", &self.z_no_rattlers),
            ("sliding_fraction", &self.sliding_fraction),
            ("temperature", &self.temperature),
            ("profile_sum", &self.profile_sum),
        ]
    }

    fn sample(&mut self, sim: &Simulation, bins: usize) {
        let s = measure::stress(sim);
        let c = measure::contacts(sim);
        self.time.push(sim.time);
        self.sigma.push(s.shear());
        self.pressure.push(s.pressure());
        self.z.push(c.z);
        self.z_no_rattlers.push(c.z_no_rattlers);
        self.sliding_fraction.push(c.sliding_fraction);
        self.temperature.push(measure::temperature(sim));
        let prof = measure::velocity_profile(sim, bins);
        if self.profile_sum.len() != bins {
            self.profile_sum = vec![0.0; bins];
        }
        for (acc, v) in self.profile_sum.iter_mut().zip(prof) {
            if v.is_finite() {
                *acc += v;
            }
        }
    }

    fn summary(&self, branch: Branch, rate: f64, blocks: usize, steps: u64) -> RatePoint {
        let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len().max(1) as f64;
        let s = stats::mean_error(&self.sigma, blocks);
        let p = stats::mean_error(&self.pressure, blocks);
        RatePoint {
            branch: branch.name().to_string(),
            gamma_dot: rate,
            sigma: s.mean,
            sigma_sem: s.sem,
            sigma_plateau: s.plateau,
            pressure: p.mean,
            pressure_sem: p.sem,
            z: mean(&self.z),
            z_no_rattlers: mean(&self.z_no_rattlers),
            sliding_fraction: mean(&self.sliding_fraction),
            temperature: mean(&self.temperature),
            eta: s.mean / (rate * rate),
            steps,
        }
    }
}

/// Where a sweep is: rate index in the schedule, stage and steps done in it.
#[derive(Clone, Debug, PartialEq)]
pub struct Cursor {
    pub rate_index: usize,
    pub measuring: bool,
    pub steps_done: u64,
}

/// Everything a sweep needs to continue: the checkpoint's content.
pub struct SweepState {
    pub phi: f64,
    pub seed: u64,
    pub sim: Simulation,
    pub cursor: Cursor,
    pub partial: RateSeries,
    pub finished: Vec<(RatePoint, RateSeries)>,
    /// Particle snapshots at each finished rate (x, y, vx, vy as rows), when asked for.
    pub snapshots: Vec<Vec<f64>>,
}

/// File names of one packing fraction's outputs in the run directory.
pub fn result_path(dir: &Path, phi: f64) -> PathBuf {
    dir.join(format!("phi_{phi:.5}.h5"))
}
pub fn checkpoint_path(dir: &Path, phi: f64) -> PathBuf {
    dir.join("checkpoints").join(format!("phi_{phi:.5}.ckpt.h5"))
}

/// Progress reporting (a bar on a terminal, plain lines otherwise).
pub trait Progress {
    fn advance(&self, steps: u64);
    fn rate_started(&self, phi: f64, branch: Branch, rate: f64);
    fn rate_finished(&self, phi: f64, point: &RatePoint, wall_s: f64);
}

/// No output (tests).
pub struct Quiet;
impl Progress for Quiet {
    fn advance(&self, _: u64) {}
    fn rate_started(&self, _: f64, _: Branch, _: f64) {}
    fn rate_finished(&self, _: f64, _: &RatePoint, _: f64) {}
}

fn steps_for(strain: f64, rate: f64, dt: f64) -> u64 {
    (strain / (rate * dt)).round().max(1.0) as u64
}

/// Total steps of one packing fraction's sweep (for the progress bar).
pub fn total_steps(s: &StrainConfig, dt: f64) -> u64 {
    s.schedule()
        .iter()
        .map(|&(_, r)| steps_for(s.wait_strain, r, dt) * (s.wait_strain > 0.0) as u64 + steps_for(s.measure_strain, r, dt))
        .sum()
}

/// A fresh sweep at packing fraction `phi`: prepared packing with the first rate's profile.
pub fn start(cfg: &RunConfig, phi: f64, seed: u64) -> Result<SweepState> {
    let s = cfg.strain.as_ref().ok_or_else(|| Error::invalid("strain", "missing", "a [strain] section is needed"))?;
    let first_rate = s.schedule()[0].1;
    let (mut p, mut b) = prepare::random_packing(cfg.system.n, phi, seed)?;
    b.shear_rate = first_rate;
    prepare::impose_profile(&mut p, first_rate);
    let sim = Simulation::new(p, b, cfg.contact, cfg.integration.dt, cfg.integration.skin)?;
    Ok(SweepState {
        phi,
        seed,
        sim,
        cursor: Cursor { rate_index: 0, measuring: false, steps_done: 0 },
        partial: RateSeries::default(),
        finished: Vec::new(),
        snapshots: Vec::new(),
    })
}

/// Run (or continue) the sweep to its end, writing results and checkpoints into `dir`.
pub fn run_sweep(cfg: &RunConfig, mut st: SweepState, dir: &Path, progress: &dyn Progress) -> Result<Vec<RatePoint>> {
    let s = cfg.strain.as_ref().expect("validated config has [strain]");
    let schedule = s.schedule();
    let dt = cfg.integration.dt;
    while st.cursor.rate_index < schedule.len() {
        let (branch, rate) = schedule[st.cursor.rate_index];
        let t_rate = std::time::Instant::now();
        if !st.cursor.measuring && st.cursor.steps_done == 0 {
            // entering a new rate: shift to its streaming profile (SPEC 3)
            st.sim.set_shear_rate(rate, s.shift_velocities);
            progress.rate_started(st.phi, branch, rate);
        }
        let wait = if s.wait_strain > 0.0 { steps_for(s.wait_strain, rate, dt) } else { 0 };
        let measure_steps = steps_for(s.measure_strain, rate, dt);
        let every = (measure_steps / s.samples_per_rate).max(1);
        loop {
            let stage_len = if st.cursor.measuring { measure_steps } else { wait };
            if st.cursor.steps_done >= stage_len {
                if st.cursor.measuring {
                    break;
                }
                st.cursor.measuring = true;
                st.cursor.steps_done = 0;
                continue;
            }
            // run to the next event (sample, progress tick, checkpoint, stage end) in one go:
            // a multi-step run is one parallel region
            let done = st.cursor.steps_done;
            let mut chunk = (stage_len - done).min(256 - done % 256).min(s.checkpoint_every_steps - done % s.checkpoint_every_steps);
            if st.cursor.measuring {
                chunk = chunk.min(every - done % every);
            }
            st.sim.run(chunk)?;
            st.cursor.steps_done += chunk;
            if st.cursor.measuring && st.cursor.steps_done.is_multiple_of(every) {
                st.partial.sample(&st.sim, s.profile_bins);
            }
            if st.cursor.steps_done.is_multiple_of(256) {
                progress.advance(256);
            }
            if st.cursor.steps_done.is_multiple_of(s.checkpoint_every_steps) {
                write_checkpoint(cfg, &st, dir)?;
            }
        }
        progress.advance(st.cursor.steps_done % 256);
        let point = st.partial.summary(branch, rate, s.blocks, wait + measure_steps);
        let series = std::mem::take(&mut st.partial);
        st.finished.push((point.clone(), series));
        if cfg.output.snapshots {
            st.snapshots.push(snapshot(&st.sim));
        }
        st.cursor = Cursor { rate_index: st.cursor.rate_index + 1, measuring: false, steps_done: 0 };
        write_results(cfg, &st, dir)?;
        write_checkpoint(cfg, &st, dir)?;
        progress.rate_finished(st.phi, &point, t_rate.elapsed().as_secs_f64());
    }
    Ok(st.finished.iter().map(|(p, _)| p.clone()).collect())
}

/// Wrapped positions and lab velocities in id order: rows x, y, vx, vy.
fn snapshot(sim: &Simulation) -> Vec<f64> {
    let p = &sim.particles;
    let idx = p.index_of_id();
    let mut out = Vec::with_capacity(4 * p.len());
    let mut rows = [Vec::new(), Vec::new(), Vec::new(), Vec::new()];
    for &k in &idx {
        let (mut x, mut y, mut vx) = (p.x[k], p.y[k], p.vx[k]);
        sim.boundary.wrap(&mut x, &mut y, &mut vx);
        rows[0].push(x);
        rows[1].push(y);
        rows[2].push(vx);
        rows[3].push(p.vy[k]);
    }
    for r in rows {
        out.extend(r);
    }
    out
}

const POINT_COLUMNS: [&str; 12] = [
    "gamma_dot",
    "sigma",
    "sigma_sem",
    "pressure",
    "pressure_sem",
    "z",
    "z_no_rattlers",
    "sliding_fraction",
    "temperature",
    "eta",
    "sigma_plateau",
    "steps",
];

fn point_column(p: &RatePoint, name: &str) -> f64 {
    match name {
        "gamma_dot" => p.gamma_dot,
        "sigma" => p.sigma,
        "sigma_sem" => p.sigma_sem,
        "pressure" => p.pressure,
        "pressure_sem" => p.pressure_sem,
        "z" => p.z,
        "z_no_rattlers" => p.z_no_rattlers,
        "sliding_fraction" => p.sliding_fraction,
        "temperature" => p.temperature,
        "eta" => p.eta,
        "sigma_plateau" => p.sigma_plateau as u8 as f64,
        "steps" => p.steps as f64,
        _ => f64::NAN,
    }
}

/// The result file of one packing fraction: provenance, flow curves, time series, snapshots.
fn write_results(cfg: &RunConfig, st: &SweepState, dir: &Path) -> Result<()> {
    let path = result_path(dir, st.phi);
    io::write_h5_atomically(&path, |root| write_result_content(cfg, st, root))?;
    write_summary_csv(cfg, dir)
}

fn write_result_content(cfg: &RunConfig, st: &SweepState, root: &hdf5::Group) -> Result<()> {
    io::write_provenance(root, cfg.seed, &cfg.to_toml())?;
    io::write_attr_u64(root, "preparation_seed", st.seed)?;
    io::write_attr_f64(root, "phi", st.phi)?;
    io::write_attr_u64(root, "n", cfg.system.n as u64)?;
    io::write_attr_f64(root, "box_side", st.sim.boundary.lx)?;
    io::write_attr_f64(root, "dt", st.sim.dt)?;
    let total = cfg.strain.as_ref().map(|s| s.schedule().len()).unwrap_or(0);
    io::write_attr_u64(root, "complete", (st.finished.len() == total) as u64)?;
    let fc = root.create_group("flow_curve").map_err(h5err("flow_curve"))?;
    for branch in [Branch::Down, Branch::Up] {
        let pts: Vec<&RatePoint> = st.finished.iter().map(|(p, _)| p).filter(|p| p.branch == branch.name()).collect();
        if pts.is_empty() {
            continue;
        }
        let g = fc.create_group(branch.name()).map_err(h5err(branch.name()))?;
        for col in POINT_COLUMNS {
            let v: Vec<f64> = pts.iter().map(|p| point_column(p, col)).collect();
            io::write_f64(&g, col, &v)?;
        }
    }
    let ts = root.create_group("timeseries").map_err(h5err("timeseries"))?;
    for (k, (p, series)) in st.finished.iter().enumerate() {
        let g = ts.create_group(&format!("{k:03}_{}", p.branch)).map_err(h5err("timeseries rate"))?;
        io::write_attr_f64(&g, "gamma_dot", p.gamma_dot)?;
        io::write_attr_str(&g, "branch", &p.branch)?;
        for (name, v) in series.columns() {
            if name == "profile_sum" {
                let n = series.time.len().max(1) as f64;
                let prof: Vec<f64> = v.iter().map(|s| s / n).collect();
                io::write_f64(&g, "profile_vx", &prof)?;
            } else {
                io::write_f64(&g, name, v)?;
            }
        }
    }
    if !st.snapshots.is_empty() {
        write_h5md(root, st)?;
    }
    Ok(())
}

/// Particle snapshots in the H5MD layout (/h5md, /particles/all/{box,position,velocity}).
fn write_h5md(root: &hdf5::Group, st: &SweepState) -> Result<()> {
    let h5md = root.create_group("h5md").map_err(h5err("h5md"))?;
    h5md.new_attr::<i32>().shape([2]).create("version").and_then(|a| a.write(&[1, 1])).map_err(h5err("h5md version"))?;
    let creator = h5md.create_group("creator").map_err(h5err("creator"))?;
    io::write_attr_str(&creator, "name", "fricjam")?;
    io::write_attr_str(&creator, "version", env!("CARGO_PKG_VERSION"))?;
    let all = root.create_group("particles").and_then(|g| g.create_group("all")).map_err(h5err("particles/all"))?;
    let bx = all.create_group("box").map_err(h5err("box"))?;
    bx.new_attr::<i32>().create("dimension").and_then(|a| a.write_scalar(&2)).map_err(h5err("dimension"))?;
    io::write_attr_str(&bx, "boundary", "periodic periodic (Lees-Edwards in y)")?;
    io::write_f64(&bx, "edges", &[st.sim.boundary.lx, st.sim.boundary.ly])?;
    let n = st.sim.particles.len();
    let frames = st.snapshots.len();
    let times: Vec<f64> = (0..frames).map(|k| k as f64).collect();
    for (name, rows) in [("position", [0usize, 1]), ("velocity", [2, 3])] {
        let g = all.create_group(name).map_err(h5err(name))?;
        let mut value = Vec::with_capacity(frames * n * 2);
        for snap in &st.snapshots {
            for k in 0..n {
                value.push(snap[rows[0] * n + k]);
                value.push(snap[rows[1] * n + k]);
            }
        }
        g.new_dataset::<f64>().shape([frames, n, 2]).create("value").and_then(|d| d.write_raw(&value)).map_err(h5err("value"))?;
        io::write_f64(&g, "rate_index", &times)?;
    }
    let by_id = st.sim.particles.index_of_id();
    let diam: Vec<f64> = by_id.iter().map(|&k| st.sim.particles.diameter(k)).collect();
    io::write_f64(&all, "diameter", &diam)
}

/// summary.csv of every finished rate of every packing fraction in the run directory.
pub fn write_summary_csv(cfg: &RunConfig, dir: &Path) -> Result<()> {
    let mut text = String::from("phi,branch,gamma_dot,sigma,sigma_sem,pressure,z,z_no_rattlers,sliding_fraction,temperature,eta,steps\n");
    for &phi in &cfg.system.phi {
        let path = result_path(dir, phi);
        if !path.exists() {
            continue;
        }
        for (branch, pts) in read_flow_curves(&path)? {
            for p in pts {
                text += &format!(
                    "{phi},{branch},{:.6e},{:.6e},{:.3e},{:.6e},{:.4},{:.4},{:.4},{:.6e},{:.6e},{}\n",
                    p.gamma_dot, p.sigma, p.sigma_sem, p.pressure, p.z, p.z_no_rattlers, p.sliding_fraction, p.temperature, p.eta, p.steps
                );
            }
        }
    }
    io::write_atomically(&dir.join("summary.csv"), text.as_bytes())
}

/// Both branches of a result file (missing branches are empty).
pub fn read_flow_curves(path: &Path) -> Result<Vec<(String, Vec<RatePoint>)>> {
    let file = io::open_h5(path)?;
    let mut out = Vec::new();
    for branch in ["down", "up"] {
        let Ok(g) = file.group(&format!("flow_curve/{branch}")) else {
            continue;
        };
        let col = |name: &str| io::read_f64(&g, name, path);
        let gd = col("gamma_dot")?;
        let cols: Vec<Vec<f64>> = POINT_COLUMNS.iter().map(|c| col(c)).collect::<Result<_>>()?;
        let pts = (0..gd.len())
            .map(|k| RatePoint {
                branch: branch.to_string(),
                gamma_dot: cols[0][k],
                sigma: cols[1][k],
                sigma_sem: cols[2][k],
                pressure: cols[3][k],
                pressure_sem: cols[4][k],
                z: cols[5][k],
                z_no_rattlers: cols[6][k],
                sliding_fraction: cols[7][k],
                temperature: cols[8][k],
                eta: cols[9][k],
                sigma_plateau: cols[10][k] != 0.0,
                steps: cols[11][k] as u64,
            })
            .collect();
        out.push((branch.to_string(), pts));
    }
    Ok(out)
}

fn write_series(g: &hdf5::Group, series: &RateSeries) -> Result<()> {
    for (name, v) in series.columns() {
        io::write_f64(g, name, v)?;
    }
    Ok(())
}

fn read_series(g: &hdf5::Group, file: &Path) -> Result<RateSeries> {
    let f = |n: &str| io::read_f64(g, n, file);
    Ok(RateSeries {
        time: f("time")?,
        sigma: f("sigma")?,
        pressure: f("pressure")?,
        z: f("z")?,
        z_no_rattlers: f("z_no_rattlers")?,
        sliding_fraction: f("sliding_fraction")?,
        temperature: f("temperature")?,
        profile_sum: f("profile_sum")?,
    })
}

/// The complete sweep state, atomically.
pub fn write_checkpoint(cfg: &RunConfig, st: &SweepState, dir: &Path) -> Result<()> {
    let path = checkpoint_path(dir, st.phi);
    std::fs::create_dir_all(path.parent().unwrap())?;
    io::write_h5_atomically(&path, |root| write_checkpoint_content(cfg, st, root))
}

fn write_checkpoint_content(cfg: &RunConfig, st: &SweepState, root: &hdf5::Group) -> Result<()> {
    io::write_provenance(root, cfg.seed, &cfg.to_toml())?;
    io::write_attr_f64(root, "phi", st.phi)?;
    io::write_attr_u64(root, "preparation_seed", st.seed)?;
    io::write_attr_u64(root, "rate_index", st.cursor.rate_index as u64)?;
    io::write_attr_u64(root, "measuring", st.cursor.measuring as u64)?;
    io::write_attr_u64(root, "steps_done", st.cursor.steps_done)?;
    let g = root.create_group("state").map_err(h5err("state"))?;
    checkpoint::write_simulation(&g, &st.sim)?;
    write_series(&root.create_group("partial").map_err(h5err("partial"))?, &st.partial)?;
    let fin = root.create_group("finished").map_err(h5err("finished"))?;
    for (k, (p, series)) in st.finished.iter().enumerate() {
        let g = fin.create_group(&format!("{k:03}")).map_err(h5err("finished rate"))?;
        io::write_attr_str(&g, "point", &serde_json::to_string(p).map_err(|e| Error::Other(e.to_string()))?)?;
        write_series(&g, series)?;
    }
    let snaps: Vec<f64> = st.snapshots.iter().flatten().cloned().collect();
    io::write_f64(root, "snapshots", &snaps)?;
    io::write_attr_u64(root, "snapshot_count", st.snapshots.len() as u64)
}

#[derive(serde::Deserialize)]
struct PointJson {
    branch: String,
    gamma_dot: f64,
    sigma: f64,
    sigma_sem: f64,
    sigma_plateau: bool,
    pressure: f64,
    pressure_sem: f64,
    z: f64,
    z_no_rattlers: f64,
    sliding_fraction: f64,
    temperature: f64,
    eta: f64,
    steps: u64,
}

/// Read a checkpoint written by [`write_checkpoint`].
pub fn read_checkpoint(path: &Path) -> Result<SweepState> {
    let file = io::open_h5(path)?;
    let root: &hdf5::Group = &file;
    let u = |name: &str| {
        root.attr(name)
            .and_then(|a| a.read_scalar::<u64>())
            .map_err(|e| Error::data(path.display(), format!("checkpoint attribute {name}: {e}")))
    };
    let sim = checkpoint::read_simulation(&root.group("state").map_err(|e| Error::data(path.display(), format!("no state group: {e}")))?, path)?;
    let partial = read_series(&root.group("partial").map_err(|e| Error::data(path.display(), e.to_string()))?, path)?;
    let fin = root.group("finished").map_err(|e| Error::data(path.display(), e.to_string()))?;
    let mut names = fin.member_names().map_err(|e| Error::data(path.display(), e.to_string()))?;
    names.sort();
    let mut finished = Vec::new();
    for name in names {
        let g = fin.group(&name).map_err(|e| Error::data(path.display(), e.to_string()))?;
        let pj: PointJson = serde_json::from_str(&io::read_attr_str(&g, "point", path)?)
            .map_err(|e| Error::data(path.display(), format!("finished rate {name}: {e}")))?;
        let p = RatePoint {
            branch: pj.branch,
            gamma_dot: pj.gamma_dot,
            sigma: pj.sigma,
            sigma_sem: pj.sigma_sem,
            sigma_plateau: pj.sigma_plateau,
            pressure: pj.pressure,
            pressure_sem: pj.pressure_sem,
            z: pj.z,
            z_no_rattlers: pj.z_no_rattlers,
            sliding_fraction: pj.sliding_fraction,
            temperature: pj.temperature,
            eta: pj.eta,
            steps: pj.steps,
        };
        finished.push((p, read_series(&g, path)?));
    }
    let snaps = io::read_f64(root, "snapshots", path)?;
    let count = u("snapshot_count")? as usize;
    // `count` snapshots of equal length: a file whose dataset does not split so is damaged
    let snapshots = match snaps.len().checked_div(count) {
        None => Vec::new(),
        Some(len) if len > 0 && len * count == snaps.len() => snaps.chunks(len).map(|c| c.to_vec()).collect(),
        Some(_) => return Err(Error::data(path.display(), format!("checkpoint attribute snapshot_count = {count} does not divide the {} values of dataset snapshots; the checkpoint is damaged: delete it to run this packing fraction again from its start", snaps.len()))),
    };
    Ok(SweepState {
        phi: io::read_attr_f64(root, "phi", path)?,
        seed: u("preparation_seed")?,
        sim,
        cursor: Cursor { rate_index: u("rate_index")? as usize, measuring: u("measuring")? != 0, steps_done: u("steps_done")? },
        partial,
        finished,
        snapshots,
    })
}

/// Run every packing fraction of a strain-controlled configuration into `dir`, resuming
/// from checkpoints where they exist (`resume`) and skipping finished packing fractions.
pub fn run_all(cfg: &RunConfig, dir: &Path, resume: bool, progress: &dyn Progress) -> Result<()> {
    std::fs::create_dir_all(dir).map_err(|e| Error::data(dir.display(), format!("cannot create run directory: {e}")))?;
    io::write_atomically(&dir.join("config.toml"), cfg.to_toml().as_bytes())?;
    for (k, &phi) in cfg.system.phi.iter().enumerate() {
        let ckpt = checkpoint_path(dir, phi);
        let state = if resume && ckpt.exists() {
            let st = read_checkpoint(&ckpt)?;
            if st.cursor.rate_index >= cfg.strain.as_ref().unwrap().schedule().len() {
                continue; // this packing fraction is finished
            }
            st
        } else {
            start(cfg, phi, cfg.seed + k as u64)?
        };
        run_sweep(cfg, state, dir, progress)?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::{PointJson, RatePoint};
    use rand::{Rng, SeedableRng};

    /// A finished rate goes into a checkpoint as JSON; a resumed sweep must read back the same
    /// bits (serde_json's default float parser may be one unit in the last place off).
    #[test]
    fn a_finished_rate_reads_back_from_its_json_bit_for_bit() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        for _ in 0..20_000 {
            let mut v = || rng.gen::<f64>() * 10f64.powi(rng.gen_range(-12..3));
            let p = RatePoint { branch: "down".into(), gamma_dot: v(), sigma: v(), sigma_sem: v(), sigma_plateau: true, pressure: v(), pressure_sem: v(), z: v(), z_no_rattlers: v(), sliding_fraction: v(), temperature: v(), eta: v(), steps: 7 };
            let back: PointJson = serde_json::from_str(&serde_json::to_string(&p).unwrap()).unwrap();
            let bits = |q: [f64; 10]| q.map(f64::to_bits);
            assert_eq!(
                bits([back.gamma_dot, back.sigma, back.sigma_sem, back.pressure, back.pressure_sem, back.z, back.z_no_rattlers, back.sliding_fraction, back.temperature, back.eta]),
                bits([p.gamma_dot, p.sigma, p.sigma_sem, p.pressure, p.pressure_sem, p.z, p.z_no_rattlers, p.sliding_fraction, p.temperature, p.eta]),
                "{p:?}"
            );
        }
    }
}
