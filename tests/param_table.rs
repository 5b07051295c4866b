//! The README's parameter table is the node's parameter table.
//!
//! Invariant: the markdown table under the README's **Parameters** (the
//! lines from the header `| parameter | type | ...` to the first line
//! that is not a table row) equals, line for line, what
//! `boomsim::node::param_table::markdown_table` renders from
//! `PARAMETERS`, the one table the settings, the parameter services,
//! `describe_parameters` and the live view read. A parameter added,
//! renamed, retyped, given another range, or made run-time in the code
//! and not in the README (or the other way round) fails here, naming the
//! first differing line and printing the table to paste.
//!
//! And the node's live view lists what DDS declares, a run-time set
//! included: after `set_parameters` of `publish_rate` over DDS, a
//! Foxglove client (`tungstenite`, the protocol's JSON `getParameters`)
//! reads the new value. Exact equality: the value set is the value read.
#![cfg(feature = "ros2")]

use std::io::BufRead;
use std::net::TcpStream;
use std::time::{Duration, Instant};

use boomsim::node::param_table::{markdown_table, PARAMETERS};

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
