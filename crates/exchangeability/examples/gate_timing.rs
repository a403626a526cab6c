//! Runs the gate benchmark's case (N = 999, n = m = 500) a fixed number of times, so that
//! `perf stat` can report CPU time per run independently of machine load.

use cpnav_exchangeability::BlockPermutationTest;
use rand::{RngExt, SeedableRng};

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let block: usize = args.get(1).and_then(|s| s.parse().ok()).unwrap_or(1);
    let runs: u64 = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(100);
    let mut rng = rand::rngs::ChaCha8Rng::seed_from_u64(1);
    let cal: Vec<f64> = (0..500).map(|_| rng.random::<f64>()).collect();
    let new: Vec<f64> = (0..500).map(|_| 0.02 + rng.random::<f64>()).collect();
    let mut sum = 0.0;
    let start = std::time::Instant::now();
    for seed in 0..runs {
        let test = BlockPermutationTest::new(block, 999, seed).expect("valid");
        sum += test.run(&cal, &new).expect("valid").p_value;
    }
    let wall = start.elapsed().as_secs_f64() * 1e3 / runs as f64;
    println!(
        "L = {block}: {runs} runs, wall {wall:.3} ms per run, mean p {:.4}",
        sum / runs as f64
    );
}
