//! Helpers shared by the modules of the command-line program's tests.

use std::path::Path;
use std::process::{Command, Output};

/// The program run with `args`.
pub fn estimator(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_estimator"))
        .args(args)
        .output()
        .expect("the binary runs")
}

/// The program as an `assert_cmd` command.
pub fn command() -> assert_cmd::Command {
    assert_cmd::Command::cargo_bin("estimator").expect("the binary is built")
}

/// The standard output of the program run with `args`, which must succeed.
pub fn ok(args: &[&str]) -> String {
    let out = estimator(args);
    assert!(
        out.status.success(),
        "{args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout).unwrap()
}

/// A path as an argument.
pub fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// CSV text as (header, rows of optional numbers: an empty cell is `None`).
pub fn parse_csv(text: &str) -> (Vec<String>, Vec<Vec<Option<f64>>>) {
    let mut lines = text.lines();
    let header = lines.next().unwrap().split(',').map(String::from).collect();
    let rows = lines
        .map(|l| {
            l.split(',')
                .map(|c| (!c.is_empty()).then(|| c.parse::<f64>().unwrap()))
                .collect()
        })
        .collect();
    (header, rows)
}

/// A CSV file as (header, rows of optional numbers).
pub fn read_csv(path: &Path) -> (Vec<String>, Vec<Vec<Option<f64>>>) {
    parse_csv(&std::fs::read_to_string(path).unwrap())
}

/// The numbers on the table row of `stdout` that starts with `name`.
///
/// # Panics
///
/// If no line starts with `name`.
pub fn row(stdout: &str, name: &str) -> Vec<f64> {
    let line = stdout
        .lines()
        .find(|l| l.starts_with(name))
        .unwrap_or_else(|| panic!("no row {name:?} in\n{stdout}"));
    line[name.len()..]
        .split_whitespace()
        .filter_map(|t| t.parse().ok())
        .collect()
}
