//! The node's parameters in one table: [`PARAMETERS`], one row a
//! parameter, in declaration order (name, type, unit, what it accepts,
//! what it means, how it is given at start, where its value comes from,
//! and whether and how it changes while the node runs).
//!
//! Everything that speaks of a parameter reads it from here; this module
//! imports none of them:
//!
//! * the start-time settings ([`super`]): which names `-p` and a
//!   parameter file may set, their flags, the check of each value
//!   ([`Accepts`]), and the check of the configuration's values of the
//!   rows that mirror it ([`configuration_refusal`]);
//! * the parameter services (`crate::node::params`): the values declared, the
//!   check of a run-time set (the same [`Accepts`] as at start), what
//!   `describe_parameters` says (description, `FloatingPointRange`,
//!   read-only);
//! * the node's loop: an accepted run-time set becomes a typed
//!   [`ParameterChange`] by one lookup ([`change`]), the row's
//!   [`Applies::RunTime`];
//! * the live view's parameter list (`crate::node::params::live_parameters`);
//! * the README's parameter table ([`markdown_table`], held to the README
//!   by `tests/param_table.rs`).
//!
//! A row's [`Accepts`] is checked wherever its value enters: `-p`, a
//! parameter file or the flag for a row given that way ([`Given::RosArg`]);
//! the configuration (its file and `--set`) for a row that mirrors it
//! ([`Given::ConfigKey`]), after the configuration's own rules; and a
//! run-time set. A mirrored row the node adds nothing to accepts what the
//! configuration accepts ([`Accepts::Configuration`]).

use crate::core::{Params, MIN_GOAL_SPEED};
use crate::run::pace::REAL_TIME_FACTOR_RANGE;

/// The publication rates accepted [Hz of simulated time]. Below 0.01 Hz a
/// subscriber waits minutes of simulated time for a sample; above 10 kHz
/// the rate exceeds any time step the solver is run with, and a rate above
/// `1 / time_step` is in any case rounded down to every step.
pub const PUBLISH_RATE_RANGE: (f64, f64) = (0.01, 1.0e4);

/// The longest watchdog accepted [s of wall time]: a day. A longer one is
/// no watchdog; 0 says so.
pub const MAX_WATCHDOG_TIMEOUT: f64 = 86_400.0;

/// The fastest `deployment.max_speed` the node accepts \[m/s\]: the upper
/// end `describe_parameters` has stated since the limit became settable.
/// Every shipped configuration lies within it (the fastest, the paper's
/// examples, at 5 m/s).
pub const MAX_DRIVE_SPEED: f64 = 10.0;

/// The slowest `deployment.max_acceleration` the node accepts \[m/s^2\]. A
/// cancelled goal brakes at it: from [`MAX_DRIVE_SPEED`] it stops within
/// three hours, the bound [`MIN_GOAL_SPEED`] puts on a goal. There is no
/// upper end but the configuration's (finite): the paper's examples
/// approximate a prescribed speed with 10^4 m/s^2.
pub const MIN_DRIVE_ACCELERATION: f64 = 1e-3;

/// The type of a parameter (its `rcl_interfaces/ParameterType`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kind {
    Double,
    Bool,
    String,
}

impl Kind {
    /// As `ros2 param describe` names it.
    pub fn name(self) -> &'static str {
        match self {
            Kind::Double => "double",
            Kind::Bool => "bool",
            Kind::String => "string",
        }
    }
}

/// The values a parameter accepts, at start and (if it changes at run
/// time) in a run-time set: the one statement of its range.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Accepts {
    /// A number in `[from, to]` (a `FloatingPointRange`).
    Range { from: f64, to: f64 },
    /// 0, or a number in `[from, to]`: a `FloatingPointRange` of
    /// `[0, to]` and the gap below `from` checked besides.
    ZeroOrRange { from: f64, to: f64 },
    /// A finite number >= `from` (a `FloatingPointRange` up to `f64::MAX`).
    AtLeast { from: f64 },
    /// A finite number > 0.
    Positive,
    /// A finite number >= 0.
    NonNegative,
    /// Any finite number.
    Finite,
    /// `true` or `false`.
    Bool,
    /// `false` only.
    False,
    /// A frame id tf2 accepts: letters, digits, `_` and `/`, no leading `/`.
    FrameId,
    /// A file path; empty: none.
    Path,
    /// What the boom's configuration accepts, checked when it is loaded.
    Configuration,
}

impl Accepts {
    /// The type of the values accepted.
    pub fn kind(self) -> Kind {
        match self {
            Accepts::Bool | Accepts::False => Kind::Bool,
            Accepts::FrameId | Accepts::Path => Kind::String,
            _ => Kind::Double,
        }
    }

    /// Whether a number is accepted (`false` for a row of another type).
    pub fn admits(self, x: f64) -> bool {
        let within = |from: f64, to: f64| x >= from && x <= to;
        x.is_finite()
            && match self {
                Accepts::Range { from, to } => within(from, to),
                Accepts::ZeroOrRange { from, to } => x == 0.0 || within(from, to),
                Accepts::AtLeast { from } => x >= from,
                Accepts::Positive => x > 0.0,
                Accepts::NonNegative => x >= 0.0,
                Accepts::Finite | Accepts::Configuration => true,
                _ => false,
            }
    }

    /// The inclusive range a `FloatingPointRange` can state, if any.
    pub fn floating_point_range(self) -> Option<(f64, f64)> {
        match self {
            Accepts::Range { from, to } => Some((from, to)),
            Accepts::ZeroOrRange { to, .. } => Some((0.0, to)),
            Accepts::AtLeast { from } => Some((from, f64::MAX)),
            _ => None,
        }
    }

    /// Whether a frame id is accepted ([`Accepts::FrameId`]).
    pub fn admits_frame_id(s: &str) -> bool {
        !s.is_empty()
            && !s.starts_with('/')
            && s.chars()
                .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '/')
    }

    /// A short form for the README's table.
    fn short(self) -> String {
        match self {
            Accepts::Range { from, to } => format!("[{from}, {to}]"),
            Accepts::ZeroOrRange { from, to } => format!("0 or [{from}, {to}]"),
            Accepts::AtLeast { from } => format!(">= {from}"),
            Accepts::Positive => "> 0".into(),
            Accepts::NonNegative => ">= 0".into(),
            Accepts::Finite => "finite".into(),
            Accepts::Bool => "true, false".into(),
            Accepts::False => "false".into(),
            Accepts::FrameId => "a tf2 frame id".into(),
            Accepts::Path => "a path".into(),
            Accepts::Configuration => "as the configuration".into(),
        }
    }
}

/// How a parameter is given at start.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Given {
    /// `boomsim node --config FILE`.
    ConfigFile,
    /// A key of the boom's configuration, `--set KEY=VALUE` (or the file).
    ConfigKey(&'static str),
    /// `--ros-args -p NAME:=VALUE`, a parameter file, or the flag (`-p`
    /// and the file win over the flag).
    RosArg { flag: Option<&'static str> },
}

/// Where the node's value of a parameter comes from.
#[derive(Debug, Clone, Copy)]
pub enum Value {
    /// The value the start-time settings resolved for it (`-p`, a file,
    /// the flag or the default; `NodeSettings::start_values`).
    Setting,
    /// The solver's time step.
    SolverTimeStep,
    /// The boom's configuration: the value of its key ([`Given::ConfigKey`]).
    Config,
    /// Declared by ros2-client's parameter store itself (`use_sim_time`),
    /// always `false` here.
    RosClient,
}

/// A run-time change of a parameter, typed, as the node's loop applies it
/// (from the next step on).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ParameterChange {
    /// `publish_rate` [Hz of simulated time].
    PublishRate(f64),
    /// `real_time_factor` (0: as fast as possible).
    RealTimeFactor(f64),
    /// `watchdog_timeout` [s of wall time] (0: off).
    WatchdogTimeout(f64),
    /// `deployment.max_speed` \[m/s\].
    MaxSpeed(f64),
    /// `deployment.max_acceleration` \[m/s^2\].
    MaxAcceleration(f64),
}

impl ParameterChange {
    /// What the change does, as the README's table says it.
    pub fn effect(self) -> &'static str {
        match self {
            ParameterChange::PublishRate(_) => {
                "publication every round(1 / (rate time_step)) steps (at least 1)"
            }
            ParameterChange::RealTimeFactor(_) => "the pace, counted again from the change",
            ParameterChange::WatchdogTimeout(_) => {
                "the watchdog's timeout, counted again from the change"
            }
            ParameterChange::MaxSpeed(_) | ParameterChange::MaxAcceleration(_) => {
                "the drive's limit in the core (`Simulation::set_drive_limits`)"
            }
        }
    }
}

/// Whether and how a parameter changes while the node runs.
#[derive(Debug, Clone, Copy)]
pub enum Applies {
    /// Fixed at start; a set that would change it is refused.
    ReadOnly,
    /// Settable (`ros2 param set`) within [`Parameter::accepts`]; an
    /// accepted value becomes this change.
    RunTime(fn(f64) -> ParameterChange),
}

/// One row of [`PARAMETERS`].
#[derive(Debug, Clone, Copy)]
pub struct Parameter {
    pub name: &'static str,
    /// SI unit ("" for none).
    pub unit: &'static str,
    pub accepts: Accepts,
    /// What a refusal says is accepted: `{from}` and `{to}` stand for the
    /// ends of the range of [`Parameter::accepts`].
    pub accepted: &'static str,
    /// What `ros2 param describe` says.
    pub description: &'static str,
    pub given: Given,
    pub value: Value,
    pub applies: Applies,
}

impl Parameter {
    pub fn kind(&self) -> Kind {
        self.accepts.kind()
    }

    /// Whether it can be set while the node runs.
    pub fn is_run_time(&self) -> bool {
        matches!(self.applies, Applies::RunTime(_))
    }

    /// What would be accepted, in words, with the numbers of the range.
    pub fn accepted(&self) -> String {
        let (from, to) = match self.accepts {
            Accepts::Range { from, to } | Accepts::ZeroOrRange { from, to } => (from, to),
            Accepts::AtLeast { from } => (from, f64::MAX),
            _ => (0.0, 0.0),
        };
        self.accepted
            .replace("{from}", &format!("{from:?}"))
            .replace("{to}", &format!("{to:?}"))
    }

    /// How it is given at start, as a refusal says it.
    pub fn how_to_set(&self) -> String {
        match self.given {
            Given::ConfigFile => "`boomsim node --config FILE`".to_owned(),
            Given::ConfigKey(key) => format!("`--set {key}=VALUE`"),
            Given::RosArg { .. } => format!("`--ros-args -p {}:=VALUE`", self.name),
        }
    }

    /// Whether `-p` and a parameter file may set it.
    pub fn is_ros_arg(&self) -> bool {
        matches!(self.given, Given::RosArg { .. })
    }
}

/// A parameter given at start with `-p`, a parameter file or `flag`.
const fn flag(flag: &'static str) -> Given {
    Given::RosArg { flag: Some(flag) }
}

/// The inclusive range `(from, to)`.
const fn range((from, to): (f64, f64)) -> Accepts {
    Accepts::Range { from, to }
}

/// A finite double given with `-p` or a parameter file, its value the
/// one the settings resolved, read-only: what the other rows start from.
const fn double(name: &'static str, unit: &'static str) -> Parameter {
    Parameter {
        name,
        unit,
        accepts: Accepts::Finite,
        accepted: "",
        description: "",
        given: Given::RosArg { flag: None },
        value: Value::Setting,
        applies: Applies::ReadOnly,
    }
}

/// A row that mirrors the configuration's `key` (its name too),
/// read-only unless made run-time.
const fn config(key: &'static str, unit: &'static str, description: &'static str) -> Parameter {
    Parameter {
        accepts: Accepts::Configuration,
        accepted: "what the configuration accepts",
        description,
        given: Given::ConfigKey(key),
        value: Value::Config,
        ..double(key, unit)
    }
}

/// The row of the guide exit's coordinate `$axis` in the parent frame.
macro_rules! mount_coordinate {
    ($axis:literal, $note:literal) => {
        Parameter {
            accepted: concat!("a finite ", $axis, " [m] in the parent frame"),
            description: concat!("guide exit in the parent frame, ", $axis, $note, " [m]"),
            ..double(concat!("mount_", $axis), "m")
        }
    };
}

/// Every parameter of the node, in declaration order.
pub const PARAMETERS: [Parameter; 19] = [
    Parameter {
        accepts: Accepts::Path,
        accepted: "a configuration file (`--config`)",
        description: "configuration file of the boom (empty: the embedded default)",
        given: Given::ConfigFile,
        ..double("config", "")
    },
    Parameter {
        accepts: range(PUBLISH_RATE_RANGE),
        accepted: "a rate from {from} to {to} Hz of simulated time",
        description: "publication rate in simulated time [Hz], rounded to whole steps",
        given: flag("--publish-rate"),
        applies: Applies::RunTime(ParameterChange::PublishRate),
        ..double("publish_rate", "Hz")
    },
    Parameter {
        accepts: Accepts::ZeroOrRange {
            from: REAL_TIME_FACTOR_RANGE.0,
            to: REAL_TIME_FACTOR_RANGE.1,
        },
        accepted: "0 (as fast as possible) or a factor from {from} to {to}",
        description: "simulated seconds per wall second (0 = as fast as possible; otherwise at \
                      least 0.001)",
        given: flag("--real-time-factor"),
        applies: Applies::RunTime(ParameterChange::RealTimeFactor),
        ..double("real_time_factor", "")
    },
    Parameter {
        accepts: range((0.0, MAX_WATCHDOG_TIMEOUT)),
        accepted: "a wall time from 0 (no watchdog) to {to} s (a day)",
        description: "wall seconds without a command before the commanded speed is set to 0 \
                      (0 = off)",
        given: flag("--watchdog-timeout"),
        applies: Applies::RunTime(ParameterChange::WatchdogTimeout),
        ..double("watchdog_timeout", "s")
    },
    Parameter {
        accepts: Accepts::Path,
        accepted: "a file path (a string)",
        description: "MCAP file the run is recorded to (empty: not recorded)",
        given: flag("--record"),
        ..double("record", "")
    },
    Parameter {
        accepts: Accepts::NonNegative,
        accepted: "a simulated time >= 0 in seconds (0 = run until stopped)",
        description: "simulated time at which the node stops by itself [s] (0 = never)",
        given: flag("--stop-time"),
        ..double("stop_time", "s")
    },
    Parameter {
        accepts: Accepts::Bool,
        accepted: "true or false",
        description: "the clock was held at its start until the first command",
        given: flag("--start-paused"),
        ..double("start_paused", "")
    },
    Parameter {
        accepts: Accepts::False,
        accepted: "false: the node is the clock (it publishes /clock)",
        description: "false: the node is the clock (it publishes /clock)",
        value: Value::RosClient,
        ..double("use_sim_time", "")
    },
    Parameter {
        accepts: Accepts::FrameId,
        accepted: "a tf2 frame id: a non-empty string of letters, digits and _ / (no leading /)",
        description: "parent frame of the static transform on /tf_static (REP 105 world frame)",
        ..double("parent_frame", "")
    },
    mount_coordinate!("x", ""),
    mount_coordinate!("y", ""),
    mount_coordinate!("z", " (up)"),
    Parameter {
        accepted: "a finite angle [rad]",
        description: "heading of the deploy direction about the parent's z [rad]",
        ..double("mount_yaw", "rad")
    },
    Parameter {
        accepts: Accepts::Positive,
        accepted: "a width > 0 in metres",
        description: "width of the beam's section drawn on /boom/markers [m]",
        ..double("section_width", "m")
    },
    Parameter {
        name: "time_step",
        value: Value::SolverTimeStep,
        ..config(
            "solver.time_step",
            "s",
            "solver time step [s] (solver.time_step)",
        )
    },
    config(
        "deployment.min_length",
        "m",
        "retraction stops at this deployed length [m]",
    ),
    config("deployment.max_length", "m", "full deployed length [m]"),
    Parameter {
        // A length goal's speed limit is at least MIN_GOAL_SPEED, and a
        // goal without one (0) takes this limit: below it a goal would
        // creep for ever (issue 22).
        accepts: range((MIN_GOAL_SPEED, MAX_DRIVE_SPEED)),
        accepted: "a speed from {from} to {to} m/s",
        applies: Applies::RunTime(ParameterChange::MaxSpeed),
        ..config(
            "deployment.max_speed",
            "m/s",
            "commands beyond this speed are clamped to it [m/s]",
        )
    },
    Parameter {
        accepts: Accepts::AtLeast {
            from: MIN_DRIVE_ACCELERATION,
        },
        accepted: "a finite acceleration of at least {from} m/s^2",
        applies: Applies::RunTime(ParameterChange::MaxAcceleration),
        ..config(
            "deployment.max_acceleration",
            "m/s^2",
            "the drive follows the command at most this fast [m/s^2]",
        )
    },
];

/// The row of a parameter.
pub fn row(name: &str) -> Option<&'static Parameter> {
    PARAMETERS.iter().find(|p| p.name == name)
}

/// The typed change an accepted run-time set of `name` to `value` makes:
/// the one lookup between a set and its effect (`None`: not a run-time
/// parameter).
pub fn change(name: &str, value: f64) -> Option<ParameterChange> {
    match row(name)?.applies {
        Applies::RunTime(change) => Some(change(value)),
        Applies::ReadOnly => None,
    }
}

/// The names `-p` and a parameter file may set, for a refusal.
pub fn ros_arg_names() -> String {
    let names: Vec<&str> = PARAMETERS
        .iter()
        .filter(|p| p.is_ros_arg())
        .map(|p| p.name)
        .collect();
    names.join(", ")
}

/// The configuration's values of the rows that mirror it (except the
/// time step, which the solver gives), each read by its key (a row whose
/// key the configuration does not hold as a number is left out, and so
/// not declared): what `crate::node::params::declared` takes as `extra`.
pub fn config_values(params: &Params) -> Vec<(&'static Parameter, f64)> {
    let config = serde_json::to_value(params).unwrap_or_default();
    PARAMETERS
        .iter()
        .filter_map(|p| match (p.value, p.given) {
            (Value::Config, Given::ConfigKey(key)) => {
                let value = config.pointer(&format!("/{}", key.replace('.', "/")))?;
                Some((p, value.as_f64()?))
            }
            _ => None,
        })
        .collect()
}

/// The first row that mirrors the configuration and does not accept its
/// value in `params` (the row and the value), if any: the node's check of
/// `--config` and `--set` beyond the configuration's own rules (issue 20:
/// `deployment.max_speed` was taken at any value above 0 at start while
/// `describe_parameters` stated, and a run-time set kept to, [0.001, 10]).
pub fn configuration_refusal(params: &Params) -> Option<(&'static Parameter, f64)> {
    config_values(params)
        .into_iter()
        .find(|(p, value)| !p.accepts.admits(*value))
}

/// The README's parameter table (markdown), one line a row.
pub fn markdown_table() -> String {
    let mut text = String::from(
        "| parameter | type | unit | accepts | given at start | while the node runs | meaning |\n\
         |---|---|---|---|---|---|---|\n",
    );
    for p in &PARAMETERS {
        let given = match p.given {
            Given::ConfigFile => "`--config FILE`".to_owned(),
            Given::ConfigKey(key) => format!("`--set {key}=`"),
            Given::RosArg { flag: Some(flag) } => format!("`-p`, file, `{flag}`"),
            Given::RosArg { flag: None } => "`-p`, file".to_owned(),
        };
        let runs = match p.applies {
            Applies::ReadOnly => "read-only".to_owned(),
            Applies::RunTime(change) => format!("settable: {}", change(0.0).effect()),
        };
        text.push_str(&format!(
            "| `{}` | {} | {} | {} | {given} | {runs} | {} |\n",
            p.name,
            p.kind().name(),
            p.unit,
            p.accepts.short(),
            p.description,
        ));
    }
    text
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Each row is consistent with itself: a refusal's words carry the
    /// numbers of its range, a run-time row has a range a
    /// `FloatingPointRange` can state (a double's), and the names are
    /// unique.
    #[test]
    fn every_row_says_what_it_checks() {
        for (i, p) in PARAMETERS.iter().enumerate() {
            assert!(
                !p.description.is_empty() && !p.accepted.is_empty(),
                "{}",
                p.name
            );
            if let Accepts::Range { .. } | Accepts::ZeroOrRange { .. } = p.accepts {
                assert!(p.accepted.contains("{to}"), "{}", p.name);
            }
            if p.is_run_time() {
                assert!(p.accepts.floating_point_range().is_some(), "{}", p.name);
                assert_eq!(p.kind(), Kind::Double, "{}", p.name);
            }
            assert!(
                PARAMETERS[..i].iter().all(|q| q.name != p.name),
                "{} twice",
                p.name
            );
        }
    }

    #[test]
    fn a_run_time_set_is_one_lookup_to_its_change() {
        assert_eq!(
            change("publish_rate", 10.0),
            Some(ParameterChange::PublishRate(10.0))
        );
        assert_eq!(
            change("deployment.max_acceleration", 0.5),
            Some(ParameterChange::MaxAcceleration(0.5))
        );
        assert_eq!(change("time_step", 1e-3), None);
        assert_eq!(change("nope", 1.0), None);
        let run_time: Vec<&str> = PARAMETERS
            .iter()
            .filter(|p| p.is_run_time())
            .map(|p| p.name)
            .collect();
        assert_eq!(
            run_time,
            [
                "publish_rate",
                "real_time_factor",
                "watchdog_timeout",
                "deployment.max_speed",
                "deployment.max_acceleration"
            ]
        );
    }
}
