//! The spatial rod refuses a bad `[base]` as the planar model does (issue
//! 21: `SpatialDeployment::new` checked the section, the drive and the
//! tip but not the base, so a negative hub radius or a zero rate limit
//! reached the step).
//!
//! The oracle is the planar model's own validation: for each refused
//! value, the planar `Params::validate` of the same configuration names
//! the key and says what would be accepted; the spatial rod built from it
//! (`SpatialDeploymentProblem::from_params`) must refuse it with that very
//! error. Each test fails before the fix (the rod was built).

#[path = "common/spatial_rod.rs"]
mod spatial_rod;

use boomsim::core::spatial::{SpatialDeployment, SpatialDynamicsError};
use boomsim::core::{BaseMode, BaseParams, ParamError, Params, SpinUp};
use spatial_rod::{params, spatial, Rod};

fn rod_params(base: BaseParams) -> Params {
    let mut p = params(&Rod {
        elements: 8,
        time_step: 1e-3,
        rotary_inertia: 1e-4,
        max_acceleration: 1.0,
        at_full_length: boomsim::core::AtFullLength::Hold,
    });
    p.base = base;
    p
}

fn prescribed() -> BaseParams {
    BaseParams {
        mode: BaseMode::Prescribed,
        hub_radius: 0.05,
        ..BaseParams::default()
    }
}

/// The planar refusal of `base` (the oracle), checked to name `key`, and
/// the spatial rod's refusal of the same base, which must be equal.
fn assert_refused_as_planar(base: BaseParams, key: &str) {
    let p = rod_params(base);
    let planar: ParamError = p
        .validate()
        .expect_err("the planar model refuses this base");
    assert_eq!(planar.key, key, "{planar}");
    match SpatialDeployment::new(spatial(&p, 0.0)) {
        Err(SpatialDynamicsError::Parameter(e)) => {
            assert_eq!(e, planar, "the planar model's error");
            let message = SpatialDynamicsError::Parameter(e).to_string();
            assert!(message.contains(key), "{message}");
        }
        Err(other) => panic!("refused, but not as the planar model: {other}"),
        Ok(_) => panic!("the spatial rod accepted the base the planar model refuses: {planar}"),
    }
}

/// The valid base of these tests is accepted by both (the refusals below
/// are the values', not the rod's).
#[test]
fn a_valid_prescribed_base_is_accepted_by_the_spatial_rod() {
    let p = rod_params(prescribed());
    p.validate().unwrap();
    SpatialDeployment::new(spatial(&p, 0.0)).unwrap();
}

#[test]
fn negative_hub_radius_is_refused_naming_base_hub_radius() {
    let base = BaseParams {
        hub_radius: -0.1,
        ..prescribed()
    };
    assert_refused_as_planar(base, "base.hub_radius");
}

#[test]
fn non_finite_hub_radius_is_refused_naming_base_hub_radius() {
    let base = BaseParams {
        hub_radius: f64::NAN,
        ..prescribed()
    };
    assert_refused_as_planar(base, "base.hub_radius");
}

#[test]
fn zero_max_rate_is_refused_naming_base_max_rate() {
    let base = BaseParams {
        max_rate: 0.0,
        ..prescribed()
    };
    assert_refused_as_planar(base, "base.max_rate");
}

#[test]
fn infinite_max_rate_is_refused_naming_base_max_rate() {
    let base = BaseParams {
        max_rate: f64::INFINITY,
        ..prescribed()
    };
    assert_refused_as_planar(base, "base.max_rate");
}

#[test]
fn negative_max_angular_acceleration_is_refused_naming_its_key() {
    let base = BaseParams {
        max_angular_acceleration: -1.0,
        ..prescribed()
    };
    assert_refused_as_planar(base, "base.max_angular_acceleration");
}

#[test]
fn initial_rate_beyond_max_rate_is_refused_naming_base_initial_rate() {
    let base = BaseParams {
        initial_rate: 2.0,
        max_rate: 1.0,
        ..prescribed()
    };
    assert_refused_as_planar(base, "base.initial_rate");
}

#[test]
fn hub_radius_on_a_fixed_base_is_refused_naming_base_hub_radius() {
    let base = BaseParams {
        mode: BaseMode::Fixed,
        ..prescribed()
    };
    assert_refused_as_planar(base, "base.hub_radius");
}

#[test]
fn free_hub_without_inertia_is_refused_naming_base_hub_inertia() {
    let base = BaseParams {
        mode: BaseMode::Free,
        ..prescribed()
    };
    assert_refused_as_planar(base, "base.hub_inertia");
}

#[test]
fn hub_inertia_on_a_prescribed_base_is_refused_naming_base_hub_inertia() {
    let base = BaseParams {
        hub_inertia: 1.0,
        ..prescribed()
    };
    assert_refused_as_planar(base, "base.hub_inertia");
}

#[test]
fn spin_up_beyond_max_rate_is_refused_naming_base_spin_up_rate() {
    let base = BaseParams {
        spin_up: Some(SpinUp {
            rate: 20.0,
            time: 1.0,
        }),
        ..prescribed()
    };
    assert_refused_as_planar(base, "base.spin_up.rate");
}

#[test]
fn spin_up_of_zero_time_is_refused_naming_base_spin_up_time() {
    let base = BaseParams {
        spin_up: Some(SpinUp {
            rate: 1.0,
            time: 0.0,
        }),
        ..prescribed()
    };
    assert_refused_as_planar(base, "base.spin_up.time");
}

#[test]
fn spin_up_on_a_free_hub_is_refused_naming_base_spin_up() {
    let base = BaseParams {
        mode: BaseMode::Free,
        hub_inertia: 1.0,
        spin_up: Some(SpinUp {
            rate: 1.0,
            time: 1.0,
        }),
        ..prescribed()
    };
    assert_refused_as_planar(base, "base.spin_up");
}
