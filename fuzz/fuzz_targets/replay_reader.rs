//! The reader path of `boomsim replay`: any bytes are read as a recording,
//! its command stream turned into a schedule (both offsets), its states
//! decoded and its stored configuration parsed. Errors are fine; a panic,
//! an abort or unbounded memory is a finding.
#![no_main]

use std::path::Path;

use boomsim::run::{CommandSchedule, Offset};
use boomsim::record::{topics, Keep, Recording};
use boomsim::wire::BoomState;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let path = Path::new("fuzz.mcap");
    let keep = [topics::DEPLOY_SPEED, topics::STATE];
    let Ok(rec) = Recording::read_with(data, path, Keep::Topics(&keep)) else {
        return;
    };
    for offset in [Offset::None, Offset::FirstToZero] {
        let _ = CommandSchedule::from_recording(&rec, topics::DEPLOY_SPEED, offset);
    }
    let _ = rec.decode::<BoomState>(topics::STATE);
    let _ = rec.topic_stats();
    if let Ok(text) = rec.config_toml() {
        let _ = boomsim::config::from_toml_str(text, "fuzz", &[]);
    }
});
