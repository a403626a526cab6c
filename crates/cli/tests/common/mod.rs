//! Helpers shared by the end-to-end tests of the `cpnav` binary (`crates/cli/tests/*.rs`).
//!
//! Cargo builds the binary before these tests and hands them its path in
//! `CARGO_BIN_EXE_cpnav`, so every test runs the binary of the current build.

use std::path::PathBuf;

/// A fresh `assert_cmd` command running the `cpnav` binary of this build.
pub fn cpnav() -> assert_cmd::Command {
    assert_cmd::Command::new(env!("CARGO_BIN_EXE_cpnav"))
}

/// The workspace root (`crates/cli/../..`).
pub fn workspace_root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// A path under the workspace's bundled `datasets/`, e.g. `dataset("eth-ucy/biwi_eth.txt")`.
pub fn dataset(rel: &str) -> PathBuf {
    workspace_root().join("datasets").join(rel)
}
