//! What the benches share: a byte sink for the recorder and the default
//! boom part-way into its deployment. (A folder, so cargo does not take it
//! for a bench of its own.)
#![allow(dead_code)]

use std::io::{Seek, SeekFrom, Write};
use std::path::Path;

use boomsim::core::Simulation;

/// A seekable writer that keeps only its length.
#[derive(Default)]
pub struct Sink {
    position: u64,
    length: u64,
}

impl Write for Sink {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        self.position += buf.len() as u64;
        self.length = self.length.max(self.position);
        Ok(buf.len())
    }
    fn flush(&mut self) -> std::io::Result<()> {
        Ok(())
    }
}

impl Seek for Sink {
    fn seek(&mut self, pos: SeekFrom) -> std::io::Result<u64> {
        self.position = match pos {
            SeekFrom::Start(p) => p,
            SeekFrom::End(d) => self.length.saturating_add_signed(d),
            SeekFrom::Current(d) => self.position.saturating_add_signed(d),
        };
        Ok(self.position)
    }
}

/// The default boom (`config/default.toml`) with `elements` elements and
/// 1 ms steps, 20 steps into its deployment.
pub fn default_boom(elements: usize) -> Simulation {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("config/default.toml");
    let params = boomsim::config::load(
        Some(&path),
        &[
            format!("solver.elements={elements}"),
            "solver.time_step=1e-3".to_string(),
        ],
    )
    .expect("default config")
    .params;
    let mut sim = Simulation::new(params).expect("valid parameters");
    for _ in 0..20 {
        sim.step().expect("warm-up step");
    }
    sim
}
