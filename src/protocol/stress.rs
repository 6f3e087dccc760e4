//! Stress-controlled shear between rough walls (SPEC sections 4 and 7; the paper's Figs. 3,
//! 4 and 6): the configuration, one (phi, sigma, sample) point, and resumable sweeps.
//!
//! A point: a random packing at phi (seeded by the master seed, phi and the sample index) is
//! sheared with Lees-Edwards boundaries at its phi's `start_rate` (the largest rate of the inertial
//! branch) for `start_strain`, then walls are frozen in ([`crate::walls`]) and the top wall is
//! driven by sigma L e_x for at most `t_run`. Recorded: gamma_dot(t) = V / h every step for the
//! jamming criterion and every `sample_interval` in the file, with the bulk stress, pressure,
//! coordination and temperature; velocity and stress profiles averaged over
//! `profile_interval` windows.
//!
//! tau_jam: the point is jammed once |gamma_dot| < `jam_threshold` has held for `jam_window`
//! time units; tau_jam is the start of that window (SPEC 7). With `jam_average` > 0 the
//! signal is the mean rate over the last `jam_average` instead (robust to the wall ringing on
//! a jammed packing, see that field). A point that never jams gets
//! tau_jam = t_run (the cut-off of the paper's Fig. 4) and `jammed = false`.
//!
//! Flow curve (Fig. 6): the time average of gamma_dot over the flowing part of each series,
//! [f t_flow, t_flow) with t_flow = tau_jam (or t_run) and f = `flow_skip_fraction`.
//!
//! Sweeps: points are numbered phi-major, then sample, then sigma (so consecutive points share
//! the start state, which is computed once). Each finished point is one HDF5 file written
//! atomically to OUT/points/; a rerun skips points whose file exists and was made with the same
//! point configuration (a file from a different configuration is an error, never silently
//! reused). `PointSelection` runs one point or a shard, so points can be run as independent
//! processes. The summary (CSV and HDF5) is written from whatever point files exist.
//!
//! A point whose run fails (its state goes non-finite, or a bulk disk gets behind a wall)
//! does not stop the sweep: it is written as `<point>.failed.h5` (the message and the series
//! so far), listed in `summary_failed.csv`, counted in the grid's `samples_failed`, and
//! skipped by a rerun (the run is deterministic; remove the file to run it again). The CLI
//! exits with code 1 when the output holds failed points.

use crate::contact::ContactLaw;
use crate::io;
use crate::prepare;
use crate::simulation::{Simulation, DEFAULT_SKIN};
use crate::stats;
use crate::walls::{self, WallSystem, DEFAULT_WALL_THICKNESS};
use crate::{Error, Result};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Bulk layer (between the wall layers) must be at least this many largest diameters thick:
/// with fewer there is no bulk whose stress profile could be measured.
pub const MIN_BULK_THICKNESS: f64 = 4.0;

/// `stress.start_rate`: the Lees-Edwards rate of the start state, one for every phi or one per
/// phi. SPEC 4 starts each phi from the largest rate of its inertial branch in the
/// strain-controlled runs, which `fricjam analyze` prints, for those runs, as a per-phi value
/// ready to paste (`analysis::transitions::largest_inertial_rate`).
///
/// In TOML a number (`start_rate = 1e-4`) or a list of `[phi, rate]` pairs
/// (`start_rate = [[0.79, 1.78e-4], [0.80, 1e-4]]`), one pair for each phi of `system.phi`.
#[derive(Clone, Debug, PartialEq)]
pub enum StartRate {
    /// The same rate at every phi.
    Uniform(f64),
    /// `(phi, rate)` pairs; a phi is matched by its exact value in `system.phi`.
    PerPhi(Vec<(f64, f64)>),
}

impl StartRate {
    /// The start rate at `phi` (an error names the missing phi and the phis given).
    pub fn at(&self, phi: f64) -> Result<f64> {
        match self {
            StartRate::Uniform(rate) => Ok(*rate),
            StartRate::PerPhi(pairs) => pairs.iter().find(|p| p.0 == phi).map(|p| p.1).ok_or_else(|| {
                let given: Vec<String> = pairs.iter().map(|p| p.0.to_string()).collect();
                Error::invalid(
                    "stress.start_rate",
                    format!("[phi, rate] pairs for phi = {}", given.join(", ")),
                    format!("needs a pair for phi = {phi} (each phi of system.phi, written with the same value)"),
                )
            }),
        }
    }

    /// Every rate given, with the phi it belongs to (None for a uniform rate).
    fn entries(&self) -> Vec<(Option<f64>, f64)> {
        match self {
            StartRate::Uniform(rate) => vec![(None, *rate)],
            StartRate::PerPhi(pairs) => pairs.iter().map(|&(phi, rate)| (Some(phi), rate)).collect(),
        }
    }
}

impl Default for StartRate {
    /// 1e-4: at phi = 0.7975, N = 1024 the strain-controlled stress is 3.2e-4 (z = 2.4,
    /// inertial) at 1e-4 and 1.6e-3 (z = 3.0, plastic) at 3e-4 (SPEC 3 puts the drop at a few
    /// 1e-4); at N = 8000, phi = 0.79 the inertial branch of the decreasing sweep begins at
    /// 1.78e-4 (docs/results/strain_n8000).
    fn default() -> Self {
        StartRate::Uniform(1e-4)
    }
}

impl Serialize for StartRate {
    fn serialize<S: serde::Serializer>(&self, s: S) -> std::result::Result<S::Ok, S::Error> {
        match self {
            StartRate::Uniform(rate) => s.serialize_f64(*rate),
            StartRate::PerPhi(pairs) => {
                let arrays: Vec<[f64; 2]> = pairs.iter().map(|&(phi, rate)| [phi, rate]).collect();
                arrays.serialize(s)
            }
        }
    }
}

impl<'de> Deserialize<'de> for StartRate {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> std::result::Result<Self, D::Error> {
        struct Visitor;
        impl<'de> serde::de::Visitor<'de> for Visitor {
            type Value = StartRate;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("a rate (a number) or a list of [phi, rate] pairs, e.g. [[0.79, 1.78e-4], [0.80, 1e-4]]")
            }
            fn visit_f64<E: serde::de::Error>(self, v: f64) -> std::result::Result<StartRate, E> {
                Ok(StartRate::Uniform(v))
            }
            fn visit_i64<E: serde::de::Error>(self, v: i64) -> std::result::Result<StartRate, E> {
                Ok(StartRate::Uniform(v as f64))
            }
            fn visit_u64<E: serde::de::Error>(self, v: u64) -> std::result::Result<StartRate, E> {
                Ok(StartRate::Uniform(v as f64))
            }
            fn visit_seq<A: serde::de::SeqAccess<'de>>(self, mut seq: A) -> std::result::Result<StartRate, A::Error> {
                let mut pairs = Vec::new();
                while let Some([phi, rate]) = seq.next_element::<[f64; 2]>()? {
                    pairs.push((phi, rate));
                }
                Ok(StartRate::PerPhi(pairs))
            }
        }
        d.deserialize_any(Visitor)
    }
}

/// The `[stress]` section of a configuration.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct StressProtocol {
    /// Imposed shear stresses (>= 0).
    pub sigma: Vec<f64>,
    /// Initial configurations per (phi, sigma) point (tau_jam is averaged over them).
    pub samples: usize,
    /// Wall layer thickness in units of d_max. Default 1.5: about two disks thick, most disks
    /// left in the bulk (see `crate::walls`). At N = 8000, phi = 0.7975 a bulk disk got
    /// through it at sigma = 4.6e-3 and 1e-2; the paper presets use 2.5, which held there.
    pub wall_thickness: f64,
    /// Lees-Edwards rate of the start state: the largest rate of the inertial branch, one for
    /// all phi or one per phi ([`StartRate`], whose default says why 1e-4). 0 starts from the
    /// packing at rest.
    pub start_rate: StartRate,
    /// Strain sheared at `start_rate` before the walls are frozen. Default 1: the waiting
    /// strain of the strain-controlled protocol (SPEC 3), long enough for the profile to form.
    pub start_strain: f64,
    /// Run length T_run. Default 4e4: the T of the paper's Fig. 4 (a comment in its source).
    pub t_run: f64,
    /// Jammed when |gamma_dot| < jam_threshold for `jam_window`. Default 1e-6: two decades
    /// below the slowest inertial flow probed (sqrt(sigma/eta) = 1.8e-5 at sigma = 1e-5,
    /// eta = 3e4) and far above the creep of an elastically held wall.
    pub jam_threshold: f64,
    /// Default 1e3 time units: longer than the elastic ringing of the wall on the packing
    /// (periods ~ 2 pi sqrt(M / k L) ~ 10) and than the dips of slow inertial flow, short next to t_run.
    pub jam_window: f64,
    /// Averaging time tau_a of the jamming signal. 0 (default, SPEC 7): the instantaneous
    /// gamma_dot. tau_a > 0: the mean rate over the last tau_a, (gamma(t) - gamma(t - tau_a)) / tau_a,
    /// and tau_jam is then the start of the quiet window minus tau_a. Why: a packing that jams
    /// leaves the top wall ringing on it (measured at phi = 0.7975, N = 1024: period ~200,
    /// amplitude 1e-4 in gamma_dot decaying only ~e-fold per 1700 time units), so the
    /// instantaneous criterion times the ringing's decay, not the end of the flow; a mean over a
    /// few periods does not see a bounded oscillation.
    pub jam_average: f64,
    /// Stop a point once it is jammed (the rest of the series would be a packing at rest).
    /// Default true: it saves nearly all the time in the jammed region.
    pub stop_when_jammed: bool,
    /// Time between recorded samples. Default 1: 4e4 samples per point, fine next to the
    /// jam window (the criterion itself is checked every step).
    pub sample_interval: f64,
    /// Window of the averaged velocity and stress profiles. Default 100 time units.
    pub profile_interval: f64,
    /// Slabs of the gap for the profiles. Default 8 (a slab is then ~3 disks thick at N = 1024).
    pub profile_bins: usize,
    /// The flow average skips this fraction of the flowing part (memory of the start).
    /// Default 0.1.
    pub flow_skip_fraction: f64,
    /// Bagnold coefficient eta (sigma = eta gamma_dot^2 on the inertial branch) used only to
    /// check `jam_threshold`: a sigma whose inertial rate sqrt(sigma/eta) is below the threshold
    /// is rejected (slow inertial flow would be called jammed), within 10x it is warned about.
    /// Default 3e4: measured at phi = 0.7975, N = 1024 (3.2e-4 / (1e-4)^2); eta grows with phi,
    /// so give the value at the densest phi of the sweep.
    pub inertial_eta: f64,
}

impl Default for StressProtocol {
    fn default() -> Self {
        StressProtocol {
            sigma: vec![1e-3],
            samples: 1,
            wall_thickness: DEFAULT_WALL_THICKNESS,
            start_rate: StartRate::default(),
            start_strain: 1.0,
            t_run: 4e4,
            jam_threshold: 1e-6,
            jam_window: 1e3,
            jam_average: 0.0,
            stop_when_jammed: true,
            sample_interval: 1.0,
            profile_interval: 100.0,
            profile_bins: 8,
            flow_skip_fraction: 0.1,
            inertial_eta: 3e4,
        }
    }
}

fn positive(name: &str, v: f64) -> Result<()> {
    if v > 0.0 && v.is_finite() {
        Ok(())
    } else {
        Err(Error::invalid(name, v, "must be finite and > 0"))
    }
}

impl StressProtocol {
    /// Field-by-field checks (each error names the field and the allowed range).
    pub fn validate(&self) -> Result<()> {
        if self.sigma.is_empty() {
            return Err(Error::invalid("stress.sigma", "[]", "give at least one imposed stress"));
        }
        for &s in &self.sigma {
            if !(s >= 0.0 && s.is_finite()) {
                return Err(Error::invalid("stress.sigma", s, "the imposed shear stress must be finite and >= 0"));
            }
        }
        if self.samples == 0 {
            return Err(Error::invalid("stress.samples", 0, "must be >= 1"));
        }
        if !(self.wall_thickness >= 1.0 && self.wall_thickness.is_finite()) {
            return Err(Error::invalid(
                "stress.wall_thickness",
                self.wall_thickness,
                "must be >= 1 (in d_max): a thinner layer has holes bulk disks escape through",
            ));
        }
        let entries = self.start_rate.entries();
        if entries.is_empty() {
            return Err(Error::invalid("stress.start_rate", "[]", "give a rate, or a [phi, rate] pair for each phi of system.phi"));
        }
        for (k, &(phi, rate)) in entries.iter().enumerate() {
            let at = phi.map_or(String::new(), |phi| format!(" (the pair for phi = {phi})"));
            if !(rate >= 0.0 && rate.is_finite()) {
                return Err(Error::invalid("stress.start_rate", rate, format!("must be finite and >= 0{at}")));
            }
            if rate == 0.0 && self.start_strain > 0.0 {
                return Err(Error::invalid("stress.start_strain", self.start_strain, format!("must be 0 when start_rate = 0{at}: no strain accrues at rest")));
            }
            if let Some(phi) = phi {
                if entries[..k].iter().any(|e| e.0 == Some(phi)) {
                    return Err(Error::invalid("stress.start_rate", phi, "gives this phi twice: one [phi, rate] pair for each phi"));
                }
            }
        }
        if !(self.start_strain >= 0.0 && self.start_strain.is_finite()) {
            return Err(Error::invalid("stress.start_strain", self.start_strain, "must be finite and >= 0"));
        }
        positive("stress.t_run", self.t_run)?;
        positive("stress.jam_threshold", self.jam_threshold)?;
        positive("stress.jam_window", self.jam_window)?;
        if self.jam_window >= self.t_run {
            return Err(Error::invalid(
                "stress.jam_window",
                self.jam_window,
                format!("must be < t_run = {} (otherwise nothing can be called jammed)", self.t_run),
            ));
        }
        if !(self.jam_average >= 0.0 && self.jam_average < self.t_run) {
            return Err(Error::invalid("stress.jam_average", self.jam_average, format!("must be in [0, t_run = {})", self.t_run)));
        }
        positive("stress.sample_interval", self.sample_interval)?;
        if self.sample_interval > self.jam_window {
            return Err(Error::invalid("stress.sample_interval", self.sample_interval, format!("must be <= jam_window = {}", self.jam_window)));
        }
        if !(self.profile_interval >= self.sample_interval && self.profile_interval.is_finite()) {
            return Err(Error::invalid("stress.profile_interval", self.profile_interval, format!("must be >= sample_interval = {}", self.sample_interval)));
        }
        if self.profile_bins == 0 || self.profile_bins > 1000 {
            return Err(Error::invalid("stress.profile_bins", self.profile_bins, "must be in 1..=1000"));
        }
        if !(self.flow_skip_fraction >= 0.0 && self.flow_skip_fraction < 1.0) {
            return Err(Error::invalid("stress.flow_skip_fraction", self.flow_skip_fraction, "must be in [0, 1)"));
        }
        positive("stress.inertial_eta", self.inertial_eta)?;
        for &s in &self.sigma {
            // sigma = 0: nothing flows, nothing to mislabel
            if s > 0.0 {
                let g = self.inertial_rate(s);
                if g < self.jam_threshold {
                    return Err(Error::invalid(
                        "stress.jam_threshold",
                        self.jam_threshold,
                        format!(
                            "must be below the inertial-branch rate sqrt(sigma/eta) = {g:.3e} of sigma = {s:e} (eta = {:e}): slow inertial flow would be called jammed",
                            self.inertial_eta
                        ),
                    ));
                }
            }
        }
        Ok(())
    }

    /// gamma_dot = sqrt(sigma / eta) on the inertial branch.
    pub fn inertial_rate(&self, sigma: f64) -> f64 {
        (sigma / self.inertial_eta).sqrt()
    }

    /// Non-fatal concerns: stresses whose inertial rate is within 10x of the jam threshold.
    pub fn warnings(&self) -> Vec<String> {
        self.sigma
            .iter()
            .filter(|&&s| s > 0.0 && self.inertial_rate(s) < 10.0 * self.jam_threshold)
            .map(|&s| {
                format!(
                    "stress.sigma = {s:e}: its inertial-branch rate sqrt(sigma/eta) = {:.2e} is within 10x of jam_threshold = {:e}; slow inertial flow may be called jammed",
                    self.inertial_rate(s),
                    self.jam_threshold
                )
            })
            .collect()
    }

    /// Checks that need the system: n and every phi, the gap between the wall layers.
    pub fn validate_for(&self, n: usize, phis: &[f64]) -> Result<()> {
        self.validate()?;
        let d = prepare::paper_diameters(n)?;
        if phis.is_empty() {
            return Err(Error::invalid("system.phi", "[]", "give at least one packing fraction"));
        }
        let d_max = d.iter().cloned().fold(0.0, f64::max);
        if let StartRate::PerPhi(pairs) = &self.start_rate {
            if let Some(&(extra, _)) = pairs.iter().find(|p| !phis.contains(&p.0)) {
                return Err(Error::invalid("stress.start_rate", extra, "names a phi that is not in system.phi: remove the pair or add the phi"));
            }
        }
        for &phi in phis {
            prepare::check_phi(phi)?;
            self.start_rate.at(phi)?;
            let l = prepare::box_side(&d, phi);
            let bulk = l - 2.0 * self.wall_thickness * d_max;
            if bulk < MIN_BULK_THICKNESS * d_max {
                return Err(Error::invalid(
                    "stress.wall_thickness",
                    self.wall_thickness,
                    format!(
                        "leaves a bulk layer of {bulk:.2} between the wall layers for n = {n}, phi = {phi} (L = {l:.2}); it must be >= {MIN_BULK_THICKNESS} d_max: use more disks or thinner walls"
                    ),
                ));
            }
        }
        Ok(())
    }
}

/// One point of a sweep.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct PointSpec {
    pub index: usize,
    pub phi: f64,
    pub sigma: f64,
    pub sample: usize,
    /// Seed of the packing (from the master seed, phi and the sample).
    pub seed: u64,
}

impl PointSpec {
    pub fn file_name(&self) -> String {
        format!("phi_{:.4}_sigma_{:.3e}_s{}.h5", self.phi, self.sigma, self.sample)
    }
    pub fn group_name(&self) -> String {
        format!("phi_{:.4}_sigma_{:.3e}_s{}", self.phi, self.sigma, self.sample)
    }
    /// The file of the point's failure, if it failed ([`PointFailure`]).
    pub fn failure_file_name(&self) -> String {
        format!("{}.failed.h5", self.group_name())
    }
}

/// SplitMix64 of the master seed, phi and the sample: the packing seed of a start state.
pub fn start_seed(master: u64, phi: f64, sample: usize) -> u64 {
    let mut z = master
        ^ phi.to_bits().wrapping_mul(0x9E37_79B9_7F4A_7C15)
        ^ (sample as u64).wrapping_mul(0xD1B5_4A32_D192_ED03);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// All points, phi-major, then sample, then sigma.
pub fn points(phis: &[f64], protocol: &StressProtocol, master_seed: u64) -> Vec<PointSpec> {
    let mut out = Vec::new();
    for &phi in phis {
        for sample in 0..protocol.samples {
            for &sigma in &protocol.sigma {
                out.push(PointSpec {
                    index: out.len(),
                    phi,
                    sigma,
                    sample,
                    seed: start_seed(master_seed, phi, sample),
                });
            }
        }
    }
    out
}

/// Which points this process runs.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum PointSelection {
    #[default]
    All,
    /// Only point K.
    One(usize),
    /// Shard k of m: the contiguous k-th of m equal blocks of points (contiguous, so a shard's
    /// points share start states).
    Shard { k: usize, m: usize },
}

impl PointSelection {
    pub fn contains(&self, index: usize, total: usize) -> bool {
        match *self {
            PointSelection::All => true,
            PointSelection::One(k) => index == k,
            PointSelection::Shard { k, m } => {
                let lo = k * total / m;
                let hi = (k + 1) * total / m;
                index >= lo && index < hi
            }
        }
    }

    pub fn validate(&self, total: usize) -> Result<()> {
        match *self {
            PointSelection::All => Ok(()),
            PointSelection::One(k) if k < total => Ok(()),
            PointSelection::One(k) => Err(Error::invalid("point", k, format!("must be in 0..{total}"))),
            PointSelection::Shard { k, m } if m > 0 && k < m => Ok(()),
            PointSelection::Shard { k, m } => Err(Error::invalid("points", format!("{k}/{m}"), "must be K/M with 0 <= K < M")),
        }
    }
}

/// The recorded series of one point.
#[derive(Clone, Debug, Default, Serialize)]
pub struct Series {
    pub t: Vec<f64>,
    pub gamma_dot: Vec<f64>,
    /// Accumulated strain: top-wall displacement / gap.
    pub strain: Vec<f64>,
    pub sigma_bulk: Vec<f64>,
    pub sigma_xy_bulk: Vec<f64>,
    /// -F_bulk,x / L_x: the stress the bulk exerts on the top wall.
    pub sigma_wall: Vec<f64>,
    pub pressure: Vec<f64>,
    pub z: Vec<f64>,
    pub temperature: Vec<f64>,
    /// Centre times of the profile windows.
    pub profile_t: Vec<f64>,
    /// Slab centres (of the measuring region between the innermost wall centres), measured
    /// from the bottom wall's centre line.
    pub profile_y: Vec<f64>,
    /// Row-major `[window][slab]`.
    pub vx_profile: Vec<f64>,
    pub sigma_profile: Vec<f64>,
}

/// Result of one point.
#[derive(Clone, Debug, Serialize)]
pub struct PointResult {
    pub spec: PointSpec,
    pub geometry: walls::WallGeometry,
    pub tau_jam: f64,
    pub jammed: bool,
    pub t_end: f64,
    pub steps: u64,
    /// Time average of gamma_dot over the flowing part and its block standard error (NaN
    /// when the flowing part has fewer than 2 samples).
    pub gamma_dot_flow: f64,
    pub gamma_dot_flow_sem: f64,
    /// How far gamma_dot moved over the flowing part, and whether that is within its error
    /// ([`flow_drift`]): a flow that still speeds up or slows down has no single flow rate.
    pub gamma_dot_flow_drift: f64,
    pub gamma_dot_flow_steady: bool,
    /// Bulk stress over the flowing part.
    pub sigma_bulk_flow: f64,
    pub sigma_bulk_flow_sem: f64,
    pub pressure_flow: f64,
    pub z_flow: f64,
    pub wall_s: f64,
    #[serde(skip)]
    pub series: Series,
}

/// The Lees-Edwards start state of (phi, sample): packing, streaming profile, sheared.
pub fn start_state(n: usize, phi: f64, seed: u64, law: &ContactLaw, dt: f64, protocol: &StressProtocol) -> Result<Simulation> {
    let start_rate = protocol.start_rate.at(phi)?;
    let (mut particles, mut boundary) = prepare::random_packing(n, phi, seed)?;
    boundary.shear_rate = start_rate;
    prepare::impose_profile(&mut particles, start_rate);
    let mut sim = Simulation::new(particles, boundary, *law, dt, DEFAULT_SKIN)?;
    if start_rate > 0.0 {
        let steps = (protocol.start_strain / (start_rate * dt)).round() as u64;
        sim.run(steps)?;
    }
    Ok(sim)
}

/// Tracks the jamming criterion step by step.
#[derive(Clone, Debug)]
struct JamDetector {
    threshold: f64,
    window: f64,
    /// Averaging time of the signal (0: instantaneous).
    average: f64,
    /// (t, strain) over the last `average`.
    history: std::collections::VecDeque<(f64, f64)>,
    quiet_since: Option<f64>,
}

impl JamDetector {
    fn new(p: &StressProtocol) -> Self {
        JamDetector {
            threshold: p.jam_threshold,
            window: p.jam_window,
            average: p.jam_average,
            history: std::collections::VecDeque::new(),
            quiet_since: None,
        }
    }

    /// The first step after step `now` (time = step dt) at which [`JamDetector::update`] can
    /// return tau_jam: the quiet stretch must have lasted the window, and it began at the
    /// latest quiet time seen or, if the signal is not quiet now, at the next step at the
    /// earliest.
    fn earliest_report(&self, now: u64, dt: f64) -> u64 {
        let t_of = |step: u64| step as f64 * dt;
        let q = self.quiet_since.unwrap_or(t_of(now + 1));
        // the test of `update`
        let complete = |step: u64| t_of(step) - q >= self.window - 1e-9;
        let guess = ((q + self.window) / dt).floor();
        let mut step = if guess.is_finite() && guess > 0.0 { (guess as u64).max(now + 1) } else { now + 1 };
        while step > now + 1 && complete(step - 1) {
            step -= 1;
        }
        while !complete(step) {
            step += 1;
        }
        step
    }

    /// Feed gamma_dot and the strain at time t; returns tau_jam once the window is complete.
    fn update(&mut self, t: f64, gamma_dot: f64, strain: f64) -> Option<f64> {
        let signal = if self.average > 0.0 {
            self.history.push_back((t, strain));
            while self.history.len() > 1 && t - self.history[1].0 >= self.average - 1e-9 {
                self.history.pop_front();
            }
            let (t0, s0) = self.history[0];
            if t > t0 {
                (strain - s0) / (t - t0)
            } else {
                gamma_dot
            }
        } else {
            gamma_dot
        };
        if signal.abs() < self.threshold {
            let q = *self.quiet_since.get_or_insert(t);
            if t - q >= self.window - 1e-9 {
                return Some((q - self.average).max(0.0));
            }
        } else {
            self.quiet_since = None;
        }
        None
    }
}

/// A point that stopped before its end: the state went non-finite, or a bulk disk got behind
/// a wall ([`WallSystem::check_contained`]). It keeps the series up to its last sample.
#[derive(Clone, Debug, Serialize)]
pub struct PointFailure {
    pub spec: PointSpec,
    pub geometry: walls::WallGeometry,
    /// What stopped it (the engine's or the wall check's message).
    pub message: String,
    /// Steps done and the time reached when it stopped.
    pub steps: u64,
    pub t_end: f64,
    pub wall_s: f64,
    #[serde(skip)]
    pub series: Series,
}

/// How a point ended.
#[derive(Clone, Debug)]
pub enum PointOutcome {
    /// Ran to t_run or jammed.
    Finished(PointResult),
    /// Stopped by a failure of the run itself; a sweep records it and goes on.
    Failed(PointFailure),
}

impl PointOutcome {
    /// The finished result, or the failure's message as an error.
    pub fn finished(self) -> Result<PointResult> {
        match self {
            PointOutcome::Finished(r) => Ok(r),
            PointOutcome::Failed(f) => Err(Error::Other(f.message)),
        }
    }
}

/// Run the stress-controlled part of one point from a start state. `Err` only for what stops
/// it before it starts (walls that cannot be cut); a failure of the run is an outcome.
pub fn run_point(start: Simulation, spec: &PointSpec, protocol: &StressProtocol) -> Result<PointOutcome> {
    run_point_in_stretches(start, spec, protocol, u64::MAX)
}

/// [`run_point`] with the engine's stretches at most `max_stretch` steps long (1: step by step).
fn run_point_in_stretches(start: Simulation, spec: &PointSpec, protocol: &StressProtocol, max_stretch: u64) -> Result<PointOutcome> {
    let t0 = Instant::now();
    let mut ws = WallSystem::from_sheared(start, protocol.wall_thickness, spec.sigma)?;
    let dt = ws.sim.dt;
    let steps_of = |t: f64| ((t / dt).round() as u64).max(1);
    let total = steps_of(protocol.t_run);
    let every = steps_of(protocol.sample_interval);
    let profile_every = steps_of(protocol.profile_interval).max(every);
    let bins = protocol.profile_bins;
    let mut det = JamDetector::new(protocol);
    let mut s = Series {
        profile_y: {
            let g = &ws.geometry;
            let h = (g.y_inner_top - g.y_inner_bottom) / bins as f64;
            (0..bins).map(|b| g.y_inner_bottom - g.y_bottom + (b as f64 + 0.5) * h).collect()
        },
        ..Default::default()
    };
    let (mut acc_vx, mut acc_sig, mut acc_n) = (vec![0.0; bins], vec![0.0; bins], 0usize);
    let mut acc_vx_n = vec![0usize; bins];
    let mut window_start = 0.0;
    let mut tau = None;
    let record = |ws: &WallSystem, s: &mut Series, t: f64| -> walls::BulkSample {
        let b = walls::bulk_sample(ws, bins);
        s.t.push(t);
        s.gamma_dot.push(ws.shear_rate());
        s.strain.push(ws.displacement / ws.geometry.gap);
        s.sigma_bulk.push(b.sigma);
        s.sigma_xy_bulk.push(b.sigma_xy);
        s.sigma_wall.push(-ws.wall_force / ws.geometry.lx);
        s.pressure.push(b.pressure);
        s.z.push(b.z);
        s.temperature.push(b.temperature);
        b
    };
    record(&ws, &mut s, 0.0);
    det.update(0.0, ws.shear_rate(), 0.0);
    // the steps run in stretches of the engine (one parallel region each, WallSystem::run)
    // that end at the next sample and, if a jam stops the run, no later than the first step the
    // detector could report it at: the run stops where a step-by-step loop would
    let mut trace = Vec::new();
    let mut stretch_end = 0;
    for k in 1..=total {
        if k > stretch_end {
            let mut end = (((k - 1) / every + 1) * every).min((k - 1).saturating_add(max_stretch.max(1)));
            if protocol.stop_when_jammed && tau.is_none() {
                end = end.min(det.earliest_report(k - 1, dt));
            }
            stretch_end = end.min(total);
            trace.clear();
            if let Err(e) = ws.run(stretch_end - (k - 1), &mut trace) {
                return Ok(failed(&ws, spec, e, t0, s));
            }
        }
        // this step's wall velocity and displacement
        let [velocity, displacement] = trace[(k - 1 - (stretch_end - trace.len() as u64)) as usize];
        let t = k as f64 * dt;
        if tau.is_none() {
            tau = det.update(t, velocity / ws.geometry.gap, displacement / ws.geometry.gap);
        }
        if k % every == 0 {
            debug_assert_eq!(k, stretch_end, "a sample reads the state at a stretch's end");
            let b = record(&ws, &mut s, t);
            if let Err(e) = ws.check_contained() {
                return Ok(failed(&ws, spec, e, t0, s));
            }
            for i in 0..bins {
                acc_sig[i] += b.sigma_profile[i];
                if b.vx_profile[i].is_finite() {
                    acc_vx[i] += b.vx_profile[i];
                    acc_vx_n[i] += 1;
                }
            }
            acc_n += 1;
        }
        let stop = tau.is_some() && protocol.stop_when_jammed;
        if (k % profile_every == 0 || stop || k == total) && acc_n > 0 {
            s.profile_t.push(0.5 * (window_start + t));
            for i in 0..bins {
                s.sigma_profile.push(acc_sig[i] / acc_n as f64);
                s.vx_profile.push(if acc_vx_n[i] > 0 { acc_vx[i] / acc_vx_n[i] as f64 } else { f64::NAN });
            }
            acc_vx.iter_mut().for_each(|v| *v = 0.0);
            acc_sig.iter_mut().for_each(|v| *v = 0.0);
            acc_vx_n.iter_mut().for_each(|v| *v = 0);
            acc_n = 0;
            window_start = t;
        }
        if stop {
            debug_assert_eq!(k, stretch_end, "a jam stops the run at a stretch's end");
            break;
        }
    }
    let t_end = ws.sim.time;
    let (tau_jam, jammed) = match tau {
        Some(t) => (t, true),
        None => (protocol.t_run, false),
    };
    // flow averages over [f t_flow, t_flow)
    let t_flow = tau_jam.min(t_end);
    let lo = protocol.flow_skip_fraction * t_flow;
    let sel: Vec<usize> = (0..s.t.len()).filter(|&i| s.t[i] >= lo && s.t[i] < t_flow).collect();
    let pick = |v: &[f64]| sel.iter().map(|&i| v[i]).collect::<Vec<f64>>();
    let flowing_rate = pick(&s.gamma_dot);
    let (g, gs) = mean_sem(&flowing_rate);
    let (drift, steady) = flow_drift(&flowing_rate);
    let (sb, sbs) = mean_sem(&pick(&s.sigma_bulk));
    let (p, _) = mean_sem(&pick(&s.pressure));
    let (z, _) = mean_sem(&pick(&s.z));
    Ok(PointOutcome::Finished(PointResult {
        spec: spec.clone(),
        geometry: ws.geometry.clone(),
        tau_jam,
        jammed,
        t_end,
        steps: ws.sim.step,
        gamma_dot_flow: g,
        gamma_dot_flow_sem: gs,
        gamma_dot_flow_drift: drift,
        gamma_dot_flow_steady: steady,
        sigma_bulk_flow: sb,
        sigma_bulk_flow_sem: sbs,
        pressure_flow: p,
        z_flow: z,
        wall_s: t0.elapsed().as_secs_f64(),
        series: s,
    }))
}

/// Mean and standard error of a series: block errors ([`stats::mean_error`], 20 blocks) from
/// 40 samples on, the naive error below that, NaN for fewer than 2 samples.
fn mean_sem(v: &[f64]) -> (f64, f64) {
    if v.len() < 2 {
        (f64::NAN, f64::NAN)
    } else if v.len() < 2 * crate::protocol::shear::BLOCKS {
        let m = v.iter().sum::<f64>() / v.len() as f64;
        let var = v.iter().map(|x| (x - m) * (x - m)).sum::<f64>() / (v.len() - 1) as f64;
        (m, (var / v.len() as f64).sqrt())
    } else {
        let e = stats::mean_error(v, crate::protocol::shear::BLOCKS);
        (e.mean, e.sem)
    }
}

/// Whether a flowing part is steady: its drift (mean of the second half less mean of the first,
/// over the mean) and whether that difference is within 3 of its standard errors (each half's,
/// `mean_sem`, combined): a steady series fails that about 0.3 % of the time. NaN and false
/// for fewer than 4 samples or a zero mean.
pub fn flow_drift(v: &[f64]) -> (f64, bool) {
    if v.len() < 4 {
        return (f64::NAN, false);
    }
    let (first, second) = v.split_at(v.len() / 2);
    let ((m1, e1), (m2, e2)) = (mean_sem(first), mean_sem(second));
    let mean = v.iter().sum::<f64>() / v.len() as f64;
    let drift = (m2 - m1) / mean.abs();
    (drift, drift.is_finite() && (m2 - m1).abs() <= 3.0 * e1.hypot(e2))
}

fn failed(ws: &WallSystem, spec: &PointSpec, e: Error, t0: Instant, series: Series) -> PointOutcome {
    PointOutcome::Failed(PointFailure {
        spec: spec.clone(),
        geometry: ws.geometry.clone(),
        message: e.to_string(),
        steps: ws.sim.step,
        t_end: ws.sim.time,
        wall_s: t0.elapsed().as_secs_f64(),
        series,
    })
}

/// What identifies a point's result: everything that changes it (the sigma list and the
/// number of samples do not, so a grid can be extended without recomputing).
#[derive(Serialize)]
struct PointKey<'a> {
    n: usize,
    phi: f64,
    sigma: f64,
    sample: usize,
    seed: u64,
    dt: f64,
    law: &'a ContactLaw,
    protocol: StressProtocol,
}

fn point_key(n: usize, spec: &PointSpec, law: &ContactLaw, dt: f64, protocol: &StressProtocol) -> Result<String> {
    let mut p = protocol.clone();
    p.sigma.clear();
    p.samples = 0;
    // the rate this phi starts from, written as a uniform one: the same point has the same key
    // whichever form the configuration gives it in
    p.start_rate = StartRate::Uniform(protocol.start_rate.at(spec.phi)?);
    serde_json::to_string(&PointKey {
        n,
        phi: spec.phi,
        sigma: spec.sigma,
        sample: spec.sample,
        seed: spec.seed,
        dt,
        law,
        protocol: p,
    })
    .map_err(|e| Error::data("point key", format!("cannot serialise: {e}")))
}

/// The scalar attributes of a point file.
const POINT_ATTRS: [&str; 8] = [
    "tau_jam",
    "gamma_dot_flow",
    "gamma_dot_flow_sem",
    "sigma_bulk_flow",
    "sigma_bulk_flow_sem",
    "pressure_flow",
    "z_flow",
    "t_end",
];

fn write_point(path: &Path, r: &PointResult, key: &str, start_rate: f64, master_seed: u64, config_toml: &str) -> Result<()> {
    io::write_h5_atomically(path, |f| {
        let g = write_point_group(f, &r.spec, key, start_rate, master_seed, config_toml)?;
        io::write_attr_u64(&g, "jammed", r.jammed as u64)?;
        io::write_attr_u64(&g, "steps", r.steps)?;
        let vals = [
            r.tau_jam,
            r.gamma_dot_flow,
            r.gamma_dot_flow_sem,
            r.sigma_bulk_flow,
            r.sigma_bulk_flow_sem,
            r.pressure_flow,
            r.z_flow,
            r.t_end,
        ];
        for (name, v) in POINT_ATTRS.iter().zip(vals) {
            io::write_attr_f64(&g, name, v)?;
        }
        io::write_attr_f64(&g, "wall_s", r.wall_s)?;
        io::write_attr_f64(&g, "gamma_dot_flow_drift", r.gamma_dot_flow_drift)?;
        io::write_attr_u64(&g, "gamma_dot_flow_steady", r.gamma_dot_flow_steady as u64)?;
        write_geometry_and_series(&g, &r.geometry, &r.series)
    })
}

/// A failed point's file: the point's attributes, `failure` (the message), `steps`, `t_end`,
/// `wall_s`, and the series up to its last sample.
fn write_failure(path: &Path, r: &PointFailure, key: &str, start_rate: f64, master_seed: u64, config_toml: &str) -> Result<()> {
    io::write_h5_atomically(path, |f| {
        let g = write_point_group(f, &r.spec, key, start_rate, master_seed, config_toml)?;
        io::write_attr_str(&g, "failure", &r.message)?;
        io::write_attr_u64(&g, "steps", r.steps)?;
        io::write_attr_f64(&g, "t_end", r.t_end)?;
        io::write_attr_f64(&g, "wall_s", r.wall_s)?;
        write_geometry_and_series(&g, &r.geometry, &r.series)
    })
}

/// The provenance and point key on the file, and the point's group with its identity.
fn write_point_group(f: &hdf5::Group, spec: &PointSpec, key: &str, start_rate: f64, master_seed: u64, config_toml: &str) -> Result<hdf5::Group> {
    io::write_provenance(f, master_seed, config_toml)?;
    io::write_attr_str(f, "point_key", key)?;
    let g = f.create_group(&spec.group_name()).map_err(io::h5err("group"))?;
    io::write_attr_f64(&g, "phi", spec.phi)?;
    io::write_attr_f64(&g, "sigma", spec.sigma)?;
    io::write_attr_u64(&g, "sample", spec.sample as u64)?;
    io::write_attr_u64(&g, "point", spec.index as u64)?;
    io::write_attr_u64(&g, "seed", spec.seed)?;
    io::write_attr_f64(&g, "start_rate", start_rate)?;
    Ok(g)
}

fn write_geometry_and_series(g: &hdf5::Group, geo: &walls::WallGeometry, s: &Series) -> Result<()> {
    for (name, v) in [
        ("lx", geo.lx),
        ("gap", geo.gap),
        ("y_bottom", geo.y_bottom),
        ("y_top", geo.y_top),
        ("top_mass", geo.top_mass),
    ] {
        io::write_attr_f64(g, name, v)?;
    }
    io::write_attr_u64(g, "n_bulk", geo.n_bulk as u64)?;
    io::write_attr_u64(g, "n_top", geo.n_top as u64)?;
    io::write_attr_u64(g, "n_bottom", geo.n_bottom as u64)?;
    for (name, v) in [
        ("t", &s.t),
        ("gamma_dot", &s.gamma_dot),
        ("strain", &s.strain),
        ("sigma_bulk", &s.sigma_bulk),
        ("sigma_xy_bulk", &s.sigma_xy_bulk),
        ("sigma_wall", &s.sigma_wall),
        ("pressure", &s.pressure),
        ("z", &s.z),
        ("temperature", &s.temperature),
        ("profile_t", &s.profile_t),
        ("profile_y", &s.profile_y),
    ] {
        io::write_f64(g, name, v)?;
    }
    let (rows, cols) = (s.profile_t.len(), s.profile_y.len());
    io::write_f64_2d(g, "vx_profile", rows, cols, &s.vx_profile)?;
    io::write_f64_2d(g, "sigma_profile", rows, cols, &s.sigma_profile)?;
    Ok(())
}

/// The summary numbers of a finished point, read back from its file.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct PointRecord {
    pub index: usize,
    pub phi: f64,
    pub sigma: f64,
    pub sample: usize,
    pub seed: u64,
    pub jammed: bool,
    pub tau_jam: f64,
    pub gamma_dot_flow: f64,
    pub gamma_dot_flow_sem: f64,
    /// [`PointResult::gamma_dot_flow_drift`] and `_steady`; NaN and None in files written
    /// before they were recorded.
    pub gamma_dot_flow_drift: f64,
    pub gamma_dot_flow_steady: Option<bool>,
    pub sigma_bulk_flow: f64,
    pub sigma_bulk_flow_sem: f64,
    pub pressure_flow: f64,
    pub z_flow: f64,
    pub t_end: f64,
}

/// A point's file (finished or failed), its point key and the point's group.
fn open_point(path: &Path, spec: &PointSpec) -> Result<(hdf5::File, String, hdf5::Group)> {
    let f = hdf5::File::open(path).map_err(|e| Error::data(path.display(), format!("cannot open: {e}")))?;
    let key = io::read_attr_str(&f, "point_key", path)?;
    let g = f
        .group(&spec.group_name())
        .map_err(|e| Error::data(path.display(), format!("group {}: {e}", spec.group_name())))?;
    Ok((f, key, g))
}

/// Read a point file: its key and its record.
pub fn read_point(path: &Path, spec: &PointSpec) -> Result<(String, PointRecord)> {
    let (_file, key, g) = open_point(path, spec)?;
    let mut v = [0.0; 8];
    for (slot, name) in v.iter_mut().zip(POINT_ATTRS) {
        *slot = io::read_attr_f64(&g, name, path)?;
    }
    let jammed = io::read_attr_u64(&g, "jammed", path)? != 0;
    // absent from the files of earlier versions, which a resumed sweep still reads
    let recorded = |name: &str| g.attr(name).is_ok();
    let drift = if recorded("gamma_dot_flow_drift") { io::read_attr_f64(&g, "gamma_dot_flow_drift", path)? } else { f64::NAN };
    let steady = if recorded("gamma_dot_flow_steady") { Some(io::read_attr_u64(&g, "gamma_dot_flow_steady", path)? != 0) } else { None };
    Ok((
        key,
        PointRecord {
            index: spec.index,
            phi: spec.phi,
            sigma: spec.sigma,
            sample: spec.sample,
            seed: spec.seed,
            jammed,
            tau_jam: v[0],
            gamma_dot_flow: v[1],
            gamma_dot_flow_sem: v[2],
            gamma_dot_flow_drift: drift,
            gamma_dot_flow_steady: steady,
            sigma_bulk_flow: v[3],
            sigma_bulk_flow_sem: v[4],
            pressure_flow: v[5],
            z_flow: v[6],
            t_end: v[7],
        },
    ))
}

/// A failed point, read back from its failure file.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct FailedRecord {
    pub index: usize,
    pub phi: f64,
    pub sigma: f64,
    pub sample: usize,
    pub seed: u64,
    /// The time the run reached.
    pub t_end: f64,
    pub message: String,
}

/// Read a failure file: its key and its record.
pub fn read_failure(path: &Path, spec: &PointSpec) -> Result<(String, FailedRecord)> {
    let (_file, key, g) = open_point(path, spec)?;
    Ok((
        key,
        FailedRecord {
            index: spec.index,
            phi: spec.phi,
            sigma: spec.sigma,
            sample: spec.sample,
            seed: spec.seed,
            t_end: io::read_attr_f64(&g, "t_end", path)?,
            message: io::read_attr_str(&g, "failure", path)?,
        },
    ))
}

/// Read the recorded (t, gamma_dot) series of a point file.
pub fn read_time_series(path: &Path, spec: &PointSpec) -> Result<(Vec<f64>, Vec<f64>)> {
    let (_file, _, g) = open_point(path, spec)?;
    Ok((io::read_f64(&g, "t", path)?, io::read_f64(&g, "gamma_dot", path)?))
}

/// tau_jam averaged over samples at one (phi, sigma).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct GridCell {
    pub phi: f64,
    pub sigma: f64,
    pub samples_done: usize,
    /// Samples whose run failed ([`FailedRecord`]); not in the means.
    pub samples_failed: usize,
    pub jammed: usize,
    pub tau_jam_mean: f64,
    pub tau_jam_sem: f64,
    pub gamma_dot_flow_mean: f64,
}

/// What a sweep did and what the output now holds.
#[derive(Clone, Debug, Serialize)]
pub struct SweepReport {
    pub total_points: usize,
    pub computed: Vec<usize>,
    pub skipped: Vec<usize>,
    /// What the output holds after the run, failed points (each with its `.failed.h5` file,
    /// skipped by a rerun) included.
    pub summary: Summary,
    pub points_dir: PathBuf,
}

pub fn points_dir(out: &Path) -> PathBuf {
    out.join("points")
}

/// What the output holds for a point.
#[derive(Clone, Debug, PartialEq)]
pub enum PointState {
    Finished(PointRecord),
    Failed(FailedRecord),
    /// A file of this point made with a different configuration (never reused).
    OtherConfiguration(PathBuf),
    ToRun,
}

impl PointState {
    /// One word for `fricjam stress --list`.
    pub fn word(&self) -> &'static str {
        match self {
            PointState::Finished(_) => "finished",
            PointState::Failed(_) => "failed",
            PointState::OtherConfiguration(_) => "other-configuration",
            PointState::ToRun => "to-run",
        }
    }
}

/// The point's file (finished, else failed) in `dir`, read if it was made with `key`.
fn point_state(dir: &Path, spec: &PointSpec, key: &str) -> Result<PointState> {
    let path = dir.join(spec.file_name());
    if path.exists() {
        let (old, r) = read_point(&path, spec)?;
        return Ok(if old == key { PointState::Finished(r) } else { PointState::OtherConfiguration(path) });
    }
    let path = dir.join(spec.failure_file_name());
    if path.exists() {
        let (old, f) = read_failure(&path, spec)?;
        return Ok(if old == key { PointState::Failed(f) } else { PointState::OtherConfiguration(path) });
    }
    Ok(PointState::ToRun)
}

/// A sweep's grid and everything its points' results depend on: N, the packing fractions,
/// the contact law, dt, the master seed and the protocol (whose sigma list and samples span
/// the grid).
#[derive(Clone, Copy, Debug)]
pub struct Sweep<'a> {
    pub n: usize,
    pub phis: &'a [f64],
    pub law: &'a ContactLaw,
    pub dt: f64,
    pub seed: u64,
    pub protocol: &'a StressProtocol,
}

impl Sweep<'_> {
    /// All points, phi-major, then sample, then sigma.
    pub fn points(&self) -> Vec<PointSpec> {
        points(self.phis, self.protocol, self.seed)
    }

    fn key(&self, spec: &PointSpec) -> Result<String> {
        point_key(self.n, spec, self.law, self.dt, self.protocol)
    }

    /// Every point of the grid with what OUT/points holds for it.
    pub fn point_states(&self, out: &Path) -> Result<Vec<(PointSpec, PointState)>> {
        let dir = points_dir(out);
        self.points()
            .into_iter()
            .map(|spec| {
                let state = point_state(&dir, &spec, &self.key(&spec)?)?;
                Ok((spec, state))
            })
            .collect()
    }
}

/// Run (or resume) a stress-controlled sweep over phi x sigma x sample; write each point to
/// OUT/points/ and the summary to OUT/summary.csv, OUT/summary_grid.csv, OUT/summary.h5.
pub fn run_sweep(sweep: &Sweep, out: &Path, config_toml: &str, selection: PointSelection) -> Result<SweepReport> {
    let &Sweep { n, phis, law, dt, seed, protocol } = sweep;
    protocol.validate_for(n, phis)?;
    law.validate()?;
    let all = sweep.points();
    selection.validate(all.len())?;
    let dir = points_dir(out);
    std::fs::create_dir_all(&dir).map_err(|e| Error::data(dir.display(), format!("cannot create: {e}")))?;
    let (mut computed, mut skipped) = (Vec::new(), Vec::new());
    let mut cached: Option<((u64, u64), Simulation)> = None;
    for spec in all.iter().filter(|p| selection.contains(p.index, all.len())) {
        let key = sweep.key(spec)?;
        match point_state(&dir, spec, &key)? {
            // a failed point would fail again: the run is deterministic
            PointState::Finished(_) | PointState::Failed(_) => {
                skipped.push(spec.index);
                continue;
            }
            PointState::OtherConfiguration(path) => {
                return Err(Error::data(
                    path.display(),
                    "was written with a different configuration for this point; use a new output folder or remove the file",
                ))
            }
            PointState::ToRun => {}
        }
        let (path, failure_path) = (dir.join(spec.file_name()), dir.join(spec.failure_file_name()));
        let start_rate = protocol.start_rate.at(spec.phi)?;
        let start_key = (spec.phi.to_bits(), spec.seed);
        let start = match &cached {
            Some((k, s)) if *k == start_key => s.clone(),
            _ => {
                let s = start_state(n, spec.phi, spec.seed, law, dt, protocol)?;
                cached = Some((start_key, s.clone()));
                s
            }
        };
        // one line a point, so that a long sweep shows where it is
        let done = match run_point(start, spec, protocol)? {
            PointOutcome::Finished(r) => {
                write_point(&path, &r, &key, start_rate, seed, config_toml)?;
                let how = if r.jammed { format!("jammed at tau_jam = {:.1}", r.tau_jam) } else { "flowed to t_run".to_string() };
                let steady = if r.gamma_dot_flow_steady { "steady" } else { "not steady" };
                format!("{how}, flowing part's gamma_dot {:.3e} ({steady}) ({:.0} s)", r.gamma_dot_flow, r.wall_s)
            }
            PointOutcome::Failed(f) => {
                write_failure(&failure_path, &f, &key, start_rate, seed, config_toml)?;
                format!("failed: {} ({:.0} s)", f.message, f.wall_s)
            }
        };
        eprintln!("point {} of {} ({}): {done}", spec.index, all.len(), spec.group_name());
        computed.push(spec.index);
    }
    Ok(SweepReport {
        total_points: all.len(),
        computed,
        skipped,
        summary: write_summary(sweep, out, config_toml)?,
        points_dir: dir,
    })
}

/// What the output holds: the finished points, the failed ones, and the grid of their means.
#[derive(Clone, Debug, Serialize)]
pub struct Summary {
    pub records: Vec<PointRecord>,
    pub failed: Vec<FailedRecord>,
    pub grid: Vec<GridCell>,
}

/// Collect the finished and failed points of the grid and write the summary files.
pub fn write_summary(sweep: &Sweep, out: &Path, config_toml: &str) -> Result<Summary> {
    let &Sweep { phis, seed, protocol, .. } = sweep;
    let (mut records, mut failed) = (Vec::new(), Vec::new());
    for (_, state) in sweep.point_states(out)? {
        match state {
            PointState::Finished(r) => records.push(r),
            PointState::Failed(f) => failed.push(f),
            PointState::OtherConfiguration(_) | PointState::ToRun => {}
        }
    }
    let mut grid = Vec::new();
    for &phi in phis {
        for &sigma in &protocol.sigma {
            let taus: Vec<&PointRecord> = records.iter().filter(|r| r.phi == phi && r.sigma == sigma).collect();
            let k = taus.len();
            let mean = |f: &dyn Fn(&PointRecord) -> f64| {
                let v: Vec<f64> = taus.iter().map(|r| f(r)).filter(|x| x.is_finite()).collect();
                if v.is_empty() { f64::NAN } else { v.iter().sum::<f64>() / v.len() as f64 }
            };
            let m = mean(&|r| r.tau_jam);
            let sem = if k > 1 {
                (taus.iter().map(|r| (r.tau_jam - m).powi(2)).sum::<f64>() / ((k - 1) * k) as f64).sqrt()
            } else {
                f64::NAN
            };
            grid.push(GridCell {
                phi,
                sigma,
                samples_done: k,
                samples_failed: failed.iter().filter(|r| r.phi == phi && r.sigma == sigma).count(),
                jammed: taus.iter().filter(|r| r.jammed).count(),
                tau_jam_mean: m,
                tau_jam_sem: sem,
                gamma_dot_flow_mean: mean(&|r| r.gamma_dot_flow),
            });
        }
    }
    let mut csv = String::from("point,phi,sigma,sample,seed,jammed,tau_jam,gamma_dot_flow,gamma_dot_flow_sem,sigma_bulk_flow,sigma_bulk_flow_sem,pressure_flow,z_flow,t_end,gamma_dot_flow_drift,gamma_dot_flow_steady\n");
    for r in &records {
        let steady = r.gamma_dot_flow_steady.map(|b| (b as u8).to_string()).unwrap_or_default();
        csv += &format!(
            "{},{},{:e},{},{},{},{},{:e},{:e},{:e},{:e},{:e},{},{},{:e},{}\n",
            r.index, r.phi, r.sigma, r.sample, r.seed, r.jammed as u8, r.tau_jam, r.gamma_dot_flow, r.gamma_dot_flow_sem,
            r.sigma_bulk_flow, r.sigma_bulk_flow_sem, r.pressure_flow, r.z_flow, r.t_end, r.gamma_dot_flow_drift, steady
        );
    }
    io::write_atomically_by(&out.join("summary.csv"), csv.as_bytes(), io::Writers::Shards)?;
    let mut gcsv = String::from("phi,sigma,samples_done,samples_failed,jammed,tau_jam_mean,tau_jam_sem,gamma_dot_flow_mean\n");
    for c in &grid {
        gcsv += &format!(
            "{},{:e},{},{},{},{},{},{:e}\n",
            c.phi, c.sigma, c.samples_done, c.samples_failed, c.jammed, c.tau_jam_mean, c.tau_jam_sem, c.gamma_dot_flow_mean
        );
    }
    let mut fcsv = String::from("point,phi,sigma,sample,seed,t_end,message\n");
    for r in &failed {
        fcsv += &format!("{},{},{:e},{},{},{},\"{}\"\n", r.index, r.phi, r.sigma, r.sample, r.seed, r.t_end, r.message.replace('"', "\"\""));
    }
    io::write_atomically_by(&out.join("summary_failed.csv"), fcsv.as_bytes(), io::Writers::Shards)?;
    io::write_atomically_by(&out.join("summary_grid.csv"), gcsv.as_bytes(), io::Writers::Shards)?;
    io::write_h5_atomically_by(&out.join("summary.h5"), io::Writers::Shards, |f| {
        io::write_provenance(f, seed, config_toml)?;
        io::write_f64(f, "phi", phis)?;
        io::write_f64(f, "sigma", &protocol.sigma)?;
        let (np, ns) = (phis.len(), protocol.sigma.len());
        io::write_f64_2d(f, "tau_jam_mean", np, ns, &grid.iter().map(|c| c.tau_jam_mean).collect::<Vec<_>>())?;
        io::write_f64_2d(f, "tau_jam_sem", np, ns, &grid.iter().map(|c| c.tau_jam_sem).collect::<Vec<_>>())?;
        io::write_f64_2d(f, "samples_done", np, ns, &grid.iter().map(|c| c.samples_done as f64).collect::<Vec<_>>())?;
        io::write_f64_2d(f, "samples_failed", np, ns, &grid.iter().map(|c| c.samples_failed as f64).collect::<Vec<_>>())?;
        io::write_f64_2d(f, "gamma_dot_flow_mean", np, ns, &grid.iter().map(|c| c.gamma_dot_flow_mean).collect::<Vec<_>>())?;
        let pts = f.create_group("points").map_err(io::h5err("points"))?;
        let col = |g: &dyn Fn(&PointRecord) -> f64| records.iter().map(g).collect::<Vec<f64>>();
        io::write_f64(&pts, "phi", &col(&|r| r.phi))?;
        io::write_f64(&pts, "sigma", &col(&|r| r.sigma))?;
        io::write_f64(&pts, "sample", &col(&|r| r.sample as f64))?;
        io::write_f64(&pts, "tau_jam", &col(&|r| r.tau_jam))?;
        io::write_f64(&pts, "jammed", &col(&|r| r.jammed as u8 as f64))?;
        io::write_f64(&pts, "gamma_dot_flow", &col(&|r| r.gamma_dot_flow))?;
        io::write_f64(&pts, "gamma_dot_flow_sem", &col(&|r| r.gamma_dot_flow_sem))?;
        io::write_f64(&pts, "gamma_dot_flow_drift", &col(&|r| r.gamma_dot_flow_drift))?;
        // 1 steady, 0 not, NaN not recorded (files of earlier versions)
        io::write_f64(&pts, "gamma_dot_flow_steady", &col(&|r| r.gamma_dot_flow_steady.map_or(f64::NAN, |b| b as u8 as f64)))?;
        io::write_f64(&pts, "sigma_bulk_flow", &col(&|r| r.sigma_bulk_flow))?;
        Ok(())
    })?;
    Ok(Summary { records, failed, grid })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn flow_drift_tells_a_steady_flow_from_one_that_speeds_up() {
        // a fixed pseudo-random noise of amplitude 0.05 on 400 samples
        let mut x = 12345u64;
        let noise: Vec<f64> = (0..400)
            .map(|_| {
                x = x.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
                ((x >> 11) as f64 / (1u64 << 53) as f64 - 0.5) * 0.1
            })
            .collect();
        let steady: Vec<f64> = noise.iter().map(|e| 1.0 + e).collect();
        let (d, ok) = flow_drift(&steady);
        assert!(ok && d.abs() < 0.02, "steady: drift {d}");
        // a ramp from 1 to 1.2 under the same noise: the halves' means differ by 0.1, the mean is 1.1
        let ramp: Vec<f64> = noise.iter().enumerate().map(|(i, e)| 1.0 + 0.2 * i as f64 / 400.0 + e).collect();
        let (d, ok) = flow_drift(&ramp);
        // 0.01: the noise's share of the halves' means (about 0.05 / sqrt(200 / 3))
        assert!(!ok && (d - 0.1 / 1.1).abs() < 0.01, "ramp: drift {d}");
        let (d, ok) = flow_drift(&[1.0, 2.0, 3.0]);
        assert!(d.is_nan() && !ok);
    }

    #[test]
    fn stretches_of_the_engine_stop_where_a_step_by_step_run_stops() {
        // N = 256 at phi = 0.7975 under an unstable-region stress jams at once; a loose
        // threshold and a short window make the detector report it within the run, mid-way
        // between samples (a sample every 20 steps, the window 267.4 steps; here at step 2512)
        let protocol = StressProtocol {
            sigma: vec![6e-4],
            start_rate: StartRate::Uniform(1e-4),
            start_strain: 0.02,
            t_run: 2000.0,
            jam_window: 13.37,
            jam_average: 20.0,
            jam_threshold: 2e-5,
            profile_interval: 7.0,
            profile_bins: 4,
            ..StressProtocol::default()
        };
        let law = ContactLaw::default();
        let spec = PointSpec { index: 0, phi: 0.7975, sigma: 6e-4, sample: 0, seed: 3 };
        let start = start_state(256, spec.phi, spec.seed, &law, 0.05, &protocol).unwrap();
        let stepwise = run_point_in_stretches(start.clone(), &spec, &protocol, 1).unwrap().finished().unwrap();
        let stretched = run_point(start, &spec, &protocol).unwrap().finished().unwrap();
        assert!(stepwise.jammed && stepwise.steps < 40_000 && !stepwise.steps.is_multiple_of(20), "not the case meant: jammed {}, {} steps", stepwise.jammed, stepwise.steps);
        let json = |r: &PointResult| serde_json::to_string(&(PointResult { wall_s: 0.0, ..r.clone() }, &r.series)).unwrap();
        assert_eq!(json(&stretched), json(&stepwise));
    }
}
