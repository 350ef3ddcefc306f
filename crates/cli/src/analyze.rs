//! `soot analyze` (in progress).

use crate::output::CliError;

/// Flags of `soot analyze`.
#[derive(clap::Args)]
pub struct Args {}

/// Run `soot analyze`.
pub fn run(_args: Args) -> Result<(), CliError> {
    Err(CliError::usage("`analyze` is not implemented yet"))
}
