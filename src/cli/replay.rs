//! `boomsim replay FILE.mcap`: re-run a recorded deployment from its stored
//! configuration and command stream, or drive the simulator from any MCAP
//! command log (`--config`), optionally checking every recorded state.
//!
//! Which steps are run: up to the last recorded `/boom/state` when the
//! file has states (a truncated file replays the prefix its complete
//! chunks hold, with a warning), otherwise `solver.duration`. The run, the
//! command contract and the comparison are [`boomsim::run`]'s; this is the
//! front end (reading the file, CSV, printing the comparison).

use std::path::PathBuf;

use anyhow::{bail, Context};
use clap::Args;

use boomsim::core::{Simulation, Snapshot, StepInfo};
use boomsim::live::{LiveParameter, LiveView};
use boomsim::record::{run_keys, topics, RecordEvery, Recording};
use boomsim::run::{
    stored_config, CommandSchedule, Flow, OfflineRun, Offset, RunEnd, RunObserver, StateComparison,
    StopFlag,
};
use boomsim::wire::{convert, BoomState};

use super::live_args::{config_parameters, LiveArgs};
use super::record_args::RecordArgs;
use super::simulate::{CsvRows, LIVE_GRACE};
use super::ConfigArgs;

#[derive(Debug, Args, PartialEq)]
pub struct ReplayArgs {
    /// A recording (`simulate --out`, the node's `--record`) or, with
    /// --config, any MCAP file with std_msgs/msg/Float64 speed commands.
    #[arg(value_name = "FILE.mcap")]
    pub file: PathBuf,
    /// Compare every recorded /boom/state with the re-simulated one; exit
    /// non-zero on a mismatch, naming the first diverging step and field.
    #[arg(long)]
    pub check: bool,
    /// With --check: accepted relative deviation per quantity (of the
    /// largest recorded magnitude of that quantity); 0 demands bit identity.
    #[arg(long, value_name = "REL", default_value_t = 0.0, value_parser = parse_tolerance)]
    pub tolerance: f64,
    /// Command topic (std_msgs/msg/Float64, m/s).
    #[arg(long, value_name = "TOPIC", default_value = topics::DEPLOY_SPEED)]
    pub topic: String,
    /// --config FILE: the configuration for a command log (its log times
    /// are offset so the first command is at t = 0). Without it, the
    /// configuration stored in the recording is used; --set then overrides
    /// keys of the stored configuration.
    #[command(flatten)]
    pub config: ConfigArgs,
    /// Write one row per step, as `simulate --csv`.
    #[arg(long, value_name = "FILE")]
    pub csv: Option<PathBuf>,
    #[command(flatten)]
    pub record: RecordArgs,
    /// Recorded states to compare with --check (a node run under a
    /// namespace records e.g. `/sat1/boom/state`).
    #[arg(long, value_name = "TOPIC", default_value = topics::STATE)]
    pub state_topic: String,
    /// The re-run, live (view only: a replay takes no commands).
    #[command(flatten)]
    pub live: LiveArgs,
}

fn parse_tolerance(text: &str) -> Result<f64, String> {
    match text.parse::<f64>() {
        Ok(t) if t.is_finite() && t >= 0.0 => Ok(t),
        _ => Err(format!(
            "`{text}` is not accepted: a finite relative tolerance >= 0 (0 = bit identity), e.g. 1e-9"
        )),
    }
}

/// What `replay` does with each re-simulated state: a CSV row, and the
/// comparison with the recorded state of the same step.
struct ReplayObserver<'a> {
    csv: Option<CsvRows>,
    expected: std::iter::Peekable<std::slice::Iter<'a, BoomState>>,
    comparison: StateComparison,
    replayed: BoomState,
    /// Under bit identity the first difference decides: stop there.
    stop_at_first_difference: bool,
}

impl RunObserver for ReplayObserver<'_> {
    fn state(&mut self, snap: &Snapshot, _info: Option<&StepInfo>) -> Flow {
        if let Some(csv) = self.csv.as_mut() {
            if csv.row(snap) == Flow::Stop {
                return Flow::Stop;
            }
        }
        if let Some(expected) = self.expected.next_if(|s| s.step == snap.step) {
            convert::fill_boom_state(snap, &mut self.replayed);
            if !self.comparison.compare(expected, &self.replayed) && self.stop_at_first_difference {
                return Flow::Stop;
            }
        }
        Flow::Continue
    }
}

/// The recorded states of `topic` (in step order, or an error saying where not).
fn recorded_states(rec: &Recording, topic: &str) -> anyhow::Result<Vec<BoomState>> {
    let states: Vec<BoomState> = rec
        .decode::<BoomState>(topic)?
        .into_iter()
        .map(|(_, s)| s)
        .collect();
    for w in states.windows(2) {
        if w[1].step <= w[0].step {
            bail!(
                "`{}`, topic `{}`: state of step {} follows step {}; recorded states must be in step order",
                rec.path.display(),
                topic,
                w[1].step,
                w[0].step
            );
        }
    }
    Ok(states)
}

/// What a replay reads from its file: the configuration, the commands, the
/// recorded states, how many steps to run and the recording rate.
struct ReplayInput {
    cfg: boomsim::config::LoadedConfig,
    schedule: CommandSchedule,
    states: Vec<BoomState>,
    steps: u64,
    stored_rate: Option<RecordEvery>,
}

impl ReplayInput {
    fn read(args: &ReplayArgs) -> anyhow::Result<ReplayInput> {
        let path = &args.file;
        let state_topic = args.state_topic.as_str();
        let hub_topic = boomsim::wire::topics::Topic::BaseRate.default_name();
        let rec = Recording::open_topics(path, &[args.topic.as_str(), state_topic, hub_topic])?;
        if let Some(d) = &rec.damage {
            eprintln!("boomsim: warning: {}: {d}", path.display());
        }
        let command_log = args.config.config.is_some();
        let cfg = if command_log {
            args.config.load()?
        } else {
            stored_config(&rec, &args.config.sets).map_err(|e| {
                anyhow::anyhow!(
                    "{e}; to drive the simulator from a command log, give its configuration \
                     with --config FILE"
                )
            })?
        };
        let offset = if command_log {
            Offset::FirstToZero
        } else {
            Offset::None
        };
        // The hub rate commands of a turning base ride along on their own
        // topic (absent in a command log or an older recording: none).
        let mut schedule =
            CommandSchedule::from_recording_with_hub(&rec, &args.topic, hub_topic, offset)?;
        if !command_log {
            schedule.mark_initial(&rec, &args.topic, state_topic);
        }
        let states = if (rec.channel(state_topic).is_some() && !command_log) || args.check {
            recorded_states(&rec, state_topic)?
        } else {
            Vec::new()
        };
        if args.check && states.is_empty() {
            bail!(
                "--check: `{}` has no message on `{}` to compare with",
                path.display(),
                state_topic
            );
        }
        let steps = match states.last() {
            Some(s) => s.step,
            // A damaged file without states: nothing recorded to replay to.
            None if rec.damage.is_some() => 0,
            None => OfflineRun::steps_of_duration(&cfg.params)?,
        };
        // Re-record at the original rate, so the two files line up.
        let mut stored_rate = None;
        if !command_log {
            if let Ok(v) = rec.run_value(run_keys::SOLVER_VERSION) {
                if v != boomsim::record::solver_version() {
                    eprintln!(
                        "boomsim: note: `{}` was recorded by {v}; this is {}",
                        path.display(),
                        boomsim::record::solver_version()
                    );
                }
            }
            stored_rate = rec
                .run_value(run_keys::RECORD_EVERY)
                .ok()
                .and_then(|r| r.parse::<RecordEvery>().ok());
        }
        Ok(ReplayInput {
            cfg,
            schedule,
            states,
            steps,
            stored_rate,
        })
    }
}

pub fn run(args: &ReplayArgs) -> anyhow::Result<()> {
    let path = &args.file;
    let state_topic = args.state_topic.as_str();
    let ReplayInput {
        cfg,
        schedule,
        states,
        steps,
        stored_rate,
    } = ReplayInput::read(args)?;
    let h = cfg.params.solver.time_step;
    let csv = args.csv.as_deref().map(CsvRows::create).transpose()?;
    let recording = args
        .record
        .open(&cfg.toml_text, &cfg.source, stored_rate)
        .context("--out")?;
    let stop = StopFlag::install().context("installing the SIGINT/SIGTERM handler")?;

    let sim = Simulation::new(cfg.params.clone())?;
    let commands = schedule.len();
    let rtf = args.live.real_time_factor();
    let live = args
        .live
        .start(
            "replay",
            &boomsim::wire::TopicNames::default(),
            false,
            config_parameters(
                &cfg.toml_text,
                vec![
                    (
                        "recording".into(),
                        LiveParameter::Text(path.display().to_string()),
                    ),
                    ("real_time_factor".into(), LiveParameter::Float(rtf)),
                ],
            ),
        )?
        .map(|server| LiveView::new(server, args.record.options(stored_rate).every));
    let mut run = OfflineRun::new(sim, schedule, steps)
        .with_recorder(recording)
        .with_stop(stop)
        .with_live(live.as_ref().map(LiveView::sink))
        .with_real_time_factor(rtf);
    let mut observer = ReplayObserver {
        csv,
        expected: states.iter().peekable(),
        comparison: StateComparison::new(args.tolerance),
        replayed: BoomState::default(),
        stop_at_first_difference: args.check && args.tolerance == 0.0,
    };
    let end = run.run(&mut observer)?;
    if let Some(csv) = observer.csv.take() {
        csv.finish()?;
    }
    let totals = run.totals();
    let file = run.recording().map(str::to_owned);
    let (sim, summary) = run.finish()?;
    if let Some(view) = &live {
        let counts = view.counts();
        view.stop(LIVE_GRACE);
        println!("live view: {counts}");
    }
    if let (Some(file), Some(summary)) = (file, summary) {
        println!(
            "recorded {} states ({} messages) to {file}",
            summary.states_recorded, summary.message_count
        );
    }
    println!(
        "replayed {} steps of {} (h = {:.1e} s, to t = {:.4} s) with {} of {commands} commands from `{}`{}",
        sim.steps(),
        cfg.source,
        h,
        sim.time(),
        totals.commands_applied,
        args.topic,
        if totals.commands_refused > 0 {
            format!(" ({} refused as non-finite)", totals.commands_refused)
        } else {
            String::new()
        }
    );
    match end {
        RunEnd::SolverFailed(e) => {
            let (at_step, at_time) = (sim.steps(), sim.time());
            return Err(e).context(format!(
                "the re-simulation stopped at step {at_step} (t = {at_time:.6} s) before the \
                 {steps} steps to replay"
            ));
        }
        RunEnd::Interrupted => bail!(
            "interrupted by a signal at t = {:.4} s; outputs were finished",
            sim.time()
        ),
        RunEnd::Completed | RunEnd::Stopped => {}
    }
    if !args.check {
        return Ok(());
    }
    let unreached: Vec<u64> = observer.expected.map(|s| s.step).collect();
    report_check(
        path,
        state_topic,
        args.tolerance,
        &observer.comparison,
        &unreached,
    )
}

/// Prints the comparison and fails on a divergence or a state not reached.
fn report_check(
    path: &std::path::Path,
    state_topic: &str,
    tolerance: f64,
    comparison: &StateComparison,
    unreached: &[u64],
) -> anyhow::Result<()> {
    if comparison.bit_identical() && unreached.is_empty() {
        println!(
            "check: all {} recorded states of `{}` are bit-identical to the re-simulation",
            comparison.compared(),
            state_topic
        );
        return Ok(());
    }
    println!(
        "check: {} recorded states of `{}` compared, tolerance {} (relative to the largest recorded magnitude)",
        comparison.compared(),
        state_topic,
        tolerance
    );
    println!(
        "  {:<25} {:>12} {:>12} {:>10} {:>8}  verdict",
        "field", "max |dev|", "scale", "relative", "at step"
    );
    for f in comparison.fields() {
        let verdict = if !f.bits_differ {
            "bit-identical"
        } else if f.passes(tolerance) {
            "within tolerance"
        } else {
            "MISMATCH"
        };
        println!(
            "  {:<25} {:>12.3e} {:>12.3e} {:>10.2e} {:>8}  {verdict}",
            f.field,
            f.max_abs,
            f.scale,
            f.relative(),
            f.at_step
        );
    }
    if let Some(d) = comparison.first_divergence() {
        bail!(
            "the re-simulation diverges from `{}` first at {d}",
            path.display()
        );
    }
    if let Some(first) = unreached.first() {
        bail!(
            "the re-simulation stopped before the recorded state of step {first} (topic `{}`)",
            state_topic
        );
    }
    println!("check: not bit-identical, but every quantity is within the tolerance");
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cli::{Cli, Command};
    use clap::Parser;

    #[test]
    fn parses_a_command_log_replay() {
        let cli = Cli::try_parse_from([
            "boomsim",
            "replay",
            "teleop.mcap",
            "--config",
            "config/default.toml",
            "--set",
            "solver.duration=2.0",
            "--topic",
            "/teleop/speed",
            "--csv",
            "out.csv",
        ])
        .unwrap();
        let Some(Command::Replay(args)) = cli.command else {
            panic!("not replay")
        };
        assert_eq!(
            args,
            ReplayArgs {
                file: "teleop.mcap".into(),
                check: false,
                tolerance: 0.0,
                topic: "/teleop/speed".into(),
                config: ConfigArgs {
                    config: Some("config/default.toml".into()),
                    sets: vec!["solver.duration=2.0".into()],
                },
                csv: Some("out.csv".into()),
                record: RecordArgs::default(),
                state_topic: "/boom/state".into(),
                live: LiveArgs::default(),
            }
        );
    }

    #[test]
    fn parses_a_check_with_tolerance_and_refuses_a_negative_one() {
        let cli = Cli::try_parse_from([
            "boomsim",
            "replay",
            "run.mcap",
            "--check",
            "--tolerance",
            "1e-9",
        ])
        .unwrap();
        let Some(Command::Replay(args)) = cli.command else {
            panic!("not replay")
        };
        assert!(args.check);
        assert_eq!(args.tolerance, 1e-9);
        assert_eq!(args.topic, "/boom/deploy_speed");
        assert!(
            Cli::try_parse_from(["boomsim", "replay", "run.mcap", "--tolerance", "-1"]).is_err()
        );
    }
}
