//! Ctrl-C (SIGINT) and SIGTERM pause a run instead of killing it: the step
//! loop sees the request, writes the checkpoint and the outputs as a
//! `--max-steps` pause does, and the process exits with [`EXIT_CODE`]. A second
//! signal exits at once; outputs are written atomically, so no file is left
//! half-written either way.

use std::sync::atomic::{AtomicBool, Ordering};

/// Exit code of an interrupted run (128 + SIGINT, as shells report it).
pub const EXIT_CODE: u8 = 130;

static REQUESTED: AtomicBool = AtomicBool::new(false);

/// Catch the signals. Fails only if another handler is installed already.
pub fn install() -> Result<(), String> {
    ctrlc::set_handler(|| {
        if REQUESTED.swap(true, Ordering::SeqCst) {
            std::process::exit(i32::from(EXIT_CODE));
        }
        eprintln!(
            "\nrestructure: interrupt received: pausing after this step (again to quit at once)"
        );
    })
    .map_err(|e| format!("cannot catch Ctrl-C: {e}"))
}

/// Whether a pause was requested.
#[inline]
pub fn requested() -> bool {
    REQUESTED.load(Ordering::Relaxed)
}
