//! # cpnav-crowd
//!
//! A robot crossing real crowds: the crowd-navigation protocol of ECP-MPC (Shin, Lee and Yang,
//! *Egocentric Conformal Prediction for Safe and Efficient Navigation in Dynamic Cluttered
//! Environments*, 2025) on the ETH/UCY pedestrians, driven by the planners of Liang et al.,
//! *Time-aware Motion Planning in Dynamic Environments with Conformal Prediction* (L4DC 2026):
//! ACP-RRT (Sec. 3.2), the baseline RRT (Sec. 4.2) and receding-horizon CP-SIPP (Sec. 3.1.2)
//! with its confidence from the online conformal layer (Sec. 3.2.1: "the gate and ACP feed
//! SIPP").
//!
//! ## The protocol ([`protocol`])
//! Five scenes ([`SceneSpec`]: tracks, frame offset, start pose, goal, runs, step cap); steps of
//! 0.4 s; a 15-step warm-up in which the robot stands still; a unicycle of radius 0.4 m at
//! `|v| <= 0.8 m/s`, `|w| <= 0.7 rad/s`; replayed pedestrians of radius `1/sqrt 2`; a collision
//! whenever the robot centre is closer than `0.4 + 1/sqrt 2` to a pedestrian at a step; the goal
//! within 0.6 m. Metrics per run: collision ratio, exit time, infeasible ratio, realised
//! miscoverage ([`report`]).
//!
//! ## How a run works ([`run_crowd`])
//! 1. **Crowd** ([`Crowd`]): the scene's tracks, stepped at 10 frame ids; every present
//!    pedestrian is forecast 12 steps ahead ([`Crowd::forecast`]) by a predictor of
//!    `cpnav-predict` (constant velocity, the shipped LSTM trained without the scene) or a
//!    predictions file (Trajectron++), with counted fallbacks for short histories.
//! 2. **Conformal state** ([`CrowdConformal`]): one online region per horizon at the target
//!    miscoverage `a`, scored by
//!    ```text
//!    R_t(h) = max { |pred_i(t + h | t) - true_i(t + h)| : i predicted at t, present at t + h }
//!    ```
//!    with delayed feedback; by default the paper's calibration-free ACP ([`default_method`]);
//!    the gated pipeline (split until the exchangeability gate rejects, then ACP) is
//!    [`gate_method`]. With [`CrowdScore::Egocentric`], ECP-MPC's score instead
//!    ([`EgocentricConformal`]): how much closer the pedestrians came to a position than
//!    predicted, so every position ACP-MPC considers has its own radius. With
//!    [`CrowdScore::Normalized`] ([`first_seen`]), the max score with the error of a
//!    pedestrian seen only once divided by its scale `rho(h)`, measured on the other scenes:
//!    a normalized nonconformity score, with the same guarantee and smaller regions around
//!    the pedestrians the predictor knows.
//! 3. **Plan** ([`CrowdPlanner`]): ACP-RRT checks every motion against the forecasts inflated
//!    by `1/sqrt 2 + r_t(h)`; the baseline RRT plans on the raw forecasts and checks the margin
//!    afterwards; CP-SIPP searches the rasterised scene ([`SceneGrid`], [`plan_sipp_step`]) at
//!    confidence `1 - a` exactly equal to the online regions; ACP-MPC (an extension,
//!    [`plan_mpc_step`]) scores sampled command sequences of the unicycle itself against the
//!    same inflated forecasts. When no plan keeps the full margin, the degraded-operation
//!    policy of `cpnav-sampling` applies, labelled. The reference [`CrowdPlanner::EcpMpc`]
//!    ([`EcpMpc`]) is ECP-MPC as its public evaluation runs it, with its own regions (ACI per
//!    candidate on the egocentric score), for the comparison on the same runs.
//! 4. **Execute** ([`Tracker`], [`integrate_unicycle`]): one step towards the plan (ACP-MPC:
//!    its own first command), exactly integrated; collisions against the true pedestrians.
//!
//! ## Example
//! ```
//! use cpnav_conformal::Miscoverage;
//! use cpnav_crowd::{Crowd, CrowdPlanner, CrowdSettings, SceneSpec, run_crowd};
//! use cpnav_predict::{ConstantVelocity, PredictionSource, Scene, Tracks};
//! // ZARA1's protocol with one pedestrian far from the robot's way
//! let spec = *SceneSpec::of(Scene::Zara1);
//! let text: String = (0..600).map(|k| format!("{} 1 {} 12.0\n", 10 * k, 0.01 * k as f64)).collect();
//! let crowd = Crowd::new(spec, Tracks::from_reader(text.as_bytes(), "far")?)?;
//! let source = PredictionSource::Model { predictor: &ConstantVelocity, observe: 8 };
//! let mut settings = CrowdSettings::new(CrowdPlanner::CpSipp, Miscoverage::new(0.1)?, "cv");
//! settings.robot = cpnav_crowd::RobotModel::Holonomic;
//! let report = run_crowd(&crowd, 100, source, &settings)?;
//! assert!(report.reached);
//! assert_eq!(report.collision_ratio, 0.0);
//! assert!(report.exit_time > 15 && report.exit_time < 100);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

mod conformal;
mod crowd;
mod ecp;
mod egocentric;
mod error;
pub mod first_seen;
mod grid;
mod mpc;
mod planner;
pub mod protocol;
pub mod report;
mod robot;
mod run;
pub mod summary;

pub use conformal::{
    CrowdConformal, MiscoverageReport, RegionTally, Scored, crowd_score, normalized_score,
};
pub use crowd::{AREA_MARGIN, Crowd, Forecast, ForecastCounts, ForecastKind, Forecaster};
pub use ecp::{
    ECP_INFINITE_PER_STEP, ECP_PRIOR_PER_STEP, ECP_SEGMENT, ECP_STEP, ECP_WINDOW, EcpMpc,
    EcpSettings,
};
pub use egocentric::{
    Chosen, DEFAULT_EGOCENTRIC_WINDOW, EgocentricConformal, MAX_EGOCENTRIC_WINDOW, egocentric_score,
};
pub use error::{CrowdError, Result};
pub use first_seen::{FIRST_SEEN_SCALE, FirstSeenErrors, first_seen_scale};
pub use grid::{DEFAULT_CELL, SceneGrid, SippPlan, SippPolicy, plan_sipp_step};
pub use mpc::{
    MpcPlan, MpcSettings, REACH_GRID, one_step_reach, plan_mpc_step, plan_mpc_step_with,
};
pub use planner::{CrowdPlan, CrowdPlanner, ESCAPE_HEADINGS, PlannerOptions, escape_step};
pub use protocol::{Pose, SCENES, SceneSpec};
pub use report::{CrowdReport, CrowdStep, is_degraded, is_feasible, realized_until};
pub use robot::{Command, RobotModel, Tracker, holonomic_step, integrate_unicycle, wrap_angle};
pub use run::{
    CrowdScore, CrowdSettings, DEFAULT_ACP_STEP, MOTION_SAMPLES, acp_settings, default_method,
    gate_method, run_crowd,
};
