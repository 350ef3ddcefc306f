//! The aggregate reader's CSV parser; see `soot_fuzz::aggregate`.
#![no_main]

soot_fuzz::aggregate_target!(Csv);
