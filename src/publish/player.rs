//! The DDS side of `boomsim publish`: a ROS node `boomsim_publish` that
//! plays a recording's command streams into a running `boomsim node`
//! ([`super::playback`] paces them).
//!
//! It speaks to the node on the node's own names, resolved as the node
//! resolves them from the same `--ros-args` (`-r __ns:=/sat1`,
//! `-r __node:=boom2`, topic remaps; [`PlayerNames::of_node`]):
//!
//! * speed commands on `boom/deploy_speed` and hub rates on
//!   `boom/base_rate` (`std_msgs/msg/Float64`, the QoS of the topic table,
//!   so that they match the node's readers);
//! * goals as `~/deploy_to` goals, and cancels as its cancel requests,
//!   through an action client in the rmw_cyclonedds request layout, which the node acts on as soon as a
//!   request arrives (a request in the rmw_fastrtps layout is held
//!   [`crate::node::services::SHADOW_WINDOW`], [`crate::node::deploy_to`]), so that a
//!   goal is paced as tightly as a command;
//! * the node's `/clock` for the pacing, and its `boom/tip_pose` to learn,
//!   before anything is sent, whether its base turns: a turning base gives
//!   positions in `boom_hub`, a fixed one in `boom_base`
//!   ([`crate::wire::convert::position_frame`]).
//!
//! Whether the node is there is read off DDS: a reader on each command
//! topic matched by the player's writer (not only discovered: a command
//! sent before the match is lost, [`crate::node::matches`]), the action's
//! goal request reader matched and its reply writer discovered.
//!
//! No spinner is run, as for the node (see "No spinner" in
//! [`crate::node::dds`]): ros2-client's `Spinner` would put a best-effort
//! `builtin_interfaces/msg/Time` reader on `/clock` beside the player's
//! `rosgraph_msgs/msg/Clock` one, two types on one topic (issue 20). What
//! the player used it for, the readers matched on its command topics
//! (`Publisher::get_subscription_count`, kept by the spinner), is read
//! from the participant's status events instead
//! ([`crate::node::matches::WriterMatches`]).

use ros2_client::action::{ActionClient, ActionClientQosPolicies, GoalId};
use ros2_client::{
    ActionTypeName, Context, Node, NodeName, NodeOptions, Publisher, RmwRequestId, ServiceMapping,
    Subscription,
};

use crate::node::dds::{leave_domain, open_context, publisher, subscription, topic_name, DdsError};
use crate::node::deploy_to::{DeployToFeedback, DeployToGoal, DeployToResult};
use crate::node::matches::WriterMatches;
use crate::node::services::service_qos;
use crate::settings::args::{resolve_name, RosArgs};
use crate::settings::DEFAULT_NODE_NAME;
use crate::wire::{self, Topic};

/// The names the player uses: the node's, after its namespace and remaps.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct PlayerNames {
    /// The node's fully qualified name (for messages), e.g. `/sat1/boom`.
    pub node: String,
    pub speed: String,
    pub hub_rate: String,
    /// The action, e.g. `/sat1/boom/deploy_to`.
    pub action: String,
    pub clock: String,
    pub tip_pose: String,
}

impl PlayerNames {
    /// The names of the node started with the ROS arguments `ros` (only
    /// its namespace, node name and remaps matter here).
    pub fn of_node(ros: &RosArgs) -> PlayerNames {
        let ns = ros.namespace.clone().unwrap_or_else(|| "/".into());
        let node = ros
            .node_name
            .clone()
            .unwrap_or_else(|| DEFAULT_NODE_NAME.into());
        let topic = |t: Topic| ros.resolve_topic(t.spec().node_name, &ns, &node);
        PlayerNames {
            node: resolve_name("~", &ns, &node),
            speed: topic(Topic::DeploySpeed),
            hub_rate: topic(Topic::BaseRate),
            // The node opens its action under its own name, not remapped.
            action: resolve_name("~/deploy_to", &ns, &node),
            clock: topic(Topic::Clock),
            tip_pose: topic(Topic::TipPose),
        }
    }
}

/// Which endpoints a play list needs beside the speed publisher and the
/// clock.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Needs {
    pub hub_rates: bool,
    pub goals: bool,
}

type GoalClient = ActionClient<DeployToGoal, DeployToResult, DeployToFeedback>;

/// The player's DDS endpoints (module docs).
pub struct NodePlayer {
    node: Option<Node>,
    context: Option<Context>,
    speeds: Publisher<wire::Float64>,
    hub_rates: Option<Publisher<wire::Float64>>,
    goals: Option<GoalClient>,
    clock: Subscription<wire::Clock>,
    tip_pose: Option<Subscription<wire::PoseStamped>>,
    names: PlayerNames,
    /// The remote readers the player's writers have matched.
    matches: WriterMatches,
}

/// A goal's answer from the node.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct GoalAnswer {
    pub request: RmwRequestId,
    pub accepted: bool,
}

impl NodePlayer {
    pub fn open(
        domain_id: u16,
        localhost_only: bool,
        names: &PlayerNames,
        needs: Needs,
    ) -> Result<NodePlayer, DdsError> {
        let context = open_context(domain_id, localhost_only)?;
        let matches = WriterMatches::new(&context);
        let node_name = NodeName::new("/", "boomsim_publish").map_err(|e| DdsError::Name {
            name: "/boomsim_publish".into(),
            reason: e.to_string(),
        })?;
        let fq_name = node_name.fully_qualified_name();
        // No spinner (module docs).
        let mut node = context
            .new_node(node_name, NodeOptions::new().enable_rosout(true))
            .map_err(|e| DdsError::Node {
                name: fq_name.clone(),
                reason: e.to_string(),
            })?;
        let speeds =
            publisher::<wire::Float64>(&mut node, &context, &names.speed, Topic::DeploySpeed)?;
        let hub_rates = needs
            .hub_rates
            .then(|| publisher(&mut node, &context, &names.hub_rate, Topic::BaseRate))
            .transpose()?;
        let tip_pose = needs
            .hub_rates
            .then(|| subscription(&mut node, &names.tip_pose, Topic::TipPose))
            .transpose()?;
        let goals = needs
            .goals
            .then(|| goal_client(&mut node, &names.action))
            .transpose()?;
        let clock = subscription::<wire::Clock>(&mut node, &names.clock, Topic::Clock)?;
        Ok(NodePlayer {
            node: Some(node),
            context: Some(context),
            speeds,
            hub_rates,
            goals,
            clock,
            tip_pose,
            names: names.clone(),
            matches,
        })
    }

    pub fn names(&self) -> &PlayerNames {
        &self.names
    }

    /// The readers (the node's) the speed writer has matched: those the
    /// next command goes to.
    pub fn speed_subscribers(&self) -> usize {
        match self.node {
            Some(_) => self.matches.remote_readers(self.speeds.guid()),
            None => 0,
        }
    }

    /// The readers the hub rate writer has matched (0 if it is not
    /// needed).
    pub fn hub_rate_subscribers(&self) -> usize {
        match (self.node.as_ref(), self.hub_rates.as_ref()) {
            (Some(_), Some(w)) => self.matches.remote_readers(w.guid()),
            _ => 0,
        }
    }

    /// Whether an action server is there for the goals: a reader of the
    /// goal requests matched by the player's request writer and a writer of
    /// the replies discovered.
    pub fn action_server_seen(&self) -> bool {
        let Some(context) = self.context.as_ref() else {
            return false;
        };
        self.matches
            .action_server_matched(&context.domain_participant(), &self.names.action)
    }

    /// The frame of the node's latest tip pose received, if any.
    pub fn latest_position_frame(&self) -> Option<String> {
        let s = self.tip_pose.as_ref()?;
        let mut frame = None;
        while let Ok(Some((pose, _))) = s.take() {
            frame = Some(pose.header.frame_id);
        }
        frame
    }

    /// Simulated times \[s\] of the `/clock` samples received since the last
    /// call, oldest first.
    pub fn drain_clock(&self, out: &mut Vec<f64>) {
        while let Ok(Some((c, _))) = self.clock.take() {
            out.push(c.clock.to_seconds());
        }
    }

    /// Publishes a speed command \[m/s\].
    pub fn speed(&self, speed: f64) -> Result<(), DdsError> {
        let publish = self.speeds.publish(wire::float64_command(speed));
        publish.map_err(|e| failed(&self.names.speed, e))
    }

    /// Publishes a hub rate command \[rad/s\].
    pub fn hub_rate(&self, rate: f64) -> Result<(), DdsError> {
        let topic = &self.names.hub_rate;
        let p = self
            .hub_rates
            .as_ref()
            .ok_or_else(|| failed(topic, "the player was opened without hub rate commands"))?;
        p.publish(wire::float64_command(rate))
            .map_err(|e| failed(topic, e))
    }

    fn goal_client(&self) -> Result<&GoalClient, DdsError> {
        let action = &self.names.action;
        self.goals
            .as_ref()
            .ok_or_else(|| failed(action, "the player was opened without goals"))
    }

    fn action_error(&self, e: impl std::fmt::Debug) -> DdsError {
        failed(&self.names.action, format!("{e:?}"))
    }

    /// Sends a goal; its answer comes through [`NodePlayer::goal_answers`].
    /// Returns the request and the goal's id.
    pub fn goal(&self, goal: &wire::LengthGoal) -> Result<(RmwRequestId, GoalId), DdsError> {
        self.goal_client()?
            .send_goal(DeployToGoal {
                target_length: goal.target_length,
                max_speed: goal.max_speed,
            })
            .map_err(|e| self.action_error(e))
    }

    /// Sends a cancel request for the goal `id` (for every goal if
    /// `None`); the node brakes at its next boundary.
    pub fn cancel(&self, id: Option<GoalId>) -> Result<(), DdsError> {
        let c = self.goal_client()?;
        match id {
            Some(id) => c.cancel_goal(id),
            None => c.cancel_all_goals(),
        }
        .map(|_| ())
        .map_err(|e| self.action_error(e))
    }

    /// The goal answers received since the last call.
    pub fn goal_answers(&self, out: &mut Vec<GoalAnswer>) {
        let Some(c) = self.goals.as_ref() else {
            return;
        };
        while let Ok(Some((request, response))) = c.goal_client().receive_response() {
            out.push(GoalAnswer {
                request,
                accepted: response.accepted,
            });
        }
    }

    /// Leaves the domain (node, then participant).
    pub fn shutdown(mut self) {
        self.goals = None;
        leave_domain(&mut self.node, &mut None, &mut self.context);
    }
}

/// A publication on `topic` that failed, and why.
fn failed(topic: &str, reason: impl std::fmt::Display) -> DdsError {
    DdsError::Publish {
        topic: topic.to_owned(),
        reason: reason.to_string(),
    }
}

/// The `~/deploy_to` client (module docs: the rmw_cyclonedds layout), with
/// the QoS of the node's action server.
fn goal_client(node: &mut Node, action: &str) -> Result<GoalClient, DdsError> {
    let qos = ActionClientQosPolicies {
        goal_service: service_qos(),
        result_service: service_qos(),
        cancel_service: service_qos(),
        feedback_subscription: service_qos(),
        status_subscription: service_qos()
            .durability(ros2_client::qos::Durability::TransientLocal)
            .history(ros2_client::qos::History::KeepLast { depth: 1 }),
    };
    node.create_action_client(
        ServiceMapping::Cyclone,
        &topic_name(action)?,
        &ActionTypeName::new("boomsim_msgs", "DeployTo"),
        qos,
    )
    .map_err(crate::node::dds::endpoint(
        "deploy_to action client",
        action,
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The names under `--ros-args`, as the node resolves its own
    /// (`NodeSettings::resolve`, the oracle: the node's settings from the
    /// same arguments).
    #[test]
    fn the_names_are_the_nodes_under_the_same_ros_arguments() {
        for args in [
            &[][..],
            &["--ros-args", "-r", "__ns:=/sat1"][..],
            &[
                "--ros-args",
                "-r",
                "__ns:=/fleet/sat2",
                "-r",
                "__node:=boom2",
                "-r",
                "boom/base_rate:=/hub/rate",
                "-r",
                "/clock:=/sim/clock",
            ][..],
        ] {
            let ros_args: Vec<String> = args.iter().map(|s| s.to_string()).collect();
            let ros = RosArgs::parse(&ros_args).unwrap();
            let names = PlayerNames::of_node(&ros);
            let node = crate::settings::NodeSettings::resolve(
                &crate::settings::NodeRequest {
                    ros_args,
                    ..Default::default()
                },
                &|_| None,
            )
            .unwrap();
            let t = &node.topics;
            assert_eq!(
                (
                    names.speed.as_str(),
                    names.hub_rate.as_str(),
                    names.clock.as_str(),
                    names.tip_pose.as_str()
                ),
                (
                    &t[Topic::DeploySpeed],
                    &t[Topic::BaseRate],
                    &t[Topic::Clock],
                    &t[Topic::TipPose]
                )
            );
            let fq = format!(
                "{}/{}",
                node.namespace.trim_end_matches('/'),
                node.node_name
            );
            assert_eq!(names.node, fq);
            assert_eq!(names.action, format!("{fq}/deploy_to"));
        }
        let ros = RosArgs::parse(&["--ros-args", "-r", "__ns:=/sat1"]).unwrap();
        let names = PlayerNames::of_node(&ros);
        assert_eq!(names.speed, "/sat1/boom/deploy_speed");
        assert_eq!(names.action, "/sat1/boom/deploy_to");
        assert_eq!(names.clock, "/clock");
    }
}
