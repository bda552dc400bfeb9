//! `estimator gnss`, end to end on the RTKLIB test data (GSI station 0759): the figures against
//! the README's RTK reference within the bounds the models' own tests use (tests/tests/all/gnss.rs:
//! the SPP mean within 0.5 m of RTKLIB 2.4.3's on every axis, horizontal RMS ≤ 1.5 m, 115 of
//! 120 epochs) and the std within 0.05 m of RTKLIB's README, the CSV, bad input, the compressed and
//! RINEX 4 renderings of the same data (bit-identical figures in `--json`), the direction of
//! each flag's effect, the JSON against the text report, and errors located in compressed files.

use crate::common::command as estimator;
use std::path::{Path, PathBuf};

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

/// `estimator gnss OBS NAV` exits 1; its standard error.
fn gnss_fails(obs: &Path, nav: &Path) -> String {
    let out = estimator().arg("gnss").arg(obs).arg(nav).assert().code(1);
    String::from_utf8(out.get_output().stderr.clone()).unwrap()
}

/// The numbers of the statistics row `name` (n, mean E N U, std E N U, rms E N U, max E N U,
/// hRMS, 3D).
fn row(stdout: &str, name: &str) -> Vec<f64> {
    let line = stdout
        .lines()
        .find(|l| {
            let mut t = l.split_whitespace();
            t.next() == Some(name) && t.next().is_some_and(|n| n.parse::<usize>().is_ok())
        })
        .unwrap_or_else(|| panic!("no row {name} in\n{stdout}"));
    let v: Vec<f64> = line
        .split_whitespace()
        .skip(1)
        .map(|t| t.parse().unwrap())
        .collect();
    assert_eq!(v.len(), 15, "{line}");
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
                r[10 + i] >= r[7 + i] && r[7 + i] >= r[1 + i].abs() - 1e-3,
                "{r:?}"
            );
            // rms² = mean² + std² (population std), to the printed digits.
            assert!(
                (r[7 + i].powi(2) - r[1 + i].powi(2) - r[4 + i].powi(2)).abs() < 1e-2,
                "{r:?}"
            );
        }
        assert!(r[13] <= 1.5, "{name} horizontal RMS {}", r[13]);
        // hRMS = √(rms E² + rms N²) and 3D = √(hRMS² + rms U²), to the printed digits.
        assert!((r[13] - r[7].hypot(r[8])).abs() < 2e-3, "{r:?}");
        assert!((r[14] - r[13].hypot(r[9])).abs() < 2e-3, "{r:?}");
    }
    // RTKLIB's README std for its SPP: (0.303, 0.561, 1.470); ours within 0.05 m.
    let spp = row(&stdout, "SPP");
    for (i, rtklib) in [0.303, 0.561, 1.470].iter().enumerate() {
        assert!(
            (spp[4 + i] - rtklib).abs() < 0.05,
            "std {i}: {}",
            spp[4 + i]
        );
    }
    // The filter smooths across epochs: its largest vertical error is below SPP's.
    assert!(row(&stdout, "EKF")[12] < row(&stdout, "SPP")[12]);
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
    let stderr = gnss_fails(&bad, &nav());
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
    let stderr = gnss_fails(&obs(), &bad);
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
                .and(predicate::str::contains("NAV"))
                .and(predicate::str::contains("--elevation-mask"))
                .and(predicate::str::contains("--iono"))
                .and(predicate::str::contains("--tropo"))
                .and(predicate::str::contains("--gdop-max"))
                .and(predicate::str::contains("--json")),
        );
}

/// The stdout of `estimator gnss OBS NAV --reference … extra…` (exit 0).
fn run(obs: &Path, nav: &Path, extra: &[&str]) -> String {
    let out = estimator()
        .arg("gnss")
        .arg(obs)
        .arg(nav)
        .arg(format!("--reference={REFERENCE}"))
        .args(extra)
        .assert()
        .success();
    String::from_utf8(out.get_output().stdout.clone()).unwrap()
}

/// The rows of the statistics table and the epoch counts: what must not change between
/// encodings of the same data.
fn figures(stdout: &str) -> Vec<String> {
    stdout
        .lines()
        .filter(|l| l.starts_with("SPP") || l.starts_with("EKF") || l.starts_with("  tow"))
        .map(str::to_string)
        .collect()
}

fn gzip(data: &[u8]) -> Vec<u8> {
    use std::io::Write;
    let mut e = flate2::write::GzEncoder::new(Vec::new(), flate2::Compression::default());
    e.write_all(data).unwrap();
    e.finish().unwrap()
}

/// The `--json` object without the file names: every figure at full precision (serde_json
/// prints the shortest text that reads back to the same `f64`).
fn json_figures(obs: &Path, nav: &Path) -> serde_json::Value {
    let mut v: serde_json::Value = serde_json::from_str(&run(obs, nav, &["--json"])).unwrap();
    let m = v.as_object_mut().unwrap();
    assert!(m.remove("obs").is_some() && m.remove("nav").is_some());
    v
}

#[test]
fn compressed_and_rinex_4_files_give_the_figures_of_the_plain_files() {
    let plain = figures(&run(&obs(), &nav(), &[]));
    assert!(plain.len() >= 9, "{plain:?}");
    let plain_json = json_figures(&obs(), &nav());
    assert_eq!(plain_json["epochs"], 115);
    let dir = tempfile::tempdir().unwrap();
    // gzip of the CRINEX 1.0 file, under a name that says nothing about it.
    let crx_gz = dir.path().join("observations.bin");
    std::fs::write(
        &crx_gz,
        gzip(&std::fs::read(data().join("07590920.05d")).unwrap()),
    )
    .unwrap();
    let nav_gz = dir.path().join("nav.gz");
    std::fs::write(&nav_gz, gzip(&std::fs::read(nav()).unwrap())).unwrap();
    for (o, n) in [
        (data().join("07590920.05d"), nav()),
        (data().join("07590920.05d.Z"), nav()),
        (crx_gz.clone(), nav_gz),
        // CRINEX 3.0 of the RINEX 3 rendering, with the RINEX 4 navigation file.
        (
            data().join("07590920.05o.crx"),
            data().join("07590920.rnx4n"),
        ),
    ] {
        assert_eq!(
            figures(&run(&o, &n, &[])),
            plain,
            "{} {}",
            o.display(),
            n.display()
        );
        // Bit for bit: the same f64 values, not only the same printed digits.
        assert_eq!(
            json_figures(&o, &n),
            plain_json,
            "{} {}",
            o.display(),
            n.display()
        );
    }
}

#[test]
fn iono_and_tropo_none_raise_the_up_error_as_the_delays_they_leave_in() {
    // An uncorrected delay lengthens every pseudorange, most at low elevation: the common
    // part goes into the clock, the elevation-dependent part lifts the solution. The 0759
    // file: Klobuchar's zenith delay is a few metres, Saastamoinen's 2.4 m.
    let base = row(&run(&obs(), &nav(), &[]), "SPP");
    let no_iono = row(&run(&obs(), &nav(), &["--iono", "none"]), "SPP");
    let no_tropo = row(&run(&obs(), &nav(), &["--tropo", "none"]), "SPP");
    let both = row(
        &run(&obs(), &nav(), &["--iono=none", "--tropo=none"]),
        "SPP",
    );
    assert!(
        no_iono[3] - base[3] > 3.0,
        "mean U {} vs {}",
        no_iono[3],
        base[3]
    );
    assert!(
        no_tropo[3] - base[3] > 5.0,
        "mean U {} vs {}",
        no_tropo[3],
        base[3]
    );
    assert!(both[3] > no_iono[3] && both[3] > no_tropo[3], "{both:?}");
    // The same epochs are solved; only the corrections differ.
    assert_eq!((no_iono[0], no_tropo[0]), (base[0], base[0]));
}

#[test]
fn a_high_elevation_mask_uses_fewer_satellites() {
    let sats = |s: &str| -> f64 {
        let l = s
            .lines()
            .find(|l| l.starts_with("SPP satellites used"))
            .unwrap();
        l.split_whitespace().nth(5).unwrap().parse().unwrap()
    };
    let base = run(&obs(), &nav(), &[]);
    let high = run(&obs(), &nav(), &["--elevation-mask", "40"]);
    assert!(
        sats(&high) < sats(&base) - 1.0,
        "{} vs {}",
        sats(&high),
        sats(&base)
    );
    assert!(row(&high, "SPP")[0] < row(&base, "SPP")[0]);
    assert!(high.contains("40° mask"), "{high}");
    // Some epochs now have fewer than 4 satellites above the mask.
    assert!(!high.contains("too few satellites: 0,"), "{high}");
    assert!(
        high.contains("usable satellites, at least 4 needed"),
        "{high}"
    );
}

#[test]
fn the_gdop_limit_skips_epochs_and_says_so() {
    let dir = tempfile::tempdir().unwrap();
    let csv = dir.path().join("g.csv");
    let out = run(
        &obs(),
        &nav(),
        &["--gdop-max", "2.5", "-o", csv.to_str().unwrap()],
    );
    let n = row(&out, "SPP")[0] as usize;
    assert!(n > 0 && n < 115, "{out}");
    assert!(
        out.contains(&format!("SPP: {n} of 120 epochs solved")),
        "{out}"
    );
    assert!(out.contains(&format!("GDOP > 2.5: {}", 120 - n)), "{out}");
    // Every fix in the CSV has GDOP ≤ 2.5, every other row says GDOP.
    let mut reader = csv::Reader::from_path(&csv).unwrap();
    let head = reader.headers().unwrap().clone();
    let col = |name: &str| head.iter().position(|h| h == name).unwrap();
    let (status, gdop) = (col("spp_status"), col("gdop"));
    let mut ok = 0;
    for r in reader.records().map(|r| r.unwrap()) {
        if &r[status] == "ok" {
            ok += 1;
            assert!(r[gdop].parse::<f64>().unwrap() <= 2.5, "{r:?}");
        } else {
            assert!(r[status].contains("GDOP"), "{r:?}");
        }
    }
    assert_eq!(ok, n);
    // GDOP ≥ 1 always (4 satellites or more): a limit of 1 leaves nothing, and says so.
    let out = run(&obs(), &nav(), &["--gdop-max", "1.0"]);
    assert!(out.contains("SPP: 0 of 120 epochs solved"), "{out}");
    assert!(out.contains("GDOP > 1: 120"), "{out}");
    assert!(out.contains("EKF: not started"), "{out}");
    let json: serde_json::Value =
        serde_json::from_str(&run(&obs(), &nav(), &["--gdop-max", "1.0", "--json"])).unwrap();
    assert_eq!(json["epochs"], 0);
    assert_eq!(json["horizontal_rms_m"], serde_json::Value::Null);
    assert_eq!(json["ekf"]["epochs"], 0);
    let why = json["ekf"]["not_started"].as_str().unwrap();
    assert!(
        why.contains("no epoch gives a first fix") && why.contains("GDOP"),
        "{why}"
    );
}

#[test]
fn json_figures_equal_the_text_output() {
    let text = run(&obs(), &nav(), &[]);
    let json: serde_json::Value = serde_json::from_str(&run(&obs(), &nav(), &["--json"])).unwrap();
    for (name, j) in [("SPP", &json), ("EKF", &json["ekf"])] {
        let r = row(&text, name);
        assert_eq!(j["epochs"].as_f64().unwrap(), r[0], "{name}");
        let close = |a: &serde_json::Value, b: f64| (a.as_f64().unwrap() - b).abs() <= 5e-4;
        for i in 0..3 {
            assert!(close(&j["mean_enu_m"][i], r[1 + i]), "{name} mean {i}");
            assert!(close(&j["std_enu_m"][i], r[4 + i]), "{name} std {i}");
            assert!(close(&j["rms_enu_m"][i], r[7 + i]), "{name} rms {i}");
            assert!(close(&j["max_abs_enu_m"][i], r[10 + i]), "{name} max {i}");
        }
        assert!(close(&j["horizontal_rms_m"], r[13]), "{name} hRMS");
        assert!(close(&j["rms_3d_m"], r[14]), "{name} 3D");
    }
    assert_eq!(json["epochs_total"], 120);
    assert_eq!(json["epochs_skipped"], 5);
    assert_eq!(json["skipped"]["gdop"], 5);
    assert_eq!(json["errors_relative_to"], "reference");
    assert_eq!(json["options"]["iono"], "klobuchar");
    assert_eq!(json["options"]["iono_applied"], true);
    // Without a reference: about the mean SPP position, whose mean error is zero.
    let out = estimator()
        .arg("gnss")
        .arg(obs())
        .arg(nav())
        .arg("--json")
        .assert()
        .success();
    let json: serde_json::Value = serde_json::from_slice(&out.get_output().stdout).unwrap();
    assert_eq!(json["errors_relative_to"], "mean_position");
    for i in 0..3 {
        assert!(json["mean_enu_m"][i].as_f64().unwrap().abs() < 1e-6);
    }
}

#[test]
fn a_nav_file_without_klobuchar_warns_and_runs_as_iono_none() {
    let dir = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string(nav()).unwrap();
    let stripped: String = text
        .lines()
        .filter(|l| !l.contains("ION ALPHA") && !l.contains("ION BETA"))
        .map(|l| format!("{l}\n"))
        .collect();
    let bare = dir.path().join("bare.05n");
    std::fs::write(&bare, stripped).unwrap();
    let out = estimator()
        .arg("gnss")
        .arg(obs())
        .arg(&bare)
        .arg(format!("--reference={REFERENCE}"))
        .assert()
        .success();
    let stderr = String::from_utf8(out.get_output().stderr.clone()).unwrap();
    let stdout = String::from_utf8(out.get_output().stdout.clone()).unwrap();
    assert!(
        stderr.contains("warning") && stderr.contains("bare.05n"),
        "{stderr}"
    );
    assert!(stdout.contains("no Klobuchar parameters"), "{stdout}");
    assert_eq!(
        figures(&stdout),
        figures(&run(&obs(), &nav(), &["--iono", "none"]))
    );
    // Asked for no ionosphere, there is nothing to warn about.
    estimator()
        .arg("gnss")
        .arg(obs())
        .arg(&bare)
        .args(["--iono", "none"])
        .assert()
        .success()
        .stderr(predicate::str::is_empty());
}

#[test]
fn bad_flag_values_are_usage_errors() {
    for bad in [
        &["--iono", "nequick"][..],
        &["--tropo", "hopfield"],
        &["--elevation-mask", "95"],
        &["--elevation-mask", "-1"],
        &["--gdop-max", "0"],
        &["--gdop-max", "-3"],
        &["--gdop-max", "nan"],
    ] {
        estimator()
            .arg("gnss")
            .arg(obs())
            .arg(nav())
            .args(bad)
            .assert()
            .code(2)
            .stderr(predicate::str::contains(bad[0]));
    }
}

#[test]
fn corrupt_crinex_and_truncated_gzip_are_located_errors() {
    let dir = tempfile::tempdir().unwrap();
    // CRINEX line 23: G 7's data in the first epoch; its second field starts at column 14.
    let bad = corrupt(
        &data().join("07590920.05d"),
        dir.path(),
        "bad.05d",
        23,
        "3&24361933475",
        "3&2436x933475",
    );
    let stderr = gnss_fails(&bad, &nav());
    assert!(stderr.contains("bad.05d:23:14:"), "{stderr}");
    let gz = gzip(&std::fs::read(obs()).unwrap());
    let cut = dir.path().join("cut.05o.gz");
    std::fs::write(&cut, &gz[..gz.len() / 2]).unwrap();
    let stderr = gnss_fails(&cut, &nav());
    assert!(
        stderr.contains("cut.05o.gz") && stderr.contains("gzip data ends early"),
        "{stderr}"
    );
}
