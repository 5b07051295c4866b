//! The ROS 2 node (cargo feature `ros2`): a transport shell around the core.
//!
//! `std_msgs/Float64` messages on `boom/deploy_speed` and `boom/base_rate`
//! (and a GUI's, through the live view, after them) become typed
//! [`Command`]s in one [`Inbox`]; at the next step boundary the [`Driver`]
//! hands each to the core through [`crate::run::Inbox::hand_over`], the
//! offline runs' hand-over, and the same values go to the run's outputs,
//! [`crate::run::RunOutputs`] (the offline runs' too): its one
//! [`crate::run::CrashSafeRecorder`] (flushed by the wall clock) and the
//! live view. The solver steps in simulated time paced by the one
//! [`crate::run::Pacer`]; each published tick is `/clock`,
//! `boom/tip_pose`, `boom/shape`, `boom/state`, `/tf`, `joint_states` and
//! `boom/markers` stamped with simulated time (after `/tf_static` once),
//! and `/diagnostics` goes out once a wall second. Each tick is recorded
//! and shown through the outputs' one hand-out, as an offline run's state
//! is ([`crate::run::RunOutputs::hand_out`]; a `~/reset`'s state forced,
//! since it may have the step number of the tick before it). No physics
//! lives here.
//! With `start_paused` the clock is held until the first accepted speed
//! command or goal (so that `boomsim replay --publish` meets the boom in
//! its initial state).
//!
//! The requests to the run (`~/reset`, `~/set_paused`, accepted parameter
//! sets, `~/deploy_to` goals and cancels) wait in the same inbox as
//! [`RunRequest`]s with who asked (`Asker`) and are acted on by one match,
//! the only path from a request to the core: a goal is recorded when it is
//! handed over, a cancel that cancels asks the inbox for a brake (0 m/s
//! after the next boundary's commands, recorded with its cancel marker);
//! [`deploy_to`]'s `GoalDesk` keeps the goals' bookkeeping.
//!
//! The node has no loop of its own: it runs the run's one step loop
//! ([`crate::run::step_loop::run_steps`], the offline runs' too) and
//! plugs into it what only it has, as the loop's hooks (`NodeHooks`):
//! every input polled in every wait (DDS topics, services, parameters, the
//! action, the live view; issue 20: each wait used to poll another
//! subset), the clock held by `start_paused` and `~/set_paused`, the
//! publication on DDS, and the failure policy
//! [`crate::run::step_loop::FailurePolicy::Freeze`]: after a solver
//! failure the node keeps serving and republishes the frozen state once a
//! wall second without advancing `/clock`.
//!
//! * [`crate::settings`]: flags, `--ros-args`, `-p` and the environment
//!   resolved into [`NodeSettings`], without DDS (imported from there by
//!   every caller);
//! * [`crate::run::driver`]: commands, watchdog, stepping (no DDS);
//! * [`crate::wire`]: snapshots to messages (shared with the recorder);
//! * [`crate::run::RunRecording`]: the recording as the run holds it
//!   (the run's recorder and its failure policy: said once, the node
//!   going on without it);
//! * [`dds`]: ros2-client endpoints, QoS, `/rosout`, parameter services;
//!   `endpoint`: the errors and helpers of every endpoint;
//! * [`services`]: `~/reset` and `~/set_paused` in both request layouts;
//! * [`deploy_to`]: the `~/deploy_to` action (a length goal of the core),
//!   its rules, its goal book and its servers in both layouts;
//! * [`params`]: the parameter services in both request layouts;
//! * [`mod@matches`]: the writers' matched readers;
//! * [`diagnostics`]: `/diagnostics`; [`crate::run::status`]: the status line.
//!
//! With `--live` the node also serves its run to Foxglove
//! ([`crate::live`], the offline runs' [`crate::live::LiveView`], keeping
//! every tick): each published tick goes to the live view after
//! the recorder (the same bytes, [`crate::wire::PublishedStep`]), each command handed
//! to the core at a boundary too; the commands a GUI sends are refused,
//! clamped, counted and recorded as DDS commands are.

pub mod dds;
pub mod deploy_to;
pub mod diagnostics;
mod endpoint;
pub mod matches;
pub mod params;
pub mod services;

use std::time::{Duration, Instant};

pub use dds::{qos_profile, DdsError, TOPIC_QOS};

use crate::run::driver::{CommandStats, Driver, DriverSettings};
use crate::run::step_loop::{self, FailurePolicy, Hold, Republish, StepHooks, Stepped};
use crate::run::Solver;
use crate::settings::args::LogLevel;
use crate::settings::param_table::ParameterChange;
use crate::settings::{self, NodeSettings, SettingsError};

use crate::run::status::StatusLine;
use dds::{DdsSettings, RosIo};
use deploy_to::{ActionReplyTo, GoalAsker};
use ros2_client::action_msgs::GoalId;

use crate::live::{LiveServer, LiveView};
use crate::record::RecordError;
use crate::run::{
    Command, CrashSafeRecorder, Flow, Inbox, OnRecordingFailure, Pacer, RunEnd, RunOutputs,
    RunRecording, RunRequest, StopFlag, Tick,
};

/// Why a node run failed.
#[derive(Debug, thiserror::Error)]
pub enum NodeError {
    #[error(transparent)]
    Settings(#[from] SettingsError),
    #[error(transparent)]
    Dds(#[from] DdsError),
    #[error(transparent)]
    Record(#[from] crate::record::RecordError),
    #[error("configuration {source_name}")]
    Configuration {
        source_name: String,
        #[source]
        error: crate::core::ParamError,
    },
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

impl deploy_to::ActionIo for RosIo {
    fn server(&mut self) -> Option<&mut deploy_to::DeployToServer> {
        self.deploy_to()
    }
    fn log(&self, level: LogLevel, msg: &str) {
        RosIo::log(self, level, msg)
    }
}

/// Who asked the run for something (beside a request in the inbox) and
/// where its answer goes.
#[derive(Debug, Clone)]
enum Asker {
    /// `~/reset`, `~/set_paused`.
    Service(services::ReplyTo),
    /// `~/deploy_to`: a goal or a cancel.
    Action(deploy_to::GoalAsker),
}

/// Runs the node on the boom of `config` until SIGINT/SIGTERM (`stop`,
/// the [`StopFlag`] every long-running command uses) or
/// `settings.stop_time`. The configuration is checked against the node's
/// ranges of the parameters that mirror it
/// ([`settings::check_configuration`]) before anything else, so that no
/// caller can start a node the node's own parameter services would refuse;
/// the boom's limits are declared as read-only parameters.
pub fn run(
    config: &crate::config::LoadedConfig,
    settings: &NodeSettings,
    recorder: Option<CrashSafeRecorder>,
    stop: &StopFlag,
) -> Result<RunSummary, NodeError> {
    run_with_live(config, settings, recorder, None, stop)
}

/// As [`run`], serving the run to Foxglove on `live` as well (see the
/// module docs); the server is stopped at the end.
pub fn run_with_live(
    config: &crate::config::LoadedConfig,
    settings: &NodeSettings,
    recorder: Option<CrashSafeRecorder>,
    live: Option<LiveServer>,
    stop: &StopFlag,
) -> Result<RunSummary, NodeError> {
    settings::check_configuration(&config.params, &config.source)?;
    let extra_parameters = &params::config_parameters(&config.params);
    let sim = config
        .simulation()
        .map_err(|error| NodeError::Configuration {
            source_name: config.source.clone(),
            error,
        })?;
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
    // Every tick shown (a reset's forced), as every tick is recorded.
    let live = live.map(|server| LiveView::new(server, crate::record::RecordEvery::default()));
    let mut node = NodeHooks::new(sim, settings, io, recorder, live);
    // (The node's recording says a failure and goes on: no write error
    // comes back.)
    let end = step_loop::run_steps(&mut node, Some(stop))?;
    node.finish(matches!(end, RunEnd::Interrupted))
}

/// The node's hooks into the run's one step loop ([`step_loop`]): the
/// start (announce, `/tf_static` and the first publication), the held
/// clock (`start_paused` until the first command, `~/set_paused`), the
/// poll of every input, the step boundary (commands to the core through
/// the driver, recorded, the goals watching), the step, the publication
/// tick (recorded, live, DDS), and housekeeping (write errors, flushing,
/// status, a failed recording). It has no loop of its own.
struct NodeHooks<'a, S: Solver> {
    settings: &'a NodeSettings,
    io: RosIo,
    driver: Driver<S>,
    pacer: Pacer,
    status: StatusLine,
    /// The run's outputs: the recording (its first failure said once, the
    /// node going on without it), the live view, and the messages of the
    /// last tick with their encoding (the bytes recorded, served live and
    /// published).
    outputs: RunOutputs,
    /// `start_paused`, and no accepted command or goal yet.
    awaiting_first_command: bool,
    /// What the goals watch across the boundary being stepped.
    watch: Option<deploy_to::BoundaryWatch>,
    /// Commands received (DDS, the live view) and not yet handed to the
    /// core, a cancel's brake, and the requests to the run (`~/reset`,
    /// `~/set_paused`, parameter sets, `~/deploy_to` goals and cancels)
    /// with who asked, not yet acted on.
    inbox: Inbox<Asker>,
    /// A handle on the live view, if any, for its counts and its stop.
    live: Option<LiveView>,
    /// Held by `~/set_paused` (no steps until it is released).
    paused: bool,
    /// The pacing target in force (`real_time_factor`, settable).
    real_time_factor: f64,
    /// The real-time factor of `/diagnostics`, measured once a second.
    rate_meter: diagnostics::RateMeter,
    /// `~/deploy_to` goals ([`deploy_to::GoalDesk`]).
    goals: deploy_to::GoalDesk,
}

impl<'a, S: Solver> NodeHooks<'a, S> {
    fn new(
        sim: S,
        settings: &'a NodeSettings,
        io: RosIo,
        recorder: Option<CrashSafeRecorder>,
        live: Option<LiveView>,
    ) -> Self {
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
        NodeHooks {
            settings,
            io,
            pacer: Pacer::new(settings.real_time_factor, driver.sim().time(), start),
            status: StatusLine::new(start, driver.snapshot().time),
            driver,
            outputs: RunOutputs::new(
                RunRecording::new(recorder, OnRecordingFailure::SayOnceAndGoOn),
                live.as_ref().map(LiveView::sink),
                settings.marker_style,
            ),
            awaiting_first_command: settings.start_paused,
            watch: None,
            inbox: Inbox::default(),
            live,
            paused: false,
            real_time_factor: settings.real_time_factor,
            rate_meter: diagnostics::RateMeter::new(start, 0.0),
            goals: deploy_to::GoalDesk::default(),
        }
    }

    /// The commands a GUI sent since the last call, after the DDS ones.
    fn drain_live_commands(&mut self) {
        self.outputs.received(self.inbox.sink());
    }

    /// The recording's flush when its policy says so, after every step
    /// and at every poll of a held or paused clock (the recording of a node
    /// killed while held lost its `/tf_static`, its first state and every
    /// `/diagnostics` since the start, which no flush had closed), and a
    /// failed recording said once and dropped. (Not in the pacing's wait:
    /// there the first flush came before the first step and delayed it, so
    /// that a command sent after state 0 was handed over before step 1, as
    /// `replay_publish_reproduces_a_node_recording` saw in two runs of
    /// three on a loaded machine.)
    fn keep_recording(&mut self) -> Result<(), RecordError> {
        let elements = self.driver.snapshot().elements.len().max(1) as u64;
        if let Some(failure) = self.outputs.housekeeping(elements, self.driver.time())? {
            // Said once; the node goes on without the recording.
            let msg = format!("{failure}; the node goes on publishing without it");
            self.io.log(LogLevel::Error, &msg);
            self.status.print(&msg);
        }
        Ok(())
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

    /// Records this tick's messages as `tick` (the recorder's one call:
    /// every tick of the node's grid, [`Tick::Sampled`] by a sampler that
    /// keeps every step; a reset's state [`Tick::Forced`]), then publishes
    /// them.
    fn record_and_publish(&mut self, tick: Tick) -> Result<(), RecordError> {
        (self.outputs).hand_out(self.driver.snapshot(), tick)?;
        self.io.publish(self.outputs.encoding());
        Ok(())
    }

    /// Publishes this state's messages (DDS and the live view) without
    /// recording them: the state a pause holds, which is not a step of the
    /// run.
    fn publish_held(&mut self) {
        self.outputs.show_held(self.driver.snapshot());
        self.io.publish(self.outputs.encoding());
    }

    /// The static transform and the initial state, recorded and published.
    fn publish_first(&mut self) -> Result<(), RecordError> {
        let snap = self.driver.snapshot();
        let tf_static =
            crate::run::static_frames(&self.settings.mount, self.driver.sim().gravity(), snap);
        self.outputs.static_frames(snap.time, &tf_static)?;
        self.io.publish_tf_static(tf_static);
        self.refill();
        self.record_and_publish(Tick::Sampled)
    }

    /// Refills this tick's messages from the driver's snapshot, markers in
    /// the node's style, and encodes them once (which cannot fail:
    /// [`crate::wire::PublishedStep::fill`]).
    fn refill(&mut self) {
        self.outputs.fill(self.driver.snapshot());
    }

    /// `start_paused`: says that the clock is held at its start until an
    /// accepted speed command arrives (or a goal: [`Hold::FirstCommand`]).
    fn say_held(&mut self) {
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
    }

    /// The one match of the requests to the run ([`RunRequest`]: `~/reset`,
    /// `~/set_paused`, run-time parameter sets, `~/deploy_to` goals and
    /// cancels), taken from the inbox in arrival order wherever the loop
    /// polls (a step boundary, a held or paused clock), each answered once
    /// acted on: a goal handed to the core is recorded, a cancel that
    /// cancels brakes at the next boundary (the rules of [`deploy_to`]).
    fn act_on_requests(&mut self, now: Instant) -> Result<(), RecordError> {
        for (request, asker) in self.inbox.take_requests() {
            match (request, asker) {
                (RunRequest::Reset, asker) => {
                    let message = self.reset(now)?;
                    self.answer(services::ServiceRequest::Reset, asker, message);
                }
                (RunRequest::SetPaused(pause), asker) => {
                    let message = self.set_paused(pause);
                    let service = services::ServiceRequest::SetPaused(pause);
                    self.answer(service, asker, message);
                }
                (
                    RunRequest::Parameter {
                        name,
                        value,
                        change,
                    },
                    _,
                ) => self.apply_parameter_change(&name, value, change, now),
                (RunRequest::LengthGoal(goal), Some(Asker::Action(GoalAsker::Goal(id, to)))) => {
                    self.take_goal(id, &goal, to)?
                }
                (RunRequest::CancelGoal, Some(Asker::Action(GoalAsker::Cancel(info, to)))) => {
                    if (self.goals).cancel(&mut self.io, &self.driver, &info, to) {
                        self.inbox.brake();
                    }
                }
                // (A goal or a cancel comes from the action, with its id.)
                (RunRequest::LengthGoal(_) | RunRequest::CancelGoal, _) => {}
            }
        }
        Ok(())
    }

    /// A service's answer, if a service asked.
    fn answer(&self, service: services::ServiceRequest, asker: Option<Asker>, message: String) {
        if let Some(Asker::Service(to)) = asker {
            self.io.answer_service(service, to, true, message);
        }
    }

    /// A `~/deploy_to` goal with id `id`, as sent: handed to the core
    /// unless its id is in use, recorded as handed over (before this
    /// boundary's commands: the replay contract of [`crate::run::step_loop`]), a brake
    /// asked for the goal it preempts voided; the desk told how it went.
    fn take_goal(
        &mut self,
        id: GoalId,
        goal: &crate::wire::LengthGoal,
        to: ActionReplyTo,
    ) -> Result<(), RecordError> {
        let from = self.driver.sim().deployed_length();
        let taken = match self.goals.knows(&id) {
            true => Err("its goal id is already in use".to_owned()),
            false => self.driver.set_length_goal(goal),
        };
        let asked = (id, goal);
        match taken {
            Ok(taken) => {
                self.inbox.release_brake();
                let t = self.driver.time();
                self.outputs.length_goal(t, goal)?;
                let (io, driver) = (&mut self.io, &self.driver);
                (self.goals).accepted(io, driver, asked, (taken, from), to);
            }
            Err(reason) => (self.goals).rejected(&mut self.io, &self.driver, asked, &reason, to),
        }
        Ok(())
    }

    /// `~/reset`: the core back to its initial state, the clock going on,
    /// a running goal aborted (a cancel's brake void); the state recorded
    /// and published. Returns the service's answer.
    fn reset(&mut self, now: Instant) -> Result<String, RecordError> {
        let t = self.driver.time();
        self.driver.reset(now);
        self.inbox.release_brake();
        let reason = format!("reset (~/reset) at t = {t:.6} s");
        (self.goals).abort(&mut self.io, &self.driver, reason);
        let msg = format!(
            "reset to the initial state at t = {t:.6} s (length {} m); the clock goes on",
            self.driver.snapshot().deployed_length
        );
        self.io.log(LogLevel::Info, &msg);
        self.refill();
        // A new state, at the step number of the tick before it when no
        // step came between: forced, or the sampler drops it as kept.
        self.record_and_publish(Tick::Forced)?;
        Ok(msg)
    }

    /// `~/set_paused(pause)`: the clock held or released ([`Hold::Paused`]
    /// holds it). Returns the service's answer.
    fn set_paused(&mut self, pause: bool) -> String {
        let t = self.driver.time();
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
            // The held state is this one, not the last tick's: published,
            // not recorded. A pause computes nothing, so the recording
            // holds what the run computed on its publication grid and no
            // more (a recorded held state repeated the step of the tick
            // before it whenever no step came between: issue 22, a burst of
            // toggles made the file unreplayable).
            self.driver.refresh_snapshot();
            self.refill();
            self.publish_held();
        }
        self.paused = pause;
        msg
    }

    /// `~/set_paused(true)` taken: says so ([`Hold::Paused`] holds it).
    fn say_paused(&mut self) {
        let topic = self.settings.topics[crate::wire::Topic::State].to_owned();
        self.status.print(&format!(
            "paused (~/set_paused); {topic} republished once a second"
        ));
    }

    /// `/diagnostics`, once a wall second (recorded too).
    fn publish_diagnostics(&mut self, now: Instant) -> Result<(), RecordError> {
        let Some(achieved_rtf) = self.rate_meter.tick(now, self.driver.time()) else {
            return Ok(());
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
        let time = self.driver.time();
        self.outputs.diagnostics(time, &msg)?;
        self.io.publish_diagnostics(msg);
        Ok(())
    }

    /// Applies a run-time parameter set accepted (checked already,
    /// [`params::check_set`]): `change` is the typed change of its row of
    /// [`crate::settings::param_table`] ([`RunRequest::parameter`]).
    fn apply_parameter_change(
        &mut self,
        name: &str,
        value: f64,
        change: Option<ParameterChange>,
        now: Instant,
    ) {
        let applied = match change {
            Some(ParameterChange::RealTimeFactor(factor)) => {
                self.real_time_factor = factor;
                self.pacer = Pacer::new(factor, self.driver.sim().time(), now);
                Ok(())
            }
            Some(change) => self.driver.apply_change(change, now),
            None => Err(format!("`{name}` is not a run-time parameter")),
        };
        let t = self.driver.time();
        match applied {
            Ok(()) => {
                // The live view lists what DDS declares: the new value too.
                self.outputs.parameter_set(name, value);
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

    /// Finishes the recording, leaves the DDS domain, sums up.
    fn finish(mut self, interrupted: bool) -> Result<RunSummary, NodeError> {
        self.status.finish();
        let outputs = std::mem::replace(
            &mut self.outputs,
            RunOutputs::new(
                RunRecording::new(None, OnRecordingFailure::SayOnceAndGoOn),
                None,
                self.settings.marker_style,
            ),
        );
        let finish = outputs.finish(self.driver.time());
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
        let reason = format!("the node stopped ({why})");
        (self.goals).abort(&mut self.io, &self.driver, reason);
        let dropped = self.io.dropped();
        if let Some(live) = self.live.take() {
            self.io
                .log(LogLevel::Info, &format!("live view: {}", live.counts()));
            live.stop(Duration::from_secs(1));
        }
        self.io.shutdown();
        let (summary, recording_failure) = finish?;
        let recorded_messages = summary.map_or(0, |s| s.message_count);
        Ok(RunSummary {
            final_time: self.driver.time(),
            steps: self.driver.steps(),
            stats: self.driver.stats(),
            dropped_samples: dropped,
            solver_failure: self.driver.failure().cloned(),
            interrupted,
            recorded_messages,
            recording_failure,
        })
    }
}

impl<S: Solver> StepHooks for NodeHooks<'_, S> {
    /// None comes back: the node's recording says a failure once and the
    /// node goes on without it ([`OnRecordingFailure::SayOnceAndGoOn`]).
    type Error = RecordError;

    fn failure_policy(&self) -> FailurePolicy {
        FailurePolicy::Freeze
    }

    fn start(&mut self) -> Result<Flow, Self::Error> {
        self.announce();
        self.publish_first()?;
        Ok(Flow::Continue)
    }

    fn at_end(&self) -> bool {
        let half_step = 0.5 * self.driver.sim().time_step();
        (self.settings.stop_time).is_some_and(|t| self.driver.time() >= t - half_step)
    }

    fn hold(&self) -> Option<Hold> {
        let first_came = self.inbox.has_accepted_speed() || self.goals.active().is_some();
        if self.awaiting_first_command && !first_came {
            return Some(Hold::FirstCommand);
        }
        self.paused.then_some(Hold::Paused)
    }

    fn hold_begins(&mut self, hold: Hold) {
        match hold {
            Hold::FirstCommand => self.say_held(),
            Hold::Paused => self.say_paused(),
        }
    }

    /// The pacing, the watchdog, the status line and the rate meter start
    /// again from `now`, so that the held time counts for none.
    fn resumed(&mut self, now: Instant) {
        self.awaiting_first_command = false;
        self.pacer = Pacer::new(self.real_time_factor, self.driver.sim().time(), now);
        self.driver.restart_watchdog(now);
        self.status = StatusLine::new(now, self.driver.snapshot().time);
        self.rate_meter = diagnostics::RateMeter::new(now, self.driver.time());
    }

    fn step_due_in(&mut self, now: Instant) -> Option<Duration> {
        let next_time = self.driver.time() + self.driver.sim().time_step();
        self.pacer.wait_before(next_time, now)
    }

    /// Takes in everything that came since the last call, whatever the
    /// loop is waiting for: commands (DDS, the live view) into the inbox,
    /// parameter requests answered and accepted changes applied,
    /// `~/reset`, `~/set_paused` and `~/deploy_to` acted on and answered,
    /// `/diagnostics` once a second.
    fn poll(&mut self, now: Instant) -> Result<(), RecordError> {
        self.io.drain_commands(self.inbox.sink());
        self.drain_live_commands();
        self.io.serve_parameters();
        for (name, value) in self.io.take_parameter_changes() {
            self.inbox.request(RunRequest::parameter(name, value), None);
        }
        self.io.poll_services(now);
        for (service, to) in self.io.due_services(now) {
            let request = match service {
                services::ServiceRequest::Reset => RunRequest::Reset,
                services::ServiceRequest::SetPaused(pause) => RunRequest::SetPaused(pause),
            };
            self.inbox.request(request, Some(Asker::Service(to)));
        }
        for (request, asker) in self.goals.due(&mut self.io, now) {
            self.inbox.request(request, Some(Asker::Action(asker)));
        }
        self.act_on_requests(now)?;
        self.goals.answer_result_requests(&mut self.io);
        self.publish_diagnostics(now)
    }

    /// The step boundary: hands the commands received since the last one
    /// to the core and records what was handed over (raw values, the
    /// watchdog's zero included: the replay contract of
    /// [`crate::run::step_loop`]), the goals watching across it.
    fn boundary(&mut self, now: Instant) -> Result<(), Self::Error> {
        let boundary_time = self.driver.time();
        let mut log = rosout_and_status(&self.io, &mut self.status);
        let watch = self.goals.boundary_begins(&self.driver);
        let outputs = &mut self.outputs;
        let mut written = Ok(());
        // Each command as handed to the core: recorded, then shown live.
        let mut handed = |command: Command| {
            if written.is_ok() {
                written = outputs.command(boundary_time, command);
            }
        };
        (self.driver).apply_commands(&mut self.inbox, now, &mut log, &mut handed);
        written?;
        // (A goal taken over ends after the step: `log` holds the status
        // line till then.)
        let (watch, cancel) = (self.goals).commands_handed_over(watch, &self.driver);
        self.watch = Some(watch);
        if let Some(cancel) = cancel {
            self.outputs.goal_cancel(boundary_time, &cancel)?;
        }
        Ok(())
    }

    /// The step (none once frozen), then the goals followed across it.
    fn step(&mut self) -> Result<Stepped, Self::Error> {
        let stepped = (self.driver).advance(&mut rosout_and_status(&self.io, &mut self.status));
        let speed_topic = &self.settings.topics[crate::wire::Topic::DeploySpeed];
        if let Some(watch) = self.watch.take() {
            (self.goals).step_taken(&mut self.io, &self.driver, watch, speed_topic);
        }
        Ok(stepped)
    }

    /// The messages of this step, encoded once, recorded and published.
    fn publish(&mut self) -> Result<Flow, Self::Error> {
        self.refill();
        (self.goals).feedback(
            &mut self.io,
            self.outputs.messages(),
            self.driver.snapshot(),
        );
        self.record_and_publish(Tick::Sampled)?;
        Ok(Flow::Continue)
    }

    fn republish(&mut self, why: Republish) {
        self.refill();
        match why {
            Republish::Held => self.io.publish(self.outputs.encoding()),
            Republish::Frozen => self.io.publish_state_only(self.outputs.encoding()),
        }
    }

    /// Write errors, the recording ([`NodeHooks::keep_recording`]), the
    /// status line (not while held).
    fn housekeeping(&mut self, now: Instant, held: bool) -> Result<(), Self::Error> {
        if let Some(e) = self.io.take_write_error() {
            self.io
                .log(LogLevel::Warn, &format!("a sample was not published: {e}"));
        }
        self.keep_recording()?;
        if held {
            return Ok(());
        }
        let note = match self.driver.failure() {
            Some(_) => "  [SOLVER STOPPED]",
            None => "",
        };
        self.status.update(now, self.driver.snapshot(), note);
        Ok(())
    }
}

/// A line for `/rosout` and the status line on stderr.
fn rosout_and_status<'a>(
    io: &'a RosIo,
    status: &'a mut StatusLine,
) -> impl FnMut(LogLevel, String) + 'a {
    |level: LogLevel, msg: String| {
        io.log(level, &msg);
        status.print(&format!("[{level:?}] {msg}"));
    }
}
