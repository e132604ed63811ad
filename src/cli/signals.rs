//! One handler for the signals that stop a command: SIGINT (Ctrl-C), SIGTERM and SIGUSR1.
//!
//! `main_entry` installs it before the command starts, so no signal finds the default action.
//! Commands that can stop cleanly (`simulate`, `campaign run`) get the [`cooperative`] handler:
//! the first signal sets a flag that the engine polls at every synchronisation point; the run
//! pauses there, writes a checkpoint (when it has somewhere to write one) and stops, having
//! written nothing half-done. After SIGINT or SIGTERM the command exits with
//! [`EXIT_INTERRUPTED`] (130, the shell's code for Ctrl-C); after SIGUSR1 alone (what
//! `campaign slurm` asks Slurm to send before the time limit) it exits with 0 and says
//! "checkpointed", so that the job can be requeued and resumed. A signal that arrives after the
//! last synchronisation point lets the command finish its (complete) output and still exit with
//! 130. A second SIGINT or SIGTERM exits at once with the same code. Every other command is
//! short and writes its files atomically; for those [`immediate`] makes the first signal exit
//! with 130 too, so the exit code is the same everywhere.

use std::sync::Arc;
use std::sync::OnceLock;
use std::sync::atomic::{AtomicBool, Ordering};

/// Exit code of a command stopped by SIGINT or SIGTERM (128 + 2, as the shell reports Ctrl-C).
pub const EXIT_INTERRUPTED: i32 = 130;

/// The signals that stop a command.
#[cfg(unix)]
const STOP_SIGNALS: [i32; 2] = [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM];

/// The flags of the cooperative handler (unset until [`cooperative`] installs it): any stop
/// signal, and SIGINT or SIGTERM.
static FLAG: OnceLock<(Arc<AtomicBool>, Arc<AtomicBool>)> = OnceLock::new();

/// Installs the cooperative handler (once): the first SIGINT, SIGTERM or SIGUSR1 sets the flag
/// of [`flag`]; a SIGINT or SIGTERM after any of them exits with [`EXIT_INTERRUPTED`] at once.
pub fn cooperative() {
    FLAG.get_or_init(|| {
        let flag = Arc::new(AtomicBool::new(false));
        let terminate = Arc::new(AtomicBool::new(false));
        #[cfg(unix)]
        {
            for sig in STOP_SIGNALS {
                // Registered first, so it sees the flag as it was before this signal: it exits
                // only when an earlier signal had already set it.
                let _ = signal_hook::flag::register_conditional_shutdown(
                    sig,
                    EXIT_INTERRUPTED,
                    flag.clone(),
                );
                let _ = signal_hook::flag::register(sig, flag.clone());
                let _ = signal_hook::flag::register(sig, terminate.clone());
            }
            let _ = signal_hook::flag::register(signal_hook::consts::SIGUSR1, flag.clone());
        }
        (flag, terminate)
    });
}

/// Whether the stop came from SIGUSR1 alone ("checkpoint and stop", exit code 0), not from
/// SIGINT or SIGTERM.
pub fn checkpoint_requested() -> bool {
    FLAG.get()
        .is_some_and(|(f, t)| f.load(Ordering::Relaxed) && !t.load(Ordering::Relaxed))
}

/// The flag of the cooperative handler, for a run's progress hook (installs the handler if
/// `main_entry` has not).
pub fn flag() -> Arc<AtomicBool> {
    cooperative();
    FLAG.get().expect("installed above").0.clone()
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
