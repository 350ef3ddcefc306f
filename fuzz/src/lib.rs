//! The checks behind the fuzz targets, one module per input the program reads.
//! They live here, not in the targets, so that the stable regression tests
//! (`crates/analysis/tests/fuzz_regressions.rs` for the aggregate reader,
//! `crates/scenes/tests/fuzz_regressions.rs` for the configuration and the
//! checkpoints) run every committed input through exactly what the fuzzer ran.

pub mod aggregate;
pub mod checkpoint;
pub mod config;

/// The body of an aggregate target: `aggregate_target!(Csv)` fuzzes
/// [`aggregate::check`] with `Parser::Csv`, and keeps in the corpus only the
/// inputs that reach that parser.
#[macro_export]
macro_rules! aggregate_target {
    ($parser:ident) => {
        ::libfuzzer_sys::fuzz_target!(|data: &[u8]| -> ::libfuzzer_sys::Corpus {
            use $crate::aggregate::{check, Parser};
            if check(Parser::$parser, data) {
                ::libfuzzer_sys::Corpus::Keep
            } else {
                ::libfuzzer_sys::Corpus::Reject
            }
        });
    };
}
