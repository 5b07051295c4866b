//! The ROS graph options that `node` and `publish` (and `replay
//! --publish`) share: whether DDS leaves loopback, and the `--ros-args`
//! that follow the other options.

/// `--network` and the trailing `--ros-args ..`, flattened into the
/// arguments of `node` and of `publish`.
#[derive(Debug, Clone, Default, PartialEq, clap::Args)]
pub struct RosGraphArgs {
    /// Let DDS discover peers on the network, not only on loopback (as
    /// ROS_LOCALHOST_ONLY=0 or ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET do;
    /// ROS_DOMAIN_ID, ROS_LOCALHOST_ONLY and ROS_AUTOMATIC_DISCOVERY_RANGE
    /// are honoured).
    #[arg(long)]
    pub network: bool,
    /// `--ros-args -r __ns:=/sat1 [-r __node:=NAME] [-r FROM:=TO]..
    /// [-p NAME:=VALUE]..` (after the other options): the node's
    /// namespace, name and remaps, and for `node` its parameters; `publish`
    /// takes those given to the node it plays into.
    #[arg(
        value_name = "ROS_ARGS",
        trailing_var_arg = true,
        allow_hyphen_values = true,
        num_args = 0..
    )]
    pub ros_args: Vec<String>,
}
