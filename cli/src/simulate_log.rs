//! `estimator simulate-log walk -o DIR`: a simulated log in the formats of real ones, for
//! trying `estimator gnss-ins` where no real log of the kind is at hand: `DIR/imu.csv` (the IMU
//! in its own clock), `DIR/gnss.pos` (the GNSS solution, RTKLIB format) and `DIR/truth.pos`
//! (the antenna's true track at 10 Hz, for `--reference`). `examples/walk.toml` holds the
//! settings that match the simulated walk (what its user would know: the mounting, the lever
//! arm); the time offset is left to the data.

use std::path::PathBuf;

use clap::{Args, ValueEnum};
use estimator_models::gnss_ins::sim::{imu_csv, pos_text, walk, WalkConfig};

use crate::CliError;

/// The scenarios.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum Scenario {
    /// A walk with a handheld phone: 1–1.5 m/s with stops and turns, 152 Hz IMU, 5 Hz GNSS.
    Walk,
}

/// Arguments of `estimator simulate-log`.
#[derive(Debug, Clone, Args)]
pub struct SimulateLogArgs {
    /// The scenario.
    pub scenario: Scenario,
    /// Length (s).
    #[arg(long, default_value_t = 300.0)]
    pub duration: f64,
    /// Seed: the same seed gives the same files.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// The folder to write into (made if missing).
    #[arg(short, long)]
    pub output: PathBuf,
}

/// Writes the scenario's files.
pub fn simulate_log(args: &SimulateLogArgs) -> Result<(), CliError> {
    if !(args.duration.is_finite() && (30.0..=86_400.0).contains(&args.duration)) {
        return Err(CliError::Usage(format!(
            "--duration {}: expected 30 to 86400 s",
            args.duration
        )));
    }
    let Scenario::Walk = args.scenario;
    let cfg = WalkConfig {
        duration: args.duration,
        ..WalkConfig::default()
    };
    let log = walk(&cfg, args.seed);
    let dir = &args.output;
    std::fs::create_dir_all(dir).map_err(|e| CliError::io(dir, e))?;
    let write = |name: &str, text: String| {
        let p = dir.join(name);
        std::fs::write(&p, text).map_err(|e| CliError::io(&p, e))
    };
    write("imu.csv", imu_csv(&log.imu))?;
    write(
        "gnss.pos",
        pos_text(&log.gnss, &format!("simulated walk, seed {}", args.seed)),
    )?;
    write(
        "truth.pos",
        pos_text(
            &log.truth,
            &format!(
                "simulated walk, seed {}: the antenna's true track",
                args.seed
            ),
        ),
    )?;
    crate::print_out(&format!(
        "wrote {}/imu.csv ({} samples at {} Hz), gnss.pos ({} epochs at {} Hz), truth.pos ({} epochs)\n",
        dir.display(),
        log.imu.len(),
        cfg.imu_rate,
        log.gnss.len(),
        cfg.gnss_rate,
        log.truth.len()
    ))
}
