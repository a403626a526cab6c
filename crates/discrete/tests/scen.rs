//! The static octile A* against every optimal length of MovingAI `.scen` files, with the
//! `pathfinding` crate's A* as a second, independent reference.

use cpnav_discrete::{Connectivity, Grid, octile_distance, read_scen};
use std::path::PathBuf;

fn data(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../datasets/movingai")
        .join(name)
}

/// The tolerance of a printed length: half a unit of its last decimal (`arena.map.scen`
/// prints 5 decimals, the MAPF files 8), and never below 1e-6.
fn tolerance(text: &str) -> f64 {
    let digits = text.split('.').nth(1).map_or(0, str::len);
    (0.5 * 10f64.powi(-(digits as i32))).max(1e-6)
}

fn check(map: &str, scen: &str, stride: usize) -> usize {
    let grid = Grid::read_movingai(data(map)).unwrap();
    let entries = read_scen(data(scen)).unwrap();
    let text = std::fs::read_to_string(data(scen)).unwrap();
    let printed: Vec<&str> = text
        .lines()
        .skip(1)
        .filter(|l| !l.trim().is_empty())
        .map(|l| l.split('\t').nth(8).unwrap().trim())
        .collect();
    assert_eq!(printed.len(), entries.len());
    let mut checked = 0;
    for (i, e) in entries.iter().enumerate().step_by(stride) {
        assert_eq!(e.size, (grid.width(), grid.height()));
        let s = grid.index(e.start.0 as i64, e.start.1 as i64).unwrap();
        let g = grid.index(e.goal.0 as i64, e.goal.1 as i64).unwrap();
        let ours = octile_distance(&grid, s, g, Connectivity::Eight).unwrap();
        let tol = tolerance(printed[i]);
        assert!(
            (ours - e.optimal_length).abs() <= tol,
            "{scen} row {}: ours {ours}, file {}",
            i + 2,
            e.optimal_length
        );
        // the pathfinding crate on the same neighbourhood
        let reference = pathfinding::prelude::dijkstra(
            &s,
            |&c| {
                let mut v = Vec::new();
                grid.for_each_neighbour(c, Connectivity::Eight, |n, diag| {
                    v.push((
                        n,
                        if diag {
                            1_414_213_562_373u64
                        } else {
                            1_000_000_000_000
                        },
                    ))
                });
                v
            },
            |&c| c == g,
        )
        .unwrap()
        .1 as f64
            / 1e12;
        assert!(
            (ours - reference).abs() < 1e-6,
            "row {}: {ours} vs {reference}",
            i + 2
        );
        checked += 1;
    }
    checked
}

#[test]
fn arena_scen_optimal_lengths() {
    assert!(check("arena.map", "arena.map.scen", 1) > 40);
}

#[test]
fn room_mapf_scen_optimal_lengths() {
    assert!(check("room-32-32-4.map", "room-32-32-4-even-1.scen", 1) > 40);
}
