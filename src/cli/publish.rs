//! `boomsim publish FILE.mcap` (also spelled `boomsim replay --publish
//! FILE.mcap`), the front end of [`boomsim::node::playback::play_commands`]:
//! republish a recorded command
//! stream to a live node, what `ros2 bag play --topics /boom/deploy_speed`
//! does, but paced by the node's `/clock` ([`boomsim::node::playback`]), so
//! the commands meet the simulation at their recorded *simulated* times
//! whatever the node's real-time factor.
//!
//! Which times: in a boomsim recording (it stores its configuration) the
//! log times are simulated times from the run's start, kept as they are;
//! if its first command comes after t = 0 (a node run, where the boom
//! started at the configured `deployment.speed`), that initial speed is
//! sent first, at 0, which changes nothing in the boom and starts the
//! replay from the run's start. In any other command log (`ros2 bag
//! record` of a teleop) log times are wall times, offset so the first
//! command is at 0. For the live node to reproduce the recorded run it has
//! to start where the recording started: run it with the recording's
//! configuration and `--start-paused`, so that the first command is applied
//! at its first step. The commands then land within the DDS delivery time
//! (plus one step) of their recorded times; the node's own `--record` shows
//! exactly when each was applied, and replays offline bit for bit.

#[cfg(feature = "ros2")]
use std::io::Write as _;
use std::path::PathBuf;
#[cfg(feature = "ros2")]
use std::time::Duration;

use anyhow::bail;
use clap::Args;

#[cfg(feature = "ros2")]
use boomsim::node::playback::{play_commands, Pacing};
#[cfg(feature = "ros2")]
use boomsim::node::{CommandPlayer, Discovery};
use boomsim::record::{topics, Recording};
use boomsim::run::{stored_config, CommandSchedule, Offset, ScheduledCommand};

/// Republish a recording's commands to a running node.
#[derive(Debug, Args, Clone, PartialEq)]
pub struct PublishArgs {
    /// A recording (`simulate --out`, the node's `--record`) or any MCAP
    /// file with std_msgs/msg/Float64 speed commands.
    #[arg(value_name = "FILE.mcap")]
    pub file: PathBuf,
    /// Command topic to read (std_msgs/msg/Float64, m/s).
    #[arg(long, value_name = "TOPIC", default_value = topics::DEPLOY_SPEED)]
    pub topic: String,
    /// Topic to publish on (default: the --topic the commands were read from).
    #[arg(long, value_name = "TOPIC")]
    pub publish_topic: Option<String>,
    /// The node's clock topic (rosgraph_msgs/msg/Clock).
    #[arg(long, value_name = "TOPIC", default_value = topics::CLOCK)]
    pub clock_topic: String,
    /// Pace by wall time, as `ros2 bag play` does, instead of the node's
    /// /clock (for a node that publishes no clock).
    #[arg(long)]
    pub wall_clock: bool,
    /// Seconds to wait for the node (a subscriber on the command topic, and
    /// its first /clock sample).
    #[arg(long, value_name = "SECONDS", default_value_t = 20.0, value_parser = parse_wait)]
    pub wait: f64,
    /// Let DDS discover the node on the network, not only on loopback
    /// (as for `boomsim node --network`; ROS_DOMAIN_ID, ROS_LOCALHOST_ONLY
    /// and ROS_AUTOMATIC_DISCOVERY_RANGE are honoured the same way).
    #[arg(long)]
    pub network: bool,
}

/// The longest `--wait` accepted [s]: a day. (`--wait 1e300` used to pass
/// the check and panic converting to a Duration.)
pub const MAX_WAIT: f64 = 86_400.0;

fn parse_wait(text: &str) -> Result<f64, String> {
    match text.parse::<f64>() {
        Ok(t) if t > 0.0 && t <= MAX_WAIT => Ok(t),
        _ => Err(format!(
            "`{text}` is not accepted: a number of seconds > 0 and at most {MAX_WAIT:?} (a day), e.g. 20"
        )),
    }
}

/// `boomsim replay --publish ARGS..` is `boomsim publish ARGS..`: the
/// command line with the alias rewritten (everything else unchanged).
pub fn replay_publish_alias(args: Vec<std::ffi::OsString>) -> Vec<std::ffi::OsString> {
    let is_replay = args.get(1).is_some_and(|a| a == "replay");
    let publish_at = args.iter().position(|a| a == "--publish");
    match (is_replay, publish_at) {
        (true, Some(i)) if i >= 2 => {
            let mut out = args;
            out.remove(i);
            out[1] = "publish".into();
            out
        }
        _ => args,
    }
}

/// Options only `publish` takes.
const PUBLISH_ONLY: [&str; 5] = [
    "--publish-topic",
    "--clock-topic",
    "--wall-clock",
    "--wait",
    "--network",
];

/// `boomsim replay` given an option of `publish` without `--publish`: the
/// message that says where it belongs (clap alone would only call it
/// unexpected).
pub fn misplaced_publish_option(args: &[std::ffi::OsString]) -> Option<String> {
    if args.get(1).is_none_or(|a| a != "replay") || args.iter().any(|a| a == "--publish") {
        return None;
    }
    let flag = args[2..].iter().find_map(|a| {
        let a = a.to_str()?;
        let name = a.split_once('=').map_or(a, |(n, _)| n);
        PUBLISH_ONLY.contains(&name).then_some(name)
    })?;
    Some(format!(
        "`{flag}` is an option of `boomsim publish FILE.mcap` (also spelled `boomsim replay \
         --publish FILE.mcap`); `replay` without --publish re-simulates the file"
    ))
}

/// The schedule to publish: a boomsim recording's commands at their
/// simulated times (the configured initial speed first, at 0, if the first
/// comes later), any other command log's shifted to start at 0.
fn schedule_to_publish(rec: &Recording, args: &PublishArgs) -> anyhow::Result<CommandSchedule> {
    let path = &args.file;
    // A boomsim recording: simulated times, from the run's start.
    let initial_speed = match stored_config(rec, &[]) {
        Ok(cfg) => Some(cfg.params.deployment.speed),
        Err(boomsim::run::StoredConfigError::Missing(_)) => None,
        Err(e) => return Err(e.into()),
    };
    let offset = match initial_speed {
        Some(_) => Offset::None,
        None => Offset::FirstToZero,
    };
    let mut schedule = CommandSchedule::from_recording(rec, &args.topic, offset)?;
    if let (Some(speed), Some(first)) = (initial_speed, schedule.commands().first()) {
        if first.log_time > 0 {
            super::note!(
                "boomsim publish: the first command of `{}` is at t = {:.6} s; sending the \
                 configured initial speed {speed} m/s at t = 0 first, so the node runs from \
                 the recording's start",
                path.display(),
                first.log_time as f64 * 1e-9
            );
            let mut commands = vec![ScheduledCommand {
                log_time: 0,
                target: boomsim::run::CommandTarget::DeploySpeed,
                value: speed,
            }];
            commands.extend_from_slice(schedule.commands());
            schedule = CommandSchedule::new(commands);
        }
    }
    if schedule.is_empty() {
        bail!(
            "`{}` has no command on `{}` to publish (a std_msgs/msg/Float64 topic; choose it with --topic)",
            path.display(),
            args.topic
        );
    }
    Ok(schedule)
}

/// The file's commands, checked (read, in order, not empty).
fn read_schedule(args: &PublishArgs) -> anyhow::Result<CommandSchedule> {
    let rec = Recording::open_topics(&args.file, &[args.topic.as_str()])?;
    if let Some(d) = &rec.damage {
        super::note!("boomsim: warning: {}: {d}", args.file.display());
    }
    schedule_to_publish(&rec, args)
}

#[cfg(not(feature = "ros2"))]
pub fn run(args: &PublishArgs) -> anyhow::Result<()> {
    read_schedule(args)?;
    bail!("publish needs DDS: this boomsim was built without the `ros2` feature");
}

#[cfg(feature = "ros2")]
pub fn run(args: &PublishArgs) -> anyhow::Result<()> {
    let schedule = read_schedule(args)?;
    let discovery = Discovery::resolve(false, args.network, &|k| std::env::var(k).ok())?;
    let out_topic = args.publish_topic.as_deref().unwrap_or(&args.topic);
    let pacing = Pacing {
        wall_clock: args.wall_clock,
        wait: Duration::from_secs_f64(args.wait),
        command_topic: out_topic.to_owned(),
        clock_topic: args.clock_topic.clone(),
        domain: format!(
            "ROS domain {}{}",
            discovery.domain_id,
            if discovery.localhost_only {
                ", loopback only"
            } else {
                ""
            }
        ),
    };
    let player = CommandPlayer::open(
        discovery.domain_id,
        discovery.localhost_only,
        out_topic,
        &args.clock_topic,
    )?;
    super::note!(
        "boomsim publish: waiting for a subscriber on `{out_topic}` ({})",
        pacing.domain
    );
    let result = play_commands(&player, schedule.commands(), &pacing);
    player.shutdown();
    let report = result?;
    let file = args.file.display();
    match report.anchor {
        Some(a) => writeln!(
            std::io::stdout(),
            "published {} commands from `{file}` on `{out_topic}`, paced by `{}`: node time \
             {a:.4} s to {:.4} s, each sent at most {:.1} ms of simulated time after its \
             recorded time (by the node's clock as extrapolated here; delivery adds about a \
             step, and the node's --record shows when each was applied)",
            report.published,
            args.clock_topic,
            a + report.span,
            1e3 * report.max_late
        )?,
        None => writeln!(
            std::io::stdout(),
            "published {} commands from `{file}` on `{out_topic}` over {:.4} s of wall time, \
             each at most {:.1} ms late",
            report.published,
            report.span,
            1e3 * report.max_late
        )?,
    }
    if report.subscriber_left {
        super::note!(
            "boomsim publish: warning: the subscriber on `{out_topic}` left during the replay"
        );
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cli::{Cli, Command};
    use clap::Parser;

    fn os(args: &[&str]) -> Vec<std::ffi::OsString> {
        args.iter().map(Into::into).collect()
    }

    #[test]
    fn replay_publish_is_an_alias_of_publish() {
        let alias = replay_publish_alias(os(&[
            "boomsim",
            "replay",
            "--publish",
            "run.mcap",
            "--publish-topic",
            "/sat1/boom/deploy_speed",
            "--wall-clock",
        ]));
        assert_eq!(
            alias,
            os(&[
                "boomsim",
                "publish",
                "run.mcap",
                "--publish-topic",
                "/sat1/boom/deploy_speed",
                "--wall-clock"
            ])
        );
        let cli = Cli::try_parse_from(alias).unwrap();
        assert_eq!(
            cli.command,
            Some(Command::Publish(PublishArgs {
                file: "run.mcap".into(),
                topic: "/boom/deploy_speed".into(),
                publish_topic: Some("/sat1/boom/deploy_speed".into()),
                clock_topic: "/clock".into(),
                wall_clock: true,
                wait: 20.0,
                network: false,
            }))
        );
        // Not an alias: other commands, and replay without --publish.
        for args in [
            &["boomsim", "replay", "run.mcap", "--check"][..],
            &["boomsim", "node", "--publish-rate", "10"][..],
        ] {
            assert_eq!(replay_publish_alias(os(args)), os(args));
        }
        // A publish option given to a replay names --publish.
        let msg = misplaced_publish_option(&os(&["boomsim", "replay", "--wall-clock", "a.mcap"]));
        assert!(msg.unwrap().contains("--publish"));
        assert_eq!(
            misplaced_publish_option(&os(&["boomsim", "replay", "--check", "a.mcap"])),
            None
        );
        // What only re-simulating takes is refused by the publish parser.
        let alias =
            replay_publish_alias(os(&["boomsim", "replay", "--publish", "a.mcap", "--check"]));
        assert!(Cli::try_parse_from(alias).is_err());
    }

    /// Issue 12: `replay --publish FILE --wait 1e300` panicked converting
    /// the wait to a Duration; it is now refused at parse time, flag named.
    #[test]
    fn a_wait_beyond_a_day_is_refused_at_parse_time() {
        for bad in ["1e300", "86400.5", "inf", "NaN", "0", "-1"] {
            let flag = format!("--wait={bad}");
            let e = Cli::try_parse_from(["boomsim", "publish", "run.mcap", &flag])
                .unwrap_err()
                .to_string();
            assert!(
                e.contains("--wait") && e.contains("at most 86400.0"),
                "{bad}: {e}"
            );
        }
        let ok =
            Cli::try_parse_from(["boomsim", "publish", "run.mcap", "--wait", "86400"]).unwrap();
        let Some(Command::Publish(p)) = ok.command else {
            panic!("not publish")
        };
        assert_eq!(p.wait, MAX_WAIT);
    }
}
