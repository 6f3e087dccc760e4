//! The HDF5 input contract of the analysis: one file per packing fraction, written by the
//! strain-controlled protocol (`fricjam run`).
//!
//! ```text
//! /                       attributes phi (f64), seed (u64), git_revision (string), config (string, TOML)
//! /flow_curve/down        1-D f64 datasets gamma_dot, sigma, sigma_sem, pressure, z, sliding_fraction
//! /flow_curve/up          the same (may be absent or empty)
//! ```
//!
//! `read_run` never panics: every failure names the file and the attribute, group or dataset
//! at fault. `write_run` is the reference writer of the same layout (used by the tests; the
//! protocol may use it too).

use std::path::{Path, PathBuf};

use hdf5::types::{FixedAscii, FixedUnicode, VarLenAscii, VarLenUnicode};
use serde::Serialize;

/// The dataset names of one sweep group, in the contract's order.
pub const SWEEP_DATASETS: [&str; 6] = [
    "gamma_dot",
    "sigma",
    "sigma_sem",
    "pressure",
    "z",
    "sliding_fraction",
];

/// A file that cannot be used as analysis input.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{path}: {message}")]
pub struct RunFileError {
    pub path: String,
    pub message: String,
}

/// One sweep (decreasing or increasing rates) of a flow curve, in the order measured.
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct Sweep {
    pub gamma_dot: Vec<f64>,
    pub sigma: Vec<f64>,
    pub sigma_sem: Vec<f64>,
    pub pressure: Vec<f64>,
    pub z: Vec<f64>,
    pub sliding_fraction: Vec<f64>,
}

impl Sweep {
    pub fn len(&self) -> usize {
        self.gamma_dot.len()
    }
    pub fn is_empty(&self) -> bool {
        self.gamma_dot.is_empty()
    }

    /// A sweep with only rate, stress and its standard error (the rest zero), for synthetic data.
    pub fn from_stress(gamma_dot: Vec<f64>, sigma: Vec<f64>, sigma_sem: Vec<f64>) -> Self {
        let n = gamma_dot.len();
        Self {
            gamma_dot,
            sigma,
            sigma_sem,
            pressure: vec![0.0; n],
            z: vec![0.0; n],
            sliding_fraction: vec![0.0; n],
        }
    }

    fn columns(&self) -> [&Vec<f64>; 6] {
        [
            &self.gamma_dot,
            &self.sigma,
            &self.sigma_sem,
            &self.pressure,
            &self.z,
            &self.sliding_fraction,
        ]
    }
}

/// The content of one run file.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RunData {
    pub path: PathBuf,
    pub phi: f64,
    pub seed: u64,
    pub git_revision: String,
    pub config: String,
    pub down: Sweep,
    /// empty when the file has no (or an empty) `/flow_curve/up`
    pub up: Sweep,
}

fn err(path: &Path, message: impl Into<String>) -> RunFileError {
    RunFileError {
        path: path.display().to_string(),
        message: message.into(),
    }
}

fn read_string_attr(path: &Path, file: &hdf5::File, name: &str) -> Result<String, RunFileError> {
    let attr = file
        .attr(name)
        .map_err(|_| err(path, format!("missing root attribute `{name}` (a string)")))?;
    // writers differ in the string flavour they use; accept all of them
    if let Ok(s) = attr.read_scalar::<VarLenUnicode>() {
        return Ok(s.as_str().to_string());
    }
    if let Ok(s) = attr.read_scalar::<VarLenAscii>() {
        return Ok(s.as_str().to_string());
    }
    if let Ok(s) = attr.read_scalar::<FixedUnicode<4096>>() {
        return Ok(s.as_str().to_string());
    }
    if let Ok(s) = attr.read_scalar::<FixedAscii<4096>>() {
        return Ok(s.as_str().to_string());
    }
    Err(err(
        path,
        format!("root attribute `{name}` is not a scalar string"),
    ))
}

fn read_sweep(
    path: &Path,
    file: &hdf5::File,
    group_name: &str,
    required: bool,
) -> Result<Sweep, RunFileError> {
    let Ok(group) = file.group(group_name) else {
        return if required {
            Err(err(
                path,
                format!("missing group `/{group_name}`: this file holds no flow curve"),
            ))
        } else {
            Ok(Sweep::default())
        };
    };
    let mut columns: Vec<Vec<f64>> = Vec::with_capacity(SWEEP_DATASETS.len());
    for name in SWEEP_DATASETS {
        let full = format!("/{group_name}/{name}");
        let data = match group.dataset(name) {
            Ok(ds) if ds.ndim() == 1 => ds.read_raw::<f64>().map_err(|e| {
                err(
                    path,
                    format!("dataset `{full}` is not readable as f64: {e}"),
                )
            })?,
            Ok(ds) => {
                return Err(err(
                    path,
                    format!("dataset `{full}` has {} dimensions, expected 1", ds.ndim()),
                ))
            }
            // an up group with no datasets at all counts as empty ("may be absent or empty")
            Err(_) if !required && group.is_empty() => return Ok(Sweep::default()),
            Err(_) => return Err(err(path, format!("missing dataset `{full}` (1-D f64)"))),
        };
        columns.push(data);
    }
    let n = columns[0].len();
    for (name, col) in SWEEP_DATASETS.iter().zip(&columns) {
        if col.len() != n {
            return Err(err(
                path,
                format!(
                    "dataset `/{group_name}/{name}` has {} values but `gamma_dot` has {n}",
                    col.len()
                ),
            ));
        }
    }
    #[allow(clippy::needless_range_loop)] // three columns at the same index
    for i in 0..n {
        let (gd, s, sem) = (columns[0][i], columns[1][i], columns[2][i]);
        if !(gd.is_finite() && gd > 0.0) {
            return Err(err(
                path,
                format!("`/{group_name}/gamma_dot`[{i}] = {gd}: rates must be finite and > 0"),
            ));
        }
        if !s.is_finite() {
            return Err(err(
                path,
                format!("`/{group_name}/sigma`[{i}] = {s}: must be finite"),
            ));
        }
        if !(sem.is_finite() && sem >= 0.0) {
            return Err(err(
                path,
                format!("`/{group_name}/sigma_sem`[{i}] = {sem}: must be finite and >= 0"),
            ));
        }
    }
    let mut it = columns.into_iter();
    let mut next = || it.next().unwrap_or_default();
    Ok(Sweep {
        gamma_dot: next(),
        sigma: next(),
        sigma_sem: next(),
        pressure: next(),
        z: next(),
        sliding_fraction: next(),
    })
}

/// Read one run file. The down sweep must exist and be non-empty; the up sweep may be absent.
pub fn read_run(path: impl AsRef<Path>) -> Result<RunData, RunFileError> {
    let path = path.as_ref();
    if !path.exists() {
        return Err(err(path, "no such file"));
    }
    let file = hdf5::File::open(path).map_err(|e| err(path, format!("not an HDF5 file: {e}")))?;
    let phi = file
        .attr("phi")
        .and_then(|a| a.read_scalar::<f64>())
        .map_err(|_| err(path, "missing root attribute `phi` (f64)"))?;
    if !(phi > 0.0 && phi < 1.0) {
        return Err(err(
            path,
            format!("root attribute `phi` = {phi}: must be in (0, 1)"),
        ));
    }
    let seed = file
        .attr("seed")
        .and_then(|a| a.read_scalar::<u64>())
        .map_err(|_| err(path, "missing root attribute `seed` (u64)"))?;
    let git_revision = read_string_attr(path, &file, "git_revision")?;
    let config = read_string_attr(path, &file, "config")?;
    let down = read_sweep(path, &file, "flow_curve/down", true)?;
    if down.is_empty() {
        return Err(err(
            path,
            "group `/flow_curve/down` is empty: this file holds no flow curve",
        ));
    }
    let up = read_sweep(path, &file, "flow_curve/up", false)?;
    Ok(RunData {
        path: path.to_path_buf(),
        phi,
        seed,
        git_revision,
        config,
        down,
        up,
    })
}

/// Write a run file in the contract's layout. An empty `up` sweep is written as no group.
pub fn write_run(path: impl AsRef<Path>, run: &RunData) -> Result<(), RunFileError> {
    let path = path.as_ref();
    let h5 = |e: hdf5::Error| err(path, format!("cannot write: {e}"));
    let file = hdf5::File::create(path).map_err(h5)?;
    file.new_attr::<f64>()
        .create("phi")
        .and_then(|a| a.write_scalar(&run.phi))
        .map_err(h5)?;
    file.new_attr::<u64>()
        .create("seed")
        .and_then(|a| a.write_scalar(&run.seed))
        .map_err(h5)?;
    for (name, value) in [("git_revision", &run.git_revision), ("config", &run.config)] {
        let v: VarLenUnicode = value
            .parse()
            .map_err(|_| err(path, format!("`{name}` contains a NUL byte")))?;
        file.new_attr::<VarLenUnicode>()
            .create(name)
            .and_then(|a| a.write_scalar(&v))
            .map_err(h5)?;
    }
    let flow_curve = file.create_group("flow_curve").map_err(h5)?;
    for (group_name, sweep) in [("down", &run.down), ("up", &run.up)] {
        if sweep.is_empty() && group_name == "up" {
            continue;
        }
        let group = flow_curve.create_group(group_name).map_err(h5)?;
        for (name, col) in SWEEP_DATASETS.iter().zip(sweep.columns()) {
            group
                .new_dataset_builder()
                .with_data(col.as_slice())
                .create(*name)
                .map_err(h5)?;
        }
    }
    Ok(())
}
