//! The `~/deploy_to` action (`boomsim_msgs/action/DeployTo`, defined in
//! `msg/action/DeployTo.action`): drive the boom to a length and stop there.
//!
//! # The rules
//! * **A goal** (`target_length` [m], `max_speed` [m/s], 0 for
//!   `deployment.max_speed`) becomes the core's length goal
//!   ([`crate::core::Simulation::set_length_goal`]) at the next step
//!   boundary. The drive heads for the target and brakes by its
//!   acceleration limit so as to arrive at rest on it, never past it. The
//!   goal is *rejected* (with the reason on `/rosout`; a ROS goal response
//!   has no field for it) when the core refuses it: a target outside
//!   `[deployment.min_length, deployment.max_length]` or not finite, a
//!   negative speed, a released root, a boom moving toward the target too
//!   fast to stop there; and after a solver failure.
//!   A goal whose id is already known is rejected too (as rclpy does).
//! * **Succeeded**: at rest on the target (`reached` true, `final_length`
//!   the target exactly).
//! * **Preempted**: a new goal accepted while one runs ends the old one
//!   *aborted* with the reason `preempted by goal ID`; the boom goes on
//!   toward the new target without stopping in between.
//! * **Cancelled**: a cancel request brakes the boom to a stop at
//!   `deployment.max_acceleration` (a command of 0 m/s, recorded as the
//!   watchdog's is, followed by a `boomsim_msgs/msg/GoalCancel` naming the
//!   goal on `length_goal_cancel`, which `boomsim publish` plays as a
//!   cancel); the goal is CANCELING until the boom is at rest, then
//!   *canceled* with the length where it stopped.
//! * **Taken over**: an accepted speed command (`deploy_speed`, DDS or the
//!   live view) during a goal ends the goal *aborted* (`a speed command
//!   took over`), and the command is followed. A refused command (NaN)
//!   changes nothing, as everywhere.
//! * **Aborted** too by `~/reset`, by a solver failure and by the node's
//!   end (a signal, `stop_time`), with the reason.
//! * The watchdog does not stop a boom under a goal (the goal is its
//!   command); it counts from the goal's end.
//!
//! Feedback (`length`, `speed`, `tip_pose` in `boom_base`) goes out with
//! each publication tick; the status array (transient local, depth 1) on
//! every change, holding the last [`KEPT_GOALS`] goals. A result request
//! for a running goal is answered when it ends; for an unknown goal at
//! once with status UNKNOWN.
//!
//! # Two layouts
//! As the node's other services ([`super::services`]), each of the three
//! action services is served in the rmw_fastrtps and the rmw_cyclonedds
//! request layouts, through two ros2-client action servers, with the same
//! shadow rule: a Cyclone request read by the enhanced server decodes (its
//! header taken as a goal id), so an enhanced-layout request is held
//! [`super::services::SHADOW_WINDOW`] and dropped if a Cyclone one came
//! within that window. Feedback and status go out through one of the two
//! servers only (the topics do not depend on the layout).
//!
//! ros2-client's `CancelGoalRequest` keeps its one field private; it is
//! read through its serde form ([`cancel_info`]).

use std::collections::VecDeque;
use std::time::Instant;

use ros2_client::action::{
    ActionServer, ActionServerQosPolicies, GetResultResponse, SendGoalResponse,
};
use ros2_client::action_msgs::{
    CancelGoalRequest, CancelGoalResponse, CancelGoalResponseEnum, GoalId, GoalInfo, GoalStatus,
    GoalStatusArray, GoalStatusEnum,
};
use ros2_client::builtin_interfaces::Time as RosTime;
use ros2_client::qos::{Durability, History};
use ros2_client::{ActionTypeName, Node, RmwRequestId};
use serde::{Deserialize, Serialize};

use super::endpoint::{endpoint, topic_name, DdsError};
use super::services::{mapping, service_qos, two, Layout, ShadowQueue, LAYOUTS};
use crate::wire;

/// Terminal goals kept for status and result requests.
pub const KEPT_GOALS: usize = 32;

/// `DeployTo` goal.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct DeployToGoal {
    /// [m]
    pub target_length: f64,
    /// [m/s]; 0: `deployment.max_speed`.
    pub max_speed: f64,
}

/// `DeployTo` result.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct DeployToResult {
    /// [m]
    pub final_length: f64,
    pub reached: bool,
    /// Why not reached ("" if reached).
    pub reason: String,
}

/// `DeployTo` feedback.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DeployToFeedback {
    /// [m]
    pub length: f64,
    /// Applied speed [m/s].
    pub speed: f64,
    /// In `boom_base`.
    pub tip_pose: wire::Pose,
}

impl ros2_client::Message for DeployToGoal {}
impl ros2_client::Message for DeployToResult {}
impl ros2_client::Message for DeployToFeedback {}

/// The all-zero goal id (a cancel request's "any goal").
fn is_zero(id: &GoalId) -> bool {
    *id == GoalId::ZERO
}

/// One goal the node knows.
#[derive(Debug, Clone)]
struct GoalRecord {
    info: GoalInfo,
    status: GoalStatusEnum,
    result: Option<DeployToResult>,
}

/// What a result request finds.
#[derive(Debug, Clone, PartialEq)]
pub enum ResultLookup {
    Done(GoalStatusEnum, DeployToResult),
    Pending,
    Unknown,
}

/// The goals of the action, apart from DDS: at most one running
/// (EXECUTING or CANCELING), the last [`KEPT_GOALS`] ended ones.
#[derive(Debug, Default)]
pub struct GoalBook {
    goals: VecDeque<GoalRecord>,
}

fn terminal(s: GoalStatusEnum) -> bool {
    matches!(
        s,
        GoalStatusEnum::Succeeded | GoalStatusEnum::Canceled | GoalStatusEnum::Aborted
    )
}

impl GoalBook {
    /// The running goal and its status.
    pub fn active(&self) -> Option<(GoalId, GoalStatusEnum)> {
        self.goals
            .iter()
            .find(|g| !terminal(g.status))
            .map(|g| (g.info.goal_id, g.status))
    }

    /// Whether a goal of this id is known (running or kept).
    pub fn knows(&self, id: &GoalId) -> bool {
        self.goals.iter().any(|g| g.info.goal_id == *id)
    }

    /// A newly accepted goal, executing (end the running one first).
    pub fn accept(&mut self, id: GoalId, stamp: RosTime) {
        self.goals.push_back(GoalRecord {
            info: GoalInfo { goal_id: id, stamp },
            status: GoalStatusEnum::Executing,
            result: None,
        });
        while self.goals.len() > KEPT_GOALS + 1 {
            match self.goals.iter().position(|g| terminal(g.status)) {
                Some(i) => {
                    self.goals.remove(i);
                }
                None => break,
            }
        }
    }

    /// Ends the running goal; returns its id.
    pub fn end(&mut self, status: GoalStatusEnum, result: DeployToResult) -> Option<GoalId> {
        let g = self.goals.iter_mut().find(|g| !terminal(g.status))?;
        g.status = status;
        g.result = Some(result);
        Some(g.info.goal_id)
    }

    /// The goals a cancel request names that can be cancelled, by the
    /// rules of `action_msgs/srv/CancelGoal`, and the return code; those
    /// goals are marked CANCELING.
    pub fn cancel(&mut self, req: &GoalInfo) -> (CancelGoalResponseEnum, Vec<GoalInfo>) {
        let stamp = req.stamp.to_nanos();
        let by_id = !is_zero(&req.goal_id);
        let mut canceling = Vec::new();
        let mut named_terminal = false;
        let mut named_known = false;
        for g in self.goals.iter_mut() {
            let named = by_id && g.info.goal_id == req.goal_id;
            named_known |= named;
            let by_time = stamp != 0 && g.info.stamp.to_nanos() <= stamp;
            let all = !by_id && stamp == 0;
            if !(named || by_time || all) {
                continue;
            }
            if terminal(g.status) {
                named_terminal |= named;
                continue;
            }
            g.status = GoalStatusEnum::Canceling;
            canceling.push(g.info.clone());
        }
        let code = if !canceling.is_empty() {
            CancelGoalResponseEnum::None
        } else if by_id && !named_known {
            CancelGoalResponseEnum::UnknownGoal
        } else if named_terminal {
            CancelGoalResponseEnum::GoalTerminated
        } else {
            CancelGoalResponseEnum::Rejected
        };
        (code, canceling)
    }

    pub fn result(&self, id: &GoalId) -> ResultLookup {
        match self.goals.iter().find(|g| g.info.goal_id == *id) {
            None => ResultLookup::Unknown,
            Some(GoalRecord {
                status,
                result: Some(r),
                ..
            }) => ResultLookup::Done(*status, r.clone()),
            Some(_) => ResultLookup::Pending,
        }
    }

    pub fn status_array(&self) -> GoalStatusArray {
        GoalStatusArray {
            status_list: self
                .goals
                .iter()
                .map(|g| GoalStatus {
                    goal_info: g.info.clone(),
                    status: g.status,
                })
                .collect(),
        }
    }
}

/// The goal info of a cancel request (ros2-client keeps the field
/// private; its serde form is the message's own).
pub fn cancel_info(req: &CancelGoalRequest) -> Option<GoalInfo> {
    #[derive(Deserialize)]
    struct View {
        goal_info: GoalInfo,
    }
    let v: View = serde_json::from_value(serde_json::to_value(req).ok()?).ok()?;
    Some(v.goal_info)
}

type Server = ActionServer<DeployToGoal, DeployToResult, DeployToFeedback>;

/// A request of one of the three services.
#[derive(Debug, Clone)]
pub enum ActionRequest {
    Goal(GoalId, DeployToGoal),
    Cancel(GoalInfo),
    Result(GoalId),
}

/// Where the reply goes.
#[derive(Debug, Clone, Copy)]
pub struct ActionReplyTo {
    id: RmwRequestId,
    layout: Layout,
}

/// The two action servers (enhanced, Cyclone) and the requests not yet
/// acted on.
pub struct DeployToServer {
    servers: [Server; 2],
    queue: ShadowQueue<(ActionRequest, RmwRequestId)>,
}

impl DeployToServer {
    /// `FQ_NAME/deploy_to` in both layouts.
    pub fn open(node: &mut Node, fq_name: &str) -> Result<DeployToServer, DdsError> {
        let name = format!("{fq_name}/deploy_to");
        let ros_name = topic_name(&name)?;
        let qos = || ActionServerQosPolicies {
            goal_service: service_qos(),
            result_service: service_qos(),
            cancel_service: service_qos(),
            feedback_publisher: service_qos(),
            // rcl_action's status default: reliable, transient local, 1.
            status_publisher: service_qos()
                .durability(Durability::TransientLocal)
                .history(History::KeepLast { depth: 1 }),
        };
        let mut servers = Vec::new();
        for layout in LAYOUTS {
            servers.push(
                node.create_action_server(
                    mapping(layout),
                    &ros_name,
                    &ActionTypeName::new("boomsim_msgs", "DeployTo"),
                    qos(),
                )
                .map_err(endpoint("deploy_to action", &name))?,
            );
        }
        Ok(DeployToServer {
            servers: two(servers),
            queue: ShadowQueue::new(),
        })
    }

    /// Takes the requests that arrived (acted on once due).
    pub fn poll(&mut self, now: Instant) {
        for (i, layout) in LAYOUTS.into_iter().enumerate() {
            let s = &self.servers[i];
            while let Ok(Some((id, req))) = s.receive_goal() {
                self.queue.take(
                    (ActionRequest::Goal(req.goal_id, req.goal), id),
                    layout,
                    now,
                );
            }
            while let Ok(Some((id, req))) = s.receive_cancel_request() {
                if let Some(info) = cancel_info(&req) {
                    self.queue
                        .take((ActionRequest::Cancel(info), id), layout, now);
                }
            }
            while let Ok(Some((id, req))) = s.receive_result_request() {
                self.queue
                    .take((ActionRequest::Result(req.goal_id), id), layout, now);
            }
        }
    }

    /// The requests to act on now, in arrival order.
    pub fn due(&mut self, now: Instant) -> Vec<(ActionRequest, ActionReplyTo)> {
        self.queue
            .due(now)
            .into_iter()
            .map(|((r, id), layout)| (r, ActionReplyTo { id, layout }))
            .collect()
    }

    fn server(&self, layout: Layout) -> &Server {
        &self.servers[usize::from(layout == Layout::Cyclone)]
    }

    pub fn answer_goal(&self, to: ActionReplyTo, accepted: bool, stamp: RosTime) {
        let _ = self
            .server(to.layout)
            .send_goal_response(to.id, SendGoalResponse { accepted, stamp });
    }

    pub fn answer_cancel(
        &self,
        to: ActionReplyTo,
        return_code: CancelGoalResponseEnum,
        goals_canceling: Vec<GoalInfo>,
    ) {
        let _ = self.server(to.layout).send_cancel_response(
            to.id,
            CancelGoalResponse {
                return_code,
                goals_canceling,
            },
        );
    }

    pub fn answer_result(&self, to: ActionReplyTo, status: GoalStatusEnum, result: DeployToResult) {
        let _ = self
            .server(to.layout)
            .send_result(to.id, GetResultResponse { status, result });
    }

    pub fn feedback(&self, id: GoalId, feedback: DeployToFeedback) {
        let _ = self.servers[1].send_feedback(id, feedback);
    }

    pub fn status(&self, statuses: GoalStatusArray) {
        let _ = self.servers[1].send_goal_statuses(statuses);
    }
}

/// Feedback from a published tick's messages.
pub fn feedback_of(out: &wire::StepMessages, snap: &crate::core::Snapshot) -> DeployToFeedback {
    DeployToFeedback {
        length: snap.deployed_length,
        speed: snap.applied_speed,
        tip_pose: out.tip_pose.pose,
    }
}

/// A goal result now.
pub fn result(final_length: f64, reached: bool, reason: impl Into<String>) -> DeployToResult {
    DeployToResult {
        final_length,
        reached,
        reason: reason.into(),
    }
}

/// The goal id as `ros2 action` prints it (hex).
pub fn id_text(id: &GoalId) -> String {
    format!("{id:?}")
}

#[cfg(test)]
mod tests {
    use super::*;

    fn id(n: u8) -> GoalId {
        // (Through serde: the id's bytes are its CDR form.)
        serde_json::from_value(serde_json::json!({ "uuid": vec![n; 16] })).unwrap()
    }

    fn info(goal: GoalId, sec: i32) -> GoalInfo {
        GoalInfo {
            goal_id: goal,
            stamp: RosTime::new(sec, 0),
        }
    }

    /// The cancel rules of `action_msgs/srv/CancelGoal`: by id, by time,
    /// all; unknown and terminal goals said so.
    #[test]
    fn cancel_requests_follow_the_action_msgs_rules() {
        let mut b = GoalBook::default();
        b.accept(id(1), RosTime::new(5, 0));
        b.end(GoalStatusEnum::Succeeded, result(1.0, true, ""));
        b.accept(id(2), RosTime::new(7, 0));
        assert_eq!(b.active().map(|a| a.0), Some(id(2)));
        assert_eq!(
            b.cancel(&info(id(9), 0)).0,
            CancelGoalResponseEnum::UnknownGoal
        );
        assert_eq!(
            b.cancel(&info(id(1), 0)).0,
            CancelGoalResponseEnum::GoalTerminated
        );
        // By time: goals accepted at or before 6 s: only the ended one.
        assert_eq!(
            b.cancel(&info(GoalId::ZERO, 6)).0,
            CancelGoalResponseEnum::Rejected
        );
        let (code, list) = b.cancel(&info(GoalId::ZERO, 0));
        assert_eq!(code, CancelGoalResponseEnum::None);
        assert_eq!(list.len(), 1);
        assert_eq!(list[0].goal_id, id(2));
        assert_eq!(b.active(), Some((id(2), GoalStatusEnum::Canceling)));
        assert_eq!(b.result(&id(2)), ResultLookup::Pending);
        b.end(GoalStatusEnum::Canceled, result(0.5, false, "cancelled"));
        assert!(b.active().is_none());
        assert_eq!(
            b.result(&id(2)),
            ResultLookup::Done(GoalStatusEnum::Canceled, result(0.5, false, "cancelled"))
        );
        assert_eq!(b.result(&id(3)), ResultLookup::Unknown);
    }

    /// Only the last KEPT_GOALS ended goals are kept.
    #[test]
    fn ended_goals_are_kept_up_to_the_limit() {
        let mut b = GoalBook::default();
        for n in 0..100u8 {
            b.accept(id(n), RosTime::new(i32::from(n), 0));
            b.end(GoalStatusEnum::Succeeded, result(1.0, true, ""));
        }
        assert!(b.status_array().status_list.len() <= KEPT_GOALS + 1);
        assert_eq!(b.result(&id(0)), ResultLookup::Unknown);
        assert!(matches!(b.result(&id(99)), ResultLookup::Done(..)));
    }

    /// The serde view of ros2-client's cancel request reads its goal info.
    #[test]
    fn a_cancel_request_is_read_through_its_serde_form() {
        let req: CancelGoalRequest = serde_json::from_value(
            serde_json::to_value(View {
                goal_info: info(id(4), 3),
            })
            .unwrap(),
        )
        .unwrap();
        let got = cancel_info(&req).unwrap();
        assert_eq!(got.goal_id, id(4));
        assert_eq!(got.stamp.to_nanos(), 3_000_000_000);

        #[derive(Serialize)]
        struct View {
            goal_info: GoalInfo,
        }
    }
}
