//! `boomsim`: the command-line front end. The exit code is decided here.

use clap::Parser;

mod cli;

use cli::{Cli, Command};

fn main() -> std::process::ExitCode {
    let cli = Cli::parse();
    let result = match &cli.command {
        Some(Command::Static(args)) => cli::static_shape::run(args),
        Some(Command::Simulate(args)) => cli::simulate::run(args),
        Some(Command::Info(args)) => cli::info::run(args).map_err(Into::into),
        Some(Command::Sweep(args)) => cli::sweep::run(args),
        Some(Command::Plot(args)) => cli::plot::run(args).map(|_| ()).map_err(Into::into),
        None => cli::simulate::run(&cli::simulate::SimulateArgs {
            config: cli::ConfigArgs::default(),
            csv: None,
            record: Default::default(),
        }),
    };
    match result {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("boomsim: error: {e:#}");
            std::process::ExitCode::FAILURE
        }
    }
}
