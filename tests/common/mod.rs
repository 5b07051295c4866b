//! Helpers shared by the integration tests: configurations and running the
//! binary; no reference solutions (each test file writes its own oracle).
#![allow(dead_code)]

use boomsim::core::Params;

/// The DDS harness of `tests/node_dds.rs` (feature `ros2`).
#[cfg(feature = "ros2")]
pub mod dds;

/// The tests' one pseudo-random generator (xorshift64, seeded).
pub mod xorshift;

/// A shipped configuration file with `--set`-style overrides.
pub fn config(name: &str, sets: &[&str]) -> Params {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("config")
        .join(format!("{name}.toml"));
    let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
    boomsim::config::load(Some(&path), &sets)
        .unwrap_or_else(|e| panic!("{e}"))
        .params
}

/// The binary under test.
pub const BIN: &str = env!("CARGO_BIN_EXE_boomsim");

/// The repository root (configs and fixtures are found from here).
pub fn root() -> &'static std::path::Path {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
}

/// A fresh path `name` in the test's scratch folder `dir`.
pub fn tmp_in(dir: &str, name: &str) -> std::path::PathBuf {
    let dir = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join(dir);
    std::fs::create_dir_all(&dir).unwrap();
    let p = dir.join(name);
    let _ = std::fs::remove_file(&p);
    p
}

/// Runs the binary from the repository root and collects its output.
pub fn boomsim(args: &[&str]) -> std::process::Output {
    std::process::Command::new(BIN)
        .args(args)
        .current_dir(root())
        .output()
        .expect("run boomsim")
}

pub fn stderr(o: &std::process::Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

pub fn stdout(o: &std::process::Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

/// A slender beam in units where EI = rhoA = 1 (EA = GA = 1e6, rhoI =
/// 1e-6): nearly inextensible and shear-rigid, the Euler-Bernoulli limit
/// the closed-form and Galerkin references assume.
pub fn unit_slender_beam() -> boomsim::core::BeamParams {
    boomsim::core::BeamParams {
        axial_stiffness: 1e6,
        shear_stiffness: 1e6,
        bending_stiffness: 1.0,
        mass_per_length: 1.0,
        rotary_inertia_per_length: 1e-6,
        damping_time: 0.0,
    }
}

/// Solver settings with a tight Newton tolerance (1e-10, 25 iterations).
pub fn tight_solver(
    elements: usize,
    time_step: f64,
    transport: boomsim::core::TransportModel,
) -> boomsim::core::SolverParams {
    boomsim::core::SolverParams {
        elements,
        time_step,
        duration: 0.0,
        newton_tolerance: 1e-10,
        max_newton_iterations: 25,
        energy_tolerance: 1e-7,
        min_time_step: None,
        transport,
        high_frequency_dissipation: 0.0,
    }
}

/// A clamped beam of unit length held at that length, without gravity
/// (deployment limits that never act).
pub fn held_unit_beam(
    beam: boomsim::core::BeamParams,
    solver: boomsim::core::SolverParams,
) -> boomsim::core::Params {
    boomsim::core::Params {
        beam,
        deployment: boomsim::core::DeploymentParams {
            initial_length: 1.0,
            min_length: 0.5,
            max_length: 1.0 + 1e-9,
            speed: 0.0,
            max_speed: 1.0,
            max_acceleration: 1.0,
            at_full_length: boomsim::core::AtFullLength::Hold,
        },
        environment: boomsim::core::EnvironmentParams {
            gravity: [0.0, 0.0],
        },
        solver,
        base: Default::default(),
        tip: None,
    }
}

/// A very stiff unit beam (EA = GA = 1e8, EI = 1e6 against rhoA = 1,
/// rhoI = 1e-6; 16 elements, Newton tolerance 1e-12, time step `h`)
/// deployed at 0.2 m/s from 0.2 m to 1 m without gravity from a free hub
/// of radius `radius` and inertia `inertia` turning at 1 rad/s: the
/// rigid-limit deployment. A Kelvin-Voigt damping time of 1 ms overdamps
/// the very fast bending modes the start excites (the internal forces'
/// damping exerts no net torque).
pub fn stiff_beam_on_a_free_hub(radius: f64, inertia: f64, h: f64) -> boomsim::core::Params {
    let beam = boomsim::core::BeamParams {
        axial_stiffness: 1e8,
        shear_stiffness: 1e8,
        bending_stiffness: 1e6,
        mass_per_length: 1.0,
        rotary_inertia_per_length: 1e-6,
        damping_time: 1e-3,
    };
    let mut solver = tight_solver(16, h, boomsim::core::TransportModel::RelativeToGrid);
    solver.newton_tolerance = 1e-12;
    let mut params = held_unit_beam(beam, solver);
    params.deployment.initial_length = 0.2;
    params.deployment.min_length = 0.1;
    params.deployment.speed = 0.2;
    params.base = boomsim::core::BaseParams {
        mode: boomsim::core::BaseMode::Free,
        hub_radius: radius,
        initial_rate: 1.0,
        hub_inertia: inertia,
        ..boomsim::core::BaseParams::default()
    };
    params
}
