//! `cargo xtask ci`: the checks of `.ci/run`.

use crate::cargo;
use anyhow::Result;

/// Runs rustfmt, clippy (warnings denied), rustdoc (warnings denied) and the README's test
/// command.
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
    // rustdoc with warnings denied (broken intra-doc links, bad code blocks), as .ci/run
    let status =
        std::process::Command::new(std::env::var("CARGO").unwrap_or_else(|_| "cargo".into()))
            .args(["doc", "--workspace", "--no-deps"])
            .env("RUSTDOCFLAGS", "-D warnings")
            .status()?;
    anyhow::ensure!(status.success(), "cargo doc failed ({status})");
    cargo(&["test", "--workspace"])
}
