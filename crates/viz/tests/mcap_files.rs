//! MCAP files written by cpnav-viz, read back with the `mcap` crate: channels, schemas,
//! message counts and log times (a grid plan, a closed-loop run, a crowd run).

use cpnav_conformal::ConfidenceForm;
use cpnav_crowd::protocol::WARMUP_STEPS;
use cpnav_crowd::{Crowd, CrowdPlanner, CrowdSettings, SceneSpec, realized_until, run_crowd};
use cpnav_discrete::{Planner, parse_scenario, plan};
use cpnav_predict::{ConstantVelocity, PredictionSource, Scene};
use cpnav_sampling::{PlannerKind, RunOptions, load_scenario, run_closed_loop};
use cpnav_viz::VizError;
use cpnav_viz::mcap::{
    Clock, read_channels, summarize, write_closed_loop, write_crowd_run, write_grid_plan,
};
use serde_json::json;
use std::collections::BTreeMap;
use std::path::PathBuf;

const GRID: &str = r#"
[map]
rows = ["........", "..@@....", "........", "........"]
connectivity = 8
[robot]
start = [0, 0]
goal = [7, 3]
[time]
horizon = 30
[conformal]
scores = [[0.1], [0.2], [0.3], [0.4], [0.5], [0.6], [0.7], [0.8], [0.9]]
confidence_levels = [0.9, 0.8]
min_confidence = 0.8
[[obstacles]]
radius = 0.3
path = [[4.0, 3.0], [4.0, 2.0], [4.0, 1.0], [4.0, 0.0]]
"#;

/// Per topic: (schema name, schema encoding, message encoding, count, log times).
type Channels = BTreeMap<String, (String, String, String, usize, Vec<u64>)>;

fn read_back(path: &std::path::Path) -> Channels {
    let read = read_channels(path).expect("a valid MCAP file, summary agreeing");
    assert!(read.has_summary, "cpnav writes a summary section");
    read.channels
        .into_iter()
        .map(|c| {
            let n = c.log_times.len();
            let row = (
                c.schema,
                c.schema_encoding,
                c.message_encoding,
                n,
                c.log_times,
            );
            (c.topic, row)
        })
        .collect()
}

#[test]
fn grid_plan_log_has_one_message_per_step_on_each_scene_channel() {
    let problem =
        parse_scenario(GRID, "test.toml", ".", ConfidenceForm::FiniteSample).expect("valid");
    let out = plan(&problem, Planner::CpSipp).expect("plans");
    let report = out.report.expect("a plan");
    let k = report.steps.len() - 1;
    let dir = tempfile::tempdir().expect("temp dir");
    let file = dir.path().join("plan.mcap");
    write_grid_plan(&problem, &report, Clock::seconds_per_step(0.5), &file).expect("written");
    let channels = read_back(&file);
    let topics: Vec<&str> = channels.keys().map(String::as_str).collect();
    assert_eq!(
        topics,
        ["/map", "/metrics", "/obstacles", "/path", "/robot"]
    );
    for (topic, (schema, schema_encoding, encoding, count, times)) in &channels {
        assert_eq!(encoding, "json", "{topic}");
        assert_eq!(schema_encoding, "jsonschema", "{topic}");
        if topic == "/metrics" {
            assert_eq!(schema, "cpnav.PlanMetrics");
        } else {
            assert_eq!(schema, "foxglove.SceneUpdate", "{topic}");
        }
        let expected = if topic == "/map" { 1 } else { k + 1 };
        assert_eq!(*count, expected, "{topic}");
        // log times follow the steps: t * 0.5 s
        for (t, &time) in times.iter().enumerate() {
            assert_eq!(time, t as u64 * 500_000_000, "{topic} message {t}");
        }
    }
    let listed = summarize(&file).expect("summary");
    assert_eq!(listed.len(), 5);
    assert_eq!(listed[2].messages, k + 1);
}

#[test]
fn grid_plan_log_draws_no_disc_for_an_unbounded_level() {
    // 9 scores: the 0.8 quantile is finite (rank 8), the 0.95 one is not (rank 10 > 9).
    let scenario = GRID.replace(
        "confidence_levels = [0.9, 0.8]",
        "confidence_levels = [0.95, 0.8]",
    );
    let problem =
        parse_scenario(&scenario, "test.toml", ".", ConfidenceForm::FiniteSample).expect("valid");
    let report = plan(&problem, Planner::CpSipp)
        .expect("plans")
        .report
        .expect("a plan");
    let dir = tempfile::tempdir().expect("temp dir");
    let file = dir.path().join("plan.mcap");
    write_grid_plan(&problem, &report, Clock::seconds_per_step(0.5), &file).expect("written");
    let updates = messages(&file, "/obstacles");
    assert_eq!(updates.len(), report.steps.len());
    for u in &updates {
        let discs = u["entities"]
            .as_array()
            .expect("entities")
            .iter()
            .find(|e| e["id"] == "conformal-discs")
            .expect("the conformal discs' entity");
        // one obstacle, one finite level: one disc, of radius 0.3 + C(0.8) + robot radius
        assert_eq!(len(&discs["cylinders"]), 1, "{u}");
        let d = discs["cylinders"][0]["size"]["x"].as_f64().expect("a size");
        assert!(d.is_finite() && d > 2.0 * 0.3, "{d}");
    }
}

#[test]
fn closed_loop_log_has_tree_and_predictions_with_snapshots() {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../datasets/scenarios/acp-rrt-paper.toml");
    let scenario = load_scenario(&path).expect("scenario");
    let options = RunOptions {
        timings: false,
        snapshots: true,
        record_predictions: false,
    };
    let report = run_closed_loop(&scenario, PlannerKind::AcpRrt, 7, options).expect("runs");
    let steps = report.log.len();
    let dir = tempfile::tempdir().expect("temp dir");
    let file = dir.path().join("rrt.mcap");
    write_closed_loop(&scenario, &report, Clock::default(), &file).expect("written");
    let channels = read_back(&file);
    let topics: Vec<&str> = channels.keys().map(String::as_str).collect();
    assert_eq!(
        topics,
        [
            "/map",
            "/metrics",
            "/obstacles",
            "/path",
            "/predictions",
            "/robot",
            "/tree"
        ]
    );
    for (topic, (schema, _, _, count, times)) in &channels {
        let expected = if topic == "/map" { 1 } else { steps };
        assert_eq!(*count, expected, "{topic}");
        if topic != "/metrics" {
            assert_eq!(schema, "foxglove.SceneUpdate");
        }
        assert!(
            times.windows(2).all(|w| w[0] < w[1]),
            "{topic}: log times increase"
        );
    }
    // the metrics carry lambda once the gate has switched to ACP
    let bytes = std::fs::read(&file).expect("written");
    let lambdas = mcap::MessageStream::new(&bytes)
        .expect("valid")
        .filter_map(Result::ok)
        .filter(|m| m.channel.topic == "/metrics")
        .filter_map(|m| serde_json::from_slice::<serde_json::Value>(&m.data).ok())
        .filter(|v| v["lambda"].is_number())
        .count();
    assert!(lambdas > 0, "lambda is logged");
    // without snapshots: no tree and no predictions
    let plain = run_closed_loop(
        &scenario,
        PlannerKind::Rrt,
        7,
        RunOptions {
            timings: false,
            ..RunOptions::default()
        },
    )
    .expect("runs");
    let file = dir.path().join("plain.mcap");
    write_closed_loop(&scenario, &plain, Clock::default(), &file).expect("written");
    assert_eq!(read_back(&file).len(), 5);
}

/// The JSON messages of `topic`, in log order.
fn messages(path: &std::path::Path, topic: &str) -> Vec<serde_json::Value> {
    let bytes = std::fs::read(path).expect("written");
    mcap::MessageStream::new(&bytes)
        .expect("valid")
        .map(|m| m.expect("message"))
        .filter(|m| m.channel.topic == topic)
        .map(|m| serde_json::from_slice(&m.data).expect("JSON"))
        .collect()
}

/// Whether a logged number is `want` (`null` for `None`), to within what serde_json's float
/// parsing keeps (an ulp).
fn logged_as(v: &serde_json::Value, want: Option<f64>) -> bool {
    match (v.as_f64(), want) {
        (Some(x), Some(y)) => (x - y).abs() <= 1e-12 * y.abs().max(1.0),
        (None, None) => v.is_null(),
        _ => false,
    }
}

/// The length of a JSON array (0 for anything else).
fn len(v: &serde_json::Value) -> usize {
    v.as_array().map_or(0, Vec::len)
}

#[test]
fn crowd_run_log_has_a_message_per_step_and_the_log_s_metrics() {
    let spec = SceneSpec::of(Scene::Eth);
    let crowd = Crowd::load(spec).expect("ETH");
    let mut settings = CrowdSettings::new(
        CrowdPlanner::CpSipp,
        cpnav_conformal::Miscoverage::new(0.1).expect("a"),
        "cv",
    );
    settings.max_steps = Some(30);
    settings.record_predictions = true;
    let source = PredictionSource::Model {
        predictor: &ConstantVelocity,
        observe: 8,
    };
    let mut report = run_crowd(&crowd, 200, source, &settings).expect("runs");
    let steps = report.log.len();
    assert!(steps > WARMUP_STEPS, "the run plans: {steps} steps");
    let dir = tempfile::tempdir().expect("temp dir");
    let file = dir.path().join("crowd.mcap");
    write_crowd_run(&crowd, &report, Clock::default(), &file).expect("written");
    let channels = read_back(&file);
    let topics: Vec<&str> = channels.keys().map(String::as_str).collect();
    assert_eq!(
        topics,
        [
            "/map",
            "/metrics",
            "/path",
            "/pedestrians",
            "/predictions",
            "/robot"
        ]
    );
    for (topic, (schema, _, _, count, times)) in &channels {
        let expected = if topic == "/map" { 1 } else { steps };
        assert_eq!(*count, expected, "{topic}");
        let want = if topic == "/metrics" {
            "cpnav.CrowdMetrics"
        } else {
            "foxglove.SceneUpdate"
        };
        assert_eq!(schema, want, "{topic}");
        // step t is logged at t * 0.4 s
        if topic != "/map" {
            for (t, &time) in times.iter().enumerate() {
                assert_eq!(time, t as u64 * 400_000_000, "{topic} message {t}");
            }
        }
    }
    assert_eq!(summarize(&file).expect("summary").len(), 6);
    // the metrics are the log's, step by step
    let metrics = messages(&file, "/metrics");
    for (s, m) in report.log.iter().zip(&metrics) {
        assert_eq!(m["step"], s.step);
        assert_eq!(m["t"], s.t);
        assert_eq!(m["collision"], u8::from(s.collision));
        assert_eq!(m["infeasible"], json!(s.feasible.map(|f| u8::from(!f))));
        assert_eq!(
            m["guarantee"],
            s.guarantee.map_or("warm-up", |g| g.label()),
            "step {}",
            s.step
        );
        assert!(
            logged_as(
                &m["realized_miscoverage"],
                realized_until(&report.log, s.step)
            ),
            "step {}: {m}",
            s.step
        );
        let d = (s.pose.x - spec.goal[0]).hypot(s.pose.y - spec.goal[1]);
        assert!(
            logged_as(&m["distance_to_goal"], Some(d)),
            "step {}",
            s.step
        );
        if s.guarantee.is_none() {
            assert!(m["radius_h1"].is_null() && m["degraded"].is_null());
        } else {
            let used = s.used.first().copied().filter(|r| r.is_finite());
            assert!(logged_as(&m["radius_h1"], used), "step {}", s.step);
        }
    }
    assert!(
        metrics
            .iter()
            .any(|m| m["realized_miscoverage"].is_number()),
        "scores become known within the run"
    );
    // one pedestrian disc per pedestrian present at f_t; one forecast line per forecast,
    // conformal discs once the plan has radii
    let pedestrians = messages(&file, "/pedestrians");
    let predictions = messages(&file, "/predictions");
    for (i, s) in report.log.iter().enumerate() {
        let present = crowd.pedestrians(spec.frame_at(200, s.t)).len();
        assert_eq!(len(&pedestrians[i]["entities"][0]["cylinders"]), present);
        let forecasts = s.predictions.as_ref().map_or(0, Vec::len);
        let entity = &predictions[i]["entities"][0];
        assert_eq!(len(&entity["lines"]), forecasts, "step {}", s.step);
        if s.guarantee.is_none() {
            assert_eq!(len(&entity["cylinders"]), 0);
        } else if forecasts > 0 {
            assert!(len(&entity["cylinders"]) > 0, "step {}", s.step);
        }
    }
    let robot = messages(&file, "/robot");
    assert_eq!(len(&robot[0]["entities"][0]["arrows"]), 1);
    // without the forecasts: no /predictions
    for s in &mut report.log {
        s.predictions = None;
    }
    let plain = dir.path().join("plain.mcap");
    write_crowd_run(&crowd, &report, Clock::default(), &plain).expect("written");
    assert!(!read_back(&plain).contains_key("/predictions"));
    // an empty run is refused before a file is made
    report.log.clear();
    let empty = dir.path().join("empty.mcap");
    assert!(matches!(
        write_crowd_run(&crowd, &report, Clock::default(), &empty),
        Err(VizError::Empty(_))
    ));
    assert!(!empty.exists());
}

#[test]
fn a_channel_without_messages_and_two_channels_on_one_topic_read_back() {
    use cpnav_viz::mcap::McapLog;
    let dir = tempfile::tempdir().expect("temp dir");
    let file = dir.path().join("log.mcap");
    let mut log = McapLog::create(&file).expect("created");
    let schema = json!({"type": "object"});
    let first = log.channel("/a", "my.A", &schema).expect("channel");
    let _empty = log.channel("/empty", "my.E", &schema).expect("channel");
    let second = log.channel("/a", "my.B", &schema).expect("channel");
    let clock = Clock::seconds_per_step(1.0);
    log.write(first, clock.at(0), &json!({"k": 0}))
        .expect("written");
    log.write(second, clock.at(1), &json!({"k": 1}))
        .expect("written");
    log.write(first, clock.at(2), &json!({"k": 2}))
        .expect("written");
    log.finish().expect("finished");
    // before, channels were grouped by topic and had to carry a message: "the summary lists
    // 3 channels, 1 carry messages"
    let read = read_channels(&file).expect("a valid file");
    let rows: Vec<(&str, &str, usize)> = read
        .channels
        .iter()
        .map(|c| (c.topic.as_str(), c.schema.as_str(), c.log_times.len()))
        .collect();
    assert_eq!(
        rows,
        [("/a", "my.A", 2), ("/a", "my.B", 1), ("/empty", "my.E", 0)]
    );
    assert_eq!(read.channels[0].log_times, [0, 2_000_000_000]);
    let listed = summarize(&file).expect("summary");
    assert_eq!(listed.len(), 3);
    assert_eq!(listed[2].messages, 0);
}

/// A log of `n` messages on one channel, created at `path` and left open.
fn open_log(
    path: &std::path::Path,
    n: u64,
) -> cpnav_viz::mcap::McapLog<std::io::BufWriter<std::fs::File>> {
    let mut log = cpnav_viz::mcap::McapLog::create(path).unwrap();
    let ch = log
        .channel("/count", "count", &json!({"type": "object"}))
        .unwrap();
    for k in 0..n {
        log.write(ch, k * 1_000_000_000, &json!({ "k": k }))
            .unwrap();
    }
    log
}

#[test]
fn a_log_replaces_its_path_whole_and_only_when_finished() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("run.mcap");
    open_log(&path, 3).finish().unwrap();
    let count = |p: &std::path::Path| summarize(p).unwrap()[0].messages;
    assert_eq!(count(&path), 3);
    // two writers of one path (two runs at once): each finished log is whole, the last wins
    // (both truncated one file before: a valid log followed by the other's tail)
    let a = open_log(&path, 5);
    let b = open_log(&path, 7);
    assert_eq!(count(&path), 3, "an unfinished log does not touch the path");
    b.finish().unwrap();
    assert_eq!(count(&path), 7);
    a.finish().unwrap();
    assert_eq!(count(&path), 5);
    // a log dropped unfinished (a run that failed) leaves the earlier log and no temporary
    drop(open_log(&path, 9));
    assert_eq!(count(&path), 5);
    let names: Vec<String> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    assert_eq!(names, ["run.mcap"]);
    // through a symbolic link: the file it points to is replaced, the link stays
    let link = dir.path().join("link.mcap");
    std::os::unix::fs::symlink(&path, &link).unwrap();
    open_log(&link, 2).finish().unwrap();
    assert!(link.symlink_metadata().unwrap().file_type().is_symlink());
    assert_eq!(count(&path), 2);
}

#[test]
fn a_replaced_log_keeps_its_mode_a_dangling_link_gets_its_target_and_long_names_fit() {
    use std::os::unix::fs::PermissionsExt;
    let dir = tempfile::tempdir().unwrap();
    let count = |p: &std::path::Path| summarize(p).unwrap()[0].messages;
    // a private log stays private (`--mcap "$(mktemp)"` is a 0600 file)
    let private = dir.path().join("private.mcap");
    std::fs::write(&private, b"").unwrap();
    std::fs::set_permissions(&private, std::fs::Permissions::from_mode(0o600)).unwrap();
    open_log(&private, 2).finish().unwrap();
    let mode = std::fs::metadata(&private).unwrap().permissions().mode();
    assert_eq!(mode & 0o777, 0o600);
    // a link to a log not written yet: the log lands at the target, the link stays
    let link = dir.path().join("latest.mcap");
    std::os::unix::fs::symlink("runs-1.mcap", &link).unwrap();
    open_log(&link, 3).finish().unwrap();
    assert!(link.symlink_metadata().unwrap().file_type().is_symlink());
    assert_eq!(count(&dir.path().join("runs-1.mcap")), 3);
    // a loop of links is an error, and nothing is written
    let (a, b) = (dir.path().join("a.mcap"), dir.path().join("b.mcap"));
    std::os::unix::fs::symlink(&b, &a).unwrap();
    std::os::unix::fs::symlink(&a, &b).unwrap();
    assert!(cpnav_viz::mcap::McapLog::create(&a).is_err());
    // the temporary file's name does not grow with the log's: a 250-byte name works
    let long = dir.path().join(format!("{}.mcap", "l".repeat(245)));
    open_log(&long, 1).finish().unwrap();
    assert_eq!(count(&long), 1);
}
