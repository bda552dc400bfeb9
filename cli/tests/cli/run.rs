//! `estimator run`, end to end: `simulate | run` consistency over seeds, the round trip of the
//! output, tuning from files and flags, gating, the plot.

use crate::common::{estimator, ok, read_csv as read, s};
use std::path::{Path, PathBuf};

use estimator_core::chi2;
use estimator_core::consistency::mean_bounds;

fn col(header: &[String], name: &str) -> usize {
    header
        .iter()
        .position(|h| h == name)
        .unwrap_or_else(|| panic!("no column {name}"))
}

/// Simulates `model` and runs it, returning the output file.
fn sim_run(dir: &Path, model: &str, seed: u64, duration: &str, extra: &[&str]) -> PathBuf {
    let data = dir.join(format!("{model}-{seed}.csv"));
    let out = dir.join(format!("{model}-{seed}.out.csv"));
    ok(&[
        "simulate",
        model,
        "--duration",
        duration,
        "--seed",
        &seed.to_string(),
        "-o",
        s(&data),
    ]);
    let mut args = vec!["run", model, "-i", s(&data), "-o", s(&out)];
    args.extend(extra);
    ok(&args);
    out
}

/// Monte Carlo over seeds: at several instants the NEES averaged over independent runs, and
/// each state's normalised squared error, lie inside their χ² bounds — the printed σ describe
/// the errors.
fn check_consistency(model: &str, dof: usize, duration: &str, instants: &[f64]) {
    let dir = tempfile::tempdir().unwrap();
    let runs = 24;
    let outputs: Vec<_> = (1..=runs)
        .map(|seed| read(&sim_run(dir.path(), model, seed, duration, &[])))
        .collect();
    let (h, _) = &outputs[0];
    let t = col(h, "t");
    let nees = col(h, "nees");
    let states: Vec<String> = h
        .iter()
        .filter_map(|c| c.strip_prefix("true_").map(String::from))
        .collect();
    assert_eq!(states.len(), dof);
    for &when in instants {
        let rows: Vec<&Vec<Option<f64>>> = outputs
            .iter()
            .map(|(_, rows)| {
                rows.iter()
                    .find(|r| (r[t].unwrap() - when).abs() < 1e-9)
                    .unwrap()
            })
            .collect();
        let mean = rows.iter().map(|r| r[nees].unwrap()).sum::<f64>() / runs as f64;
        let b = mean_bounds(dof, runs as usize, 0.99).unwrap();
        assert!(
            b.contains(mean),
            "{model} at t = {when}: mean NEES {mean} outside {b:?}"
        );
        for st in &states {
            let (x, xt, sg) = (
                col(h, st),
                col(h, &format!("true_{st}")),
                col(h, &format!("sigma_{st}")),
            );
            let z2 = rows
                .iter()
                .map(|r| ((r[x].unwrap() - r[xt].unwrap()) / r[sg].unwrap()).powi(2))
                .sum::<f64>()
                / runs as f64;
            let b1 = mean_bounds(1, runs as usize, 0.999).unwrap();
            assert!(
                b1.contains(z2),
                "{model} {st} at t = {when}: mean (e/σ)² {z2} outside {b1:?}"
            );
        }
    }
}

#[test]
fn crane_errors_are_consistent_with_the_printed_sigma() {
    check_consistency("crane", 3, "30", &[5.0, 15.0, 29.99]);
}

#[test]
fn crane_stationary_errors_are_consistent_with_the_printed_sigma() {
    check_consistency("crane-stationary", 1, "30", &[5.0, 15.0, 29.99]);
}

/// Simulated on the model's own process, the speed a random walk of the declared σ.
#[test]
fn crane_constant_velocity_errors_are_consistent_with_the_printed_sigma() {
    check_consistency("crane-constant-velocity", 2, "30", &[5.0, 15.0, 29.99]);
}

/// The mounting angle enters the process; the ranges and the compass are one sample.
#[test]
fn car_mounted_errors_are_consistent_with_the_printed_sigma() {
    check_consistency("car-mounted", 7, "20", &[10.0, 19.99]);
}

#[test]
fn car_gyro_errors_are_consistent_with_the_printed_sigma() {
    check_consistency("car-gyro", 8, "20", &[10.0, 19.99]);
}

/// The error-state AHRS: the NEES of its own error (Log(q̂⁻¹ q), b − b̂) against its 6×6 P, and
/// the Euler-angle σ it prints.
#[test]
fn ahrs_errors_are_consistent_with_the_printed_sigma() {
    check_consistency("ahrs", 6, "10", &[2.0, 9.99]);
}

/// The strapdown INS, each run started with an initial error drawn from its P₀ (through
/// `--set x0.…`), as a consistent filter's start must be; the biases the simulator draws from
/// their stationary distribution, which is P₀'s bias block.
#[test]
fn strapdown_errors_are_consistent_with_the_printed_sigma() {
    ins_consistency("strapdown", 15, &[]);
}

/// The lever-arm INS as the strapdown one, its lever arm estimate started from the true lever
/// arm plus an error drawn from its P₀ as well.
#[test]
fn lever_arm_errors_are_consistent_with_the_printed_sigma() {
    ins_consistency(
        "lever-arm",
        18,
        &[("lx", "lever"), ("ly", "lever"), ("lz", "lever")],
    );
}

/// The tightly coupled INS on raw pseudoranges (one row per satellite, the NEES at an instant
/// taken at its first row), its clock estimate started from the true clock plus an error drawn
/// from its P₀ as well.
#[test]
fn tight_errors_are_consistent_with_the_printed_sigma() {
    ins_consistency(
        "tight",
        17,
        &[("clock_b", "clock_b"), ("clock_d", "clock_d")],
    );
}

/// Monte Carlo of an INS over 24 seeded 20 s runs, each started with an initial error drawn
/// from P₀ (`--set x0.…`); `more`: the states beyond the strapdown 15 (the lever arm, the
/// clock) with their `sigma0` keys, each started off its true value (its `true_` column, the
/// default `x0`) by an error drawn with that σ.
fn ins_consistency(model: &str, dof: usize, more: &[(&str, &str)]) {
    use rand::{Rng, SeedableRng};
    use rand_distr::StandardNormal;
    let dir = tempfile::tempdir().unwrap();
    let defaults = ok(&["run", model, "--print-config"]);
    let default = |section: &str, key: &str| -> f64 {
        let table: toml::Table = toml::from_str(&defaults).unwrap();
        table[section][key].as_float().unwrap()
    };
    let mut rng = rand::rngs::StdRng::seed_from_u64(99);
    let runs = 24;
    let (radius, sp, sv) = (
        6.37e6,
        default("sigma0", "position"),
        default("sigma0", "velocity"),
    );
    let (tilt, heading) = (default("sigma0", "tilt"), default("sigma0", "heading"));
    let mut nees_at: Vec<Vec<f64>> = vec![Vec::new(); 2];
    for seed in 1..=runs {
        let mut g = || rng.sample::<f64, _>(StandardNormal);
        let lat = default("x0", "lat");
        let sets = [
            format!("x0.lat={}", lat + sp * g() / radius),
            format!(
                "x0.lon={}",
                default("x0", "lon") + sp * g() / (radius * lat.cos())
            ),
            format!("x0.h={}", default("x0", "h") + sp * g()),
            format!("x0.vn={}", sv * g()),
            format!("x0.ve={}", sv * g()),
            format!("x0.vd={}", sv * g()),
            format!("x0.roll={}", default("x0", "roll") + tilt * g()),
            format!("x0.pitch={}", default("x0", "pitch") + tilt * g()),
            format!("x0.yaw={}", default("x0", "yaw") + heading * g()),
        ];
        let mut sets = sets.to_vec();
        for (l, sigma) in more {
            let start = default("x0", l) + default("sigma0", sigma) * g();
            sets.push(format!("x0.{l}={start}"));
        }
        let mut extra: Vec<&str> = Vec::new();
        for s in &sets {
            extra.push("--set");
            extra.push(s);
        }
        let (h, rows) = read(&sim_run(dir.path(), model, seed, "20", &extra));
        for (l, _) in more {
            // The default start is the simulated value, so the drawn one is off the truth.
            let truth = rows[0][col(&h, &format!("true_{l}"))].unwrap();
            assert_eq!(truth, default("x0", l));
        }
        let (t, nees) = (col(&h, "t"), col(&h, "nees"));
        for (i, when) in [10.0, 19.99].iter().enumerate() {
            let row = rows
                .iter()
                .find(|r| (r[t].unwrap() - when).abs() < 1e-9)
                .unwrap();
            nees_at[i].push(row[nees].unwrap());
        }
    }
    let b = mean_bounds(dof, runs as usize, 0.99).unwrap();
    for (i, v) in nees_at.iter().enumerate() {
        let mean = v.iter().sum::<f64>() / v.len() as f64;
        println!(
            "{model} instant {i}: mean NEES {mean:.2} over {runs} runs, bounds [{:.2}, {:.2}]",
            b.lower, b.upper
        );
        assert!(
            b.contains(mean),
            "{model} instant {i}: mean NEES {mean} outside {b:?}"
        );
    }
}

/// Several rows share an epoch (one per satellite); the NEES is taken at each epoch's first.
#[test]
fn gnss_pv_errors_are_consistent_with_the_printed_sigma() {
    check_consistency("gnss-pv", 8, "120", &[30.0, 119.0]);
}

#[test]
fn the_summary_reports_errors_and_consistency() {
    let dir = tempfile::tempdir().unwrap();
    let data = dir.path().join("d.csv");
    ok(&[
        "simulate",
        "crane",
        "--duration",
        "20",
        "--seed",
        "4",
        "-o",
        s(&data),
    ]);
    let text = ok(&["run", "crane", "-i", s(&data)]);
    assert!(
        text.contains("crane: 2000 rows used, t = 0.000 … 19.990 s, 0 rows skipped"),
        "{text}"
    );
    assert!(text.contains("range          200 samples"), "{text}");
    assert!(text.contains("NEES (dof 3)"), "{text}");
    for st in ["d", "v", "b"] {
        assert!(text.contains(&format!("\n  {st:<8} ")), "{text}");
    }
    // Without truth there is no error table.
    let no_truth = dir.path().join("n.csv");
    let (h, rows) = read(&data);
    let keep = 3;
    let mut csv = h[..keep].join(",") + "\n";
    for r in &rows {
        let cells: Vec<String> = r[..keep]
            .iter()
            .map(|c| c.map_or(String::new(), |v| format!("{v}")))
            .collect();
        csv += &(cells.join(",") + "\n");
    }
    std::fs::write(&no_truth, csv).unwrap();
    let text = ok(&["run", "crane", "-i", s(&no_truth)]);
    assert!(!text.contains("NEES"), "{text}");
    assert!(text.contains("mean NIS"), "{text}");
}

/// The output carries the input's columns unchanged, so `run` over its own output writes the
/// same file again, byte for byte.
#[test]
fn the_output_round_trips_through_run() {
    let dir = tempfile::tempdir().unwrap();
    for model in [
        "crane-stationary",
        "crane-constant-velocity",
        "crane",
        "crane-four-state",
        "car-both",
        "car-mounted",
        "gnss-pv",
        "strapdown",
        "lever-arm",
        "tight",
        "ahrs",
    ] {
        let first = sim_run(dir.path(), model, 3, "8", &[]);
        let second = dir.path().join(format!("{model}.again.csv"));
        ok(&["run", model, "-i", s(&first), "-o", s(&second)]);
        let (a, b) = (
            std::fs::read(&first).unwrap(),
            std::fs::read(&second).unwrap(),
        );
        assert!(a == b, "{model}: the second run's output differs");
        // And the input columns in it are the simulated data, unchanged.
        let data = std::fs::read_to_string(dir.path().join(format!("{model}-3.csv"))).unwrap();
        let (h, rows) = read(&first);
        let dh: Vec<&str> = data.lines().next().unwrap().split(',').collect();
        assert_eq!(&h[..dh.len()], &dh[..]);
        assert_eq!(rows.len(), data.lines().count() - 1);
    }
}

#[test]
fn multi_rate_rows_have_nis_only_with_a_sample() {
    let dir = tempfile::tempdir().unwrap();
    let out = sim_run(dir.path(), "crane-four-state", 2, "5", &[]);
    let (h, rows) = read(&out);
    let (range, nis, rej, nis_f) = (
        col(&h, "range"),
        col(&h, "nis_range"),
        col(&h, "rejected_range"),
        col(&h, "nis_accelerometer"),
    );
    let mut updates = 0;
    for r in &rows {
        assert_eq!(r[range].is_some(), r[nis].is_some());
        assert_eq!(r[range].is_some(), r[rej].is_some());
        assert!(r[nis_f].is_some());
        updates += usize::from(r[range].is_some());
    }
    assert_eq!(updates, 50);
}

/// With a gate of probability P a sample is rejected exactly when its NIS exceeds the χ²(dim)
/// quantile at P.
#[test]
fn the_gate_rejects_exactly_above_the_chi2_quantile() {
    let dir = tempfile::tempdir().unwrap();
    let out = sim_run(dir.path(), "car-both", 1, "10", &["--gate", "0.6"]);
    let (h, rows) = read(&out);
    for (sensor, dim) in [("ranges", 4), ("heading", 1)] {
        let threshold = chi2::quantile(dim, 0.6).unwrap();
        let (n, r) = (
            col(&h, &format!("nis_{sensor}")),
            col(&h, &format!("rejected_{sensor}")),
        );
        let mut rejected = 0;
        for row in rows.iter().filter(|row| row[n].is_some()) {
            let above = row[n].unwrap() > threshold;
            assert_eq!(row[r] == Some(1.0), above, "{sensor}: {row:?}");
            rejected += usize::from(above);
        }
        assert!(rejected > 0, "{sensor}: a 60% gate rejects some samples");
    }
}

#[test]
fn tuning_comes_from_the_printed_defaults_a_file_and_flags() {
    let (dir, data) = simulated("crane", "10");
    let defaults = ok(&["run", "crane", "--print-config"]);
    assert!(
        defaults.contains("[r]\n# measurement σ of range (m)\nrange = 0.05\n"),
        "{defaults}"
    );
    let config = dir.path().join("t.toml");
    std::fs::write(&config, &defaults).unwrap();
    let run = |extra: &[&str], name: &str| {
        let out = dir.path().join(name);
        let mut args = vec!["run", "crane", "-i", s(&data), "-o", s(&out)];
        args.extend(extra);
        ok(&args);
        std::fs::read(&out).unwrap()
    };
    let plain = run(&[], "a.csv");
    assert_eq!(
        plain,
        run(&["--config", s(&config)], "b.csv"),
        "the printed defaults are the defaults"
    );
    // A larger laser σ makes the distance less certain.
    let wide = run(&["--set", "r.range=0.5"], "c.csv");
    assert_ne!(plain, wide);
    let (h, rows_a) = read(&dir.path().join("a.csv"));
    let (_, rows_c) = read(&dir.path().join("c.csv"));
    let sd = col(&h, "sigma_d");
    let last = rows_a.len() - 1;
    assert!(rows_c[last][sd].unwrap() > 2.0 * rows_a[last][sd].unwrap());
    // A flag overrides the file.
    std::fs::write(&config, defaults.replace("range = 0.05", "range = 0.5")).unwrap();
    assert_eq!(wide, run(&["--config", s(&config)], "d.csv"));
    assert_eq!(
        plain,
        run(&["--config", s(&config), "--set", "r.range=0.05"], "e.csv")
    );
}

/// A log of `model` simulated for `duration` s, `d.csv` in a new temporary folder.
fn simulated(model: &str, duration: &str) -> (tempfile::TempDir, PathBuf) {
    let dir = tempfile::tempdir().unwrap();
    let data = dir.path().join("d.csv");
    ok(&["simulate", model, "--duration", duration, "-o", s(&data)]);
    (dir, data)
}

#[test]
fn plot_writes_an_svg() {
    let (dir, data) = simulated("crane", "5");
    let svg = dir.path().join("p.svg");
    ok(&["run", "crane", "-i", s(&data), "--plot", s(&svg)]);
    let text = std::fs::read_to_string(&svg).unwrap();
    assert!(text.contains("<svg"));
    assert!(
        text.contains("±3σ") || text.contains("3σ"),
        "the bounds are in the legend"
    );
}

#[test]
fn estimates_to_standard_output_keep_the_summary_off_it() {
    let (_dir, data) = simulated("crane", "2");
    let out = estimator(&["run", "crane", "-i", s(&data), "-o", "-"]);
    assert!(out.status.success());
    let text = String::from_utf8(out.stdout).unwrap();
    assert!(
        text.starts_with("t,f,range,true_d,true_v,true_b,d,v,b,sigma_d"),
        "{text}"
    );
    assert_eq!(text.lines().count(), 201);
    assert!(String::from_utf8(out.stderr).unwrap().contains("rows used"));
}

/// Off a terminal (here, a pipe) there is no progress bar: standard error stays empty.
#[test]
fn no_progress_bar_off_a_terminal() {
    let (dir, data) = simulated("car-gyro", "30");
    let out = dir.path().join("o.csv");
    let o = estimator(&["run", "car-gyro", "-i", s(&data), "-o", s(&out)]);
    assert!(o.status.success());
    assert!(
        o.stderr.is_empty(),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    assert!(!o.stdout.contains(&b'\r') && !o.stdout.contains(&0x1b));
}

/// On two figures of eight the lever-arm INS, started 0.3 m off in every component, calibrates
/// the horizontal lever arm to centimetres while the vertical one, turned only by the small
/// roll and pitch, stays uncertain; the summary reports the last estimate and its σ.
#[test]
fn lever_arm_calibrates_the_horizontal_lever_arm() {
    let dir = tempfile::tempdir().unwrap();
    let data = dir.path().join("d.csv");
    let out = dir.path().join("o.csv");
    ok(&[
        "simulate",
        "lever-arm",
        "--duration",
        "130",
        "--seed",
        "7",
        "-o",
        s(&data),
    ]);
    let (h, rows) = read(&data);
    let truth: Vec<f64> = ["lx", "ly", "lz"]
        .iter()
        .map(|l| rows[0][col(&h, &format!("true_{l}"))].unwrap())
        .collect();
    let sets: Vec<String> = ["lx", "ly", "lz"]
        .iter()
        .zip(&truth)
        .zip([0.3, -0.3, 0.3])
        .map(|((l, t), off)| format!("x0.{l}={}", t + off))
        .collect();
    let mut args = vec!["run", "lever-arm", "-i", s(&data), "-o", s(&out)];
    for set in &sets {
        args.extend(["--set", set.as_str()]);
    }
    let text = ok(&args);
    let (h, rows) = read(&out);
    let last = rows.last().unwrap();
    let get = |c: &str| last[col(&h, c)].unwrap();
    let sigma: Vec<f64> = ["lx", "ly", "lz"]
        .iter()
        .map(|l| get(&format!("sigma_{l}")))
        .collect();
    for (i, l) in ["lx", "ly"].iter().enumerate() {
        let e = get(l) - truth[i];
        assert!(e.abs() < 3.0 * sigma[i], "{l}: error {e}, σ {}", sigma[i]);
        assert!(sigma[i] < 0.04, "{l}: σ {}", sigma[i]);
    }
    assert!(sigma[2] > 3.0 * sigma[0].max(sigma[1]), "{sigma:?}");
    let line = format!(
        "estimated lever arm (body frame, IMU to antenna): lx = {:.4} ± {:.4} m, ly = {:.4} ± \
         {:.4} m, lz = {:.4} ± {:.4} m",
        get("lx"),
        sigma[0],
        get("ly"),
        sigma[1],
        get("lz"),
        sigma[2]
    );
    assert!(text.contains(&line), "{text}");
}

// ---------------------------------------------------------------------------------------------
// `estimator ahrs` on the twelve BROAD trials and on bad input.
// ---------------------------------------------------------------------------------------------

/// The BROAD trials beside the checkout (`../shared/data/ahrs/broad-NN/`), or `None` with a
/// notice when the shared data is absent.
fn broad_dir() -> Option<PathBuf> {
    let d = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../shared/data/ahrs");
    if d.join("broad-01/trial.csv").is_file() {
        Some(d)
    } else {
        eprintln!(
            "SKIPPED: {} not found; the BROAD cases did not run",
            d.display()
        );
        None
    }
}

/// The published total RMSE with the all-trial (TAGP) parameters of `algorithm` (Madgwick or
/// Mahony), read from the trial README's results table (the `| algorithm | total | … |` row).
fn published_total(readme: &str, algorithm: &str) -> f64 {
    let prefix = format!("| {algorithm} | total |");
    let row = readme
        .lines()
        .find(|l| l.starts_with(&prefix))
        .unwrap_or_else(|| panic!("no {prefix:?} row in the README"));
    row.split('|').nth(3).unwrap().trim().parse().unwrap()
}

fn workspace_file(p: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..").join(p)
}

/// Every BROAD trial given, through the command with the committed settings
/// (`examples/ahrs.toml`, one setting for all): the total RMSE must be below the better of the
/// published Madgwick and Mahony figures (TAGP parameters) of that trial's README, except on
/// the two trials README.md explains (02, 06), where it must be below the worse of the two;
/// and the JSON has the keys the issue names with counts that add up.
#[test]
fn ahrs_on_the_broad_trials_beats_madgwick_and_mahony() {
    let Some(dir) = broad_dir() else { return };
    let config = workspace_file("examples/ahrs.toml");
    // Trials where the filter does not beat the better published figure with the one default
    // setting; README.md's Real-data section gives the figures and the reason.
    let not_beaten = ["02", "06"];
    let mut table = Vec::new();
    for t in [
        "01", "02", "06", "10", "15", "21", "24", "26", "28", "29", "32", "35",
    ] {
        let trial = dir.join(format!("broad-{t}"));
        let readme = std::fs::read_to_string(trial.join("README.md")).unwrap();
        let (madgwick, mahony) = (
            published_total(&readme, "Madgwick"),
            published_total(&readme, "Mahony"),
        );
        let best = madgwick.min(mahony);
        let out = ok(&[
            "ahrs",
            s(&trial.join("trial.csv")),
            "--json",
            "--config",
            s(&config),
        ]);
        let v: serde_json::Value = serde_json::from_str(&out).unwrap();
        let total = v["total_rmse_deg"].as_f64().unwrap();
        let heading = v["heading_rmse_deg"].as_f64().unwrap();
        let inclination = v["inclination_rmse_deg"].as_f64().unwrap();
        // The split of the metric: each part at most the total.
        assert!(
            heading <= total + 1e-9 && inclination <= total + 1e-9,
            "{t}: {v}"
        );
        let samples = v["samples"].as_u64().unwrap();
        let fused = v["mag_accepted"].as_u64().unwrap()
            + v["mag_rejected"].as_u64().unwrap()
            + v["mag_repeats"].as_u64().unwrap();
        assert_eq!(
            fused,
            samples - 1,
            "{t}: every magnetometer reading is counted"
        );
        assert!(v["warnings"].is_array());
        table.push((t, total, best));
        if not_beaten.contains(&t) {
            eprintln!("{t}: {total:.3}° (best published {best:.3}°), not beaten: see README.md");
            let worse = madgwick.max(mahony);
            assert!(
                total < worse,
                "{t}: total {total:.3}° not below {worse:.3}°"
            );
        } else {
            assert!(total < best, "{t}: total {total:.3}° not below {best:.3}°");
        }
    }
    let mean = table.iter().map(|r| r.1).sum::<f64>() / table.len() as f64;
    eprintln!("mean total RMSE {mean:.3}° over {} trials", table.len());
}

/// The committed settings file is the library's defaults, key for key, and `--print-config`
/// prints the same values.
#[test]
fn ahrs_committed_config_is_the_defaults() {
    let text = std::fs::read_to_string(workspace_file("examples/ahrs.toml")).unwrap();
    let file: toml::Table = toml::from_str(&text).unwrap();
    let printed: toml::Table = toml::from_str(&ok(&["ahrs", "--print-config"])).unwrap();
    assert_eq!(file, printed);
}

/// A trial without truth columns: the run summary, no error figure; `-o` writes one row per
/// sample with unit quaternions; a misspelt key names itself and the valid ones; bad input is
/// an error at its file, line and column, never a panic.
#[test]
fn ahrs_input_and_errors() {
    let dir = tempfile::tempdir().unwrap();
    // A short log of one's own: 2 s at 100 Hz, level, at rest, north-facing field; the time
    // step is irregular (0.01 and 0.012 s alternately).
    let mut csv = String::from("t,gyr_x,gyr_y,gyr_z,acc_x,acc_y,acc_z,mag_x,mag_y,mag_z\n");
    let mut t = 0.0;
    for k in 0..200 {
        csv += &format!("{t},0.001,-0.002,0.0005,0.01,0.02,9.81,0.3,20.0,-40.0\n");
        t += if k % 2 == 0 { 0.01 } else { 0.012 };
    }
    let log = dir.path().join("log.csv");
    std::fs::write(&log, &csv).unwrap();
    let out_csv = dir.path().join("q.csv");
    let text = ok(&["ahrs", s(&log), "-o", s(&out_csv)]);
    assert!(text.contains("no truth columns"), "{text}");
    assert!(!text.contains("RMSE"), "{text}");
    let v: serde_json::Value = serde_json::from_str(&ok(&["ahrs", s(&log), "--json"])).unwrap();
    assert!(v.get("total_rmse_deg").is_none());
    assert_eq!(v["samples"], 200);
    let (header, rows) = read(&out_csv);
    assert_eq!(header[..5], ["t", "q_w", "q_x", "q_y", "q_z"]);
    assert_eq!(rows.len(), 200);
    for r in &rows {
        let n: f64 = r[1..5].iter().map(|c| c.unwrap().powi(2)).sum();
        assert!((n - 1.0).abs() < 1e-9);
    }

    let bad = |name: &str, body: &str, expect: &str| {
        let p = dir.path().join(name);
        std::fs::write(&p, body).unwrap();
        let out = estimator(&["ahrs", s(&p)]);
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "{name}: {err}");
        assert!(err.contains(expect), "{name}: expected {expect:?} in {err}");
    };
    let head = "t,gyr_x,gyr_y,gyr_z,acc_x,acc_y,acc_z,mag_x,mag_y,mag_z\n";
    let row = "0,0,0,0,0,0,9.8,0,20,-40\n";
    bad(
        "cell.csv",
        &format!("{head}{row}0.01,0,abc,0,0,0,9.8,0,20,-40\n"),
        "cell.csv:3:8: gyr_y: \"abc\" is not a number",
    );
    bad(
        "back.csv",
        &format!("{head}{row}0.01,0,0,0,0,0,9.8,0,20,-40\n0.005,0,0,0,0,0,9.8,0,20,-40\n"),
        "back.csv:4:1: t = 0.005 goes back in time",
    );
    bad(
        "extreme.csv",
        &format!("{head}{row}0.01,0,0,0,0,0,9.8,1e300,20,-40\n"),
        "extreme.csv:3:20: mag_x = 1e300: not a plausible reading",
    );
    bad(
        "header.csv",
        "time,gyr_x\n0,0\n",
        "header.csv:1:1: header field 1 is \"time\", expected \"t\"",
    );
    bad(
        "short.csv",
        &format!("{head}0,0,0,0\n"),
        "short.csv:2: 4 fields, expected the header's 10",
    );
    // A file that parses but gives the filter nothing to start from: the row it stopped at.
    bad(
        "zero.csv",
        &format!("{head}0,0,0,0,0,0,9.8,0,0,0\n{row}"),
        "zero.csv: the filter stopped at data row 1 (t = 0 s): invalid first",
    );
    let out = estimator(&["ahrs", s(&dir.path().join("missing.csv"))]);
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stderr).contains("missing.csv"));

    let cfg = dir.path().join("bad.toml");
    std::fs::write(&cfg, "accel_std = 0.4\nmag_sdt = 0.7\n").unwrap();
    let out = estimator(&["ahrs", s(&log), "--config", s(&cfg)]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(
        err.contains("bad.toml:2:1") && err.contains("mag_sdt") && err.contains("mag_std"),
        "{err}"
    );
    std::fs::write(&cfg, "accel_std = -1\n").unwrap();
    let out = estimator(&["ahrs", s(&log), "--config", s(&cfg)]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("accel_std") && err.contains("positive"),
        "{err}"
    );
}
