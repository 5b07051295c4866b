//! A recording made before `BoomState` gained its 3-D fields stays
//! readable: `info`, `plot`, `replay --check`, `replay --out` and the
//! library's decoding read it, and give its states the planar model's 3-D
//! values.
//!
//! The fixture `tests/data/release-free-flight-before-3d.mcap` is the
//! golden run `release-free-flight` (see `tests/data/regenerate.sh`) as
//! the build before the 3-D fields recorded it, kept byte for byte: its
//! `BoomState` schema ends at `clamped_commands`. Oracles: the same run
//! recorded by this build (`replay --out`, a re-simulation with the
//! configuration stored in the file), whose states must equal the old
//! file's decoded states field for field, bit for bit (the planar run is
//! golden; the 3-D fields are what the planar model writes: z = 0, the
//! rotation about z by theta, zeros), and whose messages on every topic
//! that did not change (`/boom/tip_pose`, `/boom/shape`, `/tf`, `/clock`,
//! `/joint_states`, `/tf_static`, `/boom/deploy_speed`) are the old
//! file's bytes: the 3-D poses of a planar boom are the planar poses.

use std::path::{Path, PathBuf};

use boomsim::record::reader::layout_difference;
use boomsim::record::{topic_names, Recording};
use boomsim::wire::schema::ros2msg_schema;
use boomsim::wire::{decode, encode, BoomState};

mod common;

use common::{boomsim, root, stderr, stdout};

const STATE_TYPE: &str = "boomsim_msgs/msg/BoomState";

fn legacy() -> PathBuf {
    root().join("tests/data/release-free-flight-before-3d.mcap")
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

fn states(path: &Path) -> Vec<(u64, BoomState)> {
    Recording::open_topics(path, &[topic_names::STATE])
        .unwrap()
        .decode::<BoomState>(topic_names::STATE)
        .unwrap()
}

/// The fixture is what it claims: its stored BoomState schema lacks the
/// 3-D fields, and its messages are shorter than this build's.
#[test]
fn the_fixture_holds_the_layout_before_the_3d_fields() {
    let rec = Recording::open_topics(&legacy(), &[topic_names::STATE]).unwrap();
    let ch = rec.channel(topic_names::STATE).unwrap();
    let schema = String::from_utf8(ch.schema_data.clone()).unwrap();
    let root_type = &schema[..schema.find("=====").unwrap_or(schema.len())];
    assert!(root_type.contains("uint64 clamped_commands"));
    for field in ["float64[] qw", "float64 numerical_dissipation"] {
        assert!(!root_type.contains(field), "{field}");
    }
}

#[test]
fn an_older_recording_decodes_to_the_states_this_build_records() {
    let out = common::tmp_in("wire_older_recordings", "again.mcap");
    let o = boomsim(&["replay", s(&legacy()), "--out", s(&out)]);
    assert!(o.status.success(), "{}", stderr(&o));
    let (old, new) = (states(&legacy()), states(&out));
    assert_eq!(old.len(), 81);
    assert_eq!(old.len(), new.len());
    for ((t_old, a), (t_new, b)) in old.iter().zip(&new) {
        assert_eq!(t_old, t_new);
        assert_eq!(a, b, "step {}", a.step);
        // The planar closed form, written here.
        for (i, theta) in a.theta.iter().enumerate() {
            let half = 0.5 * theta;
            assert_eq!(
                (a.qw[i], a.qx[i], a.qy[i], a.qz[i], a.z[i]),
                (half.cos(), 0.0, 0.0, half.sin(), 0.0)
            );
        }
        assert_eq!(a.torsional_moment.len(), a.axial_force.len());
    }
    assert!(old.iter().any(|(_, s)| s.qz.iter().any(|q| *q != 0.0)));
    // Every topic whose message did not change has the old file's bytes.
    let (a, b) = (
        Recording::open(&legacy()).unwrap(),
        Recording::open(&out).unwrap(),
    );
    let bytes = |r: &Recording, topic: &str| -> Vec<(u64, Vec<u8>)> {
        let id = r.channel(topic).unwrap().id;
        r.messages
            .iter()
            .filter(|m| m.channel_id == id)
            .map(|m| (m.log_time, m.data.clone()))
            .collect()
    };
    for topic in [
        topic_names::TIP_POSE,
        topic_names::SHAPE,
        topic_names::TF,
        topic_names::CLOCK,
        topic_names::JOINT_STATES,
        topic_names::TF_STATIC,
        topic_names::DEPLOY_SPEED,
    ] {
        let (old, new) = (bytes(&a, topic), bytes(&b, topic));
        assert!(!old.is_empty(), "{topic}");
        assert!(old == new, "{topic}: the bytes changed");
    }
    std::fs::remove_file(&out).ok();
}

#[test]
fn info_plot_and_replay_check_read_an_older_recording() {
    let o = boomsim(&["info", s(&legacy())]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stdout(&o).contains("/boom/state"), "{}", stdout(&o));
    let o = boomsim(&["replay", "--check", s(&legacy())]);
    assert!(o.status.success(), "{}\n{}", stdout(&o), stderr(&o));
    assert!(
        stdout(&o).contains("bit-identical to the re-simulation")
            && stdout(&o).contains("all 81 recorded states"),
        "{}",
        stdout(&o)
    );
    for kind in ["orbit", "snapshots", "tip", "hub"] {
        let svg = common::tmp_in("wire_older_recordings", &format!("{kind}.svg"));
        let o = boomsim(&["plot", s(&legacy()), "--kind", kind, "--out", s(&svg)]);
        // A plot of the hub of a fixed base may be refused by name; it
        // must never be refused for the file's layout.
        assert!(
            !stderr(&o).contains("field layout"),
            "{kind}: {}",
            stderr(&o)
        );
        assert!(!stderr(&o).contains("panicked"), "{kind}: {}", stderr(&o));
        if kind != "hub" {
            assert!(o.status.success(), "{kind}: {}", stderr(&o));
            assert!(std::fs::metadata(&svg).unwrap().len() > 0);
        }
    }
}

/// Only the layout before the 3-D fields is read short; any other
/// shortened layout (here: without the last field alone) is refused
/// naming what it lacks, and a message of the old layout cut short, or of
/// the new one cut inside its 3-D fields, fails to decode.
#[test]
fn another_short_layout_or_a_cut_message_is_refused() {
    let ours = ros2msg_schema(STATE_TYPE).unwrap();
    let without_last = ours.replacen("float64 numerical_dissipation\n", "", 1);
    assert_ne!(without_last, ours);
    let d = layout_difference(STATE_TYPE, without_last.as_bytes()).expect("refused");
    assert!(d.contains("not in the file: numerical_dissipation"), "{d}");

    // The old layout's bytes: the fixture's last state as it was stored.
    let rec = Recording::open_topics(&legacy(), &[topic_names::STATE]).unwrap();
    let id = rec.channel(topic_names::STATE).unwrap().id;
    let stored = rec
        .messages
        .iter()
        .rev()
        .find(|m| m.channel_id == id)
        .unwrap()
        .data
        .clone();
    let old = decode::<BoomState>(&stored).unwrap();
    let full = encode(&old).unwrap();
    assert!(full.len() > stored.len());
    // The old fields are the same bytes, in front of the appended ones.
    assert_eq!(&full[..stored.len()], &stored[..]);
    assert_eq!(decode::<BoomState>(&full).unwrap(), old);
    let appended = full.len() - stored.len();
    let cut = |bytes: &[u8], by: usize| bytes[..bytes.len() - by].to_vec();
    for by in [1, 8] {
        assert!(
            decode::<BoomState>(&cut(&stored, by)).is_err(),
            "old, cut by {by}"
        );
    }
    for by in [1, 8, appended / 2, appended - 4] {
        let e = decode::<BoomState>(&cut(&full, by))
            .unwrap_err()
            .to_string();
        assert!(e.contains("boomsim_msgs/msg/BoomState"), "cut by {by}: {e}");
    }
}
