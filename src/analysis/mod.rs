//! Analysis of strain-controlled flow curves: phi_c, phi_sigma, phi_eta (`transitions`) and the
//! fit of the model's eq. (1) (`model_fit`), read from the HDF5 run files (`io`).
//!
//! Error conventions are those of `fit`: `err` includes a max(1, sqrt(chi2_red)) inflation,
//! `err_stat` trusts the input standard errors alone. The model fit in the paper's mode holds
//! phi_c and phi_eta fixed at the measured values, so its a0, c errors are conditional on them.
//! What does not live here: the model itself (`crate::model`), figures (`crate::plot`).

pub mod fit;
pub mod io;
pub mod model_fit;
pub mod transitions;

use std::path::Path;

use serde::Serialize;

pub use io::{read_run, write_run, RunData, RunFileError, Sweep};
pub use model_fit::{fit_model, FitMode, FlowPoint, ModelFit};
pub use transitions::{RunSummary, TransitionEstimate, TransitionOptions};

use crate::model::phi_sigma_from;

/// The paper's values, printed next to ours (never a gate).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct PaperValues {
    /// phi_c "between 0.7925 and 0.795"
    pub phi_c_range: [f64; 2],
    /// from gamma_dot_sigma ~ (phi_sigma - phi)
    pub phi_sigma: f64,
    /// from eta ~ (phi_eta - phi)^-4
    pub phi_eta: f64,
    /// phi_sigma implied by the model from the paper's phi_c range and phi_eta (SPEC 7)
    pub model_phi_sigma_range: [f64; 2],
}

pub const PAPER: PaperValues = PaperValues {
    phi_c_range: [0.7925, 0.795],
    phi_sigma: 0.8003,
    phi_eta: 0.819,
    model_phi_sigma_range: [0.796_716_7, 0.798_818_2],
};

/// Optional overrides of the measured phi_c, phi_eta used to fix b = b_c(phi_c) in the fit.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize)]
pub struct AnalysisOptions {
    pub transitions: TransitionOptions,
    pub phi_c_override: Option<f64>,
    pub phi_eta_override: Option<f64>,
}

/// Everything `fricjam analyze` reports. Missing estimates carry the reason in `notes`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct AnalysisReport {
    pub runs: Vec<RunSummary>,
    pub phi_c: Option<TransitionEstimate>,
    pub phi_sigma: Option<TransitionEstimate>,
    pub phi_eta: Option<TransitionEstimate>,
    /// phi_eta - (phi_eta - phi_c) / 2^(1/4) with the errors of phi_c and phi_eta combined as
    /// independent (they come from different observables)
    pub model_phi_sigma: Option<transitions::Measured>,
    /// the paper's fit: b = b_c(phi_c), a0 and c free
    pub model_fit: Option<ModelFit>,
    /// a0, b, c free (phi_eta fixed)
    pub model_fit_free_b: Option<ModelFit>,
    pub paper: PaperValues,
    pub notes: Vec<String>,
}

/// All points of all flowing sweeps (down and up) for the model fit.
pub fn flow_points(runs: &[RunData]) -> Vec<FlowPoint> {
    let mut pts = Vec::new();
    for run in runs {
        for sweep in [&run.down, &run.up] {
            for i in 0..sweep.len() {
                pts.push(FlowPoint {
                    phi: run.phi,
                    gamma_dot: sweep.gamma_dot[i],
                    sigma: sweep.sigma[i],
                    sigma_sem: sweep.sigma_sem[i],
                });
            }
        }
    }
    pts
}

/// Analyse runs already in memory.
pub fn analyze(runs: &[RunData], opts: &AnalysisOptions) -> AnalysisReport {
    let mut notes = Vec::new();
    let runs_summary: Vec<RunSummary> = runs
        .iter()
        .map(|r| transitions::summarize(r, &opts.transitions))
        .collect();
    let mut keep = |r: Result<TransitionEstimate, String>, what: &str| match r {
        Ok(e) => Some(e),
        Err(msg) => {
            notes.push(format!("{what}: {msg}"));
            None
        }
    };
    let phi_c = keep(
        transitions::phi_c(&runs_summary, &opts.transitions),
        "phi_c",
    );
    let phi_sigma = keep(transitions::phi_sigma(&runs_summary), "phi_sigma");
    let phi_eta = keep(transitions::phi_eta(&runs_summary), "phi_eta");
    let pc = opts
        .phi_c_override
        .map(|v| (v, 0.0))
        .or(phi_c.as_ref().map(|e| (e.value, e.err)));
    let pe = opts
        .phi_eta_override
        .map(|v| (v, 0.0))
        .or(phi_eta.as_ref().map(|e| (e.value, e.err)));
    let model_phi_sigma = match (pc, pe) {
        (Some((c, ec)), Some((e, ee))) => {
            // d/d phi_c = 2^(-1/4), d/d phi_eta = 1 - 2^(-1/4)
            let k = 2f64.powf(-0.25);
            Some(transitions::Measured {
                value: phi_sigma_from(e, c),
                err: ((k * ec).powi(2) + ((1.0 - k) * ee).powi(2)).sqrt(),
            })
        }
        _ => None,
    };
    let points = flow_points(runs);
    let model_fit = match (pc, pe) {
        (Some((c, _)), Some((e, _))) => match fit_model(
            &points,
            FitMode::CriticalB {
                phi_c: c,
                phi_eta: e,
            },
        ) {
            Ok(f) => Some(f),
            Err(err) => {
                notes.push(format!("model fit (b = b_c): {err}"));
                None
            }
        },
        _ => {
            notes.push("model fit (b = b_c): needs phi_c and phi_eta (measured or given)".into());
            None
        }
    };
    let model_fit_free_b = match pe {
        Some((e, _)) => match fit_model(&points, FitMode::FreeB { phi_eta: e }) {
            Ok(f) => Some(f),
            Err(err) => {
                notes.push(format!("model fit (b free): {err}"));
                None
            }
        },
        None => None,
    };
    AnalysisReport {
        runs: runs_summary,
        phi_c,
        phi_sigma,
        phi_eta,
        model_phi_sigma,
        model_fit,
        model_fit_free_b,
        paper: PAPER,
        notes,
    }
}

/// Read the files and analyse them.
pub fn analyze_files<P: AsRef<Path>>(
    paths: &[P],
    opts: &AnalysisOptions,
) -> Result<AnalysisReport, RunFileError> {
    let runs = paths.iter().map(read_run).collect::<Result<Vec<_>, _>>()?;
    Ok(analyze(&runs, opts))
}
