//! GNSS pseudorange positioning: the pv model's symbolic Jacobians (snapshot) and their finite
//! differences, a seeded Monte Carlo run of the EKF on simulated satellites (NEES and NIS in
//! their χ² bounds), and single-point positioning and the EKF on the RTKLIB test data against
//! the README's RTK reference and RTKLIB's own epoch-by-epoch solution.
#![allow(non_snake_case, clippy::needless_range_loop)]

use crate::common;

use common::{check_measurement, check_process, proptest_config as config};
use estimator_core::monte_carlo::{aggregate, MonteCarlo, RunRecord};
use estimator_core::nalgebra::{Matrix1, SMatrix, SVector, Vector1, Vector3};
use estimator_core::{Ekf, Process};
use estimator_models::gnss::geodesy::ecef_to_enu;
use estimator_models::gnss::positioning::{
    enu_statistics, read_rtklib_pos, run_ekf, spp, EkfOptions, NoSolution, SppOptions,
};
use estimator_models::gnss::pseudorange::{
    discrete_q, pv, simulate, ProcessNoiseDensities, SimConfig, SimEpoch,
};
use estimator_models::gnss::rinex;
use proptest::prelude::*;
use rand::Rng;
use rand_distr::StandardNormal;

#[test]
fn pv_symbolic_jacobians() {
    insta::assert_snapshot!(common::listing(pv::SYMBOLIC));
}

proptest! {
    #![proptest_config(config(300))]

    /// The model is homogeneous in length, so its symbolic Jacobians are checked at points of
    /// kilometre size: at ECEF magnitudes (10⁷ m) the checker's step 10⁻⁶·|x| and rounding of
    /// the values leave finite differences good to only 10⁻⁵.
    #[test]
    fn pv_against_finite_differences(
        p in prop::array::uniform3(-1.0e3..1.0e3f64),
        v in prop::array::uniform3(-10.0..10.0f64),
        clock in prop::array::uniform2(-100.0..100.0f64),
        sat in prop::array::uniform3(-3.0e3..3.0e3f64),
        sat_vel in prop::array::uniform3(-4.0..4.0f64),
        dt in 0.01..60.0f64,
        seed in any::<u64>(),
    ) {
        let mut x = SVector::<f64, 8>::zeros();
        x.fixed_rows_mut::<3>(0).copy_from(&Vector3::from(p));
        x.fixed_rows_mut::<3>(3).copy_from(&Vector3::from(v));
        x[6] = clock[0];
        x[7] = clock[1] / 10.0;
        let none = SVector::<f64, 0>::zeros();
        let user = |x: &SVector<f64, 8>, _: &SVector<f64, 0>| pv::step(&pv::State::from_vector(x), dt).to_vector();
        check_process(&pv::Step, user, &x, &none, &pv::StepParams { dt }, seed);
        let sat = Vector3::from(sat);
        // Keep the satellite away from the receiver (the range is not differentiable at 0).
        prop_assume!((sat - x.fixed_rows::<3>(0)).norm() > 100.0);
        let h = |x: &SVector<f64, 8>| Vector1::new(pv::pseudorange(&pv::State::from_vector(x), &sat));
        check_measurement(&pv::Pseudorange, h, &x, &pv::PseudorangeParams { sat }, seed);
        let sat_vel = Vector3::from(sat_vel);
        let h = |x: &SVector<f64, 8>| Vector1::new(pv::range_rate(&pv::State::from_vector(x), &sat, &sat_vel));
        check_measurement(&pv::RangeRate, h, &x, &pv::RangeRateParams { sat, sat_vel }, seed);
    }
}

/// The random walks the model declares are the default densities (to the 3 digits of the
/// attributes): q_v on v, S_b = c² h₀/2 on b, S_d = 2π² c² h₋₂ on d.
#[test]
fn declared_noise_matches_the_densities() {
    let noise = pv::Step.default_noise();
    let n = ProcessNoiseDensities::default();
    let expect = [0.0, 0.0, 0.0, n.q_v, n.q_v, n.q_v, n.s_b, n.s_d];
    assert_eq!(&noise.random_walk.as_slice()[..3], &[0.0; 3]);
    for i in 3..8 {
        let rel = (noise.random_walk[i] - expect[i]).abs() / expect[i];
        assert!(
            rel < 2e-3,
            "state {i}: {} vs {}",
            noise.random_walk[i],
            expect[i]
        );
    }
    assert!(
        (n.s_b - 8.988e-3).abs() < 1e-6 && (n.s_d - 3.548e-2).abs() < 1e-5,
        "{n:?}"
    );
}

/// Runs the pv EKF over simulated epochs: predict with the exact Q between epochs, one scalar
/// update per satellite. All satellites are fused; the NIS of the first four of each epoch is
/// recorded, so that every run has the same number (the count above the mask varies).
fn run_filter(
    data: &[SimEpoch],
    x0: SVector<f64, 8>,
    P0: SMatrix<f64, 8, 8>,
    Q: &SMatrix<f64, 8, 8>,
    R: &Matrix1<f64>,
    dt: f64,
) -> estimator_core::Result<(Ekf<8>, RunRecord<8>)> {
    let mut ekf = Ekf::new(x0, P0)?;
    let mut record = RunRecord::new();
    for (k, epoch) in data.iter().enumerate() {
        if k > 0 {
            ekf.predict_with_q(&pv::Step, &SVector::zeros(), &pv::StepParams { dt }, Q)?;
        }
        for (i, o) in epoch.observations.iter().enumerate() {
            let nu = ekf.update(
                &pv::Pseudorange,
                &Vector1::new(o.pseudorange),
                &pv::PseudorangeParams { sat: o.position },
                R,
            )?;
            if i < 4 {
                record.record_innovation(&nu)?;
            }
        }
        record.record_filter(&epoch.x, &ekf)?;
    }
    Ok((ekf, record))
}

/// Seeded Monte Carlo: 100 runs of 300 s, the filter started from the prior the truth is drawn
/// from, the exact Q of the simulator, one scalar pseudorange update per satellite. The Monte
/// Carlo averaged NEES (8 dof) and NIS (1 dof) stay inside their 95 % χ² bounds at ≥ 90 % of the
/// steps, their time averages inside theirs, and the position converges to metres from 100 m.
#[test]
fn ekf_on_simulated_satellites_converges_and_is_consistent() {
    let cfg = SimConfig::default();
    let Q = discrete_q(cfg.dt, &cfg.noise);
    let sd0 =
        SVector::<f64, 8>::from_column_slice(&[100.0, 100.0, 100.0, 2.0, 2.0, 2.0, 1.0e4, 100.0]);
    let P0 = SMatrix::<f64, 8, 8>::from_diagonal(&sd0.map(|s| s * s));
    let R = Matrix1::new(cfg.pseudorange_std.powi(2));
    let mc = MonteCarlo::new(100, 2024).unwrap();
    let records = mc
        .run(|_, rng| -> estimator_core::Result<(RunRecord<8>, f64)> {
            let mut x0 = cfg.x0;
            let dx =
                SVector::<f64, 8>::from_fn(|i, _| sd0[i] * rng.sample::<f64, _>(StandardNormal));
            x0 += dx;
            let data = simulate(&SimConfig { x0, ..cfg.clone() }, rng);
            let (ekf, record) = run_filter(&data, cfg.x0, P0, &Q, &R, cfg.dt)?;
            let last = data.last().unwrap();
            let err = (ekf.state().fixed_rows::<3>(0) - last.x.fixed_rows::<3>(0)).norm();
            Ok((record, err))
        })
        .unwrap();
    let final_errors: Vec<f64> = records.iter().map(|r| r.1).collect();
    let records: Vec<RunRecord<8>> = records.into_iter().map(|r| r.0).collect();
    common::assert_nees_and_nis_consistent(&records);
    let rms = (final_errors.iter().map(|e| e * e).sum::<f64>() / final_errors.len() as f64).sqrt();
    assert!(
        rms < 5.0,
        "final 3D position RMS {rms} m from 173 m at the start"
    );
}

/// A mistuned filter (R four times too small) fails the same NIS test: the test can fail.
#[test]
fn overconfident_filter_fails_the_nis_test() {
    let cfg = SimConfig {
        steps: 100,
        ..SimConfig::default()
    };
    let Q = discrete_q(cfg.dt, &cfg.noise);
    let P0 = SMatrix::<f64, 8, 8>::from_diagonal(&SVector::from_column_slice(&[
        1e4, 1e4, 1e4, 4.0, 4.0, 4.0, 1e8, 1e4,
    ]));
    let R = Matrix1::new(cfg.pseudorange_std.powi(2) / 4.0);
    let mc = MonteCarlo::new(20, 7).unwrap();
    let records = mc
        .run(|_, rng| -> estimator_core::Result<RunRecord<8>> {
            let data = simulate(&cfg, rng);
            Ok(run_filter(&data, cfg.x0, P0, &Q, &R, cfg.dt)?.1)
        })
        .unwrap();
    let nis = aggregate(&records)
        .unwrap()
        .nis
        .unwrap()
        .summary(0.95)
        .unwrap();
    assert!(
        !nis.time_average_inside() && nis.time_average > 2.0,
        "{}",
        nis.time_average
    );
}

// ---------------------------------------------------------------- real data

/// The README's reference position: the mean of 115 RTK-fixed epochs against GSI 3040.
const REFERENCE: [f64; 3] = [-3976219.1868, 3382371.6036, 3652511.1412];
/// RTKLIB 2.4.3's SPP mean ENU error on this file, from the README.
const RTKLIB_MEAN: [f64; 3] = [-0.656, 0.844, 1.633];

fn data_dir() -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("data/gnss/rtklib-0759")
}

fn load() -> (rinex::ObsFile, rinex::NavFile) {
    let dir = data_dir();
    (
        rinex::read_obs(&dir.join("07590920.05o")).unwrap(),
        rinex::read_nav(&dir.join("07590920.05n")).unwrap(),
    )
}

/// The acceptance test of the issue: SPP on every epoch; the mean ENU error within 0.5 m of
/// RTKLIB's on every axis and the horizontal RMS within 1.5 m. The epochs without a solution
/// are RTKLIB's five (GDOP 31.7 to 47.5 after 00:57:00).
#[test]
fn spp_on_the_rtklib_file_meets_the_acceptance_bounds() {
    let (obs, nav) = load();
    let solutions = spp(&obs, &nav, &SppOptions::default());
    assert_eq!(solutions.len(), 120);
    let reference = Vector3::from(REFERENCE);
    let errors: Vec<_> = solutions
        .iter()
        .filter_map(|s| s.result.as_ref().ok())
        .map(|f| f.enu_error(&reference))
        .collect();
    let stats = enu_statistics(&errors).unwrap();
    println!("SPP: {stats:?}");
    for i in 0..3 {
        assert!(
            (stats.mean[i] - RTKLIB_MEAN[i]).abs() <= 0.5,
            "axis {i}: mean {} vs RTKLIB {}",
            stats.mean[i],
            RTKLIB_MEAN[i]
        );
    }
    assert!(
        stats.horizontal_rms <= 1.5,
        "horizontal RMS {}",
        stats.horizontal_rms
    );
    let refused: Vec<_> = solutions.iter().filter(|s| s.result.is_err()).collect();
    assert_eq!(refused.len(), 5);
    for s in &refused {
        assert!(s.time.tow >= 521_850.0, "tow {}", s.time.tow);
        match s.result.as_ref().unwrap_err() {
            NoSolution::Gdop(g) => assert!((31.0..48.0).contains(g), "GDOP {g}"),
            other => panic!("tow {}: {other}", s.time.tow),
        }
    }
    // DOP of a fix against the unweighted covariance geometry: PDOP² = GDOP² − TDOP².
    let f = solutions[0].result.as_ref().unwrap();
    assert!(f.dop.pdop < f.dop.gdop && f.dop.hdop < f.dop.pdop && f.dop.vdop < f.dop.pdop);
}

/// Epoch by epoch against RTKLIB's `rtklib_spp.pos`, made with the same options: the same 115
/// epochs and satellite counts, and positions within 5 cm (RTKLIB's iteration stops at 0.1 mm
/// steps; the rest is its linearised Sagnac term and rounding of the output to 0.1 mm).
#[test]
fn spp_matches_rtklib_epoch_by_epoch() {
    let (obs, nav) = load();
    let text = std::fs::read_to_string(data_dir().join("rtklib_spp.pos")).unwrap();
    let rtklib = read_rtklib_pos(&text).unwrap();
    assert_eq!(rtklib.len(), 115);
    let reference = Vector3::from(REFERENCE);
    let solutions = spp(&obs, &nav, &SppOptions::default());
    let mut worst: f64 = 0.0;
    let mut matched = 0;
    for s in &solutions {
        let row = rtklib.iter().find(|r| r.time.diff(&s.time).abs() < 0.5);
        match (&s.result, row) {
            (Ok(f), Some(r)) => {
                let d = ecef_to_enu(&f.position, &reference) - ecef_to_enu(&r.position, &reference);
                worst = worst.max(d.norm());
                assert_eq!(f.satellites.len(), r.satellites, "tow {}", s.time.tow);
                // RTKLIB's time column is the receive time minus the clock bias.
                let t = s.time.add_seconds(-f.clock_bias / 299_792_458.0);
                assert!(
                    t.diff(&r.time).abs() < 1e-3,
                    "tow {} vs {}",
                    t.tow,
                    r.time.tow
                );
                matched += 1;
            }
            (Err(_), None) => {}
            (a, b) => panic!(
                "tow {}: ours {:?}, RTKLIB {:?}",
                s.time.tow,
                a.as_ref().map(|f| f.position),
                b
            ),
        }
    }
    assert_eq!(matched, 115);
    println!("largest difference to RTKLIB: {worst:.4} m");
    assert!(worst < 0.05, "largest difference to RTKLIB {worst} m");
}

/// The EKF over the file: every epoch has an estimate, it is close to the reference (horizontal
/// RMS below SPP's bound) and inside its own 3σ, whose scatter is smaller than SPP's.
#[test]
fn ekf_over_the_file() {
    let (obs, nav) = load();
    let reference = Vector3::from(REFERENCE);
    let (epochs, _) = run_ekf(&obs, &nav, &EkfOptions::default()).unwrap();
    assert_eq!(epochs.len(), 120);
    let errors: Vec<_> = epochs.iter().map(|e| e.enu_error(&reference)).collect();
    let stats = enu_statistics(&errors).unwrap();
    println!("EKF: {stats:?}");
    assert!(stats.horizontal_rms <= 1.5, "{stats:?}");
    for i in 0..3 {
        assert!((stats.mean[i] - RTKLIB_MEAN[i]).abs() <= 0.5, "{stats:?}");
    }
    // The last five epochs (GDOP > 30 for SPP) are still updated by the filter with 5 satellites.
    assert!(epochs[115..]
        .iter()
        .all(|e| e.used == 5 && !e.predicted_only));
    for e in &epochs[10..] {
        let err = e.enu_error(&reference).norm();
        let s = (e.sigma[0].powi(2) + e.sigma[1].powi(2) + e.sigma[2].powi(2)).sqrt();
        assert!(err < 3.0 * s, "tow {}: error {err} vs σ {s}", e.time.tow);
    }
}

/// A 60 s outage in the middle: two epochs of prediction only, the position σ growing at each,
/// the estimate within 3σ of the reference throughout, and the filter back to its pre-outage σ
/// and error within a few epochs of the outage's end.
#[test]
fn ekf_predicts_through_a_60_s_outage_and_recovers() {
    let (obs, nav) = load();
    let reference = Vector3::from(REFERENCE);
    let start = obs.epochs[60].time;
    let options = EkfOptions {
        outage: Some((start, 60.0)),
        ..EkfOptions::default()
    };
    let (epochs, P) = run_ekf(&obs, &nav, &options).unwrap();
    let (plain, _) = run_ekf(&obs, &nav, &EkfOptions::default()).unwrap();
    let sigma3 = |k: usize| {
        let s = epochs[k].sigma;
        (s[0] * s[0] + s[1] * s[1] + s[2] * s[2]).sqrt()
    };
    assert!(epochs[60].predicted_only && epochs[61].predicted_only);
    assert!(!epochs[59].predicted_only && !epochs[62].predicted_only);
    assert!(
        sigma3(60) > sigma3(59) && sigma3(61) > sigma3(60),
        "{} {} {}",
        sigma3(59),
        sigma3(60),
        sigma3(61)
    );
    // The position covariance grows by at least the process noise of the clock and velocity.
    let trace = |k: usize| P[k].fixed_view::<3, 3>(0, 0).trace();
    assert!(trace(61) > trace(59) * 1.5);
    for k in 55..75 {
        let err = epochs[k].enu_error(&reference).norm();
        assert!(
            err < 3.0 * sigma3(k),
            "epoch {k}: error {err}, σ {}",
            sigma3(k)
        );
    }
    // Recovered: ten epochs later, σ within 10 % and the position within 0.5 m of the run
    // without an outage.
    let s_plain = {
        let s = plain[72].sigma;
        (s[0] * s[0] + s[1] * s[1] + s[2] * s[2]).sqrt()
    };
    assert!(
        (sigma3(72) - s_plain).abs() < 0.1 * s_plain,
        "{} vs {s_plain}",
        sigma3(72)
    );
    assert!((epochs[72].position() - plain[72].position()).norm() < 0.5);
}

/// Without an ephemeris, every epoch is refused with a reason, none panics, and the EKF has no
/// first fix.
#[test]
fn no_ephemeris_means_no_solution_with_a_reason() {
    let (obs, mut nav) = load();
    nav.ephemerides.clear();
    for s in spp(&obs, &nav, &SppOptions::default()) {
        assert_eq!(
            s.result.unwrap_err(),
            NoSolution::TooFewSatellites { usable: 0 }
        );
    }
    assert!(run_ekf(&obs, &nav, &EkfOptions::default()).is_err());
}
