//! Recording and reading back give back exactly what was written.
//!
//! Oracle: the messages themselves. Every message put into a recording
//! (through the general `write` API and the run's recorder) is
//! kept on the side; reading the file back must give the same topics,
//! types, log times and, after CDR decoding, messages equal to the kept
//! ones. Equality is exact: CDR stores f64 bit for bit. Damaged files must
//! give back exactly the messages of their complete chunks.

use std::io::{Cursor, Seek, Write};
use std::path::Path;

use boomsim::core::{
    ElementForces, Energies, EnergyBalance, GuideReaction, NodePose, Phase, Snapshot, TipState,
};
use boomsim::record::{
    run_keys, topic_names, ReadError, RecordError, RecordEvery, RecordOptions, Recorder, Recording,
    RunMetadata, RUN_METADATA,
};
use boomsim::run::{Command, CrashSafeRecorder, Tick};
use boomsim::wire::{
    self, BoomState, Clock, Float64, NavPath, PoseStamped, PublishedStep, TFMessage,
};

/// Records `s` with the run's recorder if its rate asks for it (`last`:
/// the run's last state), its messages encoded once as a run encodes
/// them; whether it did.
fn record_state<W: Write + Seek>(
    rec: &mut CrashSafeRecorder<W>,
    out: &mut PublishedStep,
    s: &Snapshot,
    last: bool,
) -> bool {
    let tick = if last { Tick::Last } else { Tick::Sampled };
    if !rec.wants(s, tick) {
        return false;
    }
    out.fill(s);
    rec.tick(s, tick, &out.encoding).unwrap()
}

/// A made-up but varied state: a curling beam of `n` elements at step k.
fn snapshot(step: u64, n: usize) -> Snapshot {
    let time = step as f64 * 0.01;
    let nodes: Vec<NodePose> = (0..=n)
        .map(|i| {
            let s = i as f64 / n as f64;
            NodePose {
                x: s * (1.0 + time),
                y: -0.1 * s * s * (1.0 + (step as f64).sin()),
                theta: -0.2 * s * time.cos(),
            }
        })
        .collect();
    let tip = nodes[n];
    Snapshot {
        time,
        step,
        deployed_length: 1.0 + time,
        applied_speed: 0.1,
        commanded_speed: if step < 50 { 0.1 } else { 0.05 },
        phase: if step < 80 {
            Phase::Deploying
        } else {
            Phase::Released
        },
        momenta: vec![Default::default(); n + 1],
        elements: (0..n)
            .map(|e| ElementForces {
                axial_force: e as f64 + time,
                shear_force: -(e as f64) * 0.5,
                bending_moment: 1e-3 * (e as f64 + step as f64),
            })
            .collect(),
        tip: TipState {
            x: tip.x,
            y: tip.y,
            theta: tip.theta,
            vx: 0.1,
            vy: -0.01,
            omega: 0.02,
        },
        energy: Energies {
            kinetic: 1.0 / (1.0 + time),
            strain: time,
            gravitational: -time * 0.5,
        },
        newton_iterations: 3 + (step % 4) as u32,
        newton_residual: 1e-11 * (1.0 + step as f64),
        rejected_commands: step / 30,
        clamped_commands: step / 40,
        // Distinct, non-zero and step-dependent: a field written to the
        // wrong slot, or dropped, changes what is read back.
        energy_balance: EnergyBalance {
            change: 1e-3 * (1.0 + time),
            gravity_work: -2e-3 * (1.0 + time),
            grid_kinetic: 3e-3 + time,
            grid_strain: -4e-3 - time,
            grid_gravity: 5e-3 * (2.0 + time),
            dissipation: 6e-4 * (1.0 + step as f64),
            residual: -7e-13 * (1.0 + step as f64),
            hub_work: 8e-3 * (1.0 + time),
            numerical_dissipation: 9e-4 * (1.0 + time),
        },
        reaction: GuideReaction {
            axial_force: 8.0 + time,
            transverse_force: -9.0 * (1.0 + time),
            moment: 0.1 * (1.0 + (step as f64).cos()) + 0.01,
        },
        hub: boomsim::core::HubSnapshot {
            turning: true,
            radius: 0.2,
            angle: 0.3 * time,
            rate: 0.3 + 0.01 * step as f64,
            commanded_rate: if step < 60 { 0.3 } else { 0.5 },
        },
        nodes,
        out_of_plane: None,
    }
}

fn run_meta() -> RunMetadata {
    RunMetadata {
        config_toml: "[deployment]\nmax_length = 10.0 # m\n\n[solver]\nelements = 8\n".into(),
        config_source: "test (built in)".into(),
    }
}

/// What a recording of snapshots `0..steps` must contain, per topic.
#[derive(Default)]
struct Expected {
    states: Vec<(u64, BoomState)>,
    tips: Vec<(u64, PoseStamped)>,
    shapes: Vec<(u64, NavPath)>,
    tfs: Vec<(u64, TFMessage)>,
    clocks: Vec<(u64, Clock)>,
    speeds: Vec<(u64, Float64)>,
}

impl Expected {
    fn add(&mut self, s: &Snapshot) {
        let t = wire::sim_time_nanos(s.time);
        self.states.push((t, wire::boom_state(s)));
        self.tips.push((t, wire::tip_pose(s)));
        self.shapes.push((t, wire::shape_path(s)));
        self.tfs.push((t, wire::tip_transform(s)));
        self.clocks.push((t, wire::clock(s)));
    }

    fn check(&self, rec: &Recording) {
        assert_eq!(
            rec.decode::<BoomState>(topic_names::STATE).unwrap(),
            self.states
        );
        assert_eq!(
            rec.decode::<PoseStamped>(topic_names::TIP_POSE).unwrap(),
            self.tips
        );
        assert_eq!(
            rec.decode::<NavPath>(topic_names::SHAPE).unwrap(),
            self.shapes
        );
        assert_eq!(rec.decode::<TFMessage>(topic_names::TF).unwrap(), self.tfs);
        assert_eq!(
            rec.decode::<Clock>(topic_names::CLOCK).unwrap(),
            self.clocks
        );
        assert_eq!(
            rec.decode::<Float64>(topic_names::DEPLOY_SPEED).unwrap(),
            self.speeds
        );
    }
}

fn record(steps: u64, every: RecordEvery, chunk_size: u64) -> (Vec<u8>, Expected) {
    let mut out = PublishedStep::default();
    let mut rec = CrashSafeRecorder::new(
        Cursor::new(Vec::new()),
        "memory".into(),
        &RecordOptions { every, chunk_size },
        &run_meta(),
    )
    .unwrap();
    let mut expected = Expected::default();
    let mut last_speed = None;
    for k in 0..steps {
        let s = snapshot(k, 6);
        if last_speed != Some(s.commanded_speed) {
            rec.command(s.time, Command::Speed(s.commanded_speed))
                .unwrap();
            expected.speeds.push((
                wire::sim_time_nanos(s.time),
                Float64 {
                    data: s.commanded_speed,
                },
            ));
            last_speed = Some(s.commanded_speed);
        }
        if record_state(&mut rec, &mut out, &s, false) {
            expected.add(&s);
        }
    }
    let last = snapshot(steps - 1, 6);
    if record_state(&mut rec, &mut out, &last, true) {
        expected.add(&last);
    }
    let (summary, cursor) = rec.finish_into_inner().unwrap();
    assert_eq!(summary.states_recorded as usize, expected.states.len());
    (cursor.into_inner(), expected)
}

#[test]
fn every_message_written_reads_back_equal() {
    let (bytes, expected) = record(100, RecordEvery::Steps(1), 4096);
    let rec = Recording::read_from(&bytes[..], Path::new("memory.mcap")).unwrap();
    assert_eq!(rec.damage, None);
    assert_eq!(rec.profile, "ros2");
    assert_eq!(expected.states.len(), 100);
    expected.check(&rec);
    // 7 state topics x 100 + 2 speed commands.
    assert_eq!(rec.messages.len(), 702);
    assert_eq!(rec.config_toml().unwrap(), run_meta().config_toml);
    assert_eq!(
        rec.run_value(run_keys::CONFIG_SOURCE).unwrap(),
        "test (built in)"
    );
    assert!(rec
        .run_value(run_keys::SOLVER_VERSION)
        .unwrap()
        .starts_with("boomsim "));
    assert_eq!(
        rec.metadata
            .iter()
            .filter(|(n, _)| n == RUN_METADATA)
            .count(),
        1
    );
}

/// The energy balance, the guide reaction and the hub read back from the file
/// equal the snapshot's own values, field by field (the oracle is the
/// snapshot, not the conversion that wrote the message).
#[test]
fn energy_balance_and_guide_reaction_read_back_as_the_snapshot_had_them() {
    let (bytes, _) = record(60, RecordEvery::Steps(1), 4096);
    let rec = Recording::read_from(&bytes[..], Path::new("memory.mcap")).unwrap();
    let states = rec.decode::<BoomState>(topic_names::STATE).unwrap();
    assert_eq!(states.len(), 60);
    for (_, m) in &states {
        let s = snapshot(m.step, 6);
        let (b, r) = (s.energy_balance, s.reaction);
        assert_eq!(
            [
                m.energy_change,
                m.gravity_work,
                m.grid_kinetic_work,
                m.grid_strain_work,
                m.grid_gravity_work,
                m.dissipated_energy,
                m.energy_residual,
                m.reaction_axial_force,
                m.reaction_transverse_force,
                m.reaction_moment,
                m.hub_work,
                m.hub_angle,
                m.hub_rate,
                m.commanded_hub_rate,
            ],
            [
                b.change,
                b.gravity_work,
                b.grid_kinetic,
                b.grid_strain,
                b.grid_gravity,
                b.dissipation,
                b.residual,
                r.axial_force,
                r.transverse_force,
                r.moment,
                b.hub_work,
                s.hub.angle,
                s.hub.rate,
                s.hub.commanded_rate,
            ],
            "step {}",
            m.step
        );
        // Values, not the defaults, went through.
        assert!(m.energy_residual != 0.0 && m.reaction_moment != 0.0);
    }
}

#[test]
fn channels_are_in_rosbag2_form() {
    let (bytes, _) = record(3, RecordEvery::Steps(1), 4096);
    let rec = Recording::read_from(&bytes[..], Path::new("memory.mcap")).unwrap();
    let want = [
        (topic_names::DEPLOY_SPEED, "std_msgs/msg/Float64"),
        (topic_names::STATE, "boomsim_msgs/msg/BoomState"),
        (topic_names::TIP_POSE, "geometry_msgs/msg/PoseStamped"),
        (topic_names::SHAPE, "nav_msgs/msg/Path"),
        (topic_names::TF, "tf2_msgs/msg/TFMessage"),
        (topic_names::CLOCK, "rosgraph_msgs/msg/Clock"),
        (topic_names::JOINT_STATES, "sensor_msgs/msg/JointState"),
        (topic_names::MARKERS, "visualization_msgs/msg/MarkerArray"),
    ];
    assert_eq!(rec.channels.len(), want.len());
    for (topic, ty) in want {
        let ch = rec.channel(topic).unwrap();
        assert_eq!(ch.schema_name, ty, "{topic}");
        assert_eq!(ch.schema_encoding, "ros2msg");
        assert_eq!(ch.message_encoding, "cdr");
        assert_eq!(
            String::from_utf8(ch.schema_data.clone()).unwrap(),
            wire::schema::ros2msg_schema(ty).unwrap()
        );
        assert!(ch.metadata["offered_qos_profiles"].starts_with("- history: keep_last\n"));
    }
}

#[test]
fn record_every_k_steps_keeps_steps_divisible_by_k_and_the_last() {
    let (bytes, expected) = record(23, RecordEvery::Steps(5), 1 << 20);
    let rec = Recording::read_from(&bytes[..], Path::new("m")).unwrap();
    let steps: Vec<u64> = rec
        .decode::<BoomState>(topic_names::STATE)
        .unwrap()
        .iter()
        .map(|(_, s)| s.step)
        .collect();
    assert_eq!(steps, [0, 5, 10, 15, 20, 22]);
    expected.check(&rec);
}

#[test]
fn record_interval_in_sim_time_keeps_one_state_per_interval() {
    // h = 0.01 s, interval 0.05 s: steps 0, 5, 10, ... despite round-off
    // in k * 0.01.
    let (bytes, _) = record(31, RecordEvery::SimSeconds(0.05), 1 << 20);
    let rec = Recording::read_from(&bytes[..], Path::new("m")).unwrap();
    let steps: Vec<u64> = rec
        .decode::<BoomState>(topic_names::STATE)
        .unwrap()
        .iter()
        .map(|(_, s)| s.step)
        .collect();
    assert_eq!(steps, [0, 5, 10, 15, 20, 25, 30]);
}

/// Cut the file anywhere after the last flush: exactly the messages written
/// before the flush come back, with a warning.
#[test]
fn truncated_file_yields_the_messages_of_its_complete_chunks() {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR"));
    let path = dir.join("truncated-source.mcap");
    let mut out = PublishedStep::default();
    let mut rec = CrashSafeRecorder::create(
        &path,
        &RecordOptions {
            every: RecordEvery::Steps(1),
            chunk_size: 1 << 20,
        },
        &run_meta(),
    )
    .unwrap();
    let mut expected = Expected::default();
    for k in 0..40 {
        let s = snapshot(k, 6);
        assert!(record_state(&mut rec, &mut out, &s, false));
        expected.add(&s);
    }
    rec.flush().unwrap();
    let flushed = std::fs::read(&path).unwrap();
    // About 0.5 MB more (with the markers and joint states of each step),
    // below the 1 MiB chunk size: the open chunk gets compressed blocks on
    // disk but is never closed.
    for k in 40..240 {
        assert!(record_state(&mut rec, &mut out, &snapshot(k, 6), false));
    }
    // The state of the file on disk when the process is killed here.
    let at_kill = std::fs::read(&path).unwrap();
    // Leak the recorder: no summary, no footer, as under SIGKILL.
    std::mem::forget(rec);
    assert!(
        at_kill.len() > flushed.len() + 4096,
        "the open chunk must have reached the file: {} vs {}",
        at_kill.len(),
        flushed.len()
    );

    for cut in [
        flushed.len(),
        flushed.len() + 7,
        (flushed.len() + at_kill.len()) / 2,
        at_kill.len(),
    ] {
        let cut = cut.min(at_kill.len());
        let rec = Recording::read_from(&at_kill[..cut], &path).unwrap();
        let damage = rec.damage.clone().expect("a warning about the truncation");
        assert!(damage.contains("truncated"), "{damage}");
        assert_eq!(rec.config_toml().unwrap(), run_meta().config_toml);
        let states = rec.decode::<BoomState>(topic_names::STATE).unwrap();
        assert_eq!(states, expected.states, "cut at {cut} of {}", at_kill.len());
        assert_eq!(
            rec.decode::<Clock>(topic_names::CLOCK).unwrap(),
            expected.clocks
        );
    }
}

#[test]
fn a_file_that_is_not_mcap_is_refused_naming_it() {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR"));
    let path = dir.join("not-an-mcap.mcap");
    std::fs::write(&path, "[solver]\nelements = 3\n").unwrap();
    let e = Recording::open(&path).unwrap_err();
    assert!(matches!(e, ReadError::NotMcap { .. }), "{e:?}");
    let msg = e.to_string();
    assert!(
        msg.contains("not-an-mcap.mcap") && msg.contains("not an MCAP file"),
        "{msg}"
    );

    std::fs::write(&path, "").unwrap();
    let msg = Recording::open(&path).unwrap_err().to_string();
    assert!(msg.contains("empty"), "{msg}");

    let missing = dir.join("does-not-exist.mcap");
    let msg = Recording::open(&missing).unwrap_err().to_string();
    assert!(msg.contains("does-not-exist.mcap"), "{msg}");
}

#[test]
fn a_missing_topic_is_named_with_the_topics_present() {
    let mut rec = Recorder::new(
        Cursor::new(Vec::new()),
        "memory".into(),
        &RecordOptions::default(),
        &run_meta(),
    )
    .unwrap();
    rec.write("/other", 5, &Float64 { data: 1.0 }).unwrap();
    let (_, cursor) = rec.finish_into_inner().unwrap();
    let bytes = cursor.into_inner();
    let rec = Recording::read_from(&bytes[..], Path::new("some.mcap")).unwrap();
    let e = rec
        .decode::<BoomState>(topic_names::STATE)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("some.mcap")
            && e.contains("/boom/state")
            && e.contains("boomsim_msgs/msg/BoomState")
            && e.contains("/other"),
        "{e}"
    );
    let e = rec.decode::<BoomState>("/other").unwrap_err().to_string();
    assert!(e.contains("std_msgs/msg/Float64"), "{e}");
}

#[test]
fn a_topic_keeps_its_type() {
    let mut rec = Recorder::new(
        Cursor::new(Vec::new()),
        "memory".into(),
        &RecordOptions::default(),
        &run_meta(),
    )
    .unwrap();
    rec.write("/x", 0, &Float64 { data: 1.0 }).unwrap();
    let e = rec.write("/x", 0, &Clock::default()).unwrap_err();
    assert!(matches!(e, RecordError::TopicType { .. }), "{e:?}");
    assert!(e.to_string().contains("std_msgs/msg/Float64"));
}

#[test]
fn an_unwritable_output_path_fails_at_create() {
    let path = Path::new("/nonexistent-dir-for-boomsim/run.mcap");
    let e = Recorder::create(path, &RecordOptions::default(), &run_meta())
        .err()
        .expect("create must fail");
    let msg = e.to_string();
    assert!(
        msg.contains("/nonexistent-dir-for-boomsim/run.mcap"),
        "{msg}"
    );
}

#[test]
fn zero_rates_are_refused() {
    for every in [
        RecordEvery::Steps(0),
        RecordEvery::SimSeconds(0.0),
        RecordEvery::SimSeconds(f64::NAN),
    ] {
        let r = Recorder::new(
            Cursor::new(Vec::new()),
            "m".into(),
            &RecordOptions {
                every,
                chunk_size: 1,
            },
            &run_meta(),
        );
        assert!(matches!(r, Err(RecordError::BadOption { .. })), "{every:?}");
    }
}

#[test]
fn reading_selected_topics_keeps_their_messages_and_counts_all() {
    let (bytes, expected) = record(30, RecordEvery::Steps(1), 4096);
    let path = Path::new(env!("CARGO_TARGET_TMPDIR")).join("selected-topics.mcap");
    std::fs::write(&path, &bytes).unwrap();
    let all = Recording::open(&path).unwrap();
    let some = Recording::open_topics(&path, &[topic_names::STATE]).unwrap();
    assert_eq!(
        some.decode::<BoomState>(topic_names::STATE).unwrap(),
        expected.states
    );
    assert!(some.decode::<Clock>(topic_names::CLOCK).unwrap().is_empty());
    assert_eq!(some.messages.len(), 30);
    assert_eq!(some.topic_stats(), all.topic_stats());
    assert_eq!(some.message_count(), all.messages.len() as u64);
    assert_eq!(some.time_span(), all.time_span());
    assert_eq!(some.time_span(), Some((0, wire::sim_time_nanos(0.29))));
}
