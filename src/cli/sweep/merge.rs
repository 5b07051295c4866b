//! `boomsim sweep merge DIR..`: the shard summaries of a sweep as one CSV.
//!
//! Each shard wrote `summary-shard-I-of-N.csv` and, beside it,
//! `sweep-shard-I-of-N.json` (the sweep's ranges, case count and summary
//! header). The merge checks that every shard found belongs to the same
//! sweep, writes the rows of all of them in case order under the one
//! header, and names what is not there: shards without a summary, cases
//! without a row (a shard killed before it finished writes no summary), and
//! cases that ran but failed. A missing case makes it exit non-zero.

use std::collections::BTreeMap;
use std::io::Write as _;
use std::path::{Path, PathBuf};

use anyhow::{bail, Context};

use super::{manifest_name, summary_name, write_whole, MergeArgs, Shard, SweepManifest};

/// A shard summary found in a directory.
struct ShardSummary {
    shard: Shard,
    path: PathBuf,
    manifest: SweepManifest,
    /// (case, status, the row as written)
    rows: Vec<(usize, String, String)>,
}

/// `summary-shard-I-of-N.csv` as its shard.
fn shard_of_name(name: &str) -> Option<Shard> {
    let rest = name.strip_prefix("summary-shard-")?.strip_suffix(".csv")?;
    let (i, n) = rest.split_once("-of-")?;
    let shard = Shard {
        index: i.parse().ok()?,
        count: n.parse().ok()?,
    };
    (summary_name(Some(shard)) == name).then_some(shard)
}

fn read_shard(dir: &Path, shard: Shard) -> anyhow::Result<ShardSummary> {
    let path = dir.join(summary_name(Some(shard)));
    let manifest_path = dir.join(manifest_name(Some(shard)));
    let manifest: SweepManifest = serde_json::from_str(
        &std::fs::read_to_string(&manifest_path)
            .with_context(|| format!("cannot read {}", manifest_path.display()))?,
    )
    .with_context(|| format!("{} is not a sweep manifest", manifest_path.display()))?;
    let text = std::fs::read_to_string(&path)
        .with_context(|| format!("cannot read {}", path.display()))?;
    let mut lines = text.lines();
    if lines.next() != Some(manifest.header.as_str()) {
        bail!(
            "{}: its header is not the one its manifest {} gives",
            path.display(),
            manifest_path.display()
        );
    }
    let mut rows = Vec::new();
    for (n, line) in lines.enumerate() {
        let mut cols = line.splitn(3, ',');
        let case = cols.next().and_then(|c| c.parse::<usize>().ok());
        let status = cols.next();
        let (Some(case), Some(status)) = (case, status) else {
            bail!(
                "{}, line {}: not a summary row (case,status,...)",
                path.display(),
                n + 2
            );
        };
        if case % shard.count != shard.index || case >= manifest.cases {
            bail!(
                "{}, line {}: case {case} is not one of shard {} of {} ({} cases)",
                path.display(),
                n + 2,
                shard.index,
                shard.count,
                manifest.cases
            );
        }
        rows.push((case, status.to_owned(), line.to_owned()));
    }
    Ok(ShardSummary {
        shard,
        path,
        manifest,
        rows,
    })
}

/// The shard summaries in `dirs`, at least one.
fn find_shards(dirs: &[PathBuf]) -> anyhow::Result<Vec<ShardSummary>> {
    let mut found = Vec::new();
    for dir in dirs {
        let entries =
            std::fs::read_dir(dir).with_context(|| format!("cannot read {}", dir.display()))?;
        let mut shards: Vec<Shard> = entries
            .filter_map(|e| e.ok())
            .filter_map(|e| shard_of_name(&e.file_name().to_string_lossy()))
            .collect();
        shards.sort_by_key(|s| (s.count, s.index));
        for shard in shards {
            found.push(read_shard(dir, shard)?);
        }
    }
    if found.is_empty() {
        bail!(
            "no summary-shard-I-of-N.csv in {}: give the --out directories of `boomsim sweep \
             --shard`",
            dirs.iter()
                .map(|d| d.display().to_string())
                .collect::<Vec<_>>()
                .join(", ")
        );
    }
    Ok(found)
}

/// What a merge found.
#[derive(Debug, Clone, PartialEq)]
pub struct MergeReport {
    pub cases: usize,
    pub shards: usize,
    pub missing_shards: Vec<usize>,
    pub missing_cases: Vec<usize>,
    /// (case, status)
    pub failed: Vec<(usize, String)>,
}

/// Merges the shard summaries of `dirs` into `out`.
pub fn merge(dirs: &[PathBuf], out: &Path) -> anyhow::Result<MergeReport> {
    let found = find_shards(dirs)?;
    let first = &found[0];
    for other in &found[1..] {
        if other.manifest != first.manifest || other.shard.count != first.shard.count {
            bail!(
                "{} and {} are not shards of the same sweep (their manifests differ)",
                first.path.display(),
                other.path.display()
            );
        }
    }
    let manifest = &first.manifest;
    let mut rows: BTreeMap<usize, (&str, &Path)> = BTreeMap::new();
    let mut failed = Vec::new();
    let mut present = vec![false; first.shard.count];
    for s in &found {
        if std::mem::replace(&mut present[s.shard.index], true) {
            bail!(
                "shard {} of {} is there twice (a second copy is {})",
                s.shard.index,
                s.shard.count,
                s.path.display()
            );
        }
        for (case, status, line) in &s.rows {
            rows.insert(*case, (line, &s.path));
            if status != "ok" {
                failed.push((*case, status.clone()));
            }
        }
    }
    failed.sort();
    let mut text = manifest.header.clone();
    text.push('\n');
    for (line, _) in rows.values() {
        text.push_str(line);
        text.push('\n');
    }
    write_whole(out, &text)?;
    Ok(MergeReport {
        cases: manifest.cases,
        shards: first.shard.count,
        missing_shards: (0..first.shard.count).filter(|&i| !present[i]).collect(),
        missing_cases: (0..manifest.cases)
            .filter(|c| !rows.contains_key(c))
            .collect(),
        failed,
    })
}

fn list(items: &[usize]) -> String {
    items
        .iter()
        .map(usize::to_string)
        .collect::<Vec<_>>()
        .join(", ")
}

pub fn run(args: &MergeArgs) -> anyhow::Result<()> {
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| args.dirs[0].join(summary_name(None)));
    let r = merge(&args.dirs, &out)?;
    writeln!(
        std::io::stdout(),
        "merged {} of {} shards into {}: {} of {} cases, {} failed",
        r.shards - r.missing_shards.len(),
        r.shards,
        out.display(),
        r.cases - r.missing_cases.len(),
        r.cases,
        r.failed.len()
    )?;
    for (case, status) in &r.failed {
        writeln!(std::io::stdout(), "  case {case}: {status}")?;
    }
    if !r.missing_cases.is_empty() {
        bail!(
            "{} cases missing: {} (shards without a summary: {}; rerun them with --shard I/{})",
            r.missing_cases.len(),
            list(&r.missing_cases),
            if r.missing_shards.is_empty() {
                "none".to_owned()
            } else {
                list(&r.missing_shards)
            },
            r.shards
        );
    }
    Ok(())
}
