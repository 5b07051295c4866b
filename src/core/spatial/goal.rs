//! Length goals of the spatial rod: drive to a target length and stop
//! there at rest, with the planar `Simulation::set_length_goal`'s
//! semantics.
//!
//! The drive is the planar core's: a goal in force makes
//! [`super::SpatialDeployment`] plan every sub-step with
//! `travel::plan(.., DriveCommand::StopAt { target, speed }, ..)`, the
//! function the planar `Simulation` calls, so the length history under a
//! goal is the planar model's bit for bit (`tests/spatial_deploy_goal.rs`),
//! and the arrival (`TravelEvent::ReachTarget`) puts the length on the
//! target exactly and ends the goal with the commanded speed 0.
//!
//! What is this file's own: the checks of a goal before it is accepted.
//! The planar core keeps them inside its `Simulation::set_length_goal`,
//! not in a function of its own, and its `LengthGoal` can only be built
//! inside `core::dynamics` (frozen), so they are stated here once more,
//! with the planar errors ([`LengthGoalError`]) and in the planar order;
//! the test holds both to the same answers for the same requests.

use crate::core::dynamics::{LengthGoalError, MIN_GOAL_SPEED};
use crate::core::params::DeploymentParams;

/// A length goal in force on the spatial rod: the drive heads for
/// `target` at up to `speed` and stops there at rest (the planar
/// `LengthGoal`'s fields, same meaning).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SpatialLengthGoal {
    /// [m], within `[deployment.min_length, deployment.max_length]`.
    pub target: f64,
    /// [m/s], at most `deployment.max_speed`.
    pub speed: f64,
    /// The side the rod started on: `true` if it was shorter than the
    /// target.
    pub from_below: bool,
    /// How far past the target the rod has been [m]: 0 (the drive's
    /// braking law keeps it short of the target; kept for the planar
    /// semantics).
    pub passed_by: f64,
}

impl SpatialLengthGoal {
    /// The speed the goal heads with from `length` [m/s]: its speed,
    /// signed toward the target (0 on it), reported as the commanded speed.
    pub fn heading(&self, length: f64) -> f64 {
        if length < self.target {
            self.speed
        } else if length > self.target {
            -self.speed
        } else {
            0.0
        }
    }

    /// Keeps `passed_by` after a sub-step that ended at `length`.
    pub(super) fn track(&mut self, length: f64) {
        let past = if self.from_below {
            length - self.target
        } else {
            self.target - length
        };
        self.passed_by = self.passed_by.max(past);
    }
}

/// The goal `target` [m] at `speed` [m/s] (`None` or 0: `max_speed`;
/// above it: the limit) for a rod of `length` at the applied `applied`
/// speed, or the planar refusal: not finite, outside the travel, a speed
/// negative, not finite or below [`MIN_GOAL_SPEED`], a released root, a
/// target the drive cannot stop at without passing it (`v^2 > 2 a_max d`
/// toward it).
pub(super) fn accept(
    d: &DeploymentParams,
    (length, applied, released): (f64, f64, bool),
    target: f64,
    speed: Option<f64>,
) -> Result<SpatialLengthGoal, LengthGoalError> {
    if !target.is_finite() {
        return Err(LengthGoalError::NotFinite { target });
    }
    if target < d.min_length || target > d.max_length {
        return Err(LengthGoalError::OutsideTravel {
            target,
            min: d.min_length,
            max: d.max_length,
        });
    }
    let speed = match speed {
        None | Some(0.0) => d.max_speed,
        Some(v) if v.is_finite() && v >= MIN_GOAL_SPEED => v.min(d.max_speed),
        Some(v) if v.is_finite() && v > 0.0 => {
            return Err(LengthGoalError::TooSlow {
                speed: v,
                min: MIN_GOAL_SPEED,
            })
        }
        Some(v) => return Err(LengthGoalError::BadSpeed { speed: v }),
    };
    if released {
        return Err(LengthGoalError::Released);
    }
    let gap = target - length;
    let a = d.max_acceleration;
    let stopping = applied * applied / (2.0 * a);
    if applied * gap > 0.0 && stopping > gap.abs() * (1.0 + 1e-9) {
        return Err(LengthGoalError::CannotStop {
            target,
            speed: applied,
            stopping,
            acceleration: a,
            distance: gap.abs(),
        });
    }
    Ok(SpatialLengthGoal {
        target,
        speed,
        from_below: gap > 0.0,
        passed_by: 0.0,
    })
}
