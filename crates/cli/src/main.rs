//! `soot`: the command-line front end. Parses flags, resolves them into
//! validated library configurations, runs, and reports. Only this crate prints.

mod analyze;
mod font;
mod generate;
mod interrupt;
mod output;
mod restructure;

use clap::{CommandFactory, FromArgMatches, Parser, Subcommand};
use std::process::ExitCode;

/// Discrete-element simulator of soot-aggregate mechanics.
#[derive(Parser)]
#[command(name = "soot", version, about, propagate_version = true)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Generate fractal aggregates by tunable aggregation (Df, kf).
    Generate(generate::Args),
    /// Deposit an aggregate on a substrate (not implemented yet).
    Deposit,
    /// Indent a deposited aggregate with an AFM tip (not implemented yet).
    Indent,
    /// Restructure an aggregate by capillary forces (paper section 3.2).
    Restructure(Box<restructure::Args>),
    /// Coordination number, convexity and fractal parameters of aggregates.
    Analyze(analyze::Args),
}

/// Say when `SOOT_SIMD` names no tier, or one this CPU cannot run: the
/// run then uses another, which the user should know.
fn simd_note() {
    use dem_core::simd::{requested, tier, Tier};
    let names = Tier::ALL.map(Tier::name).join(", ");
    match requested() {
        Some(Err(v)) => eprintln!(
            "note: SOOT_SIMD={v:?} names no vector tier ({names}); using {}",
            tier().name()
        ),
        Some(Ok(t)) if !t.supported() => eprintln!(
            "note: SOOT_SIMD={} is more than this CPU runs; using {}",
            t.name(),
            tier().name()
        ),
        _ => {}
    }
}

fn main() -> ExitCode {
    use std::any::TypeId;
    // Negative numbers are values, not flags: `--dt -1` then reaches the
    // parameter checks and gets their message ("must be > 0"). A numeric
    // option takes any value starting with a hyphen, since clap's own test
    // for a negative number refuses a signed exponent (`--radius -1e-8`);
    // a flag given in its place then fails as a number, naming the option.
    let numeric = [
        TypeId::of::<f64>(),
        TypeId::of::<u64>(),
        TypeId::of::<u32>(),
        TypeId::of::<usize>(),
    ];
    let command = Cli::command().mut_subcommands(|sub| {
        sub.mut_args(|a| {
            let values = a.get_action().takes_values();
            let is_numeric = numeric.iter().any(|t| a.get_value_parser().type_id() == *t);
            let hyphen = a.is_allow_hyphen_values_set() || (values && is_numeric);
            a.allow_negative_numbers(values).allow_hyphen_values(hyphen)
        })
    });
    let parsed = command
        .try_get_matches()
        .and_then(|m| Cli::from_arg_matches(&m));
    let cli = match parsed {
        Ok(cli) => cli,
        Err(e) => {
            // clap prints help/version on stdout with exit 0, usage errors with exit 2.
            let _ = e.print();
            return ExitCode::from(if e.use_stderr() { 2 } else { 0 });
        }
    };
    let result = match cli.command {
        Command::Generate(a) => generate::run(a),
        Command::Deposit | Command::Indent => Err(output::CliError::usage(
            "this scene is not implemented yet; available: generate, restructure, analyze",
        )),
        Command::Restructure(a) => {
            simd_note();
            interrupt::install()
                .map_err(output::CliError::runtime)
                .and_then(|()| restructure::run(*a))
        }
        Command::Analyze(a) => analyze::run(a),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(e.exit_code())
        }
    }
}
