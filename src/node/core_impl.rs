//! [`SimCore`] for the real solver core.

use super::driver::SimCore;
use crate::core::Snapshot;

impl SimCore for crate::core::Simulation {
    fn set_commanded_speed(&mut self, speed: f64) -> Result<(), String> {
        crate::core::Simulation::set_commanded_speed(self, speed)
            .map(|_| ())
            .map_err(|e| e.to_string())
    }
    fn step(&mut self) -> Result<(), String> {
        crate::core::Simulation::step(self)
            .map(|_| ())
            .map_err(|e| e.to_string())
    }
    fn time(&self) -> f64 {
        crate::core::Simulation::time(self)
    }
    fn steps(&self) -> u64 {
        crate::core::Simulation::steps(self)
    }
    fn time_step(&self) -> f64 {
        self.params().solver.time_step
    }
    fn max_speed(&self) -> f64 {
        self.params().deployment.max_speed
    }
    fn write_snapshot(&self, snap: &mut Snapshot) {
        crate::core::Simulation::write_snapshot(self, snap)
    }
}
