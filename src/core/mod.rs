//! The solver core.

pub mod params;
pub mod snapshot;

pub use params::{AtFullLength, BeamParams, DeploymentParams, EnvironmentParams, ParamError, Params, SolverParams};
pub use snapshot::{ElementForces, Energies, NodeMomentum, NodePose, Phase, Snapshot, TipState};
