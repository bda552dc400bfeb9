//! `estimator explain MODEL`. (Owned by the models/run work.)

use std::path::PathBuf;

use clap::Args;

use crate::CliError;

/// Arguments of `estimator explain`.
#[derive(Debug, Clone, Args)]
pub struct ExplainArgs {
    /// The model (see `estimator list`).
    pub model: String,
    /// Print the Jacobians in LaTeX.
    #[arg(long, conflicts_with = "json")]
    pub latex: bool,
    /// Print JSON.
    #[arg(long)]
    pub json: bool,
    /// Evaluate the functions and Jacobians at the state, input and parameters in this JSON
    /// file and print JSON.
    #[arg(long, value_name = "POINT.json")]
    pub at: Option<PathBuf>,
}

/// Explains a model.
pub fn explain(_args: &ExplainArgs) -> Result<(), CliError> {
    Err(CliError::Run("explain: not implemented yet".into()))
}
