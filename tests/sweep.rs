//! `boomsim sweep`: its case files are recordings like any other, and a
//! sweep split into shards merges into the unsharded one.
//!
//! Oracle: `boomsim replay --check`, which re-simulates a recording from
//! its stored configuration and commands and demands every recorded state
//! to the last bit; and the command stream the replay contract asks for
//! (the initial command `deployment.speed` at t = 0).

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

use boomsim::record::{topic_names, Recording};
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
            .decode::<Float64>(topic_names::DEPLOY_SPEED)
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

    // Shard 1 lost: the merge names it and its cases, fails (exit 4), and
    // writes the rows it has beside --out, not at it.
    std::fs::remove_file(shared.join("summary-shard-1-of-3.csv")).unwrap();
    let out = shared.join("merged.csv");
    let o = boomsim(&[
        "sweep",
        "merge",
        shared.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(4), "{}", stdout(&o));
    assert!(
        stderr(&o).contains("3 cases missing: 1, 4, 7 (shards without a summary: 1;"),
        "{}",
        stderr(&o)
    );
    assert!(!out.exists(), "an incomplete merge wrote its --out");
    assert_eq!(
        std::fs::read_to_string(shared.join("merged-partial.csv"))
            .unwrap()
            .lines()
            .count(),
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
    // Exit 2: refused before any case.
    assert_refused(&o, "--vary deployment.sped: unknown key");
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
    // Exit 3: complete, with failed cases (issue 22's codes).
    assert_eq!(o.status.code(), Some(3), "{}", stdout(&o));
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

/// `o` is a refusal (exit 2) whose message has `says`.
fn assert_refused(o: &std::process::Output, says: &str) {
    assert_eq!(o.status.code(), Some(2), "{}", stdout(o));
    assert!(stderr(o).contains(says), "{}", stderr(o));
}

/// Runs [`sweep_args`] with `--shard SHARD` into `dir`, with `env` set.
fn run_shard(dir: &Path, shard: &str, env: &[(&str, &str)]) -> std::process::Output {
    let mut c = Command::new(BIN);
    c.args(sweep_args(dir))
        .args(["--shard", shard])
        .current_dir(root())
        .env_remove("BOOMSIM_SHARD")
        .env_remove("SLURM_ARRAY_TASK_ID")
        .env_remove("JOB_COMPLETION_INDEX");
    for (k, v) in env {
        c.env(k, v);
    }
    c.output().unwrap()
}

/// A directory with the three shards of [`sweep_args`], merged once.
fn three_shards(name: &str) -> PathBuf {
    let dir = fresh_dir(name);
    for i in 0..3 {
        let o = run_shard(&dir, &format!("{i}/3"), &[]);
        assert!(o.status.success(), "{}", stderr(&o));
    }
    dir
}

fn merge_into(dir: &Path, out: &Path) -> std::process::Output {
    boomsim(&[
        "sweep",
        "merge",
        dir.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ])
}

/// Regression test for issue 22, item 2: a shard summary with its last 30
/// bytes cut merged as complete ("8 of 8 cases", a value written as `0.`),
/// and one from another grid under the right manifest merged with values
/// not in the grid. Each is refused by name, exit 2, and nothing written.
/// The oracle for "foreign": the summary of a sweep of other speeds.
#[test]
fn a_cut_or_foreign_shard_summary_is_refused_by_name() {
    let dir = three_shards("sweep-damaged");
    let out = dir.join("merged.csv");
    let o = merge_into(&dir, &out);
    assert!(o.status.success(), "{}", stderr(&o));
    let good = std::fs::read(dir.join("summary-shard-2-of-3.csv")).unwrap();
    std::fs::remove_file(&out).unwrap();

    let shard2 = dir.join("summary-shard-2-of-3.csv");
    for cut in [
        30,
        1,
        good.len() - good.iter().rposition(|&b| b == b'\n').unwrap(),
    ] {
        // Cut mid-value, the last newline only, and a whole last row
        // (the file then ends at a row boundary).
        let cut = cut.min(good.len());
        std::fs::write(&shard2, &good[..good.len() - cut]).unwrap();
        let o = merge_into(&dir, &out);
        assert_eq!(o.status.code(), Some(2), "cut {cut}: {}", stdout(&o));
        assert!(
            stderr(&o).contains("summary-shard-2-of-3.csv")
                && stderr(&o).contains("rerun the shard"),
            "cut {cut}: {}",
            stderr(&o)
        );
        assert!(
            !out.exists(),
            "cut {cut}: a refused merge wrote {}",
            out.display()
        );
    }
    // A whole row less: the file ends at a row boundary, one case short.
    let rows: Vec<&[u8]> = good.split_inclusive(|&b| b == b'\n').collect();
    std::fs::write(&shard2, rows[..rows.len() - 1].concat()).unwrap();
    let o = merge_into(&dir, &out);
    assert_refused(&o, "it ends after 1 rows, without case 5");

    // Another grid's shard 2 of 3 (speeds 0.5 to 2.0, not 1.0 to 2.5).
    let other = fresh_dir("sweep-foreign");
    let mut args = sweep_args(&other);
    let speed = args
        .iter()
        .position(|a| a.starts_with("deployment.speed="))
        .unwrap();
    args[speed] = "deployment.speed=0.5:2.0:4".into();
    let o = Command::new(BIN)
        .args(&args)
        .args(["--shard", "2/3"])
        .current_dir(root())
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    std::fs::copy(other.join("summary-shard-2-of-3.csv"), &shard2).unwrap();
    let o = merge_into(&dir, &out);
    assert_refused(
        &o,
        "row 1: deployment.speed = `1`, but case 2 of the manifest's grid has \
             deployment.speed = 1.5",
    );
    assert!(!out.exists());

    // Put back, it merges again.
    std::fs::write(&shard2, &good).unwrap();
    assert!(merge_into(&dir, &out).status.success());
    let _ = std::fs::remove_dir_all(&dir);
    let _ = std::fs::remove_dir_all(&other);
}

/// Regression test for issue 22, items 3 and 4: `--out` over an input
/// shard summary overwrote it; a summary that is a link to /dev/zero, or
/// larger than MAX_MERGE_BYTES, was read until memory ran out.
#[test]
fn a_merge_refuses_to_overwrite_its_inputs_and_files_it_cannot_hold() {
    let dir = three_shards("sweep-out-over-input");
    let shard0 = dir.join("summary-shard-0-of-3.csv");
    let before = std::fs::read(&shard0).unwrap();
    let o = merge_into(&dir, &shard0);
    assert_refused(&o, "an input of this merge");
    assert_eq!(
        std::fs::read(&shard0).unwrap(),
        before,
        "the shard was overwritten"
    );

    let shard1 = dir.join("summary-shard-1-of-3.csv");
    std::fs::remove_file(&shard1).unwrap();
    std::os::unix::fs::symlink("/dev/zero", &shard1).unwrap();
    let o = merge_into(&dir, &dir.join("m.csv"));
    assert_refused(&o, "is not a regular file");
    std::fs::remove_file(&shard1).unwrap();
    // A sparse file one byte over the limit: refused from its size.
    let f = std::fs::File::create(&shard1).unwrap();
    f.set_len((1 << 30) + 1).unwrap();
    let o = merge_into(&dir, &dir.join("m.csv"));
    assert_refused(&o, "MAX_MERGE_BYTES");
    let _ = std::fs::remove_dir_all(&dir);
}

/// Regression test for issue 22, item 3: a shard cancelled by its
/// scheduler (SIGTERM, as `scancel` and a pod deletion send) left an empty
/// `.summary-shard-I-of-N.csv.PID.tmp`. It now stops its case under way
/// (finishing its file), starts no other (no file is created or
/// overwritten for it), writes no summary and leaves no file aside.
#[test]
fn a_cancelled_shard_leaves_no_summary_and_no_file_aside() {
    let dir = fresh_dir("sweep-cancelled");
    let child = Command::new(BIN)
        .args([
            "sweep",
            "--config",
            "config/paper-ex1-nu100.toml",
            "--set",
            "solver.duration=1000",
            "--vary",
            "deployment.speed=1:2:4",
            "--out",
            dir.to_str().unwrap(),
            "--shard",
            "0/2",
        ])
        // One case at a time: case 2 waits for case 0.
        .env("RAYON_NUM_THREADS", "1")
        .current_dir(root())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // Wait until the case is under way (its file exists).
    let case = dir.join("case-00000.mcap");
    let start = std::time::Instant::now();
    while !case.exists() {
        assert!(start.elapsed().as_secs() < 60, "the case never started");
        std::thread::sleep(std::time::Duration::from_millis(50));
    }
    let kill = Command::new("kill")
        .args(["-TERM", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(kill.success());
    let o = child.wait_with_output().unwrap();
    assert_eq!(o.status.code(), Some(1), "{}", stdout(&o));
    assert!(stderr(&o).contains("interrupted"), "{}", stderr(&o));
    let names: Vec<String> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    assert!(
        !names
            .iter()
            .any(|n| n.ends_with(".tmp") || n.starts_with("summary")),
        "{names:?}"
    );
    // The case file under way was finished: it is a complete recording;
    // the case not yet started has none.
    let rec = Recording::open(&case).unwrap();
    assert!(rec.damage.is_none(), "{:?}", rec.damage);
    assert!(!dir.join("case-00002.mcap").exists(), "{names:?}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// Regression test for issue 22, items 15 and 16. A resubmitted array
/// task (`sbatch --array=1`: Slurm's variables say task 1 of an array of
/// one) ran the whole sweep as shard 0 of 1 beside the shards of 3; now it
/// is refused, naming both, and with BOOMSIM_SHARD=1/3 it reruns shard 1.
/// A shard with a failed case is complete and exits 0; the merge reports
/// the failure with exit 3.
#[test]
fn a_resubmitted_task_reruns_its_shard_and_failed_cases_fail_the_merge_only() {
    let dir = three_shards("sweep-resubmitted");
    std::fs::remove_file(dir.join("summary-shard-1-of-3.csv")).unwrap();
    let one_task = [
        ("SLURM_ARRAY_TASK_ID", "1"),
        ("SLURM_ARRAY_TASK_MIN", "1"),
        ("SLURM_ARRAY_TASK_MAX", "1"),
        ("SLURM_ARRAY_TASK_COUNT", "1"),
    ];
    let o = run_shard(&dir, "env", &one_task);
    assert_refused(&o, "a sweep split into 3 shards; this run is shard 0 of 1");
    assert!(!dir.join("summary-shard-0-of-1.csv").exists());
    let mut with_override = one_task.to_vec();
    with_override.push(("BOOMSIM_SHARD", "1/3"));
    let o = run_shard(&dir, "env", &with_override);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(
        stdout(&o).contains("3 cases run, 0 failed"),
        "{}",
        stdout(&o)
    );
    let o = merge_into(&dir, &dir.join("merged.csv"));
    assert!(o.status.success(), "{}", stderr(&o));
    let _ = std::fs::remove_dir_all(&dir);

    // Elements 0 (refused by the configuration) and 4, two shards.
    let dir = fresh_dir("sweep-failed-case");
    let shard = |i: &str| {
        boomsim(&[
            "sweep",
            "--set",
            "solver.duration=0.01",
            "--vary",
            "solver.elements=0:4:2",
            "--out",
            dir.to_str().unwrap(),
            "--shard",
            i,
        ])
    };
    let o = shard("0/2");
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert!(
        stdout(&o).contains("1 cases run, 1 failed"),
        "{}",
        stdout(&o)
    );
    assert!(shard("1/2").status.success());
    let o = boomsim(&["sweep", "merge", dir.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(3), "{}", stderr(&o));
    assert!(
        stdout(&o).contains("case 0: invalid_parameter"),
        "{}",
        stdout(&o)
    );
    assert_eq!(
        std::fs::read_to_string(dir.join("summary.csv"))
            .unwrap()
            .lines()
            .count(),
        3
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// Regression test for issue 22, item 18: an offline run longer than a
/// second of wall time (48 elements, 4 s of simulated time, every 100th
/// step recorded: about 1.4 s here) gave different bytes each time (its
/// chunks were closed once per wall-clock second), and so did a sweep's
/// case files. Its chunks are now closed by the run's steps: two runs give
/// the same file, byte for byte. The oracle is the first run's file.
#[test]
fn an_offline_recording_and_a_case_file_are_the_same_bytes_when_rerun() {
    let simulate = |name: &str| {
        let out = Path::new(env!("CARGO_TARGET_TMPDIR")).join(name);
        let o = boomsim(&[
            "simulate",
            "--config",
            "config/paper-ex1-nu100.toml",
            "--set",
            "solver.elements=48",
            "--set",
            "solver.duration=4",
            "--record-every",
            "100",
            "--out",
            out.to_str().unwrap(),
        ]);
        assert!(o.status.success(), "{}", stderr(&o));
        let bytes = std::fs::read(&out).unwrap();
        let _ = std::fs::remove_file(&out);
        bytes
    };
    let (a, b) = (simulate("rerun-a.mcap"), simulate("rerun-b.mcap"));
    assert!(a == b, "{} and {} bytes", a.len(), b.len());

    let case_file = |name: &str| {
        let dir = fresh_dir(name);
        let o = boomsim(&[
            "sweep",
            "--config",
            "config/paper-ex1-nu100.toml",
            "--set",
            "solver.duration=0.3",
            "--vary",
            "solver.elements=24:24:1",
            "--out",
            dir.to_str().unwrap(),
        ]);
        assert!(o.status.success(), "{}", stderr(&o));
        let bytes = std::fs::read(dir.join("case-00000.mcap")).unwrap();
        let _ = std::fs::remove_dir_all(&dir);
        bytes
    };
    let (a, b) = (case_file("sweep-rerun-a"), case_file("sweep-rerun-b"));
    assert!(a.len() > 1 << 20, "{} bytes", a.len());
    assert!(a == b, "{} and {} bytes", a.len(), b.len());
}

/// Issue 21: a sweep's summary gives each case's largest |tip z|
/// (`peak_tip_z`). Oracle: the case's own recording, every state of which
/// is recorded, read through `boomsim::record`: the largest |z| of its tip
/// node, to the last bit (the summary prints the shortest text that reads
/// back as the same f64). A spatial STEM boom soft out of the plane under
/// a gravity with a -z component leaves the plane; the planar case's is 0.
#[test]
fn a_sweep_summary_gives_each_cases_peak_tip_z() {
    use boomsim::wire::BoomState;
    let out = fresh_dir("sweep-peak-tip-z");
    let o = boomsim(&[
        "sweep",
        "--config",
        "config/spatial-stem-boom.toml",
        "--set",
        "solver.elements=6",
        "--set",
        "deployment.initial_length=0.9",
        "--set",
        "solver.time_step=2e-3",
        "--set",
        "solver.duration=0.2",
        "--set",
        "beam.lateral_bending_stiffness=0.5",
        "--set",
        "environment.gravity=[0.0, -2.0, -9.80665]",
        "--vary",
        "deployment.speed=0.0:0.02:2",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let summary = std::fs::read_to_string(out.join("summary.csv")).unwrap();
    let lines: Vec<&str> = summary.lines().collect();
    let column = lines[0].split(',').position(|c| c == "peak_tip_z").unwrap();
    assert_eq!(column, lines[0].split(',').count() - 1, "appended last");
    for (case, line) in lines[1..].iter().enumerate() {
        let printed: f64 = line.split(',').nth(column).unwrap().parse().unwrap();
        let file = out.join(format!("case-{case:05}.mcap"));
        let recorded = Recording::open(&file)
            .unwrap()
            .decode::<BoomState>(topic_names::STATE)
            .unwrap()
            .into_iter()
            .map(|(_, s)| s.z.last().unwrap().abs())
            .fold(0.0_f64, f64::max);
        assert_eq!(printed, recorded, "case {case}: {line}");
        assert!(printed > 0.01, "case {case} leaves the plane: {printed}");
    }
    // The planar cases of another sweep: 0.
    let planar = fresh_dir("sweep-peak-tip-z-planar");
    let mut args = sweep_args(&planar);
    args[4] = "solver.duration=0.005".into();
    let args: Vec<&str> = args.iter().map(String::as_str).collect();
    let o = boomsim(&args);
    assert!(o.status.success(), "{}", stderr(&o));
    let summary = std::fs::read_to_string(planar.join("summary.csv")).unwrap();
    assert!(
        summary.lines().skip(1).all(|l| l.ends_with(",0")),
        "{summary}"
    );
    let _ = std::fs::remove_dir_all(&out);
    let _ = std::fs::remove_dir_all(&planar);
}
