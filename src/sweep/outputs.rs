//! What a sweep writes beside its case files: the summary CSV (one row a
//! case) and the manifest (what the sweep is), their names per shard, and
//! the refusal of a directory that holds another sweep.

use std::path::{Path, PathBuf};

use super::cases::CaseOutcome;
use super::files::{read_limited, MAX_MANIFEST_BYTES};
use super::{Shard, SweepError, Vary};

/// Quotes a CSV field when it needs it.
fn csv_field(s: &str) -> String {
    if s.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}

pub(crate) fn summary_header(vary: &[Vary]) -> String {
    let mut cols = vec!["case".to_string(), "status".to_string()];
    cols.extend(vary.iter().map(|v| csv_field(&v.key)));
    cols.extend(
        [
            "tip_x_at_full_length",
            "tip_y_at_full_length",
            "peak_root_moment",
            "newton_iterations",
            "step_cuts",
            "newton_failures",
            "mcap",
            "message",
            "peak_reaction_axial",
            "peak_reaction_transverse",
            "dissipated_energy",
            "max_energy_residual",
            "peak_tip_z",
        ]
        .map(String::from),
    );
    cols.join(",")
}

pub(crate) fn summary_row(o: &CaseOutcome) -> String {
    let mut cols = vec![o.index.to_string(), o.status.to_string()];
    cols.extend(o.values.iter().map(|v| format!("{v}")));
    let (tx, ty) = match o.tip_at_full_length {
        Some([x, y]) => (format!("{x}"), format!("{y}")),
        None => (String::new(), String::new()),
    };
    cols.push(tx);
    cols.push(ty);
    cols.push(format!("{}", o.peak_root_moment));
    cols.push(o.newton_iterations.to_string());
    cols.push(o.step_cuts.to_string());
    cols.push(o.newton_failures.to_string());
    cols.push(
        o.mcap
            .as_ref()
            .and_then(|p| p.file_name())
            .map(|f| csv_field(&f.to_string_lossy()))
            .unwrap_or_default(),
    );
    cols.push(csv_field(&o.message));
    cols.push(format!("{}", o.peak_reaction_axial));
    cols.push(format!("{}", o.peak_reaction_transverse));
    cols.push(format!("{}", o.dissipated_energy));
    cols.push(format!("{}", o.max_energy_residual));
    cols.push(format!("{}", o.peak_tip_z));
    cols.join(",")
}

/// File name of the summary of a shard (or of the whole sweep).
pub fn summary_name(shard: Option<Shard>) -> String {
    match shard {
        Some(s) => format!("summary-shard-{}-of-{}.csv", s.index, s.count),
        None => "summary.csv".to_string(),
    }
}

/// File name of what a shard's sweep is (its ranges and case count),
/// beside its summary.
pub fn manifest_name(shard: Option<Shard>) -> String {
    match shard {
        Some(s) => format!("sweep-shard-{}-of-{}.json", s.index, s.count),
        None => "sweep.json".to_string(),
    }
}

/// What a sweep is, as each shard writes it beside its summary (so that a
/// merge knows the number of cases and that the shards belong together).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct SweepManifest {
    /// Number of cases of the whole sweep.
    pub cases: usize,
    /// Number of shards it was split into (1 without --shard).
    pub shards: usize,
    /// The summary's header line.
    pub header: String,
    /// The `--vary` ranges, as given.
    pub vary: Vec<String>,
    /// The base configuration's `--config` and `--set`s.
    pub config: Option<PathBuf>,
    pub sets: Vec<String>,
}

/// Refuses to run into a directory that holds the manifest of another
/// sweep or of another sharding of this one (issue 22: a resubmitted array
/// task ran as shard 0 of 1 beside the shards of 4, rewriting every case
/// file, and the merge then refused the directory). The manifests of the
/// other shards of the same sweep, and this shard's own from an earlier
/// try, are what a shared directory holds.
pub(crate) fn refuse_other_sweeps(
    out: &Path,
    shard: Option<Shard>,
    ours: &SweepManifest,
) -> Result<(), SweepError> {
    let entries = std::fs::read_dir(out).map_err(|source| SweepError::File {
        action: "read --out",
        path: out.to_owned(),
        source,
    })?;
    let this = match shard {
        Some(s) => format!("shard {} of {}", s.index, s.count),
        None => "an unsharded sweep".to_owned(),
    };
    for entry in entries.filter_map(|e| e.ok()) {
        let name = entry.file_name().to_string_lossy().into_owned();
        let Some(theirs) = sharding_of_manifest_name(&name) else {
            continue;
        };
        let path = entry.path();
        let same_sharding = theirs.map(|s| s.count) == shard.map(|s| s.count);
        let how = |n: Option<Shard>| {
            n.map_or("an unsharded sweep".to_owned(), |s| {
                format!("a sweep split into {} shards", s.count)
            })
        };
        let other = |why: String| SweepError::OtherSweep {
            out: out.to_owned(),
            name: name.clone(),
            why,
        };
        if !same_sharding {
            return Err(other(format!(
                "the manifest of {}; this run is {this}: shards of different shardings cannot \
                 share a directory (a resubmitted array task: set BOOMSIM_SHARD=I/N with the \
                 original N; otherwise give another --out)",
                how(theirs)
            )));
        }
        let text = read_limited(&path, MAX_MANIFEST_BYTES, "MAX_MANIFEST_BYTES")?;
        let same_sweep = serde_json::from_str::<SweepManifest>(&text).is_ok_and(|m| &m == ours);
        if !same_sweep {
            return Err(other(format!(
                "the manifest of another sweep (other ranges, configuration or --set); this run \
                 is {this} of {}: give another --out, or remove that sweep's files",
                ours.vary.join(" ")
            )));
        }
    }
    Ok(())
}

/// `sweep-shard-I-of-N.json` as `Some(shard)`, `sweep.json` as `None`;
/// other names are not manifests.
fn sharding_of_manifest_name(name: &str) -> Option<Option<Shard>> {
    if name == manifest_name(None) {
        return Some(None);
    }
    let rest = name.strip_prefix("sweep-shard-")?.strip_suffix(".json")?;
    let (i, n) = rest.split_once("-of-")?;
    let shard = Shard {
        index: i.parse().ok()?,
        count: n.parse().ok()?,
    };
    (manifest_name(Some(shard)) == name).then_some(Some(shard))
}
