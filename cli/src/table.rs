//! CSV logs: a reader that names the file, line and column of every bad cell, and a writer whose
//! numbers read back to the same `f64` (Rust's shortest round-trip formatting).
//!
//! A log is a header line of column names and rows of numbers; an empty cell is "no sample at
//! this time" (multi-rate sensors). The column `t` (seconds) is required, must be present in every
//! row and may not go backwards. A cell that is not a number, or is NaN or infinite, is an error.

use std::io::{Read, Write};
use std::path::{Path, PathBuf};

use crate::CliError;

/// One data row of a log.
#[derive(Debug, Clone, PartialEq)]
pub struct Row {
    /// Line in the file (from 1; the header is line 1).
    pub line: usize,
    /// The cells, one per column; `None` for an empty cell.
    pub cells: Vec<Option<f64>>,
}

/// A log read from a CSV file.
#[derive(Debug, Clone, PartialEq)]
pub struct Table {
    /// The file it came from (for error messages).
    pub file: PathBuf,
    /// Column names, from the header.
    pub columns: Vec<String>,
    /// The rows that were read.
    pub rows: Vec<Row>,
    /// Rows skipped with `--skip-bad-rows`: (line, reason).
    pub skipped: Vec<(usize, String)>,
}

impl Table {
    /// The index of the column named `name`.
    pub fn column(&self, name: &str) -> Option<usize> {
        self.columns.iter().position(|c| c == name)
    }
}

/// Reads a log from `path` (`-`: standard input). The first column must be `t`. With
/// `skip_bad_rows`, a row with a bad cell, a wrong number of cells, no time or a time before the
/// previous row's is skipped and recorded in [`Table::skipped`]; otherwise it is an error naming
/// the file, line and column.
pub fn read(path: &Path, skip_bad_rows: bool) -> Result<Table, CliError> {
    let mut text = String::new();
    if crate::is_stdout(path) {
        std::io::stdin()
            .read_to_string(&mut text)
            .map_err(|e| CliError::io(path, e))?;
    } else {
        text = std::fs::read_to_string(path).map_err(|e| CliError::io(path, e))?;
    }
    parse(path, &text, skip_bad_rows)
}

/// Parses the text of a log (see [`read`]).
pub fn parse(path: &Path, text: &str, skip_bad_rows: bool) -> Result<Table, CliError> {
    let mut reader = csv::ReaderBuilder::new()
        .has_headers(false)
        .flexible(true)
        .trim(csv::Trim::All)
        .from_reader(text.as_bytes());
    let mut records = reader.records();
    let header = match records.next() {
        None => return Err(CliError::input(path, 0, 0, "empty file: no header line")),
        Some(Err(e)) => return Err(csv_error(path, &e)),
        Some(Ok(h)) => h,
    };
    let columns: Vec<String> = header.iter().map(str::to_string).collect();
    for (i, c) in columns.iter().enumerate() {
        if c.is_empty() {
            return Err(CliError::input(path, 1, i + 1, "empty column name"));
        }
        if columns[..i].contains(c) {
            return Err(CliError::input(
                path,
                1,
                i + 1,
                format!("column `{c}` appears twice"),
            ));
        }
    }
    if columns.first().map(String::as_str) != Some("t") {
        return Err(CliError::input(
            path,
            1,
            1,
            "the first column must be `t` (time, s)",
        ));
    }
    let mut table = Table {
        file: path.to_path_buf(),
        columns,
        rows: Vec::new(),
        skipped: Vec::new(),
    };
    let mut last_t = f64::NEG_INFINITY;
    for record in records {
        let record = match record {
            Ok(r) => r,
            Err(e) => {
                let err = csv_error(path, &e);
                match (&err, skip_bad_rows) {
                    (CliError::Input { line, message, .. }, true) => {
                        table.skipped.push((*line, message.clone()));
                        continue;
                    }
                    _ => return Err(err),
                }
            }
        };
        let line = record.position().map_or(0, |p| p.line() as usize);
        if record.iter().all(str::is_empty) {
            continue; // A blank line carries no data.
        }
        match parse_row(path, &table.columns, &record, line, last_t) {
            Ok(cells) => {
                last_t = cells[0].unwrap_or(last_t);
                table.rows.push(Row { line, cells });
            }
            Err(e) if skip_bad_rows => table.skipped.push((line, e.to_string())),
            Err(e) => return Err(e),
        }
    }
    Ok(table)
}

/// The cells of one record, checked.
fn parse_row(
    path: &Path,
    columns: &[String],
    record: &csv::StringRecord,
    line: usize,
    last_t: f64,
) -> Result<Vec<Option<f64>>, CliError> {
    if record.len() != columns.len() {
        return Err(CliError::input(
            path,
            line,
            0,
            format!(
                "{} cells where the header has {} columns",
                record.len(),
                columns.len()
            ),
        ));
    }
    let mut cells = Vec::with_capacity(columns.len());
    for (i, cell) in record.iter().enumerate() {
        if cell.is_empty() {
            cells.push(None);
            continue;
        }
        let v: f64 = cell.parse().map_err(|_| {
            CliError::input(
                path,
                line,
                i + 1,
                format!("column `{}`: `{cell}` is not a number", columns[i]),
            )
        })?;
        if !v.is_finite() {
            return Err(CliError::input(
                path,
                line,
                i + 1,
                format!("column `{}`: `{cell}` is not a finite number", columns[i]),
            ));
        }
        cells.push(Some(v));
    }
    match cells[0] {
        None => Err(CliError::input(path, line, 1, "the time `t` is empty")),
        Some(t) if t < last_t => Err(CliError::input(
            path,
            line,
            1,
            format!("time goes backwards: t = {t} after t = {last_t}"),
        )),
        Some(_) => Ok(cells),
    }
}

/// A csv error as an input error at its position.
fn csv_error(path: &Path, e: &csv::Error) -> CliError {
    let line = e.position().map_or(0, |p| p.line() as usize);
    CliError::input(path, line, 0, format!("malformed CSV: {e}"))
}

/// Formats one cell: empty for `None`, else the shortest representation that reads back
/// exactly (with an exponent for very small and very large magnitudes).
pub fn cell(v: Option<f64>) -> String {
    v.map_or_else(String::new, |v| format!("{v:?}"))
}

/// Writes a table to `path` (`-`: standard output).
pub fn write(path: &Path, columns: &[String], rows: &[Vec<Option<f64>>]) -> Result<(), CliError> {
    let mut out = String::with_capacity(rows.len() * columns.len() * 10);
    out.push_str(&columns.join(","));
    out.push('\n');
    for r in rows {
        let cells: Vec<String> = r.iter().map(|&v| cell(v)).collect();
        out.push_str(&cells.join(","));
        out.push('\n');
    }
    write_text(path, &out)
}

/// Writes text to `path` (`-`: standard output).
pub fn write_text(path: &Path, text: &str) -> Result<(), CliError> {
    if crate::is_stdout(path) {
        let mut stdout = std::io::stdout().lock();
        return match stdout.write_all(text.as_bytes()) {
            // A closed pipe (`| head`) is not a failure of the program.
            Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => Ok(()),
            r => r.map_err(|e| CliError::io(path, e)),
        };
    }
    std::fs::write(path, text).map_err(|e| CliError::io(path, e))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn p(text: &str, skip: bool) -> Result<Table, CliError> {
        parse(Path::new("log.csv"), text, skip)
    }

    #[test]
    fn reads_empty_cells_as_missing() {
        let t = p("t,a,b\n0,1,\n0.5,,2\n", false).unwrap();
        assert_eq!(t.rows[0].cells, vec![Some(0.0), Some(1.0), None]);
        assert_eq!(t.rows[1].cells, vec![Some(0.5), None, Some(2.0)]);
        assert_eq!(t.rows[1].line, 3);
    }

    #[test]
    fn names_line_and_column_of_a_bad_cell() {
        let e = p("t,a\n0,1\n1,x\n", false).unwrap_err().to_string();
        assert_eq!(e, "log.csv:3:2: column `a`: `x` is not a number");
        let e = p("t,a\n0,NaN\n", false).unwrap_err().to_string();
        assert!(e.starts_with("log.csv:2:2:"), "{e}");
        let e = p("t,a\n1,1\n0,1\n", false).unwrap_err().to_string();
        assert!(e.starts_with("log.csv:3:1: time goes backwards"), "{e}");
    }

    #[test]
    fn skips_and_counts_bad_rows() {
        let t = p("t,a\n0,1\n1,x\n2,3,4\n3,4\n", true).unwrap();
        assert_eq!(t.rows.len(), 2);
        assert_eq!(t.skipped.len(), 2);
        assert_eq!(t.skipped[0].0, 3);
    }

    #[test]
    fn cells_round_trip_exactly() {
        for v in [0.1, 1.0 / 3.0, -2.5e-17, 6378137.0] {
            assert_eq!(cell(Some(v)).parse::<f64>().unwrap(), v);
        }
    }
}
