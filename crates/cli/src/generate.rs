//! `soot generate` (in progress).

use crate::output::CliError;

/// Flags of `soot generate`.
#[derive(clap::Args)]
pub struct Args {}

/// Run `soot generate`.
pub fn run(_args: Args) -> Result<(), CliError> {
    Err(CliError::usage("`generate` is not implemented yet"))
}
