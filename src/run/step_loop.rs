//! The one step loop of every run: `simulate`, `replay`, `sweep`, the live
//! view of an offline run, and the ROS 2 node.
//!
//! [`run_steps`] is the loop; what differs between the runs comes in
//! through [`StepHooks`], one implementation per kind of run: the offline
//! run's (`OfflineRun`'s: its schedule, its observer, its progress) and
//! the node's (`crate::node`: DDS, its services, parameters and action,
//! its driver). Both hold their outputs in one [`RunOutputs`](super::RunOutputs),
//! where a tick's fill, record and hand-out and each handed-over command's
//! record and show are written once. The loop is, for both:
//!
//! ```text
//! start                  /tf_static, the initial commands, state 0 handed out
//! loop:
//!   stop raised?         -> RunEnd::Interrupted
//!   at the end?          -> RunEnd::Completed (the steps asked for, stop_time)
//!   held?                -> the held wait (below), then round again
//!   the pacing's wait    polling the hooks' inputs, until the next step is due
//!   poll                 everything that came in; held now? -> housekeeping, round again
//!   boundary             the due commands handed to the core (the replay contract)
//!   step                 a failure: the run's FailurePolicy
//!   publication tick?    the state filled and encoded once, handed to every output
//!   housekeeping         the recorder's flush policy, status
//! ```
//!
//! # The replay contract
//!
//! Written here once, for every run. The solver is deterministic: the
//! same [`Params`](crate::core::Params) and the same sequence of command
//! calls (`set_commanded_speed`, `set_commanded_hub_rate`, length goals),
//! each made between the same two steps, give bit-identical states (same
//! binary, same platform). A recording is therefore replayable when it
//! holds every command handed to the core and says before which step it
//! was handed over. The contract, shared by the recorders (`simulate
//! --out`, `sweep`, the node's `--record`) and the replay:
//!
//! * **what is recorded is what was handed to the core**: a message on
//!   `/boom/deploy_speed` (`std_msgs/msg/Float64`; `/boom/base_rate`
//!   likewise) holds exactly the argument of one setter call, refused ones
//!   (non-finite) and clamped ones (beyond `deployment.max_speed`, as
//!   requested) included, so that the core refuses, clamps and counts them
//!   again (`rejected_commands`, `clamped_commands` are part of the state);
//! * its log time `t` \[ns\] is the simulated time of the boundary at which
//!   it was handed over; **a command with log time `t` is applied before
//!   the first step that starts at or after `t`**, i.e. before step `k`
//!   where `k` is the first step with `sim_time_nanos(t_k) >= t` (`t_k`
//!   the simulated time at the start of step `k`, and
//!   [`sim_time_nanos`](crate::wire::sim_time_nanos) the rounding the
//!   recorder uses for every log time);
//! * commands due at the same step are applied in the order they were
//!   handed over (file order on replay: the last valid one wins, each
//!   refused or clamped one is counted).
//!
//! An offline run's boundary hands over its schedule's due commands (by
//! log time; goals first), then its inbox's (a live view's); the node's
//! hands over its inbox's (goals as they are acted on, then DDS and the
//! live view in arrival order, a cancel's brake, the watchdog's zero).
//! The message order of a recording is in [`crate::run`].
//!
//! # One state-recording rule
//!
//! The recorder records the publication ticks: the states the loop hands
//! out at [`StepHooks::publish`], through one call of every run,
//! [`RunOutputs::tick`](super::RunOutputs::tick) (the node's:
//! [`RunOutputs::hand_out`](super::RunOutputs::hand_out) after its fill),
//! into [`CrashSafeRecorder::tick`](super::CrashSafeRecorder::tick), which
//! keeps a state by how it came ([`Tick`](super::Tick); the live sink
//! keeps it by the same rule):
//!
//! * [`Tick::Sampled`](super::Tick::Sampled), a state of the run's
//!   publication grid, kept when the recorder's
//!   [`crate::record::StateSampler`] asks for it (the first state always,
//!   a step already kept never). An offline run's sampler is its
//!   `--record-every` or `--record-interval`, so its files are the bytes
//!   they were; the node's keeps every step, so that every tick of its
//!   `publish_rate` grid (every `publish_every`-th step, settable at run
//!   time) is recorded and its recording replays bit for bit;
//! * [`Tick::Last`](super::Tick::Last), an offline run's last state, kept
//!   unless its step was;
//! * [`Tick::Forced`](super::Tick::Forced), a state kept whatever its step
//!   number: the node's `~/reset`, a new state that has the step number of
//!   the tick before it when no step came between (the clock goes on), and
//!   which the sampler would drop as kept.
//!
//! The two kinds of run differ only in what a failed write does, a value
//! of the run's [`RunRecording`](super::RunRecording)
//! ([`OnRecordingFailure`](super::OnRecordingFailure)): an offline run
//! ends with the error; the node's says the first failure once and drops
//! the recorder, the node going on without it (its hooks' error never
//! comes back). A held clock's republication (below) is not a tick: it
//! computes nothing, and nothing of it is recorded.
//!
//! # One failure policy
//!
//! A step that fails ([`Stepped::Failed`]) ends an offline run
//! ([`FailurePolicy::EndRun`]: [`RunEnd::SolverFailed`], the state the last
//! accepted one); the node ([`FailurePolicy::Freeze`]) freezes at the last
//! good state and keeps serving: the loop goes on polling, commands are
//! counted and dropped, no step is taken, `/clock` does not advance, and
//! the state is republished once a wall second ([`Republish::Frozen`])
//! until a reset thaws it.
//!
//! # The waits
//!
//! The loop has two waits, both in short sleeps that poll the hooks'
//! inputs after each ([`StepHooks::poll`]), so that no wait leaves an input
//! unserved:
//!
//! * the pacing's: until the next step is due by the run's one
//!   [`super::Pacer`] ([`StepHooks::step_due_in`]; an unpaced run never
//!   waits), at most [`PACING_SLICE`] a sleep;
//! * a held clock's ([`StepHooks::hold`]: the node's `start_paused` until
//!   the first accepted command or goal, a `~/set_paused`): [`HELD_SLICE`]
//!   a sleep, the housekeeping after each poll (a node killed while held
//!   keeps its file), the state republished, not recorded, once a wall
//!   second for late subscribers ([`Republish::Held`]), and at its end
//!   [`StepHooks::resumed`] restarts what counts wall time (the pacing,
//!   the watchdog, the status line, the rate meter), so that the held time
//!   counts for none.

use std::time::{Duration, Instant};

use super::{Flow, RunEnd, StopFlag};
use crate::core::SolverError;

/// The longest sleep of the pacing's wait (a stop, an input is seen
/// within it).
pub const PACING_SLICE: Duration = Duration::from_millis(20);

/// The sleep of a held clock's wait between two polls.
pub const HELD_SLICE: Duration = Duration::from_millis(2);

/// The sleep of a frozen run between two polls.
pub const FROZEN_SLICE: Duration = Duration::from_millis(20);

/// The wall time between two republications of a held or frozen state.
pub const REPUBLISH_EVERY: Duration = Duration::from_secs(1);

/// What a failed step does to the run (see the module docs).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FailurePolicy {
    /// The run ends with [`RunEnd::SolverFailed`] (offline runs).
    EndRun,
    /// The run freezes at the last good state and keeps serving (the node).
    Freeze,
}

/// Why the clock is held (see the module docs).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Hold {
    /// `start_paused`: until the first accepted speed command or goal.
    FirstCommand,
    /// `~/set_paused(true)`: until it is released.
    Paused,
}

/// What is republished once a wall second while nothing is stepped.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Republish {
    /// A held clock's state, every message of a tick.
    Held,
    /// A frozen run's state only (no `/clock`, no `/tf`: time stands).
    Frozen,
}

/// How the step of [`StepHooks::step`] went.
#[derive(Debug, Clone, PartialEq)]
pub enum Stepped {
    /// A step was taken; `publish`: its state is a publication tick.
    Step { publish: bool },
    /// This step failed; the state is the last good one. The run's
    /// [`FailurePolicy`] says what follows.
    Failed(SolverError),
    /// An earlier failure froze the run ([`FailurePolicy::Freeze`]).
    Frozen,
}

/// What a kind of run plugs into the one loop (see the module docs). The
/// hooks without a default are what every run has; the others are the
/// node's (an offline run is never held and has nothing to poll between
/// boundaries: its outside commands are taken at the boundary).
pub trait StepHooks {
    /// An error that ends the run (an offline recording's; the node goes
    /// on without its recording).
    type Error;
    /// What a failed step does.
    fn failure_policy(&self) -> FailurePolicy;
    /// The start: `/tf_static`, the initial commands and state 0 handed
    /// out; `Flow::Stop` ends the run as [`RunEnd::Stopped`].
    fn start(&mut self) -> Result<Flow, Self::Error>;
    /// Whether the run has reached its end (the steps asked for, the
    /// node's `stop_time`).
    fn at_end(&self) -> bool;
    /// Why the clock is held now, if it is.
    fn hold(&self) -> Option<Hold> {
        None
    }
    /// A hold begins (said once per hold).
    fn hold_begins(&mut self, _hold: Hold) {}
    /// A hold ended at `now`: what counts wall time starts again from now.
    fn resumed(&mut self, _now: Instant) {}
    /// How long to wait at `now` before the next step is due (`None`: it
    /// is due; the run's one pacer).
    fn step_due_in(&mut self, now: Instant) -> Option<Duration>;
    /// Takes in everything that came since the last poll (commands into
    /// the inbox, requests acted on and answered, what they hand out
    /// recorded).
    fn poll(&mut self, _now: Instant) -> Result<(), Self::Error> {
        Ok(())
    }
    /// The step boundary at `now`: the due commands handed to the core by
    /// the one hand-over, each recorded and shown live as handed over.
    fn boundary(&mut self, now: Instant) -> Result<(), Self::Error>;
    /// One step of the core (none once frozen).
    fn step(&mut self) -> Result<Stepped, Self::Error>;
    /// A publication tick: the state filled and encoded once, handed to
    /// the recorder, the live sink, the transport and the observer;
    /// `Flow::Stop` ends the run as [`RunEnd::Stopped`].
    fn publish(&mut self) -> Result<Flow, Self::Error>;
    /// The state republished, not recorded (see [`Republish`]).
    fn republish(&mut self, _why: Republish) {}
    /// After each round and each poll of a held clock (`held`): the
    /// recorder's flush policy, a failed recording said, the status line
    /// (not while held: the hold's line stands).
    fn housekeeping(&mut self, _now: Instant, _held: bool) -> Result<(), Self::Error> {
        Ok(())
    }
}

/// Runs the one step loop over `hooks` until its end, a stop (`stop`
/// raised), or a failure its policy ends on (see the module docs).
pub fn run_steps<H: StepHooks>(hooks: &mut H, stop: Option<&StopFlag>) -> Result<RunEnd, H::Error> {
    let stopped = || stop.is_some_and(StopFlag::is_raised);
    if hooks.start()? == Flow::Stop {
        return Ok(RunEnd::Stopped);
    }
    let mut last_frozen_republish = Instant::now();
    loop {
        if stopped() {
            return Ok(RunEnd::Interrupted);
        }
        if hooks.at_end() {
            return Ok(RunEnd::Completed);
        }
        if let Some(hold) = hooks.hold() {
            hooks.hold_begins(hold);
            wait_while_held(hooks, hold, &stopped)?;
            hooks.resumed(Instant::now());
            continue;
        }
        if wait_until_due(hooks, &stopped)? {
            return Ok(RunEnd::Interrupted);
        }
        let now = Instant::now();
        hooks.poll(now)?;
        if hooks.hold().is_none() {
            hooks.boundary(now)?;
            match hooks.step()? {
                Stepped::Step { publish: true } => {
                    if hooks.publish()? == Flow::Stop {
                        return Ok(RunEnd::Stopped);
                    }
                }
                Stepped::Step { publish: false } => {}
                Stepped::Failed(e) if hooks.failure_policy() == FailurePolicy::EndRun => {
                    return Ok(RunEnd::SolverFailed(e));
                }
                Stepped::Failed(_) | Stepped::Frozen => {
                    std::thread::sleep(FROZEN_SLICE);
                    if now.duration_since(last_frozen_republish) >= REPUBLISH_EVERY {
                        last_frozen_republish = now;
                        hooks.republish(Republish::Frozen);
                    }
                }
            }
        }
        hooks.housekeeping(now, false)?;
    }
}

/// The pacing's wait; true if `stopped` meanwhile. A hold that comes in
/// ends it (the loop holds instead).
fn wait_until_due<H: StepHooks>(
    hooks: &mut H,
    stopped: &impl Fn() -> bool,
) -> Result<bool, H::Error> {
    while let Some(wait) = hooks.step_due_in(Instant::now()) {
        if stopped() {
            return Ok(true);
        }
        std::thread::sleep(wait.min(PACING_SLICE));
        hooks.poll(Instant::now())?;
        if hooks.hold().is_some() {
            break;
        }
    }
    Ok(false)
}

/// A held clock's wait, while `hooks` holds for `hold` and no stop came.
fn wait_while_held<H: StepHooks>(
    hooks: &mut H,
    hold: Hold,
    stopped: &impl Fn() -> bool,
) -> Result<(), H::Error> {
    let mut last_republish = Instant::now();
    while hooks.hold() == Some(hold) && !stopped() {
        std::thread::sleep(HELD_SLICE);
        let now = Instant::now();
        hooks.poll(now)?;
        hooks.housekeeping(now, true)?;
        if now.duration_since(last_republish) >= REPUBLISH_EVERY {
            last_republish = now;
            hooks.republish(Republish::Held);
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    //! The loop against a scripted stand-in of a run that logs each hook
    //! called: the oracle is the sequence the module docs state (start,
    //! then per round poll, boundary, step, tick, housekeeping; held
    //! rounds without boundary or step; a failure ended or frozen by the
    //! policy), written out by hand.
    use super::*;

    /// A run of `steps` steps whose step number `fail_at` fails, held for
    /// the polls `held_polls` (0-based count of polls), publishing every
    /// `publish_every`-th step; raises `stop` after `stop_after_polls`.
    struct Script {
        log: Vec<String>,
        steps: u64,
        done: u64,
        fail_at: Option<u64>,
        frozen: bool,
        policy: FailurePolicy,
        publish_every: u64,
        polls: u64,
        held_polls: std::ops::Range<u64>,
        /// Pacing waits before the next step is due.
        waits: u32,
        stop: StopFlag,
        stop_after_polls: u64,
    }

    fn script(steps: u64) -> Script {
        Script {
            log: Vec::new(),
            steps,
            done: 0,
            fail_at: None,
            frozen: false,
            policy: FailurePolicy::EndRun,
            publish_every: 1,
            polls: 0,
            held_polls: 0..0,
            waits: 0,
            stop: StopFlag::manual(),
            stop_after_polls: u64::MAX,
        }
    }

    impl StepHooks for Script {
        type Error = ();
        fn failure_policy(&self) -> FailurePolicy {
            self.policy
        }
        fn start(&mut self) -> Result<Flow, ()> {
            self.log.push("start".into());
            Ok(Flow::Continue)
        }
        fn at_end(&self) -> bool {
            self.done >= self.steps
        }
        fn hold(&self) -> Option<Hold> {
            self.held_polls
                .contains(&self.polls)
                .then_some(Hold::Paused)
        }
        fn hold_begins(&mut self, _: Hold) {
            self.log.push("held".into());
        }
        fn resumed(&mut self, _: Instant) {
            self.log.push("resumed".into());
        }
        fn step_due_in(&mut self, _: Instant) -> Option<Duration> {
            // Due after `waits` sleeps of the wait, each followed by a poll.
            self.waits = self.waits.checked_sub(1)?;
            Some(Duration::from_millis(1))
        }
        fn poll(&mut self, _: Instant) -> Result<(), ()> {
            self.polls += 1;
            if self.polls >= self.stop_after_polls {
                self.stop.raise();
            }
            self.log.push("poll".into());
            Ok(())
        }
        fn boundary(&mut self, _: Instant) -> Result<(), ()> {
            self.log.push("boundary".into());
            Ok(())
        }
        fn step(&mut self) -> Result<Stepped, ()> {
            if self.frozen {
                return Ok(Stepped::Frozen);
            }
            if self.fail_at == Some(self.done + 1) {
                self.frozen = true;
                self.log.push("failed".into());
                return Ok(Stepped::Failed(SolverError::NewtonFailure {
                    time: 0.0,
                    residual: 1.0,
                    iterations: 20,
                    sub_step: 1e-9,
                    min_step: 1e-9,
                }));
            }
            self.done += 1;
            self.log.push(format!("step {}", self.done));
            let publish = self.done.is_multiple_of(self.publish_every);
            Ok(Stepped::Step { publish })
        }
        fn publish(&mut self) -> Result<Flow, ()> {
            self.log.push(format!("tick {}", self.done));
            Ok(Flow::Continue)
        }
        fn republish(&mut self, why: Republish) {
            self.log.push(format!("republish {why:?}"));
        }
        fn housekeeping(&mut self, _: Instant, held: bool) -> Result<(), ()> {
            self.log
                .push(if held { "keep (held)" } else { "keep" }.into());
            Ok(())
        }
    }

    fn run(s: &mut Script) -> RunEnd {
        let stop = s.stop.clone();
        run_steps(s, Some(&stop)).unwrap()
    }

    #[test]
    fn each_round_polls_hands_over_steps_publishes_on_its_grid_and_keeps_house() {
        let mut s = script(3);
        s.publish_every = 2;
        assert!(matches!(run(&mut s), RunEnd::Completed));
        let round = |k: u64| {
            let mut r = vec!["poll".to_owned(), "boundary".into(), format!("step {k}")];
            if k.is_multiple_of(2) {
                r.push(format!("tick {k}"));
            }
            r.push("keep".into());
            r
        };
        let mut expected = vec!["start".to_owned()];
        (1..=3).for_each(|k| expected.extend(round(k)));
        assert_eq!(s.log, expected);
    }

    /// The pacing's wait polls the inputs while it waits; a hold that
    /// comes in meanwhile (a `~/set_paused` polled in the wait) is taken
    /// before the boundary: no step while held, the held polls followed
    /// by the held housekeeping, then `resumed` once.
    #[test]
    fn a_hold_polled_in_the_pacing_wait_takes_no_step_until_released() {
        let mut s = script(1);
        s.waits = 1;
        s.held_polls = 1..3;
        assert!(matches!(run(&mut s), RunEnd::Completed));
        let expected = [
            "start",
            "poll",
            // (the wait's poll brought the hold: the round's poll, no step)
            "poll",
            "keep",
            "held",
            "poll",
            "keep (held)",
            "resumed",
            "poll",
            "boundary",
            "step 1",
            "tick 1",
            "keep",
        ];
        assert_eq!(s.log, expected);
    }

    /// A failed step ends a run whose policy says so, as SolverFailed,
    /// with nothing after it.
    #[test]
    fn a_failed_step_ends_a_run_whose_policy_ends_it() {
        let mut s = script(5);
        s.fail_at = Some(2);
        assert!(matches!(run(&mut s), RunEnd::SolverFailed(_)));
        let tail: Vec<_> = s.log.iter().rev().take(3).rev().cloned().collect();
        assert_eq!(tail, ["poll", "boundary", "failed"]);
    }

    /// A frozen run keeps polling, handing over and keeping house, and
    /// takes no step after the failure however long it is served; the
    /// stop ends it as Interrupted.
    #[test]
    fn a_frozen_run_keeps_serving_without_a_step() {
        let mut s = script(100);
        s.policy = FailurePolicy::Freeze;
        s.fail_at = Some(2);
        s.stop_after_polls = 10;
        assert!(matches!(run(&mut s), RunEnd::Interrupted));
        let failed = s.log.iter().position(|l| l == "failed").unwrap();
        let after = &s.log[failed + 1..];
        assert!(!after
            .iter()
            .any(|l| l.starts_with("step") || l.starts_with("tick")));
        assert_eq!(after.iter().filter(|l| *l == "poll").count(), 10 - 2);
        assert!(after.iter().filter(|l| *l == "boundary").count() >= 7);
    }

    /// A stop raised while the pacing waits (here by the input polled in
    /// the wait) ends the run before the boundary.
    #[test]
    fn a_stop_ends_the_pacing_wait() {
        let mut s = script(5);
        s.waits = 3;
        s.stop_after_polls = 1;
        assert!(matches!(run(&mut s), RunEnd::Interrupted));
        assert_eq!(s.log, ["start", "poll"]);
    }
}
