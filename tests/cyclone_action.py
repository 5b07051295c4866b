#!/usr/bin/env python3
"""The `~/deploy_to` action of the boomsim node, driven by a Cyclone DDS peer
as an rmw_cyclonedds action client drives it: the action's three services
(`_action/send_goal`, `_action/cancel_goal`, `_action/get_result`, with the
rmw_cyclonedds 16-byte request header) and its two topics (`_action/feedback`,
`_action/status`), with the exact ROS 2 DDS names and types.

Goals: reach a target (result SUCCEEDED, at rest exactly on it, never past it
in any published state), cancel mid-way (CANCELED, at rest short of the
target), preempt (the first ABORTED "preempted", the second SUCCEEDED), a
speed command taking over (ABORTED), a target outside the travel (rejected),
a result request for an unknown goal (UNKNOWN). The oracle for "never past
it" is every /boom/state the node published while the goal ran.

Run by tests/dds_peers.sh inside its loopback-only network namespace,
against the node the first peer (cyclone_peer.py) already checked.
"""

import argparse
import sys
import time
import uuid
from dataclasses import dataclass

from cyclonedds.core import Policy, Qos
from cyclonedds.domain import DomainParticipant
from cyclonedds.pub import DataWriter
from cyclonedds.sub import DataReader
from cyclonedds.topic import Topic
from cyclonedds.idl import IdlStruct
from cyclonedds.idl.types import array, float64, int8, int64, sequence, uint8, uint64
from cyclonedds.util import duration

from cyclone_peer import BoomState_, Float64_, Inbox, Pose_, Time_, check, stamp_s, wait_until

SUCCEEDED, CANCELED, ABORTED, UNKNOWN, CANCELING = 4, 5, 6, 0, 3


@dataclass
class UUID_(IdlStruct, typename="unique_identifier_msgs::msg::dds_::UUID_"):
    uuid: array[uint8, 16]


@dataclass
class Goal_(IdlStruct, typename="boomsim_msgs::action::dds_::DeployTo_Goal_"):
    target_length: float64
    max_speed: float64


@dataclass
class Result_(IdlStruct, typename="boomsim_msgs::action::dds_::DeployTo_Result_"):
    final_length: float64
    reached: bool
    reason: str


@dataclass
class Feedback_(IdlStruct, typename="boomsim_msgs::action::dds_::DeployTo_Feedback_"):
    length: float64
    speed: float64
    tip_pose: Pose_


@dataclass
class FeedbackMessage_(IdlStruct, typename="boomsim_msgs::action::dds_::DeployTo_FeedbackMessage_"):
    goal_id: UUID_
    feedback: Feedback_


@dataclass
class SendGoalRequest_(IdlStruct, typename="boomsim_msgs::action::dds_::DeployTo_SendGoal_Request_"):
    guid: uint64
    seq: int64
    goal_id: UUID_
    goal: Goal_


@dataclass
class SendGoalResponse_(IdlStruct, typename="boomsim_msgs::action::dds_::DeployTo_SendGoal_Response_"):
    guid: uint64
    seq: int64
    accepted: bool
    stamp: Time_


@dataclass
class GetResultRequest_(IdlStruct, typename="boomsim_msgs::action::dds_::DeployTo_GetResult_Request_"):
    guid: uint64
    seq: int64
    goal_id: UUID_


@dataclass
class GetResultResponse_(IdlStruct, typename="boomsim_msgs::action::dds_::DeployTo_GetResult_Response_"):
    guid: uint64
    seq: int64
    status: int8
    result: Result_


@dataclass
class GoalInfo_(IdlStruct, typename="action_msgs::msg::dds_::GoalInfo_"):
    goal_id: UUID_
    stamp: Time_


@dataclass
class GoalStatus_(IdlStruct, typename="action_msgs::msg::dds_::GoalStatus_"):
    goal_info: GoalInfo_
    status: int8


@dataclass
class GoalStatusArray_(IdlStruct, typename="action_msgs::msg::dds_::GoalStatusArray_"):
    status_list: sequence[GoalStatus_]


@dataclass
class CancelGoalRequest_(IdlStruct, typename="action_msgs::srv::dds_::CancelGoal_Request_"):
    guid: uint64
    seq: int64
    goal_info: GoalInfo_


@dataclass
class CancelGoalResponse_(IdlStruct, typename="action_msgs::srv::dds_::CancelGoal_Response_"):
    guid: uint64
    seq: int64
    return_code: int8
    goals_canceling: sequence[GoalInfo_]


def say(msg):
    print(f"cyclone_action: {msg}")


class Service:
    """One action service in the rmw_cyclonedds layout."""

    guid = 0x5566778899AABBCC

    def __init__(self, dp, base, name, request_cls, response_cls, qos):
        self.name = name
        self.request_cls, self.response_cls = request_cls, response_cls
        self.rq = DataWriter(dp, Topic(dp, f"rq{base}/_action/{name}Request", request_cls, qos=qos), qos=qos)
        self.rr = DataReader(dp, Topic(dp, f"rr{base}/_action/{name}Reply", response_cls, qos=qos), qos=qos)
        self.replies = {}

    def matched(self):
        return self.rq.get_matched_subscriptions() and self.rr.get_matched_publications()

    def send(self, seq, **fields):
        self.rq.write(self.request_cls(guid=self.guid, seq=seq, **fields))

    def poll(self):
        for r in self.rr.take(N=100):
            if isinstance(r, self.response_cls) and r.guid == self.guid:
                self.replies[r.seq] = r


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--domain", type=int, default=0)
    ap.add_argument("--node", default="boom")
    ap.add_argument("--max-speed", type=float, required=True)
    ap.add_argument("--max-acceleration", type=float, required=True)
    ap.add_argument("--max-length", type=float, required=True)
    args = ap.parse_args()

    qos = Qos(Policy.Reliability.Reliable(duration(seconds=1)), Policy.Durability.Volatile,
              Policy.History.KeepLast(100))
    deep = Qos(Policy.Reliability.Reliable(duration(seconds=1)), Policy.Durability.Volatile,
               Policy.History.KeepLast(5000))
    latched = Qos(Policy.Reliability.Reliable(duration(seconds=1)), Policy.Durability.TransientLocal,
                  Policy.History.KeepLast(1))
    dp = DomainParticipant(args.domain)
    base = f"/{args.node}/deploy_to"
    send_goal = Service(dp, base, "send_goal", SendGoalRequest_, SendGoalResponse_, qos)
    cancel_goal = Service(dp, base, "cancel_goal", CancelGoalRequest_, CancelGoalResponse_, qos)
    get_result = Service(dp, base, "get_result", GetResultRequest_, GetResultResponse_, qos)
    services = [send_goal, cancel_goal, get_result]
    feedback = Inbox(DataReader(dp, Topic(dp, f"rt{base}/_action/feedback", FeedbackMessage_, qos=qos),
                                qos=deep), FeedbackMessage_)
    status = Inbox(DataReader(dp, Topic(dp, f"rt{base}/_action/status", GoalStatusArray_, qos=latched),
                              qos=latched), GoalStatusArray_)
    states = Inbox(DataReader(dp, Topic(dp, f"rt/{args.node}/state", BoomState_, qos=qos), qos=deep),
                   BoomState_)
    cmd = DataWriter(dp, Topic(dp, f"rt/{args.node}/deploy_speed", Float64_, qos=qos), qos=qos)
    inboxes = [feedback, status, states]

    wait_until("the action's services to match", 20,
               lambda: all(s.matched() for s in services) and cmd.get_matched_subscriptions(), [])
    # (A reader matched here may not yet be matched on the node's side.)
    time.sleep(1.0)
    wait_until("a /boom/state", 10, lambda: states.samples, inboxes)

    seq = [100]

    def call(service, timeout=10.0, **fields):
        seq[0] += 1
        n = seq[0]
        service.send(n, **fields)
        t0 = time.monotonic()
        while time.monotonic() - t0 < timeout:
            service.poll()
            for i in inboxes:
                i.poll()
            if n in service.replies:
                return service.replies.pop(n)
            time.sleep(0.02)
        check(False, f"no reply to {service.name} within {timeout} s")

    def new_id():
        return UUID_(uuid=list(uuid.uuid4().bytes))

    def now_state():
        n = len(states.samples)
        wait_until("a fresh /boom/state", 10, lambda: len(states.samples) > n + 1, inboxes)
        return states.samples[-1]

    def goal(target, speed=0.0):
        gid = new_id()
        r = call(send_goal, goal_id=gid, goal=Goal_(target_length=target, max_speed=speed))
        return gid, r

    def result_of(gid, timeout):
        return call(get_result, timeout=timeout, goal_id=gid)

    def states_since(t):
        return [s for s in states.samples if stamp_s(s.header.stamp) >= t]

    # 0. Stop whatever the first peer left running, wait for rest.
    cmd.write(Float64_(data=0.0))
    wait_until("the boom at rest", 20,
               lambda: states.samples and states.samples[-1].applied_speed == 0.0, inboxes)
    s0 = now_state()
    l0 = s0.deployed_length
    say(f"at rest at {l0:.6f} m, t = {stamp_s(s0.header.stamp):.3f} s")

    # 1. Reach a target: result SUCCEEDED, exactly on it, never past it.
    target = min(l0 + 0.3, args.max_length - 0.05)
    gid, r = goal(target, 0.1)
    check(r.accepted, "goal 1 was not accepted")
    t_acc = stamp_s(r.stamp)
    res = result_of(gid, timeout=30)
    check(res.status == SUCCEEDED, f"goal 1 ended with status {res.status}: {res.result}")
    check(res.result.reached and res.result.reason == "", f"goal 1 result {res.result}")
    check(res.result.final_length == target,
          f"goal 1 final length {res.result.final_length!r} is not the target {target!r}")
    end = now_state()
    during = states_since(t_acc)
    check(len(during) > 10, f"only {len(during)} states during goal 1")
    worst = max(s.deployed_length for s in during)
    check(worst <= target + 1e-12, f"goal 1 passed its target: {worst!r} > {target!r}")
    check(max(abs(s.applied_speed) for s in during) <= 0.1 + 1e-12, "goal 1 went beyond its speed limit")
    check(end.deployed_length == target and end.applied_speed == 0.0,
          f"after goal 1 the boom is at {end.deployed_length!r} moving {end.applied_speed!r}")
    fb = [f for f in feedback.samples if bytes(f.goal_id.uuid) == bytes(gid.uuid)]
    check(len(fb) > 5, f"only {len(fb)} feedback messages for goal 1")
    check(all(l0 - 1e-12 <= f.feedback.length <= target + 1e-12 for f in fb), "goal 1 feedback out of range")
    check(fb[-1].feedback.tip_pose.position.x > 0.0, "goal 1 feedback has no tip pose")
    say(f"goal 1 reached {target:.6f} m exactly; {len(during)} states, never past it; {len(fb)} feedback")

    # 2. Cancel mid-way: CANCELED, at rest short of the target.
    far = max(target - 0.6, 0.15)
    gid2, r = goal(far)
    check(r.accepted, "goal 2 was not accepted")
    wait_until("goal 2 under way", 10,
               lambda: states.samples[-1].applied_speed < -0.5 * args.max_speed, inboxes)
    c = call(cancel_goal, goal_info=GoalInfo_(goal_id=gid2, stamp=Time_(sec=0, nanosec=0)))
    check(c.return_code == 0 and [bytes(g.goal_id.uuid) for g in c.goals_canceling] == [bytes(gid2.uuid)],
          f"cancel of goal 2 answered {c.return_code}, {len(c.goals_canceling)} goals")
    res = result_of(gid2, timeout=20)
    check(res.status == CANCELED and not res.result.reached and res.result.reason == "cancelled",
          f"goal 2 after cancel: status {res.status}, {res.result}")
    stopped = now_state()
    check(stopped.applied_speed == 0.0, f"after the cancel the boom moves at {stopped.applied_speed}")
    check(far < stopped.deployed_length < target,
          f"cancelled boom at {stopped.deployed_length} not between {far} and {target}")
    check(res.result.final_length == stopped.deployed_length, "goal 2 final length is not where it stopped")
    say(f"goal 2 cancelled; stopped at {stopped.deployed_length:.6f} m")

    # A cancel of an ended goal: GOAL_TERMINATED (3).
    c = call(cancel_goal, goal_info=GoalInfo_(goal_id=gid2, stamp=Time_(sec=0, nanosec=0)))
    check(c.return_code == 3, f"cancel of an ended goal answered {c.return_code}")

    # 3. Preempt: goal 3 aborted "preempted by goal 4"; goal 4 reached.
    here = stopped.deployed_length
    t3 = min(here + 0.3, args.max_length - 0.05)
    t4 = min(here + 0.4, args.max_length - 0.02)
    gid3, r3 = goal(t3)
    check(r3.accepted, "goal 3 was not accepted")
    wait_until("goal 3 under way", 10, lambda: states.samples[-1].applied_speed > 0.05, inboxes)
    gid4, r4 = goal(t4)
    check(r4.accepted, "goal 4 (the preempting one) was not accepted")
    res3 = result_of(gid3, timeout=10)
    check(res3.status == ABORTED and res3.result.reason.startswith("preempted by goal"),
          f"goal 3 after preemption: status {res3.status}, {res3.result}")
    res4 = result_of(gid4, timeout=30)
    check(res4.status == SUCCEEDED and res4.result.final_length == t4, f"goal 4: {res4.status}, {res4.result}")
    during = states_since(stamp_s(r3.stamp))
    check(max(s.deployed_length for s in during) <= t4 + 1e-12, "goal 4 passed its target")
    say(f"goal 3 preempted ({res3.result.reason!r}); goal 4 reached {t4:.6f} m")

    # 4. A speed command during a goal takes over: ABORTED.
    gid5, r = goal(max(t4 - 0.4, 0.15))
    check(r.accepted, "goal 5 was not accepted")
    wait_until("goal 5 under way", 10, lambda: states.samples[-1].applied_speed < -0.02, inboxes)
    cmd.write(Float64_(data=0.0))
    res = result_of(gid5, timeout=10)
    check(res.status == ABORTED and "took over" in res.result.reason, f"goal 5: {res.status}, {res.result}")
    say(f"goal 5 aborted by a speed command ({res.result.reason!r})")

    # 5. Rejected: outside the travel; a reused id. Unknown result: UNKNOWN.
    _, r = goal(args.max_length + 1.0)
    check(not r.accepted, "a goal beyond max_length was accepted")
    r = call(send_goal, goal_id=gid, goal=Goal_(target_length=target, max_speed=0.0))
    check(not r.accepted, "a goal reusing an id was accepted")
    res = result_of(new_id(), timeout=10)
    check(res.status == UNKNOWN, f"a result request for an unknown goal answered status {res.status}")

    # 6. The status topic holds every goal with its end.
    wait_until("the status array", 10, lambda: status.samples, inboxes)
    last = {bytes(g.goal_info.goal_id.uuid): g.status for g in status.samples[-1].status_list}
    want = {bytes(gid.uuid): SUCCEEDED, bytes(gid2.uuid): CANCELED, bytes(gid3.uuid): ABORTED,
            bytes(gid4.uuid): SUCCEEDED, bytes(gid5.uuid): ABORTED}
    for k, v in want.items():
        check(last.get(k) == v, f"status array has {last.get(k)} for a goal that ended {v}")
    say("status array holds all five goals with their ends; PASS")


if __name__ == "__main__":
    main()
