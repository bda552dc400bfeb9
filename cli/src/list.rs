//! `estimator list`. (Owned by the models/run work.)

use clap::Args;

use crate::CliError;

/// Arguments of `estimator list`.
#[derive(Debug, Clone, Args)]
pub struct ListArgs {
    /// Print JSON instead of a table.
    #[arg(long)]
    pub json: bool,
}

/// Lists the ready-made models.
pub fn list(_args: &ListArgs) -> Result<(), CliError> {
    Err(CliError::Run("list: not implemented yet".into()))
}
