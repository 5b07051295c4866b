//! The command line: a thin clap front end over the library.

use std::path::PathBuf;

use clap::{Args, Parser, Subcommand};

pub mod info;
pub mod live_args;
#[cfg(feature = "ros2")]
pub mod node;
pub mod plot;
pub mod publish;
pub mod record_args;
pub mod replay;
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
