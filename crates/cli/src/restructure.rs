//! `soot restructure` (in progress).

use crate::output::CliError;

/// Flags of `soot restructure`.
#[derive(clap::Args)]
pub struct Args {}

/// Run `soot restructure`.
pub fn run(_args: Args) -> Result<(), CliError> {
    Err(CliError::usage("`restructure` is not implemented yet"))
}
