//! The node's output path per published step (criterion, `harness =
//! false`; needs the `ros2` feature, on by default): what the node does
//! with a step's snapshot between the solver and the sockets.
//!
//! `output_path/{part}/N`, for a beam of N elements (the default boom,
//! 1 ms steps, 20 steps into its deployment):
//!
//! * `messages`: the step's messages made from the snapshot, as the node's
//!   loop makes them (its marker style);
//! * `record`: those messages written to MCAP by the node's recorder
//!   (`Recorder::write_messages` on the node's topics, zstd chunks of
//!   1 MiB, to a sink that counts and discards bytes);
//! * `live`: the CDR encoding the live view does for a client subscribed
//!   to every channel (`LiveServer::publish_step` encodes each message for
//!   the channels that have a subscriber; the crate's copy of the bytes
//!   into each client's queue is left out: it is the same before and
//!   after);
//! * `dds`: the serialization the DDS writer performs on
//!   `Publisher::publish`, one call of RustDDS's
//!   `CDRSerializerAdapter::to_bytes` per message (the rest of a DDS write,
//!   the cache and the socket, needs a participant and is left out);
//! * `total`: the four in a row, the figure to compare.
//!
//! `cargo bench --bench output_path -- --warm-up-time 0.5 --measurement-time 2`
//!
//! Before (commit 47976fc, this machine, 2 cores shared with other
//! builds; criterion's point estimates, `total` is not the sum of the parts
//! on a loaded machine): each message encoded by the recorder, again by
//! the live view and again by the DDS writer, from a fresh set of messages
//! per tick.
//!
//! | part | 24 elements | 384 elements |
//! |---|---|---|
//! | messages | 3.96 µs | 33.4 µs |
//! | record | 10.3 µs | 57.8 µs |
//! | live | 2.76 µs | 23.8 µs |
//! | dds | 5.50 µs | 43.4 µs |
//! | total | 23.0 µs | 97.1 µs |

use std::hint::black_box;
use std::io::{Seek, SeekFrom, Write};
use std::path::Path;
use std::time::Duration;

use boomsim::core::{Simulation, Snapshot};
use boomsim::record::{RecordOptions, Recorder, RunMetadata};
use boomsim::wire::{sim_time_nanos, MarkerStyle, StepMessages, TopicNames, TOPICS};
use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use ros2_client::dds::rustdds::no_key::SerializerAdapter;
use ros2_client::dds::rustdds::CDRSerializerAdapter;
use serde::Serialize;

const SIZES: [usize; 2] = [24, 384];

/// A seekable writer that keeps only its length.
#[derive(Default)]
struct Sink {
    position: u64,
    length: u64,
}

impl Write for Sink {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        self.position += buf.len() as u64;
        self.length = self.length.max(self.position);
        Ok(buf.len())
    }
    fn flush(&mut self) -> std::io::Result<()> {
        Ok(())
    }
}

impl Seek for Sink {
    fn seek(&mut self, pos: SeekFrom) -> std::io::Result<u64> {
        self.position = match pos {
            SeekFrom::Start(p) => p,
            SeekFrom::End(d) => self.length.saturating_add_signed(d),
            SeekFrom::Current(d) => self.position.saturating_add_signed(d),
        };
        Ok(self.position)
    }
}

/// The default boom 20 steps into its deployment, 1 ms steps.
fn snapshot(elements: usize) -> Snapshot {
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
    sim.snapshot()
}

fn recorder() -> Recorder<Sink> {
    let mut rec = Recorder::new(
        Sink::default(),
        "bench sink".into(),
        &RecordOptions::default(),
        &RunMetadata::default(),
    )
    .expect("recorder");
    rec.add_topics(&TopicNames::default()).expect("topics");
    rec
}

/// What the DDS writer does with a message handed to `publish`.
fn dds_bytes<M: Serialize>(m: &M) -> usize {
    CDRSerializerAdapter::<M>::to_bytes(m)
        .expect("serialize")
        .len()
}

/// The messages of a step as the node's loop makes them.
fn messages(snap: &Snapshot) -> StepMessages {
    let mut out = StepMessages::with_style(MarkerStyle::default());
    out.fill(snap);
    out
}

fn record(rec: &mut Recorder<Sink>, names: &TopicNames, snap: &Snapshot, out: &StepMessages) {
    rec.write_messages(names, sim_time_nanos(snap.time), out)
        .expect("record");
}

fn live(out: &StepMessages, buf: &mut Vec<u8>) -> usize {
    let mut sent = 0;
    for spec in &TOPICS {
        if out.encode_topic(spec.topic, buf).expect("encode") {
            sent += buf.len();
        }
    }
    sent
}

fn dds(out: StepMessages) -> usize {
    dds_bytes(&out.clock)
        + dds_bytes(&out.tf)
        + dds_bytes(&out.tip_pose)
        + dds_bytes(&out.shape)
        + dds_bytes(&out.state)
        + dds_bytes(&out.joint_states)
        + dds_bytes(&out.markers)
}

fn output_path(c: &mut Criterion) {
    let mut group = c.benchmark_group("output_path");
    let names = TopicNames::default();
    for n in SIZES {
        let mut snap = snapshot(n);
        let mut rec = recorder();
        let mut buf = Vec::new();
        let next = |snap: &mut Snapshot| {
            snap.step += 1;
            snap.time += 1e-3;
        };
        group.bench_function(BenchmarkId::new("messages", n), |b| {
            b.iter(|| black_box(messages(black_box(&snap))))
        });
        let out = messages(&snap);
        group.bench_function(BenchmarkId::new("record", n), |b| {
            b.iter(|| {
                next(&mut snap);
                record(&mut rec, &names, &snap, black_box(&out))
            })
        });
        group.bench_function(BenchmarkId::new("live", n), |b| {
            b.iter(|| black_box(live(black_box(&out), &mut buf)))
        });
        group.bench_function(BenchmarkId::new("dds", n), |b| {
            b.iter_batched(
                || out.clone(),
                |out| black_box(dds(out)),
                criterion::BatchSize::LargeInput,
            )
        });
        group.bench_function(BenchmarkId::new("total", n), |b| {
            b.iter(|| {
                next(&mut snap);
                let out = messages(&snap);
                record(&mut rec, &names, &snap, &out);
                black_box(live(&out, &mut buf));
                black_box(dds(out))
            })
        });
    }
    group.finish();
}

fn config() -> Criterion {
    Criterion::default()
        .sample_size(20)
        .warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(2))
}

criterion_group! {
    name = benches;
    config = config();
    targets = output_path
}
criterion_main!(benches);
