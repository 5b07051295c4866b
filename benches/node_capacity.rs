//! Real-time capacity of the node's loop without DDS (criterion,
//! `harness = false`).
//!
//! The node (branch `node`, `src/node/`) was not merged into this branch
//! when this was written, so its driver is not reachable here; this bench
//! reproduces its work per publish period instead: ten 1 ms steps of the
//! default boom (`config/default.toml`, deploying) and, at 100 Hz, the
//! snapshot (`Simulation::write_snapshot`), the wire messages of every state
//! topic (`wire::convert`) and their CDR encoding (`wire::encode_into`),
//! i.e. everything but the DDS send. `node_period/N` is one 10 ms period
//! with N elements: the real-time factor is 10 ms over its time.
//!
//! Before the criterion measurement of each N, a plain timing over 0.5 s of
//! simulated time prints the real-time factor, and at the end the largest N
//! that holds a factor of at least 1 is printed.
//!
//! `cargo bench --no-default-features --bench node_capacity`

use std::hint::black_box;
use std::path::Path;
use std::time::{Duration, Instant};

use boomsim::core::{Simulation, Snapshot};
use boomsim::wire::{self, convert, BoomState};
use criterion::{criterion_group, criterion_main, BatchSize, BenchmarkId, Criterion};

const SIZES: [usize; 6] = [250, 500, 1000, 2000, 3000, 4000];
/// Steps per publish period: 1 ms steps, 100 Hz publishing.
const STEPS_PER_PUBLISH: usize = 10;
const PERIOD: f64 = 0.010;

fn default_boom(elements: usize) -> Simulation {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("config/default.toml");
    let params = boomsim::config::load(
        Some(&path),
        &[
            format!("solver.elements={elements}"),
            "solver.time_step=1e-3".to_string(),
        ],
    )
    .expect("default config")
    .params;
    let mut sim = Simulation::new(params).expect("valid parameters");
    for _ in 0..20 {
        sim.step().expect("warm-up step");
    }
    sim
}

/// The node's buffers, reused from period to period as the node does.
#[derive(Default)]
struct Publisher {
    snap: Snapshot,
    state: BoomState,
    bytes: Vec<u8>,
    sent: usize,
}

impl Publisher {
    fn period(&mut self, sim: &mut Simulation) -> u32 {
        let mut iterations = 0;
        for _ in 0..STEPS_PER_PUBLISH {
            iterations += sim.step().expect("step").newton_iterations;
        }
        sim.write_snapshot(&mut self.snap);
        convert::fill_boom_state(&self.snap, &mut self.state);
        wire::encode_into(&self.state, &mut self.bytes).expect("encode");
        self.sent += self.bytes.len();
        wire::encode_into(&convert::tip_pose(&self.snap), &mut self.bytes).expect("encode");
        self.sent += self.bytes.len();
        wire::encode_into(&convert::shape_path(&self.snap), &mut self.bytes).expect("encode");
        self.sent += self.bytes.len();
        wire::encode_into(&convert::tip_transform(&self.snap), &mut self.bytes).expect("encode");
        self.sent += self.bytes.len();
        wire::encode_into(&convert::clock(&self.snap), &mut self.bytes).expect("encode");
        self.sent += self.bytes.len();
        iterations
    }
}

fn node_period(c: &mut Criterion) {
    let mut group = c.benchmark_group("node_period");
    let mut capacity = None;
    for n in SIZES {
        let sim = default_boom(n);
        // Plain timing for the real-time factor.
        let mut probe = sim.clone();
        let mut publisher = Publisher::default();
        let periods = 50;
        let started = Instant::now();
        let mut iterations = 0;
        for _ in 0..periods {
            iterations += publisher.period(&mut probe);
        }
        let wall = started.elapsed().as_secs_f64();
        let rtf = periods as f64 * PERIOD / wall;
        println!(
            "node_period/{n}: real-time factor {rtf:.2} ({:.2} Newton iterations per step)",
            f64::from(iterations) / (periods * STEPS_PER_PUBLISH) as f64
        );
        if rtf >= 1.0 {
            capacity = Some(n);
        }
        group.bench_with_input(BenchmarkId::from_parameter(n), &sim, |b, sim| {
            let mut publisher = Publisher::default();
            b.iter_batched(
                || sim.clone(),
                |mut sim| black_box(publisher.period(&mut sim)),
                BatchSize::LargeInput,
            )
        });
    }
    group.finish();
    match capacity {
        Some(n) => println!(
            "node capacity: {n} elements hold real-time factor 1 (1 ms steps, 100 Hz publishing)"
        ),
        None => println!("node capacity: none of {SIZES:?} holds real-time factor 1"),
    }
}

fn config() -> Criterion {
    Criterion::default()
        .sample_size(10)
        .warm_up_time(Duration::from_millis(300))
        .measurement_time(Duration::from_secs(2))
}

criterion_group! {
    name = benches;
    config = config();
    targets = node_period
}
criterion_main!(benches);
