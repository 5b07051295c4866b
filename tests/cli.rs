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

// The commands in the spatial model (issue 21, "Outputs"): a STEM boom
// soft out of the plane under gravity with a component along -z, so that
// its tip path leaves the x-y plane by several centimetres. Every check
// holds what a command prints or draws against the recording's own
// states, read through `boomsim::record` (not through the command's
// printing or plotting code): /boom/state's per-node z, while `plot`
// draws /boom/tip_pose.

/// The spatial run of these tests: `config/spatial-stem-boom.toml`, 8
/// elements, 0.9 m out, released into a gravity of (0, -2, -9.80665) m/s^2
/// with the lateral bending stiffness cut to 0.5 N m^2 (the tip swings
/// down along -z), 0.4 s at h = 2 ms.
const SPATIAL_SETS: [&str; 6] = [
    "solver.elements=8",
    "deployment.initial_length=0.9",
    "solver.time_step=2e-3",
    "solver.duration=0.4",
    "environment.gravity=[0.0, -2.0, -9.80665]",
    "beam.lateral_bending_stiffness=0.5",
];

/// Full length of the spatial run (`deployment.max_length`) [m].
const SPATIAL_FULL_LENGTH: f64 = 1.0;

/// `boomsim simulate` of the spatial run into `name`.mcap; its stdout.
fn simulate_spatial(name: &str) -> (std::path::PathBuf, String) {
    let dir = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join("cli-spatial");
    std::fs::create_dir_all(&dir).unwrap();
    let out = dir.join(format!("{name}.mcap"));
    let mut args = vec!["simulate", "--config", "config/spatial-stem-boom.toml"];
    for set in &SPATIAL_SETS {
        args.extend(["--set", set]);
    }
    args.extend(["--out", out.to_str().unwrap()]);
    let (ok, stdout, err) = boomsim(&args);
    assert!(ok, "{err}");
    (out, stdout)
}

/// The tip's z [m] of every recorded state, in order.
fn recorded_tip_z(path: &std::path::Path) -> Vec<f64> {
    use boomsim::record::{topic_names, Recording};
    use boomsim::wire::BoomState;
    Recording::open(path)
        .unwrap()
        .decode::<BoomState>(topic_names::STATE)
        .unwrap()
        .into_iter()
        .map(|(_, s)| *s.z.last().expect("a node"))
        .collect()
}

/// The number after `key` in `text` (up to a space, comma or parenthesis).
fn number_after(text: &str, key: &str) -> f64 {
    let at = text
        .find(key)
        .unwrap_or_else(|| panic!("no `{key}` in {text}"))
        + key.len();
    let rest = &text[at..];
    let end = rest.find([' ', ',', ')']).unwrap_or(rest.len());
    rest[..end]
        .parse()
        .unwrap_or_else(|e| panic!("`{}` after `{key}`: {e}", &rest[..end]))
}

/// `simulate` in the spatial model prints the tip's z on its final line;
/// the oracle is the last state it recorded. The planar final line has no z.
#[test]
fn simulate_prints_the_tip_z_in_the_spatial_model() {
    let (file, out) = simulate_spatial("simulate");
    let last = out.lines().last().unwrap();
    let z = *recorded_tip_z(&file).last().unwrap();
    assert!(z < -0.01, "the tip left the plane: {z}");
    // Printed with 5 decimals.
    assert!(
        (number_after(last, "z = ") - z).abs() <= 5e-6,
        "{last} vs {z}"
    );
    let (ok, planar, err) = boomsim(&["simulate", "--set", "solver.duration=0.05"]);
    assert!(ok, "{err}");
    let planar_last = planar.lines().last().unwrap();
    assert!(
        planar_last.contains("y = ") && !planar_last.contains("z = "),
        "{planar_last}"
    );
}

/// `info` of a spatial recording names the model and gives the tip's final
/// z and its largest |z| over the run, both against the recorded states;
/// a planar recording says planar and has no out-of-plane lines.
#[test]
fn info_names_the_spatial_model_and_gives_the_tip_z() {
    let (file, _) = simulate_spatial("info");
    let (ok, out, err) = boomsim(&["info", "--no-config", file.to_str().unwrap()]);
    assert!(ok, "{err}");
    assert!(out.contains("model:     spatial (solver.model"), "{out}");
    let zs = recorded_tip_z(&file);
    let peak = zs.iter().fold(0.0_f64, |m, z| m.max(z.abs()));
    let tip = out
        .lines()
        .find(|l| l.starts_with("tip:"))
        .expect("a tip line");
    // Printed with 6 decimals.
    assert!(
        (number_after(tip, "z = ") - zs.last().unwrap()).abs() <= 5e-7,
        "{tip}"
    );
    assert!(
        (number_after(tip, "of the run ") - peak).abs() <= 5e-7,
        "{tip}"
    );
    assert!(peak > 0.05, "{peak}");
    assert!(out.contains("reaction out of the plane:"), "{out}");

    let (ok, planar, err) = boomsim(&["info", "tests/data/paper-ex1-nu100.mcap"]);
    assert!(ok, "{err}");
    assert!(planar.contains("model:     planar"), "{planar}");
    assert!(
        !planar.contains("tip:") && !planar.contains("out of the plane"),
        "{planar}"
    );
}

/// The `<text ...>` elements of an SVG: (x, y, content).
fn svg_texts(svg: &str) -> Vec<(f64, f64, String)> {
    let attr = |tag: &str, name: &str| -> f64 {
        let key = format!(" {name}=\"");
        let at = tag.find(&key).unwrap() + key.len();
        tag[at..at + tag[at..].find('"').unwrap()].parse().unwrap()
    };
    svg.split("<text")
        .skip(1)
        .map(|part| {
            let (tag, rest) = part.split_once('>').unwrap();
            let content = rest.split("</text>").next().unwrap().trim().to_string();
            (attr(tag, "x"), attr(tag, "y"), content)
        })
        .collect()
}

/// The pixel points of the SVG's polylines stroked in `color` with more
/// than two points (the legend's sample line has two).
fn svg_curves(svg: &str, color: &str) -> Vec<Vec<(f64, f64)>> {
    svg.split("<polyline")
        .skip(1)
        .filter(|p| p.contains(&format!("stroke=\"{color}\"")))
        .map(|p| {
            let at = p.find("points=\"").unwrap() + 8;
            p[at..at + p[at..].find('"').unwrap()]
                .split_whitespace()
                .map(|xy| {
                    let (x, y) = xy.split_once(',').unwrap();
                    (x.parse().unwrap(), y.parse().unwrap())
                })
                .collect::<Vec<(f64, f64)>>()
        })
        .filter(|c| c.len() > 2)
        .collect()
}

/// `plot --kind orbit` of a spatial recording draws two panels, the x-y
/// view above the x-z view, and the x-z view's curve spans the recorded
/// tip z. The test reads the image as a reader of the figure would: the
/// axis titles, and the vertical axis of the lower panel calibrated from
/// its own tick labels (a least-squares line through (pixel, value));
/// the drawn curve's lowest and highest pixel, so converted, must be the
/// recording's smallest and largest z_tip / L within a pixel and a half
/// (pixel coordinates are whole numbers). A planar recording keeps its one
/// view (its image is unchanged, checked by hand against the plot of the
/// build before this change).
#[test]
fn a_spatial_orbit_plot_has_an_x_y_and_an_x_z_view_spanning_the_recorded_tip_z() {
    let (file, _) = simulate_spatial("plot");
    let svg_path = file.with_extension("svg");
    // The default canvas (--height 750 px): two panels of 375 px.
    let height = 750.0;
    let (ok, _, err) = boomsim(&[
        "plot",
        file.to_str().unwrap(),
        "--out",
        svg_path.to_str().unwrap(),
    ]);
    assert!(ok, "{err}");
    let svg = std::fs::read_to_string(&svg_path).unwrap();
    let texts = svg_texts(&svg);
    let at = |content: &str| -> Vec<f64> {
        texts
            .iter()
            .filter(|t| t.2 == content)
            .map(|t| t.1)
            .collect()
    };
    let mid = height / 2.0;
    assert!(
        at("Tip orbit, x-y view").iter().all(|&y| y < mid),
        "{texts:?}"
    );
    assert!(
        at("Tip orbit, x-z view").iter().all(|&y| y > mid),
        "{texts:?}"
    );
    assert_eq!(at("y_tip / L [-]").len(), 1);
    assert!(at("y_tip / L [-]")[0] < mid && at("z_tip / L [-]")[0] > mid);
    assert_eq!(at("x_tip / L [-]").len(), 2, "one x axis per panel");

    // The lower panel's vertical ticks: right-aligned numbers left of the
    // plot area, below the middle.
    let ticks: Vec<(f64, f64)> = texts
        .iter()
        .filter(|t| t.0 < 100.0 && t.1 > mid)
        .filter_map(|t| t.2.parse::<f64>().ok().map(|v| (t.1, v)))
        .collect();
    assert!(ticks.len() >= 3, "{ticks:?}");
    let n = ticks.len() as f64;
    let (mp, mv) = (
        ticks.iter().map(|t| t.0).sum::<f64>() / n,
        ticks.iter().map(|t| t.1).sum::<f64>() / n,
    );
    let slope = ticks.iter().map(|t| (t.0 - mp) * (t.1 - mv)).sum::<f64>()
        / ticks.iter().map(|t| (t.0 - mp).powi(2)).sum::<f64>();
    let value_of = |pixel: f64| mv + slope * (pixel - mp);

    // The run's colour is the first of the palette; its lower curve.
    let curves = svg_curves(&svg, "#1F77B4");
    assert_eq!(curves.len(), 2, "one curve per view");
    let side = curves.iter().find(|c| c.iter().all(|p| p.1 > mid)).unwrap();
    let pixels = side.iter().map(|p| p.1);
    let (low_px, high_px) = pixels.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), y| {
        (a.min(y), b.max(y))
    });
    let zs: Vec<f64> = recorded_tip_z(&file)
        .iter()
        .map(|z| z / SPATIAL_FULL_LENGTH)
        .collect();
    let (z_min, z_max) = zs
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &z| {
            (a.min(z), b.max(z))
        });
    assert!(
        z_max - z_min > 0.05,
        "the tip path leaves the plane: {z_min}..{z_max}"
    );
    let pixel = slope.abs();
    // Pixels grow downwards: the highest z is at the smallest pixel.
    assert!(
        (value_of(low_px) - z_max).abs() <= 1.5 * pixel,
        "{} vs {z_max}",
        value_of(low_px)
    );
    assert!(
        (value_of(high_px) - z_min).abs() <= 1.5 * pixel,
        "{} vs {z_min}",
        value_of(high_px)
    );

    let planar_svg = svg_path.with_file_name("planar.svg");
    let (ok, _, err) = boomsim(&[
        "plot",
        "tests/data/paper-ex1-nu100.mcap",
        "--out",
        planar_svg.to_str().unwrap(),
    ]);
    assert!(ok, "{err}");
    let planar = svg_texts(&std::fs::read_to_string(&planar_svg).unwrap());
    assert!(planar.iter().any(|t| t.2 == "Tip orbit"));
    assert!(!planar
        .iter()
        .any(|t| t.2.contains("z_tip") || t.2.contains("view")));
}
