//! The merge of a sharded sweep (`boomsim sweep merge DIR..`): the shard
//! summaries of a sweep as one CSV.
//!
//! Each shard wrote `summary-shard-I-of-N.csv` and, beside it,
//! `sweep-shard-I-of-N.json` (the sweep's ranges, case count and summary
//! header). The merge checks that every shard found belongs to the same
//! sweep and that each summary is one the sweep wrote: every row complete
//! (ending in a newline, one field per column), its numbers in the form
//! the sweep writes them (so a row cut short, `0.` for `0.00123`, is
//! caught), its parameter values those of its case in the manifest's grid
//! (so a summary of another grid under this manifest is caught), and the
//! rows exactly the shard's cases, in order (a shard's summary appears
//! whole when the shard has finished, so it has all of them). A summary
//! that fails any of this is refused by name and nothing is written
//! (issue 22: a damaged or foreign shard merged as complete, exit 0).
//!
//! The rows of all shards are then written in case order under the one
//! header, and what is not there is named: shards without a summary,
//! cases without a row, and cases that ran but failed. A merge with cases
//! missing does not write its `--out` (by default `summary.csv`, the file
//! an unsharded sweep writes): the rows it has go to `NAME-partial.csv`
//! beside it. The exit status ([`super::SweepExit`]) says which of these it was.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use super::files::{read_limited, WholeFile, MAX_MANIFEST_BYTES};
use super::outputs::summary_header;
use super::{
    manifest_name, parse_vary, summary_name, CaseGrid, Shard, SweepError, SweepManifest, MAX_SHARDS,
};

/// The most bytes of shard summaries one merge reads, all shards
/// together: the merge holds every row until it writes them in case order.
/// 1 GiB is about three million rows of the ~350 bytes a case takes; a
/// summary that is a link to `/dev/zero` is refused at it instead of
/// being read until the memory is gone (issue 22).
pub const MAX_MERGE_BYTES: u64 = 1 << 30;

/// The statuses a sweep writes in a summary.
const STATUSES: [&str; 4] = ["ok", "newton_failure", "invalid_parameter", "record_error"];

/// Columns of a summary after the parameter values, as `summary_header`
/// names them, and the form each value must have.
#[derive(Clone, Copy)]
enum Column {
    Float,
    OptionalFloat,
    Count,
    Mcap,
    Message,
}

const COLUMNS_AFTER_VALUES: [Column; 13] = [
    Column::OptionalFloat, // tip_x_at_full_length
    Column::OptionalFloat, // tip_y_at_full_length
    Column::Float,         // peak_root_moment
    Column::Count,         // newton_iterations
    Column::Count,         // step_cuts
    Column::Count,         // newton_failures
    Column::Mcap,
    Column::Message,
    Column::Float, // peak_reaction_axial
    Column::Float, // peak_reaction_transverse
    Column::Float, // dissipated_energy
    Column::Float, // max_energy_residual
    Column::Float, // peak_tip_z
];

/// A shard summary found in a directory, its rows checked.
struct ShardSummary {
    shard: Shard,
    path: PathBuf,
    manifest_path: PathBuf,
    manifest: SweepManifest,
    /// (case, status, the row as written, without its newline)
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

/// The CSV records of `text` as (fields, the record as written), as the
/// sweep quotes them (a field with a comma, quote or line break in double
/// quotes, its quotes doubled). `None` if the text does not end with a
/// complete record (a newline outside quotes): the file was cut.
fn csv_records(text: &str) -> Option<Vec<(Vec<String>, &str)>> {
    let mut records = Vec::new();
    let mut fields = Vec::new();
    let mut field = String::new();
    let (mut quoted, mut start) = (false, 0);
    let mut chars = text.char_indices().peekable();
    while let Some((i, c)) = chars.next() {
        match (quoted, c) {
            (true, '"') if chars.peek().map(|&(_, n)| n) == Some('"') => {
                chars.next();
                field.push('"');
            }
            (true, '"') => quoted = false,
            (true, c) => field.push(c),
            (false, '"') if field.is_empty() => quoted = true,
            (false, ',') => fields.push(std::mem::take(&mut field)),
            (false, '\n') => {
                fields.push(std::mem::take(&mut field));
                records.push((std::mem::take(&mut fields), &text[start..i]));
                start = i + 1;
            }
            (false, c) => field.push(c),
        }
    }
    (start == text.len() && !quoted).then_some(records)
}

/// Whether `text` is a number in the form the sweep writes it (Rust's
/// shortest round-trip form): `0.` or `1.2e` left by a cut are not.
fn canonical(text: &str, column: Column) -> bool {
    match column {
        Column::Float => text.parse::<f64>().is_ok_and(|v| format!("{v}") == text),
        Column::OptionalFloat => text.is_empty() || canonical(text, Column::Float),
        Column::Count => text.parse::<u64>().is_ok_and(|v| v.to_string() == text),
        Column::Mcap | Column::Message => true,
    }
}

/// Checks one summary row against the manifest's grid: its case is
/// `want_case`, its status one the sweep writes, its parameter values
/// those of the case, every other column in its form.
fn check_row(fields: &[String], want_case: usize, grid: &CaseGrid) -> Result<(), String> {
    let values = grid.case(want_case);
    let columns = 2 + values.len() + COLUMNS_AFTER_VALUES.len();
    if fields.len() != columns {
        return Err(format!(
            "{} fields where the header has {columns}",
            fields.len()
        ));
    }
    if fields[0] != want_case.to_string() {
        return Err(format!(
            "case `{}` where the shard's next case is {want_case}",
            fields[0]
        ));
    }
    if !STATUSES.contains(&fields[1].as_str()) {
        return Err(format!(
            "status `{}` is not one of {}",
            fields[1],
            STATUSES.join(", ")
        ));
    }
    for ((key, value), text) in values.iter().zip(&fields[2..]) {
        if *text != format!("{value}") {
            return Err(format!(
                "{key} = `{text}`, but case {want_case} of the manifest's grid has {key} = {value}"
            ));
        }
    }
    let rest = &fields[2 + values.len()..];
    for (i, (column, text)) in COLUMNS_AFTER_VALUES.iter().zip(rest).enumerate() {
        let ok = match column {
            Column::Mcap => text.is_empty() || *text == format!("case-{want_case:05}.mcap"),
            c => canonical(text, *c),
        };
        if !ok {
            return Err(format!(
                "column {} holds `{text}`, not a value the sweep writes there",
                2 + values.len() + i + 1
            ));
        }
    }
    Ok(())
}

/// Reads and checks the summary of `shard` in `dir`, reading at most
/// `budget` bytes (what is left of [`MAX_MERGE_BYTES`]).
fn read_shard(dir: &Path, shard: Shard, budget: &mut u64) -> Result<ShardSummary, SweepError> {
    let path = dir.join(summary_name(Some(shard)));
    if shard.count > MAX_SHARDS {
        return Err(SweepError::MergeInputs(format!(
            "{}: a shard of {} shards, more than a sweep may have (MAX_SHARDS = {MAX_SHARDS})",
            path.display(),
            shard.count
        )));
    }
    let manifest_path = dir.join(manifest_name(Some(shard)));
    let not_manifest = |source: Box<dyn std::error::Error + Send + Sync>| SweepError::NotManifest {
        path: manifest_path.clone(),
        source,
    };
    let manifest: SweepManifest = serde_json::from_str(&read_limited(
        &manifest_path,
        MAX_MANIFEST_BYTES,
        "MAX_MANIFEST_BYTES",
    )?)
    .map_err(|e| not_manifest(e.into()))?;
    let vary = manifest
        .vary
        .iter()
        .map(|v| parse_vary(v))
        .collect::<Result<Vec<_>, _>>()
        .map_err(|e| not_manifest(e.into()))?;
    let grid = CaseGrid::new(&vary).map_err(|e| not_manifest(e.into()))?;
    let whole = grid.len() == manifest.cases
        && manifest.shards == shard.count
        && manifest.header == summary_header(&vary);
    if !whole {
        return Err(not_manifest(
            "its case count, shards or header are not its ranges'".into(),
        ));
    }
    let text = read_limited(
        &path,
        *budget,
        "MAX_MERGE_BYTES, all shard summaries together",
    )?;
    *budget -= text.len() as u64;
    let refuse = |why: String| SweepError::DamagedShard {
        path: path.clone(),
        why,
    };
    let records = csv_records(&text).ok_or_else(|| {
        refuse("its last row is incomplete (no newline at its end: the file was cut)".into())
    })?;
    let mut records = records.into_iter();
    if records.next().map(|(_, line)| line) != Some(manifest.header.as_str()) {
        return Err(refuse(format!(
            "its header is not the one its manifest {} gives",
            manifest_path.display()
        )));
    }
    let mut cases = grid.numbers(Some(shard));
    let mut rows = Vec::with_capacity(cases.len());
    for (n, (fields, line)) in records.enumerate() {
        let Some(case) = cases.next() else {
            return Err(refuse(format!(
                "line {}: a row beyond the shard's {} cases",
                n + 2,
                rows.len()
            )));
        };
        check_row(&fields, case, &grid).map_err(|e| refuse(format!("row {}: {e}", n + 1)))?;
        rows.push((case, fields[1].clone(), line.to_owned()));
    }
    if let Some(case) = cases.next() {
        return Err(refuse(format!(
            "it ends after {} rows, without case {case} and the {} after it",
            rows.len(),
            cases.len()
        )));
    }
    Ok(ShardSummary {
        shard,
        path,
        manifest_path,
        manifest,
        rows,
    })
}

/// The shard summaries in `dirs`, at least one.
fn find_shards(dirs: &[PathBuf]) -> Result<Vec<ShardSummary>, SweepError> {
    let mut found = Vec::new();
    let mut budget = MAX_MERGE_BYTES;
    for dir in dirs {
        let entries = std::fs::read_dir(dir).map_err(|source| SweepError::File {
            action: "read",
            path: dir.clone(),
            source,
        })?;
        let mut shards: Vec<Shard> = entries
            .filter_map(|e| e.ok())
            .filter_map(|e| shard_of_name(&e.file_name().to_string_lossy()))
            .collect();
        shards.sort_by_key(|s| (s.count, s.index));
        for shard in shards {
            found.push(read_shard(dir, shard, &mut budget).map_err(SweepError::refused)?);
        }
    }
    if found.is_empty() {
        return Err(SweepError::MergeInputs(format!(
            "no summary-shard-I-of-N.csv in {}: give the --out directories of `boomsim sweep \
             --shard`",
            dirs.iter()
                .map(|d| d.display().to_string())
                .collect::<Vec<_>>()
                .join(", ")
        )));
    }
    Ok(found)
}

/// What a merge found.
#[derive(Debug, Clone, PartialEq)]
pub struct MergeReport {
    pub cases: usize,
    pub shards: usize,
    /// The shards without a summary, in order.
    pub missing_shards: Vec<usize>,
    /// How many cases have no row, and the first [`LISTED`] of them.
    pub missing_cases: usize,
    pub first_missing_cases: Vec<usize>,
    /// (case, status)
    pub failed: Vec<(usize, String)>,
    /// Where the rows were written: `out`, or its `-partial` sibling.
    pub written: PathBuf,
}

/// `DIR/NAME.csv` -> `DIR/NAME-partial.csv`: where a merge with cases
/// missing writes the rows it has.
pub fn partial_path(out: &Path) -> PathBuf {
    let stem = out.file_stem().unwrap_or_default().to_string_lossy();
    let name = match out.extension() {
        Some(ext) => format!("{stem}-partial.{}", ext.to_string_lossy()),
        None => format!("{stem}-partial"),
    };
    out.with_file_name(name)
}

/// Refuses an `--out` that is one of the merge's inputs (issue 22: it
/// overwrote a shard summary silently).
fn refuse_out_over_inputs(out: &Path, found: &[ShardSummary]) -> Result<(), SweepError> {
    let same = |a: &Path, b: &Path| match (std::fs::canonicalize(a), std::fs::canonicalize(b)) {
        (Ok(a), Ok(b)) => a == b,
        _ => false,
    };
    for s in found {
        for input in [&s.path, &s.manifest_path] {
            if same(out, input) || same(&partial_path(out), input) {
                return Err(SweepError::MergeInputs(format!(
                    "--out {} is {}, an input of this merge: give a file that is not a shard's \
                     summary or manifest (the default is summary.csv in the first DIR)",
                    out.display(),
                    input.display()
                )));
            }
        }
    }
    Ok(())
}

/// Merges the shard summaries of `dirs` into `out` (all cases there) or
/// its [`partial_path`] (cases missing); a refused shard writes nothing.
pub fn merge(dirs: &[PathBuf], out: &Path) -> Result<MergeReport, SweepError> {
    let found = find_shards(dirs)?;
    refuse_out_over_inputs(out, &found)?;
    let first = &found[0];
    for other in &found[1..] {
        if other.manifest != first.manifest || other.shard.count != first.shard.count {
            return Err(SweepError::MergeInputs(format!(
                "{} and {} are not shards of the same sweep (their manifests differ)",
                first.path.display(),
                other.path.display()
            )));
        }
    }
    let manifest = &first.manifest;
    let mut rows: BTreeMap<usize, &str> = BTreeMap::new();
    let mut failed = Vec::new();
    let mut present = vec![false; first.shard.count];
    for s in &found {
        if std::mem::replace(&mut present[s.shard.index], true) {
            return Err(SweepError::MergeInputs(format!(
                "shard {} of {} is there twice (a second copy is {})",
                s.shard.index,
                s.shard.count,
                s.path.display()
            )));
        }
        for (case, status, line) in &s.rows {
            rows.insert(*case, line);
            if status != "ok" {
                failed.push((*case, status.clone()));
            }
        }
    }
    failed.sort();
    let missing_cases = manifest.cases - rows.len();
    let first_missing_cases: Vec<usize> = (0..manifest.cases)
        .filter(|c| !rows.contains_key(c))
        .take(LISTED)
        .collect();
    let written = if missing_cases == 0 {
        out.to_owned()
    } else {
        partial_path(out)
    };
    let mut file = WholeFile::create(&written)?;
    file.line(&manifest.header)?;
    for line in rows.values() {
        file.line(line)?;
    }
    file.finish()?;
    Ok(MergeReport {
        cases: manifest.cases,
        shards: first.shard.count,
        missing_shards: (0..first.shard.count).filter(|&i| !present[i]).collect(),
        missing_cases,
        first_missing_cases,
        failed,
        written,
    })
}

/// The most missing cases and shards a merge lists by number (a sweep of
/// 10^9 cases with one shard merged misses nearly all of them); the
/// counts are always given.
pub const LISTED: usize = 20;
