//! Records the git revision for provenance in every output file.
fn main() {
    let rev = std::process::Command::new("git")
        // without optional locks git does not rewrite the index while it looks, which would make
        // the next build see .git/index changed and run this script and the compile again
        .args(["--no-optional-locks", "describe", "--always", "--dirty", "--abbrev=12"])
        .output()
        .ok()
        .filter(|o| o.status.success())
        .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string())
        .unwrap_or_else(|| "unknown".to_string());
    println!("cargo:rustc-env=FRICJAM_GIT_REVISION={rev}");
    println!("cargo:rerun-if-changed=.git/HEAD");
    println!("cargo:rerun-if-changed=.git/index");
    // an edit of what the binary is built from makes it dirty without touching the index
    for built_from in ["src", "presets", "Cargo.toml", "Cargo.lock", "build.rs"] {
        println!("cargo:rerun-if-changed={built_from}");
    }
}
