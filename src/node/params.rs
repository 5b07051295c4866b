//! The node's parameter services, answering from the one parameter table
//! ([`crate::settings::param_table`]), in both request layouts.
//!
//! Five parameters can be set while the node runs (`ros2 param set`),
//! the rows of the table that apply at run time, each within what its row
//! accepts (what `describe` gives as its `FloatingPointRange`, the same
//! check as at start); a value out of range or of another type is refused
//! with the reason. The others are read-only: fixed at start (`-p`, flags,
//! the configuration), and a `set` that changes one is refused saying how
//! to give it at start ([`check_set`]).
//!
//! ros2-client's built-in parameter services only understand the Fast DDS
//! request layout, and its `describe` gives neither descriptions nor
//! ranges, so the node turns them off and serves the six standard services
//! itself with [`ParamServers`], once per request layout (see
//! [`super::dds`] for the two mappings), answering from the same table;
//! sets go through the node's validator ([`check_set`]) either way, after
//! [`refuse_before_store`] (what ros2-client's store would take without
//! asking the validator: `use_sim_time`, and names over
//! [`MAX_PARAMETER_NAME_BYTES`]). No reply grows with the request
//! ([`MAX_NAMES_PER_REQUEST`]). `list_parameters` answers as rclcpp's
//! `NodeParameters::list_parameters` does ([`list`]: a prefix matches a
//! name equal to it or followed by `.`, `depth` counts the `.`s below it,
//! and the result names the prefixes of the names it gives).
//!
//! `set_parameters_atomically` is all or nothing: every parameter of the
//! request is judged first ([`judge_atomic_set`]: the rules of a single
//! set, [`refuse_before_store`], ros2-client's store and [`check_set`],
//! without side effects), and only if none is refused are they set, in
//! request order; a refusal sets none and its `SetParametersResult` names
//! the parameter and the reason. (rclpy's
//! `AsyncParameterClient.wait_for_services()` waits for all six services:
//! without this one it never returned.)

use ros2_client::{
    parameters::raw,
    rcl_interfaces::{
        DescribeParametersRequest, DescribeParametersResponse, GetParameterTypesRequest,
        GetParameterTypesResponse, GetParametersRequest, GetParametersResponse,
        ListParametersRequest, ListParametersResponse, ListParametersResult,
        SetParametersAtomicallyResponse, SetParametersRequest, SetParametersResponse,
    },
    Node, ParameterValue, Server, ServiceMapping, ServiceTypeName,
};

use super::endpoint::{server, DdsError};
use crate::live::LiveParameter;
use crate::settings::args::ParamValue;
use crate::settings::param_table::{self, Value, PARAMETERS};
use crate::settings::NodeSettings;

/// The longest parameter name a request may carry \[bytes\]. The node's own
/// names are at most 27 bytes (ROS 2 sets no limit); a reply echoes the
/// name (a set's reason, a descriptor), and a 100 kB name made a reply of
/// about 100 kB that RustDDS 0.15.1 did not deliver: that client got no
/// reply to any later request (issue 22; 60 kB went through). In a build
/// with debug assertions the sending participant's event loop thread was
/// seen to panic (`rtps/message.rs:87`, the serialized message longer than
/// its submessage headers say, a length field of 16 bits). Longer names are
/// refused with a reason that does not repeat them.
pub const MAX_PARAMETER_NAME_BYTES: usize = 256;

/// The most names (or parameters) one parameter request may carry. With
/// [`MAX_PARAMETER_NAME_BYTES`] this keeps every reply under 64 kB (a
/// descriptor is under 700 bytes), below the size at which replies were
/// lost; the node has 19 parameters.
pub const MAX_NAMES_PER_REQUEST: usize = 64;

/// Why a request naming `names` is refused whole (too many names), if it is.
fn request_refusal(names: usize) -> Option<String> {
    (names > MAX_NAMES_PER_REQUEST).then(|| {
        format!(
            "a request of {names} parameters is refused: at most {MAX_NAMES_PER_REQUEST} per \
             request (MAX_NAMES_PER_REQUEST); send them in several requests"
        )
    })
}

/// Why a name is refused before any lookup, if it is (over-long).
fn name_refusal(name: &str) -> Option<String> {
    (name.len() > MAX_PARAMETER_NAME_BYTES).then(|| {
        format!(
            "a parameter name of {} bytes is refused: names are at most \
             {MAX_PARAMETER_NAME_BYTES} bytes (MAX_PARAMETER_NAME_BYTES); this node's names are \
             listed by `ros2 param list`",
            name.len()
        )
    })
}

/// The checks ros2-client does not leave to the node's validator, made
/// before a set reaches its parameter store: an over-long name, and
/// `use_sim_time`, which the store takes itself (any boolean) before the
/// validator sees it. The node is the clock, so `use_sim_time` stays false
/// at run time as at start (issue 22: a run-time `true` was accepted).
pub fn refuse_before_store(name: &str, value: &ParameterValue) -> Option<String> {
    if let Some(refusal) = name_refusal(name) {
        return Some(refusal);
    }
    (name == "use_sim_time" && *value != ParameterValue::Boolean(false)).then(|| {
        format!(
            "parameter `use_sim_time` = {value:?} is refused: only false is accepted, the node \
             is the clock (it publishes /clock)"
        )
    })
}

/// The verdict on `ros2 param set NAME VALUE` while the node runs, given
/// the value in force: `Ok(Some(v))` a change to apply, `Ok(None)` the
/// value unchanged, `Err` the reason of a refusal (read-only, wrong type,
/// out of what its row accepts).
pub fn check_set(
    name: &str,
    value: &ParameterValue,
    current: Option<&ParameterValue>,
) -> Result<Option<f64>, String> {
    let Some(row) = param_table::row(name) else {
        return Err(format!("no parameter `{name}` on this node"));
    };
    if current == Some(value) {
        return Ok(None);
    }
    if !row.is_run_time() {
        return Err(format!(
            "parameter `{name}` is read-only while the node runs; restart it with {}",
            row.how_to_set()
        ));
    }
    // As rclcpp: a double parameter is not set from an integer (`ros2
    // param set /boom publish_rate 10.0`, not `10`).
    let v = match value {
        ParameterValue::Double(v) => *v,
        other => {
            return Err(format!(
                "parameter `{name}` is a double; {other:?} is not one (write e.g. 1.0, not 1)"
            ))
        }
    };
    if row.accepts.admits(v) {
        return Ok(Some(v));
    }
    match row.accepts.floating_point_range() {
        // Out of the range `describe` states.
        Some((from, to)) if !(v >= from && v <= to) && to < f64::MAX => Err(format!(
            "parameter `{name}` = {v} is out of its range [{from}, {to}]{}",
            if row.unit.is_empty() {
                String::new()
            } else {
                format!(" {}", row.unit)
            }
        )),
        // In the gap a FloatingPointRange cannot state (a real-time
        // factor between 0 and its least, as at start: a tiny factor
        // overflowed the pacing's wall-clock wait), or below a range with
        // no upper end: in the row's words.
        _ => Err(format!(
            "parameter `{name}` = {v:?} is not accepted: {}",
            row.accepted()
        )),
    }
}

/// The descriptor `ros2 param describe` gives (both layouts).
pub fn descriptor(name: &str, declared: Option<&ParameterValue>) -> raw::ParameterDescriptor {
    let row = param_table::row(name).filter(|_| declared.is_some());
    let range = row
        .filter(|r| r.is_run_time())
        .and_then(|r| r.accepts.floating_point_range());
    raw::ParameterDescriptor {
        name: name.to_owned(),
        r#type: declared.map_or(0, |v| v.to_parameter_type() as u8),
        description: row
            .map_or("no such parameter", |r| r.description)
            .to_owned(),
        additional_constraints: match (row, range) {
            // In the row's words: a range without an upper end is not
            // given as [from, 1.7976931348623157e308].
            (Some(r), Some(_)) => format!(
                "settable while the node runs: {}; at start with {}",
                r.accepted(),
                r.how_to_set()
            ),
            (Some(r), None) => format!(
                "read-only while the node runs: set it at start with {}",
                r.how_to_set()
            ),
            (None, _) => String::new(),
        },
        read_only: range.is_none(),
        dynamic_typing: false,
        floating_point_range: range
            .map(|(from_value, to_value)| raw::FloatingPointRange {
                from_value,
                to_value,
                step: 0.0,
            })
            .into_iter()
            .collect(),
        integer_range: Vec::new(),
    }
}

/// A value of the table as ros2-client holds it.
fn ros_value(value: ParamValue) -> ParameterValue {
    match value {
        ParamValue::Bool(b) => ParameterValue::Boolean(b),
        ParamValue::Integer(i) => ParameterValue::Integer(i),
        ParamValue::Double(x) => ParameterValue::Double(x),
        ParamValue::String(s) => ParameterValue::String(s),
    }
}

/// The node's declared parameters with their values, in the table's
/// order: the settings' start values, the solver's `time_step`, and the boom's
/// configuration from `extra` ([`config_parameters`]; a row missing there
/// is not declared). `use_sim_time` is left to ros2-client, which declares
/// it itself.
pub fn declared(
    s: &NodeSettings,
    time_step: f64,
    extra: &[(String, ParameterValue)],
) -> Vec<(String, ParameterValue)> {
    PARAMETERS
        .iter()
        .filter_map(|p| {
            let value = match p.value {
                Value::Setting => {
                    let (_, value) = s.start_values.iter().find(|(n, _)| *n == p.name)?;
                    ros_value(value.clone())
                }
                Value::SolverTimeStep => ParameterValue::Double(time_step),
                Value::Config => extra.iter().find(|(n, _)| n == p.name)?.1.clone(),
                Value::RosClient => return None,
            };
            Some((p.name.to_owned(), value))
        })
        .collect()
}

/// The configuration's values of the rows that mirror it: the `extra` of
/// [`declared`] (and of [`super::run`]).
pub fn config_parameters(params: &crate::core::Params) -> Vec<(String, ParameterValue)> {
    param_table::config_values(params)
        .into_iter()
        .map(|(row, v)| (row.name.to_owned(), ParameterValue::Double(v)))
        .collect()
}

/// The live view's parameter list of the node: the declared parameters,
/// then the configuration's keys (`config`, dotted) not declared under the
/// same name (`solver.time_step` stays beside `time_step`).
pub fn live_parameters(
    declared: &[(String, ParameterValue)],
    config: Vec<(String, LiveParameter)>,
) -> Vec<(String, LiveParameter)> {
    let mut list: Vec<(String, LiveParameter)> = declared
        .iter()
        .map(|(name, value)| {
            let live = match value {
                ParameterValue::Boolean(b) => LiveParameter::Bool(*b),
                ParameterValue::Integer(i) => LiveParameter::Integer(*i),
                ParameterValue::Double(x) => LiveParameter::Float(*x),
                ParameterValue::String(s) => LiveParameter::Text(s.clone()),
                other => LiveParameter::Text(format!("{other:?}")),
            };
            (name.clone(), live)
        })
        .collect();
    let declared_too = |key: &str| declared.iter().any(|(name, _)| name == key);
    list.extend(config.into_iter().filter(|(key, _)| !declared_too(key)));
    list
}

/// The answer to `list_parameters` over `names`, as rclcpp gives it
/// (`NodeParameters::list_parameters`): with no prefixes and depth 0
/// (`DEPTH_RECURSIVE`) every name; otherwise the names equal to a prefix
/// or under it (`prefix.`) with fewer than `depth` dots below it, or, with
/// no prefixes, the names with fewer than `depth` dots. `prefixes` holds,
/// once each, the part before the last dot of every name given.
pub fn list(names: Vec<String>, prefixes: &[String], depth: u64) -> ListParametersResult {
    const RECURSIVE: u64 = 0;
    let shallow = |rest: &str| depth == RECURSIVE || (rest.matches('.').count() as u64) < depth;
    let wanted = |name: &str| {
        if prefixes.is_empty() {
            return shallow(name);
        }
        prefixes.iter().any(|prefix| {
            name == prefix
                || name
                    .strip_prefix(prefix.as_str())
                    .and_then(|rest| rest.strip_prefix('.'))
                    .is_some_and(shallow)
        })
    };
    let mut result = ListParametersResult {
        names: Vec::new(),
        prefixes: Vec::new(),
    };
    for name in names.into_iter().filter(|n| wanted(n)) {
        if let Some((prefix, _)) = name.rsplit_once('.') {
            if !result.prefixes.iter().any(|p| p == prefix) {
                result.prefixes.push(prefix.to_owned());
            }
        }
        result.names.push(name);
    }
    result
}

/// The verdict on a `set_parameters_atomically` request: `Ok` if every
/// parameter would be accepted, given the values in force (`current`, `None`
/// for an undeclared name), else the first refusal, naming the parameter.
/// The rules are those a single set meets ([`refuse_before_store`];
/// ros2-client's store: declared, `use_sim_time` a boolean; then
/// [`check_set`]), judged for all before any is applied.
pub fn judge_atomic_set(
    parameters: &[(String, ParameterValue)],
    current: impl Fn(&str) -> Option<ParameterValue>,
) -> Result<(), String> {
    if let Some(refusal) = request_refusal(parameters.len()) {
        return Err(refusal);
    }
    for (name, value) in parameters {
        if let Some(refusal) = refuse_before_store(name, value) {
            return Err(refusal);
        }
        let Some(held) = current(name) else {
            return Err(format!("no parameter `{name}` on this node"));
        };
        let verdict = if name == "use_sim_time" {
            match value {
                ParameterValue::Boolean(_) => Ok(None),
                other => Err(format!(
                    "parameter `use_sim_time` is a boolean; {other:?} is not one"
                )),
            }
        } else {
            check_set(name, value, Some(&held))
        };
        verdict?;
    }
    Ok(())
}

/// Answers one `set_parameters_atomically` request on `node`: all set, or
/// none (see the module docs).
fn set_atomically(node: &Node, parameters: Vec<raw::Parameter>) -> raw::SetParametersResult {
    let parameters: Vec<(String, ParameterValue)> = parameters
        .into_iter()
        .map(|p| (p.name, ParameterValue::from(p.value)))
        .collect();
    if let Err(reason) = judge_atomic_set(&parameters, |n| node.get_parameter(n)) {
        return raw::SetParametersResult {
            successful: false,
            reason: format!(
                "{reason}; none of the {} parameters of this atomic set was set",
                parameters.len()
            ),
        };
    }
    for (name, value) in parameters {
        // Judged above by the same rules, so the node's validator accepts
        // it; a refusal here would be a bug in judge_atomic_set, said.
        if let Err(reason) = node.set_parameter(&name, value) {
            return raw::SetParametersResult {
                successful: false,
                reason: format!(
                    "parameter `{name}` refused after the atomic set was judged valid \
                     (the parameters before it were set): {reason}"
                ),
            };
        }
    }
    raw::SetParametersResult {
        successful: true,
        reason: String::new(),
    }
}

/// The parameter servers of one request layout.
pub struct ParamServers {
    get: Server<GetParametersRequest, GetParametersResponse>,
    types: Server<GetParameterTypesRequest, GetParameterTypesResponse>,
    list: Server<ListParametersRequest, ListParametersResponse>,
    describe: Server<DescribeParametersRequest, DescribeParametersResponse>,
    set: Server<SetParametersRequest, SetParametersResponse>,
    /// `set_parameters_atomically` (its request is a `SetParameters` one).
    set_atomically: Server<SetParametersRequest, SetParametersAtomicallyResponse>,
}

impl ParamServers {
    /// The six servers on the node `fq_name`'s parameter service topics,
    /// in the layout of `mapping`.
    pub fn open(
        node: &mut Node,
        fq_name: &str,
        mapping: ServiceMapping,
    ) -> Result<ParamServers, DdsError> {
        macro_rules! parameter_service {
            ($svc:literal, $ty:literal) => {
                server(
                    node,
                    mapping,
                    &format!("{fq_name}/{}", $svc),
                    &ServiceTypeName::new("rcl_interfaces", $ty),
                    "parameter service",
                )?
            };
        }
        Ok(ParamServers {
            get: parameter_service!("get_parameters", "GetParameters"),
            types: parameter_service!("get_parameter_types", "GetParameterTypes"),
            list: parameter_service!("list_parameters", "ListParameters"),
            describe: parameter_service!("describe_parameters", "DescribeParameters"),
            set: parameter_service!("set_parameters", "SetParameters"),
            set_atomically: parameter_service!(
                "set_parameters_atomically",
                "SetParametersAtomically"
            ),
        })
    }

    /// Answers pending requests from the node's declared parameters. A
    /// request beyond [`MAX_NAMES_PER_REQUEST`] gets an empty answer (a
    /// set: one refused result saying why); a name beyond
    /// [`MAX_PARAMETER_NAME_BYTES`] is no parameter (a set: refused with
    /// the reason). So no reply grows with what a client sends.
    pub fn serve(&self, node: &Node) {
        self.serve_reads(node);
        self.serve_sets(node);
    }

    /// Answers `get_parameters`, `get_parameter_types`, `list_parameters`
    /// and `describe_parameters`.
    fn serve_reads(&self, node: &Node) {
        // The names of a request, none if there are too many.
        fn bounded(names: &[String]) -> &[String] {
            match request_refusal(names.len()) {
                Some(_) => &[],
                None => names,
            }
        }
        answer(&self.get, |req| GetParametersResponse {
            values: bounded(&req.names)
                .iter()
                .map(|n| {
                    node.get_parameter(n)
                        .unwrap_or(ParameterValue::NotSet)
                        .into()
                })
                .collect(),
        });
        answer(&self.types, |req| GetParameterTypesResponse {
            values: bounded(&req.names)
                .iter()
                .map(|n| {
                    node.get_parameter(n)
                        .map_or(0, |v| v.to_parameter_type() as u8)
                })
                .collect(),
        });
        answer(&self.list, |req| ListParametersResponse {
            result: list(node.list_parameters(), &req.prefixes, req.depth),
        });
        answer(&self.describe, |req| DescribeParametersResponse {
            values: bounded(&req.names)
                .iter()
                .map(|n| match name_refusal(n) {
                    Some(refusal) => raw::ParameterDescriptor {
                        name: String::new(),
                        description: refusal,
                        ..descriptor("", None)
                    },
                    None => descriptor(n, node.get_parameter(n).as_ref()),
                })
                .collect(),
        });
    }

    /// Answers `set_parameters` and `set_parameters_atomically`. Sets go
    /// through the node's validator, as the built-in server does: a change
    /// is refused with the reason, an unchanged value accepted.
    fn serve_sets(&self, node: &Node) {
        answer(&self.set, |req| SetParametersResponse {
            results: match request_refusal(req.parameter.len()) {
                Some(reason) => vec![raw::SetParametersResult {
                    successful: false,
                    reason,
                }],
                None => req
                    .parameter
                    .into_iter()
                    .map(|p| set_one(node, p))
                    .collect(),
            },
        });
        answer(&self.set_atomically, |req| {
            SetParametersAtomicallyResponse {
                result: set_atomically(node, req.parameter),
            }
        });
    }
}

/// Answers every pending request of `server` with `reply`'s response (a
/// response that cannot be sent is the client's loss: it asks again).
fn answer<Q: ros2_client::Message + 'static, R: ros2_client::Message + 'static>(
    server: &Server<Q, R>,
    reply: impl Fn(Q) -> R,
) {
    while let Ok(Some((id, req))) = server.receive_request() {
        let _ = server.send_response(id, reply(req));
    }
}

/// One parameter of a set request, judged and, if accepted, stored.
fn set_one(node: &Node, p: raw::Parameter) -> raw::SetParametersResult {
    let value = ParameterValue::from(p.value);
    let verdict = match refuse_before_store(&p.name, &value) {
        Some(refusal) => Err(refusal),
        None => node.set_parameter(&p.name, value),
    };
    match verdict {
        Ok(()) => raw::SetParametersResult {
            successful: true,
            reason: String::new(),
        },
        Err(reason) => raw::SetParametersResult {
            successful: false,
            reason,
        },
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::settings::{MAX_WATCHDOG_TIMEOUT, PUBLISH_RATE_RANGE, REAL_TIME_FACTOR_RANGE};

    /// Issue 22: what ros2-client's store takes before the node's
    /// validator is refused here, with a reason that names what would be
    /// accepted and, for a long name, does not repeat it.
    #[test]
    fn use_sim_time_and_over_long_names_are_refused_before_the_store() {
        let t = ParameterValue::Boolean(true);
        let e = refuse_before_store("use_sim_time", &t).unwrap();
        assert!(e.contains("only false") && e.contains("/clock"), "{e}");
        assert_eq!(
            refuse_before_store("use_sim_time", &ParameterValue::Boolean(false)),
            None
        );
        let long = "p".repeat(100_000);
        let e = refuse_before_store(&long, &ParameterValue::Double(1.0)).unwrap();
        assert!(e.contains("100000 bytes") && e.len() < 300, "{e}");
        let at_limit = "p".repeat(MAX_PARAMETER_NAME_BYTES);
        assert_eq!(refuse_before_store(&at_limit, &t), None);
        assert!(PARAMETERS
            .iter()
            .all(|p| p.name.len() <= MAX_PARAMETER_NAME_BYTES));
        assert!(request_refusal(MAX_NAMES_PER_REQUEST).is_none());
        assert!(request_refusal(MAX_NAMES_PER_REQUEST + 1)
            .unwrap()
            .contains("MAX_NAMES_PER_REQUEST"));
    }

    /// The table is the one list: every parameter the node declares has a
    /// row, in declaration order, with the configuration's values where it
    /// mirrors it, and nothing else (`use_sim_time`, ros2-client's own, is
    /// the one row not declared here).
    #[test]
    fn every_declared_parameter_has_one_row() {
        let settings = NodeSettings::resolve(&Default::default(), &|_| None).unwrap();
        let loaded =
            crate::config::from_toml_str(crate::config::DEFAULT_TOML, "default", &[]).unwrap();
        let extra = config_parameters(&loaded.params);
        let declared = declared(&settings, 1e-3, &extra);
        let names: Vec<&str> = declared.iter().map(|(n, _)| n.as_str()).collect();
        let table: Vec<&str> = PARAMETERS
            .iter()
            .map(|p| p.name)
            .filter(|n| *n != "use_sim_time")
            .collect();
        assert_eq!(names, table);
        let value = |name: &str| declared.iter().find(|(n, _)| n == name).unwrap().1.clone();
        let d = &loaded.params.deployment;
        assert_eq!(
            value("deployment.max_speed"),
            ParameterValue::Double(d.max_speed)
        );
        assert_eq!(
            value("deployment.min_length"),
            ParameterValue::Double(d.min_length)
        );
        assert_eq!(value("time_step"), ParameterValue::Double(1e-3));
        assert_eq!(value("publish_rate"), ParameterValue::Double(50.0));
        let how = |name: &str| param_table::row(name).unwrap().how_to_set();
        assert_eq!(how("time_step"), "`--set solver.time_step=VALUE`");
        assert_eq!(how("publish_rate"), "`--ros-args -p publish_rate:=VALUE`");
        assert_eq!(how("config"), "`boomsim node --config FILE`");
    }

    /// `list_parameters` as rclcpp answers it (`NodeParameters::
    /// list_parameters`, rclcpp/src/rclcpp/node_interfaces/
    /// node_parameters.cpp): a prefix is a whole dotted component, `depth`
    /// counts the dots below the prefix, and the result's `prefixes` name
    /// the dotted groups. The node matched any leading characters (`mount`
    /// listed `mount_x`..`mount_yaw`), ignored `depth` and gave no
    /// prefixes.
    #[test]
    fn list_parameters_matches_prefixes_and_depth_as_rclcpp() {
        let names = || {
            [
                "publish_rate",
                "mount_x",
                "deployment.max_speed",
                "deployment.min_length",
                "a.b.c",
            ]
            .map(String::from)
            .to_vec()
        };
        let ask = |prefixes: &[&str], depth: u64| {
            let prefixes: Vec<String> = prefixes.iter().map(|p| p.to_string()).collect();
            list(names(), &prefixes, depth)
        };
        let all = ask(&[], 0);
        assert_eq!(all.names, names());
        assert_eq!(all.prefixes, ["deployment", "a.b"]);
        assert!(ask(&["mount"], 0).names.is_empty());
        assert!(ask(&["publish"], 0).names.is_empty());
        assert_eq!(ask(&["mount_x"], 0).names, ["mount_x"]);
        assert_eq!(
            ask(&["deployment"], 0).names,
            ["deployment.max_speed", "deployment.min_length"]
        );
        // depth 1: no dots below the prefix (or in the name, without one).
        assert_eq!(ask(&[], 1).names, ["publish_rate", "mount_x"]);
        assert_eq!(ask(&["a"], 1).names, Vec::<String>::new());
        assert_eq!(ask(&["a"], 2).names, ["a.b.c"]);
        assert_eq!(ask(&["a.b"], 1).names, ["a.b.c"]);
    }

    /// `ros2 param describe /boom use_sim_time` said "no such parameter":
    /// the parameter is declared (by ros2-client) but had no row.
    #[test]
    fn use_sim_time_is_described() {
        let d = descriptor("use_sim_time", Some(&ParameterValue::Boolean(false)));
        assert!(d.description.contains("the node is the clock"), "{d:?}");
        assert!(d.read_only && d.r#type == 1, "{d:?}");
        let nope = descriptor("nope", None);
        assert_eq!(nope.description, "no such parameter");
    }

    /// The live view lists what DDS declares, then the configuration's
    /// other keys, each name once.
    #[test]
    fn the_live_view_lists_the_declared_parameters_then_the_rest_of_the_configuration() {
        let declared = vec![
            ("publish_rate".to_owned(), ParameterValue::Double(50.0)),
            ("time_step".to_owned(), ParameterValue::Double(1e-3)),
            (
                "deployment.max_speed".to_owned(),
                ParameterValue::Double(0.2),
            ),
        ];
        let config = vec![
            ("solver.time_step".to_owned(), LiveParameter::Float(1e-3)),
            ("solver.elements".to_owned(), LiveParameter::Integer(24)),
            ("deployment.max_speed".to_owned(), LiveParameter::Float(0.2)),
        ];
        let names: Vec<String> = live_parameters(&declared, config)
            .into_iter()
            .map(|(n, _)| n)
            .collect();
        assert_eq!(
            names,
            [
                "publish_rate",
                "time_step",
                "deployment.max_speed",
                "solver.time_step",
                "solver.elements"
            ]
        );
    }

    /// Issue 20: `set_parameters_atomically` was not served at all (rclpy's
    /// `AsyncParameterClient` waited for it forever). All or nothing: one
    /// refused value (read-only, out of range, undeclared, a wrong type)
    /// refuses the whole request naming it, whatever its place; valid sets
    /// together are accepted.
    #[test]
    fn set_parameters_atomically_is_all_or_nothing() {
        let held = |n: &str| match n {
            "publish_rate" => Some(ParameterValue::Double(20.0)),
            "deployment.max_speed" => Some(ParameterValue::Double(0.2)),
            "time_step" => Some(ParameterValue::Double(1e-3)),
            "use_sim_time" => Some(ParameterValue::Boolean(false)),
            _ => None,
        };
        let d = |name: &str, v: f64| (name.to_owned(), ParameterValue::Double(v));
        let good = [d("publish_rate", 10.0), d("deployment.max_speed", 0.1)];
        assert_eq!(judge_atomic_set(&good, held), Ok(()));
        for bad in [
            d("deployment.max_speed", 50.0),
            d("time_step", 2e-3),
            d("nope", 1.0),
            ("publish_rate".to_owned(), ParameterValue::Integer(10)),
            ("use_sim_time".to_owned(), ParameterValue::Double(1.0)),
        ] {
            for at in 0..=good.len() {
                let mut request = good.to_vec();
                request.insert(at, bad.clone());
                let e = judge_atomic_set(&request, held).unwrap_err();
                assert!(e.contains(&format!("`{}`", bad.0)), "{e}");
            }
        }
        // An unchanged read-only value is no change, as in a single set.
        assert_eq!(judge_atomic_set(&[d("time_step", 1e-3)], held), Ok(()));
        // What a single set refuses before the store (issue 22), refused
        // here too: use_sim_time true, an over-long name (not repeated), a
        // request beyond MAX_NAMES_PER_REQUEST.
        let sim_time = ("use_sim_time".to_owned(), ParameterValue::Boolean(true));
        let e = judge_atomic_set(&[good[0].clone(), sim_time], held).unwrap_err();
        assert!(e.contains("only false"), "{e}");
        let long = d(&"p".repeat(100_000), 1.0);
        let e = judge_atomic_set(&[good[0].clone(), long], held).unwrap_err();
        assert!(
            e.contains("MAX_PARAMETER_NAME_BYTES") && e.len() < 300,
            "{e}"
        );
        let many = vec![good[0].clone(); MAX_NAMES_PER_REQUEST + 1];
        let e = judge_atomic_set(&many, held).unwrap_err();
        assert!(e.contains("MAX_NAMES_PER_REQUEST"), "{e}");
    }

    /// A run-time set obeys the same named limits as the start (issue 12:
    /// `real_time_factor` 1e-300 and `watchdog_timeout` 2e19 panicked
    /// converting to a wall-clock Duration; two tables had let them drift).
    #[test]
    fn run_time_sets_obey_the_start_time_limits() {
        let set = |name: &str, v: f64| check_set(name, &ParameterValue::Double(v), None);
        for (name, bad) in [
            ("real_time_factor", 1e-300),
            ("real_time_factor", 2e6),
            ("watchdog_timeout", 2e19),
            ("watchdog_timeout", MAX_WATCHDOG_TIMEOUT * 1.5),
            ("publish_rate", 1e-300),
            ("publish_rate", PUBLISH_RATE_RANGE.1 * 2.0),
        ] {
            let e = set(name, bad).unwrap_err();
            assert!(e.contains(name), "{e}");
        }
        for (name, good) in [
            ("real_time_factor", 0.0),
            ("real_time_factor", REAL_TIME_FACTOR_RANGE.0),
            ("real_time_factor", REAL_TIME_FACTOR_RANGE.1),
            ("watchdog_timeout", MAX_WATCHDOG_TIMEOUT),
            ("publish_rate", PUBLISH_RATE_RANGE.0),
        ] {
            assert_eq!(set(name, good), Ok(Some(good)), "{name} = {good}");
            // and the same value is accepted at start
            let r = crate::settings::NodeRequest {
                ros_args: vec![
                    "--ros-args".into(),
                    "-p".into(),
                    format!("{name}:={good:?}"),
                ],
                ..Default::default()
            };
            assert!(
                NodeSettings::resolve(&r, &|_| None).is_ok(),
                "{name} = {good} at start"
            );
        }
    }
}
