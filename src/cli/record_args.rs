//! `simulate --out FILE.mcap`: the recording options and the glue between
//! the simulate loop and the [`Recorder`].
//!
//! The simulate command flattens [`RecordArgs`] into its arguments, calls
//! [`RecordArgs::open`] before the first step (so an unwritable path fails
//! before any work), [`RunRecorder::on_step`] after every step, and
//! [`RunRecorder::finish`] at the end or when [`StopFlag::is_raised`]
//! (SIGINT/SIGTERM) is seen.

use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use boomsim::core::Snapshot;
use boomsim::record::{
    RecordError, RecordEvery, RecordOptions, RecordSummary, Recorder, RunMetadata,
};

/// Recording options of `simulate`.
#[derive(Debug, Clone, PartialEq, clap::Args)]
pub struct RecordArgs {
    /// Record the run to this MCAP file (rosbag2 form: `ros2 bag info`,
    /// Foxglove, Python `mcap`/`rosbags` read it). Created or truncated
    /// before the simulation starts.
    #[arg(long, value_name = "FILE.mcap")]
    pub out: Option<PathBuf>,
    /// Record every K-th step (K >= 1; the first and last state are always
    /// recorded).
    #[arg(long, value_name = "K", conflicts_with = "record_interval")]
    pub record_every: Option<u64>,
    /// Record at most once per this much simulated time [s] (> 0), instead
    /// of every K-th step.
    #[arg(long, value_name = "SECONDS")]
    pub record_interval: Option<f64>,
    /// Target uncompressed chunk size [bytes]; a crash loses at most the
    /// open chunk (and chunks are also closed once per wall-clock second).
    #[arg(long, value_name = "BYTES", default_value_t = 1 << 20, hide = true)]
    pub chunk_size: u64,
}

impl Default for RecordArgs {
    fn default() -> Self {
        RecordArgs {
            out: None,
            record_every: None,
            record_interval: None,
            chunk_size: 1 << 20,
        }
    }
}

impl RecordArgs {
    pub fn options(&self) -> RecordOptions {
        let every = match (self.record_every, self.record_interval) {
            (_, Some(dt)) => RecordEvery::SimSeconds(dt),
            (Some(k), None) => RecordEvery::Steps(k),
            (None, None) => RecordEvery::Steps(1),
        };
        RecordOptions {
            every,
            chunk_size: self.chunk_size,
        }
    }

    /// Opens the recording if `--out` was given. `config_toml` is the exact
    /// effective configuration text, `config_source` where it came from.
    pub fn open(
        &self,
        config_toml: &str,
        config_source: &str,
    ) -> Result<Option<RunRecorder>, RecordError> {
        let Some(path) = &self.out else {
            return Ok(None);
        };
        let run = RunMetadata {
            config_toml: config_toml.to_string(),
            config_source: config_source.to_string(),
        };
        let recorder = Recorder::create(path, &self.options(), &run)?;
        Ok(Some(RunRecorder {
            recorder,
            last_flush: Instant::now(),
            last_command: None,
        }))
    }
}

/// A recorder driven by the simulate loop.
pub struct RunRecorder {
    recorder: Recorder,
    last_flush: Instant,
    last_command: Option<f64>,
}

impl RunRecorder {
    /// Records the step (at the recording rate), the commanded speed
    /// whenever it changes (the first one too), and closes the chunk once
    /// per wall-clock second.
    pub fn on_step(&mut self, snap: &Snapshot) -> Result<(), RecordError> {
        if self.last_command != Some(snap.commanded_speed) {
            self.recorder
                .write_command(snap.time, snap.commanded_speed)?;
            self.last_command = Some(snap.commanded_speed);
        }
        self.recorder.write_step(snap)?;
        if self.last_flush.elapsed() >= Duration::from_secs(1) {
            self.recorder.flush()?;
            self.last_flush = Instant::now();
        }
        Ok(())
    }

    /// Records `last` (unless already recorded) and writes summary and footer.
    pub fn finish(mut self, last: Option<&Snapshot>) -> Result<RecordSummary, RecordError> {
        if let Some(last) = last {
            self.recorder.write_final(last)?;
        }
        self.recorder.finish()
    }

    pub fn file(&self) -> &str {
        self.recorder.file()
    }
}

/// Raised by SIGINT or SIGTERM; a second signal of either kind ends the
/// process at once (exit status 1) as if no handler were installed.
#[derive(Debug, Clone)]
pub struct StopFlag(Arc<AtomicBool>);

impl StopFlag {
    pub fn install() -> std::io::Result<StopFlag> {
        use signal_hook::consts::{SIGINT, SIGTERM};
        let flag = Arc::new(AtomicBool::new(false));
        for sig in [SIGINT, SIGTERM] {
            // Order matters: the conditional shutdown sees the flag before
            // this signal raises it, so only a second signal exits.
            signal_hook::flag::register_conditional_shutdown(sig, 1, Arc::clone(&flag))?;
            signal_hook::flag::register(sig, Arc::clone(&flag))?;
        }
        Ok(StopFlag(flag))
    }

    pub fn is_raised(&self) -> bool {
        self.0.load(Ordering::Relaxed)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::Parser;

    #[derive(Debug, Parser)]
    struct Cmd {
        #[command(flatten)]
        rec: RecordArgs,
    }

    #[test]
    fn record_every_and_interval_parse_to_options() {
        let c = Cmd::try_parse_from(["x", "--out", "a.mcap", "--record-every", "5"]).unwrap();
        assert_eq!(
            c.rec,
            RecordArgs {
                out: Some("a.mcap".into()),
                record_every: Some(5),
                record_interval: None,
                chunk_size: 1 << 20
            }
        );
        assert_eq!(c.rec.options().every, RecordEvery::Steps(5));
        let c = Cmd::try_parse_from(["x", "--record-interval", "0.01"]).unwrap();
        assert_eq!(c.rec.options().every, RecordEvery::SimSeconds(0.01));
        assert!(
            Cmd::try_parse_from(["x", "--record-every", "2", "--record-interval", "1"]).is_err()
        );
    }
}
