//! `boomsim replay FILE.mcap`: re-run a recorded deployment from its stored
//! configuration and command stream, or drive the simulator from any MCAP
//! command log (`--config`), optionally checking every recorded state.
//!
//! Which steps are run: up to the last recorded `/boom/state` when the
//! file has states (a truncated file replays the prefix its complete
//! chunks hold, with a warning), otherwise `solver.duration`. The run, the
//! command contract and the comparison are [`boomsim::run`]'s; this is the
//! front end (reading the file, CSV, printing the comparison).
//!
//! The file is read twice, as a stream both times, so that a day-long
//! recording replays in bounded memory: a first pass keeps the commands
//! (the schedule) and the stored configuration and checks and counts the
//! recorded states without keeping them; the second hands the recorded
//! states to the comparison one at a time as the re-simulation reaches
//! their steps.

use std::io::Write as _;
use std::path::PathBuf;

use anyhow::{bail, Context};
use clap::Args;

use boomsim::core::{Simulation, Snapshot, StepInfo};
use boomsim::record::reader::StoredMessage;
use boomsim::record::{
    run_keys, topic_names, Keep, ReadError, RecordEvery, Recording, RecordingStream, TopicStream,
};
use boomsim::run::{
    stored_config, CommandSchedule, Flow, OfflineRun, Offset, RunEnd, RunObserver, RunTotals,
    StateComparison,
};
use boomsim::wire::{convert, BoomState};

use super::live_args::LiveArgs;
use super::offline::{interrupted, OfflineStart};
use super::publish::{LiveNodeArgs, PublishArgs, LIVE_NODE_ARGS};
use super::record_args::RecordArgs;
use super::simulate::CsvRows;
use super::ConfigArgs;

#[derive(Debug, Args, PartialEq)]
#[command(group(
    clap::ArgGroup::new("publish_only")
        .args(LIVE_NODE_ARGS)
        .multiple(true)
        .requires("publish")
))]
pub struct ReplayArgs {
    /// A recording (`simulate --out`, the node's `--record`) or, with
    /// --config, any MCAP file with std_msgs/msg/Float64 speed commands.
    #[arg(value_name = "FILE.mcap")]
    pub file: PathBuf,
    /// Play the file's commands into a running node instead of
    /// re-simulating it: `replay --publish` is `boomsim publish`, with the
    /// options under "Publish" (and --topic) and none of the others.
    #[arg(long, conflicts_with_all = RESIMULATE_ONLY)]
    pub publish: bool,
    /// Compare every recorded /boom/state with the re-simulated one; exit
    /// non-zero on a mismatch, naming the first diverging step and field.
    #[arg(long)]
    pub check: bool,
    /// With --check: accepted relative deviation per quantity (of the
    /// largest recorded magnitude of that quantity); 0 demands bit identity.
    #[arg(long, value_name = "REL", default_value_t = 0.0, value_parser = parse_tolerance)]
    pub tolerance: f64,
    /// Command topic (std_msgs/msg/Float64, m/s); default
    /// /boom/deploy_speed under the namespace of --state-topic
    /// (`/sat1/boom/deploy_speed` for `/sat1/boom/state`).
    #[arg(long, value_name = "TOPIC")]
    pub topic: Option<String>,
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
    #[arg(long, value_name = "TOPIC", default_value = topic_names::STATE)]
    pub state_topic: String,
    /// The re-run, live (view only: a replay takes no commands).
    #[command(flatten)]
    pub live: LiveArgs,
    #[command(flatten, next_help_heading = "Publish (with --publish)")]
    pub node: LiveNodeArgs,
}

/// The ids of the arguments only a re-simulation takes (`--publish`
/// refuses them, naming them).
const RESIMULATE_ONLY: [&str; 12] = [
    "check",
    "tolerance",
    "config",
    "sets",
    "csv",
    "state_topic",
    "out",
    "record_every",
    "record_interval",
    "chunk_size",
    "live",
    "real_time_factor",
];

impl ReplayArgs {
    /// `replay --publish`: the `publish` it spells (`None` without
    /// `--publish`).
    pub fn publish_args(&self) -> Option<PublishArgs> {
        self.publish.then(|| PublishArgs {
            file: self.file.clone(),
            topic: self
                .topic
                .clone()
                .unwrap_or_else(|| topic_names::DEPLOY_SPEED.to_owned()),
            node: self.node.clone(),
        })
    }

    /// The namespace `--state-topic` is under: `/sat1` of `/sat1/boom/state`;
    /// "" for `/boom/state` or a state topic remapped to another name.
    fn namespace(&self) -> &str {
        self.state_topic
            .strip_suffix(topic_names::STATE)
            .filter(|ns| ns.starts_with('/'))
            .unwrap_or("")
    }

    /// The speed command topic: `--topic`, else the node's under the
    /// state topic's namespace (issue 22: `--state-topic /sat1/boom/state`
    /// alone looked for `/boom/deploy_speed`).
    pub fn command_topic(&self) -> String {
        self.topic
            .clone()
            .unwrap_or_else(|| format!("{}{}", self.namespace(), topic_names::DEPLOY_SPEED))
    }
}

fn parse_tolerance(text: &str) -> Result<f64, String> {
    match text.parse::<f64>() {
        Ok(t) if t.is_finite() && t >= 0.0 => Ok(t),
        _ => Err(format!(
            "`{text}` is not accepted: a finite relative tolerance >= 0 (0 = bit identity), e.g. 1e-9"
        )),
    }
}

/// The recorded states a replay compares with, pulled from the file one at
/// a time as the re-simulation reaches their steps (the file is read a
/// second time for them, so that no state is held but the next one).
struct ExpectedStates {
    stream: Option<TopicStream<BoomState, std::io::BufReader<std::fs::File>>>,
    next: Option<BoomState>,
    /// States the first pass counted and not yet pulled: a file that grew
    /// in between (a recording still being written) is compared over what
    /// the first pass saw.
    remaining: u64,
    /// A read error of this second pass (the first pass read the same
    /// states without one, so the file changed in between).
    error: Option<ReadError>,
}

impl ExpectedStates {
    fn none() -> ExpectedStates {
        ExpectedStates {
            stream: None,
            next: None,
            remaining: 0,
            error: None,
        }
    }

    fn open(path: &std::path::Path, topic: &str, count: u64) -> anyhow::Result<ExpectedStates> {
        let mut states = ExpectedStates {
            stream: Some(TopicStream::open(path, topic)?),
            next: None,
            remaining: count,
            error: None,
        };
        states.pull();
        Ok(states)
    }

    fn pull(&mut self) {
        if self.remaining == 0 {
            self.next = None;
            return;
        }
        self.remaining -= 1;
        self.next = match self.stream.as_mut().and_then(Iterator::next) {
            Some(Ok((_, s))) => Some(s),
            Some(Err(e)) => {
                self.error = Some(e);
                None
            }
            None => None,
        };
    }

    /// The recorded state of `step`, if the next one is of that step.
    fn take_if_step(&mut self, step: u64) -> Option<BoomState> {
        if self.next.as_ref().is_some_and(|s| s.step == step) {
            let taken = self.next.take();
            self.pull();
            taken
        } else {
            None
        }
    }

    /// The step of the first recorded state not reached.
    fn first_unreached(&self) -> Option<u64> {
        self.next.as_ref().map(|s| s.step)
    }
}

/// What `replay` does with each re-simulated state: a CSV row, and the
/// comparison with the recorded state of the same step.
struct ReplayObserver {
    csv: Option<CsvRows>,
    expected: ExpectedStates,
    comparison: StateComparison,
    replayed: BoomState,
    /// Under bit identity the first difference decides: stop there.
    stop_at_first_difference: bool,
}

impl RunObserver for ReplayObserver {
    fn state(&mut self, snap: &Snapshot, _info: Option<&StepInfo>) -> Flow {
        if let Some(csv) = self.csv.as_mut() {
            if csv.row(snap) == Flow::Stop {
                return Flow::Stop;
            }
        }
        if let Some(expected) = self.expected.take_if_step(snap.step) {
            convert::fill_boom_state(snap, &mut self.replayed);
            if !self.comparison.compare(&expected, &self.replayed) && self.stop_at_first_difference
            {
                return Flow::Stop;
            }
        }
        if self.expected.error.is_some() {
            return Flow::Stop;
        }
        Flow::Continue
    }
}

/// What a first pass over the file learns of its recorded states: how
/// many, the step of the last, in step order (or an error saying where
/// not). Each state is decoded and dropped.
#[derive(Debug, Default)]
struct StateScan {
    count: u64,
    last_step: Option<u64>,
}

impl StateScan {
    fn add(&mut self, rec: &Recording, topic: &str, state: &BoomState) -> anyhow::Result<()> {
        if let Some(previous) = self.last_step {
            if state.step <= previous {
                bail!(
                    "`{}`, topic `{}`: state of step {} follows step {}; recorded states must be in step order",
                    rec.path.display(),
                    topic,
                    state.step,
                    previous
                );
            }
        }
        self.count += 1;
        self.last_step = Some(state.step);
        Ok(())
    }
}

/// What a replay reads from its file: the configuration, the commands, the
/// recorded states' extent, how many steps to run and the recording rate.
struct ReplayInput {
    cfg: boomsim::config::LoadedConfig,
    schedule: CommandSchedule,
    states: StateScan,
    steps: u64,
    stored_rate: Option<RecordEvery>,
}

impl ReplayInput {
    /// The first pass over the file: commands are kept (with the first
    /// state, which tells the initial commands apart), states are checked
    /// and counted but not kept.
    fn read(args: &ReplayArgs) -> anyhow::Result<ReplayInput> {
        let path = &args.file;
        let state_topic = args.state_topic.as_str();
        let topic = args.command_topic();
        // Beside the speed topic, as the goals (a node under a namespace
        // records `/sat1/boom/base_rate`).
        let hub_topic = &boomsim::run::playlist::PlaylistTopics::beside(&topic).hub_rate;
        let command_log = args.config.config.is_some();
        let (rec, states) = first_pass(args, &topic, hub_topic)?;
        if let Some(d) = &rec.damage {
            super::note!("boomsim: warning: {}: {d}", path.display());
        }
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
            CommandSchedule::from_recording_with_hub(&rec, &topic, hub_topic, offset)?;
        if !command_log {
            schedule.mark_initial(&rec, &topic, state_topic);
        }
        if args.check && states.count == 0 {
            // A missing topic or one of another type says so.
            rec.typed_channel::<BoomState>(state_topic)?;
            bail!(
                "--check: `{}` has no message on `{}` to compare with",
                path.display(),
                state_topic
            );
        }
        let steps = match states.last_step {
            Some(last) => {
                refuse_a_duration(&args.config.sets, last)?;
                last
            }
            // A damaged file without states: nothing recorded to replay to.
            None if rec.damage.is_some() => 0,
            None => OfflineRun::steps_of_duration(&cfg.params)?,
        };
        // Re-record at the original rate, so the two files line up.
        let stored_rate = if command_log {
            None
        } else {
            recorded_rate(&rec, path)
        };
        Ok(ReplayInput {
            cfg,
            schedule,
            states,
            steps,
            stored_rate,
        })
    }
}

/// Streams the file once: the messages on the command topics are kept,
/// with the first state; the states are checked and counted (for a
/// recording, or with --check) but not kept.
fn first_pass(
    args: &ReplayArgs,
    topic: &str,
    hub_topic: &str,
) -> anyhow::Result<(Recording, StateScan)> {
    let state_topic = args.state_topic.as_str();
    let goal_topic = boomsim::wire::topics::length_goal_topic(topic);
    let scan_states = args.config.config.is_none() || args.check;
    let mut stream = RecordingStream::open(
        &args.file,
        Keep::Topics(&[topic, state_topic, hub_topic, &goal_topic]),
    )?;
    let mut kept: Vec<StoredMessage> = Vec::new();
    let mut states = StateScan::default();
    let mut state_channel_checked = false;
    let mut first_state_kept = false;
    while let Some(m) = stream.next_message()? {
        let rec = stream.recording();
        let on = |topic: &str| rec.channel(topic).is_some_and(|c| c.id == m.channel_id);
        if on(state_topic) {
            if scan_states {
                if !state_channel_checked {
                    rec.typed_channel::<BoomState>(state_topic)?;
                    state_channel_checked = true;
                }
                let index = usize::try_from(states.count).unwrap_or(usize::MAX);
                let state = rec.decode_message::<BoomState>(state_topic, index, &m)?;
                states.add(rec, state_topic, &state)?;
            }
            if !first_state_kept {
                kept.push(m);
                first_state_kept = true;
            }
        } else if on(topic) || on(hub_topic) || on(&goal_topic) {
            kept.push(m);
        }
    }
    let mut rec = stream.finish()?;
    rec.messages = kept;
    Ok((rec, states))
}

/// The recording decides how far a replay runs (to its state of step
/// `last`): a duration given with --set would do nothing (issue 12), so it
/// is refused.
fn refuse_a_duration(sets: &[String], last: u64) -> anyhow::Result<()> {
    if let Some(set) = sets.iter().find(|s| {
        s.split_once('=')
            .is_some_and(|(k, _)| k.trim() == "solver.duration")
    }) {
        bail!(
            "--set {}: a replay of a recording runs to its last recorded state \
             (step {last}); solver.duration applies only to a command log given \
             with --config",
            boomsim::config::quote_bounded(set)
        );
    }
    Ok(())
}

/// The rate a recording was made at (to re-record at it), with a note
/// when another version of the solver made it.
fn recorded_rate(rec: &Recording, path: &std::path::Path) -> Option<RecordEvery> {
    if let Ok(v) = rec.run_value(run_keys::SOLVER_VERSION) {
        if v != boomsim::record::solver_version() {
            super::note!(
                "boomsim: note: `{}` was recorded by {v}; this is {}",
                path.display(),
                boomsim::record::solver_version()
            );
        }
    }
    rec.run_value(run_keys::RECORD_EVERY)
        .ok()
        .and_then(|r| r.parse::<RecordEvery>().ok())
}

pub fn run(args: &ReplayArgs) -> anyhow::Result<()> {
    super::refuse_outputs_over_inputs(
        &[
            ("--out", args.record.out.as_deref()),
            ("--csv", args.csv.as_deref()),
        ],
        &[
            ("FILE", Some(&args.file)),
            ("--config", args.config.config.as_deref()),
        ],
    )?;
    let path = &args.file;
    let state_topic = args.state_topic.as_str();
    let ReplayInput {
        cfg,
        schedule,
        states,
        steps,
        stored_rate,
    } = ReplayInput::read(args)?;
    let csv = args.csv.as_deref().map(CsvRows::create).transpose()?;
    let commands = schedule.len();
    let mut started = OfflineStart {
        what: "replay",
        cfg: &cfg,
        record: &args.record,
        stored_rate,
        live: &args.live,
        accepts_commands: false,
        source: ("recording", path.display().to_string()),
    }
    .start(schedule, steps)?;
    let mut observer = ReplayObserver {
        csv,
        expected: if states.count > 0 {
            ExpectedStates::open(path, state_topic, states.count)?
        } else {
            ExpectedStates::none()
        },
        comparison: StateComparison::new(args.tolerance),
        replayed: BoomState::default(),
        stop_at_first_difference: args.check && args.tolerance == 0.0,
    };
    let end = started.run_to_end(&mut observer)?;
    if let Some(e) = observer.expected.error.take() {
        return Err(e).context("reading the recorded states a second time, to compare");
    }
    if let Some(csv) = observer.csv.take() {
        csv.finish()?;
    }
    let (sim, totals) =
        started.finish(|_, counts, _| writeln!(std::io::stdout(), "live view: {counts}"))?;
    report_replayed(args, &cfg.source, &sim, &totals, commands)?;
    match end {
        RunEnd::SolverFailed(e) => {
            let (at_step, at_time) = (sim.steps(), sim.time());
            return Err(e).context(format!(
                "the re-simulation stopped at step {at_step} (t = {at_time:.6} s) before the \
                 {steps} steps to replay"
            ));
        }
        RunEnd::Interrupted => return Err(interrupted(sim.time())),
        RunEnd::Completed | RunEnd::Stopped => {}
    }
    if !args.check {
        return Ok(());
    }
    report_check(
        path,
        state_topic,
        args.tolerance,
        &observer.comparison,
        observer.expected.first_unreached(),
    )
}

/// What was replayed: the steps, the commands and the goals handed over.
fn report_replayed(
    args: &ReplayArgs,
    source: &str,
    sim: &Simulation,
    totals: &RunTotals,
    commands: usize,
) -> std::io::Result<()> {
    let refused = |n: u64, what: &str| {
        if n > 0 {
            format!(" ({n} refused{what})")
        } else {
            String::new()
        }
    };
    writeln!(std::io::stdout(),
        "replayed {} steps of {source} (h = {:.1e} s, to t = {:.4} s) with {} of {commands} commands from `{}`{}",
        sim.steps(),
        sim.params().solver.time_step,
        sim.time(),
        totals.commands_applied,
        args.command_topic(),
        refused(totals.commands_refused, " as non-finite")
    )?;
    if totals.goals_applied > 0 {
        writeln!(
            std::io::stdout(),
            "and {} deploy_to goals from `{}`{}",
            totals.goals_applied,
            boomsim::wire::topics::length_goal_topic(&args.command_topic()),
            refused(totals.goals_refused, "")
        )?;
    }
    Ok(())
}

/// Prints the comparison and fails on a divergence or a state not reached.
fn report_check(
    path: &std::path::Path,
    state_topic: &str,
    tolerance: f64,
    comparison: &StateComparison,
    first_unreached: Option<u64>,
) -> anyhow::Result<()> {
    if comparison.bit_identical() && first_unreached.is_none() {
        writeln!(
            std::io::stdout(),
            "check: all {} recorded states of `{}` are bit-identical to the re-simulation",
            comparison.compared(),
            state_topic
        )?;
        return Ok(());
    }
    writeln!(std::io::stdout(),
        "check: {} recorded states of `{}` compared, tolerance {} (relative to the largest recorded magnitude)",
        comparison.compared(),
        state_topic,
        tolerance
    )?;
    writeln!(
        std::io::stdout(),
        "  {:<25} {:>12} {:>12} {:>10} {:>8}  verdict",
        "field",
        "max |dev|",
        "scale",
        "relative",
        "at step"
    )?;
    for f in comparison.fields() {
        let verdict = if !f.bits_differ {
            "bit-identical"
        } else if f.passes(tolerance) {
            "within tolerance"
        } else {
            "MISMATCH"
        };
        writeln!(
            std::io::stdout(),
            "  {:<25} {:>12.3e} {:>12.3e} {:>10.2e} {:>8}  {verdict}",
            f.field,
            f.max_abs,
            f.scale,
            f.relative(),
            f.at_step
        )?;
    }
    if let Some(d) = comparison.first_divergence() {
        bail!(
            "the re-simulation diverges from `{}` first at {}",
            path.display(),
            d.on_topic(state_topic)
        );
    }
    if let Some(first) = first_unreached {
        bail!(
            "the re-simulation stopped before the recorded state of step {first} (topic `{}`)",
            state_topic
        );
    }
    writeln!(
        std::io::stdout(),
        "check: not bit-identical, but every quantity is within the tolerance"
    )?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cli::{Cli, Command};
    use clap::Parser;

    /// Regression test: under `--state-topic /sat1/boom/state` a
    /// divergence was reported on topic `/boom/state`, a topic the
    /// recording may not even have. The oracle: the topic the states were
    /// read from.
    #[test]
    fn a_divergence_names_the_state_topic_compared_not_boom_state() {
        let recorded = BoomState::default();
        let mut replayed = recorded.clone();
        replayed.deployed_length = 1.0;
        let mut comparison = StateComparison::new(0.0);
        assert!(!comparison.compare(&recorded, &replayed));
        let e = report_check(
            std::path::Path::new("sat1.mcap"),
            "/sat1/boom/state",
            0.0,
            &comparison,
            None,
        )
        .unwrap_err()
        .to_string();
        assert!(
            e.contains("topic `/sat1/boom/state`, field `deployed_length`"),
            "{e}"
        );
        assert!(!e.contains("`/boom/state`"), "{e}");
    }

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
                topic: Some("/teleop/speed".into()),
                config: ConfigArgs {
                    config: Some("config/default.toml".into()),
                    sets: vec!["solver.duration=2.0".into()],
                },
                csv: Some("out.csv".into()),
                record: RecordArgs::default(),
                state_topic: "/boom/state".into(),
                live: LiveArgs::default(),
                publish: false,
                node: LiveNodeArgs::default(),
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
        assert_eq!(args.command_topic(), "/boom/deploy_speed");
        // Under a namespace the command topic follows the state topic's
        // (issue 22); an explicit --topic wins.
        let parse = |extra: &[&str]| {
            let mut argv = vec!["boomsim", "replay", "run.mcap"];
            argv.extend(extra);
            match Cli::try_parse_from(argv).unwrap().command {
                Some(Command::Replay(args)) => args,
                _ => panic!("not replay"),
            }
        };
        let ns = parse(&["--state-topic", "/sat1/boom/state"]);
        assert_eq!(ns.command_topic(), "/sat1/boom/deploy_speed");
        let given = parse(&["--state-topic", "/sat1/boom/state", "--topic", "/cmd"]);
        assert_eq!(given.command_topic(), "/cmd");
        let remapped = parse(&["--state-topic", "/state"]);
        assert_eq!(remapped.command_topic(), "/boom/deploy_speed");
        assert!(
            Cli::try_parse_from(["boomsim", "replay", "run.mcap", "--tolerance", "-1"]).is_err()
        );
    }
}
