//! What `simulate` and `replay` share: an offline run started from the
//! command line (its recording opened, Ctrl-C handled, its live view and
//! progress bar), run to its end, and the lines both print about it.

use std::io::Write as _;

use anyhow::Context;

use boomsim::config::LoadedConfig;
use boomsim::core::Simulation;
use boomsim::live::{LiveCounts, LiveParameter, LiveView};
use boomsim::record::{RecordEvery, RecordSummary};
use boomsim::run::{CommandSchedule, OfflineRun, RunEnd, RunObserver, RunTotals, StopFlag};
use boomsim::wire::TopicNames;

use super::live_args::{config_parameters, LiveArgs};
use super::record_args::RecordArgs;

/// How an offline run is started.
pub struct OfflineStart<'a> {
    /// The command (`simulate`, `replay`), as the live view names its server.
    pub what: &'static str,
    pub cfg: &'a LoadedConfig,
    pub record: &'a RecordArgs,
    /// The recording rate when no `--record-*` flag is given (a replay's
    /// recorded rate).
    pub stored_rate: Option<RecordEvery>,
    pub live: &'a LiveArgs,
    /// Whether the live view takes commands from the GUI.
    pub accepts_commands: bool,
    /// The live view's parameter that names where the run comes from.
    pub source: (&'static str, String),
}

/// A started offline run, its live view and its progress bar.
pub struct Started {
    pub run: OfflineRun,
    pub live: Option<LiveView>,
    bar: indicatif::ProgressBar,
}

impl OfflineStart<'_> {
    /// Opens the recording (`--out`), installs the SIGINT/SIGTERM handler,
    /// starts the live view if asked and builds the run of `steps` steps.
    pub fn start(&self, schedule: CommandSchedule, steps: u64) -> anyhow::Result<Started> {
        let cfg = self.cfg;
        let recording = self
            .record
            .open(&cfg.toml_text, &cfg.source, self.stored_rate)
            .context("--out")?;
        let stop = StopFlag::install().context("installing the SIGINT/SIGTERM handler")?;
        let sim = cfg.simulation()?;
        let rtf = self.live.real_time_factor();
        let (source_key, source) = &self.source;
        let live = self
            .live
            .start(
                self.what,
                &TopicNames::default(),
                self.accepts_commands,
                config_parameters(
                    &cfg.toml_text,
                    vec![
                        (source_key.to_string(), LiveParameter::Text(source.clone())),
                        ("real_time_factor".into(), LiveParameter::Float(rtf)),
                    ],
                ),
            )?
            .map(|server| LiveView::new(server, self.record.options(self.stored_rate).every));
        let bar = super::step_progress(steps);
        let ticks = bar.clone();
        let run = OfflineRun::new(sim, schedule, steps)
            .with_recorder(recording)
            .with_stop(stop)
            .with_live(live.as_ref().map(LiveView::sink))
            .with_real_time_factor(rtf)
            .with_progress(move |done| ticks.set_position(done));
        Ok(Started { run, live, bar })
    }
}

impl Started {
    /// Runs to the end (or a stop), the progress bar cleared after.
    pub fn run_to_end(&mut self, observer: &mut impl RunObserver) -> anyhow::Result<RunEnd> {
        let end = self.run.run(observer);
        self.bar.finish_and_clear();
        Ok(end?)
    }
}

impl Started {
    /// Finishes the run and its recording, stops the live view (if any)
    /// and hands it, with what it served and the run's totals, to
    /// `report_live`; then prints the recording's line. The simulation and
    /// the totals are returned.
    pub fn finish(
        self,
        report_live: impl FnOnce(&LiveView, LiveCounts, &RunTotals) -> std::io::Result<()>,
    ) -> anyhow::Result<(Simulation, RunTotals)> {
        let totals = self.run.totals();
        let file = self.run.recording().map(str::to_owned);
        let (sim, summary) = self.run.finish()?;
        if let Some(view) = &self.live {
            let counts = view.counts();
            view.stop(LIVE_GRACE);
            report_live(view, counts, &totals)?;
        }
        print_recorded(file, summary)?;
        Ok((sim, totals))
    }
}

/// How long the end of a run waits for the live server's connections to
/// close.
pub const LIVE_GRACE: std::time::Duration = std::time::Duration::from_secs(1);

/// `recorded N states (M messages) to FILE`, for a run that recorded.
fn print_recorded(file: Option<String>, summary: Option<RecordSummary>) -> std::io::Result<()> {
    if let (Some(file), Some(summary)) = (file, summary) {
        writeln!(
            std::io::stdout(),
            "recorded {} states ({} messages) to {file}",
            summary.states_recorded,
            summary.message_count
        )?;
    }
    Ok(())
}

/// The error of a run a signal stopped at `time`.
pub fn interrupted(time: f64) -> anyhow::Error {
    anyhow::anyhow!("interrupted by a signal at t = {time:.4} s; outputs were finished")
}
