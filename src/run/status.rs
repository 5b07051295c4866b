//! The run's status line on stderr (the node's, which knows no DDS):
//! rewritten in place on a terminal, a plain line every few seconds
//! otherwise (logs stay readable).

use std::{
    io::{IsTerminal, Write},
    time::{Duration, Instant},
};

use crate::core::Snapshot;

pub struct StatusLine {
    tty: bool,
    every: Duration,
    last_wall: Instant,
    last_sim: f64,
    /// Real-time factor achieved over the last interval.
    pub achieved_rtf: f64,
    wrote_in_place: bool,
}

impl StatusLine {
    pub fn new(now: Instant, sim_time: f64) -> StatusLine {
        let tty = std::io::stderr().is_terminal();
        StatusLine {
            tty,
            every: if tty {
                Duration::from_millis(200)
            } else {
                Duration::from_secs(2)
            },
            last_wall: now,
            last_sim: sim_time,
            achieved_rtf: 0.0,
            wrote_in_place: false,
        }
    }

    pub fn format(s: &Snapshot, rtf: f64, note: &str) -> String {
        format!(
            "t={:9.3} s  rtf={:6.2}  L={:8.4} m  v={:+.4} m/s (cmd {:+.4})  tip=({:+.4}, {:+.4}) m  {}{}",
            s.time,
            rtf,
            s.deployed_length,
            s.applied_speed,
            s.commanded_speed,
            s.tip.x,
            s.tip.y,
            s.phase.name(),
            note
        )
    }

    /// Writes the line if it is due.
    pub fn update(&mut self, now: Instant, s: &Snapshot, note: &str) {
        let dt = now.duration_since(self.last_wall);
        if dt < self.every {
            return;
        }
        self.achieved_rtf = (s.time - self.last_sim) / dt.as_secs_f64();
        self.last_wall = now;
        self.last_sim = s.time;
        let line = Self::format(s, self.achieved_rtf, note);
        let mut err = std::io::stderr().lock();
        if self.tty {
            let _ = write!(err, "\r\x1b[2K{line}");
            self.wrote_in_place = true;
        } else {
            let _ = writeln!(err, "{line}");
        }
        let _ = err.flush();
    }

    /// Ends an in-place line so the next output starts on a fresh line.
    pub fn finish(&mut self) {
        if self.wrote_in_place {
            let _ = writeln!(std::io::stderr());
            self.wrote_in_place = false;
        }
    }

    /// Prints a log line without mangling the in-place status line.
    pub fn print(&mut self, line: &str) {
        // Never `eprintln!`: it panics when stderr is a closed pipe, and the
        // node (and its recording) must outlive its terminal.
        let mut err = std::io::stderr().lock();
        if self.wrote_in_place {
            let _ = write!(err, "\r\x1b[2K");
        }
        let _ = writeln!(err, "{line}");
    }
}
