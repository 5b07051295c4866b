//! The command line, run as a user would: the real binary, real files.

use std::process::Command;

fn boomsim(args: &[&str]) -> (bool, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_boomsim"))
        .args(args)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .expect("run boomsim");
    (
        out.status.success(),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

#[test]
fn simulate_embedded_default_prints_a_summary() {
    let (ok, out, err) = boomsim(&["simulate", "--set", "solver.duration=0.5"]);
    assert!(ok, "{err}");
    assert!(out.contains("embedded default"), "{out}");
    assert!(out.contains("deploying"), "{out}");
}

#[test]
fn static_json_has_the_documented_shape() {
    let (ok, out, err) = boomsim(&[
        "static",
        "--config",
        "config/paper-ex1-nu100.toml",
        "--set",
        "solver.elements=9",
        "--json",
    ]);
    assert!(ok, "{err}");
    let v: serde_json::Value = serde_json::from_str(out.trim()).expect("JSON");
    let length = v["length"].as_f64().unwrap();
    assert!((length - 0.2794).abs() < 1e-9);
    let nodes = v["nodes"].as_array().unwrap();
    assert_eq!(nodes.len(), 10);
    for key in ["x", "y", "z", "qw", "qx", "qy", "qz", "theta"] {
        assert_eq!(v["tip"][key], nodes[9][key]);
    }
    assert!(v["tip"]["y"].as_f64().unwrap() < -0.2);
    // Each pose's quaternion is the rotation about z by its theta, z = 0.
    for n in nodes {
        let f = |k: &str| n[k].as_f64().unwrap();
        let half = 0.5 * f("theta");
        assert_eq!((f("z"), f("qx"), f("qy")), (0.0, 0.0, 0.0), "{n}");
        assert!((f("qw") - half.cos()).abs() < 1e-15, "{n}");
        assert!((f("qz") - half.sin()).abs() < 1e-15, "{n}");
    }
}

#[test]
fn csv_has_the_documented_header_and_one_row_per_step() {
    let dir = std::env::temp_dir().join(format!("boomsim-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let csv = dir.join("run.csv");
    let (ok, _, err) = boomsim(&[
        "simulate",
        "--config",
        "config/paper-ex1-nu100.toml",
        "--set",
        "solver.duration=0.01",
        "--csv",
        csv.to_str().unwrap(),
    ]);
    assert!(ok, "{err}");
    let text = std::fs::read_to_string(&csv).unwrap();
    let mut lines = text.lines();
    // The first ten columns are the original ones, in their order (scripts
    // read them by name); the energy balance, the guide reaction and the
    // hub follow.
    assert_eq!(
        lines.next().unwrap(),
        "t,length,speed,tip_x,tip_y,tip_theta,kinetic,strain,gravity,newton_iters,\
         energy_change,gravity_work,grid_kinetic,grid_strain,grid_gravity,dissipation,\
         energy_residual,reaction_axial,reaction_transverse,reaction_moment,\
         hub_work,hub_angle,hub_rate,tip_z,tip_qw,tip_qx,tip_qy,tip_qz,numerical_dissipation"
    );
    let rows: Vec<&str> = lines.collect();
    assert_eq!(rows.len(), 101); // t = 0 and 100 steps
    assert!(rows.iter().all(|r| r.split(',').count() == 29));
    let last: Vec<f64> = rows[100].split(',').map(|v| v.parse().unwrap()).collect();
    assert!((last[0] - 0.01).abs() < 1e-12);
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn bad_configuration_is_refused_naming_the_key() {
    for (args, needle) in [
        (
            vec!["simulate", "--set", "beam.axial_stiffness=-1"],
            "beam.axial_stiffness",
        ),
        (
            vec!["simulate", "--set", "beam.bending_stiffness=0"],
            "beam.bending_stiffness",
        ),
        (
            vec!["simulate", "--set", "solver.elements=0"],
            "solver.elements",
        ),
        (
            vec!["simulate", "--set", "deployment.initial_length=5"],
            "deployment.initial_length",
        ),
        (vec!["simulate", "--set", "beam.colour=3"], "beam.colour"),
        (
            vec!["static", "--set", "solver.time_step=-1e-3"],
            "solver.time_step",
        ),
        (
            vec!["simulate", "--config", "no/such/file.toml"],
            "no/such/file.toml",
        ),
    ] {
        let (ok, _, err) = boomsim(&args);
        assert!(!ok, "{args:?} was accepted");
        assert!(err.contains(needle), "{args:?}: {err}");
        assert!(!err.contains("panicked"), "{args:?}: {err}");
    }
}

#[test]
fn unwritable_csv_path_fails_before_the_run() {
    let (ok, out, err) = boomsim(&["simulate", "--csv", "/nonexistent-dir/run.csv"]);
    assert!(!ok);
    assert!(err.contains("/nonexistent-dir/run.csv"), "{err}");
    assert!(out.is_empty(), "the simulation ran: {out}");
}

/// Issue 12: `--out` (or `--csv`) naming the `--config` file, the replayed
/// recording or the other output truncated it; options that do nothing
/// without `--out` were accepted silently.
#[test]
fn outputs_over_inputs_and_options_without_their_output_are_refused() {
    let dir = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join("out-over-input");
    std::fs::create_dir_all(&dir).unwrap();
    let config = dir.join("boom.toml");
    let shipped = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("config/default.toml");
    std::fs::copy(&shipped, &config).unwrap();
    let before = std::fs::read(&config).unwrap();
    let cfg = config.to_str().unwrap();
    // The same file through another spelling (`dir/./boom.toml`).
    let other_spelling = dir.join(".").join("boom.toml");
    for args in [
        vec!["simulate", "--config", cfg, "--out", cfg],
        vec![
            "simulate",
            "--config",
            cfg,
            "--csv",
            other_spelling.to_str().unwrap(),
        ],
    ] {
        let (ok, out, err) = boomsim(&args);
        assert!(!ok, "{args:?} was accepted: {out}");
        assert!(
            err.contains("is the same file as --config"),
            "{args:?}: {err}"
        );
    }
    assert_eq!(
        std::fs::read(&config).unwrap(),
        before,
        "the configuration was touched"
    );

    let run = dir.join("run.mcap");
    let (ok, _, err) = boomsim(&[
        "simulate",
        "--config",
        cfg,
        "--set",
        "solver.duration=0.05",
        "--out",
        run.to_str().unwrap(),
    ]);
    assert!(ok, "{err}");
    let recorded = std::fs::read(&run).unwrap();
    let csv_over_out = [
        "simulate",
        "--out",
        run.to_str().unwrap(),
        "--csv",
        run.to_str().unwrap(),
    ];
    let (ok, _, err) = boomsim(&csv_over_out);
    assert!(
        !ok && err.contains("--csv") && err.contains("same file as --out"),
        "{err}"
    );
    let (ok, _, err) = boomsim(&[
        "replay",
        run.to_str().unwrap(),
        "--out",
        run.to_str().unwrap(),
    ]);
    assert!(!ok && err.contains("same file as FILE"), "{err}");
    assert_eq!(
        std::fs::read(&run).unwrap(),
        recorded,
        "the recording was touched"
    );

    for flag in [["--record-every", "2"], ["--record-interval", "0.1"]] {
        let (ok, _, err) = boomsim(&["simulate", flag[0], flag[1]]);
        assert!(!ok, "{flag:?} without --out was accepted");
        assert!(err.contains(flag[0]) && err.contains("--out"), "{err}");
    }
}

/// Issue 12: long offline runs showed no progress. On a terminal (a real
/// pty, made by util-linux `script`) the bar is drawn on stderr; piped,
/// stderr gets no bar and no control characters.
#[test]
fn a_long_run_shows_progress_on_a_terminal_only() {
    let bin = env!("CARGO_BIN_EXE_boomsim");
    let command = format!("{bin} simulate --set solver.duration=3");
    let tty = Command::new("script")
        .args(["-qec", &command, "/dev/null"])
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .expect("run util-linux script (a pty for the child)");
    assert!(tty.status.success(), "{tty:?}");
    let text = String::from_utf8_lossy(&tty.stdout);
    assert!(
        text.contains("/3000 steps,") && text.contains("ETA"),
        "{text}"
    );
    let (ok, out, err) = boomsim(&["simulate", "--set", "solver.duration=3"]);
    assert!(ok, "{err}");
    assert!(out.contains("3000 steps"), "{out}");
    assert!(
        !err.contains("steps,") && !err.contains('\u{1b}'),
        "{err:?}"
    );
}

/// Issue 12: `replay --set solver.duration=..` did nothing (a replay runs
/// to the recording's last state) and was accepted; reports on a closed
/// stdout panicked (`println!`).
#[test]
fn a_duration_for_a_replay_is_refused_and_a_closed_stdout_is_no_panic() {
    let fixture = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/data/paper-ex1-nu100.mcap"
    );
    let (ok, _, err) = boomsim(&["replay", fixture, "--set", "solver.duration=0.01"]);
    assert!(!ok, "accepted");
    assert!(
        err.contains("--set solver.duration=0.01: a replay of a recording runs to its last"),
        "{err}"
    );
    for args in [vec!["info", fixture], vec!["replay", "--check", fixture]] {
        let mut child = Command::new(env!("CARGO_BIN_EXE_boomsim"))
            .args(&args)
            .stdout(std::process::Stdio::piped())
            .stderr(std::process::Stdio::piped())
            .spawn()
            .unwrap();
        drop(child.stdout.take());
        let out = child.wait_with_output().unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(!err.contains("panicked"), "{args:?}: {err}");
        assert!(out.status.success(), "{args:?}: {} {err}", out.status);
    }
}
