//! The example user crate `cli/examples/my_model.rs` through the library, in process: its
//! `list`, `explain`, `simulate` and `run` work on a model the program does not ship, and a
//! misspelt tuning key is a usage error.

#[path = "../../examples/my_model.rs"]
#[allow(dead_code)]
mod example;

use std::process::ExitCode;

fn cli(args: &[&str]) -> ExitCode {
    let mut all = vec!["my_model"];
    all.extend_from_slice(args);
    estimator_cli::run_with(&example::models(), all)
}

fn read(path: &std::path::Path) -> (Vec<String>, Vec<Vec<String>>) {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines();
    let header = lines.next().unwrap().split(',').map(String::from).collect();
    let rows = lines
        .map(|l| l.split(',').map(String::from).collect())
        .collect();
    (header, rows)
}

#[test]
fn the_users_model_is_listed_and_explained() {
    assert_eq!(cli(&["list"]), ExitCode::SUCCESS);
    assert_eq!(cli(&["explain", "cart"]), ExitCode::SUCCESS);
    assert_eq!(cli(&["run", "cart", "--print-config"]), ExitCode::SUCCESS);
    // Not one of the program's own models.
    assert_eq!(cli(&["explain", "crane"]), ExitCode::from(2));
}

#[test]
fn the_users_model_simulates_and_runs_to_the_truth() {
    let dir = tempfile::tempdir().unwrap();
    let data = dir.path().join("cart.csv");
    let out = dir.path().join("out.csv");
    let svg = dir.path().join("cart.svg");
    let s = |p: &std::path::Path| p.to_str().unwrap().to_string();
    assert_eq!(
        cli(&["simulate", "cart", "--duration", "30", "-o", &s(&data)]),
        ExitCode::SUCCESS
    );
    // `run cart` over the simulated log into `out`, with `more` arguments.
    let run = |out: &std::path::Path, more: &[&str]| {
        let (data, out) = (s(&data), s(out));
        let mut args = vec!["run", "cart", "-i", &data, "-o", &out];
        args.extend_from_slice(more);
        cli(&args)
    };
    let (header, _) = read(&data);
    assert_eq!(header, ["t", "range", "true_p", "true_v"]);
    assert_eq!(run(&out, &["--plot", &s(&svg)]), ExitCode::SUCCESS);
    let (header, rows) = read(&out);
    let col = |name: &str| header.iter().position(|h| h == name).unwrap();
    let last = rows.last().unwrap();
    let num = |name: &str| last[col(name)].parse::<f64>().unwrap();
    // The wall's range pins the position to a few cm after 30 s, inside 3σ of the truth.
    let e = num("p") - num("true_p");
    assert!(num("sigma_p") < 0.1, "σ_p = {}", num("sigma_p"));
    assert!(
        e.abs() <= 3.0 * num("sigma_p"),
        "error {e}, σ {}",
        num("sigma_p")
    );
    assert!(std::fs::read_to_string(&svg).unwrap().contains("<svg"));
    // The wall is a tuning key: moved by 1 m, the position estimate moves with it.
    let moved = dir.path().join("moved.csv");
    assert_eq!(run(&moved, &["--set", "params.wall=51"]), ExitCode::SUCCESS);
    let (_, rows) = read(&moved);
    let p: f64 = rows.last().unwrap()[col("p")].parse().unwrap();
    assert!((p - num("p") - 1.0).abs() < 0.05, "{p} vs {}", num("p"));
}

#[test]
fn a_misspelt_key_is_a_usage_error() {
    let dir = tempfile::tempdir().unwrap();
    let data = dir.path().join("cart.csv");
    let d = data.to_str().unwrap();
    assert_eq!(cli(&["simulate", "cart", "-o", d]), ExitCode::SUCCESS);
    assert_eq!(
        cli(&["run", "cart", "-i", d, "--set", "params.wal=51"]),
        ExitCode::from(2)
    );
}
