//! `boomsim info run.mcap`: topics, message counts, time span, the model
//! (planar or spatial), the stored configuration and a summary of the last
//! state (where the boom is, its energies and last energy balance, the
//! guide's reaction; in the spatial model also the tip's z and section
//! orientation, the largest |tip z| of the run and the reaction out of the
//! plane). The file is read as a stream: only the first and last states
//! are kept.

use std::fmt::Write as _;
use std::path::PathBuf;

use boomsim::core::spatial::Model;
use boomsim::core::Phase;
use boomsim::record::{
    run_keys, topic_names, Keep, ReadError, Recording, RecordingStream, TopicStream,
};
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

/// Whether `e` is about the file as a whole (then nothing is reported)
/// rather than about its states (then the rest is still reported).
fn is_file_error(e: &ReadError) -> bool {
    matches!(
        e,
        ReadError::Open { .. }
            | ReadError::IsDirectory { .. }
            | ReadError::NotMcap { .. }
            | ReadError::DecompressionBomb { .. }
    )
}

/// What the summary needs of the recorded states, gathered as they stream
/// past: the first and the last, and whether the hub ever turned.
#[derive(Debug, Default)]
struct StateSummary {
    first: Option<BoomState>,
    last: Option<BoomState>,
    hub_turned: bool,
    /// The largest |z| of the tip [m] over the states.
    peak_tip_z: f64,
    /// Whether a node ever left the x-y plane or its section turned about
    /// another axis than z.
    left_the_plane: bool,
}

impl StateSummary {
    fn add(&mut self, state: BoomState) {
        self.hub_turned |= state.hub_angle != 0.0 || state.hub_rate != 0.0;
        if let Some(z) = state.z.last() {
            self.peak_tip_z = self.peak_tip_z.max(z.abs());
        }
        self.left_the_plane |= [&state.z, &state.qx, &state.qy]
            .iter()
            .any(|values| values.iter().any(|&v| v != 0.0));
        if self.first.is_none() {
            self.first = Some(state);
        } else {
            self.last = Some(state);
        }
    }

    fn last(&self) -> Option<&BoomState> {
        self.last.as_ref().or(self.first.as_ref())
    }
}

/// The report on `args.file`; fails only if the file cannot be read. The
/// states are read as a stream (one at a time, in file order), so the
/// memory does not grow with the length of the recording.
pub fn report(args: &InfoArgs) -> Result<InfoReport, ReadError> {
    let mut states = TopicStream::<BoomState, _>::open(&args.file, topic_names::STATE)?.nonempty();
    let mut summary = StateSummary::default();
    let mut summary_error = None;
    for item in states.by_ref() {
        match item {
            Ok((_, state)) => summary.add(state),
            Err(e) if is_file_error(&e) => return Err(e),
            Err(e) => {
                summary_error = Some(e);
                break;
            }
        }
    }
    // The rest of the file, for the counts (after a state that cannot be
    // decoded, say).
    let rec = states.finish()?;
    let warning = rec
        .damage
        .as_ref()
        .map(|d| format!("{}: {d}", args.file.display()));
    let mut out = String::new();
    write_contents(&mut out, &args.file, &rec);
    let spatial = write_model(&mut out, &rec, &summary);
    if !args.no_config {
        write_configuration(&mut out, &rec);
    }
    if summary_error.is_none() {
        if let Some(last) = summary.last() {
            write_last_state(&mut out, last, summary.hub_turned, summary.first.as_ref());
            if spatial {
                write_out_of_plane(&mut out, last, summary.peak_tip_z);
            }
        }
    }
    Ok(InfoReport {
        text: out,
        warning,
        summary_error,
    })
}

/// The file's profile, message counts, time span and topics.
fn write_contents(out: &mut String, file: &std::path::Path, rec: &Recording) {
    let _ = writeln!(out, "file:      {}", file.display());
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
    if rec.undeclared_messages > 0 {
        let _ = writeln!(
            out,
            "undeclared: {} messages on channel ids that no channel record declares (not read)",
            rec.undeclared_messages
        );
    }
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
}

/// The model of the run: `solver.model` of the stored configuration, else
/// what the states show; returns whether it is the spatial one.
fn write_model(out: &mut String, rec: &Recording, states: &StateSummary) -> bool {
    let stored = boomsim::run::stored_config(rec, &[]).ok();
    let (spatial, how) = match stored {
        Some(c) => (
            matches!(c.model, Model::Spatial(_)),
            "solver.model of the stored configuration",
        ),
        None if states.left_the_plane => (
            true,
            "no stored configuration; the states leave the x-y plane",
        ),
        None => (
            false,
            "no stored configuration; the states stay in the x-y plane",
        ),
    };
    let name = if spatial { "spatial" } else { "planar" };
    let _ = writeln!(out, "model:     {name} ({how})");
    spatial
}

/// The spatial model's part of the last state: the tip's z and section
/// orientation, the largest |tip z| of the run, the reaction out of the
/// plane.
fn write_out_of_plane(out: &mut String, last: &BoomState, peak_tip_z: f64) {
    let tip = |values: &[f64]| values.last().copied().unwrap_or(f64::NAN);
    let _ = writeln!(
        out,
        "tip:       z = {:.6} m (largest |z| of the run {:.6} m), section orientation \
         (qw, qx, qy, qz) = ({:.6}, {:.6}, {:.6}, {:.6})",
        tip(&last.z),
        peak_tip_z,
        tip(&last.qw),
        tip(&last.qx),
        tip(&last.qy),
        tip(&last.qz)
    );
    let _ = writeln!(
        out,
        "reaction out of the plane: lateral {:.4e} N, torsional moment {:.4e} N m, lateral moment {:.4e} N m",
        last.reaction_lateral_force, last.reaction_torsional_moment, last.reaction_lateral_moment
    );
}

/// The stored configuration, with where it came from, or why there is none.
fn write_configuration(out: &mut String, rec: &Recording) {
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

/// The last recorded state: time, length, tip, phase, energies, the guide's
/// reaction and, for a hub that turned, the hub (`first`: the first state).
fn write_last_state(
    out: &mut String,
    last: &BoomState,
    hub_turned: bool,
    first: Option<&BoomState>,
) {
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
    if let (true, Some(first)) = (hub_turned, first) {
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
}

/// Prints the report on stdout and any damage warning on stderr.
/// (A closed stdout ends it with an `EPIPE` error, never a panic.)
pub fn run(args: &InfoArgs) -> anyhow::Result<()> {
    use std::io::Write as _;
    if args.config_only {
        // No message is kept: only the metadata is needed.
        let rec = RecordingStream::open(&args.file, Keep::Topics(&[]))?.finish()?;
        if let Some(d) = &rec.damage {
            super::note!("warning: {}: {d}", args.file.display());
        }
        write!(std::io::stdout(), "{}", rec.config_toml()?)?;
        return Ok(());
    }
    let report = report(args)?;
    if let Some(w) = &report.warning {
        super::note!("warning: {w}");
    }
    write!(std::io::stdout(), "{}", report.text)?;
    match report.summary_error {
        Some(e) => Err(e.into()),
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
