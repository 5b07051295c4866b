//! The spatial model behind [`crate::core::Simulation`]: a configuration's
//! parameters ([`Params`] and [`SpatialParams`]), its rod on the moving grid
//! ([`SpatialDeployment`]) and the books of its last step: the step, the
//! drive's limits, the restart and the snapshot. The clock, the drive, the
//! commands and the hub are the rod's, with the planar model's methods and
//! rules written once for both (`drive_methods` of
//! [`crate::core::dynamics::command`]); [`crate::core::Simulation`] reads
//! and sets them on the rod.
//!
//! # What the snapshot holds ([`Snapshot`], written in `deploy::observe`)
//!
//! * Per node: `x`, `y` and (in [`Snapshot::out_of_plane`]) `z` and the
//!   section's orientation as the unit quaternion the rod carries (turning
//!   continuously, its sign not normalized). `theta` is the rotation about
//!   z of the section normal's projection on the x-y plane, `atan2(n_y,
//!   n_x)` in `(-pi, pi]` (for a rod in the plane: the planar angle).
//! * Per node momenta: `px`, `py` the translational momenta (as the planar
//!   ones); `ptheta` the z component of the node's spatial angular momentum
//!   (the planar `ptheta` for a rod in the plane); z's momentum and the
//!   other angular components are not in the snapshot.
//! * Per element, in its section frame at the midpoint (the strains of
//!   [`super::element`] on the current grid's element length): `C Gamma =
//!   (axial_force, shear_force, lateral_shear_force)`, `D K =
//!   (torsional_moment, lateral_bending_moment, bending_moment)`.
//! * The tip: the tip node's pose, its material velocity (x, y) and the z
//!   component of its spatial angular velocity.
//! * The energies, the energy balance of the last step (its terms as the
//!   planar ones, `hub_work` the work of a turning hub (`deploy`, "A
//!   turning hub"); `numerical_dissipation` what the high-frequency
//!   dissipation took, `deploy`, "The high-frequency dissipation", 0 at
//!   `solver.high_frequency_dissipation = 0`) and the guide's reaction: `(force x, force y, moment z)`
//!   as the planar reaction (on a turning hub in the guide's axes at the
//!   mid angle), `(force z, moment x, moment y)` in
//!   [`Snapshot::out_of_plane`].
//! * The hub: its angle, rate and commanded rate, as the planar model's.
//!
//! # Not yet in the spatial model
//!
//! The paper's literal transport (`solver.transport = "paper_literal"`):
//! refused by [`check_spatial_support`] with the key named, when a
//! configuration is loaded and when the simulation is made. The
//! high-frequency dissipation (`solver.high_frequency_dissipation` in [0,
//! 1]) is the spatial rod's own ([`super::deploy`]).
//! A turning hub (`base.mode = "prescribed"`, its rate commands and
//! `base.spin_up`, or `"free"`) turns the rod's root as in the planar
//! model.
//!
//! A tip body (`[tip]`: `mass`, `inertia = [Jx, Jy, Jz]` about the section
//! axes at the tip) is carried by the rod's tip node
//! ([`super::deploy`]); the static solve takes its weight as a dead tip
//! force.

use crate::core::dynamics::{SolverError, StepInfo};
use crate::core::grid::TransportModel;
use crate::core::params::{ParamError, Params, TipParams};
use crate::core::snapshot::Snapshot;

use super::deploy::{SpatialDeployStepInfo, SpatialDeployment, SpatialDeploymentProblem};
use super::dynamics::SpatialDynamicsError;
use super::params::SpatialParams;

/// The model a configuration asks for (`solver.model`, `"planar"` when
/// absent).
#[derive(Debug, Clone, PartialEq)]
pub enum Model {
    /// The planar model: the configuration's [`Params`] are all there is.
    Planar,
    /// The spatial model: what it adds to the [`Params`].
    Spatial(SpatialParams),
}

impl Model {
    /// `solver.model`'s value: `"planar"` or `"spatial"`.
    pub fn name(&self) -> &'static str {
        match self {
            Model::Planar => "planar",
            Model::Spatial(_) => "spatial",
        }
    }
}

/// Refuses, with the key named, a setting of `params` the spatial model
/// does not take yet (module docs).
pub fn check_spatial_support(params: &Params) -> Result<(), ParamError> {
    if params.solver.transport != TransportModel::RelativeToGrid {
        return Err(ParamError {
            key: "solver.transport",
            value: "\"paper_literal\"".into(),
            accepted: "\"relative_to_grid\" with solver.model = \"spatial\"".into(),
        });
    }
    Ok(())
}

/// Checks a tip body of the spatial model: `tip.mass` and each of
/// `tip.inertia = [Jx, Jy, Jz]` finite and `>= 0` (the spatial rod turns
/// the body about every axis; the planar rule, `Jz` only, does not apply).
pub fn check_spatial_tip(tip: &TipParams) -> Result<(), ParamError> {
    if !(tip.mass.is_finite() && tip.mass >= 0.0) {
        return Err(ParamError {
            key: "tip.mass",
            value: format!("{:?}", tip.mass),
            accepted: "a finite number >= 0 (kilograms)".into(),
        });
    }
    if !tip.inertia.iter().all(|j| j.is_finite() && *j >= 0.0) {
        return Err(ParamError {
            key: "tip.inertia",
            value: format!("{:?}", tip.inertia),
            accepted: "[Jx, Jy, Jz], each a finite number >= 0 (kg m^2)".into(),
        });
    }
    Ok(())
}

/// Validates `params` of the spatial model: every shared key by the
/// planar rules, the tip body by [`check_spatial_tip`], then what the
/// spatial model does not take ([`check_spatial_support`]).
fn validate_spatial(params: &Params) -> Result<(), ParamError> {
    let mut shared = params.clone();
    if let Some(tip) = shared.tip.take() {
        check_spatial_tip(&tip)?;
    }
    shared.validate()?;
    check_spatial_support(params)
}

/// The spatial model of a configuration, run in time (module docs).
#[derive(Debug, Clone)]
pub struct SpatialSimulation {
    params: Params,
    spatial: SpatialParams,
    rod: SpatialDeployment,
    /// The books of the last step (default before the first).
    last: SpatialDeployStepInfo,
}

impl SpatialSimulation {
    /// The rod of `deployment.initial_length` straight along the guide,
    /// moving with the phantom beam at the initial applied speed.
    pub fn new(params: Params, spatial: SpatialParams) -> Result<Self, ParamError> {
        validate_spatial(&params)?;
        spatial.validate()?;
        let problem = SpatialDeploymentProblem::from_params(&params, &spatial);
        let rod = SpatialDeployment::new(problem).map_err(invalid)?;
        Ok(Self {
            params,
            spatial,
            rod,
            last: SpatialDeployStepInfo::default(),
        })
    }

    /// The rod on the moving grid.
    pub fn rod(&self) -> &SpatialDeployment {
        &self.rod
    }

    pub fn spatial_params(&self) -> &SpatialParams {
        &self.spatial
    }

    /// What the last step did (its energy balance, reaction, iterations).
    pub fn last_step(&self) -> &SpatialDeployStepInfo {
        &self.last
    }

    pub fn params(&self) -> &Params {
        &self.params
    }

    /// The rod, to read and set its drive, commands and hub (its
    /// `drive_methods`, [`crate::core::dynamics::command`]); its drive's
    /// limits change only through [`Self::set_drive_limits`].
    pub(crate) fn rod_mut(&mut self) -> &mut SpatialDeployment {
        &mut self.rod
    }

    /// `deployment.max_speed`, `deployment.max_acceleration` from the next
    /// step on, with the planar model's rules (refused with nothing changed
    /// if the parameters would not validate).
    pub fn set_drive_limits(
        &mut self,
        max_speed: Option<f64>,
        max_acceleration: Option<f64>,
    ) -> Result<(), ParamError> {
        let params =
            self.params
                .with_valid_drive_limits(max_speed, max_acceleration, validate_spatial)?;
        self.rod.set_drive(&params.deployment);
        self.params = params;
        Ok(())
    }

    /// The initial state again, the clock, the step count and the command
    /// counts kept (as the planar model's).
    pub fn restart_keeping_clock(&mut self) {
        let problem = SpatialDeploymentProblem::from_params(&self.params, &self.spatial);
        let mut fresh = SpatialDeployment::new(problem)
            .expect("the parameters were validated when this simulation was made");
        fresh.keep_clock_of(&self.rod);
        self.rod = fresh;
        self.last = SpatialDeployStepInfo::default();
    }

    /// Advances by `solver.time_step`; a refused step leaves the state
    /// where it was.
    pub fn step(&mut self) -> Result<StepInfo, SolverError> {
        let info = self.rod.step()?;
        self.last = info;
        Ok(StepInfo {
            newton_iterations: info.newton_iterations,
            residual: info.residual,
            sub_steps: info.sub_steps,
            cuts: info.cuts,
            released: info.released,
            reached_target: info.reached_target,
        })
    }

    /// The state after the last step (module docs), reusing `out`'s buffers.
    pub fn write_snapshot(&self, out: &mut Snapshot) {
        self.rod.write_snapshot(&self.last, out);
    }
}

/// The rod's refusal of a value the configuration's validation let pass,
/// as a parameter error.
fn invalid(e: SpatialDynamicsError) -> ParamError {
    match e {
        SpatialDynamicsError::Invalid {
            what,
            value,
            accepted,
        } => ParamError {
            key: what,
            value,
            accepted: accepted.into(),
        },
        SpatialDynamicsError::Parameter(e) => e,
        other => ParamError {
            key: "solver.model",
            value: "\"spatial\"".into(),
            accepted: other.to_string(),
        },
    }
}
