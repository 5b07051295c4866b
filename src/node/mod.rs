//! The ROS 2 node (cargo feature `ros2`): a transport shell around the core.
//!
//! It turns `std_msgs/Float64` messages on `boom/deploy_speed` into
//! [`crate::core::Simulation::set_commanded_speed`] calls at step boundaries,
//! steps the solver in simulated time paced to a real-time factor, and turns
//! snapshots into `/clock`, `boom/tip_pose`, `boom/shape`, `boom/state` and
//! `/tf` messages stamped with simulated time. No physics lives here. With
//! `start_paused` the clock is held at its start until the first command
//! (so that `boomsim replay --publish` meets the boom in its initial state).
//!
//! * [`args`]: `--ros-args` parsing; [`settings`]: flags, `-p` and the
//!   environment resolved into [`NodeSettings`];
//! * [`driver`]: commands, watchdog, stepping, pacing (no DDS);
//! * [`crate::wire`]: snapshots to messages (shared with the recorder);
//! * [`recorder`]: the run's MCAP recording;
//! * [`dds`]: ros2-client endpoints, QoS, `/rosout`, parameter services,
//!   and the command player of `boomsim replay --publish`;
//! * [`playback`]: that player's pacing by the node's `/clock`.

pub mod args;
mod core_impl;
pub mod dds;
pub mod driver;
pub mod playback;
pub mod recorder;
pub mod settings;
mod status;

use std::time::{Duration, Instant};

use ros2_client::ParameterValue;

pub use crate::wire::TopicNames;
pub use args::{LogLevel, ParamValue, RosArgs, RosArgsError};
pub use dds::{qos_profile, CommandPlayer, DdsError, TOPIC_QOS};
pub use driver::{Advance, CommandStats, Driver, DriverSettings, Pacer, SimCore};
pub use settings::{Discovery, NodeRequest, NodeSettings, SettingsError};

use dds::{DdsSettings, RosIo};
pub use recorder::NodeRecorder;
use status::StatusLine;

use crate::run::StopFlag;
use crate::wire::StepMessages;

/// Why a node run failed.
#[derive(Debug, thiserror::Error)]
pub enum NodeError {
    #[error(transparent)]
    Settings(#[from] SettingsError),
    #[error(transparent)]
    Dds(#[from] DdsError),
    #[error(transparent)]
    Record(#[from] crate::record::RecordError),
}

/// How a run ended.
#[derive(Debug, Clone)]
pub struct RunSummary {
    pub final_time: f64,
    pub steps: u64,
    pub stats: CommandStats,
    pub dropped_samples: u64,
    pub solver_failure: Option<String>,
    pub interrupted: bool,
    /// Messages in the recording, if there was one.
    pub recorded_messages: u64,
}

/// The node's declared parameters (read-only; see [`dds`]).
fn declared_parameters(
    s: &NodeSettings,
    time_step: f64,
    extra: &[(String, ParameterValue)],
) -> Vec<(String, ParameterValue)> {
    let mut p = vec![
        (
            "config".to_owned(),
            ParameterValue::String(s.config_source.clone()),
        ),
        (
            "publish_rate".to_owned(),
            ParameterValue::Double(s.publish_rate),
        ),
        (
            "real_time_factor".to_owned(),
            ParameterValue::Double(s.real_time_factor),
        ),
        (
            "watchdog_timeout".to_owned(),
            ParameterValue::Double(s.watchdog.map_or(0.0, |d| d.as_secs_f64())),
        ),
        (
            "record".to_owned(),
            ParameterValue::String(
                s.record
                    .as_ref()
                    .map(|p| p.display().to_string())
                    .unwrap_or_default(),
            ),
        ),
        (
            "stop_time".to_owned(),
            ParameterValue::Double(s.stop_time.unwrap_or(0.0)),
        ),
        (
            "start_paused".to_owned(),
            ParameterValue::Boolean(s.start_paused),
        ),
        ("time_step".to_owned(), ParameterValue::Double(time_step)),
    ];
    p.extend(extra.iter().cloned());
    p
}

/// The messages of one publication tick, built from the driver's snapshot
/// (what the loop hands to the recorder, then to DDS; public for the
/// capacity benchmark, `benches/node_capacity.rs`).
pub fn tick_messages(d: &Driver<impl SimCore>) -> StepMessages {
    StepMessages::of(d.snapshot())
}

/// Runs the node until SIGINT/SIGTERM (`stop`, the [`StopFlag`] every
/// long-running command uses) or `settings.stop_time`.
/// `extra_parameters` are declared too (e.g. the boom's limits, read-only).
pub fn run<S: SimCore>(
    sim: S,
    settings: &NodeSettings,
    extra_parameters: &[(String, ParameterValue)],
    mut recorder: Option<NodeRecorder>,
    stop: &StopFlag,
) -> Result<RunSummary, NodeError> {
    let time_step = sim.time_step();
    let dds_settings = DdsSettings {
        namespace: settings.namespace.clone(),
        node_name: settings.node_name.clone(),
        domain_id: settings.domain_id,
        localhost_only: settings.localhost_only,
        topics: settings.topics.clone(),
        parameters: declared_parameters(settings, time_step, extra_parameters),
        log_level: settings.log_level,
    };
    let mut io = RosIo::open(&dds_settings)?;
    let record_path = settings
        .record
        .as_ref()
        .map(|p| p.display().to_string())
        .unwrap_or_default();

    let start = Instant::now();
    let mut driver = Driver::new(
        sim,
        DriverSettings {
            publish_every: settings.publish_every(time_step),
            watchdog: settings.watchdog,
        },
        start,
    );
    let mut pacer = Pacer::new(settings.real_time_factor, driver.sim().time(), start);
    let mut status = StatusLine::new(start, driver.snapshot().time);
    let mut record_error: Option<String> = None;
    let mut last_flush = start;

    io.log(
        LogLevel::Info,
        &format!(
            "boomsim node {}{} up on ROS domain {}{}: h = {} s, publishing every {} steps, \
             real-time factor {}, watchdog {}",
            settings.namespace.trim_end_matches('/'),
            format_args!("/{}", settings.node_name),
            settings.domain_id,
            if settings.localhost_only {
                " (localhost only)"
            } else {
                ""
            },
            time_step,
            settings.publish_every(time_step),
            settings.real_time_factor,
            settings
                .watchdog
                .map_or("off".to_owned(), |d| format!("{} s", d.as_secs_f64())),
        ),
    );

    let first = tick_messages(&driver);
    if let Some(r) = recorder.as_mut() {
        if let Err(e) = r.tick(&first, driver.snapshot().time) {
            record_error.get_or_insert(e.to_string());
        }
    }
    io.publish(first.clone());

    let mut commands: Vec<f64> = Vec::new();
    if settings.start_paused {
        // Clock held at its start: the commands that end the pause are
        // handed to the core at this first boundary, as any others.
        io.log(
            LogLevel::Info,
            &format!(
                "clock held at t = {} s until the first command on {}",
                driver.snapshot().time,
                settings.topics.deploy_speed
            ),
        );
        status.print(&format!(
            "clock held until the first command on {}",
            settings.topics.deploy_speed
        ));
        let mut last_publish = Instant::now();
        while commands.is_empty() && !stop.is_raised() {
            std::thread::sleep(Duration::from_millis(2));
            io.drain_commands(&mut commands);
            io.serve_cyclone_parameters();
            // Republished (not recorded again) for late subscribers.
            if last_publish.elapsed() >= Duration::from_secs(1) {
                last_publish = Instant::now();
                io.publish(first.clone());
            }
        }
        let resumed = Instant::now();
        pacer = Pacer::new(settings.real_time_factor, driver.sim().time(), resumed);
        status = StatusLine::new(resumed, driver.snapshot().time);
    }
    let mut carried_over = !commands.is_empty();
    let mut last_frozen_publish = start;
    let interrupted = loop {
        if stop.is_raised() {
            break true;
        }
        if settings
            .stop_time
            .is_some_and(|t| driver.time() >= t - 0.5 * time_step)
        {
            break false;
        }
        // Wait (in slices, to stay responsive) until the next step is due.
        let next_time = driver.time() + time_step;
        while let Some(wait) = pacer.wait_before(next_time, Instant::now()) {
            if stop.is_raised() {
                break;
            }
            std::thread::sleep(wait.min(Duration::from_millis(20)));
            io.serve_cyclone_parameters();
        }
        let now = Instant::now();

        if !std::mem::take(&mut carried_over) {
            commands.clear();
        }
        io.drain_commands(&mut commands);
        let boundary_time = driver.time();
        let trips_before = driver.stats().watchdog_trips;
        let advance = {
            let io = &io;
            let status = &mut status;
            let mut log = |level: LogLevel, msg: String| {
                io.log(level, &msg);
                status.print(&format!("[{level:?}] {msg}"));
            };
            driver.apply_commands(&commands, now, &mut log);
            // Record what was handed to the core at this boundary, in order
            // (raw values: the core clamps and counts them the same way on
            // replay), then the watchdog's zero: the replay contract of
            // `record::replay`.
            if let Some(r) = recorder.as_mut() {
                let watchdog_zero = (driver.stats().watchdog_trips > trips_before).then_some(0.0);
                for c in commands.iter().copied().chain(watchdog_zero) {
                    if let Err(e) = r.command(c, boundary_time) {
                        record_error.get_or_insert(e.to_string());
                    }
                }
            }
            driver.advance(&mut log)
        };
        let publish_now = match advance {
            Advance::Stepped { publish } => publish,
            // Frozen after a solver failure: keep the state visible, once a
            // second, without advancing /clock or /tf.
            Advance::Frozen => {
                std::thread::sleep(Duration::from_millis(20));
                if now.duration_since(last_frozen_publish) >= Duration::from_secs(1) {
                    last_frozen_publish = now;
                    io.publish_state_only(crate::wire::boom_state(driver.snapshot()));
                }
                false
            }
        };
        if publish_now {
            // Recorded first, then moved to DDS: no copy of the messages.
            let out = tick_messages(&driver);
            if let Some(r) = recorder.as_mut() {
                if let Err(e) = r.tick(&out, driver.snapshot().time) {
                    record_error.get_or_insert(e.to_string());
                }
            }
            io.publish(out);
        }
        io.serve_cyclone_parameters();
        if let Some(e) = io.take_write_error() {
            io.log(LogLevel::Warn, &format!("a sample was not published: {e}"));
        }
        if now.duration_since(last_flush) >= Duration::from_millis(500) {
            last_flush = now;
            if let Some(r) = recorder.as_mut() {
                if let Err(e) = r.flush() {
                    record_error.get_or_insert(e.to_string());
                }
            }
        }
        if let Some(e) = &record_error {
            // The recorder poisons itself after a failure; say so once and
            // stop recording, the node goes on.
            let msg = format!("recording to {record_path} stopped: {e}");
            io.log(LogLevel::Error, &msg);
            status.print(&msg);
            recorder = None;
            record_error = None;
        }
        let note = match driver.failure() {
            Some(_) => "  [SOLVER STOPPED]",
            None => "",
        };
        status.update(now, driver.snapshot(), note);
    };

    status.finish();
    let finish = recorder.take().map(NodeRecorder::finish);
    io.log(
        LogLevel::Info,
        &format!(
            "boomsim node stopping at t = {:.6} s ({})",
            driver.time(),
            if interrupted {
                "signal"
            } else {
                "stop_time reached"
            }
        ),
    );
    let dropped = io.dropped();
    io.shutdown();
    let summary = RunSummary {
        final_time: driver.time(),
        steps: driver.steps(),
        stats: driver.stats(),
        dropped_samples: dropped,
        solver_failure: driver.failure().map(str::to_owned),
        interrupted,
        recorded_messages: 0,
    };
    match finish {
        Some(Err(e)) => Err(e.into()),
        Some(Ok(n)) => Ok(RunSummary {
            recorded_messages: n,
            ..summary
        }),
        None => Ok(summary),
    }
}
