//! `--live [ADDR]` and `--real-time-factor X`, shared by `simulate`,
//! `replay` and `node`: the live view's server ([`boomsim::live`]) bound
//! before the run starts, so that a taken port fails first.

use std::net::SocketAddr;

use boomsim::live::{self, LiveOptions, LiveParameter, LiveServer};
use boomsim::wire::TopicNames;

/// `--live` of the offline commands.
#[derive(Debug, Clone, PartialEq, Default, clap::Args)]
pub struct LiveArgs {
    /// Serve the run live to Foxglove over its WebSocket protocol at ADDR
    /// (HOST:PORT, default 127.0.0.1:8765, loopback; port 0 takes a free
    /// port): the recording's topics, simulated time, the parameters, and
    /// speed commands from the GUI. Give it after a positional FILE.
    #[arg(long, value_name = "ADDR", num_args = 0..=1, default_missing_value = live::DEFAULT_ADDR,
          value_parser = parse_live_addr)]
    pub live: Option<SocketAddr>,
    /// Pace the run: simulated seconds per wall second (> 0), 0 = as fast
    /// as possible; default 1 with --live (a run as fast as possible cannot
    /// be watched), 0 without.
    #[arg(long, value_name = "X", value_parser = parse_real_time_factor)]
    pub real_time_factor: Option<f64>,
}

/// HOST:PORT with an IP address.
pub fn parse_live_addr(text: &str) -> Result<SocketAddr, String> {
    text.parse::<SocketAddr>().map_err(|_| {
        format!(
            "`{text}` is not accepted for --live: HOST:PORT with an IP address, e.g. {} \
             (0.0.0.0:8765 serves every interface; port 0 any free port); put a recording \
             before --live",
            live::DEFAULT_ADDR
        )
    })
}

/// A finite factor >= 0.
pub fn parse_real_time_factor(text: &str) -> Result<f64, String> {
    use boomsim::run::pace::{accepts_real_time_factor, REAL_TIME_FACTOR_RANGE};
    match text.parse::<f64>() {
        Ok(x) if accepts_real_time_factor(x) => Ok(x),
        _ => Err(format!(
            "`{text}` is not accepted: a real-time factor (simulated seconds per wall second), \
             0 = as fast as possible or from {:?} to {:?}, e.g. 1 or 0.25",
            REAL_TIME_FACTOR_RANGE.0, REAL_TIME_FACTOR_RANGE.1
        )),
    }
}

impl LiveArgs {
    /// The pace of the run (see the flag).
    pub fn real_time_factor(&self) -> f64 {
        self.real_time_factor
            .unwrap_or(if self.live.is_some() { 1.0 } else { 0.0 })
    }

    /// Starts the server if `--live` was given and says where on stderr.
    pub fn start(
        &self,
        what: &str,
        names: &TopicNames,
        accept_commands: bool,
        parameters: Vec<(String, LiveParameter)>,
    ) -> anyhow::Result<Option<LiveServer>> {
        let Some(addr) = self.live else {
            return Ok(None);
        };
        let server = LiveServer::start(&LiveOptions {
            addr,
            names: names.clone(),
            accept_commands,
            parameters,
            server_name: format!("boomsim {what}"),
        })?;
        eprintln!("{}", banner(server.local_addr(), names, accept_commands));
        Ok(Some(server))
    }
}

/// What `--live` says on stderr: where, which command topics (the run's
/// names, namespace and remaps applied: issue 22 printed
/// `/boom/deploy_speed` under `-r __ns:=/sat1`), and a warning when the
/// address is not loopback: the Foxglove WebSocket protocol has no
/// authentication, so anyone who can reach the port can steer the boom.
pub fn banner(addr: SocketAddr, names: &TopicNames, accept_commands: bool) -> String {
    let mut text = format!(
        "boomsim: live view on ws://{addr} ({}; open it in Foxglove as a Foxglove WebSocket \
         connection)",
        if accept_commands {
            format!(
                "speed commands accepted on {}, hub rate commands on {}",
                &names[boomsim::wire::Topic::DeploySpeed],
                &names[boomsim::wire::Topic::BaseRate]
            )
        } else {
            "view only".to_owned()
        }
    );
    if !addr.ip().is_loopback() {
        text.push_str(&format!(
            "\nboomsim: warning: --live {addr} is not a loopback address: the Foxglove \
             WebSocket protocol has no authentication, so anyone who can reach this port can \
             watch the run{}; serve on 127.0.0.1 and tunnel (ssh -L) to watch from elsewhere",
            if accept_commands {
                " and steer the boom"
            } else {
                ""
            }
        ));
    }
    text
}

/// Every key of a configuration's effective TOML, dotted, as read-only
/// parameters (arrays as their TOML text), then `extra`.
pub fn config_parameters(
    toml_text: &str,
    extra: Vec<(String, LiveParameter)>,
) -> Vec<(String, LiveParameter)> {
    fn walk_table(prefix: &str, table: &toml::Table, out: &mut Vec<(String, LiveParameter)>) {
        for (k, v) in table {
            let key = if prefix.is_empty() {
                k.clone()
            } else {
                format!("{prefix}.{k}")
            };
            walk(&key, v, out);
        }
    }
    fn walk(prefix: &str, value: &toml::Value, out: &mut Vec<(String, LiveParameter)>) {
        let p = match value {
            toml::Value::Table(t) => return walk_table(prefix, t, out),
            toml::Value::Float(x) => LiveParameter::Float(*x),
            toml::Value::Integer(i) => LiveParameter::Integer(*i),
            toml::Value::Boolean(b) => LiveParameter::Bool(*b),
            toml::Value::String(s) => LiveParameter::Text(s.clone()),
            other => LiveParameter::Text(other.to_string()),
        };
        out.push((prefix.to_string(), p));
    }
    let mut out = Vec::new();
    if let Ok(table) = toml_text.parse::<toml::Table>() {
        walk_table("", &table, &mut out);
    }
    out.extend(extra);
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::Parser;

    #[derive(Debug, Parser)]
    struct Cmd {
        #[command(flatten)]
        live: LiveArgs,
    }

    #[test]
    fn live_takes_an_optional_address_and_paces_at_one_by_default() {
        let c = Cmd::try_parse_from(["x", "--live"]).unwrap();
        assert_eq!(c.live.live, Some("127.0.0.1:8765".parse().unwrap()));
        assert_eq!(c.live.real_time_factor(), 1.0);
        let c =
            Cmd::try_parse_from(["x", "--live", "127.0.0.1:0", "--real-time-factor", "0"]).unwrap();
        assert_eq!(c.live.live, Some("127.0.0.1:0".parse().unwrap()));
        assert_eq!(c.live.real_time_factor(), 0.0);
        assert_eq!(
            Cmd::try_parse_from(["x"]).unwrap().live.real_time_factor(),
            0.0
        );
    }

    #[test]
    fn a_bad_address_or_factor_is_refused_naming_the_flag() {
        let e = Cmd::try_parse_from(["x", "--live", "localhost"]).unwrap_err();
        assert!(e.to_string().contains("--live"), "{e}");
        let e = Cmd::try_parse_from(["x", "--real-time-factor=-1"]).unwrap_err();
        assert!(e.to_string().contains("real-time factor"), "{e}");
        // Issue 12's panic (a Duration from 1/1e-300) through this flag too:
        // the node's named range holds for offline runs.
        for bad in ["1e-300", "5e-4", "2e6", "inf", "NaN"] {
            let e = Cmd::try_parse_from(["x", &format!("--real-time-factor={bad}")]).unwrap_err();
            assert!(
                e.to_string().contains("from 0.001 to 1000000.0"),
                "{bad}: {e}"
            );
        }
        for good in ["0", "0.001", "1e6"] {
            assert!(
                Cmd::try_parse_from(["x", "--real-time-factor", good]).is_ok(),
                "{good}"
            );
        }
    }

    /// Issue 22: the banner named `/boom/deploy_speed` under a namespace,
    /// and said nothing of a bind on every interface.
    #[test]
    fn the_banner_names_the_run_s_command_topics_and_warns_off_loopback() {
        let names = TopicNames::from_table(|spec| format!("/sat1{}", spec.name));
        let local = banner("127.0.0.1:8765".parse().unwrap(), &names, true);
        assert!(
            local.contains("/sat1/boom/deploy_speed") && local.contains("/sat1/boom/base_rate"),
            "{local}"
        );
        assert!(!local.contains("warning"), "{local}");
        for open in ["0.0.0.0:8765", "[::]:8765", "192.168.1.5:8765"] {
            let b = banner(open.parse().unwrap(), &names, true);
            assert!(
                b.contains("warning") && b.contains("no authentication") && b.contains("steer"),
                "{b}"
            );
        }
        assert!(banner("[::1]:1".parse().unwrap(), &names, false).contains("view only"));
    }

    #[test]
    fn every_configuration_key_becomes_a_parameter() {
        let p = config_parameters(
            "[solver]\ntime_step = 0.001\nelements = 24\n[environment]\ngravity = [0.0, -9.8]\n",
            vec![("real_time_factor".into(), LiveParameter::Float(1.0))],
        );
        assert_eq!(
            p,
            [
                (
                    "environment.gravity".into(),
                    LiveParameter::Text("[0.0, -9.8]".into())
                ),
                ("solver.elements".into(), LiveParameter::Integer(24)),
                ("solver.time_step".into(), LiveParameter::Float(0.001)),
                ("real_time_factor".into(), LiveParameter::Float(1.0)),
            ]
        );
    }
}
