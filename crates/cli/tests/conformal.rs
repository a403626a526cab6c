//! End-to-end tests of `cpnav quantiles` and `cpnav acp` (contract: `docs/interfaces.md`).

#[expect(
    dead_code,
    reason = "these tests use no bundled data: `workspace_root` and `dataset` are unused here"
)]
mod common;

use assert_cmd::Command;
use common::cpnav;
use serde_json::Value;
use std::io::Write;

fn file(contents: &str) -> tempfile::NamedTempFile {
    let mut f = tempfile::NamedTempFile::new().expect("temp file");
    f.write_all(contents.as_bytes()).expect("write");
    f
}

fn json(cmd: &mut Command) -> Value {
    let out = cmd.output().expect("runs");
    assert!(
        out.status.success(),
        "stderr: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).expect("exactly one JSON object on stdout")
}

fn fails_with_2(cmd: &mut Command, needle: &str) {
    let out = cmd.output().expect("runs");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "stderr: {stderr}");
    assert!(
        stderr.contains(needle),
        "stderr {stderr:?} lacks {needle:?}"
    );
    assert_eq!(
        stderr.trim().lines().count(),
        1,
        "one-line message: {stderr:?}"
    );
    assert!(out.stdout.is_empty());
}

#[test]
fn quantiles_json_matches_the_contract() {
    // 9 samples; a = 0.2 -> rank ceil(10 * 0.8) = 8; a = 0.05 -> rank 10 > 9 -> null
    let mut text = String::from("# calibration scores\nh1,h2\n");
    for j in 1..=9 {
        text.push_str(&format!("{},{}\n", j as f64 / 10.0, j as f64));
    }
    let f = file(&text);
    let v = json(cpnav().args(["quantiles", "--scores"]).arg(f.path()).args([
        "--miscoverage",
        "0.2",
        "--json",
    ]));
    assert_eq!(v["n"], 9);
    assert_eq!(v["rank"], 8);
    assert_eq!(v["miscoverage"], 0.2);
    assert_eq!(v["quantiles"], serde_json::json!([0.8, 8.0]));
    let v = json(cpnav().args(["quantiles", "--scores"]).arg(f.path()).args([
        "--miscoverage",
        "0.05",
        "--json",
    ]));
    assert_eq!(v["rank"], 10);
    assert_eq!(v["quantiles"], serde_json::json!([null, null]));
}

#[test]
fn quantiles_rank_is_exact_from_the_decimal_text() {
    // n = 999, a = 0.059: exact rank 941 where the float formula gives 942
    let mut text = String::from("h1\n");
    for j in 1..=999 {
        text.push_str(&format!("{j}\n"));
    }
    let f = file(&text);
    let v = json(cpnav().args(["quantiles", "--scores"]).arg(f.path()).args([
        "--miscoverage",
        "0.059",
        "--json",
    ]));
    assert_eq!(v["rank"], 941);
    assert_eq!(v["quantiles"][0], 941.0);
}

#[test]
fn quantiles_bad_input_exits_2_naming_the_fault() {
    let f = file("h1,h2\n0.1,0.2\n0.3,NaN\n");
    fails_with_2(
        cpnav()
            .args(["quantiles", "--scores"])
            .arg(f.path())
            .args(["--miscoverage", "0.1"]),
        "line 3, column 2",
    );
    let f = file("h1\n0.1\n");
    for bad in ["0", "1", "1.5", "-0.1", "abc"] {
        fails_with_2(
            cpnav()
                .args(["quantiles", "--scores"])
                .arg(f.path())
                .args(["--miscoverage", bad]),
            "--miscoverage",
        );
    }
    fails_with_2(
        cpnav().args([
            "quantiles",
            "--scores",
            "/nonexistent/s.csv",
            "--miscoverage",
            "0.1",
        ]),
        "/nonexistent/s.csv",
    );
    fails_with_2(
        cpnav().args(["quantiles", "--miscoverage", "0.1"]),
        "--scores",
    );
}

#[test]
fn acp_follows_the_update_rule() {
    let f = file("score,base\n2.0,1.0\n0.5,1.0\n0.5,1.0\n");
    let v = json(cpnav().args(["acp", "--stream"]).arg(f.path()).args([
        "--miscoverage",
        "0.1",
        "--step-size",
        "0.5",
        "--json",
    ]));
    assert_eq!(v["steps"], 3);
    assert_eq!(v["errors"], serde_json::json!([1, 0, 0]));
    let l2 = (0.5f64 * 0.9).exp();
    let l3 = l2 * (0.5f64 * -0.1).exp();
    let lambda: Vec<f64> = v["lambda"]
        .as_array()
        .expect("array")
        .iter()
        .map(|x| x.as_f64().expect("num"))
        .collect();
    assert_eq!(lambda[0], 1.0);
    assert!(
        (lambda[1] - l2).abs() < 1e-12 && (lambda[2] - l3).abs() < 1e-12,
        "{lambda:?}"
    );
    assert!((v["miscoverage_realized"].as_f64().expect("num") - 1.0 / 3.0).abs() < 1e-12);
}

#[test]
fn acp_bad_input_exits_2() {
    let f = file("score,base\n1,1\n");
    fails_with_2(
        cpnav().args(["acp", "--stream"]).arg(f.path()).args([
            "--miscoverage",
            "0.1",
            "--step-size",
            "0",
        ]),
        "step-size",
    );
    fails_with_2(
        cpnav().args(["acp", "--stream"]).arg(f.path()).args([
            "--miscoverage",
            "0.1",
            "--step-size",
            "0.1",
            "--lambda0",
            "1000",
        ]),
        "lambda0",
    );
    let g = file("score,other\n1,1\n");
    fails_with_2(
        cpnav().args(["acp", "--stream"]).arg(g.path()).args([
            "--miscoverage",
            "0.1",
            "--step-size",
            "0.1",
        ]),
        "base",
    );
    let h = file("score,base\n1,inf\n");
    fails_with_2(
        cpnav().args(["acp", "--stream"]).arg(h.path()).args([
            "--miscoverage",
            "0.1",
            "--step-size",
            "0.1",
        ]),
        "line 2, column 2",
    );
}

#[test]
fn every_command_has_help() {
    for cmd in [
        vec!["--help"],
        vec!["quantiles", "--help"],
        vec!["acp", "--help"],
    ] {
        let out = cpnav().args(&cmd).output().expect("runs");
        assert!(out.status.success());
        assert!(String::from_utf8_lossy(&out.stdout).contains("Usage"));
    }
}

#[test]
fn a_scores_file_over_the_line_cap_with_lone_cr_line_ends_is_many_lines() {
    // 2 MB of short records ended by a lone \r (old Mac line ends): the csv crate reads them
    // as records, and the line-length cap counted them as one line of 2 MB and refused it
    let rows: Vec<String> = (0..200_000)
        .map(|j| format!("{:.6}", (j % 997) as f64 / 997.0))
        .collect();
    let quantile = |end: &str| {
        let text = format!("h1{end}{}{end}", rows.join(end));
        let f = file(&text);
        json(
            cpnav()
                .args(["quantiles", "--miscoverage", "0.1", "--json", "--scores"])
                .arg(f.path()),
        )
    };
    let cr = quantile("\r");
    assert_eq!(cr, quantile("\n"));
    assert_eq!(cr["n"], 200_000, "{cr}");
}
