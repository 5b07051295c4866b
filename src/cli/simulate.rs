//! `boomsim simulate`: run the configured deployment offline.

use std::io::Write;
use std::path::PathBuf;

use anyhow::Context;
use clap::Args;

use boomsim::core::spatial::Model;
use boomsim::core::{Simulation, Snapshot, StepInfo};
use boomsim::live::{LiveCounts, LiveView};
use boomsim::run::{CommandSchedule, Flow, OfflineRun, RunEnd, RunObserver, RunTotals};

use super::live_args::LiveArgs;
use super::offline::{interrupted, OfflineStart};
use super::record_args::RecordArgs;
use super::ConfigArgs;

#[derive(Debug, Args, PartialEq)]
pub struct SimulateArgs {
    #[command(flatten)]
    pub config: ConfigArgs,
    /// Write one row per step: t,length,speed,tip_x,tip_y,tip_theta,kinetic,strain,gravity,newton_iters,
    /// then the energy balance of the step [J] energy_change,gravity_work,grid_kinetic,grid_strain,
    /// grid_gravity,dissipation,energy_residual and the guide reaction
    /// reaction_axial,reaction_transverse [N],reaction_moment [N m], a
    /// turning hub's hub_work [J],hub_angle [rad],hub_rate [rad/s], the
    /// tip's out-of-plane tip_z [m] and section quaternion
    /// tip_qw,tip_qx,tip_qy,tip_qz, and numerical_dissipation [J]
    #[arg(long, value_name = "FILE")]
    pub csv: Option<PathBuf>,
    /// At simulated time T [s], command the deployment speed SPEED [m/s]:
    /// handed to the core before the first step that starts at or after T
    /// (and recorded on /boom/deploy_speed then); repeatable, e.g.
    /// --command 2.0=0 --command 3.0=-0.1
    #[arg(long = "command", value_name = "T=SPEED", value_parser = parse_command)]
    pub commands: Vec<(f64, f64)>,
    /// At simulated time T [s], command the hub rate RATE [rad/s] of a
    /// turning base (`base.mode = "prescribed"`), by the same rule
    /// (recorded on /boom/base_rate); repeatable, e.g. --base-command 1.0=2.5
    #[arg(long = "base-command", value_name = "T=RATE", value_parser = parse_base_command)]
    pub base_commands: Vec<(f64, f64)>,
    #[command(flatten)]
    pub record: RecordArgs,
    #[command(flatten)]
    pub live: LiveArgs,
}

/// `T=SPEED` with T >= 0 [s] and SPEED [m/s], both finite.
pub fn parse_command(text: &str) -> Result<(f64, f64), String> {
    let accepted =
        "T=SPEED: a time T >= 0 [s] and a speed [m/s], both finite numbers, e.g. 2.5=-0.1";
    let (t, v) = text
        .split_once('=')
        .ok_or_else(|| format!("`{text}` has no `=`; expected {accepted}"))?;
    let num = |s: &str| s.trim().parse::<f64>().ok().filter(|x| x.is_finite());
    match (num(t), num(v)) {
        (Some(t), Some(v)) if t >= 0.0 => Ok((t, v)),
        _ => Err(format!("`{text}` is not accepted; expected {accepted}")),
    }
}

/// `T=RATE` with T >= 0 [s] and RATE [rad/s], both finite.
pub fn parse_base_command(text: &str) -> Result<(f64, f64), String> {
    parse_command(text).map_err(|e| {
        e.replace("T=SPEED", "T=RATE")
            .replace("a speed [m/s]", "a rate [rad/s]")
    })
}

/// The columns of `--csv` and one row under them (`boomsim::wire::csv`).
pub use boomsim::wire::csv::{csv_row, CSV_HEADER};

/// `--csv` rows as the run goes; the first write error stops the run.
pub struct CsvRows {
    path: std::path::PathBuf,
    out: std::io::BufWriter<std::fs::File>,
    error: Option<std::io::Error>,
}

impl CsvRows {
    /// Creates `path` and writes the header.
    pub fn create(path: &std::path::Path) -> anyhow::Result<CsvRows> {
        let f = std::fs::File::create(path)
            .with_context(|| format!("cannot write --csv {}", path.display()))?;
        let mut out = std::io::BufWriter::new(f);
        writeln!(out, "{CSV_HEADER}")
            .with_context(|| format!("cannot write --csv {}", path.display()))?;
        Ok(CsvRows {
            path: path.to_owned(),
            out,
            error: None,
        })
    }

    /// Writes the row of `snap`; `Flow::Stop` after a write error.
    pub fn row(&mut self, snap: &Snapshot) -> Flow {
        if let Err(e) = writeln!(self.out, "{}", csv_row(snap)) {
            self.error = Some(e);
            return Flow::Stop;
        }
        Flow::Continue
    }

    /// Flushes; the first write error, if there was one, naming the file.
    pub fn finish(mut self) -> anyhow::Result<()> {
        let result = match self.error.take() {
            Some(e) => Err(e),
            None => self.out.flush(),
        };
        result.with_context(|| format!("cannot write --csv {}", self.path.display()))
    }
}

/// What `simulate` does with each state: a CSV row, and the state at the
/// release kept for the summary.
struct SimulateObserver {
    csv: Option<CsvRows>,
    release: Option<Snapshot>,
}

impl RunObserver for SimulateObserver {
    fn wants_state(&self, info: &StepInfo) -> bool {
        self.csv.is_some() || info.released
    }

    fn state(&mut self, snap: &Snapshot, info: Option<&StepInfo>) -> Flow {
        if info.is_some_and(|i| i.released) {
            self.release = Some(snap.clone());
        }
        match self.csv.as_mut() {
            Some(csv) => csv.row(snap),
            None => Flow::Continue,
        }
    }
}

pub fn run(args: &SimulateArgs) -> anyhow::Result<()> {
    let cfg = args.config.load()?;
    let steps = OfflineRun::steps_of_duration(&cfg.params).with_context(|| cfg.source.clone())?;
    super::refuse_outputs_over_inputs(
        &[
            ("--out", args.record.out.as_deref()),
            ("--csv", args.csv.as_deref()),
        ],
        &[("--config", args.config.config.as_deref())],
    )?;
    // Open outputs before the run so that a bad path fails first.
    let csv = args.csv.as_deref().map(CsvRows::create).transpose()?;
    let schedule = CommandSchedule::from_targeted_pairs(&args.commands, &args.base_commands);
    let mut started = OfflineStart {
        what: "simulate",
        cfg: &cfg,
        record: &args.record,
        stored_rate: None,
        live: &args.live,
        accepts_commands: true,
        source: ("config_source", cfg.source.clone()),
    }
    .start(schedule, steps)?;
    let mut observer = SimulateObserver { csv, release: None };
    let end = started.run_to_end(&mut observer)?;
    if let Some(csv) = observer.csv.take() {
        csv.finish()?;
    }
    let (sim, totals) = started.finish(report_live_view)?;
    report_run(&cfg, &sim, &totals, observer.release.as_ref())?;
    match end {
        RunEnd::Completed | RunEnd::Stopped => Ok(()),
        RunEnd::Interrupted => Err(interrupted(sim.time())),
        RunEnd::SolverFailed(e) => Err(e).context("the run stopped at the last converged step"),
    }
}

/// What the live view served and took.
fn report_live_view(
    view: &LiveView,
    counts: LiveCounts,
    totals: &RunTotals,
) -> std::io::Result<()> {
    let mut stdout = std::io::stdout();
    writeln!(
        stdout,
        "live view: {counts}; {} of them handed to the core",
        totals.live_commands
    )?;
    if let Some(e) = view.error() {
        writeln!(stdout, "live view: a message was not sent: {e}")?;
    }
    Ok(())
}

/// The run's lines: its solver work, the release and the final state.
fn report_run(
    cfg: &boomsim::config::LoadedConfig,
    sim: &Simulation,
    totals: &RunTotals,
    release: Option<&Snapshot>,
) -> std::io::Result<()> {
    let mut stdout = std::io::stdout();
    writeln!(
        stdout,
        "{}: {} elements, h = {:.1e} s, {} steps in {:.3} s wall ({:.2} Newton iterations/step, {} step cuts)",
        cfg.source,
        cfg.params.solver.elements,
        cfg.params.solver.time_step,
        sim.steps(),
        totals.wall.as_secs_f64(),
        totals.newton_iterations as f64 / sim.steps().max(1) as f64,
        totals.step_cuts
    )?;
    let spatial = matches!(cfg.model, Model::Spatial(_));
    if let Some(r) = release {
        let [x, y, z] = r.tip_position();
        let l = r.deployed_length;
        let (z_at, z_over_l) = if spatial {
            (format!(", z = {z:.5} m"), format!(", z/L = {:.4}", z / l))
        } else {
            (String::new(), String::new())
        };
        writeln!(
            stdout,
            "released at t = {:.4} s: tip x = {x:.5} m, y = {y:.5} m{z_at} (x/L = {:.4}, y/L = {:.4}{z_over_l})",
            r.time,
            x / l,
            y / l
        )?;
    }
    let fin = sim.snapshot();
    let [x, y, z] = fin.tip_position();
    // The spatial model's tip leaves the plane: its z too (theta is then
    // the rotation about z of the projected section axis).
    let z_at = if spatial {
        format!(", z = {z:.5} m")
    } else {
        String::new()
    };
    writeln!(
        stdout,
        "t = {:.4} s: {}, length {:.4} m, speed {:.4} m/s, tip x = {x:.5} m, y = {y:.5} m{z_at}, theta = {:.2} deg",
        fin.time,
        fin.phase.name(),
        fin.deployed_length,
        fin.applied_speed,
        fin.tip.theta.to_degrees()
    )
}
