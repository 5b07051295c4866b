//! `boomsim replay`: recorded runs re-simulated bit for bit, command logs
//! driving the simulator, damaged inputs refused or recovered.
//!
//! Oracles from outside the replay code:
//! * the golden recordings in `tests/data/` (made by `simulate --out`, see
//!   `tests/data/regenerate.sh`): the same binary must reproduce every
//!   recorded `/boom/state` to the last bit, so no tolerance is involved;
//! * an offline [`Simulation`] loop in this file, written from the command
//!   contract's statement (a command at log time t goes before the first
//!   step starting at or after t), compared bit for bit with the CSV the
//!   replay writes (Rust prints f64 so that it parses back exactly);
//! * damaged files: the binary must exit with status 0 or 1, never with a
//!   panic (101), with a message naming the file.
//!
//! The command log written by an independent implementation (Python `mcap`
//! + `mcap-ros2-support`) is `tests/python_command_log.sh`.

use std::path::{Path, PathBuf};
use std::process::Output;

use boomsim::core::Simulation;
use boomsim::record::{topic_names, RecordOptions, Recorder, Recording, RunMetadata};
use boomsim::wire::{BoomState, Clock, Float64, Time};

mod common;

use common::{boomsim, root, stderr, stdout};

const GOLDEN: [&str; 4] = [
    "paper-ex1-nu100",
    "paper-ex1-nu20",
    "release-free-flight",
    "stop-and-retract",
];

fn fixture(name: &str) -> PathBuf {
    root().join("tests/data").join(format!("{name}.mcap"))
}

fn tmp(name: &str) -> PathBuf {
    common::tmp_in("replay", name)
}

/// Exit status 0 or 1 with no panic message.
fn assert_no_panic(o: &Output, what: &str) {
    let code = o.status.code();
    assert!(
        matches!(code, Some(0) | Some(1)) && !stderr(o).contains("panicked"),
        "{what}: status {code:?}\nstderr: {}",
        stderr(o)
    );
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

#[test]
fn every_golden_run_replays_bit_identically() {
    for name in GOLDEN {
        let path = fixture(name);
        let o = boomsim(&["replay", "--check", s(&path)]);
        assert!(o.status.success(), "{name}: {}\n{}", stdout(&o), stderr(&o));
        assert!(
            stdout(&o).contains("bit-identical to the re-simulation"),
            "{name}: {}",
            stdout(&o)
        );
        // Every state recorded was compared: the count printed equals the file's.
        let rec = Recording::open_topics(&path, &[topic_names::STATE]).unwrap();
        let n = rec.decode::<BoomState>(topic_names::STATE).unwrap().len();
        assert!(
            stdout(&o).contains(&format!("all {n} recorded states")),
            "{name}: {}",
            stdout(&o)
        );
    }
}

/// The golden runs cover what they claim: two speeds (both released at
/// full length), a longer free flight, a stop and a retraction that ends at the minimum length.
#[test]
fn the_golden_runs_hold_the_phases_they_are_named_for() {
    let phases = |name: &str| -> Vec<u8> {
        let rec = Recording::open_topics(&fixture(name), &[topic_names::STATE]).unwrap();
        let mut p: Vec<u8> = rec
            .decode::<BoomState>(topic_names::STATE)
            .unwrap()
            .into_iter()
            .map(|(_, s)| s.phase)
            .collect();
        p.dedup();
        p
    };
    assert!(phases("release-free-flight").ends_with(&[BoomState::PHASE_RELEASED]));
    assert_eq!(
        phases("paper-ex1-nu20"),
        vec![BoomState::PHASE_DEPLOYING, BoomState::PHASE_RELEASED]
    );
    let retract = phases("stop-and-retract");
    assert!(
        retract.windows(3).any(|w| w
            == [
                BoomState::PHASE_DEPLOYING,
                BoomState::PHASE_HOLDING,
                BoomState::PHASE_RETRACTING
            ]),
        "{retract:?}"
    );
    assert_eq!(retract.last(), Some(&BoomState::PHASE_HOLDING));
    let rec =
        Recording::open_topics(&fixture("stop-and-retract"), &[topic_names::DEPLOY_SPEED]).unwrap();
    let commands: Vec<f64> = rec
        .decode::<Float64>(topic_names::DEPLOY_SPEED)
        .unwrap()
        .into_iter()
        .map(|(_, c)| c.data)
        .collect();
    assert_eq!(commands, vec![0.05, 0.2, 0.0, -0.2]);
}

/// `replay --out` of a recording writes the same messages (bytes and log
/// times) on every topic as the original run did.
#[test]
fn replay_out_rewrites_the_original_messages() {
    for name in ["paper-ex1-nu100", "stop-and-retract"] {
        let out = tmp(&format!("{name}-again.mcap"));
        let o = boomsim(&["replay", s(&fixture(name)), "--out", s(&out)]);
        assert!(o.status.success(), "{name}: {}", stderr(&o));
        let a = Recording::open(&fixture(name)).unwrap();
        let b = Recording::open(&out).unwrap();
        let by_topic = |r: &Recording| {
            let mut v: Vec<(String, u64, Vec<u8>)> = r
                .messages
                .iter()
                .map(|m| {
                    (
                        r.channels[&m.channel_id].topic.clone(),
                        m.log_time,
                        m.data.clone(),
                    )
                })
                .collect();
            v.sort();
            v
        };
        assert_eq!(by_topic(&a), by_topic(&b), "{name}");
        assert_eq!(a.config_toml().unwrap(), b.config_toml().unwrap());
    }
}

/// A changed model is caught at the first diverging step and field, and
/// its deviation is reported against a tolerance.
#[test]
fn a_changed_solver_input_is_named_at_its_first_diverging_step() {
    let path = fixture("paper-ex1-nu100");
    let o = boomsim(&[
        "replay",
        "--check",
        s(&path),
        "--set",
        "beam.bending_stiffness=0.0022456300001",
    ]);
    assert_eq!(o.status.code(), Some(1), "{}", stdout(&o));
    let err = stderr(&o);
    assert!(
        err.contains("diverges")
            && err.contains("first at step")
            && err.contains("topic `/boom/state`, field `"),
        "{err}"
    );
    // With a tolerance far above a 5e-11 relative change in EI it passes,
    // reporting per quantity.
    let o = boomsim(&[
        "replay",
        "--check",
        "--tolerance",
        "1e-6",
        s(&path),
        "--set",
        "beam.bending_stiffness=0.0022456300001",
    ]);
    assert!(o.status.success(), "{}\n{}", stdout(&o), stderr(&o));
    assert!(stdout(&o).contains("within tolerance"), "{}", stdout(&o));
    assert!(stdout(&o).contains("bending_moment"), "{}", stdout(&o));
}

/// A command log with wall-clock log times, a NaN and an extra topic,
/// written by the recorder's general API (no run metadata): the replay
/// must equal an offline loop that hands the same speeds to the core
/// before the steps the contract names.
#[test]
fn a_command_log_drives_the_simulator_like_an_offline_run() {
    let base: u64 = 1_734_000_000_123_456_789;
    let h_ns: u64 = 1_000_000; // solver.time_step = 1e-3 below
                               // (offset [ns], speed): exactly at a step start, 1 ns after one, a NaN.
    let log: [(u64, f64); 5] = [
        (0, 0.2),
        (250 * h_ns, 0.0),
        (400 * h_ns + 1, -0.15),
        (500 * h_ns, f64::NAN),
        (650 * h_ns + 999_999, 0.1),
    ];
    // The steps before which they are handed over, by the contract.
    let before_step: [u64; 5] = [0, 250, 401, 500, 651];
    let path = tmp("command-log.mcap");
    {
        let mut rec =
            Recorder::create(&path, &RecordOptions::default(), &RunMetadata::default()).unwrap();
        for (i, &(t, v)) in log.iter().enumerate() {
            rec.write("/teleop/speed", base + t, &Float64 { data: v })
                .unwrap();
            let clock = Clock {
                clock: Time::from_nanos(base + t),
            };
            if i % 2 == 0 {
                rec.write(topic_names::CLOCK, base + t, &clock).unwrap();
            }
        }
        rec.finish().unwrap();
    }
    let sets = [
        "solver.elements=8",
        "solver.time_step=1e-3",
        "solver.duration=0.8",
    ];
    let csv = tmp("command-log.csv");
    let mut args = vec![
        "replay",
        s(&path),
        "--config",
        "config/default.toml",
        "--topic",
        "/teleop/speed",
        "--csv",
        s(&csv),
    ];
    for set in &sets {
        args.extend(["--set", *set]);
    }
    let o = boomsim(&args);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(
        stdout(&o).contains("5 of 5 commands") && stdout(&o).contains("1 refused"),
        "{}",
        stdout(&o)
    );

    let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
    let cfg = boomsim::config::load(Some(&root().join("config/default.toml")), &sets).unwrap();
    let mut sim = Simulation::new(cfg.params).unwrap();
    let mut offline = vec![sim.snapshot()];
    for k in 0..800u64 {
        for (i, &at) in before_step.iter().enumerate() {
            if at == k {
                let _ = sim.set_commanded_speed(log[i].1);
            }
        }
        sim.step().unwrap();
        offline.push(sim.snapshot());
    }
    assert_eq!(sim.rejected_commands(), 1);
    let text = std::fs::read_to_string(&csv).unwrap();
    let rows: Vec<Vec<f64>> = text
        .lines()
        .skip(1)
        .map(|l| l.split(',').map(|x| x.parse().unwrap()).collect())
        .collect();
    assert_eq!(rows.len(), offline.len());
    for (row, snap) in rows.iter().zip(&offline) {
        let want = [
            snap.time,
            snap.deployed_length,
            snap.applied_speed,
            snap.tip.x,
            snap.tip.y,
            snap.tip.theta,
            snap.energy.kinetic,
            snap.energy.strain,
            snap.energy.gravitational,
            f64::from(snap.newton_iterations),
            snap.energy_balance.change,
            snap.energy_balance.gravity_work,
            snap.energy_balance.grid_kinetic,
            snap.energy_balance.grid_strain,
            snap.energy_balance.grid_gravity,
            snap.energy_balance.dissipation,
            snap.energy_balance.residual,
            snap.reaction.axial_force,
            snap.reaction.transverse_force,
            snap.reaction.moment,
            snap.energy_balance.hub_work,
            snap.hub.angle,
            snap.hub.rate,
            snap.tip_position()[2],
            snap.tip_rotation().w,
            snap.tip_rotation().x,
            snap.tip_rotation().y,
            snap.tip_rotation().z,
            snap.energy_balance.numerical_dissipation,
        ];
        assert_eq!(row.len(), want.len(), "step {}", snap.step);
        for (j, (a, b)) in row.iter().zip(want).enumerate() {
            assert_eq!(
                a.to_bits(),
                b.to_bits(),
                "step {}, column {j}: {a} vs {b}",
                snap.step
            );
        }
    }
}

#[test]
fn a_file_cut_at_every_4_kib_boundary_replays_its_prefix_or_names_what_is_missing() {
    let bytes = std::fs::read(fixture("paper-ex1-nu100")).unwrap();
    let cut = tmp("cut.mcap");
    let (mut recovered, mut refused) = (0, 0);
    for len in (0..bytes.len()).step_by(4096).skip(1) {
        std::fs::write(&cut, &bytes[..len]).unwrap();
        let o = boomsim(&["replay", "--check", s(&cut)]);
        assert_no_panic(&o, &format!("cut at {len}"));
        let err = stderr(&o);
        assert!(err.contains(s(&cut)), "cut at {len}: {err}");
        if o.status.success() {
            // What the complete chunks hold is still bit-identical.
            assert!(
                err.contains("warning") && err.contains("truncated"),
                "cut at {len}: {err}"
            );
            assert!(
                stdout(&o).contains("bit-identical"),
                "cut at {len}: {}",
                stdout(&o)
            );
            recovered += 1;
        } else {
            // Too early for a single state: say what is missing.
            assert!(
                ["`/boom/state`", "`/boom/deploy_speed`", "`boomsim_run`"]
                    .iter()
                    .any(|what| err.contains(what)),
                "cut at {len}: {err}"
            );
            refused += 1;
        }
    }
    // 64 KiB chunks: cuts after the first chunk recover something.
    assert!(
        recovered >= 10 && refused >= 1,
        "{recovered} recovered, {refused} refused"
    );
}

#[test]
fn a_flipped_byte_in_a_chunk_gives_the_chunks_before_it_with_a_warning() {
    let mut bytes = std::fs::read(fixture("paper-ex1-nu100")).unwrap();
    // Walk the records (opcode u8, length u64 LE, body) after the 8-byte
    // magic to the middle of the second chunk (opcode 0x06).
    let (mut pos, mut chunks, mut at) = (8usize, 0, None);
    while pos + 9 <= bytes.len() {
        let len = u64::from_le_bytes(bytes[pos + 1..pos + 9].try_into().unwrap()) as usize;
        if bytes[pos] == 0x06 {
            chunks += 1;
            if chunks == 2 {
                at = Some(pos + 9 + len / 2);
                break;
            }
        }
        pos += 9 + len;
    }
    let at = at.expect("the fixture has two chunks");
    bytes[at] ^= 0x5a;
    let path = tmp("flipped.mcap");
    std::fs::write(&path, &bytes).unwrap();
    let o = boomsim(&["replay", "--check", s(&path)]);
    assert_no_panic(&o, "flipped byte");
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("warning") && stderr(&o).contains("damaged"),
        "{}",
        stderr(&o)
    );
    assert!(stdout(&o).contains("bit-identical"), "{}", stdout(&o));
}

#[test]
fn the_wrong_message_type_on_the_command_topic_is_refused_with_both_types_named() {
    let path = tmp("wrong-type.mcap");
    {
        let mut rec =
            Recorder::create(&path, &RecordOptions::default(), &RunMetadata::default()).unwrap();
        rec.write(
            topic_names::DEPLOY_SPEED,
            5,
            &Clock {
                clock: Time::from_nanos(5),
            },
        )
        .unwrap();
        rec.finish().unwrap();
    }
    let o = boomsim(&["replay", s(&path), "--config", "config/default.toml"]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    let err = stderr(&o);
    assert!(
        err.contains("/boom/deploy_speed")
            && err.contains("rosgraph_msgs/msg/Clock")
            && err.contains("std_msgs/msg/Float64"),
        "{err}"
    );
}

#[test]
fn an_empty_or_foreign_file_and_a_missing_topic_or_config_are_refused_by_name() {
    let empty = tmp("empty.mcap");
    std::fs::write(&empty, b"").unwrap();
    let o = boomsim(&["replay", s(&empty), "--config", "config/default.toml"]);
    assert_eq!(o.status.code(), Some(1));
    assert!(
        stderr(&o).contains("empty") && stderr(&o).contains(s(&empty)),
        "{}",
        stderr(&o)
    );

    let o = boomsim(&["replay", "config/default.toml"]);
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr(&o).contains("not an MCAP file"), "{}", stderr(&o));

    let nu100 = fixture("paper-ex1-nu100");
    let o = boomsim(&["replay", s(&nu100), "--topic", "/teleop/speed"]);
    assert_eq!(o.status.code(), Some(1));
    assert!(
        stderr(&o).contains("/teleop/speed") && stderr(&o).contains("topics present"),
        "{}",
        stderr(&o)
    );

    // A command log without run metadata needs --config.
    let log = tmp("bare-log.mcap");
    {
        let mut rec =
            Recorder::create(&log, &RecordOptions::default(), &RunMetadata::default()).unwrap();
        rec.write(topic_names::DEPLOY_SPEED, 7, &Float64 { data: 0.1 })
            .unwrap();
        rec.finish().unwrap();
    }
    // (RunMetadata::default() stores an empty configuration: refused as TOML
    // that lacks keys, naming the stored configuration.)
    let o = boomsim(&["replay", s(&log)]);
    assert_eq!(o.status.code(), Some(1));
    assert!(
        stderr(&o).contains("configuration stored in"),
        "{}",
        stderr(&o)
    );

    let o = boomsim(&[
        "replay",
        s(&log),
        "--config",
        "config/default.toml",
        "--check",
    ]);
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr(&o).contains("/boom/state"), "{}", stderr(&o));
}

/// Regression (found by `fuzz/replay_reader`): mcap 0.26 panics parsing an
/// attachment record shorter than its header; the reader must not parse
/// records it does not use, so this is a clear error instead of a panic.
#[test]
fn a_short_attachment_record_is_not_a_panic() {
    // The fuzzer's input: magic, then an attachment (0x09) of 35 bytes.
    let bytes: [u8; 64] = [
        137, 77, 67, 65, 80, 48, 13, 10, 9, 35, 0, 0, 0, 0, 0, 0, 0, 4, 0, 0, 0, 114, 116, 105,
        109, 101, 95, 115, 116, 101, 112, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0,
        0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 71, 87,
    ];
    let path = tmp("short-attachment.mcap");
    std::fs::write(&path, bytes).unwrap();
    let rec = Recording::open(&path).unwrap();
    assert!(rec.damage.is_some());
    let o = boomsim(&["replay", s(&path), "--config", "config/default.toml"]);
    assert_no_panic(&o, "short attachment");
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(stderr(&o).contains("/boom/deploy_speed"), "{}", stderr(&o));
}

/// (topic, log time, speed if a command) of every message in file order.
fn message_order(path: &Path) -> Vec<(String, u64, Option<f64>)> {
    let rec = Recording::open(path).unwrap();
    rec.messages
        .iter()
        .map(|m| {
            let topic = rec.channels[&m.channel_id].topic.clone();
            let speed = (topic == topic_names::DEPLOY_SPEED)
                .then(|| boomsim::wire::decode::<Float64>(&m.data).unwrap().data);
            (topic, m.log_time, speed)
        })
        .collect()
}

/// Regression test for the t = 0 message order: `simulate` wrote the state
/// of step 0 before a command at t = 0, `replay` the commands first. Both
/// now follow the order the run room documents (initial command, state 0,
/// then the commands handed over before step 0), and `replay --out` of a
/// recording writes the messages in the original's order (not only the
/// same set).
#[test]
fn t0_message_order_is_the_same_in_simulate_and_replay() {
    let original = tmp("order-simulate.mcap");
    let o = boomsim(&[
        "simulate",
        "--set",
        "solver.elements=4",
        "--set",
        "solver.duration=0.05",
        "--command",
        "0=0.15",
        "--command",
        "0.02=0.1",
        "--out",
        s(&original),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let order = message_order(&original);
    // The documented order at t = 0, written out: the static transform,
    // the initial command (deployment.speed of config/default.toml,
    // 0.05 m/s), the seven state topics of step 0, the command of
    // `--command 0=0.15`.
    let at_zero: Vec<(&str, Option<f64>)> = order
        .iter()
        .take_while(|(_, t, _)| *t == 0)
        .map(|(topic, _, v)| (topic.as_str(), *v))
        .collect();
    assert_eq!(
        at_zero,
        [
            (topic_names::TF_STATIC, None),
            (topic_names::DEPLOY_SPEED, Some(0.05)),
            (topic_names::STATE, None),
            (topic_names::TIP_POSE, None),
            (topic_names::SHAPE, None),
            (topic_names::TF, None),
            (topic_names::CLOCK, None),
            (topic_names::JOINT_STATES, None),
            (topic_names::MARKERS, None),
            (topic_names::DEPLOY_SPEED, Some(0.15)),
        ]
    );
    let again = tmp("order-replay.mcap");
    let o = boomsim(&["replay", s(&original), "--out", s(&again)]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(message_order(&again), order);
    // And a replay of the replay: a fixed point.
    let third = tmp("order-replay-2.mcap");
    let o = boomsim(&["replay", s(&again), "--out", s(&third)]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(message_order(&third), order);
}

/// Regression test for `replay --check` never comparing `clamped_commands`:
/// a recording whose commands were rewritten to the speed limit they were
/// clamped to (so the motion is the same, bit for bit, but the re-run
/// counts no clamped command) must fail the check on exactly that field.
/// Writes `out` with the stored configuration, the speed commands of `rec`
/// passed through `speed` and its states, in file order: every other topic
/// (the hub rate commands among them) is left out.
fn rewrite_commands_and_states(rec: &Recording, out: &Path, speed: impl Fn(f64) -> f64) {
    let run = RunMetadata {
        config_toml: rec.config_toml().unwrap().to_string(),
        config_source: "rewritten".into(),
    };
    let mut w = Recorder::create(out, &RecordOptions::default(), &run).unwrap();
    for m in &rec.messages {
        let topic = rec.channels[&m.channel_id].topic.as_str();
        match topic {
            topic_names::DEPLOY_SPEED => {
                let v = boomsim::wire::decode::<Float64>(&m.data).unwrap().data;
                w.write(topic, m.log_time, &Float64 { data: speed(v) })
                    .unwrap();
            }
            topic_names::STATE => {
                let st = boomsim::wire::decode::<BoomState>(&m.data).unwrap();
                w.write(topic, m.log_time, &st).unwrap();
            }
            _ => {}
        }
    }
    w.finish().unwrap();
}

#[test]
fn replay_check_compares_clamped_commands() {
    let original = tmp("clamped-original.mcap");
    let o = boomsim(&[
        "simulate",
        "--set",
        "solver.elements=4",
        "--set",
        "solver.duration=0.05",
        "--set",
        "deployment.max_speed=0.1",
        "--command",
        "0.01=0.5",
        "--out",
        s(&original),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let rec = Recording::open(&original).unwrap();
    let states = rec.decode::<BoomState>(topic_names::STATE).unwrap();
    assert_eq!(states.last().unwrap().1.clamped_commands, 1);
    // The same file with the clamped command replaced by its clamped value.
    let edited = tmp("clamped-edited.mcap");
    rewrite_commands_and_states(&rec, &edited, |v| v.min(0.1));
    let o = boomsim(&["replay", "--check", "--tolerance", "1e-3", s(&edited)]);
    assert_eq!(o.status.code(), Some(1), "{}\n{}", stdout(&o), stderr(&o));
    assert!(
        stderr(&o).contains("field `clamped_commands`: recorded 1e0, replayed 0e0"),
        "{}",
        stderr(&o)
    );
    // Every other field is bit-identical: only that one is a mismatch.
    let out = stdout(&o);
    let differing: Vec<&str> = out
        .lines()
        .filter(|l| l.ends_with("MISMATCH") || l.ends_with("within tolerance"))
        .map(|l| l.split_whitespace().next().unwrap())
        .collect();
    assert_eq!(differing, ["clamped_commands"], "{out}");
    // The unedited original passes.
    let o = boomsim(&["replay", "--check", s(&original)]);
    assert!(o.status.success(), "{}", stderr(&o));
}

/// A turning hub's run replays bit for bit with both command streams: the
/// hub rate commands of `simulate --base-command` are recorded on
/// `/boom/base_rate` (a clamped one as requested), the replay hands them to
/// the core by the same contract as the speed commands, and a replay
/// without them (the same file with `/boom/base_rate` dropped) diverges
/// exactly where the first one took effect. The hub fields of the state
/// are compared too.
#[test]
fn a_turning_hub_run_replays_bit_for_bit_with_both_command_streams() {
    let original = tmp("hub-original.mcap");
    let o = boomsim(&[
        "simulate",
        "--config",
        "config/spin-up.toml",
        "--set",
        "base.spin_up={ rate = 2.0, time = 0.5 }",
        "--set",
        "base.max_angular_acceleration=20",
        "--set",
        "solver.duration=1.5",
        "--set",
        "solver.elements=8",
        "--base-command",
        "0.8=3.5",
        "--base-command",
        "1.1=99",
        "--command",
        "0.9=0",
        "--out",
        s(&original),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let rec = Recording::open(&original).unwrap();
    let rates: Vec<(u64, f64)> = rec
        .decode::<Float64>("/boom/base_rate")
        .unwrap()
        .into_iter()
        .map(|(t, m)| (t, m.data))
        .collect();
    assert_eq!(rates, [(800_000_000, 3.5), (1_100_000_000, 99.0)]);
    let states = rec.decode::<BoomState>(topic_names::STATE).unwrap();
    let last = &states.last().unwrap().1;
    // Clamped to base.max_rate (10 rad/s in the config) and counted.
    assert_eq!((last.commanded_hub_rate, last.clamped_commands), (10.0, 1));
    assert!(last.hub_rate > 3.5 && last.hub_angle > 1.0, "{last:?}");

    let o = boomsim(&["replay", "--check", s(&original)]);
    assert!(o.status.success(), "{}\n{}", stdout(&o), stderr(&o));
    assert!(stdout(&o).contains("bit-identical"), "{}", stdout(&o));

    // Without the rate commands the replay must diverge, at the first
    // step after 0.8 s.
    let stripped = tmp("hub-stripped.mcap");
    rewrite_commands_and_states(&rec, &stripped, |v| v);
    let o = boomsim(&["replay", "--check", s(&stripped)]);
    assert_eq!(o.status.code(), Some(1), "{}\n{}", stdout(&o), stderr(&o));
    let h = 5e-3;
    let first_diverging = (0.8 / h) as u64 + 1;
    assert!(
        stderr(&o).contains(&format!("step {first_diverging}")),
        "{}",
        stderr(&o)
    );
}
