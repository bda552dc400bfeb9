//! The chapter "Checking a filter; sensors at different rates": the well-tuned crane filter
//! passes the NEES, NIS and whiteness checks, the mistuned ones fail them, the whiteness test on
//! white noise rejects at its nominal rate; the tables and figures are rendered into
//! `book/src/generated/kalman-checking-*` (`ESTIMATOR_BLESS=1` rewrites them).
#![allow(non_snake_case)]

use estimator_book::generated::check_or_bless;
use estimator_book::kalman_checking::*;
use estimator_core::consistency::{mean_bounds, whiteness_scalar, ChiSquareSeries};
use estimator_core::monte_carlo::Aggregate;
use estimator_core::monte_carlo::ChaCha8Rng;
use estimator_core::nalgebra::{matrix, vector};
use estimator_core::{chi2, Kf};
use estimator_models::crane::SimConfig;
use rand::{Rng, SeedableRng};
use rand_distr::StandardNormal;
use statrs::distribution::{ContinuousCDF, StudentsT};

const RUNS: usize = 30;
const SEED: u64 = 2026;

#[test]
fn the_tuned_filter_passes_and_the_mistuned_ones_fail() {
    let cfg = config();
    let mut verdicts = Vec::new();
    let mut single = Vec::new();
    let mut tuned_records = Vec::new();
    for tuning in Tuning::ALL {
        let records = monte_carlo(tuning, &cfg, RUNS, SEED).unwrap();
        let v = verdict(tuning, &records).unwrap();
        println!("{v:?}");
        single.push((tuning, records[0].clone()));
        verdicts.push(v);
        if tuning == Tuning::Tuned {
            tuned_records = records;
        }
    }
    the_time_average_has_its_run_to_run_bound(&tuned_records, verdicts[0].anees);
    let text = verdict_table(&verdicts, &cfg);
    println!("{text}");

    // The bounds are χ² intervals: recompute them from estimator_core::chi2 directly.
    let (lo, hi) = chi2::interval(3 * RUNS, PROBABILITY).unwrap();
    assert!((verdicts[0].nees_bounds.0 - lo / RUNS as f64).abs() < 1e-12);
    assert!((verdicts[0].nees_bounds.1 - hi / RUNS as f64).abs() < 1e-12);
    let readings = single[0].1.nis.len();
    let (lo, hi) = chi2::interval(RUNS * readings, PROBABILITY).unwrap();
    let n = (RUNS * readings) as f64;
    assert!((verdicts[0].nis_bounds.0 - lo / n).abs() < 1e-12);
    assert!((verdicts[0].nis_bounds.1 - hi / n).abs() < 1e-12);

    let [tuned, q_small, r_large, no_bias] = [0, 1, 2, 3].map(|i| &verdicts[i]);
    // The well-tuned filter passes all three.
    assert!(tuned.nees_passes(), "{tuned:?}");
    assert!(tuned.nis_passes(), "{tuned:?}");
    assert!(tuned.whiteness_passes(), "{tuned:?}");
    // Q too small: optimistic (NEES and NIS too large), innovations correlated.
    assert!(!q_small.nees_passes() && q_small.anees > q_small.nees_bounds.1);
    assert!(!q_small.nis_passes() && q_small.nis_mean > q_small.nis_bounds.1);
    assert!(!q_small.whiteness_passes());
    // R too large: pessimistic (NEES and NIS too small).
    assert!(!r_large.nees_passes() && r_large.anees < r_large.nees_bounds.0);
    assert!(!r_large.nis_passes() && r_large.nis_mean < r_large.nis_bounds.0);
    // The bias left out: optimistic and correlated.
    assert!(!no_bias.nees_passes() && no_bias.anees > no_bias.nees_bounds.1);
    assert!(!no_bias.whiteness_passes());
    check_or_bless("kalman-checking-verdicts.txt", &text);

    // The figures: one run of the well-tuned filter and one of Q too small (and, for the
    // distance, the filter without the bias).
    let [t, q, _, b] = [0, 1, 2, 3].map(|i| (single[i].0, &single[i].1));
    // In the well-tuned run the bias estimate ends inside its 3σ about the truth; with Q too
    // small it does not know how wrong it is.
    let last = t.1.b_post.last().unwrap();
    assert!((last.0 - t.1.b_true.last().unwrap()).abs() < 3.0 * last.1);
    // What the chapter reads off the bias figure: the well-tuned truth inside b̂ ± 3σ at every
    // reading; with Q too small a 3σ below 0.002 m/s² by 20 s and the truth outside it over
    // the whole of 17 s … 48 s.
    for ((t_k, &(b, s)), &truth) in t.1.t.iter().zip(&t.1.b_post).zip(&t.1.b_true) {
        assert!((b - truth).abs() < 3.0 * s, "well tuned, t = {t_k}");
    }
    for ((t_k, &(b, s)), &truth) in q.1.t.iter().zip(&q.1.b_post).zip(&q.1.b_true) {
        if *t_k >= 20.0 {
            assert!(3.0 * s < 0.002, "Q too small, t = {t_k}: 3σ = {}", 3.0 * s);
        }
        if (17.0..=48.0).contains(t_k) {
            assert!((b - truth).abs() > 3.0 * s, "Q too small, t = {t_k}");
        }
    }
    // and off the whiteness figure: with Q too small ρ(20) is still about 0.3.
    let rho20 = whiteness_of(q.1).unwrap().lags[MAX_LAG - 1].rho;
    assert!((0.25..0.35).contains(&rho20), "{rho20}");
    let bias = bias_figure(&[(t.0, t.1, 0.0), (t.0, t.1, 10.0), (q.0, q.1, 10.0)]);
    check_or_bless("kalman-checking-bias.svg", &bias);
    check_or_bless(
        "kalman-checking-position.svg",
        &position_figure(&[t, q, b], 5.0),
    );
    check_or_bless(
        "kalman-checking-whiteness.svg",
        &whiteness_figure(&[t, q]).unwrap(),
    );
    let wt = whiteness_text(&[t, q, (single[2].0, &single[2].1), b]).unwrap();
    println!("{wt}");
    check_or_bless("kalman-checking-whiteness.txt", &wt);
}

/// On white noise the test rejects each lag at its nominal rate: 5 % at 95 %.
/// The time-averaged NEES of the well-tuned filter against the run-to-run bound (the one the
/// other chapters use, explained here) and the χ² bound of independent steps.
fn the_time_average_has_its_run_to_run_bound(records: &[Record], anees: f64) {
    let a = time_average(records, 0.99).unwrap();
    println!("{a:?}");
    // The same ANEES as the verdict's (the mean over steps of the run-averaged NEES).
    assert!((a.anees - anees).abs() < 1e-12 * anees);
    // t for 29 degrees of freedom at 0.995, from a published table (NIST/SEMATECH 1.3.6.7.2:
    // 2.756).
    assert!((a.t - 2.756).abs() < 5e-4, "{}", a.t);
    // The library's bound from the same run averages is the same.
    let library = Aggregate::<3> {
        runs: a.runs,
        nees: ChiSquareSeries::new(vec![a.anees], 3, a.runs).unwrap(),
        nis: None,
        mean_error: Vec::new(),
        rms_error: Vec::new(),
        nees_run_averages: a.run_averages.clone(),
    }
    .nees_time_average_bounds(0.99)
    .unwrap();
    assert!((library.lower - a.run_to_run.0).abs() < 1e-12);
    assert!((library.upper - a.run_to_run.1).abs() < 1e-12);
    // The steps of a run are correlated: the runs' averages spread several times more than
    // independent steps would make them.
    assert!(a.spread > 3.0 * a.independent_spread, "{a:?}");
    // The consistent filter is inside the run-to-run bound.
    assert!(
        (a.run_to_run.0..=a.run_to_run.1).contains(&a.anees),
        "{a:?}"
    );
    // The χ² bound is the narrower by the ratio of the spreads.
    let width = |b: (f64, f64)| b.1 - b.0;
    assert!(width(a.chi2) < width(a.run_to_run) / 2.0, "{a:?}");
    check_or_bless(
        "kalman-checking-time-average.txt",
        &time_average_text(&a, 0.99),
    );

    // The chapter's "why 99 %": five filters at once fail at least one bound for 23 % of the
    // seed choices at 95 %, 4.9 % at 99 %; for 16 runs the 99 % bound is 1.38 times the 95 %
    // one (t quantiles 2.947 and 2.131, NIST/SEMATECH 1.3.6.7.2).
    assert!((1.0 - 0.95f64.powi(5) - 0.226).abs() < 1e-3);
    assert!((1.0 - 0.99f64.powi(5) - 0.049).abs() < 1e-3);
    let t16 = |p: f64| StudentsT::new(0.0, 1.0, 15.0).unwrap().inverse_cdf(p);
    assert!((t16(0.995) - 2.947).abs() < 5e-4 && (t16(0.975) - 2.131).abs() < 5e-4);
    assert!((t16(0.995) / t16(0.975) - 1.38).abs() < 5e-3);
}

#[test]
fn the_whiteness_test_on_white_noise_rejects_at_its_nominal_rate() {
    let mut rng = ChaCha8Rng::seed_from_u64(9);
    let (sequences, k) = (400, 120);
    let mut outside = 0;
    for _ in 0..sequences {
        let nu: Vec<f64> = (0..k).map(|_| rng.sample(StandardNormal)).collect();
        outside += whiteness_scalar(&nu, MAX_LAG, 0.95)
            .unwrap()
            .outside()
            .len();
    }
    let trials = (sequences * MAX_LAG) as f64;
    let rate = outside as f64 / trials;
    // Binomial: σ of the rate is √(0.05·0.95/8000) ≈ 0.0024; allow 4σ. The autocorrelation
    // estimate of a short sequence is slightly biased (−1/K), which moves the rate a little.
    assert!(
        (rate - 0.05).abs() < 4.0 * (0.05f64 * 0.95 / trials).sqrt(),
        "{rate}"
    );
    // And it is the rate the verdict allows for.
    let v_limit = 0.05 + 3.09 * (0.05f64 * 0.95 / (RUNS * MAX_LAG) as f64).sqrt();
    assert!(rate < v_limit);
}

#[test]
fn prediction_filtering_and_smoothing() {
    let cfg = config();
    let mut rng = ChaCha8Rng::seed_from_u64(SEED);
    let (text, figure) = prediction_filtering_smoothing(&cfg, SEED, &mut rng, 3.0).unwrap();
    println!("{text}");
    check_or_bless("kalman-checking-pfs.txt", &text);
    check_or_bless("kalman-checking-rates.svg", &figure);
}

/// Exercise 1: the 95 % bounds of a 3-state NEES averaged over 30 runs, from chi2 and from the
/// Wilson–Hilferty approximation χ²(ν) ≈ ν (1 − 2/(9ν) ± z √(2/(9ν)))³.
#[test]
fn exercise_nees_bounds() {
    let b = mean_bounds(3, 30, 0.95).unwrap();
    let nu = 90.0f64;
    let wh = |z: f64| nu * (1.0 - 2.0 / (9.0 * nu) + z * (2.0 / (9.0 * nu)).sqrt()).powi(3) / 30.0;
    assert!((b.lower - wh(-1.959964)).abs() < 5e-3, "{}", b.lower);
    assert!((b.upper - wh(1.959964)).abs() < 5e-3, "{}", b.upper);
    assert!(
        (b.lower - 2.19).abs() < 0.005 && (b.upper - 3.94).abs() < 0.005,
        "{b:?}"
    );
    // One run, one step: χ²(3) at 95 %, [0.216, 9.348].
    let one = mean_bounds(3, 1, 0.95).unwrap();
    assert!((one.lower - 0.216).abs() < 1e-3 && (one.upper - 9.348).abs() < 1e-3);
}

/// Exercise 2: with 20 lags each outside with probability 5 %, a white sequence has at least
/// one outside with probability 1 − 0.95²⁰ ≈ 0.64 (if the lags were independent); by simulation.
#[test]
fn exercise_some_lag_is_usually_outside() {
    let p_any = 1.0 - 0.95f64.powi(20);
    assert!((p_any - 0.6415).abs() < 1e-4);
    let mut rng = ChaCha8Rng::seed_from_u64(4);
    let sequences = 1000;
    let mut any = 0;
    for _ in 0..sequences {
        let nu: Vec<f64> = (0..120).map(|_| rng.sample(StandardNormal)).collect();
        any += usize::from(!whiteness_scalar(&nu, 20, 0.95).unwrap().is_white());
    }
    let f = any as f64 / sequences as f64;
    assert!((f - p_any).abs() < 0.06, "{f}");
}

/// Exercise 3: a random walk x_{k+1} = x_k + w, w ~ N(0, q), read every m steps with variance
/// r. Just before a reading the filter settles at P⁻ with P⁻² − m q P⁻ − m q r = 0 (the crane
/// chapter's steady state with q → m q).
#[test]
fn exercise_steady_state_with_a_slow_sensor() {
    let (q, r, m) = (1e-4f64, 0.0025f64, 50usize);
    let qm = m as f64 * q;
    let prior = (qm + (qm * qm + 4.0 * qm * r).sqrt()) / 2.0;
    let post = prior * r / (prior + r);
    let mut kf = Kf::new(vector![0.0], matrix![1.0]).unwrap();
    let (mut last_prior, mut last_post) = (0.0, 0.0);
    for k in 1..=50 * m {
        kf.predict(&matrix![1.0], &matrix![q]).unwrap();
        if k % m == 0 {
            last_prior = kf.covariance()[(0, 0)];
            kf.update(&matrix![1.0], &vector![0.0], &matrix![r])
                .unwrap();
            last_post = kf.covariance()[(0, 0)];
        }
    }
    assert!((last_prior - prior).abs() < 1e-12, "{last_prior} {prior}");
    assert!((last_post - post).abs() < 1e-12);
    // The numbers of the solution.
    assert!((prior - 0.006830).abs() < 1e-6, "{prior}");
    assert!((post - 0.001830).abs() < 1e-6, "{post}");
}

/// Exercise 5: the 95 % bounds of one run's time-averaged scalar NIS over K = 120 readings.
#[test]
fn exercise_single_run_nis_bounds() {
    let b = mean_bounds(1, 120, 0.95).unwrap();
    assert!(
        (b.lower - 0.763).abs() < 1e-3 && (b.upper - 1.268).abs() < 1e-3,
        "{b:?}"
    );
}

/// With the crane chapter's better accelerometer (σ 0.02 m/s²) the laser's noise dominates the
/// innovations: a Q 100 times too small still fails the NEES, but the innovations barely notice.
#[test]
fn with_a_good_accelerometer_only_the_nees_sees_a_small_q() {
    let cfg = SimConfig {
        accel_std: 0.02,
        ..config()
    };
    let v = verdicts(&cfg, &[Tuning::Tuned, Tuning::QTooSmall], RUNS, SEED).unwrap();
    println!("{v:?}");
    assert!(v[0].nees_passes() && v[0].nis_passes() && v[0].whiteness_passes());
    assert!(!v[1].nees_passes());
    // The NIS moves by a few per cent only (against 83 % with the cheaper accelerometer).
    assert!(v[1].nis_mean < 1.1, "{}", v[1].nis_mean);
    check_or_bless("kalman-checking-good-imu.txt", &verdict_table(&v, &cfg));
}

#[test]
fn four_state_with_sensors_at_two_rates() {
    let cfg = config();
    let mut rng = ChaCha8Rng::seed_from_u64(SEED + 1);
    let text = four_state_multirate(&cfg, SEED + 1, &mut rng).unwrap();
    println!("{text}");
    // 100 accelerometer updates and 2 laser updates a second.
    assert!(text.contains(&format!("{:>9}", cfg.steps - 1)));
    check_or_bless("kalman-checking-four-state.txt", &text);
}

/// Exercise 4: R too small and Q too large, which the chapter's table does not run. Both make
/// the gain too large, and the filter chases the noise: consecutive innovations are negatively
/// correlated. R too small makes S and P too small (NIS and NEES above their bounds), Q too
/// large makes P too large (NEES and NIS below).
#[test]
fn exercise_the_other_two_mistakes() {
    let cfg = config();
    let mut verdicts = Vec::new();
    let mut text = String::new();
    for tuning in [Tuning::RTooSmall, Tuning::QTooLarge] {
        let records = monte_carlo(tuning, &cfg, 10, SEED).unwrap();
        let v = verdict(tuning, &records).unwrap();
        let rho1: f64 = records
            .iter()
            .map(|r| whiteness_of(r).unwrap().lags[0].rho)
            .sum::<f64>()
            / records.len() as f64;
        // Negatively correlated at lag 1, by much more than the band (0.18 for one run).
        assert!(rho1 < -0.18, "{tuning:?}: {rho1}");
        assert!(!v.whiteness_passes());
        text.push_str(&format!(
            "{:<18} mean ρ(1) over the runs: {rho1:.3}\n",
            tuning.name()
        ));
        verdicts.push(v);
    }
    let (r_small, q_large) = (&verdicts[0], &verdicts[1]);
    assert!(r_small.nis_mean > r_small.nis_bounds.1 && r_small.anees > r_small.nees_bounds.1);
    assert!(q_large.nis_mean < q_large.nis_bounds.0 && q_large.anees < q_large.nees_bounds.0);
    // Q too large lowers the NIS far less than R too large does (0.085 in the main table).
    assert!(q_large.nis_mean > 0.5);
    let table = verdict_table(&verdicts, &cfg) + "\n" + &text;
    check_or_bless("kalman-checking-other-two.txt", &table);
}
