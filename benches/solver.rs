//! Solver benchmarks (criterion, `harness = false`).
//!
//! * `deployment_step/N`: one `Simulation::step` of the paper's example 1
//!   (`config/paper-ex1-nu100.toml`, h = 1e-4 s) with N elements, from the
//!   state 3 ms into the deployment (beam bending under gravity). Setup
//!   (building and warming the simulation, cloning it per batch) is excluded
//!   with `iter_batched`.
//! * `linear_solver/KIND/N`: the same step with the block-tridiagonal solve
//!   and (with `--features faer-lu`) faer's sparse LU, on the same
//!   assembled systems.
//! * `hub_step/MODE/N`: the same step with the guide on a hub of radius
//!   2 in (`base.mode` fixed, prescribed at 2 rad/s, free with the beam's
//!   own inertia about the axis at full length, turning at 2 rad/s): the
//!   cost per element per Newton iteration of a turning hub against the
//!   fixed base (a free hub's step counts every Newton iteration of its
//!   beam solves).
//! * `static_solve/N`: the static shape of the same beam at full length.
//! * `paper_case/run`, `paper_case/process`: the 6-element example to
//!   release and beyond (0.2 s), in process and as a whole `boomsim
//!   simulate` process.
//!
//! Each prints the Newton iterations per step (or per static solve), so
//! that the time per element per Newton iteration is
//! `time / (iterations * N)`.
//!
//! `cargo bench --no-default-features --bench solver`

use std::hint::black_box;
use std::path::Path;
use std::time::Duration;

use boomsim::core::{solve_static, LinearSolverKind, Params, Simulation, StaticProblem};
use criterion::{criterion_group, criterion_main, BatchSize, BenchmarkId, Criterion};

/// Element counts of the deployment-step benchmark.
const STEP_SIZES: [usize; 6] = [6, 24, 96, 384, 1536, 6144];
/// Steps taken before measuring (3 ms of the 114 ms deployment).
const WARM_STEPS: usize = 30;

fn paper_example(elements: usize) -> Params {
    paper_example_with(elements, &[])
}

fn paper_example_with(elements: usize, sets: &[&str]) -> Params {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("config/paper-ex1-nu100.toml");
    let mut sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
    sets.push(format!("solver.elements={elements}"));
    boomsim::config::load(Some(&path), &sets)
        .expect("paper example config")
        .params
}

/// A simulation `WARM_STEPS` into the deployment, and the mean Newton
/// iterations per step over the next steps.
fn warmed(elements: usize, kind: LinearSolverKind) -> (Simulation, f64) {
    warmed_params(paper_example(elements), kind)
}

fn warmed_params(params: Params, kind: LinearSolverKind) -> (Simulation, f64) {
    let mut sim = Simulation::new(params).expect("valid parameters");
    sim.set_linear_solver(kind).expect("the planar model");
    for _ in 0..WARM_STEPS {
        sim.step().expect("warm-up step");
    }
    let mut probe = sim.clone();
    let probe_steps = 10;
    let iterations: u32 = (0..probe_steps)
        .map(|_| probe.step().expect("probe step").newton_iterations)
        .sum();
    (sim, f64::from(iterations) / probe_steps as f64)
}

fn deployment_step(c: &mut Criterion) {
    let mut group = c.benchmark_group("deployment_step");
    for n in STEP_SIZES {
        let (sim, iterations) = warmed(n, LinearSolverKind::BlockThomas);
        println!("deployment_step/{n}: {iterations:.2} Newton iterations per step");
        bench_one_step(&mut group, BenchmarkId::from_parameter(n), &sim);
    }
    group.finish();
}

/// One `Simulation::step` from `sim`, cloned per batch (setup excluded).
fn bench_one_step(
    group: &mut criterion::BenchmarkGroup<'_, criterion::measurement::WallTime>,
    id: BenchmarkId,
    sim: &Simulation,
) {
    group.bench_with_input(id, sim, |b, sim| {
        b.iter_batched(
            || sim.clone(),
            |mut sim| black_box(sim.step().expect("step")),
            BatchSize::LargeInput,
        )
    });
}

fn linear_solver(c: &mut Criterion) {
    let mut group = c.benchmark_group("linear_solver");
    for n in [96, 1536] {
        let kinds: &[(&str, LinearSolverKind)] = &[
            ("block_thomas", LinearSolverKind::BlockThomas),
            #[cfg(feature = "faer-lu")]
            ("faer_sparse_lu", LinearSolverKind::FaerSparseLu),
        ];
        for &(name, kind) in kinds {
            let (sim, iterations) = warmed(n, kind);
            println!("linear_solver/{name}/{n}: {iterations:.2} Newton iterations per step");
            bench_one_step(&mut group, BenchmarkId::new(name, n), &sim);
        }
    }
    group.finish();
}

fn static_solve(c: &mut Criterion) {
    let mut group = c.benchmark_group("static_solve");
    for n in [9, 1536] {
        let problem = StaticProblem::full_length(&paper_example(n));
        let solution = solve_static(&problem).expect("static solve");
        println!(
            "static_solve/{n}: {} Newton iterations in {} load steps",
            solution.newton_iterations, solution.load_steps
        );
        group.bench_with_input(BenchmarkId::from_parameter(n), &problem, |b, problem| {
            b.iter(|| black_box(solve_static(problem).expect("static solve")))
        });
    }
    group.finish();
}

/// The whole-run case: the 6-element paper example from
/// configuration to full ejection, release and free flight (0.2 s of
/// simulated time at 1e-4 s, 2000 steps), in process (`paper_case/run`)
/// and as the whole `boomsim simulate` process (`paper_case/process`:
/// start-up, configuration, run, summary).
fn paper_case(c: &mut Criterion) {
    let mut group = c.benchmark_group("paper_case");
    let params = paper_example(6);
    let steps = (params.solver.duration / params.solver.time_step).round() as usize;
    println!("paper_case: {steps} steps of {} s", params.solver.time_step);
    group.bench_function("run", |b| {
        b.iter(|| {
            let mut sim = Simulation::new(params.clone()).expect("valid parameters");
            for _ in 0..steps {
                sim.step().expect("step");
            }
            black_box(sim.snapshot())
        })
    });
    let config = Path::new(env!("CARGO_MANIFEST_DIR")).join("config/paper-ex1-nu100.toml");
    group.bench_function("process", |b| {
        b.iter(|| {
            let out = std::process::Command::new(env!("CARGO_BIN_EXE_boomsim"))
                .arg("simulate")
                .arg("--config")
                .arg(&config)
                .output()
                .expect("run boomsim");
            assert!(
                out.status.success(),
                "{}",
                String::from_utf8_lossy(&out.stderr)
            );
            black_box(out.stdout.len())
        })
    });
    group.finish();
}

fn hub_step(c: &mut Criterion) {
    let mut group = c.benchmark_group("hub_step");
    let modes: [(&str, &[&str]); 3] = [
        ("fixed", &[]),
        (
            "prescribed",
            &[
                "base.mode=prescribed",
                "base.hub_radius=0.0508",
                "base.initial_rate=2",
            ],
        ),
        (
            "free",
            &[
                "base.mode=free",
                "base.hub_radius=0.0508",
                "base.initial_rate=2",
                "base.hub_inertia=6e-3",
            ],
        ),
    ];
    for n in [96, 1536] {
        for (name, sets) in modes {
            let (sim, iterations) =
                warmed_params(paper_example_with(n, sets), LinearSolverKind::BlockThomas);
            println!("hub_step/{name}/{n}: {iterations:.2} Newton iterations per step");
            bench_one_step(&mut group, BenchmarkId::new(name, n), &sim);
        }
    }
    group.finish();
}

fn config() -> Criterion {
    Criterion::default()
        .sample_size(10)
        .warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(2))
}

criterion_group! {
    name = benches;
    config = config();
    targets = deployment_step, linear_solver, hub_step, static_solve, paper_case
}
criterion_main!(benches);
