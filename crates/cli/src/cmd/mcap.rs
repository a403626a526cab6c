//! `--mcap FILE` of `cpnav plan`, `cpnav rrt` and `cpnav crowd`: the run as an MCAP log for
//! Foxglove (channels in `docs/mcap.md`), written by `cpnav-viz`.

use crate::error::CliError;
use cpnav_viz::VizError;
use std::path::Path;

/// The magic bytes an MCAP file starts with.
const MCAP_MAGIC: &[u8] = b"\x89MCAP";

/// Refuses an `--mcap` path that cannot be a new file before any work is done: a folder, a
/// file in a folder that does not exist, a device or a pipe (the writer seeks), or an
/// existing file that is not an MCAP log (an input, a scenario, anything the user would
/// lose), exit 2 with one line naming the option.
/// An earlier MCAP log is replaced, and so is an empty file (`--mcap "$(mktemp)"`). A
/// symbolic link is followed to its target (which the checks then apply to), and a loop of
/// links is refused.
pub fn check_path(link: &Path) -> Result<(), CliError> {
    let bad = |why: &str| CliError::input(format!("--mcap {}: {why}", link.display()));
    if link.as_os_str().is_empty() {
        return Err(bad("empty path"));
    }
    let path = &cpnav_viz::mcap::follow_links(link).map_err(|e| bad(&e.to_string()))?;
    // a name that ends in `/`, `/.` or `/..` (itself or through a link) can only be a folder
    let bytes = path.as_os_str().as_encoded_bytes();
    if [&b"/"[..], b"/.", b"/.."]
        .iter()
        .any(|end| bytes.ends_with(end))
        || bytes == b"."
    {
        return Err(bad("names a folder (it ends in /), not a file"));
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
    // the writer seeks back to finish the file: a device (`/dev/null`) or a FIFO cannot
    // hold a log (the writer overflowed on one, and a FIFO with no reader blocked the run)
    if let Ok(m) = std::fs::metadata(path)
        && !m.is_file()
    {
        return Err(bad(
            "exists and is not a regular file (a device or a pipe?)",
        ));
    }
    let empty = std::fs::metadata(path).is_ok_and(|m| m.is_file() && m.len() == 0);
    if path.is_file() && !empty {
        let mut head = [0u8; 5];
        let read = std::fs::File::open(path)
            .and_then(|mut f| std::io::Read::read_exact(&mut f, &mut head));
        // a file that cannot be read cannot be told to be a log (not "not a log")
        if let Err(e) = &read
            && e.kind() == std::io::ErrorKind::PermissionDenied
        {
            return Err(bad(
                "exists and cannot be read (permission denied), so it cannot be checked to be \
                 an MCAP log; refusing to overwrite it",
            ));
        }
        let is_mcap = read.is_ok() && head == MCAP_MAGIC;
        if !is_mcap {
            return Err(bad(
                "exists and is not an MCAP log (an input?); refusing to overwrite it",
            ));
        }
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
