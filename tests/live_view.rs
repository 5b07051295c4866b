//! The live view's contracts that need no browser:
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
//! * An offline run encodes each state once for its recorder and its live
//!   view: a real WebSocket client receives, byte for byte and in order,
//!   the messages the recording holds, read back from the file (both at
//!   one recording rate, the last state included).

mod common;

use std::net::TcpStream;
use std::time::{Duration, Instant};

use boomsim::core::{Simulation, Snapshot};
use boomsim::live::{LiveOptions, LiveServer, BACKLOG};
use boomsim::record::{RecordOptions, RunMetadata};
use boomsim::run::{
    Command, CommandSchedule, CommandTarget, CrashSafeRecorder, LiveSink, OfflineRun, RunEnd, Tick,
};
use boomsim::wire::{convert, BoomState, PoseStamped, StepEncoding, StepMessages, TopicNames};

/// Commands to hand over before given steps, as a GUI would send them.
struct ScriptedSink {
    script: Vec<(u64, CommandTarget, f64)>,
    step: u64,
    recorded: Vec<(f64, CommandTarget, f64)>,
}

impl LiveSink for ScriptedSink {
    fn command(&mut self, time: f64, command: Command) {
        self.recorded
            .push((time, command.target(), command.value()));
    }
    fn wants(&self, _snap: &Snapshot, tick: Tick) -> bool {
        tick != Tick::Last
    }
    fn tick(&mut self, snap: &Snapshot, tick: Tick, _step: &StepEncoding) {
        if self.wants(snap, tick) {
            self.step = snap.step;
        }
    }
    fn static_frames(&mut self, time: f64, msg: &boomsim::wire::TFMessage) {
        // Once, before any state, with the one world -> boom_base transform.
        assert_eq!((self.step, time, msg.transforms.len()), (0, 0.0, 1));
    }
    fn received(&mut self, out: &mut Vec<Command>) {
        let step = self.step;
        out.extend(
            self.script
                .iter()
                .filter(|(at, _, _)| *at == step)
                .map(|&(_, t, v)| Command::new(t, v)),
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
    subscribed_client_with_topics(port).0
}

/// As [`subscribed_client`], with the topic of each subscription id.
fn subscribed_client_with_topics(
    port: u16,
) -> (
    tungstenite::WebSocket<TcpStream>,
    std::collections::HashMap<u32, String>,
) {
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
            assert_eq!(
                subs.len(),
                boomsim::wire::Topic::registered_up_front().count()
            );
            ws.send(tungstenite::Message::text(
                serde_json::json!({"op": "subscribe", "subscriptions": subs}).to_string(),
            ))
            .unwrap();
            let topics = v["channels"]
                .as_array()
                .unwrap()
                .iter()
                .enumerate()
                .map(|(i, c)| (i as u32, c["topic"].as_str().unwrap().to_owned()))
                .collect();
            return (ws, topics);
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
    step.encode_topic(boomsim::wire::Topic::Shape, &mut shape);
    let encoded = StepEncoding::of(&step);
    let before = peak_rss_kb();
    let steps = 9000u64;
    drop(vanishing);
    for k in 0..steps {
        server.publish_step(k * 1_000_000, &encoded);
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
        server.publish_step(steps * 1_000_000, &encoded);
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

fn live_server() -> LiveServer {
    LiveServer::start(&LiveOptions {
        addr: "127.0.0.1:0".parse().unwrap(),
        names: TopicNames::default(),
        accept_commands: true,
        parameters: Vec::new(),
        server_name: "test".into(),
    })
    .unwrap()
}

/// A WebSocket handshake offering `foxglove.sdk.v1`: the client, or the
/// HTTP response it was refused with (status, body).
fn try_client(port: u16) -> Result<tungstenite::WebSocket<TcpStream>, (u16, String)> {
    use tungstenite::client::IntoClientRequest;
    let mut request = format!("ws://127.0.0.1:{port}")
        .into_client_request()
        .unwrap();
    request
        .headers_mut()
        .insert("sec-websocket-protocol", "foxglove.sdk.v1".parse().unwrap());
    let stream = TcpStream::connect(("127.0.0.1", port)).map_err(|e| (0, e.to_string()))?;
    match tungstenite::client(request, stream) {
        Ok((ws, _)) => Ok(ws),
        Err(tungstenite::HandshakeError::Failure(tungstenite::Error::Http(r))) => Err((
            r.status().as_u16(),
            String::from_utf8_lossy(r.body().as_deref().unwrap_or_default()).into_owned(),
        )),
        Err(e) => Err((0, e.to_string())),
    }
}

/// Issue 22 (items 5 and 7): the crate took any number of clients (200
/// reading ones: 158 MB). `MAX_LIVE_CLIENTS` are served; the one after
/// them is answered HTTP 503 with a body naming the limit, and a client is
/// taken again once one has left. Oracle: a real WebSocket client
/// (`tungstenite`) and the HTTP status it reads.
#[test]
fn clients_beyond_max_live_clients_are_refused_saying_why_and_taken_once_one_leaves() {
    use boomsim::live::MAX_LIVE_CLIENTS;
    let server = live_server();
    let port = server.local_addr().port();
    let mut clients: Vec<_> = (0..MAX_LIVE_CLIENTS)
        .map(|i| try_client(port).unwrap_or_else(|e| panic!("client {i}: {e:?}")))
        .collect();
    let (status, _) = try_client(port).map(|_| ()).unwrap_err();
    assert_eq!(status, 503);
    // The whole response, as a plain HTTP client reads it.
    let answer = raw_upgrade(port);
    assert!(
        answer.starts_with("HTTP/1.1 503") && answer.contains("MAX_LIVE_CLIENTS"),
        "{answer}"
    );
    drop(clients.pop());
    wait_until(Duration::from_secs(10), "a free place", || {
        try_client(port).ok()
    });
    assert!(server
        .counts()
        .to_string()
        .contains("clients at MAX_LIVE_CLIENTS"));
    drop(clients);
    server.stop(Duration::from_secs(1));
}

/// Issue 22 (item 6): one client grew the server without bound (60
/// channels with 15 MiB topic names: 948 MB). A client that advertises
/// more than `MAX_CLIENT_CHANNELS` channels, or sends a message over
/// `MAX_CLIENT_MESSAGE_BYTES`, is closed with a close frame whose reason
/// names the limit; another client is served meanwhile. Oracle: the close
/// frames a real WebSocket client reads, and its code (RFC 6455 7.4.1:
/// 1008 policy violation, 1009 message too big).
#[test]
fn a_client_over_the_channel_or_message_limits_is_closed_with_the_reason() {
    use boomsim::live::{MAX_CLIENT_CHANNELS, MAX_CLIENT_MESSAGE_BYTES};
    let server = live_server();
    let port = server.local_addr().port();
    let mut bystander = subscribed_client(port);
    bystander
        .get_mut()
        .set_read_timeout(Some(Duration::from_secs(20)))
        .unwrap();
    let advertise = |ids: std::ops::Range<usize>, name_len: usize| {
        let channels: Vec<serde_json::Value> = ids
            .map(|id| {
                serde_json::json!({"id": id, "topic": "t".repeat(name_len), "encoding": "cdr",
                                   "schemaName": "std_msgs/msg/Float64"})
            })
            .collect();
        tungstenite::Message::text(
            serde_json::json!({"op": "advertise", "channels": channels}).to_string(),
        )
    };
    let close_of = |ws: &mut tungstenite::WebSocket<TcpStream>| loop {
        ws.get_mut()
            .set_read_timeout(Some(Duration::from_secs(20)))
            .unwrap();
        match ws.read() {
            Ok(tungstenite::Message::Close(Some(frame))) => {
                return (u16::from(frame.code), frame.reason.to_string())
            }
            Ok(_) => continue,
            Err(e) => panic!("no close frame: {e}"),
        }
    };
    let mut many = try_client(port).unwrap();
    many.send(advertise(0..MAX_CLIENT_CHANNELS, 8)).unwrap();
    many.send(advertise(MAX_CLIENT_CHANNELS..MAX_CLIENT_CHANNELS + 1, 8))
        .unwrap();
    let (code, reason) = close_of(&mut many);
    assert_eq!(code, 1008, "{reason}");
    assert!(reason.contains("MAX_CLIENT_CHANNELS"), "{reason}");
    let mut long = try_client(port).unwrap();
    long.send(advertise(0..1, MAX_CLIENT_MESSAGE_BYTES))
        .unwrap();
    let (code, reason) = close_of(&mut long);
    assert_eq!(code, 1009, "{reason}");
    assert!(reason.contains("MAX_CLIENT_MESSAGE_BYTES"), "{reason}");
    // The bystander is still served: a time broadcast reaches it.
    let mut server = server;
    let step = StepEncoding::of(&StepMessages::default());
    server.publish_step(7, &step);
    loop {
        if let tungstenite::Message::Binary(b) = bystander.read().unwrap() {
            if b.first() == Some(&2) {
                break; // the time op
            }
        }
    }
    assert_eq!(server.counts().clients_over_limit, 2);
    server.stop(Duration::from_secs(1));
}

/// Issue 22 (item 5): with idle TCP connections that never send the
/// WebSocket handshake, the process ran out of file descriptors and the
/// crate's accept loop ended on EMFILE: no client was taken for the rest
/// of the run. Here `simulate --live` runs with 40 descriptors and 60 idle
/// connections come: they are answered HTTP 408 naming
/// `HANDSHAKE_TIMEOUT` (the gate went on accepting through the EMFILE
/// errors), and a real client is then taken. Oracle: the HTTP responses
/// and a WebSocket handshake of a real client, against the real binary.
#[test]
fn idle_connections_time_out_and_the_live_view_accepts_again_after_emfile() {
    use std::io::{BufRead, Read};
    let exe = env!("CARGO_BIN_EXE_boomsim");
    let mut child = std::process::Command::new("sh")
        .arg("-c")
        .arg(format!(
            "ulimit -n 40 && exec {exe} simulate --live 127.0.0.1:0 --set solver.elements=6 \
             --set solver.duration=120"
        ))
        .stderr(std::process::Stdio::piped())
        .stdout(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let stderr = std::io::BufReader::new(child.stderr.take().unwrap());
    let (tx, rx) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        for line in stderr.lines().map_while(Result::ok) {
            let _ = tx.send(line);
        }
    });
    let port: u16 = loop {
        let line = rx
            .recv_timeout(Duration::from_secs(30))
            .expect("the live view's banner");
        if let Some(rest) = line.split("ws://127.0.0.1:").nth(1) {
            break rest.split(' ').next().unwrap().parse().unwrap();
        }
    };
    let idle: Vec<TcpStream> = (0..60)
        .filter_map(|_| TcpStream::connect(("127.0.0.1", port)).ok())
        .collect();
    assert!(idle.len() >= 40, "{} idle connections made", idle.len());
    // The first ones accepted are answered 408 after the timeout.
    let mut first = &idle[0];
    first
        .set_read_timeout(Some(boomsim::live::HANDSHAKE_TIMEOUT * 4))
        .unwrap();
    let mut answer = String::new();
    let _ = first.read_to_string(&mut answer);
    assert!(
        answer.starts_with("HTTP/1.1 408") && answer.contains("HANDSHAKE_TIMEOUT"),
        "{answer}"
    );
    drop(idle);
    let ws = wait_until(Duration::from_secs(30), "a client taken", || {
        try_client(port).ok()
    });
    drop(ws);
    // SIGINT: the run stops and sums up; the gate met EMFILE and went on.
    let sent = std::process::Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(sent.success());
    let out = child.wait_with_output().unwrap();
    let summary = String::from_utf8_lossy(&out.stdout);
    let survived: u64 = summary
        .split("; ")
        .find_map(|p| p.strip_suffix(" accept errors survived"))
        .and_then(|n| n.trim().parse().ok())
        .unwrap_or(0);
    assert!(survived > 0, "no accept error met: {summary}");
}

/// Polls `f` every 50 ms until it gives a value, for at most `timeout`.
fn wait_until<T>(timeout: Duration, what: &str, mut f: impl FnMut() -> Option<T>) -> T {
    let t0 = Instant::now();
    loop {
        if let Some(v) = f() {
            return v;
        }
        assert!(t0.elapsed() < timeout, "timed out waiting for {what}");
        std::thread::sleep(Duration::from_millis(50));
    }
}

/// A WebSocket upgrade request written by hand; the whole response read.
fn raw_upgrade(port: u16) -> String {
    use std::io::{Read, Write};
    let mut s = TcpStream::connect(("127.0.0.1", port)).unwrap();
    s.set_read_timeout(Some(Duration::from_secs(10))).unwrap();
    write!(
        s,
        "GET / HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\nUpgrade: websocket\r\nConnection: Upgrade\r\n\
         Sec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==\r\nSec-WebSocket-Version: 13\r\n\
         Sec-WebSocket-Protocol: foxglove.sdk.v1\r\n\r\n"
    )
    .unwrap();
    let mut answer = String::new();
    let _ = s.read_to_string(&mut answer);
    answer
}

/// A message as a client received it or a recording holds it: topic, log
/// time [ns], bytes (encapsulation header + CDR body).
type Sent = (String, u64, Vec<u8>);

/// Reads `ws` until the server closes it: every message-data frame
/// (Foxglove WebSocket protocol, binary opcode 1: subscription id `u32`,
/// log time `u64`, both little endian, then the payload) with its topic.
fn read_until_closed(
    mut ws: tungstenite::WebSocket<TcpStream>,
    topics: &std::collections::HashMap<u32, String>,
) -> Vec<Sent> {
    ws.get_mut()
        .set_read_timeout(Some(Duration::from_secs(30)))
        .unwrap();
    let mut got = Vec::new();
    while let Ok(msg) = ws.read() {
        let tungstenite::Message::Binary(b) = msg else {
            continue;
        };
        if b.first() != Some(&1) {
            continue;
        }
        let sub = u32::from_le_bytes(b[1..5].try_into().unwrap());
        let log_time = u64::from_le_bytes(b[5..13].try_into().unwrap());
        got.push((topics[&sub].clone(), log_time, b[13..].to_vec()));
    }
    got
}

/// Issue 20 (item 5, encode once): an offline run with a live view fills
/// and encodes each state once and hands the same bytes to its recorder
/// and its live view. Oracle: the recording as read back from the file,
/// against what a real WebSocket client (`tungstenite`, subscribed to
/// every channel before the run starts) received: the same messages,
/// byte for byte, with the same log times, in the file's order (the
/// latched `/tf_static` may come again when a client subscribes, each time
/// the recorded bytes). The recording rate is every 3rd step of 100, so
/// both outputs keep states 0, 3, ..., 99 and the last one, 100: 35
/// states of the 7 messages of a step.
#[test]
fn the_live_view_sends_the_very_bytes_the_recording_holds() {
    use boomsim::live::LiveView;
    use boomsim::record::{RecordEvery, Recording};
    use boomsim::run::ScheduledCommand;
    let sets = [
        "solver.elements=6",
        "solver.time_step=0.002",
        "solver.duration=0.2",
    ];
    let params = common::config("default", &sets);
    let path = common::tmp_in("live_view", "encoded_once.mcap");
    let every = RecordEvery::Steps(3);
    let options = RecordOptions {
        every,
        ..RecordOptions::default()
    };
    let recorder = CrashSafeRecorder::create(&path, &options, &RunMetadata::default()).unwrap();
    let server = live_server();
    let (ws, topics) = subscribed_client_with_topics(server.local_addr().port());
    let reader = std::thread::spawn(move || read_until_closed(ws, &topics));
    // Let the subscriptions arrive.
    std::thread::sleep(Duration::from_millis(300));
    let view = LiveView::new(server, every);
    let command = |step: u64, target, value| ScheduledCommand::new(step * 2_000_000, target, value);
    let schedule = CommandSchedule::new(vec![
        command(10, CommandTarget::DeploySpeed, 0.08),
        command(40, CommandTarget::DeploySpeed, f64::NAN),
        command(41, CommandTarget::HubRate, 0.5),
        command(70, CommandTarget::DeploySpeed, -0.02),
    ]);
    let steps = OfflineRun::steps_of_duration(&params).unwrap();
    assert_eq!(steps, 100);
    let mut run = OfflineRun::new(Simulation::new(params).unwrap(), schedule, steps)
        .with_recorder(Some(recorder))
        .with_live(Some(view.sink()))
        .with_real_time_factor(1.0);
    assert!(matches!(run.run(&mut ()).unwrap(), RunEnd::Completed));
    let (_, summary) = run.finish().unwrap();
    assert_eq!(summary.unwrap().states_recorded, 35);
    assert_eq!(view.error(), None);
    view.stop(Duration::from_secs(1));
    let received = reader.join().unwrap();

    let rec = Recording::open(&path).unwrap();
    let recorded: Vec<Sent> = rec
        .messages
        .iter()
        .map(|m| {
            let topic = rec.channels[&m.channel_id].topic.clone();
            (topic, m.log_time, m.data.clone())
        })
        .collect();
    let tf_static = |m: &Sent| m.0 == "/tf_static";
    let recorded_tf: Vec<&Sent> = recorded.iter().filter(|m| tf_static(m)).collect();
    assert_eq!(recorded_tf.len(), 1);
    let mut seen_tf = false;
    let mut stream = Vec::new();
    for m in received {
        if tf_static(&m) {
            assert_eq!(&m, recorded_tf[0], "a /tf_static sent again");
            if std::mem::replace(&mut seen_tf, true) {
                continue;
            }
        }
        stream.push(m);
    }
    let states = |ms: &[Sent]| ms.iter().filter(|m| m.0 == "/boom/state").count();
    assert_eq!(states(&recorded), 35);
    let commands = |ms: &[Sent]| {
        ms.iter()
            .filter(|m| m.0 == "/boom/deploy_speed" || m.0 == "/boom/base_rate")
            .count()
    };
    // The initial command and the schedule's four.
    assert_eq!(commands(&recorded), 5);
    assert_eq!(stream.len(), recorded.len());
    for (k, (live, file)) in stream.iter().zip(&recorded).enumerate() {
        assert_eq!(live, file, "message {k}");
    }
}
