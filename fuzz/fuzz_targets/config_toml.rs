//! The three scenes' configuration readers; see `soot_fuzz::config`.
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| soot_fuzz::config::check(data));
