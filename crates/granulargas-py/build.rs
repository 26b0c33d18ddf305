//! Records the git revision of the source tree the extension is compiled from, as
//! `granulargas._core.BUILD_GIT_REVISION` (`<sha>`, `<sha>-dirty` or `unknown`): the
//! provenance of results computed with an installed wheel, whose Python files lie in
//! site-packages, outside any checkout of this project (running git there would name the
//! revision of whatever repository site-packages happens to be inside).
//!
//! The revision is taken only from this project's own checkout (the git top level whose
//! `crates/granulargas-py` is this crate), never from a repository the sources were unpacked
//! into; `GRANULARGAS_GIT_REVISION` overrides it (for a build from an sdist, which carries no
//! `.git`). It is re-read when HEAD, the current branch or the packed refs move and when the
//! Rust sources or the Cargo or pyproject files change; `-dirty` means tracked files differed
//! from HEAD when the extension was last compiled.

use std::env;
use std::path::{Path, PathBuf};
use std::process::Command;

/// `git args` run in `dir`, its trimmed standard output when it succeeds.
fn git(dir: &Path, args: &[&str]) -> Option<String> {
    let out = Command::new("git")
        .args(args)
        .current_dir(dir)
        // read-only: `git status` must not refresh (rewrite) the index of the checkout
        .env("GIT_OPTIONAL_LOCKS", "0")
        .output()
        .ok()?;
    if !out.status.success() {
        return None;
    }
    Some(String::from_utf8(out.stdout).ok()?.trim().to_owned())
}

fn rerun_if_exists(path: &Path) {
    if path.exists() {
        println!("cargo:rerun-if-changed={}", path.display());
    }
}

/// The revision of this project's checkout containing `crate_dir`, with the git files to
/// watch; None when `crate_dir` is not inside one (no git, an unpacked sdist, another repo).
fn revision(crate_dir: &Path) -> Option<(String, Vec<PathBuf>)> {
    let top = PathBuf::from(git(crate_dir, &["rev-parse", "--show-toplevel"])?);
    let top = top.canonicalize().ok()?;
    let ours = top.join("crates/granulargas-py").canonicalize().ok()?;
    if ours != crate_dir {
        return None;
    }
    let rev = git(&top, &["rev-parse", "HEAD"])?;
    let dirty = git(&top, &["status", "--porcelain", "--untracked-files=no"])?;
    let git_dir = PathBuf::from(git(&top, &["rev-parse", "--absolute-git-dir"])?);
    let common = ["rev-parse", "--path-format=absolute", "--git-common-dir"];
    let common = git(&top, &common).map_or_else(|| git_dir.clone(), PathBuf::from);
    let mut watch = vec![git_dir.join("HEAD"), common.join("packed-refs")];
    if let Some(branch) = git(&top, &["symbolic-ref", "-q", "HEAD"]) {
        watch.push(common.join(branch));
    }
    let suffix = if dirty.is_empty() { "" } else { "-dirty" };
    Some((format!("{rev}{suffix}"), watch))
}

fn main() {
    let crate_dir = PathBuf::from(env::var_os("CARGO_MANIFEST_DIR").expect("set by cargo"));
    let crate_dir = crate_dir.canonicalize().unwrap_or(crate_dir);
    println!("cargo:rerun-if-changed=build.rs");
    println!("cargo:rerun-if-env-changed=GRANULARGAS_GIT_REVISION");
    // what the extension is built from: a change re-evaluates `-dirty`
    let root = crate_dir.join("../..");
    for path in [
        crate_dir.join("src"),
        crate_dir.join("Cargo.toml"),
        root.join("crates/granulargas-core/src"),
        root.join("crates/granulargas-core/Cargo.toml"),
        root.join("Cargo.toml"),
        root.join("Cargo.lock"),
        root.join("pyproject.toml"),
    ] {
        rerun_if_exists(&path);
    }
    let rev = match env::var("GRANULARGAS_GIT_REVISION") {
        Ok(rev) if !rev.trim().is_empty() => rev.trim().to_owned(),
        _ => match revision(&crate_dir) {
            Some((rev, watch)) => {
                for path in &watch {
                    rerun_if_exists(path);
                }
                rev
            }
            None => "unknown".to_owned(),
        },
    };
    println!("cargo:rustc-env=GRANULARGAS_BUILD_GIT_REVISION={rev}");
}
