//! A published step's messages, CDR-encoded once: the bytes the recorder
//! writes to MCAP, the live view sends over its WebSocket and the node's
//! DDS writers put on the wire.
//!
//! [`StepEncoding::encode`] serializes each message of a
//! [`StepMessages`] into a kept buffer per topic (the 4-byte encapsulation
//! header `00 01 00 00`, then the CDR body, as [`super::encode`]); the
//! buffers keep their allocations, so a warmed-up step encodes without
//! allocating.
//!
//! # Pre-encoded data to DDS
//!
//! ros2-client 0.12.1 writes a `Publisher<M>` through RustDDS's
//! `DataWriter<M, CDRSerializerAdapter<M>>` (`pubsub.rs`), and RustDDS
//! 0.15.1 makes the payload of a write as `CDRSerializerAdapter::to_bytes`
//! does (`serialization/cdr_adapters.rs`): a fresh `Vec`, into which
//! `cdr_encoding::to_writer::<M, LittleEndian>` serializes the value, then
//! the representation identifier `CDR_LE` (the same `00 01`, options
//! `00 00`) put in front of it by the writer. Neither crate takes bytes
//! already serialized (ros2-client's `create_datawriter`, which would take
//! another adapter, is `pub(crate)`), but any `M: Serialize` will do, so
//! [`CdrBody`] carries an encoded body and its `Serialize` emits it again
//! through the CDR serializer unchanged: as a tuple (CDR writes no length
//! for a tuple) of little-endian `u64` words, then the last `len % 8`
//! bytes as `u8`. That reproduces the body exactly because CDR alignment
//! is relative to the start of the body (`cdr-encoding`'s serializer
//! counts from zero the bytes it writes itself: `CountingWrite` in
//! `cdr_serializer.rs`), every word then starts at a multiple of 8 (no
//! padding before a `u64`) and a `u8` has alignment 1. The test
//! `a_cdr_body_reserializes_to_the_bytes_of_each_message` holds it to the
//! serializer's own bytes for every message type of a step, on a fixed and
//! a turning base. The DDS writer still copies the body once (into the
//! `Vec` it sends), eight bytes per call instead of one field per call;
//! and a [`CdrBody`] is owned, as `Publisher::publish` takes its message
//! by value.

use serde::ser::{Serialize, SerializeTuple, Serializer};

use crate::core::Snapshot;

use super::markers::MarkerStyle;
use super::step::StepMessages;
use super::topics::Topic;
use super::CDR_LE_HEADER;

/// The CDR encoding of each message of one step (see the module docs).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct StepEncoding {
    /// Encapsulation header + CDR body, by table row; empty for a topic
    /// that is not a step's.
    bytes: [Vec<u8>; Topic::COUNT],
}

impl StepEncoding {
    /// Encodes every message of `messages` (once each), reusing the
    /// buffers. It cannot fail: CDR into a `Vec` of the step's messages has
    /// no error to give ([`StepMessages::encode_topic`]).
    pub fn encode(&mut self, messages: &StepMessages) {
        for topic in Topic::streamed() {
            messages.encode_topic(topic, &mut self.bytes[topic.index()]);
        }
    }

    /// The encoding of `messages`.
    pub fn of(messages: &StepMessages) -> StepEncoding {
        let mut e = StepEncoding::default();
        e.encode(messages);
        e
    }

    /// Encapsulation header + CDR body of the step's message on `topic`;
    /// empty for a topic that is not a step's.
    pub fn bytes(&self, topic: Topic) -> &[u8] {
        &self.bytes[topic.index()]
    }

    /// The CDR body of the step's message on `topic` (the bytes after the
    /// encapsulation header), what a DDS writer serializes.
    pub fn body(&self, topic: Topic) -> &[u8] {
        self.bytes(topic).get(CDR_LE_HEADER.len()..).unwrap_or(&[])
    }

    /// Each topic of a step with its bytes, in table order.
    pub fn iter(&self) -> impl Iterator<Item = (Topic, &[u8])> {
        Topic::streamed().map(|t| (t, self.bytes(t)))
    }
}

/// A published step: its messages, kept and refilled from each snapshot,
/// and their encoding, made once from them.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct PublishedStep {
    pub messages: StepMessages,
    pub encoding: StepEncoding,
}

impl PublishedStep {
    /// An empty step whose markers are drawn in `style`.
    pub fn with_style(style: MarkerStyle) -> PublishedStep {
        PublishedStep {
            messages: StepMessages::with_style(style),
            encoding: StepEncoding::default(),
        }
    }

    /// Refills the messages from `snap` and encodes them, reusing every
    /// allocation. Infallible, as the encoding is
    /// ([`StepEncoding::encode`]), so that every tick has its own bytes.
    pub fn fill(&mut self, snap: &Snapshot) {
        self.messages.fill(snap);
        self.encoding.encode(&self.messages);
    }
}

/// A CDR body, already encoded, whose serialization through the CDR
/// serializer gives back its bytes (see the module docs): what the node's
/// DDS writers publish.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct CdrBody(pub Vec<u8>);

impl CdrBody {
    /// A copy of `body` (a CDR body, without the encapsulation header).
    pub fn copy_of(body: &[u8]) -> CdrBody {
        CdrBody(body.to_vec())
    }
}

impl Serialize for CdrBody {
    fn serialize<S: Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        let words = self.0.chunks_exact(8);
        let tail = words.remainder();
        let mut tuple = serializer.serialize_tuple(words.len() + tail.len())?;
        for word in words {
            let word: [u8; 8] = word.try_into().expect("chunks of 8");
            tuple.serialize_element(&u64::from_le_bytes(word))?;
        }
        for byte in tail {
            tuple.serialize_element(byte)?;
        }
        tuple.end()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::wire::RosMessage;

    /// What RustDDS's `CDRSerializerAdapter::to_bytes` makes of `m`
    /// (the same crate and call, `cdr_encoding::to_writer`, little endian).
    fn dds_payload<M: Serialize>(m: &M) -> Vec<u8> {
        let mut out = Vec::new();
        cdr_encoding::to_writer::<M, byteorder::LittleEndian, _>(&mut out, m).unwrap();
        out
    }

    fn step_of(sets: &[&str], steps: usize) -> StepMessages {
        let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
        let cfg =
            crate::config::from_toml_str(crate::config::DEFAULT_TOML, "default", &sets).unwrap();
        let mut sim = crate::core::Simulation::new(cfg.params).unwrap();
        for _ in 0..steps {
            sim.step().unwrap();
        }
        StepMessages::of(&sim.snapshot())
    }

    fn check<M: RosMessage>(encoding: &StepEncoding, topic: Topic, m: &M) {
        let direct = dds_payload(m);
        assert_eq!(encoding.body(topic), &direct[..], "{topic:?}: body");
        assert_eq!(
            dds_payload(&CdrBody::copy_of(encoding.body(topic))),
            direct,
            "{topic:?}: a CdrBody's DDS payload"
        );
        assert_eq!(encoding.bytes(topic), &crate::wire::encode(m).unwrap()[..]);
        assert!(topic.spec().carries::<M>(), "{topic:?}");
    }

    /// Oracle: the CDR serializer itself, on each message struct. The
    /// bodies have lengths that are and are not multiples of 8 (a `u8`
    /// tail), and strings and sequences that make the serializer pad.
    #[test]
    fn a_cdr_body_reserializes_to_the_bytes_of_each_message() {
        let fixed = step_of(&["solver.elements=5"], 3);
        let turning = step_of(
            &[
                "solver.elements=7",
                "base.mode=prescribed",
                "base.hub_radius=0.3",
                "base.initial_rate=1.0",
            ],
            4,
        );
        let mut tails = std::collections::BTreeSet::new();
        for m in [&fixed, &turning] {
            let e = StepEncoding::of(m);
            check(&e, Topic::State, &m.state);
            check(&e, Topic::TipPose, &m.tip_pose);
            check(&e, Topic::Shape, &m.shape);
            check(&e, Topic::Tf, &m.tf);
            check(&e, Topic::Clock, &m.clock);
            check(&e, Topic::JointStates, &m.joint_states);
            check(&e, Topic::Markers, &m.markers);
            for (topic, bytes) in e.iter() {
                assert!(!bytes.is_empty(), "{topic:?}");
                tails.insert(e.body(topic).len() % 8);
            }
            for topic in [Topic::DeploySpeed, Topic::TfStatic, Topic::Diagnostics] {
                assert!(e.bytes(topic).is_empty(), "{topic:?}");
            }
        }
        assert!(tails.len() > 1, "body lengths mod 8: {tails:?}");
        let odd = CdrBody(vec![1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11]);
        assert_eq!(dds_payload(&odd), odd.0);
    }

    /// Regression test for a tick whose encoding failed (it was logged,
    /// then the previous tick's bytes were recorded and published again
    /// under the new time). The encoding cannot fail (see
    /// `encode_step_message` in `step.rs`): a state of non-finite numbers
    /// and an empty grid, filled over the buffers of a good one, has
    /// bytes of its own. The oracle is the CDR deserializer: the state it
    /// decodes from the new bytes is the new step's, not the old one's.
    #[test]
    fn a_tick_of_non_finite_values_and_no_nodes_has_its_own_bytes() {
        let cfg = crate::config::from_toml_str(
            crate::config::DEFAULT_TOML,
            "default",
            &["solver.elements=5".into()],
        )
        .unwrap();
        let mut sim = crate::core::Simulation::new(cfg.params).unwrap();
        sim.step().unwrap();
        let good = sim.snapshot();
        let mut out = PublishedStep::default();
        out.fill(&good);
        let mut odd = good.clone();
        odd.step = good.step + 1;
        odd.time = f64::INFINITY;
        odd.deployed_length = f64::NAN;
        odd.commanded_speed = f64::NEG_INFINITY;
        odd.nodes.clear();
        odd.momenta.clear();
        odd.elements.clear();
        out.fill(&odd);
        let state: crate::wire::BoomState =
            crate::wire::decode(out.encoding.bytes(Topic::State)).unwrap();
        assert_eq!(state.step, odd.step);
        assert!(state.deployed_length.is_nan());
        assert_eq!(state.commanded_speed, f64::NEG_INFINITY);
        let shape: crate::wire::NavPath =
            crate::wire::decode(out.encoding.bytes(Topic::Shape)).unwrap();
        assert!(shape.poses.is_empty());
        assert_eq!(out.encoding, StepEncoding::of(&StepMessages::of(&odd)));
    }

    /// A step re-encoded over another's buffers equals a fresh encoding.
    #[test]
    fn a_reencoded_step_equals_a_fresh_encoding() {
        let a = step_of(&["solver.elements=9"], 2);
        let b = step_of(&["solver.elements=4"], 5);
        let mut e = StepEncoding::of(&a);
        e.encode(&b);
        assert_eq!(e, StepEncoding::of(&b));
    }
}
