//! Regression tests for the findings of the `fuzz/` targets (`fuzz/README.md`); each input is
//! also committed under `fuzz/regressions/<target>/`.

use cpnav_sampling::{Footprint, convex_polygon, parse_scenario};
use std::path::Path;

/// fuzz target `rrt`: a static polygon whose points are all one point panicked inside parry's
/// convex hull ("Failed to build the 2d convex hull of this point cloud").
#[test]
fn polygon_of_one_repeated_point_is_an_error_not_a_panic() {
    let e = convex_polygon("world.static[0]", &[[0.0, 0.0]; 3]).unwrap_err();
    assert!(e.to_string().contains("no area"), "{e}");
    let e = convex_polygon("p", &[[1.5, -2.0], [1.5, -2.0], [1.5, -2.0], [1.5, -2.0]]).unwrap_err();
    assert!(e.to_string().contains("no area"), "{e}");
    // collinear points: no area either
    let e = convex_polygon("p", &[[0.0, 0.0], [1.0, 1.0], [2.0, 2.0]]).unwrap_err();
    assert!(e.to_string().contains("no area"), "{e}");
    let e = Footprint::polygon(&[[0.2, 0.1]; 3]).unwrap_err();
    assert!(e.to_string().contains("no area"), "{e}");
    // a real triangle still builds
    assert_eq!(
        convex_polygon("p", &[[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]])
            .unwrap()
            .points()
            .len(),
        3
    );
}

/// The same finding through a scenario file: an error naming the obstacle, exit 2 in the CLI.
#[test]
fn scenario_with_a_one_point_polygon_is_an_error_not_a_panic() {
    let text = r#"
history = 2
[world]
bounds = [[0.0, 0.0], [5.0, 5.0]]
[[world.static]]
shape = "polygon"
points = [[0.0, 0.0], [0.0, 0.0], [0.0, 0.0]]
[robot]
start = [2.0, 2.0]
radius = 0.1
v_max = 0.5
[goal]
center = [4.0, 4.0]
radius = 0.5
[planner]
horizon = 2
iterations = 10
max_steps = 2
[confidence]
start = 0.9
end = 0.8
[conformal]
miscoverage = 0.1
[conformal.simulate]
samples = 5
seed = 1
[[obstacle]]
radius = 0.3
motion = "scripted"
path = [[1.0, 1.0]]
"#;
    let e = parse_scenario(text, Path::new("one-point.toml"))
        .unwrap_err()
        .to_string();
    assert!(e.contains("one-point.toml") && e.contains("no area"), "{e}");
}

/// An audit of the library: predictions or radii of the wrong length given to
/// `ConformalLayer::remember` were indexed when scored (a panic), and a NaN prediction
/// scored 0, always covered.
#[test]
fn the_conformal_layer_refuses_short_or_non_finite_predictions_instead_of_panicking() {
    use cpnav_conformal::{Miscoverage, ScoreTable};
    use cpnav_sampling::{AcpConfig, ConfidenceSchedule, ConformalLayer};
    let table = ScoreTable::from_rows(&[[0.1, 0.2]; 20]).unwrap();
    let schedule = ConfidenceSchedule::new(0.9, 0.9, 2.0).unwrap();
    let layer = || {
        let a = Miscoverage::new(0.1).unwrap();
        ConformalLayer::new(&table, &schedule, 2, a, &AcpConfig::default(), None).unwrap()
    };
    let mut l = layer();
    l.remember(0, vec![vec![]], vec![]);
    let e = l.observe(1, &[[0.0, 0.0]]).unwrap_err().to_string();
    assert!(
        e.contains("remembered step = 0") && e.contains("(H = 2)"),
        "{e}"
    );
    let mut l = layer();
    l.remember(0, vec![vec![[f64::NAN, 0.0], [0.0, 0.0]]], vec![1.0, 1.0]);
    let e = l.observe(1, &[[0.0, 0.0]]).unwrap_err().to_string();
    assert!(e.contains("not finite"), "{e}");
    let mut l = layer();
    let nan = vec![vec![[0.0, 0.0], [f64::NAN, 1.0]]];
    let e = l.issue(0, [0.0, 0.0], &nan).unwrap_err().to_string();
    assert!(e.contains("non-finite position"), "{e}");
    // well-formed: scored against the radius used
    let mut l = layer();
    l.issue(0, [0.0, 0.0], &[vec![[0.0, 0.0], [0.0, 0.0]]])
        .unwrap();
    l.remember(0, vec![vec![[0.0, 0.0], [0.0, 0.0]]], vec![0.5, 0.5]);
    assert_eq!(l.observe(1, &[[0.3, 0.4]]).unwrap(), vec![(1, 0.5)]);
}

/// From a static review of the public API: values a caller can pass that panicked.
#[test]
fn public_entry_points_refuse_or_plan_on_values_that_panicked() {
    use cpnav_sampling::{Bounds, PlannerKind, plan_step};
    use rand::SeedableRng;
    // finite corners an infinite width apart: sampling in them panicked in rand's range
    let e = Bounds::new([-1e308, 0.0], [1e308, 1.0]).unwrap_err();
    assert!(e.to_string().contains("finite width"), "{e}");
    assert!(Bounds::new([-1e6, 0.0], [1e6, 1.0]).is_ok());
    // the baseline's post-hoc check of a step with no radius at all: clamp(1, 0) panicked
    let s = cpnav_sampling::load_scenario(
        &Path::new(env!("CARGO_MANIFEST_DIR")).join("../../datasets/scenarios/acp-rrt-paper.toml"),
    )
    .expect("the paper scenario");
    let mut rng = rand::rngs::ChaCha8Rng::seed_from_u64(1);
    let step = plan_step(
        &s.step_setting(),
        PlannerKind::Rrt,
        s.start,
        &[],
        &[],
        &mut rng,
    );
    assert!(step.used.is_empty());
}
