//! Cross-crate library tests of cpnav (the tests are in `tests/`): results of one crate checked
//! with another crate and with independent recomputations, on the bundled data. They need no
//! binary; the command line's end-to-end tests are in `crates/cli/tests/`.
//!
//! This library only holds the paths the tests share.

use std::path::PathBuf;

/// The workspace root (for paths to `datasets/`).
pub fn workspace_root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..")
}

/// A path under the workspace's bundled `datasets/`, e.g. `dataset("eth-ucy/biwi_hotel.txt")`.
pub fn dataset(rel: &str) -> PathBuf {
    workspace_root().join("datasets").join(rel)
}
