//! End-to-end tests of `cpnav calibrate`, `cpnav coverage` and `cpnav predict-eval` on the
//! real ETH/UCY data in `datasets/`.

mod common;

use common::{cpnav, dataset as data};
use std::collections::HashMap;
use std::path::Path;

fn json_of(out: &[u8]) -> serde_json::Value {
    let text = std::str::from_utf8(out).expect("utf-8");
    assert_eq!(
        text.trim().lines().count(),
        1,
        "exactly one JSON line: {text}"
    );
    serde_json::from_str(text).expect("JSON")
}

fn read_scores(path: &Path) -> Vec<Vec<f64>> {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines();
    let header = lines.next().unwrap();
    assert_eq!(
        header,
        (1..=12)
            .map(|h| format!("h{h}"))
            .collect::<Vec<_>>()
            .join(",")
    );
    lines
        .map(|l| l.split(',').map(|x| x.parse().unwrap()).collect())
        .collect()
}

/// Independent oracle: R_f(h) of constant velocity straight from the file text.
fn cv_oracle(tracks: &Path, start: i64, end: i64) -> Vec<(i64, Vec<f64>)> {
    oracle(tracks, start, end, |obs, h| {
        let (x1, y1) = obs[7];
        let (x0, y0) = obs[6];
        (x1 + h * (x1 - x0), y1 + h * (y1 - y0))
    })
}

/// Independent oracle of the least-squares line: closed-form simple regression of x and y on
/// t = 0..7, extrapolated to t = 7 + h.
fn linear_oracle(tracks: &Path, start: i64, end: i64) -> Vec<(i64, Vec<f64>)> {
    oracle(tracks, start, end, |obs, h| {
        let tm = 3.5;
        let stt: f64 = (0..8).map(|t| (t as f64 - tm).powi(2)).sum();
        let fit = |c: fn(&(f64, f64)) -> f64| {
            let m = obs.iter().map(c).sum::<f64>() / 8.0;
            let b = obs
                .iter()
                .enumerate()
                .map(|(t, p)| (t as f64 - tm) * (c(p) - m))
                .sum::<f64>()
                / stt;
            m + b * (7.0 + h - tm)
        };
        (fit(|p| p.0), fit(|p| p.1))
    })
}

/// R_f(h) = max over the frame's pedestrians with 8 observed and 12 future positions of the
/// error of `predict(observed oldest first, h)`.
fn oracle(
    tracks: &Path,
    start: i64,
    end: i64,
    predict: impl Fn(&[(f64, f64)], f64) -> (f64, f64),
) -> Vec<(i64, Vec<f64>)> {
    let mut pos: HashMap<(i64, i64), (f64, f64)> = HashMap::new();
    let mut frames: Vec<i64> = Vec::new();
    for line in std::fs::read_to_string(tracks).unwrap().lines() {
        let v: Vec<f64> = line
            .split_whitespace()
            .map(|x| x.parse().unwrap())
            .collect();
        let (f, p) = (v[0] as i64, v[1] as i64);
        pos.insert((p, f), (v[2], v[3]));
        frames.push(f);
    }
    frames.sort();
    frames.dedup();
    let mut out = Vec::new();
    for &f in frames.iter().filter(|&&f| f >= start && f <= end) {
        let mut row = vec![f64::NEG_INFINITY; 12];
        let mut any = false;
        for (&(p, g), _) in pos.iter().filter(|(k, _)| k.1 == f) {
            let _ = g;
            let ok = (0..8).all(|k| pos.contains_key(&(p, f - 10 * k)))
                && (1..=12).all(|h| pos.contains_key(&(p, f + 10 * h)));
            if !ok {
                continue;
            }
            any = true;
            let obs: Vec<(f64, f64)> = (0..8).rev().map(|k| pos[&(p, f - 10 * k)]).collect();
            for h in 1..=12 {
                let (tx, ty) = pos[&(p, f + 10 * h)];
                let (px, py) = predict(&obs, h as f64);
                let e = ((px - tx).powi(2) + (py - ty).powi(2)).sqrt();
                row[h as usize - 1] = row[h as usize - 1].max(e);
            }
        }
        if any {
            out.push((f, row));
        }
    }
    out
}

#[test]
fn calibrate_cv_matches_an_independent_oracle() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("s.csv");
    let tracks = data("eth-ucy/biwi_hotel.txt");
    let a = cpnav()
        .args([
            "calibrate",
            "--predictor",
            "cv",
            "--frame-start",
            "1000",
            "--frame-end",
            "3000",
            "--json",
        ])
        .arg("--tracks")
        .arg(&tracks)
        .arg("--out")
        .arg(&out)
        .assert()
        .success();
    let j = json_of(&a.get_output().stdout);
    let oracle = cv_oracle(&tracks, 1000, 3000);
    let rows = read_scores(&out);
    assert_eq!(j["samples"], oracle.len());
    assert_eq!(j["horizon"], 12);
    assert_eq!(j["frames"][0], oracle[0].0);
    assert_eq!(j["frames"][1], oracle[oracle.len() - 1].0);
    assert_eq!(rows.len(), oracle.len());
    for (r, (_, o)) in rows.iter().zip(&oracle) {
        for (a, b) in r.iter().zip(o) {
            assert!((a - b).abs() < 1e-9, "{r:?} vs {o:?}");
        }
    }
    // every other qualifying frame
    let out2 = dir.path().join("s2.csv");
    let a = cpnav()
        .args([
            "calibrate",
            "--predictor",
            "cv",
            "--frame-start",
            "1000",
            "--frame-end",
            "3000",
        ])
        .args(["--frame-stride", "2", "--json"])
        .arg("--tracks")
        .arg(&tracks)
        .arg("--out")
        .arg(&out2)
        .assert()
        .success();
    let j = json_of(&a.get_output().stdout);
    assert_eq!(j["samples"], oracle.len().div_ceil(2));
    assert_eq!(read_scores(&out2)[1], rows[2]);
}

#[test]
fn calibrate_linear_matches_an_independent_oracle() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("s.csv");
    let tracks = data("eth-ucy/biwi_hotel.txt");
    let a = cpnav()
        .args([
            "calibrate",
            "--predictor",
            "linear",
            "--frame-start",
            "1000",
        ])
        .args(["--frame-end", "3000", "--json"])
        .arg("--tracks")
        .arg(&tracks)
        .arg("--out")
        .arg(&out)
        .assert()
        .success();
    let j = json_of(&a.get_output().stdout);
    let oracle = linear_oracle(&tracks, 1000, 3000);
    let rows = read_scores(&out);
    assert_eq!(j["samples"], oracle.len());
    assert_eq!(rows.len(), oracle.len());
    for (r, (_, o)) in rows.iter().zip(&oracle) {
        for (a, b) in r.iter().zip(o) {
            assert!((a - b).abs() < 1e-9, "{r:?} vs {o:?}");
        }
    }
}

#[test]
fn calibrate_lstm_uses_the_held_out_scenes_model_and_its_values() {
    use cpnav_predict::lstm::LstmPredictor;
    use cpnav_predict::{FrameSelection, PredictionSource, Scene, Tracks, calibration_scores};
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("s.csv");
    let tracks = data("eth-ucy/biwi_eth.txt");
    let a = cpnav()
        .args(["calibrate", "--predictor", "lstm", "--json"])
        .arg("--tracks")
        .arg(&tracks)
        .arg("--out")
        .arg(&out)
        .assert()
        .success();
    let j = json_of(&a.get_output().stdout);
    let rows = read_scores(&out);
    // the model trained without ETH, on every qualifying frame of ETH
    let model = LstmPredictor::shipped(Scene::Eth);
    let source = PredictionSource::Model {
        predictor: &model,
        observe: 8,
    };
    let t = Tracks::read(&tracks).unwrap();
    let lib = calibration_scores(&t, source, 12, 10, FrameSelection::default()).unwrap();
    assert_eq!(j["samples"], lib.rows.len());
    assert_eq!(rows.len(), 253);
    for (r, l) in rows.iter().zip(&lib.rows) {
        for (a, b) in r.iter().zip(l) {
            assert!((a - b).abs() < 1e-9, "{r:?} vs {l:?}");
        }
    }
    // pinned values of the shipped model (first sample, horizons 1 and 12)
    assert!((rows[0][0] - PINNED.0).abs() < 1e-4, "{}", rows[0][0]);
    assert!((rows[0][11] - PINNED.1).abs() < 1e-4, "{}", rows[0][11]);
}

#[test]
fn predictions_for_another_scene_are_warned_about_on_stderr() {
    // ETH's Trajectron++ file on HOTEL's tracks: the frame ids overlap, the pedestrians do
    // not (3% of HOTEL's positions in its frames have a prediction)
    let dir = tempfile::tempdir().unwrap();
    let out = cpnav()
        .arg("calibrate")
        .arg("--tracks")
        .arg(data("eth-ucy/biwi_hotel.txt"))
        .arg("--predictions")
        .arg(data("trajectron/biwi_eth.csv"))
        .arg("--out")
        .arg(dir.path().join("s.csv"))
        .arg("--json")
        .output()
        .unwrap();
    assert!(out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(err.trim_end().lines().count(), 1, "{err}");
    assert!(
        err.contains("warning") && err.contains("another scene") && err.contains("biwi_eth.csv"),
        "{err}"
    );
    // stdout is still the one JSON object
    json_of(&out.stdout);
}

#[test]
fn an_observe_the_lstm_was_not_trained_on_is_warned_about_once() {
    let dir = tempfile::tempdir().unwrap();
    let run = |predictor: &str, observe: &str| {
        cpnav()
            .arg("calibrate")
            .arg("--tracks")
            .arg(data("eth-ucy/biwi_hotel.txt"))
            .args([
                "--predictor",
                predictor,
                "--observe",
                observe,
                "--json",
                "--out",
            ])
            .arg(dir.path().join("s.csv"))
            .output()
            .unwrap()
    };
    let out = run("lstm", "3");
    assert!(out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(err.trim_end().lines().count(), 1, "{err}");
    assert!(
        err.starts_with(
            "cpnav: warning: --observe 3: the model lstm was trained on 8 observed positions"
        ),
        "{err}"
    );
    json_of(&out.stdout);
    // at the trained length, and for a predictor trained on nothing, no warning
    for (predictor, observe) in [("lstm", "8"), ("cv", "3")] {
        let out = run(predictor, observe);
        assert!(
            out.status.success() && out.stderr.is_empty(),
            "{predictor} {observe}"
        );
    }
}

/// `cpnav calibrate --predictor lstm` on biwi_eth.txt: the first row's h1 and h12.
const PINNED: (f64, f64) = (0.074294, 1.647809);

#[test]
fn calibrate_and_coverage_on_disjoint_frames_of_eth_with_trajectron() {
    let dir = tempfile::tempdir().unwrap();
    let (cal, test) = (dir.path().join("cal.csv"), dir.path().join("test.csv"));
    let tracks = data("eth-ucy/biwi_eth.txt");
    let preds = data("trajectron/biwi_eth.csv");
    let run = |extra: &[&str], out: &Path| {
        let a = cpnav()
            .arg("calibrate")
            .arg("--tracks")
            .arg(&tracks)
            .arg("--predictions")
            .arg(&preds)
            .args(["--frame-stride", "2", "--json"])
            .args(extra)
            .arg("--out")
            .arg(out)
            .assert()
            .success();
        json_of(&a.get_output().stdout)
    };
    let jc = run(&[], &cal);
    // the file is ETH's: no warning
    let quiet = cpnav()
        .arg("calibrate")
        .arg("--tracks")
        .arg(&tracks)
        .arg("--predictions")
        .arg(&preds)
        .arg("--out")
        .arg(dir.path().join("all.csv"))
        .output()
        .unwrap();
    assert!(quiet.status.success());
    assert!(
        quiet.stderr.is_empty(),
        "{}",
        String::from_utf8_lossy(&quiet.stderr)
    );
    // one past the first qualifying frame: the odd-numbered qualifying frames
    let first = jc["frames"][0].as_i64().unwrap();
    let jt = run(&["--frame-start", &(first + 1).to_string()], &test);
    let n = jc["samples"].as_u64().unwrap();
    assert!(n > 200, "{jc}");
    assert!(jt["frames"][0].as_i64().unwrap() > first);
    for a in ["0.1", "0.2"] {
        let out = cpnav()
            .args(["coverage", "--miscoverage", a, "--json"])
            .arg("--calibration")
            .arg(&cal)
            .arg("--test")
            .arg(&test)
            .assert()
            .success();
        let j = json_of(&out.get_output().stdout);
        assert_eq!(j["n_calibration"], n);
        let cov: Vec<f64> = j["coverage"]
            .as_array()
            .unwrap()
            .iter()
            .map(|x| x.as_f64().unwrap())
            .collect();
        assert_eq!(cov.len(), 12);
        assert_eq!(j["quantiles"].as_array().unwrap().len(), 12);
        let target = 1.0 - a.parse::<f64>().unwrap();
        let mean = cov.iter().sum::<f64>() / 12.0;
        // interleaved frames of one scene are close to exchangeable: coverage near 1 - a
        assert!((mean - target).abs() < 0.05, "a = {a}: {cov:?}");
        assert!(
            cov.iter().all(|c| (c - target).abs() < 0.1),
            "a = {a}: {cov:?}"
        );
    }
}

#[test]
fn predict_eval_reports_ade_fde() {
    let tracks = data("eth-ucy/biwi_eth.txt");
    let mut res = HashMap::new();
    for p in ["cv", "linear", "lstm"] {
        let a = cpnav()
            .args(["predict-eval", "--predictor", p, "--json"])
            .arg("--tracks")
            .arg(&tracks)
            .assert()
            .success();
        let j = json_of(&a.get_output().stdout);
        let (ade, fde) = (j["ade"].as_f64().unwrap(), j["fde"].as_f64().unwrap());
        assert!(ade > 0.1 && ade < fde && fde < 5.0, "{p}: {j}");
        assert_eq!(j["per_horizon"].as_array().unwrap().len(), 12);
        res.insert(p, ade);
    }
    // the shipped ETH model (trained without ETH) is no worse than a straight-line guess
    assert!(res["lstm"] < 1.1 * res["cv"], "{res:?}");
}

fn fails_with(args: &[&str], needle: &str) {
    let a = cpnav().args(args).assert().code(2);
    let err = String::from_utf8_lossy(&a.get_output().stderr).to_string();
    assert!(err.contains(needle), "{args:?}: {err}");
    assert!(a.get_output().stdout.is_empty());
}

#[test]
fn bad_input_exits_2_naming_the_fault() {
    let dir = tempfile::tempdir().unwrap();
    let bad = dir.path().join("bad.txt");
    std::fs::write(&bad, "10 1 0 0\n20 1 0.5\n").unwrap();
    let bad = bad.to_str().unwrap();
    let out = dir.path().join("o.csv");
    let out = out.to_str().unwrap();
    let eth = data("eth-ucy/biwi_eth.txt");
    let eth = eth.to_str().unwrap();
    fails_with(
        &[
            "calibrate",
            "--tracks",
            bad,
            "--predictor",
            "cv",
            "--out",
            out,
        ],
        "line 2",
    );
    fails_with(
        &[
            "calibrate",
            "--tracks",
            eth,
            "--predictor",
            "kalman",
            "--out",
            out,
        ],
        "--predictor",
    );
    fails_with(&["calibrate", "--tracks", eth, "--out", out], "--predictor");
    fails_with(
        &[
            "calibrate",
            "--tracks",
            "/nonexistent.txt",
            "--predictor",
            "cv",
            "--out",
            out,
        ],
        "nonexistent",
    );
    fails_with(
        &[
            "calibrate",
            "--tracks",
            eth,
            "--predictor",
            "cv",
            "--frame-start",
            "99999999",
            "--out",
            out,
        ],
        "no frame",
    );
    fails_with(
        &[
            "calibrate",
            "--tracks",
            eth,
            "--predictor",
            "cv",
            "--frame-stride",
            "0",
            "--out",
            out,
        ],
        "stride",
    );
    let extra = data("eth-ucy/uni_examples.txt");
    fails_with(
        &[
            "calibrate",
            "--tracks",
            extra.to_str().unwrap(),
            "--predictor",
            "lstm",
            "--out",
            out,
        ],
        "lstm",
    );
    let badp = dir.path().join("p.csv");
    std::fs::write(&badp, "frame,ped,horizon,x,y\n10,1,1,0,0\n10,1,2,NaN,0\n").unwrap();
    fails_with(
        &[
            "calibrate",
            "--tracks",
            eth,
            "--predictions",
            badp.to_str().unwrap(),
            "--out",
            out,
        ],
        "line 3",
    );
    let s1 = dir.path().join("s1.csv");
    std::fs::write(&s1, "h1,h2\n0.1,0.2\n").unwrap();
    let s2 = dir.path().join("s2.csv");
    std::fs::write(&s2, "h1\n0.1\n").unwrap();
    let (s1, s2) = (s1.to_str().unwrap(), s2.to_str().unwrap());
    fails_with(
        &[
            "coverage",
            "--calibration",
            s1,
            "--test",
            s2,
            "--miscoverage",
            "0.1",
        ],
        "horizons",
    );
    fails_with(
        &[
            "coverage",
            "--calibration",
            s1,
            "--test",
            s1,
            "--miscoverage",
            "1.5",
        ],
        "--miscoverage",
    );
    fails_with(
        &[
            "predict-eval",
            "--tracks",
            eth,
            "--predictor",
            "lstm:/nonexistent.safetensors",
        ],
        "nonexistent",
    );
}

#[test]
fn calibrate_never_writes_over_one_of_its_inputs() {
    let dir = tempfile::tempdir().unwrap();
    let tracks = dir.path().join("tracks.txt");
    std::fs::copy(data("eth-ucy/biwi_eth.txt"), &tracks).unwrap();
    let model = dir.path().join("model.safetensors");
    std::fs::copy(
        common::workspace_root().join("crates/predict/models/lstm-eth.safetensors"),
        &model,
    )
    .unwrap();
    let predictions = dir.path().join("predictions.csv");
    std::fs::write(&predictions, "frame,ped,horizon,x,y\n").unwrap();
    // another name of the tracks file: a hard link (a path comparison missed it) and a
    // symbolic link
    let hard = dir.path().join("hard.csv");
    std::fs::hard_link(&tracks, &hard).unwrap();
    let soft = dir.path().join("soft.csv");
    std::os::unix::fs::symlink(&tracks, &soft).unwrap();
    let before = |p: &Path| std::fs::read(p).unwrap();
    let (tracks_bytes, model_bytes) = (before(&tracks), before(&model));
    let s = |p: &Path| p.to_str().unwrap().to_string();
    let model_name = format!("lstm:{}", s(&model));
    for (predictor, out) in [
        (["--predictor", "cv"], &tracks),
        (["--predictor", "cv"], &hard),
        (["--predictor", "cv"], &soft),
        // the model of lstm:MODEL was overwritten by the scores
        (["--predictor", model_name.as_str()], &model),
    ] {
        let mut args = vec!["calibrate".to_string(), "--tracks".into(), s(&tracks)];
        args.extend(predictor.iter().map(|a| a.to_string()));
        args.extend(["--out".to_string(), s(out)]);
        let args: Vec<&str> = args.iter().map(String::as_str).collect();
        fails_with(&args, "is an input file");
    }
    fails_with(
        &[
            "calibrate",
            "--tracks",
            &s(&tracks),
            "--predictions",
            &s(&predictions),
            "--out",
            &s(&predictions),
        ],
        "is an input file",
    );
    assert_eq!(before(&tracks), tracks_bytes);
    assert_eq!(before(&model), model_bytes);
}

#[test]
fn positions_too_far_apart_for_a_finite_error_are_named_by_frame_and_horizon() {
    let dir = tempfile::tempdir().unwrap();
    // one pedestrian jumps from +1e308 to -1e308 m: the constant-velocity forecast and the
    // truth are too far apart for their distance to be finite
    let tracks = dir.path().join("jump.txt");
    let rows: String = (0..20)
        .map(|i| {
            let x = if i < 8 { 1e308 } else { -1e308 };
            format!("{} 1 {x:e} 0\n", i * 10)
        })
        .collect();
    std::fs::write(&tracks, rows).unwrap();
    let tracks = tracks.to_str().unwrap();
    let out = dir.path().join("o.csv");
    // it said "score at sample 0, horizon 0 is inf", a horizon that does not exist
    fails_with(
        &[
            "calibrate",
            "--tracks",
            tracks,
            "--predictor",
            "cv",
            "--out",
            out.to_str().unwrap(),
        ],
        "frame 70, horizon 1: a prediction error is inf",
    );
    assert!(!out.exists());
    // predict-eval printed "ADE inf" and exited 0
    fails_with(
        &["predict-eval", "--tracks", tracks, "--predictor", "cv"],
        "horizon 1: the displacement error is inf",
    );
}
