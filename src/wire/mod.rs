//! ROS 2 message types, their CDR encoding and their `ros2msg` schemas.
//!
//! One set of structs ([`msgs`]) serves the DDS publisher of the ROS 2 node
//! and the MCAP recorder, so a recorded message is byte for byte what goes
//! on the wire. The encoding is the one RustDDS uses (the `cdr-encoding`
//! crate, little endian) behind the 4-byte RTPS encapsulation header
//! `00 01 00 00` (CDR_LE, no options), which is how rosbag2 stores
//! serialized messages in MCAP.
//!
//! The topics of a run, with their message types, their one QoS and how
//! their messages come about, are the table of [`topics`] ([`Topic`] names
//! a row); the messages of one step are one value, [`StepMessages`],
//! encoded once into a [`StepEncoding`] whose bytes the recorder, the live
//! view and the node's DDS writers share ([`encoded`]).
//!
//! The schemas ([`schema`]) are generated from the `.msg` files, the custom
//! one from the ROS 2 interface package in `msg/`.

pub mod command;
pub mod convert;
pub mod csv;
pub mod encoded;
pub mod frames;
pub mod markers;
pub mod msgs;
pub mod qos;
pub mod schema;
pub mod step;
pub mod topics;

use std::fmt::Debug;

use serde::{de::DeserializeOwned, Serialize};

pub use command::Float64Command;
pub use convert::{
    boom_state, clock, float64_command, shape_path, tip_pose, tip_transform, BASE_FRAME, TIP_FRAME,
};
pub use encoded::{CdrBody, PublishedStep, StepEncoding};
pub use frames::Mount;
pub use markers::MarkerStyle;
pub use msgs::*;
pub use qos::{Durability, Qos, Reliability};
pub use schema::SchemaError;
pub use step::StepMessages;
pub use topics::{Delivery, Topic, TopicNames, TopicSpec, TOPICS};

/// The RTPS encapsulation header for CDR little endian, options zero.
pub const CDR_LE_HEADER: [u8; 4] = [0x00, 0x01, 0x00, 0x00];
/// The encapsulation identifier for CDR big endian (decoded, never written).
const CDR_BE_ID: [u8; 2] = [0x00, 0x00];

/// A ROS 2 message type: a serde struct mirroring `PACKAGE/msg/NAME.msg`.
pub trait RosMessage: Serialize + DeserializeOwned + Clone + Debug + PartialEq {
    /// ROS package, e.g. `geometry_msgs`.
    const PACKAGE: &'static str;
    /// Type name within the package, e.g. `PoseStamped`.
    const NAME: &'static str;

    /// `pkg/msg/Type`, the name rosbag2 and MCAP schemas use.
    fn type_name() -> String {
        format!("{}/msg/{}", Self::PACKAGE, Self::NAME)
    }

    /// `pkg::msg::dds_::Type_`, the DDS type name of rmw_cyclonedds and
    /// rmw_fastrtps (Cyclone DDS matches endpoints on it).
    fn dds_type_name() -> String {
        dds_type_name(Self::PACKAGE, Self::NAME)
    }

    /// The complete `ros2msg` definition (dependencies appended).
    fn ros2msg_schema() -> Result<String, SchemaError> {
        schema::ros2msg_schema(&Self::type_name())
    }

    /// The REP-2011 type hash, `RIHS01_...`.
    fn type_hash() -> Result<String, SchemaError> {
        schema::rihs01_type_hash(&Self::type_name())
    }

    /// The field counts of older layouts of this type, each the first
    /// fields of today's (fields were appended since), that
    /// [`RosMessage::from_cdr_body`] reads; none by default.
    const OLDER_LAYOUTS: &'static [usize] = &[];

    /// Decodes a CDR body (no encapsulation header) in byte order `BO`:
    /// the struct's own layout, and for a type with [`Self::OLDER_LAYOUTS`]
    /// those too.
    fn from_cdr_body<BO: byteorder::ByteOrder>(body: &[u8]) -> Result<Self, cdr_encoding::Error> {
        cdr_encoding::from_bytes::<Self, BO>(body).map(|(msg, _consumed)| msg)
    }
}

/// `pkg::msg::dds_::Type_`.
pub fn dds_type_name(package: &str, name: &str) -> String {
    format!("{package}::msg::dds_::{name}_")
}

/// A message that cannot be encoded or decoded.
#[derive(Debug, thiserror::Error)]
pub enum WireError {
    #[error("cannot CDR-encode a {type_name}: {source}")]
    Encode {
        type_name: String,
        source: cdr_encoding::Error,
    },
    #[error("cannot decode a {type_name} from {len} bytes: {reason}")]
    Decode {
        type_name: String,
        len: usize,
        reason: String,
    },
}

/// Encapsulation header + CDR body of `msg`.
pub fn encode<T: RosMessage>(msg: &T) -> Result<Vec<u8>, WireError> {
    let mut out = Vec::new();
    encode_into(msg, &mut out)?;
    Ok(out)
}

/// As [`encode`], reusing `out` (cleared first).
pub fn encode_into<T: RosMessage>(msg: &T, out: &mut Vec<u8>) -> Result<(), WireError> {
    out.clear();
    out.extend_from_slice(&CDR_LE_HEADER);
    // Alignment in the body is relative to the body start: the serializer
    // counts the bytes it writes itself, from zero, after the header.
    cdr_encoding::to_writer::<T, byteorder::LittleEndian, _>(&mut *out, msg).map_err(|source| {
        WireError::Encode {
            type_name: T::type_name(),
            source,
        }
    })
}

/// Decodes encapsulation header + CDR body (little or big endian).
pub fn decode<T: RosMessage>(bytes: &[u8]) -> Result<T, WireError> {
    let fail = |reason: String| WireError::Decode {
        type_name: T::type_name(),
        len: bytes.len(),
        reason,
    };
    if bytes.len() < 4 {
        return Err(fail(
            "shorter than the 4-byte encapsulation header".to_string(),
        ));
    }
    let (id, body) = (&bytes[..2], &bytes[4..]);
    let result = if id == &CDR_LE_HEADER[..2] {
        T::from_cdr_body::<byteorder::LittleEndian>(body)
    } else if id == CDR_BE_ID {
        T::from_cdr_body::<byteorder::BigEndian>(body)
    } else {
        return Err(fail(format!(
            "encapsulation {:02x} {:02x} is not CDR (00 01 little endian or 00 00 big endian)",
            id[0], id[1]
        )));
    };
    result.map_err(|e| fail(e.to_string()))
}
