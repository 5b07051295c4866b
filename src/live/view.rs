//! The live view of a run, offline or the node's: a [`LiveServer`] as the
//! run's one [`LiveSink`]. It keeps the states the run's recording rate
//! keeps (the recorder's own [`StateSampler`], by the same rule of
//! [`Tick`]: the node's keeps every tick, its reset forced), so that the
//! stream is the recording of the same run, message for message and in
//! its order; the node's held state, not a tick, is shown whatever the
//! rate ([`LiveSink::held`]). It encodes no
//! state itself: the run fills and encodes each state's messages once
//! ([`crate::wire::PublishedStep`]) and hands the same bytes to its
//! recorder and here ([`LiveServer::publish_step`]).

use crate::wire::Topic;
use std::sync::{Arc, Mutex};

use super::{LiveCounts, LiveParameter, LiveServer};
use crate::core::Snapshot;
use crate::record::{RecordEvery, StateSampler};
use crate::run::{Command, LiveSink, Tick};
use crate::wire::{sim_time_nanos, StepEncoding};

/// A live server fed by a run; shared so that the front end (or the node)
/// can read its counts and stop it after the run.
#[derive(Clone)]
pub struct LiveView(Arc<Mutex<ViewInner>>);

struct ViewInner {
    server: Option<LiveServer>,
    sampler: StateSampler,
    /// The first message that could not be encoded (it is then skipped).
    error: Option<String>,
}

impl LiveView {
    /// Streams `server` the states `every` keeps.
    pub fn new(server: LiveServer, every: RecordEvery) -> LiveView {
        LiveView(Arc::new(Mutex::new(ViewInner {
            server: Some(server),
            sampler: StateSampler::new(every),
            error: None,
        })))
    }

    fn inner(&self) -> std::sync::MutexGuard<'_, ViewInner> {
        self.0.lock().unwrap_or_else(|p| p.into_inner())
    }

    /// The run's sink (a handle on the same view).
    pub fn sink(&self) -> Box<dyn LiveSink> {
        Box::new(self.clone())
    }

    /// Client input so far.
    pub fn counts(&self) -> LiveCounts {
        self.inner()
            .server
            .as_ref()
            .map_or_else(LiveCounts::default, LiveServer::counts)
    }

    /// The first encoding failure, if any.
    pub fn error(&self) -> Option<String> {
        self.inner().error.clone()
    }

    /// Sends `msg` on `topic` at simulated time `time` \[s\] (a message
    /// that is not a step's), the first failure kept.
    fn message<M: crate::wire::RosMessage>(&self, topic: Topic, time: f64, msg: &M) {
        let mut inner = self.inner();
        let ViewInner { server, error, .. } = &mut *inner;
        if let Some(s) = server.as_mut() {
            if let Err(e) = s.publish_message(topic, sim_time_nanos(time), msg) {
                error.get_or_insert(e.to_string());
            }
        }
    }

    /// Stops the server (waiting at most `grace` for its tasks).
    pub fn stop(&self, grace: std::time::Duration) {
        let server = self.inner().server.take();
        if let Some(s) = server {
            s.stop(grace);
        }
    }
}

impl LiveSink for LiveView {
    fn command(&mut self, time: f64, command: Command) {
        let mut inner = self.inner();
        let ViewInner { server, error, .. } = &mut *inner;
        if let Some(s) = server.as_mut() {
            if let Err(e) = s.publish_command(sim_time_nanos(time), command) {
                error.get_or_insert(e.to_string());
            }
        }
    }

    fn wants(&self, snap: &Snapshot, tick: Tick) -> bool {
        let inner = self.inner();
        inner.server.is_some()
            && match tick {
                Tick::Sampled => inner.sampler.is_due(snap),
                Tick::Last => inner.sampler.is_final_due(snap),
                Tick::Forced => true,
            }
    }

    fn tick(&mut self, snap: &Snapshot, tick: Tick, step: &StepEncoding) {
        if !self.wants(snap, tick) {
            return;
        }
        let mut inner = self.inner();
        let ViewInner {
            server, sampler, ..
        } = &mut *inner;
        if let Some(server) = server.as_mut() {
            server.publish_step(sim_time_nanos(snap.time), step);
            sampler.taken(snap);
        }
    }

    fn held(&mut self, snap: &Snapshot, step: &StepEncoding) {
        if let Some(server) = self.inner().server.as_mut() {
            server.publish_step(sim_time_nanos(snap.time), step);
        }
    }

    fn diagnostics(&mut self, time: f64, msg: &crate::wire::DiagnosticArray) {
        self.message(Topic::Diagnostics, time, msg);
    }

    fn parameter_set(&mut self, name: &str, value: f64) {
        if let Some(server) = self.inner().server.as_ref() {
            server.update_parameter(name, &LiveParameter::Float(value));
        }
    }

    fn static_frames(&mut self, time: f64, msg: &crate::wire::TFMessage) {
        self.message(Topic::TfStatic, time, msg);
    }

    fn received(&mut self, out: &mut Vec<Command>) {
        if let Some(s) = self.inner().server.as_ref() {
            s.take_commands(out);
        }
    }
}
