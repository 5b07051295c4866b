//! A fixed amount of `Simulation::step` work for instruction-count profiling
//! (`valgrind --tool=callgrind`), which is repeatable on a loaded machine
//! where wall-clock benchmarks are not. Speed claims live in
//! `benches/solver.rs`; this only drives the same case.
//!
//! `cargo build --release --no-default-features --example profile_step`, then
//! `valgrind --tool=callgrind --toggle-collect='*Simulation*step*' \
//!  target/release/examples/profile_step ELEMENTS STEPS`
//!
//! Paper example 1 (`config/paper-ex1-nu100.toml`) with ELEMENTS elements,
//! 30 steps of warm-up (as the bench), then STEPS measured steps; prints the
//! Newton iterations of the measured steps. Further arguments are `--set`
//! overrides (`base.mode=prescribed base.initial_rate=2`, as the bench's
//! `hub_step`).

use std::path::Path;

use boomsim::core::Simulation;

fn main() {
    let mut args = std::env::args().skip(1);
    let elements: usize = args.next().map_or(96, |a| a.parse().expect("ELEMENTS"));
    let steps: usize = args.next().map_or(10, |a| a.parse().expect("STEPS"));
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("config/paper-ex1-nu100.toml");
    let mut sets: Vec<String> = args.collect();
    sets.push(format!("solver.elements={elements}"));
    let params = boomsim::config::load(Some(&path), &sets)
        .expect("paper example config")
        .params;
    let mut sim = Simulation::new(params).expect("valid parameters");
    for _ in 0..30 {
        sim.step().expect("warm-up step");
    }
    let mut iterations = 0;
    for _ in 0..steps {
        iterations += std::hint::black_box(sim.step().expect("step")).newton_iterations;
    }
    println!("{elements} elements, {steps} steps, {iterations} Newton iterations");
}
