//! The malformed-input corpus: every file under `tests/corpus/<format>/`, through every
//! command that reads its format, must exit 2 with exactly one line on stderr that names the
//! file and says where and what (the substring listed for it in the format's `EXPECT`), with
//! nothing on stdout, no panic, within a time limit and under a memory limit.
//!
//! Each run gets [`TIMEOUT`] and, through `prlimit --as` (util-linux), an address-space cap
//! of [`MEMORY_LIMIT`]: an input that makes cpnav hang or allocate without bound fails the
//! test instead of the machine. Formats no command reads (MovingAI `.scen`, TrajNet++ ndjson)
//! go through their library readers. The synthesized inputs (`/dev/zero`, a 2 MiB line) are
//! checked here too. `tests/corpus/README.md` lists the formats and how to add a case.

#[expect(
    dead_code,
    reason = "the corpus runs the binary under prlimit, not through cpnav()"
)]
mod common;

use common::{dataset, workspace_root};
use std::collections::BTreeMap;
use std::ffi::OsString;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::Mutex;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::{Duration, Instant};

/// Wall-clock limit of one run (a debug build on a loaded 2-core machine answers in well
/// under a second).
const TIMEOUT: Duration = Duration::from_secs(30);

/// Address-space limit of one run (1 GiB; the caps of `docs/limits.md` keep every malformed
/// input far below it).
const MEMORY_LIMIT: u64 = 1 << 30;

fn corpus() -> PathBuf {
    workspace_root().join("tests/corpus")
}

fn good(name: &str) -> PathBuf {
    corpus().join("good").join(name)
}

/// `EXPECT`: `file<TAB>command<TAB>substring`, `*` for every command.
fn expectations(format: &str) -> BTreeMap<(String, String), String> {
    let path = corpus().join(format).join("EXPECT");
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let mut out = BTreeMap::new();
    for line in text
        .lines()
        .filter(|l| !l.starts_with('#') && !l.trim().is_empty())
    {
        let mut parts = line.splitn(3, '\t');
        let (Some(file), Some(cmd), Some(sub)) = (parts.next(), parts.next(), parts.next()) else {
            panic!("{}: malformed line {line:?}", path.display());
        };
        out.insert((file.to_string(), cmd.to_string()), sub.to_string());
    }
    out
}

/// The corpus files of a format (everything but `EXPECT`), each of which must be listed.
fn files(format: &str) -> Vec<PathBuf> {
    let dir = corpus().join(format);
    let mut v: Vec<PathBuf> = std::fs::read_dir(&dir)
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
        .map(|e| e.unwrap().path())
        .filter(|p| p.file_name().is_some_and(|n| n != "EXPECT"))
        .collect();
    v.sort();
    let listed = expectations(format);
    for f in &v {
        let name = f.file_name().unwrap().to_string_lossy().to_string();
        assert!(
            listed.keys().any(|(n, _)| *n == name),
            "{}: {name} is not listed in EXPECT",
            dir.display()
        );
    }
    for (name, _) in listed.keys() {
        assert!(
            dir.join(name).exists(),
            "{}: EXPECT lists a missing {name}",
            dir.display()
        );
    }
    v
}

/// One run of the binary on one input.
struct Case {
    /// `format/file` or a description of the synthesized input.
    what: String,
    /// The command family (the `EXPECT` key).
    command: &'static str,
    args: Vec<OsString>,
    /// What the message must name (the file).
    names: String,
    /// And what else it must contain.
    expect: String,
}

fn os(args: &[&dyn AsRef<std::ffi::OsStr>]) -> Vec<OsString> {
    args.iter().map(|a| a.as_ref().to_os_string()).collect()
}

/// A grid scenario (the good one) with one line replaced.
fn scenario_with(dir: &Path, name: &str, old: &str, new: &str) -> PathBuf {
    let text = std::fs::read_to_string(good("scenario.toml")).unwrap();
    assert!(text.contains(old), "{old}");
    let path = dir.join(name);
    std::fs::write(&path, text.replacen(old, new, 1)).unwrap();
    path
}

/// The URDF example scenario with its robot read from `urdf`.
fn rrt_scenario_with(dir: &Path, name: &str, urdf: &Path) -> PathBuf {
    let text = std::fs::read_to_string(dataset("scenarios/acp-rrt-urdf.toml")).unwrap();
    let old = "urdf = \"../robots/small-diff-drive.urdf\"";
    assert!(text.contains(old));
    let path = dir.join(name);
    std::fs::write(
        &path,
        text.replace(old, &format!("urdf = {:?}", urdf.display().to_string())),
    )
    .unwrap();
    path
}

/// The commands that read `format`, each as (family, arguments) for the input `f`.
fn commands(format: &str, f: &Path, dir: &Path, k: usize) -> Vec<(&'static str, Vec<OsString>)> {
    let out = dir.join(format!("out-{k}.csv"));
    let toml = |old: &str, new: String| scenario_with(dir, &format!("s-{k}.toml"), old, &new);
    let quoted = format!("{:?}", f.display().to_string());
    let model = format!("lstm:{}", f.display());
    match format {
        "movingai-map" => {
            let s = toml(
                "rows = [\".....\", \".@@@.\", \".....\"]",
                format!("file = {quoted}"),
            );
            vec![
                ("plan", os(&[&"plan", &s, &"--planner", &"st-astar"])),
                (
                    "plan",
                    os(&[&"plan", &s, &"--planner", &"cp-sipp", &"--json"]),
                ),
            ]
        }
        "grid-scenario" => vec![
            ("plan", os(&[&"plan", &f, &"--planner", &"st-astar"])),
            (
                "plan",
                os(&[&"plan", &f, &"--planner", &"cp-sipp", &"--json"]),
            ),
        ],
        "scores-csv" => {
            let s = toml(
                "scores = [[0.1], [0.2], [0.3], [0.4], [0.5], [0.6], [0.7], [0.8], [0.9]]",
                format!("scores = {quoted}"),
            );
            let g = good("scores.csv");
            vec![
                (
                    "quantiles",
                    os(&[&"quantiles", &"--scores", &f, &"--miscoverage", &"0.1"]),
                ),
                (
                    "coverage",
                    os(&[
                        &"coverage",
                        &"--calibration",
                        &f,
                        &"--test",
                        &g,
                        &"--miscoverage",
                        &"0.1",
                    ]),
                ),
                (
                    "coverage",
                    os(&[
                        &"coverage",
                        &"--calibration",
                        &g,
                        &"--test",
                        &f,
                        &"--miscoverage",
                        &"0.1",
                    ]),
                ),
                ("plan", os(&[&"plan", &s, &"--planner", &"cp-sipp"])),
                (
                    "gate",
                    os(&[
                        &"gate",
                        &"--calibration",
                        &f,
                        &"--new",
                        &g,
                        &"--block",
                        &"1",
                        &"--permutations",
                        &"9",
                        &"--seed",
                        &"0",
                        &"--level",
                        &"0.05",
                    ]),
                ),
                (
                    "gate",
                    os(&[
                        &"gate",
                        &"--calibration",
                        &g,
                        &"--new",
                        &f,
                        &"--block",
                        &"1",
                        &"--permutations",
                        &"9",
                        &"--seed",
                        &"0",
                        &"--level",
                        &"0.05",
                    ]),
                ),
            ]
        }
        "stream-csv" => vec![(
            "acp",
            os(&[
                &"acp",
                &"--stream",
                &f,
                &"--miscoverage",
                &"0.1",
                &"--step-size",
                &"0.1",
            ]),
        )],
        "tracks" => vec![
            (
                "calibrate",
                os(&[
                    &"calibrate",
                    &"--tracks",
                    &f,
                    &"--predictor",
                    &"cv",
                    &"--out",
                    &out,
                ]),
            ),
            (
                "online",
                os(&[
                    &"online",
                    &"--tracks",
                    &f,
                    &"--predictor",
                    &"cv",
                    &"--miscoverage",
                    &"0.1",
                    &"--method",
                    &"split",
                    &"--warmup",
                    &"10",
                ]),
            ),
            (
                "predict-eval",
                os(&[&"predict-eval", &"--tracks", &f, &"--predictor", &"cv"]),
            ),
        ],
        "predictions-csv" => {
            let t = good("tracks.txt");
            vec![
                (
                    "calibrate",
                    os(&[
                        &"calibrate",
                        &"--tracks",
                        &t,
                        &"--predictions",
                        &f,
                        &"--out",
                        &out,
                    ]),
                ),
                (
                    "online",
                    os(&[
                        &"online",
                        &"--tracks",
                        &t,
                        &"--predictions",
                        &f,
                        &"--miscoverage",
                        &"0.1",
                        &"--method",
                        &"aci",
                        &"--warmup",
                        &"5",
                        &"--json",
                    ]),
                ),
                (
                    "crowd",
                    os(&[
                        &"crowd",
                        &"--scene",
                        &"eth",
                        &"--planner",
                        &"rrt",
                        &"--predictions",
                        &f,
                        &"--json",
                    ]),
                ),
            ]
        }
        "safetensors" => {
            let t = good("tracks.txt");
            vec![
                (
                    "calibrate",
                    os(&[
                        &"calibrate",
                        &"--tracks",
                        &t,
                        &"--predictor",
                        &model,
                        &"--out",
                        &out,
                    ]),
                ),
                (
                    "online",
                    os(&[
                        &"online",
                        &"--tracks",
                        &t,
                        &"--predictor",
                        &model,
                        &"--miscoverage",
                        &"0.1",
                        &"--method",
                        &"acp",
                        &"--warmup",
                        &"10",
                    ]),
                ),
                (
                    "predict-eval",
                    os(&[
                        &"predict-eval",
                        &"--tracks",
                        &t,
                        &"--predictor",
                        &model,
                        &"--json",
                    ]),
                ),
            ]
        }
        "urdf" => {
            let s = rrt_scenario_with(dir, &format!("r-{k}.toml"), f);
            vec![("rrt", os(&[&"rrt", &s, &"--json"]))]
        }
        other => panic!("no commands for {other}"),
    }
}

/// Runs the binary under the time and memory limits: (exit code or None if killed, stdout,
/// stderr, seconds).
fn run_limited(args: &[OsString]) -> (Option<i32>, String, String, f64) {
    let bin = env!("CARGO_BIN_EXE_cpnav");
    let mut cmd = if Path::new("/usr/bin/prlimit").exists() {
        let mut c = Command::new("/usr/bin/prlimit");
        c.arg(format!("--as={MEMORY_LIMIT}")).arg("--").arg(bin);
        c
    } else {
        eprintln!("corpus: prlimit is missing, running without the memory limit");
        Command::new(bin)
    };
    let out_dir = tempfile::tempdir().unwrap();
    let (stdout_path, stderr_path) = (out_dir.path().join("out"), out_dir.path().join("err"));
    let start = Instant::now();
    let mut child = cmd
        .args(args)
        .stdin(Stdio::null())
        .stdout(std::fs::File::create(&stdout_path).unwrap())
        .stderr(std::fs::File::create(&stderr_path).unwrap())
        .spawn()
        .unwrap();
    let code = loop {
        if let Some(status) = child.try_wait().unwrap() {
            break status.code();
        }
        if start.elapsed() > TIMEOUT {
            let _ = child.kill();
            let _ = child.wait();
            break None;
        }
        std::thread::sleep(Duration::from_millis(5));
    };
    let read = |p: &Path| String::from_utf8_lossy(&std::fs::read(p).unwrap()).to_string();
    (
        code,
        read(&stdout_path),
        read(&stderr_path),
        start.elapsed().as_secs_f64(),
    )
}

/// Checks one case; returns a description of the failure, if any.
fn check(case: &Case) -> Option<String> {
    let (code, stdout, stderr, secs) = run_limited(&case.args);
    let shown = format!(
        "{} via {} ({:.2} s): exit {code:?}, stderr {stderr:?}, stdout {:?}",
        case.what,
        case.command,
        secs,
        stdout.chars().take(200).collect::<String>()
    );
    let line = stderr.strip_suffix('\n').unwrap_or(&stderr);
    let ok = code == Some(2)
        && stdout.is_empty()
        && !line.is_empty()
        && !line.contains('\n')
        && line.starts_with("cpnav: ")
        && !line.contains("internal error")
        && !line.contains("panicked")
        && line.contains(&case.names)
        && line.contains(&case.expect);
    (!ok).then(|| {
        format!(
            "{shown}\n    expected exit 2 and one line naming {:?} and containing {:?}",
            case.names, case.expect
        )
    })
}

fn run_all(cases: &[Case]) {
    let next = AtomicUsize::new(0);
    let failures = Mutex::new(Vec::new());
    std::thread::scope(|s| {
        for _ in 0..3 {
            s.spawn(|| {
                loop {
                    let i = next.fetch_add(1, Ordering::Relaxed);
                    let Some(case) = cases.get(i) else { break };
                    if let Some(f) = check(case) {
                        failures.lock().unwrap().push(f);
                    }
                }
            });
        }
    });
    let failures = failures.into_inner().unwrap();
    assert!(
        failures.is_empty(),
        "{} of {} runs failed:\n{}",
        failures.len(),
        cases.len(),
        failures.join("\n")
    );
}

const BINARY_FORMATS: [&str; 8] = [
    "movingai-map",
    "grid-scenario",
    "scores-csv",
    "stream-csv",
    "tracks",
    "predictions-csv",
    "safetensors",
    "urdf",
];

#[test]
fn every_corpus_file_through_every_command_that_reads_it() {
    let dir = tempfile::tempdir().unwrap();
    let mut cases = Vec::new();
    let mut k = 0;
    for format in BINARY_FORMATS {
        let expect = expectations(format);
        for f in files(format) {
            let name = f.file_name().unwrap().to_string_lossy().to_string();
            for (command, args) in commands(format, &f, dir.path(), k) {
                k += 1;
                let sub = expect
                    .get(&(name.clone(), command.to_string()))
                    .or_else(|| expect.get(&(name.clone(), "*".to_string())))
                    .unwrap_or_else(|| panic!("{format}/{name}: no expectation for {command}"))
                    .clone();
                cases.push(Case {
                    what: format!("{format}/{name}"),
                    command,
                    args,
                    names: name.clone(),
                    expect: sub,
                });
            }
        }
    }
    assert!(cases.len() > 250, "{} runs", cases.len());
    run_all(&cases);
}

#[test]
fn formats_without_a_command_fail_in_their_library_readers_naming_file_and_line() {
    for (format, read) in [
        (
            "movingai-scen",
            (|p: &Path| {
                cpnav_discrete::read_scen(p)
                    .map(|_| ())
                    .map_err(|e| e.to_string())
            }) as fn(&Path) -> Result<(), String>,
        ),
        ("trajnet-ndjson", |p: &Path| {
            cpnav_predict::TrajNet::read(p)
                .map(|_| ())
                .map_err(|e| e.to_string())
        }),
    ] {
        let expect = expectations(format);
        for f in files(format) {
            let name = f.file_name().unwrap().to_string_lossy().to_string();
            let sub = &expect[&(name.clone(), "*".to_string())];
            let e = read(&f).expect_err(&format!("{format}/{name} must be an error"));
            assert!(
                e.contains(&name) && e.contains(sub.as_str()) && !e.contains('\n'),
                "{format}/{name}: {e:?} should name the file and contain {sub:?}"
            );
        }
    }
}

#[test]
fn endless_and_overlong_lines_are_refused_by_every_reader() {
    let dir = tempfile::tempdir().unwrap();
    let long = dir.path().join("long-line.csv");
    // a 2 MiB line of digits without a newline: over the 1 MiB line cap
    std::fs::write(&long, vec![b'7'; 2 << 20]).unwrap();
    let zero = PathBuf::from("/dev/zero");
    let t = good("tracks.txt");
    let g = good("scores.csv");
    let out = dir.path().join("out.csv");
    let mut cases = Vec::new();
    for input in [&zero, &long] {
        let names = input.file_name().unwrap().to_string_lossy().to_string();
        let quoted = format!("{:?}", input.display().to_string());
        let model = format!("lstm:{}", input.display());
        let runs: Vec<(&'static str, Vec<OsString>, &str)> = vec![
            (
                "quantiles",
                os(&[&"quantiles", &"--scores", input, &"--miscoverage", &"0.1"]),
                "line 1 is longer than",
            ),
            (
                "coverage",
                os(&[
                    &"coverage",
                    &"--calibration",
                    &g,
                    &"--test",
                    input,
                    &"--miscoverage",
                    &"0.1",
                ]),
                "line 1 is longer than",
            ),
            (
                "gate",
                os(&[
                    &"gate",
                    &"--calibration",
                    input,
                    &"--new",
                    &g,
                    &"--block",
                    &"1",
                    &"--permutations",
                    &"9",
                    &"--seed",
                    &"0",
                    &"--level",
                    &"0.05",
                ]),
                "line 1 is longer than",
            ),
            (
                "acp",
                os(&[
                    &"acp",
                    &"--stream",
                    input,
                    &"--miscoverage",
                    &"0.1",
                    &"--step-size",
                    &"0.1",
                ]),
                "line 1 is longer than",
            ),
            (
                "calibrate",
                os(&[
                    &"calibrate",
                    &"--tracks",
                    input,
                    &"--predictor",
                    &"cv",
                    &"--out",
                    &out,
                ]),
                "line 1 is longer than",
            ),
            (
                "calibrate",
                os(&[
                    &"calibrate",
                    &"--tracks",
                    &t,
                    &"--predictions",
                    input,
                    &"--out",
                    &out,
                ]),
                "line 1 is longer than",
            ),
            (
                "online",
                os(&[
                    &"online",
                    &"--tracks",
                    input,
                    &"--predictor",
                    &"cv",
                    &"--miscoverage",
                    &"0.1",
                    &"--method",
                    &"split",
                ]),
                "line 1 is longer than",
            ),
            (
                "predict-eval",
                os(&[&"predict-eval", &"--tracks", input, &"--predictor", &"cv"]),
                "line 1 is longer than",
            ),
            (
                "predict-eval",
                os(&[&"predict-eval", &"--tracks", &t, &"--predictor", &model]),
                if input == &zero {
                    "longer than"
                } else {
                    "not a safetensors file"
                },
            ),
            (
                "plan",
                os(&[&"plan", input, &"--planner", &"cp-sipp"]),
                if input == &zero {
                    "longer than"
                } else {
                    "line 1"
                },
            ),
            (
                "plan",
                os(&[
                    &"plan",
                    &scenario_with(
                        dir.path(),
                        &format!("map-{names}.toml"),
                        "rows = [\".....\", \".@@@.\", \".....\"]",
                        &format!("file = {quoted}"),
                    ),
                    &"--planner",
                    &"st-astar",
                ]),
                if input == &zero {
                    "longer than"
                } else {
                    "line 1"
                },
            ),
            (
                "plan",
                os(&[
                    &"plan",
                    &scenario_with(
                        dir.path(),
                        &format!("scores-{names}.toml"),
                        "scores = [[0.1], [0.2], [0.3], [0.4], [0.5], [0.6], [0.7], [0.8], [0.9]]",
                        &format!("scores = {quoted}"),
                    ),
                    &"--planner",
                    &"st-astar",
                ]),
                "line 1 is longer than",
            ),
            (
                "rrt",
                os(&[
                    &"rrt",
                    &rrt_scenario_with(dir.path(), &format!("urdf-{names}.toml"), input),
                ]),
                if input == &zero {
                    "longer than"
                } else {
                    "no XML element"
                },
            ),
        ];
        for (command, args, expect) in runs {
            cases.push(Case {
                what: input.display().to_string(),
                command,
                args,
                names: names.clone(),
                expect: expect.to_string(),
            });
        }
    }
    run_all(&cases);
}
