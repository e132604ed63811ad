//! One handler for the signals that stop a command: SIGINT (Ctrl-C) and SIGTERM.
//!
//! `main_entry` installs it before the command starts, so no signal finds the default action.
//! Commands that can stop cleanly (`simulate`, `campaign run`) get the [`cooperative`] handler:
//! the first signal sets a flag that the run's progress hook polls, the run stops at its next
//! synchronisation point, writes nothing half-done, and the command exits with
//! [`EXIT_INTERRUPTED`] (130, the shell's code for Ctrl-C); a signal that arrives after the last
//! synchronisation point lets the command finish its (complete) output and still exit with 130.
//! A second signal exits at once with the same code. Every other command is short and writes
//! its files atomically; for those [`immediate`] makes the first signal exit with 130 too, so
//! the exit code is the same everywhere.

use std::sync::Arc;
use std::sync::OnceLock;
use std::sync::atomic::{AtomicBool, Ordering};

/// Exit code of a command stopped by SIGINT or SIGTERM (128 + 2, as the shell reports Ctrl-C).
pub const EXIT_INTERRUPTED: i32 = 130;

/// The signals that stop a command.
#[cfg(unix)]
const STOP_SIGNALS: [i32; 2] = [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM];

/// The flag of the cooperative handler (unset until [`cooperative`] installs it).
static FLAG: OnceLock<Arc<AtomicBool>> = OnceLock::new();

/// Installs the cooperative handler (once): the first SIGINT or SIGTERM sets the flag of
/// [`flag`]; the second one exits with [`EXIT_INTERRUPTED`] at once.
pub fn cooperative() {
    FLAG.get_or_init(|| {
        let flag = Arc::new(AtomicBool::new(false));
        #[cfg(unix)]
        for sig in STOP_SIGNALS {
            // Registered first, so it sees the flag as it was before this signal: it exits only
            // when an earlier signal had already set it.
            let _ = signal_hook::flag::register_conditional_shutdown(
                sig,
                EXIT_INTERRUPTED,
                flag.clone(),
            );
            let _ = signal_hook::flag::register(sig, flag.clone());
        }
        flag
    });
}

/// The flag of the cooperative handler, for a run's progress hook (installs the handler if
/// `main_entry` has not).
pub fn flag() -> Arc<AtomicBool> {
    cooperative();
    FLAG.get().expect("installed above").clone()
}

/// Makes the first SIGINT or SIGTERM exit with [`EXIT_INTERRUPTED`].
pub fn immediate() {
    #[cfg(unix)]
    {
        let always = Arc::new(AtomicBool::new(true));
        for sig in STOP_SIGNALS {
            let _ = signal_hook::flag::register_conditional_shutdown(
                sig,
                EXIT_INTERRUPTED,
                always.clone(),
            );
        }
    }
}

/// Whether a stop signal has arrived (the flag of [`cooperative`] is set).
pub fn stopped(flag: &AtomicBool) -> bool {
    flag.load(Ordering::Relaxed)
}
