//! A seeded family of crossing problems: two or three obstacles on straight lines across the
//! robot's way, each stopping at the end of its line, random speeds and angles, start and goal
//! on opposite sides of a 10 x 10 world. A constant-velocity predictor is exact on them except
//! where an obstacle starts or stops, which is what makes them a test of whether ACP-RRT gives
//! way (waits) instead of being trapped. They are calibrated by motion state
//! (`[conformal] parked_step = 0.05`, 1000 simulated samples: `crate::MotionGroups`), so the
//! obstacles that have parked are not inflated by the errors of the starts and stops.
//!
//! [`crossing_scenario_text`] writes the problem as a scenario file (so any instance can be
//! saved and rerun with `cpnav rrt`); [`crossing_scenario`] parses it.

use crate::closed_loop::scenario::Scenario;
use crate::error::Result;
use crate::scenario::parse_scenario;
use rand::RngExt;
use std::fmt::Write;
use std::path::Path;

/// The scenario text of crossing problem `seed`; with `gate`, the scenario has the paper's
/// exchangeability gate (warm-up 8, level 0.05, blocks of 2, 199 permutations).
///
/// # Example
/// ```
/// let text = cpnav_sampling::crossing_scenario_text(3, false);
/// assert!(text.contains("[[obstacle]]") && !text.contains("[gate]"));
/// let s = cpnav_sampling::crossing_scenario(3, true)?;
/// assert!(s.gate.is_some() && (2..=3).contains(&s.obstacles.len()));
/// # Ok::<(), cpnav_sampling::SamplingError>(())
/// ```
pub fn crossing_scenario_text(seed: u64, gate: bool) -> String {
    let mut rng = crate::closed_loop::rng_for(seed, 77);
    let sx: f64 = rng.random_range(3.0..7.0);
    let gx: f64 = rng.random_range(3.0..7.0);
    let mut t = String::new();
    let _ = writeln!(
        t,
        "# crossing problem {seed} (cpnav_sampling::crossing_scenario)"
    );
    let _ = writeln!(t, "history = 2");
    let _ = writeln!(t, "[world]\nbounds = [[0.0, 0.0], [10.0, 10.0]]");
    let _ = writeln!(
        t,
        "[robot]\nstart = [{sx:.3}, 1.0]\nradius = 0.2\nv_max = 1.0"
    );
    let _ = writeln!(t, "[goal]\ncenter = [{gx:.3}, 9.0]\nradius = 0.3");
    let _ = writeln!(
        t,
        "[planner]\nhorizon = 30\niterations = 1500\nmax_steps = 40"
    );
    let _ = writeln!(t, "[confidence]\nstart = 0.95\nend = 0.75");
    let _ = writeln!(
        t,
        "[conformal]\nmiscoverage = 0.1\nparked_step = 0.05\n[conformal.simulate]\nsamples = 1000\nseed = {seed}"
    );
    if gate {
        let _ = writeln!(
            t,
            "[gate]\nhorizon = 1\nwarmup = 8\nlevel = 0.05\nblock = 2\npermutations = 199"
        );
    }
    let n = rng.random_range(2..=3);
    for _ in 0..n {
        // where and when it crosses the robot's way, from which side, how fast, how far on
        let cy: f64 = rng.random_range(3.0..7.0);
        let cx = sx + (gx - sx) * (cy - 1.0) / 8.0;
        let angle = rng.random_range(-60.0f64..60.0).to_radians();
        let side = if rng.random_bool(0.5) { 1.0 } else { -1.0 };
        let dir = [side * angle.cos(), angle.sin()];
        let speed: f64 = rng.random_range(0.6..1.4);
        let t_cross: f64 = rng.random_range(3.0..8.0);
        let beyond: f64 = rng.random_range(1.0..6.0);
        let steps = ((t_cross * speed + beyond) / speed).ceil() as usize;
        let start = [cx - dir[0] * speed * t_cross, cy - dir[1] * speed * t_cross];
        let path: Vec<String> = (0..=steps)
            .map(|k| {
                let s = speed * k as f64;
                format!(
                    "[{:.3}, {:.3}]",
                    start[0] + dir[0] * s,
                    start[1] + dir[1] * s
                )
            })
            .collect();
        let _ = writeln!(
            t,
            "[[obstacle]]\nradius = 0.8\nmotion = \"scripted\"\npath = [{}]",
            path.join(", ")
        );
    }
    t
}

/// Crossing problem `seed` (see [`crossing_scenario_text`]).
///
/// # Errors
/// Never for the generated text (a parse error would be a bug in the generator).
pub fn crossing_scenario(seed: u64, gate: bool) -> Result<Scenario> {
    parse_scenario(
        &crossing_scenario_text(seed, gate),
        Path::new(&format!("crossing-{seed}.toml")),
    )
}
