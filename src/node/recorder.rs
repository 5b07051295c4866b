//! The node's recording, through the shared MCAP recorder
//! ([`crate::record::Recorder`]): every message published, with the very
//! bytes that went on the wire ([`StepEncoding`], encoded once for the
//! recorder, the live view and DDS), and every command handed to the core, at the
//! simulated time of the step boundary where it was applied (log time =
//! publish time = that simulated time, as everything else in the file).
//! Topics carry the node's names (namespace and remaps applied) and the QoS
//! of the topic table ([`crate::wire::topics`]), as the node offers them.

use std::path::Path;

use crate::record::{RecordError, RecordOptions, Recorder, RunMetadata};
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
    /// received), applied at `time`.
    pub fn command(&mut self, speed: f64, time: f64) -> Result<(), RecordError> {
        self.rec.write_command(time, speed)
    }

    /// A `~/deploy_to` goal as handed to the core at `time`.
    pub fn length_goal(
        &mut self,
        goal: &crate::wire::LengthGoal,
        time: f64,
    ) -> Result<(), RecordError> {
        self.rec.write_length_goal(time, goal)
    }

    /// A `~/deploy_to` cancel whose brake (a 0 m/s command, recorded with
    /// [`NodeRecorder::command`]) was handed to the core at `time`.
    pub fn goal_cancel(
        &mut self,
        cancel: &crate::wire::GoalCancel,
        time: f64,
    ) -> Result<(), RecordError> {
        self.rec.write_goal_cancel(time, cancel)
    }

    /// A hub rate command as handed to the core, applied at `time`.
    pub fn hub_rate_command(&mut self, rate: f64, time: f64) -> Result<(), RecordError> {
        self.rec.write_hub_rate_command(time, rate)
    }

    /// The static transform published at the start.
    pub fn tf_static(
        &mut self,
        msg: &crate::wire::TFMessage,
        time: f64,
    ) -> Result<(), RecordError> {
        self.rec.write_tf_static(time, msg)
    }

    /// A `/diagnostics` message, at simulated time `time`.
    pub fn diagnostics(
        &mut self,
        msg: &crate::wire::DiagnosticArray,
        time: f64,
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
