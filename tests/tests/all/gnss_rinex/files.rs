//! The real files against the data README.

use estimator_models::gnss::rinex::{parse_nav, read_nav, read_obs, System};
use estimator_models::gnss::time::GpsTime;
use nalgebra::Vector3;

use super::support::{data, gps, nav_text, strings};

#[test]
fn obs_header_matches_the_readme() {
    let obs = read_obs(&data("07590920.05o")).unwrap();
    let h = &obs.header;
    assert_eq!(h.version, 2.10);
    assert_eq!(h.marker, "0759");
    assert_eq!(
        h.approx_position,
        Some(Vector3::new(-3976219.5082, 3382372.5671, 3652512.9849))
    );
    assert_eq!(h.antenna_delta_hen, Vector3::zeros());
    assert_eq!(h.interval, Some(30.0));
    assert_eq!(
        h.obs_types,
        vec![(System::Gps, strings(&["L1", "C1", "L2", "P2"]))]
    );
}

#[test]
fn obs_epochs_match_the_readme() {
    let obs = read_obs(&data("07590920.05o")).unwrap();
    // 120 epochs at 30 s from 00:00:00 to 00:59:30 GPST, week 1316, TOW 518400 to 521970.
    assert_eq!(obs.epochs.len(), 120);
    let t0 = GpsTime::from_calendar(2005, 4, 2, 0, 0, 0.0).unwrap();
    assert_eq!(
        t0,
        GpsTime {
            week: 1316,
            tow: 518400.0
        }
    );
    for (k, epoch) in obs.epochs.iter().enumerate() {
        assert_eq!(epoch.flag, 0);
        // Time tags carry receiver clock offsets of a few ms (README: `00 59 30.0050000`).
        let nominal = t0.add_seconds(30.0 * k as f64);
        assert!(epoch.time.diff(&nominal).abs() < 0.01, "epoch {k}");
        // 7 to 9 GPS satellites per epoch, each with a C1 pseudorange in range.
        let n = epoch.observations.len();
        assert!((7..=9).contains(&n), "epoch {k}: {n} satellites");
        for sat in &epoch.observations {
            assert_eq!(sat.sat.system, System::Gps);
            let c1 = sat.pseudorange_l1_ca().unwrap();
            assert!((1.9e7..2.7e7).contains(&c1), "{}: C1 {c1}", sat.sat);
        }
        assert_eq!(epoch.receiver_clock_offset, None);
    }
    let last = obs.epochs.last().unwrap();
    assert_eq!(last.time.week, 1316);
    assert!((last.time.tow - 521970.005).abs() < 1e-9);
}

#[test]
fn first_epoch_values_as_in_the_file() {
    let obs = read_obs(&data("07590920.05o")).unwrap();
    let e = &obs.epochs[0];
    let sats: Vec<String> = e.observations.iter().map(|o| o.sat.to_string()).collect();
    assert_eq!(
        sats,
        ["G03", "G07", "G08", "G11", "G19", "G20", "G24", "G28"]
    );
    // Line 19: `  55923622.160    24767686.375    43647388.2424   24767684.8224`.
    let g03 = &e.observations[0];
    assert_eq!(g03.get("L1"), Some(55923622.160));
    assert_eq!(g03.get("C1"), Some(24767686.375));
    assert_eq!(g03.get("L2"), Some(43647388.242));
    assert_eq!(g03.get("P2"), Some(24767684.822));
    assert_eq!(g03.get("C1C"), None);
    // L1 and C1 have blank flags; L2 and P2 carry LLI 4 (anti-spoofing on).
    assert_eq!((g03.values[0].lli, g03.values[0].ssi), (None, None));
    assert_eq!((g03.values[2].lli, g03.values[2].ssi), (Some(4), None));
    assert_eq!((g03.values[3].lli, g03.values[3].ssi), (Some(4), None));
    // A negative phase: G07 L1 `   -691177.898`.
    assert_eq!(e.observations[1].get("L1"), Some(-691177.898));
}

#[test]
fn nav_header_and_records_as_in_the_file() {
    let nav = read_nav(&data("07590920.05n")).unwrap();
    let h = &nav.header;
    assert_eq!(h.version, 2.10);
    assert_eq!(
        h.iono_alpha,
        Some([1.1180e-08, 1.4900e-08, -5.9600e-08, -5.9600e-08])
    );
    assert_eq!(
        h.iono_beta,
        Some([8.8060e+04, 1.6380e+04, -1.9660e+05, -1.3110e+05])
    );
    assert_eq!(h.leap_seconds, Some(13));
    // (1308 lines − 12 header lines) / 8 lines per record.
    assert_eq!(nav.ephemerides.len(), 162);
    assert!(nav.ephemerides.iter().all(|e| e.sat.system == System::Gps));

    // The first record, G01 at 2005-04-02 02:00:00, field by field from lines 13–20.
    let e = &nav.ephemerides[0];
    assert_eq!(e.sat, gps(1));
    assert_eq!(
        e.toc,
        GpsTime {
            week: 1316,
            tow: 525600.0
        }
    );
    assert_eq!(
        e.toe,
        GpsTime {
            week: 1316,
            tow: 525600.0
        }
    );
    assert_eq!(e.af0, 3.966595977540e-04);
    assert_eq!(e.af1, 1.705302565820e-12);
    assert_eq!(e.af2, 0.0);
    assert_eq!(e.iode, 140.0);
    assert_eq!(e.crs, -5.218750000000e+01);
    assert_eq!(e.delta_n, 4.026596389650e-09);
    assert_eq!(e.m0, 2.871534990340e+00);
    assert_eq!(e.cuc, -2.676621079440e-06);
    assert_eq!(e.e, 5.957618006510e-03);
    assert_eq!(e.cus, 4.174187779430e-06);
    assert_eq!(e.sqrt_a, 5.153636478420e+03);
    assert_eq!(e.cic, 1.061707735060e-07);
    assert_eq!(e.omega0, -2.493184817740e+00);
    assert_eq!(e.cis, -9.313225746150e-08);
    assert_eq!(e.i0, 9.833919144490e-01);
    assert_eq!(e.crc, 3.093750000000e+02);
    assert_eq!(e.omega, -1.650496813270e+00);
    assert_eq!(e.omega_dot, -7.889971342930e-09);
    assert_eq!(e.idot, -8.571785642400e-12);
    assert_eq!(e.sv_accuracy, 1.0);
    assert_eq!(e.health, 0.0);
    assert_eq!(e.tgd, -3.259629011150e-09);
    assert_eq!(e.iodc, 396.0);
    // The toc of 03:59:44 for G05 (a record with seconds).
    let g05 = nav.ephemerides.iter().find(|e| e.sat == gps(5)).unwrap();
    assert_eq!(
        g05.toc,
        GpsTime::from_calendar(2005, 4, 2, 3, 59, 44.0).unwrap()
    );
}

#[test]
fn nav_records_across_the_week_boundary() {
    // Records at 2005-04-03 00:00 carry week 1317: toc and toe are both its start.
    let nav = read_nav(&data("07590920.05n")).unwrap();
    let next_week: Vec<_> = nav
        .ephemerides
        .iter()
        .filter(|e| e.toc.week == 1317)
        .collect();
    assert!(!next_week.is_empty());
    for e in next_week {
        assert_eq!(
            e.toc,
            GpsTime {
                week: 1317,
                tow: 0.0
            }
        );
        assert_eq!(e.toe, e.toc);
    }
    // In this file every toe equals its toc, also for the records of Saturday 23:59:44
    // (G20, G24: tow 604784 of week 1316) just before the boundary.
    for e in &nav.ephemerides {
        assert_eq!(e.toe, e.toc, "{} at {:?}", e.sat, e.toc);
    }
    assert!(nav.ephemerides.iter().any(|e| e.toc
        == GpsTime {
            week: 1316,
            tow: 604784.0
        }));
}

#[test]
fn nav_toe_week_is_placed_near_toc() {
    // A record whose week field disagrees with toc by one week (as some writers emit at the
    // boundary) gets the toe nearest toc.
    let text = nav_text();
    let lines: Vec<&str> = text.lines().collect();
    let mut edited: Vec<String> = lines.iter().map(|s| s.to_string()).collect();
    // Record 1 (G01, toc Saturday 02:00): claim week 1317 for its toe.
    edited[17] = edited[17].replace("1.316000000000D+03", "1.317000000000D+03");
    let nav = parse_nav(&edited.join("\n"), "edited.05n").unwrap();
    assert_eq!(
        nav.ephemerides[0].toe,
        GpsTime {
            week: 1316,
            tow: 525600.0
        }
    );
}
