//! The spatial rod's time step against the planar core's (criterion,
//! `harness = false`).
//!
//! * `held_step/planar/N` and `held_step/spatial/N`: one step of the paper's
//!   example 1 beam (`config/paper-ex1-nu100.toml`) held at its full length
//!   (0.2794 m, `deployment.speed = 0`) as a cantilever falling from
//!   straight under gravity, h = 1e-4 s, N elements, from the state 30
//!   steps in; the planar `Simulation` and the spatial `SpatialRod` with the
//!   same section in both planes (`GJ = EI`, the spatial keys set to the
//!   planar ones) and the same Newton tolerance. Setup (cloning the state
//!   per batch) is excluded with `iter_batched`; each rod is built and
//!   warmed only when its benchmark is selected (so a filter, or a run
//!   under `valgrind --tool=callgrind`, pays for no other size).
//!
//! * `held_step/spatial_damped/N`: the same spatial rod with Kelvin-Voigt
//!   damping, `damping_time` = h (its cost: the strain operators and
//!   (D8) of `src/core/spatial/discrete.rs`).
//! * `deploy_step/spatial/N` and `deploy_step/planar/N` (N = 24, 1000):
//!   one step of h = 1 ms of the STEM boom (`config/spatial-stem-boom.toml`,
//!   its handbook section) deploying at 0.02 m/s, N elements, from the
//!   state 0.45 m out (started at 0.45 m, 30 steps in); the planar one the
//!   same boom in the planar model (its in-plane keys), for the ratio.
//!   Issue 21 asks the node to hold real time with at least 1,000 spatial
//!   elements at 1 ms steps: the spatial figure is to be under 1 ms.
//!   Callgrind, the mean of the 40 warm-up steps: 51.86 million
//!   instructions a step (59.97 million with the tangent formed at the
//!   converged check, before `SpatialDeployment::newton` took the residual
//!   alone there), 18,520 per element and Newton iteration against the
//!   planar one's 1,771 (10.5x); the figures and what the rest would take
//!   are in the docs of `src/core/spatial/discrete.rs` ("Cost").
//!   Criterion, one run: 14.8 ms against the planar 1.05 ms (14.1x).
//!
//! Each prints the Newton iterations per step of the next ten steps, so
//! that the cost per element per Newton iteration is `time / (iterations *
//! N)`; the figures of the closed-form element against the former jet are
//! in the docs of `src/core/spatial/element.rs` and in the README.
//!
//! `cargo bench --no-default-features --bench spatial_step -- --warm-up-time 1
//! --measurement-time 3 'held_step/(planar|spatial)/(24|384)$'`
//!
//! Instruction counts, where the shared machine makes times noisy: run the
//! bench binary (`target/release/deps/spatial_step-*`) under `valgrind
//! --tool=callgrind` with `--bench --profile-time 1 'held_step/spatial/24$'`
//! and divide the inclusive count of `SpatialRod::step` times its calls by
//! the calls of `SpatialTridiagonal::solve_in_place` (one per Newton
//! iteration; `BlockThomas::back_substitute` for the planar
//! `Simulation::step`) and by N.

use std::hint::black_box;
use std::path::Path;

use boomsim::config::Model;
use boomsim::core::spatial::{
    SpatialDeployment, SpatialDeploymentProblem, SpatialDynamicsProblem, SpatialRod, SpatialRoot,
    SpatialSection,
};
use boomsim::core::{Params, Simulation};
use criterion::{criterion_group, criterion_main, BatchSize, BenchmarkId, Criterion};

const SIZES: [usize; 5] = [6, 24, 96, 384, 1000];
/// Kelvin-Voigt damping of `held_step/spatial_damped` [s]: the step's
/// length, the paper beam's other parameters as they are.
const DAMPING_TIME: f64 = 1e-4;
const WARM_STEPS: usize = 30;
const PROBE_STEPS: usize = 10;

fn held_paper_beam(elements: usize) -> Params {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("config/paper-ex1-nu100.toml");
    let sets: Vec<String> = [
        "deployment.initial_length=0.2794".to_string(),
        "deployment.max_length=0.27941".to_string(),
        "deployment.speed=0".to_string(),
        "deployment.at_full_length=\"hold\"".to_string(),
        format!("solver.elements={elements}"),
    ]
    .into();
    boomsim::config::load(Some(&path), &sets)
        .expect("paper example config")
        .params
}

fn spatial_of(params: &Params) -> SpatialRod {
    let b = &params.beam;
    let g = params.environment.gravity;
    let problem = SpatialDynamicsProblem {
        section: SpatialSection {
            axial: b.axial_stiffness,
            shear_y: b.shear_stiffness,
            shear_z: b.shear_stiffness,
            torsion: b.bending_stiffness,
            bending_y: b.bending_stiffness,
            bending_z: b.bending_stiffness,
        },
        mass_per_length: b.mass_per_length,
        rotary_inertia_per_length: [b.rotary_inertia_per_length; 3],
        length: params.deployment.initial_length,
        elements: params.solver.elements,
        root: SpatialRoot::Clamped,
        gravity: [g[0], g[1], 0.0],
        damping_time: b.damping_time,
        time_step: params.solver.time_step,
        newton_tolerance: params.solver.newton_tolerance,
        max_newton_iterations: params.solver.max_newton_iterations,
        energy_tolerance: params.solver.energy_tolerance,
    };
    SpatialRod::new(problem).expect("valid spatial problem")
}

/// `system` after the warm-up steps, and its mean Newton iterations per
/// step over the probe steps (`step` returns a step's iterations).
fn warmed<S: Clone>(mut system: S, step: impl Fn(&mut S) -> u32) -> (S, f64) {
    for _ in 0..WARM_STEPS {
        step(&mut system);
    }
    let mut probe = system.clone();
    let iterations: u32 = (0..PROBE_STEPS).map(|_| step(&mut probe)).sum();
    (system, f64::from(iterations) / PROBE_STEPS as f64)
}

fn warmed_planar(n: usize) -> (Simulation, f64) {
    let sim = Simulation::new(held_paper_beam(n)).expect("valid parameters");
    warmed(sim, |s| s.step().expect("planar step").newton_iterations)
}

fn warmed_spatial(n: usize) -> (SpatialRod, f64) {
    let rod = spatial_of(&held_paper_beam(n));
    warmed(rod, |r| r.step().expect("spatial step").newton_iterations)
}

fn held_step(c: &mut Criterion) {
    let mut group = c.benchmark_group("held_step");
    for n in SIZES {
        let mut planar: Option<Simulation> = None;
        group.bench_function(BenchmarkId::new("planar", n), |b| {
            let sim = planar.get_or_insert_with(|| {
                let (sim, iterations) = warmed_planar(n);
                println!("held_step/planar/{n}: {iterations:.2} Newton iterations per step");
                sim
            });
            b.iter_batched(
                || sim.clone(),
                |mut sim| black_box(sim.step().expect("planar step")),
                BatchSize::LargeInput,
            )
        });
        let mut damped: Option<SpatialRod> = None;
        group.bench_function(BenchmarkId::new("spatial_damped", n), |b| {
            let rod = damped.get_or_insert_with(|| {
                let mut params = held_paper_beam(n);
                params.beam.damping_time = DAMPING_TIME;
                let rod = spatial_of(&params);
                let (rod, iterations) =
                    warmed(rod, |r| r.step().expect("spatial step").newton_iterations);
                println!(
                    "held_step/spatial_damped/{n}: {iterations:.2} Newton iterations per step"
                );
                rod
            });
            b.iter_batched(
                || rod.clone(),
                |mut rod| black_box(rod.step().expect("spatial step")),
                BatchSize::LargeInput,
            )
        });
        let mut spatial: Option<SpatialRod> = None;
        group.bench_function(BenchmarkId::new("spatial", n), |b| {
            let rod = spatial.get_or_insert_with(|| {
                let (rod, iterations) = warmed_spatial(n);
                println!("held_step/spatial/{n}: {iterations:.2} Newton iterations per step");
                rod
            });
            b.iter_batched(
                || rod.clone(),
                |mut rod| black_box(rod.step().expect("spatial step")),
                BatchSize::LargeInput,
            )
        });
    }
    group.finish();
}

/// The STEM boom of `config/spatial-stem-boom.toml` with `elements`
/// elements, started `0.45` m out, in its own (spatial) model.
fn stem_boom(elements: usize) -> (Params, boomsim::core::spatial::SpatialParams) {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("config/spatial-stem-boom.toml");
    let sets = [
        "deployment.initial_length=0.45".to_string(),
        format!("solver.elements={elements}"),
    ];
    let (loaded, model) = boomsim::config::load_model(Some(&path), &sets).expect("STEM config");
    match model {
        Model::Spatial(spatial) => (loaded.params, spatial),
        Model::Planar => panic!("config/spatial-stem-boom.toml is of the spatial model"),
    }
}

/// The deploying step's element counts: the held step's smallest usual
/// size and the node's real-time target.
const DEPLOY_ELEMENTS: [usize; 2] = [24, 1000];

fn deploy_step(c: &mut Criterion) {
    let mut group = c.benchmark_group("deploy_step");
    group.sample_size(10);
    for n in DEPLOY_ELEMENTS {
        let mut spatial: Option<SpatialDeployment> = None;
        group.bench_function(BenchmarkId::new("spatial", n), |b| {
            let rod = spatial.get_or_insert_with(|| {
                let (params, sp) = stem_boom(n);
                let problem = SpatialDeploymentProblem::from_params(&params, &sp);
                let rod = SpatialDeployment::new(problem).expect("valid spatial problem");
                let (rod, iterations) = warmed(rod, |r| {
                    r.step().expect("spatial deploying step").newton_iterations
                });
                println!("deploy_step/spatial/{n}: {iterations:.2} Newton iterations per step");
                rod
            });
            b.iter_batched(
                || rod.clone(),
                |mut rod| black_box(rod.step().expect("spatial deploying step")),
                BatchSize::LargeInput,
            )
        });
        let mut planar: Option<Simulation> = None;
        group.bench_function(BenchmarkId::new("planar", n), |b| {
            let sim = planar.get_or_insert_with(|| {
                let (params, _) = stem_boom(n);
                let sim = Simulation::new(params).expect("valid parameters");
                let (sim, iterations) =
                    warmed(sim, |s| s.step().expect("planar step").newton_iterations);
                println!("deploy_step/planar/{n}: {iterations:.2} Newton iterations per step");
                sim
            });
            b.iter_batched(
                || sim.clone(),
                |mut sim| black_box(sim.step().expect("planar step")),
                BatchSize::LargeInput,
            )
        });
    }
    group.finish();
}

criterion_group!(benches, held_step, deploy_step);
criterion_main!(benches);
