//! TEMPORARY stub (the lead's `src/main.rs` replaces it on merge).
use std::process::ExitCode;

use clap::Parser;

mod cli;

fn main() -> ExitCode {
    let cli = cli::Cli::parse();
    let result: anyhow::Result<()> = match &cli.command {
        cli::Command::Info(a) => cli::info::run(a).map_err(Into::into),
        cli::Command::Plot(a) => cli::plot::run(a).map(|_| ()).map_err(Into::into),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::FAILURE
        }
    }
}
