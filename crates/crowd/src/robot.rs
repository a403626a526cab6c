//! The robot's motion: the protocol's unicycle, or the labelled holonomic variant.
//!
//! The planners plan holonomically (ACP-RRT at `v_max = 0.8` m/s, CP-SIPP one grid move per
//! step); the robot then executes one step towards the plan's position one step ahead.
//!
//! **Unicycle** (the protocol's robot). State `(x, y, theta)`, command `(v, w)` held over the
//! step `dt`, `|v| <= 0.8` m/s (reverse allowed), `|w| <= 0.7` rad/s, integrated exactly:
//!
//! ```text
//! w = 0:   x' = x + v dt cos theta,                      y' = y + v dt sin theta
//! w != 0:  x' = x + v/w (sin(theta + w dt) - sin theta),  y' = y - v/w (cos(theta + w dt) - cos theta)
//!          theta' = theta + w dt
//! ```
//!
//! The arc's chord points along `theta + w dt / 2` (backwards for `v < 0`) and has length
//! `|v| dt sinc(w dt / 2)`. The tracker turns so that the chord points at the target,
//! `w dt = clamp(2 e, +-0.7 dt)` with `e` the heading error (of the reversed heading when the
//! target is behind, with hysteresis so it does not flip), and drives the chord's length
//! towards the target's projection, `|v| dt sinc(w dt / 2) = d cos(e - w dt / 2)`, capped at
//! 0.8 m/s; a target within `0.14` rad of the heading is reached exactly. With the target at
//! the robot it turns in place towards the plan's next distinct position.
//!
//! **Holonomic** (reported beside the protocol, labelled): the robot moves straight to the
//! target, at most `0.8 m/s x dt`.

use crate::protocol::{MAX_SPEED, MAX_TURN_RATE, Pose, STEP_SECONDS};
use cpnav_conformal::Point2;
use std::f64::consts::{FRAC_PI_2, PI};

/// Which robot executes the plans.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum RobotModel {
    /// The protocol's unicycle.
    Unicycle,
    /// A holonomic robot at the same speed limit (labelled variant).
    Holonomic,
}

impl RobotModel {
    /// `unicycle` or `holonomic`.
    pub fn name(self) -> &'static str {
        match self {
            RobotModel::Unicycle => "unicycle",
            RobotModel::Holonomic => "holonomic",
        }
    }
}

/// A velocity command held over one step.
#[derive(Debug, Clone, Copy, Default, PartialEq, serde::Serialize)]
pub struct Command {
    /// Linear speed `v` (m/s; negative: reverse). For the holonomic robot, the speed along
    /// the step.
    pub linear: f64,
    /// Angular speed `w` (rad/s).
    pub angular: f64,
}

/// An angle wrapped into `(-pi, pi]`.
pub fn wrap_angle(a: f64) -> f64 {
    let mut x = a.rem_euclid(2.0 * PI);
    if x > PI {
        x -= 2.0 * PI;
    }
    x
}

fn sinc(x: f64) -> f64 {
    if x.abs() < 1e-9 { 1.0 } else { x.sin() / x }
}

/// The unicycle's pose after holding `cmd` for `tau` seconds from `pose` (exact).
///
/// # Example
/// ```
/// use cpnav_crowd::{Command, Pose, integrate_unicycle};
/// // a quarter circle of radius 1
/// let p = integrate_unicycle(Pose { x: 0.0, y: 0.0, heading: 0.0 },
///     Command { linear: 1.0, angular: 1.0 }, std::f64::consts::FRAC_PI_2);
/// assert!((p.x - 1.0).abs() < 1e-12 && (p.y - 1.0).abs() < 1e-12);
/// assert!((p.heading - std::f64::consts::FRAC_PI_2).abs() < 1e-12);
/// ```
pub fn integrate_unicycle(pose: Pose, cmd: Command, tau: f64) -> Pose {
    let (v, w, th) = (cmd.linear, cmd.angular, pose.heading);
    let (dx, dy) = if (w * tau).abs() < 1e-12 {
        (v * tau * th.cos(), v * tau * th.sin())
    } else {
        let th1 = th + w * tau;
        (
            (v / w) * (th1.sin() - th.sin()),
            -(v / w) * (th1.cos() - th.cos()),
        )
    };
    Pose {
        x: pose.x + dx,
        y: pose.y + dy,
        heading: wrap_angle(th + w * tau),
    }
}

/// Hysteresis of the forward/reverse choice (rad).
const REVERSE_HYSTERESIS: f64 = 0.35;

/// The unicycle's tracking controller (see the module docs); it remembers whether it is
/// driving in reverse.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Tracker {
    reverse: bool,
}

impl Tracker {
    /// The command that drives `pose` towards `target` in one step; `next` is a later plan
    /// position to face when `target` is where the robot already is.
    pub fn command(&mut self, pose: Pose, target: Point2, next: Option<Point2>) -> Command {
        let dt = STEP_SECONDS;
        let turn_max = MAX_TURN_RATE * dt;
        let (dx, dy) = (target[0] - pose.x, target[1] - pose.y);
        let dist = dx.hypot(dy);
        if dist < 1e-9 {
            let Some(n) = next else {
                return Command::default();
            };
            let (nx, ny) = (n[0] - pose.x, n[1] - pose.y);
            if nx.hypot(ny) < 1e-9 {
                return Command::default();
            }
            // face the next position, forwards or backwards, whichever is nearer
            let e = wrap_angle(ny.atan2(nx) - pose.heading);
            let e = if e.abs() > FRAC_PI_2 {
                wrap_angle(e - PI)
            } else {
                e
            };
            return Command {
                linear: 0.0,
                angular: e.clamp(-turn_max, turn_max) / dt,
            };
        }
        let phi = dy.atan2(dx);
        let forward_error = wrap_angle(phi - pose.heading);
        self.reverse = if self.reverse {
            forward_error.abs() > FRAC_PI_2 - REVERSE_HYSTERESIS
        } else {
            forward_error.abs() > FRAC_PI_2 + REVERSE_HYSTERESIS
        };
        let (e, sign) = if self.reverse {
            (wrap_angle(forward_error - PI), -1.0)
        } else {
            (forward_error, 1.0)
        };
        let turn = (2.0 * e).clamp(-turn_max, turn_max);
        let residual = e - turn / 2.0;
        let chord = dist * residual.cos().max(0.0);
        let arc = (chord / sinc(turn / 2.0)).min(MAX_SPEED * dt);
        Command {
            linear: sign * arc / dt,
            angular: turn / dt,
        }
    }
}

/// The holonomic robot's step: straight towards `target`, at most `MAX_SPEED * dt`; the
/// heading follows the motion (unchanged when standing).
pub fn holonomic_step(pose: Pose, target: Point2) -> (Pose, Command) {
    let dt = STEP_SECONDS;
    let (dx, dy) = (target[0] - pose.x, target[1] - pose.y);
    let dist = dx.hypot(dy);
    if dist < 1e-12 {
        return (pose, Command::default());
    }
    let step = dist.min(MAX_SPEED * dt);
    let s = step / dist;
    (
        Pose {
            x: pose.x + s * dx,
            y: pose.y + s * dy,
            heading: dy.atan2(dx),
        },
        Command {
            linear: step / dt,
            angular: 0.0,
        },
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn p(x: f64, y: f64, heading: f64) -> Pose {
        Pose { x, y, heading }
    }

    #[test]
    fn a_target_ahead_is_reached_exactly() {
        let mut tr = Tracker::default();
        let start = p(0.0, 0.0, 0.0);
        let target = [0.3, 0.03];
        let c = tr.command(start, target, None);
        let end = integrate_unicycle(start, c, STEP_SECONDS);
        assert!(
            (end.x - 0.3).abs() < 1e-9 && (end.y - 0.03).abs() < 1e-9,
            "{end:?}"
        );
    }

    #[test]
    fn a_target_behind_is_reached_in_reverse() {
        let mut tr = Tracker::default();
        let c = tr.command(p(0.0, 0.0, 0.0), [-0.2, 0.0], None);
        assert!(c.linear < 0.0 && c.angular.abs() < 1e-12);
        let end = integrate_unicycle(p(0.0, 0.0, 0.0), c, STEP_SECONDS);
        assert!((end.x + 0.2).abs() < 1e-9);
    }

    #[test]
    fn standing_turns_towards_the_next_position() {
        let mut tr = Tracker::default();
        let c = tr.command(p(1.0, 1.0, 0.0), [1.0, 1.0], Some([1.0, 2.0]));
        assert_eq!(c.linear, 0.0);
        assert!((c.angular - MAX_TURN_RATE).abs() < 1e-12);
    }

    proptest! {
        #[test]
        fn commands_respect_the_limits_and_never_overshoot(
            x in -2.0..2.0f64, y in -2.0..2.0f64, th in -3.2..3.2f64,
            tx in -2.0..2.0f64, ty in -2.0..2.0f64,
        ) {
            let mut tr = Tracker::default();
            let pose = p(x, y, th);
            let c = tr.command(pose, [tx, ty], Some([0.0, 0.0]));
            prop_assert!(c.linear.abs() <= MAX_SPEED + 1e-12);
            prop_assert!(c.angular.abs() <= MAX_TURN_RATE + 1e-12);
            let end = integrate_unicycle(pose, c, STEP_SECONDS);
            let before = (tx - x).hypot(ty - y);
            let after = (tx - end.x).hypot(ty - end.y);
            prop_assert!(after <= before + 1e-9, "{before} -> {after}");
        }
    }
}
