//! `boomsim publish FILE.mcap` (also spelled `boomsim replay --publish
//! FILE.mcap`), the front end of [`boomsim::publish::playback::play`]: play
//! every command stream a recording holds into a live node, what `ros2 bag
//! play` does, but paced by the node's `/clock` ([`boomsim::publish::playback`])
//! so that the commands meet the simulation at their recorded *simulated*
//! times whatever the node's real-time factor.
//!
//! What is played ([`boomsim::run::playlist`]): the speed commands of
//! `--topic`, the hub rate commands (`base_rate` beside it) and the
//! `~/deploy_to` goals (`length_goal` beside it), each at the boundary it
//! was handed over at, in the order the node handed them to its core. A
//! cancelled goal is in the recording as the 0 m/s command its brake is,
//! with a cancel marker beside it (`length_goal_cancel`), and is played as
//! a cancel request for the goal in force, on which the live node brakes
//! by itself (a recording without markers plays the brake as the 0 m/s
//! command); a preempting goal as the goal it is.
//! The live node is named by the same `--ros-args` it was started with
//! (`-r __ns:=/sat1`, `-r __node:=boom2`, topic remaps): its speed and
//! hub rate topics, its action and its clock ([`boomsim::publish::player`]).
//!
//! Which times: in a boomsim recording (it stores its configuration) the
//! log times are simulated times from the run's start, kept as they are;
//! if nothing starts the run at t = 0 (a node run, where the boom started
//! at the configured `deployment.speed`), that initial speed is sent
//! first, at 0, which changes nothing in the boom and starts the replay
//! from the run's start. In any other command log (`ros2 bag record` of a
//! teleop) log times are wall times, offset so the first command is at 0.
//! For the live node to reproduce the recorded run it has to start where
//! the recording started: run it with the recording's configuration and
//! `--start-paused`, so that the first item is applied at its first step.
//! Each item then lands on its recorded boundary when its delivery fits in
//! the node's wait between two steps (see [`boomsim::publish::playback`]),
//! and on the next one otherwise; the node's own `--record` shows exactly
//! when each was applied, and replays offline bit for bit.

#[cfg(feature = "ros2")]
use std::io::Write as _;
use std::path::PathBuf;
#[cfg(feature = "ros2")]
use std::time::Duration;

use anyhow::bail;
use clap::Args;

#[cfg(feature = "ros2")]
use boomsim::publish::playback::{play, Pacing};
#[cfg(feature = "ros2")]
use boomsim::publish::player::{Needs, NodePlayer, PlayerNames};
use boomsim::record::{topic_names, Recording};
use boomsim::run::playlist::{Playlist, PlaylistTopics};
use boomsim::run::{stored_config, Offset};
#[cfg(feature = "ros2")]
use boomsim::settings::{Discovery, RosArgs};

/// Play a recording's commands, hub rates and goals into a running node.
#[derive(Debug, Args, Clone, PartialEq)]
pub struct PublishArgs {
    /// A recording (`simulate --out`, the node's `--record`) or any MCAP
    /// file with std_msgs/msg/Float64 speed commands.
    #[arg(value_name = "FILE.mcap")]
    pub file: PathBuf,
    /// Speed command topic to read (std_msgs/msg/Float64, m/s); the hub
    /// rates (`base_rate`) and goals (`length_goal`) are read beside it.
    #[arg(long, value_name = "TOPIC", default_value = topic_names::DEPLOY_SPEED)]
    pub topic: String,
    #[command(flatten)]
    pub node: LiveNodeArgs,
}

/// The live node a recording is played into, and how: the options of
/// `publish` that `replay` takes only with `--publish`.
#[derive(Debug, Args, Clone, PartialEq)]
pub struct LiveNodeArgs {
    /// Topic to publish the speed commands on (default: the node's
    /// `boom/deploy_speed` under the --ros-args namespace and remaps).
    #[arg(long, value_name = "TOPIC")]
    pub publish_topic: Option<String>,
    /// The node's clock topic (rosgraph_msgs/msg/Clock; default: the
    /// node's `/clock`, remaps applied).
    #[arg(long, value_name = "TOPIC")]
    pub clock_topic: Option<String>,
    /// Pace by wall time, as `ros2 bag play` does, instead of the node's
    /// /clock (for a node that publishes no clock).
    #[arg(long)]
    pub wall_clock: bool,
    /// Seconds to wait for the node (its command subscribers, action
    /// server and tip pose as needed, and its first /clock sample).
    #[arg(long, value_name = "SECONDS", default_value_t = 20.0, value_parser = parse_wait)]
    pub wait: f64,
    #[command(flatten)]
    pub ros: super::ros_args::RosGraphArgs,
}

impl Default for LiveNodeArgs {
    /// As parsed from no option.
    fn default() -> LiveNodeArgs {
        LiveNodeArgs {
            publish_topic: None,
            clock_topic: None,
            wall_clock: false,
            wait: 20.0,
            ros: Default::default(),
        }
    }
}

/// The ids of [`LiveNodeArgs`]' arguments, for `replay`, which takes them
/// only with `--publish`.
pub const LIVE_NODE_ARGS: [&str; 6] = [
    "publish_topic",
    "clock_topic",
    "wall_clock",
    "wait",
    "network",
    "ros_args",
];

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

/// Everything after the file and the options must be a `--ros-args`
/// section (clap takes any word there as the node's ROS arguments).
fn unexpected_before_ros_args(args: &PublishArgs) -> anyhow::Result<()> {
    match args.node.ros.ros_args.first() {
        Some(word) if word != "--ros-args" => bail!(
            "unexpected argument `{word}`: publish takes FILE.mcap and its options, then the \
             node's `--ros-args -r __ns:=NS ..`; `{word}` is not one of them (`replay` without \
             --publish re-simulates a file)"
        ),
        _ => Ok(()),
    }
}

/// The play list of the file: a boomsim recording's items at their
/// simulated times (the configured initial speed first, at 0, if nothing
/// starts the run there), any other command log's shifted to start at 0.
fn playlist_of(rec: &Recording, args: &PublishArgs) -> anyhow::Result<(Playlist, Option<f64>)> {
    let path = &args.file;
    // A boomsim recording: simulated times, from the run's start.
    let (initial_speed, step) = match stored_config(rec, &[]) {
        Ok(cfg) => (
            Some(cfg.params.deployment.speed),
            Some(cfg.params.solver.time_step),
        ),
        Err(boomsim::run::StoredConfigError::Missing(_)) => (None, None),
        Err(e) => return Err(e.into()),
    };
    let offset = match initial_speed {
        Some(_) => Offset::None,
        None => Offset::FirstToZero,
    };
    let mut list = Playlist::from_recording(rec, &args.topic, offset)?;
    let first = list.items().first().map(|i| i.log_time);
    if let (Some(speed), Some(first)) = (initial_speed, first) {
        if list.start_with_speed(speed) {
            super::note!(
                "boomsim publish: the first item of `{}` is at t = {:.6} s; sending the \
                 configured initial speed {speed} m/s at t = 0 first, so the node runs from \
                 the recording's start",
                path.display(),
                first as f64 * 1e-9
            );
        }
    }
    if list.is_empty() {
        bail!(
            "`{}` has no command on `{}` to publish (a std_msgs/msg/Float64 topic; choose it \
             with --topic), nor hub rates or goals beside it",
            path.display(),
            args.topic
        );
    }
    Ok((list, step))
}

/// The file's play list, checked (read, in order, not empty), and the
/// recorded run's time step if the file says.
fn read_playlist(args: &PublishArgs) -> anyhow::Result<(Playlist, Option<f64>)> {
    let t = PlaylistTopics::beside(&args.topic);
    let rec = Recording::open_topics(&args.file, &[&t.speed, &t.hub_rate, &t.goal, &t.cancel])?;
    if let Some(d) = &rec.damage {
        super::note!("boomsim: warning: {}: {d}", args.file.display());
    }
    playlist_of(&rec, args)
}

#[cfg(not(feature = "ros2"))]
pub fn run(args: &PublishArgs) -> anyhow::Result<()> {
    unexpected_before_ros_args(args)?;
    read_playlist(args)?;
    bail!("publish needs DDS: this boomsim was built without the `ros2` feature");
}

/// The node's names from `--ros-args`, with the two topic overrides.
#[cfg(feature = "ros2")]
fn node_names(args: &PublishArgs) -> anyhow::Result<PlayerNames> {
    let ros = RosArgs::parse(&args.node.ros.ros_args)?;
    if let Some((what, _)) = [
        ("-p", !ros.params.is_empty()),
        ("--params-file", !ros.params_files.is_empty()),
        ("--log-level", ros.log_level.is_some()),
    ]
    .into_iter()
    .find(|(_, given)| *given)
    {
        bail!(
            "`{what}` in --ros-args: publish takes only the node's names there (-r __ns:=NS, \
             -r __node:=NAME, -r FROM:=TO, as given to `boomsim node`)"
        );
    }
    let mut names = PlayerNames::of_node(&ros);
    if let Some(t) = &args.node.publish_topic {
        names.speed = t.clone();
    }
    if let Some(t) = &args.node.clock_topic {
        names.clock = t.clone();
    }
    Ok(names)
}

/// What was published, where, and how close to its recorded time.
#[cfg(feature = "ros2")]
fn report_published(
    file: &std::path::Path,
    names: &PlayerNames,
    counts: &boomsim::run::playlist::StreamCounts,
    report: &boomsim::publish::playback::PlaybackReport,
) -> std::io::Result<()> {
    let file = file.display();
    let mut streams = vec![format!(
        "{} speed commands on `{}`",
        counts.speeds, names.speed
    )];
    if counts.hub_rates > 0 {
        streams.push(format!(
            "{} hub rate commands on `{}`",
            counts.hub_rates, names.hub_rate
        ));
    }
    if counts.goals > 0 {
        streams.push(format!("{} goals to `{}`", counts.goals, names.action));
    }
    if counts.cancels > 0 {
        streams.push(format!(
            "{} cancel requests to `{}`",
            counts.cancels, names.action
        ));
    }
    let streams = streams.join(", ");
    match report.anchor {
        Some(a) => writeln!(
            std::io::stdout(),
            "published {streams} from `{file}`, paced by `{}`: node time {a:.4} s to {:.4} s, \
             each sent at most {:.1} ms of simulated time after its recorded time (by the \
             node's clock as extrapolated here; delivery adds about a step, and the node's \
             --record shows when each was applied)",
            names.clock,
            a + report.span,
            1e3 * report.max_late
        )?,
        None => writeln!(
            std::io::stdout(),
            "published {streams} from `{file}` over {:.4} s of wall time, each at most {:.1} \
             ms late",
            report.span,
            1e3 * report.max_late
        )?,
    }
    Ok(())
}

#[cfg(feature = "ros2")]
pub fn run(args: &PublishArgs) -> anyhow::Result<()> {
    unexpected_before_ros_args(args)?;
    let (list, step) = read_playlist(args)?;
    let names = node_names(args)?;
    let discovery = Discovery::resolve(false, args.node.ros.network, &|k| std::env::var(k).ok())?;
    let pacing = Pacing {
        wall_clock: args.node.wall_clock,
        wait: Duration::from_secs_f64(args.node.wait),
        domain: format!(
            "ROS domain {}{}",
            discovery.domain_id,
            if discovery.localhost_only {
                ", loopback only"
            } else {
                ""
            }
        ),
        step,
    };
    let counts = list.counts();
    let needs = Needs {
        hub_rates: counts.hub_rates > 0,
        goals: counts.goals + counts.cancels > 0,
    };
    let player = NodePlayer::open(discovery.domain_id, discovery.localhost_only, &names, needs)?;
    super::note!(
        "boomsim publish: waiting for the node `{}` (a subscriber on `{}`; {})",
        names.node,
        names.speed,
        pacing.domain
    );
    let result = play(&player, &list, &pacing);
    player.shutdown();
    let report = result?;
    report_published(&args.file, &names, &counts, &report)?;
    if report.subscriber_left {
        super::note!(
            "boomsim publish: warning: the subscriber on `{}` left during the replay",
            names.speed
        );
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cli::{Cli, Command};
    use clap::Parser;

    /// The command a line parses to, with `replay --publish` taken as the
    /// `publish` it is.
    fn parsed(line: &[&str]) -> Result<PublishArgs, String> {
        match Cli::try_parse_from(line)
            .map_err(|e| e.to_string())?
            .command
        {
            Some(Command::Publish(p)) => Ok(p),
            Some(Command::Replay(r)) => r
                .publish_args()
                .ok_or_else(|| format!("{line:?} is a replay without --publish")),
            other => Err(format!("{line:?} parsed as {other:?}")),
        }
    }

    /// `replay --publish` is `publish`: each line, with `--publish`
    /// anywhere among the options, parses to what the `publish` line it
    /// spells does (the oracle: the `publish` line, parsed by clap).
    #[test]
    fn replay_publish_is_an_alias_of_publish() {
        let publish = PublishArgs {
            file: "run.mcap".into(),
            topic: "/boom/deploy_speed".into(),
            node: LiveNodeArgs {
                publish_topic: Some("/sat1/boom/deploy_speed".into()),
                clock_topic: None,
                wall_clock: true,
                wait: 20.0,
                ros: Default::default(),
            },
        };
        let options = ["--publish-topic", "/sat1/boom/deploy_speed", "--wall-clock"];
        let spelled = |before: &[&str], after: &[&str]| -> Vec<String> {
            ["boomsim"]
                .iter()
                .chain(before)
                .chain(&["run.mcap"])
                .chain(after)
                .map(|w| w.to_string())
                .collect()
        };
        let lines = [
            spelled(&["publish"], &options),
            spelled(&["replay", "--publish"], &options),
            spelled(&["replay"], &[&["--publish"][..], &options].concat()),
            spelled(&["replay"], &[&options[..], &["--publish"]].concat()),
            spelled(&["replay", "--wall-clock", "--publish"], &options[..2]),
        ];
        for line in lines {
            let line: Vec<&str> = line.iter().map(String::as_str).collect();
            assert_eq!(parsed(&line), Ok(publish.clone()), "{line:?}");
        }
        // Not an alias: replay without --publish re-simulates.
        let Some(Command::Replay(r)) =
            Cli::try_parse_from(["boomsim", "replay", "run.mcap", "--check"])
                .unwrap()
                .command
        else {
            panic!("not replay")
        };
        assert!(r.check && r.publish_args().is_none());
        // A publish option given to a replay names --publish.
        for line in [
            &["boomsim", "replay", "--wall-clock", "a.mcap"][..],
            &["boomsim", "replay", "a.mcap", "--wait", "3"][..],
            &[
                "boomsim",
                "replay",
                "a.mcap",
                "--ros-args",
                "-r",
                "__ns:=/sat1",
            ][..],
        ] {
            let e = parsed(line).unwrap_err();
            assert!(e.contains("--publish"), "{line:?}: {e}");
        }
        // What only re-simulating takes is refused, named, before anything
        // is read.
        for (line, word) in [
            (
                &["boomsim", "replay", "--publish", "a.mcap", "--check"][..],
                "--check",
            ),
            (
                &[
                    "boomsim",
                    "replay",
                    "--config",
                    "x.toml",
                    "a.mcap",
                    "--publish",
                ][..],
                "--config",
            ),
            (&["boomsim", "publish", "a.mcap", "--csv", "x"][..], "--csv"),
        ] {
            let e = match parsed(line) {
                Err(clap) => clap,
                Ok(p) => unexpected_before_ros_args(&p).unwrap_err().to_string(),
            };
            assert!(e.contains(word), "{e}");
        }
    }

    /// The node's ROS arguments come after the options, as for `boomsim
    /// node`, through the alias too.
    #[test]
    fn ros_args_follow_the_file_and_the_options() {
        for verb in [&["publish"][..], &["replay", "--publish"]] {
            let line: Vec<&str> = ["boomsim"]
                .iter()
                .chain(verb)
                .chain(&[
                    "run.mcap",
                    "--wait",
                    "5",
                    "--ros-args",
                    "-r",
                    "__ns:=/sat1",
                    "-r",
                    "__node:=boom2",
                ])
                .copied()
                .collect();
            let p = parsed(&line).unwrap();
            assert_eq!(p.file, PathBuf::from("run.mcap"));
            assert_eq!(p.node.wait, 5.0);
            assert_eq!(
                p.node.ros.ros_args,
                ["--ros-args", "-r", "__ns:=/sat1", "-r", "__node:=boom2"]
            );
        }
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
        assert_eq!(p.node.wait, MAX_WAIT);
    }
}
