//! `fricjam analyze RUN.h5 ... [--json]`: phi_c, phi_sigma, phi_eta with errors and the fitted
//! model, next to the paper's values (0.7925-0.795, 0.8003, 0.819) and the phi_sigma the model
//! implies from the paper's phi_c and phi_eta (0.7967-0.7988, SPEC 7). Nothing is gated on the
//! paper's numbers. JSON keys: `runs`, `phi_c`, `phi_sigma`, `phi_eta` (each with `value`,
//! `err`, `line`, `free_exponent`), `model_phi_sigma`, `model_fit`, `model_fit_free_b`,
//! `paper`, `notes` (the serialisation of `analysis::AnalysisReport`). Each run's
//! `largest_inertial_rate` is the stress protocol's start rate (SPEC 4); the text report ends
//! with them as a `start_rate = [[phi, rate], ...]` line for a `[stress]` section.

use std::io::Write;
use std::path::PathBuf;

use clap::Args;

use crate::analysis::{
    self, AnalysisOptions, AnalysisReport, ModelFit, TransitionEstimate, TransitionOptions,
};

#[derive(Debug, Clone, Args)]
pub struct AnalyzeArgs {
    /// run files, one per packing fraction (HDF5, layout in analysis::io)
    #[arg(required = true, num_args = 1..)]
    pub files: Vec<PathBuf>,
    /// use this phi_c (instead of the measured one) to fix b = b_c(phi_c) in the model fit
    #[arg(long, allow_negative_numbers = true)]
    pub phi_c: Option<f64>,
    /// use this phi_eta (instead of the measured one) in the model fit
    #[arg(long, allow_negative_numbers = true)]
    pub phi_eta: Option<f64>,
    /// a stress jump or drop counts when larger than this many standard errors
    #[arg(long, default_value_t = 5.0)]
    pub significance: f64,
    /// number of lowest inertial rates averaged into eta
    #[arg(long, default_value_t = 3)]
    pub n_inertial: usize,
    #[arg(long)]
    pub json: bool,
}

pub fn run(args: AnalyzeArgs) -> Result<(), String> {
    execute(args, &mut std::io::stdout())
}

fn check_phi_flag(flag: &str, v: Option<f64>) -> Result<(), String> {
    match v {
        Some(x) if !(x > 0.0 && x < 1.0) => {
            Err(format!("{flag} = {x} is not allowed: it must be in (0, 1)"))
        }
        _ => Ok(()),
    }
}

/// `run` with the output stream given (for tests).
pub fn execute(args: AnalyzeArgs, out: &mut dyn Write) -> Result<(), String> {
    check_phi_flag("--phi-c", args.phi_c)?;
    check_phi_flag("--phi-eta", args.phi_eta)?;
    if !(args.significance > 0.0 && args.significance.is_finite()) {
        return Err(format!(
            "--significance = {} is not allowed: it must be > 0",
            args.significance
        ));
    }
    if args.n_inertial == 0 {
        return Err("--n-inertial = 0 is not allowed: it must be >= 1".into());
    }
    let opts = AnalysisOptions {
        transitions: TransitionOptions {
            significance: args.significance,
            n_inertial: args.n_inertial,
            ..Default::default()
        },
        phi_c_override: args.phi_c,
        phi_eta_override: args.phi_eta,
    };
    let report = analysis::analyze_files(&args.files, &opts).map_err(|e| e.to_string())?;
    let io = |e: std::io::Error| format!("cannot write output: {e}");
    if args.json {
        let text = serde_json::to_string_pretty(&report)
            .map_err(|e| format!("cannot serialise report: {e}"))?;
        writeln!(out, "{text}").map_err(io)?;
    } else {
        write!(out, "{}", human(&report)).map_err(io)?;
    }
    Ok(())
}

fn estimate_line(
    name: &str,
    e: &Option<TransitionEstimate>,
    paper: &str,
    exponent_name: &str,
) -> String {
    match e {
        Some(e) => {
            let free = match &e.free_exponent {
                Some(f) => format!(
                    "; exponent free: {:.5} ± {:.5}, {exponent_name} = {:.3} ± {:.3}",
                    f.x0, f.x0_err, f.exponent, f.exponent_err
                ),
                None => String::new(),
            };
            format!(
                "{name:<10} = {:.5} ± {:.5}  (linear, {} runs, chi2_red {:.2}{free})   paper: {paper}\n",
                e.value, e.err, e.line.n_points, e.line.chi2_red
            )
        }
        None => format!("{name:<10} = not determined   paper: {paper}\n"),
    }
}

fn fit_line(label: &str, f: &Option<ModelFit>) -> String {
    match f {
        Some(f) => format!(
            "{label}: a0 = {:.5e} ± {:.2e}, b = {:.5e} ± {:.2e}, c = {:.5e} ± {:.2e}, phi_c = {:.5} ± {:.5}, phi_eta = {:.5} (fixed); chi2_red {:.2} over {} points\n",
            f.params.a0, f.a0_err, f.params.b, f.b_err, f.params.c, f.c_err, f.phi_c, f.phi_c_err, f.params.phi_eta, f.chi2_red, f.n_points
        ),
        None => format!("{label}: not fitted\n"),
    }
}

/// The `[stress]` line that starts each phi from the largest rate of its inertial branch (SPEC
/// 4), with the exact rates of the runs, and the phis that have none.
fn start_rate_line(runs: &[analysis::transitions::RunSummary]) -> String {
    let pairs: Vec<String> = runs
        .iter()
        .filter_map(|r| r.largest_inertial_rate.map(|g| format!("[{}, {g:e}]", r.phi)))
        .collect();
    let mut s = String::new();
    if !pairs.is_empty() {
        s.push_str(&format!(
            "stress start rates (SPEC 4, the largest rate of each inertial branch), for [stress]:\nstart_rate = [{}]\n",
            pairs.join(", ")
        ));
    }
    let mut repeated: Vec<f64> = Vec::new();
    for r in runs {
        let n = runs.iter().filter(|o| o.phi == r.phi).count();
        if n > 1 && !repeated.contains(&r.phi) {
            repeated.push(r.phi);
            s.push_str(&format!(
                "note: phi = {} has {n} runs: keep one [phi, rate] pair for it (a configuration takes one a phi)\n",
                r.phi
            ));
        }
    }
    for r in runs.iter().filter(|r| r.largest_inertial_rate.is_none()) {
        s.push_str(&format!(
            "note: phi = {}: no inertial branch in the decreasing sweep ({}); give its start rate by hand or sweep to lower rates (strain.rate_min)\n",
            r.phi, r.path
        ));
    }
    s
}

/// The plain-text report.
pub fn human(r: &AnalysisReport) -> String {
    let p = &r.paper;
    let mut s = String::new();
    s.push_str("run summaries (phi: stress jump | drop rate gamma_dot_sigma | inertial eta | largest inertial rate)\n");
    for run in &r.runs {
        let m = |v: Option<analysis::transitions::Measured>| {
            v.map_or("-".to_string(), |m| {
                format!("{:.4e} ± {:.1e}", m.value, m.err)
            })
        };
        s.push_str(&format!(
            "  {:.5}: {} | {} | {} | {}   ({} down, {} up) {}\n",
            run.phi,
            m(run.stress_jump),
            m(run.gamma_dot_sigma),
            m(run.eta),
            run.largest_inertial_rate.map_or("-".to_string(), |g| format!("{g:.4e}")),
            run.n_down,
            run.n_up,
            run.path
        ));
    }
    s.push_str(&estimate_line(
        "phi_c",
        &r.phi_c,
        &format!("{}-{}", p.phi_c_range[0], p.phi_c_range[1]),
        "exponent of Delta sigma (model 1/2)",
    ));
    s.push_str(&estimate_line(
        "phi_sigma",
        &r.phi_sigma,
        &format!("{}", p.phi_sigma),
        "exponent (paper 1.0(1))",
    ));
    s.push_str(&estimate_line(
        "phi_eta",
        &r.phi_eta,
        &format!("{}", p.phi_eta),
        "exponent of eta (paper -4)",
    ));
    match &r.model_phi_sigma {
        Some(m) => s.push_str(&format!(
            "model phi_sigma = phi_eta - (phi_eta - phi_c)/2^(1/4) = {:.5} ± {:.5}   from the paper's phi_c, phi_eta: {:.4}-{:.4}\n",
            m.value, m.err, p.model_phi_sigma_range[0], p.model_phi_sigma_range[1]
        )),
        None => s.push_str(&format!(
            "model phi_sigma: not determined   from the paper's phi_c, phi_eta: {:.4}-{:.4}\n",
            p.model_phi_sigma_range[0], p.model_phi_sigma_range[1]
        )),
    }
    s.push_str(&fit_line("model fit, b = b_c(phi_c) (paper)", &r.model_fit));
    s.push_str(&fit_line("model fit, b free", &r.model_fit_free_b));
    s.push_str("errors: fit errors times max(1, sqrt(chi2_red)); model-fit errors are conditional on the fixed phi_c, phi_eta\n");
    s.push_str(&start_rate_line(&r.runs));
    for n in &r.notes {
        s.push_str(&format!("note: {n}\n"));
    }
    s
}
