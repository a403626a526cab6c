//! `cpnav ARGS` run twice, without and with `--mcap FILE`, for the tests of `--mcap`
//! (`mcap.rs`, `crowd.rs`; included with `#[path]` beside `mod common`, so the other test
//! crates do not carry it).

use crate::common::cpnav;
use std::path::Path;

/// Runs `cpnav args` and `cpnav args --mcap file`; both must succeed with the same stdout,
/// which is returned.
pub fn stdout_with_and_without_mcap(args: &[&str], file: &Path) -> Vec<u8> {
    let plain = cpnav().args(args).output().expect("run");
    assert!(
        plain.status.success(),
        "{}",
        String::from_utf8_lossy(&plain.stderr)
    );
    let out = cpnav()
        .args(args)
        .arg("--mcap")
        .arg(file)
        .output()
        .expect("run");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(
        out.stdout == plain.stdout,
        "--mcap leaves stdout as it was ({} bytes with it, {} without)",
        out.stdout.len(),
        plain.stdout.len()
    );
    out.stdout
}
