//! The converged check with the residual alone (module docs of
//! [`super`], "The converged check") against the full assembly at every
//! check: two copies of the same rod stepped side by side, one of them
//! forming the tangent at every assembly as before, must agree bit for
//! bit (every node's state, every step's info: Newton counts, residual
//! histories, balances, reactions), while the residual-only assembly is
//! taken at every converged sub-step. The oracle is the former evaluation
//! itself (the full assembly), run in the same test.

use super::*;

/// The converged checks of a rod's Newton iterations.
#[derive(Debug, Clone, Copy, Default)]
pub(super) struct Probe {
    /// The full assembly at every check (the former evaluation).
    pub full: bool,
    /// Assemblies where a convergence test could pass.
    pub checks: u64,
    /// Checks that did not converge (assembled again with the tangent).
    pub misses: u64,
}

impl Probe {
    /// Counts a check; whether its residual is assembled alone.
    pub fn count(&mut self, check: bool) -> bool {
        if check {
            self.checks += 1;
        }
        check && !self.full
    }
}

/// The STEM boom's section (`config/spatial-stem-boom.toml`).
fn stem_section() -> SpatialSection {
    SpatialSection {
        axial: 8.1073e5,
        shear_y: 1.2161e5,
        shear_z: 1.2161e5,
        torsion: 1.6345e-3,
        bending_y: 14.264,
        bending_z: 17.367,
    }
}

fn problem(
    elements: usize,
    deployment: DeploymentParams,
    gravity: [f64; 3],
    damping_time: f64,
    chi: f64,
    tip: Option<TipParams>,
) -> SpatialDeploymentProblem {
    SpatialDeploymentProblem {
        section: stem_section(),
        mass_per_length: 0.052254,
        rotary_inertia_per_length: [2.0387e-6, 9.1937e-7, 1.1193e-6],
        elements,
        deployment,
        base: BaseParams::default(),
        gravity,
        damping_time,
        high_frequency_dissipation: chi,
        tip,
        time_step: 1e-3,
        min_time_step: 1e-6,
        newton_tolerance: 1e-12,
        max_newton_iterations: 25,
        energy_tolerance: 1e-9,
    }
}

/// Steps the rod and its copy with the full assembly at every check
/// `steps` times (and `speeds`, commanded in turn every 40 steps), and
/// asserts that they agree bit for bit; returns the residual-only rod's
/// checks and misses and its Newton iterations.
fn side_by_side(problem: SpatialDeploymentProblem, steps: usize, speeds: &[f64]) -> (Probe, u64) {
    let mut alone = SpatialDeployment::new(problem).unwrap();
    let mut full = alone.clone();
    full.check.full = true;
    let mut iterations = 0u64;
    for step in 0..steps {
        if step % 40 == 39 && !speeds.is_empty() {
            let speed = speeds[(step / 40) % speeds.len()];
            alone.set_commanded_speed(speed).unwrap();
            full.set_commanded_speed(speed).unwrap();
        }
        let (a, f) = (alone.step(), full.step());
        assert_eq!(format!("{a:?}"), format!("{f:?}"), "step {step}: info");
        iterations += u64::from(a.unwrap().newton_iterations);
        for i in 0..alone.nodes() {
            let (x, y) = (alone.node(i), full.node(i));
            assert_eq!(format!("{x:?}"), format!("{y:?}"), "step {step}, node {i}");
        }
    }
    // The copy formed the tangent at each of the same checks.
    assert_eq!(full.check.checks, alone.check.checks);
    assert_eq!(full.check.misses, 0);
    assert!(alone.check.checks > 0, "no converged check");
    (alone.check, iterations)
}

/// The STEM boom deploying at 0.02 m/s from 0.45 m in its 1 g ground test
/// (the case of `benches/spatial_step.rs`, `deploy_step`), 24 elements,
/// undamped, then stopped, retracted and deployed again.
#[test]
fn deploying_stem_boom_with_the_residual_alone_at_the_check_is_the_full_assembly_bit_for_bit() {
    let deployment = DeploymentParams {
        initial_length: 0.45,
        min_length: 0.05,
        max_length: 1.0,
        speed: 0.02,
        max_speed: 0.1,
        max_acceleration: 0.5,
        at_full_length: AtFullLength::Hold,
    };
    let p = problem(24, deployment, [0.0, -9.80665, 0.0], 0.0, 0.0, None);
    let (probe, iterations) = side_by_side(p, 240, &[0.0, -0.05, 0.08]);
    // Every step's last assembly is a check: at least one per step.
    assert!(probe.checks >= 240, "{probe:?}");
    println!("{probe:?}, {iterations} Newton iterations in 240 steps");
}

/// Damped, with the high-frequency dissipation, a tip body and gravity
/// out of the plane, deployed into its release and flying free (the
/// rank-6 part of the tangent in free flight).
#[test]
fn damped_dissipative_rod_through_its_release_with_the_residual_alone_is_the_full_assembly() {
    let deployment = DeploymentParams {
        initial_length: 0.9,
        min_length: 0.2,
        max_length: 1.0,
        speed: 0.5,
        max_speed: 0.5,
        max_acceleration: 1.0,
        at_full_length: AtFullLength::Release,
    };
    let tip = Some(TipParams {
        mass: 0.02,
        inertia: [1e-6, 2e-6, 3e-6],
    });
    let p = problem(8, deployment, [0.0, -9.80665, 3.0], 2e-3, 0.5, tip);
    let (probe, iterations) = side_by_side(p, 400, &[]);
    println!("{probe:?}, {iterations} Newton iterations in 400 steps");
}
