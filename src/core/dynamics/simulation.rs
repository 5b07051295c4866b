//! [`Simulation`]: one type for both models (`solver.model`), behind the
//! same methods: the planar model's [`PlanarSimulation`] (the module docs
//! of [`super`]) or the spatial model's
//! [`SpatialSimulation`](crate::core::spatial::SpatialSimulation) (the
//! Simo-Reissner rod on the same moving grid and drive,
//! [`crate::core::spatial::deploy`]).
//!
//! Every method is one `match` on the variant and a call; the planar
//! variant's numbers are those of [`PlanarSimulation`] bit for bit (its
//! golden recordings replay unchanged). The clock, the drive, the commands
//! and the hub are read and set on the type that holds them, the planar
//! simulation or the spatial model's rod, by the same methods with the
//! same rules (`drive_methods` of [`super::command`]). What the spatial
//! model does not have yet is refused with a typed error naming what is
//! accepted: the planar nodal vectors ([`PlanarOnly`]); the key it does
//! not take (`solver.transport = "paper_literal"`) is refused when it is
//! made ([`crate::core::spatial::check_spatial_support`]). Length goals
//! drive both models through the planar drive.

use super::command::{CommandOutcome, LengthGoal, LengthGoalError};
use super::{BaseCommandError, CommandError, PlanarSimulation, SolverError, StepInfo};
use crate::core::linalg::LinearSolverKind;
use crate::core::params::{ParamError, Params};
use crate::core::snapshot::{Phase, Snapshot};
use crate::core::spatial::{Model, SpatialSimulation};

/// A request only the planar model answers, made of a spatial
/// [`Simulation`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
#[error(
    "`{what}` is a method of the planar model only (the nodal vectors (x, y, theta) per node); \
     this simulation runs solver.model = \"spatial\": read its state from the snapshot \
     (`write_snapshot`: positions, `out_of_plane` rotations, momenta) instead"
)]
pub struct PlanarOnly {
    /// The method asked for.
    pub what: &'static str,
}

/// The planar state inline (its step reaches it through no further
/// pointer), the spatial one boxed; a `Simulation` is made once per run and
/// not moved in any loop, so the planar variant's size costs nothing.
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone)]
enum Variant {
    Planar(PlanarSimulation),
    Spatial(Box<SpatialSimulation>),
}

/// A deploying beam integrated in time, in the model of its configuration
/// (module docs).
#[derive(Debug, Clone)]
pub struct Simulation {
    model: Variant,
}

/// `match` on the variant, the same call on each.
macro_rules! each {
    ($self:expr, $sim:ident => $call:expr) => {
        match &$self.model {
            Variant::Planar($sim) => $call,
            Variant::Spatial($sim) => $call,
        }
    };
    (mut $self:expr, $sim:ident => $call:expr) => {
        match &mut $self.model {
            Variant::Planar($sim) => $call,
            Variant::Spatial($sim) => $call,
        }
    };
    // The same call on the type that holds the clock, the drive and the
    // hub: the planar simulation, the spatial model's rod.
    (drive $self:expr, $sim:ident => $call:expr) => {
        match &$self.model {
            Variant::Planar($sim) => $call,
            Variant::Spatial(spatial) => {
                let $sim = spatial.rod();
                $call
            }
        }
    };
    (drive mut $self:expr, $sim:ident => $call:expr) => {
        match &mut $self.model {
            Variant::Planar($sim) => $call,
            Variant::Spatial(spatial) => {
                let $sim = spatial.rod_mut();
                $call
            }
        }
    };
}

/// Methods of `Simulation` that are the same method of the type holding
/// the clock and the drive (`each!(drive ..)`), with their arguments:
/// `read` ones take `&self`, `write` ones `&mut self`.
macro_rules! forward_to_drive {
    (read: $($(#[$doc:meta])* fn $name:ident($($arg:ident: $ty:ty),*) -> $ret:ty;)*) => {
        $(
            $(#[$doc])*
            pub fn $name(&self, $($arg: $ty),*) -> $ret {
                each!(drive self, sim => sim.$name($($arg),*))
            }
        )*
    };
    (write: $($(#[$doc:meta])* fn $name:ident($($arg:ident: $ty:ty),*) -> $ret:ty;)*) => {
        $(
            $(#[$doc])*
            pub fn $name(&mut self, $($arg: $ty),*) -> $ret {
                each!(drive mut self, sim => sim.$name($($arg),*))
            }
        )*
    };
}

impl Simulation {
    /// The planar model's beam of length `deployment.initial_length`,
    /// straight along x and moving with the phantom beam at the initial
    /// applied speed ([`PlanarSimulation::new`]).
    pub fn new(params: Params) -> Result<Self, ParamError> {
        Ok(Self {
            model: Variant::Planar(PlanarSimulation::new(params)?),
        })
    }

    /// The simulation of a configuration in its model: `params` alone for
    /// [`Model::Planar`] (as [`Self::new`]), `params` and the spatial keys
    /// for [`Model::Spatial`], refused with the key named where the spatial
    /// model does not take a setting yet.
    pub fn of_model(params: Params, model: &Model) -> Result<Self, ParamError> {
        match model {
            Model::Planar => Self::new(params),
            Model::Spatial(spatial) => Ok(Self {
                model: Variant::Spatial(Box::new(SpatialSimulation::new(params, *spatial)?)),
            }),
        }
    }

    /// Whether this is the spatial model (`solver.model = "spatial"`).
    pub fn is_spatial(&self) -> bool {
        matches!(self.model, Variant::Spatial(_))
    }

    /// The spatial model's state, if this is it.
    pub fn spatial(&self) -> Option<&SpatialSimulation> {
        match &self.model {
            Variant::Planar(_) => None,
            Variant::Spatial(s) => Some(s),
        }
    }

    /// Replaces the planar nodal configuration and momenta
    /// ([`PlanarSimulation::set_state`]); refused in the spatial model.
    pub fn set_state(&mut self, q: &[f64], p: &[f64]) -> Result<(), PlanarOnly> {
        match &mut self.model {
            Variant::Planar(sim) => {
                sim.set_state(q, p);
                Ok(())
            }
            Variant::Spatial(_) => Err(PlanarOnly { what: "set_state" }),
        }
    }

    /// Chooses the planar model's linear solver
    /// ([`PlanarSimulation::set_linear_solver`]). The spatial model always
    /// solves its block-tridiagonal system by block elimination: it
    /// accepts [`LinearSolverKind::BlockThomas`] and refuses another.
    pub fn set_linear_solver(&mut self, kind: LinearSolverKind) -> Result<(), PlanarOnly> {
        match &mut self.model {
            Variant::Planar(sim) => {
                sim.set_linear_solver(kind);
                Ok(())
            }
            Variant::Spatial(_) if kind == LinearSolverKind::BlockThomas => Ok(()),
            Variant::Spatial(_) => Err(PlanarOnly {
                what: "set_linear_solver",
            }),
        }
    }

    pub fn linear_solver(&self) -> LinearSolverKind {
        match &self.model {
            Variant::Planar(sim) => sim.linear_solver(),
            Variant::Spatial(_) => LinearSolverKind::BlockThomas,
        }
    }

    /// Returns the beam, the drive and the hub to the initial state while
    /// the clock goes on ([`PlanarSimulation::restart_keeping_clock`]; the
    /// spatial model keeps the same: time, step count, command counts).
    pub fn restart_keeping_clock(&mut self) {
        each!(mut self, sim => sim.restart_keeping_clock())
    }

    /// The configuration's parameters (in the spatial model, those it
    /// shares with the planar one: beam, drive, solver, x and y of gravity).
    pub fn params(&self) -> &Params {
        each!(self, sim => sim.params())
    }

    forward_to_drive! { read:
        /// Simulated time \[s\].
        fn time() -> f64;
        /// Steps completed.
        fn steps() -> u64;
        /// The deployed length L \[m\].
        fn deployed_length() -> f64;
        /// The speed the drive applies, after its limits [m/s].
        fn applied_speed() -> f64;
        /// The commanded deployment speed [m/s] (under a length goal: its
        /// heading).
        fn commanded_speed() -> f64;
        /// Commands refused since the start.
        fn rejected_commands() -> u64;
        /// Commands clamped to their limit since the start.
        fn clamped_commands() -> u64;
        /// The phase of the drive.
        fn phase() -> Phase;
        /// The length goal in force, if any.
        fn length_goal() -> Option<LengthGoal>;
        /// The hub's angle \[rad\] (0 for a fixed base).
        fn hub_angle() -> f64;
        /// The hub's applied rate [rad/s].
        fn hub_rate() -> f64;
        /// The hub rate in force [rad/s].
        fn commanded_hub_rate() -> f64;
    }

    forward_to_drive! { write:
        /// Sets the commanded deployment speed [m/s]: clamped to
        /// `deployment.max_speed` and counted, refused and counted when not
        /// finite; the rules of both models (`drive_methods` of
        /// [`super::command`], as [`PlanarSimulation::set_commanded_speed`]).
        fn set_commanded_speed(speed: f64) -> Result<CommandOutcome, CommandError>;
        /// Drive to `target` \[m\] and stop there at rest, at most `speed`
        /// \[m/s\] ([`PlanarSimulation::set_length_goal`]: the rules and the
        /// drive of both models).
        fn set_length_goal(target: f64, speed: Option<f64>) -> Result<LengthGoal, LengthGoalError>;
        /// Sets the commanded hub rate [rad/s]
        /// ([`PlanarSimulation::set_commanded_hub_rate`]: the rules of both
        /// models).
        fn set_commanded_hub_rate(rate: f64) -> Result<CommandOutcome, BaseCommandError>;
    }

    /// The planar nodal configuration `(x, y, theta)` per node, root
    /// first; refused in the spatial model.
    pub fn configuration(&self) -> Result<&[f64], PlanarOnly> {
        match &self.model {
            Variant::Planar(sim) => Ok(sim.configuration()),
            Variant::Spatial(_) => Err(PlanarOnly {
                what: "configuration",
            }),
        }
    }

    /// The planar nodal momenta per node, root first; refused in the
    /// spatial model.
    pub fn momenta(&self) -> Result<&[f64], PlanarOnly> {
        match &self.model {
            Variant::Planar(sim) => Ok(sim.momenta()),
            Variant::Spatial(_) => Err(PlanarOnly { what: "momenta" }),
        }
    }

    /// Whether a deployment speed command is accepted (applied, or clamped
    /// to `deployment.max_speed`) rather than refused: any finite value,
    /// in both models ([`PlanarSimulation::accepts_speed_command`]).
    pub fn accepts_speed_command(speed: f64) -> bool {
        PlanarSimulation::accepts_speed_command(speed)
    }

    /// Changes the drive's limits from the next step on
    /// ([`PlanarSimulation::set_drive_limits`]).
    pub fn set_drive_limits(
        &mut self,
        max_speed: Option<f64>,
        max_acceleration: Option<f64>,
    ) -> Result<(), ParamError> {
        each!(mut self, sim => sim.set_drive_limits(max_speed, max_acceleration))
    }

    /// Advances the simulation by `solver.time_step`.
    pub fn step(&mut self) -> Result<StepInfo, SolverError> {
        each!(mut self, sim => sim.step())
    }

    /// The state after the last step.
    pub fn snapshot(&self) -> Snapshot {
        let mut s = Snapshot::default();
        self.write_snapshot(&mut s);
        s
    }

    /// Writes the state after the last step into `out`, reusing its
    /// buffers; the spatial model fills [`Snapshot::out_of_plane`] too.
    pub fn write_snapshot(&self, out: &mut Snapshot) {
        each!(self, sim => sim.write_snapshot(out))
    }
}
