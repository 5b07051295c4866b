//! The `~/deploy_to` action (`boomsim_msgs/action/DeployTo`, defined in
//! `msg/action/DeployTo.action`): drive the boom to a length and stop there.
//!
//! # The rules
//! * **A goal** (`target_length` \[m\], `max_speed` [m/s], 0 for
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
//! The rules are kept by `GoalDesk`, the goals' bookkeeping (the goal
//! book, status, feedback, results), between the action's endpoints
//! ([`DeployToServer`], through `ActionIo`) and the run. It has no path of
//! its own to the core: a goal and a cancel become requests in the run's
//! inbox ([`RunRequest::LengthGoal`], [`RunRequest::CancelGoal`]), taken
//! wherever the run takes its inputs (its step boundaries, a held or
//! paused clock) and acted on by the node's one match of requests, which
//! hands the goal to the core (and records it) or asks the inbox for the
//! cancel's brake, then tells the desk how it went.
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
use crate::core::LengthGoal;
use crate::run::driver::Driver;
use crate::run::{RunRequest, Solver};
use crate::settings::args::LogLevel;
use crate::wire;

/// Terminal goals kept for status and result requests.
pub const KEPT_GOALS: usize = 32;

/// `DeployTo` goal (`target_length` \[m\], `max_speed` [m/s], 0 for
/// `deployment.max_speed`): the fields, in order, of the recorded
/// `boomsim_msgs/msg/LengthGoal`, so one struct serves both.
pub type DeployToGoal = wire::LengthGoal;

/// `DeployTo` result.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct DeployToResult {
    /// \[m\]
    pub final_length: f64,
    pub reached: bool,
    /// Why not reached ("" if reached).
    pub reason: String,
}

/// `DeployTo` feedback.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DeployToFeedback {
    /// \[m\]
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

// ---------------------------------------------------------------------------
// The goal desk: the rules above, between the action's endpoints and the
// run (whose one match of requests hands goals to the core).

/// What the goal desk needs of the node's DDS side: the action's
/// endpoints and `/rosout` (implemented by [`super::dds::RosIo`]).
pub(super) trait ActionIo {
    /// The action's endpoints, if the node serves the action.
    fn server(&mut self) -> Option<&mut DeployToServer>;
    /// A line on `/rosout`.
    fn log(&self, level: LogLevel, msg: &str);
}

/// Across one step boundary: the core had a length goal before its
/// commands, and they ended an executing goal.
#[derive(Debug, Clone, Copy)]
pub(super) struct BoundaryWatch {
    had_goal: bool,
    taken_over: bool,
}

/// Who asked the run for a goal or a cancel (`~/deploy_to`) and where the
/// answer goes: what the run's inbox carries beside the request.
#[derive(Debug, Clone)]
pub(super) enum GoalAsker {
    /// A goal with this id.
    Goal(GoalId, ActionReplyTo),
    /// A cancel naming these goals (by id, by time, or all).
    Cancel(GoalInfo, ActionReplyTo),
}

/// A goal response's stamp: the simulated time now.
fn stamp_now<S: Solver>(driver: &Driver<S>) -> RosTime {
    RosTime::from_nanos(wire::sim_time_nanos(driver.time()) as i64)
}

/// The node's `~/deploy_to` goals (the rules of the module docs): the goal
/// book, the result requests waiting for their goal, the goal running as
/// it was sent, and the goal a cancel is braking until its brake is handed
/// over (then recorded beside it).
#[derive(Default)]
pub(super) struct GoalDesk {
    book: GoalBook,
    pending_results: Vec<(GoalId, ActionReplyTo)>,
    /// Result requests taken by [`GoalDesk::due`], not yet looked up.
    result_requests: Vec<(GoalId, ActionReplyTo)>,
    running: Option<wire::LengthGoal>,
    cancelled: Option<wire::LengthGoal>,
}

impl GoalDesk {
    /// The goal executing or canceling, if any.
    pub(super) fn active(&self) -> Option<(GoalId, GoalStatusEnum)> {
        self.book.active()
    }

    /// The action's requests that are due, in arrival order: goals and
    /// cancels returned as requests to the run with who asked, for the
    /// run's inbox (the node's one match hands a goal to the core, or
    /// brakes for a cancel, then comes back here: [`GoalDesk::accepted`],
    /// [`GoalDesk::rejected`], [`GoalDesk::cancel`]); result requests kept
    /// for [`GoalDesk::answer_result_requests`].
    pub(super) fn due(
        &mut self,
        io: &mut impl ActionIo,
        now: Instant,
    ) -> Vec<(RunRequest, GoalAsker)> {
        let due = match io.server() {
            Some(server) => {
                server.poll(now);
                server.due(now)
            }
            None => return Vec::new(),
        };
        let mut requests = Vec::new();
        for (request, to) in due {
            match request {
                ActionRequest::Goal(id, goal) => {
                    requests.push((RunRequest::LengthGoal(goal), GoalAsker::Goal(id, to)))
                }
                ActionRequest::Cancel(info) => {
                    requests.push((RunRequest::CancelGoal, GoalAsker::Cancel(info, to)))
                }
                ActionRequest::Result(id) => self.result_requests.push((id, to)),
            }
        }
        requests
    }

    /// The result requests of the last [`GoalDesk::due`], once the run has
    /// acted on the goals and cancels that came with them (a goal's result
    /// asked right after the goal finds it): answered now if their goal has
    /// ended (UNKNOWN if no such goal is kept), else when it ends.
    pub(super) fn answer_result_requests(&mut self, io: &mut impl ActionIo) {
        for (id, to) in std::mem::take(&mut self.result_requests) {
            let (status, result) = match self.book.result(&id) {
                ResultLookup::Done(status, result) => (status, result),
                ResultLookup::Pending => {
                    self.pending_results.push((id, to));
                    continue;
                }
                ResultLookup::Unknown => (GoalStatusEnum::Unknown, Default::default()),
            };
            if let Some(s) = io.server() {
                s.answer_result(to, status, result);
            }
        }
    }

    /// Whether a goal of this id is known (a new goal with it is refused).
    pub(super) fn knows(&self, id: &GoalId) -> bool {
        self.book.knows(id)
    }

    /// A cancel request: the goals it names CANCELING until the boom is at
    /// rest, answered; returns whether it cancelled one (then the run
    /// brakes: [`crate::run::Inbox::brake`]).
    pub(super) fn cancel<S: Solver>(
        &mut self,
        io: &mut impl ActionIo,
        driver: &Driver<S>,
        info: &GoalInfo,
        to: ActionReplyTo,
    ) -> bool {
        let (code, canceling) = self.book.cancel(info);
        let braking = !canceling.is_empty();
        if braking {
            self.cancelled = self.running;
            for g in &canceling {
                io.log(
                    LogLevel::Info,
                    &format!(
                        "deploy_to goal {}: cancel requested at t = {:.6} s; braking to a stop \
                         at deployment.max_acceleration",
                        id_text(&g.goal_id),
                        driver.time()
                    ),
                );
            }
            self.publish_status(io);
        }
        if let Some(s) = io.server() {
            s.answer_cancel(to, code, canceling);
        }
        braking
    }

    /// A goal the core refused (or whose id is in use), with the reason:
    /// rejected, the reason on `/rosout`.
    pub(super) fn rejected<S: Solver>(
        &mut self,
        io: &mut impl ActionIo,
        driver: &Driver<S>,
        (id, goal): (GoalId, &wire::LengthGoal),
        reason: &str,
        to: ActionReplyTo,
    ) {
        if let Some(s) = io.server() {
            s.answer_goal(to, false, stamp_now(driver));
        }
        let msg = format!(
            "deploy_to goal {} to {} m rejected: {reason}",
            id_text(&id),
            goal.target_length
        );
        io.log(LogLevel::Warn, &msg);
    }

    /// A goal the core took (`taken`; the boom was at `from` [m]): the
    /// running goal ends (preempted, or cancelled if a cancel was under
    /// way), the new one executes, accepted and said.
    pub(super) fn accepted<S: Solver>(
        &mut self,
        io: &mut impl ActionIo,
        driver: &Driver<S>,
        (id, goal): (GoalId, &wire::LengthGoal),
        (taken, from): (LengthGoal, f64),
        to: ActionReplyTo,
    ) {
        let t = driver.time();
        let stamp = stamp_now(driver);
        match self.book.active() {
            Some((_, GoalStatusEnum::Canceling)) => self.end(
                io,
                driver,
                GoalStatusEnum::Canceled,
                false,
                "cancelled".to_owned(),
            ),
            Some(_) => self.end(
                io,
                driver,
                GoalStatusEnum::Aborted,
                false,
                format!("preempted by goal {}", id_text(&id)),
            ),
            None => {}
        }
        self.book.accept(id, stamp);
        if let Some(s) = io.server() {
            s.answer_goal(to, true, stamp);
        }
        // (A brake asked for the goal this one preempts is void.)
        self.running = Some(*goal);
        self.cancelled = None;
        io.log(
            LogLevel::Info,
            &format!(
                "deploy_to goal {}: from {from} m to {} m at up to {} m/s, t = {t:.6} s",
                id_text(&id),
                taken.target,
                taken.speed
            ),
        );
        self.publish_status(io);
    }

    /// Ends the running goal with the length now, answers the result
    /// requests waiting for it, says so on `/rosout`.
    pub(super) fn end<S: Solver>(
        &mut self,
        io: &mut impl ActionIo,
        driver: &Driver<S>,
        status: GoalStatusEnum,
        reached: bool,
        reason: String,
    ) {
        let length = driver.sim().deployed_length();
        let result = result(length, reached, reason.clone());
        let Some(id) = self.book.end(status, result.clone()) else {
            return;
        };
        let outcome = match status {
            GoalStatusEnum::Succeeded => "reached".to_owned(),
            GoalStatusEnum::Canceled => "canceled".to_owned(),
            _ => format!("aborted: {reason}"),
        };
        io.log(
            LogLevel::Info,
            &format!(
                "deploy_to goal {}: {outcome}, at {length} m, t = {:.6} s",
                id_text(&id),
                driver.time()
            ),
        );
        let waiting: Vec<_> = self
            .pending_results
            .iter()
            .filter(|(g, _)| *g == id)
            .map(|(_, to)| *to)
            .collect();
        self.pending_results.retain(|(g, _)| *g != id);
        if let Some(s) = io.server() {
            for to in waiting {
                s.answer_result(to, status, result.clone());
            }
        }
        self.publish_status(io);
    }

    /// Ends the running goal, if any, aborted for `reason` (a reset, a
    /// speed command taking over, a solver failure, the node's end).
    pub(super) fn abort<S: Solver>(
        &mut self,
        io: &mut impl ActionIo,
        driver: &Driver<S>,
        reason: String,
    ) {
        self.end(io, driver, GoalStatusEnum::Aborted, false, reason);
    }

    /// The goals' status array (transient local: late clients get it).
    fn publish_status(&self, io: &mut impl ActionIo) {
        let statuses = self.book.status_array();
        if let Some(s) = io.server() {
            s.status(statuses);
        }
    }

    /// Before a boundary's commands are handed over: what the goals watch
    /// across it ([`GoalDesk::commands_handed_over`]).
    pub(super) fn boundary_begins<S: Solver>(&self, driver: &Driver<S>) -> BoundaryWatch {
        BoundaryWatch {
            had_goal: driver.sim().has_length_goal(),
            taken_over: false,
        }
    }

    /// After the commands of a boundary were handed over: whether they
    /// ended an executing goal (an accepted speed command takes over;
    /// ended after the step, [`GoalDesk::step_taken`]), and, if they end
    /// with a cancel's brake, the cancel to record after it (through the
    /// run's recording, by the caller), naming the goal, for `boomsim
    /// publish` to play as a cancel (the core had only the 0 m/s command).
    pub(super) fn commands_handed_over<S: Solver>(
        &mut self,
        mut watch: BoundaryWatch,
        driver: &Driver<S>,
    ) -> (BoundaryWatch, Option<wire::GoalCancel>) {
        watch.taken_over = watch.had_goal
            && !driver.sim().has_length_goal()
            && matches!(self.book.active(), Some((_, GoalStatusEnum::Executing)));
        let mut cancel = None;
        if driver.stop_handed_over() {
            cancel = self.cancelled.take().map(|goal| wire::GoalCancel {
                target_length: goal.target_length,
                max_speed: goal.max_speed,
            });
        }
        (watch, cancel)
    }

    /// After the step: a goal a speed command on `speed_topic` took over
    /// ends aborted, then the running goal is followed.
    pub(super) fn step_taken<S: Solver>(
        &mut self,
        io: &mut impl ActionIo,
        driver: &Driver<S>,
        watch: BoundaryWatch,
        speed_topic: &str,
    ) {
        if watch.taken_over {
            let reason = format!("a speed command on {speed_topic} took over");
            self.abort(io, driver, reason);
        }
        self.follow(io, driver);
    }

    /// After a step: the running goal reached, stopped (cancelled) or
    /// ended by a solver failure.
    fn follow<S: Solver>(&mut self, io: &mut impl ActionIo, driver: &Driver<S>) {
        let Some((_, status)) = self.book.active() else {
            return;
        };
        if let Some(f) = driver.failure() {
            let reason = format!("solver failure: {f}");
            self.abort(io, driver, reason);
            return;
        }
        let sim = driver.sim();
        match status {
            GoalStatusEnum::Executing if !sim.has_length_goal() => {
                self.end(io, driver, GoalStatusEnum::Succeeded, true, String::new());
            }
            GoalStatusEnum::Canceling if !sim.has_length_goal() && sim.applied_speed() == 0.0 => {
                let reason = "cancelled".to_owned();
                self.end(io, driver, GoalStatusEnum::Canceled, false, reason);
            }
            _ => {}
        }
    }

    /// The running goal's feedback from a published tick's messages.
    pub(super) fn feedback(
        &self,
        io: &mut impl ActionIo,
        out: &wire::StepMessages,
        snap: &crate::core::Snapshot,
    ) {
        if let Some((id, _)) = self.book.active() {
            if let Some(s) = io.server() {
                s.feedback(id, feedback_of(out, snap));
            }
        }
    }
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
