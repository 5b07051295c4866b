//! The settings of a ROS run, resolved before anything touches the
//! network, and the ROS conventions they are given in. No DDS here
//! (nothing of ros2-client): what the user asked for, checked, which the
//! two DDS applications read, the simulator node ([`crate::node`], behind
//! the `ros2` feature) and the player of recordings (`crate::publish`),
//! so that both resolve the same names the same way.
//!
//! * [`args`]: the `--ros-args` sections (remaps, `-p`, `--params-file`,
//!   `--log-level`) and ROS name resolution;
//! * [`params_file`]: the ROS 2 parameter file form of `--params-file`;
//! * [`param_table`]: the node's parameters in one table (name, type,
//!   unit, range, meaning, how given, how applied), which the settings,
//!   the node's parameter services, the live view and the README read;
//! * this module: the node's flags, `--ros-args` and the environment
//!   (`ROS_DOMAIN_ID`, `ROS_LOCALHOST_ONLY`,
//!   `ROS_AUTOMATIC_DISCOVERY_RANGE`) resolved into [`NodeSettings`] and
//!   [`Discovery`]: each parameter's value checked by its row of the
//!   table (which imports nothing of this module), and the
//!   configuration's values of the rows that mirror it by
//!   [`check_configuration`].

pub mod args;
pub mod param_table;
pub mod params_file;

use std::{path::PathBuf, time::Duration};

use crate::wire::{MarkerStyle, Mount, TopicNames};
pub use args::{LogLevel, ParamValue, RosArgs, RosArgsError};
use param_table::{Accepts, Given, Parameter};

/// What the command line asked for (flags of `boomsim node`; `None` = not
/// given, so a `-p` value or the default applies).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct NodeRequest {
    /// The configuration file, as given (`None`: the embedded default).
    pub config_source: String,
    pub record: Option<PathBuf>,
    pub publish_rate: Option<f64>,
    pub real_time_factor: Option<f64>,
    pub watchdog_timeout: Option<f64>,
    pub stop_time: Option<f64>,
    /// `--start-paused`: hold the clock until the first command.
    pub start_paused: bool,
    pub localhost_only: bool,
    /// `--network`: allow DDS discovery beyond loopback.
    pub network: bool,
    /// Everything after the subcommand's flags (`--ros-args ...`).
    pub ros_args: Vec<String>,
}

/// Every setting of a node run, validated.
#[derive(Debug, Clone, PartialEq)]
pub struct NodeSettings {
    pub namespace: String,
    pub node_name: String,
    pub domain_id: u16,
    pub localhost_only: bool,
    pub topics: TopicNames,
    /// Publication rate in simulated time \[Hz\].
    pub publish_rate: f64,
    /// Simulated seconds per wall second; 0 = as fast as possible.
    pub real_time_factor: f64,
    /// Wall time without a command before the speed is zeroed; None = off.
    pub watchdog: Option<Duration>,
    pub record: Option<PathBuf>,
    /// Simulated time at which the node stops by itself; None = never.
    pub stop_time: Option<f64>,
    /// Hold the simulated clock at its start until the first command
    /// arrives on `deploy_speed` (so that a replayed command stream meets
    /// the boom in its initial state).
    pub start_paused: bool,
    pub config_source: String,
    pub log_level: LogLevel,
    /// Where the guide is mounted (`/tf_static`, [`crate::wire::frames`]).
    pub mount: Mount,
    /// How `/boom/markers` draws the boom.
    pub marker_style: MarkerStyle,
    /// The value each parameter of the table given at start took (`-p`, a
    /// parameter file, the flag or the default), as checked: what the node
    /// declares for the rows whose value is [`param_table::Value::Setting`].
    pub start_values: Vec<(&'static str, ParamValue)>,
}

/// A setting that is refused; the message names where it came from.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SettingsError {
    #[error(transparent)]
    RosArgs(#[from] RosArgsError),
    #[error("{source_name} = {value} is not accepted: {accepted}")]
    Bad {
        /// e.g. `-p publish_rate`, `--real-time-factor`, `ROS_DOMAIN_ID`.
        source_name: String,
        value: String,
        accepted: String,
    },
    #[error("`-p {name}:=...`: {reason}")]
    UnknownParam { name: String, reason: String },
    #[error(transparent)]
    ParamsFile(#[from] params_file::ParamsFileError),
}

impl SettingsError {
    /// `value` from `source_name` refused: `accepted` says what would be.
    fn bad(
        source_name: impl Into<String>,
        value: impl Into<String>,
        accepted: impl Into<String>,
    ) -> Self {
        SettingsError::Bad {
            source_name: source_name.into(),
            value: value.into(),
            accepted: accepted.into(),
        }
    }
}

pub const DEFAULT_PUBLISH_RATE: f64 = 50.0;
pub const DEFAULT_WATCHDOG_TIMEOUT: f64 = 2.0;

/// The real-time factors accepted besides 0: one statement for every run
/// (see [`crate::run::pace::REAL_TIME_FACTOR_RANGE`]).
pub use crate::run::pace::REAL_TIME_FACTOR_RANGE;
pub use param_table::{MAX_WATCHDOG_TIMEOUT, PUBLISH_RATE_RANGE};
pub const DEFAULT_NODE_NAME: &str = "boom";

/// Publish after every this many steps of `time_step` at `publish_rate`
/// \[Hz\]: the rate rounded to a whole number of steps (at least one), at
/// start and after a run-time set alike.
pub fn publish_every(publish_rate: f64, time_step: f64) -> u64 {
    ((1.0 / (publish_rate * time_step)).round() as u64).max(1)
}

/// Which DDS domain, and whether to stay on loopback: shared by the node
/// and by `boomsim replay --publish`, so both find each other the same way.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Discovery {
    pub domain_id: u16,
    pub localhost_only: bool,
}

impl Discovery {
    /// From `ROS_DOMAIN_ID`, `ROS_LOCALHOST_ONLY`,
    /// `ROS_AUTOMATIC_DISCOVERY_RANGE` (read through `env`) and the
    /// `--localhost-only` / `--network` flags.
    pub fn resolve(
        localhost_flag: bool,
        network_flag: bool,
        env: &dyn Fn(&str) -> Option<String>,
    ) -> Result<Discovery, SettingsError> {
        let var = |name: &str| env(name).map(|v| v.trim().to_owned());
        let domain_id = match var("ROS_DOMAIN_ID").as_deref() {
            None | Some("") => 0,
            Some(v) => match v.parse::<u16>() {
                Ok(d) if d <= 232 => d,
                _ => {
                    return Err(SettingsError::bad(
                        "ROS_DOMAIN_ID",
                        v,
                        "an integer from 0 to 232",
                    ))
                }
            },
        };
        // DDS stays on loopback unless the network is asked for explicitly:
        // `--network`, `ROS_LOCALHOST_ONLY=0` or
        // `ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET|SYSTEM_DEFAULT`. (ROS 2's own
        // default is the subnet; ours is the safe one, so that trying the
        // node never sends discovery traffic onto a network by surprise.)
        // Any request for loopback wins over any request for the network.
        let mut wants_loopback = localhost_flag;
        let mut wants_network = network_flag;
        match var("ROS_LOCALHOST_ONLY").as_deref() {
            None | Some("") => {}
            Some("0") => wants_network = true,
            Some("1") => wants_loopback = true,
            Some(v) => return Err(SettingsError::bad("ROS_LOCALHOST_ONLY", v, "0 or 1")),
        }
        const RANGE: &str = "ROS_AUTOMATIC_DISCOVERY_RANGE";
        match var(RANGE).as_deref() {
            None | Some("") => {}
            Some("SUBNET") | Some("SYSTEM_DEFAULT") => wants_network = true,
            // OFF (no discovery at all) cannot be had from RustDDS; the
            // closest it offers is loopback only.
            Some("LOCALHOST") | Some("OFF") => wants_loopback = true,
            Some(v) => {
                let accepted = "SUBNET, LOCALHOST, OFF or SYSTEM_DEFAULT";
                return Err(SettingsError::bad(RANGE, v, accepted));
            }
        }
        let localhost_only = wants_loopback || !wants_network;
        Ok(Discovery {
            domain_id,
            localhost_only,
        })
    }
}

/// Why `name` cannot be given with `-p` or in a parameter file, if it
/// cannot: not a parameter of the node, or one given another way (the
/// configuration's, the configuration file).
fn not_a_ros_arg(name: &str) -> Option<String> {
    match param_table::row(name) {
        Some(p) if p.is_ros_arg() => None,
        Some(p) => Some(format!(
            "`{name}` is read-only here, it is given with {}",
            p.how_to_set()
        )),
        None => Some(format!(
            "no such parameter; -p and --params-file set {} (the boom's own keys go in \
             --config or --set)",
            param_table::ros_arg_names()
        )),
    }
}

/// The `--ros-args` of the request, the parameter files' values put
/// before the `-p` ones (so that `-p`, later in the list, wins), every
/// name and every value that no field checks (`use_sim_time`) checked.
fn ros_args(req: &NodeRequest) -> Result<RosArgs, SettingsError> {
    let mut ros = RosArgs::parse(&req.ros_args)?;
    let namespace = ros.namespace.as_deref().unwrap_or("/");
    let node_name = ros.node_name.as_deref().unwrap_or(DEFAULT_NODE_NAME);
    let mut from_files = Vec::new();
    for file in &ros.params_files {
        let params = params_file::read(file.as_ref(), namespace, node_name)?;
        for (name, _) in &params {
            if let Some(reason) = not_a_ros_arg(name) {
                return Err(SettingsError::bad(
                    format!("--params-file {file}"),
                    name,
                    reason,
                ));
            }
        }
        from_files.extend(params);
    }
    from_files.append(&mut ros.params);
    ros.params = from_files;
    for (name, value) in &ros.params {
        if let Some(reason) = not_a_ros_arg(name) {
            return Err(SettingsError::UnknownParam {
                name: name.clone(),
                reason,
            });
        }
        let row = param_table::row(name).filter(|p| p.accepts == Accepts::False);
        if let Some(row) = row.filter(|_| *value != ParamValue::Bool(false)) {
            return Err(SettingsError::bad(
                format!("-p {name}"),
                format!("{value:?}"),
                row.accepted(),
            ));
        }
    }
    Ok(ros)
}

/// The values given at start: `-p` (and parameter files) over the flags
/// over the defaults, each checked by its row of the table and kept, as
/// checked, in `values` (the [`NodeSettings::start_values`]).
struct Start<'a> {
    ros: &'a RosArgs,
    values: Vec<(&'static str, ParamValue)>,
}

impl Start<'_> {
    fn row(name: &str) -> Result<&'static Parameter, SettingsError> {
        param_table::row(name).ok_or_else(|| SettingsError::UnknownParam {
            name: name.to_owned(),
            reason: "no such parameter".into(),
        })
    }

    fn bad(source_name: String, value: String, row: &Parameter) -> SettingsError {
        SettingsError::bad(source_name, value, row.accepted())
    }

    /// Keeps `value` as the start value of `row`, and gives it back.
    fn keep<T>(&mut self, row: &Parameter, value: T, kept: ParamValue) -> T {
        self.values.push((row.name, kept));
        value
    }

    /// A number: `-p NAME`, else the flag's value, else `default`.
    fn number(
        &mut self,
        name: &str,
        flag: Option<f64>,
        default: f64,
    ) -> Result<f64, SettingsError> {
        let row = Self::row(name)?;
        let (value, source_name) = match (self.ros.param(name), flag) {
            (Some(p), _) => {
                let v = p.as_f64().ok_or_else(|| {
                    let accepted =
                        format!("a number ({}), not a {}", row.accepted(), p.type_name());
                    SettingsError::bad(format!("-p {name}"), p.to_string(), accepted)
                })?;
                (v, format!("-p {name}"))
            }
            (None, Some(v)) => {
                let flag = match row.given {
                    Given::RosArg { flag: Some(flag) } => flag,
                    _ => name,
                };
                (v, flag.to_owned())
            }
            (None, None) => (default, "default".to_owned()),
        };
        if !row.accepts.admits(value) {
            return Err(Self::bad(source_name, format!("{value:?}"), row));
        }
        Ok(self.keep(row, value, ParamValue::Double(value)))
    }

    /// A boolean: `-p NAME`, else the flag.
    fn boolean(&mut self, name: &str, flag: bool) -> Result<bool, SettingsError> {
        let row = Self::row(name)?;
        let value = match self.ros.param(name) {
            None => flag,
            Some(ParamValue::Bool(b)) => *b,
            Some(other) => return Err(Self::bad(format!("-p {name}"), other.to_string(), row)),
        };
        Ok(self.keep(row, value, ParamValue::Bool(value)))
    }

    /// A string: `-p NAME` if `ok` accepts it, else `default`.
    fn text(
        &mut self,
        name: &str,
        ok: impl Fn(&str) -> bool,
        default: String,
    ) -> Result<String, SettingsError> {
        let row = Self::row(name)?;
        let value = match self.ros.param(name) {
            None => default,
            Some(ParamValue::String(s)) if ok(s) => s.clone(),
            Some(other) => return Err(Self::bad(format!("-p {name}"), other.to_string(), row)),
        };
        Ok(self.keep(row, value.clone(), ParamValue::String(value)))
    }

    fn mount(&mut self) -> Result<Mount, SettingsError> {
        let parent_frame = self.text(
            "parent_frame",
            Accepts::admits_frame_id,
            crate::wire::frames::DEFAULT_PARENT_FRAME.to_owned(),
        )?;
        let position = [
            self.number("mount_x", None, 0.0)?,
            self.number("mount_y", None, 0.0)?,
            self.number("mount_z", None, 0.0)?,
        ];
        Ok(Mount {
            parent_frame,
            position,
            yaw: self.number("mount_yaw", None, 0.0)?,
        })
    }
}

impl NodeSettings {
    /// `env` reads an environment variable (injected for tests).
    pub fn resolve(
        req: &NodeRequest,
        env: &dyn Fn(&str) -> Option<String>,
    ) -> Result<NodeSettings, SettingsError> {
        let ros = ros_args(req)?;
        let namespace = ros.namespace.clone().unwrap_or_else(|| "/".into());
        let node_name = ros
            .node_name
            .clone()
            .unwrap_or_else(|| DEFAULT_NODE_NAME.into());
        let mut start = Start {
            ros: &ros,
            values: vec![("config", ParamValue::String(req.config_source.clone()))],
        };
        // In the order of the table (the first refusal is the one said).
        let publish_rate = start.number("publish_rate", req.publish_rate, DEFAULT_PUBLISH_RATE)?;
        let real_time_factor = start.number("real_time_factor", req.real_time_factor, 1.0)?;
        let watchdog = start.number(
            "watchdog_timeout",
            req.watchdog_timeout,
            DEFAULT_WATCHDOG_TIMEOUT,
        )?;
        let flag_record = req.record.as_ref().map(|p| p.display().to_string());
        let record_given = start.text("record", |_| true, flag_record.unwrap_or_default())?;
        // The flag's path as given (not through a string), unless `-p`
        // gave one (empty: none).
        let record = match ros.param("record") {
            Some(_) => (!record_given.is_empty()).then(|| PathBuf::from(record_given)),
            None => req.record.clone(),
        };
        let stop_time = start.number("stop_time", req.stop_time, 0.0)?;
        let start_paused = start.boolean("start_paused", req.start_paused)?;
        let Discovery {
            domain_id,
            localhost_only,
        } = Discovery::resolve(req.localhost_only, req.network, env)?;
        let mount = start.mount()?;
        let section_width = start.number(
            "section_width",
            None,
            crate::wire::markers::DEFAULT_SECTION_WIDTH,
        )?;
        let topics =
            TopicNames::from_table(|t| ros.resolve_topic(t.node_name, &namespace, &node_name));
        Ok(NodeSettings {
            domain_id,
            localhost_only,
            topics,
            publish_rate,
            real_time_factor,
            watchdog: (watchdog > 0.0).then(|| Duration::from_secs_f64(watchdog)),
            record,
            stop_time: (stop_time > 0.0).then_some(stop_time),
            start_paused,
            config_source: req.config_source.clone(),
            log_level: ros.log_level.unwrap_or_default(),
            mount,
            marker_style: MarkerStyle { section_width },
            namespace,
            node_name,
            start_values: start.values,
        })
    }

    /// Publish after every this many steps of `time_step` ([`publish_every`]).
    pub fn publish_every(&self, time_step: f64) -> u64 {
        publish_every(self.publish_rate, time_step)
    }
}

/// Checks the configuration's values of the rows that mirror it
/// ([`param_table::configuration_refusal`]) after the configuration's own
/// rules; `source` names the configuration (its file, with its `--set`s).
pub fn check_configuration(
    params: &crate::core::Params,
    source: &str,
) -> Result<(), SettingsError> {
    match param_table::configuration_refusal(params) {
        None => Ok(()),
        Some((row, value)) => Err(SettingsError::bad(
            format!(
                "`{}` of the configuration {source} (given with {} or in the file)",
                row.name,
                row.how_to_set()
            ),
            format!("{value:?}"),
            format!("{}, the node's range of it", row.accepted()),
        )),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn no_env(_: &str) -> Option<String> {
        None
    }

    fn req(args: &[&str]) -> NodeRequest {
        NodeRequest {
            ros_args: args.iter().map(|s| s.to_string()).collect(),
            ..NodeRequest::default()
        }
    }

    /// A parameter file sets the node's parameters; `-p` wins over it,
    /// whatever the order; an unknown name in it is refused naming the
    /// file; a file for another node changes nothing.
    #[test]
    fn a_params_file_sets_parameters_and_p_wins() {
        let dir = std::env::temp_dir().join(format!("boomsim-params-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let file = dir.join("params.yaml");
        std::fs::write(
            &file,
            "/**:\n  ros__parameters:\n    publish_rate: 20.0\n    parent_frame: odom\n\
             /boom:\n  ros__parameters:\n    real_time_factor: 2.0\n\
             other:\n  ros__parameters:\n    watchdog_timeout: 9.0\n",
        )
        .unwrap();
        let f = file.to_str().unwrap();
        let s = NodeSettings::resolve(
            &req(&["--ros-args", "-p", "publish_rate:=5.0", "--params-file", f]),
            &no_env,
        )
        .unwrap();
        assert_eq!(s.publish_rate, 5.0);
        assert_eq!(s.real_time_factor, 2.0);
        assert_eq!(s.mount.parent_frame, "odom");
        assert_eq!(s.watchdog, Some(Duration::from_secs(2)));
        std::fs::write(&file, "/**:\n  ros__parameters:\n    stiffness: 1.0\n").unwrap();
        let e = NodeSettings::resolve(&req(&["--ros-args", "--params-file", f]), &no_env)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains(f) && e.contains("stiffness") && e.contains("--set"),
            "{e}"
        );
        let e = NodeSettings::resolve(
            &req(&["--ros-args", "--params-file", "/nonexistent.yaml"]),
            &no_env,
        )
        .unwrap_err()
        .to_string();
        assert!(
            e.contains("/nonexistent.yaml") && e.contains("cannot be read"),
            "{e}"
        );
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn defaults_and_namespace_remapping() {
        let s = NodeSettings::resolve(&req(&[]), &no_env).unwrap();
        assert_eq!(s.node_name, "boom");
        assert_eq!(
            &s.topics[crate::wire::Topic::DeploySpeed],
            "/boom/deploy_speed"
        );
        assert_eq!(s.real_time_factor, 1.0);
        assert_eq!(s.watchdog, Some(Duration::from_secs(2)));
        let s = NodeSettings::resolve(
            &req(&["--ros-args", "-r", "__ns:=/sat1", "-r", "__node:=boom2"]),
            &no_env,
        )
        .unwrap();
        assert_eq!(
            (s.namespace.as_str(), s.node_name.as_str()),
            ("/sat1", "boom2")
        );
        assert_eq!(
            &s.topics[crate::wire::Topic::TipPose],
            "/sat1/boom/tip_pose"
        );
        assert_eq!(&s.topics[crate::wire::Topic::Clock], "/clock");
    }

    #[test]
    fn ros_param_beats_flag_and_bad_values_name_their_source() {
        let mut r = req(&["--ros-args", "-p", "real_time_factor:=0"]);
        r.real_time_factor = Some(2.0);
        assert_eq!(
            NodeSettings::resolve(&r, &no_env).unwrap().real_time_factor,
            0.0
        );
        let e = NodeSettings::resolve(&req(&["--ros-args", "-p", "publish_rate:=-1"]), &no_env)
            .unwrap_err();
        assert!(e.to_string().starts_with("-p publish_rate = -1"), "{e}");
        let e = NodeSettings::resolve(&req(&["--ros-args", "-p", "publish_rate:=fast"]), &no_env)
            .unwrap_err();
        assert!(e.to_string().contains("not a string"), "{e}");
        let e =
            NodeSettings::resolve(&req(&["--ros-args", "-p", "colour:=red"]), &no_env).unwrap_err();
        assert!(e.to_string().contains("`-p colour:=...`"), "{e}");
    }

    /// `-p time_step:=0.002` was refused as "no such parameter; the node
    /// declares publish_rate, ..." although the node declares `time_step`:
    /// a parameter given another way is refused saying how to give it.
    #[test]
    fn a_parameter_given_another_way_is_refused_saying_how() {
        for (name, how) in [
            ("time_step", "--set solver.time_step=VALUE"),
            ("deployment.max_speed", "--set deployment.max_speed=VALUE"),
            ("config", "--config FILE"),
        ] {
            let e = NodeSettings::resolve(
                &req(&["--ros-args", "-p", &format!("{name}:=1.0")]),
                &no_env,
            )
            .unwrap_err()
            .to_string();
            assert!(e.contains(how) && !e.contains("no such parameter"), "{e}");
        }
        // `use_sim_time` may be given, false only.
        assert!(
            NodeSettings::resolve(&req(&["--ros-args", "-p", "use_sim_time:=false"]), &no_env)
                .is_ok()
        );
        let e = NodeSettings::resolve(&req(&["--ros-args", "-p", "use_sim_time:=true"]), &no_env)
            .unwrap_err()
            .to_string();
        assert!(e.contains("the node is the clock"), "{e}");
    }

    #[test]
    fn environment_sets_domain_and_localhost_only() {
        let env = |k: &str| match k {
            "ROS_DOMAIN_ID" => Some("42".to_owned()),
            "ROS_AUTOMATIC_DISCOVERY_RANGE" => Some("LOCALHOST".to_owned()),
            _ => None,
        };
        let s = NodeSettings::resolve(&req(&[]), &env).unwrap();
        assert_eq!((s.domain_id, s.localhost_only), (42, true));
        let env = |k: &str| (k == "ROS_LOCALHOST_ONLY").then(|| "1".to_owned());
        assert!(
            NodeSettings::resolve(&req(&[]), &env)
                .unwrap()
                .localhost_only
        );
        let env = |k: &str| (k == "ROS_DOMAIN_ID").then(|| "300".to_owned());
        let e = NodeSettings::resolve(&req(&[]), &env).unwrap_err();
        assert!(e.to_string().starts_with("ROS_DOMAIN_ID = 300"), "{e}");
    }

    #[test]
    fn loopback_is_the_default_and_the_network_is_opt_in() {
        assert!(
            NodeSettings::resolve(&req(&[]), &no_env)
                .unwrap()
                .localhost_only
        );
        let open = NodeRequest {
            network: true,
            ..req(&[])
        };
        assert!(
            !NodeSettings::resolve(&open, &no_env)
                .unwrap()
                .localhost_only
        );
        for (key, value) in [
            ("ROS_LOCALHOST_ONLY", "0"),
            ("ROS_AUTOMATIC_DISCOVERY_RANGE", "SUBNET"),
            ("ROS_AUTOMATIC_DISCOVERY_RANGE", "SYSTEM_DEFAULT"),
        ] {
            let env = |k: &str| (k == key).then(|| value.to_owned());
            assert!(
                !NodeSettings::resolve(&req(&[]), &env)
                    .unwrap()
                    .localhost_only,
                "{key}={value}"
            );
        }
        // A request for loopback wins over one for the network.
        let env = |k: &str| (k == "ROS_LOCALHOST_ONLY").then(|| "1".to_owned());
        assert!(NodeSettings::resolve(&open, &env).unwrap().localhost_only);
    }

    #[test]
    fn publish_grid_rounds_to_whole_steps() {
        let s = NodeSettings::resolve(&req(&[]), &no_env).unwrap();
        assert_eq!(s.publish_every(1e-3), 20);
        assert_eq!(s.publish_every(0.1), 1);
    }

    /// Issue 12: `--watchdog-timeout 2e19` and `--real-time-factor 1e-300`
    /// passed the old checks and then panicked converting to a Duration.
    #[test]
    fn durations_and_factors_beyond_their_named_limits_are_refused() {
        let flagged = |f: &dyn Fn(&mut NodeRequest)| {
            let mut r = req(&[]);
            f(&mut r);
            NodeSettings::resolve(&r, &no_env)
        };
        let e = flagged(&|r| r.watchdog_timeout = Some(2e19)).unwrap_err();
        assert!(
            e.to_string()
                .starts_with("--watchdog-timeout = 2e19 is not accepted: a wall time from 0"),
            "{e}"
        );
        let e = flagged(&|r| r.real_time_factor = Some(1e-300)).unwrap_err();
        assert!(
            e.to_string()
                .starts_with("--real-time-factor = 1e-300 is not accepted: 0 (as fast"),
            "{e}"
        );
        let e = flagged(&|r| r.publish_rate = Some(1e-300)).unwrap_err();
        assert!(e.to_string().starts_with("--publish-rate = 1e-300"), "{e}");
        let e = NodeSettings::resolve(
            &req(&["--ros-args", "-p", "watchdog_timeout:=1e300"]),
            &no_env,
        )
        .unwrap_err();
        assert!(
            e.to_string().starts_with("-p watchdog_timeout = 1e300"),
            "{e}"
        );
        // The ends of each range are accepted, and turn into a Duration.
        let s = flagged(&|r| {
            r.watchdog_timeout = Some(MAX_WATCHDOG_TIMEOUT);
            r.real_time_factor = Some(REAL_TIME_FACTOR_RANGE.0);
            r.publish_rate = Some(PUBLISH_RATE_RANGE.1);
        })
        .unwrap();
        assert_eq!(s.watchdog, Some(Duration::from_secs(86_400)));
        assert_eq!(s.real_time_factor, 1e-3);
        assert_eq!(
            flagged(&|r| r.real_time_factor = Some(0.0))
                .unwrap()
                .real_time_factor,
            0.0
        );
    }
}
