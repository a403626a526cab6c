//! `cpnav-predict` calibration scores on real ETH/UCY data, `cpnav-conformal` quantiles, and
//! their coverage on the held-out half.
//!
//! Constant-velocity predictions on `biwi_hotel` (8 observed, 12 predicted positions) give one
//! score row per qualifying frame (`N = 445` rows). Rows of nearby frames are strongly
//! correlated and the scene drifts (calibrating on the first half in time covers only about 75%
//! of the second half at `a = 0.1`), so a fixed split says little. A split drawn uniformly at
//! random makes the calibration and test halves exchangeable whatever the time dependence, and
//! split conformal then gives, for continuous scores and rank `k = ceil((n + 1)(1 - a))`,
//!
//! ```text
//! E[coverage of a test row] = k / (n + 1)   in [1 - a, 1 - a + 1/(n + 1))
//! ```
//!
//! (a test row is covered iff its rank among the `n + 1` values is at most `k`). The test draws
//! many seeded random half splits and checks the average coverage of every horizon against
//! `k / (n + 1)`, with a tolerance from the spread across splits.

use cpnav_conformal::{CalibratedScores, Miscoverage, Quantile, ScoreTable};
use cpnav_predict::{
    Calibration, ConstantVelocity, FRAME_STEP, FrameSelection, PredictionSource, Tracks,
    calibration_scores, coverage,
};

const HORIZON: usize = 12;
/// Random half splits.
const SPLITS: usize = 2000;

fn hotel_calibration() -> Calibration {
    let tracks = Tracks::read(cpnav_integration::dataset("eth-ucy/biwi_hotel.txt")).unwrap();
    let source = PredictionSource::Model {
        predictor: &ConstantVelocity,
        observe: 8,
    };
    calibration_scores(
        &tracks,
        source,
        HORIZON,
        FRAME_STEP,
        FrameSelection::default(),
    )
    .unwrap()
}

/// SplitMix64: a small seeded generator, so the splits are the same on every run.
struct SplitMix(u64);

impl SplitMix {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }

    /// A uniformly random permutation of `0..len` (Fisher-Yates).
    fn permutation(&mut self, len: usize) -> Vec<usize> {
        let mut p: Vec<usize> = (0..len).collect();
        for i in (1..len).rev() {
            let j = (self.next() % (i as u64 + 1)) as usize;
            p.swap(i, j);
        }
        p
    }
}

/// The `k`-th smallest (1-based) of `xs`, by a full sort.
fn order_statistic(xs: &[f64], k: usize) -> f64 {
    let mut v = xs.to_vec();
    v.sort_by(f64::total_cmp);
    v[k - 1]
}

#[test]
fn split_conformal_coverage_on_random_halves_of_biwi_hotel() {
    let cal = hotel_calibration();
    let rows = &cal.rows;
    assert_eq!(rows.len(), cal.frames.len());
    assert!(rows.len() >= 400, "only {} score rows", rows.len());
    assert!(rows.iter().all(|r| r.len() == HORIZON));
    let n = rows.len() / 2;
    let m = rows.len() - n;
    let levels = [(1u64, 10u64), (2, 10)];
    // sums and sums of squares of the coverage, per level and horizon, over the splits
    let mut sum = [[0.0f64; HORIZON]; 2];
    let mut sum_sq = [[0.0f64; HORIZON]; 2];
    let mut rng = SplitMix(2026);
    for split in 0..SPLITS {
        let perm = rng.permutation(rows.len());
        let calibration: Vec<&[f64]> = perm[..n].iter().map(|&j| rows[j].as_slice()).collect();
        let test: Vec<&[f64]> = perm[n..].iter().map(|&j| rows[j].as_slice()).collect();
        let cal_table = ScoreTable::from_rows(&calibration).unwrap();
        let scores = CalibratedScores::new(&cal_table);
        for (i, &(num, den)) in levels.iter().enumerate() {
            let a = Miscoverage::from_ratio(num, den).unwrap();
            let rank = ((n as u64 + 1) * (den - num)).div_ceil(den) as usize;
            assert_eq!(a.rank(n), rank);
            let q = scores.quantiles(a);
            let mut cov = [0.0; HORIZON];
            for h in 0..HORIZON {
                let Quantile::Finite(qh) = q[h] else {
                    panic!("a = {num}/{den}, h = {}: no finite quantile", h + 1);
                };
                let covered = test.iter().filter(|r| r[h] <= qh).count();
                cov[h] = covered as f64 / m as f64;
                sum[i][h] += cov[h];
                sum_sq[i][h] += cov[h] * cov[h];
            }
            if split < 20 {
                // the quantile is the rank-th order statistic, and cpnav-predict's coverage
                // agrees with the direct count
                for (h, qh) in q.iter().enumerate() {
                    let column: Vec<f64> = calibration.iter().map(|r| r[h]).collect();
                    assert_eq!(*qh, Quantile::Finite(order_statistic(&column, rank)));
                }
                let test_table = ScoreTable::from_rows(&test).unwrap();
                let c = coverage(&cal_table, &test_table, a).unwrap();
                assert_eq!((c.n_calibration, c.n_test), (n, m));
                assert_eq!(c.quantiles, q);
                assert_eq!(c.coverage, cov);
                // constant-velocity errors grow with the horizon, and so do the quantiles
                assert!(q[HORIZON - 1].to_f64() > 2.0 * q[0].to_f64(), "{q:?}");
            }
        }
    }
    for (i, &(num, den)) in levels.iter().enumerate() {
        let alpha = num as f64 / den as f64;
        let rank = ((n as u64 + 1) * (den - num)).div_ceil(den) as usize;
        let expected = rank as f64 / (n + 1) as f64;
        assert!(expected >= 1.0 - alpha && expected < 1.0 - alpha + 1.0 / (n + 1) as f64);
        for h in 0..HORIZON {
            let mean = sum[i][h] / SPLITS as f64;
            let var = (sum_sq[i][h] / SPLITS as f64 - mean * mean).max(0.0);
            // one split's coverage varies by about 0.03 here (standard deviation), so the mean
            // of 2000 splits has a standard error near 0.0007; 4.5 standard errors (about
            // 0.003) is below the 1/(n + 1) = 0.0045 that a rank off by one would shift it
            let se = (var / SPLITS as f64).sqrt();
            assert!(
                se > 0.0 && se < 0.0015,
                "a = {alpha}, h = {}: se {se}",
                h + 1
            );
            assert!(
                (mean - expected).abs() < 4.5 * se,
                "a = {alpha}, h = {}: mean coverage {mean} vs k/(n+1) = {expected} (se {se})",
                h + 1
            );
        }
    }
}
