//! Summaries of many closed-loop runs and conformal streams (the statistics of the paper's
//! Sec. 4.2 comparison, `cargo xtask rrt-eval`).
//!
//! A sweep over seeds keeps one small [`RunDigest`] per run (what the summary needs, no logs or
//! trees) and one [`StreamDigest`] per coverage stream; both serialize to one JSON line, so a
//! sweep can run in shards on a cluster and be joined afterwards. [`RunSummary::of`] and
//! [`StreamSummary::of`] sort the digests by seed first: the summary of the union of shards is
//! the summary of the unsharded sweep, bit for bit.
//!
//! ```text
//! success_rate = #{success} / runs          curve(t) = mean over runs with a value at t
//! pooled miscoverage = mean over streams of sum_k misses_k / sum_k scored_k
//! max gap = max_k | mean_s realized_s(k) - a_k |
//! ```

use crate::{RunReport, SamplingError};
use serde::{Deserialize, Serialize};

/// What a summary needs of one closed-loop run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunDigest {
    /// The planner's name (`acp-rrt`, `rrt`).
    pub planner: String,
    /// The run's seed.
    pub seed: u64,
    /// Reached the goal without a collision.
    pub success: bool,
    /// Reached the goal.
    pub reached: bool,
    /// Steps in collision.
    pub collisions: usize,
    /// Steps executed.
    pub steps: usize,
    /// Smallest clearance to a true obstacle (infinite with nothing to clear, e.g. a run that
    /// starts in the goal: written `null` in JSON, and read back as infinite).
    #[serde(deserialize_with = "null_is_infinite")]
    pub min_clearance: f64,
    /// Whether the gate switched to ACP.
    pub gate_switched: bool,
    /// Steps per guarantee label: full, wait, degraded, escape, stuck, post-hoc failed.
    pub guarantees: [usize; 6],
    /// Realised miscoverage of the regions used, pooled over horizons.
    pub used_miscoverage: Option<f64>,
    /// Mean replan time, ms (absent without timings).
    pub mean_replan_ms: Option<f64>,
    /// Average node confidence per step.
    pub avg_node_confidence: Vec<Option<f64>>,
    /// Next-step confidence per step.
    pub next_step_confidence: Vec<f64>,
}

impl From<&RunReport> for RunDigest {
    fn from(r: &RunReport) -> Self {
        let g = &r.guarantees;
        Self {
            planner: serde_json::to_value(r.planner)
                .ok()
                .and_then(|v| v.as_str().map(str::to_string))
                .unwrap_or_default(),
            seed: r.seed,
            success: r.success,
            reached: r.reached,
            collisions: r.collisions,
            steps: r.steps,
            min_clearance: r.min_clearance,
            gate_switched: r.gate.switched_at.is_some(),
            guarantees: [
                g.full,
                g.wait,
                g.degraded,
                g.escape,
                g.stuck,
                g.posthoc_failed,
            ],
            used_miscoverage: r.miscoverage.used.pooled,
            mean_replan_ms: r.replan_time.as_ref().map(|t| t.mean_ms),
            avg_node_confidence: r.avg_node_confidence.clone(),
            next_step_confidence: r.next_step_confidence.clone(),
        }
    }
}

fn bad(name: &str, value: &str, reason: String) -> SamplingError {
    SamplingError::BadParameter {
        name: name.into(),
        value: value.into(),
        reason,
    }
}

/// serde_json writes a non-finite `f64` as `null`; an infinite clearance is the only one a
/// digest holds.
fn null_is_infinite<'de, D: serde::Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
    Ok(Option::<f64>::deserialize(d)?.unwrap_or(f64::INFINITY))
}

fn mean(xs: impl Iterator<Item = f64>) -> Option<f64> {
    let (mut sum, mut n) = (0.0, 0usize);
    for x in xs {
        sum += x;
        n += 1;
    }
    (n > 0).then(|| sum / n as f64)
}

/// Mean steps per guarantee label.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct GuaranteeMeans {
    /// Full guarantee.
    pub full: Option<f64>,
    /// Checked waits.
    pub wait: Option<f64>,
    /// Degraded levels.
    pub degraded: Option<f64>,
    /// Escape steps.
    pub escape: Option<f64>,
    /// Stuck.
    pub stuck: Option<f64>,
    /// Post-hoc check failed (baseline).
    pub posthoc_failed: Option<f64>,
}

/// The summary of one planner's runs (the JSON of `results/rrt-eval/metrics.json`).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RunSummary {
    /// Runs summarised.
    pub runs: usize,
    /// Fraction reaching the goal without a collision.
    pub success_rate: f64,
    /// Fraction with a collision.
    pub collision_rate: f64,
    /// Fraction reaching the goal.
    pub reach_rate: f64,
    /// Mean number of steps in collision.
    pub mean_collision_steps: Option<f64>,
    /// Mean steps of the runs that reached the goal.
    pub mean_steps_when_reached: Option<f64>,
    /// Mean of the smallest clearance.
    pub mean_min_clearance: Option<f64>,
    /// Fraction of runs where the gate switched.
    pub gate_switch_rate: f64,
    /// Mean steps per guarantee label.
    pub steps_by_guarantee: GuaranteeMeans,
    /// Mean realised miscoverage of the used regions.
    pub realized_miscoverage_used: Option<f64>,
    /// Mean replan time, ms.
    pub mean_replan_ms: Option<f64>,
    /// Mean average-node confidence per step.
    pub avg_node_confidence_curve: Vec<Option<f64>>,
    /// Mean next-step confidence per step.
    pub next_step_confidence_curve: Vec<Option<f64>>,
}

impl RunSummary {
    /// Summarises runs (in seed order, whatever order they come in).
    ///
    /// # Errors
    /// [`SamplingError::BadParameter`] for no runs or two runs with the same seed.
    pub fn of(runs: &[RunDigest]) -> Result<Self, SamplingError> {
        let mut runs: Vec<&RunDigest> = runs.iter().collect();
        runs.sort_by_key(|r| r.seed);
        if runs.is_empty() {
            return Err(bad("runs", "0", "no runs to summarise".into()));
        }
        if let Some(w) = runs.windows(2).find(|w| w[0].seed == w[1].seed) {
            return Err(bad(
                "seed",
                &w[0].seed.to_string(),
                "appears twice in the runs".into(),
            ));
        }
        let n = runs.len() as f64;
        let frac = |f: &dyn Fn(&RunDigest) -> bool| runs.iter().filter(|r| f(r)).count() as f64 / n;
        // the curves are as long as the longest recorded one (a digest read from a file may
        // claim any `steps`; its curves are what it holds)
        let longest = runs
            .iter()
            .map(|r| {
                r.avg_node_confidence
                    .len()
                    .max(r.next_step_confidence.len())
            })
            .max()
            .unwrap_or(0);
        let g = |i: usize| mean(runs.iter().map(|r| r.guarantees[i] as f64));
        Ok(Self {
            runs: runs.len(),
            success_rate: frac(&|r| r.success),
            collision_rate: frac(&|r| r.collisions > 0),
            reach_rate: frac(&|r| r.reached),
            mean_collision_steps: mean(runs.iter().map(|r| r.collisions as f64)),
            mean_steps_when_reached: mean(
                runs.iter().filter(|r| r.reached).map(|r| r.steps as f64),
            ),
            mean_min_clearance: mean(runs.iter().map(|r| r.min_clearance)),
            gate_switch_rate: frac(&|r| r.gate_switched),
            steps_by_guarantee: GuaranteeMeans {
                full: g(0),
                wait: g(1),
                degraded: g(2),
                escape: g(3),
                stuck: g(4),
                posthoc_failed: g(5),
            },
            realized_miscoverage_used: mean(runs.iter().filter_map(|r| r.used_miscoverage)),
            mean_replan_ms: mean(runs.iter().filter_map(|r| r.mean_replan_ms)),
            avg_node_confidence_curve: (0..longest)
                .map(|t| {
                    mean(
                        runs.iter()
                            .filter_map(|r| r.avg_node_confidence.get(t).copied().flatten()),
                    )
                })
                .collect(),
            next_step_confidence_curve: (0..longest)
                .map(|t| {
                    mean(
                        runs.iter()
                            .filter_map(|r| r.next_step_confidence.get(t).copied()),
                    )
                })
                .collect(),
        })
    }
}

/// What a summary needs of one coverage stream ([`crate::run_conformal_stream`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StreamDigest {
    /// The stream's seed.
    pub seed: u64,
    /// Realised miscoverage per horizon of the regions ACP issued.
    pub acp: Vec<Option<f64>>,
    /// The same of calibrated-only CP.
    pub calibrated_only: Vec<Option<f64>>,
    /// The same of the regions used.
    pub active: Vec<Option<f64>>,
    /// Pooled over horizons: ACP, calibrated-only, used.
    pub pooled: [Option<f64>; 3],
    /// Whether the gate switched.
    pub gate_switched: bool,
}

impl StreamDigest {
    /// The digest of a stream's reports.
    pub fn new(seed: u64, m: &crate::MiscoverageReport, gate: &crate::GateReport) -> Self {
        Self {
            seed,
            acp: m.issued.realized.clone(),
            calibrated_only: m.calibrated_only.realized.clone(),
            active: m.used.realized.clone(),
            pooled: [m.issued.pooled, m.calibrated_only.pooled, m.used.pooled],
            gate_switched: gate.switched_at.is_some(),
        }
    }
}

/// Per horizon means of the streams.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PerHorizon {
    /// ACP's issued regions.
    pub acp: Vec<Option<f64>>,
    /// Calibrated-only CP.
    pub calibrated_only: Vec<Option<f64>>,
    /// The regions used.
    pub active: Vec<Option<f64>>,
}

/// Coverage under shift over many streams.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct StreamSummary {
    /// Streams summarised.
    pub streams: usize,
    /// The per-horizon target miscoverages.
    pub horizon_targets: Vec<f64>,
    /// Mean pooled realised miscoverage of ACP.
    pub pooled_acp: Option<f64>,
    /// The same of calibrated-only CP.
    pub pooled_calibrated_only: Option<f64>,
    /// The same of the regions used.
    pub pooled_active: Option<f64>,
    /// `max_k |mean realized(k) - a_k|` of ACP.
    pub max_abs_gap_acp_over_horizons: f64,
    /// The same of calibrated-only CP.
    pub max_abs_gap_calibrated_over_horizons: f64,
    /// Fraction of streams where the gate switched.
    pub gate_switch_rate: f64,
    /// Per-horizon means.
    pub per_horizon: PerHorizon,
}

impl StreamSummary {
    /// Summarises streams (in seed order) against the per-horizon targets.
    ///
    /// # Errors
    /// [`SamplingError::BadParameter`] for no streams, repeated seeds or streams whose horizon count
    /// is not the targets'.
    pub fn of(streams: &[StreamDigest], targets: &[f64]) -> Result<Self, SamplingError> {
        let mut s: Vec<&StreamDigest> = streams.iter().collect();
        s.sort_by_key(|d| d.seed);
        if s.is_empty() {
            return Err(bad("streams", "0", "no streams to summarise".into()));
        }
        if let Some(w) = s.windows(2).find(|w| w[0].seed == w[1].seed) {
            return Err(bad(
                "seed",
                &w[0].seed.to_string(),
                "appears twice in the streams".into(),
            ));
        }
        if let Some(d) = s.iter().find(|d| {
            d.acp.len() != targets.len()
                || d.calibrated_only.len() != targets.len()
                || d.active.len() != targets.len()
        }) {
            return Err(bad(
                "horizons",
                &d.acp.len().to_string(),
                format!(
                    "stream seed {} does not match the {} targets",
                    d.seed,
                    targets.len()
                ),
            ));
        }
        let per = |pick: &dyn Fn(&StreamDigest) -> &Vec<Option<f64>>| -> Vec<Option<f64>> {
            (0..targets.len())
                .map(|k| mean(s.iter().filter_map(|d| pick(d)[k])))
                .collect()
        };
        let acp = per(&|d| &d.acp);
        let cal = per(&|d| &d.calibrated_only);
        let active = per(&|d| &d.active);
        let worst = |v: &[Option<f64>]| {
            v.iter()
                .zip(targets)
                .filter_map(|(x, t)| x.map(|x| (x - t).abs()))
                .fold(0.0_f64, f64::max)
        };
        Ok(Self {
            streams: s.len(),
            horizon_targets: targets.to_vec(),
            pooled_acp: mean(s.iter().filter_map(|d| d.pooled[0])),
            pooled_calibrated_only: mean(s.iter().filter_map(|d| d.pooled[1])),
            pooled_active: mean(s.iter().filter_map(|d| d.pooled[2])),
            max_abs_gap_acp_over_horizons: worst(&acp),
            max_abs_gap_calibrated_over_horizons: worst(&cal),
            gate_switch_rate: s.iter().filter(|d| d.gate_switched).count() as f64 / s.len() as f64,
            per_horizon: PerHorizon {
                acp,
                calibrated_only: cal,
                active,
            },
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn run(seed: u64, success: bool, steps: usize, conf: &[Option<f64>]) -> RunDigest {
        RunDigest {
            planner: "acp-rrt".into(),
            seed,
            success,
            reached: success,
            collisions: usize::from(!success),
            steps,
            min_clearance: seed as f64,
            gate_switched: seed == 0,
            guarantees: [steps, 0, 0, 0, 0, 0],
            used_miscoverage: Some(0.1),
            mean_replan_ms: None,
            avg_node_confidence: conf.to_vec(),
            next_step_confidence: vec![0.9; steps],
        }
    }

    #[test]
    fn run_summary_rates_and_curves() {
        let runs = [
            run(0, true, 2, &[Some(1.0), Some(0.5)]),
            run(1, false, 3, &[Some(0.0), None, Some(0.25)]),
        ];
        let s = RunSummary::of(&runs).unwrap();
        assert_eq!(s.runs, 2);
        assert_eq!(
            (s.success_rate, s.collision_rate, s.reach_rate),
            (0.5, 0.5, 0.5)
        );
        assert_eq!(s.mean_steps_when_reached, Some(2.0));
        assert_eq!(s.mean_min_clearance, Some(0.5));
        assert_eq!(s.gate_switch_rate, 0.5);
        assert_eq!(
            s.avg_node_confidence_curve,
            vec![Some(0.5), Some(0.5), Some(0.25)]
        );
        assert_eq!(s.next_step_confidence_curve[2], Some(0.9));
        assert_eq!(s.steps_by_guarantee.full, Some(2.5));
        assert_eq!(s.mean_replan_ms, None);
    }

    #[test]
    fn run_summary_ignores_order_and_refuses_duplicates() {
        let a = run(0, true, 2, &[Some(0.1), Some(0.2)]);
        let b = run(5, false, 4, &[Some(0.3), None, None, Some(0.7)]);
        let c = run(9, true, 1, &[Some(0.35)]);
        let fwd = RunSummary::of(&[a.clone(), b.clone(), c.clone()]).unwrap();
        let rev = RunSummary::of(&[c, b, a.clone()]).unwrap();
        assert_eq!(fwd, rev);
        assert!(RunSummary::of(&[a.clone(), a]).is_err());
        assert!(RunSummary::of(&[]).is_err());
    }

    #[test]
    fn a_digest_claiming_huge_steps_sizes_no_curve_by_them() {
        // read from a file, a digest may claim any `steps` (1e15 allocated petabytes before)
        let mut huge = run(0, true, 2, &[Some(1.0), Some(0.5)]);
        huge.steps = 1_000_000_000_000_000;
        let s = RunSummary::of(&[huge, run(1, true, 3, &[None, None, Some(0.25)])]).unwrap();
        assert_eq!(
            s.avg_node_confidence_curve,
            vec![Some(1.0), Some(0.5), Some(0.25)]
        );
        assert_eq!(s.next_step_confidence_curve.len(), 3);
    }

    #[test]
    fn digest_round_trips_through_a_json_line() {
        let a = run(3, true, 2, &[None, Some(0.123456789012345)]);
        let line = serde_json::to_string(&a).unwrap();
        assert!(!line.contains('\n'));
        assert_eq!(serde_json::from_str::<RunDigest>(&line).unwrap(), a);
        // a run that starts in the goal has nothing to clear: null in JSON, infinite back
        let mut b = a.clone();
        b.min_clearance = f64::INFINITY;
        let line = serde_json::to_string(&b).unwrap();
        assert!(line.contains("\"min_clearance\":null"), "{line}");
        assert_eq!(serde_json::from_str::<RunDigest>(&line).unwrap(), b);
    }

    #[test]
    fn every_float_of_a_digest_comes_back_to_the_bit() {
        // the merge of a sharded sweep parses its JSON lines: serde_json's default parser was
        // one ulp off for about a tenth of doubles (0.09999999999999999 read back as 0.1), so
        // merged summaries could differ from one run's in the last bits
        let mut state = 0x9E37_79B9_7F4A_7C15u64;
        for _ in 0..20_000 {
            state = state
                .wrapping_mul(6_364_136_223_846_793_005)
                .wrapping_add(1_442_695_040_888_963_407);
            let x = (state >> 11) as f64 / (1u64 << 53) as f64;
            let mut a = run(3, true, 2, &[None, Some(x)]);
            a.min_clearance = x * 1e3;
            let line = serde_json::to_string(&a).unwrap();
            let back = serde_json::from_str::<RunDigest>(&line).unwrap();
            assert_eq!(
                back.min_clearance.to_bits(),
                a.min_clearance.to_bits(),
                "{line}"
            );
            assert_eq!(back, a, "{line}");
        }
    }

    #[test]
    fn stream_summary_gaps() {
        let d = |seed, x: f64| StreamDigest {
            seed,
            acp: vec![Some(x), Some(0.1)],
            calibrated_only: vec![Some(0.3), None],
            active: vec![Some(x), Some(0.1)],
            pooled: [Some(x), Some(0.3), None],
            gate_switched: seed == 1,
        };
        let s = StreamSummary::of(&[d(1, 0.2), d(0, 0.0)], &[0.1, 0.1]).unwrap();
        assert_eq!(s.per_horizon.acp, vec![Some(0.1), Some(0.1)]);
        assert!(s.max_abs_gap_acp_over_horizons < 1e-12);
        assert!((s.max_abs_gap_calibrated_over_horizons - 0.2).abs() < 1e-12);
        assert_eq!(s.per_horizon.calibrated_only[1], None);
        assert_eq!(s.pooled_active, None);
        assert_eq!(s.gate_switch_rate, 0.5);
        assert!(StreamSummary::of(&[d(0, 0.1)], &[0.1]).is_err());
    }
}
