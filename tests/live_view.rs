//! The live view's two contracts that need no browser:
//!
//! * Commands from outside an offline run ([`boomsim::run::LiveSink`]) go
//!   the typed command path and are recorded where they are applied: the
//!   states equal those of a hand-written loop that calls
//!   `set_commanded_speed` / `set_commanded_hub_rate` before the same
//!   explicit steps (the oracle: the contract's own statement, not the run
//!   loop), with NaN, over-limit and wrong-target commands refused, clamped
//!   and counted by the core; and `boomsim replay --check` re-runs the
//!   recording bit for bit. Tolerance: none (bit identity on one binary).
//! * A client that subscribes to everything and never reads, and one that
//!   vanishes, never hold up the server: 650 MB worth of messages go out
//!   to the stalled client while the process's peak resident memory grows
//!   by far less (the crate's per-client data queue is `BACKLOG` messages,
//!   at most 37 MB of these; measured: 8 MB, since the stalled client is
//!   disconnected once its control queue of time broadcasts fills); both
//!   clients end up dropped from the count. The bound (160 MB) is four
//!   times the data queue, a quarter of what an unbounded queue would
//!   hold. Both clients are real WebSocket clients
//!   (`tungstenite`) on loopback, offering `foxglove.sdk.v1`.

mod common;

use std::net::TcpStream;
use std::time::{Duration, Instant};

use boomsim::core::{Simulation, Snapshot};
use boomsim::live::{LiveOptions, LiveServer, BACKLOG};
use boomsim::record::{RecordOptions, RunMetadata};
use boomsim::run::{
    CommandSchedule, CommandTarget, CrashSafeRecorder, LiveSink, OfflineRun, RunEnd,
};
use boomsim::wire::{convert, BoomState, PoseStamped, StepMessages, TopicNames};

/// Commands to hand over before given steps, as a GUI would send them.
struct ScriptedSink {
    script: Vec<(u64, CommandTarget, f64)>,
    step: u64,
    recorded: Vec<(f64, CommandTarget, f64)>,
}

impl LiveSink for ScriptedSink {
    fn command(&mut self, time: f64, target: CommandTarget, value: f64) {
        self.recorded.push((time, target, value));
    }
    fn state(&mut self, snap: &Snapshot) {
        self.step = snap.step;
    }
    fn final_state(&mut self, _snap: &Snapshot) {}
    fn static_frames(&mut self, time: f64, msg: &boomsim::wire::TFMessage) {
        // Once, before any state, with the one world -> boom_base transform.
        assert_eq!((self.step, time, msg.transforms.len()), (0, 0.0, 1));
    }
    fn received(&mut self, out: &mut Vec<(CommandTarget, f64)>) {
        let step = self.step;
        out.extend(
            self.script
                .iter()
                .filter(|(at, _, _)| *at == step)
                .map(|&(_, t, v)| (t, v)),
        );
    }
}

const SETS: &[&str] = &[
    "solver.elements=6",
    "solver.time_step=0.002",
    "solver.duration=0.6",
    "deployment.max_acceleration=5.0",
];

fn script() -> Vec<(u64, CommandTarget, f64)> {
    use CommandTarget::*;
    vec![
        (0, DeploySpeed, 0.1),
        (60, DeploySpeed, f64::NAN),
        (60, DeploySpeed, -0.05),
        (120, DeploySpeed, 9.0),
        (150, HubRate, 1.0),
        (200, DeploySpeed, 0.0),
    ]
}

#[test]
fn live_commands_are_recorded_where_applied_and_replay_bit_for_bit() {
    let params = common::config("default", SETS);
    let path = common::tmp_in("live_view", "steered.mcap");
    let cfg = boomsim::config::load(
        Some(&common::root().join("config/default.toml")),
        &SETS.iter().map(|s| s.to_string()).collect::<Vec<_>>(),
    )
    .unwrap();
    let recorder = CrashSafeRecorder::create(
        &path,
        &RecordOptions::default(),
        &RunMetadata {
            config_toml: cfg.toml_text.clone(),
            config_source: cfg.source.clone(),
        },
    )
    .unwrap();
    let steps = OfflineRun::steps_of_duration(&params).unwrap();
    let sink = ScriptedSink {
        script: script(),
        step: 0,
        recorded: Vec::new(),
    };
    let mut run = OfflineRun::new(
        Simulation::new(params.clone()).unwrap(),
        CommandSchedule::default(),
        steps,
    )
    .with_recorder(Some(recorder))
    .with_live(Some(Box::new(sink)));
    struct States(Vec<BoomState>);
    impl boomsim::run::RunObserver for States {
        fn state(
            &mut self,
            snap: &Snapshot,
            _info: Option<&boomsim::core::StepInfo>,
        ) -> boomsim::run::Flow {
            self.0.push(convert::boom_state(snap));
            boomsim::run::Flow::Continue
        }
    }
    let mut states = States(Vec::new());
    assert!(matches!(run.run(&mut states).unwrap(), RunEnd::Completed));
    let totals = run.totals();
    assert_eq!((totals.live_commands, totals.commands_refused), (6, 2));
    run.finish().unwrap();

    // Oracle: the contract by hand, command k before step k.
    let mut by_hand = Simulation::new(params).unwrap();
    for k in 0..steps {
        for &(at, target, value) in &script() {
            if at == k {
                let _ = match target {
                    CommandTarget::DeploySpeed => by_hand
                        .set_commanded_speed(value)
                        .map(|_| ())
                        .map_err(|_| ()),
                    CommandTarget::HubRate => by_hand
                        .set_commanded_hub_rate(value)
                        .map(|_| ())
                        .map_err(|_| ()),
                };
            }
        }
        by_hand.step().unwrap();
        assert_eq!(
            states.0[k as usize + 1],
            convert::boom_state(&by_hand.snapshot()),
            "step {}",
            k + 1
        );
    }
    let last = states.0.last().unwrap();
    // NaN and the hub rate on a fixed base refused, 9 m/s clamped.
    assert_eq!((last.rejected_commands, last.clamped_commands), (2, 1));

    let out = common::boomsim(&["replay", "--check", path.to_str().unwrap()]);
    assert!(out.status.success(), "{}", common::stderr(&out));
    assert!(
        common::stdout(&out).contains("bit-identical"),
        "{}",
        common::stdout(&out)
    );
}

/// A WebSocket client of the live server offering `foxglove.sdk.v1`,
/// subscribed to every channel the server advertised.
fn subscribed_client(port: u16) -> tungstenite::WebSocket<TcpStream> {
    use tungstenite::client::IntoClientRequest;
    let mut request = format!("ws://127.0.0.1:{port}")
        .into_client_request()
        .unwrap();
    request
        .headers_mut()
        .insert("sec-websocket-protocol", "foxglove.sdk.v1".parse().unwrap());
    let stream = TcpStream::connect(("127.0.0.1", port)).unwrap();
    let (mut ws, _) = tungstenite::client(request, stream).unwrap();
    loop {
        let msg = ws.read().unwrap();
        let tungstenite::Message::Text(text) = msg else {
            continue;
        };
        let v: serde_json::Value = serde_json::from_str(&text).unwrap();
        if v["op"] == "advertise" {
            let subs: Vec<serde_json::Value> = v["channels"]
                .as_array()
                .unwrap()
                .iter()
                .enumerate()
                .map(|(i, c)| serde_json::json!({"id": i, "channelId": c["id"]}))
                .collect();
            assert_eq!(subs.len(), boomsim::wire::TOPICS.len());
            ws.send(tungstenite::Message::text(
                serde_json::json!({"op": "subscribe", "subscriptions": subs}).to_string(),
            ))
            .unwrap();
            return ws;
        }
    }
}

fn peak_rss_kb() -> u64 {
    let status = std::fs::read_to_string("/proc/self/status").unwrap();
    status
        .lines()
        .find_map(|l| l.strip_prefix("VmHWM:"))
        .and_then(|v| v.split_whitespace().next())
        .and_then(|v| v.parse().ok())
        .unwrap()
}

#[test]
fn a_client_that_never_reads_or_vanishes_holds_up_nothing_and_costs_bounded_memory() {
    let mut server = LiveServer::start(&LiveOptions {
        addr: "127.0.0.1:0".parse().unwrap(),
        names: TopicNames::default(),
        accept_commands: true,
        parameters: Vec::new(),
        server_name: "test".into(),
    })
    .unwrap();
    let port = server.local_addr().port();
    let stalled = subscribed_client(port);
    let vanishing = subscribed_client(port);
    // Let the subscriptions arrive.
    std::thread::sleep(Duration::from_millis(300));

    // A step with a long path: about 80 kB on /boom/shape.
    let mut step = StepMessages::default();
    step.shape.poses.resize_with(1000, PoseStamped::default);
    let mut shape = Vec::new();
    step.encode_topic(boomsim::wire::Topic::Shape, &mut shape)
        .unwrap();
    let before = peak_rss_kb();
    let steps = 9000u64;
    drop(vanishing);
    for k in 0..steps {
        server.publish_step(k * 1_000_000, &step).unwrap();
    }
    let grown_mb = (peak_rss_kb() - before) as f64 / 1024.0;
    let sent_mb = (steps * shape.len() as u64) as f64 / 1e6;
    let queue_mb = (BACKLOG * shape.len()) as f64 / 1e6;
    eprintln!(
        "sent {sent_mb:.0} MB to a client that never reads; peak RSS grew {grown_mb:.1} MB \
         (queue bound {queue_mb:.0} MB)"
    );
    assert!(sent_mb > 600.0, "{sent_mb}");
    assert!(grown_mb < 160.0, "peak RSS grew {grown_mb:.1} MB");

    // The vanished client is gone from the server's count.
    let deadline = Instant::now() + Duration::from_secs(10);
    while server.client_count() > 1 && Instant::now() < deadline {
        server.publish_step(steps * 1_000_000, &step).unwrap();
        std::thread::sleep(Duration::from_millis(20));
    }
    assert!(
        server.client_count() <= 1,
        "{} clients",
        server.client_count()
    );
    drop(stalled);
    server.stop(Duration::from_secs(1));
}
