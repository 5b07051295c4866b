//! The outputs of a run, offline or the node's, held in one place: the
//! recording ([`RunRecording`], with its failure policy), the live sink
//! ([`LiveSink`]) and the messages of the last state handed out with
//! their encoding ([`PublishedStep`]), so that what goes out of a run is
//! written once for both kinds:
//!
//! * a publication tick ([`RunOutputs::tick`]): the state's messages
//!   filled and encoded once when the recording or the live sink keeps it
//!   ([`Tick`]: the one state-recording rule of [`super::step_loop`]),
//!   then the same bytes recorded and shown; the node, which publishes
//!   every tick on DDS as well, fills first ([`RunOutputs::fill`]) and
//!   hands the bytes out after its goals' feedback read the messages
//!   ([`RunOutputs::hand_out`]);
//! * each command as handed to the core at a boundary
//!   ([`RunOutputs::command`]): recorded at the boundary's simulated time,
//!   then shown live (the replay contract of [`super::step_loop`]);
//! * `/tf_static` once at the start, the node's goals, cancels and
//!   `/diagnostics`;
//! * the recording's flush policy and a failure said
//!   ([`RunOutputs::housekeeping`]).
//!
//! Every write goes through the recording's one call
//! ([`RunRecording::write`]) and its result is handed on with `?`: an
//! offline run ends with it, the node's never comes back.
//!
//! What the boundary hands to the core is still each run's own: an
//! offline run's schedule (with its totals and its observer's verdicts)
//! and inbox through [`super::Inbox::hand_over`], the node's inbox through
//! [`super::driver::Driver::apply_commands`] (the watchdog, the brake,
//! the verdicts' log lines); both hand each command here as they hand it
//! over.

use crate::core::Snapshot;
use crate::record::{RecordError, RecordSummary};
use crate::wire::{MarkerStyle, PublishedStep, StepEncoding, StepMessages};

use super::inbox::Command;
use super::recording::{RunRecording, Tick};
use super::LiveSink;

/// The outputs of a run (see the module docs).
pub struct RunOutputs {
    recording: RunRecording,
    live: Option<Box<dyn LiveSink>>,
    /// The messages of the last state handed out and their encoding,
    /// refilled in place.
    out: PublishedStep,
}

impl RunOutputs {
    /// The outputs of a run recorded by `recording`, shown on `live`, its
    /// markers drawn in `style`.
    pub fn new(
        recording: RunRecording,
        live: Option<Box<dyn LiveSink>>,
        style: MarkerStyle,
    ) -> RunOutputs {
        RunOutputs {
            recording,
            live,
            out: PublishedStep::with_style(style),
        }
    }

    /// Records by `recording` from now on.
    pub fn set_recording(&mut self, recording: RunRecording) {
        self.recording = recording;
    }

    /// Shows on `live` from now on.
    pub fn set_live(&mut self, live: Option<Box<dyn LiveSink>>) {
        self.live = live;
    }

    /// The file recorded to, while there is a recorder.
    pub fn file(&self) -> Option<&str> {
        self.recording.file()
    }

    /// Whether the run is recorded or shown live (each of its states is
    /// then handed out).
    pub fn has_any(&self) -> bool {
        self.recording.is_on() || self.live.is_some()
    }

    /// The messages of the last state filled.
    pub fn messages(&self) -> &StepMessages {
        &self.out.messages
    }

    /// Their encoding, the bytes recorded, shown and published.
    pub fn encoding(&self) -> &StepEncoding {
        &self.out.encoding
    }

    /// Fills the messages of `snap` and encodes them once.
    pub fn fill(&mut self, snap: &Snapshot) {
        self.out.fill(snap);
    }

    /// A publication tick: the state `snap` handed out as `tick`, its
    /// messages filled and encoded once if the recording or the live sink
    /// keeps it, then recorded and shown ([`RunOutputs::hand_out`]).
    pub fn tick(&mut self, snap: &Snapshot, tick: Tick) -> Result<(), RecordError> {
        let live = self.live.as_ref().is_some_and(|l| l.wants(snap, tick));
        if self.recording.wants(snap, tick) || live {
            self.out.fill(snap);
        }
        self.hand_out(snap, tick)
    }

    /// The messages last filled, those of `snap` ([`RunOutputs::fill`]),
    /// handed out as `tick`: recorded, then shown, each if it keeps them.
    pub fn hand_out(&mut self, snap: &Snapshot, tick: Tick) -> Result<(), RecordError> {
        let step = &self.out.encoding;
        self.recording
            .write(|r| r.tick(snap, tick, step).map(drop))?;
        if let Some(live) = self.live.as_mut() {
            live.tick(snap, tick, step);
        }
        Ok(())
    }

    /// The messages last filled, those of `snap`, shown live but not
    /// recorded: the node's held state, which is not a tick.
    pub fn show_held(&mut self, snap: &Snapshot) {
        if let Some(live) = self.live.as_mut() {
            live.held(snap, &self.out.encoding);
        }
    }

    /// A command handed to the core at simulated time `time` \[s\], raw as
    /// handed over: recorded, then shown.
    pub fn command(&mut self, time: f64, command: Command) -> Result<(), RecordError> {
        self.recording.write(|r| r.command(time, command))?;
        if let Some(live) = self.live.as_mut() {
            live.command(time, command);
        }
        Ok(())
    }

    /// The run's static transform at simulated time `time` \[s\], once at
    /// the start: recorded, then shown.
    pub fn static_frames(
        &mut self,
        time: f64,
        msg: &crate::wire::TFMessage,
    ) -> Result<(), RecordError> {
        self.recording.write(|r| r.static_frames(time, msg))?;
        if let Some(live) = self.live.as_mut() {
            live.static_frames(time, msg);
        }
        Ok(())
    }

    /// A length goal handed to the core at simulated time `time` \[s\]:
    /// recorded.
    pub fn length_goal(
        &mut self,
        time: f64,
        goal: &crate::wire::LengthGoal,
    ) -> Result<(), RecordError> {
        self.recording.write(|r| r.length_goal(time, goal))
    }

    /// A `~/deploy_to` cancel whose brake was handed to the core at
    /// simulated time `time` \[s\]: recorded.
    pub fn goal_cancel(
        &mut self,
        time: f64,
        cancel: &crate::wire::GoalCancel,
    ) -> Result<(), RecordError> {
        self.recording.write(|r| r.goal_cancel(time, cancel))
    }

    /// The node's `/diagnostics` at simulated time `time` \[s\]: recorded,
    /// then shown.
    pub fn diagnostics(
        &mut self,
        time: f64,
        msg: &crate::wire::DiagnosticArray,
    ) -> Result<(), RecordError> {
        self.recording.write(|r| r.diagnostics(time, msg))?;
        if let Some(live) = self.live.as_mut() {
            live.diagnostics(time, msg);
        }
        Ok(())
    }

    /// A run-time parameter set, shown in the live view's list.
    pub fn parameter_set(&mut self, name: &str, value: f64) {
        if let Some(live) = self.live.as_mut() {
            live.parameter_set(name, value);
        }
    }

    /// Whether there is a live sink (a source of outside commands).
    pub fn has_live(&self) -> bool {
        self.live.is_some()
    }

    /// The commands the live sink received since the last call, into
    /// `out` in arrival order.
    pub fn received(&mut self, out: &mut Vec<Command>) {
        if let Some(live) = self.live.as_mut() {
            live.received(out);
        }
    }

    /// `element_steps` of work done: the recording's flush when its policy
    /// says so, and a failure of a run that goes on said
    /// ([`RunRecording::housekeeping`]).
    pub fn housekeeping(
        &mut self,
        element_steps: u64,
        time: f64,
    ) -> Result<Option<String>, RecordError> {
        self.recording.housekeeping(element_steps, time)
    }

    /// Finishes the recording ([`RunRecording::finish`]).
    pub fn finish(self, time: f64) -> Result<(Option<RecordSummary>, Option<String>), RecordError> {
        self.recording.finish(time)
    }
}
