//! `rrt` on small fuzzed closed-loop scenarios: the scenario is written as TOML text (so the
//! parser is on the way), run with both planners (`acp-rrt`, `rrt`), and never a panic. Every
//! step's planned path and every committed motion (the part of the path the robot executes,
//! `t` in `[0, 1]`) is checked by the geometry below, which shares no code with the planner's
//! own check (parry): time goes forward, the speed is at most `v_max`, the disc robot stays in
//! the bounds and keeps out of every static disc, box and polygon. The robot's next position
//! is recomputed from the path, and a run that reports `reached` ends in the goal.
#![no_main]
use cpnav_sampling::{PlannerKind, RunOptions, parse_scenario, run_closed_loop};
use libfuzzer_sys::arbitrary::{Result, Unstructured};
use libfuzzer_sys::fuzz_target;
use std::fmt::Write;
use std::path::Path;

type P = [f64; 2];

/// A static obstacle as this checker sees it: a disc, or a convex polygon (boxes become one).
enum Shape {
    Disc(P, f64),
    Polygon(Vec<P>),
}

struct Case {
    toml: String,
    bounds: (P, P),
    statics: Vec<Shape>,
    radius: f64,
    v_max: f64,
    horizon: usize,
    goal: (P, f64),
}

fn unit(u: &mut Unstructured<'_>) -> Result<f64> {
    Ok(u.int_in_range(0u16..=1000)? as f64 / 1000.0)
}

fn range(u: &mut Unstructured<'_>, lo: f64, hi: f64) -> Result<f64> {
    Ok(lo + (hi - lo) * unit(u)?)
}

fn point(u: &mut Unstructured<'_>, w: f64, h: f64) -> Result<P> {
    Ok([range(u, 0.0, w)?, range(u, 0.0, h)?])
}

fn case(u: &mut Unstructured<'_>) -> Result<Case> {
    let w = range(u, 3.0, 12.0)?;
    let h = range(u, 3.0, 12.0)?;
    let mut t = String::new();
    let history = u.int_in_range(1usize..=4)?;
    writeln!(t, "history = {history}").unwrap();
    writeln!(t, "[world]\nbounds = [[0.0, 0.0], [{w:?}, {h:?}]]").unwrap();
    let mut statics = Vec::new();
    for _ in 0..u.int_in_range(0usize..=3)? {
        match u.int_in_range(0u8..=2)? {
            0 => {
                let c = point(u, w, h)?;
                let r = range(u, 0.1, 2.0)?;
                writeln!(
                    t,
                    "[[world.static]]\nshape = \"disc\"\ncenter = {c:?}\nradius = {r:?}"
                )
                .unwrap();
                statics.push(Shape::Disc(c, r));
            }
            1 => {
                let c = point(u, w, h)?;
                let he = [range(u, 0.1, 2.0)?, range(u, 0.1, 2.0)?];
                let deg = range(u, -180.0, 180.0)?;
                writeln!(
                    t,
                    "[[world.static]]\nshape = \"box\"\ncenter = {c:?}\nhalf_extents = {he:?}\nangle_deg = {deg:?}"
                )
                .unwrap();
                let (s, co) = deg.to_radians().sin_cos();
                let corners =
                    [[-1.0, -1.0], [1.0, -1.0], [1.0, 1.0], [-1.0, 1.0]].map(|[a, b]: P| {
                        let (x, y) = (a * he[0], b * he[1]);
                        [c[0] + co * x - s * y, c[1] + s * x + co * y]
                    });
                statics.push(Shape::Polygon(corners.to_vec()));
            }
            _ => {
                let pts = vec![point(u, w, h)?, point(u, w, h)?, point(u, w, h)?];
                writeln!(t, "[[world.static]]\nshape = \"polygon\"\npoints = {pts:?}").unwrap();
                statics.push(Shape::Polygon(pts));
            }
        }
    }
    let radius = [0.1, 0.3, 0.5][u.int_in_range(0usize..=2)?];
    let v_max = range(u, 0.2, 1.5)?;
    let start = point(u, w, h)?;
    writeln!(
        t,
        "[robot]\nstart = {start:?}\nradius = {radius:?}\nv_max = {v_max:?}"
    )
    .unwrap();
    let goal = (point(u, w, h)?, range(u, 0.3, 1.5)?);
    writeln!(t, "[goal]\ncenter = {:?}\nradius = {:?}", goal.0, goal.1).unwrap();
    let horizon = u.int_in_range(1usize..=6)?;
    writeln!(
        t,
        "[planner]\nhorizon = {horizon}\niterations = {}\nmax_steps = {}\nstep = {:?}\ngoal_bias = {:?}\n\
         posthoc_retries = {}\nwaits = {}\ncommit = {:?}",
        u.int_in_range(1usize..=150)?,
        u.int_in_range(1usize..=8)?,
        range(u, 0.1, 2.0)?,
        unit(u)?,
        u.int_in_range(0usize..=2)?,
        u.arbitrary::<bool>()?,
        range(u, 0.0, 3.0)?,
    )
    .unwrap();
    if u.arbitrary::<bool>()? {
        const RUNGS: [&str; 5] = [
            "\"wait\"",
            "\"shrink:0.5\"",
            "\"shrink:0\"",
            "\"escape\"",
            "\"shrink:0.25\"",
        ];
        let rungs: Vec<&str> = RUNGS
            .iter()
            .copied()
            .filter(|_| u.arbitrary::<bool>().unwrap_or(false))
            .collect();
        writeln!(t, "fallback = [{}]", rungs.join(", ")).unwrap();
    }
    let predictor = ["cv", "linear"][u.int_in_range(0usize..=1)?];
    writeln!(t, "[predictor]\nname = \"{predictor}\"").unwrap();
    let c_end = range(u, 0.5, 0.98)?;
    let c_start = range(u, c_end, 0.99)?;
    writeln!(t, "[confidence]\nstart = {c_start:?}\nend = {c_end:?}").unwrap();
    writeln!(
        t,
        "[conformal]\nmiscoverage = 0.1\n[conformal.simulate]\nsamples = {}\nseed = {}",
        u.int_in_range(1usize..=30)?,
        u.int_in_range(0u32..=1000)?
    )
    .unwrap();
    writeln!(
        t,
        "[acp]\nkappa = {:?}\nbase = \"{}\"",
        range(u, 0.0, 1.0)?,
        ["calibrated", "d-min"][u.int_in_range(0usize..=1)?]
    )
    .unwrap();
    if u.arbitrary::<bool>()? {
        writeln!(
            t,
            "[gate]\nhorizon = {}\nwarmup = {}\nlevel = {:?}\nblock = {}\npermutations = {}",
            u.int_in_range(1usize..=horizon)?,
            u.int_in_range(1usize..=6)?,
            range(u, 0.01, 0.5)?,
            u.int_in_range(1usize..=3)?,
            u.int_in_range(1usize..=49)?
        )
        .unwrap();
    }
    for _ in 0..u.int_in_range(1usize..=3)? {
        let r = range(u, 0.1, 1.0)?;
        if u.arbitrary::<bool>()? {
            let p = point(u, w, h)?;
            let v = [range(u, -0.6, 0.6)?, range(u, -0.6, 0.6)?];
            let noise = range(u, 0.0, 0.2)?;
            writeln!(
                t,
                "[[obstacle]]\nradius = {r:?}\nmotion = \"noisy-velocity\"\nstart = {p:?}\nvelocity = {v:?}\nnoise = {noise:?}"
            )
            .unwrap();
        } else {
            let mut path = Vec::new();
            for _ in 0..u.int_in_range(1usize..=6)? {
                path.push(point(u, w, h)?);
            }
            writeln!(
                t,
                "[[obstacle]]\nradius = {r:?}\nmotion = \"scripted\"\npath = {path:?}"
            )
            .unwrap();
        }
    }
    Ok(Case {
        toml: t,
        bounds: ([0.0, 0.0], [w, h]),
        statics,
        radius,
        v_max,
        horizon,
        goal,
    })
}

fn dist(a: P, b: P) -> f64 {
    (a[0] - b[0]).hypot(a[1] - b[1])
}

fn point_segment(q: P, a: P, b: P) -> f64 {
    let d = [b[0] - a[0], b[1] - a[1]];
    let l2 = d[0] * d[0] + d[1] * d[1];
    let s = if l2 > 0.0 {
        (((q[0] - a[0]) * d[0] + (q[1] - a[1]) * d[1]) / l2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    dist(q, [a[0] + s * d[0], a[1] + s * d[1]])
}

fn cross(o: P, a: P, b: P) -> f64 {
    (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])
}

fn segments_cross(a: P, b: P, c: P, d: P) -> bool {
    let (d1, d2) = (cross(c, d, a), cross(c, d, b));
    let (d3, d4) = (cross(a, b, c), cross(a, b, d));
    d1 * d2 < 0.0 && d3 * d4 < 0.0
}

fn inside_convex(q: P, poly: &[P]) -> bool {
    let n = poly.len();
    let signs: Vec<f64> = (0..n)
        .map(|i| cross(poly[i], poly[(i + 1) % n], q))
        .collect();
    signs.iter().all(|&s| s >= 0.0) || signs.iter().all(|&s| s <= 0.0)
}

/// Distance from the segment `a b` to a static shape (0 when they meet).
fn segment_shape(a: P, b: P, shape: &Shape) -> f64 {
    match shape {
        Shape::Disc(c, r) => (point_segment(*c, a, b) - r).max(0.0),
        Shape::Polygon(poly) => {
            if inside_convex(a, poly) || inside_convex(b, poly) {
                return 0.0;
            }
            let n = poly.len();
            let mut best = f64::INFINITY;
            for i in 0..n {
                let (c, d) = (poly[i], poly[(i + 1) % n]);
                if segments_cross(a, b, c, d) {
                    return 0.0;
                }
                best = best
                    .min(point_segment(a, c, d))
                    .min(point_segment(b, c, d))
                    .min(point_segment(c, a, b))
                    .min(point_segment(d, a, b));
            }
            best
        }
    }
}

const TOL: f64 = 1e-7;

/// The independent check of one motion of the disc robot.
fn check_motion(case: &Case, a: (P, f64), b: (P, f64), what: &str) {
    let (lo, hi) = case.bounds;
    assert!(
        b.1 > a.1,
        "{what}: time does not go forward: {a:?} -> {b:?}"
    );
    assert!(
        dist(a.0, b.0) <= case.v_max * (b.1 - a.1) * (1.0 + 1e-9) + 1e-12,
        "{what}: faster than v_max = {}: {a:?} -> {b:?}",
        case.v_max
    );
    for p in [a.0, b.0] {
        for i in 0..2 {
            assert!(
                p[i] - case.radius >= lo[i] - TOL && p[i] + case.radius <= hi[i] + TOL,
                "{what}: the robot at {p:?} leaves the bounds"
            );
        }
    }
    for (k, s) in case.statics.iter().enumerate() {
        let d = segment_shape(a.0, b.0, s);
        assert!(
            d >= case.radius - TOL,
            "{what}: the motion {a:?} -> {b:?} comes {d} from static obstacle {k} (robot radius {})",
            case.radius
        );
    }
}

/// Position `t` ahead along a path of `(x, t)` nodes (held at its end).
fn position_at(nodes: &[(P, f64)], t: f64) -> P {
    for w in nodes.windows(2) {
        if t <= w[1].1 {
            let s = ((t - w[0].1) / (w[1].1 - w[0].1)).clamp(0.0, 1.0);
            return [
                w[0].0[0] + s * (w[1].0[0] - w[0].0[0]),
                w[0].0[1] + s * (w[1].0[1] - w[0].0[1]),
            ];
        }
    }
    nodes.last().unwrap().0
}

fn close(a: P, b: P) -> bool {
    dist(a, b) <= 1e-9 * (1.0 + a[0].abs().max(a[1].abs()))
}

fuzz_target!(|data: &[u8]| {
    let Ok(case) = case(&mut Unstructured::new(data)) else {
        return;
    };
    let Ok(scenario) = parse_scenario(&case.toml, Path::new("fuzz.toml")) else {
        return;
    };
    let start_free = case
        .statics
        .iter()
        .all(|s| segment_shape(scenario.start, scenario.start, s) > case.radius + TOL);
    for kind in [PlannerKind::AcpRrt, PlannerKind::Rrt] {
        let options = RunOptions {
            timings: false,
            snapshots: true,
            record_predictions: false,
        };
        let report = match run_closed_loop(&scenario, kind, 7, options) {
            Ok(r) => r,
            Err(e) => {
                assert!(
                    !start_free || e.to_string().contains("robot.start"),
                    "{kind:?}: {e}\n{}",
                    case.toml
                );
                continue;
            }
        };
        assert_eq!(report.snapshots.len(), report.steps);
        assert_eq!(report.log.len(), report.steps);
        let mut x = scenario.start;
        for snap in &report.snapshots {
            assert!(
                close(snap.robot, x),
                "{kind:?} t = {}: robot at {:?}, the last step ended at {x:?}",
                snap.t,
                snap.robot
            );
            let nodes: Vec<(P, f64)> = snap
                .path
                .iter()
                .map(|&i| (snap.nodes[i].x, snap.nodes[i].t))
                .collect();
            assert!(
                nodes.len() >= 2,
                "{kind:?} t = {}: a path without a step",
                snap.t
            );
            assert!(
                close(nodes[0].0, x) && nodes[0].1 == 0.0,
                "{kind:?} t = {}: the path starts at {:?}",
                snap.t,
                nodes[0]
            );
            assert!(
                nodes.last().unwrap().1 >= 1.0 - 1e-9 || case.horizon < 1,
                "{kind:?} t = {}: the path ends before t = 1",
                snap.t
            );
            for w in nodes.windows(2) {
                check_motion(
                    &case,
                    w[0],
                    w[1],
                    &format!(
                        "{kind:?} t = {} ({:?})\n{}",
                        snap.t, snap.guarantee, case.toml
                    ),
                );
                assert!(
                    w[1].1 <= case.horizon as f64 + 1e-9,
                    "{kind:?} t = {}: a node beyond H",
                    snap.t
                );
            }
            x = position_at(&nodes, 1.0);
        }
        if report.reached {
            assert!(
                dist(x, case.goal.0) <= case.goal.1 + 1e-9,
                "{kind:?}: reached, but ends at {x:?}"
            );
        } else {
            assert_eq!(report.steps, scenario.max_steps);
        }
    }
});
