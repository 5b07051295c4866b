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
//! a delimiter line of 80 `=`, a line `MSG: <package>/<Type>` and that
//! type's text. The dependencies of one type are visited in sorted order of
//! their names, as rosbag2 does (it collects them in an ordered set); the
//! order matters to no reader, but it makes the text stable.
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
    Interface {
        package: "boomsim_msgs",
        name: "BoomState",
        text: include_str!("../../msg/msg/BoomState.msg"),
    },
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
        // Bounded strings (`string<=10`) are strings.
        let base = base.split_once("<=").map(|(b, _)| b).unwrap_or(base);
        fields.push(FieldDef {
            name,
            base_type: resolve(base, package),
            repeat,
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
        if !out.ends_with('\n') {
            out.push('\n');
        }
        out.push_str(DELIMITER);
        out.push_str("\nMSG: ");
        out.push_str(&dep);
        out.push('\n');
        out.push_str(dep_iface.text);
        append_dependencies(dep_iface, seen, out)?;
    }
    Ok(())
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
}
