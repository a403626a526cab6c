//! Regression tests of the hardening issue for the pedestrian-data layer, each named after
//! the case it pins down.

use cpnav_predict::{
    ConstantVelocity, FrameSelection, MAX_STEPS, PredictError, PredictionSource, SampleSpec,
    Tracks, TrajNet, calibration_scores,
};

fn toy() -> Tracks {
    let text: String = (0..30)
        .map(|k| format!("{} 1 {} 0\n", 10 * k, 0.4 * k as f64))
        .collect();
    Tracks::from_reader(text.as_bytes(), "toy").unwrap()
}

#[test]
fn overflowing_observe_names_the_parameter_not_0_observed_positions() {
    let source = PredictionSource::Model {
        predictor: &ConstantVelocity,
        observe: usize::MAX,
    };
    let e = calibration_scores(&toy(), source, 12, 10, FrameSelection::default()).unwrap_err();
    assert!(
        matches!(
            e,
            PredictError::Parameter {
                name: "observe",
                ..
            }
        ),
        "{e}"
    );
    let msg = e.to_string();
    assert!(
        msg.contains("18446744073709551615") && !msg.contains("0 observed"),
        "{msg}"
    );
    // the history itself never wraps around
    assert_eq!(toy().history(1, 100, usize::MAX, 10), None);
}

#[test]
fn library_errors_name_library_parameters_not_cli_flags() {
    let source = PredictionSource::Model {
        predictor: &ConstantVelocity,
        observe: 8,
    };
    let cases = [
        (
            12,
            FrameSelection {
                stride: 0,
                ..FrameSelection::default()
            },
            "selection.stride",
        ),
        (0, FrameSelection::default(), "horizon"),
        (MAX_STEPS + 1, FrameSelection::default(), "horizon"),
        (
            12,
            FrameSelection {
                start: Some(50),
                end: Some(10),
                stride: 1,
            },
            "selection.start",
        ),
    ];
    for (horizon, selection, name) in cases {
        let e = calibration_scores(&toy(), source, horizon, 10, selection).unwrap_err();
        let msg = e.to_string();
        assert!(
            matches!(e, PredictError::Parameter { name: n, .. } if n == name),
            "{msg}"
        );
        assert!(
            !msg.contains("--"),
            "a library message names no CLI flag: {msg}"
        );
    }
    let spec = SampleSpec {
        frame_step: 0,
        ..SampleSpec::default()
    };
    assert!(matches!(
        spec.validate(),
        Err(PredictError::Parameter {
            name: "frame_step",
            ..
        })
    ));
}

#[test]
fn dev_zero_tracks_and_ndjson_are_one_endless_line() {
    let zero = std::io::Read::take(std::io::repeat(0), 8 << 20);
    let e = Tracks::from_reader(zero, "/dev/zero").unwrap_err();
    assert!(e.is_input(), "{e}");
    assert!(e.to_string().contains("line 1 is longer than"), "{e}");
    let zero = std::io::Read::take(std::io::repeat(b'{'), 8 << 20);
    let e = TrajNet::from_reader(zero, "z.ndjson").unwrap_err();
    assert!(
        e.to_string().contains("z.ndjson: line 1 is longer than"),
        "{e}"
    );
}
