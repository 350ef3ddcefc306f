//! `soot`: the command-line front end. Parses flags, resolves them into
//! validated library configurations, runs, and reports. Only this crate prints.

mod analyze;
mod deposit;
mod generate;
mod indent;
mod interrupt;
mod output;
mod progress;
mod restructure;
mod scene;

use clap::{CommandFactory, FromArgMatches, Parser, Subcommand};
use std::ffi::OsString;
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
    /// Deposit an aggregate on a substrate (paper section 3.1.1).
    Deposit(Box<deposit::Args>),
    /// Indent a deposited aggregate with an AFM tip (paper section 3.1.2).
    Indent(Box<indent::Args>),
    /// Restructure an aggregate by capillary forces (paper section 3.2).
    Restructure(Box<restructure::Args>),
    /// Coordination number, convexity and fractal parameters of aggregates.
    Analyze(analyze::Args),
    /// Recompute an ensemble's statistics (ensemble.csv, .json, the time
    /// series and plot), or a study's (study.csv, .json, figure8.png), from
    /// whatever members are complete; safe while members still run (e.g. the
    /// tasks of a Slurm job array, --member-of).
    Ensemble(EnsembleArgs),
}

/// Flags of `soot ensemble`.
#[derive(clap::Args)]
struct EnsembleArgs {
    /// The ensemble's or study's directory (the --out of its runs).
    dir: std::path::PathBuf,
}

/// `soot ensemble DIR`, for the scene the manifest names.
fn ensemble(a: EnsembleArgs) -> Result<(), output::CliError> {
    let dir = &a.dir;
    if scenes::study::is_study(dir) {
        return restructure::print_study(&scenes::study::collect(dir)?);
    }
    match scenes::ensemble::scene_of(dir).as_deref() {
        Some("restructure") => scene::collect::<scenes::restructure::Restructure>(dir),
        Some("deposit") => scene::collect::<scenes::deposit::Deposit>(dir),
        Some("indent") => scene::collect::<scenes::indent::Indent>(dir),
        Some(other) => Err(output::CliError::usage(format!(
            "{}: an ensemble of an unknown scene {other:?}",
            dir.display()
        ))),
        None => Err(output::CliError::usage(format!(
            "{}: not an ensemble (no readable {})",
            dir.display(),
            scenes::ensemble::MANIFEST
        ))),
    }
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

/// `args` with each value that starts with a hyphen and a digit or a dot
/// (`-1e-8`, `-3-2`) joined to the long option before it that takes a value
/// (`--radius=-1e-8`): clap's own test for a negative number refuses a
/// signed exponent and ranges, and would take them for short flags.
fn join_negative_values(command: &clap::Command, args: Vec<OsString>) -> Vec<OsString> {
    let mut sub: Option<&clap::Command> = None;
    let mut out: Vec<OsString> = Vec::with_capacity(args.len());
    let mut it = args.into_iter().peekable();
    while let Some(arg) = it.next() {
        let text = arg.to_string_lossy().into_owned();
        if sub.is_none() {
            sub = command.find_subcommand(&text);
        }
        let takes_value = text
            .strip_prefix("--")
            .filter(|name| !name.contains('='))
            .and_then(|name| {
                sub?.get_arguments().find(|a| {
                    a.get_long() == Some(name)
                        || a.get_all_aliases().is_some_and(|v| v.contains(&name))
                })
            })
            .is_some_and(|a| a.get_action().takes_values());
        let negative = |v: &OsString| {
            let v = v.to_string_lossy();
            let mut c = v.chars();
            c.next() == Some('-') && c.next().is_some_and(|d| d.is_ascii_digit() || d == '.')
        };
        match it.peek() {
            Some(v) if takes_value && negative(v) => {
                let mut joined = arg;
                joined.push("=");
                joined.push(it.next().unwrap());
                out.push(joined);
            }
            _ => out.push(arg),
        }
    }
    out
}

fn main() -> ExitCode {
    // Negative numbers are values, not flags: `--dt -1` then reaches the
    // parameter checks and gets their message ("must be > 0").
    let command = Cli::command().mut_subcommands(|sub| {
        sub.mut_args(|a| {
            let values = a.get_action().takes_values();
            a.allow_negative_numbers(values)
        })
    });
    let args = join_negative_values(&command, std::env::args_os().collect());
    let parsed = command
        .try_get_matches_from(args)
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
        Command::Deposit(a) => {
            simd_note();
            deposit::run(*a)
        }
        Command::Indent(a) => {
            simd_note();
            indent::run(*a)
        }
        Command::Restructure(a) => {
            simd_note();
            restructure::run(*a)
        }
        Command::Analyze(a) => analyze::run(a),
        Command::Ensemble(a) => ensemble(a),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(e.exit_code())
        }
    }
}
