//! The Monte Carlo runner on the crane filters: bit-identical results on any number of threads,
//! a failing run reported with its index, one run reproducible alone, and the aggregated RMS
//! error against the closed form of the stationary crane (the error of a mean of n readings has
//! variance R/n).
#![allow(non_snake_case)]

use estimator_core::chi2;
use estimator_core::monte_carlo::{aggregate, ChaCha8Rng, MonteCarlo, RunRecord};
use estimator_core::nalgebra::{Matrix1, Matrix3, SVector, Vector1, Vector3};
use estimator_core::{Ekf, Error, Measurement, Process, ProcessNoise};
use estimator_models::crane::{crane, simulate, stationary, SimConfig};
use rand::Rng;
use rand_distr::StandardNormal;

/// One run of the accelerating crane filter (as in `toolkit_consistency`), with the laser
/// variance the filter is told given per run.
fn crane_run(
    cfg: &SimConfig,
    r: f64,
    rng: &mut ChaCha8Rng,
) -> estimator_core::Result<RunRecord<3>> {
    let data = simulate(cfg, rng.gen());
    let sd0 = Vector3::new(1.0, 0.5, 0.1);
    let truth = |d: f64, v: f64| Vector3::new(d, v, cfg.accel_bias);
    let x0 = truth(data[0].d, data[0].v) + sd0.map(|s| s * rng.sample::<f64, _>(StandardNormal));
    let mut ekf = Ekf::new(x0, Matrix3::from_diagonal(&sd0.component_mul(&sd0)))?;
    let noise = ProcessNoise {
        input_variance: Vector1::new(cfg.accel_std.powi(2)),
        random_walk: Vector3::zeros(),
    };
    let params = crane::StepParams { dt: cfg.dt };
    let mut record = RunRecord::new();
    for w in data.windows(2) {
        ekf.predict(
            &crane::Step,
            &crane::Input { f: w[0].accel }.to_vector(),
            &params,
            &noise,
        )?;
        if let Some(z) = w[1].range {
            let innovation = ekf.update(&crane::Range, &Vector1::new(z), &(), &Matrix1::new(r))?;
            record.record_innovation(&innovation)?;
        }
        record.record_filter(&truth(w[1].d, w[1].v), &ekf)?;
    }
    Ok(record)
}

fn config() -> SimConfig {
    SimConfig {
        steps: 300,
        ..SimConfig::default()
    }
}

fn bits(records: &[RunRecord<3>]) -> Vec<u64> {
    records
        .iter()
        .flat_map(|r| {
            r.nees()
                .iter()
                .chain(r.nis())
                .chain(r.errors().iter().flat_map(|e| e.iter()))
                .map(|x| x.to_bits())
                .collect::<Vec<_>>()
        })
        .collect()
}

/// 24 runs on 1 thread, on 4 threads and on the global pool give the same bits, in run order.
#[test]
fn results_are_bit_identical_whatever_the_thread_count() {
    let cfg = config();
    let r = cfg.range_std.powi(2);
    let mc = MonteCarlo::new(24, 31).unwrap();
    let run = |mc: &MonteCarlo| mc.run(|_, rng| crane_run(&cfg, r, rng)).unwrap();
    let one = run(&mc.clone().with_threads(1).unwrap());
    let four = run(&mc.clone().with_threads(4).unwrap());
    let global = run(&mc);
    assert_eq!(one.len(), 24);
    assert_eq!(bits(&one), bits(&four));
    assert_eq!(bits(&one), bits(&global));
    assert_eq!(aggregate(&one).unwrap(), aggregate(&four).unwrap());
    // Run 17 alone, from its own generator, is run 17 of the set.
    let alone = crane_run(&cfg, r, &mut mc.rng(17)).unwrap();
    assert_eq!(bits(&[alone]), bits(&one[17..18]));
    // The runs are different draws.
    assert_ne!(one[0].nees(), one[1].nees());
}

/// A run whose filter is given a negative laser variance fails (R is refused); it is reported
/// with its index and error, and the others are still run.
#[test]
fn a_failing_run_is_reported_with_its_index() {
    let cfg = config();
    let mc = MonteCarlo::new(12, 5).unwrap();
    let f = |run: usize, rng: &mut ChaCha8Rng| {
        let r = if run == 4 || run == 9 {
            -10.0
        } else {
            cfg.range_std.powi(2)
        };
        crane_run(&cfg, r, rng)
    };
    let failures = mc.run(f).unwrap_err();
    assert_eq!(failures.runs, 12);
    let idx: Vec<usize> = failures.failures.iter().map(|f| f.run).collect();
    assert_eq!(idx, vec![4, 9]);
    assert!(failures.failures.iter().all(|f| matches!(
        f.error,
        Error::InvalidArgument {
            what: "measurement noise R",
            ..
        }
    )));
    let all = mc.run_all(f);
    assert_eq!(all.iter().filter(|o| o.is_ok()).count(), 10);
    assert!(all[4].is_err() && all[5].is_ok());
}

/// The stationary crane started from its first reading is the running mean of the readings:
/// after n readings the error has variance R/n. Over N = 400 runs, N·RMS²/(R/n) is χ²(N); it lies
/// in the 99.9 % χ²(400) interval at n = 2, 10 and 100. Since P = R/n exactly, the Monte Carlo
/// averaged NEES is that statistic divided by N.
#[test]
fn rms_error_matches_the_closed_form_of_the_running_mean() {
    let runs = 400;
    let cfg = SimConfig {
        v0: 0.0,
        accel_amplitude: 0.0,
        range_every: 1,
        steps: 100,
        ..SimConfig::default()
    };
    let R = stationary::Range.default_variance().unwrap()[0];
    let records = MonteCarlo::new(runs, 8)
        .unwrap()
        .run(|_, rng| -> estimator_core::Result<RunRecord<1>> {
            let data = simulate(&cfg, rng.gen());
            let readings: Vec<f64> = data.iter().filter_map(|s| s.range).collect();
            let truth = Vector1::new(cfg.d0);
            let mut ekf = Ekf::new(Vector1::new(readings[0]), Matrix1::new(R))?;
            let mut record = RunRecord::new();
            record.record_filter(&truth, &ekf)?;
            let none = SVector::<f64, 0>::zeros();
            for z in &readings[1..] {
                ekf.predict(
                    &stationary::Step,
                    &none,
                    &(),
                    &stationary::Step.default_noise(),
                )?;
                ekf.update_default(&stationary::Range, &Vector1::new(*z), &())?;
                record.record_filter(&truth, &ekf)?;
            }
            Ok(record)
        })
        .unwrap();
    let agg = aggregate(&records).unwrap();
    let rms = agg.rms_series(0).unwrap();
    assert_eq!(rms.len(), 100);
    let (lo, hi) = chi2::interval(runs, 0.999).unwrap();
    for n in [2usize, 10, 100] {
        let statistic = runs as f64 * rms[n - 1].powi(2) / (R / n as f64);
        assert!(
            (lo..=hi).contains(&statistic),
            "n = {n}: N·RMS²/(R/n) = {statistic}, χ²({runs}) 99.9 % interval [{lo}, {hi}]"
        );
        eprintln!(
            "n = {n}: RMS {:.5} vs σ/√n = {:.5}",
            rms[n - 1],
            (R / n as f64).sqrt()
        );
    }
    // P after n readings is exactly R/n, so the averaged NEES is the same statistic over N.
    for n in [2usize, 10, 100] {
        let expected = rms[n - 1].powi(2) / (R / n as f64);
        let nees = agg.nees.values()[n - 1];
        assert!(
            (nees - expected).abs() < 1e-9 * expected,
            "n = {n}: {nees} vs {expected}"
        );
    }
    assert!(agg.nis.is_none());
}
