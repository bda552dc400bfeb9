//! `estimator simulate MODEL`. (Owned by the models/run work.)

use std::path::PathBuf;

use clap::Args;

use crate::CliError;

/// Arguments of `estimator simulate`.
#[derive(Debug, Clone, Args)]
pub struct SimulateArgs {
    /// The model (see `estimator list`).
    pub model: String,
    /// Length of the run (s).
    #[arg(long, default_value_t = 60.0)]
    pub duration: f64,
    /// Seed: the same seed gives the same data.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// A GNSS (or other absolute sensor) outage as START:LEN in seconds; may repeat.
    #[arg(long, value_name = "START:LEN")]
    pub outage: Vec<String>,
    /// Output CSV (`-`: standard output).
    #[arg(short, long, default_value = "-")]
    pub output: PathBuf,
}

/// Simulates a model.
pub fn simulate(_args: &SimulateArgs) -> Result<(), CliError> {
    Err(CliError::Run("simulate: not implemented yet".into()))
}
