//! The command schedule of an offline run: deployment speed and hub rate
//! commands, and a node recording's `~/deploy_to` length goals, each in
//! time order, handed to a [`Simulation`] by the replay contract of
//! [`crate::run`] (a command with log time t is applied before the first
//! step that starts at or after t). Read from a recording's command topics,
//! or made from `simulate --command T=SPEED` and `--base-command T=RATE`.
//!
//! For a command log from elsewhere (`ros2 bag record` of a teleop topic),
//! log times are wall-clock: [`Offset::FirstToZero`] shifts them so that
//! the first command is at 0 and is applied before step 0. The initial
//! motion (the applied speed at t = 0) is still `deployment.speed` of the
//! configuration given.
//!
//! # The payload of a recorded command
//!
//! A `std_msgs/msg/Float64` in CDR is the 4-byte encapsulation header
//! (representation `00 01` little or `00 00` big endian, then two option
//! bytes) and the body: one float64 at body offset 0, where its 8-byte
//! alignment (counted from the body start) needs no padding. The body is 8
//! bytes; the payload, 12 bytes, is a multiple of 4, so the serialized
//! payload padding of XTypes 7.6.3.1.2 (whose count the two low bits of the
//! options carry) is zero. A command whose payload is not exactly those 12
//! bytes (a string or a sequence recorded under the type name, trailing
//! bytes, a nonzero padding count) is not a Float64 and is refused with
//! [`ScheduleError::CommandPayload`], naming topic, log time and length,
//! instead of being read as a speed from its first bytes.

use std::path::PathBuf;

use crate::core::dynamics::CommandOutcome;
use crate::core::{BaseCommandError, CommandError, LengthGoal, LengthGoalError};
use crate::record::{ReadError, Recording};
use crate::wire::{sim_time_nanos, Float64};

use super::inbox::Command;
use super::solver::Solver;
#[cfg(doc)]
use crate::core::Simulation;

/// What a command sets.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum CommandTarget {
    /// The deployment speed [m/s] (`/boom/deploy_speed`,
    /// [`Simulation::set_commanded_speed`]).
    #[default]
    DeploySpeed,
    /// The hub rate [rad/s] of a turning base (`/boom/base_rate`,
    /// [`Simulation::set_commanded_hub_rate`]).
    HubRate,
}

/// One command of a schedule: the [`Command`] (what it sets and the
/// value as handed to the core) and when.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ScheduledCommand {
    /// \[ns\], already offset (see [`Offset`]).
    pub log_time: u64,
    pub command: Command,
}

impl ScheduledCommand {
    /// The command setting `target` to `value` at `log_time` \[ns\].
    pub fn new(log_time: u64, target: CommandTarget, value: f64) -> ScheduledCommand {
        ScheduledCommand {
            log_time,
            command: Command::new(target, value),
        }
    }
}

/// A command the core refused.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum CommandRefusal {
    #[error(transparent)]
    Speed(#[from] CommandError),
    #[error(transparent)]
    HubRate(#[from] BaseCommandError),
}

/// How log times of a file become command times.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Offset {
    /// Log time is simulated time (a boomsim recording).
    None,
    /// The first command's log time becomes 0 (a wall-clock command log).
    FirstToZero,
}

pub use crate::wire::command::FLOAT64_PAYLOAD_BYTES;

/// Why `payload` is not a `std_msgs/msg/Float64` command, or `None` if it
/// is one ([`crate::wire::command::decode_float64_payload`], the one rule).
pub fn float64_payload_problem(payload: &[u8]) -> Option<String> {
    crate::wire::command::decode_float64_payload(payload)
        .err()
        .map(|e| e.to_string())
}

/// A command stream that cannot be scheduled.
#[derive(Debug, thiserror::Error)]
pub enum ScheduleError {
    #[error(transparent)]
    Read(#[from] ReadError),
    #[error(
        "`{}`, topic `{topic}`: command {index} at log time {log_time} ns has a payload of \
         {len} bytes that is not a std_msgs/msg/Float64 ({problem}); accepted is exactly \
         {FLOAT64_PAYLOAD_BYTES} bytes: the 4-byte CDR encapsulation header (00 01 00 00 or \
         00 00 00 00) and one 8-byte float64 [m/s] (was something else recorded under that \
         type name?)",
        path.display()
    )]
    CommandPayload {
        path: PathBuf,
        topic: String,
        index: usize,
        log_time: u64,
        len: usize,
        problem: String,
    },
    #[error("`{}`, topic `{topic}`: command {index} has log time {log_time} ns, before the previous one ({previous} ns); a command stream must be in time order", path.display())]
    OutOfOrder {
        path: PathBuf,
        topic: String,
        index: usize,
        log_time: u64,
        previous: u64,
    },
}

/// A `~/deploy_to` goal of a node's recording (`boomsim_msgs/msg/LengthGoal`
/// on the topic beside the speed commands'): handed to
/// [`Simulation::set_length_goal`] before the commands of the same time, as
/// the node handed it over before the commands of that boundary.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ScheduledGoal {
    /// \[ns\]
    pub log_time: u64,
    /// \[m\]
    pub target_length: f64,
    /// [m/s], 0: `deployment.max_speed`.
    pub max_speed: f64,
}

/// Commands in time order, handed to a [`Simulation`] by the contract of
/// the module docs.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct CommandSchedule {
    commands: Vec<ScheduledCommand>,
    next: usize,
    /// The first this many commands are the initial ones (see
    /// [`CommandSchedule::mark_initial`]).
    initial: usize,
    /// Length goals in time order, and the next one to hand over.
    goals: Vec<ScheduledGoal>,
    next_goal: usize,
}

impl CommandSchedule {
    /// A schedule of `commands`, stably sorted by log time.
    pub fn new(mut commands: Vec<ScheduledCommand>) -> CommandSchedule {
        commands.sort_by_key(|c| c.log_time);
        CommandSchedule {
            commands,
            ..CommandSchedule::default()
        }
    }

    /// The commands given on the command line (`simulate --command
    /// T=SPEED`, `--base-command T=RATE`): times \[s\] rounded to ns as log
    /// times are.
    pub fn from_pairs(commands: &[(f64, f64)]) -> CommandSchedule {
        CommandSchedule::from_targeted_pairs(commands, &[])
    }

    /// As [`CommandSchedule::from_pairs`] with hub rate commands as well
    /// (a speed command before a rate command at the same time: the two
    /// set different things, so their order does not matter).
    pub fn from_targeted_pairs(speeds: &[(f64, f64)], rates: &[(f64, f64)]) -> CommandSchedule {
        let of = |target| {
            move |&(t, value): &(f64, f64)| ScheduledCommand::new(sim_time_nanos(t), target, value)
        };
        CommandSchedule::new(
            speeds
                .iter()
                .map(of(CommandTarget::DeploySpeed))
                .chain(rates.iter().map(of(CommandTarget::HubRate)))
                .collect(),
        )
    }

    /// The deployment speed commands on `topic` of `rec` and, if `rec` has
    /// the topic `hub_topic`, its hub rate commands, merged in time order.
    pub fn from_recording_with_hub(
        rec: &Recording,
        topic: &str,
        hub_topic: &str,
        offset: Offset,
    ) -> Result<CommandSchedule, ScheduleError> {
        let speeds = Self::from_recording(rec, topic, offset)?;
        let mut schedule = if rec.channel(hub_topic).is_none() {
            speeds
        } else {
            let mut rates = Self::from_recording(rec, hub_topic, offset)?;
            for c in &mut rates.commands {
                c.command = Command::HubRate(c.command.value());
            }
            let mut commands = speeds.commands;
            commands.extend(rates.commands);
            CommandSchedule::new(commands)
        };
        // A node's recording: its deploy_to goals (log times are simulated).
        let goal_topic = crate::wire::topics::length_goal_topic(topic);
        if offset == Offset::None && rec.channel(&goal_topic).is_some() {
            schedule.goals = rec
                .decode::<crate::wire::LengthGoal>(&goal_topic)?
                .into_iter()
                .map(|(log_time, g)| ScheduledGoal {
                    log_time,
                    target_length: g.target_length,
                    max_speed: g.max_speed,
                })
                .collect();
        }
        Ok(schedule)
    }

    /// The length goals, in time order.
    pub fn goals(&self) -> &[ScheduledGoal] {
        &self.goals
    }

    /// Hands to `sim` every length goal due before the step that starts
    /// now, in order, before [`CommandSchedule::apply_due`] hands over the
    /// commands of the same time; `on_goal` sees each with its outcome.
    pub fn apply_due_goals<S: Solver>(
        &mut self,
        sim: &mut S,
        mut on_goal: impl FnMut(&ScheduledGoal, Result<LengthGoal, LengthGoalError>),
    ) {
        let now = sim_time_nanos(sim.time());
        while let Some(g) = self.goals.get(self.next_goal) {
            if g.log_time > now {
                break;
            }
            let speed = (g.max_speed != 0.0).then_some(g.max_speed);
            on_goal(g, sim.set_length_goal(g.target_length, speed));
            self.next_goal += 1;
        }
    }

    /// The `std_msgs/msg/Float64` commands on `topic` of `rec`, in file
    /// order, which must be time order (rosbag2 and boomsim write them so).
    /// An empty topic gives an empty schedule; a missing topic or one of
    /// another type is an error naming what is there, and so is a command
    /// whose payload is not exactly a Float64 (module docs).
    pub fn from_recording(
        rec: &Recording,
        topic: &str,
        offset: Offset,
    ) -> Result<CommandSchedule, ScheduleError> {
        let id = rec.typed_channel::<Float64>(topic)?.id;
        let decoded = rec
            .messages
            .iter()
            .filter(|m| m.channel_id == id)
            .enumerate()
            .map(|(index, m)| {
                if let Some(problem) = float64_payload_problem(&m.data) {
                    return Err(ScheduleError::CommandPayload {
                        path: rec.path.clone(),
                        topic: topic.to_string(),
                        index,
                        log_time: m.log_time,
                        len: m.data.len(),
                        problem,
                    });
                }
                let msg = rec.decode_message::<Float64>(topic, index, m)?;
                Ok((m.log_time, msg))
            })
            .collect::<Result<Vec<_>, ScheduleError>>()?;
        let base = match offset {
            Offset::None => 0,
            Offset::FirstToZero => decoded.first().map_or(0, |(t, _)| *t),
        };
        let mut commands = Vec::with_capacity(decoded.len());
        let mut previous = 0u64;
        for (index, (log_time, msg)) in decoded.into_iter().enumerate() {
            if index > 0 && log_time < previous {
                return Err(ScheduleError::OutOfOrder {
                    path: rec.path.clone(),
                    topic: topic.to_string(),
                    index,
                    log_time,
                    previous,
                });
            }
            previous = log_time;
            commands.push(ScheduledCommand {
                log_time: log_time - base,
                command: Command::Speed(msg.data),
            });
        }
        Ok(CommandSchedule {
            commands,
            ..CommandSchedule::default()
        })
    }

    /// Marks as initial the commands at log time 0 that `rec` holds on
    /// `command_topic` before its first message on `state_topic`: the
    /// initial command an offline recording writes before the state of
    /// step 0 (see the message order in [`crate::run`]). A replay records
    /// them there again. (Only deployment speed commands are initial: a
    /// recording writes no initial hub rate command.)
    pub fn mark_initial(&mut self, rec: &Recording, command_topic: &str, state_topic: &str) {
        let (Some(commands), Some(states)) = (rec.channel(command_topic), rec.channel(state_topic))
        else {
            return;
        };
        let (commands, states) = (commands.id, states.id);
        let before_first_state = rec
            .messages
            .iter()
            .take_while(|m| m.channel_id != states)
            .filter(|m| m.channel_id == commands && m.log_time == 0)
            .count();
        self.initial = before_first_state.min(
            self.commands
                .iter()
                .take_while(|c| c.log_time == 0 && matches!(c.command, Command::Speed(_)))
                .count(),
        );
    }

    /// How many of the first commands are the initial ones.
    pub fn initial(&self) -> usize {
        self.initial
    }

    pub fn commands(&self) -> &[ScheduledCommand] {
        &self.commands
    }

    pub fn len(&self) -> usize {
        self.commands.len()
    }

    pub fn is_empty(&self) -> bool {
        self.commands.is_empty()
    }

    /// Commands not yet handed over.
    pub fn remaining(&self) -> usize {
        self.commands.len() - self.next
    }

    /// Hands to `sim` every command due before the step that starts now
    /// (log time `<= sim_time_nanos(sim.time())`), in order; `on_command`
    /// sees each with its index in the schedule and the outcome of
    /// `set_commanded_speed` or `set_commanded_hub_rate`. Call it before
    /// every [`Simulation::step`].
    pub fn apply_due<S: Solver>(
        &mut self,
        sim: &mut S,
        mut on_command: impl FnMut(usize, &ScheduledCommand, Result<CommandOutcome, CommandRefusal>),
    ) {
        let now = sim_time_nanos(sim.time());
        while let Some(c) = self.commands.get(self.next) {
            if c.log_time > now {
                break;
            }
            on_command(self.next, c, c.command.hand_to(sim));
            self.next += 1;
        }
    }
}

#[cfg(test)]
mod tests {
    //! The command contract against a hand-written loop that calls
    //! `set_commanded_speed` before explicit step indices (the oracle: the
    //! contract's own statement, not the schedule code).
    use super::*;
    use crate::config;
    use crate::core::Simulation;
    use crate::wire::{convert, BoomState};

    fn sim() -> Simulation {
        let cfg = config::from_toml_str(
            crate::config::DEFAULT_TOML,
            "default",
            &[
                "solver.elements=4".into(),
                "solver.time_step=0.01".into(),
                "deployment.max_acceleration=5.0".into(),
            ],
        )
        .unwrap();
        Simulation::new(cfg.params).unwrap()
    }

    fn speed(log_time: u64, value: f64) -> ScheduledCommand {
        ScheduledCommand {
            log_time,
            command: Command::Speed(value),
        }
    }

    fn state(sim: &Simulation) -> BoomState {
        let mut s = BoomState::default();
        convert::fill_boom_state(&sim.snapshot(), &mut s);
        s
    }

    /// A command at a step's start time goes before that step; one a
    /// nanosecond later waits for the next step; two at once are applied in
    /// order; a NaN is refused and counted.
    #[test]
    fn a_command_is_applied_before_the_first_step_starting_at_or_after_its_time() {
        let h_ns = 10_000_000u64;
        let mut schedule = CommandSchedule::new(vec![
            speed(0, 0.05),
            speed(3 * h_ns, 0.1),
            speed(5 * h_ns + 1, -0.1),
            speed(9 * h_ns, f64::NAN),
            speed(9 * h_ns, 0.0),
        ]);
        // Oracle: (step index, speed) as the contract states it.
        let by_hand: [(u64, f64); 5] = [(0, 0.05), (3, 0.1), (6, -0.1), (9, f64::NAN), (9, 0.0)];
        let mut a = sim();
        let mut b = sim();
        let mut refused = 0;
        for k in 0..14u64 {
            schedule.apply_due(&mut a, |_, _, r| refused += u32::from(r.is_err()));
            for &(at, v) in &by_hand {
                if at == k {
                    let _ = b.set_commanded_speed(v);
                }
            }
            a.step().unwrap();
            b.step().unwrap();
            assert_eq!(state(&a), state(&b), "step {k}");
        }
        assert_eq!(refused, 1);
        assert_eq!(a.rejected_commands(), 1);
        assert_eq!(schedule.remaining(), 0);
    }
}
