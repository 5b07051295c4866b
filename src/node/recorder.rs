//! The node's recording, through the shared MCAP recorder.
//!
//! TEMPORARY: until the record branch lands, `--record` is refused.

use std::path::Path;

use super::{NodeError, RunRecorder};

/// Opens `path` for recording a node run; `config_toml` is stored with it.
pub fn open(path: &Path, _config_toml: &str) -> Result<Box<dyn RunRecorder>, NodeError> {
    Err(NodeError::Record {
        path: path.display().to_string(),
        reason: "recording is not built in yet".into(),
    })
}
