//! The one stop flag of every long-running command (`simulate`, `replay`,
//! the node): SIGINT, SIGTERM or SIGHUP raises it, the run finishes its
//! outputs and ends; a second signal (of any of them) ends the process at
//! once with [`SECOND_SIGNAL_EXIT`], in case the clean shutdown hangs.
//!
//! SIGHUP is a stop like SIGTERM (issue 12: a node whose terminal closed
//! died with exit 129 and a recording without its footer). SIGPIPE needs
//! nothing here: the Rust runtime ignores it, so a write to a closed pipe
//! is an `EPIPE` error, which the commands treat as the end of that output
//! (`note!` and the status line drop the line; a report on a closed stdout
//! ends the command with status 0 after its recording is finished).

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

/// Exit status of a process ended by a second SIGINT/SIGTERM: 128 + SIGINT,
/// as a shell reports a process killed by Ctrl-C.
pub const SECOND_SIGNAL_EXIT: i32 = 130;

/// Raised by SIGINT, SIGTERM or SIGHUP (see the module docs).
#[derive(Debug, Clone)]
pub struct StopFlag(Arc<AtomicBool>);

impl StopFlag {
    /// Installs the handlers of SIGINT, SIGTERM and SIGHUP.
    pub fn install() -> std::io::Result<StopFlag> {
        use signal_hook::consts::{SIGHUP, SIGINT, SIGTERM};
        let flag = Arc::new(AtomicBool::new(false));
        for sig in [SIGINT, SIGTERM, SIGHUP] {
            // Order matters: the conditional shutdown sees the flag before
            // this signal raises it, so only a second signal exits.
            signal_hook::flag::register_conditional_shutdown(
                sig,
                SECOND_SIGNAL_EXIT,
                Arc::clone(&flag),
            )?;
            signal_hook::flag::register(sig, Arc::clone(&flag))?;
        }
        Ok(StopFlag(flag))
    }

    /// A flag no signal raises (tests, library callers), raised by
    /// [`StopFlag::raise`] only.
    pub fn manual() -> StopFlag {
        StopFlag(Arc::new(AtomicBool::new(false)))
    }

    pub fn raise(&self) {
        self.0.store(true, Ordering::SeqCst);
    }

    pub fn is_raised(&self) -> bool {
        self.0.load(Ordering::SeqCst)
    }
}
