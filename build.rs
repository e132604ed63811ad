//! Records the git commit the binary is built from (`GRANFLUID_GIT_COMMIT`, written into every
//! output file's provenance, `src/provenance.rs`): the short hash, `-dirty` when the work tree
//! had changes when this script ran, or `unknown` outside a git checkout (a crates.io package).

use std::process::Command;

fn git(args: &[&str]) -> Option<String> {
    let out = Command::new("git").args(args).output().ok()?;
    out.status
        .success()
        .then(|| String::from_utf8_lossy(&out.stdout).trim().to_string())
}

fn main() {
    // Rerun when HEAD moves (a commit, a checkout), not on every edit or `git status` (which
    // would rebuild the crate): the dirty mark is the work tree's state when HEAD last moved.
    // Only files that exist: Cargo reruns a build script every time for a missing one.
    println!("cargo:rerun-if-changed=build.rs");
    let head = git(&["symbolic-ref", "-q", "HEAD"]).map(|h| format!(".git/{h}"));
    for p in [
        Some(".git/HEAD".to_string()),
        Some(".git/packed-refs".to_string()),
        head,
    ]
    .into_iter()
    .flatten()
    {
        if std::path::Path::new(&p).exists() {
            println!("cargo:rerun-if-changed={p}");
        }
    }
    let commit = match git(&["rev-parse", "--short=12", "HEAD"]) {
        Some(c) if !c.is_empty() => {
            let dirty = git(&["status", "--porcelain", "--untracked-files=no"])
                .is_some_and(|s| !s.is_empty());
            if dirty { format!("{c}-dirty") } else { c }
        }
        _ => "unknown".to_string(),
    };
    println!("cargo:rustc-env=GRANFLUID_GIT_COMMIT={commit}");
}
