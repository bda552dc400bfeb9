//! `estimator demo`: the course's tunnel scenario. (Owned by the demo/gnss/plot work.)

use std::path::PathBuf;

use clap::Args;

use crate::CliError;

/// Arguments of `estimator demo`.
#[derive(Debug, Clone, Args)]
pub struct DemoArgs {
    /// Where to write the SVG plot of the trajectories and of the error with its 3σ bound.
    #[arg(long, default_value = "tunnel.svg")]
    pub plot: PathBuf,
    /// Seed of the simulation.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
}

impl Default for DemoArgs {
    fn default() -> Self {
        DemoArgs {
            plot: PathBuf::from("tunnel.svg"),
            seed: 1,
        }
    }
}

/// Runs the demo.
pub fn demo(_args: &DemoArgs) -> Result<(), CliError> {
    Err(CliError::Run("demo: not implemented yet".into()))
}
