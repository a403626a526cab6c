//! `cpnav demo --quick` end to end: the summary names the three stages, every file it lists
//! exists, and the MCAP logs read back with the `mcap` crate with the documented channels.

#[expect(
    dead_code,
    reason = "the demo finds the datasets itself; only the binary is needed"
)]
mod common;

use common::cpnav;
use std::path::PathBuf;

/// Topics of an MCAP file as read back, with their message counts.
fn topics(path: &std::path::Path) -> Vec<(String, usize)> {
    let bytes = std::fs::read(path).expect("written");
    let mut out: std::collections::BTreeMap<String, usize> = Default::default();
    for m in mcap::MessageStream::new(&bytes).expect("a valid MCAP file") {
        let m = m.expect("a message");
        *out.entry(m.channel.topic.clone()).or_default() += 1;
    }
    out.into_iter().collect()
}

#[test]
fn quick_demo_writes_figures_and_logs_and_lists_them() {
    let dir = tempfile::tempdir().expect("tmp");
    let out_dir = dir.path().join("demo");
    let out = cpnav()
        .args(["demo", "--quick", "--out"])
        .arg(&out_dir)
        .output()
        .expect("run");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    let text = String::from_utf8(out.stdout).expect("utf8");
    for stage in [
        "calibration:",
        "cp-sipp on room-32-32-4: arrival",
        "acp-rrt:",
        "rrt:",
    ] {
        assert!(text.contains(stage), "summary lacks {stage:?}:\n{text}");
    }
    // progress goes to stderr, not stdout
    assert!(
        stderr.contains("calibrating") && stderr.contains("done"),
        "{stderr}"
    );
    let listed: Vec<PathBuf> = text
        .lines()
        .skip_while(|l| !l.starts_with("wrote"))
        .skip(1)
        .map(|l| PathBuf::from(l.trim()))
        .collect();
    let names: Vec<String> = listed
        .iter()
        .map(|p| {
            p.file_name()
                .expect("a file")
                .to_string_lossy()
                .into_owned()
        })
        .collect();
    assert_eq!(
        names,
        [
            "eth-lstm-quantiles.png",
            "cp-sipp-frames.png",
            "cp-sipp.mcap",
            "acp-rrt-frames.png",
            "acp-rrt-confidence.png",
            "acp-rrt.mcap"
        ]
    );
    for p in &listed {
        let len = std::fs::metadata(p).expect("listed file exists").len();
        assert!(len > 1000, "{}: {len} bytes", p.display());
        if p.extension().is_some_and(|e| e == "png") {
            let head = std::fs::read(p).expect("read");
            assert_eq!(&head[1..4], b"PNG", "{}", p.display());
        }
    }
    let plan = topics(&listed[2]);
    let names: Vec<&str> = plan.iter().map(|(t, _)| t.as_str()).collect();
    assert_eq!(names, ["/map", "/metrics", "/obstacles", "/path", "/robot"]);
    let rrt = topics(&listed[5]);
    let names: Vec<&str> = rrt.iter().map(|(t, _)| t.as_str()).collect();
    assert_eq!(
        names,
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
    // one message per executed step (at most the quick run's 40) on every per-step channel
    let steps = rrt[1].1;
    assert!((1..=40).contains(&steps), "{steps} steps");
    assert!(
        rrt.iter()
            .all(|(t, n)| *n == if t == "/map" { 1 } else { steps })
    );
}

#[test]
fn demo_out_that_is_a_file_exits_2() {
    let dir = tempfile::tempdir().expect("tmp");
    let file = dir.path().join("a-file");
    std::fs::write(&file, "x").expect("write");
    let out = cpnav()
        .args(["demo", "--quick", "--out"])
        .arg(&file)
        .output()
        .expect("run");
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("--out") && err.contains("not a folder"),
        "{err}"
    );
}
