//! RINEX reading: the RTKLIB 0759 files against their README and the files' own text, a
//! hand-written RINEX 3 rendering of the same epochs, RINEX 2 features on small inline files,
//! errors with line and column, and truncations and corruptions that must not panic.

mod compressed;
mod errors;
mod files;
mod rinex2;
mod rinex3;
mod support;
mod truncation;
