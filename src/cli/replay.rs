//! `boomsim replay FILE.mcap`: re-run a recorded deployment from its stored
//! configuration and command stream, or drive the simulator from any MCAP
//! command log (`--config`), optionally checking every recorded state.
//!
//! Which steps are run: up to the last recorded `/boom/state` when the
//! file has states (a truncated file replays the prefix its complete
//! chunks hold, with a warning), otherwise `solver.duration`. The command
//! contract is in [`boomsim::record::replay`].

use std::io::Write;
use std::path::PathBuf;

use anyhow::{bail, Context};
use clap::Args;

use boomsim::core::Simulation;
use boomsim::record::replay::{CommandSchedule, Offset, StateComparison};
use boomsim::record::{run_keys, topics, Recording};
use boomsim::wire::{convert, BoomState};

use super::record_args::RecordArgs;
use super::simulate::{csv_row, CSV_HEADER};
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
    #[command(flatten)]
    pub publish: PublishArgs,
}

/// `--publish`: send the command stream to a live node instead of
/// re-simulating (cargo feature `ros2`).
#[derive(Debug, Args, Clone, PartialEq)]
pub struct PublishArgs {
    /// Republish the file's commands (--topic) to a running node at their
    /// recorded timing, paced by the node's /clock, instead of
    /// re-simulating; start the node with --start-paused so that it waits
    /// for the first one.
    #[arg(long, conflicts_with_all = [
        "check", "tolerance", "csv", "out", "record_every", "record_interval", "config", "sets",
        "state_topic",
    ])]
    pub publish: bool,
    /// Topic to publish on (default: the --topic the commands were read from).
    #[arg(long, value_name = "TOPIC", requires = "publish")]
    pub publish_topic: Option<String>,
    /// The node's clock topic (rosgraph_msgs/msg/Clock).
    #[arg(
        long,
        value_name = "TOPIC",
        default_value = "/clock",
        requires = "publish"
    )]
    pub clock_topic: String,
    /// Pace by wall time, as `ros2 bag play` does, instead of the node's
    /// /clock (for a node that publishes no clock).
    #[arg(long, requires = "publish")]
    pub wall_clock: bool,
    /// Seconds to wait for the node (a subscriber on the command topic, and
    /// its first /clock sample).
    #[arg(long, value_name = "SECONDS", default_value_t = 20.0, value_parser = parse_wait, requires = "publish")]
    pub wait: f64,
    /// Let DDS discover the node on the network, not only on loopback
    /// (as for `boomsim node --network`; ROS_DOMAIN_ID, ROS_LOCALHOST_ONLY
    /// and ROS_AUTOMATIC_DISCOVERY_RANGE are honoured the same way).
    #[arg(long, requires = "publish")]
    pub network: bool,
}

fn parse_wait(text: &str) -> Result<f64, String> {
    match text.parse::<f64>() {
        Ok(t) if t.is_finite() && t > 0.0 => Ok(t),
        _ => Err(format!(
            "`{text}` is not accepted: a number of seconds > 0, e.g. 20"
        )),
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

/// `every K steps` / `every DT s of simulated time`, as the recorder
/// stores its rate.
fn recorded_rate(text: &str) -> (Option<u64>, Option<f64>) {
    let words: Vec<&str> = text.split_whitespace().collect();
    match words.as_slice() {
        ["every", k, "steps"] => (k.parse().ok(), None),
        ["every", dt, "s", ..] => (None, dt.parse().ok()),
        _ => (None, None),
    }
}

pub fn run(args: &ReplayArgs) -> anyhow::Result<()> {
    if args.publish.publish {
        #[cfg(feature = "ros2")]
        return super::replay_publish::run(args);
        #[cfg(not(feature = "ros2"))]
        bail!("--publish needs DDS: this boomsim was built without the `ros2` feature");
    }
    let path = &args.file;
    let state_topic = args.state_topic.as_str();
    let rec = Recording::open_topics(path, &[args.topic.as_str(), state_topic])?;
    if let Some(d) = &rec.damage {
        eprintln!("boomsim: warning: {}: {d}", path.display());
    }
    let command_log = args.config.config.is_some();
    let cfg = if command_log {
        args.config.load()?
    } else {
        let stored = rec.config_toml().map_err(|e| {
            anyhow::anyhow!(
                "{e}; to drive the simulator from a command log, give its configuration with \
                 --config FILE"
            )
        })?;
        let origin = format!("configuration stored in {}", path.display());
        boomsim::config::from_toml_str(stored, &origin, &args.config.sets)?
    };
    let offset = if command_log {
        Offset::FirstToZero
    } else {
        Offset::None
    };
    let mut schedule = CommandSchedule::from_recording(&rec, &args.topic, offset)?;
    let states: Vec<BoomState> =
        if (rec.channel(state_topic).is_some() && !command_log) || args.check {
            rec.decode::<BoomState>(state_topic)?
                .into_iter()
                .map(|(_, s)| s)
                .collect()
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
    for w in states.windows(2) {
        if w[1].step <= w[0].step {
            bail!(
                "`{}`, topic `{}`: state of step {} follows step {}; recorded states must be in step order",
                path.display(),
                state_topic,
                w[1].step,
                w[0].step
            );
        }
    }
    let h = cfg.params.solver.time_step;
    let steps = match states.last() {
        Some(s) => s.step,
        // A damaged file without states: nothing recorded to replay to.
        None if rec.damage.is_some() => 0,
        None => (cfg.params.solver.duration / h).round() as u64,
    };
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
    }

    let mut csv = match &args.csv {
        Some(p) => {
            let f = std::fs::File::create(p)
                .with_context(|| format!("cannot write --csv {}", p.display()))?;
            let mut w = std::io::BufWriter::new(f);
            writeln!(w, "{CSV_HEADER}")?;
            Some(w)
        }
        None => None,
    };
    let mut record = args.record.clone();
    if record.record_every.is_none() && record.record_interval.is_none() && !command_log {
        // Re-record at the original rate, so the two files line up.
        if let Ok(rate) = rec.run_value(run_keys::RECORD_EVERY) {
            (record.record_every, record.record_interval) = recorded_rate(rate);
        }
    }
    let mut recording = record.open(&cfg.toml_text, &cfg.source).context("--out")?;

    let mut sim = Simulation::new(cfg.params.clone())?;
    let mut snap = sim.snapshot();
    let mut replayed = BoomState::default();
    let mut comparison = StateComparison::new(args.tolerance);
    let mut next_state = states.iter().peekable();
    let mut refused = 0u64;
    let mut applied = 0u64;
    let starts_with_command = schedule.commands().first().is_some_and(|c| c.log_time == 0);
    if let Some(r) = recording.as_mut() {
        if !starts_with_command {
            r.on_command(0.0, sim.commanded_speed())?;
        }
    }
    let mut failure = None;
    for k in 0..=steps {
        // State after k steps.
        if let Some(w) = csv.as_mut() {
            writeln!(w, "{}", csv_row(&snap))?;
        }
        if let Some(expected) = next_state.next_if(|s| s.step == k) {
            convert::fill_boom_state(&snap, &mut replayed);
            if !comparison.compare(expected, &replayed) && args.check && args.tolerance == 0.0 {
                // Under bit identity the first difference decides; stop.
                break;
            }
        }
        // The recorder's order: the state after a step, then the commands
        // handed over before the next (at t = 0 the command comes first).
        if k > 0 {
            if let Some(r) = recording.as_mut() {
                r.on_step(&snap)?;
            }
        }
        if k == steps {
            break;
        }
        let now = sim.time();
        let mut record_result = Ok(());
        schedule.apply_due(&mut sim, |c, result| {
            applied += 1;
            refused += u64::from(result.is_err());
            if let Some(r) = recording.as_mut() {
                if record_result.is_ok() {
                    record_result = r.on_command(now, c.speed);
                }
            }
        });
        record_result?;
        if k == 0 {
            if let Some(r) = recording.as_mut() {
                r.on_step(&snap)?;
            }
        }
        if let Err(e) = sim.step() {
            failure = Some(e);
            break;
        }
        sim.write_snapshot(&mut snap);
    }
    if let Some(w) = csv.as_mut() {
        w.flush()?;
    }
    if let Some(r) = recording.take() {
        let file = r.file().to_string();
        let summary = r.finish(Some(&sim.snapshot()))?;
        println!(
            "recorded {} states ({} messages) to {file}",
            summary.states_recorded, summary.message_count
        );
    }
    println!(
        "replayed {} steps of {} (h = {:.1e} s, to t = {:.4} s) with {applied} of {} commands from `{}`{}",
        sim.steps(),
        cfg.source,
        h,
        sim.time(),
        schedule.len(),
        args.topic,
        if refused > 0 {
            format!(" ({refused} refused as non-finite)")
        } else {
            String::new()
        }
    );
    if let Some(e) = failure {
        return Err(e).context(format!(
            "the re-simulation stopped at step {} (t = {:.6} s) before the {steps} steps to replay",
            sim.steps(),
            sim.time()
        ));
    }
    if !args.check {
        return Ok(());
    }
    let unreached: Vec<u64> = next_state.map(|s| s.step).collect();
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
        args.tolerance
    );
    println!(
        "  {:<25} {:>12} {:>12} {:>10} {:>8}  verdict",
        "field", "max |dev|", "scale", "relative", "at step"
    );
    for f in comparison.fields() {
        let verdict = if !f.bits_differ {
            "bit-identical"
        } else if f.passes(args.tolerance) {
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
                publish: PublishArgs {
                    publish: false,
                    publish_topic: None,
                    clock_topic: "/clock".into(),
                    wall_clock: false,
                    wait: 20.0,
                    network: false,
                },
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

    #[test]
    fn the_recorded_rate_is_read_back() {
        assert_eq!(recorded_rate("every 10 steps"), (Some(10), None));
        assert_eq!(
            recorded_rate("every 0.005 s of simulated time"),
            (None, Some(0.005))
        );
        assert_eq!(recorded_rate("whenever"), (None, None));
    }
}
