//! The clockwork of a run on the wall clock (the node's), free of any
//! transport: the node's commands handed over with the watchdog and the
//! verdicts' log lines, its steps, its publication grid. The node's hooks
//! into the run's one loop ([`crate::run::step_loop`]) call it at the
//! boundary ([`Driver::apply_commands`]) and for the step
//! ([`Driver::advance`]); nothing here knows about ROS, so it lives in
//! the run's room and builds without the `ros2` feature.
//!
//! At a boundary (the replay contract of [`crate::run::step_loop`]): the
//! commands received while step k ran ([`Command`]: speeds and hub rates)
//! are handed over in arrival order before step k+1, one setter call
//! each, then a cancel's brake and the watchdog's zero; the publication
//! ticks, which the node records, are state 0 and every
//! `publish_every`-th step (settable at run time: the one state-recording
//! rule of [`crate::run::step_loop`]). After a failed step the driver
//! freezes ([`Stepped::Frozen`]: the failure policy of the node).
//!
//! The rules for a command (refused when not finite, clamped to
//! `deployment.max_speed` or `base.max_rate`) are the core's alone: the
//! driver hands every received command to the core as it came
//! ([`Inbox::hand_over`]) and reports what the core's [`CommandOutcome`]
//! says; the commands it hands over at a boundary go, as it hands them
//! over, to the recorder and the live view.
//!
//! It drives the core through the run's view of it ([`Solver`], the
//! offline run's too). The watchdog and the verdicts' rate-limited log
//! lines are of the wall clock, so only the node's run uses them: the
//! watchdog stands in for a silent publisher (an offline run's commands
//! come from a schedule or a GUI in simulated time, and nothing goes
//! silent), and the lines (for `/rosout`) come at most once a wall second
//! per kind; an offline run shows each verdict to its observer instead
//! ([`crate::run::RunObserver::command`]).

use std::time::{Duration, Instant};

use crate::core::dynamics::CommandOutcome;
use crate::core::{LengthGoal, Snapshot, SolverError};
use crate::run::step_loop::Stepped;
use crate::run::{Command, CommandRefusal, Inbox, Solver};

use crate::settings::args::LogLevel;
use crate::settings::param_table::ParameterChange;

/// Counters of the command input since the start.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct CommandStats {
    /// Messages received on the command topic.
    pub received: u64,
    /// Non-finite commands, refused by the core (it counts them too).
    pub rejected: u64,
    /// Finite commands beyond `deployment.max_speed`, clamped by the core.
    pub clamped: u64,
    /// Times the watchdog set the command to zero.
    pub watchdog_trips: u64,
}

/// Rate-limits the log lines of one kind of bad command (refused speeds,
/// clamped speeds, refused or clamped hub rates): at most one line per
/// [`Self::INTERVAL`] of wall time, each line saying how many of the kind
/// were not logged since the previous one, and a closing count once the
/// kind has been quiet for an interval. A flood of any mix (good and bad
/// alternating included) gives at most two lines per kind per interval,
/// and the counts in the lines add up to every bad command (the counters
/// in [`CommandStats`] and `/boom/state` count them all in any case).
#[derive(Debug, Default)]
pub(crate) struct LogRateLimit {
    last_line: Option<Instant>,
    suppressed: u64,
}

impl LogRateLimit {
    /// The shortest wall time between two lines of one kind.
    const INTERVAL: Duration = Duration::from_secs(1);

    /// A bad command of this kind at `now`: `Some(n)` if it is to be logged
    /// now, `n` being how many of the kind were suppressed before it.
    pub(crate) fn event(&mut self, now: Instant) -> Option<u64> {
        if self
            .last_line
            .is_some_and(|t| now.duration_since(t) < Self::INTERVAL)
        {
            self.suppressed += 1;
            return None;
        }
        self.last_line = Some(now);
        Some(std::mem::take(&mut self.suppressed))
    }

    /// The count of suppressed ones, once an interval has passed since the
    /// last line (so that the count is reported even if the flood stops).
    fn quiet_count(&mut self, now: Instant) -> Option<u64> {
        let due = self.suppressed > 0
            && self
                .last_line
                .is_some_and(|t| now.duration_since(t) >= Self::INTERVAL);
        if !due {
            return None;
        }
        self.last_line = Some(now);
        Some(std::mem::take(&mut self.suppressed))
    }
}

/// " (N more since the last line)" when some were suppressed.
pub(crate) fn suppressed_note(n: u64) -> String {
    if n == 0 {
        String::new()
    } else {
        format!(" ({n} more not logged since the last such line)")
    }
}

/// Settings of the driver (all already validated).
#[derive(Debug, Clone)]
pub struct DriverSettings {
    /// Publish after every this many steps (>= 1).
    pub publish_every: u64,
    /// No command for this long (wall time) sets the command to 0; `None`
    /// disables the watchdog.
    pub watchdog: Option<Duration>,
}

/// The core's verdicts on the commands handed over, counted and logged
/// (rate-limited per kind), and the time since the last accepted speed
/// (the watchdog's count).
struct Verdicts {
    stats: CommandStats,
    last_command: Instant,
    watchdog_armed: bool,
    /// One log rate limit per kind of bad command.
    speed_refused_log: LogRateLimit,
    speed_clamped_log: LogRateLimit,
    rate_refused_log: LogRateLimit,
    rate_clamped_log: LogRateLimit,
}

impl Verdicts {
    /// Counts the core's verdict on a command handed over and logs a
    /// refused or clamped one (rate-limited per kind); an accepted speed
    /// re-arms the watchdog.
    fn report(
        &mut self,
        command: Command,
        outcome: Result<CommandOutcome, CommandRefusal>,
        now: Instant,
        log: &mut dyn FnMut(LogLevel, String),
    ) {
        let speed = matches!(command, Command::Speed(_));
        let line = match outcome {
            Err(refused) => {
                self.stats.rejected += 1;
                let limit = match speed {
                    true => &mut self.speed_refused_log,
                    false => &mut self.rate_refused_log,
                };
                limit.event(now).map(|n| match refused {
                    CommandRefusal::Speed(refused) => format!(
                        "deploy_speed {:?} refused: not a finite number; the previous \
                         command ({:?} m/s) stays in force{}",
                        refused.value,
                        refused.previous,
                        suppressed_note(n)
                    ),
                    CommandRefusal::HubRate(refused) => {
                        format!("base_rate {refused}{}", suppressed_note(n))
                    }
                })
            }
            Ok(CommandOutcome::Clamped { requested, applied }) => {
                self.stats.clamped += 1;
                let limit = match speed {
                    true => &mut self.speed_clamped_log,
                    false => &mut self.rate_clamped_log,
                };
                limit.event(now).map(|n| match speed {
                    true => format!(
                        "deploy_speed {requested:?} m/s is beyond deployment.max_speed \
                         ({:?} m/s): clamped to {applied:?} m/s{}",
                        applied.abs(),
                        suppressed_note(n)
                    ),
                    false => format!(
                        "base_rate {requested:?} rad/s is beyond base.max_rate: clamped \
                         to {applied:?} rad/s{}",
                        suppressed_note(n)
                    ),
                })
            }
            Ok(CommandOutcome::Applied { .. }) => None,
        };
        if let Some(line) = line {
            log(LogLevel::Warn, line);
        }
        if speed && outcome.is_ok() {
            self.last_command = now;
            self.watchdog_armed = true;
        }
    }

    /// Closing counts of the kinds that fell quiet.
    fn log_quiet_counts(&mut self, now: Instant, log: &mut dyn FnMut(LogLevel, String)) {
        for (limit, what) in [
            (
                &mut self.speed_refused_log,
                "non-finite deploy_speed commands refused",
            ),
            (
                &mut self.speed_clamped_log,
                "over-limit deploy_speed commands clamped",
            ),
            (&mut self.rate_refused_log, "base_rate commands refused"),
            (&mut self.rate_clamped_log, "base_rate commands clamped"),
        ] {
            if let Some(n) = limit.quiet_count(now) {
                log(
                    LogLevel::Info,
                    format!("{n} more {what} since the last such line"),
                );
            }
        }
    }
}

/// The node's state machine around a [`Solver`].
pub struct Driver<S: Solver> {
    sim: S,
    settings: DriverSettings,
    /// The state at the last publication tick (or at the failure).
    snapshot: Snapshot,
    /// The core's verdicts on the commands, counted and logged, and the
    /// watchdog's count.
    verdicts: Verdicts,
    failure: Option<SolverError>,
    /// Step cuts since the start.
    step_cuts: u64,
    /// The last boundary's handed-over commands end with a brake's 0 m/s
    /// ([`Inbox::brake`]).
    stop_handed_over: bool,
}

impl<S: Solver> Driver<S> {
    pub fn new(sim: S, settings: DriverSettings, now: Instant) -> Self {
        let mut snapshot = Snapshot::default();
        sim.write_snapshot(&mut snapshot);
        Driver {
            sim,
            settings,
            snapshot,
            verdicts: Verdicts {
                stats: CommandStats::default(),
                last_command: now,
                watchdog_armed: true,
                speed_refused_log: LogRateLimit::default(),
                speed_clamped_log: LogRateLimit::default(),
                rate_refused_log: LogRateLimit::default(),
                rate_clamped_log: LogRateLimit::default(),
            },
            failure: None,
            step_cuts: 0,
            stop_handed_over: false,
        }
    }

    /// A length goal for the core (`~/deploy_to`, as sent: `max_speed` 0
    /// for `deployment.max_speed`), refused after a solver failure; the
    /// goal the core took, or the reason if refused. (A brake asked for
    /// the goal this one preempts is the inbox's to void,
    /// [`Inbox::release_brake`].)
    pub fn set_length_goal(
        &mut self,
        goal: &crate::wire::LengthGoal,
    ) -> Result<LengthGoal, String> {
        if let Some(f) = &self.failure {
            return Err(format!("the solver has stopped: {f}"));
        }
        let speed = (goal.max_speed != 0.0).then_some(goal.max_speed);
        self.sim
            .set_length_goal(goal.target_length, speed)
            .map_err(|e| e.to_string())
    }

    /// `~/reset`: the solver back to its initial state with the clock
    /// going on, a failure forgotten, the watchdog restarted from `now`;
    /// the snapshot is rewritten (publish it).
    pub fn reset(&mut self, now: Instant) {
        self.sim.restart_keeping_clock();
        self.failure = None;
        self.verdicts.last_command = now;
        self.verdicts.watchdog_armed = true;
        self.sim.write_snapshot(&mut self.snapshot);
    }

    /// Step cuts since the start (`/diagnostics`).
    pub fn step_cuts(&self) -> u64 {
        self.step_cuts
    }

    /// The watchdog's timeout in force, and whether it has stopped the
    /// boom since the last command.
    pub fn watchdog_state(&self) -> (Option<Duration>, bool) {
        (self.settings.watchdog, !self.verdicts.watchdog_armed)
    }

    /// A run-time parameter change at wall time `now` (checked already):
    /// the publication grid (every `round(1 / (rate h))` steps, at least
    /// 1), the watchdog's timeout (0: off; counted from `now`), the core's
    /// drive limits ([`Solver::set_drive_limits`], the reason if it
    /// refuses them). The pace (`real_time_factor`) is the wall clock's,
    /// not the driver's: refused here.
    pub fn apply_change(&mut self, change: ParameterChange, now: Instant) -> Result<(), String> {
        match change {
            ParameterChange::PublishRate(rate) => {
                let every = crate::settings::publish_every(rate, self.sim.time_step());
                self.settings.publish_every = every.max(1);
            }
            ParameterChange::WatchdogTimeout(timeout) => {
                self.settings.watchdog = (timeout > 0.0).then(|| Duration::from_secs_f64(timeout));
                self.verdicts.last_command = now;
                self.verdicts.watchdog_armed = true;
            }
            ParameterChange::MaxSpeed(v) => return self.sim.set_drive_limits(Some(v), None),
            ParameterChange::MaxAcceleration(a) => return self.sim.set_drive_limits(None, Some(a)),
            ParameterChange::RealTimeFactor(_) => {
                return Err("the pace is the node's, not the driver's".to_owned())
            }
        }
        Ok(())
    }

    /// Writes the snapshot of the current state now (between publication
    /// ticks: the state a pause holds).
    pub fn refresh_snapshot(&mut self) {
        self.sim.write_snapshot(&mut self.snapshot);
    }

    /// Restarts the watchdog's count from `now` (after a pause: the time
    /// the clock was held does not count as time without commands).
    pub fn restart_watchdog(&mut self, now: Instant) {
        self.verdicts.last_command = now;
    }

    /// The state at the last publication tick (or, once frozen, at the
    /// failure). It is written only when it is published: a full snapshot
    /// (forces, energies, velocities) costs about 40 % of a step, and the
    /// node publishes every few steps.
    pub fn snapshot(&self) -> &Snapshot {
        &self.snapshot
    }

    /// Simulated time after the last step [s].
    pub fn time(&self) -> f64 {
        self.sim.time()
    }

    /// Steps completed.
    pub fn steps(&self) -> u64 {
        self.sim.steps()
    }

    pub fn stats(&self) -> CommandStats {
        self.verdicts.stats
    }

    pub fn sim(&self) -> &S {
        &self.sim
    }

    /// The solver failure that froze the run, if any.
    pub fn failure(&self) -> Option<&SolverError> {
        self.failure.as_ref()
    }

    /// Whether the last command the last boundary handed over is the 0 m/s
    /// of a brake asked with [`Inbox::brake`] (a cancel's).
    pub fn stop_handed_over(&self) -> bool {
        self.stop_handed_over
    }

    /// Hands the commands received since the last boundary to the core,
    /// in arrival order ([`Inbox::hand_over`], the one hand-over of every
    /// run), then the inbox's brake ([`Inbox::take_brake`]) and the
    /// watchdog's zero (which watches only the deployment speed), and
    /// empties `inbox`; after a solver failure they are counted and
    /// dropped. `handed` sees every command
    /// the core was handed, as handed over (what the recorder and the live
    /// view get: the replay contract of [`crate::run::step_loop`]); `log` gets the
    /// lines for /rosout.
    pub fn apply_commands<R>(
        &mut self,
        inbox: &mut Inbox<R>,
        now: Instant,
        log: &mut dyn FnMut(LogLevel, String),
        handed: &mut dyn FnMut(Command),
    ) {
        self.stop_handed_over = false;
        self.verdicts.stats.received += inbox.waiting().len() as u64;
        if self.failure.is_some() {
            inbox.clear();
        } else {
            let verdicts = &mut self.verdicts;
            inbox.hand_over(&mut self.sim, |command, outcome| {
                verdicts.report(command, outcome, now, log);
                handed(command);
            });
        }
        if inbox.take_brake() {
            // Zero is finite and within any limit: the core applies it.
            let _ = Command::Speed(0.0).hand_to(&mut self.sim);
            handed(Command::Speed(0.0));
            self.stop_handed_over = true;
            self.verdicts.last_command = now;
        }
        self.verdicts.log_quiet_counts(now, log);
        self.check_watchdog(now, log, handed);
    }
    fn check_watchdog(
        &mut self,
        now: Instant,
        log: &mut dyn FnMut(LogLevel, String),
        handed: &mut dyn FnMut(Command),
    ) {
        let Some(timeout) = self.settings.watchdog else {
            return;
        };
        if self.sim.has_length_goal() {
            // A goal is the boom's command: the count starts at its end.
            self.verdicts.last_command = now;
            return;
        }
        if !self.verdicts.watchdog_armed
            || self.failure.is_some()
            || now.duration_since(self.verdicts.last_command) < timeout
        {
            return;
        }
        self.verdicts.watchdog_armed = false;
        if self.sim.commanded_speed() == 0.0 {
            return;
        }
        self.verdicts.stats.watchdog_trips += 1;
        log(
            LogLevel::Warn,
            format!(
                "watchdog: no deploy_speed command for {:.3} s; commanded speed set to 0 \
                 (the applied speed ramps down at deployment.max_acceleration)",
                timeout.as_secs_f64()
            ),
        );
        // Zero is finite and within any limit: the core applies it.
        let _ = Command::Speed(0.0).hand_to(&mut self.sim);
        handed(Command::Speed(0.0));
    }

    /// Takes one step (unless frozen by an earlier failure): whether it
    /// is a publication tick (every `publish_every`-th step), or that it
    /// failed (then the run freezes here: [`Stepped::Frozen`] from now on,
    /// the loop's [`crate::run::step_loop::FailurePolicy::Freeze`]).
    pub fn advance(&mut self, log: &mut dyn FnMut(LogLevel, String)) -> Stepped {
        if self.failure.is_some() {
            return Stepped::Frozen;
        }
        match self.sim.step() {
            Ok(info) => {
                self.step_cuts += u64::from(info.cuts);
                let publish = self.sim.steps().is_multiple_of(self.settings.publish_every);
                if publish {
                    self.sim.write_snapshot(&mut self.snapshot);
                }
                Stepped::Step { publish }
            }
            Err(e) => {
                log(
                    LogLevel::Error,
                    format!(
                        "solver failure at t = {:.6} s: {e}; deployment stopped at the last \
                         good state, the node stays up (restart it to run again)",
                        self.sim.time()
                    ),
                );
                self.sim.write_snapshot(&mut self.snapshot);
                self.failure = Some(e.clone());
                Stepped::Failed(e)
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::core::{BaseCommandError, CommandError, LengthGoalError, StepInfo};
    use crate::run::CommandSink;

    /// A kinematic stand-in: length grows with the commanded speed.
    struct Kinematic {
        t: f64,
        step: u64,
        commanded: f64,
        length: f64,
        rejected: u64,
        fail_at: Option<u64>,
    }

    fn speeds(values: &[f64]) -> Vec<Command> {
        values.iter().map(|&v| Command::Speed(v)).collect()
    }

    /// The boundary at `now` with `commands` received: what was handed to
    /// the core, in order.
    fn apply<S: Solver>(
        d: &mut Driver<S>,
        commands: &[Command],
        now: Instant,
        log: &mut dyn FnMut(LogLevel, String),
    ) -> Vec<Command> {
        let mut inbox = Inbox::<()>::default();
        for &c in commands {
            inbox.push(c);
        }
        hand_over(d, &mut inbox, now, log)
    }

    /// The boundary at `now` with the inbox `inbox`: what was handed to
    /// the core, in order; the inbox emptied.
    fn hand_over<S: Solver>(
        d: &mut Driver<S>,
        inbox: &mut Inbox,
        now: Instant,
        log: &mut dyn FnMut(LogLevel, String),
    ) -> Vec<Command> {
        let mut handed = Vec::new();
        d.apply_commands(inbox, now, log, &mut |c| handed.push(c));
        assert!(inbox.waiting().is_empty() && !inbox.take_brake());
        handed
    }

    impl CommandSink for Kinematic {
        fn set_commanded_speed(&mut self, speed: f64) -> Result<CommandOutcome, CommandError> {
            if !speed.is_finite() {
                self.rejected += 1;
                return Err(CommandError {
                    value: speed,
                    previous: self.commanded,
                });
            }
            // As the core does: clamp to the speed limit of 0.1 m/s.
            self.commanded = speed.clamp(-0.1, 0.1);
            if speed.abs() > 0.1 {
                return Ok(CommandOutcome::Clamped {
                    requested: speed,
                    applied: self.commanded,
                });
            }
            Ok(CommandOutcome::Applied { speed })
        }
        fn set_commanded_hub_rate(
            &mut self,
            rate: f64,
        ) -> Result<CommandOutcome, BaseCommandError> {
            self.rejected += 1;
            Err(BaseCommandError::FixedBase { value: rate })
        }
    }

    impl Solver for Kinematic {
        fn commanded_speed(&self) -> f64 {
            self.commanded
        }
        fn step(&mut self) -> Result<StepInfo, SolverError> {
            if self.fail_at == Some(self.step + 1) {
                return Err(SolverError::NewtonFailure {
                    time: self.t,
                    residual: 1.0,
                    iterations: 20,
                    sub_step: 1e-9,
                    min_step: 1e-9,
                });
            }
            self.t += 0.01;
            self.step += 1;
            self.length += 0.01 * self.commanded;
            Ok(StepInfo::default())
        }
        fn time(&self) -> f64 {
            self.t
        }
        fn steps(&self) -> u64 {
            self.step
        }
        fn time_step(&self) -> f64 {
            0.01
        }
        fn restart_keeping_clock(&mut self) {
            self.length = 0.0;
            self.commanded = 0.0;
            self.fail_at = None;
        }
        fn set_drive_limits(&mut self, _: Option<f64>, _: Option<f64>) -> Result<(), String> {
            Err("the kinematic stand-in has fixed limits".into())
        }
        fn gravity(&self) -> [f64; 2] {
            [0.0, -9.80665]
        }
        fn set_length_goal(
            &mut self,
            _: f64,
            _: Option<f64>,
        ) -> Result<LengthGoal, LengthGoalError> {
            Err(LengthGoalError::Released)
        }
        fn has_length_goal(&self) -> bool {
            false
        }
        fn applied_speed(&self) -> f64 {
            self.commanded
        }
        fn deployed_length(&self) -> f64 {
            self.length
        }
        fn write_snapshot(&self, snap: &mut Snapshot) {
            snap.time = self.t;
            snap.step = self.step;
            snap.commanded_speed = self.commanded;
            snap.deployed_length = self.length;
            snap.rejected_commands = self.rejected;
        }
    }

    fn kinematic() -> Kinematic {
        Kinematic {
            t: 0.0,
            step: 0,
            commanded: 0.05,
            length: 1.0,
            rejected: 0,
            fail_at: None,
        }
    }

    fn settings(watchdog: Option<f64>) -> DriverSettings {
        DriverSettings {
            publish_every: 2,
            watchdog: watchdog.map(Duration::from_secs_f64),
        }
    }

    #[test]
    fn latest_command_of_a_flood_wins_and_bad_ones_are_counted_and_logged_once() {
        let t0 = Instant::now();
        let mut d = Driver::new(kinematic(), settings(None), t0);
        let lines = std::cell::RefCell::new(Vec::<String>::new());
        let mut log = |_l: LogLevel, s: String| lines.borrow_mut().push(s);
        let mut flood: Vec<f64> = (0..5000).map(|i| f64::from(i) * 1e-5).collect();
        flood.extend([f64::NAN, f64::INFINITY, 0.5, -3.0, f64::NAN, 0.02]);
        apply(&mut d, &speeds(&flood), t0, &mut log);
        assert_eq!(d.advance(&mut log), Stepped::Step { publish: false });
        assert_eq!(d.advance(&mut log), Stepped::Step { publish: true });
        let s = d.snapshot();
        assert_eq!(s.commanded_speed, 0.02);
        assert_eq!(s.rejected_commands, 3);
        let st = d.stats();
        assert_eq!((st.received, st.rejected, st.clamped), (5006, 3, 2));
        // one line per kind; the rest are counted when the kind falls quiet
        assert_eq!(lines.borrow().len(), 2, "{lines:?}");
        apply(
            &mut d,
            &speeds(&[0.01]),
            t0 + Duration::from_secs(1),
            &mut log,
        );
        let lines = lines.into_inner();
        assert_eq!(lines.len(), 4, "{lines:?}");
        assert!(lines[2].starts_with("2 more non-finite"), "{lines:?}");
        assert!(lines[3].starts_with("1 more over-limit"), "{lines:?}");
    }

    /// Issue 12: good and bad commands alternating (34,593 lines in a 20 s
    /// flood under the old once-per-burst rule). The oracle: at most two
    /// lines per kind per second of wall time, and the counts the lines
    /// give add up to every bad command sent.
    #[test]
    fn a_flood_of_alternating_good_and_bad_commands_is_rate_limited_with_counts() {
        let t0 = Instant::now();
        let mut d = Driver::new(kinematic(), settings(None), t0);
        let mut lines: Vec<String> = Vec::new();
        let mut log = |_l: LogLevel, s: String| lines.push(s);
        let (seconds, per_second) = (20u32, 1730u32);
        for i in 0..seconds * per_second {
            let now = t0 + Duration::from_secs_f64(f64::from(i) / f64::from(per_second));
            let bad = if i % 4 == 1 { f64::NAN } else { 1e308 };
            apply(&mut d, &speeds(&[0.01, bad]), now, &mut log);
        }
        // quiet afterwards: the closing counts
        apply(
            &mut d,
            &speeds(&[0.01]),
            t0 + Duration::from_secs(u64::from(seconds) + 2),
            &mut log,
        );
        assert!(
            lines.len() <= 2 * 2 * (seconds as usize + 2),
            "{} lines",
            lines.len()
        );
        let counted = |kind: &str| -> u64 {
            lines
                .iter()
                .filter(|l| l.contains(kind))
                .map(|l| {
                    let n = |t: &str| t.split(' ').next().unwrap().parse::<u64>().unwrap();
                    if l.starts_with("deploy_speed") {
                        1 + l
                            .split(" (")
                            .find_map(|p| {
                                p.strip_suffix(" more not logged since the last such line)")
                            })
                            .map_or(0, n)
                    } else {
                        n(l)
                    }
                })
                .sum()
        };
        let sent = u64::from(seconds * per_second);
        assert_eq!(counted("refused"), sent / 4, "{:?}", &lines[..6]);
        assert_eq!(counted("clamped"), sent - sent / 4);
        assert_eq!(d.stats().rejected, sent / 4);
        assert_eq!(d.stats().clamped, sent - sent / 4);
        // 1e308 is written as 1e308, not as 309 digits
        assert!(
            lines
                .iter()
                .any(|l| l.starts_with("deploy_speed 1e308 m/s")),
            "{:?}",
            &lines[..4]
        );
    }

    /// A run-time `publish_rate` of 25 Hz at h = 0.01 s puts the
    /// publication on every 4th step (1 / (25 Hz * 0.01 s), the README's
    /// rule); a timeout of 0 turns the watchdog off; the core's refusal of
    /// drive limits comes back as the reason, and the pace is not the
    /// driver's.
    #[test]
    fn a_parameter_change_moves_the_publication_grid_and_the_watchdog() {
        let t0 = Instant::now();
        let mut d = Driver::new(kinematic(), settings(Some(0.5)), t0);
        d.apply_change(ParameterChange::PublishRate(25.0), t0)
            .unwrap();
        let published: Vec<bool> = (0..8)
            .map(|_| d.advance(&mut |_, _| {}) == Stepped::Step { publish: true })
            .collect();
        assert_eq!(
            published,
            [false, false, false, true, false, false, false, true]
        );
        d.apply_change(ParameterChange::WatchdogTimeout(0.0), t0)
            .unwrap();
        assert_eq!(d.watchdog_state(), (None, false));
        let handed = apply(&mut d, &[], t0 + Duration::from_secs(60), &mut |_, _| {});
        assert!(handed.is_empty(), "a watchdog turned off acted");
        let refused = d.apply_change(ParameterChange::MaxSpeed(0.2), t0);
        assert_eq!(
            refused,
            Err("the kinematic stand-in has fixed limits".into())
        );
        assert!(d
            .apply_change(ParameterChange::RealTimeFactor(2.0), t0)
            .is_err());
    }

    #[test]
    fn over_limit_commands_are_clamped_to_max_speed() {
        let t0 = Instant::now();
        let mut d = Driver::new(kinematic(), settings(None), t0);
        apply(&mut d, &speeds(&[-7.0]), t0, &mut |_, _| {});
        d.advance(&mut |_, _| {});
        d.advance(&mut |_, _| {});
        assert_eq!(d.snapshot().commanded_speed, -0.1);
    }

    /// The recorder gets exactly what was handed to the core, as received:
    /// refused and clamped values raw (the core refuses and clamps them
    /// again on replay), then the watchdog's zero.
    #[test]
    fn the_values_handed_to_the_core_are_the_raw_ones_and_the_watchdog_zero() {
        let t0 = Instant::now();
        let mut d = Driver::new(kinematic(), settings(Some(0.5)), t0);
        let handed = apply(&mut d, &speeds(&[0.03, f64::NAN, -7.0]), t0, &mut |_, _| {});
        assert_eq!(handed.len(), 3);
        assert_eq!(
            (handed[0], handed[2]),
            (Command::Speed(0.03), Command::Speed(-7.0))
        );
        assert!(handed[1].value().is_nan());
        assert_eq!(d.sim().commanded_speed(), -0.1);
        let handed = apply(&mut d, &[], t0 + Duration::from_millis(600), &mut |_, _| {});
        assert_eq!(handed, [Command::Speed(0.0)]);
        let handed = apply(&mut d, &[], t0 + Duration::from_millis(700), &mut |_, _| {});
        assert!(handed.is_empty());
    }

    #[test]
    fn watchdog_zeroes_the_command_once() {
        let t0 = Instant::now();
        let mut d = Driver::new(kinematic(), settings(Some(0.5)), t0);
        let mut lines = Vec::new();
        let mut log = |_l: LogLevel, s: String| lines.push(s);
        apply(&mut d, &[], t0 + Duration::from_millis(400), &mut log);
        d.advance(&mut log);
        d.advance(&mut log);
        assert_eq!(d.snapshot().commanded_speed, 0.05);
        for ms in [600, 700, 800] {
            apply(&mut d, &[], t0 + Duration::from_millis(ms), &mut log);
            d.advance(&mut log);
        }
        assert_eq!(d.snapshot().commanded_speed, 0.0);
        assert_eq!(d.stats().watchdog_trips, 1);
        assert_eq!(lines.len(), 1, "{lines:?}");
        // a new command re-arms it
        apply(
            &mut d,
            &speeds(&[0.03]),
            t0 + Duration::from_millis(900),
            &mut |_, _| {},
        );
        apply(
            &mut d,
            &[],
            t0 + Duration::from_millis(1500),
            &mut |_, _| {},
        );
        assert_eq!(d.stats().watchdog_trips, 2);
    }

    /// Under a length goal the watchdog stays quiet however long no
    /// command comes (the goal is the command), and counts from the goal's
    /// end; the inbox's brake is handed over, and recorded, as a 0 m/s
    /// command after those received, one brake however often it was asked
    /// for, none once released. The real core, a coarse default boom.
    #[test]
    fn a_goal_holds_off_the_watchdog_and_a_brake_is_handed_over_as_zero() {
        let p = crate::config::load(None, &["solver.elements=6".to_owned()])
            .expect("the embedded default")
            .params;
        let mut sim = crate::core::Simulation::new(p).unwrap();
        sim.set_commanded_speed(0.0).unwrap();
        let t0 = Instant::now();
        let mut d = Driver::new(sim, settings(Some(0.05)), t0);
        let target = d.sim().deployed_length() + 0.05;
        let goal = |target_length| crate::wire::LengthGoal {
            target_length,
            max_speed: 0.0,
        };
        d.set_length_goal(&goal(target)).unwrap();
        let mut log = |_: LogLevel, m: String| panic!("nothing to log: {m}");
        let mut wall = t0;
        for _ in 0..100_000 {
            wall += Duration::from_secs(1);
            let handed = apply(&mut d, &[], wall, &mut log);
            assert!(handed.is_empty(), "the watchdog acted under a goal");
            d.advance(&mut log);
            if !d.sim().has_length_goal() {
                break;
            }
        }
        assert_eq!(d.sim().deployed_length(), target);
        assert_eq!(d.stats().watchdog_trips, 0);
        // A brake asked for (twice): one 0 after the commands received,
        // although the command came after the brake.
        d.set_length_goal(&goal(target + 0.05)).unwrap();
        let mut inbox = Inbox::default();
        inbox.brake();
        inbox.push(Command::Speed(0.01));
        inbox.brake();
        let handed = hand_over(&mut d, &mut inbox, wall, &mut |_, _| {});
        assert_eq!(handed, speeds(&[0.01, 0.0]));
        assert!(d.stop_handed_over(), "the last 0 is the brake's");
        assert!(!d.sim().has_length_goal());
        // A brake released (a goal accepted after the cancel) is void.
        inbox.brake();
        d.set_length_goal(&goal(target)).unwrap();
        inbox.release_brake();
        let handed = hand_over(&mut d, &mut inbox, wall, &mut |_, _| {});
        assert!(handed.is_empty() && d.sim().has_length_goal());
        assert!(!d.stop_handed_over());
        // A 0 m/s received is not a brake's.
        let handed = apply(&mut d, &speeds(&[0.0]), wall, &mut |_, _| {});
        assert_eq!(handed, [Command::Speed(0.0)]);
        assert!(!d.stop_handed_over());
    }

    #[test]
    fn solver_failure_freezes_the_state_and_keeps_going() {
        let t0 = Instant::now();
        let mut sim = kinematic();
        sim.fail_at = Some(3);
        let mut d = Driver::new(sim, settings(None), t0);
        let mut errors = 0;
        let mut log = |l: LogLevel, _s: String| errors += usize::from(l == LogLevel::Error);
        assert!(matches!(d.advance(&mut log), Stepped::Step { .. }));
        assert_eq!(d.advance(&mut log), Stepped::Step { publish: true });
        assert!(matches!(d.advance(&mut log), Stepped::Failed(_)));
        assert_eq!(d.advance(&mut log), Stepped::Frozen);
        assert_eq!((d.snapshot().step, d.steps()), (2, 2));
        assert!(d.failure().is_some());
        apply(&mut d, &speeds(&[0.01]), t0, &mut log);
        assert_eq!(d.stats().received, 1);
        // A brake is dropped with the commands: nothing reaches the core.
        let mut inbox = Inbox::default();
        inbox.brake();
        assert!(hand_over(&mut d, &mut inbox, t0, &mut log).is_empty());
        assert!(!d.stop_handed_over());
        assert_eq!(errors, 1);
    }
}
