//! `cargo xtask coverage`: the long statistical regression tests.
//!
//! Every crate with statistical guarantees keeps a short version of its tests always on and a
//! long one behind its `long-tests` feature; this task runs the long ones in release mode.

use crate::cargo;
use anyhow::Result;

/// Options of `cargo xtask coverage`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Only this package (default: every package with a `long-tests` feature).
    #[arg(long)]
    package: Option<String>,
}

/// The packages that have a `long-tests` feature.
const PACKAGES: &[&str] = &[
    "cpnav-conformal",
    "cpnav-exchangeability",
    "cpnav-discrete",
    "cpnav-sampling",
    "cpnav-predict",
];

/// Runs the long tests.
pub fn run(args: Args) -> Result<()> {
    let root = crate::meta::workspace_root();
    let selected: Vec<&str> = match &args.package {
        Some(p) => vec![p.as_str()],
        None => PACKAGES
            .iter()
            .copied()
            .filter(|p| {
                let dir = p.trim_start_matches("cpnav-");
                root.join("crates").join(dir).join("Cargo.toml").exists()
            })
            .collect(),
    };
    let started = std::time::Instant::now();
    for p in &selected {
        cargo(&[
            "test",
            "--release",
            "-p",
            p,
            "--features",
            "long-tests",
            "--",
            "--nocapture",
        ])?;
    }
    let out = root.join("results");
    std::fs::create_dir_all(&out)?;
    let record = serde_json::json!({
        "task": "coverage",
        "packages": selected,
        "passed": true,
        "seconds": started.elapsed().as_secs_f64(),
        "meta": crate::meta::Meta::now(),
    });
    std::fs::write(
        out.join("coverage.json"),
        serde_json::to_string_pretty(&record)?,
    )?;
    eprintln!("wrote {}", out.join("coverage.json").display());
    Ok(())
}
