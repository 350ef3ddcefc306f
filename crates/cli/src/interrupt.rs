//! Ctrl-C (SIGINT) and SIGTERM pause a run instead of killing it: the
//! handler requests a pause of the runs ([`scenes::PauseFlag`]), each of
//! which writes its checkpoint and outputs as a `--max-steps` pause does,
//! and the process exits with [`EXIT_CODE`]. A second signal more than
//! [`DEBOUNCE_MS`] after the first exits at once; outputs are written
//! atomically, so no file is left half-written either way.

use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::OnceLock;
use std::time::Instant;

/// Exit code of an interrupted run (128 + SIGINT, as shells report it).
pub const EXIT_CODE: u8 = 130;

/// Signals this soon after the first are the same request delivered twice
/// (`timeout` and job control signal both the process and its group), ms.
pub const DEBOUNCE_MS: u64 = 1000;

static START: OnceLock<Instant> = OnceLock::new();
/// Milliseconds after [`install`] of the first signal, plus one (0: none yet).
static FIRST_MS: AtomicU64 = AtomicU64::new(0);

/// Catch the signals, requesting a pause of `flag` at the first, for the
/// scene named `scene` (in the message). Fails only if another handler is
/// installed already.
pub fn install(flag: scenes::PauseFlag, scene: &'static str) -> Result<(), String> {
    START.get_or_init(Instant::now);
    ctrlc::set_handler(move || {
        let now = START.get_or_init(Instant::now).elapsed().as_millis() as u64 + 1;
        match FIRST_MS.compare_exchange(0, now, Ordering::SeqCst, Ordering::SeqCst) {
            Ok(_) => {
                flag.request();
                eprintln!(
                    "\n{scene}: interrupt received: pausing after this step (again to quit at once)"
                );
            }
            Err(first) if now > first + DEBOUNCE_MS => std::process::exit(i32::from(EXIT_CODE)),
            Err(_) => {}
        }
    })
    .map_err(|e| format!("cannot catch Ctrl-C: {e}"))
}
