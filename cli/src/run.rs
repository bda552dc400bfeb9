//! `estimator run MODEL -i data.csv`. (Owned by the models/run work.)

use std::path::PathBuf;

use clap::Args;

use crate::CliError;

/// Arguments of `estimator run`.
#[derive(Debug, Clone, Args)]
pub struct RunArgs {
    /// The model (see `estimator list`).
    pub model: String,
    /// Input CSV log.
    #[arg(short, long)]
    pub input: PathBuf,
    /// Output CSV of the estimates (`-`: standard output).
    #[arg(short, long)]
    pub output: Option<PathBuf>,
    /// SVG plot of the estimates (and the errors against `true_*` columns with their 3σ).
    #[arg(long)]
    pub plot: Option<PathBuf>,
    /// Tuning TOML file (Q, R, initial P, gate).
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Skip malformed rows, counting them in the summary, instead of stopping at the first.
    #[arg(long)]
    pub skip_bad_rows: bool,
}

/// Runs a model's filter over a log.
pub fn run(_args: &RunArgs) -> Result<(), CliError> {
    Err(CliError::Run("run: not implemented yet".into()))
}
