//! A sweep (`boomsim sweep`): a parameter study over the cartesian product of
//! `--vary KEY=START:STOP:COUNT` ranges, run in parallel (rayon, all
//! cores), one MCAP recording per run and one summary CSV.
//!
//! Cases are numbered in the order of the product, the last `--vary`
//! varying fastest; `--shard I/N` runs only the cases whose number is
//! `I mod N`, so that N independent jobs (a Slurm array, a Kubernetes
//! indexed job) split a sweep without talking to each other: each writes
//! `summary-shard-I-of-N.csv`, `sweep-shard-I-of-N.json` (what the sweep
//! is: its ranges and number of cases) and its own `case-NNNNN.mcap` files
//! into the same (shared) directory; no two shards write the same file, and
//! each summary appears whole (written aside, then renamed; a shard
//! stopped by SIGTERM leaves nothing aside). A sweep refuses a directory
//! that holds another sweep's manifest or another sharding's.
//! `--shard env` takes I and N from the scheduler ([`Shard::from_env`],
//! `BOOMSIM_SHARD=I/N` first); `boomsim sweep merge DIR..` checks the
//! shard summaries against their manifest, combines them into one
//! `summary.csv` and names the cases missing or failed ([`merge`]).
//! `deploy/` has the Slurm job files, the image recipe and the Kubernetes
//! manifests.
//!
//! A case that cannot run (a value the configuration refuses) or whose
//! Newton iteration fails is recorded as failed in the summary with the
//! message; the other cases finish. The exit status ([`SweepExit`]) tells
//! a scheduler a complete shard (0, failed cases included) from one to
//! rerun (1) and from a refusal (2).
//!
//! Its errors ([`SweepError`]) name the file, flag or shard; a refusal
//! says so ([`SweepError::exit`]). The command line (`src/cli/sweep.rs`)
//! is the flags, the progress bar and what is printed.

use rayon::prelude::*;

use crate::run::StopFlag;

mod cases;
mod error;
mod files;
mod grid;
pub mod merge;
mod outputs;
mod shard;

pub use cases::CaseOutcome;
pub use error::SweepError;
pub use grid::{parse_vary, CaseGrid, GridError, Vary, MAX_SWEEP_CASES};
pub use outputs::{manifest_name, summary_name, SweepManifest};
pub use shard::{parse_shard, parse_shard_spec, Shard, ShardSpec, MAX_SHARDS};

/// What a sweep is to run: the base configuration (`--config`, `--set`s),
/// the ranges and the output directory (created).
#[derive(Debug, Clone, PartialEq)]
pub struct SweepPlan {
    pub config: Option<std::path::PathBuf>,
    pub sets: Vec<String>,
    pub vary: Vec<Vary>,
    pub out: std::path::PathBuf,
}

/// Told how a sweep goes (a progress bar); every method does nothing
/// unless overridden. Called from the worker threads.
pub trait SweepProgress: Sync {
    /// The sweep (or shard) has `cases` cases to run.
    fn start(&self, _cases: u64) {}
    /// One more case has ended.
    fn case_done(&self) {}
}

/// No progress shown.
impl SweepProgress for () {}

/// How many cases of a sweep ran, and how many of them failed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct SweepTally {
    pub run: usize,
    pub failed: usize,
}

/// Cases run in parallel between two writes of the summary: the outcomes
/// held at once (the summary is written as the sweep goes, in case order).
const CASES_PER_BATCH: usize = 256;

/// Checks the plan (the base configuration, every key and the number of
/// cases, the directory's other sweeps) before any case runs, and writes
/// the shard's manifest.
fn prepare<'a>(
    plan: &'a SweepPlan,
    shard: Option<Shard>,
) -> Result<(CaseGrid<'a>, SweepManifest), SweepError> {
    crate::config::load(plan.config.as_deref(), &plan.sets).map_err(SweepError::BaseConfig)?;
    let grid = CaseGrid::new(&plan.vary)?;
    let out = &plan.out;
    std::fs::create_dir_all(out).map_err(|source| SweepError::File {
        action: "create --out",
        path: out.clone(),
        source,
    })?;
    let manifest = SweepManifest {
        cases: grid.len(),
        shards: shard.map_or(1, |s| s.count),
        header: outputs::summary_header(&plan.vary),
        vary: plan
            .vary
            .iter()
            .map(|v| format!("{}={}:{}:{}", v.key, v.start, v.stop, v.count))
            .collect(),
        config: plan.config.clone(),
        sets: plan.sets.clone(),
    };
    outputs::refuse_other_sweeps(out, shard, &manifest).map_err(SweepError::refused)?;
    files::write_whole(
        &out.join(manifest_name(shard)),
        &serde_json::to_string_pretty(&manifest).map_err(SweepError::ManifestText)?,
    )?;
    Ok((grid, manifest))
}

/// Runs the sweep (the cases of `shard`, or all), handing each outcome to
/// `each` in case order as its summary row is written. A raised `stop`
/// (SIGTERM: `scancel`, a deleted pod) ends the cases under way, writes no
/// summary and removes the one being written: the shard is then missing,
/// to be rerun, as the merge says.
pub fn run_sweep(
    plan: &SweepPlan,
    shard: Option<Shard>,
    stop: &StopFlag,
    progress: &dyn SweepProgress,
    each: &mut dyn FnMut(&CaseOutcome),
) -> Result<SweepTally, SweepError> {
    let (grid, manifest) = prepare(plan, shard)?;
    let numbers = grid.numbers(shard);
    let total = numbers.len();
    progress.start(total as u64);
    let mut summary = files::WholeFile::create(&plan.out.join(summary_name(shard)))?;
    summary.line(&manifest.header)?;
    let mut tally = SweepTally { run: 0, failed: 0 };
    let mut numbers = numbers.peekable();
    while numbers.peek().is_some() {
        let batch: Vec<usize> = numbers.by_ref().take(CASES_PER_BATCH).collect();
        let outcomes: Vec<CaseOutcome> = batch
            .par_iter()
            .map(|&index| {
                let o = cases::run_case(index, &grid.case(index), plan, stop);
                progress.case_done();
                o
            })
            .collect();
        if stop.is_raised() {
            // `summary` is dropped unfinished: its file aside is removed.
            return Err(SweepError::Interrupted {
                run: tally.run,
                total,
                rerun: shard.map_or("the sweep".to_owned(), |s| {
                    format!("this shard (--shard {}/{})", s.index, s.count)
                }),
            });
        }
        for o in &outcomes {
            summary.line(&outputs::summary_row(o))?;
            tally.run += 1;
            tally.failed += usize::from(o.status != "ok");
            each(o);
        }
    }
    summary.finish()?;
    Ok(tally)
}

/// The exit status of `sweep` and `sweep merge` beyond 0 (done) and 1 (an
/// error such as a failed write: a retry may succeed), chosen for a
/// scheduler (`main` decides it from this): a refusal will refuse again,
/// failed cases are results, missing cases need their shards rerun. The
/// Kubernetes Job's `podFailurePolicy` in `deploy/k8s/` acts on them.
/// A refusal is what [`SweepError::exit`] says; failed and missing cases
/// are the command line's context on its error, which displays as nothing
/// (`error_text` leaves an empty part out).
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
pub enum SweepExit {
    /// 2 (as clap's usage errors): refused before any case ran (the base
    /// configuration, a `--vary`, `--shard env`, a directory of another
    /// sweep), or a merge refused a shard or its `--out`.
    #[error("")]
    Refused,
    /// 3: every case ran (or, for a merge, has a row) and some failed:
    /// an unsharded sweep, or the merge of a sharded one. A shard exits 0
    /// with failed cases: it is complete, its summary holds them.
    #[error("")]
    CasesFailed,
    /// 4: a merge found cases without a row (shards to rerun, named).
    #[error("")]
    CasesMissing,
}

impl SweepExit {
    pub fn code(self) -> u8 {
        match self {
            SweepExit::Refused => 2,
            SweepExit::CasesFailed => 3,
            SweepExit::CasesMissing => 4,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_sweep_with_an_invalid_case_records_it_and_finishes_the_others() {
        let out = std::env::temp_dir().join(format!("boomsim-sweep-test-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&out);
        let config =
            std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("config/paper-ex1-nu100.toml");
        // Element counts 0 (refused by validation) and 6.
        let plan = SweepPlan {
            config: Some(config),
            sets: vec!["solver.duration=0.12".into()],
            vary: vec![
                parse_vary("solver.elements=0:6:2").unwrap(),
                parse_vary("deployment.speed=2.34093:2.34093:1").unwrap(),
            ],
            out: out.clone(),
        };
        let mut outcomes = Vec::new();
        let tally = run_sweep(&plan, None, &StopFlag::manual(), &(), &mut |o| {
            outcomes.push(o.clone())
        })
        .unwrap();
        assert_eq!(tally, SweepTally { run: 2, failed: 1 });
        assert_eq!(outcomes.len(), 2);
        assert_eq!(outcomes[0].status, "invalid_parameter");
        assert!(
            outcomes[0].message.contains("elements"),
            "{}",
            outcomes[0].message
        );
        assert_eq!(outcomes[1].status, "ok", "{}", outcomes[1].message);
        // Full length (0.2794 m) is reached at ~0.114 s and the beam released.
        let tip = outcomes[1].tip_at_full_length.expect("reached full length");
        assert!(tip[0] > 0.2 && tip[0] < 0.2794, "{tip:?}");
        assert!(outcomes[1].peak_root_moment > 0.0);
        assert!(out.join("case-00001.mcap").exists());
        assert!(!out.join("case-00000.mcap").exists());
        let summary = std::fs::read_to_string(out.join("summary.csv")).unwrap();
        let lines: Vec<&str> = summary.lines().collect();
        assert_eq!(lines.len(), 3, "{summary}");
        assert!(lines[0].starts_with("case,status,solver.elements,deployment.speed,"));
        assert!(lines[0].ends_with(
            ",peak_root_moment,newton_iterations,step_cuts,newton_failures,mcap,message,\
             peak_reaction_axial,peak_reaction_transverse,dissipated_energy,max_energy_residual,\
             peak_tip_z"
        ));
        // The ok case has an empty message: no quoted commas, one value a column.
        assert_eq!(
            lines[2].split(',').count(),
            lines[0].split(',').count(),
            "{}",
            lines[2]
        );
        assert!(
            lines[1].starts_with("0,invalid_parameter,0,"),
            "{}",
            lines[1]
        );
        assert!(lines[2].starts_with("1,ok,6,"), "{}", lines[2]);

        // The second of two shards runs only case 1 (in a directory of
        // its own: the unsharded sweep's is not one of two shards).
        let sharded = out.with_extension("shards");
        let _ = std::fs::remove_dir_all(&sharded);
        let plan = SweepPlan {
            out: sharded.clone(),
            ..plan
        };
        let mut outcomes = Vec::new();
        let half = Some(Shard { index: 1, count: 2 });
        run_sweep(&plan, half, &StopFlag::manual(), &(), &mut |o| {
            outcomes.push(o.index)
        })
        .unwrap();
        assert_eq!(outcomes, [1]);
        assert!(sharded.join("summary-shard-1-of-2.csv").exists());
        let _ = std::fs::remove_dir_all(&out);
        let _ = std::fs::remove_dir_all(&sharded);
    }
}
