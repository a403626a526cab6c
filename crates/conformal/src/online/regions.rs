//! The per-horizon regions of the online methods (see the module docs of `online`).

use super::{AcpBase, AcpSettings, PidSettings, bad};
use crate::error::Result;
use crate::miscoverage::Miscoverage;
use crate::sorted::SortedScores;

/// One region of one horizon at one target miscoverage: a radius that learns from feedback.
///
/// The extension point of [`super::OnlineConformal`]: implement it for another method.
pub trait OnlineRegion: std::fmt::Debug + Send {
    /// The radius to hand out now; `base` is the caller's ACP base (NaN when not set), which
    /// only [`AcpBase::External`] regions read.
    fn radius_with(&self, base: f64) -> f64;
    /// Feedback: a score whose truth now exists, and the radius that was issued for it.
    ///
    /// # Errors
    /// A region may refuse a bad score; the built-in regions refuse a score that is not
    /// finite and `>= 0` and an issued radius that is NaN or negative ([`check_feedback`]),
    /// and then change nothing.
    fn update(&mut self, score: f64, issued: f64) -> Result<()>;
    /// A calibration score (historical or warm-up data, no region was issued for it).
    ///
    /// # Errors
    /// A region may refuse a bad score; the built-in regions refuse one that is not finite
    /// and `>= 0`, and then change nothing.
    fn calibrate(&mut self, score: f64) -> Result<()>;
    /// The calibration scores seen so far.
    fn calibration_scores(&self) -> Vec<f64>;
    /// This region as ACP, if it is one.
    fn as_acp(&self) -> Option<&AcpRegion> {
        None
    }
}

/// The checks the built-in regions make on what reaches them directly (through
/// [`super::OnlineConformal`] the scores are checked before): `score` finite and `>= 0`,
/// `issued` `>= 0` (infinite allowed: it never errs).
///
/// # Errors
/// [`crate::ConformalError::BadParameter`] naming `score` or `issued`.
pub fn check_feedback(score: f64, issued: f64) -> Result<()> {
    check_score(score)?;
    if issued.is_nan() || issued < 0.0 {
        return Err(bad("issued", issued, "must be >= 0 (infinite allowed)"));
    }
    Ok(())
}

fn check_score(score: f64) -> Result<()> {
    if score.is_finite() && score >= 0.0 {
        Ok(())
    } else {
        Err(bad("score", score, "must be finite and >= 0"))
    }
}

/// Split conformal: the quantile of the calibration scores; feedback changes nothing.
#[derive(Debug, Clone, PartialEq)]
pub struct SplitRegion {
    target: Miscoverage,
    calibration: SortedScores,
}

impl SplitRegion {
    /// A region at miscoverage `target` with no calibration scores yet (radius infinite).
    pub fn new(target: Miscoverage) -> Self {
        SplitRegion {
            target,
            calibration: SortedScores::default(),
        }
    }
}

impl OnlineRegion for SplitRegion {
    fn radius_with(&self, _base: f64) -> f64 {
        self.calibration.quantile(self.target)
    }
    fn update(&mut self, score: f64, issued: f64) -> Result<()> {
        check_feedback(score, issued)
    }
    fn calibrate(&mut self, score: f64) -> Result<()> {
        check_score(score)?;
        self.calibration.insert(score);
        Ok(())
    }
    fn calibration_scores(&self) -> Vec<f64> {
        self.calibration.to_vec()
    }
}

/// Gibbs and Candes' ACI: the quantile of every known score at the working miscoverage `a_t`,
/// `a_{t+1} = a_t + step (a - err_t)` with `err_t` the error of the issued radius.
#[derive(Debug, Clone, PartialEq)]
pub struct AciRegion {
    /// The target `a` (`a_t` starts there; while it is still there the rank is exact).
    target: Miscoverage,
    step: f64,
    working: f64,
    known: SortedScores,
    calibration: usize,
}

impl AciRegion {
    /// A region at miscoverage `target` with step `step`.
    ///
    /// # Errors
    /// A step that is not finite and `> 0`.
    pub fn new(target: Miscoverage, step: f64) -> Result<Self> {
        if !(step.is_finite() && step > 0.0) {
            return Err(bad("step", step, "must be finite and > 0"));
        }
        Ok(AciRegion {
            target,
            step,
            working: target.value(),
            known: SortedScores::default(),
            calibration: 0,
        })
    }

    /// The working miscoverage `a_t`.
    pub fn working_miscoverage(&self) -> f64 {
        self.working
    }
}

impl OnlineRegion for AciRegion {
    fn radius_with(&self, _base: f64) -> f64 {
        self.known.quantile_at(self.working, self.target)
    }
    fn update(&mut self, score: f64, issued: f64) -> Result<()> {
        check_feedback(score, issued)?;
        let err = if score > issued { 1.0 } else { 0.0 };
        self.working += self.step * (self.target.value() - err);
        self.known.insert(score);
        Ok(())
    }
    fn calibrate(&mut self, score: f64) -> Result<()> {
        check_score(score)?;
        self.known.insert(score);
        self.calibration += 1;
        Ok(())
    }
    fn calibration_scores(&self) -> Vec<f64> {
        self.known.to_vec()
    }
}

/// The paper's calibration-free ACP: radius `lambda * base`,
/// `lambda <- clip(lambda exp(step (e - a)))` with `e` the error of the issued radius.
#[derive(Debug, Clone, PartialEq)]
pub struct AcpRegion {
    target: Miscoverage,
    settings: AcpSettings,
    log_lambda: f64,
    log_lambda0: f64,
    calibration: SortedScores,
    known: SortedScores,
    /// The latest known scores, oldest first (for [`AcpBase::Window`]).
    recent: std::collections::VecDeque<f64>,
    /// The same scores, sorted (the windowed base's quantile without a sort per radius).
    recent_sorted: SortedScores,
    steps: usize,
    errors: usize,
    /// Sum of the parts of `step (e - a)` that the clip removed.
    clipped: f64,
}

impl AcpRegion {
    /// A region at miscoverage `target`.
    ///
    /// # Errors
    /// `step` not finite and `> 0`, bounds not `0 < min <= max` finite, `lambda0` outside them.
    pub fn new(target: Miscoverage, settings: AcpSettings) -> Result<Self> {
        let s = settings;
        if !(s.step.is_finite() && s.step > 0.0) {
            return Err(bad("step", s.step, "must be finite and > 0"));
        }
        if !(s.lambda_min.is_finite() && s.lambda_min > 0.0) {
            return Err(bad("lambda_min", s.lambda_min, "must be finite and > 0"));
        }
        if !(s.lambda_max.is_finite() && s.lambda_max >= s.lambda_min) {
            return Err(bad(
                "lambda_max",
                s.lambda_max,
                "must be finite and >= lambda_min",
            ));
        }
        if !(s.lambda0 >= s.lambda_min && s.lambda0 <= s.lambda_max) {
            return Err(bad(
                "lambda0",
                s.lambda0,
                "must lie in [lambda_min, lambda_max]",
            ));
        }
        if let AcpBase::Window(n) = s.base
            && n < target.min_samples()
        {
            // a window this small never holds enough scores for a finite quantile
            return Err(bad(
                "window",
                n as f64,
                "holds too few scores for a finite quantile at the target (at least ceil(1/a) - 1)",
            ));
        }
        Ok(AcpRegion {
            target,
            settings,
            log_lambda: s.lambda0.ln(),
            log_lambda0: s.lambda0.ln(),
            calibration: SortedScores::default(),
            known: SortedScores::default(),
            recent: std::collections::VecDeque::new(),
            recent_sorted: SortedScores::default(),
            steps: 0,
            errors: 0,
            clipped: 0.0,
        })
    }

    /// The current `lambda`.
    pub fn lambda(&self) -> f64 {
        self.log_lambda.exp()
    }

    /// The base the region multiplies now (`external` is the caller's, for
    /// [`AcpBase::External`]).
    pub fn base(&self, external: f64) -> f64 {
        match self.settings.base {
            AcpBase::Calibrated => self.calibration.quantile(self.target),
            AcpBase::Running => self.known.quantile(self.target),
            AcpBase::Window(_) => self.recent_sorted.quantile(self.target),
            AcpBase::External => external,
        }
    }

    fn remember(&mut self, score: f64) {
        match self.settings.base {
            AcpBase::Running => self.known.insert(score),
            AcpBase::Window(n) => {
                self.recent.push_back(score);
                self.recent_sorted.insert(score);
                while self.recent.len() > n.max(1) {
                    if let Some(old) = self.recent.pop_front() {
                        self.recent_sorted.remove(old);
                    }
                }
            }
            AcpBase::Calibrated | AcpBase::External => {}
        }
    }

    /// Updates so far.
    pub fn steps(&self) -> usize {
        self.steps
    }

    /// `mean(e)` so far (0 before the first update).
    pub fn realized_miscoverage(&self) -> f64 {
        if self.steps == 0 {
            0.0
        } else {
            self.errors as f64 / self.steps as f64
        }
    }

    /// The exact identity of the time average: `mean(e) - a = (ln lambda_{T+1} - ln lambda_1
    /// + clipped) / (step T)`, returned as its right-hand side (0 before the first update).
    pub fn identity_rhs(&self) -> f64 {
        if self.steps == 0 {
            return 0.0;
        }
        (self.log_lambda - self.log_lambda0 + self.clipped)
            / (self.settings.step * self.steps as f64)
    }

    /// What the clip removed from the updates so far (0 if `lambda` never hit a bound).
    pub fn clipped(&self) -> f64 {
        self.clipped
    }

    /// The deterministic bound `ln(lambda_max / lambda_min) / (step T)` on `|mean(e) - a|`
    /// after `T` updates, valid for any score sequence as long as `lambda` was never clipped.
    pub fn miscoverage_bound(&self, t: usize) -> f64 {
        let s = &self.settings;
        (s.lambda_max / s.lambda_min).ln() / (s.step * t.max(1) as f64)
    }
}

impl OnlineRegion for AcpRegion {
    fn radius_with(&self, base: f64) -> f64 {
        let b = self.base(base);
        if b.is_infinite() {
            return f64::INFINITY;
        }
        self.lambda() * b
    }
    fn update(&mut self, score: f64, issued: f64) -> Result<()> {
        check_feedback(score, issued)?;
        let e = if score > issued { 1.0 } else { 0.0 };
        let s = &self.settings;
        let step = s.step * (e - self.target.value());
        let (lo, hi) = (s.lambda_min.ln(), s.lambda_max.ln());
        let unclipped = self.log_lambda + step;
        let moved = unclipped.clamp(lo, hi);
        // only what the clip removed: `step - (moved - log_lambda)` also gathered the sum's
        // rounding (about 1e-17) on every update, so it was almost never exactly 0
        if moved != unclipped {
            self.clipped += step - (moved - self.log_lambda);
        }
        self.log_lambda = moved;
        self.steps += 1;
        self.errors += usize::from(e > 0.0);
        self.remember(score);
        Ok(())
    }
    fn calibrate(&mut self, score: f64) -> Result<()> {
        check_score(score)?;
        self.calibration.insert(score);
        self.remember(score);
        Ok(())
    }
    fn calibration_scores(&self) -> Vec<f64> {
        self.calibration.to_vec()
    }
    fn as_acp(&self) -> Option<&AcpRegion> {
        Some(self)
    }
}

/// Conformal PID control's quantile tracker with integrator (Angelopoulos, Candes and
/// Tibshirani 2023): `r = q_t + K_I tan(E_t ln t / (t C_sat))`, `q_{t+1} = q_t + eta (e_t - a)`,
/// `E_t = sum (e_i - a)`, with `eta` and `K_I` scaled by the calibrated quantile.
#[derive(Debug, Clone, PartialEq)]
pub struct PidRegion {
    target: Miscoverage,
    settings: PidSettings,
    calibration: SortedScores,
    /// `q_t`, started at the calibrated quantile when the first region is issued.
    tracked: Option<f64>,
    scale: f64,
    excess: f64,
    steps: usize,
}

impl PidRegion {
    /// A region at miscoverage `target`.
    ///
    /// # Errors
    /// `lr` or `k_i` negative or not finite, `c_sat` not finite and `> 0`.
    pub fn new(target: Miscoverage, settings: PidSettings) -> Result<Self> {
        if !(settings.lr.is_finite() && settings.lr >= 0.0) {
            return Err(bad("lr", settings.lr, "must be finite and >= 0"));
        }
        if !(settings.k_i.is_finite() && settings.k_i >= 0.0) {
            return Err(bad("k_i", settings.k_i, "must be finite and >= 0"));
        }
        if !(settings.c_sat.is_finite() && settings.c_sat > 0.0) {
            return Err(bad("c_sat", settings.c_sat, "must be finite and > 0"));
        }
        Ok(PidRegion {
            target,
            settings,
            calibration: SortedScores::default(),
            tracked: None,
            scale: f64::NAN,
            excess: 0.0,
            steps: 0,
        })
    }

    fn start(&self) -> (f64, f64) {
        match self.tracked {
            Some(q) => (q, self.scale),
            None => {
                let q = self.calibration.quantile(self.target);
                let scale = if q.is_finite() {
                    q
                } else {
                    self.calibration.last().unwrap_or(1.0)
                };
                (q, scale)
            }
        }
    }

    fn integrator(&self, scale: f64) -> f64 {
        let t = self.steps as f64;
        if self.steps < 2 || self.settings.k_i == 0.0 {
            return 0.0;
        }
        let arg = self.excess * t.ln() / (t * self.settings.c_sat);
        if arg.abs() >= std::f64::consts::FRAC_PI_2 {
            return f64::INFINITY.copysign(arg);
        }
        self.settings.k_i * scale * arg.tan()
    }
}

impl OnlineRegion for PidRegion {
    fn radius_with(&self, _base: f64) -> f64 {
        let (q, scale) = self.start();
        if !q.is_finite() {
            return f64::INFINITY;
        }
        (q + self.integrator(scale)).max(0.0)
    }
    fn update(&mut self, score: f64, issued: f64) -> Result<()> {
        check_feedback(score, issued)?;
        let (q, scale) = self.start();
        let e = if score > issued { 1.0 } else { 0.0 };
        let a = self.target.value();
        let q = if q.is_finite() {
            q + self.settings.lr * scale * (e - a)
        } else {
            q
        };
        self.tracked = Some(q);
        self.scale = scale;
        self.excess += e - a;
        self.steps += 1;
        Ok(())
    }
    fn calibrate(&mut self, score: f64) -> Result<()> {
        check_score(score)?;
        self.calibration.insert(score);
        Ok(())
    }
    fn calibration_scores(&self) -> Vec<f64> {
        self.calibration.to_vec()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::quantile::order_statistic;

    #[test]
    fn aci_starts_at_the_exact_split_quantile() {
        // 9 scores at a = 0.7: rank ceil(10 x 0.3) = 3, where the float product gives 4
        let a = Miscoverage::new(0.7).unwrap();
        let mut aci = AciRegion::new(a, 0.05).unwrap();
        let mut split = SplitRegion::new(a);
        for x in 1..=9 {
            aci.calibrate(f64::from(x)).unwrap();
            split.calibrate(f64::from(x)).unwrap();
        }
        assert_eq!(aci.radius_with(f64::NAN), 3.0);
        assert_eq!(aci.radius_with(f64::NAN), split.radius_with(f64::NAN));
        // after a covered score 0.5, a_t = 0.7 + 0.05 x 0.7 = 0.735: rank ceil(11 x 0.265) = 3
        // of 0.5, 1, 2, ...
        aci.update(0.5, 3.0).unwrap();
        assert_eq!(aci.radius_with(f64::NAN), 2.0);
    }

    #[test]
    fn the_windowed_base_is_the_quantile_of_the_latest_scores_sorted_afresh() {
        let a = Miscoverage::new(0.2).unwrap();
        let settings = AcpSettings {
            step: 0.05,
            lambda0: 1.0,
            lambda_min: 0.01,
            lambda_max: 100.0,
            base: AcpBase::Window(7),
        };
        let mut r = AcpRegion::new(a, settings).unwrap();
        // repeated values, so a removal must take one copy of the oldest, not every copy
        let stream: Vec<f64> = (0..200u64).map(|i| ((i * 37) % 11) as f64 / 4.0).collect();
        for (i, &x) in stream.iter().enumerate() {
            if i < 5 {
                r.calibrate(x).unwrap();
            } else {
                r.update(x, 1.0).unwrap();
            }
            let mut window: Vec<f64> = stream[i.saturating_sub(6)..=i].to_vec();
            window.sort_by(f64::total_cmp);
            let want = order_statistic(&window, a.rank(window.len())).to_f64();
            assert_eq!(
                r.base(f64::NAN).to_bits(),
                want.to_bits(),
                "after score {i}"
            );
        }
    }

    #[test]
    fn the_built_in_regions_refuse_bad_direct_input_and_change_nothing() {
        let a = Miscoverage::new(0.1).unwrap();
        let acp = |base| {
            let settings = AcpSettings {
                step: 0.05,
                lambda0: 1.0,
                lambda_min: 0.1,
                lambda_max: 10.0,
                base,
            };
            Box::new(AcpRegion::new(a, settings).unwrap()) as Box<dyn OnlineRegion>
        };
        let pid = PidSettings {
            lr: 0.1,
            k_i: 1.0,
            c_sat: 1.0,
        };
        let mut regions: Vec<Box<dyn OnlineRegion>> = vec![
            Box::new(SplitRegion::new(a)),
            Box::new(AciRegion::new(a, 0.05).unwrap()),
            acp(AcpBase::Calibrated),
            acp(AcpBase::Running),
            acp(AcpBase::Window(20)),
            Box::new(PidRegion::new(a, pid).unwrap()),
        ];
        for r in &mut regions {
            for x in 1..=30 {
                r.calibrate(f64::from(x) / 10.0).unwrap();
            }
            r.update(0.5, r.radius_with(f64::NAN)).unwrap();
            let before = format!("{r:?}");
            for bad in [f64::NAN, -1.0, f64::INFINITY, f64::NEG_INFINITY] {
                let e = r.calibrate(bad).unwrap_err().to_string();
                assert!(e.contains("score"), "{e}");
                let e = r.update(bad, 1.0).unwrap_err().to_string();
                assert!(e.contains("score"), "{e}");
            }
            for bad in [f64::NAN, -0.5, f64::NEG_INFINITY] {
                let e = r.update(1.0, bad).unwrap_err().to_string();
                assert!(e.contains("issued"), "{e}");
            }
            assert_eq!(format!("{r:?}"), before, "a refusal changed the region");
            // an infinite issued radius is a valid one: it never errs
            r.update(1.0, f64::INFINITY).unwrap();
        }
    }
}
