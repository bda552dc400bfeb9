//! `estimator simulate`, end to end.

use crate::common::{estimator, parse_csv};

/// `estimator simulate ARGS`, which must succeed: the CSV's header and rows, and its bytes.
fn simulate(args: &[&str]) -> (Vec<String>, Vec<Vec<Option<f64>>>, Vec<u8>) {
    let mut all = vec!["simulate"];
    all.extend_from_slice(args);
    let out = estimator(&all);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let (header, rows) = parse_csv(std::str::from_utf8(&out.stdout).unwrap());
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

/// The tightly coupled INS's satellite columns are the satellite's ECEF position and velocity
/// at the row's time (the receive time): from the true antenna, the first-order transmit-time
/// position s − ṡ τ with the Earth's rotation during the travel (what the filter computes)
/// explains the pseudorange to the simulated noise (σ 2 m) after the true clock bias, while the
/// receive-time position itself is tens of metres off.
#[test]
fn tight_satellite_columns_are_the_receive_time_state() {
    use estimator_core::nalgebra::{UnitQuaternion, Vector3};
    use estimator_models::gnss::corrections::travel_time;
    use estimator_models::gnss::geodesy::{geodetic_to_ecef, Geodetic};
    use estimator_models::strapdown::{Nominal, SimConfig, Switches};
    let (h, rows, _) = simulate(&["tight", "--duration", "30", "--seed", "2"]);
    let c = |name: &str| h.iter().position(|x| x == name).unwrap();
    let cfg = SimConfig::default();
    let o = Nominal::at_rest(cfg.start.x, cfg.start.y, cfg.start.z);
    let (mut sum, mut sum2, mut receive, mut n) = (0.0, 0.0, 0.0_f64, 0);
    for r in rows.iter().filter(|r| r[c("pseudorange")].is_some()) {
        let v = |name: &str| r[c(name)].unwrap();
        let lla = o.displaced(&Vector3::new(v("true_n"), v("true_e"), v("true_d")));
        let truth = Nominal {
            lat: lla.x,
            lon: lla.y,
            h: lla.z,
            q: UnitQuaternion::from_euler_angles(v("true_roll"), v("true_pitch"), v("true_yaw")),
            ..o
        };
        let a = truth
            .antenna(&cfg.lever, &Vector3::zeros(), Switches::ALL)
            .0;
        let antenna = geodetic_to_ecef(&Geodetic {
            lat: a.x,
            lon: a.y,
            h: a.z,
        });
        let s = Vector3::new(v("sat_x"), v("sat_y"), v("sat_z"));
        let sv = Vector3::new(v("sat_vx"), v("sat_vy"), v("sat_vz"));
        let travel = travel_time(&antenna, |tau| Some(s - sv * tau)).unwrap();
        let e = v("pseudorange") - v("true_clock_b") - travel.range;
        sum += e;
        sum2 += e * e;
        receive = receive.max((v("pseudorange") - v("true_clock_b") - (s - antenna).norm()).abs());
        n += 1;
    }
    let (mean, rms) = (sum / n as f64, (sum2 / n as f64).sqrt());
    println!("tight: {n} pseudoranges, residual mean {mean:.3} m, RMS {rms:.3} m; at the receive time up to {receive:.1} m");
    assert!(n > 150, "{n} pseudoranges");
    assert!(mean.abs() < 0.5, "mean residual {mean} m over {n}");
    assert!((1.7..2.3).contains(&rms), "RMS residual {rms} m over {n}");
    assert!(receive > 20.0, "receive-time residual at most {receive} m");
}
