//! `boomsim publish` (alias `replay --publish`), behind the `ros2` cargo
//! feature: a second DDS application beside the simulator node, a player
//! of recordings. It runs no simulation: it reads a recording's play list
//! ([`crate::run::playlist`]: speed commands, hub rates, `~/deploy_to`
//! goals and cancels) and sends each item into a running `boomsim node`
//! when the node's own `/clock` reaches the item's recorded time.
//!
//! * [`player`]: its DDS side, a ROS node `boomsim_publish` with writers
//!   on the node's command topics, a `~/deploy_to` action client and
//!   readers of the node's `/clock` and `boom/tip_pose`;
//! * [`playback`]: its loop, when each item goes out, read off the node's
//!   clock.
//!
//! What it shares with the node, so that the two meet on the same names
//! and QoS: the `--ros-args` parsing and name resolution
//! ([`crate::settings::args`], the node's default name and the DDS
//! domain in [`crate::settings`]), the endpoint helpers and their errors
//! ([`crate::node::dds`], the service QoS of [`crate::node::services`]),
//! the action's message types ([`crate::node::deploy_to`]) and the topic
//! table ([`crate::wire::topics`]). It shares no state with a node in the
//! same process: the two only ever talk over DDS.

pub mod playback;
pub mod player;
