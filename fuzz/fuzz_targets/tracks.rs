//! ETH/UCY tracks: never a panic; parsed tracks give samples and calibration scores without
//! panicking either.
#![no_main]
use cpnav_predict::{
    ConstantVelocity, FrameSelection, PredictionSource, SampleSpec, Tracks, calibration_scores,
    samples,
};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if let Ok(t) = Tracks::from_reader(data, "fuzz.txt") {
        let spec = SampleSpec {
            observe: 2,
            horizon: 2,
            frame_step: 10,
        };
        let _ = samples(&t, spec);
        let source = PredictionSource::Model {
            predictor: &ConstantVelocity,
            observe: 2,
        };
        if let Ok(cal) = calibration_scores(&t, source, 2, 10, FrameSelection::default()) {
            assert!(
                cal.rows
                    .iter()
                    .all(|r| r.iter().all(|x| x.is_finite() && *x >= 0.0))
            );
        }
    }
});
