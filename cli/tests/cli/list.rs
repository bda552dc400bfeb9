//! `estimator list`, end to end.

use crate::common::estimator;

fn models() -> Vec<serde_json::Value> {
    let out = estimator(&["list", "--json"]);
    assert!(out.status.success());
    serde_json::from_slice(&out.stdout).expect("list --json prints JSON")
}

fn names(v: &serde_json::Value) -> Vec<String> {
    v.as_array()
        .unwrap()
        .iter()
        .map(|x| x["name"].as_str().unwrap().to_string())
        .collect()
}

#[test]
fn json_lists_the_required_models_with_their_states() {
    let models = models();
    let all: Vec<&str> = models.iter().map(|m| m["name"].as_str().unwrap()).collect();
    for name in [
        "crane-stationary",
        "crane-constant-velocity",
        "crane",
        "car-compass",
        "car-gyro",
        "car-both",
        "car-mounted",
        "lever-arm",
        "tight",
    ] {
        assert!(all.contains(&name), "{name} missing from {all:?}");
    }
    let crane = models.iter().find(|m| m["name"] == "crane").unwrap();
    assert_eq!(names(&crane["states"]), ["d", "v", "b"]);
    assert_eq!(names(&crane["inputs"]), ["f"]);
    assert_eq!(crane["measurements"][0]["function"], "range");
    let mounted = models.iter().find(|m| m["name"] == "car-mounted").unwrap();
    assert_eq!(
        names(&mounted["measurements"][0]["columns"]),
        ["d1", "d2", "d3", "d4", "heading"]
    );
    let lever = models.iter().find(|m| m["name"] == "lever-arm").unwrap();
    assert_eq!(lever["states"].as_array().unwrap().len(), 18);
    assert_eq!(names(&lever["states"])[15..], ["lx", "ly", "lz"]);
    let tight = models.iter().find(|m| m["name"] == "tight").unwrap();
    assert_eq!(tight["states"].as_array().unwrap().len(), 17);
    assert_eq!(names(&tight["states"])[15..], ["clock_b", "clock_d"]);
    assert_eq!(names(&tight["measurements"][0]["columns"]), ["pseudorange"]);
    let gyro = models.iter().find(|m| m["name"] == "car-gyro").unwrap();
    assert_eq!(gyro["states"].as_array().unwrap().len(), 8);
    assert_eq!(
        names(&gyro["measurements"][0]["columns"]),
        ["d1", "d2", "d3", "d4"]
    );
}

#[test]
fn the_table_shows_every_model_of_the_json() {
    let out = estimator(&["list"]);
    assert!(out.status.success());
    let text = String::from_utf8(out.stdout).unwrap();
    for m in models() {
        let name = m["name"].as_str().unwrap();
        assert!(
            text.contains(&format!("{name}: ")),
            "{name} not in the table"
        );
        for s in names(&m["states"]) {
            assert!(
                text.contains(&format!("{s} [")),
                "state {s} of {name} not shown"
            );
        }
    }
}

/// Every column of a model's log and of `run`'s output is distinct, so a log names each
/// quantity once and the output reads back.
#[test]
fn column_names_are_unique_per_model() {
    for m in models() {
        let mut cols = vec!["t".to_string()];
        cols.extend(names(&m["inputs"]));
        for s in m["measurements"].as_array().unwrap() {
            cols.extend(names(&s["columns"]));
            cols.push(format!("nis_{}", s["function"].as_str().unwrap()));
            cols.push(format!("rejected_{}", s["function"].as_str().unwrap()));
        }
        for s in names(&m["states"]) {
            cols.push(format!("sigma_{s}"));
            cols.push(format!("true_{s}"));
            cols.push(s);
        }
        let mut sorted = cols.clone();
        sorted.sort();
        sorted.dedup();
        assert_eq!(sorted.len(), cols.len(), "{}: {cols:?}", m["name"]);
    }
}
