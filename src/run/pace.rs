//! Pacing of a run to a real-time factor, the one pacer of the offline
//! runs (`simulate --live --real-time-factor X`, `replay --live`) and the
//! node (its `real_time_factor`): the step that ends at simulated time t
//! is due (t - t0) / X of wall time after the anchor (wall time, t0);
//! factor 0 never waits. The loop's pacing wait sleeps by it
//! ([`super::step_loop`]).

use std::time::{Duration, Instant};

/// The real-time factors accepted besides 0 (as fast as possible), by
/// `simulate`/`replay --real-time-factor` and by the node (flag, `-p` and
/// run-time set alike). Below 1e-3 one simulated second takes over a
/// quarter of an hour of wall time, and the pacing's wall-time targets
/// leave the range a clock can hold (1e-300 panicked converting to a
/// Duration); above 1e6 the pacing never waits, which 0 says plainly.
pub const REAL_TIME_FACTOR_RANGE: (f64, f64) = (1.0e-3, 1.0e6);

/// Whether `factor` is a real-time factor a run accepts (see
/// [`REAL_TIME_FACTOR_RANGE`]).
pub fn accepts_real_time_factor(factor: f64) -> bool {
    factor == 0.0 || (REAL_TIME_FACTOR_RANGE.0..=REAL_TIME_FACTOR_RANGE.1).contains(&factor)
}

/// A run more than this far behind its pace is re-anchored: the achieved
/// factor drops instead of a burst of steps to catch up.
pub const MAX_LAG: Duration = Duration::from_millis(250);

/// Paces simulated time to wall time at a real-time factor.
#[derive(Debug, Clone)]
pub struct Pacer {
    factor: f64,
    wall0: Instant,
    sim0: f64,
}

impl Pacer {
    /// `factor`: simulated seconds per wall second (0: as fast as
    /// possible), anchored at simulated time `sim_time` = wall time `now`.
    pub fn new(factor: f64, sim_time: f64, now: Instant) -> Pacer {
        Pacer {
            factor,
            wall0: now,
            sim0: sim_time,
        }
    }

    /// The real-time factor paced to.
    pub fn factor(&self) -> f64 {
        self.factor
    }

    fn anchor(&mut self, sim_time: f64, now: Instant) {
        self.wall0 = now;
        self.sim0 = sim_time;
    }

    /// How long to wait at wall time `now` before the step that ends at
    /// `sim_time`; `None` if it is due (re-anchoring when too late).
    pub fn wait_before(&mut self, sim_time: f64, now: Instant) -> Option<Duration> {
        if self.factor <= 0.0 {
            return None;
        }
        let due =
            self.wall0 + Duration::from_secs_f64(((sim_time - self.sim0) / self.factor).max(0.0));
        if due > now {
            return Some(due - now);
        }
        if now - due > MAX_LAG {
            self.anchor(sim_time, now);
        }
        None
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// At factor 2 a simulated second is due half a wall second after
    /// the anchor; far behind, the pacer re-anchors at the late step.
    #[test]
    fn a_step_is_due_at_its_simulated_time_over_the_factor() {
        let t0 = Instant::now();
        let mut p = Pacer::new(2.0, 0.0, t0);
        let w = p.wait_before(1.0, t0).unwrap();
        assert!((w.as_secs_f64() - 0.5).abs() < 1e-9);
        assert_eq!(p.wait_before(1.0, t0 + Duration::from_secs(5)), None);
        // re-anchored at 5 s: the next simulated second is due half a
        // wall second later
        let w = p.wait_before(2.0, t0 + Duration::from_secs(5)).unwrap();
        assert!((w.as_secs_f64() - 0.5).abs() < 1e-9);
        let mut fast = Pacer::new(0.0, 0.0, t0);
        assert_eq!(fast.wait_before(100.0, t0), None);
    }
}
