//! `cargo xtask bench`: runs the criterion benches of the workspace and writes one summary
//! table (`results/bench/table.md`, `metrics.json`) from criterion's `estimates.json` files.

use crate::results::{Results, target_dir};
use anyhow::{Result, bail};
use serde_json::{Value, json};
use std::fmt::Write;
use std::path::{Path, PathBuf};

/// The packages with criterion benches.
const PACKAGES: &[&str] = &[
    "cpnav-conformal",
    "cpnav-crowd",
    "cpnav-exchangeability",
    "cpnav-discrete",
    "cpnav-predict",
    "cpnav-sampling",
];

/// Options of `cargo xtask bench`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Only this package.
    #[arg(long)]
    package: Option<String>,
    /// Criterion's options after `--` (e.g. `--quick`, or a bench-name filter).
    #[arg(last = true)]
    criterion: Vec<String>,
    /// Only summarise what the last run left in `target/criterion`, run nothing.
    #[arg(long)]
    summarise_only: bool,
    /// Output folder (default `results/bench`).
    #[arg(long)]
    out: Option<PathBuf>,
}

/// One benchmark's estimates.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Estimate {
    /// Criterion's id (`group/function/parameter`).
    pub id: String,
    /// Mean time per iteration, ns.
    pub mean_ns: f64,
    /// Its 95% confidence interval, ns.
    pub mean_ci_ns: [f64; 2],
    /// Median, ns.
    pub median_ns: f64,
}

/// Every `new/estimates.json` (with its `benchmark.json`) under `dir`, sorted by id; with
/// `since`, only those written at or after it (this run's, not an earlier run's of another
/// package or filter).
pub fn read_estimates(dir: &Path, since: Option<std::time::SystemTime>) -> Result<Vec<Estimate>> {
    fn walk(dir: &Path, out: &mut Vec<PathBuf>) {
        let Ok(entries) = std::fs::read_dir(dir) else {
            return;
        };
        for e in entries.flatten() {
            let p = e.path();
            if p.is_dir() {
                if p.file_name().is_some_and(|n| n == "new") {
                    if p.join("estimates.json").exists() {
                        out.push(p);
                    }
                } else if p.file_name().is_none_or(|n| n != "report") {
                    walk(&p, out);
                }
            }
        }
    }
    let mut dirs = Vec::new();
    walk(dir, &mut dirs);
    let mut out = Vec::new();
    for d in dirs {
        if let Some(since) = since {
            let written = std::fs::metadata(d.join("estimates.json"))?.modified()?;
            if written < since {
                continue;
            }
        }
        let est: Value = serde_json::from_slice(&std::fs::read(d.join("estimates.json"))?)?;
        let id = std::fs::read(d.join("benchmark.json"))
            .ok()
            .and_then(|b| serde_json::from_slice::<Value>(&b).ok())
            .and_then(|b| b["full_id"].as_str().map(str::to_string))
            .unwrap_or_else(|| {
                d.parent()
                    .and_then(|p| p.strip_prefix(dir).ok())
                    .map(|p| p.display().to_string())
                    .unwrap_or_default()
            });
        let f = |k: &str, sub: &str| est[k][sub].as_f64().unwrap_or(f64::NAN);
        out.push(Estimate {
            id,
            mean_ns: f("mean", "point_estimate"),
            mean_ci_ns: [
                est["mean"]["confidence_interval"]["lower_bound"]
                    .as_f64()
                    .unwrap_or(f64::NAN),
                est["mean"]["confidence_interval"]["upper_bound"]
                    .as_f64()
                    .unwrap_or(f64::NAN),
            ],
            median_ns: f("median", "point_estimate"),
        });
    }
    out.sort_by(|a, b| a.id.cmp(&b.id));
    Ok(out)
}

fn human(ns: f64) -> String {
    match ns {
        x if x >= 1e9 => format!("{:.3} s", x / 1e9),
        x if x >= 1e6 => format!("{:.3} ms", x / 1e6),
        x if x >= 1e3 => format!("{:.3} us", x / 1e3),
        x => format!("{x:.1} ns"),
    }
}

/// The table as Markdown.
pub fn markdown(rows: &[Estimate]) -> String {
    let mut md =
        String::from("| benchmark | mean | 95% CI of the mean | median |\n|---|---|---|---|\n");
    for r in rows {
        let _ = writeln!(
            md,
            "| {} | {} | {} .. {} | {} |",
            r.id,
            human(r.mean_ns),
            human(r.mean_ci_ns[0]),
            human(r.mean_ci_ns[1]),
            human(r.median_ns)
        );
    }
    md
}

/// Runs the task.
pub fn run(args: Args) -> Result<()> {
    let mut results = Results::create("bench", args.out.as_deref())?;
    let packages: Vec<&str> = match &args.package {
        Some(p) => vec![p.as_str()],
        None => PACKAGES.to_vec(),
    };
    let started = std::time::SystemTime::now();
    if !args.summarise_only {
        for p in &packages {
            // `--bench *`: only the criterion targets (libtest would refuse criterion options)
            let mut cmd: Vec<&str> = vec!["bench", "-p", p, "--bench", "*"];
            if !args.criterion.is_empty() {
                cmd.push("--");
                cmd.extend(args.criterion.iter().map(String::as_str));
            }
            crate::cargo(&cmd)?;
        }
    }
    // this run's estimates only (criterion keeps every earlier run's beside them)
    let since = (!args.summarise_only).then_some(started);
    let rows = read_estimates(&target_dir().join("criterion"), since)?;
    if rows.is_empty() {
        bail!(
            "no criterion estimates under {}",
            target_dir().join("criterion").display()
        );
    }
    let md = markdown(&rows);
    print!("{md}");
    results.write_text("table.md", &md)?;
    results.finish(
        None,
        json!({"packages": packages, "criterion_args": args.criterion,
               "profile": "bench", "threads": std::thread::available_parallelism().map(|n| n.get()).ok()}),
        json!({"time": "ns per iteration"}),
        json!({"benchmarks": rows}),
    )?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reads_criterion_estimates() {
        let dir = std::env::temp_dir().join(format!("cpnav-bench-{}", std::process::id()));
        let new = dir.join("group/f/10/new");
        std::fs::create_dir_all(&new).unwrap();
        std::fs::write(
            new.join("estimates.json"),
            r#"{"mean":{"point_estimate":1500.0,"confidence_interval":{"lower_bound":1400.0,"upper_bound":1600.0}},"median":{"point_estimate":1450.0}}"#,
        )
        .unwrap();
        std::fs::write(new.join("benchmark.json"), r#"{"full_id":"group/f/10"}"#).unwrap();
        let rows = read_estimates(&dir, None).unwrap();
        // an estimate written before this run started is an earlier run's: left out
        let later = std::time::SystemTime::now() + std::time::Duration::from_secs(3600);
        assert!(read_estimates(&dir, Some(later)).unwrap().is_empty());
        let earlier = std::time::SystemTime::now() - std::time::Duration::from_secs(3600);
        assert_eq!(read_estimates(&dir, Some(earlier)).unwrap(), rows);
        assert_eq!(
            rows,
            vec![Estimate {
                id: "group/f/10".into(),
                mean_ns: 1500.0,
                mean_ci_ns: [1400.0, 1600.0],
                median_ns: 1450.0
            }]
        );
        assert!(
            markdown(&rows).contains("| group/f/10 | 1.500 us | 1.400 us .. 1.600 us | 1.450 us |")
        );
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
