//! The node's recording as its loop holds it: the run's one recorder
//! ([`CrashSafeRecorder::create_for_node`]: every message published, with
//! the very bytes that went on the wire, every command handed to the core
//! at the simulated time of the boundary where it was handed over, the
//! wall-clock [`crate::run::FlushPolicy`]), and the first failure of a
//! write: the recorder poisons itself after one, and the node then goes on
//! publishing without it.

use crate::record::RecordError;
use crate::run::CrashSafeRecorder;

/// The recorder while it works and why it stopped (see the module docs).
pub(super) struct NodeRecording {
    recorder: Option<CrashSafeRecorder>,
    error: Option<RecordError>,
    /// The file, as the failure names it.
    path: String,
    /// Why the recording stopped before the end, with the time it did.
    failure: Option<String>,
}

impl NodeRecording {
    pub(super) fn new(recorder: Option<CrashSafeRecorder>, path: String) -> Self {
        NodeRecording {
            recorder,
            error: None,
            path,
            failure: None,
        }
    }

    /// Writes with the recorder, if there still is one; the first failure
    /// is kept for [`NodeRecording::housekeeping`].
    pub(super) fn write(
        &mut self,
        write: impl FnOnce(&mut CrashSafeRecorder) -> Result<(), RecordError>,
    ) {
        if let Some(r) = self.recorder.as_mut() {
            if let Err(e) = write(r) {
                self.error.get_or_insert(e);
            }
        }
    }

    /// A step of `elements` elements was run: the flush, when its policy
    /// says so; after a failure (at simulated time `time`, about), the
    /// recorder dropped and what to say about it.
    pub(super) fn housekeeping(&mut self, elements: usize, time: f64) -> Option<String> {
        self.write(|r| r.worked(elements.max(1) as u64));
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
            Some(r) => r.finish(None)?.message_count,
            None => 0,
        };
        // A failure at the last boundaries, after the last housekeeping.
        let _ = self.take_failure(time);
        Ok((messages, self.failure))
    }
}
