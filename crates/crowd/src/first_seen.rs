//! The normalized score's scale: a pedestrian seen for the first time is forecast much worse
//! than the others, so its error is counted in units of its own scale.
//!
//! A pedestrian observed at one position only has no velocity yet and is forecast standing
//! ([`ForecastKind::Standing`]); walking on at 1.3 m/s, it is the worst-predicted pedestrian
//! at most steps where one is present. The max score `R_t(h)` then sets one radius from its
//! error around *every* pedestrian: on ZARA1 (constant velocity, every step of the scene) the
//! 90% quantile of the per-step largest error at `h = 4` is 2.52 m among first-seen
//! pedestrians and 0.76 m among the others, and the max over both, 1.71 m, is the radius all
//! of them get. The normalized score ([`CrowdScore::Normalized`](crate::CrowdScore)) divides a
//! first-seen pedestrian's error by a scale `rho(h)` fixed before the run:
//!
//! ```text
//! R_t(h) = max_i e_i(h) / s_i(h),    s_i(h) = rho(h) if i was forecast standing at t, else 1
//! region of horizon h:  every pedestrian i within s_i(h) r_t(h) of its forecast
//! ```
//!
//! `R_t(h) <= r_t(h)` exactly when every pedestrian is inside its own region, so the region
//! family covers with the same guarantee as the max score's (a normalized nonconformity score:
//! any scale fixed before the scores are seen keeps split conformal's `1 - a`, and ACP's
//! time-average bound does not depend on the score). Only the regions' shape changes: smaller
//! around the pedestrians the predictor knows, larger around the first-seen ones.
//!
//! **The scale of a bundled scene** ([`first_seen_scale`]) is measured on the *other* four
//! scenes (leave-one-out), so a run never uses its own scene's errors:
//!
//! ```text
//! rho(h) = Q_{0.9}{ largest error at h among the first-seen pedestrians of a step }
//!        / Q_{0.9}{ largest error at h among the other pedestrians of a step }
//! ```
//!
//! over every frame of the four scenes' tracks, constant velocity from at most 8 positions,
//! `Q_{0.9}` the empirical quantile (rank `ceil(0.9 m)`). [`FirstSeenErrors`] measures it on
//! any crowd; a test recomputes the table from the bundled tracks.

use crate::conformal::matched_forecasts;
use crate::crowd::{Crowd, ForecastKind};
use crate::error::{CrowdError, Result};
use crate::protocol::{FRAMES_PER_STEP, HORIZON, OBSERVE};
use cpnav_conformal::Miscoverage;
use cpnav_predict::{ConstantVelocity, PredictionSource, Scene};

/// `rho(h)`, `[h - 1]`, of each bundled scene: [`FirstSeenErrors::scale`] at `a = 0.1` over
/// the other four scenes (module docs), rounded to 3 decimals.
pub const FIRST_SEEN_SCALE: [(Scene, [f64; HORIZON]); 5] = [
    (
        Scene::Eth,
        [
            3.097, 3.059, 2.853, 2.624, 2.461, 2.305, 2.203, 2.108, 2.041, 1.965, 1.930, 1.879,
        ],
    ),
    (
        Scene::Hotel,
        [
            3.749, 3.834, 3.713, 3.520, 3.349, 3.233, 3.137, 3.040, 2.967, 2.878, 2.821, 2.739,
        ],
    ),
    (
        Scene::Univ,
        [
            4.094, 4.353, 4.330, 4.113, 3.960, 3.852, 3.711, 3.638, 3.562, 3.453, 3.316, 3.249,
        ],
    ),
    (
        Scene::Zara1,
        [
            3.639, 3.798, 3.682, 3.501, 3.340, 3.235, 3.108, 3.018, 2.947, 2.871, 2.799, 2.727,
        ],
    ),
    (
        Scene::Zara2,
        [
            3.613, 3.786, 3.703, 3.564, 3.421, 3.306, 3.167, 3.053, 3.008, 2.909, 2.844, 2.755,
        ],
    ),
];

/// The scale `rho(h)`, `[h - 1]`, of a first-seen pedestrian on `scene` ([`FIRST_SEEN_SCALE`]).
///
/// ```
/// use cpnav_crowd::first_seen_scale;
/// use cpnav_predict::Scene;
/// let rho = first_seen_scale(Scene::Zara1);
/// assert_eq!(rho.len(), 12);
/// // a first-seen pedestrian's error is 2.7 to 3.8 times the others' on the other scenes
/// assert!(rho.iter().all(|&r| (2.7..3.9).contains(&r)));
/// ```
pub fn first_seen_scale(scene: Scene) -> [f64; HORIZON] {
    FIRST_SEEN_SCALE
        .iter()
        .find(|(s, _)| *s == scene)
        .map_or([1.0; HORIZON], |(_, rho)| *rho)
}

/// Checks a scale for the normalized score: one finite value `> 0` per horizon `1..=horizon`.
///
/// # Errors
/// [`CrowdError::BadParameter`] naming `first-seen scale`.
pub(crate) fn check_scale(scale: &[f64], horizon: usize) -> Result<()> {
    if scale.len() != horizon {
        return Err(CrowdError::bad(
            "first-seen scale",
            scale.len(),
            format!("must hold one value per horizon, {horizon}"),
        ));
    }
    if let Some(&bad) = scale.iter().find(|&&r| !(r.is_finite() && r > 0.0)) {
        return Err(CrowdError::bad(
            "first-seen scale",
            bad,
            "every value must be finite and > 0",
        ));
    }
    Ok(())
}

/// The largest forecast error of every step, per horizon, among the first-seen pedestrians
/// and among the others (module docs).
#[derive(Debug, Clone, PartialEq)]
pub struct FirstSeenErrors {
    /// `[h - 1]`: one value per step with a first-seen pedestrian present at `t + h`.
    pub first_seen: Vec<Vec<f64>>,
    /// `[h - 1]`: one value per step with another pedestrian present at `t + h`.
    pub others: Vec<Vec<f64>>,
}

impl FirstSeenErrors {
    /// None yet, over horizons `1..=horizon`.
    pub fn new(horizon: usize) -> Self {
        FirstSeenErrors {
            first_seen: vec![Vec::new(); horizon],
            others: vec![Vec::new(); horizon],
        }
    }

    /// The errors of constant velocity (from at most 8 positions, as the protocol's
    /// predictors) at every frame of `crowd`'s tracks, over the protocol's 12 horizons.
    ///
    /// # Errors
    /// A forecast's failure (none for constant velocity on readable tracks).
    pub fn measure(crowd: &Crowd) -> Result<Self> {
        let source = PredictionSource::Model {
            predictor: &ConstantVelocity,
            observe: OBSERVE,
        };
        let mut out = Self::new(HORIZON);
        for frame in crowd.tracks().frames() {
            let forecasts = crowd.forecast(source, frame, HORIZON)?;
            for h in 1..=HORIZON {
                let Some(at) = frame.checked_add(FRAMES_PER_STEP * h as i64) else {
                    continue;
                };
                let truth = crowd.pedestrians(at);
                let (mut first, mut other) = (None::<f64>, None::<f64>);
                for (f, p, q) in matched_forecasts(&forecasts, truth, h) {
                    let e = (p[0] - q[0]).hypot(p[1] - q[1]);
                    let slot = if f.kind == ForecastKind::Standing {
                        &mut first
                    } else {
                        &mut other
                    };
                    *slot = Some(slot.map_or(e, |m| m.max(e)));
                }
                out.first_seen[h - 1].extend(first);
                out.others[h - 1].extend(other);
            }
        }
        Ok(out)
    }

    /// Adds `other`'s errors (horizons beyond `self`'s are dropped).
    pub fn merge(&mut self, other: &FirstSeenErrors) {
        for (mine, theirs) in self.first_seen.iter_mut().zip(&other.first_seen) {
            mine.extend_from_slice(theirs);
        }
        for (mine, theirs) in self.others.iter_mut().zip(&other.others) {
            mine.extend_from_slice(theirs);
        }
    }

    /// `rho(h)`, `[h - 1]`: the ratio of the two empirical `1 - a` quantiles (module docs).
    ///
    /// # Errors
    /// [`CrowdError::BadParameter`] for a horizon with no error of a kind, or whose others'
    /// quantile is 0 (no ratio).
    pub fn scale(&self, a: Miscoverage) -> Result<Vec<f64>> {
        let quantile = |v: &[f64]| {
            let mut v = v.to_vec();
            let k = a.empirical_rank(v.len()).clamp(1, v.len()) - 1;
            *v.select_nth_unstable_by(k, f64::total_cmp).1
        };
        self.first_seen
            .iter()
            .zip(&self.others)
            .enumerate()
            .map(|(k, (first, other))| {
                if first.is_empty() || other.is_empty() {
                    return Err(CrowdError::bad(
                        "first-seen errors",
                        k + 1,
                        "a horizon needs errors of first-seen and of other pedestrians",
                    ));
                }
                let below = quantile(other);
                if below <= 0.0 {
                    return Err(CrowdError::bad(
                        "first-seen errors",
                        k + 1,
                        "the other pedestrians' quantile is 0 at this horizon",
                    ));
                }
                Ok(quantile(first) / below)
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_scale_needs_one_positive_finite_value_per_horizon() {
        assert!(check_scale(&[1.0; 12], 12).is_ok());
        for (scale, needle) in [
            (vec![1.0; 11], "one value per horizon"),
            (vec![0.0; 12], "finite and > 0"),
            (vec![f64::NAN; 12], "finite and > 0"),
            (vec![f64::INFINITY; 12], "finite and > 0"),
        ] {
            let e = check_scale(&scale, 12).unwrap_err().to_string();
            assert!(e.contains(needle), "{e}");
        }
    }

    #[test]
    fn the_scale_is_the_ratio_of_the_two_quantiles_and_refuses_what_has_none() {
        let a = Miscoverage::new(0.5).expect("a");
        let errors = FirstSeenErrors {
            first_seen: vec![vec![4.0, 2.0, 6.0], vec![1.0]],
            others: vec![vec![1.0, 3.0], vec![0.0]],
        };
        // rank ceil(0.5 m): 4.0 of {2, 4, 6} over 1.0 of {1, 3}
        let e = errors.scale(a).unwrap_err().to_string();
        assert!(e.contains("quantile is 0"), "{e}");
        let mut errors = errors;
        errors.others[1] = vec![0.5];
        assert_eq!(errors.scale(a).expect("scale"), vec![4.0, 2.0]);
        errors.first_seen[1].clear();
        let e = errors.scale(a).unwrap_err().to_string();
        assert!(e.contains("needs errors of first-seen"), "{e}");
    }
}
