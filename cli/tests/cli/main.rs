//! The command-line program, end to end: one test binary, a module per command or concern
//! (`cargo test -p estimator-cli --test cli gnss::` runs one module).

mod bad_input;
mod book;
mod common;
mod demo;
mod explain;
mod gnss;
mod gnss_ins;
mod gnss_pv_tuning;
mod list;
mod my_model;
mod rotation;
mod run;
mod simulate;
mod tuning;
