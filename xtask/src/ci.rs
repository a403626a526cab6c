//! `cargo xtask ci`: the one definition of CI. `.ci/run` only checks the toolchain and calls
//! this task; every step is listed here once.

use anyhow::{Context, Result, bail};
use std::path::Path;
use std::process::Command;
use std::time::Instant;

use crate::{cargo, cargo_command, cargo_env};

/// Options of `cargo xtask ci`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Skip the Python bindings step (it needs python3 with venv and pip access).
    #[arg(long)]
    no_python: bool,
}

fn sh(program: &Path, args: &[&str], env: &[(&str, &str)]) -> Result<()> {
    let shown = program.display().to_string();
    crate::run_checked(Command::new(program), &shown, args, env)
}

/// Runs `cargo ARGS --message-format=json-render-diagnostics` (a build) and returns the
/// workspace's library crates it compiled rather than found fresh, as package names.
fn compiled_workspace_libraries(args: &[&str]) -> Result<Vec<String>> {
    let mut full = args.to_vec();
    full.extend(["--locked", "--message-format=json-render-diagnostics"]);
    eprintln!("$ cargo {}", full.join(" "));
    let out = cargo_command()
        .args(&full)
        .stderr(std::process::Stdio::inherit())
        .output()
        .context("cannot start cargo")?;
    if !out.status.success() {
        bail!("cargo {} failed ({})", full.join(" "), out.status);
    }
    Ok(compiled_libraries(&String::from_utf8_lossy(&out.stdout)))
}

/// The `path+file` library targets that cargo's JSON messages report as compiled, not fresh
/// (not their test harnesses, which only a test build compiles).
fn compiled_libraries(messages: &str) -> Vec<String> {
    let mut compiled: Vec<String> = messages
        .lines()
        .filter_map(|l| serde_json::from_str::<serde_json::Value>(l).ok())
        .filter(|m| m["reason"] == "compiler-artifact" && m["fresh"] == false)
        .filter(|m| m["profile"]["test"] == false)
        .filter_map(|m| {
            let id = m["package_id"].as_str()?;
            let kinds = m["target"]["kind"].as_array()?;
            let lib = kinds.iter().any(|k| k == "lib" || k == "rlib");
            let name = m["target"]["name"].as_str()?.replace('_', "-");
            (id.starts_with("path+file:") && lib).then_some(name)
        })
        .collect();
    compiled.sort();
    compiled.dedup();
    compiled
}

/// The path (workspace) packages that cargo's human-readable output reports as compiled
/// (`Compiling NAME vX.Y.Z (/path)` lines), for builds whose JSON messages another tool reads
/// (maturin).
fn compiled_path_crates(log: &str) -> Vec<String> {
    let mut compiled: Vec<String> = log
        .lines()
        .filter_map(|l| l.trim_start().strip_prefix("Compiling "))
        .filter(|rest| rest.contains(" (/"))
        .filter_map(|rest| rest.split_whitespace().next().map(str::to_owned))
        .collect();
    compiled.sort();
    compiled.dedup();
    compiled
}

/// Fails when a build compiled workspace libraries that an earlier build had compiled: a
/// shared dependency has other features in the two selections, and everything above it
/// (faer, nalgebra, every cpnav crate) is built twice. crates/workspace-hack lists the features
/// that keep the builds one.
fn built_once(what: &str, again: &[String]) -> Result<()> {
    if again.is_empty() {
        return Ok(());
    }
    bail!(
        "{what} compiled {} a second time: a shared dependency has other features there than \
         in `cargo test --workspace`; add them to crates/workspace-hack/Cargo.toml (compare \
         `cargo tree -e features`)",
        again.join(", ")
    )
}

/// The workspace libraries xtask depends on (built by `cargo run -p xtask` before this task).
fn xtask_workspace_libraries() -> Result<Vec<String>> {
    let out = cargo_command()
        .args(["tree", "--locked", "-p", "xtask", "-e", "normal,build"])
        .args(["--prefix", "none", "-f", "{p}"])
        .output()
        .context("cannot start cargo")?;
    if !out.status.success() {
        bail!("cargo tree -p xtask failed ({})", out.status);
    }
    let mut libs: Vec<String> = String::from_utf8_lossy(&out.stdout)
        .lines()
        .filter(|l| l.contains(" (/") && !l.starts_with("xtask "))
        .filter_map(|l| l.split_whitespace().next().map(str::to_owned))
        .collect();
    libs.sort();
    libs.dedup();
    Ok(libs)
}

/// The Python bindings: build the wheel with maturin, install it in a venv, pytest.
/// The shipped LSTM weights are in `cpnav-predict`'s package (it compiles them in), within
/// crates.io's 10 MB limit.
fn packaged_models() -> Result<()> {
    let out = cargo_command()
        .args(["package", "--list", "--locked", "-p", "cpnav-predict"])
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
    let krate = crate::results::target_dir()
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
    let root = crate::results::workspace_root();
    let target = crate::results::target_dir();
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
    // the same dev profile as the tests, so the wheel reuses their build of the crates;
    // checked on maturin's own build (its cargo output names what it compiled): the wheel's
    // dependencies must have the test build's features
    let maturin = venv.join("bin/maturin");
    let args = [
        "build",
        "--locked",
        "--profile",
        "dev",
        "-m",
        "crates/python/Cargo.toml",
        "--out",
        &wheels.display().to_string(),
    ];
    eprintln!("$ {} {}", maturin.display(), args.join(" "));
    let out = Command::new(&maturin)
        .args(args)
        .env("CARGO_TERM_COLOR", "never")
        .current_dir(&root)
        .stdout(std::process::Stdio::inherit())
        .output()
        .with_context(|| format!("cannot start {}", maturin.display()))?;
    let log = String::from_utf8_lossy(&out.stderr);
    eprint!("{log}");
    if !out.status.success() {
        bail!("maturin build failed ({})", out.status);
    }
    let again: Vec<String> = compiled_path_crates(&log)
        .into_iter()
        .filter(|c| c != "cpnav-python")
        .collect();
    built_once("the Python wheel's build", &again)?;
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
    cargo(&["fmt", "--all", "--check"])?;
    step("clippy");
    cargo(&[
        "clippy",
        "--workspace",
        "--all-targets",
        "--locked",
        "--",
        "-D",
        "warnings",
    ])?;
    step("rustdoc (warnings denied: broken intra-doc links, bad code blocks)");
    cargo_env(
        &["doc", "--workspace", "--no-deps", "--locked"],
        &[("RUSTDOCFLAGS", "-D warnings")],
    )?;
    // `--workspace` includes xtask: its tests (results writer, shards merged = unsharded)
    step("tests (the README's command)");
    // built first to check that the tests reuse the libraries `cargo run -p xtask` built
    let compiled = compiled_workspace_libraries(&["test", "--workspace", "--no-run"])?;
    let xtask = xtask_workspace_libraries()?;
    let again: Vec<String> = compiled.into_iter().filter(|c| xtask.contains(c)).collect();
    built_once("`cargo test --workspace`", &again)?;
    cargo(&["test", "--workspace", "--locked"])?;
    step("LSTM: faer inference against burn's forward pass (feature train, the only burn build)");
    cargo(&[
        "test",
        // its own profile: the build shares nothing with the others (burn's features)
        "--profile",
        "equivalence",
        "-p",
        "cpnav-predict",
        "--features",
        "train",
        "--locked",
        "--test",
        "lstm_equivalence",
    ])?;
    step("packaging: every crate packages (crates others depend on), shipped models included");
    // `--no-verify`: the packaged crates are the workspace's own sources, which the steps above
    // built and tested; verifying would build all of them a second time
    cargo(&[
        "package",
        "--workspace",
        // never published, and they depend on crates/workspace-hack, a path without a package
        "--exclude",
        "cpnav-python",
        "--exclude",
        "xtask",
        "--no-verify",
        "--locked",
        "--quiet",
    ])?;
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

#[cfg(test)]
mod tests {
    use super::*;

    fn artifact(id: &str, name: &str, kind: &str, test: bool, fresh: bool) -> String {
        serde_json::json!({
            "reason": "compiler-artifact",
            "package_id": id,
            "target": {"name": name, "kind": [kind]},
            "profile": {"test": test},
            "fresh": fresh,
        })
        .to_string()
    }

    #[test]
    fn compiled_libraries_are_the_workspace_libs_built_not_fresh() {
        let ws = "path+file:///w/crates/conformal#cpnav-conformal@0.1.0";
        let messages = [
            artifact(ws, "cpnav_conformal", "lib", false, false),
            artifact(ws, "cpnav_conformal", "lib", true, false),
            artifact(ws, "cpnav_conformal", "lib", false, false),
            artifact(
                "path+file:///w/crates/viz#0.1.0",
                "cpnav_viz",
                "lib",
                false,
                true,
            ),
            artifact(
                "path+file:///w/crates/cli#cpnav@0.1.0",
                "cpnav",
                "bin",
                false,
                false,
            ),
            artifact(
                "registry+https://github.com/rust-lang/crates.io-index#faer@0.24.4",
                "faer",
                "lib",
                false,
                false,
            ),
            r#"{"reason":"build-finished","success":true}"#.to_owned(),
            "not json".to_owned(),
        ]
        .join("\n");
        assert_eq!(compiled_libraries(&messages), ["cpnav-conformal"]);
    }

    #[test]
    fn compiled_path_crates_reads_cargos_compiling_lines() {
        let log = "\u{1f4e1} Using build options features from pyproject.toml
   Compiling pyo3-ffi v0.30.1
   Compiling cpnav-predict v0.1.0 (/w/crates/predict)
   Compiling cpnav-python v0.1.0 (/w/crates/python)
   Compiling cpnav-predict v0.1.0 (/w/crates/predict)
    Finished `dev` profile [optimized + debuginfo] target(s) in 14.20s
";
        assert_eq!(compiled_path_crates(log), ["cpnav-predict", "cpnav-python"]);
        assert!(compiled_path_crates("    Finished `dev` profile").is_empty());
    }

    #[test]
    fn built_once_names_what_was_built_again() {
        assert!(built_once("x", &[]).is_ok());
        let err = built_once("the wheel", &["cpnav-predict".into()]).unwrap_err();
        assert!(
            err.to_string().contains("cpnav-predict a second time"),
            "{err}"
        );
        assert!(err.to_string().contains("crates/workspace-hack"), "{err}");
    }
}
