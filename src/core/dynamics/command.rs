//! The commands in force and the one statement of the core's rules for
//! them, for both models: what
//! [`Simulation::set_commanded_speed`](super::Simulation::set_commanded_speed)
//! did with a command (refused when not finite, clamped to
//! `deployment.max_speed`), so that a transport (the ROS 2 node) reports
//! them without keeping its own copy; the length goal; the hub rate; the
//! counts of refused and clamped commands. [`DriveCommands`] holds them;
//! the planar simulation and the spatial rod each hold one and keep their
//! integration state (length, applied speed, hub state) themselves, handing
//! it to the setters that check against it.
//!
//! The public methods that read and set the drive, the commands and the
//! hub (`drive_methods!`: the lengths, speeds and counts, the length
//! goal, the hub's angle and rates, the three setters, the drive's part of
//! the snapshot) are written once here, with their docs, and stated in
//! both models' types (`PlanarSimulation` and `SpatialDeployment`), which
//! hold the same fields for them: an inherent method on each, so that a
//! caller of either needs no trait in scope.

use super::hub::Hub;
use super::travel::DriveCommand;
use super::{BaseCommandError, CommandError};
use crate::core::params::DeploymentParams;

/// The commands in force and the counts of the refused and clamped ones,
/// with the rules of both models' setters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct DriveCommands {
    /// The commanded deployment speed [m/s] (under a goal: its heading).
    pub speed: f64,
    /// The length goal in force, if any (the drive stops at its target).
    pub goal: Option<LengthGoal>,
    /// The commanded hub rate [rad/s].
    pub hub_rate: f64,
    /// Commands refused (not finite, or a hub rate on a fixed or free hub).
    pub rejected: u64,
    /// Commands clamped to their limit.
    pub clamped: u64,
}

impl DriveCommands {
    /// The commands at the start: `speed` [m/s] (`deployment.speed`) and
    /// `hub_rate` [rad/s] (`Hub::initial_command`), no goal, nothing counted.
    pub fn new(speed: f64, hub_rate: f64) -> Self {
        Self {
            speed,
            goal: None,
            hub_rate,
            rejected: 0,
            clamped: 0,
        }
    }

    /// Whether a speed command is accepted (applied or clamped) rather than
    /// refused: any finite value. The one statement of the rule.
    pub fn accepts_speed(speed: f64) -> bool {
        speed.is_finite()
    }

    /// Sets the commanded speed: beyond `max_speed` [m/s] clamped and
    /// counted, not finite refused and counted (the previous command
    /// stays). An accepted command replaces a goal in force; a refused one
    /// leaves it.
    pub fn set_speed(
        &mut self,
        speed: f64,
        max_speed: f64,
    ) -> Result<CommandOutcome, CommandError> {
        if !Self::accepts_speed(speed) {
            self.rejected += 1;
            return Err(CommandError {
                value: speed,
                previous: self.speed,
            });
        }
        self.goal = None;
        let outcome = self.clamp(speed, max_speed);
        self.speed = outcome.applied();
        Ok(outcome)
    }

    /// Sets the length goal `target` at `speed` ([`LengthGoal::accept`]
    /// checks it against the drive `d` and the beam's `(length, applied
    /// speed, released)` in `state`); the commanded speed becomes its
    /// heading. A refusal changes and counts nothing.
    pub fn set_length_goal(
        &mut self,
        d: &DeploymentParams,
        state: (f64, f64, bool),
        target: f64,
        speed: Option<f64>,
    ) -> Result<LengthGoal, LengthGoalError> {
        let goal = LengthGoal::accept(d, state, target, speed)?;
        self.goal = Some(goal);
        self.speed = goal.heading(state.0);
        Ok(goal)
    }

    /// Sets the commanded hub rate [rad/s]: refused and counted as `hub`
    /// refuses it ([`Hub::refusal`]), beyond `hub.max_rate` clamped and
    /// counted (the same counters as the speed).
    pub fn set_hub_rate(
        &mut self,
        hub: &Hub,
        rate: f64,
    ) -> Result<CommandOutcome, BaseCommandError> {
        if let Some(refusal) = hub.refusal(rate, self.hub_rate) {
            self.rejected += 1;
            return Err(refusal);
        }
        let outcome = self.clamp(rate, hub.max_rate);
        self.hub_rate = outcome.applied();
        Ok(outcome)
    }

    /// An accepted command `value` within `±limit`: in force as given, or
    /// clamped to the limit and counted.
    fn clamp(&mut self, value: f64, limit: f64) -> CommandOutcome {
        let outcome = CommandOutcome::within(value, limit);
        if matches!(outcome, CommandOutcome::Clamped { .. }) {
            self.clamped += 1;
        }
        outcome
    }

    /// What the drive follows: the goal in force, else the commanded speed.
    pub fn drive(&self) -> DriveCommand {
        match self.goal {
            Some(goal) => DriveCommand::StopAt {
                target: goal.target,
                speed: goal.speed,
            },
            None => DriveCommand::Speed(self.speed),
        }
    }

    /// Keeps a goal's `passed_by` and the heading it reports as the
    /// commanded speed, after a sub-step that ended at `length` [m].
    pub fn track_goal(&mut self, length: f64) {
        if let Some(goal) = self.goal.as_mut() {
            goal.track(length);
            self.speed = goal.heading(length);
        }
    }

    /// The goal's arrival: the goal ends with the commanded speed 0; its
    /// target [m], the length to put the beam on, if a goal was in force.
    pub fn reach_target(&mut self) -> Option<f64> {
        self.speed = 0.0;
        self.goal.take().map(|goal| goal.target)
    }
}

/// The drive's public methods, stated once for both models' types (module
/// docs). The type stating them holds `length` [m], `speed` [m/s] (the
/// applied deployment speed), `released`, `commands: DriveCommands`, `hub:
/// Hub` and `hub_state: HubState`; `deployment` names the field path of
/// its `DeploymentParams` (the drive's limits in force).
macro_rules! drive_methods {
    (deployment: $($deployment:ident).+) => {
        /// The deployed length L [m].
        pub fn deployed_length(&self) -> f64 {
            self.length
        }

        /// The speed the drive applies, after its limits [m/s].
        pub fn applied_speed(&self) -> f64 {
            self.speed
        }

        /// The commanded deployment speed [m/s] (under a length goal: its
        /// heading, the goal's speed signed toward its target).
        pub fn commanded_speed(&self) -> f64 {
            self.commands.speed
        }

        /// Whether the root has been released at full length
        /// (`deployment.at_full_length = "release"`): free flight.
        pub fn released(&self) -> bool {
            self.released
        }

        /// Commands refused since the start (not finite, or a hub rate on
        /// a fixed or free hub).
        pub fn rejected_commands(&self) -> u64 {
            self.commands.rejected
        }

        /// Commands clamped to their limit since the start.
        pub fn clamped_commands(&self) -> u64 {
            self.commands.clamped
        }

        /// The phase of the drive: deploying, retracting, holding or
        /// released.
        pub fn phase(&self) -> $crate::core::snapshot::Phase {
            $crate::core::snapshot::Phase::of_drive(self.released, self.speed)
        }

        /// Sets the commanded deployment speed [m/s]. Values beyond
        /// `deployment.max_speed` are clamped to it and counted; non-finite
        /// values are refused and counted, and the previous command stays.
        /// The outcome says which happened. The drive follows the command
        /// within its acceleration limit. An accepted command replaces a
        /// length goal in force; a refused one leaves it.
        pub fn set_commanded_speed(
            &mut self,
            speed: f64,
        ) -> Result<$crate::core::dynamics::CommandOutcome, $crate::core::dynamics::CommandError>
        {
            let limit = self.$($deployment).+.max_speed;
            self.commands.set_speed(speed, limit)
        }

        /// Drive to `target` [m] and stop there at rest, travelling at most
        /// `speed` [m/s] (`None` or 0: `deployment.max_speed`; above it:
        /// the limit), within the drive's acceleration limit
        /// (`core::dynamics::travel`). Replaces the command in force (speed
        /// or goal) from the next step on; a later accepted speed command
        /// or goal replaces it, and reaching the target puts the length on
        /// it exactly and ends the goal with the commanded speed 0 (the
        /// step's `reached_target`).
        ///
        /// Refused, with nothing changed and nothing counted
        /// ([`LengthGoalError`](crate::core::dynamics::LengthGoalError)): a
        /// target that is not finite or lies outside `[min_length,
        /// max_length]`, a speed that is negative or not finite or below
        /// [`MIN_GOAL_SPEED`](crate::core::dynamics::MIN_GOAL_SPEED) (a
        /// goal must finish), a released root, and a target the drive
        /// cannot stop at without passing it (moving toward it faster than
        /// `v^2 <= 2 a_max d` allows).
        pub fn set_length_goal(
            &mut self,
            target: f64,
            speed: Option<f64>,
        ) -> Result<$crate::core::dynamics::LengthGoal, $crate::core::dynamics::LengthGoalError>
        {
            let state = (self.length, self.speed, self.released);
            let d = &self.$($deployment).+;
            self.commands.set_length_goal(d, state, target, speed)
        }

        /// The length goal in force, if any.
        pub fn length_goal(&self) -> Option<$crate::core::dynamics::LengthGoal> {
            self.commands.goal
        }

        /// The hub's angle [rad] (0 for a fixed base).
        pub fn hub_angle(&self) -> f64 {
            self.hub_state.angle
        }

        /// The hub's applied rate [rad/s].
        pub fn hub_rate(&self) -> f64 {
            self.hub_state.rate
        }

        /// The hub rate in force [rad/s].
        pub fn commanded_hub_rate(&self) -> f64 {
            self.commands.hub_rate
        }

        /// Sets the commanded hub rate [rad/s] (`base.mode =
        /// "prescribed"`), with the rules of the speed command: refused and
        /// counted on a fixed or free base and if not finite (the previous
        /// command stays), beyond `base.max_rate` clamped and counted (in
        /// the same counters). During a `base.spin_up` manoeuvre the
        /// command is kept and takes over when the manoeuvre ends. The
        /// outcome's values are rates [rad/s].
        pub fn set_commanded_hub_rate(
            &mut self,
            rate: f64,
        ) -> Result<
            $crate::core::dynamics::CommandOutcome,
            $crate::core::dynamics::BaseCommandError,
        > {
            self.commands.set_hub_rate(&self.hub, rate)
        }

        /// The grid of the drive's length and applied speed now
        /// (`grid_at`, the model's own: its element count and transport).
        pub(super) fn grid(&self) -> $crate::core::grid::GridInstant {
            self.grid_at(self.length, self.speed)
        }

        /// The drive's plan for a sub-step of at most `h` [s]: toward the
        /// command in force within the drive's limits
        /// (`core::dynamics::travel::plan`); once released, the length held.
        pub(super) fn plan_substep(&self, h: f64) -> $crate::core::dynamics::travel::DrivePlan {
            if self.released {
                return $crate::core::dynamics::travel::DrivePlan {
                    h,
                    end_speed: 0.0,
                    event: $crate::core::dynamics::travel::TravelEvent::None,
                };
            }
            let command = self.commands.drive();
            let d = &self.$($deployment).+;
            $crate::core::dynamics::travel::plan(d, self.length, self.speed, command, h)
        }

        /// Keeps a length goal's `passed_by` and the heading it reports as
        /// the commanded speed, after a sub-step.
        pub(super) fn track_length_goal(&mut self) {
            self.commands.track_goal(self.length);
        }

        /// Writes the drive's part of a snapshot into `out`: the length,
        /// the applied and commanded speeds, the phase, the command counts
        /// and the hub.
        pub(crate) fn write_drive(&self, out: &mut $crate::core::snapshot::Snapshot) {
            out.deployed_length = self.length;
            out.applied_speed = self.speed;
            out.commanded_speed = self.commands.speed;
            out.phase = self.phase();
            out.rejected_commands = self.commands.rejected;
            out.clamped_commands = self.commands.clamped;
            out.hub = self.hub.snapshot(self.hub_state, self.commands.hub_rate);
        }
    };
}
pub(crate) use drive_methods;

/// A command the core accepted.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum CommandOutcome {
    /// In force as given [m/s].
    Applied { speed: f64 },
    /// Beyond `deployment.max_speed`: the limit is in force instead (and
    /// counted in `clamped_commands`).
    Clamped {
        /// [m/s], as handed over.
        requested: f64,
        /// [m/s], the limit with the sign of the request.
        applied: f64,
    },
}

impl CommandOutcome {
    /// The commanded speed now in force [m/s].
    pub fn applied(&self) -> f64 {
        match *self {
            CommandOutcome::Applied { speed } => speed,
            CommandOutcome::Clamped { applied, .. } => applied,
        }
    }

    /// An accepted command `value` within `±limit`: in force as given, or
    /// clamped to the limit (both models' rule; the caller counts a
    /// clamped one).
    pub(crate) fn within(value: f64, limit: f64) -> Self {
        if value.abs() > limit {
            CommandOutcome::Clamped {
                requested: value,
                applied: value.clamp(-limit, limit),
            }
        } else {
            CommandOutcome::Applied { speed: value }
        }
    }
}

/// A length goal in force ([`Simulation::set_length_goal`](super::Simulation::set_length_goal)):
/// the drive heads for `target` at up to `speed` and stops there at rest.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LengthGoal {
    /// [m], within `[deployment.min_length, deployment.max_length]`.
    pub target: f64,
    /// [m/s], at most `deployment.max_speed` (a lower limit set while the
    /// goal runs is obeyed too).
    pub speed: f64,
    /// The side the boom started on: `true` if it was shorter than the target.
    pub from_below: bool,
    /// How far past the target the boom has been [m]: 0 unless the
    /// acceleration limit was lowered under a goal below what its stop
    /// needed (the drive then passes the target, turns and comes back).
    pub passed_by: f64,
}

/// The slowest speed limit a length goal may give [m/s], the smallest
/// `deployment.max_speed` a run-time set accepts. A goal must finish: at
/// `5e-324` m/s (accepted before, issue 22) the boom crept for ever with
/// the node's watchdog held off by the goal; at this speed a goal crosses
/// 10 m of travel in under three hours.
pub const MIN_GOAL_SPEED: f64 = 1e-3;

/// A length goal the core refused; the command in force stays.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum LengthGoalError {
    #[error("target length {target} is not a finite number")]
    NotFinite { target: f64 },
    #[error(
        "target length {target} m is outside the travel [{min}, {max}] m \
         (deployment.min_length, deployment.max_length)"
    )]
    OutsideTravel { target: f64, min: f64, max: f64 },
    #[error(
        "speed limit {speed} m/s of the goal is not a positive finite number \
         (0 or none means deployment.max_speed)"
    )]
    BadSpeed { speed: f64 },
    #[error(
        "speed limit {speed} m/s of the goal is below the slowest accepted, {min} m/s \
         (MIN_GOAL_SPEED; 0 or none means deployment.max_speed): the goal would not finish"
    )]
    TooSlow { speed: f64, min: f64 },
    #[error(
        "target length {target} m cannot be reached without passing it: at {speed} m/s the \
         drive needs {stopping:.6} m to stop at deployment.max_acceleration = {acceleration} \
         m/s^2 and the target is {distance:.6} m ahead"
    )]
    CannotStop {
        target: f64,
        speed: f64,
        stopping: f64,
        acceleration: f64,
        distance: f64,
    },
    #[error("the root was released at full length: the drive no longer moves the beam")]
    Released,
}

impl LengthGoal {
    /// The goal `target` [m] at `speed` [m/s] (`None` or 0: `max_speed`;
    /// above it: the limit) for a beam of `length` [m] moving at the
    /// applied `applied` [m/s] under the drive `d`, or its refusal: a
    /// target that is not finite or lies outside `[min_length,
    /// max_length]`, a speed that is negative or not finite or below
    /// [`MIN_GOAL_SPEED`] (a goal must finish), a `released` root, and a
    /// target the drive cannot stop at without passing it (moving toward
    /// it faster than `v^2 <= 2 a_max d` allows). The rule of both models.
    pub(crate) fn accept(
        d: &DeploymentParams,
        (length, applied, released): (f64, f64, bool),
        target: f64,
        speed: Option<f64>,
    ) -> Result<LengthGoal, LengthGoalError> {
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
        Ok(LengthGoal {
            target,
            speed,
            from_below: gap > 0.0,
            passed_by: 0.0,
        })
    }

    /// Keeps `passed_by` after a sub-step that ended at `length` [m].
    pub(crate) fn track(&mut self, length: f64) {
        let past = if self.from_below {
            length - self.target
        } else {
            self.target - length
        };
        self.passed_by = self.passed_by.max(past);
    }

    /// The speed the goal heads with from `length` [m/s]: its speed, signed
    /// toward the target (0 on it). Reported as the commanded speed.
    pub fn heading(&self, length: f64) -> f64 {
        if length < self.target {
            self.speed
        } else if length > self.target {
            -self.speed
        } else {
            0.0
        }
    }
}
