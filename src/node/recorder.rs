//! The node's recording, through the shared MCAP recorder
//! ([`crate::record::Recorder`]): every message published, with the very
//! structs that went on the wire, and every command received, at the
//! simulated time of the step boundary where it was applied (log time =
//! publish time = that simulated time, as everything else in the file).

use std::path::Path;

use crate::record::{Qos, RecordError, RecordOptions, Recorder, RunMetadata};
use crate::wire::{
    self, sim_time_nanos, BoomState, Clock, Float64, Path as PathMsg, PoseStamped, TFMessage,
};

use super::dds::{Outgoing, TopicNames};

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
        // What the node offers (see `node::dds`): reliable, volatile, depth 10.
        let qos = Qos::DEFAULT;
        rec.add_topic::<Clock>(&topics.clock, qos)?;
        rec.add_topic::<TFMessage>(&topics.tf, qos)?;
        rec.add_topic::<PoseStamped>(&topics.tip_pose, qos)?;
        rec.add_topic::<PathMsg>(&topics.shape, qos)?;
        rec.add_topic::<BoomState>(&topics.state, qos)?;
        rec.add_topic::<Float64>(&topics.deploy_speed, qos)?;
        Ok(NodeRecorder {
            rec,
            topics: topics.clone(),
        })
    }

    /// A command as received (refused ones included), applied at `time`.
    pub fn command(&mut self, speed: f64, time: f64) -> Result<(), RecordError> {
        self.rec.write(
            &self.topics.deploy_speed,
            sim_time_nanos(time),
            &wire::deploy_speed(speed),
        )
    }

    /// Everything published at one tick.
    pub fn tick(&mut self, out: &Outgoing, time: f64) -> Result<(), RecordError> {
        let t = sim_time_nanos(time);
        let topics = &self.topics;
        self.rec.write(&topics.clock, t, &out.clock)?;
        self.rec.write(&topics.tf, t, &out.tf)?;
        self.rec.write(&topics.tip_pose, t, &out.tip_pose)?;
        self.rec.write(&topics.shape, t, &out.shape)?;
        self.rec.write(&topics.state, t, &out.state)
    }

    pub fn flush(&mut self) -> Result<(), RecordError> {
        self.rec.flush()
    }

    /// Writes the summary and footer; returns the number of messages.
    pub fn finish(self) -> Result<u64, RecordError> {
        self.rec.finish().map(|s| s.message_count)
    }
}
