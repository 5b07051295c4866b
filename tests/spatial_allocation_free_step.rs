//! `SpatialRod::step` allocates nothing: all its storage is allocated in
//! `SpatialRod::new`. A counting global allocator counts every allocation
//! made on the test's own thread (the harness's other threads cannot
//! disturb the count), and the count over steps must be exactly zero, with
//! the root clamped and in free flight, with and without Kelvin-Voigt
//! damping, through steps the step control cuts into sub-steps, and
//! through a step refused after the last cut (Newton failure, the state
//! restored). Nothing is timed.

#[path = "common/counting_alloc.rs"]
mod counting_alloc;

use counting_alloc::allocations;

use boomsim::core::spatial::{
    SpatialDynamicsProblem, SpatialNodeState, SpatialRod, SpatialRoot, SpatialSection,
};

fn rod(
    root: SpatialRoot,
    max_newton_iterations: u32,
    damping_time: f64,
    time_step: f64,
) -> SpatialRod {
    let n = 12;
    let mut rod = SpatialRod::new(SpatialDynamicsProblem {
        section: SpatialSection {
            axial: 1e3,
            shear_y: 5e2,
            shear_z: 4e2,
            torsion: 1.0,
            bending_y: 2.0,
            bending_z: 1.5,
        },
        mass_per_length: 1.0,
        rotary_inertia_per_length: [2e-3, 1e-3, 1e-3],
        length: 1.0,
        elements: n,
        root,
        gravity: [0.0, -9.81, 0.0],
        damping_time,
        time_step,
        // Damped too at 1e-12: the damped free flight's residual had a
        // round-off floor of 1e-12 to 3e-12 from step 37 on (the end
        // strains formed from the chord of the rounded end positions, the
        // ratios of (D6) and (D8) dividing that rounding by a vanishing
        // deformation increment; this test ran its damped rods at 1e-10).
        // The chord is now formed from the increments and `W_2 - W_1`
        // from the strain increments (`core::spatial::discrete`, D6').
        newton_tolerance: 1e-12,
        max_newton_iterations,
        energy_tolerance: 1e-9,
    })
    .unwrap();
    let state: Vec<_> = (0..=n)
        .map(|i| {
            let s = i as f64 / n as f64;
            let moving = root == SpatialRoot::Free || i > 0;
            SpatialNodeState {
                position: [s, 0.0, 0.0],
                rotation: [1.0, 0.0, 0.0, 0.0],
                velocity: if moving {
                    [0.0, 0.3 * s, 2.0 * s]
                } else {
                    [0.0; 3]
                },
                angular_velocity: if moving { [3.0, -2.0, 0.5] } else { [0.0; 3] },
            }
        })
        .collect();
    rod.set_state(&state).unwrap();
    rod
}

#[test]
fn the_spatial_step_allocates_nothing_clamped_free_and_refused() {
    for root in [SpatialRoot::Clamped, SpatialRoot::Free] {
        for damping_time in [0.0, 0.01] {
            let mut r = rod(root, 25, damping_time, 5e-3);
            let before = allocations();
            for _ in 0..50 {
                r.step().unwrap();
            }
            assert_eq!(
                allocations() - before,
                0,
                "{root:?}, damping {damping_time}"
            );
        }
        // Steps too long for Newton, cut into sub-steps.
        let mut r = rod(root, 25, 0.0, 0.5);
        let before = allocations();
        for _ in 0..5 {
            r.step().unwrap();
        }
        assert_eq!(allocations() - before, 0, "{root:?}, cut steps");
        assert!(r.cuts() > 0, "{root:?}: no step was cut");
        // A refused step (one Newton iteration cannot converge at any
        // sub-step).
        let mut r = rod(root, 1, 0.0, 5e-3);
        let before = allocations();
        assert!(r.step().is_err());
        assert_eq!(allocations() - before, 0, "{root:?}, refused step");
    }
}
