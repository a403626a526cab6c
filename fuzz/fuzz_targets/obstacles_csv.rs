//! Obstacle paths CSV of the grid scenario (`obstacles_csv`): never a panic; every parsed
//! obstacle has a path of finite points and a finite radius >= 0, and every data row of the
//! text became exactly one path point.
#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(obstacles) = cpnav_discrete::parse_obstacles_csv(data, "fuzz.csv") else {
        return;
    };
    let mut points = 0;
    for o in &obstacles {
        assert!(o.radius.is_finite() && o.radius >= 0.0);
        assert!(!o.path.is_empty());
        assert!(o.path.iter().all(|p| p[0].is_finite() && p[1].is_finite()));
        points += o.path.len();
    }
    // every data row is one point: the lines that are neither empty nor comments, less the
    // header (without quotes or carriage returns, which may hide or make line ends)
    if !data.contains(&b'"') && !data.contains(&b'\r') {
        let lines = data
            .split(|&b| b == b'\n')
            .filter(|l| !l.is_empty() && l[0] != b'#')
            .count();
        assert_eq!(points + 1, lines, "{:?}", String::from_utf8_lossy(data));
    }
});
