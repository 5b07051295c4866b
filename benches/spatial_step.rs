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
//!   per batch) is excluded with `iter_batched`.
//!
//! Each prints the Newton iterations per step, so that the cost per element
//! per Newton iteration is `time / (iterations * N)`.
//!
//! `cargo bench --no-default-features --bench spatial_step`

use std::hint::black_box;
use std::path::Path;

use boomsim::core::spatial::{SpatialDynamicsProblem, SpatialRod, SpatialRoot, SpatialSection};
use boomsim::core::{Params, Simulation};
use criterion::{criterion_group, criterion_main, BatchSize, BenchmarkId, Criterion};

const SIZES: [usize; 4] = [6, 24, 96, 384];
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

fn held_step(c: &mut Criterion) {
    let mut group = c.benchmark_group("held_step");
    for n in SIZES {
        let params = held_paper_beam(n);
        let mut planar = Simulation::new(params.clone()).expect("valid parameters");
        let mut spatial = spatial_of(&params);
        for _ in 0..WARM_STEPS {
            planar.step().expect("planar warm-up step");
            spatial.step().expect("spatial warm-up step");
        }
        let (mut p, mut s) = (planar.clone(), spatial.clone());
        let planar_iterations: u32 = (0..PROBE_STEPS)
            .map(|_| p.step().expect("planar probe").newton_iterations)
            .sum();
        let spatial_iterations: u32 = (0..PROBE_STEPS)
            .map(|_| s.step().expect("spatial probe").newton_iterations)
            .sum();
        println!(
            "held_step/{n}: Newton iterations per step: planar {:.2}, spatial {:.2}",
            f64::from(planar_iterations) / PROBE_STEPS as f64,
            f64::from(spatial_iterations) / PROBE_STEPS as f64
        );
        group.bench_with_input(BenchmarkId::new("planar", n), &planar, |b, sim| {
            b.iter_batched(
                || sim.clone(),
                |mut sim| black_box(sim.step().expect("planar step")),
                BatchSize::LargeInput,
            )
        });
        group.bench_with_input(BenchmarkId::new("spatial", n), &spatial, |b, rod| {
            b.iter_batched(
                || rod.clone(),
                |mut rod| black_box(rod.step().expect("spatial step")),
                BatchSize::LargeInput,
            )
        });
    }
    group.finish();
}

criterion_group!(benches, held_step);
criterion_main!(benches);
