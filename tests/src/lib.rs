//! Shared helpers of cpnav's cross-crate and CLI end-to-end tests (the tests are in `tests/`).
//!
//! [`cpnav`] returns a command for the freshly built `cpnav` binary: it runs
//! `cargo build -p cpnav --bin cpnav` once per test process, so `cargo test -p cpnav-integration`
//! never runs a stale binary.

use std::path::PathBuf;
use std::process::Command;
use std::sync::OnceLock;

/// The path of the `cpnav` binary of this build profile, built on first use.
///
/// # Panics
/// If the binary cannot be built (a test-only helper).
pub fn cpnav_path() -> PathBuf {
    static PATH: OnceLock<PathBuf> = OnceLock::new();
    PATH.get_or_init(|| {
        let exe = std::env::current_exe().expect("test binary path");
        // target/<profile>/deps/<test> -> target/<profile>/cpnav
        let dir = exe.parent().and_then(|d| d.parent()).expect("target dir");
        let bin = dir.join(format!("cpnav{}", std::env::consts::EXE_SUFFIX));
        // `cargo test --workspace` builds the binary (crates/cli has integration tests) with the
        // workspace's unified features; rebuild only when a source is newer than the binary,
        // as after `cargo test -p cpnav-integration` alone (a nested build with other features
        // would recompile much of the dependency tree).
        if is_stale(&bin) {
            let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
            let status = Command::new(cargo)
                .args(["build", "--quiet", "-p", "cpnav", "--bin", "cpnav"])
                .current_dir(env!("CARGO_MANIFEST_DIR"))
                .status()
                .expect("cargo runs");
            assert!(status.success(), "cargo build -p cpnav failed");
        }
        bin
    })
    .clone()
}

/// A fresh `assert_cmd` command running `cpnav`.
pub fn cpnav() -> assert_cmd::Command {
    assert_cmd::Command::new(cpnav_path())
}

/// The workspace root (for paths to `datasets/`).
pub fn workspace_root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .expect("tests/ has a parent")
        .to_path_buf()
}

/// Whether `bin` is missing or older than any `.rs` or `Cargo.toml` under `crates/`.
fn is_stale(bin: &std::path::Path) -> bool {
    fn newest(dir: &std::path::Path, acc: &mut std::time::SystemTime) {
        let Ok(entries) = std::fs::read_dir(dir) else {
            return;
        };
        for entry in entries.flatten() {
            let path = entry.path();
            if path.is_dir() {
                newest(&path, acc);
            } else if (path.extension().is_some_and(|e| e == "rs")
                || path.file_name().is_some_and(|n| n == "Cargo.toml"))
                && let Ok(m) = entry.metadata().and_then(|m| m.modified())
            {
                *acc = (*acc).max(m);
            }
        }
    }
    let Ok(built) = std::fs::metadata(bin).and_then(|m| m.modified()) else {
        return true;
    };
    let mut latest = std::time::UNIX_EPOCH;
    newest(&workspace_root().join("crates"), &mut latest);
    latest > built
}
