//! `cargo xtask ci`: the checks of `.ci/run`.

use crate::cargo;
use anyhow::Result;

/// Runs rustfmt, clippy (warnings denied) and the README's test command.
pub fn run() -> Result<()> {
    cargo(&["fmt", "--all", "--check"])?;
    cargo(&[
        "clippy",
        "--workspace",
        "--all-targets",
        "--",
        "-D",
        "warnings",
    ])?;
    cargo(&["test", "--workspace"])
}
