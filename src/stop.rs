//! Stopping a run cleanly: SIGTERM (what Slurm and Kubernetes send before
//! they kill a job) and SIGINT (Ctrl-C) set a flag that the runs read at
//! their chunk boundaries (a training step's batch of samples, a chunk of
//! sessions, an episode, a block of queries). A run that sees it stops
//! there with [`Stopped`]: its recording is closed as a complete file, its
//! staged outputs are kept as for any unfinished run, a crowd keeps the
//! sessions it finished for `--resume`, and the command exits with 128
//! plus the signal's number (143 for SIGTERM, 130 for SIGINT), as a shell
//! reports a process the signal ended. A second signal ends the process at
//! once.

use std::sync::Arc;
use std::sync::LazyLock;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

/// The signal that asked the run to stop (0: none).
static SIGNAL: LazyLock<Arc<AtomicUsize>> = LazyLock::new(|| Arc::new(AtomicUsize::new(0)));
/// Whether a stop was asked for (what a second signal checks).
static ASKED: LazyLock<Arc<AtomicBool>> = LazyLock::new(|| Arc::new(AtomicBool::new(false)));

/// The signals that stop a run.
pub const SIGNALS: [i32; 2] = [libc::SIGTERM, libc::SIGINT];

/// A run stopped at a chunk boundary because a signal asked it to.
#[derive(Clone, Copy, Debug, PartialEq, Eq, thiserror::Error)]
#[error("stopped by {} at a chunk boundary", signal_name(*signal))]
pub struct Stopped {
    /// The signal's number.
    pub signal: i32,
}

impl Stopped {
    /// The exit code that says so: 128 plus the signal's number.
    pub fn exit_code(&self) -> u8 {
        u8::try_from(128 + self.signal).unwrap_or(u8::MAX)
    }
}

/// `SIGTERM`, `SIGINT`, or the number.
pub fn signal_name(signal: i32) -> String {
    match signal {
        libc::SIGTERM => "SIGTERM".to_owned(),
        libc::SIGINT => "SIGINT".to_owned(),
        n => format!("signal {n}"),
    }
}

/// Makes SIGTERM and SIGINT ask the run to stop at its next chunk boundary;
/// a second one of either ends the process at once (the signal's default
/// action). For the command line: a library user (Python) keeps its own
/// handlers and calls [`request`].
pub fn install_handlers() -> std::io::Result<()> {
    for signal in SIGNALS {
        // Registered first, so that it sees the flag as the earlier signal
        // left it.
        signal_hook::flag::register_conditional_default(signal, ASKED.clone())?;
        signal_hook::flag::register_usize(signal, SIGNAL.clone(), signal as usize)?;
        signal_hook::flag::register(signal, ASKED.clone())?;
    }
    Ok(())
}

/// Asks the run to stop at its next chunk boundary, as `signal` would.
pub fn request(signal: i32) {
    SIGNAL.store(signal as usize, Ordering::SeqCst);
    ASKED.store(true, Ordering::SeqCst);
}

/// Forgets a stop asked for before: a library user (Python) that stopped
/// one run starts the next as if none had been.
pub fn clear() {
    SIGNAL.store(0, Ordering::SeqCst);
    ASKED.store(false, Ordering::SeqCst);
}

/// Whether a stop was asked for, and by which signal.
pub fn requested() -> Option<Stopped> {
    match SIGNAL.load(Ordering::SeqCst) {
        0 => None,
        n => Some(Stopped {
            signal: i32::try_from(n).unwrap_or(i32::MAX),
        }),
    }
}

/// A chunk boundary: an error if a stop was asked for.
pub fn check() -> Result<(), Stopped> {
    requested().map_or(Ok(()), Err)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_stop_exits_with_128_plus_its_signal_and_names_it() {
        let term = Stopped {
            signal: libc::SIGTERM,
        };
        let int = Stopped {
            signal: libc::SIGINT,
        };
        assert_eq!((term.exit_code(), int.exit_code()), (143, 130));
        assert_eq!(term.to_string(), "stopped by SIGTERM at a chunk boundary");
        assert_eq!(
            signal_name(libc::SIGHUP),
            format!("signal {}", libc::SIGHUP)
        );
    }
}
