//! boomsim: a deploying flexible boom (Downer & Park's "inverse spaghetti
//! problem") simulated with a space-time finite-element discretization of
//! Hamilton's law, with MCAP recording and a ROS 2 node.
//!
//! The crate has four rooms:
//! * [`core`]: the solver (nalgebra, serde only): beam model, moving grid,
//!   integrator, static solve. It knows nothing of ROS, files or clap.
//! * [`config`]: TOML configuration files and `--set KEY=VALUE` overrides.
//! * [`wire`]: ROS 2 message structs mirroring `msg/` and the standard
//!   interfaces, their CDR encoding and `ros2msg` schemas.
//! * [`record`]: MCAP recording in rosbag2 form and reading back.
//! * the ROS 2 node, behind the `ros2` cargo feature (later issues).

pub mod config;
pub mod core;
pub mod record;
pub mod wire;
