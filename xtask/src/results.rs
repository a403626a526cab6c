//! The one results writer of every task, and the one way to find paths.
//!
//! Every task writes into `results/<task>/` under the workspace root (or the folder `--out`
//! names), and finishes with `metrics.json` beside its files:
//!
//! ```text
//! { "task", "git_revision", "host", "unix_time", "seed", "parameters", "units",
//!   "wall_time_s", "files": [names written], "results": { the task's numbers } }
//! ```
//!
//! Paths: [`workspace_root`] is the one definition of the root (the parent of `xtask/`, fixed
//! at build time). Defaults of the tasks (`datasets/...`, `results/...`) are relative to the
//! root; a path the user types is relative to the current directory ([`user_path`]), as for
//! any command line tool.

use anyhow::{Context, Result};
use serde::Serialize;
use serde_json::{Value, json};
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Instant;

/// The workspace root (the parent of `xtask/`).
pub fn workspace_root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from("."))
}

/// Cargo's target directory: `$CARGO_TARGET_DIR` (relative to the workspace root, where
/// xtask runs cargo) or `target`.
pub fn target_dir() -> PathBuf {
    workspace_root().join(std::env::var_os("CARGO_TARGET_DIR").unwrap_or_else(|| "target".into()))
}

/// A path the user typed: absolute as is, relative to the current directory otherwise.
pub fn user_path(path: &Path) -> PathBuf {
    if path.is_absolute() {
        return path.to_path_buf();
    }
    std::env::current_dir()
        .map(|d| d.join(path))
        .unwrap_or_else(|_| path.to_path_buf())
}

/// The user's path if given, else the default relative to the workspace root.
pub fn user_or_default(path: Option<&Path>, default: &str) -> PathBuf {
    match path {
        Some(p) => user_path(p),
        None => workspace_root().join(default),
    }
}

/// A path for the records: relative to the root when inside it.
pub fn display_path(path: &Path) -> String {
    let root = workspace_root();
    path.strip_prefix(&root)
        .unwrap_or(path)
        .display()
        .to_string()
}

fn output(cmd: &str, args: &[&str]) -> Option<String> {
    let out = Command::new(cmd)
        .args(args)
        .current_dir(workspace_root())
        .output()
        .ok()?;
    out.status
        .success()
        .then(|| String::from_utf8_lossy(&out.stdout).trim().to_string())
}

/// `git rev-parse HEAD`, with `-dirty` when the tree has changes; "unknown" without git.
pub fn git_revision() -> String {
    let rev = output("git", &["rev-parse", "HEAD"]).unwrap_or_else(|| "unknown".into());
    let dirty = output("git", &["status", "--porcelain", "--untracked-files=no"])
        .is_some_and(|s| !s.is_empty());
    if dirty { format!("{rev}-dirty") } else { rev }
}

/// The host name ("unknown" if it cannot be read).
pub fn host() -> String {
    std::fs::read_to_string("/etc/hostname")
        .ok()
        .map(|s| s.trim().to_string())
        .filter(|s| !s.is_empty())
        .or_else(|| output("hostname", &[]))
        .unwrap_or_else(|| "unknown".into())
}

/// One task's output folder.
#[derive(Debug)]
pub struct Results {
    task: String,
    dir: PathBuf,
    started: Instant,
    files: Vec<String>,
}

impl Results {
    /// Opens (creates) the folder: `out` as the user typed it, or `results/<task>/`.
    pub fn create(task: &str, out: Option<&Path>) -> Result<Self> {
        let dir = user_or_default(out, &format!("results/{task}"));
        std::fs::create_dir_all(&dir).with_context(|| format!("creating {}", dir.display()))?;
        Ok(Self {
            task: task.to_string(),
            dir,
            started: Instant::now(),
            files: Vec::new(),
        })
    }

    /// Counts `wall_time_s` from `started` (the task's start) rather than from [`Results::create`],
    /// for a task that opens its folder only after it has computed everything.
    #[must_use]
    pub fn since(mut self, started: Instant) -> Self {
        self.started = started;
        self
    }

    /// The folder.
    pub fn dir(&self) -> &Path {
        &self.dir
    }

    /// The path of a file in the folder, recorded in `metrics.json`'s `files`.
    pub fn file(&mut self, name: &str) -> PathBuf {
        if !self.files.iter().any(|f| f == name) {
            self.files.push(name.to_string());
        }
        self.dir.join(name)
    }

    /// Writes pretty JSON (with a final newline) into the folder.
    pub fn write_json(&mut self, name: &str, value: &impl Serialize) -> Result<PathBuf> {
        let path = self.file(name);
        std::fs::write(&path, serde_json::to_string_pretty(value)? + "\n")
            .with_context(|| format!("writing {}", path.display()))?;
        Ok(path)
    }

    /// Writes text into the folder.
    pub fn write_text(&mut self, name: &str, text: &str) -> Result<PathBuf> {
        let path = self.file(name);
        std::fs::write(&path, text).with_context(|| format!("writing {}", path.display()))?;
        Ok(path)
    }

    /// Writes `metrics.json` and returns its path.
    pub fn finish(
        mut self,
        seed: Option<u64>,
        parameters: Value,
        units: Value,
        results: Value,
    ) -> Result<PathBuf> {
        let files = self.files.clone();
        let metrics = json!({
            "task": self.task,
            "git_revision": git_revision(),
            "host": host(),
            "unix_time": std::time::SystemTime::now()
                .duration_since(std::time::UNIX_EPOCH)
                .map(|d| d.as_secs())
                .unwrap_or(0),
            "seed": seed,
            "parameters": parameters,
            "units": units,
            "wall_time_s": self.started.elapsed().as_secs_f64(),
            "files": files,
            "results": results,
        });
        let path = self.write_json("metrics.json", &metrics)?;
        eprintln!("{}: wrote {}", self.task, display_path(&self.dir));
        Ok(path)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn user_paths_resolve_against_the_current_directory() {
        let cwd = std::env::current_dir().unwrap();
        assert_eq!(user_path(Path::new("a/b.csv")), cwd.join("a/b.csv"));
        assert_eq!(user_path(Path::new("/x/y")), PathBuf::from("/x/y"));
        assert_eq!(
            user_or_default(None, "datasets"),
            workspace_root().join("datasets")
        );
        assert!(workspace_root().join("xtask/Cargo.toml").exists());
    }

    #[test]
    fn metrics_json_has_every_field() {
        let dir = std::env::temp_dir().join(format!("cpnav-results-{}", std::process::id()));
        let mut r = Results::create("unit", Some(&dir)).unwrap();
        r.write_text("a.txt", "x").unwrap();
        let path = r
            .finish(
                Some(3),
                json!({"n": 1}),
                json!({"time": "s"}),
                json!({"ok": true}),
            )
            .unwrap();
        let v: Value = serde_json::from_slice(&std::fs::read(path).unwrap()).unwrap();
        for key in [
            "task",
            "git_revision",
            "host",
            "unix_time",
            "seed",
            "parameters",
            "units",
            "wall_time_s",
            "files",
            "results",
        ] {
            assert!(v.get(key).is_some(), "{key} missing");
        }
        assert_eq!(v["files"], json!(["a.txt"]));
        assert_eq!(v["seed"], 3);
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
