//! `estimator` and `estimator demo`, end to end: the course's tunnel scenario prints its table
//! and writes its plot, and the table says what the course says it should: in the tunnel the
//! fusion stays far closer to the truth than dead reckoning, inside its own 3σ, and outside it
//! GNSS alone is as good as the receiver's noise.

use crate::common::command as estimator;

use crate::common::row;
use estimator_models::strapdown::SimConfig;
use predicates::prelude::*;

/// The figures of one run: rows of (outside RMS, max, inside RMS, max, end error, end 3σ).
struct Figures {
    dr: Vec<f64>,
    gnss: Vec<f64>,
    fusion: Vec<f64>,
}

fn figures(stdout: &str) -> Figures {
    let f = Figures {
        dr: row(stdout, "dead reckoning"),
        gnss: row(stdout, "GNSS alone"),
        fusion: row(stdout, "GNSS/INS fusion"),
    };
    assert_eq!(f.dr.len(), 6, "{stdout}");
    assert_eq!(f.fusion.len(), 6, "{stdout}");
    // GNSS alone has no position in the tunnel: only its outside figures are numbers.
    assert_eq!(f.gnss.len(), 2, "{stdout}");
    f
}

/// What the course says about the tunnel, on one run's figures.
fn check_the_tunnel(f: &Figures) {
    let (dr_end, fusion_end, fusion_3sigma) = (f.dr[4], f.fusion[4], f.fusion[5]);
    // Far below dead reckoning when GNSS comes back, and inside the filter's own bound.
    assert!(
        fusion_end < dr_end / 4.0,
        "fusion {fusion_end} m vs dead reckoning {dr_end} m at the end of the tunnel"
    );
    assert!(
        fusion_end < fusion_3sigma,
        "fusion {fusion_end} m outside its 3σ {fusion_3sigma} m"
    );
    // The worst of the fusion anywhere in the tunnel is still below dead reckoning's end.
    assert!(
        f.fusion[3] < dr_end / 2.0,
        "fusion max in the tunnel {}",
        f.fusion[3]
    );
    // Dead reckoning's error grows: its error at the end of the tunnel is its largest in it.
    assert!((f.dr[3] - dr_end).abs() < 1e-9, "{:?}", f.dr);
    // Outside the tunnel the fusion is at least as good as the fixes it uses.
    assert!(f.fusion[0] < f.gnss[0], "{} vs {}", f.fusion[0], f.gnss[0]);
    // GNSS alone outside the tunnel: the horizontal RMS of white noise of σ_N, σ_E is
    // √(σ_N² + σ_E²); over 84 fixes its sampling scatter is about 5 %, so 20 % is 4σ.
    let s = SimConfig::default().gnss_position_std;
    let expected = s.x.hypot(s.y);
    assert!(
        (f.gnss[0] / expected - 1.0).abs() < 0.2,
        "GNSS alone RMS {} m vs noise {expected} m",
        f.gnss[0]
    );
}

#[test]
fn no_arguments_runs_the_demo_and_writes_the_plot() {
    let dir = tempfile::tempdir().unwrap();
    let out = estimator().current_dir(dir.path()).assert().success();
    let stdout = String::from_utf8(out.get_output().stdout.clone()).unwrap();
    assert!(stdout.contains("tunnel"), "{stdout}");
    assert!(stdout.contains("Horizontal position error"), "{stdout}");
    check_the_tunnel(&figures(&stdout));
    let svg = std::fs::read_to_string(dir.path().join("tunnel.svg")).expect("tunnel.svg written");
    assert!(svg.starts_with("<svg") && svg.trim_end().ends_with("</svg>"));
    for text in [
        "Paths",
        "Horizontal position error",
        "±3σ north",
        "dead reckoning",
        "GNSS fixes",
        "fusion",
        "tunnel (no GNSS)",
    ] {
        assert!(svg.contains(text), "{text} not in the SVG");
    }

    // `estimator demo` is the same run (seeded): the same words and figures.
    let demo = estimator()
        .current_dir(dir.path())
        .args(["demo", "--plot", "again.svg"])
        .assert()
        .success();
    let again = String::from_utf8(demo.get_output().stdout.clone()).unwrap();
    fn table(s: &str) -> Vec<&str> {
        s.lines().take_while(|l| !l.starts_with("Plot:")).collect()
    }
    assert_eq!(table(&stdout), table(&again));
    assert!(dir.path().join("again.svg").exists());
}

#[test]
fn another_seed_tells_the_same_story() {
    let dir = tempfile::tempdir().unwrap();
    let plot = dir.path().join("seed2.svg");
    let out = estimator()
        .args(["demo", "--seed", "2", "--plot"])
        .arg(&plot)
        .assert()
        .success();
    let stdout = String::from_utf8(out.get_output().stdout.clone()).unwrap();
    assert!(stdout.contains("seed 2"), "{stdout}");
    check_the_tunnel(&figures(&stdout));
    assert!(plot.exists());
}

#[test]
fn an_unwritable_plot_path_is_an_error_naming_it() {
    let dir = tempfile::tempdir().unwrap();
    let plot = dir.path().join("missing-dir").join("x.svg");
    estimator()
        .args(["demo", "--plot"])
        .arg(&plot)
        .assert()
        .code(1)
        .stderr(predicate::str::contains("missing-dir"));
}

#[test]
fn help_of_demo() {
    estimator()
        .args(["demo", "--help"])
        .assert()
        .success()
        .stdout(predicate::str::contains("tunnel").and(predicate::str::contains("--seed")));
}
