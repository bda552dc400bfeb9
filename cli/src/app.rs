//! The program for a binary crate's own models: [`main`] parses `list`, `explain`, `simulate`
//! and `run` and runs them over the crate's [`Entry`]s.

use std::process::ExitCode;

use clap::{Parser, Subcommand};

use crate::entry::Entry;

/// The commands for a binary crate's own models.
#[derive(Debug, Parser)]
#[command(version, about = "State estimation over this program's own models.", long_about = None)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// The models, with their states, inputs and measurements.
    List(crate::list::ListArgs),
    /// A model's states, inputs, equations and symbolic Jacobians (F, G, each H).
    Explain(crate::explain::ExplainArgs),
    /// Truth and noisy sensor data of a model as CSV (a model with a simulator).
    Simulate(crate::simulate::SimulateArgs),
    /// Runs a model's filter over a CSV log.
    Run(crate::run::RunArgs),
}

/// The command-line program over `models`: `list`, `explain`, `simulate`, `run` (with
/// `--plot`), parsed from the process's arguments; the exit code is 0 on success, 1 on a
/// failure at run time (including bad input data), 2 on bad usage.
///
/// ```ignore
/// fn main() -> std::process::ExitCode {
///     estimator_cli::main(&[estimator_cli::entry!(my_model)])
/// }
/// ```
pub fn main(models: &[Entry]) -> ExitCode {
    run_with(models, std::env::args_os())
}

/// [`main`] with the arguments given (the first is the program's name).
pub fn run_with<I, T>(models: &[Entry], args: I) -> ExitCode
where
    I: IntoIterator<Item = T>,
    T: Into<std::ffi::OsString> + Clone,
{
    let cli = match Cli::try_parse_from(args) {
        Ok(c) => c,
        Err(e) => {
            let _ = e.print();
            return ExitCode::from(if e.use_stderr() { 2 } else { 0 });
        }
    };
    let result = match cli.command {
        Command::List(a) => crate::list::list(models, &a),
        Command::Explain(a) => crate::explain::explain(models, &a),
        Command::Simulate(a) => crate::simulate::simulate(models, &a),
        Command::Run(a) => crate::run::run(models, &a),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(e.exit_code())
        }
    }
}
