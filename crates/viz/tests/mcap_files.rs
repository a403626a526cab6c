//! MCAP files written by cpnav-viz, read back with the `mcap` crate: channels, schemas,
//! message counts and log times.

use cpnav_conformal::ConfidenceForm;
use cpnav_discrete::{Planner, parse_scenario, plan};
use cpnav_sampling::{PlannerKind, RunOptions, load_scenario, run_closed_loop};
use cpnav_viz::mcap::{Clock, summarize, write_closed_loop, write_grid_plan};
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
    let bytes = std::fs::read(path).expect("written");
    let summary = mcap::Summary::read(&bytes)
        .expect("valid")
        .expect("has a summary");
    let stats = summary.stats.expect("statistics");
    let mut out = Channels::new();
    for m in mcap::MessageStream::new(&bytes).expect("valid") {
        let m = m.expect("message");
        let v: serde_json::Value = serde_json::from_slice(&m.data).expect("JSON message");
        assert!(v.is_object());
        let schema = m
            .channel
            .schema
            .as_ref()
            .expect("every channel has a schema");
        let e = out.entry(m.channel.topic.clone()).or_insert_with(|| {
            (
                schema.name.clone(),
                schema.encoding.clone(),
                m.channel.message_encoding.clone(),
                0,
                Vec::new(),
            )
        });
        e.3 += 1;
        e.4.push(m.log_time);
    }
    let total: usize = out.values().map(|c| c.3).sum();
    assert_eq!(stats.message_count, total as u64);
    assert_eq!(summary.channels.len(), out.len());
    out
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
