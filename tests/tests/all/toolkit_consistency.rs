//! Consistency checks against outside answers: the Monte Carlo NEES and NIS of the accelerating
//! crane, correctly tuned (inside the χ² bounds at the expected fraction of steps) and mistuned
//! (outside); whiteness of white Gaussian noise (outside at the nominal rate, checked with an
//! exact binomial interval) and of an AR(1) sequence (fails at lag 1 with ρ ≈ φ); gating of
//! good measurements at 1 − p and of injected 20σ outliers.
#![allow(non_snake_case)]

use estimator_core::chi2;
use estimator_core::consistency::{whiteness, whiteness_scalar};
use estimator_core::gating::{Gate, GateLog, Gated};
use estimator_core::monte_carlo::{aggregate, Aggregate, ChaCha8Rng, MonteCarlo, RunRecord};
use estimator_core::nalgebra::{Matrix1, Matrix3, Vector1, Vector2, Vector3};
use estimator_core::{Ekf, ProcessNoise, Update};
use estimator_models::crane::{crane, simulate, Sample, SimConfig};
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};
use rand_distr::StandardNormal;

/// Scalings of the filter's noise relative to the simulator's (1 = correctly tuned).
#[derive(Clone, Copy)]
struct Tuning {
    q: f64,
    r: f64,
}

const TUNED: Tuning = Tuning { q: 1.0, r: 1.0 };

/// 10 s of the accelerating crane at 100 Hz, the laser at 10 Hz.
fn config() -> SimConfig {
    SimConfig {
        steps: 1000,
        ..SimConfig::default()
    }
}

fn gauss(rng: &mut ChaCha8Rng) -> f64 {
    rng.sample(StandardNormal)
}

/// The state the crane filter estimates: distance, speed, accelerometer bias.
fn truth(s: &Sample, cfg: &SimConfig) -> Vector3<f64> {
    Vector3::new(s.d, s.v, cfg.accel_bias)
}

/// One run of the crane filter on its own simulated data. The initial estimate is drawn from
/// N(truth, P0), so the correctly tuned filter is consistent from the first step. Records the
/// NEES and error after every step and the NIS of every laser update, and returns the
/// normalised innovations ν/√S alongside.
fn crane_run(
    cfg: &SimConfig,
    tuning: Tuning,
    rng: &mut ChaCha8Rng,
) -> estimator_core::Result<(RunRecord<3>, Vec<f64>)> {
    let data = simulate(cfg, rng.gen());
    let sd0 = Vector3::new(1.0, 0.5, 0.1);
    let x0 = truth(&data[0], cfg) + sd0.map(|s| s * gauss(rng));
    let mut ekf = Ekf::new(x0, Matrix3::from_diagonal(&sd0.component_mul(&sd0)))?;
    let noise = ProcessNoise {
        input_variance: Vector1::new(tuning.q * cfg.accel_std.powi(2)),
        random_walk: Vector3::zeros(),
    };
    let R = Matrix1::new(tuning.r * cfg.range_std.powi(2));
    let params = crane::StepParams { dt: cfg.dt };
    let mut record = RunRecord::new();
    let mut normalised = Vec::new();
    for w in data.windows(2) {
        let u = crane::Input { f: w[0].accel }.to_vector();
        ekf.predict(&crane::Step, &u, &params, &noise)?;
        if let Some(z) = w[1].range {
            let innovation = ekf.update(&crane::Range, &Vector1::new(z), &(), &R)?;
            record.record_innovation(&innovation)?;
            normalised.push(innovation.nu[0] / innovation.S[(0, 0)].sqrt());
        }
        record.record_filter(&truth(&w[1], cfg), &ekf)?;
    }
    Ok((record, normalised))
}

fn crane_monte_carlo(tuning: Tuning, runs: usize, seed: u64) -> Aggregate<3> {
    let cfg = config();
    let records = MonteCarlo::new(runs, seed)
        .unwrap()
        .run(|_, rng| crane_run(&cfg, tuning, rng).map(|(record, _)| record))
        .unwrap();
    aggregate(&records).unwrap()
}

/// Exact two-sided interval [lo, hi] of Binomial(n, p) holding at least `probability`:
/// P(X < lo) ≤ (1 − probability)/2 and P(X > hi) ≤ (1 − probability)/2.
fn binomial_interval(n: usize, p: f64, probability: f64) -> (usize, usize) {
    let tail = 0.5 * (1.0 - probability);
    let ln_ratio = (p / (1.0 - p)).ln();
    let mut ln_pmf = n as f64 * (1.0 - p).ln();
    let mut pmf = Vec::with_capacity(n + 1);
    for k in 0..=n {
        pmf.push(ln_pmf.exp());
        ln_pmf += ((n - k) as f64 / (k + 1) as f64).ln() + ln_ratio;
    }
    let mut below = 0.0;
    let mut lo = 0;
    while below + pmf[lo] <= tail {
        below += pmf[lo];
        lo += 1;
    }
    let mut above = 0.0;
    let mut hi = n;
    while above + pmf[hi] <= tail {
        above += pmf[hi];
        hi -= 1;
    }
    (lo, hi)
}

#[test]
fn binomial_interval_matches_the_normal_approximation() {
    // n = 10000, p = 0.01: mean 100, σ = 9.95; the 99.9 % interval is about 100 ± 3.29σ.
    let (lo, hi) = binomial_interval(10_000, 0.01, 0.999);
    assert!(
        (67..=71).contains(&lo) && (132..=135).contains(&hi),
        "{lo}..{hi}"
    );
    // Symmetric case, p = 1/2, n = 10: P(X ≤ 1) = 11/1024 ≈ 0.0107 > 0.005, P(X = 0) < 0.005.
    assert_eq!(binomial_interval(10, 0.5, 0.99), (1, 9));
}

/// The correctly tuned crane filter, 1000 runs in 20 independent batches of 50.
///
/// Within a run the NEES is strongly correlated in time (the bias error persists), so whether a
/// batch's averaged NEES sits inside its bounds is nearly one draw for all its steps: a single
/// batch of a consistent filter can have far fewer than 95 % of its steps inside (measured over
/// 40 batches of 100 runs: from 0.68 to 1.00, mean 0.951). The expected fraction, 0.95, is
/// checked on the pool of independent batches (their spread, about 0.08, gives the pooled
/// fraction a σ of about 0.02). Each batch's time-averaged NEES is inside its run-to-run 95 %
/// bound except at the binomial rate, and so is that of all 1000 runs. The NIS (1 dof) is white,
/// so its steps are independent: its χ² bounds, per step and for the time average, hold as such.
#[test]
fn tuned_crane_is_consistent() {
    let cfg = config();
    let (batches, per_batch) = (20, 50);
    let records = MonteCarlo::new(batches * per_batch, 2024)
        .unwrap()
        .run(|_, rng| crane_run(&cfg, TUNED, rng).map(|(record, _)| record))
        .unwrap();
    let (mut inside, mut steps, mut anees_outside) = (0, 0, 0);
    let (mut nis_inside, mut nis_steps, mut nis_average_outside) = (0, 0, 0);
    for batch in records.chunks(per_batch) {
        let agg = aggregate(batch).unwrap();
        let nees = agg.nees.summary(0.95).unwrap();
        inside += nees.inside;
        steps += nees.steps;
        if !agg
            .nees_time_average_bounds(0.95)
            .unwrap()
            .contains(nees.time_average)
        {
            anees_outside += 1;
        }
        let nis = agg.nis.as_ref().unwrap().summary(0.95).unwrap();
        nis_inside += nis.inside;
        nis_steps += nis.steps;
        if !nis.time_average_inside() {
            nis_average_outside += 1;
        }
    }
    // χ²(150)/50 at 95 %: against the Wilson–Hilferty approximation
    // k (1 − 2/(9k) ± 1.96 √(2/(9k)))³ = 117.98 and 185.80, good to ~0.01 at 150 dof.
    let b = aggregate(&records[..per_batch])
        .unwrap()
        .nees
        .bounds(0.95)
        .unwrap();
    let wh = |z: f64| 150.0 * (1.0 - 2.0 / 1350.0 + z * (2.0f64 / 1350.0).sqrt()).powi(3);
    assert!((b.lower * 50.0 - wh(-1.959_964)).abs() < 0.05, "{b:?}");
    assert!((b.upper * 50.0 - wh(1.959_964)).abs() < 0.05, "{b:?}");
    let fraction = inside as f64 / steps as f64;
    assert!(fraction >= 0.9, "NEES inside at {fraction:.3} of steps");
    let (_, hi) = binomial_interval(batches, 0.05, 0.999);
    assert!(
        anees_outside <= hi,
        "{anees_outside} of {batches} batch ANEES outside"
    );
    let all = aggregate(&records).unwrap();
    let ta = all.nees_time_average_bounds(0.95).unwrap();
    let anees = all.nees.time_average();
    assert!(ta.contains(anees), "ANEES {anees} outside {ta:?}");
    let nis_fraction = nis_inside as f64 / nis_steps as f64;
    let (lo, _) = binomial_interval(nis_steps, 0.95, 0.999);
    assert!(nis_inside >= lo, "NIS inside at {nis_fraction:.3} of steps");
    assert!(
        nis_average_outside <= hi,
        "{nis_average_outside} NIS averages outside"
    );
    let nis = all.nis.as_ref().unwrap().summary(0.95).unwrap();
    assert!(nis.time_average_inside(), "{nis:?}");
    eprintln!(
        "tuned: NEES inside at {fraction:.3} of steps, {anees_outside} of {batches} batch ANEES outside; \
         ANEES of all runs {anees:.4} in [{:.4}, {:.4}] (χ² bound of independent steps [{:.4}, {:.4}]); \
         NIS inside at {nis_fraction:.3}, average {:.4} in [{:.4}, {:.4}]",
        ta.lower,
        ta.upper,
        all.nees.time_average_bounds(0.95).unwrap().lower,
        all.nees.time_average_bounds(0.95).unwrap().upper,
        nis.time_average,
        nis.time_average_bounds.lower,
        nis.time_average_bounds.upper
    );
}

/// A filter told the laser is 10× more accurate than it is (R/10) is optimistic: its NEES and
/// NIS lie above the bounds.
#[test]
fn overconfident_crane_fails_above() {
    let agg = crane_monte_carlo(Tuning { q: 1.0, r: 0.1 }, 100, 2024);
    let nees = agg.nees.summary(0.95).unwrap();
    let ta = agg.nees_time_average_bounds(0.95).unwrap();
    assert!(nees.time_average > ta.upper, "{nees:?} vs {ta:?}");
    assert!(nees.above as f64 > 0.5 * nees.steps as f64, "{nees:?}");
    let nis = agg.nis.as_ref().unwrap().summary(0.95).unwrap();
    assert!(nis.time_average > nis.time_average_bounds.upper, "{nis:?}");
    assert!(nis.above as f64 > 0.5 * nis.steps as f64, "{nis:?}");
    eprintln!(
        "R/10: NEES above at {} of {} steps, ANEES {:.3}; NIS above at {} of {}, average {:.3}",
        nees.above, nees.steps, nees.time_average, nis.above, nis.steps, nis.time_average
    );
}

/// A filter with 10× the true accelerometer noise (Q × 10) and 10× the laser variance (R × 10)
/// is pessimistic: its NEES and NIS lie below the bounds.
#[test]
fn pessimistic_crane_fails_below() {
    let agg = crane_monte_carlo(Tuning { q: 10.0, r: 10.0 }, 100, 2024);
    let nees = agg.nees.summary(0.95).unwrap();
    let ta = agg.nees_time_average_bounds(0.95).unwrap();
    assert!(nees.time_average < ta.lower, "{nees:?} vs {ta:?}");
    assert!(nees.below as f64 > 0.5 * nees.steps as f64, "{nees:?}");
    let nis = agg.nis.as_ref().unwrap().summary(0.95).unwrap();
    assert!(nis.time_average < nis.time_average_bounds.lower, "{nis:?}");
    eprintln!(
        "Q×10, R×10: NEES below at {} of {} steps, ANEES {:.3}; NIS below at {} of {}, average {:.3}",
        nees.below, nees.steps, nees.time_average, nis.below, nis.steps, nis.time_average
    );
}

/// White Gaussian noise: 400 sequences of 1000, lags 1..=5 at 95 %. Each lag falls outside with
/// probability 0.05; the count of 2000 lags outside lies in the exact 99.9 % binomial interval.
#[test]
fn white_noise_passes_at_the_nominal_rate() {
    let mut rng = StdRng::seed_from_u64(77);
    let (sequences, lags) = (400, 5);
    let mut outside = 0;
    for _ in 0..sequences {
        let nu: Vec<f64> = (0..1000).map(|_| rng.sample(StandardNormal)).collect();
        outside += whiteness_scalar(&nu, lags, 0.95).unwrap().outside().len();
    }
    let (lo, hi) = binomial_interval(sequences * lags, 0.05, 0.999);
    assert!(
        (lo..=hi).contains(&outside),
        "{outside} of {} lags outside, expected in {lo}..={hi}",
        sequences * lags
    );
    eprintln!(
        "white scalar: {outside} of {} outside (interval {lo}..={hi})",
        sequences * lags
    );
}

/// White vector innovations with S = diag(1, 4): the statistic's variance is
/// tr(S²)/(K tr(S)²) = 17/(25 K), so the ±z/√K bound is conservative and a lag falls outside
/// with probability P(|N(0, 1)| > z·√(25/17)), the χ²(1) survival at z²·25/17.
#[test]
fn white_vector_noise_passes_at_the_conservative_rate() {
    let mut rng = StdRng::seed_from_u64(78);
    let (sequences, lags) = (400, 5);
    let mut outside = 0;
    let mut z = 0.0;
    for _ in 0..sequences {
        let nu: Vec<Vector2<f64>> = (0..1000)
            .map(|_| {
                Vector2::new(
                    rng.sample::<f64, _>(StandardNormal),
                    2.0 * rng.sample::<f64, _>(StandardNormal),
                )
            })
            .collect();
        let w = whiteness(&nu, lags, 0.95).unwrap();
        z = w.z;
        outside += w.outside().len();
    }
    let rate = chi2::survival(1, z * z * 25.0 / 17.0).unwrap();
    assert!((rate - 0.0175).abs() < 5e-4, "rate {rate}");
    let (lo, hi) = binomial_interval(sequences * lags, rate, 0.999);
    assert!(
        (lo..=hi).contains(&outside),
        "{outside} of {} lags outside, expected in {lo}..={hi}",
        sequences * lags
    );
    eprintln!(
        "white 2-vector: {outside} of {} outside (rate {rate:.4}, interval {lo}..={hi})",
        sequences * lags
    );
}

/// An AR(1) sequence xₖ = 0.8 xₖ₋₁ + wₖ is strongly correlated: it fails at lag 1 with
/// ρ̄(1) ≈ 0.8 (sampling σ √((1 − φ²)/K) ≈ 0.027) and ρ̄(2) ≈ 0.64.
#[test]
fn ar1_sequence_fails_at_lag_one() {
    let mut rng = StdRng::seed_from_u64(5);
    let phi = 0.8;
    let mut x = 0.0;
    let nu: Vec<f64> = (0..500)
        .map(|_| {
            x = phi * x + rng.sample::<f64, _>(StandardNormal);
            x
        })
        .collect();
    let w = whiteness_scalar(&nu, 3, 0.95).unwrap();
    assert!(w.lags[0].is_outside(), "{w:?}");
    assert!(!w.is_white());
    assert_eq!(w.outside()[0], 1);
    assert!(
        (w.lags[0].rho - phi).abs() < 0.1,
        "ρ̄(1) = {}",
        w.lags[0].rho
    );
    assert!(
        (w.lags[1].rho - phi * phi).abs() < 0.15,
        "ρ̄(2) = {}",
        w.lags[1].rho
    );
}

/// The normalised innovations ν/√S of the correctly tuned crane filter are white (the
/// innovations of an optimal filter are a white sequence): over 200 runs of 99 updates, lags
/// 1..=3, the count outside the 95 % bound lies in its exact 99.9 % binomial interval. A
/// sluggish filter (R × 100: it trusts the laser too little) leaves positively correlated
/// innovations and fails at lag 1 in most runs.
#[test]
fn tuned_crane_innovations_are_white() {
    let cfg = config();
    let (runs, lags) = (200, 3);
    let outside = |tuning: Tuning| -> Vec<Vec<usize>> {
        MonteCarlo::new(runs, 99)
            .unwrap()
            .run(|_, rng| -> estimator_core::Result<Vec<usize>> {
                let (_, nu) = crane_run(&cfg, tuning, rng)?;
                Ok(whiteness_scalar(&nu, lags, 0.95)?.outside())
            })
            .unwrap()
    };
    let tuned: usize = outside(TUNED).iter().map(Vec::len).sum();
    let (lo, hi) = binomial_interval(runs * lags, 0.05, 0.999);
    assert!(
        (lo..=hi).contains(&tuned),
        "{tuned} of {} lags outside, expected in {lo}..={hi}",
        runs * lags
    );
    let mistuned = outside(Tuning { q: 1.0, r: 100.0 });
    let lag1 = mistuned.iter().filter(|o| o.first() == Some(&1)).count();
    assert!(
        lag1 > runs / 2,
        "lag 1 outside in {lag1} of {runs} mistuned runs"
    );
    eprintln!(
        "crane innovations: tuned {tuned} of {} lags outside ({lo}..={hi}); R×100 fails at lag 1 in {lag1} of {runs} runs",
        runs * lags
    );
}

/// Gating on simulated data: a 0.99 gate on a consistent filter rejects good laser readings at
/// 1 %, checked with the exact 99.9 % binomial interval, and every injected outlier of 20σ, σ
/// the innovation's standard deviation √S. (20 laser σ would not do: while the prior σ of the
/// distance is ~1 m, 20 × 5 cm is well inside S and rightly accepted, and the corrupted filter
/// then rejects good readings.)
#[test]
fn gate_rejects_good_measurements_at_one_percent_and_every_outlier() {
    let cfg = config();
    let gate = Gate::new(0.99).unwrap();
    let logs = MonteCarlo::new(100, 7)
        .unwrap()
        .run(|_, rng| -> estimator_core::Result<(GateLog, GateLog)> {
            let data = simulate(&cfg, rng.gen());
            let sd0 = Vector3::new(1.0, 0.5, 0.1);
            let x0 = truth(&data[0], &cfg) + sd0.map(|s| s * gauss(rng));
            let mut ekf = Ekf::new(x0, Matrix3::from_diagonal(&sd0.component_mul(&sd0)))?;
            let noise = ProcessNoise {
                input_variance: Vector1::new(cfg.accel_std.powi(2)),
                random_walk: Vector3::zeros(),
            };
            let R = Matrix1::new(cfg.range_std.powi(2));
            let params = crane::StepParams { dt: cfg.dt };
            let (mut good, mut bad) = (GateLog::new(), GateLog::new());
            let mut updates = 0;
            for w in data.windows(2) {
                let u = crane::Input { f: w[0].accel }.to_vector();
                ekf.predict(&crane::Step, &u, &params, &noise)?;
                if let Some(z) = w[1].range {
                    updates += 1;
                    // Every 5th reading is a 20σ outlier of random sign, σ = √S at the prior.
                    let outlier = updates % 5 == 0;
                    let z = if outlier {
                        let sign = if rng.gen::<bool>() { 1.0 } else { -1.0 };
                        let S = ekf.covariance()[(0, 0)] + R[(0, 0)];
                        z + sign * 20.0 * S.sqrt()
                    } else {
                        z
                    };
                    let update = Update::with_r(&R).gate(gate);
                    let outcome: Gated<1> = ekf
                        .fuse(&crane::Range, &Vector1::new(z), &(), &update)?
                        .into_gated();
                    let log = if outlier { &mut bad } else { &mut good };
                    log.record("laser", w[1].t, &outcome);
                }
            }
            Ok((good, bad))
        })
        .unwrap();
    let good_total: usize = logs.iter().map(|(g, _)| g.total()).sum();
    let good_rejected: usize = logs.iter().map(|(g, _)| g.rejected()).sum();
    let bad_total: usize = logs.iter().map(|(_, b)| b.total()).sum();
    let bad_rejected: usize = logs.iter().map(|(_, b)| b.rejected()).sum();
    assert_eq!(good_total + bad_total, 100 * 99);
    let (lo, hi) = binomial_interval(good_total, 0.01, 0.999);
    assert!(
        (lo..=hi).contains(&good_rejected),
        "{good_rejected} of {good_total} good readings rejected, expected in {lo}..={hi}"
    );
    assert_eq!(bad_rejected, bad_total, "every 20σ outlier is rejected");
    // Each rejection is logged with an NIS above the χ²(1) 0.99 quantile, 6.635.
    for (g, b) in &logs {
        for r in g.rejections.iter().chain(&b.rejections) {
            assert!(r.nis > r.threshold && (r.threshold - 6.635).abs() < 1e-3);
        }
    }
    eprintln!(
        "gate: {good_rejected} of {good_total} good rejected (interval {lo}..={hi}), {bad_rejected} of {bad_total} outliers"
    );
}
