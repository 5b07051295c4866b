//! What a sweep or a merge refuses or fails at, each error naming the
//! file, flag or shard, and what a scheduler makes of it
//! ([`SweepError::exit`]).

use std::path::PathBuf;

use super::{GridError, SweepExit};

#[derive(Debug, thiserror::Error)]
pub enum SweepError {
    /// The base configuration (`--config`, `--set`) is refused.
    #[error("the base configuration")]
    BaseConfig(#[source] crate::config::ConfigError),
    /// The `--vary` ranges are refused.
    #[error(transparent)]
    Grid(#[from] GridError),
    /// A file or directory could not be created, read or written
    /// (`action`: `create`, `read`, `write`, `read --out`, ...).
    #[error("cannot {action} {}", path.display())]
    File {
        action: &'static str,
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    /// A file written aside could not be renamed into place.
    #[error("cannot rename {} to {}", from.display(), to.display())]
    Rename {
        from: PathBuf,
        to: PathBuf,
        #[source]
        source: std::io::Error,
    },
    /// Where a sweep's file is expected, one no sweep writes: its kind,
    /// its size or its text (`why`).
    #[error("{} {why}", path.display())]
    NotSweepFile { path: PathBuf, why: String },
    /// A manifest that does not parse, or does not describe its summary.
    #[error("{} is not a sweep manifest", path.display())]
    NotManifest {
        path: PathBuf,
        #[source]
        source: Box<dyn std::error::Error + Send + Sync>,
    },
    /// The manifest could not be written as JSON.
    #[error("writing the sweep manifest")]
    ManifestText(#[source] serde_json::Error),
    /// `--out` holds the manifest `name` of another sweep or another
    /// sharding (`why`: which, and what to do).
    #[error("--out {} holds {name}, {why}", out.display())]
    OtherSweep {
        out: PathBuf,
        name: String,
        why: String,
    },
    /// A signal stopped the sweep: no summary written.
    #[error(
        "interrupted (a signal) after {run} of {total} cases: no summary written; rerun {rerun}"
    )]
    Interrupted {
        run: usize,
        total: usize,
        rerun: String,
    },
    /// A shard summary that is cut, foreign or out of order.
    #[error("{}: {why}; rerun the shard", path.display())]
    DamagedShard { path: PathBuf, why: String },
    /// A merge whose inputs do not make one sweep, or whose `--out` is one
    /// of them; the text names them.
    #[error("{0}")]
    MergeInputs(String),
    /// Any of the above, met while checking what a sweep or merge is given
    /// (a refusal: it would refuse again).
    #[error(transparent)]
    Refused(Box<SweepError>),
}

impl SweepError {
    /// A refusal: exit status 2 ([`SweepExit::Refused`]).
    pub fn refused(self) -> SweepError {
        match self {
            SweepError::Refused(_) => self,
            e => SweepError::Refused(Box::new(e)),
        }
    }

    /// What the exit status says beyond a failure (1, a retry may
    /// succeed): `Some` for a refusal.
    pub fn exit(&self) -> Option<SweepExit> {
        match self {
            SweepError::Refused(_)
            | SweepError::BaseConfig(_)
            | SweepError::Grid(_)
            | SweepError::OtherSweep { .. }
            | SweepError::DamagedShard { .. }
            | SweepError::MergeInputs(_) => Some(SweepExit::Refused),
            _ => None,
        }
    }
}
