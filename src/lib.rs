//! boomsim: a deploying flexible boom (Downer & Park's "inverse spaghetti
//! problem") simulated with a space-time finite-element discretization of
//! Hamilton's law, with MCAP recording and a ROS 2 node.
//!
//! The crate has these rooms, from the bottom up; each imports only rooms
//! above it in this list (its tests may use more):
//! * [`core`]: the solver (nalgebra, serde, thiserror; faer behind the
//!   `faer-lu` feature): beam model, moving grid, integrator, static
//!   solve, planar and spatial. It knows nothing of ROS, files or clap.
//! * [`config`]: TOML configuration files and `--set KEY=VALUE` overrides,
//!   into the core's parameter types.
//! * [`wire`]: ROS 2 message structs mirroring `msg/` and the standard
//!   interfaces, the topic table, the core's snapshots turned into
//!   messages, their CDR encoding and `ros2msg` schemas.
//! * [`record`]: MCAP recording in rosbag2 form (mcap) and reading back.
//! * [`run`]: a run of the simulation, offline or the node's, without
//!   DDS: the one step loop of every run (`step_loop`: the node and the
//!   offline runs plug into it as its hooks) with the replay contract, the
//!   state-recording rule and the failure policy, the command
//!   schedule, the inbox (the typed commands of every source and their one
//!   hand-over to the core at a step boundary, a cancelled goal's brake,
//!   and the requests to the run: reset, pause, parameter sets, length
//!   goals and cancels), the node's wall-clock clockwork (`driver`: the
//!   watchdog, the verdicts, stepping), the outputs of every run
//!   (`outputs`: the recording with its flush and failure policies, the
//!   live sink, the one encoding of a tick, written once for both kinds),
//!   the crash-safe recorder, the pacer, the
//!   stop flag, the comparison of a re-run with its recording, and the play
//!   list that `boomsim publish` sends; `simulate`, `replay` and `sweep`
//!   are front ends of it.
//! * [`live`]: the live view, a Foxglove WebSocket server on the same
//!   messages (and a source of commands from the GUI), for offline runs
//!   and the node alike.
//! * [`sweep`]: a parameter sweep over runs: the grid of ranges, shards
//!   of it for a scheduler's array tasks, the cases run in parallel, the
//!   summary CSV and the merge of shard summaries.
//! * [`settings`]: the settings of a ROS run, without DDS: `--ros-args`
//!   and ROS name resolution, parameter files, the node's one parameter
//!   table, and the node's flags, parameters and environment resolved
//!   into its settings; read by the node and by `boomsim publish`.
//! * [`node`], behind the `ros2` cargo feature (ros2-client): the ROS 2
//!   node over the run: its hooks into the run's one step loop (every
//!   input polled into the run's inbox in every wait, one match of the
//!   requests, each step through the run's driver), DDS endpoints, parameter services, `~/reset`,
//!   `~/set_paused` and the `~/deploy_to` action (its endpoints and the
//!   goals' bookkeeping; goals and cancels reach the core through the
//!   inbox).
//! * [`publish`], behind the `ros2` cargo feature: `boomsim publish`, a
//!   second DDS application (a player of recordings, no simulation) that
//!   plays a recording's commands into a running node, paced by its
//!   `/clock`; it shares the node's settings, endpoint helpers and QoS.
//!
//! The command line (clap) is the binary's (`src/cli/`), thinly over these;
//! [`error_text`] is how each of them turns an error into a user's text.

// The module docs carry the derivations and the map of the rooms for the
// maintainers, and they link into the rooms' private items on purpose (the
// element, the grid, the discrete gradient): `cargo doc --document-private-items`
// renders those targets. Every other rustdoc warning is an error in CI
// (`.ci/run`); unit brackets in doc comments are written `\[m\]`.
#![allow(rustdoc::private_intra_doc_links)]

pub mod config;
pub mod core;
pub mod live;
#[cfg(feature = "ros2")]
pub mod node;
#[cfg(feature = "ros2")]
pub mod publish;
pub mod record;
pub mod run;
pub mod settings;
pub mod sweep;
pub mod wire;

/// An error and its causes (`source()` chain), each said once: an error
/// that writes its source into its own message (mcap's, ours with
/// `{source}`) is not followed by that source again. The one way errors
/// are turned into text for a user (the binary's exit message, the node's
/// log lines), so that the cause that matters (`No space left on device`)
/// is never cut off and never said twice.
pub fn error_text(e: &(dyn std::error::Error + 'static)) -> String {
    let mut text = String::new();
    let mut cause = Some(e);
    while let Some(c) = cause {
        let part = c.to_string();
        if !text.contains(&part) {
            if !text.is_empty() {
                text.push_str(": ");
            }
            text.push_str(&part);
        }
        cause = c.source();
    }
    text
}

#[cfg(test)]
mod tests {
    /// Issue 12: "I/O error from writing, or reading a compression stream"
    /// was printed twice for a recording on a full disk, and the node's
    /// line left out the cause.
    #[test]
    fn each_cause_is_said_once_and_none_is_left_out() {
        #[derive(Debug, thiserror::Error)]
        #[error("writing recording `x.mcap`: {0}")]
        struct Embeds(#[source] std::io::Error);
        #[derive(Debug, thiserror::Error)]
        #[error("writing recording `x.mcap`")]
        struct Hides(#[source] std::io::Error);
        let full = || std::io::Error::other("No space left on device");
        let want = "writing recording `x.mcap`: No space left on device";
        assert_eq!(super::error_text(&Embeds(full())), want);
        assert_eq!(super::error_text(&Hides(full())), want);
        let e = anyhow::Error::new(Embeds(full())).context("--out");
        assert_eq!(super::error_text(e.as_ref()), format!("--out: {want}"));
    }
}
