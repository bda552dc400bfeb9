//! Bad input never crashes and never loses data silently: each case is an error naming the
//! file, line and column (exit 1), or bad usage (exit 2); `--skip-bad-rows` skips and counts.

use crate::common::{estimator, s};

/// Runs and expects exit `code`; returns standard error.
fn fails(args: &[&str], code: i32) -> String {
    let out = estimator(args);
    let err = String::from_utf8(out.stderr).unwrap();
    assert_eq!(out.status.code(), Some(code), "{args:?}: {err}");
    assert!(err.starts_with("error: "), "{err}");
    err
}

const GOOD: &str = "t,f,range\n0,0.1,5.0\n0.01,0.1,\n0.02,0.1,\n0.1,0.1,5.02\n";

/// Writes `text` as `log.csv` and runs the crane over it.
fn run_crane(text: &str, extra: &[&str], code: i32) -> (String, String) {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("log.csv");
    std::fs::write(&path, text).unwrap();
    let mut args = vec!["run", "crane", "-i", s(&path)];
    args.extend(extra);
    let err = fails(&args, code);
    (err, s(&path).to_string())
}

/// Runs the crane over `text`, which must fail with exit 1 and an error at `at` of the log
/// (`line:column: message`, or `line: message`).
fn crane_fails_at(text: &str, at: &str) {
    let (err, file) = run_crane(text, &[], 1);
    assert!(err.starts_with(&format!("error: {file}:{at}")), "{err}");
}

#[test]
fn a_good_log_runs() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("log.csv");
    std::fs::write(&path, GOOD).unwrap();
    let out = estimator(&["run", "crane", "-i", s(&path)]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
}

#[test]
fn a_non_numeric_cell_names_line_and_column() {
    let (err, file) = run_crane(&GOOD.replace("0.02,0.1,", "0.02,abc,"), &[], 1);
    assert_eq!(
        err,
        format!("error: {file}:4:2: column `f`: `abc` is not a number\n")
    );
}

#[test]
fn a_nan_or_an_infinity_names_line_and_column() {
    crane_fails_at(&GOOD.replace("5.02", "NaN"), "5:3: column `range`");
    crane_fails_at(&GOOD.replace("0.01,0.1,", "0.01,inf,"), "3:2:");
}

#[test]
fn a_malformed_row_names_its_line() {
    crane_fails_at(
        &GOOD.replace("0.01,0.1,", "0.01,0.1,,7"),
        "3: 4 cells where the header has 3",
    );
    crane_fails_at(&GOOD.replace("0.02,0.1,", "0.02"), "4: 1 cells");
}

#[test]
fn a_missing_column_is_named() {
    crane_fails_at("t,f\n0,0.1\n", "1: missing column `range`");
    let (err, _) = run_crane("f,range,t\n0.1,5,0\n", &[], 1);
    assert!(err.contains(":1:1: the first column must be `t`"), "{err}");
}

#[test]
fn an_unknown_column_is_named() {
    crane_fails_at(
        "t,f,range,rnage\n0,0.1,5,5\n",
        "1:4: unknown column `rnage`",
    );
}

#[test]
fn time_going_backwards_names_line_and_column() {
    crane_fails_at(
        &GOOD.replace("0.02,0.1,", "0.005,0.1,"),
        "4:1: time goes backwards",
    );
}

#[test]
fn an_input_without_a_first_reading_is_an_error() {
    crane_fails_at(
        "t,f,range\n0,,5\n0.1,0.1,5\n",
        "2:2: input `f` has no reading yet",
    );
}

#[test]
fn a_sensor_with_some_of_its_cells_is_an_error() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("car.csv");
    std::fs::write(
        &path,
        "t,a1,a2,w,d1,d2,d3,d4\n0,0,0,0,50,58,64,56\n0.1,0,0,0,50,,64,56\n",
    )
    .unwrap();
    let err = fails(&["run", "car-gyro", "-i", s(&path)], 1);
    assert!(
        err.contains(":3:6: sensor `ranges` has a sample in this row but no `d2`"),
        "{err}"
    );
}

#[test]
fn a_sample_without_its_row_parameters_is_an_error() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("gnss.csv");
    std::fs::write(
        &path,
        "t,pseudorange,range_rate,sat_x,sat_y,sat_z,sat_vx,sat_vy,sat_vz\n\
         0,2.2e7,,1.5e7,1e7,2e7,,,\n\
         1,2.2e7,-400,1.5e7,,2e7,1,2,3\n",
    )
    .unwrap();
    let err = fails(&["run", "gnss-pv", "-i", s(&path)], 1);
    assert!(
        err.contains(":3:5: sensor `pseudorange` has a sample in this row but no `sat_y`"),
        "{err}"
    );
}

#[test]
fn an_empty_file_is_an_error() {
    let (err, _) = run_crane("", &[], 1);
    assert!(err.contains("empty file"), "{err}");
    let (err, _) = run_crane("t,f,range\n", &[], 1);
    assert!(err.contains("no data rows"), "{err}");
}

/// Every kind of bad row is skipped and counted, and the output has exactly the good rows.
#[test]
fn skip_bad_rows_skips_and_counts() {
    let text = "t,f,range\n0,0.1,5.0\n0.01,x,\n0.02,0.1,,9\n0.03,NaN,\n0.04,0.1,\n0.035,0.1,\n0.1,0.1,5.02\n";
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("log.csv");
    let out = dir.path().join("out.csv");
    std::fs::write(&path, text).unwrap();
    let o = estimator(&[
        "run",
        "crane",
        "-i",
        s(&path),
        "-o",
        s(&out),
        "--skip-bad-rows",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let summary = String::from_utf8(o.stdout).unwrap();
    assert!(summary.contains("3 rows used"), "{summary}");
    assert!(summary.contains("4 rows skipped"), "{summary}");
    for line in [3, 4, 5, 7] {
        assert!(
            summary.contains(&format!("skipped line {line}: ")),
            "{summary}"
        );
    }
    let written = std::fs::read_to_string(&out).unwrap();
    let times: Vec<f64> = written
        .lines()
        .skip(1)
        .map(|l| l.split(',').next().unwrap().parse().unwrap())
        .collect();
    assert_eq!(times, [0.0, 0.04, 0.1]);
}

#[test]
fn an_unknown_model_is_bad_usage_listing_the_models() {
    for args in [
        vec!["run", "kran", "-i", "x.csv"],
        vec!["explain", "kran"],
        vec!["simulate", "kran"],
    ] {
        let err = fails(&args, 2);
        assert!(err.contains("unknown model `kran`"), "{err}");
        assert!(
            err.contains(
                "crane-stationary, crane-constant-velocity, crane, crane-four-state, \
                 car-compass, car-mounted"
            ),
            "{err}"
        );
    }
}

#[test]
fn an_unknown_toml_key_names_key_and_line() {
    let dir = tempfile::tempdir().unwrap();
    let data = dir.path().join("log.csv");
    std::fs::write(&data, GOOD).unwrap();
    let cfg = dir.path().join("t.toml");
    std::fs::write(&cfg, "gate = 0.99\n\n[r]\nrange = 0.1\nrnage = 0.2\n").unwrap();
    let err = fails(&["run", "crane", "-i", s(&data), "--config", s(&cfg)], 1);
    assert!(
        err.starts_with(&format!("error: {}:5: unknown key `r.rnage`", s(&cfg))),
        "{err}"
    );
    std::fs::write(&cfg, "[q]\nf = \"loud\"\n").unwrap();
    let err = fails(&["run", "crane", "-i", s(&data), "--config", s(&cfg)], 1);
    assert!(err.contains(":2: `q.f` must be a number"), "{err}");
    std::fs::write(&cfg, "[q\nf = 1\n").unwrap();
    let err = fails(&["run", "crane", "-i", s(&data), "--config", s(&cfg)], 1);
    assert!(err.starts_with(&format!("error: {}:1:", s(&cfg))), "{err}");
    let err = fails(&["run", "crane", "-i", s(&data), "--set", "r.rnage=1"], 2);
    assert!(err.contains("unknown key `r.rnage`"), "{err}");
    let err = fails(&["run", "crane", "-i", s(&data), "--set", "r.range=-1"], 2);
    assert!(err.contains("cannot be negative"), "{err}");
    let err = fails(&["run", "crane", "-i", s(&data), "--gate", "1.5"], 2);
    assert!(err.contains("gate"), "{err}");
}

#[test]
fn bad_simulate_arguments_are_bad_usage() {
    let err = fails(&["simulate", "crane", "--outage", "20-10"], 2);
    assert!(err.contains("START:LEN"), "{err}");
    let err = fails(&["simulate", "crane", "--duration", "500000"], 2);
    assert!(err.contains("at most"), "{err}");
    let err = fails(&["simulate", "crane", "--duration=-3"], 2);
    assert!(err.contains("--duration"), "{err}");
}

#[test]
fn a_missing_input_file_is_an_error_naming_it() {
    let err = fails(&["run", "crane", "-i", "/nonexistent/log.csv"], 1);
    assert!(err.contains("/nonexistent/log.csv"), "{err}");
}

/// The lever-arm INS refuses a negative σ of its lever arm (bad usage) and reports, with the
/// time, a start that makes its filter diverge (a lever arm of 10³⁰⁰ m), rather than panicking.
#[test]
fn lever_arm_tuning_errors_are_reported() {
    let dir = tempfile::tempdir().unwrap();
    let data = dir.path().join("l.csv");
    let out = estimator(&["simulate", "lever-arm", "--duration", "3", "-o", s(&data)]);
    assert!(out.status.success());
    let err = fails(
        &[
            "run",
            "lever-arm",
            "-i",
            s(&data),
            "--set",
            "sigma0.lever=-1",
        ],
        2,
    );
    assert!(err.contains("sigma0.lever"), "{err}");
    let err = fails(
        &["run", "lever-arm", "-i", s(&data), "--set", "x0.lx=1e300"],
        1,
    );
    assert!(err.contains("lever-arm at t = 0 s"), "{err}");
}

/// The tightly coupled INS reports, with the time, a satellite position it cannot use (one at
/// the receiver, one whose range overflows), and refuses a pseudorange σ of zero as bad usage.
#[test]
fn tight_satellite_and_tuning_errors_are_reported() {
    use estimator_models::gnss::geodesy::{geodetic_to_ecef, Geodetic};
    let dir = tempfile::tempdir().unwrap();
    let data = dir.path().join("t.csv");
    let out = estimator(&["simulate", "tight", "--duration", "2", "-o", s(&data)]);
    assert!(out.status.success());
    let text = std::fs::read_to_string(&data).unwrap();
    let lines: Vec<Vec<String>> = text
        .lines()
        .map(|l| l.split(',').map(String::from).collect())
        .collect();
    let sat = lines[0].iter().position(|c| c == "sat_x").unwrap();
    let start = estimator_models::strapdown::SimConfig::default().start;
    let receiver = geodetic_to_ecef(&Geodetic {
        lat: start.x,
        lon: start.y,
        h: start.z,
    });
    let cases: [(Vec<f64>, &str); 2] = [
        (receiver.iter().copied().collect(), "m from the receiver"),
        (vec![1e300, 0.0, 0.0], "non-finite"),
    ];
    for (i, (position, message)) in cases.iter().enumerate() {
        let mut l = lines.clone();
        for (k, v) in position.iter().enumerate() {
            l[1][sat + k] = format!("{v}");
        }
        let path = dir.path().join(format!("bad{i}.csv"));
        let csv: Vec<String> = l.iter().map(|r| r.join(",")).collect();
        std::fs::write(&path, csv.join("\n") + "\n").unwrap();
        let err = fails(&["run", "tight", "-i", s(&path)], 1);
        assert!(err.contains("tight at t = 0 s"), "{err}");
        assert!(err.contains(message), "{err}");
    }
    let err = fails(
        &["run", "tight", "-i", s(&data), "--set", "r.pseudorange=0"],
        2,
    );
    assert!(err.contains("r.pseudorange"), "{err}");
}
