//! Recording throughput (criterion, `harness = false`): states per second
//! filled and encoded once (`PublishedStep::fill`) and written to MCAP by
//! the run's recorder (`CrashSafeRecorder::tick`; all state topics:
//! boom state, tip pose, shape path, tf, clock, joint states, markers;
//! CDR-encoded, zstd chunks of the
//! default 1 MiB) for a beam of N elements. The output goes to a sink that
//! counts and discards bytes, so the figure is encoding + compression, not
//! the disk. The snapshot is built in memory from a short simulation of
//! paper example 1; the recorder is created outside the measurement.
//!
//! Reading throughput: states per second read back from an in-memory
//! recording of 2000 steps (all state topics), `/boom/state` decoded, by the
//! stream `info`, `plot` and `replay` use (`TopicStream`, one state at a
//! time) and by the in-memory reader (`Recording::read_with` keeping the
//! topic, then `decode`), for the same N.
//!
//! `cargo bench --no-default-features --bench recording`

mod common;
use common::*;

use std::hint::black_box;

use std::path::Path;
use std::time::Duration;

use boomsim::core::{Simulation, Snapshot};
use boomsim::record::{
    topic_names, Keep, RecordOptions, Recording, RecordingStream, RunMetadata, TopicStream,
};
use boomsim::run::{CrashSafeRecorder, Tick};
use boomsim::wire::{BoomState, PublishedStep};
use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};

fn snapshot(elements: usize) -> Snapshot {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("config/paper-ex1-nu100.toml");
    let params = boomsim::config::load(Some(&path), &[format!("solver.elements={elements}")])
        .expect("paper example config")
        .params;
    let mut sim = Simulation::new(params).expect("valid parameters");
    for _ in 0..100 {
        sim.step().expect("step");
    }
    sim.snapshot()
}

fn recording(c: &mut Criterion) {
    let mut group = c.benchmark_group("recording");
    group.throughput(Throughput::Elements(1));
    for n in [6, 96, 1536] {
        let mut snap = snapshot(n);
        let mut out = PublishedStep::default();
        let mut recorder = CrashSafeRecorder::new(
            Sink::default(),
            "bench sink".into(),
            &RecordOptions::default(),
            &RunMetadata::default(),
        )
        .expect("recorder");
        group.bench_with_input(BenchmarkId::new("write_snapshot", n), &n, |b, _| {
            b.iter(|| {
                snap.step += 1;
                snap.time += 1e-4;
                out.fill(black_box(&snap));
                recorder
                    .tick(&snap, Tick::Sampled, &out.encoding)
                    .expect("write")
            })
        });
    }
    group.finish();
}

/// A finished recording of `steps` snapshots of an `elements`-element beam.
fn recorded(elements: usize, steps: u64) -> Vec<u8> {
    let mut snap = snapshot(elements);
    let mut out = PublishedStep::default();
    let mut recorder = CrashSafeRecorder::new(
        std::io::Cursor::new(Vec::new()),
        "bench buffer".into(),
        &RecordOptions::default(),
        &RunMetadata::default(),
    )
    .expect("recorder");
    for _ in 0..steps {
        snap.step += 1;
        snap.time += 1e-4;
        out.fill(&snap);
        recorder
            .tick(&snap, Tick::Sampled, &out.encoding)
            .expect("write");
    }
    let (_, cursor) = recorder.finish_into_inner().expect("finish");
    cursor.into_inner()
}

fn reading(c: &mut Criterion) {
    const STEPS: u64 = 2000;
    let path = Path::new("bench.mcap");
    let mut group = c.benchmark_group("reading");
    group.throughput(Throughput::Elements(STEPS));
    for n in [6, 96] {
        let bytes = recorded(n, STEPS);
        group.bench_with_input(BenchmarkId::new("stream", n), &n, |b, _| {
            b.iter(|| {
                let stream =
                    RecordingStream::new(&bytes[..], path, Keep::Topics(&[topic_names::STATE]));
                let states = TopicStream::<BoomState, _>::new(stream, topic_names::STATE);
                states.fold(0u64, |sum, s| sum + s.expect("state").1.step)
            })
        });
        group.bench_with_input(BenchmarkId::new("in_memory", n), &n, |b, _| {
            b.iter(|| {
                let rec =
                    Recording::read_with(&bytes[..], path, Keep::Topics(&[topic_names::STATE]))
                        .expect("read");
                let states = rec.decode::<BoomState>(topic_names::STATE).expect("decode");
                states.iter().fold(0u64, |sum, s| sum + s.1.step)
            })
        });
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
    targets = recording, reading
}
criterion_main!(benches);
