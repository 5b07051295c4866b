//! `Simulation::step` allocates nothing once warmed up.
//!
//! The time step borrows a workspace that `Simulation::new` allocates once
//! (the Newton vectors, the block-tridiagonal factorization, the scratch of
//! the consistent-mass solve used at release). A counting global allocator
//! proves it: every allocation made *on the test's own thread* is counted,
//! so the test harness's other threads cannot disturb the count, and the
//! count must be exactly zero over every step after the first, in each
//! phase of the deployment (deploying, holding, retracting, released), across
//! the release event, through a step that is cut after a Newton failure,
//! and on a turning hub (prescribed and free).
//! The count is deterministic; nothing here is timed. `write_snapshot`
//! into a reused snapshot (what the node does at every publication) is
//! held to the same rule, and so is refilling a kept set of a step's
//! messages from it (`StepMessages::fill`, what the recorder does at every
//! recorded step: no `String` cloned per node of `/boom/shape`).
//!
//! The whole output path of a published step is held to it too
//! (`a_published_step_s_output_path_allocates_nothing`): the messages
//! refilled and encoded once (`PublishedStep::fill`), written to MCAP
//! (`Recorder::write_step_encoding`) and sent to the live view
//! (`LiveServer::publish_step`, no client connected). The one part that
//! does allocate is the mcap crate's writer, whose message indexes grow
//! (doubling) within a chunk and which opens and closes chunks; the oracle
//! for the recorder is therefore mcap itself: a bare `mcap::Writer` given
//! the same records in the same order (checked: both files are the same
//! bytes), whose allocations per step the recorder's must equal. The DDS
//! writers are not in it: RustDDS allocates the payload of every write.

mod common;

#[path = "common/counting_alloc.rs"]
mod counting_alloc;

use counting_alloc::allocations;

use boomsim::core::{Phase, Simulation};
use boomsim::wire::{sim_time_nanos, PublishedStep, StepMessages, Topic, TopicNames};

/// Steps `sim` once and returns the allocations the step made and its phase
/// after the step.
fn counted_step(sim: &mut Simulation) -> (u64, Phase, bool, u32) {
    let before = allocations();
    let info = sim.step().expect("step");
    let made = allocations() - before;
    (made, sim.phase(), info.released, info.cuts)
}

#[test]
fn deploying_through_release_into_free_flight_allocates_nothing() {
    let mut sim = Simulation::new(common::config("paper-ex1-nu100", &[])).unwrap();
    sim.step().unwrap(); // warm-up: the first step may allocate (it does not today)
    let mut seen_deploying = false;
    let mut seen_release = false;
    let mut released_steps = 0;
    // 0.2 s of sim time: full length is reached at about 0.114 s.
    for step in 1..2000 {
        let (made, phase, released, _) = counted_step(&mut sim);
        assert_eq!(made, 0, "step {step} ({phase:?}) allocated {made} times");
        seen_deploying |= phase == Phase::Deploying;
        seen_release |= released;
        if phase == Phase::Released {
            released_steps += 1;
        }
    }
    assert!(seen_deploying && seen_release, "the run must cross release");
    assert!(released_steps > 100, "free flight must be exercised");
}

#[test]
fn writing_a_snapshot_into_a_reused_one_allocates_nothing() {
    let mut sim = Simulation::new(common::config("paper-ex1-nu100", &[])).unwrap();
    let mut snap = sim.snapshot(); // sized once
    for step in 0..2000 {
        sim.step().unwrap();
        let before = allocations();
        sim.write_snapshot(&mut snap);
        let made = allocations() - before;
        assert_eq!(
            made,
            0,
            "write_snapshot after step {step} ({:?}) allocated {made} times",
            sim.phase()
        );
    }
    assert_eq!(
        snap.phase,
        Phase::Released,
        "the run must reach free flight"
    );
}

#[test]
fn refilling_a_step_s_messages_allocates_nothing() {
    let mut sim = Simulation::new(common::config("paper-ex1-nu100", &[])).unwrap();
    let mut snap = sim.snapshot();
    let mut messages = StepMessages::of(&snap); // sized once
    for step in 0..2000 {
        sim.step().unwrap();
        sim.write_snapshot(&mut snap);
        let before = allocations();
        messages.fill(&snap);
        let made = allocations() - before;
        assert_eq!(
            made, 0,
            "StepMessages::fill after step {step} allocated {made} times"
        );
    }
    assert_eq!(messages, StepMessages::of(&snap));
    assert_eq!(
        snap.phase,
        Phase::Released,
        "the run must reach free flight"
    );
}

#[test]
fn holding_and_retracting_allocate_nothing() {
    let mut sim = Simulation::new(common::config(
        "paper-ex2-v40",
        &["solver.elements=8", "deployment.max_acceleration=200.0"],
    ))
    .unwrap();
    sim.step().unwrap();
    // Distinct phases in order; capacity reserved so that recording them
    // allocates nothing inside the counted steps.
    let mut phases = Vec::with_capacity(8);
    fn record(phase: Phase, phases: &mut Vec<Phase>) {
        if phases.last() != Some(&phase) && phases.len() < phases.capacity() {
            phases.push(phase);
        }
    }
    // Out to full length (0.27 m at 1 m/s: about 0.27 s) and held there.
    for step in 1..3500 {
        let (made, phase, _, _) = counted_step(&mut sim);
        assert_eq!(made, 0, "step {step} ({phase:?}) allocated {made} times");
        record(phase, &mut phases);
    }
    assert_eq!(sim.phase(), Phase::Holding);
    // Back in, down to the minimum length, where it stops again.
    sim.set_commanded_speed(-1.0).unwrap();
    for step in 0..3500 {
        let (made, phase, _, _) = counted_step(&mut sim);
        assert_eq!(
            made, 0,
            "retraction step {step} ({phase:?}) allocated {made} times"
        );
        record(phase, &mut phases);
    }
    assert_eq!(
        phases,
        [
            Phase::Deploying,
            Phase::Holding,
            Phase::Retracting,
            Phase::Holding
        ]
    );
}

#[test]
fn a_step_cut_after_newton_failure_allocates_nothing() {
    // The configuration of `tests/step_control.rs` whose steps are cut.
    let mut sim = Simulation::new(common::config(
        "paper-ex1-nu20",
        &["solver.time_step=4e-3", "solver.max_newton_iterations=3"],
    ))
    .unwrap();
    sim.step().unwrap();
    let mut cuts = 0;
    for step in 1..80 {
        let (made, phase, _, c) = counted_step(&mut sim);
        assert_eq!(made, 0, "step {step} ({phase:?}) allocated {made} times");
        cuts += c;
    }
    assert!(cuts > 0, "the test no longer exercises cutting");
}

/// A turning hub allocates nothing either: the spin-up manoeuvre
/// (prescribed), and a free hub spun down by a deploying boom, whose step
/// solves the beam several times for the hub's balance, without and with
/// a tip body, and with the high-frequency dissipation's projection about
/// the hub axis (`core::dynamics`, (P6)).
#[test]
fn turning_and_free_hubs_allocate_nothing() {
    let chi = ["solver.high_frequency_dissipation=0.5"];
    for (name, sets, steps) in [
        ("spin-up", &[][..], 400),
        ("spinning-deploy", &[][..], 400),
        ("tip-magnetometer", &[][..], 400),
        ("spinning-deploy", &chi[..], 400),
        ("tip-magnetometer", &chi[..], 400),
    ] {
        let mut sim = Simulation::new(common::config(name, sets)).unwrap();
        sim.step().unwrap();
        for step in 1..steps {
            let (made, phase, _, _) = counted_step(&mut sim);
            assert_eq!(
                made, 0,
                "{name}: step {step} ({phase:?}) allocated {made} times"
            );
        }
        assert!(sim.hub_rate() != 0.0, "{name}: the hub must turn");
    }
}

/// A bare mcap writer given what `Recorder::new` and `add_topics` write
/// (header, run metadata, a schema per type and a channel per row of the
/// topic table registered up front, in table order), for the oracle of the
/// recorder.
fn bare_mcap(chunk_size: u64) -> (mcap::Writer<std::io::Cursor<Vec<u8>>>, Vec<u16>) {
    use boomsim::record::{run_keys, solver_version, RecordEvery, RUN_METADATA};
    let mut w = mcap::WriteOptions::new()
        .profile("ros2")
        .library(format!("{} (mcap-rs)", solver_version()))
        .compression(Some(mcap::Compression::Zstd))
        .compression_threads(0)
        .chunk_size(Some(chunk_size))
        .create(std::io::Cursor::new(Vec::new()))
        .unwrap();
    let metadata = [
        (run_keys::CONFIG_TOML, String::new()),
        (run_keys::CONFIG_SOURCE, String::new()),
        (run_keys::SOLVER_VERSION, solver_version()),
        (run_keys::RECORD_EVERY, RecordEvery::default().to_string()),
    ]
    .into_iter()
    .map(|(k, v)| (k.to_string(), v))
    .collect();
    w.write_metadata(&mcap::records::Metadata {
        name: RUN_METADATA.to_string(),
        metadata,
    })
    .unwrap();
    let mut schemas = std::collections::HashMap::new();
    let mut channels = Vec::new();
    for spec in Topic::registered_up_front().map(Topic::spec) {
        let schema = *schemas.entry(spec.type_name).or_insert_with(|| {
            let text = boomsim::wire::schema::ros2msg_schema(spec.type_name).unwrap();
            w.add_schema(spec.type_name, "ros2msg", text.as_bytes())
                .unwrap()
        });
        let metadata = [
            (
                "offered_qos_profiles".to_string(),
                spec.qos.offered_qos_profiles_yaml(),
            ),
            (
                "topic_type_hash".to_string(),
                boomsim::wire::schema::rihs01_type_hash(spec.type_name).unwrap(),
            ),
        ]
        .into_iter()
        .collect();
        channels.push(w.add_channel(schema, spec.name, "cdr", &metadata).unwrap());
    }
    (w, channels)
}

#[test]
fn a_published_step_s_output_path_allocates_nothing() {
    use boomsim::live::{LiveOptions, LiveServer};
    use boomsim::record::{RecordOptions, Recorder, RunMetadata};
    // Small chunks: the run closes and opens many.
    let chunk_size = 64 * 1024;
    let mut sim = Simulation::new(common::config("paper-ex1-nu100", &[])).unwrap();
    let mut snap = sim.snapshot();
    let mut out = PublishedStep::default();
    out.fill(&snap); // sized once
    let options = RecordOptions {
        chunk_size,
        ..RecordOptions::default()
    };
    let mut rec = Recorder::new(
        std::io::Cursor::new(Vec::new()),
        "in memory".into(),
        &options,
        &RunMetadata::default(),
    )
    .unwrap();
    rec.add_topics(&TopicNames::default()).unwrap();
    let (mut bare, channels) = bare_mcap(chunk_size);
    let mut live = LiveServer::start(&LiveOptions {
        addr: "127.0.0.1:0".parse().unwrap(),
        names: TopicNames::default(),
        accept_commands: false,
        parameters: Vec::new(),
        server_name: "allocation test".into(),
    })
    .unwrap();
    let (mut mcap_allocations, mut steps_with_mcap_allocations) = (0, 0);
    for step in 0..1500u32 {
        sim.step().unwrap();
        sim.write_snapshot(&mut snap);
        let log_time = sim_time_nanos(snap.time);

        let before = allocations();
        out.fill(&snap);
        let encoding = allocations() - before;

        let before = allocations();
        rec.write_step_encoding(log_time, &out.encoding).unwrap();
        let recorder = allocations() - before;

        let before = allocations();
        live.publish_step(log_time, &out.encoding);
        let live_view = allocations() - before;

        // Each channel's message sequence counts from 1.
        let sequence = step + 1;
        let before = allocations();
        for (topic, bytes) in out.encoding.iter() {
            let header = mcap::records::MessageHeader {
                channel_id: channels[topic.index()],
                sequence,
                log_time,
                publish_time: log_time,
            };
            bare.write_to_known_channel(&header, bytes).unwrap();
        }
        let mcap_alone = allocations() - before;

        assert_eq!(
            (encoding, live_view),
            (0, 0),
            "after step {step}: allocations in fill + encode, live view"
        );
        assert_eq!(
            recorder, mcap_alone,
            "after step {step}: the recorder allocated {recorder} times, mcap alone {mcap_alone}"
        );
        mcap_allocations += mcap_alone;
        steps_with_mcap_allocations += u64::from(mcap_alone > 0);
    }
    live.stop(std::time::Duration::from_secs(1));
    let (_, recorded) = rec.finish_into_inner().unwrap();
    bare.finish().unwrap();
    let bare = bare.into_inner().into_inner();
    assert!(
        recorded.get_ref() == &bare,
        "the recorder and the bare writer wrote different files ({} and {} bytes)",
        recorded.get_ref().len(),
        bare.len()
    );
    // mcap's own share (index growth, chunk turnover), for the log.
    eprintln!(
        "mcap alone allocated {mcap_allocations} times, in {steps_with_mcap_allocations} of 1500 steps"
    );
}
