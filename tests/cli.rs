//! The command line as scripts use it: JSON keys, exit codes, one-line errors naming the
//! argument and its allowed range.

use std::process::Command;

fn fricjam(args: &[&str]) -> (i32, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_fricjam")).args(args).output().unwrap();
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).to_string(),
        String::from_utf8_lossy(&out.stderr).to_string(),
    )
}

#[test]
fn collide_json_has_the_documented_keys() {
    let (code, out, err) = fricjam(&["collide", "--d1", "1", "--d2", "0.7", "--vn", "1e-3", "--vt", "2e-3", "--omega1", "-1e-3", "--json"]);
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    for key in ["contact_time", "e_n", "e_t", "v1", "v2", "omega1", "omega2"] {
        assert!(v.get(key).is_some(), "missing {key}");
    }
    assert_eq!(v["v1"].as_array().unwrap().len(), 2);
    // head-on: e_t is null (no incoming tangential velocity)
    let (_, out, _) = fricjam(&["collide", "--d1", "1", "--d2", "1", "--vn", "1e-3", "--json"]);
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert!(v["e_t"].is_null());
}

#[test]
fn shear_json_has_the_documented_keys() {
    let (code, out, err) = fricjam(&["shear", "--n", "64", "--phi", "0.8", "--rate", "0.05", "--strain-wait", "0.1", "--strain-measure", "0.3", "--seed", "2", "--json"]);
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    for key in ["sigma_mean", "sigma_sem", "pressure_mean", "z_mean", "sliding_fraction", "steps", "wall_s", "atom_steps_per_s", "threads"] {
        assert!(v.get(key).is_some(), "missing {key}");
    }
    assert_eq!(v["steps"].as_u64().unwrap(), 160);
}

#[test]
fn bad_arguments_exit_2_with_the_argument_and_range_named() {
    let base = ["shear", "--n", "64", "--phi", "0.8", "--rate", "0.01", "--strain-measure", "0.1"];
    let cases: Vec<(Vec<&str>, &str)> = vec![
        (vec!["--phi", "0"], "phi = 0: must be in (0, 0.9069)"),
        (vec!["--phi", "0.95"], "phi = 0.95: must be in (0, 0.9069)"),
        (vec!["--mu", "-1"], "mu = -1: must be >= 0"),
        (vec!["--rate", "0"], "rate = 0: the strain rate must be > 0"),
        (vec!["--dt", "0.3"], "dt = 0.3: must be in (0, 0.2910)"),
        (vec!["--n", "63"], "n = 63: must be a positive multiple of 4"),
    ];
    for (extra, message) in cases {
        let mut args: Vec<&str> = base.to_vec();
        // later flags override earlier ones in clap only for repeated args: rebuild instead
        for pair in extra.chunks(2) {
            if let Some(pos) = args.iter().position(|a| *a == pair[0]) {
                args[pos + 1] = pair[1];
            } else {
                args.extend_from_slice(pair);
            }
        }
        let (code, _, err) = fricjam(&args);
        assert_eq!(code, 2, "{args:?}: {err}");
        assert!(err.contains(message), "{args:?}: {err}");
        assert_eq!(err.trim().lines().count(), 1, "one line: {err}");
        assert!(!err.contains("panicked"));
    }
    let (code, _, err) = fricjam(&["collide", "--d1", "1", "--d2", "1", "--vn", "-1"]);
    assert_eq!(code, 2);
    assert!(err.contains("vn = -1"), "{err}");
}

/// DIR/s.toml: a short stress configuration in the `run` format (`head`: seed, [system], the
/// start of [stress]), which `fricjam run` and `fricjam stress` both read.
fn stress_config(dir: &std::path::Path, head: &str) -> std::path::PathBuf {
    let cfg = dir.join("s.toml");
    let text = format!("version = 1\nkind = \"stress\"\n{head}t_run = 300.0\njam_window = 50.0\nprofile_interval = 50.0\nprofile_bins = 4\n");
    std::fs::write(&cfg, text).unwrap();
    cfg
}

/// `fricjam run` on [`stress_config`] into DIR/out: exit code, stdout, stderr and the output folder.
fn run_stress(dir: &std::path::Path, head: &str) -> (i32, String, String, std::path::PathBuf) {
    let cfg = stress_config(dir, head);
    let out = dir.join("out");
    let (code, stdout, err) = fricjam(&["run", cfg.to_str().unwrap(), "--out", out.to_str().unwrap()]);
    (code, stdout, err, out)
}

#[test]
fn run_takes_a_stress_configuration() {
    let dir = tempfile::tempdir().unwrap();
    let (code, stdout, err, out) = run_stress(dir.path(), "seed = 2\n[system]\nn = 256\nphi = [0.79]\n[stress]\nsigma = [2e-3]\nstart_strain = 0.1\n");
    assert_eq!(code, 0, "{err}");
    assert!(stdout.contains("phi,sigma,samples_done"), "{stdout}");
    assert!(out.join("config.toml").exists() && out.join("summary.csv").exists());
    // rerunning skips the finished point
    let (code, _, err) = fricjam(&["run", "--resume", out.to_str().unwrap()]);
    assert_eq!(code, 0, "{err}");
    assert!(err.contains("0 computed, 1 already done; 1 finished and 0 failed"), "{err}");
    // `fricjam plot DIR` redraws the stress figures from the finished points
    let figs = out.join("figures");
    std::fs::remove_dir_all(&figs).ok();
    let (code, _, err) = fricjam(&["plot", out.to_str().unwrap()]);
    assert_eq!(code, 0, "{err}");
    assert!(figs.join("fig3_timeseries_phi_0.7900.png").exists() && figs.join("fig6_flow_curve.png").exists(), "{err}");
    // a model needs all four parameters
    let (code, _, err) = fricjam(&["plot", out.to_str().unwrap(), "--model-a0", "100"]);
    assert_eq!(code, 2, "{err}");
}

#[test]
fn a_start_rate_per_phi_reuses_points_of_the_same_rate_and_refuses_others() {
    // the point key holds the rate the phi starts from, not the form the configuration gives
    let dir = tempfile::tempdir().unwrap();
    let head = |rate: &str| format!("seed = 2\n[system]\nn = 128\nphi = [0.79]\n[stress]\nsigma = [2e-3]\nwall_thickness = 1.0\nstart_rate = {rate}\nstart_strain = 0.05\n");
    let out = dir.path().join("out");
    let stress = |rate: &str| {
        let cfg = stress_config(dir.path(), &head(rate));
        fricjam(&["stress", cfg.to_str().unwrap(), "--out", out.to_str().unwrap(), "--no-plots"])
    };
    let (code, _, err) = stress("1e-3");
    assert_eq!(code, 0, "{err}");
    let (code, _, err) = stress("[[0.79, 1e-3]]");
    assert_eq!(code, 0, "{err}");
    assert!(err.contains("0 computed, 1 already done"), "{err}");
    let (code, _, err) = stress("[[0.79, 2e-3]]");
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("different configuration for this point"), "{err}");
}

#[test]
fn a_sweep_with_a_failed_point_says_so_and_exits_1() {
    // walls one d_max thick under sigma = 5e-2: a bulk disk gets behind a wall (tests/stress.rs)
    let dir = tempfile::tempdir().unwrap();
    let (code, _, err, out) = run_stress(
        dir.path(),
        "seed = 5\n[system]\nn = 128\nphi = [0.7975]\n[stress]\nsigma = [5e-2]\nwall_thickness = 1.0\nstart_rate = 1e-3\nstart_strain = 0.05\n",
    );
    assert_eq!(code, 1, "{err}");
    assert!(err.contains("escaped behind a wall") && err.contains("1 point(s) of this run failed (1 in the sweep"), "{err}");
    assert!(out.join("summary_failed.csv").exists() && out.join("points/phi_0.7975_sigma_5.000e-2_s0.failed.h5").exists());
    // a rerun does not run it again, and says so again
    let (code, _, err) = fricjam(&["run", "--resume", out.to_str().unwrap()]);
    assert_eq!(code, 1, "{err}");
    assert!(err.contains("0 computed, 1 already done; 0 finished and 1 failed"), "{err}");
    // drawing the figures lists it and succeeds
    let (code, _, err) = fricjam(&["plot", out.to_str().unwrap()]);
    assert_eq!(code, 0, "{err}");
    assert!(err.contains("failed: point 0"), "{err}");
    // `fricjam stress` reads the run directory's own configuration (the `run` format) too
    let written = out.join("config.toml");
    let (code, listed, err) = fricjam(&["stress", written.to_str().unwrap(), "--out", out.to_str().unwrap(), "--list"]);
    assert_eq!(code, 0, "{err}");
    assert!(listed.trim().ends_with("failed"), "{listed}");
    // but not a strain-controlled one
    let strain = dir.path().join("strain.toml");
    std::fs::write(&strain, fricjam(&["preset", "show", "quick"]).1).unwrap();
    let (code, _, err) = fricjam(&["stress", strain.to_str().unwrap(), "--out", out.to_str().unwrap(), "--list"]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("not a stress-controlled configuration") && err.contains("fricjam run"), "{err}");
}

#[test]
fn stress_list_shows_each_points_state_and_a_shard_answers_for_its_own() {
    // point 1 fails as in the test above (sigma = 5e-2 on walls one d_max thick); point 0 flows
    let dir = tempfile::tempdir().unwrap();
    let cfg = stress_config(
        dir.path(),
        "seed = 5\n[system]\nn = 128\nphi = [0.7975]\n[stress]\nsigma = [1e-4, 5e-2]\nwall_thickness = 1.0\nstart_rate = 1e-3\nstart_strain = 0.05\n",
    );
    let out = dir.path().join("out");
    let stress = |extra: &[&str]| {
        let mut args = vec!["stress", cfg.to_str().unwrap(), "--out", out.to_str().unwrap(), "--no-plots"];
        args.extend_from_slice(extra);
        fricjam(&args)
    };
    let (code, listed, err) = stress(&["--list"]);
    assert_eq!(code, 0, "{err}");
    assert_eq!(listed.lines().map(|l| l.split_whitespace().last().unwrap()).collect::<Vec<_>>(), vec!["to-run", "to-run"], "{listed}");
    let (code, _, err) = stress(&["--point", "1"]);
    assert_eq!(code, 1, "{err}");
    // point 0's run succeeds: the failure belongs to the other point
    let (code, _, err) = stress(&["--point", "0"]);
    assert_eq!(code, 0, "{err}");
    assert!(err.contains("failed: point 1"), "{err}");
    let (_, listed, _) = stress(&["--list"]);
    assert_eq!(listed.lines().map(|l| l.split_whitespace().last().unwrap()).collect::<Vec<_>>(), vec!["finished", "failed"], "{listed}");
}

#[test]
fn shards_started_together_in_a_fresh_folder_both_finish() {
    // both write config.toml (and the summaries) at once: each through its own temporary file
    let dir = tempfile::tempdir().unwrap();
    let cfg = dir.path().join("s.toml");
    std::fs::write(
        &cfg,
        "seed = 2\n[system]\nn = 256\nphi = [0.79]\n[stress]\nsigma = [2e-3, 3e-3]\nstart_strain = 0.02\nt_run = 100.0\njam_window = 20.0\nprofile_interval = 50.0\nprofile_bins = 4\n",
    )
    .unwrap();
    let out = dir.path().join("out");
    let shard = |k: &str| {
        Command::new(env!("CARGO_BIN_EXE_fricjam"))
            .args(["stress", cfg.to_str().unwrap(), "--out", out.to_str().unwrap(), "--points", k, "--no-plots"])
            .env("RAYON_NUM_THREADS", "1")
            .stdout(std::process::Stdio::null())
            .stderr(std::process::Stdio::piped())
            .spawn()
            .unwrap()
    };
    let (a, b) = (shard("0/2"), shard("1/2"));
    for (k, child) in [a, b].into_iter().enumerate() {
        let out = child.wait_with_output().unwrap();
        assert!(out.status.success(), "shard {k}/2 failed: {}", String::from_utf8_lossy(&out.stderr));
    }
    let points = std::fs::read_dir(out.join("points")).unwrap().count();
    assert_eq!(points, 2, "one point file per shard");
    let leftovers: Vec<_> = std::fs::read_dir(&out).unwrap().filter_map(|e| e.ok()).filter(|e| e.file_name().to_string_lossy().ends_with(".tmp")).collect();
    assert!(leftovers.is_empty(), "temporary files left: {leftovers:?}");
}

#[test]
fn version_names_the_revision_that_output_files_carry() {
    // scripts (ci/nightly) record what ran from the binary itself, not from the work tree
    let (code, out, err) = fricjam(&["--version"]);
    assert_eq!(code, 0, "{err}");
    let revision = fricjam::io::git_revision();
    assert_eq!(out.trim(), format!("fricjam {} (git {revision})", env!("CARGO_PKG_VERSION")));
}

#[test]
fn stress_given_a_preset_name_as_its_file_points_to_preset() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("never");
    let (code, _, err) = fricjam(&["stress", "quick-stress", "--out", out.to_str().unwrap()]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("(for the preset, `--preset quick-stress`)"), "{err}");
    assert!(!out.exists());
}

#[test]
fn plot_of_a_run_directory_with_nothing_finished_says_so() {
    let dir = tempfile::tempdir().unwrap();
    let (_, config, _) = fricjam(&["preset", "show", "quick"]);
    std::fs::write(dir.path().join("config.toml"), config).unwrap();
    let (code, _, err) = fricjam(&["plot", dir.path().to_str().unwrap()]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("no packing fraction has finished yet") && err.contains("nothing to plot"), "{err}");
    assert!(!dir.path().join("flow_curves.png").exists());
}
