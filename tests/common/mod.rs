//! Helpers shared by the integration tests: configurations only, no
//! reference solutions (each test file writes its own oracle).
#![allow(dead_code)]

use boomsim::core::Params;

/// A shipped configuration file with `--set`-style overrides.
pub fn config(name: &str, sets: &[&str]) -> Params {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("config")
        .join(format!("{name}.toml"));
    let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
    boomsim::config::load(Some(&path), &sets)
        .unwrap_or_else(|e| panic!("{e}"))
        .params
}
