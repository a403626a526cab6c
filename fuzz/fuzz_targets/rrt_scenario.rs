//! RRT scenario TOML (`cpnav rrt`): never a panic; a parsed scenario is consistent (the
//! schedule spans the horizon, a calibration table, obstacles, a start and goal in bounds).
//! Inputs that name files under /dev, /proc or /sys are skipped (the readers' caps are tested
//! elsewhere).
#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let text = String::from_utf8_lossy(data);
    if text.contains("/dev") || text.contains("/proc") || text.contains("/sys") {
        return;
    }
    let file = std::env::temp_dir()
        .join("cpnav-fuzz-empty")
        .join("fuzz.toml");
    if let Ok(s) = cpnav_sampling::parse_scenario(&text, &file) {
        assert!(s.planner.horizon >= 1);
        assert!(
            s.planner.iterations >= 1 && s.planner.iterations <= cpnav_sampling::MAX_ITERATIONS
        );
        assert!(!s.obstacles.is_empty());
        assert!(s.calibration.samples() >= 1);
        assert!(s.world.bounds().contains(s.start) && s.world.bounds().contains(s.goal.center));
        assert!(s.robot.v_max.is_finite() && s.robot.v_max > 0.0);
    }
});
