//! Broadcast ephemeris against outside answers: a published worked example (szymon2024/gps-labs
//! lab02, IS-GPS-200N), Kepler's laws (vis-viva), central finite differences, the agreement of
//! consecutive ephemeris sets at their switch-over time, and the clock polynomial.

use std::path::PathBuf;

use estimator_models::gnss::ephemeris::{
    select, solve_kepler, GpsEphemeris, F_RELATIVISTIC, MAX_AGE, MU, OMEGA_DOT_EARTH,
};
use estimator_models::gnss::rinex::{parse_nav, read_nav, read_obs, SatId, System};
use estimator_models::gnss::time::GpsTime;
use nalgebra::Vector3;

fn data(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("data/gnss/rtklib-0759")
        .join(name)
}

fn ephemerides() -> Vec<GpsEphemeris> {
    read_nav(&data("07590920.05n")).unwrap().ephemerides
}

/// Inertial velocity from the ECEF position and velocity: v + Ω̇e × r.
fn inertial_velocity(r: &Vector3<f64>, v: &Vector3<f64>) -> Vector3<f64> {
    v + Vector3::new(0.0, 0.0, OMEGA_DOT_EARTH).cross(r)
}

/// The GPS record of the worked example of szymon2024/gps-labs lab02 (`nav_record.txt`,
/// RINEX 3.04, G04 of 2024-03-07 02:00), with its published result: at the transmit time
/// (week 2304, 348780.927812714130 s) the satellite is at (4460302.794944782,
/// 17049812.692289820, 19845264.366251210) m ECEF, no Earth-rotation correction applied.
const WORKED_EXAMPLE: &str =
    "     3.04           N: GNSS NAV DATA    G: GPS              RINEX VERSION / TYPE
                                                            END OF HEADER
G04 2024 03 07 02 00 00  .308765098453E-03  .920863385545E-11  .000000000000E+00
      .193000000000E+03 -.124500000000E+03  .405088302125E-08 -.737165210118E+00
     -.653602182865E-05  .286289479118E-02  .105816870928E-04  .515358529663E+04
      .352800000000E+06  .707805156708E-07 -.630216885486E+00 -.111758708954E-07
      .964607313389E+00  .177375000000E+03 -.295549664704E+01 -.776710924556E-08
     -.107147320259E-10  .100000000000E+01  .230400000000E+04  .000000000000E+00
      .200000000000E+01  .000000000000E+00 -.465661287308E-08  .705000000000E+03
      .348786000000E+06  .000000000000E+00
";

#[test]
#[allow(clippy::excessive_precision)] // the digits as published
fn published_worked_example() {
    let nav = parse_nav(WORKED_EXAMPLE, "nav_record.txt").unwrap();
    let eph = &nav.ephemerides[0];
    let t = GpsTime {
        week: 2304,
        tow: 348780.927812714130,
    };
    let s = eph.state_at(t);
    let expected = Vector3::new(4460302.794944782, 17049812.692289820, 19845264.366251210);
    let miss = (s.position - expected).norm();
    assert!(miss < 1e-3, "{miss} m from the published position");
}

#[test]
fn orbits_obey_kepler() {
    // Every set of the file, at toe and ±2 h: the radius lies between perigee and apogee
    // (stretched by the harmonic radius corrections, |Crs|, |Crc| < 1 km), the inertial speed
    // obeys vis-viva v² = μ(2/r − 1/a) to the size of the harmonic terms, and the angular
    // momentum is perpendicular to the orbit plane's inclination i0 (|cos i − h_z/|h|| small).
    let ephs = ephemerides();
    assert_eq!(ephs.len(), 162);
    for eph in &ephs {
        let a = eph.sqrt_a * eph.sqrt_a;
        for dt in [-7200.0, 0.0, 7200.0] {
            let s = eph.state_at(eph.toe.add_seconds(dt));
            let r = s.position.norm();
            assert!(
                r > a * (1.0 - eph.e) - 1e3 && r < a * (1.0 + eph.e) + 1e3,
                "{}: r = {r}",
                eph.sat
            );
            assert!((25.0e6..28.0e6).contains(&r));
            let v = inertial_velocity(&s.position, &s.velocity);
            let vis_viva = (MU * (2.0 / r - 1.0 / a)).sqrt();
            assert!(
                (v.norm() / vis_viva - 1.0).abs() < 1e-4,
                "{}: |v| {} vs vis-viva {vis_viva}",
                eph.sat,
                v.norm()
            );
            let h = s.position.cross(&v);
            assert!((h.z / h.norm() - eph.i0.cos()).abs() < 1e-3);
            // ECEF speed of a GPS satellite: 2.6–4.2 km/s.
            assert!((2.6e3..4.2e3).contains(&s.velocity.norm()));
        }
    }
}

#[test]
fn velocity_is_the_central_difference_of_position() {
    let ephs = ephemerides();
    let h = 0.5;
    let mut worst: f64 = 0.0;
    for eph in ephs.iter().step_by(7) {
        for dt in [-5400.0, -600.0, 0.0, 1800.0, 7000.0] {
            let t = eph.toe.add_seconds(dt);
            let fd = (eph.state_at(t.add_seconds(h)).position
                - eph.state_at(t.add_seconds(-h)).position)
                / (2.0 * h);
            let s = eph.state_at(t);
            worst = worst.max((s.velocity - fd).norm());
            let fd_clock = (eph.state_at(t.add_seconds(h)).clock_bias
                - eph.state_at(t.add_seconds(-h)).clock_bias)
                / (2.0 * h);
            assert!((s.clock_drift - fd_clock).abs() < 1e-14);
        }
    }
    // Truncation error h²/6·|d³r/dt³| ≈ 0.04·4e-4 m/s, plus rounding 1e-9·2.6e7/1 m/s.
    assert!(worst < 1e-4, "worst velocity mismatch {worst} m/s");
}

#[test]
fn consecutive_sets_agree_at_the_switch_over() {
    // Two sets of the same satellite are independent fits of the same orbit: at the midpoint
    // between their toe they must give the same position and clock. Sets of one upload sit on
    // the 2-hour grid and agree to about a metre; the first set of a new upload (toe 16 s
    // before the grid, e.g. 23:59:44) comes from a new orbit determination, and the old
    // upload's last set is at the end of its fit: there the two differ by several metres
    // (the broadcast orbit accuracy of 2005) and ~10 ns.
    let ephs = ephemerides();
    let mut same_upload = (0, 0.0_f64, 0.0_f64);
    let mut new_upload = (0, 0.0_f64, 0.0_f64);
    let mut sats: Vec<SatId> = ephs.iter().map(|e| e.sat).collect();
    sats.sort();
    sats.dedup();
    for sat in sats {
        let mut own: Vec<&GpsEphemeris> = ephs.iter().filter(|e| e.sat == sat).collect();
        own.sort_by(|a, b| a.toe.partial_cmp(&b.toe).unwrap());
        for w in own.windows(2) {
            let gap = w[1].toe.diff(&w[0].toe);
            if !(3600.0..=3.0 * 3600.0).contains(&gap) || !w[0].is_healthy() {
                continue;
            }
            let t = w[0].toe.add_seconds(gap / 2.0);
            let (a, b) = (w[0].state_at(t), w[1].state_at(t));
            let d = (a.position - b.position).norm();
            let dclock = (a.clock_bias - b.clock_bias).abs();
            let bucket = if w[1].toe.tow % 7200.0 == 0.0 {
                &mut same_upload
            } else {
                &mut new_upload
            };
            bucket.0 += 1;
            bucket.1 = bucket.1.max(d);
            bucket.2 = bucket.2.max(dclock);
        }
    }
    assert!(same_upload.0 >= 80, "{} pairs", same_upload.0);
    assert!(same_upload.1 < 2.0, "worst {} m", same_upload.1);
    assert!(same_upload.2 < 2e-9, "worst {} s", same_upload.2);
    assert!(new_upload.0 >= 5, "{} pairs", new_upload.0);
    assert!(new_upload.1 < 10.0, "worst {} m", new_upload.1);
    assert!(new_upload.2 < 2e-8, "worst {} s", new_upload.2);
}

#[test]
fn clock_is_the_polynomial_plus_relativity() {
    for eph in ephemerides().iter().step_by(5) {
        for dt in [-3600.0, 0.0, 1234.5] {
            let t = eph.toc.add_seconds(dt);
            let s = eph.state_at(t);
            // E computed here, independently of state_at.
            let a = eph.sqrt_a.powi(2);
            let n = (MU / a.powi(3)).sqrt() + eph.delta_n;
            let tk = t.diff(&eph.toe);
            let big_e = solve_kepler(eph.m0 + n * tk, eph.e);
            let rel = F_RELATIVISTIC * eph.e * eph.sqrt_a * big_e.sin();
            let poly = eph.af0 + eph.af1 * dt + eph.af2 * dt * dt;
            assert!((s.clock_bias - poly - rel).abs() < 1e-17);
            // |Δtr| ≤ |F| e √A: 2.3e-8 s for e = 0.01.
            assert!(rel.abs() <= F_RELATIVISTIC.abs() * eph.e * eph.sqrt_a + 1e-20);
            assert_eq!(s.tgd, eph.tgd);
        }
    }
}

#[test]
fn every_observed_satellite_has_an_ephemeris() {
    let obs = read_obs(&data("07590920.05o")).unwrap();
    let ephs = ephemerides();
    // The reference antenna position of the data README.
    let antenna = Vector3::new(-3976219.1868, 3382371.6036, 3652511.1412);
    let c = 299_792_458.0;
    for epoch in &obs.epochs {
        let mut residuals = Vec::new();
        for o in &epoch.observations {
            let eph = select(&ephs, o.sat, epoch.time).expect("an ephemeris within 4 h");
            assert!(eph.is_healthy());
            assert!(epoch.time.diff(&eph.toe).abs() <= MAX_AGE);
            // It is the nearest healthy one.
            for other in ephs.iter().filter(|e| e.sat == o.sat && e.is_healthy()) {
                assert!(epoch.time.diff(&eph.toe).abs() <= epoch.time.diff(&other.toe).abs());
            }
            // Pseudorange minus the modelled range: transmit time from the pseudorange,
            // Earth rotation during the travel time, satellite clock with TGD.
            let c1 = o.pseudorange_l1_ca().unwrap();
            let tau = c1 / c;
            let s = eph.state_at(epoch.time.add_seconds(-tau));
            let theta = OMEGA_DOT_EARTH * tau;
            let p = s.position;
            let rotated = Vector3::new(
                p.x * theta.cos() + p.y * theta.sin(),
                -p.x * theta.sin() + p.y * theta.cos(),
                p.z,
            );
            let range = (rotated - antenna).norm();
            residuals.push(c1 - range + c * (s.clock_bias - s.tgd));
        }
        // What is left is the receiver clock (common to all satellites) plus ionosphere and
        // troposphere (metres to tens of metres): an orbit or clock error of the ephemeris
        // would show here as kilometres.
        let mean = residuals.iter().sum::<f64>() / residuals.len() as f64;
        for r in &residuals {
            assert!(
                (r - mean).abs() < 60.0,
                "{} m from the epoch mean",
                r - mean
            );
        }
    }
}

#[test]
fn week_crossover_in_t_minus_toe() {
    // The G03 set of 2005-04-03 00:00 (toe = week 1317, 0 s) evaluated 10 minutes before,
    // in week 1316 at 604200 s: t − toe = −600 s, not +603 600 s.
    let ephs = ephemerides();
    let g03 = SatId {
        system: System::Gps,
        prn: 3,
    };
    let late = ephs
        .iter()
        .find(|e| {
            e.sat == g03
                && e.toe
                    == GpsTime {
                        week: 1317,
                        tow: 0.0,
                    }
        })
        .unwrap();
    let t = GpsTime {
        week: 1316,
        tow: 604200.0,
    };
    let before = ephs
        .iter()
        .filter(|e| e.sat == g03 && e.toe.week == 1316)
        .max_by(|a, b| a.toe.partial_cmp(&b.toe).unwrap())
        .unwrap();
    let d = (late.state_at(t).position - before.state_at(t).position).norm();
    assert!(d < 5.0, "{d} m between the sets across the week boundary");
    assert_eq!(select(&ephs, g03, t), Some(late));
}
