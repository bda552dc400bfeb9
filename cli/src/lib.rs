//! The `estimator` command-line program as a library: the program itself
//! ([`program::estimator`], which `src/main.rs` runs), and [`main`], which gives a binary crate
//! of its own the commands `list`, `explain`, `simulate`, `run` (with plots) for its own
//! `#[model]` modules, one [`entry!`] each:
//!
//! ```ignore
//! fn main() -> std::process::ExitCode {
//!     estimator_cli::main(&[estimator_cli::entry!(my_model)])
//! }
//! ```
//!
//! Its error type and its SVG plots are public too: the book's figures (crate
//! `estimator-book`) draw with them.

mod ahrs;
mod app;
mod builtin;
mod demo;
mod entry;
pub mod error;
mod explain;
mod gnss;
mod gnss_ins;
mod list;
pub mod plot;
pub mod program;
mod progress;
mod registry;
mod registry_ahrs;
mod registry_ins;
mod registry_lever;
mod registry_tight;
mod run;
mod simulate;
mod simulate_log;
mod table;
mod tuning;

use std::path::PathBuf;

pub use app::{main, run_with};
pub use entry::{EkfModel, Entry, ExactQ, Param, SensorSpec, Simulator};
pub use error::CliError;
pub use registry::{
    Estimate, Evaluation, Info, Log, Model, Params, Progress, RunResult, SensorInfo, Sim,
    SimOptions, Var,
};
pub use tuning::{Item, Key, Overrides, Section, Tuning, Value};

/// An output path argument: `-` is standard output.
pub fn is_stdout(p: &std::path::Path) -> bool {
    p == std::path::Path::new("-")
}

/// Writes `text` to standard output; a closed pipe (`| head`) is an error, not a panic.
pub fn print_out(text: &str) -> Result<(), CliError> {
    write_out(std::path::Path::new("-"), text.as_bytes())
}

/// Writes `bytes` to the output path `p`: standard output for `-` (a closed pipe is an error,
/// not a panic), otherwise the file.
pub(crate) fn write_out(p: &std::path::Path, bytes: &[u8]) -> Result<(), CliError> {
    if !is_stdout(p) {
        return std::fs::write(p, bytes).map_err(|e| CliError::io(p, e));
    }
    use std::io::Write;
    let mut out = std::io::stdout().lock();
    out.write_all(bytes)
        .and_then(|()| out.flush())
        .map_err(|e| CliError::io(std::path::Path::new("<stdout>"), e))
}

/// `v` as pretty-printed JSON text, with a final newline.
pub(crate) fn json_text(v: &impl serde::Serialize) -> Result<String, CliError> {
    let mut s = serde_json::to_string_pretty(v).map_err(|e| CliError::Run(format!("JSON: {e}")))?;
    s.push('\n');
    Ok(s)
}

/// Resolves a path argument that may be absent.
pub fn path_or(p: &Option<PathBuf>, default: &str) -> PathBuf {
    p.clone().unwrap_or_else(|| PathBuf::from(default))
}
