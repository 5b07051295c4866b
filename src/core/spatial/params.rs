//! The parameters only the spatial model has (`solver.model = "spatial"`):
//! the section properties across and about the rod's axis that the planar
//! model does not need, and the third component of gravity. The shared
//! ones (`beam.axial_stiffness`, `beam.shear_stiffness` along y,
//! `beam.bending_stiffness` about z, ...) stay in [`crate::core::Params`].

use crate::core::params::{BeamParams, ParamError, Params};

use super::deploy::SpatialDeploymentProblem;
use super::element::SpatialSection;
use super::statics::{SpatialLoad, SpatialStaticProblem};

/// The `[beam]` keys of the spatial model, all required there (and refused
/// in the planar model), SI units.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SpatialBeamParams {
    /// `beam.lateral_bending_stiffness`: EI_y, bending about the section's
    /// y axis, out of the x-y plane [N m^2].
    pub lateral_bending_stiffness: f64,
    /// `beam.lateral_shear_stiffness`: GA_z, shear along the section's z
    /// axis (shear correction included) \[N\].
    pub lateral_shear_stiffness: f64,
    /// `beam.torsional_stiffness`: GJ [N m^2].
    pub torsional_stiffness: f64,
    /// `beam.lateral_rotary_inertia_per_length`: rho I_y [kg m].
    pub lateral_rotary_inertia_per_length: f64,
    /// `beam.polar_inertia_per_length`: rho J about the rod's axis [kg m].
    pub polar_inertia_per_length: f64,
}

/// What the spatial model adds to [`Params`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SpatialParams {
    pub beam: SpatialBeamParams,
    /// `environment.gravity` with its three components [m/s^2] (x along
    /// the guide, y up, z out of the plane); its x and y are also in
    /// `Params::environment.gravity`.
    pub gravity: [f64; 3],
}

/// The names of [`SpatialBeamParams`]' keys in `[beam]`, in field order.
pub const SPATIAL_BEAM_KEYS: [&str; 5] = [
    "lateral_bending_stiffness",
    "lateral_shear_stiffness",
    "torsional_stiffness",
    "lateral_rotary_inertia_per_length",
    "polar_inertia_per_length",
];

impl SpatialParams {
    /// Checks every value; the first offending key is named.
    pub fn validate(&self) -> Result<(), ParamError> {
        let b = &self.beam;
        let values = [
            b.lateral_bending_stiffness,
            b.lateral_shear_stiffness,
            b.torsional_stiffness,
            b.lateral_rotary_inertia_per_length,
            b.polar_inertia_per_length,
        ];
        const DOTTED: [&str; 5] = [
            "beam.lateral_bending_stiffness",
            "beam.lateral_shear_stiffness",
            "beam.torsional_stiffness",
            "beam.lateral_rotary_inertia_per_length",
            "beam.polar_inertia_per_length",
        ];
        for (key, v) in DOTTED.into_iter().zip(values) {
            if !(v.is_finite() && v > 0.0) {
                return Err(ParamError {
                    key,
                    value: format!("{v:?}"),
                    accepted: "a finite number > 0".into(),
                });
            }
        }
        if !self.gravity[2].is_finite() {
            return Err(ParamError {
                key: "environment.gravity",
                value: format!("{:?}", self.gravity),
                accepted: "three finite numbers [m/s^2] in the spatial model".into(),
            });
        }
        Ok(())
    }

    /// The section stiffnesses: `EA`, `GA_y`, `EI_z` from the shared keys,
    /// the rest from the spatial ones.
    pub fn section(&self, beam: &BeamParams) -> SpatialSection {
        SpatialSection {
            axial: beam.axial_stiffness,
            shear_y: beam.shear_stiffness,
            shear_z: self.beam.lateral_shear_stiffness,
            torsion: self.beam.torsional_stiffness,
            bending_y: self.beam.lateral_bending_stiffness,
            bending_z: beam.bending_stiffness,
        }
    }
}

impl SpatialStaticProblem {
    /// The fully deployed spatial cantilever of a configuration under its
    /// gravity, a tip body's weight as a dead tip force (the counterpart of
    /// `StaticProblem::full_length`).
    pub fn full_length(params: &Params, spatial: &SpatialParams) -> Self {
        Self {
            section: spatial.section(&params.beam),
            mass_per_length: params.beam.mass_per_length,
            length: params.deployment.max_length,
            elements: params.solver.elements,
            load: SpatialLoad {
                gravity: spatial.gravity,
                tip_force: params
                    .tip
                    .map_or([0.0; 3], |t| spatial.gravity.map(|g| t.mass * g)),
                tip_moment: [0.0; 3],
            },
            tolerance: params.solver.newton_tolerance,
            max_iterations: params.solver.max_newton_iterations,
        }
    }
}

impl SpatialDeploymentProblem {
    /// The deploying spatial rod of a configuration: its beam, drive,
    /// gravity (three components), damping, tip body and solver settings.
    pub fn from_params(params: &Params, spatial: &SpatialParams) -> Self {
        let (b, s) = (&params.beam, &params.solver);
        Self {
            section: spatial.section(b),
            mass_per_length: b.mass_per_length,
            rotary_inertia_per_length: [
                spatial.beam.polar_inertia_per_length,
                spatial.beam.lateral_rotary_inertia_per_length,
                b.rotary_inertia_per_length,
            ],
            elements: s.elements,
            deployment: params.deployment.clone(),
            base: params.base.clone(),
            gravity: spatial.gravity,
            damping_time: b.damping_time,
            high_frequency_dissipation: s.high_frequency_dissipation,
            tip: params.tip,
            time_step: s.time_step,
            min_time_step: s.min_time_step(),
            newton_tolerance: s.newton_tolerance,
            max_newton_iterations: s.max_newton_iterations,
            energy_tolerance: s.energy_tolerance,
        }
    }
}
