//! `boomsim`: the command-line front end. The exit code is decided here.

use clap::Parser;

mod cli;

use cli::{Cli, Command};

fn main() -> std::process::ExitCode {
    let cli = Cli::parse();
    let result = match &cli.command {
        Some(Command::Static(args)) => cli::static_shape::run(args),
        Some(Command::Simulate(args)) => cli::simulate::run(args),
        Some(Command::Info(args)) => cli::info::run(args),
        Some(Command::Replay(args)) => match args.publish_args() {
            Some(publish) => cli::publish::run(&publish),
            None => cli::replay::run(args),
        },
        Some(Command::Publish(args)) => cli::publish::run(args),
        Some(Command::Sweep(args)) => cli::sweep::run(args),
        Some(Command::Plot(args)) => cli::plot::run(args).map(|_| ()).map_err(Into::into),
        #[cfg(feature = "ros2")]
        Some(Command::Node(args)) => cli::node::run(args),
        // The main job: the ROS 2 node on the embedded default boom (or,
        // built without ROS, the offline run of it).
        #[cfg(feature = "ros2")]
        None => cli::node::run(&cli::node::NodeArgs::default()),
        #[cfg(not(feature = "ros2"))]
        None => cli::simulate::run(&cli::simulate::SimulateArgs {
            config: cli::ConfigArgs::default(),
            csv: None,
            commands: Vec::new(),
            base_commands: Vec::new(),
            record: Default::default(),
            live: Default::default(),
        }),
    };
    match result {
        Ok(()) => std::process::ExitCode::SUCCESS,
        // A closed stdout (`boomsim simulate | head -1`) is not an error.
        Err(e)
            if e.chain().any(|c| {
                c.downcast_ref::<std::io::Error>()
                    .is_some_and(|io| io.kind() == std::io::ErrorKind::BrokenPipe)
            }) =>
        {
            std::process::ExitCode::SUCCESS
        }
        Err(e) => {
            cli::note!("boomsim: error: {}", boomsim::error_text(e.as_ref()));
            // `sweep` and `sweep merge` tell a scheduler more than failure.
            use boomsim::sweep::{SweepError, SweepExit};
            let exit = e
                .downcast_ref::<SweepExit>()
                .copied()
                .or_else(|| e.downcast_ref::<SweepError>().and_then(SweepError::exit));
            match exit {
                Some(exit) => std::process::ExitCode::from(exit.code()),
                None => std::process::ExitCode::FAILURE,
            }
        }
    }
}
