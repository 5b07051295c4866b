//! The node's recording, through the shared MCAP recorder
//! ([`crate::record::Recorder`]): every message published, with the very
//! bytes that went on the wire ([`StepEncoding`], encoded once for the
//! recorder, the live view and DDS), and every command handed to the core, at the
//! simulated time of the step boundary where it was applied (log time =
//! publish time = that simulated time, as everything else in the file).
//! Topics carry the node's names (namespace and remaps applied) and the QoS
//! of the topic table ([`crate::wire::topics`]), as the node offers them.

use std::path::Path;
use std::time::{Duration, Instant};

use crate::record::{RecordError, RecordOptions, Recorder, RunMetadata};
use crate::run::Command;
use crate::wire::{sim_time_nanos, StepEncoding, Topic, TopicNames};

/// An open recording of a node run.
pub struct NodeRecorder {
    rec: Recorder,
}

impl NodeRecorder {
    /// Creates `path` (fails at once if it cannot be written) and registers
    /// the node's topics with the QoS the node offers on them.
    pub fn create(
        path: &Path,
        topics: &TopicNames,
        run: &RunMetadata,
    ) -> Result<NodeRecorder, RecordError> {
        let mut rec = Recorder::create(path, &RecordOptions::default(), run)?;
        rec.add_topics(topics)?;
        Ok(NodeRecorder { rec })
    }

    /// A command as handed to the core (refused and clamped ones as
    /// received) at simulated time `time`, on its topic.
    pub fn command(&mut self, time: f64, command: Command) -> Result<(), RecordError> {
        match command {
            Command::Speed(speed) => self.rec.write_command(time, speed),
            Command::HubRate(rate) => self.rec.write_hub_rate_command(time, rate),
        }
    }

    /// A `~/deploy_to` goal as handed to the core at `time`.
    pub fn length_goal(
        &mut self,
        time: f64,
        goal: &crate::wire::LengthGoal,
    ) -> Result<(), RecordError> {
        self.rec.write_length_goal(time, goal)
    }

    /// A `~/deploy_to` cancel whose brake (a 0 m/s command, recorded with
    /// [`NodeRecorder::command`]) was handed to the core at `time`.
    pub fn goal_cancel(
        &mut self,
        time: f64,
        cancel: &crate::wire::GoalCancel,
    ) -> Result<(), RecordError> {
        self.rec.write_goal_cancel(time, cancel)
    }

    /// The static transform published at the start.
    pub fn tf_static(
        &mut self,
        time: f64,
        msg: &crate::wire::TFMessage,
    ) -> Result<(), RecordError> {
        self.rec.write_tf_static(time, msg)
    }

    /// A `/diagnostics` message, at simulated time `time`.
    pub fn diagnostics(
        &mut self,
        time: f64,
        msg: &crate::wire::DiagnosticArray,
    ) -> Result<(), RecordError> {
        self.rec
            .write_topic(Topic::Diagnostics, sim_time_nanos(time), msg)
    }

    /// Everything published at one tick.
    pub fn tick(&mut self, out: &StepEncoding, time: f64) -> Result<(), RecordError> {
        self.rec.write_step_encoding(sim_time_nanos(time), out)
    }

    pub fn flush(&mut self) -> Result<(), RecordError> {
        self.rec.flush()
    }

    /// Writes the summary and footer; returns the number of messages.
    pub fn finish(self) -> Result<u64, RecordError> {
        self.rec.finish().map(|s| s.message_count)
    }
}

/// How often the node's recording closes its open chunk, in wall time (a
/// killed node loses at most this much of its run).
pub const FLUSH_EVERY: Duration = Duration::from_millis(500);

/// The recording as the node's loop holds it: the recorder while it
/// works, the first failure of a write (the recorder poisons itself after
/// one; the node then goes on without it), a flush every [`FLUSH_EVERY`].
pub(super) struct NodeRecording {
    recorder: Option<NodeRecorder>,
    error: Option<RecordError>,
    /// The file, as the failure names it.
    path: String,
    /// Why the recording stopped before the end, with the time it did.
    failure: Option<String>,
    last_flush: Instant,
}

impl NodeRecording {
    pub(super) fn new(recorder: Option<NodeRecorder>, path: String, now: Instant) -> Self {
        NodeRecording {
            recorder,
            error: None,
            path,
            failure: None,
            last_flush: now,
        }
    }

    /// Writes with the recorder, if there still is one; the first failure
    /// is kept for [`NodeRecording::housekeeping`].
    pub(super) fn write(
        &mut self,
        write: impl FnOnce(&mut NodeRecorder) -> Result<(), RecordError>,
    ) {
        if let Some(r) = self.recorder.as_mut() {
            if let Err(e) = write(r) {
                self.error.get_or_insert(e);
            }
        }
    }

    /// The flush, when due; after a failure (at simulated time `time`,
    /// about), the recorder dropped and what to say about it.
    pub(super) fn housekeeping(&mut self, now: Instant, time: f64) -> Option<String> {
        if now.duration_since(self.last_flush) >= FLUSH_EVERY {
            self.last_flush = now;
            self.write(NodeRecorder::flush);
        }
        let failure = self.take_failure(time)?;
        self.recorder = None;
        Some(failure)
    }

    /// The failure kept, said as the summary says it (and kept for it).
    fn take_failure(&mut self, time: f64) -> Option<String> {
        let e = self.error.take()?;
        let failure = format!(
            "recording to {} stopped at t = {time:.6} s: {}",
            self.path,
            crate::error_text(&e)
        );
        self.failure.get_or_insert(failure.clone());
        Some(failure)
    }

    /// Finishes the recording: the messages in it (0 without one) and why
    /// it stopped before the end, if it did.
    pub(super) fn finish(mut self, time: f64) -> Result<(u64, Option<String>), RecordError> {
        let messages = match self.recorder.take() {
            Some(r) => r.finish()?,
            None => 0,
        };
        // A failure at the last boundaries, after the last housekeeping.
        let _ = self.take_failure(time);
        Ok((messages, self.failure))
    }
}
