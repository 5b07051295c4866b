//! The node's output path per published step (criterion, `harness =
//! false`; needs the `ros2` feature, on by default): what the node does
//! with a step's snapshot between the solver and the sockets.
//!
//! `output_path/{part}/N`, for a beam of N elements (the default boom,
//! 1 ms steps, 20 steps into its deployment):
//!
//! * `messages`: the step's messages refilled from the snapshot in the
//!   node's kept set (`StepMessages::fill`);
//! * `encode`: their CDR encoding, once for every output
//!   (`StepEncoding::encode`);
//! * `record`: those bytes written to MCAP by the node's recorder
//!   (`Recorder::write_step_encoding` on the table's channels, zstd chunks
//!   of 1 MiB, to a sink that counts and discards bytes);
//! * `live`: `LiveServer::publish_step` with no client connected (the
//!   bytes are the ones encoded; with a subscriber the crate copies them
//!   into its queue, which is not measured here, before or after);
//! * `dds`: what the node's DDS writers do with the bytes on
//!   `Publisher::publish`: a `CdrBody` copy of each body and RustDDS's
//!   `CDRSerializerAdapter::to_bytes` of it (the rest of a DDS write, the
//!   cache and the socket, needs a participant and is left out);
//! * `total`: all of them in a row, the figure to compare.
//!
//! `cargo bench --bench output_path -- --warm-up-time 0.5 --measurement-time 2`
//!
//! Before (the bench at commit 440609a, on the code of 47976fc): each
//! message encoded by the recorder, again by the live view and again by the
//! DDS writer, from a fresh set of messages per tick; its parts were
//! `messages` (a fresh set filled), `record` (encode + write), `live` (the
//! encoding for a subscribed client) and `dds` (each struct serialized).
//! After (this code): the kept set refilled, encoded once, the bytes
//! written, sent and copied. Both binaries were run alternately, five
//! times each, on this machine (2 cores shared with five other builds,
//! load average 7 to 14); the figures are the smallest of criterion's
//! point estimates over the runs, in µs, and swing by a factor of 2 to 4
//! between runs:
//!
//! | part | before, 24 | after, 24 | before, 384 | after, 384 |
//! |---|---|---|---|---|
//! | messages | 3.59 | 0.66 | 33.1 | 11.3 |
//! | encode | (in each output) | 1.79 | (in each output) | 23.7 |
//! | record | 7.78 | 7.24 | 57.3 | 37.7 |
//! | live | 2.55 | 0.25 | 11.8 | 0.20 |
//! | dds | 3.27 | 4.33 | 23.1 | 8.54 |
//! | total | 16.1 | 19.2 | 97.1 | 63.5 |
//!
//! At 384 elements a published step costs about a third less; at 24 the
//! totals differ by less than the runs do (the seven small messages cost
//! about as much encoded once and copied as encoded three times).

mod common;
use common::*;

use std::hint::black_box;

use std::time::Duration;

use boomsim::core::Snapshot;
use boomsim::live::{LiveOptions, LiveServer};
use boomsim::record::{RecordOptions, Recorder, RunMetadata};
use boomsim::wire::{sim_time_nanos, CdrBody, PublishedStep, StepEncoding, Topic, TopicNames};
use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use ros2_client::dds::rustdds::no_key::SerializerAdapter;
use ros2_client::dds::rustdds::CDRSerializerAdapter;

const SIZES: [usize; 2] = [24, 384];

/// The default boom 20 steps into its deployment, 1 ms steps.
fn snapshot(elements: usize) -> Snapshot {
    default_boom(elements).snapshot()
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

fn live_server() -> LiveServer {
    LiveServer::start(&LiveOptions {
        addr: "127.0.0.1:0".parse().unwrap(),
        names: TopicNames::default(),
        accept_commands: false,
        parameters: Vec::new(),
        server_name: "bench".into(),
    })
    .expect("loopback server")
}

/// What the node's DDS writers do with a step's bytes on `publish`.
fn dds(out: &StepEncoding) -> usize {
    Topic::streamed()
        .map(|topic| {
            let body = CdrBody::copy_of(out.body(topic));
            CDRSerializerAdapter::<CdrBody>::to_bytes(&body)
                .expect("serialize")
                .len()
        })
        .sum()
}

fn output_path(c: &mut Criterion) {
    let mut group = c.benchmark_group("output_path");
    for n in SIZES {
        let mut snap = snapshot(n);
        let mut rec = recorder();
        let mut live = live_server();
        let mut out = PublishedStep::default();
        out.fill(&snap);
        let next = |snap: &mut Snapshot| {
            snap.step += 1;
            snap.time += 1e-3;
        };
        group.bench_function(BenchmarkId::new("messages", n), |b| {
            b.iter(|| out.messages.fill(black_box(&snap)))
        });
        group.bench_function(BenchmarkId::new("encode", n), |b| {
            b.iter(|| out.encoding.encode(black_box(&out.messages)))
        });
        group.bench_function(BenchmarkId::new("record", n), |b| {
            b.iter(|| {
                next(&mut snap);
                rec.write_step_encoding(sim_time_nanos(snap.time), black_box(&out.encoding))
                    .expect("record")
            })
        });
        group.bench_function(BenchmarkId::new("live", n), |b| {
            b.iter(|| {
                next(&mut snap);
                live.publish_step(sim_time_nanos(snap.time), black_box(&out.encoding))
            })
        });
        group.bench_function(BenchmarkId::new("dds", n), |b| {
            b.iter(|| black_box(dds(black_box(&out.encoding))))
        });
        group.bench_function(BenchmarkId::new("total", n), |b| {
            b.iter(|| {
                next(&mut snap);
                out.fill(&snap);
                let t = sim_time_nanos(snap.time);
                rec.write_step_encoding(t, &out.encoding).expect("record");
                live.publish_step(t, &out.encoding);
                black_box(dds(&out.encoding))
            })
        });
        live.stop(Duration::from_secs(1));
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
