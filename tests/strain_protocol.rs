//! The strain-controlled protocol: configuration errors, the rate schedule, the shock that
//! the velocity shift prevents, HDF5 output read back by h5py, kill-and-resume bit for bit,
//! and an insta snapshot of a small deterministic sweep.

use fricjam::config::{Branch, RunConfig};
use fricjam::protocol::strain::{self, Quiet};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

fn bin() -> &'static str {
    env!("CARGO_BIN_EXE_fricjam")
}

#[test]
fn every_bad_config_names_its_key() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/config/bad");
    let mut seen = 0;
    for entry in std::fs::read_dir(&dir).unwrap() {
        let path = entry.unwrap().path();
        let text = std::fs::read_to_string(&path).unwrap();
        let expect = text.lines().next().unwrap().strip_prefix("# expect: ").expect("first line: # expect: MESSAGE");
        let err = RunConfig::load(path.to_str().unwrap()).unwrap_err().to_string();
        assert!(err.contains(expect), "{}: got '{err}', want '{expect}'", path.display());
        // the CLI prints the same line and exits with 2
        let out = Command::new(bin()).args(["run", path.to_str().unwrap(), "--out", "/nonexistent/never"]).output().unwrap();
        assert_eq!(out.status.code(), Some(2), "{}", path.display());
        assert!(String::from_utf8_lossy(&out.stderr).contains(expect));
        seen += 1;
    }
    assert!(seen >= 10);
}

#[test]
fn presets_are_valid_and_printable() {
    for (name, _) in fricjam::config::PRESETS {
        RunConfig::load(name).unwrap();
        let out = Command::new(bin()).args(["preset", "show", name]).output().unwrap();
        assert!(out.status.success());
        // what `preset show` prints is itself a valid configuration
        RunConfig::from_toml(&String::from_utf8_lossy(&out.stdout), name).unwrap();
    }
    let out = Command::new(bin()).args(["preset", "show", "nope"]).output().unwrap();
    assert_eq!(out.status.code(), Some(2));
}

#[test]
fn schedule_is_log_spaced_down_then_up() {
    let cfg = RunConfig::load("quick").unwrap();
    let s = cfg.strain.unwrap().schedule();
    let rates: Vec<f64> = s.iter().map(|p| p.1).collect();
    assert_eq!(s.len(), 9);
    assert_eq!(s[4], (Branch::Down, 1e-3));
    assert_eq!(s[8], (Branch::Up, 1e-1));
    for w in rates[..5].windows(2) {
        // 2 rates a decade: ratio sqrt(10), exact to round-off of powf
        assert!((w[0] / w[1] - 10f64.sqrt()).abs() < 1e-12);
    }
}

fn tiny_config(extra: &str) -> RunConfig {
    let text = format!(
        "version = 1\nkind = \"strain\"\nseed = 3\n[system]\nn = 128\nphi = [0.80]\n[strain]\nrate_max = 1e-1\nrate_min = 1e-2\nrates_per_decade = 1\nsweep = \"down-up\"\nwait_strain = 0.2\nmeasure_strain = 0.5\nsamples_per_rate = 100\n{extra}"
    );
    RunConfig::from_toml(&text, "test").unwrap()
}

fn tempdir() -> tempfile::TempDir {
    tempfile::tempdir().unwrap()
}

/// A finished tiny run that keeps snapshots: its configuration and its directory.
fn finished_tiny_run() -> (RunConfig, tempfile::TempDir) {
    let cfg = tiny_config("[output]\nsnapshots = true\n");
    let dir = tempdir();
    strain::run_all(&cfg, dir.path(), false, &Quiet).unwrap();
    (cfg, dir)
}

#[test]
fn results_file_has_the_documented_layout_and_provenance() {
    let (cfg, dir) = finished_tiny_run();
    let path = strain::result_path(dir.path(), 0.8);
    let f = hdf5::File::open(&path).unwrap();
    for attr in ["seed", "config", "git_revision", "phi"] {
        assert!(f.attr(attr).is_ok(), "missing attribute {attr}");
    }
    // the machine and pool its wall times were taken on, as `fricjam bench` names them
    assert_eq!(fricjam::io::read_attr_str(&f, "machine", &path).unwrap(), fricjam::io::Machine::this().to_string());
    assert_eq!(fricjam::io::read_attr_u64(&f, "pool_threads", &path).unwrap(), rayon::current_num_threads() as u64);
    for ds in ["gamma_dot", "sigma", "sigma_sem", "pressure", "z", "sliding_fraction"] {
        assert_eq!(f.dataset(&format!("flow_curve/down/{ds}")).unwrap().size(), 2);
        assert_eq!(f.dataset(&format!("flow_curve/up/{ds}")).unwrap().size(), 1);
    }
    assert_eq!(f.dataset("particles/all/position/value").unwrap().shape(), vec![3, 128, 2]);
    let csv = std::fs::read_to_string(dir.path().join("summary.csv")).unwrap();
    assert_eq!(csv.lines().count(), 4);
    // the config attribute is the resolved configuration and parses back to the same thing
    let cfg_text = fricjam::io::read_attr_str(&f, "config", &path).unwrap();
    assert_eq!(RunConfig::from_toml(&cfg_text, "attr").unwrap(), cfg);
}

/// The reference venv's python (h5py), as users read the files.
fn venv_python() -> PathBuf {
    let venv = std::env::var("FRICJAM_VENV")
        .map(PathBuf::from)
        .unwrap_or_else(|_| Path::new(env!("CARGO_MANIFEST_DIR")).join("reference/.venv"));
    let py = venv.join("bin/python");
    assert!(py.exists(), "{} missing: run `bash reference/setup_venv.sh` (ci/setup does)", py.display());
    py
}

#[test]
fn h5py_reads_the_results_as_users_will() {
    let cfg = tiny_config("");
    let dir = tempdir();
    strain::run_all(&cfg, dir.path(), false, &Quiet).unwrap();
    let path = strain::result_path(dir.path(), 0.8);
    let script = r#"
import sys, h5py, numpy as np
f = h5py.File(sys.argv[1], "r")
d = f["flow_curve/down"]
assert d["gamma_dot"].shape == (2,), d["gamma_dot"].shape
assert np.all(d["sigma"][...] > 0)
assert f.attrs["seed"] == 3
assert "kind" in f.attrs["config"]
assert isinstance(f.attrs["machine"], str) and "logical CPUs" in f.attrs["machine"], f.attrs["machine"]
assert f.attrs["pool_threads"] >= 1
ts = f["timeseries"]
print(len(ts), float(d["gamma_dot"][0]), float(f.attrs["phi"]))
"#;
    let out = Command::new(venv_python()).arg("-c").arg(script).arg(&path).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    assert_eq!(String::from_utf8_lossy(&out.stdout).trim(), "3 0.1 0.8");
}

/// All datasets of a result file except wall-clock ones, as raw bits.
fn result_bits(path: &Path) -> Vec<(String, Vec<u64>)> {
    let f = hdf5::File::open(path).unwrap();
    let mut out = Vec::new();
    fn walk(g: &hdf5::Group, prefix: &str, out: &mut Vec<(String, Vec<u64>)>) {
        let mut names = g.member_names().unwrap();
        names.sort();
        for n in names {
            let full = format!("{prefix}/{n}");
            if let Ok(sub) = g.group(&n) {
                walk(&sub, &full, out);
            } else if let Ok(ds) = g.dataset(&n) {
                if let Ok(v) = ds.read_raw::<f64>() {
                    out.push((full, v.iter().map(|x| x.to_bits()).collect()));
                }
            }
        }
    }
    walk(&f, "", &mut out);
    out
}

#[test]
fn a_damaged_checkpoint_is_an_error_that_names_it() {
    let (_, dir) = finished_tiny_run();
    let ckpt = strain::checkpoint_path(dir.path(), 0.8);
    assert!(strain::read_checkpoint(&ckpt).is_ok());
    // a snapshot count that does not divide the stored values (once it made chunks(0) panic)
    {
        let f = hdf5::File::open_rw(&ckpt).unwrap();
        let count = f.attr("snapshot_count").unwrap().read_scalar::<u64>().unwrap();
        f.delete_attr("snapshot_count").unwrap();
        f.new_attr::<u64>().create("snapshot_count").unwrap().write_scalar(&(1_000_000 + count)).unwrap();
    }
    let err = strain::read_checkpoint(&ckpt).err().expect("a damaged checkpoint must not load").to_string();
    assert!(err.contains("snapshot_count") && err.contains(&ckpt.display().to_string()), "{err}");
}

#[test]
fn killed_run_resumes_bit_for_bit() {
    let text = "version = 1\nkind = \"strain\"\nseed = 5\n[system]\nn = 256\nphi = [0.80]\n[strain]\nrate_max = 1e-1\nrate_min = 1e-2\nrates_per_decade = 2\nsweep = \"down-up\"\nwait_strain = 0.3\nmeasure_strain = 1.0\nsamples_per_rate = 200\ncheckpoint_every_steps = 97\n";
    let work = tempdir();
    let cfg_path = work.path().join("kill.toml");
    std::fs::write(&cfg_path, text).unwrap();
    // uninterrupted reference
    let full = work.path().join("full");
    let st = Command::new(bin()).args(["run", cfg_path.to_str().unwrap(), "--out", full.to_str().unwrap()]).output().unwrap();
    assert!(st.status.success(), "{}", String::from_utf8_lossy(&st.stderr));
    // the same run, killed (SIGKILL) at several moments, resumed each time
    let cut = work.path().join("cut");
    let ckpt = strain::checkpoint_path(&cut, 0.8);
    let mut child = Command::new(bin()).args(["run", cfg_path.to_str().unwrap(), "--out", cut.to_str().unwrap()]).stderr(Stdio::null()).stdout(Stdio::null()).spawn().unwrap();
    let mut kills = 0;
    loop {
        // wait for a checkpoint, then kill at once: mid-rate for sure at 97-step checkpoints
        let t0 = std::time::Instant::now();
        while !ckpt.exists() && t0.elapsed().as_secs() < 60 {
            std::thread::sleep(std::time::Duration::from_millis(5));
        }
        std::thread::sleep(std::time::Duration::from_millis(30 * kills as u64));
        if child.try_wait().unwrap().is_some() {
            break;
        }
        child.kill().unwrap();
        child.wait().unwrap();
        kills += 1;
        if kills == 3 {
            break;
        }
        child = Command::new(bin()).args(["run", "--resume", cut.to_str().unwrap()]).stderr(Stdio::null()).stdout(Stdio::null()).spawn().unwrap();
    }
    assert!(kills >= 2, "the run finished after {kills} kills: make it longer");
    let st = Command::new(bin()).args(["run", "--resume", cut.to_str().unwrap()]).output().unwrap();
    assert!(st.status.success(), "{}", String::from_utf8_lossy(&st.stderr));
    let (a, b) = (result_bits(&strain::result_path(&full, 0.8)), result_bits(&strain::result_path(&cut, 0.8)));
    assert!(!a.is_empty());
    assert_eq!(a.len(), b.len());
    for ((na, va), (nb, vb)) in a.iter().zip(&b) {
        assert_eq!(na, nb);
        assert!(va == vb, "dataset {na} differs after kill and resume");
    }
    // no temporary files are left behind
    let leftovers: Vec<_> = walk_files(&cut).into_iter().filter(|p| p.to_string_lossy().ends_with(".tmp") && !p.to_string_lossy().contains("checkpoints")).collect();
    assert!(leftovers.is_empty(), "{leftovers:?}");
}

fn walk_files(dir: &Path) -> Vec<PathBuf> {
    let mut out = Vec::new();
    for e in std::fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        if p.is_dir() {
            out.extend(walk_files(&p));
        } else {
            out.push(p);
        }
    }
    out
}

/// Pressure after a 10x rate drop, with or without the velocity shift of SPEC 3.
fn pressure_after_rate_drop(shift: bool) -> (f64, f64) {
    use fricjam::{contact::ContactLaw, measure, prepare, simulation::Simulation};
    let (mut p, mut b) = prepare::random_packing(1024, 0.80, 8).unwrap();
    b.shear_rate = 0.5;
    prepare::impose_profile(&mut p, 0.5);
    let mut sim = Simulation::new(p, b, ContactLaw::default(), 0.05, 0.3).unwrap();
    sim.run(400).unwrap();
    let before = measure::stress(&sim).pressure();
    sim.set_shear_rate(0.05, shift);
    let mut worst: f64 = 0.0;
    for _ in 0..200 {
        sim.step().unwrap();
        worst = worst.max(measure::stress(&sim).pressure());
    }
    (before, worst)
}

/// The shock check: after a rate drop the pressure may not exceed its value before the drop
/// (the lower rate has the lower pressure on both branches; a shock overshoots by far).
fn no_shock(shift: bool) -> bool {
    let (before, worst) = pressure_after_rate_drop(shift);
    worst < before
}

#[test]
fn velocity_shift_at_a_rate_change_prevents_the_shock() {
    assert!(no_shock(true), "{:?}", pressure_after_rate_drop(true));
    // the same check fails without the shift: a boundary mismatch of 0.45 L ~ 12 drives
    // the soft disks into each other
    assert!(!no_shock(false), "{:?}", pressure_after_rate_drop(false));
}

#[test]
fn small_sweep_summary_snapshot() {
    let cfg = tiny_config("");
    let dir = tempdir();
    strain::run_all(&cfg, dir.path(), false, &Quiet).unwrap();
    let curves = strain::read_flow_curves(&strain::result_path(dir.path(), 0.8)).unwrap();
    // 4 significant digits: far above round-off, so the snapshot is platform-stable, and
    // well below the physics changes a regression would make
    let mut table = String::from("branch gamma_dot sigma sigma_sem pressure z sliding\n");
    for (branch, pts) in curves {
        for p in pts {
            table += &format!(
                "{branch} {:.3e} {:.3e} {:.2e} {:.3e} {:.3} {:.3}\n",
                p.gamma_dot, p.sigma, p.sigma_sem, p.pressure, p.z, p.sliding_fraction
            );
        }
    }
    insta::assert_snapshot!(table);
}

#[test]
fn plot_writes_flow_curves_and_hysteresis_figures() {
    let cfg = tiny_config("");
    let dir = tempdir();
    strain::run_all(&cfg, dir.path(), false, &Quiet).unwrap();
    let out = dir.path().join("figs");
    let file = strain::result_path(dir.path(), 0.8);
    let st = Command::new(bin()).args(["plot", file.to_str().unwrap(), "--out", out.to_str().unwrap()]).output().unwrap();
    assert!(st.status.success(), "{}", String::from_utf8_lossy(&st.stderr));
    for name in ["flow_curves.png", "flow_curves.svg", "hysteresis_phi_0p80000.png", "hysteresis_phi_0p80000.svg"] {
        let meta = std::fs::metadata(out.join(name)).unwrap();
        assert!(meta.len() > 1000, "{name} is nearly empty");
    }
    // a file that is not a result file is a clear error, not a panic
    let bogus = dir.path().join("config.toml");
    let st = Command::new(bin()).args(["plot", bogus.to_str().unwrap()]).output().unwrap();
    assert_eq!(st.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&st.stderr).contains("config.toml"));
}
