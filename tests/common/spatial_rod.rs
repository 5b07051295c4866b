//! The rod of the spatial deployment tests against the planar model: the
//! planar `Params` of a uniform strip (`EA = GA = 1e4`, `EI = 1`, `rhoA =
//! 1`, deployed from 0.5 m within [0.2, 1.0] m at up to 0.5 m/s, gravity
//! -1 m/s^2 along y) and its spatial problem (`EI_y = EI / 2`, `GJ = 0.3
//! EI`, `rho J = 2 rho I`), shared by the tests that compare the two.

use boomsim::core::spatial::{SpatialBeamParams, SpatialDeploymentProblem, SpatialParams};
use boomsim::core::{
    AtFullLength, BeamParams, DeploymentParams, EnvironmentParams, Params, SolverParams,
    TransportModel,
};

/// What varies between the tests.
pub struct Rod {
    pub elements: usize,
    /// [s]
    pub time_step: f64,
    /// rho I [kg m].
    pub rotary_inertia: f64,
    /// [m/s^2]
    pub max_acceleration: f64,
    pub at_full_length: AtFullLength,
}

pub fn params(rod: &Rod) -> Params {
    Params {
        beam: BeamParams {
            axial_stiffness: 1e4,
            shear_stiffness: 1e4,
            bending_stiffness: 1.0,
            mass_per_length: 1.0,
            rotary_inertia_per_length: rod.rotary_inertia,
            damping_time: 0.0,
        },
        deployment: DeploymentParams {
            initial_length: 0.5,
            min_length: 0.2,
            max_length: 1.0,
            speed: 0.0,
            max_speed: 0.5,
            max_acceleration: rod.max_acceleration,
            at_full_length: rod.at_full_length,
        },
        environment: EnvironmentParams {
            gravity: [0.0, -1.0],
        },
        solver: SolverParams {
            elements: rod.elements,
            time_step: rod.time_step,
            duration: 0.0,
            newton_tolerance: 1e-12,
            max_newton_iterations: 25,
            energy_tolerance: 1e-7,
            min_time_step: None,
            transport: TransportModel::RelativeToGrid,
            high_frequency_dissipation: 0.0,
        },
        base: Default::default(),
        tip: None,
    }
}

/// The spatial problem of `p` with the gravity's z component `gz`.
pub fn spatial(p: &Params, gz: f64) -> SpatialDeploymentProblem {
    let b = &p.beam;
    let sp = SpatialParams {
        beam: SpatialBeamParams {
            lateral_bending_stiffness: 0.5 * b.bending_stiffness,
            lateral_shear_stiffness: b.shear_stiffness,
            torsional_stiffness: 0.3 * b.bending_stiffness,
            lateral_rotary_inertia_per_length: b.rotary_inertia_per_length,
            polar_inertia_per_length: 2.0 * b.rotary_inertia_per_length,
        },
        gravity: [p.environment.gravity[0], p.environment.gravity[1], gz],
    };
    SpatialDeploymentProblem::from_params(p, &sp)
}

/// The energy scale of a step's balance: the largest of the end state's
/// kinetic + strain + |gravitational| energy and each term of the balance
/// (the measure the spatial deployment tests hold the residual to).
#[allow(dead_code)] // (not every test that includes this file audits a balance)
pub fn balance_scale(
    b: &boomsim::core::EnergyBalance,
    end: &boomsim::core::spatial::SpatialEnergies,
) -> f64 {
    [
        b.change,
        b.grid_kinetic,
        b.grid_strain,
        b.grid_gravity,
        b.dissipation,
        b.hub_work,
    ]
    .iter()
    .fold(end.kinetic + end.strain + end.gravity.abs(), |a, x| {
        a.max(x.abs())
    })
}
