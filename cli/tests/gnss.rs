//! `estimator gnss`, end to end on the RTKLIB test data (GSI station 0759): the figures against
//! the README's RTK reference within the bounds the models' own tests use (tests/tests/gnss.rs:
//! the SPP mean within 0.5 m of RTKLIB 2.4.3's on every axis, horizontal RMS ≤ 1.5 m, 115 of
//! 120 epochs), the CSV, and bad input.

use std::path::{Path, PathBuf};

use assert_cmd::Command;
use predicates::prelude::*;

/// The README's reference position (RTK-fixed against GSI 3040), ECEF (m).
const REFERENCE: &str = "-3976219.1868,3382371.6036,3652511.1412";
/// RTKLIB 2.4.3's SPP mean ENU error on this file, from the README.
const RTKLIB_MEAN: [f64; 3] = [-0.656, 0.844, 1.633];

fn data() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../tests/data/gnss/rtklib-0759")
}

fn obs() -> PathBuf {
    data().join("07590920.05o")
}

fn nav() -> PathBuf {
    data().join("07590920.05n")
}

fn estimator() -> Command {
    Command::cargo_bin("estimator").expect("the binary is built")
}

/// The numbers of the statistics row `name` (n, mean E N U, rms E N U, max E N U, hRMS).
fn row(stdout: &str, name: &str) -> Vec<f64> {
    let line = stdout
        .lines()
        .find(|l| l.split_whitespace().next() == Some(name))
        .unwrap_or_else(|| panic!("no row {name} in\n{stdout}"));
    let v: Vec<f64> = line
        .split_whitespace()
        .skip(1)
        .map(|t| t.parse().unwrap())
        .collect();
    assert_eq!(v.len(), 11, "{line}");
    v
}

#[test]
fn spp_and_ekf_on_the_rtklib_file_meet_the_bounds_of_the_models_tests() {
    let out = estimator()
        .arg("gnss")
        .arg(obs())
        .arg(nav())
        .arg(format!("--reference={REFERENCE}"))
        .assert()
        .success();
    let stdout = String::from_utf8(out.get_output().stdout.clone()).unwrap();
    assert!(stdout.contains("SPP: 115 of 120 epochs solved"), "{stdout}");
    // RTKLIB refuses the same five epochs, for GDOP (31.7 to 47.5).
    assert_eq!(stdout.matches("no solution: GDOP").count(), 5, "{stdout}");
    for name in ["SPP", "EKF"] {
        let r = row(&stdout, name);
        assert_eq!(r[0], if name == "SPP" { 115.0 } else { 120.0 });
        for i in 0..3 {
            assert!(
                (r[1 + i] - RTKLIB_MEAN[i]).abs() <= 0.5,
                "{name} axis {i}: mean {} vs RTKLIB {}",
                r[1 + i],
                RTKLIB_MEAN[i]
            );
            // The max |error| is at least the RMS, which is at least |mean|.
            assert!(
                r[7 + i] >= r[4 + i] && r[4 + i] >= r[1 + i].abs() - 1e-3,
                "{r:?}"
            );
        }
        assert!(r[10] <= 1.5, "{name} horizontal RMS {}", r[10]);
        // hRMS = √(rms E² + rms N²), to the printed digits.
        assert!((r[10] - r[4].hypot(r[5])).abs() < 2e-3, "{r:?}");
    }
    // The filter smooths across epochs: its largest vertical error is below SPP's.
    assert!(row(&stdout, "EKF")[9] < row(&stdout, "SPP")[9]);
}

#[test]
fn a_reference_after_a_space_may_start_with_a_minus() {
    estimator()
        .arg("gnss")
        .arg(obs())
        .arg(nav())
        .args(["--reference", REFERENCE])
        .assert()
        .success()
        .stdout(predicate::str::contains("hRMS"));
}

#[test]
fn the_csv_has_one_row_per_epoch() {
    let dir = tempfile::tempdir().unwrap();
    let csv = dir.path().join("out.csv");
    estimator()
        .arg("gnss")
        .arg(obs())
        .arg(nav())
        .arg(format!("--reference={REFERENCE}"))
        .arg("-o")
        .arg(&csv)
        .assert()
        .success()
        .stdout(predicate::str::contains("out.csv"));
    let mut reader = csv::Reader::from_path(&csv).unwrap();
    let head = reader.headers().unwrap().clone();
    let col = |name: &str| head.iter().position(|h| h == name).unwrap();
    let (status, tow, e, n) = (col("spp_status"), col("tow"), col("ekf_e"), col("ekf_n"));
    let rows: Vec<csv::StringRecord> = reader.records().map(|r| r.unwrap()).collect();
    assert_eq!(rows.len(), 120);
    assert_eq!(rows.iter().filter(|r| &r[status] == "ok").count(), 115);
    // 30 s epochs in order, from tow 518400.
    let tows: Vec<f64> = rows.iter().map(|r| r[tow].parse().unwrap()).collect();
    assert_eq!(tows[0], 518400.0);
    assert!(tows.windows(2).all(|w| (w[1] - w[0] - 30.0).abs() < 0.01));
    // The EKF's horizontal RMS from the CSV is the one the models' test bounds.
    let h2 = rows
        .iter()
        .map(|r| {
            let (e, n): (f64, f64) = (r[e].parse().unwrap(), r[n].parse().unwrap());
            e * e + n * n
        })
        .sum::<f64>()
        / rows.len() as f64;
    assert!(h2.sqrt() <= 1.5, "EKF hRMS {}", h2.sqrt());
}

#[test]
fn a_missing_file_is_exit_1_naming_it() {
    let dir = tempfile::tempdir().unwrap();
    let missing = dir.path().join("nowhere.05o");
    estimator()
        .arg("gnss")
        .arg(&missing)
        .arg(nav())
        .assert()
        .code(1)
        .stderr(predicate::str::contains("nowhere.05o"));
}

/// A copy of `src` with the text `from` on line `line` (1-based) replaced by `to`.
fn corrupt(src: &Path, dir: &Path, name: &str, line: usize, from: &str, to: &str) -> PathBuf {
    let text = std::fs::read_to_string(src).unwrap();
    let mut lines: Vec<String> = text.lines().map(str::to_string).collect();
    assert!(lines[line - 1].contains(from), "{}", lines[line - 1]);
    lines[line - 1] = lines[line - 1].replacen(from, to, 1);
    let path = dir.join(name);
    std::fs::write(&path, lines.join("\n") + "\n").unwrap();
    path
}

#[test]
fn a_corrupted_observation_file_names_file_line_and_column() {
    let dir = tempfile::tempdir().unwrap();
    // Line 20 holds the observations of the first epoch's first satellite, in the header's
    // order L1 C1 L2 P2. RINEX 2 gives each 16 columns (F14.3 and two flag digits), so the
    // C1 field starts at column 17.
    let bad = corrupt(
        &obs(),
        dir.path(),
        "bad.05o",
        20,
        "24361933.475",
        "2436x933.475",
    );
    let column = 16 + 1;
    let out = estimator()
        .arg("gnss")
        .arg(&bad)
        .arg(nav())
        .assert()
        .code(1);
    let stderr = String::from_utf8(out.get_output().stderr.clone()).unwrap();
    assert!(
        stderr.contains(&format!("bad.05o:20:{column}:")),
        "expected bad.05o:20:{column}: in {stderr}"
    );
    assert!(stderr.contains("2436x933.475"), "{stderr}");
}

#[test]
fn a_corrupted_navigation_file_names_file_line_and_column() {
    let dir = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string(nav()).unwrap();
    // The first record's first line (after the header): its epoch's year field.
    let header_end = text
        .lines()
        .position(|l| l.contains("END OF HEADER"))
        .unwrap();
    let line = header_end + 2;
    let first = text.lines().nth(line - 1).unwrap();
    let year = first[3..5].to_string();
    let bad = corrupt(
        &nav(),
        dir.path(),
        "bad.05n",
        line,
        &format!(" {year} "),
        " y5 ",
    );
    let out = estimator()
        .arg("gnss")
        .arg(obs())
        .arg(&bad)
        .assert()
        .code(1);
    let stderr = String::from_utf8(out.get_output().stderr.clone()).unwrap();
    assert!(
        stderr.contains(&format!("bad.05n:{line}:")),
        "expected bad.05n:{line}: in {stderr}"
    );
    // A column is given (file:line:column:).
    let after = stderr.split(&format!("bad.05n:{line}:")).nth(1).unwrap();
    let column: String = after.chars().take_while(|c| c.is_ascii_digit()).collect();
    assert!(
        !column.is_empty() && after[column.len()..].starts_with(':'),
        "{stderr}"
    );
}

#[test]
fn a_bad_reference_is_exit_2() {
    for bad in ["1,2", "a,b,c", "0,0,0"] {
        estimator()
            .arg("gnss")
            .arg(obs())
            .arg(nav())
            .arg(format!("--reference={bad}"))
            .assert()
            .code(2)
            .stderr(predicate::str::contains("--reference"));
    }
}

#[test]
fn help_of_gnss() {
    estimator()
        .args(["gnss", "--help"])
        .assert()
        .success()
        .stdout(
            predicate::str::contains("--reference")
                .and(predicate::str::contains("OBS"))
                .and(predicate::str::contains("NAV")),
        );
}
