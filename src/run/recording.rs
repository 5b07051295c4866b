//! The one crash-safe recorder of every run, offline or the node's, and
//! its one flush policy.
//!
//! A [`CrashSafeRecorder`] wraps the MCAP [`Recorder`] with what a run
//! needs of it: which states it keeps (its own [`StateSampler`]), the
//! commands, goals and cancels as handed to the core (one argument order:
//! the simulated time, then what was handed over), and when it closes its
//! open chunk, so that a killed run loses at most that stretch. A state
//! comes to it through one call of every run, [`CrashSafeRecorder::tick`],
//! which keeps it by how it came ([`Tick`]: on the sampler's grid, the
//! run's last, or forced, a node's reset).
//!
//! When it flushes is a [`FlushPolicy`], a value the run's clock chooses:
//!
//! * a run in simulated time as fast as it can (`simulate`, `replay`,
//!   `sweep`, also when paced for a live view) closes its chunk after
//!   [`FLUSH_ELEMENT_STEPS`] of work, a boundary that comes from the run
//!   and not from the wall clock, so that the same run gives the same bytes
//!   (issue 22: case files of a run longer than a second differed from run
//!   to run, their states the same);
//! * the node, paced to wall time and driven from outside, closes it every
//!   [`FLUSH_WALL_TIME`] of wall time (its file is not reproducible byte
//!   for byte anyway: what arrives when is not).
//!
//! A run holds its recorder in a [`RunRecording`], with what a failed
//! write does to the run as a value ([`OnRecordingFailure`]: an offline
//! run ends with the error, the node says it once and goes on without
//! the recording).

use std::fs::File;
use std::io::{BufWriter, Seek, Write};
use std::time::{Duration, Instant};

use crate::core::Snapshot;
use crate::record::{
    RecordError, RecordOptions, RecordSummary, Recorder, RunMetadata, StateSampler,
};
use crate::wire::{sim_time_nanos, StepEncoding, Topic, TopicNames};

use super::inbox::Command;

/// Element-steps (steps run times the elements of the grid, a step's
/// work) between two flushes of [`FlushPolicy::ElementSteps`]: 10^6 is
/// about a second of steps of the optimized build on this machine
/// (measured: 0.7 us an element-step at 48 and 384 elements, 1.4 us at 6;
/// 20,000 steps each, every 100th recorded). A killed run loses at most
/// this many element-steps, or the open chunk when it fills first (1 MiB
/// of messages by default, which recording every step fills sooner).
pub const FLUSH_ELEMENT_STEPS: u64 = 1_000_000;

/// Wall time between two flushes of [`FlushPolicy::WallClock`], the
/// node's: a killed node loses at most this much of its run.
pub const FLUSH_WALL_TIME: Duration = Duration::from_millis(500);

/// When a [`CrashSafeRecorder`] closes its open chunk (see the module
/// docs).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FlushPolicy {
    /// After this much work, in element-steps (0: after every state): a
    /// run in simulated time, whose files are the same bytes whenever it
    /// is repeated.
    ElementSteps(u64),
    /// After this much wall time: a run paced to the wall clock and driven
    /// from outside (the node).
    WallClock(Duration),
}

impl FlushPolicy {
    /// The policy of a run in simulated time.
    pub const SIMULATED: FlushPolicy = FlushPolicy::ElementSteps(FLUSH_ELEMENT_STEPS);
    /// The policy of the node.
    pub const WALL_CLOCK: FlushPolicy = FlushPolicy::WallClock(FLUSH_WALL_TIME);
}

/// How a state comes to the recorder at a publication tick
/// ([`CrashSafeRecorder::tick`]): the one state-recording rule of every
/// run ([`super::step_loop`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Tick {
    /// A state of the run's publication grid, kept when the recorder's
    /// [`StateSampler`] asks for it (the first state always, a step already
    /// kept never): an offline run's states, thinned by `--record-every`
    /// or `--record-interval`; the node's ticks, every one of them (its
    /// sampler keeps every step).
    Sampled,
    /// The last state of a run: kept unless its step was.
    Last,
    /// A state kept whatever its step number: the node's `~/reset`, a new
    /// state at the step number of the tick before it when no step came
    /// between (the clock goes on), which the sampler would drop as kept.
    Forced,
}

/// Where a [`FlushPolicy`] stands since the last flush.
#[derive(Debug, Clone, Copy)]
enum SinceFlush {
    Work(u64),
    Since(Instant),
}

/// The recorder of a run (see the module docs), on a file or, for tests
/// and benches, any seekable writer.
pub struct CrashSafeRecorder<W: Write + Seek = BufWriter<File>> {
    recorder: Recorder<W>,
    /// Which states the recording keeps (the first, then its rate's).
    sampler: StateSampler,
    states_recorded: u64,
    policy: FlushPolicy,
    since_flush: SinceFlush,
}

impl CrashSafeRecorder {
    /// Creates (truncates) `path` and writes the header and run metadata;
    /// flushes by [`FlushPolicy::SIMULATED`].
    pub fn create(
        path: &std::path::Path,
        options: &RecordOptions,
        run: &RunMetadata,
    ) -> Result<CrashSafeRecorder, RecordError> {
        let recorder = Recorder::create(path, options, run)?;
        Ok(CrashSafeRecorder::around(recorder, options))
    }

    /// The node's recording: `path` created (it fails at once if it cannot
    /// be written), every step the node publishes recorded, the topics
    /// registered up front under the node's names (namespace and remaps
    /// applied) with the QoS the node offers on them, flushed by
    /// [`FlushPolicy::WALL_CLOCK`].
    pub fn create_for_node(
        path: &std::path::Path,
        topics: &TopicNames,
        run: &RunMetadata,
    ) -> Result<CrashSafeRecorder, RecordError> {
        let mut recorder = CrashSafeRecorder::create(path, &RecordOptions::default(), run)?;
        recorder.recorder.add_topics(topics)?;
        Ok(recorder.with_flush(FlushPolicy::WALL_CLOCK))
    }
}

impl<W: Write + Seek> CrashSafeRecorder<W> {
    /// A recorder on `writer` (`file` names it in errors), flushed by
    /// [`FlushPolicy::SIMULATED`].
    pub fn new(
        writer: W,
        file: String,
        options: &RecordOptions,
        run: &RunMetadata,
    ) -> Result<CrashSafeRecorder<W>, RecordError> {
        let recorder = Recorder::new(writer, file, options, run)?;
        Ok(CrashSafeRecorder::around(recorder, options))
    }

    fn around(recorder: Recorder<W>, options: &RecordOptions) -> CrashSafeRecorder<W> {
        CrashSafeRecorder {
            recorder,
            sampler: StateSampler::new(options.every),
            states_recorded: 0,
            policy: FlushPolicy::SIMULATED,
            since_flush: SinceFlush::Work(0),
        }
    }

    /// Flushes by `policy` from now on.
    pub fn with_flush(mut self, policy: FlushPolicy) -> CrashSafeRecorder<W> {
        self.policy = policy;
        self.since_flush = match policy {
            FlushPolicy::ElementSteps(_) => SinceFlush::Work(0),
            FlushPolicy::WallClock(_) => SinceFlush::Since(Instant::now()),
        };
        self
    }

    /// Records a command handed to the core at simulated time `time` \[s\],
    /// raw as handed over, on its topic.
    pub fn command(&mut self, time: f64, command: Command) -> Result<(), RecordError> {
        match command {
            Command::Speed(speed) => self.recorder.write_command(time, speed),
            Command::HubRate(rate) => self.recorder.write_hub_rate_command(time, rate),
        }
    }

    /// Records a length goal (`~/deploy_to`) handed to the core at
    /// simulated time `time` \[s\].
    pub fn length_goal(
        &mut self,
        time: f64,
        goal: &crate::wire::LengthGoal,
    ) -> Result<(), RecordError> {
        self.recorder.write_length_goal(time, goal)
    }

    /// Records a `~/deploy_to` cancel whose brake (a 0 m/s command,
    /// recorded with [`CrashSafeRecorder::command`]) was handed to the core
    /// at simulated time `time` \[s\].
    pub fn goal_cancel(
        &mut self,
        time: f64,
        cancel: &crate::wire::GoalCancel,
    ) -> Result<(), RecordError> {
        self.recorder.write_goal_cancel(time, cancel)
    }

    /// Records the run's static transform ([`super::static_frames`]) at
    /// simulated time `time` \[s\].
    pub fn static_frames(
        &mut self,
        time: f64,
        msg: &crate::wire::TFMessage,
    ) -> Result<(), RecordError> {
        self.recorder.write_tf_static(time, msg)
    }

    /// Records a `/diagnostics` message at simulated time `time` \[s\].
    pub fn diagnostics(
        &mut self,
        time: f64,
        msg: &crate::wire::DiagnosticArray,
    ) -> Result<(), RecordError> {
        self.recorder
            .write_topic(Topic::Diagnostics, sim_time_nanos(time), msg)
    }

    /// Whether the recording keeps the state `snap` handed out as `tick`
    /// (the rule of [`Tick`]).
    pub fn wants(&self, snap: &Snapshot, tick: Tick) -> bool {
        match tick {
            Tick::Sampled => self.sampler.is_due(snap),
            Tick::Last => self.sampler.is_final_due(snap),
            Tick::Forced => true,
        }
    }

    /// The one state-recording call of every run, at each publication
    /// tick ([`super::step_loop`]): records the state `snap`, its messages
    /// encoded once as `step`, at its simulated time, when
    /// [`CrashSafeRecorder::wants`] it as `tick`. Whether it was recorded. (The work of the step is counted apart, by
    /// [`CrashSafeRecorder::worked`].)
    pub fn tick(
        &mut self,
        snap: &Snapshot,
        tick: Tick,
        step: &StepEncoding,
    ) -> Result<bool, RecordError> {
        if !self.wants(snap, tick) {
            return Ok(false);
        }
        self.recorder
            .write_step_encoding(sim_time_nanos(snap.time), step)?;
        self.sampler.taken(snap);
        self.states_recorded += 1;
        Ok(true)
    }

    /// `element_steps` of work were done since the last call: closes the
    /// open chunk when the flush policy says it is time (by the work done,
    /// or by the wall clock).
    pub fn worked(&mut self, element_steps: u64) -> Result<(), RecordError> {
        let due = match (self.policy, &mut self.since_flush) {
            (FlushPolicy::ElementSteps(every), SinceFlush::Work(done)) => {
                *done += element_steps;
                *done >= every
            }
            (FlushPolicy::WallClock(every), SinceFlush::Since(last)) => last.elapsed() >= every,
            // `with_flush` keeps the two in step.
            _ => false,
        };
        if !due {
            return Ok(());
        }
        self.since_flush = match self.policy {
            FlushPolicy::ElementSteps(_) => SinceFlush::Work(0),
            FlushPolicy::WallClock(_) => SinceFlush::Since(Instant::now()),
        };
        self.recorder.flush()
    }

    /// Writes summary and footer (the last state recorded before, by a
    /// [`Tick::Last`]).
    pub fn finish(self) -> Result<RecordSummary, RecordError> {
        self.finish_into_inner().map(|(summary, _)| summary)
    }

    /// As [`CrashSafeRecorder::finish`], handing back the writer.
    pub fn finish_into_inner(self) -> Result<(RecordSummary, W), RecordError> {
        let (message_count, writer) = self.recorder.finish_into_inner()?;
        let summary = RecordSummary {
            message_count,
            states_recorded: self.states_recorded,
        };
        Ok((summary, writer))
    }

    /// Writes `msg` on `topic` at `log_time` \[ns\], a topic of the table or
    /// any other ([`Recorder::write`]).
    pub fn write<T: crate::wire::RosMessage>(
        &mut self,
        topic: &str,
        log_time: u64,
        msg: &T,
    ) -> Result<(), RecordError> {
        self.recorder.write(topic, log_time, msg)
    }

    /// Closes the open chunk now, whatever the policy.
    pub fn flush(&mut self) -> Result<(), RecordError> {
        self.recorder.flush()
    }

    /// The file name, as errors name it.
    pub fn file(&self) -> &str {
        self.recorder.file()
    }
}

/// What a failed write of the recording does to the run (see
/// [`RunRecording`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum OnRecordingFailure {
    /// The run ends with the error (offline runs: `simulate`, `replay`,
    /// `sweep`); the recorder refuses further writes.
    EndRun,
    /// The failure is said once and the recorder dropped, the run going
    /// on without it (the node: it keeps publishing).
    SayOnceAndGoOn,
}

/// The recording of a run, if it has one, with what a failure does to
/// the run as a value ([`OnRecordingFailure`]), so that every write of
/// every run goes through one call ([`RunRecording::write`]) whose result
/// the run hands on with `?`: with [`OnRecordingFailure::EndRun`] it is
/// the write's error; with [`OnRecordingFailure::SayOnceAndGoOn`] always
/// `Ok`, the first failure kept, said once by
/// [`RunRecording::housekeeping`] (the recorder poisons itself after a
/// failed write, and is dropped then) and again in the run's summary.
pub struct RunRecording<W: Write + Seek = BufWriter<File>> {
    recorder: Option<CrashSafeRecorder<W>>,
    on_failure: OnRecordingFailure,
    error: Option<RecordError>,
    /// The file, as the failure names it.
    path: String,
    /// Why the recording stopped before the end, with the time it did.
    failure: Option<String>,
}

impl<W: Write + Seek> RunRecording<W> {
    /// The recording of a run by `recorder` (none: a run not recorded),
    /// a failure doing `on_failure`.
    pub fn new(recorder: Option<CrashSafeRecorder<W>>, on_failure: OnRecordingFailure) -> Self {
        RunRecording {
            path: recorder
                .as_ref()
                .map(|r| r.file().to_owned())
                .unwrap_or_default(),
            recorder,
            on_failure,
            error: None,
            failure: None,
        }
    }

    /// The file recorded to, while there is a recorder.
    pub fn file(&self) -> Option<&str> {
        self.recorder.as_ref().map(CrashSafeRecorder::file)
    }

    /// Whether there is a recorder (still: a failed one of a run that goes
    /// on is dropped by the housekeeping).
    pub fn is_on(&self) -> bool {
        self.recorder.is_some()
    }

    /// Whether the recording keeps the state `snap` handed out as `tick`
    /// ([`CrashSafeRecorder::wants`]; false without a recorder).
    pub fn wants(&self, snap: &Snapshot, tick: Tick) -> bool {
        self.recorder.as_ref().is_some_and(|r| r.wants(snap, tick))
    }

    /// Writes with the recorder, if there is one: a failure is the run's
    /// error or kept to be said, by the failure policy.
    pub fn write(
        &mut self,
        write: impl FnOnce(&mut CrashSafeRecorder<W>) -> Result<(), RecordError>,
    ) -> Result<(), RecordError> {
        let Some(r) = self.recorder.as_mut() else {
            return Ok(());
        };
        match (write(r), self.on_failure) {
            (Ok(()), _) => Ok(()),
            (Err(e), OnRecordingFailure::EndRun) => Err(e),
            (Err(e), OnRecordingFailure::SayOnceAndGoOn) => {
                self.error.get_or_insert(e);
                Ok(())
            }
        }
    }

    /// The flush, when its policy says so, `element_steps` of work having
    /// been done since the last call; after a failure of a run that goes
    /// on (at simulated time `time`, about), the recorder dropped and what
    /// to say about it.
    pub fn housekeeping(
        &mut self,
        element_steps: u64,
        time: f64,
    ) -> Result<Option<String>, RecordError> {
        self.write(|r| r.worked(element_steps))?;
        let Some(failure) = self.take_failure(time) else {
            return Ok(None);
        };
        self.recorder = None;
        Ok(Some(failure))
    }

    /// The failure kept, said as the summary says it (and kept for it).
    fn take_failure(&mut self, time: f64) -> Option<String> {
        let e = self.error.take()?;
        let failure = format!(
            "recording to {} stopped at t = {time:.6} s: {}",
            self.path,
            crate::error_text(&e)
        );
        self.failure.get_or_insert(failure.clone());
        Some(failure)
    }

    /// Finishes the recording (the last state recorded before, by a
    /// [`Tick::Last`]): its counts, if there was a recorder to the end,
    /// and why it stopped before the end, if it did.
    pub fn finish(
        mut self,
        time: f64,
    ) -> Result<(Option<RecordSummary>, Option<String>), RecordError> {
        let summary = match self.recorder.take() {
            Some(r) => Some(r.finish()?),
            None => None,
        };
        // A failure at the last boundaries, after the last housekeeping.
        let _ = self.take_failure(time);
        Ok((summary, self.failure))
    }
}

#[cfg(test)]
pub(super) fn states_on_disk(path: &std::path::Path) -> usize {
    let rec = crate::record::Recording::open(path).unwrap();
    rec.channel(crate::record::topic_names::STATE)
        .map_or(0, |ch| {
            rec.messages
                .iter()
                .filter(|m| m.channel_id == ch.id)
                .count()
        })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::wire::PublishedStep;

    /// Records `states` states of a 4-element boom with `policy`, leaves
    /// the recorder open (as a killed process would) and returns how many
    /// states a reader finds in the file: what a crash keeps.
    fn states_kept_by_a_crash(policy: FlushPolicy, states: u64, name: &str) -> usize {
        let dir = std::env::temp_dir().join(format!("boomsim-recording-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join(name);
        let p = crate::config::load(None, &["solver.elements=4".to_owned()])
            .expect("the embedded default")
            .params;
        let mut sim = crate::core::Simulation::new(p).unwrap();
        let mut recorder = CrashSafeRecorder::create_for_node(
            &path,
            &TopicNames::default(),
            &RunMetadata::default(),
        )
        .unwrap()
        .with_flush(policy);
        let mut out = PublishedStep::default();
        for _ in 0..states {
            sim.step().unwrap();
            let snap = sim.snapshot();
            out.fill(&snap);
            recorder.tick(&snap, Tick::Sampled, &out.encoding).unwrap();
            recorder.worked(4).unwrap();
        }
        let n = states_on_disk(&path);
        std::mem::forget(recorder);
        let _ = std::fs::remove_file(&path);
        n
    }

    /// The node's policy flushes by the wall clock, whatever the work: a
    /// zero interval after every state (all on disk), one of an hour never
    /// within the test (none on disk, the 1 MiB chunk not full); the
    /// offline policy by the work, 12 element-steps being 3 states here.
    #[test]
    fn the_flush_policy_decides_what_a_crash_keeps() {
        let hour = Duration::from_secs(3600);
        let zero = FlushPolicy::WallClock(Duration::ZERO);
        assert_eq!(states_kept_by_a_crash(zero, 5, "wall0.mcap"), 5);
        let never = FlushPolicy::WallClock(hour);
        assert_eq!(states_kept_by_a_crash(never, 5, "wall1h.mcap"), 0);
        let work = FlushPolicy::ElementSteps(12);
        assert_eq!(states_kept_by_a_crash(work, 7, "work.mcap"), 6);
    }

    /// The failure policy is a value of the recording: the same failed
    /// write (the disk full once the header is written: a writer that
    /// answers as `/dev/full` does, ENOSPC, outside the recorder) is the
    /// run's error with [`OnRecordingFailure::EndRun`]; with
    /// [`OnRecordingFailure::SayOnceAndGoOn`] it is said once, with the
    /// file and the time, by the housekeeping, the recorder dropped, every
    /// later write `Ok`, and the failure in the summary.
    #[test]
    fn a_failed_write_ends_the_run_or_is_said_once_by_the_policy() {
        let open = |policy| {
            let full = DiskThatFillsUp::default();
            let recorder = CrashSafeRecorder::new(
                full.clone(),
                "/dev/full".to_owned(),
                &RecordOptions::default(),
                &RunMetadata::default(),
            )
            .expect("the disk has room yet")
            .with_flush(FlushPolicy::ElementSteps(0));
            let mut recording = RunRecording::new(Some(recorder), policy);
            let command = recording.write(|r| r.command(0.25, Command::Speed(0.1)));
            assert!(command.is_ok());
            // The disk fills up with the command in the open chunk.
            full.fill_up();
            recording
        };
        let mut ends = open(OnRecordingFailure::EndRun);
        assert!(
            ends.housekeeping(1, 0.5).is_err(),
            "the flush hits the disk"
        );

        let mut goes_on = open(OnRecordingFailure::SayOnceAndGoOn);
        let said = goes_on.housekeeping(1, 0.5).unwrap();
        let said = said.expect("the failure is said");
        assert!(
            said.contains("/dev/full") && said.contains("t = 0.500000"),
            "{said}"
        );
        assert!(!goes_on.is_on(), "the recorder is dropped");
        assert_eq!(goes_on.housekeeping(1, 1.0).unwrap(), None, "said once");
        assert!(goes_on
            .write(|r| r.command(1.0, Command::Speed(0.1)))
            .is_ok());
        let (summary, failure) = goes_on.finish(2.0).unwrap();
        assert!(summary.is_none());
        assert_eq!(failure.as_deref(), Some(said.as_str()));
    }

    /// A seekable writer that takes the bytes written until
    /// [`DiskThatFillsUp::fill_up`], then answers every write as a full
    /// disk does (`ENOSPC`, `StorageFull`), as `/dev/full` does.
    #[derive(Clone, Default)]
    struct DiskThatFillsUp {
        bytes: std::rc::Rc<std::cell::RefCell<std::io::Cursor<Vec<u8>>>>,
        full: std::rc::Rc<std::cell::Cell<bool>>,
    }

    impl DiskThatFillsUp {
        fn fill_up(&self) {
            self.full.set(true);
        }
    }

    impl Write for DiskThatFillsUp {
        fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
            if self.full.get() && !buf.is_empty() {
                return Err(std::io::Error::from_raw_os_error(28));
            }
            self.bytes.borrow_mut().write(buf)
        }
        fn flush(&mut self) -> std::io::Result<()> {
            Ok(())
        }
    }

    impl Seek for DiskThatFillsUp {
        fn seek(&mut self, pos: std::io::SeekFrom) -> std::io::Result<u64> {
            self.bytes.borrow_mut().seek(pos)
        }
    }

    /// Regression guard for the merge of the node's state recording into
    /// the recorder's one call ([`CrashSafeRecorder::tick`]): a `~/reset`
    /// handed out before any step since the last tick is a new state at
    /// that tick's step number (the clock goes on), which the sampler drops
    /// as kept; forced, it is recorded. The oracles are outside the
    /// recorder: the step count the core keeps across its restart, and the
    /// configured `deployment.initial_length` the reset state is back at.
    #[test]
    fn a_reset_state_at_the_step_number_of_the_tick_before_it_is_recorded() {
        let dir = std::env::temp_dir().join(format!("boomsim-recording-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("reset-same-step.mcap");
        let cfg = crate::config::load(
            None,
            &["solver.elements=4".into(), "deployment.speed=0.1".into()],
        )
        .expect("the embedded default");
        let initial_length = cfg.params.deployment.initial_length;
        let mut sim = crate::core::Simulation::new(cfg.params).unwrap();
        let mut recorder = CrashSafeRecorder::create_for_node(
            &path,
            &TopicNames::default(),
            &RunMetadata::default(),
        )
        .unwrap();
        let mut out = PublishedStep::default();
        for _ in 0..3 {
            sim.step().unwrap();
        }
        let ticked = sim.snapshot();
        out.fill(&ticked);
        assert!(recorder
            .tick(&ticked, Tick::Sampled, &out.encoding)
            .unwrap());
        sim.restart_keeping_clock();
        let reset = sim.snapshot();
        assert_eq!(reset.step, ticked.step, "the reset kept the step count");
        assert_ne!(reset.deployed_length, ticked.deployed_length);
        out.fill(&reset);
        // Sampled, the reset state is dropped as a step kept already ...
        assert!(!recorder.wants(&reset, Tick::Sampled));
        // ... forced, it is recorded.
        assert!(recorder.tick(&reset, Tick::Forced, &out.encoding).unwrap());
        assert_eq!(recorder.finish().unwrap().states_recorded, 2);
        let rec = crate::record::Recording::open(&path).unwrap();
        let states = rec
            .decode::<crate::wire::BoomState>(crate::record::topic_names::STATE)
            .unwrap();
        let _ = std::fs::remove_file(&path);
        let got: Vec<(u64, f64)> = states
            .iter()
            .map(|(_, s)| (s.step, s.deployed_length))
            .collect();
        assert_eq!(
            got,
            [(3, ticked.deployed_length), (3, initial_length)],
            "the tick, then the reset state at its step number"
        );
    }
}
