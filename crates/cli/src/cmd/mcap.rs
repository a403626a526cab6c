//! `--mcap FILE` of `cpnav plan`, `cpnav rrt` and `cpnav crowd`: the run as an MCAP log for
//! Foxglove (channels in `docs/mcap.md`), written by `cpnav-viz`.

use crate::error::CliError;
use cpnav_viz::VizError;
use std::path::Path;

/// Refuses an `--mcap` path that cannot be a new file before any work is done: a folder, or a
/// file in a folder that does not exist (exit 2, one line naming the option).
pub fn check_path(path: &Path) -> Result<(), CliError> {
    let bad = |why: &str| CliError::input(format!("--mcap {}: {why}", path.display()));
    if path.as_os_str().is_empty() {
        return Err(bad("empty path"));
    }
    if path.is_dir() {
        return Err(bad("is a folder, not a file"));
    }
    let parent = path.parent().filter(|p| !p.as_os_str().is_empty());
    if let Some(parent) = parent
        && !parent.is_dir()
    {
        return Err(bad(&format!("folder {} does not exist", parent.display())));
    }
    Ok(())
}

/// The error of writing the log: a file that cannot be created is bad input (exit 2), a
/// failure of the writer is exit 1.
pub fn write_error(path: &Path, e: VizError) -> CliError {
    match e {
        VizError::Io { source, .. } => {
            CliError::input(format!("--mcap {}: {source}", path.display()))
        }
        other => CliError::Other(anyhow::anyhow!("--mcap {}: {other}", path.display())),
    }
}
