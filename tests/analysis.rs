//! The analysis on synthetic flow curves from eq. (1): the model fit recovers its parameters
//! within its reported errors, the transition analysis recovers the model's phi_c, phi_sigma,
//! phi_eta; the HDF5 reader's errors; `fricjam analyze`.

mod common;

use common::{paper_like, synthetic_run, write_runs, Gauss};
use fricjam::analysis::{
    self, fit_model, flow_points, read_run, write_run, AnalysisOptions, FitMode, RunData,
    TransitionOptions,
};
use fricjam::cli::analyze_cmd::{self, AnalyzeArgs};

/// phi values spanning inertial, critical and hysteretic flow curves (below phi_sigma = 0.79777)
/// plus two with a yield stress.
fn phis() -> Vec<f64> {
    (0..12)
        .map(|i| 0.786 + 0.001 * i as f64)
        .chain([0.80, 0.81])
        .collect()
}

fn noisy_runs(seed: u64, per_decade: usize, rel_sem: f64) -> Vec<RunData> {
    let p = paper_like();
    let mut g = Gauss::new(seed);
    phis()
        .iter()
        .map(|&phi| synthetic_run(&p, phi, 1e-6, 1e-1, per_decade, rel_sem, Some(&mut g)))
        .collect()
}

// Statistics of the pull tests: with correct stress errors the estimators are close to Gaussian
// with the reported covariance (effective variance, 1 % noise: the linearisation error is
// second order). For N independent pulls z: each |z| < 4 fails by chance with probability
// 6e-5 per pull, and sum z^2 ~ chi2(N), outside its 0.1 % / 99.9 % quantiles with 0.2 %. The
// lower bound catches errors reported too large, the upper one errors too small.
const SEEDS: [u64; 10] = [1, 2, 3, 5, 8, 13, 21, 34, 55, 89];
const CHI2_20_LO: f64 = 8.26; // chi2(20) 0.1 % quantile
const CHI2_20_HI: f64 = 45.31; // chi2(20) 99.9 % quantile
const CHI2_30_LO: f64 = 14.26; // chi2(30) 0.1 % quantile
const CHI2_30_HI: f64 = 59.70; // chi2(30) 99.9 % quantile

#[test]
fn critical_b_fit_recovers_a0_c_within_errors() {
    let truth = paper_like();
    let mut sum_z2 = 0.0;
    for seed in SEEDS {
        let pts = flow_points(&noisy_runs(seed, 10, 0.01));
        let fit = fit_model(
            &pts,
            FitMode::CriticalB {
                phi_c: truth.phi_c(),
                phi_eta: truth.phi_eta,
            },
        )
        .unwrap();
        let z = [
            (fit.params.a0 - truth.a0) / fit.a0_err_stat,
            (fit.params.c - truth.c) / fit.c_err_stat,
        ];
        for zi in z {
            assert!(zi.abs() < 4.0, "seed {seed}: pull {zi}, fit {fit:?}");
            sum_z2 += zi * zi;
        }
        // the noise is what the errors say: chi2_red = 1 within its spread sqrt(2/dof) ~ 0.03
        assert!(
            (fit.chi2_red - 1.0).abs() < 0.2,
            "seed {seed}: chi2_red {}",
            fit.chi2_red
        );
    }
    assert!(
        sum_z2 > CHI2_20_LO && sum_z2 < CHI2_20_HI,
        "sum of squared pulls {sum_z2}"
    );
}

#[test]
fn free_b_fit_recovers_a0_b_c_and_phi_c_within_errors() {
    let truth = paper_like();
    let mut sum_z2 = 0.0;
    for seed in SEEDS {
        let pts = flow_points(&noisy_runs(seed + 1000, 10, 0.01));
        let fit = fit_model(
            &pts,
            FitMode::FreeB {
                phi_eta: truth.phi_eta,
            },
        )
        .unwrap();
        let z = [
            (fit.params.a0 - truth.a0) / fit.a0_err_stat,
            (fit.params.b - truth.b) / fit.b_err_stat,
            (fit.params.c - truth.c) / fit.c_err_stat,
        ];
        for zi in z {
            assert!(zi.abs() < 4.0, "seed {seed}: pull {zi}");
            sum_z2 += zi * zi;
        }
        // derived phi_c: within 4 of its propagated errors (same per-pull bound)
        assert!(
            (fit.phi_c - truth.phi_c()).abs() < 4.0 * fit.phi_c_err,
            "seed {seed}: phi_c {} ± {}",
            fit.phi_c,
            fit.phi_c_err
        );
    }
    assert!(
        sum_z2 > CHI2_30_LO && sum_z2 < CHI2_30_HI,
        "sum of squared pulls {sum_z2}"
    );
}

#[test]
fn fit_rejects_unusable_points() {
    let mut pts = flow_points(&noisy_runs(7, 5, 0.01));
    pts[3].sigma_sem = 0.0;
    let e = fit_model(
        &pts,
        FitMode::CriticalB {
            phi_c: 0.79,
            phi_eta: 0.819,
        },
    )
    .unwrap_err();
    assert!(e.0.contains("point 3") && e.0.contains("sigma_sem"), "{e}");
    let pts = flow_points(&noisy_runs(7, 5, 0.01));
    let e = fit_model(
        &pts,
        FitMode::CriticalB {
            phi_c: 0.83,
            phi_eta: 0.819,
        },
    )
    .unwrap_err();
    assert!(e.0.contains("phi_c < phi_eta"), "{e}");
}

// Systematic limits of the transition analysis on noise-free model data (40 rates a decade):
// Delta sigma^2 is linear in phi only to leading order (Delta^2 / (phi - phi_c) changes by 4 %
// over the hysteretic runs) and the maximum is over discrete rates; gamma_dot_sigma is linear
// in phi only at phi_sigma and the drop is located to one rate step; eta is biased by finite
// rates by ~2 b sigma^1/2 / a (< 1e-3 at 1e-7). Measured biases are below 5e-5 in phi; 1e-4 allows
// for that and is still 10x smaller than the paper's quoted phi_c range.
const SYSTEMATIC_PHI: f64 = 1e-4;

#[test]
fn transitions_recovered_from_noise_free_model_curves() {
    let p = paper_like();
    let runs: Vec<RunData> = phis()
        .iter()
        .map(|&phi| synthetic_run(&p, phi, 1e-7, 1e-1, 40, 1e-3, None))
        .collect();
    let r = analysis::analyze(&runs, &AnalysisOptions::default());
    let pc = r.phi_c.as_ref().unwrap();
    let ps = r.phi_sigma.as_ref().unwrap();
    let pe = r.phi_eta.as_ref().unwrap();
    assert!(
        (pc.value - p.phi_c()).abs() < SYSTEMATIC_PHI,
        "phi_c {} vs {}",
        pc.value,
        p.phi_c()
    );
    assert!(
        (ps.value - p.phi_sigma()).abs() < SYSTEMATIC_PHI,
        "phi_sigma {} vs {}",
        ps.value,
        p.phi_sigma()
    );
    assert!(
        (pe.value - p.phi_eta).abs() < SYSTEMATIC_PHI,
        "phi_eta {} vs {}",
        pe.value,
        p.phi_eta
    );
    // a loop and a drop only between phi_c and phi_sigma (above phi_sigma both sweeps stay on
    // the upper branch, which flows down to zero rate); within 1e-3 of phi_c the loop (at 0.794
    // a window of 1.3 % in rate) is narrower than the rate step (6 %)
    for run in &r.runs {
        let hysteretic = run.stress_jump.is_some_and(|j| j.value > 5.0 * j.err);
        if run.phi < p.phi_c() || run.phi > p.phi_c() + 1e-3 {
            assert_eq!(
                hysteretic,
                run.phi > p.phi_c() && run.phi < p.phi_sigma(),
                "phi {}",
                run.phi
            );
            assert_eq!(
                run.gamma_dot_sigma.is_some(),
                run.phi > p.phi_c() && run.phi < p.phi_sigma(),
                "phi {}",
                run.phi
            );
        }
        // every run below phi_eta has inertial points
        assert_eq!(
            run.eta.is_some(),
            run.phi < p.phi_sigma(),
            "phi {}",
            run.phi
        );
    }
    // free exponent of eta: -4 exactly in the model (eta = 1/a^2); 1 % for the finite-rate bias
    let free = pe.free_exponent.as_ref().unwrap();
    assert!((free.exponent + 4.0).abs() < 0.04, "{free:?}");
    // eta^(-1/4) = a0^(1/2) (phi_eta - phi): slope^2 = a0 (finite-rate bias, 1 %)
    assert!(
        (pe.line.slope.powi(2) / p.a0 - 1.0).abs() < 0.01,
        "slope {}",
        pe.line.slope
    );
    // the model-implied phi_sigma from the measured phi_c, phi_eta
    let m = r.model_phi_sigma.unwrap();
    assert!((m.value - p.phi_sigma()).abs() < SYSTEMATIC_PHI);
}

#[test]
fn transitions_recovered_with_noise_within_errors() {
    let p = paper_like();
    for seed in [11u64, 12, 13] {
        let mut g = Gauss::new(seed);
        let runs: Vec<RunData> = phis()
            .iter()
            .map(|&phi| synthetic_run(&p, phi, 1e-7, 1e-1, 20, 0.01, Some(&mut g)))
            .collect();
        let r = analysis::analyze(&runs, &AnalysisOptions::default());
        for (name, est, truth) in [
            ("phi_c", &r.phi_c, p.phi_c()),
            ("phi_sigma", &r.phi_sigma, p.phi_sigma()),
            ("phi_eta", &r.phi_eta, p.phi_eta),
        ] {
            let e = est
                .as_ref()
                .unwrap_or_else(|| panic!("seed {seed}: no {name}: {:?}", r.notes));
            // 4 reported errors (statistics, see the pull tests) plus the systematic limit above
            assert!(
                (e.value - truth).abs() < 4.0 * e.err + SYSTEMATIC_PHI,
                "seed {seed}: {name} {} ± {} vs {truth}",
                e.value,
                e.err
            );
        }
        assert!(
            r.model_fit.is_some() && r.model_fit_free_b.is_some(),
            "{:?}",
            r.notes
        );
    }
}

#[test]
fn no_hysteresis_means_no_phi_c_and_a_note() {
    let p = paper_like();
    let runs: Vec<RunData> = [0.78, 0.785, 0.79]
        .iter()
        .map(|&phi| synthetic_run(&p, phi, 1e-6, 1e-1, 10, 0.01, Some(&mut Gauss::new(3))))
        .collect();
    let r = analysis::analyze(&runs, &AnalysisOptions::default());
    assert!(r.phi_c.is_none() && r.phi_sigma.is_none());
    assert!(
        r.notes.iter().any(|n| n.starts_with("phi_c:")),
        "{:?}",
        r.notes
    );
    assert!(r.phi_eta.is_some());
}

#[test]
fn hdf5_round_trip() {
    let dir = tempfile::tempdir().unwrap();
    let run = synthetic_run(
        &paper_like(),
        0.796,
        1e-5,
        1e-1,
        5,
        0.01,
        Some(&mut Gauss::new(9)),
    );
    let path = dir.path().join("r.h5");
    write_run(&path, &run).unwrap();
    let back = read_run(&path).unwrap();
    assert_eq!(back.phi, run.phi);
    assert_eq!(back.down, run.down);
    assert_eq!(back.up, run.up);
    assert_eq!(back.config, run.config);
    // a file without an up sweep reads as an empty up sweep
    let no_up = RunData {
        up: Default::default(),
        ..run
    };
    write_run(&path, &no_up).unwrap();
    assert!(read_run(&path).unwrap().up.is_empty());
}

/// Write a file with hdf5 directly, leaving parts of the layout out.
fn broken_file(path: &std::path::Path, with_phi: Option<f64>, groups: &[&str], datasets: &[&str]) {
    let f = hdf5::File::create(path).unwrap();
    if let Some(phi) = with_phi {
        f.new_attr::<f64>()
            .create("phi")
            .unwrap()
            .write_scalar(&phi)
            .unwrap();
    }
    f.new_attr::<u64>()
        .create("seed")
        .unwrap()
        .write_scalar(&1u64)
        .unwrap();
    for name in ["git_revision", "config"] {
        let v: hdf5::types::VarLenUnicode = "x".parse().unwrap();
        f.new_attr::<hdf5::types::VarLenUnicode>()
            .create(name)
            .unwrap()
            .write_scalar(&v)
            .unwrap();
    }
    if !groups.is_empty() {
        let fc = f.create_group("flow_curve").unwrap();
        for g in groups {
            let grp = fc.create_group(g).unwrap();
            for d in datasets {
                grp.new_dataset_builder()
                    .with_data(&[1e-3, 1e-2][..])
                    .create(*d)
                    .unwrap();
            }
        }
    }
}

#[test]
fn reader_errors_name_file_and_item() {
    let dir = tempfile::tempdir().unwrap();
    let all = [
        "gamma_dot",
        "sigma",
        "sigma_sem",
        "pressure",
        "z",
        "sliding_fraction",
    ];
    let p = dir.path().join("nogroup.h5");
    broken_file(&p, Some(0.8), &[], &[]);
    let e = read_run(&p).unwrap_err().to_string();
    assert!(
        e.contains("nogroup.h5") && e.contains("/flow_curve/down") && e.contains("no flow curve"),
        "{e}"
    );

    let p = dir.path().join("nosem.h5");
    broken_file(&p, Some(0.8), &["down"], &["gamma_dot", "sigma"]);
    let e = read_run(&p).unwrap_err().to_string();
    assert!(
        e.contains("nosem.h5") && e.contains("/flow_curve/down/sigma_sem"),
        "{e}"
    );

    let p = dir.path().join("nophi.h5");
    broken_file(&p, None, &["down"], &all);
    let e = read_run(&p).unwrap_err().to_string();
    assert!(e.contains("nophi.h5") && e.contains("`phi`"), "{e}");

    let p = dir.path().join("badphi.h5");
    broken_file(&p, Some(1.2), &["down"], &all);
    let e = read_run(&p).unwrap_err().to_string();
    assert!(e.contains("badphi.h5") && e.contains("(0, 1)"), "{e}");

    let p = dir.path().join("emptyup.h5");
    broken_file(&p, Some(0.8), &["down", "up"], &all);
    assert!(read_run(&p).is_ok());

    let p = dir.path().join("partialup.h5");
    broken_file(&p, Some(0.8), &["down"], &all);
    {
        let f = hdf5::File::open_rw(&p).unwrap();
        let up = f.group("flow_curve").unwrap().create_group("up").unwrap();
        up.new_dataset_builder()
            .with_data(&[1e-3][..])
            .create("gamma_dot")
            .unwrap();
    }
    let e = read_run(&p).unwrap_err().to_string();
    assert!(e.contains("/flow_curve/up/sigma"), "{e}");

    let p = dir.path().join("missing.h5");
    assert!(read_run(&p)
        .unwrap_err()
        .to_string()
        .contains("no such file"));
    let p = dir.path().join("text.h5");
    std::fs::write(&p, "not hdf5").unwrap();
    assert!(read_run(&p)
        .unwrap_err()
        .to_string()
        .contains("not an HDF5 file"));
}

fn analyze_cli(
    files: Vec<std::path::PathBuf>,
    json: bool,
    phi_c: Option<f64>,
) -> Result<String, String> {
    let mut out = Vec::new();
    let args = AnalyzeArgs {
        files,
        phi_c,
        phi_eta: None,
        significance: 5.0,
        n_inertial: 3,
        json,
    };
    analyze_cmd::execute(args, &mut out)?;
    Ok(String::from_utf8(out).unwrap())
}

#[test]
fn cli_analyze_reports_with_paper_values() {
    let dir = tempfile::tempdir().unwrap();
    let p = paper_like();
    let runs: Vec<RunData> = phis()
        .iter()
        .map(|&phi| synthetic_run(&p, phi, 1e-7, 1e-1, 20, 0.01, Some(&mut Gauss::new(4))))
        .collect();
    let files = write_runs(dir.path(), &runs);
    let v: serde_json::Value =
        serde_json::from_str(&analyze_cli(files.clone(), true, None).unwrap()).unwrap();
    for key in ["phi_c", "phi_sigma", "phi_eta"] {
        assert!(
            v[key]["value"].as_f64().is_some() && v[key]["err"].as_f64().unwrap() > 0.0,
            "{key}: {}",
            v[key]
        );
    }
    assert_eq!(v["paper"]["phi_sigma"].as_f64(), Some(0.8003));
    assert!(v["model_fit"]["params"]["a0"].as_f64().is_some());
    let text = analyze_cli(files.clone(), false, None).unwrap();
    assert!(
        text.contains("paper: 0.7925-0.795") && text.contains("0.7967-0.7988"),
        "{text}"
    );
    let e = analyze_cli(files, false, Some(1.5)).unwrap_err();
    assert!(
        e.starts_with("--phi-c = 1.5") && e.contains("(0, 1)"),
        "{e}"
    );
    let bad = dir.path().join("bad.h5");
    broken_file(&bad, Some(0.8), &[], &[]);
    let e = analyze_cli(vec![bad], false, None).unwrap_err();
    assert!(e.contains("bad.h5") && e.contains("no flow curve"), "{e}");
}

#[test]
fn largest_inertial_rate_is_the_top_of_the_model_inertial_branch() {
    use fricjam::analysis::transitions::largest_inertial_rate;
    use fricjam::model::{ideal_sweep, log_space, Branch, ModelParams};
    let opts = TransitionOptions::default();
    // synthetic_run's rates: 10 a decade from 1e-1 down to 1e-6
    let rates = log_space(1e-1, 1e-6, 51);
    let step = 10f64.powf(0.1);
    // phis checked at a continuous steep step, at a drop, without an inertial branch, and on
    // a frictionless curve (no step)
    let mut seen = [0; 4];
    let p = paper_like();
    for phi in phis() {
        let run = synthetic_run(&p, phi, 1e-6, 1e-1, 10, 1e-3, None);
        let got = largest_inertial_rate(&run, &opts);
        let curve = p.at(phi).flow_curve();
        let (down, _) = ideal_sweep(&curve, &rates, &[]);
        if phi < p.phi_c() {
            // one branch, but the frictional term makes its rise steeper than the drop
            // criterion between neighbouring rates: the rate below the steepest step
            let slope = |k: usize| (down[k].sigma / down[k + 1].sigma).ln() / step.ln();
            let steepest = (0..down.len() - 1).max_by(|&a, &b| slope(a).total_cmp(&slope(b))).unwrap();
            assert!(slope(steepest) > opts.min_drop_slope, "phi {phi}: not the case meant, steepest slope {}", slope(steepest));
            assert_eq!(got, Some(down[steepest + 1].gamma_dot), "phi {phi}");
            seen[0] += 1;
        } else if phi > p.phi_c() + 1e-3 && phi < p.phi_sigma() {
            // a drop (within 1e-3 of phi_c the loop is narrower than the rate step, see
            // transitions_recovered_from_noise_free_model_curves): the ideal sweep's first rate
            // on the lower branch
            let expected = down.iter().find(|pt| pt.branch == Branch::Lower).map(|pt| pt.gamma_dot);
            assert!(expected.is_some(), "phi {phi}: the model sweep does not drop");
            assert_eq!(got, expected, "phi {phi}");
            seen[1] += 1;
        } else if phi > p.phi_sigma() {
            // the decreasing sweep stays on the upper branch down to its yield stress
            assert_eq!(got, None, "phi {phi}");
            seen[2] += 1;
        }
    }
    // b = 0: the slope falls from Bagnold's 2 to the plastic 1/2 without a step, so the walk
    // decides: from the lowest rate up, the secant to the rate 10^0.5 lower (5 rates down)
    // must stay >= 1.8; the model's own stresses give the rate where it first falls below
    let frictionless = ModelParams::frictionless(100.0, 100.0, 0.84).unwrap();
    for phi in [0.78, 0.80, 0.82] {
        let run = synthetic_run(&frictionless, phi, 1e-6, 1e-1, 10, 1e-3, None);
        let got = largest_inertial_rate(&run, &opts);
        let (down, _) = ideal_sweep(&frictionless.at(phi).flow_curve(), &rates, &[]);
        let secant = |k: usize| (down[k].sigma / down[k + 5].sigma).ln() / 10f64.sqrt().ln();
        let first_failing = (0..down.len() - 5).rev().find(|&k| secant(k) < opts.min_bagnold_slope).unwrap();
        assert!(first_failing + 1 < down.len() - 5, "phi {phi}: not the case meant, the lowest secant fails");
        assert_eq!(got, Some(down[first_failing + 1].gamma_dot), "phi {phi}");
        seen[3] += 1;
    }
    assert_eq!(seen, [8, 3, 2, 3]);
}

#[test]
fn analyze_prints_start_rates_that_a_stress_configuration_takes() {
    let dir = tempfile::tempdir().unwrap();
    let p = paper_like();
    let phis = [0.79, 0.796, 0.81];
    let runs: Vec<RunData> = phis.iter().map(|&phi| synthetic_run(&p, phi, 1e-6, 1e-1, 10, 1e-3, None)).collect();
    let text = analyze_cli(write_runs(dir.path(), &runs), false, None).unwrap();
    let line = text.lines().find(|l| l.starts_with("start_rate = ")).unwrap_or_else(|| panic!("{text}"));
    assert!(text.contains("note: phi = 0.81: no inertial branch"), "{text}");
    let toml = format!("version = 1\nkind = \"stress\"\nseed = 1\n[system]\nn = 1024\nphi = [0.79, 0.796]\n[stress]\nsigma = [1e-4]\n{line}\n");
    let config = fricjam::config::RunConfig::from_toml(&toml, "test").unwrap();
    let stress = config.stress.unwrap();
    for (run, phi) in runs.iter().zip(&phis[..2]) {
        let expected = fricjam::analysis::transitions::largest_inertial_rate(run, &TransitionOptions::default()).unwrap();
        // the printed rates are exact (shortest round-trip form)
        assert_eq!(stress.start_rate.at(*phi).unwrap(), expected);
    }
    // the phi without an inertial branch is missing from the line, so a configuration that
    // lists it is refused with the field named
    let with_missing = toml.replace("phi = [0.79, 0.796]", "phi = [0.79, 0.796, 0.81]");
    let e = fricjam::config::RunConfig::from_toml(&with_missing, "test").unwrap_err().to_string();
    assert!(e.contains("stress.start_rate") && e.contains("needs a pair for phi = 0.81"), "{e}");
}
