//! The live view of an offline run: a [`LiveServer`] as the run's
//! [`LiveSink`]. It keeps the states the run's recording rate keeps (the
//! recorder's own [`StateSampler`]), so that the stream is the recording
//! of the same run, message for message and in its order. It encodes no
//! state itself: the run fills and encodes each state's messages once
//! ([`crate::wire::PublishedStep`]) and hands the same bytes to its
//! recorder and here ([`LiveServer::publish_step`]).

use crate::wire::Topic;
use std::sync::{Arc, Mutex};

use super::{LiveCounts, LiveServer};
use crate::core::Snapshot;
use crate::record::{RecordEvery, StateSampler};
use crate::run::{Command, LiveSink};
use crate::wire::{sim_time_nanos, StepEncoding};

/// A live server fed by an offline run; shared so that the front end can
/// read its counts and stop it after the run.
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

    fn wants_state(&self, snap: &Snapshot, last: bool) -> bool {
        let inner = self.inner();
        inner.server.is_some()
            && if last {
                inner.sampler.is_final_due(snap)
            } else {
                inner.sampler.is_due(snap)
            }
    }

    fn state(&mut self, snap: &Snapshot, step: &StepEncoding) {
        let mut inner = self.inner();
        let ViewInner {
            server, sampler, ..
        } = &mut *inner;
        let Some(server) = server.as_mut() else {
            return;
        };
        server.publish_step(sim_time_nanos(snap.time), step);
        sampler.taken(snap);
    }

    fn static_frames(&mut self, time: f64, msg: &crate::wire::TFMessage) {
        let mut inner = self.inner();
        let ViewInner { server, error, .. } = &mut *inner;
        if let Some(s) = server.as_mut() {
            if let Err(e) = s.publish_message(Topic::TfStatic, sim_time_nanos(time), msg) {
                error.get_or_insert(e.to_string());
            }
        }
    }

    fn received(&mut self, out: &mut Vec<Command>) {
        if let Some(s) = self.inner().server.as_ref() {
            s.take_commands(out);
        }
    }
}
