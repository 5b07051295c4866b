//! A run of the simulation, offline or the node's, without DDS.
//!
//! Every run steps through one loop, [`step_loop::run_steps`]: the
//! offline runs behind `simulate`, `replay` and `sweep` (and their live
//! view) as [`OfflineRun`], the node (`crate::node`) through its own
//! hooks. The loop, the replay contract it keeps at every boundary, the
//! one state-recording rule and the one failure policy are written in
//! [`step_loop`].
//!
//! [`OfflineRun`] owns the core (the [`Simulation`], through the run's
//! view of it, [`Solver`], which the node's driver uses too), its
//! [`CommandSchedule`], its [`RunOutputs`] and the number of steps to
//! run; its hooks into the loop hand over the schedule's due commands and
//! the live sink's at each boundary and hand out each state it keeps.
//! [`RunOutputs`] ([`outputs`]) is what goes out of every run, the node's
//! too, written once for both: the recording ([`RunRecording`]: the one
//! recorder, [`CrashSafeRecorder`], with its flush policy, the run's
//! clock's, and its failure policy, [`OnRecordingFailure`]), the one live
//! sink ([`LiveSink`]) and the messages of the last state with their one
//! encoding; a publication tick is filled, recorded and shown there, and
//! so is each command as handed over. Its
//! [`OfflineRun::run`] hands a [`RunObserver`] each state with the step's
//! [`StepInfo`] and each command with the core's verdict; the front ends
//! are observers (CSV rows and the summary of `simulate`, the comparison of
//! `replay --check`, the peaks of a sweep case).
//!
//! # The initial command
//!
//! An offline run keeps the replay contract of [`step_loop`]; beside it,
//! the initial command (`deployment.speed`, in force from the construction
//! of the simulation) is recorded at log time 0 before the state of step
//! 0; handing it over again before step 0 changes nothing.
//!
//! # Message order
//!
//! Every recording lists, at each step boundary `t_k`, the state after `k`
//! steps, then the commands handed over before step `k` (the state was
//! taken before them, so its `commanded_speed` is the one it was computed
//! with). At t = 0 the static transform (`/tf_static`, once) and the
//! initial command come first: `/tf_static`, initial command, state 0, the
//! commands due before step 0, as the node's recording has it too (without
//! the initial command).
//! A replay of a recording keeps the commands the file holds before its
//! first state as the initial ones ([`CommandSchedule::mark_initial`]), so
//! that `replay --out` rewrites a file in its original order.
//!
//! # The live sink and pacing
//!
//! A run may have a second sink beside its recorder, a [`LiveSink`] (the
//! live view, [`crate::live`]). The loop hands it the commands and states
//! at the very points where it hands them to the recorder, in the same
//! order (the initial command, state 0, then per boundary the commands,
//! per step the state), so that the live stream is the recording as it
//! is written.
//!
//! Each state is encoded once: the run's [`RunOutputs`] keeps one
//! [`crate::wire::PublishedStep`] and, when the recorder or the sink keeps
//! a state (each by its own rate, the same one in `simulate --live`: a
//! [`crate::record::StateSampler`] each, by the rule of [`Tick`]), refills
//! it from the snapshot and hands the same bytes ([`StepEncoding`]) to
//! both, as the node does for its recorder, live view and DDS writers. The recorder
//! writes them as they are (`Recorder::write_step_encoding`), so that a
//! recording made with or without a live view is the same file.
//!
//! The sink is also a source of commands from outside the run
//! (a GUI): at each step boundary, after the schedule's due commands, the
//! loop puts the commands it received since the last boundary into its
//! [`Inbox`] and hands them over ([`Inbox::hand_over`], as the node
//! does) to the core in arrival order exactly as schedule commands are
//! handed over (the core refuses, clamps and counts them), records each at
//! the simulated time of that boundary, and shows it to the observer. By
//! the replay contract ([`step_loop`]) a replay of that recording applies each before the
//! same step: a run steered live replays bit for bit, as a node's does.
//!
//! [`OfflineRun::with_real_time_factor`] paces the loop: the step that
//! ends at simulated time t starts no earlier than t / X of wall time
//! after the run began (re-anchored when it falls more than
//! [`pace::MAX_LAG`] behind, so that a slow stretch is not followed by a
//! burst), checking the stop flag at least every
//! [`step_loop::PACING_SLICE`] while it waits (the loop's pacing wait).
//! The node paces the same loop with the same [`Pacer`].
//!
//! # Commands as values
//!
//! A command is a [`Command`] from whichever source it came (a
//! [`ScheduledCommand`] is one with its log time), handed to the
//! core by [`Command::hand_to`], the one match from a command to the
//! core's setter (the schedule's, the live sink's, and the node's through
//! its driver). What comes from outside a run (the live sink's, the node's
//! DDS topics) waits in an [`Inbox`] until the next boundary.

pub mod compare;
pub mod driver;
pub mod inbox;
pub mod outputs;
pub mod pace;
pub mod playlist;
pub mod recording;
pub mod schedule;
pub mod solver;
pub mod status;
pub mod step_loop;
mod stop;

use std::time::{Duration, Instant};

use crate::config::{ConfigError, LoadedConfig};
use crate::core::dynamics::CommandOutcome;
use crate::core::{Simulation, Snapshot, SolverError, StepInfo};
use crate::record::{ReadError, RecordError, RecordSummary, Recording};
use crate::wire::{sim_time_nanos, StepEncoding};

pub use compare::{Divergence, FieldDeviation, FieldKind, StateComparison, STATE_FIELDS};
pub use inbox::{Command, CommandSink, Inbox, RunRequest};
pub use outputs::RunOutputs;
pub use pace::Pacer;
pub use recording::{
    CrashSafeRecorder, FlushPolicy, OnRecordingFailure, RunRecording, Tick, FLUSH_ELEMENT_STEPS,
    FLUSH_WALL_TIME,
};
pub use schedule::{
    CommandRefusal, CommandSchedule, CommandTarget, Offset, ScheduleError, ScheduledCommand,
    ScheduledGoal,
};
pub use solver::Solver;
pub use stop::{StopFlag, SECOND_SIGNAL_EXIT};

/// Whether the loop goes on after an observer saw a state.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Flow {
    Continue,
    Stop,
}

/// What a front end does with the run as it goes.
pub trait RunObserver {
    /// Whether the state after this step is wanted (a full snapshot costs
    /// a good part of a step; a recorded run writes it anyway).
    fn wants_state(&self, _info: &StepInfo) -> bool {
        true
    }
    /// The state after `snap.step` steps; `info` is `None` for the initial
    /// state (step 0).
    fn state(&mut self, snap: &Snapshot, info: Option<&StepInfo>) -> Flow;
    /// A command handed to the core before the step that starts now, with
    /// the core's verdict.
    fn command(
        &mut self,
        _command: &ScheduledCommand,
        _outcome: &Result<CommandOutcome, CommandRefusal>,
    ) {
    }
}

/// Observes nothing (a run that only records).
impl RunObserver for () {
    fn wants_state(&self, _info: &StepInfo) -> bool {
        false
    }
    fn state(&mut self, _snap: &Snapshot, _info: Option<&StepInfo>) -> Flow {
        Flow::Continue
    }
}

/// The second sink of a run and its source of outside commands (see the
/// module docs): the live view of an offline run or of the node, one
/// [`crate::live::LiveView`] for both. It takes the states as the
/// recorder does, by how they came ([`Tick`]), so that a reset's state at
/// the step number of the tick before it is shown as it is recorded.
pub trait LiveSink {
    /// A command handed to the core at simulated time `time` \[s\] (and
    /// recorded then), raw as handed over.
    fn command(&mut self, time: f64, command: Command);
    /// Whether the sink shows the state `snap` handed out as `tick` (the
    /// rule of [`Tick`], by the sink's own rate).
    fn wants(&self, snap: &Snapshot, tick: Tick) -> bool;
    /// A state handed out as `tick`, with its messages as the run encoded
    /// them once for all its outputs (the bytes its recording holds):
    /// shown if the sink [`LiveSink::wants`] it.
    fn tick(&mut self, snap: &Snapshot, tick: Tick, step: &StepEncoding);
    /// A state shown that is not a tick and is not recorded (the node's
    /// held clock, `~/set_paused`): shown whatever the rate. (This and the
    /// two below are the node's only: an offline run is never held, has
    /// no `/diagnostics` and no run-time parameters.)
    fn held(&mut self, _snap: &Snapshot, _step: &StepEncoding) {}
    /// The node's `/diagnostics` at simulated time `time` \[s\].
    fn diagnostics(&mut self, _time: f64, _msg: &crate::wire::DiagnosticArray) {}
    /// A run-time parameter set to `value` (the node's parameter list).
    fn parameter_set(&mut self, _name: &str, _value: f64) {}
    /// Moves the commands received since the last call into `out` (the
    /// run's [`Inbox`]), in arrival order, raw as received.
    fn received(&mut self, out: &mut Vec<Command>);
    /// The run's static transform (`/tf_static`), once at the start.
    fn static_frames(&mut self, time: f64, msg: &crate::wire::TFMessage);
}

/// The static transform of an offline run (`/tf_static`: the default
/// mount, `world` -> the position frame, see [`crate::wire::frames`]), what
/// its recording and its live view carry.
pub fn static_frames_of(sim: &impl Solver, snap: &Snapshot) -> crate::wire::TFMessage {
    static_frames(&crate::wire::Mount::default(), sim.gravity(), snap)
}

/// The static transform of a run whose boom is mounted at `mount`, with
/// `gravity` in the model plane [m/s^2], stamped with the time of `snap`
/// (the one builder of `/tf_static`, for the offline runs and the node).
pub fn static_frames(
    mount: &crate::wire::Mount,
    gravity: [f64; 2],
    snap: &Snapshot,
) -> crate::wire::TFMessage {
    crate::wire::frames::tf_static(
        mount,
        crate::wire::convert::position_frame(snap),
        gravity,
        crate::wire::Time::from_seconds(snap.time),
    )
}

/// How the loop ended.
#[derive(Debug)]
pub enum RunEnd {
    /// All steps were run.
    Completed,
    /// The observer asked to stop.
    Stopped,
    /// SIGINT or SIGTERM ([`StopFlag`]).
    Interrupted,
    /// A step failed; the state is the last accepted one.
    SolverFailed(SolverError),
}

/// Counts of a run.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct RunTotals {
    /// Newton iterations over all steps.
    pub newton_iterations: u64,
    /// Sub-steps halved over all steps.
    pub step_cuts: u64,
    /// Commands handed to the core.
    pub commands_applied: u64,
    /// Of those, refused as non-finite.
    pub commands_refused: u64,
    /// Of the commands applied, those that came from the live sink.
    pub live_commands: u64,
    /// Length goals (`~/deploy_to` of a node's recording) handed to the
    /// core, and of those refused (none, in a replay on the same binary).
    pub goals_applied: u64,
    pub goals_refused: u64,
    /// Wall time of the loop.
    pub wall: Duration,
}

/// An offline run (see the module docs) of the core `S` (the real
/// [`Simulation`], or a stand-in of it through the run's view of the
/// core, [`Solver`]).
pub struct OfflineRun<S: Solver = Simulation> {
    sim: S,
    schedule: CommandSchedule,
    /// The recording (a failed write ends the run), the live sink and
    /// the messages of the last state handed out.
    outputs: RunOutputs,
    steps: u64,
    stop: Option<StopFlag>,
    /// Called with the steps done every [`PROGRESS_EVERY`] steps (a
    /// progress bar; the front end decides whether one is drawn).
    progress: Option<Box<dyn FnMut(u64)>>,
    totals: RunTotals,
    pacer: Option<Pacer>,
    /// Commands taken from the live sink at a boundary, waiting until
    /// they are handed over.
    inbox: Inbox,
}

/// Steps between two progress reports of an [`OfflineRun`].
pub const PROGRESS_EVERY: u64 = 256;

impl OfflineRun<Simulation> {
    /// The steps `solver.duration` asks for: at least one, at most
    /// [`crate::core::MAX_OFFLINE_STEPS`] (a run that cannot finish, or one
    /// that runs nothing, is refused with both keys named).
    pub fn steps_of_duration(params: &crate::core::Params) -> Result<u64, crate::core::ParamError> {
        params.solver.offline_steps()
    }
}

impl<S: Solver> OfflineRun<S> {
    /// A run of `steps` steps of `sim`, handed the commands of `schedule`.
    pub fn new(sim: S, schedule: CommandSchedule, steps: u64) -> OfflineRun<S> {
        OfflineRun {
            sim,
            schedule,
            outputs: RunOutputs::new(
                RunRecording::new(None, OnRecordingFailure::EndRun),
                None,
                crate::wire::MarkerStyle::default(),
            ),
            steps,
            stop: None,
            progress: None,
            totals: RunTotals::default(),
            pacer: None,
            inbox: Inbox::default(),
        }
    }

    /// Hands the run to `live` as well (see the module docs).
    pub fn with_live(mut self, live: Option<Box<dyn LiveSink>>) -> OfflineRun<S> {
        self.outputs.set_live(live);
        self
    }

    /// Paces the loop to `factor` times wall time (see the module docs);
    /// 0 runs as fast as it can (the default).
    pub fn with_real_time_factor(mut self, factor: f64) -> OfflineRun<S> {
        self.pacer = (factor > 0.0).then(|| Pacer::new(factor, 0.0, Instant::now()));
        self
    }

    /// Records the run (commands and states) with `recorder`.
    pub fn with_recorder(mut self, recorder: Option<CrashSafeRecorder>) -> OfflineRun<S> {
        (self.outputs).set_recording(RunRecording::new(recorder, OnRecordingFailure::EndRun));
        self
    }

    /// Ends the loop (as [`RunEnd::Interrupted`]) once `stop` is raised.
    pub fn with_stop(mut self, stop: StopFlag) -> OfflineRun<S> {
        self.stop = Some(stop);
        self
    }

    /// Reports the steps done to `progress` as the run goes.
    pub fn with_progress(mut self, progress: impl FnMut(u64) + 'static) -> OfflineRun<S> {
        self.progress = Some(Box::new(progress));
        self
    }

    /// The steps the run takes (unless stopped).
    pub fn steps(&self) -> u64 {
        self.steps
    }

    pub fn sim(&self) -> &S {
        &self.sim
    }

    pub fn schedule(&self) -> &CommandSchedule {
        &self.schedule
    }

    pub fn totals(&self) -> RunTotals {
        self.totals
    }

    /// Whether the run is recorded.
    pub fn recording(&self) -> Option<&str> {
        self.outputs.file()
    }

    /// Runs the loop: the initial state, then for each step the commands
    /// due before it and the state after it, in the order of the module
    /// docs. A recording error ends the run with that error (the recorder
    /// refuses further writes; [`OfflineRun::finish`] then fails too).
    pub fn run(&mut self, observer: &mut impl RunObserver) -> Result<RunEnd, RecordError> {
        let started = Instant::now();
        let result = self.run_loop(observer);
        self.totals.wall += started.elapsed();
        result
    }

    fn run_loop(&mut self, observer: &mut impl RunObserver) -> Result<RunEnd, RecordError> {
        let stop = self.stop.clone();
        let mut hooks = OfflineSteps {
            run: self,
            observer,
            done: 0,
            snap: Snapshot::default(),
            info: StepInfo::default(),
        };
        step_loop::run_steps(&mut hooks, stop.as_ref())
    }

    /// The start of the loop: `/tf_static`, the initial commands and state
    /// 0, in the order of the module docs.
    fn start(
        &mut self,
        snap: &mut Snapshot,
        observer: &mut impl RunObserver,
    ) -> Result<Flow, RecordError> {
        let initial = self.schedule.initial();
        self.sim.write_snapshot(snap);
        let mut initial_commands: Vec<(f64, Command)> = Vec::new();
        if initial == 0 {
            initial_commands.push((0.0, Command::Speed(self.sim.commanded_speed())));
        }
        for c in &self.schedule.commands()[..initial] {
            initial_commands.push((c.log_time as f64 * 1e-9, c.command));
        }
        let tf_static = static_frames_of(&self.sim, snap);
        self.outputs.static_frames(snap.time, &tf_static)?;
        for &(time, command) in &initial_commands {
            self.outputs.command(time, command)?;
        }
        self.hand_out_state(snap, false)?;
        if observer.state(snap, None) == Flow::Stop {
            return Ok(Flow::Stop);
        }
        if let Some(p) = self.pacer.as_mut() {
            *p = Pacer::new(p.factor(), self.sim.time(), Instant::now());
        }
        Ok(Flow::Continue)
    }

    /// The schedule's commands due before the step that starts now, each
    /// recorded at this time (the initial ones were recorded before state 0).
    fn hand_over_due_commands(
        &mut self,
        observer: &mut impl RunObserver,
    ) -> Result<(), RecordError> {
        let now = self.sim.time();
        let initial = self.schedule.initial();
        let outputs = &mut self.outputs;
        let totals = &mut self.totals;
        let mut result = Ok(());
        // Goals first: the node took them before the commands of a boundary.
        self.schedule
            .apply_due_goals(&mut self.sim, |goal, outcome| {
                totals.goals_applied += 1;
                totals.goals_refused += u64::from(outcome.is_err());
                if result.is_ok() {
                    let goal = crate::wire::LengthGoal {
                        target_length: goal.target_length,
                        max_speed: goal.max_speed,
                    };
                    result = outputs.length_goal(now, &goal);
                }
            });
        self.schedule
            .apply_due(&mut self.sim, |index, command, outcome| {
                totals.commands_applied += 1;
                totals.commands_refused += u64::from(outcome.is_err());
                if index >= initial && result.is_ok() {
                    result = outputs.command(now, command.command);
                }
                observer.command(command, &outcome);
            });
        result?;
        if !self.outputs.has_live() {
            return Ok(());
        }
        self.outputs.received(self.inbox.sink());
        let (outputs, totals) = (&mut self.outputs, &mut self.totals);
        let mut result = Ok(());
        self.inbox.hand_over(&mut self.sim, |command, outcome| {
            totals.commands_applied += 1;
            totals.live_commands += 1;
            totals.commands_refused += u64::from(outcome.is_err());
            if result.is_ok() {
                result = outputs.command(now, command);
            }
            let scheduled = ScheduledCommand {
                log_time: sim_time_nanos(now),
                command,
            };
            observer.command(&scheduled, &outcome);
        });
        result
    }

    /// Hands the state `snap` (`last`: the run's last) to the recorder and
    /// the live sink, each if it keeps it, its messages filled and encoded
    /// once for both (see the module docs): the run's one tick,
    /// [`RunOutputs::tick`], on its sampler's grid ([`Tick::Sampled`],
    /// [`Tick::Last`]); a step's state counts its work for the flush
    /// policy in any case.
    fn hand_out_state(&mut self, snap: &Snapshot, last: bool) -> Result<(), RecordError> {
        let tick = if last { Tick::Last } else { Tick::Sampled };
        self.outputs.tick(snap, tick)?;
        if last {
            return Ok(());
        }
        let work = snap.elements.len().max(1) as u64;
        self.outputs.housekeeping(work, snap.time).map(drop)
    }

    /// Finishes the recording (if any) with the final state; returns its
    /// counts and the simulation.
    pub fn finish(mut self) -> Result<(S, Option<RecordSummary>), RecordError> {
        let mut last = Snapshot::default();
        self.sim.write_snapshot(&mut last);
        self.hand_out_state(&last, true)?;
        let (summary, _) = self.outputs.finish(last.time)?;
        Ok((self.sim, summary))
    }
}

/// An offline run's hooks into the one step loop ([`step_loop`]): its
/// schedule and live sink at the boundary, its recorder, live sink and
/// observer at each publication tick (a state one of them keeps: the
/// recorder's grid is its sampler's), the run ended by a failed step.
struct OfflineSteps<'a, S: Solver, O: RunObserver> {
    run: &'a mut OfflineRun<S>,
    observer: &'a mut O,
    /// Steps done in this loop.
    done: u64,
    /// The state handed out last.
    snap: Snapshot,
    /// What the last step took.
    info: StepInfo,
}

impl<S: Solver, O: RunObserver> step_loop::StepHooks for OfflineSteps<'_, S, O> {
    type Error = RecordError;

    fn failure_policy(&self) -> step_loop::FailurePolicy {
        step_loop::FailurePolicy::EndRun
    }

    fn start(&mut self) -> Result<Flow, RecordError> {
        self.run.start(&mut self.snap, self.observer)
    }

    fn at_end(&self) -> bool {
        self.done >= self.run.steps
    }

    fn step_due_in(&mut self, now: Instant) -> Option<Duration> {
        let next = self.run.sim.time() + self.run.sim.time_step();
        self.run.pacer.as_mut()?.wait_before(next, now)
    }

    fn boundary(&mut self, _now: Instant) -> Result<(), RecordError> {
        if self.done.is_multiple_of(PROGRESS_EVERY) {
            if let Some(progress) = self.run.progress.as_mut() {
                progress(self.done);
            }
        }
        self.run.hand_over_due_commands(self.observer)
    }

    fn step(&mut self) -> Result<step_loop::Stepped, RecordError> {
        let run = &mut *self.run;
        let info = match run.sim.step() {
            Ok(info) => info,
            Err(e) => return Ok(step_loop::Stepped::Failed(e)),
        };
        self.done += 1;
        run.totals.newton_iterations += u64::from(info.newton_iterations);
        run.totals.step_cuts += u64::from(info.cuts);
        let publish = run.outputs.has_any() || self.observer.wants_state(&info);
        self.info = info;
        Ok(step_loop::Stepped::Step { publish })
    }

    fn publish(&mut self) -> Result<Flow, RecordError> {
        self.run.sim.write_snapshot(&mut self.snap);
        self.run.hand_out_state(&self.snap, false)?;
        Ok(self.observer.state(&self.snap, Some(&self.info)))
    }
}

/// A configuration stored in a recording that cannot be used.
#[derive(Debug, thiserror::Error)]
pub enum StoredConfigError {
    #[error(transparent)]
    Missing(#[from] ReadError),
    #[error(transparent)]
    Invalid(#[from] ConfigError),
}

/// The configuration stored in `rec` (its `boomsim_run` metadata), with
/// `sets` overrides applied and validated like a file's.
pub fn stored_config(rec: &Recording, sets: &[String]) -> Result<LoadedConfig, StoredConfigError> {
    let text = rec.config_toml()?;
    let origin = format!("configuration stored in {}", rec.path.display());
    Ok(crate::config::from_toml_str(text, &origin, sets)?)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::record::{RecordOptions, RunMetadata};

    fn sim() -> Simulation {
        let cfg = crate::config::from_toml_str(
            crate::config::DEFAULT_TOML,
            "default",
            &["solver.elements=4".into(), "solver.time_step=0.01".into()],
        )
        .unwrap();
        Simulation::new(cfg.params).unwrap()
    }

    fn scratch(name: &str) -> std::path::PathBuf {
        let dir = std::env::temp_dir().join(format!("boomsim-run-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        dir.join(name)
    }

    /// Records 20 steps of a 4-element run and leaves the recorder open (as
    /// a killed process would); returns how many states a reader finds in
    /// the file.
    fn states_readable_while_open(flush_every: u64, name: &str) -> usize {
        let path = scratch(name);
        let recorder =
            CrashSafeRecorder::create(&path, &RecordOptions::default(), &RunMetadata::default())
                .unwrap()
                .with_flush(FlushPolicy::ElementSteps(flush_every));
        let mut run =
            OfflineRun::new(sim(), CommandSchedule::default(), 20).with_recorder(Some(recorder));
        assert!(matches!(run.run(&mut ()).unwrap(), RunEnd::Completed));
        // Not finished: the file is what a crash would leave.
        let n = recording::states_on_disk(&path);
        std::mem::forget(run);
        let _ = std::fs::remove_file(&path);
        n
    }

    /// Regression test for sweeps that never flushed: the recorder of an
    /// offline run (the sweep's cases included) closes its chunk once its
    /// flush work has been run, so a crash keeps everything but the last
    /// stretch. The initial state and 20 steps are 21 states of 4 elements
    /// each: flushing after every state leaves all 21 on disk while the
    /// recorder is open, after 40 element-steps (10 states) 20 of them,
    /// never (the 1 MiB chunk not yet full) none.
    #[test]
    fn offline_recordings_are_flushed_after_their_flush_work() {
        assert_eq!(states_readable_while_open(0, "zero.mcap"), 21);
        assert_eq!(states_readable_while_open(40, "forty.mcap"), 20);
        assert_eq!(states_readable_while_open(u64::MAX, "never.mcap"), 0);
    }

    /// An observer that takes `pause` at step 10, as a slow machine or a
    /// loaded core would.
    struct SlowAtStep10(Duration);

    impl RunObserver for SlowAtStep10 {
        fn state(&mut self, snap: &Snapshot, _: Option<&StepInfo>) -> Flow {
            if snap.step == 10 {
                std::thread::sleep(self.0);
            }
            Flow::Continue
        }
    }

    /// Regression test for case files that differed from run to run
    /// (issue 22: chunks were closed once per wall-clock second, so a run
    /// longer than a second put its chunk boundaries wherever the clock
    /// was). The same run recorded twice, once with a 1.2 s stall in the
    /// middle, gives the same bytes: the oracle is the first file.
    #[test]
    fn a_recording_is_the_same_bytes_however_long_its_steps_took() {
        let record = |pause: Duration, name: &str| {
            let path = scratch(name);
            let recorder = CrashSafeRecorder::create(
                &path,
                &RecordOptions::default(),
                &RunMetadata::default(),
            )
            .unwrap()
            .with_flush(FlushPolicy::ElementSteps(4 * 8));
            let mut run = OfflineRun::new(sim(), CommandSchedule::default(), 20)
                .with_recorder(Some(recorder));
            assert!(matches!(
                run.run(&mut SlowAtStep10(pause)).unwrap(),
                RunEnd::Completed
            ));
            run.finish().unwrap();
            let bytes = std::fs::read(&path).unwrap();
            let _ = std::fs::remove_file(&path);
            bytes
        };
        let fast = record(Duration::ZERO, "fast.mcap");
        let slow = record(Duration::from_millis(1200), "slow.mcap");
        assert!(
            fast == slow,
            "{} and {} bytes differ",
            fast.len(),
            slow.len()
        );
    }

    /// An observer sees the initial state, then every step's state with
    /// its info; each command with the core's verdict, before the step the
    /// contract names.
    #[test]
    fn the_loop_hands_the_observer_states_and_commands_in_order() {
        #[derive(Default)]
        struct Log(Vec<String>);
        impl RunObserver for Log {
            fn state(&mut self, snap: &Snapshot, info: Option<&StepInfo>) -> Flow {
                self.0
                    .push(format!("state {} {}", snap.step, info.is_some()));
                Flow::Continue
            }
            fn command(
                &mut self,
                c: &ScheduledCommand,
                outcome: &Result<CommandOutcome, CommandRefusal>,
            ) {
                let verdict = match outcome {
                    Ok(CommandOutcome::Applied { .. }) => "applied",
                    Ok(CommandOutcome::Clamped { .. }) => "clamped",
                    Err(_) => "refused",
                };
                self.0
                    .push(format!("command {} {verdict}", c.command.value()));
            }
        }
        let h = 10_000_000;
        let schedule = CommandSchedule::new(vec![
            ScheduledCommand {
                log_time: 0,
                command: Command::Speed(0.1),
            },
            ScheduledCommand {
                log_time: h + 1,
                command: Command::Speed(f64::NAN),
            },
            ScheduledCommand {
                log_time: 2 * h,
                command: Command::Speed(9.0),
            },
        ]);
        let mut run = OfflineRun::new(sim(), schedule, 3);
        let mut log = Log::default();
        assert!(matches!(run.run(&mut log).unwrap(), RunEnd::Completed));
        assert_eq!(
            log.0,
            [
                "state 0 false",
                "command 0.1 applied",
                "state 1 true",
                "state 2 true",
                "command NaN refused",
                "command 9 clamped",
                "state 3 true",
            ]
        );
        let totals = run.totals();
        assert_eq!((totals.commands_applied, totals.commands_refused), (3, 1));
    }
}
