//! Real-time capacity of the node's steps without DDS (criterion,
//! `harness = false`; needs the `ros2` feature, on by default).
//!
//! `node_period/N` is one 10 ms publish period of the node's steps with N
//! elements, as its hooks into the run's one step loop take them
//! (`boomsim::run::step_loop`): the node's [`Driver`] (commands, watchdog,
//! stepping) takes ten 1 ms steps of the default boom
//! (`config/default.toml`, deploying), then the period's messages are refilled and CDR-encoded once, as the
//! node does ([`PublishedStep::fill`]; the node draws its markers in its
//! configured style, this the default one, at the same cost), i.e.
//! everything but the recording, the copy into the DDS writers and the
//! socket send, and the pacing sleep (`benches/output_path.rs` measures
//! those). The real-time factor is 10 ms over its time.
//!
//! Before the criterion measurement of each N, a plain timing over 0.5 s of
//! simulated time prints the real-time factor, and at the end the largest N
//! that holds a factor of at least 1 is printed.
//!
//! `cargo bench --bench node_capacity`

mod common;
use common::*;

use std::hint::black_box;
use std::time::{Duration, Instant};

use boomsim::core::Simulation;
use boomsim::run::driver::{Driver, DriverSettings};
use boomsim::run::step_loop::Stepped;
use boomsim::settings::args::LogLevel;
use boomsim::wire::PublishedStep;
use criterion::{criterion_group, criterion_main, BatchSize, BenchmarkId, Criterion};

const SIZES: [usize; 6] = [250, 500, 1000, 2000, 3000, 4000];
/// Steps per publish period: 1 ms steps, 100 Hz publishing.
const STEPS_PER_PUBLISH: u64 = 10;
const PERIOD: f64 = 0.010;

/// The node's driver around `sim`, publishing every 10 steps, no watchdog.
fn driver(sim: Simulation) -> Driver<Simulation> {
    Driver::new(
        sim,
        DriverSettings {
            publish_every: STEPS_PER_PUBLISH,
            watchdog: None,
        },
        Instant::now(),
    )
}

/// One publish period of the node's loop; returns the bytes encoded.
fn period(driver: &mut Driver<Simulation>, out: &mut PublishedStep) -> usize {
    let mut log = |_: LogLevel, msg: String| panic!("the loop logged: {msg}");
    let mut sent = 0;
    let mut inbox = boomsim::run::Inbox::<()>::default();
    for _ in 0..STEPS_PER_PUBLISH {
        driver.apply_commands(&mut inbox, Instant::now(), &mut log, &mut |_| {});
        match driver.advance(&mut log) {
            Stepped::Step { publish: false } => {}
            Stepped::Step { publish: true } => {
                out.fill(driver.snapshot());
                sent += out.encoding.iter().map(|(_, b)| b.len()).sum::<usize>();
            }
            Stepped::Failed(e) => panic!("solver failure: {e:?}"),
            Stepped::Frozen => panic!("stepped after a solver failure"),
        }
    }
    sent
}

fn node_period(c: &mut Criterion) {
    let mut group = c.benchmark_group("node_period");
    let mut capacity = None;
    let mut out = PublishedStep::default();
    for n in SIZES {
        let sim = default_boom(n);
        let mut probe = driver(sim.clone());
        // Plain timing for the real-time factor.
        let periods = 50;
        let started = Instant::now();
        for _ in 0..periods {
            period(&mut probe, &mut out);
        }
        let wall = started.elapsed().as_secs_f64();
        let rtf = periods as f64 * PERIOD / wall;
        println!(
            "node_period/{n}: real-time factor {rtf:.2} ({} Newton iterations in the last step)",
            probe.snapshot().newton_iterations
        );
        if rtf >= 1.0 {
            capacity = Some(n);
        }
        group.bench_function(BenchmarkId::from_parameter(n), |b| {
            b.iter_batched(
                || driver(sim.clone()),
                |mut driver| black_box(period(&mut driver, &mut out)),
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
