//! `/diagnostics` (`diagnostic_msgs/DiagnosticArray`), once per wall
//! second: one status `boomsim: simulation` whose level a user reads at a
//! glance in `rqt_robot_monitor` or Foxglove's diagnostics panels.
//!
//! Values (`KeyValue`, numbers as text, SI units in the key):
//! `real_time_factor` achieved over the last second and its
//! `real_time_factor_target`, `newton_iterations` of the last step,
//! `step_cuts` since the start, `energy_residual_J` of the last published
//! step's energy balance, `watchdog` (`off`, `armed`, `tripped`),
//! `watchdog_timeout_s`, `refused_commands`, `clamped_commands`, `paused`.
//!
//! Levels:
//! * ERROR: the solver failed (the node is frozen at the last good state);
//! * WARN: the achieved real-time factor is below 0.9 of a non-zero target
//!   (the machine cannot keep up; not while paused, when no time passes),
//!   or the watchdog has stopped the boom (no command for its timeout);
//! * OK otherwise.
//!
//! The message says why. Stamped with simulated time, as everything the
//! node publishes.

use std::time::{Duration, Instant};

use crate::wire::{DiagnosticArray, DiagnosticStatus, Header, KeyValue, Time};

/// The status name.
pub const STATUS_NAME: &str = "boomsim: simulation";
/// A real-time factor below this fraction of its target is a WARN.
pub const SLOW_FRACTION: f64 = 0.9;

/// What the status is made of.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Inputs {
    pub sim_time: f64,
    pub target_rtf: f64,
    pub achieved_rtf: f64,
    pub newton_iterations: u32,
    pub step_cuts: u64,
    pub energy_residual: f64,
    pub watchdog: Option<Duration>,
    pub watchdog_tripped: bool,
    pub refused: u64,
    pub clamped: u64,
    pub paused: bool,
    /// The solver failure, if it froze the run.
    pub failure: Option<String>,
}

/// The `/diagnostics` message of `i` (see the module docs).
pub fn diagnostics(i: &Inputs) -> DiagnosticArray {
    let mut reasons = Vec::new();
    let mut level = DiagnosticStatus::OK;
    if let Some(f) = &i.failure {
        level = DiagnosticStatus::ERROR;
        reasons.push(format!("solver stopped: {f}"));
    }
    if i.target_rtf > 0.0 && !i.paused && i.achieved_rtf < SLOW_FRACTION * i.target_rtf {
        level = level.max(DiagnosticStatus::WARN);
        reasons.push(format!(
            "real-time factor {:.2}, below {SLOW_FRACTION} of its target {}",
            i.achieved_rtf, i.target_rtf
        ));
    }
    if i.watchdog_tripped {
        level = level.max(DiagnosticStatus::WARN);
        reasons.push("watchdog stopped the boom: no command within its timeout".into());
    }
    let message = if reasons.is_empty() {
        if i.paused {
            "paused".to_owned()
        } else {
            "running".to_owned()
        }
    } else {
        reasons.join("; ")
    };
    let kv = |key: &str, value: String| KeyValue {
        key: key.to_owned(),
        value,
    };
    let watchdog = match (i.watchdog, i.watchdog_tripped) {
        (None, _) => "off",
        (Some(_), false) => "armed",
        (Some(_), true) => "tripped",
    };
    DiagnosticArray {
        header: Header {
            stamp: Time::from_seconds(i.sim_time),
            frame_id: String::new(),
        },
        status: vec![DiagnosticStatus {
            level,
            name: STATUS_NAME.to_owned(),
            message,
            hardware_id: "boomsim".to_owned(),
            values: vec![
                kv("real_time_factor", format!("{:.4}", i.achieved_rtf)),
                kv("real_time_factor_target", i.target_rtf.to_string()),
                kv("newton_iterations", i.newton_iterations.to_string()),
                kv("step_cuts", i.step_cuts.to_string()),
                kv("energy_residual_J", format!("{:e}", i.energy_residual)),
                kv("watchdog", watchdog.to_owned()),
                kv(
                    "watchdog_timeout_s",
                    i.watchdog.map_or(0.0, |d| d.as_secs_f64()).to_string(),
                ),
                kv("refused_commands", i.refused.to_string()),
                kv("clamped_commands", i.clamped.to_string()),
                kv("paused", i.paused.to_string()),
            ],
        }],
    }
}

/// The achieved real-time factor between two publications.
#[derive(Debug, Clone, Copy)]
pub struct RateMeter {
    wall: Instant,
    sim: f64,
}

impl RateMeter {
    pub fn new(now: Instant, sim_time: f64) -> RateMeter {
        RateMeter {
            wall: now,
            sim: sim_time,
        }
    }

    /// Once a second: the factor since the last one, and the meter moved
    /// on; `None` before a second has passed.
    pub fn tick(&mut self, now: Instant, sim_time: f64) -> Option<f64> {
        let dt = now.duration_since(self.wall);
        if dt < Duration::from_secs(1) {
            return None;
        }
        let rtf = (sim_time - self.sim) / dt.as_secs_f64();
        *self = RateMeter::new(now, sim_time);
        Some(rtf)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn value<'a>(d: &'a DiagnosticArray, key: &str) -> &'a str {
        &d.status[0]
            .values
            .iter()
            .find(|kv| kv.key == key)
            .unwrap()
            .value
    }

    #[test]
    fn levels_are_ok_warn_and_error_as_documented() {
        let ok = Inputs {
            target_rtf: 1.0,
            achieved_rtf: 0.95,
            watchdog: Some(Duration::from_secs(2)),
            refused: 3,
            ..Default::default()
        };
        let d = diagnostics(&ok);
        assert_eq!(d.status[0].level, DiagnosticStatus::OK);
        assert_eq!(value(&d, "refused_commands"), "3");
        assert_eq!(value(&d, "watchdog"), "armed");
        let slow = Inputs {
            achieved_rtf: 0.85,
            ..ok.clone()
        };
        let d = diagnostics(&slow);
        assert_eq!(d.status[0].level, DiagnosticStatus::WARN);
        assert!(
            d.status[0].message.contains("0.85"),
            "{}",
            d.status[0].message
        );
        // Paused: no time passes, that is not slowness.
        let paused = Inputs {
            achieved_rtf: 0.0,
            paused: true,
            ..ok.clone()
        };
        assert_eq!(diagnostics(&paused).status[0].level, DiagnosticStatus::OK);
        // As fast as possible (target 0): never slow.
        let afap = Inputs {
            target_rtf: 0.0,
            achieved_rtf: 0.1,
            ..ok.clone()
        };
        assert_eq!(diagnostics(&afap).status[0].level, DiagnosticStatus::OK);
        let tripped = Inputs {
            watchdog_tripped: true,
            ..ok.clone()
        };
        assert_eq!(
            diagnostics(&tripped).status[0].level,
            DiagnosticStatus::WARN
        );
        let failed = Inputs {
            failure: Some("Newton".into()),
            ..slow
        };
        assert_eq!(
            diagnostics(&failed).status[0].level,
            DiagnosticStatus::ERROR
        );
    }
}
