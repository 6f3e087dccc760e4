//! `fricjam bench` argument errors: exit code 2 and a message naming the argument.

use std::process::Command;

fn bench(args: &[&str]) -> (i32, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_fricjam")).arg("bench").args(args).output().unwrap();
    (out.status.code().unwrap_or(-1), String::from_utf8_lossy(&out.stderr).into_owned())
}

#[test]
fn bad_arguments_exit_2_naming_the_argument() {
    for (args, name) in [
        (&["--n", "8001"][..], "n"),
        (&["--n", "0"][..], "n"),
        (&["--phi", "0.95"][..], "phi"),
        (&["--phi", "-0.1"][..], "phi"),
        (&["--rate", "-0.001"][..], "rate"),
        (&["--rate=-1e-3"][..], "rate"),
        (&["--dt", "0"][..], "dt"),
        (&["--dt", "0.3"][..], "dt"),
        (&["--steps", "0"][..], "steps"),
        // the race needs two stress samples (one every 100 steps) for a mean with an error
        (&["--steps", "199"][..], "steps"),
        (&["--threads", "0"][..], "threads"),
        (&["--mu", "-1"][..], "mu"),
        (&["--skin", "0"][..], "skin"),
        (&["--walls", "-0.001"][..], "walls"),
        (&["--walls", "nan"][..], "walls"),
    ] {
        let base: &[&str] = match name {
            "n" => &["--steps", "200"],
            "steps" => &["--n", "64"],
            _ => &["--n", "64", "--steps", "200"],
        };
        let (code, err) = bench(&[base, args].concat());
        assert_eq!(code, 2, "{args:?}: {err}");
        assert!(err.contains(&format!("invalid {name} = ")), "{args:?}: {err}");
    }
}

#[test]
fn malformed_and_conflicting_flags_exit_2() {
    for (args, word) in [
        (&["--steps", "ten"][..], "--steps"),
        (&["--threads", "two"][..], "--threads"),
        (&["--scaling", "--against-lammps"][..], "--against-lammps"),
        (&["--accuracy", "--scaling"][..], "--scaling"),
        (&["--walls", "1e-3", "--against-lammps"][..], "--against-lammps"),
        (&["--walls"][..], "--walls"),
        (&["--frobnicate"][..], "--frobnicate"),
    ] {
        let (code, err) = bench(args);
        assert_eq!(code, 2, "{args:?}: {err}");
        assert!(err.contains(word), "{args:?}: {err}");
    }
}

#[test]
fn small_run_prints_the_race_keys_as_json() {
    let out = Command::new(env!("CARGO_BIN_EXE_fricjam"))
        .args(["bench", "--n", "64", "--steps", "200", "--threads", "1", "--json"])
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    for key in [
        "engine_atom_steps_per_s",
        "lammps_1rank_atom_steps_per_s",
        "lammps_2rank_atom_steps_per_s",
        "ratio_vs_best_lammps",
        "threads",
        "engine_sigma_mean",
        "lammps_1rank_sigma_mean",
        "lammps_2rank_sigma_mean",
    ] {
        assert!(v.get(key).is_some(), "missing {key}");
    }
    assert_eq!(v["threads"], 1);
    assert!(v["engine_atom_steps_per_s"].as_f64().unwrap() > 0.0);
    // provenance: the request (seed among it) and the revision of the binary
    assert_eq!((v["request"]["n"].as_u64(), v["request"]["steps"].as_u64(), v["request"]["seed"].as_u64()), (Some(64), Some(200), Some(1)));
    assert!(v["git_revision"].as_str().is_some_and(|r| !r.is_empty()), "{}", v["git_revision"]);
    // and the machine: figures from different machines do not compare
    let machine = &v["machine"];
    let cpus = std::thread::available_parallelism().unwrap().get();
    assert_eq!(machine["logical_cpus"].as_u64(), Some(cpus as u64), "{machine}");
    let model = std::fs::read_to_string("/proc/cpuinfo").ok().and_then(|s| s.lines().find(|l| l.starts_with("model name")).and_then(|l| l.split_once(':')).map(|(_, m)| m.trim().to_string()));
    if let Some(model) = model {
        assert!(machine["cpu"].as_str().is_some_and(|c| c.starts_with(&model)), "{machine} against /proc/cpuinfo's {model:?}");
    }
    assert!(machine["caches"].is_array(), "{machine}");
}

#[test]
fn race_against_lammps_runs_it_before_and_after_the_engine_and_compares_with_the_means() {
    // 256 disks, 200 steps: four LAMMPS runs of about a quarter of a second (the venv of ci/setup)
    let out = Command::new(env!("CARGO_BIN_EXE_fricjam"))
        .args(["bench", "--n", "256", "--steps", "200", "--threads", "1", "--against-lammps", "--json"])
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let mut means = Vec::new();
    for ranks in [1, 2] {
        let both: Vec<f64> = v[format!("lammps_{ranks}rank_before_after")].as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect();
        assert!(both.len() == 2 && both.iter().all(|s| s.is_finite() && *s > 0.0), "{ranks} ranks: {both:?}");
        // the reported throughput is the mean of the two runs (round-off only)
        let mean = v[format!("lammps_{ranks}rank_atom_steps_per_s")].as_f64().unwrap();
        assert!((mean - 0.5 * (both[0] + both[1])).abs() <= 1e-12 * mean, "{ranks} ranks: {mean} against {both:?}");
        // the second run repeats the first's input on the same ranks: LAMMPS is deterministic there
        let sigmas: Vec<f64> = v[format!("lammps_{ranks}rank_sigma_before_after")].as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect();
        assert!(sigmas.len() == 2 && sigmas[0] > 0.0 && sigmas[0] == sigmas[1], "{ranks} ranks: {sigmas:?}");
        assert_eq!(v[format!("lammps_{ranks}rank_sigma_mean")].as_f64(), Some(sigmas[0]));
        means.push(mean);
    }
    // the ratio is against the better mean (round-off only)
    let (engine, ratio) = (v["engine_atom_steps_per_s"].as_f64().unwrap(), v["ratio_vs_best_lammps"].as_f64().unwrap());
    let best = means[0].max(means[1]);
    assert!((ratio - engine / best).abs() <= 1e-12 * ratio, "{ratio} against {engine} / {best}");
}

#[test]
fn threaded_race_also_runs_one_thread_in_turns_and_both_end_in_the_same_state() {
    // 4000 disks: two pieces of MIN_PARTICLES_PER_THREAD, so the threaded run is parallel;
    // 600 steps: a full turn and a short one
    let out = Command::new(env!("CARGO_BIN_EXE_fricjam"))
        .args(["bench", "--n", "4000", "--steps", "600", "--threads", "2", "--json"])
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["threads"], 2);
    let hash = v["engine_state_hash"].as_str().unwrap();
    assert_eq!(v["engine_1thread_state_hash"].as_str(), Some(hash), "1 and 2 threads must be bit-identical");
    let (two, one) = (v["engine_atom_steps_per_s"].as_f64().unwrap(), v["engine_1thread_atom_steps_per_s"].as_f64().unwrap());
    assert!(two > 0.0 && one > 0.0);
    for key in ["machine_thread_speedup", "machine_throughput_thread_speedup", "copies_thread_speedup", "copies_in_turns_thread_speedup"] {
        let ceiling = v[key].as_f64().unwrap();
        assert!(ceiling.is_finite() && ceiling > 0.0, "{key} {ceiling}");
    }
    // the printed speed-up is the ratio of the two printed speeds (round-off only)
    let speedup = v["thread_speedup"].as_f64().unwrap();
    assert!((speedup - two / one).abs() <= 1e-12 * two / one);
    // one speed-up per pair of turns (a turn of 500 steps and one of 100); that of the sums is
    // a weighted mean of them, so it lies between their least and most (round-off only)
    let by_turns: Vec<f64> = v["thread_speedup_by_turns"].as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect();
    assert_eq!(by_turns.len(), 2);
    let (lo, hi) = by_turns.iter().fold((f64::INFINITY, 0.0f64), |(l, h), &x| (l.min(x), h.max(x)));
    assert!(lo > 0.0 && lo <= speedup * (1.0 + 1e-12) && speedup <= hi * (1.0 + 1e-12), "{speedup} outside {by_turns:?}");
    // each pair of turns in detail: its speed-up as above, the probes positive, and the
    // threads' busy and waiting time weighted by the turns' steps (500 and 100) giving the
    // whole run's (round-off of the per-step means only)
    let turns = v["turns"].as_array().unwrap();
    assert_eq!(turns.len(), 2);
    let steps = [500.0, 100.0];
    let mut weighted = [[0.0; 2]; 2];
    for (k, t) in turns.iter().enumerate() {
        assert_eq!(t["thread_speedup"].as_f64(), Some(by_turns[k]));
        for key in ["copies_speedup", "machine_throughput_speedup", "one_thread_busy_us_per_step"] {
            let x = t[key].as_f64().unwrap();
            assert!(x.is_finite() && x > 0.0, "turn {k}: {key} {x}");
        }
        let each = t["busy_wait_us_per_step"].as_array().unwrap();
        assert_eq!(each.len(), 2);
        for (w, bw) in weighted.iter_mut().zip(each) {
            w[0] += steps[k] * bw[0].as_f64().unwrap() / 600.0;
            w[1] += steps[k] * bw[1].as_f64().unwrap() / 600.0;
        }
    }
    let whole = &v["engine_thread_busy_wait_us_per_step"];
    for (t, w) in weighted.iter().enumerate() {
        for c in 0..2 {
            let x = whole[t][c].as_f64().unwrap();
            assert!((w[c] - x).abs() <= 1e-9 * x.abs().max(1.0), "thread {t}: turns give {w:?}, the run {whole:?}");
        }
    }
    // where the threads' time went: busy and waiting a step, each thread; inside the regions,
    // so together at most the run's wall time a step (the same clock), N over the atom-steps a second
    let wall_us = |key: &str| 4000.0 / v[key].as_f64().unwrap() * 1e6;
    let threads: Vec<Vec<f64>> = v["engine_thread_busy_wait_us_per_step"].as_array().unwrap().iter().map(|t| t.as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect()).collect();
    assert_eq!(threads.len(), 2);
    for t in &threads {
        assert!(t.len() == 2 && t[0] > 0.0 && t[1] >= 0.0, "{threads:?}");
        assert!(t[0] + t[1] <= wall_us("engine_atom_steps_per_s") * (1.0 + 1e-9), "{threads:?} beyond the wall time");
    }
    let one = v["engine_1thread_busy_us_per_step"].as_f64().unwrap();
    assert!(one > 0.0 && one <= wall_us("engine_1thread_atom_steps_per_s") * (1.0 + 1e-9), "one thread busy {one}");
    // the threaded run's cut: each thread's first particle, then N, ascending
    let cut: Vec<u64> = v["engine_thread_cut"].as_array().unwrap().iter().map(|c| c.as_u64().unwrap()).collect();
    assert!(cut.len() == 3 && cut[0] == 0 && cut[0] < cut[1] && cut[1] < cut[2] && cut[2] == 4000, "cut {cut:?}");
}

#[test]
fn walls_bench_runs_the_engine_and_the_serial_step_to_the_same_state() {
    // 4000 disks cut into walls: two threads take part; 600 steps: a full turn and a short
    // one, each in stretches of 20 steps with list builds in between
    let out = Command::new(env!("CARGO_BIN_EXE_fricjam"))
        .args(["bench", "--n", "4000", "--steps", "600", "--threads", "2", "--walls", "3e-3", "--json"])
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!((v["threads"].as_u64(), v["steps"].as_u64()), (Some(2), Some(600)));
    assert_eq!(v["engine_state_hash"], v["serial_state_hash"], "the engine and the serial step must be bit-identical");
    assert_eq!(v["same_wall"], true);
    assert!(v["list_builds"].as_u64().unwrap() > 0 && v["shear_rate_end"].as_f64().unwrap() > 0.0, "the wall must move: {v}");
    let (engine, serial) = (v["engine_atom_steps_per_s"].as_f64().unwrap(), v["serial_atom_steps_per_s"].as_f64().unwrap());
    // the printed speed-up is the ratio of the two printed speeds (round-off only)
    assert!(engine > 0.0 && serial > 0.0 && (v["speedup"].as_f64().unwrap() - engine / serial).abs() <= 1e-12 * engine / serial);
}
