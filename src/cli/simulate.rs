//! `boomsim simulate`: run the configured deployment offline.

use std::io::Write;
use std::path::PathBuf;

use anyhow::Context;
use clap::Args;

use boomsim::core::{Simulation, Snapshot};

use super::record_args::{RecordArgs, StopFlag};
use super::ConfigArgs;

#[derive(Debug, Args, PartialEq)]
pub struct SimulateArgs {
    #[command(flatten)]
    pub config: ConfigArgs,
    /// Write one row per step: t,length,speed,tip_x,tip_y,tip_theta,kinetic,strain,gravity,newton_iters
    #[arg(long, value_name = "FILE")]
    pub csv: Option<PathBuf>,
    #[command(flatten)]
    pub record: RecordArgs,
}

pub const CSV_HEADER: &str =
    "t,length,speed,tip_x,tip_y,tip_theta,kinetic,strain,gravity,newton_iters";

fn csv_row(s: &Snapshot) -> String {
    format!(
        "{},{},{},{},{},{},{},{},{},{}",
        s.time,
        s.deployed_length,
        s.applied_speed,
        s.tip.x,
        s.tip.y,
        s.tip.theta,
        s.energy.kinetic,
        s.energy.strain,
        s.energy.gravitational,
        s.newton_iterations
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
    let mut snap = sim.snapshot();
    if let Some(w) = csv.as_mut() {
        writeln!(w, "{}", csv_row(&snap))?;
    }
    if let Some(r) = recording.as_mut() {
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
        println!(
            "recorded {} states ({} messages) to {file}",
            summary.states_recorded, summary.message_count
        );
    }
    println!(
        "{}: {} elements, h = {:.1e} s, {} steps in {:.3} s wall ({:.2} Newton iterations/step, {} step cuts)",
        cfg.source,
        cfg.params.solver.elements,
        h,
        sim.steps(),
        wall.as_secs_f64(),
        total_iterations as f64 / sim.steps().max(1) as f64,
        total_cuts
    );
    if let Some(r) = &release {
        println!(
            "released at t = {:.4} s: tip x = {:.5} m, y = {:.5} m (x/L = {:.4}, y/L = {:.4})",
            r.time,
            r.tip.x,
            r.tip.y,
            r.tip.x / r.deployed_length,
            r.tip.y / r.deployed_length
        );
    }
    println!(
        "t = {:.4} s: {}, length {:.4} m, speed {:.4} m/s, tip x = {:.5} m, y = {:.5} m, theta = {:.2} deg",
        fin.time,
        fin.phase.name(),
        fin.deployed_length,
        fin.applied_speed,
        fin.tip.x,
        fin.tip.y,
        fin.tip.theta.to_degrees()
    );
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
