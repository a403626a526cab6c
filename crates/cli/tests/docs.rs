//! The documentation cannot drift from the code:
//!
//! - every `cpnav` command of the README's shell blocks (and of `docs/*.md`, where its input
//!   files exist) runs and exits 0, in a scratch folder that sees the bundled `datasets/`, and
//!   writes the files named after its output options (`--mcap`, `--out`);
//! - every function, type, module and file named in the code column of
//!   `docs/architecture.md` exists in the workspace.
//!
//! (The README's ```rust block runs as a doctest of `cpnav-conformal`.)

#[expect(
    dead_code,
    reason = "the docs tests need the binary and the root, not the datasets"
)]
mod common;

use common::{cpnav, workspace_root};
use std::collections::BTreeSet;
use std::path::{Path, PathBuf};

/// The lines of the ```sh blocks of a Markdown file.
fn shell_lines(markdown: &str) -> Vec<String> {
    let mut out = Vec::new();
    let mut inside = false;
    for line in markdown.lines() {
        if line.starts_with("```") {
            inside = line.trim() == "```sh";
            continue;
        }
        if inside {
            out.push(line.trim().to_string());
        }
    }
    out
}

/// The cpnav arguments of a documented command line: `cargo run --release -p cpnav -- ARGS`
/// or `$ cpnav ARGS`, without a trailing `# comment`.
fn cpnav_args(line: &str) -> Option<Vec<String>> {
    let rest = line
        .strip_prefix("cargo run --release -p cpnav -- ")
        .or_else(|| line.strip_prefix("$ cpnav "))?;
    let rest = rest.split(" #").next().unwrap_or(rest);
    Some(rest.split_whitespace().map(str::to_string).collect())
}

/// A scratch folder with `datasets` linked in, so the documented relative paths resolve and
/// the commands' outputs land outside the repository.
fn scratch() -> tempfile::TempDir {
    let dir = tempfile::tempdir().unwrap();
    std::os::unix::fs::symlink(
        workspace_root().join("datasets"),
        dir.path().join("datasets"),
    )
    .unwrap();
    dir
}

#[test]
fn the_readme_commands_run() {
    let dir = scratch();
    let readme = std::fs::read_to_string(workspace_root().join("README.md")).unwrap();
    let mut ran = 0;
    for line in shell_lines(&readme) {
        let Some(mut args) = cpnav_args(&line) else {
            // not cpnav commands, and not run here: `cargo test --workspace` is what CI itself
            // runs, training takes hours (crates/predict/tests/lstm_reference.rs checks the
            // weights it wrote), and the Python build runs in .ci/run's Python step
            const NOT_RUN: [&str; 4] = [
                "cargo test",
                "cargo xtask train-predictor",
                "pip install",
                "maturin ",
            ];
            assert!(
                NOT_RUN.iter().any(|p| line.starts_with(p)) || line.is_empty(),
                "unrecognised README command {line:?}"
            );
            continue;
        };
        // the demo is sized for a release build; this debug build runs its `--quick` form
        // (crates/cli/tests/demo.rs checks what it writes)
        if args.first().is_some_and(|a| a == "demo") {
            args.push("--quick".into());
        }
        let out = cpnav()
            .args(&args)
            .current_dir(dir.path())
            .output()
            .unwrap();
        assert!(
            out.status.success(),
            "README: {line}\n{}",
            String::from_utf8_lossy(&out.stderr)
        );
        ran += 1;
    }
    assert!(ran >= 3, "{ran} README commands");
}

/// Options whose value is a file the command writes.
const OUTPUT_OPTIONS: [&str; 2] = ["--mcap", "--out"];

/// The file arguments of a documented command (they contain a `.` and are no number), split
/// into the outputs (values of [`OUTPUT_OPTIONS`]) and the inputs.
fn files_of(args: &[String]) -> (Vec<&str>, Vec<&str>) {
    let (mut outputs, mut inputs) = (Vec::new(), Vec::new());
    for (i, a) in args.iter().enumerate() {
        if !a.contains('.') || a.starts_with('-') || a.parse::<f64>().is_ok() {
            continue;
        }
        if i > 0 && OUTPUT_OPTIONS.contains(&args[i - 1].as_str()) {
            outputs.push(a.as_str());
        } else {
            inputs.push(a.as_str());
        }
    }
    (outputs, inputs)
}

#[test]
fn the_docs_commands_with_bundled_inputs_run() {
    let dir = scratch();
    let mut ran = 0;
    for entry in std::fs::read_dir(workspace_root().join("docs")).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_none_or(|e| e != "md") {
            continue;
        }
        let text = std::fs::read_to_string(&path).unwrap();
        for line in shell_lines(&text) {
            let Some(args) = cpnav_args(&line) else {
                continue;
            };
            // an illustration on the reader's own files (e.g. `cal.csv`) is not run; the
            // value of an output option is written, not read
            let (outputs, inputs) = files_of(&args);
            if !inputs.iter().all(|a| dir.path().join(a).exists()) {
                continue;
            }
            let out = cpnav()
                .args(&args)
                .current_dir(dir.path())
                .output()
                .unwrap();
            assert!(
                out.status.success(),
                "{}: {line}\n{}",
                path.display(),
                String::from_utf8_lossy(&out.stderr)
            );
            for o in outputs {
                assert!(
                    dir.path().join(o).is_file(),
                    "{}: {line}: wrote no {o}",
                    path.display()
                );
            }
            ran += 1;
        }
    }
    // the crowd and plan examples and the three `--mcap` examples of docs/mcap.md
    assert!(ran >= 5, "{ran} docs commands");
}

/// The backticked items of the second (code) column of the tables of a Markdown file.
fn code_column_items(markdown: &str) -> Vec<String> {
    let mut out = Vec::new();
    for line in markdown.lines().filter(|l| l.starts_with('|')) {
        // split on unescaped `|` outside backticks
        let mut cells = Vec::new();
        let (mut cell, mut ticks) = (String::new(), false);
        let mut chars = line.chars().peekable();
        while let Some(c) = chars.next() {
            match c {
                '\\' if chars.peek() == Some(&'|') => {
                    cell.push('|');
                    chars.next();
                }
                '`' => {
                    ticks = !ticks;
                    cell.push(c);
                }
                '|' if !ticks => cells.push(std::mem::take(&mut cell)),
                _ => cell.push(c),
            }
        }
        let Some(code) = cells.get(2) else { continue };
        let mut parts = code.split('`');
        parts.next();
        while let (Some(item), _) = (parts.next(), parts.next()) {
            out.push(item.to_string());
        }
    }
    out
}

/// Every `.rs` file of the workspace (crates, xtask, tests).
fn sources() -> Vec<(PathBuf, String)> {
    fn walk(dir: &Path, out: &mut Vec<(PathBuf, String)>) {
        for entry in std::fs::read_dir(dir).unwrap() {
            let p = entry.unwrap().path();
            if p.is_dir() {
                if p.file_name().is_some_and(|n| n == "target") {
                    continue;
                }
                walk(&p, out);
            } else if p.extension().is_some_and(|e| e == "rs") {
                out.push((p.clone(), std::fs::read_to_string(&p).unwrap()));
            }
        }
    }
    let mut out = Vec::new();
    for top in ["crates", "xtask", "tests"] {
        walk(&workspace_root().join(top), &mut out);
    }
    out
}

/// Whether `name` is defined (as an item, a variant, a field or a module) in `text`.
fn defines(text: &str, name: &str) -> bool {
    let words = |s: &str| {
        s.split(|c: char| !(c.is_alphanumeric() || c == '_'))
            .any(|w| w == name)
    };
    text.lines().any(|l| {
        let l = l.trim_start();
        let l = l.strip_prefix("pub ").or_else(|| l.strip_prefix("pub(crate) ")).unwrap_or(l);
        ["fn ", "struct ", "enum ", "trait ", "type ", "const ", "mod ", "impl "]
            .iter()
            .any(|k| l.strip_prefix(k).is_some_and(|r| words(r.split(['(', '<', '{', ':', ';']).next().unwrap_or(""))))
            // a variant or a field: `Name,` `Name {` `Name(` `name:` at the start of a line
            || l.strip_prefix(name).is_some_and(|r| r.is_empty() || r.starts_with([',', ' ', '(', '{', ':']))
    })
}

/// Whether a `use` line of `text` imports `name`.
fn imports(text: &str, name: &str) -> bool {
    text.lines()
        .filter(|l| l.trim_start().starts_with("use "))
        .any(|l| {
            l.split(|c: char| !(c.is_alphanumeric() || c == '_'))
                .any(|w| w == name)
        })
}

/// Expands `a/{x,y}.rs` into `a/x.rs`, `a/y.rs`.
fn expand(item: &str) -> Vec<String> {
    match (item.find('{'), item.find('}')) {
        (Some(a), Some(b)) if a < b => item[a + 1..b]
            .split(',')
            .flat_map(|alt| expand(&format!("{}{}{}", &item[..a], alt, &item[b + 1..])))
            .collect(),
        _ => vec![item.to_string()],
    }
}

#[test]
fn every_item_named_in_architecture_md_exists() {
    let root = workspace_root();
    let text = std::fs::read_to_string(root.join("docs/architecture.md")).unwrap();
    let sources = sources();
    let ident = |s: &str| {
        !s.is_empty()
            && s.split("::").all(|seg| {
                seg.chars()
                    .next()
                    .is_some_and(|c| c.is_alphabetic() || c == '_')
                    && seg.chars().all(|c| c.is_alphanumeric() || c == '_')
            })
    };
    let mut missing = BTreeSet::new();
    let mut checked = 0;
    for item in code_column_items(&text) {
        let item = item.trim();
        if item.starts_with("cargo ") || item.starts_with("cpnav ") || item.starts_with('-') {
            continue; // commands and options: the CLI tests run them
        }
        if item.contains('/') {
            // a path (with `{a,b}` alternatives); `<placeholder>` parts are globbed by folder
            for path in expand(item) {
                let path = path.split(" (").next().unwrap_or(&path).to_string();
                let ok = if let Some(i) = path.find('<') {
                    let dir = root.join(&path[..path[..i].rfind('/').unwrap_or(0)]);
                    dir.is_dir()
                } else {
                    root.join(&path).exists()
                };
                checked += 1;
                if !ok {
                    missing.insert(path);
                }
            }
            continue;
        }
        if !ident(item) {
            continue; // a formula such as `(J, sum -ln c)`
        }
        let segs: Vec<&str> = item
            .split("::")
            .filter(|s| !s.starts_with("cpnav_"))
            .collect();
        let Some(last) = segs.last() else { continue };
        checked += 1;
        let found = match segs.first().filter(|_| segs.len() > 1) {
            // `Type::item`: the item is defined in a file that defines the type
            Some(owner) if owner.starts_with(char::is_uppercase) => sources
                .iter()
                .any(|(_, s)| defines(s, owner) && defines(s, last)),
            // `module::item` (or a lone item): defined somewhere, or imported from a
            // dependency (`kiddo`'s `MutableKdTree`)
            _ => sources
                .iter()
                .any(|(_, s)| defines(s, last) || imports(s, last)),
        };
        if !found {
            missing.insert(item.to_string());
        }
    }
    assert!(checked > 100, "only {checked} items checked");
    assert!(
        missing.is_empty(),
        "docs/architecture.md names what the code does not have: {missing:?}"
    );
}
