//! What [`Simulation::set_commanded_speed`](super::Simulation::set_commanded_speed)
//! did with a command: the one statement of the core's rules for commands
//! (refused when not finite, clamped to `deployment.max_speed`), so that a
//! transport (the ROS 2 node) reports them without keeping its own copy.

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

    pub fn is_clamped(&self) -> bool {
        matches!(self, CommandOutcome::Clamped { .. })
    }
}
