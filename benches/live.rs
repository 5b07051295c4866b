//! The live view's cost per step on the simulation thread (criterion,
//! `harness = false`): `LiveServer::publish_step` of one step's messages
//! (the seven streamed topics, encoded once for every output beforehand,
//! copied into the queue of each client subscribed) and the time
//! broadcast, for a beam of N elements, with no client connected; and,
//! printed, the same with one client subscribed to every channel that
//! reads and discards in a thread of its own (loopback, `tungstenite`).
//! The server and the client are set up outside the measurement; the
//! snapshot comes from a short simulation of paper example 1.
//!
//! `cargo bench --no-default-features --bench live -- --warm-up-time 0.5 --measurement-time 2`
//!
//! The printed part also gives the delivery latency, from just before
//! `publish_step` to the client having the step's `/boom/state` message
//! (median and 99th percentile of 2000 steps at 1 ms intervals).

use std::hint::black_box;
use std::net::TcpStream;
use std::path::Path;
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use boomsim::core::{Simulation, Snapshot};
use boomsim::live::{LiveOptions, LiveServer};
use boomsim::wire::{StepEncoding, StepMessages, TopicNames};
use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};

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

fn server() -> LiveServer {
    LiveServer::start(&LiveOptions {
        addr: "127.0.0.1:0".parse().unwrap(),
        names: TopicNames::default(),
        accept_commands: false,
        parameters: Vec::new(),
        server_name: "bench".into(),
    })
    .expect("loopback server")
}

/// A client subscribed to every channel; `on_state` sees the log time of
/// each `/boom/state` message it reads. Returns once subscribed.
fn reading_client(port: u16, on_state: impl Fn(u64) + Send + 'static) {
    use tungstenite::client::IntoClientRequest;
    let mut request = format!("ws://127.0.0.1:{port}")
        .into_client_request()
        .unwrap();
    request
        .headers_mut()
        .insert("sec-websocket-protocol", "foxglove.sdk.v1".parse().unwrap());
    let stream = TcpStream::connect(("127.0.0.1", port)).unwrap();
    let (mut ws, _) = tungstenite::client(request, stream).unwrap();
    let mut state_channel = None;
    loop {
        if let tungstenite::Message::Text(text) = ws.read().unwrap() {
            let v: serde_json::Value = serde_json::from_str(&text).unwrap();
            if v["op"] == "advertise" {
                let channels = v["channels"].as_array().unwrap();
                let subs: Vec<_> = channels
                    .iter()
                    .enumerate()
                    .map(|(i, c)| {
                        if c["topic"] == "/boom/state" {
                            state_channel = Some(i as u32);
                        }
                        serde_json::json!({"id": i, "channelId": c["id"]})
                    })
                    .collect();
                ws.send(tungstenite::Message::text(
                    serde_json::json!({"op": "subscribe", "subscriptions": subs}).to_string(),
                ))
                .unwrap();
                break;
            }
        }
    }
    let state_subscription = state_channel.expect("a /boom/state channel");
    std::thread::spawn(move || {
        // Binary message data: opcode 1, subscription id u32, log time u64, payload.
        while let Ok(msg) = ws.read() {
            if let tungstenite::Message::Binary(b) = msg {
                if b.len() >= 13 && b[0] == 1 {
                    let sub = u32::from_le_bytes(b[1..5].try_into().unwrap());
                    if sub == state_subscription {
                        on_state(u64::from_le_bytes(b[5..13].try_into().unwrap()));
                    }
                }
            }
        }
    });
    std::thread::sleep(Duration::from_millis(300));
}

fn publish_step(c: &mut Criterion) {
    let mut group = c.benchmark_group("live_publish_step");
    for elements in [24usize, 384] {
        let step = StepEncoding::of(&StepMessages::of(&snapshot(elements)));
        let mut idle = server();
        let mut t = 0u64;
        group.bench_with_input(BenchmarkId::new("no_client", elements), &step, |b, step| {
            b.iter(|| {
                t += 1_000_000;
                idle.publish_step(t, black_box(step));
            })
        });
        idle.stop(Duration::from_secs(1));
    }
    group.finish();
}

/// With a client, paced (printed, not a criterion measurement): a tight
/// loop would outrun any client, and the crate then drops it (its control
/// queue of time broadcasts fills), so this publishes one step per
/// millisecond, as a run at h = 1 ms and real time does, and times each
/// `publish_step` call (the cost on the simulation thread) and the
/// delivery to the client, from just before the call to the client having
/// the step's `/boom/state` (another thread, through the socket).
fn with_a_reading_client(_c: &mut Criterion) {
    for elements in [24usize, 384] {
        let steps = 2000usize;
        let got: Arc<Mutex<Vec<Option<Instant>>>> = Arc::new(Mutex::new(vec![None; steps]));
        let mut live = server();
        let g = Arc::clone(&got);
        reading_client(live.local_addr().port(), move |log_time| {
            let k = (log_time / 1_000_000) as usize;
            if let Some(slot) = g.lock().unwrap().get_mut(k) {
                *slot = Some(Instant::now());
            }
        });
        let step = StepEncoding::of(&StepMessages::of(&snapshot(elements)));
        let mut sent = Vec::with_capacity(steps);
        let mut cost_us = Vec::with_capacity(steps);
        for k in 0..steps {
            let before = Instant::now();
            live.publish_step(k as u64 * 1_000_000, &step);
            cost_us.push(before.elapsed().as_secs_f64() * 1e6);
            sent.push(before);
            std::thread::sleep(Duration::from_millis(1));
        }
        std::thread::sleep(Duration::from_millis(300));
        let connected = live.client_count();
        let got = got.lock().unwrap();
        let mut latency_us: Vec<f64> = sent
            .iter()
            .zip(got.iter())
            .filter_map(|(s, g)| Some(g.as_ref()?.duration_since(*s).as_secs_f64() * 1e6))
            .collect();
        let arrived = latency_us.len();
        let pct = |v: &mut Vec<f64>, p: usize| {
            v.sort_by(f64::total_cmp);
            v.get((v.len() * p / 100).min(v.len().saturating_sub(1)))
                .copied()
                .unwrap_or(f64::NAN)
        };
        println!(
            "live, one reading client, {elements} elements, 1 step/ms: publish_step median {:.1} us, \
             p99 {:.1} us; step -> client median {:.0} us, p99 {:.0} us ({arrived} of {steps} \
             states arrived, {connected} client still connected)",
            pct(&mut cost_us, 50),
            pct(&mut cost_us, 99),
            pct(&mut latency_us, 50),
            pct(&mut latency_us, 99),
        );
        live.stop(Duration::from_secs(1));
    }
}

criterion_group!(benches, publish_step, with_a_reading_client);
criterion_main!(benches);
