//! Pacing of `boomsim replay --publish`: when each recorded command goes
//! out, read off the simulator's own `/clock`.
//!
//! `ros2 bag play` paces by wall time. A simulator node need not run at
//! real time (`--real-time-factor`, a machine too slow for the mesh, a node
//! held with `--start-paused`), so commands paced by wall time would meet
//! it at the wrong *simulated* times. The player therefore paces by the
//! node's clock: the first command goes out as soon as the node listens,
//! at node time `t_a` (the anchor), and command `i` with recorded time
//! `t_i` (offset so the first is 0) when the node's clock reaches
//! `t_a + t_i`.
//!
//! `/clock` arrives at the node's publication rate (50 Hz by default), so
//! between samples the node's time is extrapolated with the rate measured
//! over the run ([`NodeClock`]): the lateness of a command is then the DDS
//! delivery time plus at most one step, not one clock period. The
//! extrapolation never runs further than [`MAX_EXTRAPOLATION`] past the
//! last sample, so a node that stalls or stops does not receive the rest
//! of the stream early.
//!
//! [`play_commands`] is the player's loop, beside its DDS side
//! ([`super::CommandPlayer`]); `boomsim publish` is its front end.

use std::time::{Duration, Instant};

use crate::run::ScheduledCommand;

/// Longest wall time the clock is extrapolated past its last sample.
pub const MAX_EXTRAPOLATION: Duration = Duration::from_millis(100);

/// Shortest wall interval over which a clock rate is measured.
const MIN_RATE_WINDOW: Duration = Duration::from_millis(20);

/// The node's simulated time as seen through its `/clock` samples.
#[derive(Debug, Clone, Default)]
pub struct NodeClock {
    /// Latest sample: simulated time [s] and when it was received.
    last: Option<(f64, Instant)>,
    /// First sample of the current advancing stretch (the rate's base).
    advancing_since: Option<(f64, Instant)>,
    /// Simulated seconds per wall second over the current stretch.
    rate: Option<f64>,
    /// Wall time of the latest sample that moved the clock forward.
    last_advance: Option<Instant>,
}

impl NodeClock {
    pub fn new() -> NodeClock {
        NodeClock::default()
    }

    /// Takes one `/clock` sample (simulated time `sim`, received at `at`).
    /// A clock that stands still (a held node republishing its start) has
    /// no rate; one that jumps back (a restarted node) starts over.
    pub fn observe(&mut self, sim: f64, at: Instant) {
        match self.last {
            Some((previous, _)) if sim > previous => {
                self.last_advance = Some(at);
                match self.advancing_since {
                    None => self.advancing_since = Some((sim, at)),
                    Some((s0, w0)) => {
                        let dt = at.duration_since(w0);
                        if dt >= MIN_RATE_WINDOW {
                            self.rate = Some((sim - s0) / dt.as_secs_f64());
                        }
                    }
                }
            }
            Some((previous, _)) if sim == previous => {
                self.advancing_since = None;
                self.rate = None;
            }
            _ => {
                // First sample, or the clock went back: start over.
                self.advancing_since = None;
                self.rate = None;
                self.last_advance = Some(at);
            }
        }
        self.last = Some((sim, at));
    }

    /// The node's simulated time at `at`, extrapolated from the last sample
    /// (by at most [`MAX_EXTRAPOLATION`] of wall time); `None` before the
    /// first sample.
    pub fn now(&self, at: Instant) -> Option<f64> {
        let (sim, received) = self.last?;
        let ahead = at
            .saturating_duration_since(received)
            .min(MAX_EXTRAPOLATION);
        Some(sim + self.rate.unwrap_or(0.0) * ahead.as_secs_f64())
    }

    /// Measured simulated seconds per wall second, once the clock has
    /// advanced for a while.
    pub fn rate(&self) -> Option<f64> {
        self.rate
    }

    /// Wall time since the clock last moved forward (or since its first
    /// sample); `None` before any sample.
    pub fn still_for(&self, at: Instant) -> Option<Duration> {
        self.last_advance.map(|w| at.saturating_duration_since(w))
    }
}

/// Wall time to sleep before looking again, when the command due at node
/// time `target` is not due yet at `now` (node time): the remaining
/// simulated time at the measured rate, in slices of at most 5 ms.
pub fn wait_slice(now: f64, target: f64, rate: Option<f64>) -> Duration {
    let slice = Duration::from_millis(5);
    match rate {
        Some(r) if r > 0.0 && target > now => {
            Duration::from_secs_f64(((target - now) / r).min(slice.as_secs_f64()))
        }
        _ => Duration::from_millis(1),
    }
}

/// How [`play_commands`] paces a command stream.
#[derive(Debug, Clone, PartialEq)]
pub struct Pacing {
    /// By wall time (as `ros2 bag play`) instead of the node's clock.
    pub wall_clock: bool,
    /// How long to wait for the node's subscription and first clock sample.
    pub wait: Duration,
    /// The topic the commands go out on (for messages).
    pub command_topic: String,
    /// The node's clock topic (for messages).
    pub clock_topic: String,
    /// Where DDS looks, e.g. `ROS domain 17, loopback only` (for messages).
    pub domain: String,
}

/// Why a command stream could not be played.
#[derive(Debug, thiserror::Error)]
pub enum PlaybackError {
    #[error(
        "no subscriber on `{topic}` within {waited} s ({domain}): is the node running, on the \
         same ROS_DOMAIN_ID and (if in a network namespace) in the same one? (--publish-topic \
         names another topic, --wait gives it longer)"
    )]
    NoSubscriber {
        topic: String,
        waited: f64,
        domain: String,
    },
    #[error(
        "a subscriber on `{topic}` matched but no sample arrived on `{clock_topic}` within \
         {waited} s: pace by wall time with --wall-clock if the node publishes no clock"
    )]
    NoClock {
        topic: String,
        clock_topic: String,
        waited: f64,
    },
    #[error(
        "the node's clock (`{clock_topic}`) has stood at t = {time:.6} s for {stalled} s; \
         {published} of {total} commands were published (a node frozen after a solver \
         failure, or stopped, does not advance)"
    )]
    Stalled {
        clock_topic: String,
        time: f64,
        stalled: u64,
        published: usize,
        total: usize,
    },
    #[error("command {index} ({speed} m/s at t = {time:.6} s): {source}")]
    Publish {
        index: usize,
        speed: f64,
        time: f64,
        source: super::DdsError,
    },
}

/// How a command stream was played.
#[derive(Debug, Clone, PartialEq)]
pub struct PlaybackReport {
    pub published: usize,
    /// The node's time at the first command (paced by its clock).
    pub anchor: Option<f64>,
    /// Recorded time of the last command [s].
    pub span: f64,
    /// Largest lateness of a command [s] (simulated time by the node's
    /// clock, or wall time).
    pub max_late: f64,
    /// The subscriber was gone at the end.
    pub subscriber_left: bool,
}

/// Wall time after the match before the first command, so that the node's
/// reader has matched the player's writer too (discovery runs both ways).
const SETTLE: Duration = Duration::from_millis(300);
/// How long the player stays after the last command, so that a lost
/// sample is resent (reliable QoS) before the writer goes away.
const LINGER: Duration = Duration::from_secs(1);
/// A node clock that stands still this long while commands are due means
/// the node stopped (or is frozen).
const STALLED: Duration = Duration::from_secs(5);

/// Waits for the node, then publishes `commands` (log times offset so the
/// first is 0) through `player`: the first at once, each other when the
/// node's clock (or the wall clock) has advanced by its recorded interval.
pub fn play_commands(
    player: &super::CommandPlayer,
    commands: &[ScheduledCommand],
    pacing: &Pacing,
) -> Result<PlaybackReport, PlaybackError> {
    let start = Instant::now();
    while player.matched_subscribers() == 0 {
        if start.elapsed() > pacing.wait {
            return Err(PlaybackError::NoSubscriber {
                topic: pacing.command_topic.clone(),
                waited: pacing.wait.as_secs_f64(),
                domain: pacing.domain.clone(),
            });
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    std::thread::sleep(SETTLE);

    let mut clock = NodeClock::new();
    let mut samples = Vec::new();
    let mut observe = |clock: &mut NodeClock| {
        samples.clear();
        player.drain_clock(&mut samples);
        let now = Instant::now();
        for &t in &samples {
            clock.observe(t, now);
        }
    };
    if !pacing.wall_clock {
        while clock.now(Instant::now()).is_none() {
            if start.elapsed() > pacing.wait + SETTLE {
                return Err(PlaybackError::NoClock {
                    topic: pacing.command_topic.clone(),
                    clock_topic: pacing.clock_topic.clone(),
                    waited: pacing.wait.as_secs_f64(),
                });
            }
            std::thread::sleep(Duration::from_millis(5));
            observe(&mut clock);
        }
    }

    let wall_anchor = Instant::now();
    let mut anchor: Option<f64> = None;
    let mut max_late = 0.0f64;
    for (i, c) in commands.iter().enumerate() {
        let offset = c.log_time as f64 * 1e-9;
        if pacing.wall_clock {
            let due = wall_anchor + Duration::from_secs_f64(offset);
            if let Some(w) = due.checked_duration_since(Instant::now()) {
                std::thread::sleep(w);
            }
            max_late = max_late.max(Instant::now().duration_since(due).as_secs_f64());
        } else {
            loop {
                observe(&mut clock);
                let now = Instant::now();
                let t = clock.now(now).expect("a clock sample was seen");
                let target = *anchor.get_or_insert(t) + offset;
                if t >= target {
                    max_late = max_late.max(t - target);
                    break;
                }
                if clock.still_for(now).is_some_and(|d| d > STALLED) {
                    return Err(PlaybackError::Stalled {
                        clock_topic: pacing.clock_topic.clone(),
                        time: t,
                        stalled: STALLED.as_secs(),
                        published: i,
                        total: commands.len(),
                    });
                }
                std::thread::sleep(wait_slice(t, target, clock.rate()));
            }
        }
        player
            .publish(c.value)
            .map_err(|source| PlaybackError::Publish {
                index: i,
                speed: c.value,
                time: offset,
                source,
            })?;
    }
    std::thread::sleep(LINGER);
    Ok(PlaybackReport {
        published: commands.len(),
        anchor,
        span: commands.last().map_or(0.0, |c| c.log_time as f64 * 1e-9),
        max_late,
        subscriber_left: player.matched_subscribers() == 0,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ms(t: u64) -> Duration {
        Duration::from_millis(t)
    }

    #[test]
    fn a_steady_clock_is_extrapolated_at_its_rate_and_no_further_than_the_cap() {
        let w0 = Instant::now();
        let mut c = NodeClock::new();
        assert_eq!(c.now(w0), None);
        // A node at real-time factor 0.5 publishing every 20 ms of sim time.
        for k in 0..10u64 {
            c.observe(0.02 * k as f64, w0 + ms(40 * k));
        }
        let rate = c.rate().expect("rate measured");
        assert!((rate - 0.5).abs() < 1e-9, "{rate}");
        let last = w0 + ms(360);
        let t = c.now(last + ms(30)).unwrap();
        assert!((t - (0.18 + 0.015)).abs() < 1e-9, "{t}");
        // A stalled node: never more than MAX_EXTRAPOLATION ahead.
        let t = c.now(last + Duration::from_secs(5)).unwrap();
        assert!((t - (0.18 + 0.5 * MAX_EXTRAPOLATION.as_secs_f64())).abs() < 1e-9);
        assert_eq!(c.still_for(last + ms(70)), Some(ms(70)));
    }

    #[test]
    fn a_held_clock_has_no_rate_and_the_first_advance_starts_a_new_one() {
        let w0 = Instant::now();
        let mut c = NodeClock::new();
        // Held at 0, republished once a second.
        c.observe(0.0, w0);
        c.observe(0.0, w0 + ms(1000));
        assert_eq!(c.rate(), None);
        assert_eq!(c.now(w0 + ms(1050)), Some(0.0));
        // Released at w0 + 1200 ms; samples every 20 ms at real time: the
        // held second must not dilute the rate.
        c.observe(0.02, w0 + ms(1220));
        assert_eq!(c.rate(), None, "one advancing sample gives no rate");
        assert_eq!(c.now(w0 + ms(1230)), Some(0.02));
        c.observe(0.04, w0 + ms(1240));
        c.observe(0.06, w0 + ms(1260));
        let rate = c.rate().unwrap();
        assert!((rate - 1.0).abs() < 1e-9, "{rate}");
    }

    #[test]
    fn a_clock_that_goes_back_starts_over() {
        let w0 = Instant::now();
        let mut c = NodeClock::new();
        for k in 0..5u64 {
            c.observe(1.0 + 0.02 * k as f64, w0 + ms(20 * k));
        }
        assert!(c.rate().is_some());
        c.observe(0.0, w0 + ms(100));
        assert_eq!(c.rate(), None);
        assert_eq!(c.now(w0 + ms(150)), Some(0.0));
    }

    #[test]
    fn waits_are_short_slices_of_the_remaining_time() {
        assert_eq!(
            wait_slice(1.0, 1.002, Some(1.0)),
            Duration::from_secs_f64(0.002)
        );
        assert_eq!(wait_slice(1.0, 2.0, Some(1.0)), ms(5));
        assert_eq!(wait_slice(1.0, 2.0, None), ms(1));
        assert_eq!(wait_slice(1.0, 2.0, Some(0.0)), ms(1));
    }
}
