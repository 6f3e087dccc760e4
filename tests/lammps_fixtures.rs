//! Gates on the committed LAMMPS fixtures (fixtures/lammps/*.h5; no LAMMPS needed): every
//! check of `fricjam validate` (src/validate.rs, tolerances and their reasons there) must pass,
//! the known deviations must still be present (an expected-failures list that fails when one
//! disappears), the checks must be able to fail, and bad input must name the file and field.

use fricjam::validate::{self, Check};
use std::path::{Path, PathBuf};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn scene(name: &str) -> PathBuf {
    root().join("fixtures/scenes").join(format!("{name}.json"))
}

fn fixture(name: &str) -> PathBuf {
    root().join("fixtures/lammps").join(format!("{name}.h5"))
}

fn checks_of(names: &[String]) -> Vec<Check> {
    names
        .iter()
        .flat_map(|n| validate::validate_scene(&scene(n), &fixture(n)).unwrap_or_else(|e| panic!("{n}: {e}")))
        .collect()
}

fn all_names(filter: impl Fn(&str) -> bool) -> Vec<String> {
    let v: Vec<String> = validate::scene_paths(&root().join("fixtures/scenes"), &[])
        .unwrap()
        .iter()
        .map(|p| p.file_stem().unwrap().to_string_lossy().to_string())
        .filter(|n| filter(n))
        .collect();
    assert!(!v.is_empty());
    v
}

fn assert_all_pass(checks: &[Check]) {
    let failed: Vec<&Check> = checks.iter().filter(|c| !c.pass).collect();
    assert!(failed.is_empty(), "failed checks:\n{}", validate::table(&failed.into_iter().cloned().collect::<Vec<_>>()));
}

fn is_many_body(n: &str) -> bool {
    n.starts_with("shear_") || n.starts_with("static_")
}

#[test]
fn few_body_scenes_agree_with_lammps_step_by_step() {
    let checks = checks_of(&all_names(|n| !is_many_body(n)));
    assert!(checks.len() >= 70, "{} checks", checks.len());
    assert_all_pass(&checks);
}

#[test]
fn many_body_scenes_agree_with_lammps() {
    let names = all_names(is_many_body);
    // the set: 64 and 512 disks, two rates, frictional and frictionless, a static packing
    assert_eq!(names.len(), 9, "{names:?}");
    let checks = checks_of(&names);
    assert_all_pass(&checks);
}

/// The checks do not depend on when the engine rebuilds its list: with another skin it wraps
/// disks across y at other steps than with the default, and with the tilt lag both codes wrap
/// with the offset one step behind. A comparison through the current offset's images saw a
/// disk wrapped by one code only as displaced by gamma_dot ly dt (9.6e-3 here at skin 0.35).
#[test]
fn lag_mode_checks_hold_for_another_skin() {
    let name = "shear_n512_phi080_r1e-2_mu0";
    for skin in [0.35, 0.5] {
        let checks = validate::validate_scene_with_skin(&scene(name), &fixture(name), skin).unwrap();
        assert!(checks.iter().any(|c| c.observable.contains("lag mode")), "no lag-mode checks");
        assert_all_pass(&checks);
    }
}

/// Known deviations (scene, observable prefix): each must be reported and present (XFAIL).
/// When one disappears the check turns XPASS and this test fails: find out why, then update.
const EXPECTED_FAILURES: &[(&str, &str)] = &[
    // LAMMPS's tilt lag: the forces of step n use the tilt of step n-1
    ("shear_n64_phi080_r1e-2_mu0", "XFAIL forces, every frame, with the frame's tilt xy"),
    ("shear_n64_phi080_r1e-3_mu0", "XFAIL forces, every frame, with the frame's tilt xy"),
    ("shear_n512_phi080_r1e-2_mu0", "XFAIL forces, every frame, with the frame's tilt xy"),
    ("shear_n512_phi080_r1e-3_mu0", "XFAIL forces, every frame, with the frame's tilt xy"),
    ("shear_n64_phi080_r1e-2_mu2", "XFAIL divergence step without the tilt lag"),
    ("shear_n64_phi080_r1e-3_mu2", "XFAIL divergence step without the tilt lag"),
    ("shear_n512_phi080_r1e-2_mu2", "XFAIL divergence step without the tilt lag"),
    ("shear_n512_phi080_r1e-3_mu2", "XFAIL divergence step without the tilt lag"),
    ("shear_n64_phi080_r1e-2_mu0", "XFAIL divergence step without the tilt lag"),
    ("shear_n64_phi080_r1e-3_mu0", "XFAIL divergence step without the tilt lag"),
    ("shear_n512_phi080_r1e-2_mu0", "XFAIL divergence step without the tilt lag"),
    ("shear_n512_phi080_r1e-3_mu0", "XFAIL divergence step without the tilt lag"),
    // compute contact/atom counts r <= a_i + a_j, the force r < a_i + a_j
    ("headon_equal", "XFAIL n_contacts (LAMMPS counts r <= a_i+a_j)"),
    ("chain3", "XFAIL n_contacts (LAMMPS counts r <= a_i+a_j)"),
    ("oblique_sticking_equal", "XFAIL n_contacts (LAMMPS counts r <= a_i+a_j)"),
];

#[test]
fn expected_failures_are_still_present() {
    let mut names: Vec<String> = EXPECTED_FAILURES.iter().map(|(s, _)| s.to_string()).collect();
    names.sort();
    names.dedup();
    let checks = checks_of(&names);
    for (s, obs) in EXPECTED_FAILURES {
        let c = checks
            .iter()
            .find(|c| c.scene == *s && c.observable.starts_with(obs))
            .unwrap_or_else(|| panic!("{s}: expected deviation '{obs}' is no longer reported"));
        assert_eq!(c.verdict(), "XFAIL", "{s}: '{obs}' is {} (difference {:e}): the deviation disappeared or left its bound", c.verdict(), c.difference);
    }
    // and every XFAIL the validator reports is in the list above (no silent new deviations)
    let all = checks_of(&all_names(|_| true));
    for c in all.iter().filter(|c| c.verdict() == "XFAIL") {
        assert!(
            EXPECTED_FAILURES.iter().any(|(s, o)| c.scene == *s && c.observable.starts_with(o)) || c.observable.starts_with("XFAIL n_contacts"),
            "{}: unlisted deviation '{}'",
            c.scene,
            c.observable
        );
    }
}

/// The checks can fail: a contact stiffness 1 % off must break the identical-state forces.
#[test]
fn a_wrong_contact_law_fails_the_checks() {
    let dir = tempfile::tempdir().unwrap();
    for name in ["shear_n64_phi080_r1e-2_mu2", "oblique_sliding_equal"] {
        let mut s = fricjam::scene::Scene::load(&scene(name)).unwrap();
        s.contact.kn *= 1.01;
        let p = dir.path().join(format!("{name}.json"));
        s.save(&p).unwrap();
        let checks = validate::validate_scene(&p, &fixture(name)).unwrap();
        assert!(checks.iter().any(|c| !c.pass && c.observable.starts_with("forces")), "{name}: a 1 % stiffness error went unnoticed");
    }
}

fn error_of(scene_path: &Path, fixture_path: &Path) -> String {
    validate::validate_scene(scene_path, fixture_path).expect_err("must be an error").to_string()
}

#[test]
fn bad_input_names_the_file_and_field() {
    let dir = tempfile::tempdir().unwrap();
    // missing fixture
    let missing = dir.path().join("nowhere.h5");
    let e = error_of(&scene("headon_equal"), &missing);
    assert!(e.contains("nowhere.h5") && e.contains("no such fixture"), "{e}");
    // a scene without a required field
    let bad = dir.path().join("bad.json");
    let text = std::fs::read_to_string(scene("headon_equal")).unwrap().replace("\"dt\"", "\"dtt\"");
    std::fs::write(&bad, text).unwrap();
    let e = error_of(&bad, &fixture("headon_equal"));
    assert!(e.contains("bad.json") && e.contains("dt"), "{e}");
    // a scene that does not belong to the fixture
    let mut s = fricjam::scene::Scene::load(&scene("headon_equal")).unwrap();
    s.dt = 0.04;
    let stale = dir.path().join("stale.json");
    s.save(&stale).unwrap();
    let e = error_of(&stale, &fixture("headon_equal"));
    assert!(e.contains("headon_equal.h5") && e.contains("dt") && e.contains("stale"), "{e}");
    // a file that is not HDF5
    let junk = dir.path().join("junk.h5");
    std::fs::write(&junk, "not hdf5").unwrap();
    let e = error_of(&scene("headon_equal"), &junk);
    assert!(e.contains("junk.h5"), "{e}");
}
