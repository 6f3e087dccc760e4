//! Records the git revision for provenance in every output file.
fn main() {
    println!("cargo:rustc-env=FRICJAM_GIT_REVISION={}", revision().unwrap_or_else(|| "unknown".to_string()));
    println!("cargo:rerun-if-changed=.git/HEAD");
    println!("cargo:rerun-if-changed=.git/index");
    // an edit of what the binary is built from makes it dirty without touching the index
    for built_from in ["src", "presets", "Cargo.toml", "Cargo.lock", "build.rs"] {
        println!("cargo:rerun-if-changed={built_from}");
    }
}

/// The commit, with `-dirty` if tracked files differ from it. `git describe --dirty` would
/// rewrite .git/index as it looks (even without optional locks), which makes the next build
/// see the index changed and run this script and the compile again; `git status` without
/// optional locks leaves the index alone.
fn revision() -> Option<String> {
    let git = |args: &[&str]| {
        std::process::Command::new("git")
            .arg("--no-optional-locks")
            .args(args)
            .output()
            .ok()
            .filter(|o| o.status.success())
            .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string())
    };
    let commit = git(&["rev-parse", "--short=12", "HEAD"])?;
    let changed = git(&["status", "--porcelain", "--untracked-files=no"])?;
    Some(if changed.is_empty() { commit } else { format!("{commit}-dirty") })
}
