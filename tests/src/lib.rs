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
        let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
        let status = Command::new(cargo)
            .args(["build", "--quiet", "-p", "cpnav", "--bin", "cpnav"])
            .current_dir(env!("CARGO_MANIFEST_DIR"))
            .status()
            .expect("cargo runs");
        assert!(status.success(), "cargo build -p cpnav failed");
        let exe = std::env::current_exe().expect("test binary path");
        // target/<profile>/deps/<test> -> target/<profile>/cpnav
        let dir = exe.parent().and_then(|d| d.parent()).expect("target dir");
        dir.join(format!("cpnav{}", std::env::consts::EXE_SUFFIX))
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
