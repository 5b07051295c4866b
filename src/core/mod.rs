//! The solver core: Downer & Park's deploying geometrically exact
//! Timoshenko beam on a moving finite-element grid, integrated with the
//! space-time finite-element discretization of Hamilton's law.
//!
//! * [`element`]: the two-node geometrically exact (Reissner) element, its
//!   internal force and tangent, and the energy-conserving discrete force.
//! * [`grid`]: the moving reference grid and the kinetic matrices (Eq. 31),
//!   with the transport velocity actually used.
//! * [`dynamics`]: Eqs. (43)-(47) with the discrete force, the energy
//!   balance and the guide reaction of every step, events at the ends of
//!   travel, step control that refuses dishonest steps; and [`Simulation`],
//!   one type for both models (`solver.model`), built by
//!   [`Simulation::of_model`].
//! * [`statics`]: the static reference shape by Newton with load stepping,
//!   its stability from the inertia of the tangent stiffness, and the way
//!   off an unstable equilibrium to a stable one.
//! * [`spatial`]: the spatial (Simo-Reissner) rod: its objective element,
//!   the static solve of the clamped rod in three dimensions, its
//!   energy- and momentum-conserving step at a fixed length, and the rod on
//!   the moving grid (deployment, retraction, release, a tip body), which
//!   calls the planar core's grid and drive; behind `Simulation` as its
//!   spatial variant ([`spatial::model`]).
//! * [`linalg`]: the block-tridiagonal solve of the Newton step (and faer's
//!   sparse LU, kept for comparison).
//!
//! This module depends on nalgebra, faer and serde only; it knows nothing of
//! ROS, files or the command line.

pub mod dynamics;
pub(crate) mod element;
pub(crate) mod grid;
pub(crate) mod linalg;
pub mod params;
pub mod snapshot;
pub mod spatial;
pub mod statics;

pub use dynamics::{
    BaseCommandError, CommandError, LengthGoal, LengthGoalError, PlanarOnly, PlanarSimulation,
    Simulation, SolverError, StepInfo, MAX_ELEMENT_STRETCH, MIN_GOAL_SPEED,
};
pub use grid::TransportModel;
pub use linalg::LinearSolverKind;
pub use params::{
    AtFullLength, BaseMode, BaseParams, BeamParams, DeploymentParams, EnvironmentParams,
    ParamError, Params, SolverParams, SpinUp, TipParams, MAX_OFFLINE_STEPS,
};
pub use snapshot::{
    ElementForces, ElementOutOfPlane, Energies, EnergyBalance, GuideReaction, HubSnapshot,
    NodeMomentum, NodeOutOfPlane, NodePose, OutOfPlane, Phase, ReactionOutOfPlane, SectionRotation,
    Snapshot, TipState,
};
pub use statics::{
    solve_static, StaticError, StaticLoad, StaticProblem, StaticSolution, UnstableEquilibrium,
};
