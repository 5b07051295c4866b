//! The ROS 2 command-line arguments the node understands.
//!
//! A subset of the rcl argument syntax (`ros2 run pkg exe --ros-args ...`):
//!
//! * `--ros-args` opens a ROS section, `--` closes it; several sections may
//!   appear.
//! * `-r FROM:=TO` / `--remap FROM:=TO`: `__ns:=/sat1` sets the namespace,
//!   `__node:=boom2` (or `__name:=`) the node name, any other `FROM:=TO`
//!   remaps a topic name (compared after both are resolved against the
//!   namespace). A `NODE:` prefix limits a rule to the node of that name.
//! * `-p NAME:=VALUE` / `--param NAME:=VALUE`: a node parameter; the value is
//!   read as YAML scalars are (`true`/`false`, integer, float, otherwise a
//!   string, optionally quoted).
//! * `--log-level LEVEL` (`debug`, `info`, `warn`, `error`, `fatal`), with an
//!   optional `NAME:=` prefix, sets the lowest level sent to `/rosout`.
//!
//! * `--params-file FILE`: a ROS 2 parameter file (`/**:` or the node's
//!   name, `ros__parameters:`), read by [`super::params_file`]; `-p` wins.
//!
//! Everything else inside a ROS section (`--enclave`,
//! unknown flags) is refused with an error that names it: silently ignoring
//! an argument the user believes is in force is worse than refusing to start.

use std::fmt;

/// A parameter value as given with `-p`.
#[derive(Debug, Clone, PartialEq)]
pub enum ParamValue {
    Bool(bool),
    Integer(i64),
    Double(f64),
    String(String),
}

impl ParamValue {
    /// Reads a `-p` value the way rcl does (YAML scalar rules, simplified).
    pub fn parse(text: &str) -> ParamValue {
        let t = text.trim();
        match t {
            "true" | "True" | "TRUE" => return ParamValue::Bool(true),
            "false" | "False" | "FALSE" => return ParamValue::Bool(false),
            _ => {}
        }
        if let Ok(i) = t.parse::<i64>() {
            return ParamValue::Integer(i);
        }
        // Rust's float parser also takes `inf` and `nan`; YAML spells them `.inf`.
        let numeric = t.chars().all(|c| c.is_ascii_digit() || "+-.eE".contains(c));
        if numeric {
            if let Ok(x) = t.parse::<f64>() {
                return ParamValue::Double(x);
            }
        }
        match t {
            ".inf" | "+.inf" => return ParamValue::Double(f64::INFINITY),
            "-.inf" => return ParamValue::Double(f64::NEG_INFINITY),
            ".nan" | ".NaN" => return ParamValue::Double(f64::NAN),
            _ => {}
        }
        let unquoted = t
            .strip_prefix('"')
            .and_then(|s| s.strip_suffix('"'))
            .or_else(|| t.strip_prefix('\'').and_then(|s| s.strip_suffix('\'')))
            .unwrap_or(t);
        ParamValue::String(unquoted.to_owned())
    }

    /// The value as a float, if it is a number.
    pub fn as_f64(&self) -> Option<f64> {
        match self {
            ParamValue::Integer(i) => Some(*i as f64),
            ParamValue::Double(x) => Some(*x),
            _ => None,
        }
    }

    pub fn type_name(&self) -> &'static str {
        match self {
            ParamValue::Bool(_) => "bool",
            ParamValue::Integer(_) => "integer",
            ParamValue::Double(_) => "double",
            ParamValue::String(_) => "string",
        }
    }
}

impl fmt::Display for ParamValue {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ParamValue::Bool(b) => write!(f, "{b}"),
            ParamValue::Integer(i) => write!(f, "{i}"),
            ParamValue::Double(x) => write!(f, "{x}"),
            ParamValue::String(s) => write!(f, "{s:?}"),
        }
    }
}

/// Lowest level of messages sent to `/rosout`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Default)]
pub enum LogLevel {
    Debug,
    #[default]
    Info,
    Warn,
    Error,
    Fatal,
}

/// The parsed ROS sections of the command line.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct RosArgs {
    /// `__ns:=`, if given (always absolute, no trailing slash except "/").
    pub namespace: Option<String>,
    /// `__node:=` / `__name:=`, if given.
    pub node_name: Option<String>,
    /// Topic remapping rules `FROM:=TO`, in command-line order.
    pub remaps: Vec<Remap>,
    /// `-p NAME:=VALUE`, in command-line order (a later one wins).
    pub params: Vec<(String, ParamValue)>,
    pub log_level: Option<LogLevel>,
    /// `--params-file FILE`, in command-line order (read by
    /// [`super::params_file`]; `-p` wins over them).
    pub params_files: Vec<String>,
}

/// One `-r FROM:=TO` rule.
#[derive(Debug, Clone, PartialEq)]
pub struct Remap {
    /// `NODE:` prefix, if any: the rule applies only to that node name.
    pub node: Option<String>,
    pub from: String,
    pub to: String,
}

/// A ROS argument that is refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum RosArgsError {
    #[error("`{flag}` needs a value after it ({expected})")]
    MissingValue {
        flag: String,
        expected: &'static str,
    },
    #[error("`{flag} {value}` is not accepted: {accepted}")]
    BadValue {
        flag: String,
        value: String,
        accepted: String,
    },
    #[error(
        "`{0}` is not supported inside --ros-args; accepted: -r/--remap FROM:=TO, \
         -p/--param NAME:=VALUE, --params-file FILE, --log-level LEVEL, and `--` to end the \
         section"
    )]
    Unsupported(String),
    #[error("`{0}` appears outside a --ros-args section; ROS arguments go after `--ros-args`")]
    Stray(String),
}

/// Checks a namespace (`/a/b`) or node name (`boom2`) token by the ROS 2
/// naming rules; returns what would be accepted on failure.
fn check_token(token: &str) -> Result<(), &'static str> {
    let mut chars = token.chars();
    match chars.next() {
        None => Err("a non-empty name"),
        Some(c) if !(c.is_ascii_alphabetic() || c == '_') => {
            Err("a name starting with a letter or `_`")
        }
        _ if !token.chars().all(|c| c.is_ascii_alphanumeric() || c == '_') => {
            Err("letters, digits and `_` only")
        }
        _ if token.contains("__") => Err("no repeated `_`"),
        _ => Ok(()),
    }
}

fn check_namespace(ns: &str) -> Result<String, String> {
    let body = ns.strip_prefix('/').unwrap_or(ns);
    if body.is_empty() {
        return Ok("/".into());
    }
    for tok in body.split('/') {
        if tok.is_empty() {
            return Err(
                "a namespace like /sat1 or /fleet/sat1 (no repeated or trailing `/`)".into(),
            );
        }
        check_token(tok).map_err(|e| format!("a namespace like /sat1 whose parts have {e}"))?;
    }
    Ok(format!("/{body}"))
}

/// Resolves a topic name against a namespace: absolute names are kept,
/// relative ones are put under the namespace, `~` under the node.
pub fn resolve_name(name: &str, namespace: &str, node_name: &str) -> String {
    let ns = namespace.trim_end_matches('/');
    if let Some(rest) = name.strip_prefix("~/") {
        format!("{ns}/{node_name}/{rest}")
    } else if name == "~" {
        format!("{ns}/{node_name}")
    } else if name.starts_with('/') {
        name.to_owned()
    } else {
        format!("{ns}/{name}")
    }
}

impl RosArgs {
    /// Parses the arguments that follow the subcommand's own flags. Words
    /// outside a `--ros-args` section are refused (clap has consumed the
    /// subcommand's flags before this is called).
    pub fn parse<S: AsRef<str>>(args: &[S]) -> Result<RosArgs, RosArgsError> {
        let mut out = RosArgs::default();
        let mut in_ros = false;
        let mut it = args.iter().map(AsRef::as_ref);
        while let Some(arg) = it.next() {
            if arg == "--ros-args" {
                in_ros = true;
                continue;
            }
            if !in_ros {
                return Err(RosArgsError::Stray(arg.to_owned()));
            }
            // The value after `arg`, or what it needed.
            let mut value = |expected: &'static str| {
                it.next().ok_or_else(|| RosArgsError::MissingValue {
                    flag: arg.to_owned(),
                    expected,
                })
            };
            let bad = |value: &str, accepted: &str| RosArgsError::BadValue {
                flag: arg.to_owned(),
                value: value.to_owned(),
                accepted: accepted.to_owned(),
            };
            match arg {
                "--" => in_ros = false,
                "-r" | "--remap" => {
                    let v = value("FROM:=TO, e.g. __ns:=/sat1")?;
                    out.add_remap(arg, v)?;
                }
                "-p" | "--param" => {
                    let v = value("NAME:=VALUE, e.g. publish_rate:=20.0")?;
                    let (name, text) = v.split_once(":=").ok_or_else(|| bad(v, "NAME:=VALUE"))?;
                    // rcl allows a `node:` prefix on parameters too.
                    let name = name.rsplit_once(':').map_or(name, |(_, n)| n);
                    if name.is_empty() {
                        return Err(bad(v, "a non-empty parameter name before `:=`"));
                    }
                    out.params.push((name.to_owned(), ParamValue::parse(text)));
                }
                "--params-file" => {
                    let v = value("a ROS 2 parameter file, e.g. params.yaml")?;
                    out.params_files.push(v.to_owned());
                }
                "--log-level" => {
                    const LEVELS: &str = "one of debug, info, warn, error, fatal";
                    let v = value(LEVELS)?;
                    let level = v.rsplit_once(":=").map_or(v, |(_, l)| l);
                    out.log_level = Some(match level.to_ascii_lowercase().as_str() {
                        "debug" => LogLevel::Debug,
                        "info" => LogLevel::Info,
                        "warn" | "warning" => LogLevel::Warn,
                        "error" => LogLevel::Error,
                        "fatal" => LogLevel::Fatal,
                        _ => return Err(bad(v, LEVELS)),
                    });
                }
                other => return Err(RosArgsError::Unsupported(other.to_owned())),
            }
        }
        Ok(out)
    }

    fn add_remap(&mut self, flag: &str, rule: &str) -> Result<(), RosArgsError> {
        let bad = |accepted: String| RosArgsError::BadValue {
            flag: flag.to_owned(),
            value: rule.to_owned(),
            accepted,
        };
        let (lhs, to) = rule
            .split_once(":=")
            .ok_or_else(|| bad("FROM:=TO, e.g. __ns:=/sat1 or /boom/tip_pose:=/tip".into()))?;
        // `node:from` (but not `/a:b`, which has no colon before the slash).
        let (node, from) = match lhs.split_once(':') {
            Some((n, f)) if !n.contains('/') => (Some(n.to_owned()), f),
            _ => (None, lhs),
        };
        if to.is_empty() || from.is_empty() {
            return Err(bad("FROM:=TO with both sides non-empty".into()));
        }
        match from {
            "__ns" => {
                let ns = check_namespace(to).map_err(bad)?;
                self.namespace = Some(ns);
            }
            "__node" | "__name" => {
                check_token(to).map_err(|e| bad(format!("a node name with {e}")))?;
                self.node_name = Some(to.to_owned());
            }
            _ if from.starts_with("__") => {
                return Err(bad("__ns:=NAMESPACE, __node:=NAME, or a topic remap".into()));
            }
            _ => {
                for (side, name) in [("FROM", from), ("TO", to)] {
                    let ok = name
                        .trim_start_matches(['/', '~'])
                        .split('/')
                        .all(|t| check_token(t).is_ok());
                    if !ok {
                        return Err(bad(format!(
                            "{side} a topic name like /boom/tip_pose or boom/tip_pose"
                        )));
                    }
                }
                self.remaps.push(Remap {
                    node,
                    from: from.to_owned(),
                    to: to.to_owned(),
                });
            }
        }
        Ok(())
    }

    /// The fully resolved name of a topic the node uses, after the remapping
    /// rules: `name` as written in the node (e.g. `boom/tip_pose`).
    pub fn resolve_topic(&self, name: &str, namespace: &str, node_name: &str) -> String {
        let resolved = resolve_name(name, namespace, node_name);
        let mut out = resolved.clone();
        for r in &self.remaps {
            if r.node.as_deref().is_some_and(|n| n != node_name) {
                continue;
            }
            if resolve_name(&r.from, namespace, node_name) == resolved {
                out = resolve_name(&r.to, namespace, node_name);
            }
        }
        out
    }

    /// The last `-p` value given for `name`.
    pub fn param(&self, name: &str) -> Option<&ParamValue> {
        self.params
            .iter()
            .rev()
            .find(|(n, _)| n == name)
            .map(|(_, v)| v)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn namespace_node_name_and_params_are_read() {
        let a = RosArgs::parse(&[
            "--ros-args",
            "-r",
            "__ns:=/sat1",
            "-r",
            "__node:=boom2",
            "-p",
            "publish_rate:=20.0",
            "-p",
            "real_time_factor:=0",
            "-p",
            "record:=run.mcap",
            "-p",
            "verbose:=true",
        ])
        .unwrap();
        assert_eq!(a.namespace.as_deref(), Some("/sat1"));
        assert_eq!(a.node_name.as_deref(), Some("boom2"));
        assert_eq!(a.param("publish_rate"), Some(&ParamValue::Double(20.0)));
        assert_eq!(a.param("real_time_factor"), Some(&ParamValue::Integer(0)));
        assert_eq!(
            a.param("record"),
            Some(&ParamValue::String("run.mcap".into()))
        );
        assert_eq!(a.param("verbose"), Some(&ParamValue::Bool(true)));
    }

    #[test]
    fn relative_namespace_is_made_absolute() {
        let a = RosArgs::parse(&["--ros-args", "-r", "__ns:=fleet/sat1"]).unwrap();
        assert_eq!(a.namespace.as_deref(), Some("/fleet/sat1"));
    }

    #[test]
    fn bad_namespace_names_the_argument() {
        let e = RosArgs::parse(&["--ros-args", "-r", "__ns:=/sat-1"]).unwrap_err();
        let msg = e.to_string();
        assert!(msg.contains("__ns:=/sat-1"), "{msg}");
        let e = RosArgs::parse(&["--ros-args", "-r", "__node:=9boom"]).unwrap_err();
        assert!(e.to_string().contains("__node:=9boom"), "{e}");
    }

    #[test]
    fn missing_values_and_unknown_flags_are_refused() {
        let e = RosArgs::parse(&["--ros-args", "-p"]).unwrap_err();
        assert!(matches!(e, RosArgsError::MissingValue { .. }), "{e}");
        let e = RosArgs::parse(&["--ros-args", "--enclave", "/x"]).unwrap_err();
        assert_eq!(e, RosArgsError::Unsupported("--enclave".into()));
        let a = RosArgs::parse(&["--ros-args", "--params-file", "x.yaml"]).unwrap();
        assert_eq!(a.params_files, ["x.yaml"]);
        let e = RosArgs::parse(&["--ros-args", "-p", "rate=3"]).unwrap_err();
        assert!(e.to_string().contains("rate=3"), "{e}");
        let e = RosArgs::parse(&["oops"]).unwrap_err();
        assert_eq!(e, RosArgsError::Stray("oops".into()));
    }

    /// The refusal of an unsupported argument listed what is accepted
    /// without `--params-file`, which is (the oracle: the arguments
    /// `parse` takes, each tried).
    #[test]
    fn an_unsupported_argument_is_refused_naming_every_accepted_one() {
        let e = RosArgs::parse(&["--ros-args", "--enclave", "/x"])
            .unwrap_err()
            .to_string();
        for accepted in [
            ["-r", "__ns:=/a"],
            ["--remap", "__ns:=/a"],
            ["-p", "a:=1"],
            ["--param", "a:=1"],
            ["--params-file", "p.yaml"],
            ["--log-level", "info"],
        ] {
            RosArgs::parse(&["--ros-args", accepted[0], accepted[1]]).unwrap();
            assert!(e.contains(accepted[0]), "{e} omits {}", accepted[0]);
        }
    }

    #[test]
    fn section_ends_at_double_dash() {
        let e = RosArgs::parse(&["--ros-args", "-p", "a:=1", "--", "-p"]).unwrap_err();
        assert_eq!(e, RosArgsError::Stray("-p".into()));
    }

    #[test]
    fn topic_remaps_resolve_against_the_namespace() {
        let a = RosArgs::parse(&[
            "--ros-args",
            "-r",
            "__ns:=/sat1",
            "-r",
            "boom/tip_pose:=/tip",
            "-r",
            "other:boom/state:=/nope",
        ])
        .unwrap();
        let ns = a.namespace.clone().unwrap();
        assert_eq!(a.resolve_topic("boom/tip_pose", &ns, "boom"), "/tip");
        assert_eq!(
            a.resolve_topic("boom/state", &ns, "boom"),
            "/sat1/boom/state"
        );
        assert_eq!(a.resolve_topic("/clock", &ns, "boom"), "/clock");
    }

    #[test]
    fn values_are_typed_like_yaml_scalars() {
        assert_eq!(ParamValue::parse("1e-3"), ParamValue::Double(1e-3));
        assert_eq!(ParamValue::parse("-2"), ParamValue::Integer(-2));
        assert_eq!(ParamValue::parse("'x y'"), ParamValue::String("x y".into()));
        assert_eq!(
            ParamValue::parse("boom.toml"),
            ParamValue::String("boom.toml".into())
        );
        assert_eq!(ParamValue::parse("1.5"), ParamValue::Double(1.5));
    }

    #[test]
    fn log_level_is_read() {
        let a = RosArgs::parse(&["--ros-args", "--log-level", "WARN"]).unwrap();
        assert_eq!(a.log_level, Some(LogLevel::Warn));
        assert!(RosArgs::parse(&["--ros-args", "--log-level", "loud"]).is_err());
    }
}
