//! A command as it arrived on a `std_msgs/msg/Float64` topic: one double,
//! or a payload that is not one.
//!
//! DDS matches a reader and a writer by type *name* only: a writer that
//! calls its type `std_msgs::msg::dds_::Float64_` may send any bytes. A
//! reader of `Float64` that simply decodes the first eight bytes as a
//! double takes a string's length and first characters for a speed (issue
//! 12: a 1000-character string became 2.07e284 m/s and deployed the boom
//! at full speed). A `Float64` sample is exactly the 4-byte encapsulation
//! header and one 8-byte double (XCDR1: the double sits at offset 0 of the
//! body, so no padding precedes it, and 8 bytes need none after it to end
//! on a 4-byte boundary). Anything else is refused by the command path as a
//! malformed command, counted with the refused ones.
//!
//! [`decode_float64_payload`] is the rule on a raw payload (header and
//! body: an MCAP message, a live-view client's message);
//! [`Float64Command`] is the DDS reader's view: its serde impl reads the double
//! and then checks that nothing follows, through the CDR deserializer RustDDS
//! hands it (which has already taken the encapsulation header and the byte
//! order from it). It never fails, so a bad sample is taken out of the
//! reader's cache and accounted for, not left there or dropped unseen.

use serde::de::{Deserialize, Deserializer, SeqAccess, Visitor};

use super::msgs::Float64;

/// The bytes of a `std_msgs/msg/Float64` payload with its header.
pub const FLOAT64_PAYLOAD_BYTES: usize = super::CDR_LE_HEADER.len() + 8;

/// A raw payload (encapsulation header and body, as an MCAP message holds
/// it and the live view receives it) that is not a CDR `std_msgs/msg/Float64`.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum MalformedCommand {
    #[error("{len} bytes, not 12 (the 4-byte CDR encapsulation header and an 8-byte float64)")]
    Length { len: usize },
    #[error("encapsulation header {header:02x?} is not CDR (00 01 00 00 little endian or 00 00 00 00 big endian)")]
    Header { header: [u8; 4] },
}

/// The value of a raw command payload: exactly the header `00 01 00 00`
/// (CDR little endian) or `00 00 00 00` (big endian; options zero, so no
/// padding count, which 12 bytes could not hold) and one 8-byte double.
/// Anything else is refused whole. NaN and infinities are well-formed here:
/// the core refuses them and counts them. The one rule of the recorded
/// command path (`run::schedule`) and the live view's (`live`); the DDS
/// reader, which is handed the body only, is [`Float64Command`].
pub fn decode_float64_payload(payload: &[u8]) -> Result<f64, MalformedCommand> {
    if payload.len() != FLOAT64_PAYLOAD_BYTES {
        return Err(MalformedCommand::Length { len: payload.len() });
    }
    let header = [payload[0], payload[1], payload[2], payload[3]];
    if header != super::CDR_LE_HEADER && header != [0, 0, 0, 0] {
        return Err(MalformedCommand::Header { header });
    }
    super::decode::<Float64>(payload)
        .map(|m| m.data)
        // A 12-byte payload with a CDR header always holds a double.
        .map_err(|_| MalformedCommand::Length { len: payload.len() })
}

/// One sample of a `std_msgs/msg/Float64` command topic.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Float64Command {
    /// Exactly one double.
    Value(f64),
    /// Fewer than eight bytes after the encapsulation header.
    Short,
    /// More than eight bytes after the encapsulation header.
    Trailing,
}

impl Float64Command {
    /// What the command path accepts, for error messages.
    pub const ACCEPTED: &'static str =
        "a std_msgs/msg/Float64: a 4-byte CDR encapsulation header and one 8-byte double";

    /// The value, or why the payload is not a `Float64`.
    pub fn value(self) -> Result<f64, &'static str> {
        match self {
            Float64Command::Value(v) => Ok(v),
            Float64Command::Short => Err("fewer than 8 bytes after the encapsulation header"),
            Float64Command::Trailing => Err("more than 8 bytes after the encapsulation header"),
        }
    }
}

impl<'de> Deserialize<'de> for Float64Command {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl<'de> Visitor<'de> for V {
            type Value = Float64Command;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str(Float64Command::ACCEPTED)
            }
            fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<Float64Command, A::Error> {
                let Ok(Some(value)) = seq.next_element::<f64>() else {
                    return Ok(Float64Command::Short);
                };
                // A further byte that reads is a payload longer than one
                // double; the end of input (an error here) is the good case.
                Ok(match seq.next_element::<u8>() {
                    Ok(Some(_)) => Float64Command::Trailing,
                    _ => Float64Command::Value(value),
                })
            }
        }
        // Two elements: the double, then a probe for a trailing byte.
        d.deserialize_tuple(2, V)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use byteorder::{BigEndian, LittleEndian};

    fn read(body: &[u8]) -> Float64Command {
        cdr_encoding::from_bytes::<Float64Command, LittleEndian>(body)
            .unwrap()
            .0
    }

    /// The oracle is the byte layout itself: IEEE-754 little- and
    /// big-endian doubles written by hand, and payloads of other lengths.
    #[test]
    fn exactly_one_double_is_a_command_and_nothing_else_is() {
        assert_eq!(read(&0.125f64.to_le_bytes()), Float64Command::Value(0.125));
        let be = cdr_encoding::from_bytes::<Float64Command, BigEndian>(&(-2.5f64).to_be_bytes())
            .unwrap()
            .0;
        assert_eq!(be, Float64Command::Value(-2.5));
        assert_eq!(read(&[]), Float64Command::Short);
        assert_eq!(read(&[7]), Float64Command::Short);
        assert_eq!(read(&[0; 7]), Float64Command::Short);
        assert_eq!(read(&[0; 9]), Float64Command::Trailing);
        // A std_msgs/String of 1000 characters under Float64's type name:
        // its length and first four characters read as 2.07e284 before.
        let mut string = 1001u32.to_le_bytes().to_vec();
        string.extend(std::iter::repeat_n(b'x', 1000));
        string.push(0);
        assert_eq!(read(&string), Float64Command::Trailing);
        // A sequence<double> of one element: length then the double.
        let mut seq = 1u32.to_le_bytes().to_vec();
        seq.extend([0; 4]);
        seq.extend(0.1f64.to_le_bytes());
        assert_eq!(read(&seq), Float64Command::Trailing);
        assert!(Float64Command::Trailing.value().is_err());
        assert_eq!(Float64Command::Value(1e308).value(), Ok(1e308));
    }
}
