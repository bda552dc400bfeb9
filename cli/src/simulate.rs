//! `estimator simulate MODEL`: truth and noisy sensor data as CSV, from the model's own
//! simulator in `estimator-models`.
//!
//! Columns: `t`, the inputs by name, the measurements by name (an empty cell where that sensor
//! has no sample at that time) and `true_<state>` for every state. The same seed gives the same
//! file. An outage removes the absolute sensor's samples (the laser, the ranges) with
//! START ≤ t < START + LEN.

use std::path::PathBuf;

use clap::Args;

use crate::entry::Entry;
use crate::registry::SimOptions;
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

/// Parses `START:LEN` into (start, end).
pub fn parse_outage(s: &str) -> Result<(f64, f64), CliError> {
    let bad = || {
        CliError::Usage(format!(
            "--outage {s}: expected START:LEN in seconds, e.g. --outage 20:10"
        ))
    };
    let (a, b) = s.split_once(':').ok_or_else(bad)?;
    let start: f64 = a.trim().parse().map_err(|_| bad())?;
    let len: f64 = b.trim().parse().map_err(|_| bad())?;
    if !(start.is_finite() && len.is_finite() && start >= 0.0 && len > 0.0) {
        return Err(bad());
    }
    Ok((start, start + len))
}

/// Simulates a model.
pub fn simulate(models: &[Entry], args: &SimulateArgs) -> Result<(), CliError> {
    let model = crate::entry::find(models, &args.model)?;
    let outages = args
        .outage
        .iter()
        .map(|s| parse_outage(s))
        .collect::<Result<Vec<_>, _>>()?;
    let sim = model.simulate(&SimOptions {
        duration: args.duration,
        seed: args.seed,
        outages,
    })?;
    crate::table::write(&args.output, &sim.columns, &sim.rows)
}
