//! `fricjam validate [--live] [--json] [SCENE...]`: the engine against the LAMMPS fixtures
//! (checks and tolerances: src/validate.rs). Exit code 0 if every check passes, 1 if one
//! fails, 2 on a usage or data error (missing fixture, bad scene, LAMMPS not runnable).
//!
//! `--live` first reruns LAMMPS (reference/driver.py through reference/env.sh) for each scene
//! into a temporary folder, compares the engine with those fresh files, and checks that the
//! committed fixture is bit-identical to the fresh one (reference/same_fixtures.py). It also
//! confirms a known LAMMPS limit: `gran/hooke/history` rejects mu > 1e4.

use crate::validate::{self, Check, Kind};
use crate::{Error, Result};
use clap::Args;
use std::path::{Path, PathBuf};
use std::process::Command;

#[derive(Args, Debug)]
pub struct ValidateArgs {
    /// Scene names (fixtures/scenes/NAME.json) or paths; default: every scene.
    pub scenes: Vec<String>,
    /// Regenerate the LAMMPS side now (needs the reference venv) and compare against that.
    #[arg(long)]
    pub live: bool,
    #[arg(long)]
    pub json: bool,
    /// Folder with scenes/ and lammps/.
    #[arg(long, default_value = "fixtures")]
    pub fixtures: PathBuf,
}

pub fn main(a: ValidateArgs) -> i32 {
    match run(&a) {
        Ok(checks) => {
            if checks.iter().all(|c| c.pass) {
                0
            } else {
                1
            }
        }
        Err(e) => {
            eprintln!("error: {e}");
            2
        }
    }
}

fn run(a: &ValidateArgs) -> Result<Vec<Check>> {
    let scenes = validate::scene_paths(&a.fixtures.join("scenes"), &a.scenes)?;
    let live_dir = if a.live {
        let d = std::env::temp_dir().join(format!("fricjam-validate-{}", std::process::id()));
        std::fs::create_dir_all(&d).map_err(|e| Error::data(d.display(), format!("cannot create: {e}")))?;
        Some(d)
    } else {
        None
    };
    let result = run_scenes(a, &scenes, live_dir.as_deref());
    if let Some(d) = &live_dir {
        let _ = std::fs::remove_dir_all(d);
    }
    let checks = result?;
    if a.json {
        super::print_json(&checks)?;
    } else {
        print!("{}", validate::table(&checks));
        let failed = checks.iter().filter(|c| !c.pass).count();
        let xfail = checks.iter().filter(|c| c.pass && matches!(c.kind, Kind::Deviation { .. })).count();
        println!("{} checks, {} failed, {} known deviations present (XFAIL)", checks.len(), failed, xfail);
    }
    Ok(checks)
}

fn run_scenes(a: &ValidateArgs, scenes: &[PathBuf], live: Option<&Path>) -> Result<Vec<Check>> {
    let mut checks = Vec::new();
    for s in scenes {
        let name = s.file_stem().map(|n| n.to_string_lossy().to_string()).unwrap_or_default();
        let committed = a.fixtures.join("lammps").join(format!("{name}.h5"));
        let fixture = match live {
            Some(dir) => {
                let fresh = dir.join(format!("{name}.h5"));
                // the same --command as reference/regenerate.sh records, so the files can be identical
                let command = format!("reference/regenerate.sh {name}   # = reference/env.sh python reference/driver.py fixtures/scenes/{name}.json fixtures/lammps/{name}.h5");
                let (ok, log) = shell(Command::new("reference/env.sh").args(["python", "reference/driver.py"]).arg(s).arg(&fresh).args(["--command", &command]))?;
                if !ok {
                    return Err(Error::data(s.display(), format!("LAMMPS run failed:\n{log}")));
                }
                let (same, log) = shell(Command::new("reference/env.sh").args(["python", "reference/same_fixtures.py"]).arg(&fresh).arg(&committed))?;
                checks.push(Check {
                    scene: name.clone(),
                    observable: "committed fixture = fresh LAMMPS run (bit for bit)".into(),
                    engine: f64::NAN,
                    lammps: f64::NAN,
                    difference: if same { 0.0 } else { 1.0 },
                    kind: Kind::Agreement { tolerance: 0.0 },
                    reason: if same { "pinned LAMMPS is deterministic serially".into() } else { format!("differs: {}", log.trim()) },
                    pass: same,
                });
                fresh
            }
            None => committed,
        };
        checks.extend(validate::validate_scene(s, &fixture)?);
    }
    if let Some(dir) = live {
        checks.push(mu_limit(scenes, dir)?);
    }
    Ok(checks)
}

/// Known LAMMPS limit, live: a scene with mu = 1e6 (SPEC 7's sticking value) is rejected.
fn mu_limit(scenes: &[PathBuf], dir: &Path) -> Result<Check> {
    let src = scenes.iter().find(|p| p.file_stem().is_some_and(|n| n == "oblique_sticking_equal")).cloned()
        .unwrap_or_else(|| PathBuf::from("fixtures/scenes/oblique_sticking_equal.json"));
    let mut scene = crate::scene::Scene::load(&src)?;
    scene.contact.mu = 1e6;
    scene.name = "mu_1e6".into();
    let path = dir.join("mu_1e6.json");
    scene.save(&path)?;
    let (ok, log) = shell(Command::new("reference/env.sh").args(["python", "reference/driver.py"]).arg(&path).arg(dir.join("mu_1e6.h5")))?;
    // the same scene with mu = 1e4 is a committed fixture, so the rejection is the mu limit
    let rejected = !ok && log.contains("Illegal pair_style command");
    Ok(Check {
        scene: "mu_1e6".into(),
        observable: "XFAIL LAMMPS rejects mu = 1e6 (so sticking scenes use 1e4)".into(),
        engine: f64::NAN,
        lammps: f64::NAN,
        difference: if rejected { 1.0 } else { 0.0 },
        kind: Kind::Deviation { present_above: 0.0, bound: 1.0 },
        reason: "gran/hooke/history: mu > 1e4 is an error; XPASS means the pinned LAMMPS now accepts it".into(),
        pass: rejected,
    })
}

/// Run a command, returning (success, stdout + stderr).
fn shell(c: &mut Command) -> Result<(bool, String)> {
    let out = c.output().map_err(|e| Error::Other(format!("cannot run {:?}: {e} (run from the repository root)", c.get_program())))?;
    let mut log = String::from_utf8_lossy(&out.stdout).to_string();
    log += &String::from_utf8_lossy(&out.stderr);
    Ok((out.status.success(), log))
}
