//! Writes the example scenario `datasets/scenarios/room-32-32-4.toml` and its calibration
//! scores `room-32-32-4-scores.csv` (deterministic, seed 7).
//!
//! Five obstacles move in straight lines through the rooms; their true motion is the prediction
//! plus a random walk error (per-step N(0, 0.08^2) per axis). The scores are
//! `R_j(t) = max_i |error_ij(t)|` for 200 calibration samples and horizons 1..=30.
//!
//! Run: `cargo run -p cpnav-discrete --example make_example_scenario [OUT_DIR]`.
//!
//! With `--berlin DIR` it writes instead the benchmark's large instance (`benches/planners.rs`,
//! `berlin/...`: `Berlin_1_256`, 200 obstacles, horizon 1000, seed 7) as scenario files in both
//! obstacle forms, for timing the whole `cpnav plan` process (they are several MB: generate them,
//! do not commit them):
//!
//! - `Berlin_1_256.map`: a copy of `datasets/movingai/Berlin_1_256.map`;
//! - `berlin-200-1000-scores.csv`: 100 samples x 1000 horizons (4 decimals);
//! - `berlin-200-1000.toml`: the obstacles as `[[obstacles]]` tables;
//! - `berlin-200-1000-csv.toml` + `berlin-200-1000-obstacles.csv`: the same obstacles as
//!   `obstacles_csv` (`id,radius,t,x,y`).
//!
//! Both forms write the centres with the same 2 decimals, so they describe the same problem.
//! `cargo run --release -p cpnav-discrete --example make_example_scenario -- --berlin /tmp/berlin`,
//! then `cpnav plan /tmp/berlin/berlin-200-1000-csv.toml --planner cp-sipp --json`.

#[path = "../benches/setups/mod.rs"]
mod setups;

use cpnav_conformal::ScoreTable;
use cpnav_discrete::Grid;
use rand::SeedableRng;
use rand::rngs::ChaCha8Rng;
use rand_distr::{Distribution, Normal};
use setups::{Berlin, instance_rng, obstacles, score_rows};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let first = args.next();
    if first.as_deref() == Some("--berlin") {
        let out = args.next().ok_or("--berlin needs an output folder")?;
        return write_berlin(Path::new(&out));
    }
    let out = first
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from("datasets/scenarios"));
    std::fs::create_dir_all(&out)?;
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let (n, k, obstacles) = (200, 30, 5);
    let step = Normal::new(0.0, 0.08)?;
    let rows: Vec<Vec<f64>> = (0..n)
        .map(|_| {
            let mut e = vec![[0.0f64, 0.0]; obstacles];
            (0..k)
                .map(|_| {
                    let mut worst = 0.0f64;
                    for ei in &mut e {
                        ei[0] += step.sample(&mut rng);
                        ei[1] += step.sample(&mut rng);
                        worst = worst.max(ei[0].hypot(ei[1]));
                    }
                    (worst * 1e4).round() / 1e4
                })
                .collect()
        })
        .collect();
    ScoreTable::from_rows(&rows)?.write_csv_file(out.join("room-32-32-4-scores.csv"))?;

    let horizon = 150;
    // (x0, y0, vx, vy): straight lines through the rooms, held after t = 60
    let lines = [
        (2.0, 9.0, 0.45, 0.0),
        (14.0, 2.0, 0.0, 0.45),
        (30.0, 17.5, -0.4, 0.0),
        (6.0, 29.0, 0.3, -0.3),
        (26.0, 4.0, 0.0, 0.35),
    ];
    let mut toml = String::new();
    writeln!(toml, "# Example scenario for `cpnav plan` (written by")?;
    writeln!(
        toml,
        "# `cargo run -p cpnav-discrete --example make_example_scenario`)."
    )?;
    writeln!(
        toml,
        "[map]\nfile = \"../movingai/room-32-32-4.map\"\nconnectivity = 8\n"
    )?;
    writeln!(
        toml,
        "[robot]\nstart = [1, 1]\ngoal = [30, 30]\nradius = 0.0\n"
    )?;
    writeln!(toml, "[time]\nhorizon = {horizon}\n")?;
    writeln!(
        toml,
        "[conformal]\nscores = \"room-32-32-4-scores.csv\"\nconfidence_levels = [0.95, 0.9, 0.8]\nmin_confidence = \"auto\"\ngamma = 0.0\ngoal_mode = \"arrive\""
    )?;
    for (x0, y0, vx, vy) in lines {
        let path: Vec<String> = (0..=60)
            .map(|t| {
                let t = t as f64;
                format!("[{:.2}, {:.2}]", x0 + vx * t, y0 + vy * t)
            })
            .collect();
        writeln!(
            toml,
            "\n[[obstacles]]\nradius = 0.5\npath = [{}]",
            path.join(", ")
        )?;
    }
    std::fs::write(out.join("room-32-32-4.toml"), toml)?;
    eprintln!("wrote {}", out.display());
    Ok(())
}

/// Writes the Berlin benchmark instance in both obstacle forms (see the file docs).
fn write_berlin(out: &Path) -> Result<(), Box<dyn std::error::Error>> {
    std::fs::create_dir_all(out)?;
    let map = Berlin::map_path();
    std::fs::copy(&map, out.join("Berlin_1_256.map"))?;
    let grid = Grid::read_movingai(&map)?;
    // the bench's stream: obstacles first, then scores
    let mut rng = instance_rng(Berlin::SEED);
    let obstacles = obstacles(
        &grid,
        Berlin::OBSTACLES,
        Berlin::HORIZON,
        Berlin::START,
        &mut rng,
    );
    let rows: Vec<Vec<f64>> = score_rows(Berlin::HORIZON, &mut rng)
        .into_iter()
        .map(|r| r.into_iter().map(|x| (x * 1e4).round() / 1e4).collect())
        .collect();
    let scores = "berlin-200-1000-scores.csv";
    ScoreTable::from_rows(&rows)?.write_csv_file(out.join(scores))?;

    let (sx, sy) = Berlin::START;
    let (gx, gy) = Berlin::GOAL;
    let header = |obstacles_csv: Option<&str>| {
        let mut t = String::from(
            "# The Berlin benchmark instance of crates/discrete/benches/planners.rs (written by\n\
             # `cargo run -p cpnav-discrete --example make_example_scenario -- --berlin DIR`).\n",
        );
        if let Some(f) = obstacles_csv {
            t += &format!("obstacles_csv = \"{f}\"\n");
        }
        t += &format!(
            "\n[map]\nfile = \"Berlin_1_256.map\"\nconnectivity = 8\n\n\
             [robot]\nstart = [{sx}, {sy}]\ngoal = [{gx}, {gy}]\nradius = 0.0\n\n\
             [time]\nhorizon = {}\n\n\
             [conformal]\nscores = \"{scores}\"\nconfidence_levels = [0.95, 0.9, 0.8]\n\
             min_confidence = 0.8\ngamma = 0.0\ngoal_mode = \"arrive\"\n",
            Berlin::HORIZON
        );
        t
    };

    let mut toml = header(None);
    for o in &obstacles {
        let path: Vec<String> = o
            .path
            .iter()
            .map(|p| format!("[{:.2}, {:.2}]", p[0], p[1]))
            .collect();
        writeln!(
            toml,
            "\n[[obstacles]]\nradius = {}\npath = [{}]",
            o.radius,
            path.join(", ")
        )?;
    }
    std::fs::write(out.join("berlin-200-1000.toml"), toml)?;

    let csv_name = "berlin-200-1000-obstacles.csv";
    let mut csv = String::from("id,radius,t,x,y\n");
    for (id, o) in obstacles.iter().enumerate() {
        for (t, p) in o.path.iter().enumerate() {
            writeln!(csv, "{id},{},{t},{:.2},{:.2}", o.radius, p[0], p[1])?;
        }
    }
    std::fs::write(out.join(csv_name), csv)?;
    std::fs::write(out.join("berlin-200-1000-csv.toml"), header(Some(csv_name)))?;
    eprintln!("wrote {}", out.display());
    Ok(())
}
