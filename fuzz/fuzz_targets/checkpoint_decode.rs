//! The checkpoint decoder and the resume checks; see `soot_fuzz::checkpoint`.
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| soot_fuzz::checkpoint::check(data));
