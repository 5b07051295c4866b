//! The command line: clap derive, one file per subcommand, each parsing
//! its flags (unit-tested by comparing parsed structs), calling the
//! library and printing what it gives; the exit code is decided in
//! `main`. Runs, sweeps, recordings, the live view, the node's settings,
//! the node and the player of recordings (`publish`) are the library's;
//! the one subcommand with logic of its own is `plot`, which draws the
//! paper's figures from recordings (plotters).

use std::path::PathBuf;

use clap::{Args, Parser, Subcommand};

/// `eprintln!` that never panics: with stderr closed (`boomsim node 2>&1 |
/// head -1`) the line is lost but the run, and its recording, go on
/// (`eprintln!` panics on a write error, which ended a recording unfinished).
macro_rules! note {
    ($($arg:tt)*) => {{
        use std::io::Write as _;
        let _ = writeln!(std::io::stderr(), $($arg)*);
    }};
}
pub(crate) use note;

pub mod info;
pub mod live_args;
#[cfg(feature = "ros2")]
pub mod node;
pub mod offline;
pub mod plot;
pub mod publish;
pub mod record_args;
pub mod replay;
pub mod ros_args;
pub mod simulate;
pub mod static_shape;
pub mod sweep;

#[derive(Debug, Parser, PartialEq)]
#[command(
    name = "boomsim",
    version,
    about = "Deploying flexible boom simulator (Downer & Park)"
)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Option<Command>,
}

#[derive(Debug, Subcommand, PartialEq)]
pub enum Command {
    /// Static shape of the clamped beam at full length under gravity.
    Static(static_shape::StaticArgs),
    /// Run the configured deployment for solver.duration as fast as possible.
    Simulate(simulate::SimulateArgs),
    /// Topics, counts, time span, stored configuration and summary of a recording.
    Info(info::InfoArgs),
    /// Plot recordings: tip orbit, beam snapshots or tip deflection.
    Plot(plot::PlotArgs),
    /// Run the boom as a ROS 2 node (speed on boom/deploy_speed; /clock,
    /// boom/tip_pose, boom/shape, boom/state and /tf published).
    #[cfg(feature = "ros2")]
    Node(node::NodeArgs),
    /// Re-run a recording from its stored configuration and commands
    /// (--check: compare every state), or drive the simulator from an MCAP
    /// command log (--config).
    Replay(replay::ReplayArgs),
    /// Republish a recording's commands to a running node, paced by its
    /// /clock (`replay --publish` is an alias); needs the `ros2` feature.
    Publish(publish::PublishArgs),
    /// Parameter sweep: cartesian product of --vary ranges in parallel, one MCAP per case and a summary CSV.
    Sweep(sweep::SweepCommand),
}

/// The progress bar of a long offline run (`simulate`, `replay`): drawn
/// on stderr when it is a terminal, hidden otherwise (logs and pipes get
/// no control characters). Ctrl-C stops the run cleanly, its outputs
/// finished ([`boomsim::run::StopFlag`]).
pub fn step_progress(steps: u64) -> indicatif::ProgressBar {
    use std::io::IsTerminal;
    let target = if std::io::stderr().is_terminal() {
        indicatif::ProgressDrawTarget::stderr()
    } else {
        indicatif::ProgressDrawTarget::hidden()
    };
    let bar = indicatif::ProgressBar::with_draw_target(Some(steps), target);
    if let Ok(style) = indicatif::ProgressStyle::with_template(
        "{bar:40} {pos}/{len} steps, {elapsed} elapsed, ETA {eta} (Ctrl-C stops, outputs finished)",
    ) {
        bar.set_style(style);
    }
    bar
}

/// Refuses an output that names an input or another output (creating an
/// output truncates it: `simulate --config run.toml --out run.toml` used
/// to destroy the configuration). Each path is given with its flag, and
/// paths are compared after resolving links and `..`, so two spellings of
/// one file are caught. Call it before any output is created.
pub fn refuse_outputs_over_inputs(
    outputs: &[(&str, Option<&std::path::Path>)],
    inputs: &[(&str, Option<&std::path::Path>)],
) -> anyhow::Result<()> {
    // An output that does not exist yet cannot be an input; its directory
    // decides whether two outputs are one file.
    let resolve = |p: &std::path::Path| -> Option<PathBuf> {
        std::fs::canonicalize(p).ok().or_else(|| {
            let dir = p.parent().filter(|d| !d.as_os_str().is_empty());
            let dir = std::fs::canonicalize(dir.unwrap_or(std::path::Path::new("."))).ok()?;
            Some(dir.join(p.file_name()?))
        })
    };
    let given = |list: &[(&str, Option<&std::path::Path>)]| -> Vec<(String, PathBuf, PathBuf)> {
        list.iter()
            .filter_map(|(flag, p)| {
                let p = (*p)?;
                Some((flag.to_string(), p.to_owned(), resolve(p)?))
            })
            .collect()
    };
    let outs = given(outputs);
    let ins = given(inputs);
    for (i, (flag, path, real)) in outs.iter().enumerate() {
        let clash = ins
            .iter()
            .chain(&outs[..i])
            .find(|(_, _, other)| other == real);
        if let Some((other_flag, other_path, _)) = clash {
            anyhow::bail!(
                "{flag} `{}` is the same file as {other_flag} `{}`; give another output \
                 name (nothing was written)",
                path.display(),
                other_path.display()
            );
        }
    }
    Ok(())
}

/// `--config FILE` and repeatable `--set KEY=VALUE`.
#[derive(Debug, Args, Clone, PartialEq, Default)]
pub struct ConfigArgs {
    /// Configuration file (TOML); the embedded default when absent.
    #[arg(long, value_name = "FILE")]
    pub config: Option<PathBuf>,
    /// Override a configuration key, e.g. --set deployment.speed=0.1
    /// (TOML value syntax); repeatable.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub sets: Vec<String>,
}

impl ConfigArgs {
    pub fn load(&self) -> Result<boomsim::config::LoadedConfig, boomsim::config::ConfigError> {
        boomsim::config::load(self.config.as_deref(), &self.sets)
    }

    /// Loads the configuration in either model (`solver.model`).
    pub fn load_model(
        &self,
    ) -> Result<(boomsim::config::LoadedConfig, boomsim::config::Model), boomsim::config::ConfigError>
    {
        boomsim::config::load_model(self.config.as_deref(), &self.sets)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_simulate_with_overrides() {
        let cli = Cli::try_parse_from([
            "boomsim",
            "simulate",
            "--config",
            "config/paper-ex1-nu100.toml",
            "--set",
            "solver.elements=12",
            "--set",
            "deployment.speed=1.0",
            "--csv",
            "out.csv",
        ])
        .unwrap();
        let Some(Command::Simulate(args)) = cli.command else {
            panic!("not simulate")
        };
        assert_eq!(
            args.config,
            ConfigArgs {
                config: Some("config/paper-ex1-nu100.toml".into()),
                sets: vec!["solver.elements=12".into(), "deployment.speed=1.0".into()],
            }
        );
        assert_eq!(args.csv, Some(PathBuf::from("out.csv")));
    }

    #[test]
    fn parses_static_json() {
        let cli = Cli::try_parse_from(["boomsim", "static", "--json"]).unwrap();
        assert_eq!(
            cli.command,
            Some(Command::Static(static_shape::StaticArgs {
                config: ConfigArgs::default(),
                json: true,
            }))
        );
    }
}
