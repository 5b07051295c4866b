//! `boomsim sweep`: the command line of a parameter sweep
//! ([`boomsim::sweep`]: the grid of `--vary` ranges, shards, the cases run
//! in parallel, the summary and the merge of shards); here are its flags,
//! its progress bar and what it prints.

use std::io::Write as _;
use std::path::{Path, PathBuf};

use anyhow::Context;
use clap::Args;

use boomsim::run::StopFlag;
use boomsim::sweep::{
    self, merge, merge::LISTED, run_sweep, summary_name, ShardSpec, SweepExit, SweepPlan,
    SweepProgress, Vary,
};

use super::ConfigArgs;
use crate::cli;

/// `boomsim sweep ...` runs a sweep; `boomsim sweep merge DIR..` merges
/// the summaries of its shards.
#[derive(Debug, Args, PartialEq)]
#[command(args_conflicts_with_subcommands = true, subcommand_negates_reqs = true)]
pub struct SweepCommand {
    #[command(subcommand)]
    pub merge: Option<SweepSubcommand>,
    #[command(flatten)]
    pub run: SweepArgs,
}

#[derive(Debug, clap::Subcommand, PartialEq)]
pub enum SweepSubcommand {
    /// Combine the shard summaries of sweep output directories into one
    /// summary CSV, refusing a damaged or foreign shard summary; name the
    /// cases missing (a shard that did not run or finish) or failed. Exit
    /// status: 0 all ok, 3 some failed, 4 some missing, 2 refused.
    Merge(MergeArgs),
}

#[derive(Debug, Args, PartialEq)]
pub struct MergeArgs {
    /// Directories holding `summary-shard-I-of-N.csv` files (one shared
    /// directory, or one per shard).
    #[arg(value_name = "DIR", required = true)]
    pub dirs: Vec<PathBuf>,
    /// The merged CSV (default: summary.csv in the first DIR).
    #[arg(long, value_name = "FILE")]
    pub out: Option<PathBuf>,
}

#[derive(Debug, Args, PartialEq)]
pub struct SweepArgs {
    #[command(flatten)]
    pub config: ConfigArgs,
    /// A parameter range: KEY=START:STOP:COUNT, COUNT values evenly spaced
    /// from START to STOP inclusive (COUNT = 1: START only); repeatable,
    /// the sweep is the cartesian product.
    #[arg(long = "vary", value_name = "KEY=START:STOP:COUNT", required = true, value_parser = sweep::parse_vary)]
    pub vary: Vec<Vary>,
    /// Output directory for case-NNNNN.mcap and the summary CSV (created).
    #[arg(long, value_name = "DIR", required = true)]
    pub out: Option<PathBuf>,
    /// Run only cases I, I+N, I+2N, ... (0 <= I < N); `env` takes I/N from
    /// BOOMSIM_SHARD if set (a resubmitted task), else I from
    /// SLURM_ARRAY_TASK_ID (less SLURM_ARRAY_TASK_MIN, over
    /// SLURM_ARRAY_TASK_STEP) or JOB_COMPLETION_INDEX and N from
    /// SLURM_ARRAY_TASK_COUNT or BOOMSIM_SHARD_COUNT; `env/N` gives N
    /// explicitly.
    #[arg(long, value_name = "I/N|env|env/N", value_parser = sweep::parse_shard_spec)]
    pub shard: Option<ShardSpec>,
}

impl SweepArgs {
    /// `--out` (clap requires it unless `merge` is given).
    pub fn out_dir(&self) -> anyhow::Result<&Path> {
        self.out
            .as_deref()
            .context("--out DIR is required: the directory for the case files and summary")
    }

    /// What the library runs.
    pub fn plan(&self) -> anyhow::Result<SweepPlan> {
        Ok(SweepPlan {
            config: self.config.config.clone(),
            sets: self.config.sets.clone(),
            vary: self.vary.clone(),
            out: self.out_dir()?.to_owned(),
        })
    }
}

/// The cases' progress bar on stderr when it is a terminal, hidden
/// otherwise.
struct CasesBar(indicatif::ProgressBar);

impl SweepProgress for CasesBar {
    fn start(&self, cases: u64) {
        self.0.set_length(cases);
    }

    fn case_done(&self) {
        self.0.inc(1);
    }
}

impl CasesBar {
    fn new() -> CasesBar {
        use std::io::IsTerminal;
        let target = if std::io::stderr().is_terminal() {
            indicatif::ProgressDrawTarget::stderr()
        } else {
            indicatif::ProgressDrawTarget::hidden()
        };
        let bar = indicatif::ProgressBar::with_draw_target(Some(0), target);
        if let Ok(style) = indicatif::ProgressStyle::with_template(
            "{bar:40} {pos}/{len} cases, {elapsed} elapsed, ETA {eta}",
        ) {
            bar.set_style(style);
        }
        CasesBar(bar)
    }
}

pub fn run(cmd: &SweepCommand) -> anyhow::Result<()> {
    if let Some(SweepSubcommand::Merge(args)) = &cmd.merge {
        return run_merge(args);
    }
    let args = &cmd.run;
    let shard = args
        .shard
        .map(|s| s.resolve(&|k| std::env::var(k).ok()))
        .transpose()
        .map_err(anyhow::Error::msg)
        .context(SweepExit::Refused)?;
    let stop = StopFlag::install().context("installing the SIGINT/SIGTERM handler")?;
    let bar = CasesBar::new();
    let tally = run_sweep(&args.plan()?, shard, &stop, &bar, &mut |_| {});
    bar.0.finish_and_clear();
    let tally = tally?;
    let summary = args.out_dir()?.join(summary_name(shard));
    writeln!(
        std::io::stdout(),
        "{} cases run, {} failed; summary in {}",
        tally.run,
        tally.failed,
        summary.display()
    )?;
    if tally.failed == 0 {
        return Ok(());
    }
    // A shard is complete: a scheduler must not retry it for its failed
    // cases, which the merge reports. An unsharded sweep is its own merge.
    if shard.is_some() {
        cli::note!(
            "boomsim: {} of {} cases of this shard failed (their status and message are in {}); \
             `boomsim sweep merge` reports them",
            tally.failed,
            tally.run,
            summary.display()
        );
        return Ok(());
    }
    Err(anyhow::anyhow!(
        "{} of {} cases failed; their status and message are in {}",
        tally.failed,
        tally.run,
        summary.display()
    )
    .context(SweepExit::CasesFailed))
}

/// `items` (the first of `total`), with `, ...` when some are not listed.
fn list(items: &[usize], total: usize) -> String {
    let mut text = items
        .iter()
        .map(usize::to_string)
        .collect::<Vec<_>>()
        .join(", ");
    if total > items.len() {
        text.push_str(&format!(", ... ({} more)", total - items.len()));
    }
    text
}

/// `sweep merge`: the merged summary, the failed cases listed.
fn run_merge(args: &MergeArgs) -> anyhow::Result<()> {
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| args.dirs[0].join(summary_name(None)));
    let r = merge::merge(&args.dirs, &out)?;
    writeln!(
        std::io::stdout(),
        "merged {} of {} shards into {}: {} of {} cases, {} failed",
        r.shards - r.missing_shards.len(),
        r.shards,
        r.written.display(),
        r.cases - r.missing_cases,
        r.cases,
        r.failed.len()
    )?;
    for (case, status) in r.failed.iter().take(LISTED) {
        writeln!(std::io::stdout(), "  case {case}: {status}")?;
    }
    if r.failed.len() > LISTED {
        writeln!(
            std::io::stdout(),
            "  ... and {} more (the summary has each status)",
            r.failed.len() - LISTED
        )?;
    }
    if r.missing_cases > 0 {
        return Err(anyhow::anyhow!(
            "{} cases missing: {} (shards without a summary: {}; rerun them with --shard I/{}); \
             {} not written, the rows found are in {}",
            r.missing_cases,
            list(&r.first_missing_cases, r.missing_cases),
            if r.missing_shards.is_empty() {
                "none".to_owned()
            } else {
                list(
                    &r.missing_shards[..r.missing_shards.len().min(LISTED)],
                    r.missing_shards.len(),
                )
            },
            r.shards,
            out.display(),
            r.written.display()
        )
        .context(SweepExit::CasesMissing));
    }
    if !r.failed.is_empty() {
        return Err(anyhow::anyhow!(
            "{} of {} cases failed (listed above; their status and message are in {})",
            r.failed.len(),
            r.cases,
            r.written.display()
        )
        .context(SweepExit::CasesFailed));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cli::{Cli, Command};
    use boomsim::sweep::{Shard, ShardSpec};
    use clap::Parser;

    #[test]
    fn parses_sweep_with_ranges_and_shard() {
        let cli = Cli::try_parse_from([
            "boomsim",
            "sweep",
            "--config",
            "config/paper-ex1-nu100.toml",
            "--set",
            "solver.duration=0.01",
            "--vary",
            "deployment.speed=0.5:2.0:4",
            "--vary",
            "solver.elements=6:12:2",
            "--out",
            "sweep-out",
            "--shard",
            "1/3",
        ])
        .unwrap();
        assert_eq!(
            cli.command,
            Some(Command::Sweep(SweepCommand {
                merge: None,
                run: SweepArgs {
                    config: ConfigArgs {
                        config: Some("config/paper-ex1-nu100.toml".into()),
                        sets: vec!["solver.duration=0.01".into()],
                    },
                    vary: vec![
                        Vary {
                            key: "deployment.speed".into(),
                            start: 0.5,
                            stop: 2.0,
                            count: 4
                        },
                        Vary {
                            key: "solver.elements".into(),
                            start: 6.0,
                            stop: 12.0,
                            count: 2
                        },
                    ],
                    out: Some("sweep-out".into()),
                    shard: Some(ShardSpec::Given(Shard { index: 1, count: 3 })),
                }
            }))
        );
    }

    #[test]
    fn a_sweep_without_vary_is_refused() {
        assert!(Cli::try_parse_from(["boomsim", "sweep", "--out", "x"]).is_err());
    }

    #[test]
    fn parses_sweep_merge_with_its_directories() {
        let cli = Cli::try_parse_from(["boomsim", "sweep", "merge", "a", "b"]).unwrap();
        let Some(Command::Sweep(SweepCommand {
            merge: Some(SweepSubcommand::Merge(m)),
            ..
        })) = cli.command
        else {
            panic!("not sweep merge")
        };
        assert_eq!(m.dirs, [PathBuf::from("a"), PathBuf::from("b")]);
    }
}
