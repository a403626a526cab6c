//! Sharded sweeps: `--shard i/n` runs the seeds `s` with `s % n == i` and writes one JSON line
//! per result; `cargo xtask merge FILES...` joins the shards and writes the summary.
//!
//! Every shard file starts with a header line (`{"kind": "header", "task", "parameters",
//! "shard": [i, n]}`) followed by one record per line. A sweep without `--shard` is the shard
//! `0/1` merged at once, so the summary of `n` merged shards is the unsharded summary exactly
//! (the records are summarised in seed order after the same JSON round trip).

use anyhow::{Context, Result, bail};
use serde_json::{Value, json};
use std::io::{BufRead, Write};
use std::path::{Path, PathBuf};

/// A shard `i/n` (`0 <= i < n`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Shard {
    /// This shard's index.
    pub index: u64,
    /// The number of shards.
    pub count: u64,
}

impl Shard {
    /// The whole sweep.
    pub const ALL: Shard = Shard { index: 0, count: 1 };

    /// Whether the seed belongs to this shard.
    pub fn owns(self, seed: u64) -> bool {
        seed % self.count == self.index
    }

    /// The file name of this shard's records.
    pub fn file_name(self) -> String {
        format!("shard-{}-of-{}.jsonl", self.index, self.count)
    }
}

impl std::str::FromStr for Shard {
    type Err = String;
    fn from_str(s: &str) -> std::result::Result<Self, String> {
        let (i, n) = s
            .split_once('/')
            .ok_or_else(|| format!("shard {s:?} is not i/n (e.g. 0/4)"))?;
        let index: u64 = i
            .trim()
            .parse()
            .map_err(|_| format!("shard index {i:?} is not a number"))?;
        let count: u64 = n
            .trim()
            .parse()
            .map_err(|_| format!("shard count {n:?} is not a number"))?;
        if count == 0 || index >= count {
            return Err(format!("shard {s}: need 0 <= i < n"));
        }
        Ok(Shard { index, count })
    }
}

/// Writes a shard file: the header, then the records.
pub fn write_shard(
    path: &Path,
    task: &str,
    parameters: &Value,
    shard: Shard,
    records: &[Value],
) -> Result<()> {
    if let Some(dir) = path.parent() {
        std::fs::create_dir_all(dir)?;
    }
    let mut f = std::io::BufWriter::new(
        std::fs::File::create(path).with_context(|| format!("creating {}", path.display()))?,
    );
    // where and from what it ran: `merge` refuses shards of different revisions
    let header = json!({"kind": "header", "task": task, "parameters": parameters,
                        "shard": [shard.index, shard.count],
                        "git_revision": crate::results::git_revision(),
                        "host": crate::results::host()});
    writeln!(f, "{}", serde_json::to_string(&header)?)?;
    for r in records {
        writeln!(f, "{}", serde_json::to_string(r)?)?;
    }
    // the count, last: `merge` refuses a file cut short (at a line boundary, every line
    // before the cut still parses)
    writeln!(
        f,
        "{}",
        serde_json::to_string(&json!({"kind": "end", "records": records.len()}))?
    )?;
    f.flush()?;
    Ok(())
}

/// The joined shards: the task, its parameters and every record.
#[derive(Debug)]
pub struct Merged {
    /// The task that wrote the shards.
    pub task: String,
    /// Its parameters (the same in every shard).
    pub parameters: Value,
    /// The records of all shards.
    pub records: Vec<Value>,
    /// Per shard file (in the order read): the file, its shard index, the git revision and
    /// host it ran at.
    pub shards: Vec<ShardOrigin>,
}

/// Where one shard file came from.
#[derive(Debug, Clone, serde::Serialize)]
pub struct ShardOrigin {
    /// The file.
    #[serde(serialize_with = "shown_path")]
    pub file: PathBuf,
    /// Its shard index.
    pub shard: u64,
    /// The git revision it ran at (`unknown` for a header without one).
    pub git_revision: String,
    /// The host it ran on.
    pub host: String,
}

/// A path as the results show it (relative to the workspace root where it lies inside).
fn shown_path<S: serde::Serializer>(path: &Path, s: S) -> Result<S::Ok, S::Error> {
    s.serialize_str(&crate::results::display_path(path))
}

impl Merged {
    /// Records the shard files that lie in `w`'s folder among its `files`, and returns the
    /// shards' origins for `metrics.json`.
    pub fn register(&self, w: &mut crate::results::Results) -> Value {
        for s in &self.shards {
            if s.file.parent() == Some(w.dir())
                && let Some(name) = s.file.file_name().and_then(|n| n.to_str())
            {
                w.file(name);
            }
        }
        json!(self.shards)
    }
}

/// Reads shard files (or every `shard-*.jsonl` in a folder), checking that they come from the
/// same task and parameters and that the shards `0..n` are each there exactly once.
pub fn read_shards(paths: &[PathBuf]) -> Result<Merged> {
    let mut files = Vec::new();
    for p in paths {
        if p.is_dir() {
            let mut inner: Vec<PathBuf> = std::fs::read_dir(p)?
                .filter_map(|e| e.ok().map(|e| e.path()))
                .filter(|f| {
                    f.file_name()
                        .and_then(|n| n.to_str())
                        .is_some_and(|n| n.starts_with("shard-") && n.ends_with(".jsonl"))
                })
                .collect();
            inner.sort();
            files.extend(inner);
        } else {
            files.push(p.clone());
        }
    }
    if files.is_empty() {
        bail!("no shard files given");
    }
    let mut task: Option<(String, Value, u64)> = None;
    let mut seen = Vec::new();
    let mut records: Vec<Value> = Vec::new();
    let mut shards: Vec<ShardOrigin> = Vec::new();
    for f in &files {
        let reader = std::io::BufReader::new(
            std::fs::File::open(f).with_context(|| format!("opening {}", f.display()))?,
        );
        let mut lines = reader.lines();
        let header: Value = match lines.next() {
            Some(line) => serde_json::from_str(&line?)
                .with_context(|| format!("{}: line 1 is not JSON", f.display()))?,
            None => bail!("{}: empty shard file", f.display()),
        };
        if header["kind"] != "header" {
            bail!("{}: the first line is not a shard header", f.display());
        }
        let name = header["task"].as_str().unwrap_or_default().to_string();
        let params = header["parameters"].clone();
        let (i, n) = (
            header["shard"][0].as_u64().unwrap_or(u64::MAX),
            header["shard"][1].as_u64().unwrap_or(0),
        );
        match &task {
            None => task = Some((name, params, n)),
            Some((t, p, count)) => {
                if *t != name || *p != params || *count != n {
                    bail!(
                        "{}: shard of another sweep ({name}, {n} shards) than the first ({t}, {count})",
                        f.display()
                    );
                }
            }
        }
        if seen.contains(&i) {
            bail!("{}: shard {i} given twice", f.display());
        }
        seen.push(i);
        let text = |key: &str| header[key].as_str().unwrap_or("unknown").to_string();
        let origin = ShardOrigin {
            file: f.clone(),
            shard: i,
            git_revision: text("git_revision"),
            host: text("host"),
        };
        if let Some(first) = shards.first()
            && first.git_revision != origin.git_revision
        {
            bail!(
                "{}: shard {i} ran at revision {}, shard {} at {}: merge shards of one revision",
                f.display(),
                origin.git_revision,
                first.shard,
                first.git_revision
            );
        }
        if origin.git_revision.ends_with("-dirty") {
            eprintln!(
                "merge: warning: {}: shard {i} ran on a tree with uncommitted changes ({})",
                f.display(),
                origin.git_revision
            );
        }
        shards.push(origin);
        let mut end = None;
        let mut held = 0usize;
        for (k, line) in lines.enumerate() {
            let line = line?;
            if line.trim().is_empty() {
                continue;
            }
            let record: Value = serde_json::from_str(&line)
                .with_context(|| format!("{}: line {} is not JSON", f.display(), k + 2))?;
            if end.is_some() {
                bail!(
                    "{}: line {}: a record after the end line",
                    f.display(),
                    k + 2
                );
            }
            if record["kind"] == "end" {
                end = Some(record["records"].as_u64().unwrap_or(u64::MAX));
                continue;
            }
            held += 1;
            records.push(record);
        }
        match end {
            Some(n) if n == held as u64 => {}
            Some(n) => bail!(
                "{}: the end line counts {n} records, the file holds {held}",
                f.display()
            ),
            None => bail!(
                "{}: no end line: the file was cut short (or written before shards had one)",
                f.display()
            ),
        }
    }
    let (task, parameters, count) = task.expect("at least one file");
    seen.sort_unstable();
    if seen != (0..count).collect::<Vec<_>>() {
        bail!("shards {seen:?} given, the sweep has shards 0..{count}");
    }
    Ok(Merged {
        task,
        parameters,
        records,
        shards,
    })
}

/// Options of `cargo xtask merge`.
#[derive(Debug, clap::Args)]
pub struct MergeArgs {
    /// Shard files, or folders holding `shard-*.jsonl`.
    #[arg(required = true)]
    pub shards: Vec<PathBuf>,
    /// Output folder (default `results/<task>`).
    #[arg(long)]
    pub out: Option<PathBuf>,
}

/// The default output folder of a sweep task: `results/<task>`, and for one shard of it
/// `results/<task>/shards` (a folder of its own: the unsharded run leaves its
/// `shard-0-of-1.jsonl` in `results/<task>`, which `merge` of that folder would mix in).
pub fn default_dir(task: &str, shard: &Option<Shard>) -> String {
    match shard {
        Some(_) => format!("results/{task}/shards"),
        None => format!("results/{task}"),
    }
}

/// `cargo xtask merge`: joins shards and writes the task's summary.
pub fn merge(args: MergeArgs) -> Result<()> {
    let started = std::time::Instant::now();
    let paths: Vec<PathBuf> = args
        .shards
        .iter()
        .map(|p| crate::results::user_path(p))
        .collect();
    let merged = read_shards(&paths)?;
    let out = args.out.as_deref();
    match merged.task.as_str() {
        "rrt-eval" => crate::rrt_eval::summarise(merged, out, started),
        "planner-table" => crate::planner_table::summarise(merged, out, started),
        other => bail!("merge: unknown task {other:?} in the shard header"),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shard_parsing_and_ownership() {
        let s: Shard = "1/3".parse().unwrap();
        assert_eq!(s, Shard { index: 1, count: 3 });
        assert!(s.owns(4) && !s.owns(3));
        assert!("3/3".parse::<Shard>().is_err());
        assert!("1".parse::<Shard>().is_err());
        assert!("a/2".parse::<Shard>().is_err());
        assert!("0/0".parse::<Shard>().is_err());
        let owners: Vec<u64> = (0..10)
            .map(|seed| {
                (0..3)
                    .filter(|&i| Shard { index: i, count: 3 }.owns(seed))
                    .count() as u64
            })
            .collect();
        assert!(
            owners.iter().all(|&c| c == 1),
            "every seed in exactly one shard"
        );
    }

    #[test]
    fn read_shards_checks_completeness() {
        let dir = std::env::temp_dir().join(format!("cpnav-shards-{}", std::process::id()));
        let p = json!({"seeds": 2});
        for i in 0..2 {
            let s = Shard { index: i, count: 2 };
            write_shard(&dir.join(s.file_name()), "t", &p, s, &[json!({"seed": i})]).unwrap();
        }
        let m = read_shards(std::slice::from_ref(&dir)).unwrap();
        assert_eq!(m.records.len(), 2);
        assert_eq!(m.shards.len(), 2);
        assert_eq!(m.shards[0].git_revision, crate::results::git_revision());
        // a file cut short at a line boundary: every line before the cut parses
        let cut = dir.join("cut");
        for i in 0..2 {
            let s = Shard { index: i, count: 2 };
            let records: Vec<Value> = (0..3).map(|r| json!({"seed": r})).collect();
            write_shard(&cut.join(s.file_name()), "t", &p, s, &records).unwrap();
        }
        let file = cut.join("shard-1-of-2.jsonl");
        let text = std::fs::read_to_string(&file).unwrap();
        let kept: Vec<&str> = text.lines().take(3).collect();
        std::fs::write(&file, kept.join("\n") + "\n").unwrap();
        let e = read_shards(std::slice::from_ref(&cut))
            .unwrap_err()
            .to_string();
        assert!(e.contains("no end line: the file was cut short"), "{e}");
        // an end line that counts more than the file holds
        std::fs::write(
            &file,
            kept.join("\n") + "\n{\"kind\":\"end\",\"records\":3}\n",
        )
        .unwrap();
        let e = read_shards(std::slice::from_ref(&cut))
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("the end line counts 3 records, the file holds 2"),
            "{e}"
        );
        // shards of two revisions
        let mixed = dir.join("mixed");
        for (i, rev) in [(0, "aaa"), (1, "bbb")] {
            let line = json!({"kind": "header", "task": "t", "parameters": {}, "shard": [i, 2],
                              "git_revision": rev, "host": "h"});
            std::fs::create_dir_all(&mixed).unwrap();
            std::fs::write(
                mixed.join(format!("shard-{i}-of-2.jsonl")),
                format!("{line}\n{{\"kind\":\"end\",\"records\":0}}\n"),
            )
            .unwrap();
        }
        let e = read_shards(std::slice::from_ref(&mixed))
            .unwrap_err()
            .to_string();
        assert!(e.contains("ran at revision bbb, shard 0 at aaa"), "{e}");
        assert!(read_shards(&[dir.join("shard-0-of-2.jsonl")]).is_err());
        let other = dir.join("other");
        let s = Shard { index: 1, count: 2 };
        write_shard(
            &other.join(s.file_name()),
            "t",
            &json!({"seeds": 5}),
            s,
            &[],
        )
        .unwrap();
        assert!(read_shards(&[dir.join("shard-0-of-2.jsonl"), other.join(s.file_name())]).is_err());
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
