//! Issue 12: "`info`, `plot` and `replay` hold every recorded state in
//! memory (62 MB for 5.7 min of node recording, about 14 GB for a day)".
//!
//! The oracle is a counting global allocator (`tests/peak`): the peak of
//! the live heap of the thread that reads. A synthetic recording of 10^5
//! and one of 10^6 states of a real boom (a snapshot of the default boom,
//! restamped step by step: the most repetitive content a recording can
//! have, which also measures the largest compression ratio a boomsim file
//! reaches, the basis of `MAX_EXPANSION_RATIO`) is written with the
//! project's recorder and read back as `info`, `plot` and `replay` read
//! their states ([`TopicStream`], in log-time order). The peak must not
//! grow with the number of states: at 10^6 states the same as at 10^5
//! within 64 KiB (the states themselves take 10 times more between the
//! two), while every state is read, in order, as written.
//!
//! The command line itself is measured from outside by the kernel: the
//! peak resident set (`ru_maxrss` of `wait4`) of `info`, `replay --check`,
//! `replay --csv` and `plot` of every kind on a recording of 5,000 and one
//! of 50,000 steps; ten times the states must not take more than 4 MiB
//! more (the reader before this change took 50 MB more for `info` and
//! `replay --check`, 11.5 MB more for `plot --kind tip`).
//!
//! The command line's own results on the shipped recordings are checked
//! against the in-memory reader ([`Recording::open`], which keeps every
//! message): `info`'s summary and `replay --check`'s count.

mod common;
mod peak;

use std::path::PathBuf;

use boomsim::core::Simulation;
use boomsim::record::{topic_names, RecordOptions, Recorder, Recording, RunMetadata, TopicStream};
use boomsim::wire::{convert, sim_time_nanos, BoomState};

#[global_allocator]
static GLOBAL: peak::PeakAllocator = peak::PeakAllocator;

const H: f64 = 1e-3;

/// The state of step `k`: the default boom's state after one step,
/// restamped.
fn state_at(template: &BoomState, k: u64) -> BoomState {
    let mut s = template.clone();
    s.step = k;
    s.header.stamp = boomsim::wire::Time::from_seconds(k as f64 * H);
    s
}

fn template() -> BoomState {
    let cfg = boomsim::config::load(None, &["solver.elements=8".into()]).unwrap();
    let mut sim = Simulation::new(cfg.params).unwrap();
    sim.step().unwrap();
    convert::boom_state(&sim.snapshot())
}

/// A recording of `n` states on `/boom/state` and nothing else.
fn write_states(n: u64, template: &BoomState) -> PathBuf {
    let path = common::tmp_in("streaming_memory", &format!("{n}-states.mcap"));
    let mut rec =
        Recorder::create(&path, &RecordOptions::default(), &RunMetadata::default()).unwrap();
    for k in 0..n {
        rec.write(
            topic_names::STATE,
            sim_time_nanos(k as f64 * H),
            &state_at(template, k),
        )
        .unwrap();
    }
    rec.finish().unwrap();
    path
}

/// Streams the states of `path` as `info` does (the last one kept);
/// returns how many, the last, and the peak live heap of the read.
fn stream_states(path: &std::path::Path) -> (u64, BoomState, u64) {
    let ((count, last), peak) = peak::peak_during(|| {
        let mut states = TopicStream::<BoomState, _>::open(path, topic_names::STATE)
            .unwrap()
            .nonempty();
        let mut count = 0u64;
        let mut last = None;
        for item in states.by_ref() {
            let (log_time, s) = item.unwrap();
            assert_eq!(s.step, count, "in order");
            assert_eq!(log_time, sim_time_nanos(count as f64 * H));
            count += 1;
            last = Some(s);
        }
        assert!(states.finish().unwrap().damage.is_none());
        (count, last.unwrap())
    });
    (count, last, peak)
}

#[test]
fn reading_a_million_states_takes_no_more_memory_than_a_hundred_thousand() {
    let template = template();
    let message_bytes = boomsim::wire::encode(&template).unwrap().len() as u64;
    let mut peaks = Vec::new();
    for n in [100_000u64, 1_000_000] {
        let path = write_states(n, &template);
        let file_bytes = std::fs::metadata(&path).unwrap().len();
        let (count, last, peak) = stream_states(&path);
        assert_eq!(count, n);
        assert_eq!(last, state_at(&template, n - 1));
        eprintln!(
            "{n} states of {message_bytes} bytes: file {file_bytes} bytes (expansion {:.1}), \
             peak live heap of the read {peak} bytes",
            (n * message_bytes) as f64 / file_bytes as f64
        );
        // Well inside the limit that refuses compression bombs.
        assert!(n * message_bytes < boomsim::record::decompressed_bytes_allowed(file_bytes) / 4);
        peaks.push(peak);
        std::fs::remove_file(&path).unwrap();
    }
    let (small, large) = (peaks[0], peaks[1]);
    assert!(
        large <= small + (64 << 10),
        "peak {large} bytes at 10^6 states, {small} at 10^5"
    );
    // The states themselves: 10^5 take ten times that.
    assert!(small < 100_000 * message_bytes / 10, "{small}");
}

fn summary_line(text: &str) -> &str {
    text.lines()
        .find(|l| l.starts_with("summary:"))
        .unwrap_or_else(|| panic!("no summary in {text}"))
}

/// `info` and `replay --check` on every shipped recording against the
/// in-memory reader: the last state's time, step and length, and the
/// number of states compared.
#[test]
fn info_and_replay_check_agree_with_the_in_memory_reader_on_the_fixtures() {
    for name in [
        "paper-ex1-nu100",
        "paper-ex1-nu20",
        "release-free-flight",
        "stop-and-retract",
    ] {
        let file = format!("tests/data/{name}.mcap");
        let rec = Recording::open(&common::root().join(&file)).unwrap();
        let states = rec.decode::<BoomState>(topic_names::STATE).unwrap();
        let (_, last) = states.last().unwrap();
        let info = common::boomsim(&["info", "--no-config", &file]);
        assert!(info.status.success(), "{}", common::stderr(&info));
        let expected = format!(
            "summary:   t = {:.6} s (step {}): length {:.6} m,",
            last.header.stamp.to_seconds(),
            last.step,
            last.deployed_length
        );
        let text = common::stdout(&info);
        assert!(summary_line(&text).starts_with(&expected), "{name}: {text}");
        assert!(text.contains(&format!("messages:  {} on", rec.messages.len())));
        let check = common::boomsim(&["replay", "--check", &file]);
        assert!(check.status.success(), "{}", common::stderr(&check));
        assert!(
            common::stdout(&check).contains(&format!(
                "check: all {} recorded states of `/boom/state` are bit-identical",
                states.len()
            )),
            "{name}: {}",
            common::stdout(&check)
        );
    }
}

/// Runs the binary with `args` and returns the peak resident set of that
/// process [KiB], as the kernel counted it.
// The child is reaped by `wait4`, which std's `wait` cannot replace (it
// drops the resource usage).
#[allow(clippy::zombie_processes)]
fn peak_rss_kib(args: &[&str]) -> i64 {
    let child = std::process::Command::new(common::BIN)
        .args(args)
        .current_dir(common::root())
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    let mut status = 0;
    // SAFETY: `rusage` is plain data, zero is a valid value of it; wait4
    // reaps the child just spawned (std's `Child` does not wait on drop).
    let mut usage: libc::rusage = unsafe { std::mem::zeroed() };
    let pid = unsafe { libc::wait4(child.id() as libc::pid_t, &mut status, 0, &mut usage) };
    assert_eq!(pid, child.id() as libc::pid_t);
    assert!(
        libc::WIFEXITED(status) && libc::WEXITSTATUS(status) == 0,
        "boomsim {args:?} failed ({status})"
    );
    usage.ru_maxrss
}

#[test]
fn info_replay_and_plot_of_ten_times_the_states_take_the_same_memory() {
    let mut runs = Vec::new();
    for steps in [5_000u64, 50_000] {
        let out = common::tmp_in("streaming_memory", &format!("run-{steps}.mcap"));
        let csv = common::tmp_in("streaming_memory", &format!("run-{steps}.csv"));
        let svg = common::tmp_in("streaming_memory", &format!("run-{steps}.svg"));
        let run = common::boomsim(&[
            "simulate",
            "--set",
            "solver.elements=2",
            "--set",
            &format!("solver.duration={}", steps as f64 * 1e-3),
            "--out",
            out.to_str().unwrap(),
        ]);
        assert!(run.status.success(), "{}", common::stderr(&run));
        let (file, csv, svg) = (
            out.to_str().unwrap(),
            csv.to_str().unwrap(),
            svg.to_str().unwrap(),
        );
        let commands: Vec<Vec<&str>> = vec![
            vec!["info", file],
            vec!["replay", "--check", file],
            vec!["replay", file, "--csv", csv],
            vec!["plot", file, "--out", svg, "--kind", "orbit"],
            vec!["plot", file, "--out", svg, "--kind", "tip"],
            vec!["plot", file, "--out", svg, "--kind", "hub"],
            vec!["plot", file, "--out", svg, "--kind", "snapshots"],
        ];
        runs.push(
            commands
                .iter()
                .map(|c| (c.join(" "), peak_rss_kib(c)))
                .collect::<Vec<_>>(),
        );
    }
    for ((command, small), (_, large)) in runs[0].iter().zip(&runs[1]) {
        eprintln!("{command}: peak resident {small} KiB at 5,000 steps, {large} KiB at 50,000");
        assert!(
            *large <= small + 4096,
            "{command}: {large} KiB at 50,000 steps, {small} KiB at 5,000"
        );
    }
}
