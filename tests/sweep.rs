//! `boomsim sweep`: its case files are recordings like any other, and a
//! sweep split into shards merges into the unsharded one.
//!
//! Oracle: `boomsim replay --check`, which re-simulates a recording from
//! its stored configuration and commands and demands every recorded state
//! to the last bit; and the command stream the replay contract asks for
//! (the initial command `deployment.speed` at t = 0).

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

use boomsim::record::{topics, Recording};
use boomsim::wire::Float64;

mod common;

use common::{boomsim, root, stderr, stdout, BIN};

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

fn sweep_args(out: &Path) -> Vec<String> {
    [
        "sweep",
        "--config",
        "config/paper-ex1-nu100.toml",
        "--set",
        "solver.duration=0.02",
        "--vary",
        "deployment.speed=1.0:2.5:4",
        "--vary",
        "solver.elements=4:6:2",
        "--out",
    ]
    .iter()
    .map(|s| s.to_string())
    .chain([out.display().to_string()])
    .collect()
}

fn fresh_dir(name: &str) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join(name);
    let _ = std::fs::remove_dir_all(&dir);
    dir
}

/// A sweep split into shards run as separate processes (as a Slurm array
/// or a Kubernetes Indexed Job runs them, `--shard env` reading the
/// scheduler's variables), merged: the merged summary is the unsharded
/// sweep's, byte for byte (the oracle: one process running every case),
/// every case file replays bit for bit, and a shard that did not run is
/// named with its cases.
#[test]
fn sharded_sweeps_merge_into_the_unsharded_summary() {
    let whole = fresh_dir("sweep-whole");
    let args = sweep_args(&whole);
    let o = Command::new(BIN)
        .args(&args)
        .current_dir(root())
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    let expected = std::fs::read_to_string(whole.join("summary.csv")).unwrap();
    assert_eq!(expected.lines().count(), 1 + 8);

    let shared = fresh_dir("sweep-shards");
    // Three shards: two Slurm array tasks (ids 1..3, so less the minimum)
    // and one Kubernetes pod, all at once.
    let envs: [&[(&str, &str)]; 3] = [
        &[
            ("SLURM_ARRAY_TASK_ID", "1"),
            ("SLURM_ARRAY_TASK_MIN", "1"),
            ("SLURM_ARRAY_TASK_COUNT", "3"),
        ],
        &[
            ("SLURM_ARRAY_TASK_ID", "2"),
            ("SLURM_ARRAY_TASK_MIN", "1"),
            ("SLURM_ARRAY_TASK_COUNT", "3"),
        ],
        &[("JOB_COMPLETION_INDEX", "2"), ("BOOMSIM_SHARD_COUNT", "3")],
    ];
    let children: Vec<_> = envs
        .iter()
        .map(|vars| {
            let mut c = Command::new(BIN);
            c.args(sweep_args(&shared))
                .args(["--shard", "env"])
                .current_dir(root())
                .env_remove("SLURM_ARRAY_TASK_ID")
                .env_remove("JOB_COMPLETION_INDEX")
                .stdout(Stdio::piped())
                .stderr(Stdio::piped());
            for (k, v) in *vars {
                c.env(k, v);
            }
            c.spawn().unwrap()
        })
        .collect();
    for child in children {
        let o = child.wait_with_output().unwrap();
        assert!(o.status.success(), "{}", stderr(&o));
    }
    for i in 0..3 {
        assert!(shared.join(format!("summary-shard-{i}-of-3.csv")).exists());
    }
    let o = boomsim(&["sweep", "merge", shared.to_str().unwrap()]);
    assert!(o.status.success(), "{}\n{}", stdout(&o), stderr(&o));
    assert!(
        stdout(&o).contains("merged 3 of 3 shards") && stdout(&o).contains("8 of 8 cases"),
        "{}",
        stdout(&o)
    );
    let merged = std::fs::read_to_string(shared.join("summary.csv")).unwrap();
    assert_eq!(merged, expected);
    for case in 0..8 {
        let file = shared.join(format!("case-{case:05}.mcap"));
        let o = boomsim(&["replay", "--check", file.to_str().unwrap()]);
        assert!(
            o.status.success() && stdout(&o).contains("bit-identical"),
            "case {case}: {}\n{}",
            stdout(&o),
            stderr(&o)
        );
    }

    // Shard 1 lost: the merge names it and its cases, and fails.
    std::fs::remove_file(shared.join("summary-shard-1-of-3.csv")).unwrap();
    let out = shared.join("partial.csv");
    let o = boomsim(&[
        "sweep",
        "merge",
        shared.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(1), "{}", stdout(&o));
    assert!(
        stderr(&o).contains("3 cases missing: 1, 4, 7 (shards without a summary: 1;"),
        "{}",
        stderr(&o)
    );
    assert_eq!(
        std::fs::read_to_string(&out).unwrap().lines().count(),
        1 + 5
    );
    let _ = std::fs::remove_dir_all(&whole);
    let _ = std::fs::remove_dir_all(&shared);
}

/// Issue 12: a sweep in which every case failed exited 0, and an unknown
/// `--vary` key made every case fail instead of being refused at once.
#[test]
fn a_failed_case_fails_the_sweep_and_an_unknown_key_runs_no_case() {
    let out = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join("sweep-failures");
    let _ = std::fs::remove_dir_all(&out);
    let dir = out.to_str().unwrap();
    let o = boomsim(&[
        "sweep",
        "--set",
        "solver.duration=0.01",
        "--vary",
        "deployment.sped=0.1:0.2:3",
        "--out",
        dir,
    ]);
    assert_eq!(o.status.code(), Some(1), "{}", stdout(&o));
    assert!(
        stderr(&o).contains("--vary deployment.sped: unknown key"),
        "{}",
        stderr(&o)
    );
    assert!(!out.exists(), "a case ran or --out was created");

    // elements = 0 is refused by the configuration; elements = 4 runs.
    let o = boomsim(&[
        "sweep",
        "--set",
        "solver.duration=0.01",
        "--vary",
        "solver.elements=0:4:2",
        "--out",
        dir,
    ]);
    assert_eq!(o.status.code(), Some(1), "{}", stdout(&o));
    assert!(
        stdout(&o).contains("2 cases run, 1 failed"),
        "{}",
        stdout(&o)
    );
    assert!(stderr(&o).contains("1 of 2 cases failed"), "{}", stderr(&o));
    let summary = std::fs::read_to_string(out.join("summary.csv")).unwrap();
    let status: Vec<&str> = summary
        .lines()
        .skip(1)
        .map(|l| l.split(',').nth(1).unwrap())
        .collect();
    assert_eq!(status, ["invalid_parameter", "ok"], "{summary}");
}
