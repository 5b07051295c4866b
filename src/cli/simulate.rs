//! `boomsim simulate`: run the configured deployment offline.

use std::io::Write;
use std::path::PathBuf;

use anyhow::Context;
use clap::Args;

use boomsim::core::{Simulation, Snapshot};
use boomsim::record::replay::{Command, CommandSchedule};
use boomsim::wire::sim_time_nanos;

use super::record_args::{RecordArgs, StopFlag};
use super::ConfigArgs;

#[derive(Debug, Args, PartialEq)]
pub struct SimulateArgs {
    #[command(flatten)]
    pub config: ConfigArgs,
    /// Write one row per step: t,length,speed,tip_x,tip_y,tip_theta,kinetic,strain,gravity,newton_iters,
    /// then the energy balance of the step [J] energy_change,gravity_work,grid_kinetic,grid_strain,
    /// grid_gravity,dissipation,energy_residual and the guide reaction
    /// reaction_axial,reaction_transverse [N],reaction_moment [N m]
    #[arg(long, value_name = "FILE")]
    pub csv: Option<PathBuf>,
    /// At simulated time T [s], command the deployment speed SPEED [m/s]:
    /// handed to the core before the first step that starts at or after T
    /// (and recorded on /boom/deploy_speed then); repeatable, e.g.
    /// --command 2.0=0 --command 3.0=-0.1
    #[arg(long = "command", value_name = "T=SPEED", value_parser = parse_command)]
    pub commands: Vec<(f64, f64)>,
    #[command(flatten)]
    pub record: RecordArgs,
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

/// The `--command` list as a schedule (times rounded to ns like log times).
pub fn schedule_of(commands: &[(f64, f64)]) -> CommandSchedule {
    CommandSchedule::new(
        commands
            .iter()
            .map(|&(t, speed)| Command {
                log_time: sim_time_nanos(t),
                speed,
            })
            .collect(),
    )
}

/// The columns of `--csv` (and `replay --csv`): scripts read them by name,
/// so columns are only ever appended.
pub const CSV_HEADER: &str =
    "t,length,speed,tip_x,tip_y,tip_theta,kinetic,strain,gravity,newton_iters,\
     energy_change,gravity_work,grid_kinetic,grid_strain,grid_gravity,dissipation,energy_residual,\
     reaction_axial,reaction_transverse,reaction_moment";

/// One row under [`CSV_HEADER`]; f64 values print so that they parse back
/// exactly.
pub fn csv_row(s: &Snapshot) -> String {
    let b = &s.energy_balance;
    let r = &s.reaction;
    format!(
        "{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{}",
        s.time,
        s.deployed_length,
        s.applied_speed,
        s.tip.x,
        s.tip.y,
        s.tip.theta,
        s.energy.kinetic,
        s.energy.strain,
        s.energy.gravitational,
        s.newton_iterations,
        b.change,
        b.gravity_work,
        b.grid_kinetic,
        b.grid_strain,
        b.grid_gravity,
        b.dissipation,
        b.residual,
        r.axial_force,
        r.transverse_force,
        r.moment
    )
}

pub fn run(args: &SimulateArgs) -> anyhow::Result<()> {
    let cfg = args.config.load()?;
    // Open outputs before the run so that a bad path fails first.
    let mut csv = match &args.csv {
        Some(path) => {
            let f = std::fs::File::create(path)
                .with_context(|| format!("cannot write --csv {}", path.display()))?;
            let mut w = std::io::BufWriter::new(f);
            writeln!(w, "{CSV_HEADER}")?;
            Some(w)
        }
        None => None,
    };
    let mut recording = args
        .record
        .open(&cfg.toml_text, &cfg.source)
        .context("--out")?;
    let stop = StopFlag::install().context("installing the SIGINT/SIGTERM handler")?;
    let duration = cfg.params.solver.duration;
    let h = cfg.params.solver.time_step;
    let steps = (duration / h).round() as u64;
    let mut sim = Simulation::new(cfg.params.clone())?;
    let mut schedule = schedule_of(&args.commands);
    let mut snap = sim.snapshot();
    if let Some(w) = csv.as_mut() {
        writeln!(w, "{}", csv_row(&snap))?;
    }
    if let Some(r) = recording.as_mut() {
        // The initial command (deployment.speed) is in force before step 0.
        r.on_command(0.0, sim.commanded_speed())?;
        r.on_step(&snap)?;
    }
    let started = std::time::Instant::now();
    let mut total_iterations: u64 = 0;
    let mut total_cuts: u64 = 0;
    let mut release: Option<Snapshot> = None;
    let mut failure = None;
    let mut interrupted = false;
    for _ in 0..steps {
        if stop.is_raised() {
            interrupted = true;
            break;
        }
        let now = sim.time();
        let mut record_result = Ok(());
        schedule.apply_due(&mut sim, |c, _| {
            if let Some(r) = recording.as_mut() {
                if record_result.is_ok() {
                    record_result = r.on_command(now, c.speed);
                }
            }
        });
        record_result?;
        match sim.step() {
            Ok(info) => {
                total_iterations += u64::from(info.newton_iterations);
                total_cuts += u64::from(info.cuts);
                if csv.is_some() || recording.is_some() || info.released {
                    sim.write_snapshot(&mut snap);
                }
                if let Some(r) = recording.as_mut() {
                    r.on_step(&snap)?;
                }
                if info.released {
                    release = Some(snap.clone());
                }
                if let Some(w) = csv.as_mut() {
                    writeln!(w, "{}", csv_row(&snap))?;
                }
            }
            Err(e) => {
                failure = Some(e);
                break;
            }
        }
    }
    if let Some(w) = csv.as_mut() {
        w.flush()?;
    }
    let wall = started.elapsed();
    let fin = sim.snapshot();
    if let Some(r) = recording.take() {
        let file = r.file().to_string();
        let summary = r.finish(Some(&fin))?;
        writeln!(
            std::io::stdout(),
            "recorded {} states ({} messages) to {file}",
            summary.states_recorded,
            summary.message_count
        )?;
    }
    writeln!(
        std::io::stdout(),
        "{}: {} elements, h = {:.1e} s, {} steps in {:.3} s wall ({:.2} Newton iterations/step, {} step cuts)",
        cfg.source,
        cfg.params.solver.elements,
        h,
        sim.steps(),
        wall.as_secs_f64(),
        total_iterations as f64 / sim.steps().max(1) as f64,
        total_cuts
    )?;
    if let Some(r) = &release {
        writeln!(
            std::io::stdout(),
            "released at t = {:.4} s: tip x = {:.5} m, y = {:.5} m (x/L = {:.4}, y/L = {:.4})",
            r.time,
            r.tip.x,
            r.tip.y,
            r.tip.x / r.deployed_length,
            r.tip.y / r.deployed_length
        )?;
    }
    writeln!(
        std::io::stdout(),
        "t = {:.4} s: {}, length {:.4} m, speed {:.4} m/s, tip x = {:.5} m, y = {:.5} m, theta = {:.2} deg",
        fin.time,
        fin.phase.name(),
        fin.deployed_length,
        fin.applied_speed,
        fin.tip.x,
        fin.tip.y,
        fin.tip.theta.to_degrees()
    )?;
    if interrupted {
        anyhow::bail!(
            "interrupted by a signal at t = {:.4} s; outputs were finished",
            fin.time
        );
    }
    if let Some(e) = failure {
        return Err(e).context("the run stopped at the last converged step");
    }
    Ok(())
}
