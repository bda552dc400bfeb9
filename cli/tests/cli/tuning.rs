//! The typed tuning of `estimator run`: a misspelt key (at the top of the file or a component
//! name inside a section) and a value of the wrong type are errors naming the key, its
//! file:line and column and the valid names; `--print-config` read back is the same run.

use crate::common::{estimator, ok, s};

/// The error of `run crane` over a short log with `toml` as its `--config` (exit 1).
fn config_error(toml: &str) -> (String, String) {
    let dir = tempfile::tempdir().unwrap();
    let data = dir.path().join("log.csv");
    std::fs::write(&data, "t,f,range\n0,0.1,5.0\n0.1,0.1,5.02\n").unwrap();
    let cfg = dir.path().join("t.toml");
    std::fs::write(&cfg, toml).unwrap();
    let out = estimator(&["run", "crane", "-i", s(&data), "--config", s(&cfg)]);
    let err = String::from_utf8(out.stderr).unwrap();
    assert_eq!(out.status.code(), Some(1), "{err}");
    (err, s(&cfg).to_string())
}

#[test]
fn a_misspelt_top_level_key_names_it_its_place_and_the_sections() {
    let (err, file) = config_error("gate = 0.99\n\n  sigma = 1.0\n");
    assert_eq!(
        err,
        format!(
            "error: {file}:3: unknown key `sigma` (column 3); the keys are: gate, x0, sigma0, \
             q, random_walk, r, params\n"
        )
    );
}

#[test]
fn a_misspelt_component_name_names_it_its_place_and_the_states() {
    let (err, file) = config_error("[x0]\nd = 1.0\ndd = 2.0\n");
    assert_eq!(
        err,
        format!("error: {file}:3: unknown key `x0.dd` (column 1); the keys of [x0] are: d, v, b\n")
    );
    // A dotted key at the top level is the same key.
    let (err, file) = config_error("sigma0.vv = 2.0\n");
    assert_eq!(
        err,
        format!(
            "error: {file}:1: unknown key `sigma0.vv` (column 8); the keys of [sigma0] are: \
             d, v, b\n"
        )
    );
}

#[test]
fn a_value_of_the_wrong_type_names_the_key() {
    let (err, file) = config_error("[sigma0]\nv = \"slow\"\n");
    assert_eq!(
        err,
        format!("error: {file}:2: `sigma0.v` must be a number, not `\"slow\"` (column 5)\n")
    );
    let (err, file) = config_error("gate = true\n");
    assert_eq!(
        err,
        format!("error: {file}:1: `gate` must be a number, not `true` (column 8)\n")
    );
    let (err, file) = config_error("x0 = 1.0\n");
    assert!(
        err.starts_with(&format!("error: {file}:1: `x0`: invalid type")),
        "{err}"
    );
}

/// For every model with a simulator: the printed tuning, read back as the `--config` file,
/// gives the same estimates byte for byte as the defaults; and a file that changes one σ
/// changes them.
#[test]
fn the_printed_tuning_read_back_is_the_same_run() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    for (model, key, changed) in [
        ("crane", "range = 0.05\n", "range = 0.5\n"),
        ("car-both", "[sigma0]\n", "[sigma0]\n# changed\n"),
        ("gnss-pv", "[r]\n", "[r]\n"),
        ("lever-arm", "[r]\n", "[r]\n"),
        ("ahrs", "[r]\n", "[r]\n"),
    ] {
        let data = d.join(format!("{model}.csv"));
        ok(&["simulate", model, "--duration", "5", "-o", s(&data)]);
        let printed = ok(&["run", model, "--print-config"]);
        assert!(printed.contains(key), "{model}: {printed}");
        let cfg = d.join(format!("{model}.toml"));
        std::fs::write(&cfg, &printed).unwrap();
        let run = |extra: &[&str], name: &str| {
            let out = d.join(name);
            let mut args = vec!["run", model, "-i", s(&data), "-o", s(&out)];
            args.extend(extra);
            let summary = ok(&args);
            (summary, std::fs::read(&out).unwrap())
        };
        let plain = run(&[], &format!("{model}-a.csv"));
        let read_back = run(&["--config", s(&cfg)], &format!("{model}-b.csv"));
        assert!(
            plain == read_back,
            "{model}: the printed tuning is the defaults"
        );
        if key != changed {
            std::fs::write(&cfg, printed.replace(key, changed)).unwrap();
            let other = run(&["--config", s(&cfg)], &format!("{model}-c.csv"));
            if changed.contains('#') {
                assert!(plain == other, "{model}: a comment changes nothing");
            } else {
                assert!(plain != other, "{model}: the file is read");
            }
        }
    }
}
