//! `estimator explain`, end to end: the listing, LaTeX, JSON, and `--at` checked against
//! central finite differences of the values it prints at nearby points.

use crate::common::estimator;

use rand::{Rng, SeedableRng};
use serde_json::{json, Value};

fn stdout_json(args: &[&str]) -> Value {
    let out = estimator(args);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).unwrap()
}

fn model_names() -> Vec<String> {
    stdout_json(&["list", "--json"])
        .as_array()
        .unwrap()
        .iter()
        .map(|m| m["name"].as_str().unwrap().to_string())
        .collect()
}

#[test]
fn text_shows_sizes_patterns_and_entries() {
    let out = estimator(&["explain", "crane"]);
    assert!(out.status.success());
    let text = String::from_utf8(out.stdout).unwrap();
    assert!(text.contains("F = ∂f(x, u)/∂x: 3×3, 5 nonzeros"), "{text}");
    assert!(text.contains("  1c.\n  .1c\n  ..1\n"), "{text}");
    assert!(text.contains("∂v/∂b = -dt"), "{text}");
    assert!(text.contains("G = ∂f(x, u)/∂u: 3×1"), "{text}");
    assert!(text.contains("H = ∂range(x)/∂x: 1×3, 1 nonzeros"), "{text}");
    // The tuning defaults are part of the explanation.
    assert!(text.contains("[sigma0]"), "{text}");
}

/// The mounted car's process takes the mounting angle; the stationary crane takes nothing.
#[test]
fn text_names_the_parameters() {
    let text = |m: &str| String::from_utf8(estimator(&["explain", m]).stdout).unwrap();
    let mounted = text("car-mounted");
    assert!(
        mounted.contains("params:   dt, alpha, stations\n"),
        "{mounted}"
    );
    assert!(mounted.contains("process step(dt, alpha)"), "{mounted}");
    assert!(
        mounted.contains("H = ∂ranges_and_heading(x)/∂x: 5×7"),
        "{mounted}"
    );
    let stationary = text("crane-stationary");
    assert!(stationary.contains("params:   (none)\n"), "{stationary}");
    assert!(
        stationary.contains("F = ∂f(x, u)/∂x: 1×1, 1 nonzeros"),
        "{stationary}"
    );
}

#[test]
fn latex_has_a_matrix_per_jacobian() {
    let out = estimator(&["explain", "car-both", "--latex"]);
    assert!(out.status.success());
    let text = String::from_utf8(out.stdout).unwrap();
    // F, G, H of the ranges, H of the heading, H of ranges and heading.
    let matrices = text.matches("\\begin{bmatrix}").count();
    assert!(matrices >= 4, "{matrices} matrices");
    assert!(text.contains("\\theta^+ &="), "{text}");
}

/// The JSON's pattern agrees with its entries for every Jacobian of every model.
#[test]
fn json_patterns_match_the_entries() {
    for name in model_names() {
        let v = stdout_json(&["explain", &name, "--json"]);
        for f in v["functions"].as_array().unwrap() {
            for j in f["jacobians"].as_array().unwrap() {
                let (rows, cols) = (j["rows"].as_u64().unwrap(), j["cols"].as_u64().unwrap());
                let pattern: Vec<&str> = j["pattern"]
                    .as_array()
                    .unwrap()
                    .iter()
                    .map(|l| l.as_str().unwrap())
                    .collect();
                assert_eq!(pattern.len() as u64, rows);
                let zeros: usize = pattern.iter().map(|l| l.matches('.').count()).sum();
                let entries = j["entries"].as_array().unwrap();
                assert_eq!(entries.len() as u64, j["nonzeros"].as_u64().unwrap());
                assert_eq!(zeros as u64, rows * cols - entries.len() as u64, "{name}");
                for e in entries {
                    let (r, c) = (e["row"].as_u64().unwrap(), e["col"].as_u64().unwrap());
                    let ch = pattern[r as usize].as_bytes()[c as usize];
                    assert_ne!(ch, b'.', "{name}: entry ({r}, {c}) is a structural zero");
                }
            }
        }
    }
}

/// Every function of every model says which value-changing rewrites it needed (the ready-made
/// models need none) and how often each rule was applied; the text lists such rewrites exactly
/// when the JSON has some.
#[test]
fn json_lists_value_changing_rewrites_and_rule_counts() {
    for name in model_names() {
        let v = stdout_json(&["explain", &name, "--json"]);
        let mut any = false;
        for f in v["functions"].as_array().unwrap() {
            let uses = f["value_changing_rules"].as_array().unwrap();
            any |= !uses.is_empty();
            for u in uses {
                for key in ["rule", "rewrite", "changes", "input", "place"] {
                    assert!(u[key].is_string(), "{name}: {u}");
                }
            }
            let counts = f["rules_applied"].as_object().unwrap();
            assert!(counts.values().all(|n| n.as_u64().unwrap() > 0), "{name}");
            for rule in ["div_self", "div_zero", "div_cancel"] {
                assert!(
                    counts.get(rule).is_none() || !uses.is_empty(),
                    "{name}: {rule} applied but not listed"
                );
            }
        }
        assert!(
            !any,
            "{name}: a ready-made model needs a value-changing rewrite"
        );
        let text = String::from_utf8(estimator(&["explain", &name]).stdout).unwrap();
        assert_eq!(text.contains("value-changing rewrites"), any, "{name}");
    }
    // The crane's step, counted.
    let v = stdout_json(&["explain", "crane", "--json"]);
    assert_eq!(
        v["functions"][0]["rules_applied"],
        json!({"fold": 5, "add_zero": 6, "mul_one": 2, "mul_minus_one": 1})
    );
}

/// A point of `model` with seeded random state, input and parameters (the defaults where the
/// tuning has them).
fn point(model: &Value, rng: &mut rand::rngs::StdRng) -> Value {
    // The names of the functions' x and u (an error-state filter's differ from its log's).
    let names = |k: &str| -> Vec<String> {
        model["point"][k]
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v.as_str().unwrap().to_string())
            .collect()
    };
    let mut state = serde_json::Map::new();
    for s in names("state") {
        state.insert(s, json!(rng.gen_range(-2.0..2.0)));
    }
    let mut input = serde_json::Map::new();
    for s in names("input") {
        input.insert(s, json!(rng.gen_range(-2.0..2.0)));
    }
    let mut params = serde_json::Map::new();
    for p in model["params"].as_array().unwrap() {
        let p = p.as_str().unwrap();
        let default = model["tuning"]
            .as_array()
            .unwrap()
            .iter()
            .find(|k| k["key"] == format!("params.{p}"))
            .map(|k| k["default"].clone());
        let size = model["param_sizes"][p].as_u64().unwrap() as usize;
        let value = match (default, size) {
            (Some(d), _) => d,
            (None, 1) => json!(rng.gen_range(0.01..0.5)),
            (None, n) => json!((0..n)
                .map(|_| rng.gen_range(-5.0..5.0))
                .collect::<Vec<f64>>()),
        };
        params.insert(p.to_string(), value);
    }
    json!({"state": state, "input": input, "params": params})
}

fn at(model: &str, point: &Value, dir: &tempfile::TempDir, tag: &str) -> Value {
    let path = dir.path().join(format!("{tag}.json"));
    std::fs::write(&path, point.to_string()).unwrap();
    stdout_json(&["explain", model, "--at", path.to_str().unwrap()])
}

fn matrix(v: &Value) -> Vec<Vec<f64>> {
    v.as_array()
        .unwrap()
        .iter()
        .map(|r| {
            r.as_array()
                .unwrap()
                .iter()
                .map(|x| x.as_f64().unwrap())
                .collect()
        })
        .collect()
}

fn values(v: &Value) -> Vec<f64> {
    v.as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect()
}

/// Every printed F, G and H, column by column, against central differences of the printed
/// values at points moved by ±h in one component of the state or input.
#[test]
fn jacobians_at_a_point_match_finite_differences_of_the_values() {
    let dir = tempfile::tempdir().unwrap();
    let mut rng = rand::rngs::StdRng::seed_from_u64(11);
    let h = 1e-5;
    for name in model_names() {
        let model = stdout_json(&["explain", &name, "--json"]);
        for trial in 0..2 {
            let p = point(&model, &mut rng);
            let centre = at(&name, &p, &dir, "c");
            for (section, jac) in [("state", "F"), ("input", "G"), ("state", "H")] {
                let keys: Vec<String> = p[section].as_object().unwrap().keys().cloned().collect();
                let order: Vec<String> = if section == "state" {
                    centre["state"]
                        .as_array()
                        .unwrap()
                        .iter()
                        .map(|v| v.as_str().unwrap().into())
                        .collect()
                } else {
                    centre["input"]
                        .as_array()
                        .unwrap()
                        .iter()
                        .map(|v| v.as_str().unwrap().into())
                        .collect()
                };
                assert_eq!(keys.len(), order.len());
                for (col, key) in order.iter().enumerate() {
                    let mut plus = p.clone();
                    let mut minus = p.clone();
                    let x = p[section][key].as_f64().unwrap();
                    plus[section][key] = json!(x + h);
                    minus[section][key] = json!(x - h);
                    let (vp, vm) = (at(&name, &plus, &dir, "p"), at(&name, &minus, &dir, "m"));
                    for (k, f) in centre["functions"].as_array().unwrap().iter().enumerate() {
                        let Some(m) = f.get(jac) else { continue };
                        let m = matrix(m);
                        let (a, b) = (
                            values(&vp["functions"][k]["values"]),
                            values(&vm["functions"][k]["values"]),
                        );
                        for row in 0..m.len() {
                            let fd = (a[row] - b[row]) / (2.0 * h);
                            let tol = 1e-6 * (1.0 + fd.abs());
                            assert!(
                                (m[row][col] - fd).abs() <= tol,
                                "{name} trial {trial}: {jac}[{row}][{col}] of {} = {}, finite difference {fd}",
                                f["name"],
                                m[row][col]
                            );
                        }
                    }
                }
            }
        }
    }
}

#[test]
fn at_names_a_missing_or_an_extra_key() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("p.json");
    let path_s = path.to_str().unwrap();
    std::fs::write(
        &path,
        r#"{"state": {"d": 1, "v": 0}, "input": {"f": 0}, "params": {"dt": 0.1}}"#,
    )
    .unwrap();
    let out = estimator(&["explain", "crane", "--at", path_s]);
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8(out.stderr).unwrap();
    assert!(err.contains("missing key `b` in `state`"), "{err}");
    std::fs::write(
        &path,
        "{\"state\": {\"d\": 1, \"v\": 0, \"b\": 0},\n \"input\": {\"f\": 0},\n \"params\": {\"dt\": 0.1, \"gain\": 2}}",
    )
    .unwrap();
    let out = estimator(&["explain", "crane", "--at", path_s]);
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8(out.stderr).unwrap();
    assert!(err.contains(":3: unknown key `gain` in `params`"), "{err}");
}
