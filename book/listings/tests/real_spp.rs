//! The chapter "Single-point positioning against RTKLIB": its outputs and figures are current,
//! and the figures they show meet RTKLIB's (the bounds of `tests/tests/all/gnss.rs`).

use estimator_book::generated::check_or_bless;
use estimator_book::real_spp::{self, Data, Results};
use estimator_models::gnss::positioning::NoSolution;

fn data() -> Option<(Data, Results)> {
    let dir = real_spp::data_dir()?;
    let data = real_spp::load(&dir).expect("the files read");
    let results = real_spp::results(&data);
    Some((data, results))
}

#[test]
fn outputs() {
    let Some((data, r)) = data() else {
        eprintln!("notice: shared/data/gnss is absent; real-spp outputs not checked");
        return;
    };
    check_or_bless("real-spp-files.txt", &real_spp::files(&data));
    let dir = real_spp::data_dir().expect("present, data() found it");
    check_or_bless(
        "real-spp-rinex.txt",
        &real_spp::raw_excerpt(&dir).expect("the files read"),
    );
    check_or_bless("real-spp-budget.txt", &real_spp::budget(&data));
    check_or_bless("real-spp-table.txt", &real_spp::table(&data, &r));
    check_or_bless("real-spp-outage.txt", &real_spp::outage(&r));
    check_or_bless("real-spp-ablation.txt", &real_spp::ablation(&data));
    check_or_bless("real-spp-exercises.txt", &real_spp::exercises(&data));
    check_or_bless("real-spp-enu.svg", &real_spp::enu_figure(&r));
    check_or_bless("real-spp-scatter.svg", &real_spp::scatter_figure(&r));
}

// ANCHOR: real_spp_bounds
/// Against RTKLIB's figure (the bounds of `tests/tests/all/gnss.rs`): the mean ENU error within
/// 0.5 m of RTKLIB's on every axis, the horizontal RMS at most 1.5 m, RTKLIB's five refused
/// epochs refused for GDOP, and every fix within 5 cm of RTKLIB's, with its satellite count.
#[test]
fn spp_meets_rtklib() {
    let Some((data, r)) = data() else { return };
    let ours = real_spp::stats_of(&r.spp_errors);
    for i in 0..3 {
        assert!(
            (ours.mean[i] - real_spp::RTKLIB_MEAN[i]).abs() <= 0.5,
            "{ours:?}"
        );
    }
    assert!(ours.horizontal_rms <= 1.5, "{ours:?}");
    let refused: Vec<_> = r.spp.iter().filter(|e| e.result.is_err()).collect();
    assert_eq!(refused.len(), 5);
    for e in refused {
        assert!(e.time.tow >= 521_850.0, "tow {}", e.time.tow);
        match e.result.as_ref().unwrap_err() {
            NoSolution::Gdop(g) => assert!((31.0..48.0).contains(g), "GDOP {g}"),
            other => panic!("tow {}: {other}", e.time.tow),
        }
    }
    assert_eq!(r.differences.len(), 115);
    assert!(r.differences.iter().all(|d| d.norm() < 0.05));
    for fix in r.spp.iter().filter_map(|e| e.result.as_ref().ok()) {
        let row = data
            .rtklib
            .iter()
            .find(|x| x.time.diff(&fix.time).abs() < 0.5);
        assert_eq!(Some(fix.satellites.len()), row.map(|x| x.satellites));
    }
}
// ANCHOR_END: real_spp_bounds

/// The EKF: every epoch estimated (the five SPP refuses with their five satellites), its mean
/// within 0.5 m of RTKLIB's, its horizontal RMS at most 1.5 m and each estimate inside its 3σ;
/// through the outage, two epochs of prediction only with σ growing.
#[test]
fn ekf_meets_the_same_bounds_and_predicts_through_the_outage() {
    let Some((_, r)) = data() else { return };
    assert_eq!(r.ekf.len(), 120);
    let s = real_spp::stats_of(&real_spp::ekf_errors(&r.ekf));
    assert!(s.horizontal_rms <= 1.5, "{s:?}");
    for i in 0..3 {
        assert!((s.mean[i] - real_spp::RTKLIB_MEAN[i]).abs() <= 0.5, "{s:?}");
    }
    // The five epochs SPP refuses are still updated, with their five satellites; from the
    // tenth epoch on, every estimate is inside its own 3σ (the bounds of tests/tests/all/gnss.rs).
    assert!(r.ekf[115..]
        .iter()
        .all(|e| e.used == 5 && !e.predicted_only));
    let reference = estimator_core::nalgebra::Vector3::from(real_spp::REFERENCE);
    for e in &r.ekf[10..] {
        let err = e.enu_error(&reference).norm();
        let s = e.sigma.fixed_rows::<3>(0).norm();
        assert!(err < 3.0 * s, "tow {}: error {err} vs σ {s}", e.time.tow);
    }
    let o = &r.ekf_outage;
    assert!(o[60].predicted_only && o[61].predicted_only && !o[62].predicted_only);
    let sigma = |k: usize| o[k].sigma.fixed_rows::<3>(0).norm();
    assert!(sigma(59) < sigma(60) && sigma(60) < sigma(61) && sigma(62) < sigma(61));
}

/// The exercises: the first-order Sagnac formula agrees with the exact rotation to a
/// centimetre; the slant troposphere at 15° is the zenith one over sin 15° (Saastamoinen's
/// mapping is 1/cos z); RMS² = mean² + std² on RTKLIB's figure to the rounding of its digits.
#[test]
fn exercise_answers() {
    use estimator_core::nalgebra::Vector3;
    use estimator_models::gnss::corrections::{earth_rotation, saastamoinen, sagnac_range};
    use estimator_models::gnss::geodesy::{ecef_to_geodetic, SPEED_OF_LIGHT};
    use estimator_models::gnss::positioning::prepare_epoch;
    let Some((data, _)) = data() else { return };
    let rx = Vector3::from(real_spp::REFERENCE);
    let (sats, _) = prepare_epoch(&data.obs.epochs[0], &data.nav.ephemerides);
    for m in &sats {
        let tau = (m.position - rx).norm() / SPEED_OF_LIGHT;
        let exact = (earth_rotation(&m.position, tau) - rx).norm() - (m.position - rx).norm();
        // ω_e (x_s y_r − y_s x_r) / c written out.
        let by_hand =
            7.2921151467e-5 * (m.position.x * rx.y - m.position.y * rx.x) / SPEED_OF_LIGHT;
        assert!(
            (exact - by_hand).abs() < 0.01,
            "{}: {exact} vs {by_hand}",
            m.sat
        );
        assert!((sagnac_range(&m.position, &rx) - by_hand).abs() < 1e-9);
        assert!(exact.abs() < 40.0);
    }
    // Exercise 2: the range change between the receive and the transmit time is the range rate
    // (from the ephemeris' velocity) times the travel time, to centimetres.
    for m in &sats {
        let eph = estimator_models::gnss::ephemeris::select(
            &data.nav.ephemerides,
            m.sat,
            m.transmit_time,
        )
        .expect("an ephemeris");
        let at_rx = eph.state_at(data.obs.epochs[0].time).position;
        let change = (at_rx - rx).norm() - (m.position - rx).norm();
        let los = (m.position - rx).normalize();
        let tau = data.obs.epochs[0].time.diff(&m.transmit_time);
        let predicted = m.velocity.dot(&los) * tau;
        assert!(
            (change - predicted).abs() < 0.05,
            "{}: {change} vs {predicted}",
            m.sat
        );
    }
    let g = ecef_to_geodetic(&rx);
    let zenith = saastamoinen(g.lat, g.h, std::f64::consts::FRAC_PI_2, 0.7);
    let slant = saastamoinen(g.lat, g.h, 15f64.to_radians(), 0.7);
    assert!((slant * 15f64.to_radians().sin() - zenith).abs() < 1e-12);
    assert!((zenith - 2.408).abs() < 5e-4, "{zenith}");
    for i in 0..3 {
        let rms = real_spp::RTKLIB_MEAN[i].hypot(real_spp::RTKLIB_STD[i]);
        assert!(
            (rms - real_spp::RTKLIB_RMS[i]).abs() < 2e-3,
            "axis {i}: {rms}"
        );
    }
    let h = real_spp::RTKLIB_RMS[0].hypot(real_spp::RTKLIB_RMS[1]);
    assert!((h - real_spp::RTKLIB_HRMS_3D[0]).abs() < 1e-3, "{h}");
}
