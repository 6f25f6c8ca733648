//! SIGINT, SIGTERM and SIGHUP (through the `ctrlc` crate): the first asks the running job to
//! stop at its next frame and write what it has — the MCAP log finished, the telemetry, the
//! plots and the report — after which the process exits with status 130; a second signal
//! exits at once (130), as shells expect of a second Ctrl-C.

use std::sync::atomic::{AtomicBool, Ordering};

static REQUESTED: AtomicBool = AtomicBool::new(false);

/// Exit status of a run stopped by a signal (128 + SIGINT, the shells' convention).
pub const EXIT_STATUS: i32 = 130;

/// Installs the handler. A failure (a handler already set by an embedding program) leaves
/// the default behaviour, which is reported by the caller as a warning.
pub fn install() -> Result<(), ctrlc::Error> {
    ctrlc::set_handler(|| {
        if REQUESTED.swap(true, Ordering::SeqCst) {
            std::process::exit(EXIT_STATUS);
        }
    })
}

/// Whether a stop was asked for.
pub fn requested() -> bool {
    REQUESTED.load(Ordering::SeqCst)
}

/// The reason a job stopped by a signal gives.
pub const REASON: &str = "interrupted by a signal (SIGINT, SIGTERM or SIGHUP)";
