//! `estimator gnss OBS NAV`: SPP and the EKF over RINEX files. (Owned by the demo/gnss/plot work.)

use std::path::PathBuf;

use clap::Args;

use crate::CliError;

/// Arguments of `estimator gnss`.
#[derive(Debug, Clone, Args)]
pub struct GnssArgs {
    /// RINEX observation file.
    pub obs: PathBuf,
    /// RINEX navigation file.
    pub nav: PathBuf,
    /// Reference position as ECEF X,Y,Z (m): prints ENU error statistics against it.
    #[arg(long, value_name = "X,Y,Z")]
    pub reference: Option<String>,
    /// Output CSV of the epochs' solutions.
    #[arg(short, long)]
    pub output: Option<PathBuf>,
}

/// Runs the GNSS solutions.
pub fn gnss(_args: &GnssArgs) -> Result<(), CliError> {
    Err(CliError::Run("gnss: not implemented yet".into()))
}
