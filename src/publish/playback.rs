//! Pacing of `boomsim publish` (alias `replay --publish`): when each item
//! of a recording's play list ([`crate::run::playlist`]: speed commands,
//! hub rates, `~/deploy_to` goals and cancels) goes out, read off the
//! simulator's own `/clock`.
//!
//! `ros2 bag play` paces by wall time. A simulator node need not run at
//! real time (`--real-time-factor`, a machine too slow for the mesh, a node
//! held with `--start-paused`), so commands paced by wall time would meet
//! it at the wrong *simulated* times. The player therefore paces by the
//! node's clock: the first item goes out as soon as the node listens,
//! at node time `t_a` (the anchor), and item `i` with recorded time
//! `t_i` (offset so the first is 0) when the node's clock reaches
//! `t_a + t_i`.
//!
//! Why that lands on the recorded boundary: the node publishes `/clock`
//! `t` right after the step that ends at `t`, then waits for the wall time
//! of the next step (`h` over the real-time factor) and only then takes
//! the commands and goals of boundary `t` ([`super`]'s loop). An item sent
//! once the node has published `t_a + t_i` therefore meets the boundary
//! `t_a + t_i` when its delivery (and the player's own latency) fits in
//! that wait, and the next one otherwise. When the node publishes its
//! clock every step (`--publish-rate` of 1/h) the player waits for that
//! very sample ([`NodeClock::is_due`]; `h` is the recording's), so an item
//! never lands a step early; with sparser samples it goes out on the
//! extrapolated clock (below), which a node falling behind its pace can
//! outrun by a step. A recording fed to a node held at 0 with
//! `--start-paused` (`t_a = 0`) is then re-run on the recorded boundaries;
//! the node's own recording says where each item landed.
//!
//! `/clock` arrives at the node's publication rate (50 Hz by default), so
//! between samples the node's time is extrapolated with the rate measured
//! over the run ([`NodeClock`]): the lateness of an item is then the DDS
//! delivery time plus at most one step, not one clock period. The
//! extrapolation never runs further than [`MAX_EXTRAPOLATION`] past the
//! last sample, so a node that stalls or stops does not receive the rest
//! of the stream early.
//!
//! Before anything is sent, [`play`] waits for every endpoint the list
//! needs and refuses a stream the node cannot take (hub rates for a node
//! with a fixed base; goals without its action server), naming it. A goal
//! the node rejects (it answers each) stops the play with an error naming
//! it. [`play`] is the player's loop, beside its DDS side
//! ([`super::player::NodePlayer`]); `boomsim publish` is its front end.

use std::time::{Duration, Instant};

use super::player::NodePlayer;
use crate::run::playlist::{PlayAction, PlayItem, Playlist, StreamCounts};
use crate::wire::convert::{BASE_FRAME, HUB_FRAME};

/// Longest wall time the clock is extrapolated past its last sample.
pub const MAX_EXTRAPOLATION: Duration = Duration::from_millis(100);

/// Shortest wall interval over which a clock rate is measured.
const MIN_RATE_WINDOW: Duration = Duration::from_millis(20);

/// The node's simulated time as seen through its `/clock` samples.
#[derive(Debug, Clone, Default)]
pub struct NodeClock {
    /// Latest sample: simulated time \[s\] and when it was received.
    last: Option<(f64, Instant)>,
    /// First sample of the current advancing stretch (the rate's base).
    advancing_since: Option<(f64, Instant)>,
    /// Simulated seconds per wall second over the current stretch.
    rate: Option<f64>,
    /// Wall time of the latest sample that moved the clock forward.
    last_advance: Option<Instant>,
    /// Simulated time between the last two samples that moved it forward.
    spacing: Option<f64>,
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
                self.spacing = Some(sim - previous);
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
                self.spacing = None;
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

    /// The latest sample \[s\], as received (not extrapolated).
    pub fn last_sample(&self) -> Option<f64> {
        self.last.map(|(sim, _)| sim)
    }

    /// Whether the item due at node time `target` may go out now, at
    /// extrapolated node time `now`. When the samples come every step of
    /// `step` \[s\] (or more often), it waits for the sample that reaches
    /// `target`: the node publishes it after it has taken the commands of
    /// the boundary before, so the item cannot land a step early, as an
    /// extrapolation past a node that fell behind its pace would make it
    /// (seen on a loaded machine). With sparser samples (the node's
    /// default 50 Hz) the extrapolation decides alone.
    pub fn is_due(&self, now: f64, target: f64, step: Option<f64>) -> bool {
        if now < target {
            return false;
        }
        match (step, self.spacing, self.last_sample()) {
            (Some(h), Some(spacing), Some(sample)) if spacing <= h * (1.0 + 1e-6) => {
                // (1 ns: the sample and the target are rounded apart.)
                sample >= target - 1e-9
            }
            _ => true,
        }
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

/// How [`play`] paces a play list.
#[derive(Debug, Clone, PartialEq)]
pub struct Pacing {
    /// By wall time (as `ros2 bag play`) instead of the node's clock.
    pub wall_clock: bool,
    /// How long to wait for the node's endpoints and first clock sample.
    pub wait: Duration,
    /// Where DDS looks, e.g. `ROS domain 17, loopback only` (for messages).
    pub domain: String,
    /// The recorded run's time step \[s\], if known ([`NodeClock::is_due`]).
    pub step: Option<f64>,
}

/// Why a play list could not be played.
#[derive(Debug, thiserror::Error)]
pub enum PlaybackError {
    #[error(
        "no subscriber on `{topic}` within {waited} s ({domain}): is the node running, on the \
         same ROS_DOMAIN_ID and (if in a network namespace) in the same one, under the same \
         namespace (`--ros-args -r __ns:=...` as given to the node)? (--wait gives it longer)"
    )]
    NoSubscriber {
        topic: String,
        waited: f64,
        domain: String,
    },
    #[error("the recording's {stream}, but {why}; nothing was sent")]
    CannotTake { stream: String, why: String },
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
         {published} of {total} items were sent (a node frozen after a solver \
         failure, or stopped, does not advance)"
    )]
    Stalled {
        clock_topic: String,
        time: f64,
        stalled: u64,
        published: usize,
        total: usize,
    },
    #[error("item {index} ({what} at t = {time:.6} s): {source}")]
    Send {
        index: usize,
        what: String,
        time: f64,
        source: crate::node::DdsError,
    },
    #[error(
        "item {index} ({what} at t = {time:.6} s) was rejected by `{action}` (the node says \
         why on /rosout); the live run has left the recorded one, so the rest was not sent"
    )]
    GoalRejected {
        index: usize,
        what: String,
        time: f64,
        action: String,
    },
    #[error("{count} goals sent to `{action}` had no answer within {waited} s")]
    NoGoalAnswer {
        count: usize,
        action: String,
        waited: f64,
    },
}

/// How a play list was played.
#[derive(Debug, Clone, PartialEq)]
pub struct PlaybackReport {
    /// Items sent, per stream.
    pub published: StreamCounts,
    /// The node's time at the first item (paced by its clock).
    pub anchor: Option<f64>,
    /// Recorded time of the last item \[s\].
    pub span: f64,
    /// Largest lateness of an item \[s\] (simulated time by the node's
    /// clock, or wall time).
    pub max_late: f64,
    /// The node's speed subscriber was gone at the end.
    pub subscriber_left: bool,
}

/// Wall time after the match before the first item, so that the node's
/// reader has matched the player's writer too (discovery runs both ways).
const SETTLE: Duration = Duration::from_millis(300);
/// How long the player stays after the last item, so that a lost sample
/// is resent (reliable QoS) before the writer goes away.
const LINGER: Duration = Duration::from_secs(1);
/// A node clock that stands still this long while items are due means
/// the node stopped (or is frozen).
const STALLED: Duration = Duration::from_secs(5);
/// How long the answers to the goals sent are waited for after the last
/// item.
const GOAL_ANSWER_WAIT: Duration = Duration::from_secs(5);

/// Waits until `ready` says yes (polled every 10 ms) or `until` passes.
fn wait_until(until: Instant, mut ready: impl FnMut() -> bool) -> bool {
    loop {
        if ready() {
            return true;
        }
        if Instant::now() > until {
            return false;
        }
        std::thread::sleep(Duration::from_millis(10));
    }
}

/// Waits for every endpoint of the node that `list` needs and checks that
/// the node can take each stream the list holds; sends nothing.
fn wait_for_node(
    player: &NodePlayer,
    list: &Playlist,
    pacing: &Pacing,
    start: Instant,
) -> Result<(), PlaybackError> {
    let names = player.names();
    let until = start + pacing.wait;
    let waited = pacing.wait.as_secs_f64();
    if !wait_until(until, || player.speed_subscribers() > 0) {
        return Err(PlaybackError::NoSubscriber {
            topic: names.speed.clone(),
            waited,
            domain: pacing.domain.clone(),
        });
    }
    let counts = list.counts();
    let topics = list.topics();
    if counts.hub_rates > 0 {
        let stream = format!(
            "{} hub rate commands on `{}` are for a turning base",
            counts.hub_rates, topics.hub_rate
        );
        let mut frame = None;
        let seen = wait_until(until, || {
            frame = player.latest_position_frame().or(frame.take());
            frame.is_some() && player.hub_rate_subscribers() > 0
        });
        match frame.as_deref() {
            Some(BASE_FRAME) => {
                return Err(PlaybackError::CannotTake {
                    stream,
                    why: format!(
                        "the node `{}` has a fixed base (its positions come in `{BASE_FRAME}`; \
                         a turning base gives them in `{HUB_FRAME}`) and refuses them; start \
                         it with the recording's configuration (`boomsim info --config-only \
                         FILE`), whose base.mode is \"prescribed\"",
                        names.node
                    ),
                })
            }
            _ if !seen => {
                return Err(PlaybackError::CannotTake {
                    stream,
                    why: format!(
                        "no tip pose came on `{}` (to tell whether the node's base turns) \
                         with a subscriber on `{}` within {waited} s",
                        names.tip_pose, names.hub_rate
                    ),
                })
            }
            _ => {}
        }
    }
    if counts.goals > 0 && !wait_until(until, || player.action_server_seen()) {
        return Err(PlaybackError::CannotTake {
            stream: format!("{} deploy_to goals on `{}`", counts.goals, topics.goal),
            why: format!(
                "no action server `{}` (boomsim_msgs/action/DeployTo) was found within \
                 {waited} s",
                names.action
            ),
        });
    }
    Ok(())
}

/// The goals sent and not yet answered: (request, item index).
type PendingGoals = Vec<(ros2_client::RmwRequestId, usize)>;

/// The goals sent: those not yet answered, and the id of the last one
/// (the goal in force, which a cancel names).
#[derive(Default)]
struct SentGoals {
    pending: PendingGoals,
    in_force: Option<ros2_client::action::GoalId>,
}

/// Takes the goal answers that came; a rejection is an error naming the
/// goal.
fn take_goal_answers(
    player: &NodePlayer,
    list: &Playlist,
    pending: &mut PendingGoals,
) -> Result<(), PlaybackError> {
    let mut answers = Vec::new();
    player.goal_answers(&mut answers);
    for a in answers {
        let Some(at) = pending.iter().position(|(r, _)| *r == a.request) else {
            continue;
        };
        let (_, index) = pending.remove(at);
        if !a.accepted {
            let item = &list.items()[index];
            return Err(PlaybackError::GoalRejected {
                index,
                what: item.action.to_string(),
                time: item.time(),
                action: player.names().action.clone(),
            });
        }
    }
    Ok(())
}

/// The node's clock as the player sees it, fed from the player's samples.
struct ClockWatch<'a> {
    player: &'a NodePlayer,
    clock: NodeClock,
    samples: Vec<f64>,
}

impl ClockWatch<'_> {
    fn observe(&mut self) {
        self.samples.clear();
        self.player.drain_clock(&mut self.samples);
        let now = Instant::now();
        for &t in &self.samples {
            self.clock.observe(t, now);
        }
    }
}

/// Sends one item.
fn send(
    player: &NodePlayer,
    index: usize,
    item: &PlayItem,
    goals: &mut SentGoals,
) -> Result<(), PlaybackError> {
    let sent = match &item.action {
        PlayAction::Speed(v) => player.speed(*v),
        PlayAction::HubRate(r) => player.hub_rate(*r),
        PlayAction::Goal(g) => player.goal(g).map(|(request, id)| {
            goals.pending.push((request, index));
            goals.in_force = Some(id);
        }),
        PlayAction::Cancel(_) => player.cancel(goals.in_force),
    };
    sent.map_err(|source| PlaybackError::Send {
        index,
        what: item.action.to_string(),
        time: item.time(),
        source,
    })
}

/// Waits for the node (every endpoint the list needs, then its clock),
/// then sends the items of `list` (log times offset so the first is 0)
/// through `player`: the first at once, each other when the node's clock
/// (or the wall clock) has advanced by its recorded interval. Nothing is
/// sent if the node cannot take a stream of the list.
pub fn play(
    player: &NodePlayer,
    list: &Playlist,
    pacing: &Pacing,
) -> Result<PlaybackReport, PlaybackError> {
    let start = Instant::now();
    wait_for_node(player, list, pacing, start)?;
    std::thread::sleep(SETTLE);
    let mut watch = ClockWatch {
        player,
        clock: NodeClock::new(),
        samples: Vec::new(),
    };
    let clock_topic = &player.names().clock;
    if !pacing.wall_clock {
        while watch.clock.now(Instant::now()).is_none() {
            if start.elapsed() > pacing.wait + SETTLE {
                return Err(PlaybackError::NoClock {
                    topic: player.names().speed.clone(),
                    clock_topic: clock_topic.clone(),
                    waited: pacing.wait.as_secs_f64(),
                });
            }
            std::thread::sleep(Duration::from_millis(5));
            watch.observe();
        }
    }

    let wall_anchor = Instant::now();
    let mut anchor: Option<f64> = None;
    let mut max_late = 0.0f64;
    let mut goals = SentGoals::default();
    let items = list.items();
    for (i, item) in items.iter().enumerate() {
        let offset = item.time();
        if pacing.wall_clock {
            let due = wall_anchor + Duration::from_secs_f64(offset);
            while let Some(w) = due.checked_duration_since(Instant::now()) {
                take_goal_answers(player, list, &mut goals.pending)?;
                std::thread::sleep(w.min(Duration::from_millis(5)));
            }
            max_late = max_late.max(Instant::now().duration_since(due).as_secs_f64());
        } else {
            loop {
                take_goal_answers(player, list, &mut goals.pending)?;
                watch.observe();
                let now = Instant::now();
                let t = watch.clock.now(now).expect("a clock sample was seen");
                let target = *anchor.get_or_insert(t) + offset;
                if watch.clock.is_due(t, target, pacing.step) {
                    max_late = max_late.max(t - target);
                    break;
                }
                if watch.clock.still_for(now).is_some_and(|d| d > STALLED) {
                    return Err(PlaybackError::Stalled {
                        clock_topic: clock_topic.clone(),
                        time: t,
                        stalled: STALLED.as_secs(),
                        published: i,
                        total: items.len(),
                    });
                }
                std::thread::sleep(wait_slice(t, target, watch.clock.rate()));
            }
        }
        send(player, i, item, &mut goals)?;
    }
    let answered_by = Instant::now() + GOAL_ANSWER_WAIT;
    let mut answers = Ok(());
    wait_until(answered_by, || {
        answers = take_goal_answers(player, list, &mut goals.pending);
        answers.is_err() || goals.pending.is_empty()
    });
    answers?;
    if !goals.pending.is_empty() {
        return Err(PlaybackError::NoGoalAnswer {
            count: goals.pending.len(),
            action: player.names().action.clone(),
            waited: GOAL_ANSWER_WAIT.as_secs_f64(),
        });
    }
    std::thread::sleep(LINGER);
    Ok(PlaybackReport {
        published: list.counts(),
        anchor,
        span: items.last().map_or(0.0, PlayItem::time),
        max_late,
        subscriber_left: player.speed_subscribers() == 0,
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

    /// Regression test: a hub rate recorded at 0.215 s landed on the
    /// boundary 0.210 s of a node fed at a real-time factor of 0.5 on a
    /// loaded machine: the extrapolation ran past a node that fell behind
    /// its pace. With samples every step, an item waits for the sample of
    /// its time.
    #[test]
    fn with_a_sample_every_step_an_item_waits_for_the_sample_of_its_time() {
        let w0 = Instant::now();
        let h = 0.005;
        let mut c = NodeClock::new();
        for k in 0..=42u64 {
            c.observe(h * k as f64, w0 + ms(10 * k));
        }
        // The node's last sample is 0.210 s; it is late, and the
        // extrapolation says 0.215 s is reached.
        let late = w0 + ms(10 * 42 + 12);
        let now = c.now(late).unwrap();
        assert!(now >= 0.215, "{now}");
        assert!(!c.is_due(now, 0.215, Some(h)));
        // Without knowing the step, or with sparser samples, the
        // extrapolation decides.
        assert!(c.is_due(now, 0.215, None));
        assert!(c.is_due(now, 0.215, Some(h / 2.0)));
        // The sample of 0.215 s (as the clock message rounds it) releases it.
        c.observe(0.0 + 1e-9 * 215_000_000.0, late);
        assert!(c.is_due(c.now(late).unwrap(), 215_000_000.0 * 1e-9, Some(h)));
        // Never before the extrapolated time either.
        assert!(!c.is_due(0.2, 0.215, Some(h)));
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
