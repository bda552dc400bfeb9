//! `estimator simulate`, end to end.

use std::process::Command;

fn simulate(args: &[&str]) -> (Vec<String>, Vec<Vec<Option<f64>>>, Vec<u8>) {
    let out = Command::new(env!("CARGO_BIN_EXE_estimator"))
        .arg("simulate")
        .args(args)
        .output()
        .expect("the binary runs");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8(out.stdout.clone()).unwrap();
    let mut lines = text.lines();
    let header = lines.next().unwrap().split(',').map(String::from).collect();
    let rows = lines
        .map(|l| {
            l.split(',')
                .map(|c| (!c.is_empty()).then(|| c.parse::<f64>().unwrap()))
                .collect()
        })
        .collect();
    (header, rows, out.stdout)
}

#[test]
fn columns_are_time_inputs_measurements_and_truth() {
    let (h, rows, _) = simulate(&["crane", "--duration", "2", "--seed", "1"]);
    assert_eq!(h, ["t", "f", "range", "true_d", "true_v", "true_b"]);
    assert_eq!(rows.len(), 200);
    let (h, _, _) = simulate(&["car-both", "--duration", "1"]);
    assert_eq!(
        h[..9],
        ["t", "a1", "a2", "w", "d1", "d2", "d3", "d4", "heading"]
    );
    assert_eq!(h.len(), 9 + 8);
}

#[test]
fn the_same_seed_gives_the_same_file_and_another_seed_another() {
    let (_, _, a) = simulate(&["car-gyro", "--duration", "3", "--seed", "5"]);
    let (_, _, b) = simulate(&["car-gyro", "--duration", "3", "--seed", "5"]);
    let (_, _, c) = simulate(&["car-gyro", "--duration", "3", "--seed", "6"]);
    assert_eq!(a, b);
    assert_ne!(a, c);
}

#[test]
fn the_laser_is_multi_rate_and_silent_in_an_outage() {
    let (_, rows, _) = simulate(&["crane", "--duration", "40", "--outage", "20:10"]);
    let with_range: Vec<f64> = rows
        .iter()
        .filter(|r| r[2].is_some())
        .map(|r| r[0].unwrap())
        .collect();
    // 10 Hz out of 100 Hz rows, none in [20, 30).
    assert!(with_range.iter().all(|t| !(20.0..30.0).contains(t)));
    assert_eq!(with_range.len(), 400 - 100);
    assert!(with_range.iter().any(|&t| (t - 19.9).abs() < 1e-9));
    assert!(with_range.iter().any(|&t| (t - 30.0).abs() < 1e-9));
    // The accelerometer (the input) has a reading at every row.
    assert!(rows.iter().all(|r| r[1].is_some()));
}

/// The truth obeys the crane's process: d(k+1) = d(k) + v(k) dt, with dt the time step.
#[test]
fn the_truth_follows_the_kinematics() {
    let (_, rows, _) = simulate(&["crane", "--duration", "5"]);
    for w in rows.windows(2) {
        let dt = w[1][0].unwrap() - w[0][0].unwrap();
        let (d0, v0, d1) = (w[0][3].unwrap(), w[0][4].unwrap(), w[1][3].unwrap());
        assert!((d1 - (d0 + v0 * dt)).abs() < 1e-9, "{w:?}");
    }
}

/// The stationary crane does not move; the constant-velocity crane's distance follows its
/// speed, and the speed is a random walk of σ 0.01 m/s/√s (0.001 m/s per 0.01 s step).
#[test]
fn the_coasting_cranes_follow_their_processes() {
    let (h, rows, _) = simulate(&["crane-stationary", "--duration", "5"]);
    assert_eq!(h, ["t", "range", "true_d"]);
    assert!(rows.iter().all(|r| r[2] == rows[0][2]));
    let (h, rows, _) = simulate(&["crane-constant-velocity", "--duration", "100"]);
    assert_eq!(h, ["t", "range", "true_d", "true_v"]);
    let mut dv = Vec::new();
    for w in rows.windows(2) {
        let dt = w[1][0].unwrap() - w[0][0].unwrap();
        let (d0, v0, d1) = (w[0][2].unwrap(), w[0][3].unwrap(), w[1][2].unwrap());
        assert!((d1 - (d0 + v0 * dt)).abs() < 1e-9, "{w:?}");
        dv.push(w[1][3].unwrap() - v0);
    }
    let n = dv.len() as f64;
    let sd = (dv.iter().map(|d| d * d).sum::<f64>() / n).sqrt();
    // σ of the estimate of σ with 10⁴ increments: 0.001/√(2·10⁴) ≈ 7e-6.
    assert!((sd - 0.001).abs() < 4e-5, "{sd}");
}
