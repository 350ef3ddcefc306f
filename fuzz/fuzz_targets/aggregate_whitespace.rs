//! The aggregate reader's whitespace-columns parser; see `soot_fuzz::aggregate`.
#![no_main]

soot_fuzz::aggregate_target!(Whitespace);
