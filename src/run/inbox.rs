//! The commands of a run as one typed value, from whichever source they
//! came (a node's `/boom/deploy_speed` and `/boom/base_rate`, the live
//! view's client publish, the watchdog, a cancelled goal's brake), and
//! the one inbox they wait in until the next step boundary.
//!
//! The sources push; the step boundary takes the inbox whole, in arrival
//! order ([`Inbox::hand_over`]), and hands each command to the core with
//! [`Command::hand_to`] (the one match from a command to the core's
//! setter) and to the recorder and the live view as the same value: what
//! is recorded is what was handed to the core (the replay contract of
//! [`crate::run::step_loop`]).
//!
//! Beside the commands the inbox carries the requests to the run itself
//! ([`RunRequest`]: a reset, a pause, a run-time parameter set, a length
//! goal and a goal's cancel), each with the reply its source waits for
//! (`R`: who asked and where the answer goes, a service's reply address or
//! an action's goal id and reply address, `()` where nobody waits). They
//! are taken in arrival order wherever the run takes its inputs, at a step
//! boundary and in every wait of a held or paused clock
//! ([`Inbox::take_requests`]), and acted on by one match, so that no wait
//! can leave one of them unserved and no source has a path of its own to
//! the core.
//!
//! A cancelled goal's brake waits in the inbox too ([`Inbox::brake`]): a
//! command of 0 m/s handed over at the next boundary after the commands
//! received, unless a goal accepted or a reset before it voids it
//! ([`Inbox::release_brake`]).

use crate::core::dynamics::CommandOutcome;
use crate::core::Simulation;

use super::schedule::{CommandRefusal, CommandTarget};
use crate::settings::param_table::ParameterChange;

/// One command for the core, raw as received (refused and over-limit
/// values included: the core refuses, clamps and counts them).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Command {
    /// A deployment speed [m/s] (`set_commanded_speed`).
    Speed(f64),
    /// A hub rate [rad/s] of a turning base (`set_commanded_hub_rate`).
    HubRate(f64),
}

impl Command {
    /// The command setting `target` to `value`.
    pub fn new(target: CommandTarget, value: f64) -> Command {
        match target {
            CommandTarget::DeploySpeed => Command::Speed(value),
            CommandTarget::HubRate => Command::HubRate(value),
        }
    }

    /// What it sets (its topic).
    pub fn target(self) -> CommandTarget {
        match self {
            Command::Speed(_) => CommandTarget::DeploySpeed,
            Command::HubRate(_) => CommandTarget::HubRate,
        }
    }

    /// The value as handed over: [m/s] or [rad/s].
    pub fn value(self) -> f64 {
        match self {
            Command::Speed(v) | Command::HubRate(v) => v,
        }
    }

    /// Hands the command to `core` (the one match from a command to the
    /// core's setter), with the core's verdict.
    pub fn hand_to(self, core: &mut impl CommandSink) -> Result<CommandOutcome, CommandRefusal> {
        match self {
            Command::Speed(v) => core.set_commanded_speed(v).map_err(CommandRefusal::from),
            Command::HubRate(v) => core.set_commanded_hub_rate(v).map_err(CommandRefusal::from),
        }
    }
}

/// What takes [`Command`]s: the core ([`Simulation`]), or a stand-in of
/// it in a test.
pub trait CommandSink {
    fn set_commanded_speed(
        &mut self,
        speed: f64,
    ) -> Result<CommandOutcome, crate::core::CommandError>;
    fn set_commanded_hub_rate(
        &mut self,
        rate: f64,
    ) -> Result<CommandOutcome, crate::core::BaseCommandError>;
}

impl CommandSink for Simulation {
    fn set_commanded_speed(
        &mut self,
        speed: f64,
    ) -> Result<CommandOutcome, crate::core::CommandError> {
        Simulation::set_commanded_speed(self, speed)
    }
    fn set_commanded_hub_rate(
        &mut self,
        rate: f64,
    ) -> Result<CommandOutcome, crate::core::BaseCommandError> {
        Simulation::set_commanded_hub_rate(self, rate)
    }
}

/// A request to the run itself, beside the core's commands (see the
/// module docs): what the node's `~/reset`, `~/set_paused` and accepted
/// run-time parameter sets become.
#[derive(Debug, Clone, PartialEq)]
pub enum RunRequest {
    /// Back to the initial state, the clock going on (`~/reset`).
    Reset,
    /// Hold (`true`) or release (`false`) the clock (`~/set_paused`).
    SetPaused(bool),
    /// A parameter set accepted (checked already): its name, its value and
    /// its typed change (`None`: not a run-time parameter, refused when
    /// acted on).
    Parameter {
        name: String,
        value: f64,
        change: Option<ParameterChange>,
    },
    /// A length goal for the core (`~/deploy_to`, as sent: `max_speed` 0
    /// for `deployment.max_speed`), handed to it when acted on and
    /// recorded then.
    LengthGoal(crate::wire::LengthGoal),
    /// A cancel of the running goal (`~/deploy_to`; the reply names the
    /// goals it asks for): when it cancels one, the run brakes
    /// ([`Inbox::brake`]).
    CancelGoal,
}

impl RunRequest {
    /// The request a set of the parameter `name` to `value` makes (its row
    /// of [`crate::settings::param_table`], one lookup).
    pub fn parameter(name: String, value: f64) -> RunRequest {
        let change = crate::settings::param_table::change(&name, value);
        RunRequest::Parameter {
            name,
            value,
            change,
        }
    }
}

/// The commands received and not yet handed over, and the requests to
/// the run not yet acted on (each with the reply `R` its source waits
/// for, if it waits), both in arrival order.
#[derive(Debug)]
pub struct Inbox<R = ()> {
    waiting: Vec<Command>,
    requests: Vec<(RunRequest, Option<R>)>,
    /// A cancelled goal's brake, due at the next boundary.
    brake: bool,
}

impl<R> Default for Inbox<R> {
    fn default() -> Self {
        Inbox {
            waiting: Vec::new(),
            requests: Vec::new(),
            brake: false,
        }
    }
}

impl<R> Inbox<R> {
    /// A request received now; `reply`: where its answer goes, if its
    /// source waits for one.
    pub fn request(&mut self, request: RunRequest, reply: Option<R>) {
        self.requests.push((request, reply));
    }

    /// The requests waiting, oldest first, taken out of the inbox (see
    /// the module docs).
    pub fn take_requests(&mut self) -> Vec<(RunRequest, Option<R>)> {
        std::mem::take(&mut self.requests)
    }

    /// A command received now.
    pub fn push(&mut self, command: Command) {
        self.waiting.push(command);
    }

    /// The commands waiting, oldest first.
    pub fn waiting(&self) -> &[Command] {
        &self.waiting
    }

    /// The place the sources append to (kept allocated between boundaries).
    pub fn sink(&mut self) -> &mut Vec<Command> {
        &mut self.waiting
    }

    /// Whether a speed command the core accepts is waiting (what starts a
    /// held clock, [`Simulation::accepts_speed_command`]).
    pub fn has_accepted_speed(&self) -> bool {
        self.waiting.iter().any(|c| match *c {
            Command::Speed(v) => Simulation::accepts_speed_command(v),
            Command::HubRate(_) => false,
        })
    }

    /// Empties the inbox without handing its commands (and its brake)
    /// over (a frozen run's boundary).
    pub fn clear(&mut self) {
        self.waiting.clear();
        self.brake = false;
    }

    /// Asks for a brake to a stop (a cancelled goal's): a command of 0 m/s
    /// handed over at the next boundary, after the commands received
    /// ([`Inbox::take_brake`]).
    pub fn brake(&mut self) {
        self.brake = true;
    }

    /// Voids a brake asked for and not yet handed over (a goal accepted
    /// after the cancel, a reset).
    pub fn release_brake(&mut self) {
        self.brake = false;
    }

    /// Whether a brake is due at this boundary, taken out of the inbox
    /// (hand it over after [`Inbox::hand_over`]).
    pub fn take_brake(&mut self) -> bool {
        std::mem::take(&mut self.brake)
    }

    /// The hand-over of a step boundary, the one of every run (offline and
    /// the node's): each waiting command to `core` in arrival order, then
    /// with the core's verdict to `handed` (which records it and shows it
    /// live: what is recorded is what was handed over), and the inbox
    /// emptied.
    pub fn hand_over<C: CommandSink>(
        &mut self,
        core: &mut C,
        mut handed: impl FnMut(Command, Result<CommandOutcome, CommandRefusal>),
    ) {
        for command in self.waiting.drain(..) {
            let outcome = command.hand_to(core);
            handed(command, outcome);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A command keeps its target and raw value (NaN included) through
    /// the typed form, and the core's verdict on it is the one its own
    /// setter gives.
    #[test]
    fn a_command_hands_its_raw_value_to_the_setter_of_its_target() {
        for target in [CommandTarget::DeploySpeed, CommandTarget::HubRate] {
            for value in [0.01, -3.0, f64::NAN] {
                let c = Command::new(target, value);
                assert_eq!(c.target(), target);
                assert_eq!(c.value().to_bits(), value.to_bits());
            }
        }
        let p = crate::config::load(None, &["solver.elements=4".to_owned()])
            .expect("the embedded default")
            .params;
        let mut sim = Simulation::new(p.clone()).unwrap();
        let mut oracle = Simulation::new(p).unwrap();
        let speed = Command::Speed(0.02).hand_to(&mut sim);
        assert_eq!(speed.ok(), oracle.set_commanded_speed(0.02).ok());
        assert!(Command::Speed(f64::NAN).hand_to(&mut sim).is_err());
        // The default boom has a fixed base: a hub rate is refused.
        assert_eq!(
            Command::HubRate(0.1).hand_to(&mut sim).is_err(),
            oracle.set_commanded_hub_rate(0.1).is_err()
        );
        assert_eq!(sim.commanded_speed(), oracle.commanded_speed());
    }

    /// Requests keep their arrival order and their replies, apart from
    /// the commands; a parameter set carries its row's typed change (the
    /// oracle: the table's own lookup), a read-only one none.
    #[test]
    fn requests_wait_beside_the_commands_in_arrival_order_with_their_replies() {
        let mut inbox = Inbox::<u32>::default();
        inbox.push(Command::Speed(0.01));
        inbox.request(RunRequest::SetPaused(true), Some(7));
        inbox.request(RunRequest::parameter("real_time_factor".into(), 2.0), None);
        inbox.request(RunRequest::Reset, Some(8));
        inbox.request(RunRequest::parameter("time_step".into(), 9.0), None);
        let taken = inbox.take_requests();
        assert_eq!(inbox.waiting(), [Command::Speed(0.01)]);
        assert!(inbox.take_requests().is_empty());
        let rtf = crate::settings::param_table::change("real_time_factor", 2.0);
        assert!(rtf.is_some());
        assert_eq!(
            taken,
            [
                (RunRequest::SetPaused(true), Some(7)),
                (
                    RunRequest::Parameter {
                        name: "real_time_factor".into(),
                        value: 2.0,
                        change: rtf
                    },
                    None
                ),
                (RunRequest::Reset, Some(8)),
                (
                    RunRequest::Parameter {
                        name: "time_step".into(),
                        value: 9.0,
                        change: None
                    },
                    None
                ),
            ]
        );
    }

    /// A goal and a cancel wait as requests, in arrival order among the
    /// others; a brake is one however often asked, voided once released,
    /// cleared with the commands, and apart from them (the oracle: the
    /// order the requests were made in).
    #[test]
    fn goals_cancels_and_the_brake_wait_in_the_inbox() {
        let mut inbox = Inbox::<u32>::default();
        let goal = crate::wire::LengthGoal {
            target_length: 1.5,
            max_speed: 0.0,
        };
        inbox.request(RunRequest::LengthGoal(goal), Some(1));
        inbox.request(RunRequest::Reset, Some(2));
        inbox.request(RunRequest::CancelGoal, Some(3));
        let taken = inbox.take_requests();
        assert_eq!(
            taken,
            [
                (RunRequest::LengthGoal(goal), Some(1)),
                (RunRequest::Reset, Some(2)),
                (RunRequest::CancelGoal, Some(3)),
            ]
        );
        assert!(!inbox.take_brake());
        inbox.brake();
        inbox.brake();
        assert!(inbox.waiting().is_empty() && inbox.take_requests().is_empty());
        assert!(inbox.take_brake());
        assert!(!inbox.take_brake());
        inbox.brake();
        inbox.release_brake();
        assert!(!inbox.take_brake());
        inbox.brake();
        inbox.push(Command::Speed(0.1));
        inbox.clear();
        assert!(!inbox.take_brake() && inbox.waiting().is_empty());
    }

    #[test]
    fn only_an_accepted_speed_starts_a_held_clock() {
        let mut inbox = Inbox::<()>::default();
        inbox.push(Command::Speed(f64::NAN));
        inbox.push(Command::HubRate(0.1));
        assert!(!inbox.has_accepted_speed());
        inbox.push(Command::Speed(0.0));
        assert!(inbox.has_accepted_speed());
        assert_eq!(inbox.waiting().len(), 3);
        inbox.clear();
        assert!(inbox.waiting().is_empty());
    }
}
