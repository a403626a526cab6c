//! `cargo xtask ci`: the one definition of CI. `.ci/run` only checks the toolchain and calls
//! this task; every step is listed here once.

use anyhow::{Context, Result, bail};
use std::path::Path;
use std::process::Command;
use std::time::Instant;

/// Options of `cargo xtask ci`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Skip the Python bindings step (it needs python3 with venv and pip access).
    #[arg(long)]
    no_python: bool,
}

fn cargo_env(args: &[&str], env: &[(&str, &str)]) -> Result<()> {
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    eprintln!("$ cargo {}", args.join(" "));
    let status = Command::new(cargo)
        .args(args)
        .envs(env.iter().copied())
        .current_dir(crate::results::workspace_root())
        .status()
        .context("cannot start cargo")?;
    if !status.success() {
        bail!("cargo {} failed ({status})", args.join(" "));
    }
    Ok(())
}

fn sh(program: &Path, args: &[&str], env: &[(&str, &str)]) -> Result<()> {
    eprintln!("$ {} {}", program.display(), args.join(" "));
    let status = Command::new(program)
        .args(args)
        .envs(env.iter().copied())
        .current_dir(crate::results::workspace_root())
        .status()
        .with_context(|| format!("cannot start {}", program.display()))?;
    if !status.success() {
        bail!("{} {} failed ({status})", program.display(), args.join(" "));
    }
    Ok(())
}

/// The Python bindings: build the wheel with maturin, install it in a venv, pytest.
/// The shipped LSTM weights are in `cpnav-predict`'s package (it compiles them in), within
/// crates.io's 10 MB limit.
fn packaged_models() -> Result<()> {
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    let out = Command::new(cargo)
        .args(["package", "--list", "--locked", "-p", "cpnav-predict"])
        .current_dir(crate::results::workspace_root())
        .output()
        .context("cannot start cargo")?;
    if !out.status.success() {
        bail!(
            "cargo package --list -p cpnav-predict failed ({})",
            out.status
        );
    }
    let list = String::from_utf8_lossy(&out.stdout);
    let models = list
        .lines()
        .filter(|l| l.starts_with("models/") && l.ends_with(".safetensors"))
        .count();
    if models != 5 {
        bail!("cpnav-predict's package holds {models} shipped models, expected 5:\n{list}");
    }
    let target = std::env::var("CARGO_TARGET_DIR").unwrap_or_else(|_| "target".into());
    let krate = crate::results::workspace_root()
        .join(target)
        .join("package")
        .join(format!("cpnav-predict-{}.crate", env!("CARGO_PKG_VERSION")));
    let size = std::fs::metadata(&krate)
        .with_context(|| format!("reading {}", krate.display()))?
        .len();
    if size > 10 * 1024 * 1024 {
        bail!(
            "{} is {size} bytes, over crates.io's 10 MB limit",
            krate.display()
        );
    }
    eprintln!("cpnav-predict package: 5 models, {size} bytes");
    Ok(())
}

fn python() -> Result<()> {
    let target = std::env::var("CARGO_TARGET_DIR").unwrap_or_else(|_| "target".into());
    let root = crate::results::workspace_root();
    let target = root.join(target);
    let venv = target.join("python-ci");
    let wheels = target.join("python-ci-wheels");
    sh(
        Path::new("python3"),
        &["-m", "venv", &venv.display().to_string()],
        &[],
    )?;
    let pip = venv.join("bin/pip");
    sh(
        &pip,
        &[
            "install",
            "--quiet",
            "--disable-pip-version-check",
            "maturin>=1.16,<2",
            "pytest>=8,<10",
            "numpy>=1.24,<3",
        ],
        &[],
    )?;
    // the same dev profile as the tests, so the wheel reuses their build of the crates
    sh(
        &venv.join("bin/maturin"),
        &[
            "build",
            "--locked",
            "--profile",
            "dev",
            "-m",
            "crates/python/Cargo.toml",
            "--out",
            &wheels.display().to_string(),
        ],
        &[],
    )?;
    let wheel = std::fs::read_dir(&wheels)?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| {
            p.file_name()
                .and_then(|n| n.to_str())
                .is_some_and(|n| n.starts_with("cpnav-") && n.ends_with(".whl"))
        })
        .max()
        .context("maturin wrote no cpnav wheel")?;
    sh(
        &pip,
        &[
            "install",
            "--quiet",
            "--disable-pip-version-check",
            "--force-reinstall",
            "--no-deps",
            &wheel.display().to_string(),
        ],
        &[],
    )?;
    // the cross-checks run the binary `cargo test` built
    let bin = target.join("debug/cpnav").display().to_string();
    sh(
        &venv.join("bin/python"),
        &[
            "-m",
            "pytest",
            "crates/python/tests",
            "-q",
            "-p",
            "no:cacheprovider",
        ],
        &[("CPNAV_BIN", &bin)],
    )
}

/// Runs every CI step in order, printing the elapsed time before each.
pub fn run(args: Args) -> Result<()> {
    let start = Instant::now();
    let step = |name: &str| eprintln!("\n=== {name} ({:.0} s)", start.elapsed().as_secs_f64());
    step("rustfmt");
    cargo_env(&["fmt", "--all", "--check"], &[])?;
    step("clippy");
    cargo_env(
        &[
            "clippy",
            "--workspace",
            "--all-targets",
            "--locked",
            "--",
            "-D",
            "warnings",
        ],
        &[],
    )?;
    step("rustdoc (warnings denied: broken intra-doc links, bad code blocks)");
    cargo_env(
        &["doc", "--workspace", "--no-deps", "--locked"],
        &[("RUSTDOCFLAGS", "-D warnings")],
    )?;
    // `--workspace` includes xtask: its tests (results writer, shards merged = unsharded)
    step("tests (the README's command)");
    cargo_env(&["test", "--workspace", "--locked"], &[])?;
    step("LSTM: faer inference against burn's forward pass (feature train, the only burn build)");
    cargo_env(
        &[
            "test",
            "-p",
            "cpnav-predict",
            "--features",
            "train",
            "--locked",
            "--test",
            "lstm_equivalence",
        ],
        &[],
    )?;
    step("packaging: every crate packages (crates others depend on), shipped models included");
    // `--no-verify`: the packaged crates are the workspace's own sources, which the steps above
    // built and tested; verifying would build all of them a second time
    cargo_env(
        &[
            "package",
            "--workspace",
            "--no-verify",
            "--locked",
            "--quiet",
        ],
        &[],
    )?;
    packaged_models()?;
    step("coverage regression, quick suite (cargo xtask coverage --quick)");
    crate::coverage::run(crate::coverage::Args {
        quick: true,
        z: 4.0,
        out: None,
    })?;
    if !args.no_python {
        step("Python bindings: build the wheel with maturin, install it in a venv, pytest");
        python()?;
    }
    step("done");
    Ok(())
}
