//! The built `boomsim` binary records runs that survive crashes and signals,
//! reproduces a run from its file alone, and fails clearly on bad input.
//!
//! Oracles from outside the recorder:
//! * kill -9: the mcap crate's own chunk-level view of the damaged file
//!   (the message index records the writer puts after each chunk it
//!   completed) says how many messages the complete chunks hold; the
//!   reader must recover exactly that many, and each must decode;
//! * SIGINT: the file has a summary (mcap crate's `Summary::read`) whose
//!   statistics count what the reader reads;
//! * reproduction: rerunning the configuration extracted from a file gives
//!   bit-identical states (the solver is deterministic), so the stored
//!   configuration is complete;
//! * bad input: exit status and the message naming file and what is missing.

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use boomsim::record::{topic_names, Recording};
use boomsim::wire::{
    BoomState, Clock, Float64, JointState, MarkerArray, NavPath, PoseStamped, TFMessage,
};
use mcap::records::Record;
use mcap::sans_io::{LinearReadEvent, LinearReader, LinearReaderOptions};

mod common;

use common::{boomsim, root, stderr, stdout, BIN};

fn tmp(name: &str) -> PathBuf {
    common::tmp_in("cli_record", name)
}

/// A run of example 1 that lasts far longer than any test waits.
fn spawn_long_run(out: &Path) -> Child {
    Command::new(BIN)
        .args([
            "simulate",
            "--config",
            "config/paper-ex1-nu100.toml",
            "--set",
            "solver.duration=1000.0",
            "--out",
        ])
        .arg(out)
        .current_dir(root())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("spawn boomsim")
}

/// Waits until `path` has grown past `bytes` (the recorder flushes once
/// per wall-clock second), failing after a generous limit.
fn wait_for_size(child: &mut Child, path: &Path, bytes: u64) {
    let start = Instant::now();
    loop {
        let size = std::fs::metadata(path).map(|m| m.len()).unwrap_or(0);
        if size > bytes {
            return;
        }
        if let Some(status) = child.try_wait().unwrap() {
            panic!("boomsim exited early with {status}");
        }
        assert!(
            start.elapsed() < Duration::from_secs(120),
            "{} stayed at {size} bytes",
            path.display()
        );
        std::thread::sleep(Duration::from_millis(50));
    }
}

/// Messages in the chunks the writer completed, as mcap's own streaming
/// reader decompresses them; and whether the file ended in an unfinished
/// record. (Counting the message index records that follow each chunk
/// instead undercounts when the kill lands between a complete chunk and
/// its indexes: seen once, 38813 against 40279 recovered.)
fn messages_in_complete_chunks(bytes: &[u8]) -> (usize, bool) {
    let mut reader = LinearReader::new_with_options(
        LinearReaderOptions::default()
            .with_skip_end_magic(true)
            .with_record_length_limit(1 << 30),
    );
    let mut input = bytes;
    let mut count = 0;
    while let Some(event) = reader.next_event() {
        match event {
            Err(_) => return (count, true),
            Ok(LinearReadEvent::ReadRequest(n)) => {
                let n = n.min(input.len());
                reader.insert(n).copy_from_slice(&input[..n]);
                reader.notify_read(n);
                input = &input[n..];
            }
            Ok(LinearReadEvent::Record { opcode, data }) => {
                if let Ok(Record::Message { .. }) = mcap::parse_record(opcode, data) {
                    count += 1;
                }
            }
        }
    }
    (count, false)
}

fn decode_all(rec: &Recording) -> usize {
    rec.decode::<BoomState>(topic_names::STATE).unwrap().len()
        + rec
            .decode::<PoseStamped>(topic_names::TIP_POSE)
            .unwrap()
            .len()
        + rec.decode::<NavPath>(topic_names::SHAPE).unwrap().len()
        + rec.decode::<TFMessage>(topic_names::TF).unwrap().len()
        + rec.decode::<Clock>(topic_names::CLOCK).unwrap().len()
        + rec
            .decode::<Float64>(topic_names::DEPLOY_SPEED)
            .unwrap()
            .len()
        + rec
            .decode::<TFMessage>(topic_names::TF_STATIC)
            .unwrap()
            .len()
        + rec
            .decode::<JointState>(topic_names::JOINT_STATES)
            .unwrap()
            .len()
        + rec
            .decode::<MarkerArray>(topic_names::MARKERS)
            .unwrap()
            .len()
}

#[test]
fn kill_9_mid_run_leaves_every_complete_chunk_readable() {
    let out = tmp("killed.mcap");
    let mut child = spawn_long_run(&out);
    // Past the first 1 MiB chunk and a few one-second flushes.
    wait_for_size(&mut child, &out, 3 << 20);
    child.kill().unwrap(); // SIGKILL
    child.wait().unwrap();
    let bytes = std::fs::read(&out).unwrap();
    // Where the kill lands is the scheduler's choice: inside a chunk the
    // writer was streaming (the usual case) or on a record boundary, right
    // after a flush (seen five times in a row on a fast CI machine). Both
    // are what a crash leaves, and the killed file is checked as it is.
    // The inside-a-record case is then made certain by cutting the same
    // file inside its last record, as a kill a few bytes earlier would.
    let (complete, _) = messages_in_complete_chunks(&bytes);
    recovers_exactly(&out, complete);

    let cut = tmp("killed-mid-record.mcap");
    let last_record = last_record_start(&bytes);
    let inside = last_record + (bytes.len() - last_record) / 2;
    std::fs::write(&cut, &bytes[..inside]).unwrap();
    let (complete_cut, ended_in_open_record) = messages_in_complete_chunks(&bytes[..inside]);
    assert!(
        ended_in_open_record,
        "cut at {inside} of {} inside the record at {last_record}",
        bytes.len()
    );
    recovers_exactly(&cut, complete_cut);
}

/// The offset of the last whole record of `bytes` that mcap's streaming
/// reader parses (past the 8 magic bytes; records are opcode u8, length
/// u64, body).
fn last_record_start(bytes: &[u8]) -> usize {
    let mut at = 8;
    let mut last = at;
    while at + 9 <= bytes.len() {
        let len = u64::from_le_bytes(bytes[at + 1..at + 9].try_into().unwrap());
        // An open chunk's length is still the writer's placeholder.
        let end = usize::try_from(len)
            .ok()
            .and_then(|len| (at + 9).checked_add(len));
        let Some(end) = end.filter(|&end| end <= bytes.len()) else {
            break;
        };
        last = at;
        at = end;
    }
    assert!(bytes.len() - last > 9, "the last record has a body to cut");
    last
}

/// A killed recording at `out` gives back exactly the `complete` messages
/// of its complete chunks, each decoding, every step from 0 on, with a
/// truncation warning; `info` reads it too.
fn recovers_exactly(out: &Path, complete: usize) {
    let rec = Recording::open(out).unwrap();
    let damage = rec.damage.clone().expect("a truncation warning");
    assert!(damage.contains("truncated"), "{damage}");
    assert_eq!(rec.messages.len(), complete);
    assert_eq!(
        decode_all(&rec),
        complete,
        "every recovered message decodes"
    );
    let steps: Vec<u64> = rec
        .decode::<BoomState>(topic_names::STATE)
        .unwrap()
        .iter()
        .map(|(_, s)| s.step)
        .collect();
    assert!(steps.len() > 100, "{} states recovered", steps.len());
    assert!(
        steps.iter().enumerate().all(|(i, &s)| s == i as u64),
        "every step from 0 on, none missing"
    );
    assert!(rec.config_toml().unwrap().contains("max_length"));

    // `info` reads it too, with a warning, and succeeds.
    let o = boomsim(&["info", out.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("warning") && stderr(&o).contains("truncated"),
        "{}",
        stderr(&o)
    );
    assert!(stdout(&o).contains("summary:"), "{}", stdout(&o));
}

fn signal_finishes_the_file(signal: &str) {
    let out = tmp(&format!("interrupted-{signal}.mcap"));
    let mut child = spawn_long_run(&out);
    wait_for_size(&mut child, &out, 1 << 20);
    let pid = child.id().to_string();
    let kill = Command::new("kill")
        .args([&format!("-{signal}"), &pid])
        .status()
        .unwrap();
    assert!(kill.success());
    let o = child.wait_with_output().unwrap();
    assert!(
        !o.status.success(),
        "an interrupted run does not report success"
    );
    assert!(stderr(&o).contains("interrupted"), "{}", stderr(&o));

    let bytes = std::fs::read(&out).unwrap();
    let summary = mcap::Summary::read(&bytes)
        .expect("a readable summary")
        .expect("the file has a summary section");
    let stats = summary.stats.expect("statistics");
    let rec = Recording::open(&out).unwrap();
    assert_eq!(rec.damage, None);
    assert_eq!(rec.messages.len() as u64, stats.message_count);
    assert_eq!(decode_all(&rec) as u64, stats.message_count);
    // The last state is on every state topic.
    let states = rec.decode::<BoomState>(topic_names::STATE).unwrap();
    let clocks = rec.decode::<Clock>(topic_names::CLOCK).unwrap();
    assert_eq!(states.len(), clocks.len());
    assert_eq!(states.last().unwrap().0, clocks.last().unwrap().0);
}

#[test]
fn sigint_finishes_the_file_with_summary_and_footer() {
    signal_finishes_the_file("INT");
}

#[test]
fn sigterm_finishes_the_file_with_summary_and_footer() {
    signal_finishes_the_file("TERM");
}

#[test]
fn a_run_is_reproduced_from_its_file_alone() {
    let first = tmp("repro-1.mcap");
    let o = boomsim(&[
        "simulate",
        "--config",
        "config/paper-ex1-nu100.toml",
        "--set",
        "solver.duration=0.02",
        "--set",
        "solver.elements=5",
        "--record-every",
        "7",
        "--out",
        first.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let o = boomsim(&["info", "--config-only", first.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let config = tmp("repro.toml");
    std::fs::write(&config, &o.stdout).unwrap();
    let second = tmp("repro-2.mcap");
    let o = boomsim(&[
        "simulate",
        "--config",
        config.to_str().unwrap(),
        "--record-every",
        "7",
        "--out",
        second.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let a = Recording::open(&first).unwrap();
    let b = Recording::open(&second).unwrap();
    let (sa, sb) = (
        a.decode::<BoomState>(topic_names::STATE).unwrap(),
        b.decode::<BoomState>(topic_names::STATE).unwrap(),
    );
    // 200 steps, every 7th plus the last.
    assert_eq!(
        sa.iter().map(|(_, s)| s.step).collect::<Vec<_>>().last(),
        Some(&200)
    );
    assert_eq!(sa.len(), 200 / 7 + 2);
    assert_eq!(sa, sb);
    assert_eq!(a.config_toml().unwrap(), b.config_toml().unwrap());
}

#[test]
fn an_unwritable_output_fails_before_the_simulation_starts() {
    // A run of 10^7 steps: only an early failure returns at all.
    let o = boomsim(&[
        "simulate",
        "--set",
        "solver.duration=1.0e4",
        "--out",
        "/nonexistent-boomsim-dir/run.mcap",
    ]);
    assert!(!o.status.success());
    let e = stderr(&o);
    assert!(e.contains("/nonexistent-boomsim-dir/run.mcap"), "{e}");
    assert!(
        !stdout(&o).contains("steps in"),
        "no run took place: {}",
        stdout(&o)
    );

    let o = boomsim(&[
        "plot",
        "tests/data/paper-ex1-nu100.mcap",
        "--out",
        "/nonexistent-boomsim-dir/plot.svg",
    ]);
    assert!(!o.status.success());
    assert!(
        stderr(&o).contains("/nonexistent-boomsim-dir/plot.svg"),
        "{}",
        stderr(&o)
    );
}

#[test]
fn info_and_plot_refuse_a_file_that_is_not_mcap() {
    let path = tmp("config-not-mcap.mcap");
    std::fs::copy(root().join("config/default.toml"), &path).unwrap();
    let svg = tmp("not-mcap.svg");
    for args in [
        vec!["info", path.to_str().unwrap()],
        vec![
            "plot",
            path.to_str().unwrap(),
            "--out",
            svg.to_str().unwrap(),
        ],
    ] {
        let o = boomsim(&args);
        assert!(!o.status.success(), "{args:?}");
        let e = stderr(&o);
        assert!(
            e.contains("config-not-mcap.mcap") && e.contains("not an MCAP file"),
            "{args:?}: {e}"
        );
    }
    let o = boomsim(&["info", "/nonexistent-boomsim-dir/none.mcap"]);
    assert!(!o.status.success());
    assert!(stderr(&o).contains("/nonexistent-boomsim-dir/none.mcap"));
}

/// `info` summarizes the last state with its energy balance and the
/// guide's reaction, read from the file.
#[test]
fn info_prints_the_last_energy_balance_and_guide_reaction() {
    let path = tmp("info-reaction.mcap");
    let mut out = boomsim::wire::PublishedStep::default();
    let mut rec = boomsim::run::CrashSafeRecorder::create(
        &path,
        &Default::default(),
        &boomsim::record::RunMetadata::default(),
    )
    .unwrap();
    let mut snap = boomsim::core::Snapshot {
        nodes: vec![Default::default(); 3],
        elements: vec![Default::default(); 2],
        ..Default::default()
    };
    out.fill(&snap);
    rec.tick(&snap, boomsim::run::Tick::Sampled, &out.encoding)
        .unwrap();
    snap.time = 0.5;
    snap.step = 1;
    snap.energy_balance.change = 1.25e-3;
    snap.energy_balance.dissipation = 2.5e-4;
    snap.energy_balance.residual = -3e-13;
    snap.reaction.axial_force = 4.5;
    snap.reaction.transverse_force = -0.75;
    snap.reaction.moment = 0.125;
    out.fill(&snap);
    rec.tick(&snap, boomsim::run::Tick::Last, &out.encoding)
        .unwrap();
    rec.finish().unwrap();
    let o = boomsim(&["info", "--no-config", path.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = stdout(&o);
    for needle in [
        "last step: change 1.2500e-3 J, dissipated 2.5000e-4 J, residual -3.0000e-13 J",
        "reaction:  axial 4.5000e0 N, transverse -7.5000e-1 N, moment 1.2500e-1 N m",
    ] {
        assert!(text.contains(needle), "{needle} in {text}");
    }
}

#[test]
fn info_names_the_missing_topic() {
    // A valid MCAP recording without the boom topics.
    let path = tmp("only-clock.mcap");
    let mut rec = boomsim::record::Recorder::create(
        &path,
        &Default::default(),
        &boomsim::record::RunMetadata::default(),
    )
    .unwrap();
    rec.write("/clock", 0, &Clock::default()).unwrap();
    rec.finish().unwrap();
    let o = boomsim(&["info", path.to_str().unwrap()]);
    assert!(!o.status.success());
    let e = stderr(&o);
    assert!(
        e.contains("only-clock.mcap") && e.contains("/boom/state") && e.contains("/clock"),
        "{e}"
    );
    assert!(
        stdout(&o).contains("/clock"),
        "the topic table is still printed"
    );
    let out = tmp("only-clock.svg");
    for kind in ["orbit", "snapshots", "tip"] {
        let o = boomsim(&[
            "plot",
            path.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--kind",
            kind,
        ]);
        assert!(!o.status.success(), "{kind}");
        let e = stderr(&o);
        assert!(
            e.contains("only-clock.mcap") && e.contains("/boom/"),
            "{kind}: {e}"
        );
    }
}

#[test]
fn a_truncated_fixture_still_gives_its_complete_chunks_with_a_warning() {
    let fixture = root().join("tests/data/paper-ex1-nu100.mcap");
    let bytes = std::fs::read(&fixture).unwrap();
    let (complete, _) = messages_in_complete_chunks(&bytes[..bytes.len() * 2 / 3]);
    assert!(complete > 0, "the fixture has more than one chunk");
    let cut = tmp("fixture-cut.mcap");
    std::fs::write(&cut, &bytes[..bytes.len() * 2 / 3]).unwrap();
    let rec = Recording::open(&cut).unwrap();
    assert!(rec.damage.is_some());
    assert_eq!(rec.messages.len(), complete);
    let o = boomsim(&["info", cut.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stderr(&o).contains("warning"), "{}", stderr(&o));
    let svg = tmp("fixture-cut.svg");
    let o = boomsim(&[
        "plot",
        cut.to_str().unwrap(),
        "--out",
        svg.to_str().unwrap(),
        "--kind",
        "tip",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stderr(&o).contains("warning"), "{}", stderr(&o));
}

#[test]
fn the_fixture_reads_whole_and_plots_every_kind() {
    let fixture = root().join("tests/data/paper-ex1-nu100.mcap");
    let rec = Recording::open(&fixture).unwrap();
    assert_eq!(rec.damage, None);
    assert_eq!(rec.profile, "ros2");
    let total = decode_all(&rec);
    assert_eq!(total, rec.messages.len());
    let o = boomsim(&["info", fixture.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = stdout(&o);
    for needle in [
        "/boom/state",
        "/boom/deploy_speed",
        "configuration (from",
        "summary:",
        "released",
    ] {
        assert!(text.contains(needle), "{needle} in {text}");
    }
    for (kind, ext) in [("orbit", "svg"), ("snapshots", "png"), ("tip", "svg")] {
        let out = tmp(&format!("fixture-{kind}.{ext}"));
        let o = boomsim(&[
            "plot",
            fixture.to_str().unwrap(),
            fixture.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--kind",
            kind,
        ]);
        assert!(o.status.success(), "{kind}: {}", stderr(&o));
        let image = std::fs::read(&out).unwrap();
        match ext {
            "svg" => {
                let svg = String::from_utf8(image).unwrap();
                assert!(
                    svg.contains("<svg") && (svg.contains("[m]") || svg.contains("[-]")),
                    "{kind}: axis labels with units"
                );
            }
            _ => assert_eq!(&image[..8], b"\x89PNG\r\n\x1a\n"),
        }
    }
}

/// Regression test for the two SIGINT handlers with different exit codes
/// (the node exited 130 on a second signal, the recording commands 1):
/// every long-running command installs the one stop flag of
/// `boomsim::run`, and a second signal ends `simulate` at once with 130.
/// The process is stopped while SIGINT and SIGTERM (two distinct signals,
/// so both stay pending) are sent, then continued: the first raises the
/// flag, the second must exit.
#[test]
fn a_second_signal_exits_130_as_in_the_node() {
    let out = tmp("second-signal.mcap");
    let mut child = spawn_long_run(&out);
    wait_for_size(&mut child, &out, 1 << 16);
    let pid = child.id().to_string();
    for signal in ["-STOP", "-INT", "-TERM", "-CONT"] {
        let kill = Command::new("kill").args([signal, &pid]).status().unwrap();
        assert!(kill.success(), "kill {signal}");
    }
    let status = child.wait().unwrap();
    assert_eq!(
        status.code(),
        Some(boomsim::run::SECOND_SIGNAL_EXIT),
        "{status}"
    );
    assert_eq!(boomsim::run::SECOND_SIGNAL_EXIT, 130);
}

/// Regression test for `/clock`'s QoS stated in three places: offline
/// recordings declared `/clock` best-effort, keep-last 1 (and `/tf`
/// keep-last 100) while the node offers every topic reliable, volatile,
/// keep-last 10 (README, "QoS"). Every channel of a `simulate --out` file,
/// read back from its `offered_qos_profiles` YAML, now declares what the
/// node offers (`src/node/dds.rs` checks the node's side against the same
/// table); `/tf_static` is the one transient-local, keep-last 1 topic, as
/// `tf2_ros`'s static broadcaster offers it.
#[test]
fn clock_qos_is_the_one_the_node_offers() {
    let out = tmp("qos.mcap");
    let o = boomsim(&[
        "simulate",
        "--set",
        "solver.elements=4",
        "--set",
        "solver.duration=0.02",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let rec = Recording::open(&out).unwrap();
    let mut seen = Vec::new();
    for ch in rec.channels.values() {
        let yaml = &ch.metadata["offered_qos_profiles"];
        let lines: Vec<&str> = yaml.lines().map(str::trim).collect();
        let (depth, durability) = if ch.topic == topic_names::TF_STATIC {
            ("depth: 1", "durability: transient_local")
        } else {
            ("depth: 10", "durability: volatile")
        };
        for want in [
            "- history: keep_last",
            depth,
            "reliability: reliable",
            durability,
        ] {
            assert!(lines.contains(&want), "{}: {want} in\n{yaml}", ch.topic);
        }
        seen.push(ch.topic.as_str());
    }
    seen.sort();
    assert_eq!(
        seen,
        [
            topic_names::DEPLOY_SPEED,
            topic_names::MARKERS,
            topic_names::SHAPE,
            topic_names::STATE,
            topic_names::TIP_POSE,
            topic_names::CLOCK,
            topic_names::JOINT_STATES,
            topic_names::TF,
            topic_names::TF_STATIC,
        ]
    );
}
