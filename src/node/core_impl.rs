//! [`Solver`] for the real solver core (its [`crate::run::CommandSink`]
//! is in [`crate::run::inbox`], shared with the offline runs).

use super::driver::Solver;
use crate::core::{LengthGoal, LengthGoalError, Simulation, Snapshot, SolverError};

impl Solver for Simulation {
    fn commanded_speed(&self) -> f64 {
        Simulation::commanded_speed(self)
    }
    fn step(&mut self) -> Result<u32, SolverError> {
        Simulation::step(self).map(|info| info.cuts)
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
    fn gravity(&self) -> [f64; 2] {
        self.params().environment.gravity
    }
}
