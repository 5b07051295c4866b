//! TEMPORARY stub of the command line (the lead's `src/cli/mod.rs` replaces
//! it on merge): only the subcommands of the recording work.

pub mod info;
pub mod plot;
pub mod record_args;

#[derive(Debug, clap::Parser)]
#[command(name = "boomsim", version, about = "Deploying flexible boom simulator")]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Debug, clap::Subcommand)]
pub enum Command {
    /// Topics, counts, time span, stored configuration and summary of a recording.
    Info(info::InfoArgs),
    /// Plot one or more recordings.
    Plot(plot::PlotArgs),
}
