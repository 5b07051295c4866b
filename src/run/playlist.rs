//! What `boomsim publish` plays into a live node: every command stream a
//! recording holds, merged into the one order in which the recorded node
//! handed them to its core.
//!
//! A node's recording holds three command streams, each at the simulated
//! time of the step boundary where it was handed over
//! (the contract of [`crate::run`]; in a node, what its
//! [`crate::run::RunRecording`] writes):
//!
//! * speed commands (`std_msgs/msg/Float64` \[m/s\] on the speed topic,
//!   `/boom/deploy_speed`);
//! * hub rate commands of a turning base (`std_msgs/msg/Float64` \[rad/s\] on
//!   `base_rate` beside it);
//! * accepted `~/deploy_to` goals (`boomsim_msgs/msg/LengthGoal` on
//!   `length_goal` beside it).
//!
//! A preempted goal shows as the next goal, and a speed command that took
//! over a goal as itself; a goal reached leaves nothing (the core ends
//! it). A cancelled goal shows as the 0 m/s speed command the node handed
//! over for it (the cancel's brake is that command, recorded as the
//! watchdog's zero is, after the commands received at its boundary) and,
//! in recordings that have it, a `boomsim_msgs/msg/GoalCancel` at the same
//! log time on `length_goal_cancel` beside the goals. Such a pair is one
//! item, a cancel ([`PlayAction::Cancel`]): the live node then brakes by
//! itself, handing its core the same 0 m/s, and ends its goal CANCELED as
//! the recorded one. Without the marker (older recordings) the 0 m/s is
//! played as a speed command, which gives the core the same calls too but
//! ends the live goal ABORTED (a speed command took over). Playing the
//! list as it is therefore gives the node the same calls of its core.
//!
//! At one boundary the node takes goals first, then hub rates, then speed
//! commands, then a cancel's brake
//! ([`crate::run::CommandSchedule::apply_due_goals`], the node's step
//! boundary); items of the same log time are ordered so, each stream in
//! file order.

use crate::record::Recording;
use crate::wire::topics::{goal_cancel_topic, length_goal_topic};
use crate::wire::{GoalCancel, LengthGoal};

use super::schedule::{CommandSchedule, Offset, ScheduleError, ScheduledCommand};

/// What one item of a play list does to the node.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum PlayAction {
    /// A `~/deploy_to` goal.
    Goal(LengthGoal),
    /// A hub rate command \[rad/s\].
    HubRate(f64),
    /// A speed command \[m/s\].
    Speed(f64),
    /// A `~/deploy_to` cancel of the goal in force (it names that goal as
    /// it was sent), in place of its brake's 0 m/s speed command.
    Cancel(GoalCancel),
}

impl PlayAction {
    /// The order of items handed over at one boundary.
    fn rank(&self) -> u8 {
        match self {
            PlayAction::Goal(_) => 0,
            PlayAction::HubRate(_) => 1,
            // (A cancel's brake follows the commands of its boundary.)
            PlayAction::Speed(_) | PlayAction::Cancel(_) => 2,
        }
    }
}

/// What an item is, for messages (`speed command 0.1 m/s`).
impl std::fmt::Display for PlayAction {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            PlayAction::Speed(v) => write!(f, "speed command {v} m/s"),
            PlayAction::HubRate(r) => write!(f, "hub rate command {r} rad/s"),
            PlayAction::Goal(g) if g.max_speed == 0.0 => {
                write!(f, "goal to {} m at deployment.max_speed", g.target_length)
            }
            PlayAction::Goal(g) => {
                write!(
                    f,
                    "goal to {} m at up to {} m/s",
                    g.target_length, g.max_speed
                )
            }
            PlayAction::Cancel(c) => write!(f, "cancel of the goal to {} m", c.target_length),
        }
    }
}

/// One item: its log time \[ns\] (simulated time from the run's start, or
/// offset, see [`Offset`]) and what it does.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlayItem {
    pub log_time: u64,
    pub action: PlayAction,
}

impl PlayItem {
    /// Its log time in seconds (`log_time` is in ns).
    pub fn time(&self) -> f64 {
        self.log_time as f64 * 1e-9
    }
}

/// The topics of the file the streams were read from.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct PlaylistTopics {
    pub speed: String,
    pub hub_rate: String,
    pub goal: String,
    pub cancel: String,
}

impl PlaylistTopics {
    /// The speed topic given, and the three beside it
    /// (`/sat1/boom/deploy_speed` gives `/sat1/boom/base_rate`,
    /// `/sat1/boom/length_goal` and `/sat1/boom/length_goal_cancel`).
    pub fn beside(speed_topic: &str) -> PlaylistTopics {
        let hub_rate = match speed_topic.rsplit_once('/') {
            Some((parent, _)) => format!("{parent}/base_rate"),
            None => "base_rate".to_owned(),
        };
        PlaylistTopics {
            speed: speed_topic.to_owned(),
            hub_rate,
            goal: length_goal_topic(speed_topic),
            cancel: goal_cancel_topic(speed_topic),
        }
    }
}

/// How many items of each stream.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct StreamCounts {
    pub goals: usize,
    pub hub_rates: usize,
    pub speeds: usize,
    pub cancels: usize,
}

/// The command streams of a recording, merged (module docs).
#[derive(Debug, Clone, PartialEq)]
pub struct Playlist {
    items: Vec<PlayItem>,
    topics: PlaylistTopics,
}

impl Playlist {
    /// `items` stably sorted into the order of the module docs.
    pub fn new(mut items: Vec<PlayItem>, topics: PlaylistTopics) -> Playlist {
        items.sort_by_key(|i| (i.log_time, i.action.rank()));
        Playlist { items, topics }
    }

    /// The streams of `rec` beside `speed_topic`: the speed commands (the
    /// topic must be there, a `std_msgs/msg/Float64` one), the hub rates
    /// and the goals if the file has their topics. With
    /// [`Offset::FirstToZero`] (a command log with wall-clock times) the
    /// first item of all streams is put at 0, the others keep their
    /// intervals from it; goals are read only from a boomsim recording
    /// ([`Offset::None`]), as a replay reads them.
    pub fn from_recording(
        rec: &Recording,
        speed_topic: &str,
        offset: Offset,
    ) -> Result<Playlist, ScheduleError> {
        let topics = PlaylistTopics::beside(speed_topic);
        let command = |c: &ScheduledCommand, hub: bool| PlayItem {
            log_time: c.log_time,
            action: if hub {
                PlayAction::HubRate(c.command.value())
            } else {
                PlayAction::Speed(c.command.value())
            },
        };
        let speeds = CommandSchedule::from_recording(rec, &topics.speed, Offset::None)?;
        let mut items: Vec<PlayItem> = speeds
            .commands()
            .iter()
            .map(|c| command(c, false))
            .collect();
        if rec.channel(&topics.hub_rate).is_some() {
            let rates = CommandSchedule::from_recording(rec, &topics.hub_rate, Offset::None)?;
            items.extend(rates.commands().iter().map(|c| command(c, true)));
        }
        if offset == Offset::None && rec.channel(&topics.goal).is_some() {
            for (log_time, goal) in rec.decode::<LengthGoal>(&topics.goal)? {
                items.push(PlayItem {
                    log_time,
                    action: PlayAction::Goal(goal),
                });
            }
        }
        if offset == Offset::None && rec.channel(&topics.cancel).is_some() {
            for (log_time, cancel) in rec.decode::<GoalCancel>(&topics.cancel)? {
                take_brake(&mut items, log_time);
                items.push(PlayItem {
                    log_time,
                    action: PlayAction::Cancel(cancel),
                });
            }
        }
        if offset == Offset::FirstToZero {
            let base = items.iter().map(|i| i.log_time).min().unwrap_or(0);
            for i in &mut items {
                i.log_time -= base;
            }
        }
        Ok(Playlist::new(items, topics))
    }

    /// A boomsim recording whose first item comes after t = 0 (a node run,
    /// where the boom started at the configured `deployment.speed`): that
    /// speed at 0 first, which changes nothing in the boom and starts a
    /// node held with `--start-paused` at the recording's start. Nothing
    /// is added when something is at 0 already (a goal or a speed command
    /// there starts the node; an added speed after a goal at 0 would end
    /// it). Returns whether it was added.
    pub fn start_with_speed(&mut self, initial_speed: f64) -> bool {
        let starts = |i: &PlayItem| {
            i.log_time == 0 && matches!(i.action, PlayAction::Speed(_) | PlayAction::Goal(_))
        };
        if self.items.is_empty() || self.items.iter().any(starts) {
            return false;
        }
        self.items.insert(
            0,
            PlayItem {
                log_time: 0,
                action: PlayAction::Speed(initial_speed),
            },
        );
        true
    }

    pub fn items(&self) -> &[PlayItem] {
        &self.items
    }

    pub fn is_empty(&self) -> bool {
        self.items.is_empty()
    }

    pub fn topics(&self) -> &PlaylistTopics {
        &self.topics
    }

    pub fn counts(&self) -> StreamCounts {
        let mut n = StreamCounts::default();
        for i in &self.items {
            match i.action {
                PlayAction::Goal(_) => n.goals += 1,
                PlayAction::HubRate(_) => n.hub_rates += 1,
                PlayAction::Speed(_) => n.speeds += 1,
                PlayAction::Cancel(_) => n.cancels += 1,
            }
        }
        n
    }
}

/// Removes the brake of a cancel recorded at `log_time`: the last speed
/// command of that time, if it is 0 m/s (the node hands the brake over
/// after the commands received at that boundary).
fn take_brake(items: &mut Vec<PlayItem>, log_time: u64) {
    let brake = items
        .iter()
        .rposition(|i| i.log_time == log_time && matches!(i.action, PlayAction::Speed(_)));
    if let Some(k) = brake.filter(|&k| items[k].action == PlayAction::Speed(0.0)) {
        items.remove(k);
    }
}

#[cfg(test)]
mod tests {
    //! The play list against the offline replay of the same file: both
    //! read the node's three streams, so handing the play list's items to a
    //! core by their log times (the contract of [`crate::run`]) must give
    //! the replay's states bit for bit.
    use super::*;
    use crate::config;
    use crate::core::Simulation;
    use crate::record::{RecordOptions, Recorder, RunMetadata};
    use crate::wire::{convert, sim_time_nanos, BoomState};

    fn params() -> crate::core::Params {
        config::from_toml_str(
            config::DEFAULT_TOML,
            "default",
            &[
                "solver.elements=4".into(),
                "solver.time_step=0.01".into(),
                "base.mode=prescribed".into(),
                "base.hub_radius=0.2".into(),
                "base.max_rate=3".into(),
                "base.max_angular_acceleration=5".into(),
            ],
        )
        .unwrap()
        .params
    }

    fn scratch(name: &str) -> std::path::PathBuf {
        let dir = std::env::temp_dir().join(format!("boomsim-playlist-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        dir.join(name)
    }

    fn goal(target_length: f64, max_speed: f64) -> PlayAction {
        PlayAction::Goal(LengthGoal {
            target_length,
            max_speed,
        })
    }

    /// A file with the three streams as a node writes them (goals before
    /// the commands of their boundary, rates before speeds), some at the
    /// same boundary, and a cancel's brake after a command received at its
    /// boundary, with the cancel marker beside it if `marker`.
    fn node_like_recording(path: &std::path::Path, marker: bool) {
        let mut rec =
            Recorder::create(path, &RecordOptions::default(), &RunMetadata::default()).unwrap();
        let h = 0.01;
        rec.write_hub_rate_command(5.0 * h, 1.5).unwrap();
        rec.write_command(5.0 * h, 0.1).unwrap();
        let g = |t, v| LengthGoal {
            target_length: t,
            max_speed: v,
        };
        rec.write_length_goal(12.0 * h, &g(0.4, 0.15)).unwrap();
        rec.write_length_goal(30.0 * h, &g(0.25, 0.0)).unwrap();
        rec.write_hub_rate_command(30.0 * h, -0.5).unwrap();
        rec.write_command(41.0 * h, 0.02).unwrap();
        rec.write_command(41.0 * h, 0.0).unwrap();
        if marker {
            let cancel = GoalCancel {
                target_length: 0.25,
                max_speed: 0.0,
            };
            rec.write_goal_cancel(41.0 * h, &cancel).unwrap();
        }
        rec.finish().unwrap();
    }

    #[test]
    fn the_three_streams_merge_in_the_order_the_node_handed_them_over() {
        let path = scratch("node.mcap");
        node_like_recording(&path, true);
        let rec = Recording::open(&path).unwrap();
        let mut list = Playlist::from_recording(&rec, "/boom/deploy_speed", Offset::None).unwrap();
        let h = 0.01;
        let at = |k: f64| sim_time_nanos(k * h);
        let expected = vec![
            (at(5.0), PlayAction::HubRate(1.5)),
            (at(5.0), PlayAction::Speed(0.1)),
            (at(12.0), goal(0.4, 0.15)),
            (at(30.0), goal(0.25, 0.0)),
            (at(30.0), PlayAction::HubRate(-0.5)),
            (at(41.0), PlayAction::Speed(0.02)),
            (
                at(41.0),
                PlayAction::Cancel(GoalCancel {
                    target_length: 0.25,
                    max_speed: 0.0,
                }),
            ),
        ];
        let got: Vec<_> = list
            .items()
            .iter()
            .map(|i| (i.log_time, i.action))
            .collect();
        assert_eq!(got, expected);
        assert_eq!(
            list.counts(),
            StreamCounts {
                goals: 2,
                hub_rates: 2,
                speeds: 2,
                cancels: 1
            }
        );
        // Nothing at 0: the initial speed opens the list.
        assert!(list.start_with_speed(0.05));
        assert_eq!(list.items()[0].action, PlayAction::Speed(0.05));
        assert!(!list.start_with_speed(0.05), "added once");

        // The oracle: the offline replay's schedule of the same file.
        let mut schedule = CommandSchedule::from_recording_with_hub(
            &rec,
            "/boom/deploy_speed",
            "/boom/base_rate",
            Offset::None,
        )
        .unwrap();
        let mut by_schedule = Simulation::new(params()).unwrap();
        let mut by_list = Simulation::new(params()).unwrap();
        let mut next = 0;
        let state = |s: &Simulation| {
            let mut b = BoomState::default();
            convert::fill_boom_state(&s.snapshot(), &mut b);
            b
        };
        for k in 0..60 {
            schedule.apply_due_goals(&mut by_schedule, |_, r| {
                r.unwrap();
            });
            schedule.apply_due(&mut by_schedule, |_, _, _| {});
            let now = sim_time_nanos(by_list.time());
            while let Some(item) = list.items().get(next).filter(|i| i.log_time <= now) {
                match item.action {
                    PlayAction::Goal(g) => {
                        let speed = (g.max_speed != 0.0).then_some(g.max_speed);
                        by_list.set_length_goal(g.target_length, speed).unwrap();
                    }
                    PlayAction::HubRate(r) => {
                        by_list.set_commanded_hub_rate(r).unwrap();
                    }
                    PlayAction::Speed(v) => {
                        by_list.set_commanded_speed(v).unwrap();
                    }
                    // The node's brake (`Inbox::brake`, handed over as 0 m/s).
                    PlayAction::Cancel(_) => {
                        by_list.set_commanded_speed(0.0).unwrap();
                    }
                }
                next += 1;
            }
            by_schedule.step().unwrap();
            by_list.step().unwrap();
            assert_eq!(state(&by_list), state(&by_schedule), "step {k}");
        }
        assert_eq!(next, list.items().len());
    }

    /// A command log (wall-clock times): the earliest item of either
    /// stream goes to 0 and both keep their intervals; goals are not read.
    #[test]
    fn a_command_log_is_shifted_by_its_earliest_item_of_any_stream() {
        let path = scratch("log.mcap");
        node_like_recording(&path, true);
        let rec = Recording::open(&path).unwrap();
        let list =
            Playlist::from_recording(&rec, "/boom/deploy_speed", Offset::FirstToZero).unwrap();
        let times: Vec<u64> = list.items().iter().map(|i| i.log_time).collect();
        let h = 0.01;
        let d = |k: f64| sim_time_nanos(k * h) - sim_time_nanos(5.0 * h);
        assert_eq!(times, vec![0, 0, d(30.0), d(41.0), d(41.0)]);
        assert_eq!((list.counts().goals, list.counts().cancels), (0, 0));
    }

    /// A recording without cancel markers (written before they were):
    /// the brake is played as the 0 m/s speed command it is recorded as,
    /// the rest as with the marker.
    #[test]
    fn without_a_cancel_marker_the_brake_plays_as_a_speed_command() {
        let (with, without) = (scratch("marker.mcap"), scratch("no-marker.mcap"));
        node_like_recording(&with, true);
        node_like_recording(&without, false);
        let list = |path: &std::path::Path| {
            let rec = Recording::open(path).unwrap();
            Playlist::from_recording(&rec, "/boom/deploy_speed", Offset::None).unwrap()
        };
        let (a, b) = (list(&with), list(&without));
        let last = a.items().len() - 1;
        assert!(matches!(a.items()[last].action, PlayAction::Cancel(_)));
        assert_eq!(b.items()[last].action, PlayAction::Speed(0.0));
        assert_eq!(a.items()[last].log_time, b.items()[last].log_time);
        assert_eq!(a.items()[..last], b.items()[..last]);
        assert_eq!(b.counts().cancels, 0);
    }

    /// The topics beside the speed topic, as a namespaced node names them.
    #[test]
    fn the_streams_are_read_beside_the_speed_topic() {
        assert_eq!(
            PlaylistTopics::beside("/sat1/boom/deploy_speed"),
            PlaylistTopics {
                speed: "/sat1/boom/deploy_speed".into(),
                hub_rate: "/sat1/boom/base_rate".into(),
                goal: "/sat1/boom/length_goal".into(),
                cancel: "/sat1/boom/length_goal_cancel".into(),
            }
        );
    }

    /// A goal at 0 starts a held node by itself: no initial speed is put
    /// after it (it would end the goal).
    #[test]
    fn no_initial_speed_follows_a_goal_at_zero() {
        let topics = PlaylistTopics::beside("/boom/deploy_speed");
        let mut list = Playlist::new(
            vec![
                PlayItem {
                    log_time: 0,
                    action: goal(0.3, 0.0),
                },
                PlayItem {
                    log_time: 0,
                    action: PlayAction::HubRate(1.0),
                },
            ],
            topics,
        );
        assert!(!list.start_with_speed(0.05));
        assert_eq!(list.items().len(), 2);
    }
}
