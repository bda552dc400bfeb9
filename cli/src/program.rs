//! `estimator`: the command-line program of the estimator workspace (its `main` is
//! [`estimator`]; `src/main.rs` calls it).
//!
//! - `estimator` / `estimator demo`: the course's tunnel scenario (dead reckoning, GNSS alone,
//!   GNSS/INS fusion), a table of errors and an SVG plot.
//! - `estimator list`: the ready-made models.
//! - `estimator explain MODEL`: states, inputs, equations and symbolic Jacobians.
//! - `estimator simulate MODEL`: truth and noisy sensor data as CSV.
//! - `estimator run MODEL -i data.csv`: the model's filter over a CSV log.
//! - `estimator gnss OBS NAV`: single-point positioning and the EKF over RINEX files.
//! - `estimator gnss-ins --imu IMU.csv --gnss GNSS.pos`: loosely coupled GNSS/INS on a log.
//! - `estimator simulate-log walk -o DIR`: a simulated log in the formats of real ones.
//! - `estimator ahrs TRIAL.csv`: the AHRS over a gyro/accelerometer/magnetometer log.
//!
//! Exit codes: 0 success, 1 failure at run time (including bad input data), 2 bad usage.

use std::process::ExitCode;

use clap::{Parser, Subcommand};

use crate::entry::Entry;
use crate::{ahrs, demo, explain, gnss, gnss_ins, list, run, simulate, simulate_log};

/// State estimation with symbolic Jacobians: ready-made navigation models, simulation, and
/// filters over sensor logs.
#[derive(Debug, Parser)]
#[command(name = "estimator", version, about, long_about = None)]
pub struct Cli {
    /// What to do (default: `demo`).
    #[command(subcommand)]
    pub command: Option<Command>,
}

/// The subcommands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// The course's tunnel scenario: a simulated car with an IMU and GNSS loses GNSS for 30 s;
    /// dead reckoning, GNSS alone and GNSS/INS fusion compared in a table and an SVG plot.
    Demo(demo::DemoArgs),
    /// The ready-made models, with their states, inputs and measurements.
    List(list::ListArgs),
    /// A model's states, inputs, equations and symbolic Jacobians (F, G, each H).
    Explain(explain::ExplainArgs),
    /// Truth and noisy sensor data of a model as CSV.
    Simulate(simulate::SimulateArgs),
    /// Runs a model's filter over a CSV log.
    Run(run::RunArgs),
    /// Single-point positioning and the EKF over RINEX observation and navigation files.
    Gnss(gnss::GnssArgs),
    /// Loosely coupled GNSS/INS over an IMU log and a GNSS solution, configured by a TOML file,
    /// scored over simulated outages and against a reference, with warnings about the setup.
    #[command(name = "gnss-ins")]
    GnssIns(gnss_ins::GnssInsArgs),
    /// A simulated log in the formats of real ones (IMU CSV, RTKLIB .pos), e.g. a walk.
    #[command(name = "simulate-log")]
    SimulateLog(simulate_log::SimulateLogArgs),
    /// The AHRS over a gyro/accelerometer/magnetometer CSV log (BROAD columns), with the BROAD
    /// error when the log has truth.
    Ahrs(ahrs::AhrsArgs),
}

// ANCHOR: cli_main
/// The `estimator` program: parses the command line, runs one command, returns the exit code.
pub fn estimator() -> ExitCode {
    let cli = Cli::parse();
    let models = all_models();
    let result = match cli.command {
        None => demo::demo(&demo::DemoArgs::default()),
        Some(Command::Demo(a)) => demo::demo(&a),
        Some(Command::List(a)) => list::list(&models, &a),
        Some(Command::Explain(a)) => explain::explain(&models, &a),
        Some(Command::Simulate(a)) => simulate::simulate(&models, &a),
        Some(Command::Run(a)) => run::run(&models, &a),
        Some(Command::Gnss(a)) => gnss::gnss(&a),
        Some(Command::GnssIns(a)) => gnss_ins::gnss_ins(&a),
        Some(Command::SimulateLog(a)) => simulate_log::simulate_log(&a),
        Some(Command::Ahrs(a)) => ahrs::ahrs(&a),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(e.exit_code())
        }
    }
}
// ANCHOR_END: cli_main

/// Every model of the `estimator` program, in the order `list` shows them: the ones built from
/// their `#[model]` ([`crate::builtin`]), then the error-state filters registered by hand. The
/// list lives here, above the registries, so that they import the registry and never each
/// other's list.
pub(crate) fn all_models() -> Vec<Entry> {
    let mut models = crate::builtin::all();
    models.extend([
        Entry::custom(crate::registry_ins::Strapdown),
        Entry::custom(crate::registry_lever::LeverArm),
        Entry::custom(crate::registry_tight::Tight),
        Entry::custom(crate::registry_ahrs::Ahrs),
    ]);
    models
}
