//! `boomsim sweep`: its case files are recordings like any other.
//!
//! Oracle: `boomsim replay --check`, which re-simulates a recording from
//! its stored configuration and commands and demands every recorded state
//! to the last bit; and the command stream the replay contract asks for
//! (the initial command `deployment.speed` at t = 0).

use boomsim::record::{topics, Recording};
use boomsim::wire::Float64;

mod common;

use common::{boomsim, stderr, stdout};

/// Regression test for sweep case files that could not be replayed
/// (`run_case` recorded no command, so `replay --check case-00000.mcap`
/// failed with "has no topic /boom/deploy_speed"): every case file of a
/// two-case sweep holds its initial command and replays bit for bit.
#[test]
fn sweep_case_files_replay_with_their_commands() {
    let out = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join("sweep-replay");
    let _ = std::fs::remove_dir_all(&out);
    let o = boomsim(&[
        "sweep",
        "--config",
        "config/paper-ex1-nu100.toml",
        "--set",
        "solver.duration=0.03",
        "--vary",
        "deployment.speed=1.5:2.5:2",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    for (case, speed) in [(0, 1.5), (1, 2.5)] {
        let file = out.join(format!("case-{case:05}.mcap"));
        let rec = Recording::open(&file).unwrap();
        let commands: Vec<(u64, f64)> = rec
            .decode::<Float64>(topics::DEPLOY_SPEED)
            .unwrap()
            .into_iter()
            .map(|(t, c)| (t, c.data))
            .collect();
        assert_eq!(commands, [(0, speed)], "case {case}");
        let o = boomsim(&["replay", "--check", file.to_str().unwrap()]);
        assert!(
            o.status.success(),
            "case {case}: {}\n{}",
            stdout(&o),
            stderr(&o)
        );
        assert!(
            stdout(&o).contains("bit-identical to the re-simulation"),
            "{}",
            stdout(&o)
        );
    }
    let _ = std::fs::remove_dir_all(&out);
}
