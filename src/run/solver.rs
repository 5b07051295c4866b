//! The run's view of the solver core: what a run (offline or the node's)
//! asks of it, as one trait, so that the loop, the schedule and the node's
//! driver take the real [`Simulation`] or a stand-in of it in a test.
//!
//! Every method is the core's own: there are no defaults here, so a
//! stand-in says what its boom is instead of inheriting made-up physics.
//! Taking commands is [`CommandSink`] (a speed applied, clamped or refused,
//! the previous one staying; a hub rate likewise, refused by a base that
//! takes none), the one setter match being [`super::Command::hand_to`].

use crate::core::{LengthGoal, LengthGoalError, Simulation, Snapshot, SolverError, StepInfo};

use super::inbox::CommandSink;

/// What a run needs from the solver core (see the module docs).
pub trait Solver: CommandSink {
    /// The commanded speed in force [m/s].
    fn commanded_speed(&self) -> f64;
    /// One fixed step and what it took; `Err` on a failure step cutting
    /// could not fix, after which the state is the last good one.
    fn step(&mut self) -> Result<StepInfo, SolverError>;
    /// Simulated time \[s\].
    fn time(&self) -> f64;
    /// Steps completed.
    fn steps(&self) -> u64;
    /// Fixed step h \[s\].
    fn time_step(&self) -> f64;
    /// Writes the full state into `snap` (reusing its buffers).
    fn write_snapshot(&self, snap: &mut Snapshot);
    /// Gravity in the model plane [m/s^2] (the orientation of
    /// `/tf_static`, [`crate::wire::frames`]).
    fn gravity(&self) -> [f64; 2];
    /// Back to the initial state, the clock going on (`~/reset`).
    fn restart_keeping_clock(&mut self);
    /// New drive limits [m/s], [m/s^2] (a run-time parameter set); the
    /// reason if the core refuses them.
    fn set_drive_limits(
        &mut self,
        max_speed: Option<f64>,
        max_acceleration: Option<f64>,
    ) -> Result<(), String>;
    /// Drive to a length and stop there (`~/deploy_to`, a recording's
    /// `length_goal`); the core's rules.
    fn set_length_goal(
        &mut self,
        target: f64,
        speed: Option<f64>,
    ) -> Result<LengthGoal, LengthGoalError>;
    /// Whether a length goal is in force.
    fn has_length_goal(&self) -> bool;
    /// Applied speed [m/s].
    fn applied_speed(&self) -> f64;
    /// Deployed length now \[m\].
    fn deployed_length(&self) -> f64;
}

impl Solver for Simulation {
    fn commanded_speed(&self) -> f64 {
        Simulation::commanded_speed(self)
    }
    fn step(&mut self) -> Result<StepInfo, SolverError> {
        Simulation::step(self)
    }
    fn time(&self) -> f64 {
        Simulation::time(self)
    }
    fn steps(&self) -> u64 {
        Simulation::steps(self)
    }
    fn time_step(&self) -> f64 {
        self.params().solver.time_step
    }
    fn write_snapshot(&self, snap: &mut Snapshot) {
        Simulation::write_snapshot(self, snap)
    }
    fn gravity(&self) -> [f64; 2] {
        self.params().environment.gravity
    }
    fn restart_keeping_clock(&mut self) {
        Simulation::restart_keeping_clock(self)
    }
    fn set_drive_limits(
        &mut self,
        max_speed: Option<f64>,
        max_acceleration: Option<f64>,
    ) -> Result<(), String> {
        Simulation::set_drive_limits(self, max_speed, max_acceleration).map_err(|e| e.to_string())
    }
    fn set_length_goal(
        &mut self,
        target: f64,
        speed: Option<f64>,
    ) -> Result<LengthGoal, LengthGoalError> {
        Simulation::set_length_goal(self, target, speed)
    }
    fn has_length_goal(&self) -> bool {
        self.length_goal().is_some()
    }
    fn applied_speed(&self) -> f64 {
        Simulation::applied_speed(self)
    }
    fn deployed_length(&self) -> f64 {
        Simulation::deployed_length(self)
    }
}
