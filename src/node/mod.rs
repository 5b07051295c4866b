//! The ROS 2 node (cargo feature `ros2`): a transport shell around the core.
//!
//! It turns `std_msgs/Float64` messages on `boom/deploy_speed` into
//! [`crate::core::Simulation::set_commanded_speed`] calls at step boundaries,
//! steps the solver in simulated time paced to a real-time factor, and turns
//! snapshots into `/clock`, `boom/tip_pose`, `boom/shape`, `boom/state`,
//! `/tf`, `joint_states` and `boom/markers` messages stamped with simulated
//! time, after `/tf_static` once at the start. No physics lives here. With
//! `start_paused` the clock is held at its start until the first command
//! (so that `boomsim replay --publish` meets the boom in its initial state).
//!
//! * [`args`]: `--ros-args` parsing; [`settings`]: flags, `-p` and the
//!   environment resolved into [`NodeSettings`];
//! * [`driver`]: commands, watchdog, stepping, pacing (no DDS);
//! * [`crate::wire`]: snapshots to messages (shared with the recorder);
//! * [`recorder`]: the run's MCAP recording;
//! * [`dds`]: ros2-client endpoints, QoS, `/rosout`, parameter services;
//! * [`player`]: the DDS side of `boomsim publish` (alias `replay
//!   --publish`), [`playback`]: its pacing by the node's `/clock`.
//! * [`services`]: `~/reset` and `~/set_paused` in both request layouts,
//!   acted on at step boundaries by the loop;
//! * [`deploy_to`]: the `~/deploy_to` action (a length goal of the core),
//!   its rules, its goal book and its servers in both layouts.
//!
//! With `--live` the node also serves its run to Foxglove
//! ([`crate::live`]): each published tick goes to the live server after
//! the recorder (the same bytes, [`PublishedStep`]), each command handed to the
//! core at a boundary too, and the speed and hub rate commands a GUI sends
//! join the DDS commands of the same boundary (after them) on the one
//! path through the [`Driver`]: refused, clamped, counted and recorded as
//! DDS commands are.

pub mod args;
mod core_impl;
pub mod dds;
pub mod deploy_to;
pub mod diagnostics;
pub mod driver;
pub mod param_table;
pub mod params;
pub mod params_file;
pub mod playback;
pub mod player;
pub mod recorder;
pub mod services;
pub mod settings;
mod status;

use std::time::{Duration, Instant};

use ros2_client::ParameterValue;

pub use crate::wire::TopicNames;
pub use args::{LogLevel, ParamValue, RosArgs, RosArgsError};
pub use dds::{qos_profile, DdsError, TOPIC_QOS};
pub use driver::{Advance, CommandStats, Driver, DriverSettings, Pacer, Solver};
pub use settings::{Discovery, NodeRequest, NodeSettings, SettingsError};

use dds::{DdsSettings, RosIo};
use deploy_to::ActionRequest;
pub use recorder::NodeRecorder;
use ros2_client::action::{GoalId, GoalStatusEnum};
use ros2_client::builtin_interfaces::Time as RosTime;
use status::StatusLine;

use crate::live::{LiveCommand, LiveServer};
use crate::run::{CommandTarget, StopFlag};
use crate::wire::{sim_time_nanos, PublishedStep};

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
    pub solver_failure: Option<crate::core::SolverError>,
    pub interrupted: bool,
    /// Messages in the recording, if there was one.
    pub recorded_messages: u64,
    /// Why the recording stopped before the end (a full disk, say), with
    /// the simulated time it stopped at; the node went on publishing.
    pub recording_failure: Option<String>,
}

/// Runs the node until SIGINT/SIGTERM (`stop`, the [`StopFlag`] every
/// long-running command uses) or `settings.stop_time`.
/// `extra_parameters` are declared too (e.g. the boom's limits, read-only).
pub fn run<S: Solver>(
    sim: S,
    settings: &NodeSettings,
    extra_parameters: &[(String, ParameterValue)],
    recorder: Option<NodeRecorder>,
    stop: &StopFlag,
) -> Result<RunSummary, NodeError> {
    run_with_live(sim, settings, extra_parameters, recorder, None, stop)
}

/// As [`run`], serving the run to Foxglove on `live` as well (see the
/// module docs); the server is stopped at the end.
pub fn run_with_live<S: Solver>(
    sim: S,
    settings: &NodeSettings,
    extra_parameters: &[(String, ParameterValue)],
    recorder: Option<NodeRecorder>,
    live: Option<LiveServer>,
    stop: &StopFlag,
) -> Result<RunSummary, NodeError> {
    let time_step = sim.time_step();
    let io = RosIo::open(&DdsSettings {
        namespace: settings.namespace.clone(),
        node_name: settings.node_name.clone(),
        domain_id: settings.domain_id,
        localhost_only: settings.localhost_only,
        topics: settings.topics.clone(),
        parameters: params::declared(settings, time_step, extra_parameters),
        log_level: settings.log_level,
    })?;
    let mut node = NodeLoop::new(sim, settings, io, recorder);
    node.live = live;
    node.announce();
    node.publish_first();
    if settings.start_paused {
        node.hold_until_first_command(stop);
    }
    let interrupted = loop {
        if stop.is_raised() {
            break true;
        }
        if settings
            .stop_time
            .is_some_and(|t| node.driver.time() >= t - 0.5 * time_step)
        {
            break false;
        }
        if node.paused {
            node.hold_while_paused(stop);
            continue;
        }
        node.wait_for_next_step(stop);
        let now = Instant::now();
        let publish = node.step_boundary(now);
        if publish {
            node.publish_tick();
        }
        node.housekeeping(now);
    };
    node.finish(interrupted)
}

/// The node's main loop, one method per part of a period: the start
/// (announce, the first publication, the held clock of `start_paused`),
/// then per step the pacing wait, the step boundary (commands to the core,
/// recorded, one step), the publication tick, and housekeeping (parameter
/// services, flushing, status, a failed recording).
struct NodeLoop<'a, S: Solver> {
    settings: &'a NodeSettings,
    io: RosIo,
    driver: Driver<S>,
    pacer: Pacer,
    status: StatusLine,
    recorder: Option<NodeRecorder>,
    /// The first failure of the recording (it is then dropped).
    record_error: Option<crate::record::RecordError>,
    record_path: String,
    /// Set when the recording failed (said at once and in the summary).
    recording_failure: Option<String>,
    last_flush: Instant,
    last_frozen_publish: Instant,
    /// Commands received and not yet handed to the core.
    commands: Vec<f64>,
    /// Hub rate commands received and not yet handed to the core.
    hub_rates: Vec<f64>,
    /// The live view, if any, and the commands taken from it.
    live: Option<LiveServer>,
    live_commands: Vec<LiveCommand>,
    /// Held by `~/set_paused` (no steps until it is released).
    paused: bool,
    /// The pacing target in force (`real_time_factor`, settable).
    real_time_factor: f64,
    /// The real-time factor of `/diagnostics`, measured once a second.
    rate_meter: diagnostics::RateMeter,
    /// `~/deploy_to` goals, and result requests waiting for their goal.
    goals: deploy_to::GoalBook,
    pending_results: Vec<(GoalId, deploy_to::ActionReplyTo)>,
    /// The last goal accepted, as it was sent.
    running_goal: Option<crate::wire::LengthGoal>,
    /// The goal a cancel is braking, until its brake is handed over (then
    /// recorded beside it).
    cancelled_goal: Option<crate::wire::LengthGoal>,
    /// The messages of the last tick and their encoding, refilled in place
    /// (the bytes recorded, served live and published).
    out: PublishedStep,
}

impl<'a, S: Solver> NodeLoop<'a, S> {
    fn new(sim: S, settings: &'a NodeSettings, io: RosIo, recorder: Option<NodeRecorder>) -> Self {
        let time_step = sim.time_step();
        let start = Instant::now();
        let driver = Driver::new(
            sim,
            DriverSettings {
                publish_every: settings.publish_every(time_step),
                watchdog: settings.watchdog,
            },
            start,
        );
        NodeLoop {
            settings,
            io,
            pacer: Pacer::new(settings.real_time_factor, driver.sim().time(), start),
            status: StatusLine::new(start, driver.snapshot().time),
            driver,
            recorder,
            record_error: None,
            recording_failure: None,
            record_path: settings
                .record
                .as_ref()
                .map(|p| p.display().to_string())
                .unwrap_or_default(),
            last_flush: start,
            last_frozen_publish: start,
            commands: Vec::new(),
            hub_rates: Vec::new(),
            live: None,
            live_commands: Vec::new(),
            paused: false,
            real_time_factor: settings.real_time_factor,
            rate_meter: diagnostics::RateMeter::new(start, 0.0),
            goals: deploy_to::GoalBook::default(),
            pending_results: Vec::new(),
            running_goal: None,
            cancelled_goal: None,
            out: PublishedStep::with_style(settings.marker_style),
        }
    }

    /// Acts on the `~/deploy_to` requests that are due (the rules of
    /// [`deploy_to`]) and answers them.
    fn serve_deploy_to(&mut self, now: Instant) {
        let due = match self.io.deploy_to() {
            Some(server) => {
                server.poll(now);
                server.due(now)
            }
            None => return,
        };
        for (request, to) in due {
            match request {
                ActionRequest::Goal(id, goal) => self.take_goal(id, goal, to),
                ActionRequest::Cancel(info) => {
                    let (code, canceling) = self.goals.cancel(&info);
                    if !canceling.is_empty() {
                        self.driver.request_stop();
                        self.cancelled_goal = self.running_goal;
                        for g in &canceling {
                            self.io.log(
                                LogLevel::Info,
                                &format!(
                                    "deploy_to goal {}: cancel requested at t = {:.6} s; braking \
                                     to a stop at deployment.max_acceleration",
                                    deploy_to::id_text(&g.goal_id),
                                    self.driver.time()
                                ),
                            );
                        }
                        self.publish_goal_status();
                    }
                    if let Some(s) = self.io.deploy_to() {
                        s.answer_cancel(to, code, canceling);
                    }
                }
                ActionRequest::Result(id) => match self.goals.result(&id) {
                    deploy_to::ResultLookup::Done(status, result) => {
                        if let Some(s) = self.io.deploy_to() {
                            s.answer_result(to, status, result);
                        }
                    }
                    deploy_to::ResultLookup::Pending => self.pending_results.push((id, to)),
                    deploy_to::ResultLookup::Unknown => {
                        if let Some(s) = self.io.deploy_to() {
                            s.answer_result(to, GoalStatusEnum::Unknown, Default::default());
                        }
                    }
                },
            }
        }
    }

    /// A `deploy_to` goal: accepted if the core takes it (ending the
    /// running goal, preempted), rejected with the reason on `/rosout`.
    fn take_goal(
        &mut self,
        id: GoalId,
        goal: deploy_to::DeployToGoal,
        to: deploy_to::ActionReplyTo,
    ) {
        let t = self.driver.time();
        let stamp = RosTime::from_nanos(sim_time_nanos(t) as i64);
        let speed = (goal.max_speed != 0.0).then_some(goal.max_speed);
        let from = self.driver.sim().deployed_length();
        let taken = if self.goals.knows(&id) {
            Err("its goal id is already in use".to_owned())
        } else {
            self.driver.set_length_goal(goal.target_length, speed)
        };
        match taken {
            Ok(accepted) => {
                // The running goal ends: preempted, or cancelled if a
                // cancel was under way.
                match self.goals.active() {
                    Some((_, GoalStatusEnum::Canceling)) => {
                        self.end_goal(GoalStatusEnum::Canceled, false, "cancelled".to_owned())
                    }
                    Some(_) => self.end_goal(
                        GoalStatusEnum::Aborted,
                        false,
                        format!("preempted by goal {}", deploy_to::id_text(&id)),
                    ),
                    None => {}
                }
                self.goals.accept(id, stamp);
                if let Some(s) = self.io.deploy_to() {
                    s.answer_goal(to, true, stamp);
                }
                let recorded = crate::wire::LengthGoal {
                    target_length: goal.target_length,
                    max_speed: goal.max_speed,
                };
                // (A stop asked for the goal this one preempts is void.)
                self.running_goal = Some(recorded);
                self.cancelled_goal = None;
                // Recorded as handed over, before this boundary's commands
                // (the replay contract of `crate::run`).
                if let Some(r) = self.recorder.as_mut() {
                    if let Err(e) = r.length_goal(&recorded, t) {
                        self.record_error.get_or_insert(e);
                    }
                }
                self.io.log(
                    LogLevel::Info,
                    &format!(
                        "deploy_to goal {}: from {from} m to {} m at up to {} m/s, t = {t:.6} s",
                        deploy_to::id_text(&id),
                        accepted.target,
                        accepted.speed
                    ),
                );
                self.publish_goal_status();
            }
            Err(reason) => {
                if let Some(s) = self.io.deploy_to() {
                    s.answer_goal(to, false, stamp);
                }
                self.io.log(
                    LogLevel::Warn,
                    &format!(
                        "deploy_to goal {} to {} m rejected: {reason}",
                        deploy_to::id_text(&id),
                        goal.target_length
                    ),
                );
            }
        }
    }

    /// Ends the running goal with the length now, answers the result
    /// requests waiting for it, says so on `/rosout`.
    fn end_goal(&mut self, status: GoalStatusEnum, reached: bool, reason: String) {
        let length = self.driver.sim().deployed_length();
        let result = deploy_to::result(length, reached, reason.clone());
        let Some(id) = self.goals.end(status, result.clone()) else {
            return;
        };
        let outcome = match status {
            GoalStatusEnum::Succeeded => "reached".to_owned(),
            GoalStatusEnum::Canceled => "canceled".to_owned(),
            _ => format!("aborted: {reason}"),
        };
        self.io.log(
            LogLevel::Info,
            &format!(
                "deploy_to goal {}: {outcome}, at {length} m, t = {:.6} s",
                deploy_to::id_text(&id),
                self.driver.time()
            ),
        );
        let waiting: Vec<_> = self
            .pending_results
            .iter()
            .filter(|(g, _)| *g == id)
            .map(|(_, to)| *to)
            .collect();
        self.pending_results.retain(|(g, _)| *g != id);
        if let Some(s) = self.io.deploy_to() {
            for to in waiting {
                s.answer_result(to, status, result.clone());
            }
        }
        self.publish_goal_status();
    }

    /// The goals' status array (transient local: late clients get it).
    fn publish_goal_status(&mut self) {
        let statuses = self.goals.status_array();
        if let Some(s) = self.io.deploy_to() {
            s.status(statuses);
        }
    }

    /// After a step: the running goal reached, stopped (cancelled) or
    /// ended by a solver failure.
    fn follow_goal(&mut self) {
        let Some((_, status)) = self.goals.active() else {
            return;
        };
        if let Some(f) = self.driver.failure() {
            let reason = format!("solver failure: {f}");
            self.end_goal(GoalStatusEnum::Aborted, false, reason);
            return;
        }
        let sim = self.driver.sim();
        match status {
            GoalStatusEnum::Executing if !sim.has_length_goal() => {
                self.end_goal(GoalStatusEnum::Succeeded, true, String::new());
            }
            GoalStatusEnum::Canceling if !sim.has_length_goal() && sim.applied_speed() == 0.0 => {
                self.end_goal(GoalStatusEnum::Canceled, false, "cancelled".to_owned());
            }
            _ => {}
        }
    }

    /// The commands a GUI sent since the last boundary, after the DDS ones.
    fn drain_live_commands(&mut self) {
        let Some(live) = self.live.as_ref() else {
            return;
        };
        live.take_commands(&mut self.live_commands);
        for c in self.live_commands.drain(..) {
            match c.target {
                CommandTarget::DeploySpeed => self.commands.push(c.value),
                CommandTarget::HubRate => self.hub_rates.push(c.value),
            }
        }
    }

    /// The line on /rosout that says the node is up and how it runs.
    fn announce(&self) {
        let s = self.settings;
        let time_step = self.driver.sim().time_step();
        self.io.log(
            LogLevel::Info,
            &format!(
                "boomsim node {}/{} up on ROS domain {}{}: h = {} s, publishing every {} steps, \
                 real-time factor {}, watchdog {}",
                s.namespace.trim_end_matches('/'),
                s.node_name,
                s.domain_id,
                if s.localhost_only {
                    " (localhost only)"
                } else {
                    ""
                },
                time_step,
                s.publish_every(time_step),
                s.real_time_factor,
                s.watchdog
                    .map_or("off".to_owned(), |d| format!("{} s", d.as_secs_f64())),
            ),
        );
    }

    /// Records, then publishes `out` (moved to DDS).
    fn record_and_publish(&mut self) {
        if let Some(r) = self.recorder.as_mut() {
            if let Err(e) = r.tick(&self.out.encoding, self.driver.snapshot().time) {
                self.record_error.get_or_insert(e);
            }
        }
        self.publish_unrecorded();
    }

    /// Publishes this tick's messages (DDS and the live view) without
    /// recording them: the state a pause holds, which is not a step of the
    /// run.
    fn publish_unrecorded(&mut self) {
        if let Some(live) = self.live.as_mut() {
            // The bytes recorded, if recorded.
            live.publish_step(
                sim_time_nanos(self.driver.snapshot().time),
                &self.out.encoding,
            );
        }
        self.io.publish(&self.out.encoding);
    }

    /// The initial state, recorded and published (and republished while
    /// the clock is held).
    fn publish_first(&mut self) {
        let snap = self.driver.snapshot();
        let tf_static = crate::wire::frames::tf_static(
            &self.settings.mount,
            crate::wire::convert::position_frame(snap),
            self.driver.sim().gravity(),
            crate::wire::Time::from_seconds(snap.time),
        );
        if let Some(r) = self.recorder.as_mut() {
            if let Err(e) = r.tf_static(&tf_static, snap.time) {
                self.record_error.get_or_insert(e);
            }
        }
        if let Some(live) = self.live.as_mut() {
            let _ = live.publish_message(
                crate::wire::Topic::TfStatic,
                sim_time_nanos(snap.time),
                &tf_static,
            );
        }
        self.io.publish_tf_static(tf_static);
        self.refill();
        self.record_and_publish();
    }

    /// Refills this tick's messages from the driver's snapshot, markers in
    /// the node's style, and encodes them once.
    fn refill(&mut self) {
        if let Err(e) = self.out.fill(self.driver.snapshot()) {
            self.io
                .log(LogLevel::Error, &format!("a step's message: {e}"));
        }
    }

    /// `start_paused`: holds the clock at its start, republishing the first state
    /// (not recording it again) once a second for late subscribers, until
    /// an accepted command arrives; it is handed to the core at the first
    /// boundary, after any refused ones that came before it.
    fn hold_until_first_command(&mut self, stop: &StopFlag) {
        let topic = &self.settings.topics[crate::wire::Topic::DeploySpeed];
        self.io.log(
            LogLevel::Info,
            &format!(
                "clock held at t = {} s until the first command on {topic}",
                self.driver.snapshot().time
            ),
        );
        self.status
            .print(&format!("clock held until the first command on {topic}"));
        let mut last_publish = Instant::now();
        // Only an accepted command starts the clock (issue 12: a refused NaN
        // used to); refused ones wait in the queue and are handed over,
        // refused and recorded, at the first boundary with it.
        let accepted = |c: &[f64]| {
            c.iter()
                .any(|&v| crate::core::Simulation::accepts_speed_command(v))
        };
        while !accepted(&self.commands) && self.goals.active().is_none() && !stop.is_raised() {
            std::thread::sleep(Duration::from_millis(2));
            self.serve_deploy_to(Instant::now());
            self.io.drain_commands(&mut self.commands);
            self.drain_live_commands();
            self.io.serve_parameters();
            if last_publish.elapsed() >= Duration::from_secs(1) {
                last_publish = Instant::now();
                self.io.publish(&self.out.encoding);
            }
        }
        let resumed = Instant::now();
        self.pacer = Pacer::new(self.real_time_factor, self.driver.sim().time(), resumed);
        self.status = StatusLine::new(resumed, self.driver.snapshot().time);
        self.rate_meter = diagnostics::RateMeter::new(resumed, self.driver.time());
    }

    /// Waits (in slices, to stay responsive) until the next step is due.
    fn wait_for_next_step(&mut self, stop: &StopFlag) {
        let next_time = self.driver.time() + self.driver.sim().time_step();
        while let Some(wait) = self.pacer.wait_before(next_time, Instant::now()) {
            if stop.is_raised() {
                break;
            }
            std::thread::sleep(wait.min(Duration::from_millis(20)));
            self.io.serve_parameters();
            self.io.poll_services(Instant::now());
        }
    }

    /// Acts on the `~/reset` and `~/set_paused` requests that are due (at a
    /// step boundary or while paused) and answers them.
    fn serve_requests(&mut self, now: Instant) {
        self.io.poll_services(now);
        for (request, to) in self.io.due_services(now) {
            let t = self.driver.time();
            let (success, message) = match request {
                services::ServiceRequest::Reset => {
                    self.driver.reset(now);
                    self.end_goal(
                        GoalStatusEnum::Aborted,
                        false,
                        format!("reset (~/reset) at t = {t:.6} s"),
                    );
                    let msg = format!(
                        "reset to the initial state at t = {t:.6} s (length {} m); the clock goes on",
                        self.driver.snapshot().deployed_length
                    );
                    self.io.log(LogLevel::Info, &msg);
                    self.refill();
                    self.record_and_publish();
                    (true, msg)
                }
                services::ServiceRequest::SetPaused(pause) => {
                    let msg = match (pause, self.paused) {
                        (true, false) => format!("paused at t = {t:.6} s"),
                        (false, true) => format!("resumed at t = {t:.6} s"),
                        (true, true) => format!("already paused at t = {t:.6} s"),
                        (false, false) => format!("not paused (t = {t:.6} s)"),
                    };
                    if pause != self.paused {
                        self.io.log(LogLevel::Info, &msg);
                    }
                    if pause && !self.paused && self.driver.failure().is_none() {
                        // The held state is this one, not the last tick's:
                        // published, not recorded. A pause computes
                        // nothing, so the recording holds what the run
                        // computed on its publication grid and no more (a
                        // recorded held state repeated the step of the tick
                        // before it whenever no step came between: issue 22,
                        // a burst of toggles made the file unreplayable).
                        self.driver.refresh_snapshot();
                        self.refill();
                        self.publish_unrecorded();
                    }
                    self.paused = pause;
                    (true, msg)
                }
            };
            self.io.answer_service(request, to, success, message);
        }
        self.serve_deploy_to(now);
    }

    /// `~/set_paused(true)`: no steps, `/clock` held; the state republished
    /// once a second; commands received are kept for the first boundary
    /// after the pause; services and parameters served. Returns when
    /// released (or on a signal), with the pacing and the watchdog
    /// restarted so that the pause counts for neither.
    fn hold_while_paused(&mut self, stop: &StopFlag) {
        let topic = self.settings.topics[crate::wire::Topic::State].to_owned();
        self.status.print(&format!(
            "paused (~/set_paused); {topic} republished once a second"
        ));
        let mut last_publish = Instant::now();
        while self.paused && !stop.is_raised() {
            std::thread::sleep(Duration::from_millis(2));
            let now = Instant::now();
            self.io.drain_commands(&mut self.commands);
            self.io.drain_hub_rate_commands(&mut self.hub_rates);
            self.io.serve_parameters();
            self.apply_parameter_changes(now);
            self.publish_diagnostics(now);
            self.serve_requests(now);
            if now.duration_since(last_publish) >= Duration::from_secs(1) {
                last_publish = now;
                self.refill();
                self.io.publish(&self.out.encoding);
            }
        }
        let resumed = Instant::now();
        self.pacer = Pacer::new(self.real_time_factor, self.driver.sim().time(), resumed);
        self.driver.restart_watchdog(resumed);
        self.status = StatusLine::new(resumed, self.driver.snapshot().time);
        self.rate_meter = diagnostics::RateMeter::new(resumed, self.driver.time());
    }

    /// Hands the commands received since the last boundary to the core,
    /// records what was handed over (raw values, the watchdog's zero
    /// included: the replay contract of [`crate::run`]) and takes the step;
    /// returns whether this step is published.
    fn step_boundary(&mut self, now: Instant) -> bool {
        self.serve_requests(now);
        if self.paused {
            return false;
        }
        self.io.drain_commands(&mut self.commands);
        self.io.drain_hub_rate_commands(&mut self.hub_rates);
        self.drain_live_commands();
        let boundary_time = self.driver.time();
        let io = &self.io;
        let status = &mut self.status;
        let mut log = |level: LogLevel, msg: String| {
            io.log(level, &msg);
            status.print(&format!("[{level:?}] {msg}"));
        };
        self.driver
            .apply_hub_rate_commands(&self.hub_rates, now, &mut log);
        self.hub_rates.clear();
        let had_goal = self.driver.sim().has_length_goal();
        self.driver.apply_commands(&self.commands, now, &mut log);
        self.commands.clear();
        // (Ended after the step: `log` holds the status line till then.)
        let taken_over = had_goal
            && !self.driver.sim().has_length_goal()
            && matches!(self.goals.active(), Some((_, GoalStatusEnum::Executing)));
        if let Some(r) = self.recorder.as_mut() {
            for &rate in self.driver.handed_over_rates() {
                if let Err(e) = r.hub_rate_command(rate, boundary_time) {
                    self.record_error.get_or_insert(e);
                }
            }
            for &speed in self.driver.handed_over() {
                if let Err(e) = r.command(speed, boundary_time) {
                    self.record_error.get_or_insert(e);
                }
            }
        }
        // A cancel's brake handed over: the cancel recorded after it,
        // naming the goal, for `boomsim publish` to play as a cancel (the
        // core had only the 0 m/s command).
        let cancelled = match self.driver.stop_handed_over() {
            true => self.cancelled_goal.take(),
            false => None,
        };
        if let (Some(goal), Some(r)) = (cancelled, self.recorder.as_mut()) {
            let cancel = crate::wire::GoalCancel {
                target_length: goal.target_length,
                max_speed: goal.max_speed,
            };
            if let Err(e) = r.goal_cancel(&cancel, boundary_time) {
                self.record_error.get_or_insert(e);
            }
        }
        if let Some(live) = self.live.as_mut() {
            let t = sim_time_nanos(boundary_time);
            for &rate in self.driver.handed_over_rates() {
                let _ = live.publish_command(t, CommandTarget::HubRate, rate);
            }
            for &speed in self.driver.handed_over() {
                let _ = live.publish_command(t, CommandTarget::DeploySpeed, speed);
            }
        }
        let advanced = self.driver.advance(&mut log);
        if taken_over {
            let reason = format!(
                "a speed command on {} took over",
                &self.settings.topics[crate::wire::Topic::DeploySpeed]
            );
            self.end_goal(GoalStatusEnum::Aborted, false, reason);
        }
        self.follow_goal();
        match advanced {
            Advance::Stepped { publish } => publish,
            // Frozen after a solver failure: keep the state visible, once a
            // second, without advancing /clock or /tf.
            Advance::Frozen => {
                std::thread::sleep(Duration::from_millis(20));
                if now.duration_since(self.last_frozen_publish) >= Duration::from_secs(1) {
                    self.last_frozen_publish = now;
                    self.refill();
                    self.io.publish_state_only(&self.out.encoding);
                }
                false
            }
        }
    }

    /// The messages of this step, encoded once, recorded and published.
    fn publish_tick(&mut self) {
        self.refill();
        if let Some((id, _)) = self.goals.active() {
            let feedback = deploy_to::feedback_of(&self.out.messages, self.driver.snapshot());
            if let Some(s) = self.io.deploy_to() {
                s.feedback(id, feedback);
            }
        }
        self.record_and_publish();
    }

    /// `/diagnostics`, once a wall second (recorded too).
    fn publish_diagnostics(&mut self, now: Instant) {
        let Some(achieved_rtf) = self.rate_meter.tick(now, self.driver.time()) else {
            return;
        };
        let snap = self.driver.snapshot();
        let (watchdog, watchdog_tripped) = self.driver.watchdog_state();
        let msg = diagnostics::diagnostics(&diagnostics::Inputs {
            sim_time: self.driver.time(),
            target_rtf: self.real_time_factor,
            achieved_rtf,
            newton_iterations: snap.newton_iterations,
            step_cuts: self.driver.step_cuts(),
            energy_residual: snap.energy_balance.residual,
            watchdog,
            watchdog_tripped,
            refused: snap.rejected_commands,
            clamped: snap.clamped_commands,
            paused: self.paused,
            failure: self.driver.failure().map(|e| e.to_string()),
        });
        if let Some(r) = self.recorder.as_mut() {
            if let Err(e) = r.diagnostics(&msg, self.driver.time()) {
                self.record_error.get_or_insert(e);
            }
        }
        if let Some(live) = self.live.as_mut() {
            let _ = live.publish_message(
                crate::wire::Topic::Diagnostics,
                sim_time_nanos(self.driver.time()),
                &msg,
            );
        }
        self.io.publish_diagnostics(msg);
    }

    /// Applies the run-time parameter sets accepted since the last call
    /// (checked already, [`params::check_set`]): each is the typed change
    /// of its row of [`param_table`], one lookup.
    fn apply_parameter_changes(&mut self, now: Instant) {
        use param_table::ParameterChange as Change;
        for (name, value) in self.io.take_parameter_changes() {
            let applied = match param_table::change(&name, value) {
                Some(Change::PublishRate(rate)) => {
                    let every = settings::publish_every(rate, self.driver.sim().time_step());
                    self.driver.set_publish_every(every);
                    Ok(())
                }
                Some(Change::RealTimeFactor(factor)) => {
                    self.real_time_factor = factor;
                    self.pacer = Pacer::new(factor, self.driver.sim().time(), now);
                    Ok(())
                }
                Some(Change::WatchdogTimeout(timeout)) => {
                    let timeout = (timeout > 0.0).then(|| Duration::from_secs_f64(timeout));
                    self.driver.set_watchdog(timeout, now);
                    Ok(())
                }
                Some(Change::MaxSpeed(v)) => self.driver.set_drive_limits(Some(v), None),
                Some(Change::MaxAcceleration(a)) => self.driver.set_drive_limits(None, Some(a)),
                None => Err(format!("`{name}` is not a run-time parameter")),
            };
            let t = self.driver.time();
            match applied {
                Ok(()) => {
                    // The live view lists what DDS declares: the new value too.
                    if let Some(live) = self.live.as_ref() {
                        live.update_parameter(&name, &crate::live::LiveParameter::Float(value));
                    }
                    self.io.log(
                        LogLevel::Info,
                        &format!("parameter {name} set to {value} at t = {t:.6} s"),
                    )
                }
                Err(e) => self.io.log(
                    LogLevel::Error,
                    &format!("parameter {name} = {value} accepted but not applied: {e}"),
                ),
            }
        }
    }

    /// Parameter services, write errors, the recording's flush every
    /// 0.5 s of wall time (or its end after a failure), the status line.
    fn housekeeping(&mut self, now: Instant) {
        self.io.serve_parameters();
        self.apply_parameter_changes(now);
        self.publish_diagnostics(now);
        if let Some(e) = self.io.take_write_error() {
            self.io
                .log(LogLevel::Warn, &format!("a sample was not published: {e}"));
        }
        if now.duration_since(self.last_flush) >= Duration::from_millis(500) {
            self.last_flush = now;
            if let Some(r) = self.recorder.as_mut() {
                if let Err(e) = r.flush() {
                    self.record_error.get_or_insert(e);
                }
            }
        }
        if let Some(e) = self.record_error.take() {
            // The recorder poisons itself after a failure; say so once and
            // stop recording, the node goes on.
            let failure = format!(
                "recording to {} stopped at t = {:.6} s: {}",
                self.record_path,
                self.driver.time(),
                crate::error_text(&e)
            );
            let msg = format!("{failure}; the node goes on publishing without it");
            self.io.log(LogLevel::Error, &msg);
            self.status.print(&msg);
            self.recording_failure.get_or_insert(failure);
            self.recorder = None;
        }
        let note = match self.driver.failure() {
            Some(_) => "  [SOLVER STOPPED]",
            None => "",
        };
        self.status.update(now, self.driver.snapshot(), note);
    }

    /// Finishes the recording, leaves the DDS domain, sums up.
    fn finish(mut self, interrupted: bool) -> Result<RunSummary, NodeError> {
        self.status.finish();
        let finish = self.recorder.take().map(NodeRecorder::finish);
        self.io.log(
            LogLevel::Info,
            &format!(
                "boomsim node stopping at t = {:.6} s ({})",
                self.driver.time(),
                if interrupted {
                    "signal"
                } else {
                    "stop_time reached"
                }
            ),
        );
        // A goal still running ends with the node, its waiting result
        // requests answered before the participant leaves.
        let why = if interrupted { "a signal" } else { "stop_time" };
        self.end_goal(
            GoalStatusEnum::Aborted,
            false,
            format!("the node stopped ({why})"),
        );
        let dropped = self.io.dropped();
        if let Some(live) = self.live.take() {
            self.io
                .log(LogLevel::Info, &format!("live view: {}", live.counts()));
            live.stop(Duration::from_secs(1));
        }
        self.io.shutdown();
        let recorded_messages = match finish {
            Some(result) => result?,
            None => 0,
        };
        // A failure at the last boundaries, after the last housekeeping.
        if let Some(e) = self.record_error.take() {
            self.recording_failure.get_or_insert(format!(
                "recording to {} stopped at t = {:.6} s: {}",
                self.record_path,
                self.driver.time(),
                crate::error_text(&e)
            ));
        }
        Ok(RunSummary {
            final_time: self.driver.time(),
            steps: self.driver.steps(),
            stats: self.driver.stats(),
            dropped_samples: dropped,
            solver_failure: self.driver.failure().cloned(),
            interrupted,
            recorded_messages,
            recording_failure: self.recording_failure,
        })
    }
}
