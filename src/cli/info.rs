//! `boomsim info run.mcap`: topics, message counts, time span, the stored
//! configuration and a summary of the last state (where the boom is, its
//! energies and last energy balance, the guide's reaction).

use std::fmt::Write as _;
use std::path::PathBuf;

use boomsim::core::Phase;
use boomsim::record::{run_keys, topics, ReadError, Recording};
use boomsim::wire::BoomState;

/// Arguments of `info`.
#[derive(Debug, Clone, PartialEq, clap::Args)]
pub struct InfoArgs {
    /// A recording made by `boomsim simulate --out` (or the ROS 2 node).
    #[arg(value_name = "FILE.mcap")]
    pub file: PathBuf,
    /// Leave out the stored configuration.
    #[arg(long, conflicts_with = "config_only")]
    pub no_config: bool,
    /// Print only the stored configuration (TOML), to rerun the recorded
    /// run: `boomsim info --config-only run.mcap > run.toml && boomsim
    /// simulate --config run.toml`.
    #[arg(long)]
    pub config_only: bool,
}

fn seconds(ns: u64) -> f64 {
    ns as f64 * 1e-9
}

/// What `info` prints.
#[derive(Debug)]
pub struct InfoReport {
    pub text: String,
    /// Set if the file is truncated or damaged.
    pub warning: Option<String>,
    /// Set if the run summary cannot be made (no `/boom/state` message):
    /// `info` then fails after printing the rest.
    pub summary_error: Option<ReadError>,
}

/// The report on `args.file`; fails only if the file cannot be read.
pub fn report(args: &InfoArgs) -> Result<InfoReport, ReadError> {
    let rec = Recording::open_topics(&args.file, &[topics::STATE])?;
    let warning = rec
        .damage
        .as_ref()
        .map(|d| format!("{}: {d}", args.file.display()));
    let mut out = String::new();
    let _ = writeln!(out, "file:      {}", args.file.display());
    let _ = writeln!(
        out,
        "profile:   {} (written by {})",
        rec.profile, rec.library
    );
    let stats = rec.topic_stats();
    let _ = writeln!(
        out,
        "messages:  {} on {} topics",
        rec.message_count(),
        stats.len()
    );
    if let Some((first, last)) = rec.time_span() {
        let _ = writeln!(
            out,
            "time span: {:.6} s .. {:.6} s of simulated time ({:.6} s)",
            seconds(first),
            seconds(last),
            seconds(last - first)
        );
    }
    let width = stats.iter().map(|s| s.topic.len()).max().unwrap_or(0);
    let type_width = stats.iter().map(|s| s.type_name.len()).max().unwrap_or(0);
    let _ = writeln!(out, "topics:");
    for s in &stats {
        let span = match (s.first_log_time, s.last_log_time) {
            (Some(a), Some(b)) => format!("{:.6} .. {:.6} s", seconds(a), seconds(b)),
            _ => "-".to_string(),
        };
        let _ = writeln!(
            out,
            "  {:width$}  {:type_width$}  {:>8} msgs  {span}",
            s.topic, s.type_name, s.count
        );
    }
    if !args.no_config {
        match rec.config_toml() {
            Ok(toml) => {
                let source = rec.run_value(run_keys::CONFIG_SOURCE).unwrap_or("?");
                let version = rec.run_value(run_keys::SOLVER_VERSION).unwrap_or("?");
                let every = rec.run_value(run_keys::RECORD_EVERY).unwrap_or("?");
                let _ = writeln!(
                    out,
                    "configuration (from {source}; {version}; recorded {every}):"
                );
                for line in toml.lines() {
                    let _ = writeln!(out, "  {line}");
                }
            }
            Err(e) => {
                let _ = writeln!(out, "configuration: none stored ({e})");
            }
        }
    }
    let states = match rec.decode_nonempty::<BoomState>(topics::STATE) {
        Ok(s) => s,
        Err(e) => {
            return Ok(InfoReport {
                text: out,
                warning,
                summary_error: Some(e),
            })
        }
    };
    let (_, last) = states.last().expect("decode_nonempty returned a message");
    let phase = Phase::from_code(last.phase)
        .map(Phase::name)
        .unwrap_or("unknown phase code");
    let (tip_x, tip_y) = (
        last.x.last().copied().unwrap_or(f64::NAN),
        last.y.last().copied().unwrap_or(f64::NAN),
    );
    let _ = writeln!(
        out,
        "summary:   t = {:.6} s (step {}): length {:.6} m, tip at ({:.6}, {:.6}) m, {phase}",
        last.header.stamp.to_seconds(),
        last.step,
        last.deployed_length,
        tip_x,
        tip_y
    );
    let _ = writeln!(
        out,
        "energy:    kinetic {:.4e} J, strain {:.4e} J, gravitational {:.4e} J; \
         last step: change {:.4e} J, dissipated {:.4e} J, residual {:.4e} J",
        last.kinetic_energy,
        last.strain_energy,
        last.gravitational_energy,
        last.energy_change,
        last.dissipated_energy,
        last.energy_residual
    );
    let _ = writeln!(
        out,
        "reaction:  axial {:.4e} N, transverse {:.4e} N, moment {:.4e} N m (guide on the beam, last step)",
        last.reaction_axial_force, last.reaction_transverse_force, last.reaction_moment
    );
    // A turning hub (a fixed base leaves the hub's fields zero).
    let hub_turned = states
        .iter()
        .any(|(_, s)| s.hub_angle != 0.0 || s.hub_rate != 0.0);
    if hub_turned {
        let (_, first) = &states[0];
        let _ = writeln!(
            out,
            "hub:       angle {:.6} rad ({:.2} turns), rate {:.6} rad/s (commanded {:.6}; {:.6} at the start), last step's work on the beam {:.4e} J",
            last.hub_angle,
            last.hub_angle / std::f64::consts::TAU,
            last.hub_rate,
            last.commanded_hub_rate,
            first.hub_rate,
            last.hub_work
        );
    }
    Ok(InfoReport {
        text: out,
        warning,
        summary_error: None,
    })
}

/// Prints the report on stdout and any damage warning on stderr.
pub fn run(args: &InfoArgs) -> Result<(), ReadError> {
    if args.config_only {
        let rec = Recording::open_topics(&args.file, &[])?;
        if let Some(d) = &rec.damage {
            eprintln!("warning: {}: {d}", args.file.display());
        }
        print!("{}", rec.config_toml()?);
        return Ok(());
    }
    let report = report(args)?;
    if let Some(w) = &report.warning {
        eprintln!("warning: {w}");
    }
    print!("{}", report.text);
    match report.summary_error {
        Some(e) => Err(e),
        None => Ok(()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::Parser;

    #[derive(Debug, Parser)]
    struct Cmd {
        #[command(flatten)]
        info: InfoArgs,
    }

    #[test]
    fn info_parses_a_file_and_the_no_config_flag() {
        let c = Cmd::try_parse_from(["x", "a.mcap", "--no-config"]).unwrap();
        assert_eq!(
            c.info,
            InfoArgs {
                file: "a.mcap".into(),
                no_config: true,
                config_only: false,
            }
        );
        assert!(Cmd::try_parse_from(["x"]).is_err());
        assert!(Cmd::try_parse_from(["x", "a.mcap", "--no-config", "--config-only"]).is_err());
    }
}
