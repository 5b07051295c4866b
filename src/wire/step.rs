//! The messages of one step, as one value: what the recorders write and
//! the node publishes, encoded once ([`super::encoded`]), so that a
//! recorded message is the very bytes that went on the wire.
//!
//! [`StepMessages::fill`] refills a kept set from a snapshot without
//! allocating once its arrays have grown to the node count: the frame ids
//! of the headers (one per pose of `/boom/shape`) are written once, not
//! cloned per node and step.

use crate::core::Snapshot;

use super::convert::position_frame;
use super::convert::{self, BASE_FRAME, TIP_FRAME};
use super::encode_into;
use super::markers::{self, MarkerStyle};
use super::msgs::{
    BoomState, Clock, JointState, MarkerArray, NavPath, PoseStamped, TFMessage, Time,
    TransformStamped,
};
use super::topics::Topic;

/// `/boom/state`, `/boom/tip_pose`, `/boom/shape`, `/tf`, `/clock`,
/// `/joint_states` and `/boom/markers` of one step (the order of
/// [`super::topics::TOPICS`]), and the style the markers are drawn in.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct StepMessages {
    pub state: BoomState,
    pub tip_pose: PoseStamped,
    pub shape: NavPath,
    pub tf: TFMessage,
    pub clock: Clock,
    pub joint_states: JointState,
    pub markers: MarkerArray,
    /// Kept across refills ([`StepMessages::with_style`]).
    pub style: MarkerStyle,
}

fn set_frame(frame_id: &mut String, frame: &str) {
    if frame_id != frame {
        frame_id.clear();
        frame_id.push_str(frame);
    }
}

impl StepMessages {
    /// The messages of `snap`.
    pub fn of(snap: &Snapshot) -> StepMessages {
        let mut m = StepMessages::default();
        m.fill(snap);
        m
    }

    /// An empty set whose markers are drawn in `style`.
    pub fn with_style(style: MarkerStyle) -> StepMessages {
        StepMessages {
            style,
            ..StepMessages::default()
        }
    }

    /// Refills these messages from `snap`, reusing their allocations; the
    /// result equals [`StepMessages::of`] (the conversions of
    /// [`super::convert`]).
    pub fn fill(&mut self, snap: &Snapshot) {
        let stamp = Time::from_seconds(snap.time);
        let frame = position_frame(snap);
        convert::fill_boom_state(snap, &mut self.state);

        let tip = &mut self.tip_pose;
        tip.header.stamp = stamp;
        set_frame(&mut tip.header.frame_id, frame);
        tip.pose = convert::tip_section_pose(snap);

        let shape = &mut self.shape;
        shape.header.stamp = stamp;
        set_frame(&mut shape.header.frame_id, frame);
        shape
            .poses
            .resize_with(snap.nodes.len(), PoseStamped::default);
        for (i, pose) in shape.poses.iter_mut().enumerate() {
            pose.header.stamp = stamp;
            set_frame(&mut pose.header.frame_id, frame);
            pose.pose = convert::node_pose(snap, i);
        }

        let transforms = if snap.hub.turning { 2 } else { 1 };
        self.tf
            .transforms
            .resize_with(transforms, TransformStamped::default);
        if snap.hub.turning {
            let g = &mut self.tf.transforms[1];
            g.header.stamp = stamp;
            set_frame(&mut g.header.frame_id, frame);
            set_frame(&mut g.child_frame_id, BASE_FRAME);
            g.transform = convert::guide_transform(snap);
        }
        let t = &mut self.tf.transforms[0];
        t.header.stamp = stamp;
        set_frame(&mut t.header.frame_id, frame);
        set_frame(&mut t.child_frame_id, TIP_FRAME);
        t.transform = convert::tip_section_transform(snap);

        self.clock.clock = stamp;
        markers::fill_joint_state(snap, &mut self.joint_states);
        markers::fill_markers(snap, &self.style, &mut self.markers);
    }

    /// Encodes this step's message on `topic` into `out` (encapsulation
    /// header + CDR body, what the recorder writes for it); false for a
    /// topic that is not a step's (the command topics).
    /// [`super::StepEncoding`] keeps them, once per step, for the
    /// recorder, the live view and DDS. It cannot fail (see
    /// [`encode_step_message`]).
    pub fn encode_topic(&self, topic: Topic, out: &mut Vec<u8>) -> bool {
        match topic {
            Topic::State => encode_step_message(&self.state, out),
            Topic::TipPose => encode_step_message(&self.tip_pose, out),
            Topic::Shape => encode_step_message(&self.shape, out),
            Topic::Tf => encode_step_message(&self.tf, out),
            Topic::Clock => encode_step_message(&self.clock, out),
            Topic::JointStates => encode_step_message(&self.joint_states, out),
            Topic::Markers => encode_step_message(&self.markers, out),
            // Not a step's: the static frames are sent once, diagnostics
            // once a second by the node, commands and goals come in.
            Topic::TfStatic
            | Topic::Diagnostics
            | Topic::DeploySpeed
            | Topic::BaseRate
            | Topic::LengthGoal
            | Topic::GoalCancel => return false,
        }
        true
    }
}

/// Encodes one message of a step into `out`, which cannot fail, so that a
/// step's encoding has no error to hand on. `cdr-encoding` 0.11's
/// serializer fails in three ways only (`Error` in its `error.rs`; its
/// other variants are the deserializer's): a write error of the writer
/// (`Io`), a sequence or map of unknown length (`SequenceLengthUnknown`)
/// and an error a hand-written `Serialize` raises (`Message`). Here the
/// writer is a `Vec<u8>`, whose `io::Write` never returns an error (it
/// aborts when memory runs out, as any allocation does); and the step's
/// messages ([`super::msgs`]) derive `Serialize` without attributes, over
/// numbers, `bool`, `String`, fixed arrays and `Vec`s, whose
/// serializations always give their lengths and never raise an error.
/// (Until this was found, a failed encoding was logged and the last good
/// tick's bytes recorded and published again under the new time.)
fn encode_step_message<T: super::RosMessage>(msg: &T, out: &mut Vec<u8>) {
    if let Err(e) = encode_into(msg, out) {
        unreachable!("a step's message is CDR-encoded into a Vec, which cannot fail: {e}")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Filled in place, over a set of another step and node count, the
    /// messages equal the one-message conversions.
    #[test]
    fn a_refilled_set_equals_the_conversions() {
        let cfg = crate::config::from_toml_str(
            crate::config::DEFAULT_TOML,
            "default",
            &["solver.elements=6".into(), "solver.time_step=0.01".into()],
        )
        .unwrap();
        let mut sim = crate::core::Simulation::new(cfg.params.clone()).unwrap();
        let other = crate::config::from_toml_str(
            crate::config::DEFAULT_TOML,
            "default",
            &["solver.elements=9".into()],
        )
        .unwrap();
        let mut set = StepMessages::of(
            &crate::core::Simulation::new(other.params)
                .unwrap()
                .snapshot(),
        );
        for _ in 0..3 {
            sim.step().unwrap();
        }
        let snap = sim.snapshot();
        set.fill(&snap);
        assert_eq!(set.state, convert::boom_state(&snap));
        assert_eq!(set.tip_pose, convert::tip_pose(&snap));
        assert_eq!(set.shape, convert::shape_path(&snap));
        assert_eq!(set.tf, convert::tip_transform(&snap));
        assert_eq!(set.clock, convert::clock(&snap));
        assert_eq!(
            set.markers,
            super::markers::markers(&snap, &MarkerStyle::default())
        );
        assert_eq!(set.joint_states, super::markers::joint_state(&snap));
        assert_eq!(set, StepMessages::of(&snap));
    }

    /// On a turning hub the same holds, refilled over a fixed-base set and
    /// back: frames and the second transform come and go with the base.
    #[test]
    fn a_refilled_set_equals_the_conversions_on_a_turning_hub() {
        let load = |sets: &[&str]| {
            let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
            let cfg = crate::config::from_toml_str(crate::config::DEFAULT_TOML, "default", &sets)
                .unwrap();
            crate::core::Simulation::new(cfg.params).unwrap()
        };
        let mut turning = load(&[
            "solver.elements=6",
            "base.mode=prescribed",
            "base.hub_radius=0.3",
            "base.initial_rate=1.0",
        ]);
        for _ in 0..5 {
            turning.step().unwrap();
        }
        let fixed = load(&["solver.elements=6"]).snapshot();
        let snap = turning.snapshot();
        let mut set = StepMessages::of(&fixed);
        set.fill(&snap);
        assert_eq!(set, StepMessages::of(&snap));
        assert_eq!(set.tf, convert::tip_transform(&snap));
        assert_eq!(set.tf.transforms.len(), 2);
        set.fill(&fixed);
        assert_eq!(set, StepMessages::of(&fixed));
        assert_eq!(set.tf.transforms.len(), 1);
    }
}
