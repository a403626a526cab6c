//! Writes the example scenario `datasets/scenarios/room-32-32-4.toml` and its calibration
//! scores `room-32-32-4-scores.csv` (deterministic, seed 7).
//!
//! Five obstacles move in straight lines through the rooms; their true motion is the prediction
//! plus a random walk error (per-step N(0, 0.08^2) per axis). The scores are
//! `R_j(t) = max_i |error_ij(t)|` for 200 calibration samples and horizons 1..=30.
//!
//! Run: `cargo run -p cpnav-discrete --example make_example_scenario [OUT_DIR]`.

use cpnav_conformal::ScoreTable;
use rand::SeedableRng;
use rand::rngs::ChaCha8Rng;
use rand_distr::{Distribution, Normal};
use std::fmt::Write as _;
use std::path::PathBuf;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let out = std::env::args()
        .nth(1)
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
