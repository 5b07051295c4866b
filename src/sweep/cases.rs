//! One case of a sweep: its configuration (the base and the case's
//! values), its run through [`OfflineRun`] into its own recording, and
//! what it gave (peaks and sums over its states, or why it failed).

use std::path::PathBuf;

use crate::core::{Phase, Simulation, Snapshot, StepInfo};
use crate::record::{RecordOptions, RunMetadata};
use crate::run::{
    CommandSchedule, CrashSafeRecorder, Flow, OfflineRun, RunEnd, RunObserver, StopFlag,
};

use super::grid::toml_number;
use super::SweepPlan;

/// What one case gave.
#[derive(Debug, Clone, PartialEq)]
pub struct CaseOutcome {
    pub index: usize,
    pub values: Vec<f64>,
    /// `ok`, `newton_failure`, `invalid_parameter`, `record_error` or
    /// `interrupted` (never in a summary: an interrupted sweep writes none).
    pub status: &'static str,
    /// Tip position when the beam first reached full length \[m\].
    pub tip_at_full_length: Option<[f64; 2]>,
    /// Largest |moment of the guide on the beam| (`reaction.moment`) over
    /// the run \[N m\].
    pub peak_root_moment: f64,
    /// Largest |axial force of the guide on the beam| over the run \[N\].
    pub peak_reaction_axial: f64,
    /// Largest |transverse force of the guide on the beam| over the run \[N\].
    pub peak_reaction_transverse: f64,
    /// Energy dissipated by the damping over the run \[J\].
    pub dissipated_energy: f64,
    /// Largest |energy residual| of a step over the run \[J\].
    pub max_energy_residual: f64,
    /// Largest |z of the tip| over the run \[m\]: how far the tip leaves the
    /// x-y plane (0 in the planar model).
    pub peak_tip_z: f64,
    pub newton_iterations: u64,
    pub step_cuts: u64,
    pub newton_failures: u64,
    pub mcap: Option<PathBuf>,
    pub message: String,
}

/// The peaks and sums of a case, taken from every state.
struct CaseObserver<'a> {
    outcome: &'a mut CaseOutcome,
    max_length: f64,
}

impl RunObserver for CaseObserver<'_> {
    fn state(&mut self, snap: &Snapshot, info: Option<&StepInfo>) -> Flow {
        let Some(info) = info else {
            return Flow::Continue;
        };
        let o = &mut *self.outcome;
        o.newton_iterations += u64::from(info.newton_iterations);
        o.step_cuts += u64::from(info.cuts);
        let r = &snap.reaction;
        o.peak_root_moment = o.peak_root_moment.max(r.moment.abs());
        o.peak_reaction_axial = o.peak_reaction_axial.max(r.axial_force.abs());
        o.peak_reaction_transverse = o.peak_reaction_transverse.max(r.transverse_force.abs());
        let b = &snap.energy_balance;
        o.dissipated_energy += b.dissipation;
        o.max_energy_residual = o.max_energy_residual.max(b.residual.abs());
        o.peak_tip_z = o.peak_tip_z.max(snap.tip_position()[2].abs());
        let at_full = info.released
            || (snap.phase != Phase::Deploying
                && (snap.deployed_length - self.max_length).abs() <= 1e-12 * self.max_length);
        if at_full && o.tip_at_full_length.is_none() {
            o.tip_at_full_length = Some([snap.tip.x, snap.tip.y]);
        }
        Flow::Continue
    }
}

impl CaseOutcome {
    /// A case not run yet: its values, status `ok`, nothing measured.
    fn new(index: usize, case: &[(String, f64)]) -> CaseOutcome {
        CaseOutcome {
            index,
            values: case.iter().map(|(_, v)| *v).collect(),
            status: "ok",
            tip_at_full_length: None,
            peak_root_moment: 0.0,
            peak_reaction_axial: 0.0,
            peak_reaction_transverse: 0.0,
            dissipated_energy: 0.0,
            max_energy_residual: 0.0,
            peak_tip_z: 0.0,
            newton_iterations: 0,
            step_cuts: 0,
            newton_failures: 0,
            mcap: None,
            message: String::new(),
        }
    }

    /// The case ended with `status`, saying why.
    fn fail(&mut self, status: &'static str, message: impl ToString) {
        self.status = status;
        self.message = message.to_string();
    }
}

/// The configuration of a case (the base's `--config` and `--set`s, then
/// the case's values as `--set`s), its simulation and number of steps.
fn configure_case(
    case: &[(String, f64)],
    base: &SweepPlan,
) -> Result<(crate::config::LoadedConfig, Simulation, u64), Box<dyn std::error::Error>> {
    let mut sets = base.sets.clone();
    sets.extend(case.iter().map(|(k, v)| format!("{k}={}", toml_number(*v))));
    let cfg = crate::config::load(base.config.as_deref(), &sets)?;
    let sim = cfg.simulation()?;
    let steps = OfflineRun::steps_of_duration(&cfg.params)?;
    Ok((cfg, sim, steps))
}

/// Runs one case through [`OfflineRun`] (so that its file holds the
/// commands, replays with `replay --check` and is flushed like any other
/// recording).
pub(crate) fn run_case(
    index: usize,
    case: &[(String, f64)],
    base: &SweepPlan,
    stop: &StopFlag,
) -> CaseOutcome {
    let mut outcome = CaseOutcome::new(index, case);
    if stop.is_raised() {
        // Not started: its file (perhaps from an earlier run) is left alone.
        outcome.fail("interrupted", "a signal stopped the sweep before this case");
        return outcome;
    }
    let (cfg, sim, steps) = match configure_case(case, base) {
        Ok(x) => x,
        Err(e) => {
            outcome.fail("invalid_parameter", crate::error_text(e.as_ref()));
            return outcome;
        }
    };
    let path = base.out.join(format!("case-{index:05}.mcap"));
    let run = RunMetadata {
        config_toml: cfg.toml_text.clone(),
        config_source: format!("{} (sweep case {index})", cfg.source),
    };
    let recorder = match CrashSafeRecorder::create(&path, &RecordOptions::default(), &run) {
        Ok(r) => r,
        Err(e) => {
            outcome.fail("record_error", e);
            return outcome;
        }
    };
    outcome.mcap = Some(path);
    let mut run = OfflineRun::new(sim, CommandSchedule::default(), steps)
        .with_recorder(Some(recorder))
        .with_stop(stop.clone());
    let mut observer = CaseObserver {
        outcome: &mut outcome,
        max_length: cfg.params.deployment.max_length,
    };
    let end = run.run(&mut observer);
    let finished = run.finish().err();
    match end {
        Ok(RunEnd::SolverFailed(e)) => {
            outcome.fail("newton_failure", e);
            outcome.newton_failures += 1;
        }
        Ok(RunEnd::Interrupted) => outcome.fail("interrupted", "a signal stopped the sweep"),
        Ok(_) => {}
        Err(e) => outcome.fail("record_error", e),
    }
    if let Some(e) = finished {
        if outcome.status == "ok" {
            outcome.fail("record_error", e);
        }
    }
    outcome
}
