//! `boomsim node`: run the ROS 2 node.

use std::path::PathBuf;

use anyhow::Context as _;

use boomsim::settings::{NodeRequest, NodeSettings};

use super::ConfigArgs;

/// Run the boom as a ROS 2 node: deployment speed commanded on
/// `boom/deploy_speed`, simulated time on `/clock`, state published.
#[derive(Debug, Clone, Default, PartialEq, clap::Args)]
pub struct NodeArgs {
    #[command(flatten)]
    pub config: ConfigArgs,
    /// Record everything published and every command received to this MCAP
    /// file (ROS 2 bag format; `ros2 bag play FILE`).
    #[arg(long, value_name = "FILE")]
    pub record: Option<PathBuf>,
    /// Publication rate in simulated time [Hz], rounded to whole steps
    /// (default 50; ROS parameter `publish_rate`).
    #[arg(long, value_name = "HZ")]
    pub publish_rate: Option<f64>,
    /// Simulated seconds per wall second; 0 = as fast as possible
    /// (default 1; ROS parameter `real_time_factor`).
    #[arg(long, value_name = "FACTOR")]
    pub real_time_factor: Option<f64>,
    /// Wall seconds without a command before the commanded speed is set to
    /// zero; 0 disables (default 2; ROS parameter `watchdog_timeout`).
    #[arg(long, value_name = "SECONDS")]
    pub watchdog_timeout: Option<f64>,
    /// Stop by itself at this simulated time [s] (default: run until
    /// SIGINT/SIGTERM; ROS parameter `stop_time`).
    #[arg(long, value_name = "SECONDS")]
    pub stop_time: Option<f64>,
    /// Hold the simulated clock at t = 0 until the first command arrives on
    /// `boom/deploy_speed` (the initial state and /clock are published once
    /// a second meanwhile), so that `boomsim replay --publish` meets the
    /// boom in its initial state (ROS parameter `start_paused`).
    #[arg(long)]
    pub start_paused: bool,
    /// Keep DDS on the loopback interface (as ROS_LOCALHOST_ONLY=1 or
    /// ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST do). This is the default.
    #[arg(long, conflicts_with = "network")]
    pub localhost_only: bool,
    #[command(flatten)]
    pub ros: super::ros_args::RosGraphArgs,
    /// Serve the node's run live to Foxglove over its WebSocket protocol at
    /// ADDR (HOST:PORT, default 127.0.0.1:8765, loopback), speed commands
    /// from the GUI included. Give it before --ros-args.
    #[arg(long, value_name = "ADDR", num_args = 0..=1,
          default_missing_value = boomsim::live::DEFAULT_ADDR,
          value_parser = super::live_args::parse_live_addr)]
    pub live: Option<std::net::SocketAddr>,
}

impl NodeArgs {
    pub fn request(&self) -> NodeRequest {
        NodeRequest {
            config_source: self
                .config
                .config
                .as_ref()
                .map(|p| p.display().to_string())
                .unwrap_or_default(),
            record: self.record.clone(),
            publish_rate: self.publish_rate,
            real_time_factor: self.real_time_factor,
            watchdog_timeout: self.watchdog_timeout,
            stop_time: self.stop_time,
            start_paused: self.start_paused,
            localhost_only: self.localhost_only,
            network: self.ros.network,
            ros_args: self.ros.ros_args.clone(),
        }
    }
}

pub fn run(args: &NodeArgs) -> anyhow::Result<()> {
    // Everything that can be refused is checked before the network is touched.
    let settings = NodeSettings::resolve(&args.request(), &|k| std::env::var(k).ok())?;
    let loaded = args.config.load()?;
    // Refused before the live view or the recording is opened (the node's
    // start checks it again, for library callers).
    boomsim::settings::check_configuration(&loaded.params, &loaded.source)?;
    let params = &loaded.params;
    let extra = boomsim::node::params::config_parameters(params);
    // Opened before the network: an unwritable path fails first.
    let recorder = match &settings.record {
        Some(path) => Some(boomsim::run::CrashSafeRecorder::create_for_node(
            path,
            &settings.topics,
            &boomsim::record::RunMetadata {
                config_toml: loaded.toml_text.clone(),
                config_source: loaded.source.clone(),
            },
        )?),
        None => None,
    };
    let stop =
        boomsim::run::StopFlag::install().context("installing the SIGINT/SIGTERM handler")?;
    let live = super::live_args::LiveArgs {
        live: args.live,
        real_time_factor: None,
    }
    .start(
        "node",
        &settings.topics,
        true,
        boomsim::node::params::live_parameters(
            &boomsim::node::params::declared(&settings, params.solver.time_step, &extra),
            super::live_args::config_parameters(&loaded.toml_text, Vec::new()),
        ),
    )?;
    let summary = boomsim::node::run_with_live(&loaded, &settings, recorder, live, &stop)?;
    super::note!(
        "boomsim node: stopped at t = {:.6} s after {} steps; {} commands received \
         ({} refused, {} clamped, {} watchdog stops){}",
        summary.final_time,
        summary.steps,
        summary.stats.received,
        summary.stats.rejected,
        summary.stats.clamped,
        summary.stats.watchdog_trips,
        summary
            .solver_failure
            .map(|e| format!("; solver stopped: {e}"))
            .unwrap_or_default()
    );
    // A recording that stopped early fails the run (the node published to
    // the end; the file holds the run up to the failure).
    if let Some(failure) = summary.recording_failure {
        anyhow::bail!("{failure} (the node published to the end without it)");
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::Parser;

    #[derive(Debug, clap::Parser)]
    struct Cli {
        #[command(flatten)]
        node: NodeArgs,
    }

    #[test]
    fn ros_args_are_passed_through_after_the_flags() {
        let cli = Cli::try_parse_from([
            "boomsim",
            "--real-time-factor",
            "0",
            "--ros-args",
            "-r",
            "__ns:=/sat1",
            "-p",
            "publish_rate:=10",
        ])
        .unwrap();
        assert_eq!(cli.node.real_time_factor, Some(0.0));
        assert_eq!(
            cli.node.ros.ros_args,
            ["--ros-args", "-r", "__ns:=/sat1", "-p", "publish_rate:=10"]
        );
    }
}
