//! Metadata written next to every figure: git revision, host, timestamp.

use std::path::PathBuf;
use std::process::Command;

/// The workspace root (the parent of `xtask/`).
pub fn workspace_root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from("."))
}

/// Metadata of one experiment run.
#[derive(Debug, Clone, serde::Serialize)]
pub struct Meta {
    /// `git rev-parse HEAD` (with `-dirty` if the tree has changes), or "unknown".
    pub git_revision: String,
    /// The host name, or "unknown".
    pub host: String,
    /// Seconds since the Unix epoch.
    pub unix_time: u64,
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

impl Meta {
    /// Collects the metadata now.
    pub fn now() -> Self {
        let rev = output("git", &["rev-parse", "HEAD"]).unwrap_or_else(|| "unknown".into());
        let dirty = output("git", &["status", "--porcelain"]).is_some_and(|s| !s.is_empty());
        Self {
            git_revision: if dirty { format!("{rev}-dirty") } else { rev },
            host: output("hostname", &[]).unwrap_or_else(|| "unknown".into()),
            unix_time: std::time::SystemTime::now()
                .duration_since(std::time::UNIX_EPOCH)
                .map(|d| d.as_secs())
                .unwrap_or(0),
        }
    }
}
