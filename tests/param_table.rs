//! The README's parameter table is the node's parameter table.
//!
//! Invariant: the markdown table under the README's **Parameters** (the
//! lines from the header `| parameter | type | ...` to the first line
//! that is not a table row) equals, line for line, what
//! `boomsim::settings::param_table::markdown_table` renders from
//! `PARAMETERS`, the one table the settings, the parameter services,
//! `describe_parameters` and the live view read. A parameter added,
//! renamed, retyped, given another range, or made run-time in the code
//! and not in the README (or the other way round) fails here, naming the
//! first differing line and printing the table to paste.
//!
//! Every row's described range holds at every entry point: the range the
//! README's table gives (and, for a run-time parameter, the
//! `FloatingPointRange` of `describe_parameters`) is read as text and
//! probed at its edges, one ulp inside and outside, through `-p`, a
//! parameter file, the flag, `--set` (for a row that mirrors the
//! configuration) and a run-time set. The oracle is the table's own
//! contract, what it tells a user, applied to each way a value gets in.
//!
//! And the node's live view lists what DDS declares, a run-time set
//! included: after `set_parameters` of `publish_rate` over DDS, a
//! Foxglove client (`tungstenite`, the protocol's JSON `getParameters`)
//! reads the new value. Exact equality: the value set is the value read.
#![cfg(feature = "ros2")]

use std::io::BufRead;
use std::net::TcpStream;
use std::time::{Duration, Instant};

use boomsim::node::params;
use boomsim::settings::param_table::{markdown_table, Given, Kind, Parameter, PARAMETERS};
use boomsim::settings::{self, NodeRequest, NodeSettings};
use ros2_client::ParameterValue;

mod common;
use common::dds::*;

#[test]
fn readme_parameter_table_is_the_node_s_table() {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    let readme = std::fs::read_to_string(root.join("README.md")).unwrap();
    let expected = markdown_table();
    let header = expected.lines().next().unwrap();
    let start = readme
        .find(&format!("\n{header}\n"))
        .expect("the README's parameter table (its header line)")
        + 1;
    let listed: Vec<&str> = readme[start..]
        .lines()
        .take_while(|l| l.starts_with('|'))
        .collect();
    let wanted: Vec<&str> = expected.lines().collect();
    for (i, (got, want)) in listed.iter().zip(&wanted).enumerate() {
        assert_eq!(
            got, want,
            "README parameter table, line {i}; the table is:\n{expected}"
        );
    }
    assert_eq!(
        listed.len(),
        wanted.len(),
        "README parameter table: {} lines, the code's has {}; the table is:\n{expected}",
        listed.len(),
        wanted.len()
    );
    // Two lines of header, one a parameter.
    assert_eq!(wanted.len(), PARAMETERS.len() + 2);
}

/// The numbers a row's `accepts` column says it takes, as a user reads it.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Described {
    /// `[from, to]`, or `0 or [from, to]` (`zero`).
    Interval { zero: bool, from: f64, to: f64 },
    /// `>= from` (`strict`: `> from`).
    Above { from: f64, strict: bool },
    /// `finite`.
    Finite,
}

/// The README's `accepts` of `row` read back (`None`: not a number's).
fn described(row: &Parameter) -> Option<Described> {
    let table = markdown_table();
    let line = table
        .lines()
        .find(|l| l.starts_with(&format!("| `{}` |", row.name)))?;
    let accepts = line.split(" | ").nth(3)?.trim();
    let number = |s: &str| s.trim().parse::<f64>().unwrap();
    let interval = |s: &str| {
        let (from, to) = s.strip_prefix('[')?.strip_suffix(']')?.split_once(',')?;
        Some((number(from), number(to)))
    };
    if let Some((from, to)) = interval(accepts) {
        return Some(Described::Interval {
            zero: false,
            from,
            to,
        });
    }
    if let Some((from, to)) = accepts.strip_prefix("0 or ").and_then(interval) {
        return Some(Described::Interval {
            zero: true,
            from,
            to,
        });
    }
    if let Some(from) = accepts.strip_prefix(">= ") {
        return Some(Described::Above {
            from: number(from),
            strict: false,
        });
    }
    if let Some(from) = accepts.strip_prefix("> ") {
        return Some(Described::Above {
            from: number(from),
            strict: true,
        });
    }
    (accepts == "finite").then_some(Described::Finite)
}

impl Described {
    /// The probes at its edges: (value, whether it is inside).
    fn edges(self) -> Vec<(f64, bool)> {
        match self {
            Described::Interval { zero, from, to } => {
                let mut edges = vec![
                    (from, true),
                    (to, true),
                    // Below `from`: outside, or in the gap above 0.
                    (from.next_down(), false),
                    (to.next_up(), false),
                ];
                if zero {
                    edges.extend([(0.0, true), ((-0.0f64).next_down(), false)]);
                }
                edges
            }
            Described::Above { from, strict } => vec![
                (from, !strict),
                (from.next_up(), true),
                (from.next_down(), false),
                (f64::MAX, true),
                (f64::INFINITY, false),
            ],
            Described::Finite => vec![
                (f64::MAX, true),
                (-f64::MAX, true),
                (f64::INFINITY, false),
                (f64::NAN, false),
            ],
        }
    }
}

/// `v` as a YAML scalar (`-p`, a parameter file, `--set`).
fn yaml(v: f64) -> String {
    match v {
        f64::INFINITY => ".inf".into(),
        f64::NEG_INFINITY => "-.inf".into(),
        v if v.is_nan() => ".nan".into(),
        v => format!("{v:?}"),
    }
}

/// `v` as a TOML value (`--set`).
fn toml(v: f64) -> String {
    match v {
        f64::INFINITY => "inf".into(),
        v if v.is_nan() => "nan".into(),
        v => format!("{v:?}"),
    }
}

/// Whether each way a value of `row` gets in takes `v`: (entry point,
/// taken).
fn entry_points(row: &Parameter, v: f64, dir: &std::path::Path) -> Vec<(String, bool)> {
    let resolve = |req: NodeRequest| NodeSettings::resolve(&req, &|_| None).is_ok();
    let ros = |args: &[String]| NodeRequest {
        ros_args: ["--ros-args".to_owned()]
            .into_iter()
            .chain(args.iter().cloned())
            .collect(),
        ..NodeRequest::default()
    };
    let mut taken = Vec::new();
    match row.given {
        Given::RosArg { flag } => {
            let p = ros(&["-p".into(), format!("{}:={}", row.name, yaml(v))]);
            taken.push(("-p".to_owned(), resolve(p)));
            let file = dir.join(format!("{}.yaml", row.name));
            let text = format!("/**:\n  ros__parameters:\n    {}: {}\n", row.name, yaml(v));
            std::fs::write(&file, text).unwrap();
            let f = ros(&["--params-file".into(), file.display().to_string()]);
            taken.push(("--params-file".to_owned(), resolve(f)));
            let mut req = NodeRequest::default();
            let field = match flag {
                Some("--publish-rate") => Some(&mut req.publish_rate),
                Some("--real-time-factor") => Some(&mut req.real_time_factor),
                Some("--watchdog-timeout") => Some(&mut req.watchdog_timeout),
                Some("--stop-time") => Some(&mut req.stop_time),
                _ => None,
            };
            if let Some(field) = field {
                *field = Some(v);
                taken.push((flag.unwrap().to_owned(), resolve(req)));
            }
        }
        Given::ConfigKey(key) => {
            let set = [format!("{key}={}", toml(v))];
            let loaded =
                boomsim::config::from_toml_str(boomsim::config::DEFAULT_TOML, "default", &set);
            let ok =
                loaded.is_ok_and(|l| settings::check_configuration(&l.params, &l.source).is_ok());
            taken.push((format!("--set {}", set[0]), ok));
        }
        Given::ConfigFile => {}
    }
    if row.is_run_time() {
        let set = params::check_set(row.name, &ParameterValue::Double(v), None);
        taken.push(("a run-time set".to_owned(), set.is_ok()));
    }
    taken
}

/// Issue 20: `deployment.max_speed` was accepted at any value above 0 at
/// start (`--set`) while `describe_parameters` stated, and a run-time set
/// kept to, [0.001, 10]; and `deployment.max_acceleration` was described
/// as [0.001, 100] while the paper's configurations ship 10^4. Each row's
/// described range is now what every entry point takes, to the ulp.
#[test]
fn every_row_takes_its_described_range_at_every_entry_point() {
    let dir = std::env::temp_dir().join(format!("boomsim-described-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let mut probed = 0;
    for row in &PARAMETERS {
        let Some(described) = described(row) else {
            // Only a mirror of the configuration may be a double without
            // a range of the node's (it takes what the configuration does).
            assert!(
                row.kind() != Kind::Double || matches!(row.given, Given::ConfigKey(_)),
                "{}: a double with no range",
                row.name
            );
            continue;
        };
        if row.is_run_time() {
            // describe's FloatingPointRange is the README's range (with 0
            // in it for a `0 or [from, to]`, the gap said in words).
            let d = params::descriptor(row.name, Some(&ParameterValue::Double(1.0)));
            let r = &d.floating_point_range[0];
            let stated = match described {
                Described::Interval { zero, from, to } => (if zero { 0.0 } else { from }, to),
                Described::Above { from, .. } => (from, f64::MAX),
                Described::Finite => (-f64::MAX, f64::MAX),
            };
            assert_eq!((r.from_value, r.to_value), stated, "{}", row.name);
            assert!(!d.read_only, "{}", row.name);
        }
        for (v, inside) in described.edges() {
            for (entry, taken) in entry_points(row, v, &dir) {
                assert_eq!(
                    taken, inside,
                    "{} = {v:?} through {entry}: described as {described:?}",
                    row.name
                );
                probed += 1;
            }
        }
    }
    // Every numeric row was probed through at least one entry point.
    assert!(probed > 100, "{probed}");
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Issue 20: `--set deployment.max_speed=20` (or 1e-9, a goal at the
/// default speed then creeping for ever) started the node although
/// `ros2 param set` refused the same value; refused now at start, naming
/// the key, how it is given and what the node accepts.
#[test]
fn deployment_max_speed_beyond_its_described_range_is_refused_at_start() {
    for v in ["20.0", "1e-9"] {
        let set = [format!("deployment.max_speed={v}")];
        let loaded =
            boomsim::config::from_toml_str(boomsim::config::DEFAULT_TOML, "default", &set).unwrap();
        let e = settings::check_configuration(&loaded.params, &loaded.source)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("deployment.max_speed")
                && e.contains("--set deployment.max_speed=VALUE")
                && e.contains("from 0.001 to 10.0 m/s"),
            "{e}"
        );
    }
}

/// Issue 20: the paper's configurations (`max_acceleration = 10000`) lay
/// outside the described [0.001, 100]: the node now accepts them and says
/// so.
#[test]
fn the_paper_examples_acceleration_is_within_its_described_range() {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    let loaded =
        boomsim::config::load(Some(&root.join("config/paper-ex1-nu20.toml")), &[]).unwrap();
    let a = loaded.params.deployment.max_acceleration;
    assert_eq!(a, 1e4);
    settings::check_configuration(&loaded.params, &loaded.source).unwrap();
    let d = params::descriptor(
        "deployment.max_acceleration",
        Some(&ParameterValue::Double(a)),
    );
    let r = &d.floating_point_range[0];
    assert!(r.from_value <= a && a <= r.to_value, "{r:?}");
    // A range with no upper end is said in words, not as [.., 1.8e308].
    assert!(
        d.additional_constraints.contains("at least 0.001 m/s^2")
            && !d.additional_constraints.contains("e308"),
        "{}",
        d.additional_constraints
    );
    let slow = ParameterValue::Double(1e-4);
    let e = params::check_set("deployment.max_acceleration", &slow, None).unwrap_err();
    assert!(e.contains("at least 0.001") && !e.contains("e308"), "{e}");
}

/// The value of `name` a Foxglove client gets from the live view.
fn live_value(ws: &mut tungstenite::WebSocket<TcpStream>, name: &str) -> serde_json::Value {
    ws.send(tungstenite::Message::text(
        serde_json::json!({"op": "getParameters", "parameterNames": [name], "id": "get"})
            .to_string(),
    ))
    .unwrap();
    loop {
        let tungstenite::Message::Text(text) = ws.read().unwrap() else {
            continue;
        };
        let v: serde_json::Value = serde_json::from_str(&text).unwrap();
        if v["op"] == "parameterValues" && v["id"] == "get" {
            let p = v["parameters"].as_array().unwrap();
            return p
                .iter()
                .find(|p| p["name"] == name)
                .map_or(serde_json::Value::Null, |p| p["value"].clone());
        }
    }
}

/// The live view listed the start value of a parameter after a run-time
/// set over DDS had changed it (its list was fixed when it started).
#[test]
fn the_live_view_shows_a_run_time_set_made_over_dds() {
    if !in_private_netns("the_live_view_shows_a_run_time_set_made_over_dds") {
        return;
    }
    let mut peer = Peer::new();
    let mut node = NodeProcess::start_with_stderr(
        &["--live", "127.0.0.1:0", "--watchdog-timeout", "0"],
        std::process::Stdio::piped(),
    );
    // The banner names the port; the rest of stderr is drained so that
    // the node never blocks on it.
    let (port_tx, port_rx) = std::sync::mpsc::channel();
    let stderr = node.take_stderr().unwrap();
    std::thread::spawn(move || {
        for line in std::io::BufReader::new(stderr)
            .lines()
            .map_while(Result::ok)
        {
            if let Some(rest) = line.split("live view on ws://").nth(1) {
                let addr = rest
                    .split_whitespace()
                    .next()
                    .unwrap_or_default()
                    .to_owned();
                let _ = port_tx.send(addr);
            }
        }
    });
    let addr = port_rx
        .recv_timeout(Duration::from_secs(30))
        .expect("the live banner");
    let stream = TcpStream::connect(&addr).unwrap();
    use tungstenite::client::IntoClientRequest;
    let mut request = format!("ws://{addr}").into_client_request().unwrap();
    request
        .headers_mut()
        .insert("sec-websocket-protocol", "foxglove.sdk.v1".parse().unwrap());
    let (mut ws, _) = tungstenite::client(request, stream).unwrap();
    assert_eq!(live_value(&mut ws, "publish_rate"), serde_json::json!(50.0));
    // The table's rows, not only the configuration's keys.
    assert_eq!(
        live_value(&mut ws, "watchdog_timeout"),
        serde_json::json!(0.0)
    );

    let client = peer.set_parameters_client("/boom");
    let reply = set_double(&client, "publish_rate", 10.0);
    assert!(reply.results[0].successful, "{reply:?}");
    // Applied at the loop's next housekeeping, well within a second.
    let deadline = Instant::now() + Duration::from_secs(10);
    loop {
        let value = live_value(&mut ws, "publish_rate");
        if value == serde_json::json!(10.0) {
            break;
        }
        assert!(
            Instant::now() < deadline,
            "the live view still says {value}"
        );
        std::thread::sleep(Duration::from_millis(100));
    }
    drop(ws);
    let status = node.terminate();
    assert!(status.success(), "node exited with {status} after SIGTERM");
}
