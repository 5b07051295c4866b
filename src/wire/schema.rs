//! `.msg` definitions and the `ros2msg` schema text generated from them.
//!
//! Every message type that boomsim publishes or records has its `.msg` text
//! embedded here with `include_str!`: the custom `boomsim_msgs/BoomState`
//! straight from the ROS 2 interface package in `msg/msg/`, the standard
//! ones from `src/wire/interfaces/<package>/<Type>.msg`. Nothing downstream
//! holds a copy of these texts.
//!
//! The schema of an MCAP channel in rosbag2 form ("complete message
//! definition", encoding `ros2msg`) is the root type's text followed, for
//! each type it depends on (transitively, each type once, depth first), by
//! a newline, a delimiter line of 80 `=`, a line `MSG: <package>/<Type>`
//! and that type's text, exactly as rosbag2's
//! `LocalMessageDefinitionSource` writes it: since every `.msg` text ends
//! with its own newline, a blank line stands before each delimiter. The
//! REP-2011 hashes do not depend on this text (they hash the type
//! description: fields and types only). The dependencies of one type are visited in sorted order of
//! their names, as rosbag2 does (it collects them in an ordered set); the
//! order matters to no reader, but it makes the text stable.
//!
//! The REP-2011 type hash (`RIHS01_<sha256>`, what rosbag2 stores as the
//! channel metadata `topic_type_hash` and DDS discovery carries since ROS 2
//! Iron) is the SHA-256 of a JSON text of the type description: the root
//! type's fields, then every type it refers to (transitively), sorted by
//! name, each field as its name and `{type_id, capacity, string_capacity,
//! nested_type_name}`. Constants, comments and default values do not enter
//! it. `type_id` is the `type_description_interfaces/FieldType` number of
//! the base type, plus 48 for an array `T[N]`, 96 for a bounded sequence
//! `T[<=N]`, 144 for a sequence `T[]`; `capacity` is that `N`. The JSON is
//! laid out as Python's `json.dumps` does by default (`", "` and `": "`
//! separators, keys in the order above), since the reference
//! implementation (rosidl) hashes that text.
//!
//! Type names in `.msg` files follow the ROS 2 rules: a bare `Type` means
//! `<same package>/Type`, except `Header`, which means `std_msgs/Header`;
//! `pkg/Type` and `pkg/msg/Type` are the same type.

use std::collections::BTreeSet;

/// One embedded `.msg` definition.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Interface {
    pub package: &'static str,
    pub name: &'static str,
    pub text: &'static str,
}

macro_rules! std_interface {
    ($pkg:literal, $name:literal) => {
        Interface {
            package: $pkg,
            name: $name,
            text: include_str!(concat!("interfaces/", $pkg, "/", $name, ".msg")),
        }
    };
}

/// A type of the crate's own ROS 2 interface package, `boomsim_msgs`, its
/// text straight from `msg/msg/`.
macro_rules! boomsim_interface {
    ($name:literal) => {
        Interface {
            package: "boomsim_msgs",
            name: $name,
            text: include_str!(concat!("../../msg/msg/", $name, ".msg")),
        }
    };
}

/// All message definitions the crate knows.
pub const INTERFACES: &[Interface] = &[
    std_interface!("builtin_interfaces", "Time"),
    std_interface!("std_msgs", "Header"),
    std_interface!("std_msgs", "Float64"),
    std_interface!("geometry_msgs", "Point"),
    std_interface!("geometry_msgs", "Quaternion"),
    std_interface!("geometry_msgs", "Pose"),
    std_interface!("geometry_msgs", "PoseStamped"),
    std_interface!("geometry_msgs", "Vector3"),
    std_interface!("geometry_msgs", "Transform"),
    std_interface!("geometry_msgs", "TransformStamped"),
    std_interface!("nav_msgs", "Path"),
    std_interface!("tf2_msgs", "TFMessage"),
    std_interface!("rosgraph_msgs", "Clock"),
    std_interface!("builtin_interfaces", "Duration"),
    std_interface!("std_msgs", "ColorRGBA"),
    std_interface!("sensor_msgs", "JointState"),
    std_interface!("sensor_msgs", "CompressedImage"),
    std_interface!("visualization_msgs", "UVCoordinate"),
    std_interface!("visualization_msgs", "MeshFile"),
    std_interface!("visualization_msgs", "Marker"),
    std_interface!("visualization_msgs", "MarkerArray"),
    std_interface!("diagnostic_msgs", "KeyValue"),
    std_interface!("diagnostic_msgs", "DiagnosticStatus"),
    std_interface!("diagnostic_msgs", "DiagnosticArray"),
    boomsim_interface!("BoomState"),
    boomsim_interface!("LengthGoal"),
    boomsim_interface!("GoalCancel"),
];

/// The `.msg` primitive types (ROS 2 interface definition rules).
pub const PRIMITIVES: &[&str] = &[
    "bool", "byte", "char", "float32", "float64", "int8", "uint8", "int16", "uint16", "int32",
    "uint32", "int64", "uint64", "string", "wstring",
];

/// The 80-character delimiter line between definitions.
pub const DELIMITER: &str =
    "================================================================================";

/// A schema that cannot be generated.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum SchemaError {
    #[error("unknown message type `{name}`{}: known types are {known}",
        .needed_by.as_ref().map(|p| format!(" (a field type of `{p}`)")).unwrap_or_default())]
    UnknownType {
        name: String,
        needed_by: Option<String>,
        known: String,
    },
    #[error("cannot parse line {line} of `{type_name}`: `{text}`: expected `TYPE NAME [DEFAULT]` or `TYPE NAME=VALUE`")]
    BadLine {
        type_name: String,
        line: usize,
        text: String,
    },
}

/// How a field repeats.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Repeat {
    Single,
    /// `T[]`
    Sequence,
    /// `T[<=N]`
    BoundedSequence(usize),
    /// `T[N]`
    Array(usize),
}

/// One field or constant line of a `.msg` file.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct FieldDef {
    pub name: String,
    /// A primitive (`float64`, `string`, ...) or a resolved `pkg/Type`.
    pub base_type: String,
    pub repeat: Repeat,
    /// `N` of a bounded string `string<=N` (0: unbounded).
    pub string_bound: usize,
    /// `TYPE NAME=VALUE` lines.
    pub is_constant: bool,
}

impl FieldDef {
    pub fn is_primitive(&self) -> bool {
        PRIMITIVES.contains(&self.base_type.as_str())
    }
}

/// `pkg/Type` and `pkg/msg/Type` to `(pkg, Type)`.
pub fn split_type_name(name: &str) -> Option<(&str, &str)> {
    let mut parts = name.split('/');
    let (pkg, mid, last, rest) = (parts.next()?, parts.next()?, parts.next(), parts.next());
    match (last, rest) {
        (None, _) => Some((pkg, mid)),
        (Some(ty), None) if mid == "msg" => Some((pkg, ty)),
        _ => None,
    }
    .filter(|(p, t)| !p.is_empty() && !t.is_empty())
}

/// The field counts of the older layouts of `type_name` (`pkg/msg/Type`)
/// that its decoder reads ([`super::RosMessage::OLDER_LAYOUTS`]: each the
/// first fields of today's layout, fields having been appended since), by
/// name for the recording reader's layout check.
pub fn older_layouts(type_name: &str) -> &'static [usize] {
    use super::{BoomState, RosMessage};
    if type_name == format!("{}/msg/{}", BoomState::PACKAGE, BoomState::NAME) {
        BoomState::OLDER_LAYOUTS
    } else {
        &[]
    }
}

/// The embedded definition of `pkg/Type` or `pkg/msg/Type`.
pub fn interface(name: &str) -> Option<&'static Interface> {
    let (pkg, ty) = split_type_name(name)?;
    INTERFACES.iter().find(|i| i.package == pkg && i.name == ty)
}

fn known_types() -> String {
    INTERFACES
        .iter()
        .map(|i| format!("{}/msg/{}", i.package, i.name))
        .collect::<Vec<_>>()
        .join(", ")
}

fn resolve(base: &str, package: &str) -> String {
    if PRIMITIVES.contains(&base) {
        base.to_string()
    } else if base == "Header" {
        "std_msgs/Header".to_string()
    } else if let Some((pkg, ty)) = split_type_name(base) {
        format!("{pkg}/{ty}")
    } else {
        format!("{package}/{base}")
    }
}

/// Parses the field and constant lines of a `.msg` text of `package`.
pub fn parse_fields(
    package: &str,
    type_name: &str,
    text: &str,
) -> Result<Vec<FieldDef>, SchemaError> {
    let mut fields = Vec::new();
    for (index, raw) in text.lines().enumerate() {
        let line = raw.split('#').next().unwrap_or("").trim();
        if line.is_empty() {
            continue;
        }
        let bad = || SchemaError::BadLine {
            type_name: type_name.to_string(),
            line: index + 1,
            text: raw.to_string(),
        };
        let mut tokens = line.split_whitespace();
        let ty = tokens.next().ok_or_else(bad)?;
        let rest = tokens.collect::<Vec<_>>().join(" ");
        let (name, is_constant) = match rest.split_once('=') {
            Some((name, _value)) => (name.trim().to_string(), true),
            None => (
                rest.split_whitespace().next().ok_or_else(bad)?.to_string(),
                false,
            ),
        };
        if name.is_empty() || name.contains(char::is_whitespace) {
            return Err(bad());
        }
        let (base, repeat) = match ty.split_once('[') {
            None => (ty, Repeat::Single),
            Some((base, bound)) => {
                let bound = bound.strip_suffix(']').ok_or_else(bad)?;
                let repeat = if bound.is_empty() {
                    Repeat::Sequence
                } else if let Some(n) = bound.strip_prefix("<=") {
                    Repeat::BoundedSequence(n.parse().map_err(|_| bad())?)
                } else {
                    Repeat::Array(bound.parse().map_err(|_| bad())?)
                };
                (base, repeat)
            }
        };
        // Bounded strings (`string<=10`) are strings with a bound.
        let (base, string_bound) = match base.split_once("<=") {
            Some((b, n)) => (b, n.parse().map_err(|_| bad())?),
            None => (base, 0),
        };
        fields.push(FieldDef {
            name,
            base_type: resolve(base, package),
            repeat,
            string_bound,
            is_constant,
        });
    }
    Ok(fields)
}

/// The message types a definition refers to, as sorted `pkg/Type` names.
fn dependencies(iface: &Interface) -> Result<BTreeSet<String>, SchemaError> {
    let full = format!("{}/{}", iface.package, iface.name);
    Ok(parse_fields(iface.package, &full, iface.text)?
        .into_iter()
        .filter(|f| !f.is_primitive())
        .map(|f| f.base_type)
        .collect())
}

/// The complete `ros2msg` definition of `type_name` (`pkg/msg/Type` or
/// `pkg/Type`), dependencies appended the rosbag2 way.
pub fn ros2msg_schema(type_name: &str) -> Result<String, SchemaError> {
    let root = interface(type_name).ok_or_else(|| SchemaError::UnknownType {
        name: type_name.to_string(),
        needed_by: None,
        known: known_types(),
    })?;
    let mut out = String::from(root.text);
    let mut seen = BTreeSet::new();
    append_dependencies(root, &mut seen, &mut out)?;
    Ok(out)
}

fn append_dependencies(
    iface: &Interface,
    seen: &mut BTreeSet<String>,
    out: &mut String,
) -> Result<(), SchemaError> {
    for dep in dependencies(iface)? {
        if !seen.insert(dep.clone()) {
            continue;
        }
        let dep_iface = interface(&dep).ok_or_else(|| SchemaError::UnknownType {
            name: dep.clone(),
            needed_by: Some(format!("{}/msg/{}", iface.package, iface.name)),
            known: known_types(),
        })?;
        // rosbag2 appends "\n" + delimiter after each definition, whose
        // text ends with its own newline: a blank line before the `=`s.
        out.push('\n');
        out.push_str(DELIMITER);
        out.push_str("\nMSG: ");
        out.push_str(&dep);
        out.push('\n');
        out.push_str(dep_iface.text);
        append_dependencies(dep_iface, seen, out)?;
    }
    Ok(())
}

/// `type_description_interfaces/msg/FieldType` number of a `.msg` base type.
fn field_type_id(f: &FieldDef) -> u8 {
    match (f.base_type.as_str(), f.string_bound) {
        ("int8", _) => 2,
        ("uint8" | "char", _) => 3,
        ("int16", _) => 4,
        ("uint16", _) => 5,
        ("int32", _) => 6,
        ("uint32", _) => 7,
        ("int64", _) => 8,
        ("uint64", _) => 9,
        ("float32", _) => 10,
        ("float64", _) => 11,
        ("bool", _) => 15,
        ("byte", _) => 16,
        ("string", 0) => 17,
        ("wstring", 0) => 18,
        ("string", _) => 21,
        ("wstring", _) => 22,
        _ => 1, // a nested message type
    }
}

/// `pkg/Type` to `pkg/msg/Type`.
fn full_name(name: &str) -> String {
    match split_type_name(name) {
        Some((pkg, ty)) => format!("{pkg}/msg/{ty}"),
        None => name.to_string(),
    }
}

/// JSON string literal (type and field names are ASCII identifiers; quotes
/// and backslashes are escaped all the same).
fn json_string(s: &str) -> String {
    let mut out = String::with_capacity(s.len() + 2);
    out.push('"');
    for c in s.chars() {
        match c {
            '"' => out.push_str("\\\""),
            '\\' => out.push_str("\\\\"),
            c if c.is_ascii() && !c.is_ascii_control() => out.push(c),
            c => out.push_str(&format!("\\u{:04x}", c as u32)),
        }
    }
    out.push('"');
    out
}

/// The type description of one type, as a JSON object.
fn description_json(iface: &Interface) -> Result<String, SchemaError> {
    let type_name = format!("{}/msg/{}", iface.package, iface.name);
    let fields: Vec<FieldDef> = parse_fields(iface.package, &type_name, iface.text)?
        .into_iter()
        .filter(|f| !f.is_constant)
        .collect();
    let mut parts = Vec::new();
    for f in &fields {
        let (offset, capacity) = match f.repeat {
            Repeat::Single => (0, 0),
            Repeat::Array(n) => (48, n),
            Repeat::BoundedSequence(n) => (96, n),
            Repeat::Sequence => (144, 0),
        };
        let base = field_type_id(f);
        let nested = if base == 1 {
            full_name(&f.base_type)
        } else {
            String::new()
        };
        parts.push(format!(
            "{{\"name\": {}, \"type\": {{\"type_id\": {}, \"capacity\": {capacity}, \
             \"string_capacity\": {}, \"nested_type_name\": {}}}}}",
            json_string(&f.name),
            u32::from(base) + offset,
            f.string_bound,
            json_string(&nested)
        ));
    }
    if parts.is_empty() {
        // An empty message has one placeholder member (as rosidl adds).
        parts.push(
            "{\"name\": \"structure_needs_at_least_one_member\", \"type\": {\"type_id\": 3, \
             \"capacity\": 0, \"string_capacity\": 0, \"nested_type_name\": \"\"}}"
                .to_string(),
        );
    }
    Ok(format!(
        "{{\"type_name\": {}, \"fields\": [{}]}}",
        json_string(&type_name),
        parts.join(", ")
    ))
}

/// The REP-2011 hash `RIHS01_<64 hex digits>` of `type_name` (see the
/// module docs).
pub fn rihs01_type_hash(type_name: &str) -> Result<String, SchemaError> {
    use sha2::{Digest, Sha256};
    let unknown = |name: &str, needed_by: Option<String>| SchemaError::UnknownType {
        name: name.to_string(),
        needed_by,
        known: known_types(),
    };
    let root = interface(type_name).ok_or_else(|| unknown(type_name, None))?;
    // Every referenced type, transitively, by its full name (sorted).
    let mut referenced = std::collections::BTreeMap::new();
    let mut pending = vec![root];
    while let Some(iface) = pending.pop() {
        for dep in dependencies(iface)? {
            let dep_iface = interface(&dep).ok_or_else(|| {
                unknown(&dep, Some(format!("{}/msg/{}", iface.package, iface.name)))
            })?;
            if referenced.insert(full_name(&dep), dep_iface).is_none() {
                pending.push(dep_iface);
            }
        }
    }
    let referenced: Vec<String> = referenced
        .values()
        .map(|i| description_json(i))
        .collect::<Result<_, _>>()?;
    let json = format!(
        "{{\"type_description\": {}, \"referenced_type_descriptions\": [{}]}}",
        description_json(root)?,
        referenced.join(", ")
    );
    let digest = Sha256::digest(json.as_bytes());
    let hex: String = digest.iter().map(|b| format!("{b:02x}")).collect();
    Ok(format!("RIHS01_{hex}"))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_embedded_type_has_a_complete_schema() {
        for i in INTERFACES {
            let name = format!("{}/msg/{}", i.package, i.name);
            let text = ros2msg_schema(&name).unwrap();
            assert!(text.starts_with(i.text), "{name}");
        }
    }

    #[test]
    fn path_schema_lists_each_dependency_once_depth_first() {
        let text = ros2msg_schema("nav_msgs/msg/Path").unwrap();
        let order: Vec<&str> = text
            .lines()
            .filter_map(|l| l.strip_prefix("MSG: "))
            .collect();
        // Path -> {geometry_msgs/PoseStamped, std_msgs/Header}; PoseStamped
        // -> {Pose, Header (seen)}; Pose -> {Point, Quaternion}; Header ->
        // {Time}.
        assert_eq!(
            order,
            [
                "geometry_msgs/PoseStamped",
                "geometry_msgs/Pose",
                "geometry_msgs/Point",
                "geometry_msgs/Quaternion",
                "std_msgs/Header",
                "builtin_interfaces/Time",
            ]
        );
        for block in text.split(DELIMITER).skip(1) {
            assert!(block.starts_with("\nMSG: "), "{block:?}");
        }
        // The blank line rosbag2 leaves before each delimiter.
        assert_eq!(
            text.matches(&format!("\n\n{DELIMITER}\nMSG: ")).count(),
            6,
            "{text}"
        );
        assert_eq!(text.matches(DELIMITER).count(), 6);
    }

    #[test]
    fn header_and_same_package_names_resolve() {
        let f = parse_fields("geometry_msgs", "x", "Header h\nPoint p\nstd_msgs/msg/Float64[3] a\nstring<=5 s\nint32[<=2] b\nuint8 C=3 # c\nfloat64 w 1\n").unwrap();
        let types: Vec<_> = f
            .iter()
            .map(|f| (f.base_type.as_str(), f.repeat, f.is_constant))
            .collect();
        assert_eq!(
            types,
            [
                ("std_msgs/Header", Repeat::Single, false),
                ("geometry_msgs/Point", Repeat::Single, false),
                ("std_msgs/Float64", Repeat::Array(3), false),
                ("string", Repeat::Single, false),
                ("int32", Repeat::BoundedSequence(2), false),
                ("uint8", Repeat::Single, true),
                ("float64", Repeat::Single, false),
            ]
        );
    }

    #[test]
    fn unknown_type_names_the_type_and_the_known_ones() {
        let e = ros2msg_schema("sensor_msgs/msg/Imu").unwrap_err();
        let msg = e.to_string();
        assert!(
            msg.contains("sensor_msgs/msg/Imu") && msg.contains("nav_msgs/msg/Path"),
            "{msg}"
        );
    }

    #[test]
    fn type_hashes_are_the_published_ones() {
        // The values ROS 2 Jazzy's rosidl gives these types (its
        // `std_msgs`/`geometry_msgs` packages; equal to what rosbags
        // 0.11.9's independent `hash_rihs01` computes, which
        // tests/external_readers.py checks for every recorded type).
        assert_eq!(
            rihs01_type_hash("std_msgs/msg/Float64").unwrap(),
            "RIHS01_705ba9c3d1a09df43737eb67095534de36fd426c0587779bda2bc51fe790182a"
        );
        assert_eq!(
            rihs01_type_hash("geometry_msgs/msg/PoseStamped").unwrap(),
            "RIHS01_10f3786d7d40fd2b54367835614bff85d4ad3b5dab62bf8bca0cc232d73b4cd8"
        );
        // rosbags 0.11.9's built-in ROS 2 Jazzy type store
        // (`get_typestore(Stores.ROS2_JAZZY).hash_rihs01(name)`), an
        // independent definition of these types.
        for (name, hash) in [
            (
                "sensor_msgs/msg/JointState",
                "RIHS01_a13ee3a330e346c9d87b5aa18d24e11690752bd33a0350f11c5882bc9179260e",
            ),
            (
                "visualization_msgs/msg/MarkerArray",
                "RIHS01_86cb8800b6fb05b5eff1abd7a56f62a5641d3ae9a1c29e78e67e704f1d067dcf",
            ),
            (
                "diagnostic_msgs/msg/DiagnosticArray",
                "RIHS01_5a8a36efb05fb25070fa0fb3810290c0e6cd4862b54a8fb975a1ee8dc55a333e",
            ),
            (
                "tf2_msgs/msg/TFMessage",
                "RIHS01_e369d0f05a23ae52508854b66f6aa0437f3449d652e8cbf22d5abe85d020f087",
            ),
        ] {
            assert_eq!(rihs01_type_hash(name).unwrap(), hash, "{name}");
        }
        let unknown = rihs01_type_hash("std_msgs/msg/Nope").unwrap_err();
        assert!(matches!(unknown, SchemaError::UnknownType { .. }));
    }
}
