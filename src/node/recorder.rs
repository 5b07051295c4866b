//! The node's recording, through the shared MCAP recorder
//! ([`crate::record::Recorder`]): every message published, with the very
//! structs that went on the wire ([`StepMessages`], recorded before they
//! are handed to DDS), and every command handed to the core, at the
//! simulated time of the step boundary where it was applied (log time =
//! publish time = that simulated time, as everything else in the file).
//! Topics carry the node's names (namespace and remaps applied) and the QoS
//! of the topic table ([`crate::wire::topics`]), as the node offers them.

use std::path::Path;

use crate::record::{RecordError, RecordOptions, Recorder, RunMetadata};
use crate::run::Command;
use crate::wire::{sim_time_nanos, StepMessages, TopicNames};

/// An open recording of a node run.
pub struct NodeRecorder {
    rec: Recorder,
    topics: TopicNames,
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
        Ok(NodeRecorder {
            rec,
            topics: topics.clone(),
        })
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
            .write(&self.topics.diagnostics, sim_time_nanos(time), msg)
    }

    /// Everything published at one tick.
    pub fn tick(&mut self, out: &StepMessages, time: f64) -> Result<(), RecordError> {
        self.rec
            .write_messages(&self.topics, sim_time_nanos(time), out)
    }

    pub fn flush(&mut self) -> Result<(), RecordError> {
        self.rec.flush()
    }

    /// Writes the summary and footer; returns the number of messages.
    pub fn finish(self) -> Result<u64, RecordError> {
        self.rec.finish().map(|s| s.message_count)
    }
}
