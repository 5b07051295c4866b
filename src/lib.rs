//! boomsim: a deploying flexible boom (Downer & Park's "inverse spaghetti
//! problem") simulated with a space-time finite-element discretization of
//! Hamilton's law, with MCAP recording and a ROS 2 node.
//!
//! The crate has these rooms:
//! * [`core`]: the solver (nalgebra, serde only): beam model, moving grid,
//!   integrator, static solve. It knows nothing of ROS, files or clap.
//! * [`config`]: TOML configuration files and `--set KEY=VALUE` overrides.
//! * [`wire`]: ROS 2 message structs mirroring `msg/` and the standard
//!   interfaces, their CDR encoding and `ros2msg` schemas.
//! * [`record`]: MCAP recording in rosbag2 form and reading back.
//! * [`run`]: an offline run (simulation, command schedule, recorder, the
//!   one loop and the replay contract) and the comparison of a re-run with
//!   its recording; `simulate`, `replay` and `sweep` are front ends of it.
//! * [`node`]: the ROS 2 node, behind the `ros2` cargo feature: a transport
//!   shell over the core.
//! * [`live`]: the live view, a Foxglove WebSocket server on the same
//!   messages (and a source of commands from the GUI), for offline runs
//!   and the node alike.
//!
//! The command line (clap) is the binary's (`src/cli/`), thinly over these.

pub mod config;
pub mod core;
pub mod live;
#[cfg(feature = "ros2")]
pub mod node;
pub mod record;
pub mod run;
pub mod wire;
