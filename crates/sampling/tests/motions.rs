//! Motion validity against independent oracles:
//! - the exact edge check never accepts a motion that a dense brute-force check rejects
//!   (dynamic obstacles with piecewise-constant conformal inflation, and static shapes);
//! - planned motions never go back in time or exceed v_max.

use cpnav_sampling::{
    Bounds, ConfidenceSchedule, Footprint, Goal, IterationBudget, PredictedObstacle, Problem,
    RrtConfig, StaticShape, World, distance, lerp, motion_avoids_predictions, motion_is_kinematic,
    plan, rng_from_seed,
};
use proptest::prelude::*;

fn footprint_strategy() -> impl Strategy<Value = Footprint> {
    prop_oneof![
        (0.1..1.0f64).prop_map(|r| Footprint::disc(r).expect("disc")),
        (0.2..0.8f64, 0.2..0.8f64, 0.05..0.3f64).prop_map(|(w, h, s)| {
            Footprint::polygon(&[[-w, -h], [w, -h], [w + s, 0.0], [w, h], [-w, h]])
                .expect("polygon")
        }),
    ]
}

fn obstacle_strategy(horizon: usize) -> impl Strategy<Value = PredictedObstacle> {
    (
        0.1..1.0f64,
        prop::collection::vec((0.0..10.0f64, 0.0..10.0f64), horizon + 1),
    )
        .prop_map(|(radius, pts)| PredictedObstacle {
            radius,
            positions: pts.into_iter().map(|(x, y)| [x, y]).collect(),
        })
}

/// Independent oracle: the clearance (signed distance of the footprint to an obstacle's
/// centre minus its inflated radius) at 2000 samples along the motion, every obstacle.
fn dense_clearances<'a>(
    fp: &'a Footprint,
    obstacles: &'a [PredictedObstacle],
    radii: &'a [f64],
    a: ([f64; 2], f64),
    b: ([f64; 2], f64),
) -> impl Iterator<Item = f64> + 'a {
    let n = 2000;
    (1..=n).flat_map(move |i| {
        let s = i as f64 / n as f64;
        let t = a.1 + s * (b.1 - a.1);
        let x = lerp(a.0, b.0, s);
        let k = (t.ceil() as usize).max(1);
        obstacles.iter().map(move |o| {
            let centre = o.at(t);
            let d = match fp {
                Footprint::Disc { radius } => distance(x, centre) - radius,
                Footprint::Polygon { .. } => fp.signed_distance_to_point(x, centre),
            };
            d - (o.radius + radii[k - 1])
        })
    })
}

/// Whether a dense sample touches an inflated obstacle.
fn dense_rejects(
    fp: &Footprint,
    obstacles: &[PredictedObstacle],
    radii: &[f64],
    a: ([f64; 2], f64),
    b: ([f64; 2], f64),
) -> bool {
    dense_clearances(fp, obstacles, radii, a, b).any(|c| c <= 0.0)
}

/// The least clearance over the dense samples: the oracle's margin.
fn dense_margin(
    fp: &Footprint,
    obstacles: &[PredictedObstacle],
    radii: &[f64],
    a: ([f64; 2], f64),
    b: ([f64; 2], f64),
) -> f64 {
    dense_clearances(fp, obstacles, radii, a, b).fold(f64::INFINITY, f64::min)
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 200, ..ProptestConfig::default() })]

    #[test]
    fn exact_dynamic_check_is_never_more_permissive_than_dense_sampling(
        fp in footprint_strategy(),
        obstacles in prop::collection::vec(obstacle_strategy(6), 1..4),
        radii in prop::collection::vec(0.0..1.5f64, 6),
        xa in (0.0..10.0f64, 0.0..10.0f64),
        xb in (0.0..10.0f64, 0.0..10.0f64),
        ta in 0.0..3.0f64,
        dt in 0.05..3.0f64,
    ) {
        let world = World::new(Bounds::new([-100.0, -100.0], [100.0, 100.0]).unwrap(), vec![]).unwrap();
        let a = ([xa.0, xa.1], ta);
        let b = ([xb.0, xb.1], ta + dt);
        let problem = Problem {
            world: &world, footprint: &fp, v_max: 100.0, start: a.0,
            goal: Goal { center: [0.0, 0.0], radius: 1.0 },
            obstacles: &obstacles, radii: &radii,
            schedule: ConfidenceSchedule::new(0.9, 0.8, 6.0).unwrap(),
        };
        let accepted = motion_avoids_predictions(&problem, a, b);
        if accepted {
            prop_assert!(!dense_rejects(&fp, &obstacles, &radii, a, b));
        }
        // and not more conservative than it needs to be: a motion the dense samples find
        // clear by a margin (far above what 2000 samples can miss between them at these
        // speeds) is accepted (a check that rejected everything passed the line above)
        let step = distance(a.0, b.0) / 2000.0 + 20.0 * dt / 2000.0;
        if dense_margin(&fp, &obstacles, &radii, a, b) > 0.05 + step {
            prop_assert!(accepted, "clear by the dense samples, refused");
        }
    }

    #[test]
    fn exact_static_check_is_never_more_permissive_than_dense_sampling(
        fp in footprint_strategy(),
        centre in (2.0..8.0f64, 2.0..8.0f64),
        size in (0.2..2.0f64, 0.2..2.0f64),
        angle in 0.0..3.2f64,
        kind in 0..3usize,
        xa in (1.0..9.0f64, 1.0..9.0f64),
        xb in (1.0..9.0f64, 1.0..9.0f64),
    ) {
        let shape = match kind {
            0 => StaticShape::Disc { center: [centre.0, centre.1], radius: size.0 },
            1 => StaticShape::Box { center: [centre.0, centre.1], half_extents: [size.0, size.1], angle },
            _ => StaticShape::Polygon { points: vec![
                [centre.0 - size.0, centre.1 - size.1],
                [centre.0 + size.0, centre.1 - size.1],
                [centre.0, centre.1 + size.1],
            ] },
        };
        let world = World::new(Bounds::new([0.0, 0.0], [10.0, 10.0]).unwrap(), vec![shape]).unwrap();
        let (a, b) = ([xa.0, xa.1], [xb.0, xb.1]);
        if world.motion_is_free(&fp, a, b) {
            for i in 0..=500 {
                let p = lerp(a, b, i as f64 / 500.0);
                prop_assert!(world.placement_is_free(&fp, p), "placement at {:?} collides", p);
            }
        }
    }

    #[test]
    fn planned_motions_go_forward_in_time_within_v_max(
        seed in any::<u64>(),
        v_max in 0.2..2.0f64,
        step in 0.2..2.0f64,
        obstacles in prop::collection::vec(obstacle_strategy(10), 0..3),
    ) {
        let world = World::new(Bounds::new([0.0, 0.0], [10.0, 10.0]).unwrap(), vec![]).unwrap();
        let fp = Footprint::disc(0.2).unwrap();
        let radii = vec![0.1; 10];
        let problem = Problem {
            world: &world, footprint: &fp, v_max, start: [0.5, 0.5],
            goal: Goal { center: [9.0, 9.0], radius: 0.5 },
            obstacles: &obstacles, radii: &radii,
            schedule: ConfidenceSchedule::new(0.95, 0.8, 10.0).unwrap(),
        };
        let config = RrtConfig { step, goal_bias: 0.1, ..RrtConfig::default() };
        let result = plan(&problem, &config, &mut IterationBudget(300), &mut rng_from_seed(seed));
        for n in &result.nodes {
            let Some(p) = n.parent else { continue };
            let parent = result.nodes[p];
            prop_assert!(n.t > parent.t, "back in time: {:?} -> {:?}", parent, n);
            let speed = distance(parent.x, n.x) / (n.t - parent.t);
            prop_assert!(speed <= v_max * (1.0 + 1e-9), "speed {} > v_max {}", speed, v_max);
            prop_assert!(n.t <= 10.0 + 1e-9);
            prop_assert!((n.c - problem.schedule.at(n.t)).abs() < 1e-12);
        }
    }
}

#[test]
fn kinematic_check_rejects_backward_and_too_fast_motions() {
    assert!(motion_is_kinematic(
        ([0.0, 0.0], 0.0),
        ([1.0, 0.0], 2.0),
        0.5
    ));
    assert!(!motion_is_kinematic(
        ([0.0, 0.0], 0.0),
        ([1.0, 0.0], 1.9),
        0.5
    ));
    assert!(!motion_is_kinematic(
        ([0.0, 0.0], 2.0),
        ([0.0, 0.0], 1.0),
        0.5
    ));
    assert!(!motion_is_kinematic(
        ([0.0, 0.0], 1.0),
        ([0.0, 0.0], 1.0),
        0.5
    ));
    assert!(!motion_is_kinematic(
        ([0.0, 0.0], 0.0),
        ([0.0, 0.0], f64::NAN),
        0.5
    ));
}

#[test]
fn missing_or_nan_predictions_are_never_accepted() {
    let world = World::new(Bounds::new([0.0, 0.0], [10.0, 10.0]).unwrap(), vec![]).unwrap();
    let fp = Footprint::disc(0.2).unwrap();
    let radii = vec![0.0; 4];
    for positions in [vec![], vec![[f64::NAN, 1.0]; 5]] {
        let obstacles = [PredictedObstacle {
            radius: 0.1,
            positions,
        }];
        let problem = Problem {
            world: &world,
            footprint: &fp,
            v_max: 1.0,
            start: [1.0, 1.0],
            goal: Goal {
                center: [9.0, 9.0],
                radius: 0.5,
            },
            obstacles: &obstacles,
            radii: &radii,
            schedule: ConfidenceSchedule::new(0.9, 0.8, 4.0).unwrap(),
        };
        assert!(!motion_avoids_predictions(
            &problem,
            ([1.0, 1.0], 0.0),
            ([2.0, 1.0], 1.0)
        ));
    }
}

/// An audit of the library: the public fields skip their constructors' checks. A reversed
/// `Bounds` literal reached `random_range` and a NaN `goal_bias` reached `random_bool`, both
/// panics; now the world refuses the bounds and the planner samples no goal.
#[test]
fn literal_bounds_and_a_nan_goal_bias_are_no_panics() {
    let reversed = Bounds {
        min: [1.0, 1.0],
        max: [0.0, 0.0],
    };
    let e = World::new(reversed, vec![]).unwrap_err().to_string();
    assert!(e.contains("bounds.max.x"), "{e}");
    let world = World::new(Bounds::new([0.0, 0.0], [10.0, 10.0]).unwrap(), vec![]).unwrap();
    let fp = Footprint::disc(0.2).unwrap();
    let problem = Problem {
        world: &world,
        footprint: &fp,
        v_max: 1.0,
        start: [1.0, 1.0],
        goal: Goal {
            center: [9.0, 9.0],
            radius: 0.5,
        },
        obstacles: &[],
        radii: &[0.0; 20],
        schedule: ConfidenceSchedule::new(0.9, 0.8, 20.0).unwrap(),
    };
    let config = RrtConfig {
        goal_bias: f64::NAN,
        ..RrtConfig::default()
    };
    let out = plan(
        &problem,
        &config,
        &mut IterationBudget(300),
        &mut rng_from_seed(1),
    );
    assert!(out.iterations <= 300);
}
