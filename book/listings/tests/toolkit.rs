//! The chapter "Beyond the EKF: iterated EKF, UKF and smoothing": its outputs are current, and
//! the rankings it claims are the ones computed — on the far-off range–bearing update the EKF's
//! NEES is far outside its χ² bounds, the UKF's inside them and the iterated EKF's close to
//! them with the smallest error; on the car the three agree; the smoother beats the forward
//! filter and is consistent over seeds.
#![allow(non_snake_case)]

use estimator_book::check::central_jacobian;
use estimator_book::ekf::{nees_report, NeesLine};
use estimator_book::generated::check_or_bless;
use estimator_book::toolkit::{
    car_comparison, car_comparison_report, position_rms, range_bearing_figure,
    range_bearing_report, range_bearing_trials, smoothed_car, smoother_figure, smoother_report,
    tracker, tracker_prior, OUTAGE, SMOOTHING, TRIALS,
};
use estimator_core::consistency::mean_bounds;
use estimator_core::iterated::IteratedOptions;
use estimator_core::monte_carlo::{aggregate, MonteCarlo};
use estimator_core::nalgebra::{Matrix2, Vector2};
use estimator_core::{Ekf, Measurement, Method, Update};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

#[test]
fn range_bearing_ranking_is_computed() {
    let (trials, seed) = TRIALS;
    let [ekf, iekf, ukf] = range_bearing_trials(trials, seed);
    let b = mean_bounds(2, trials, 0.99).unwrap();
    eprintln!("{ekf:?}\n{iekf:?}\n{ukf:?}");
    // The EKF is overconfident by far more than sampling can explain ...
    assert!(ekf.anees > 10.0 * b.upper, "{ekf:?}");
    // ... the UKF is consistent ...
    assert!(b.contains(ukf.anees), "{ukf:?} {b:?}");
    // ... the iterated EKF is near consistent and the most accurate, the EKF the least.
    assert!(
        iekf.anees < 2.0 * b.upper && iekf.anees < ekf.anees / 10.0,
        "{iekf:?}"
    );
    assert!(
        iekf.rms < ukf.rms && ukf.rms < ekf.rms,
        "{ekf:?} {iekf:?} {ukf:?}"
    );
    // The EKF's σ along the line of sight is about the range's σ; its error there is many times it.
    assert!(ekf.rms_along > 5.0 * ekf.sigma_along);
    check_or_bless("toolkit-range-bearing.svg", &range_bearing_figure());
    check_or_bless(
        "toolkit-range-bearing.txt",
        &range_bearing_report(&[ekf, iekf, ukf], trials),
    );
}

/// The iterated update's fixed point zeroes the gradient of the MAP cost
/// ½‖z − h(x)‖²_R⁻¹ + ½‖x − x⁻‖²_P⁻⁻¹, computed here independently (h's Jacobian by central
/// differences of the model's value) — the Gauss–Newton reading of the iterated EKF.
#[test]
fn iterated_update_minimises_the_map_cost() {
    let (x0, P0) = tracker_prior();
    let R = Matrix2::from_diagonal(&tracker::RangeBearing.default_variance().unwrap());
    let mut g = ChaCha8Rng::seed_from_u64(9);
    let mut converged = 0;
    for _ in 0..20 {
        let truth = x0 + Vector2::new(g.gen_range(-4.0..4.0), g.gen_range(-60.0..60.0));
        let z = tracker::RangeBearing.value(&truth, &());
        let mut iekf = Ekf::new(x0, P0).unwrap();
        let iterated = Update::with_r(&R).method(Method::Iterated(IteratedOptions::default()));
        let out = iekf
            .fuse(&tracker::RangeBearing, &z, &(), &iterated)
            .unwrap();
        let x = *iekf.state();
        let h = |x: &Vector2<f64>| tracker::RangeBearing.value(x, &());
        let J = central_jacobian(h, &x);
        let gradient = -J.transpose() * R.try_inverse().unwrap() * (z - h(&x))
            + P0.try_inverse().unwrap() * (x - x0);
        // Relative to the size of either term.
        let scale = (P0.try_inverse().unwrap() * (x - x0)).norm().max(1e-9);
        if out.converged {
            converged += 1;
            assert!(
                gradient.norm() < 1e-5 * scale.max(1.0),
                "gradient {gradient} at {x}"
            );
        }
    }
    // Not vacuous: most of these updates converge (86.6 % of the chapter's trials do).
    assert!(converged >= 14, "only {converged} of 20 converged");
}

#[test]
fn car_comparison_is_computed() {
    let (runs, seconds) = (8, 15.0);
    let rows = car_comparison(runs, seconds, 3);
    // Mildly nonlinear: the three filters agree to 1 % in ANEES and RMS.
    let (a, r) = (rows[0].1, rows[0].2);
    for (_, anees, rms) in &rows {
        assert!(
            (anees - a).abs() < 0.01 * a && (rms - r).abs() < 0.01 * r,
            "{rows:?}"
        );
    }
    check_or_bless(
        "toolkit-car.txt",
        &car_comparison_report(&rows, runs, seconds),
    );
}

#[test]
fn smoother_beats_the_filter_and_is_consistent() {
    let (seed, secs) = SMOOTHING;
    let s = smoothed_car(secs, seed, &mut ChaCha8Rng::seed_from_u64(seed + 1)).unwrap();
    let inside = |t: f64| t >= OUTAGE.0 && t < OUTAGE.1;
    let (f, sm) = (
        position_rms(&s.t, &s.forward, inside),
        position_rms(&s.t, &s.smoothed, inside),
    );
    assert!(sm < 0.5 * f, "smoothed {sm} forward {f}");
    // At the last epoch the smoother is the filter.
    let last = s.t.len() - 1;
    assert!((s.smoothed[last] - s.forward[last]).norm() < 1e-12);
    // Smoothing never loses information: σ_{k|N} ≤ σ_{k|k} for every state and epoch.
    for (a, b) in s.smoothed_sigma.iter().zip(&s.forward_sigma) {
        assert!((0..8).all(|i| a[i] <= b[i] * (1.0 + 1e-9)));
    }
    check_or_bless("toolkit-smoother.txt", &smoother_report(&s));
    check_or_bless("toolkit-smoother.svg", &smoother_figure(&s));
    // Over seeds: the smoothed estimates' time-averaged NEES inside its 99 % run-to-run bound.
    let records = MonteCarlo::new(12, 17)
        .unwrap()
        .run(|_, rng| smoothed_car(20.0, rng.gen(), rng).map(|s| s.smoothed_record))
        .unwrap();
    let agg = aggregate(&records).unwrap();
    let bounds = agg.nees_time_average_bounds(0.99).unwrap();
    let anees = agg.nees.time_average();
    assert!(bounds.contains(anees), "{anees} {bounds:?}");
    let line = NeesLine {
        what: "RTS smoother, car case 3",
        runs: (records.len(), 20.0),
        states: 8,
        anees,
        bound: (bounds.lower, bounds.upper),
    };
    check_or_bless("toolkit-smoother-nees.txt", &nees_report(&[line]));
}

// ---------------------------------------------------------------------------------------------
// The exercises' numbers, computed independently.

/// Exercise 1: the default sigma-point weights for n = 2 and for the car's augmented n = 11.
#[test]
fn exercise_1_sigma_weights() {
    use estimator_core::ukf::UnscentedParameters;
    let p = UnscentedParameters::default();
    let w = p.weights(2).unwrap();
    assert_eq!((w.lambda, w.mean0, w.cov0, w.other), (0.0, 0.0, 2.0, 0.25));
    assert!((w.spread - 2f64.sqrt()).abs() < 1e-15);
    let w = p.weights(11).unwrap();
    assert!((w.spread - 11f64.sqrt()).abs() < 1e-15 && (w.other - 1.0 / 22.0).abs() < 1e-15);
    assert_eq!(2 * w.n + 1, 23);
}

/// Exercise 2: the mean range of the prior, by the EKF (h at the mean), the UT and a seeded
/// Monte Carlo; and ½ tr(∇²h P) = 4.5 m, the bias the EKF misses.
#[test]
fn exercise_2_the_mean_range() {
    use estimator_core::ukf::{unscented_transform, UnscentedParameters};
    use rand_distr::StandardNormal;
    let (x0, P0) = tracker_prior();
    let range = |x: &Vector2<f64>| estimator_core::nalgebra::Vector1::new(x.norm());
    let ekf = range(&x0)[0];
    let ut = unscented_transform(&x0, &P0, &UnscentedParameters::default(), range)
        .unwrap()
        .mean[0];
    let by_hand = 0.25 * ((100.0 + 2f64.sqrt() * 2.0) + (100.0 - 2f64.sqrt() * 2.0))
        + 0.5 * 100f64.hypot(2f64.sqrt() * 30.0);
    assert!((ut - by_hand).abs() < 1e-9, "{ut} {by_hand}");
    let mut g = ChaCha8Rng::seed_from_u64(4);
    let n = 400_000;
    let mut sum = 0.0;
    for _ in 0..n {
        let a: f64 = g.sample(StandardNormal);
        let b: f64 = g.sample(StandardNormal);
        sum += (100.0 + 2.0 * a).hypot(30.0 * b);
    }
    let mc = sum / n as f64;
    // ½ tr(∇²h P): ∇²h at (100, 0) is diag(0, 1/100).
    let half_trace = 0.5 * P0[(1, 1)] / 100.0;
    assert!((half_trace - 4.5).abs() < 1e-12);
    assert!((ekf - 100.0).abs() < 1e-12);
    assert!((ut - mc).abs() < 0.1 && (mc - ekf) > 4.0, "{mc}");
    assert!((ut - 104.314).abs() < 5e-4);
    // The solution's figure, seeded: 104.243 m; and the Monte Carlo's standard error
    // (σ of the range ≈ 6 m over 400 000 draws ≈ 0.01 m) cannot explain its gap to the
    // second-order 104.5 m, the fourth-order term −3σ⁴/(8r³) = −0.30 m does.
    assert!((mc - 104.243).abs() < 5e-4, "{mc}");
    let fourth = -3.0 * 30f64.powi(4) / (8.0 * 100f64.powi(3));
    assert!((fourth + 0.30).abs() < 5e-3, "{fourth}");
    assert!((mc - (ekf + half_trace + fourth)).abs() < 0.1, "{mc}");
}

/// Exercise 3: the steady-state smoother of a scalar random walk with q = 0.1, r = 2:
/// P⁻ = 0.5, K = 0.2, P⁺ = 0.4, P_s = P⁺ P⁻/(P⁺ + P⁻) = 2/9; run and compared.
#[test]
fn exercise_3_smoothed_random_walk() {
    use estimator_core::nalgebra::{matrix, vector};
    use estimator_core::smoother::Recording;
    use estimator_core::Kf;
    let (q, r) = (0.1_f64, 2.0_f64);
    let p_prior = (q + (q * q + 4.0 * q * r).sqrt()) / 2.0;
    assert!((p_prior - 0.5).abs() < 1e-15);
    let k = p_prior / (p_prior + r);
    let p_post = (1.0 - k) * p_prior;
    assert!((k - 0.2).abs() < 1e-15 && (p_post - 0.4).abs() < 1e-15);
    let p_smooth = p_post * p_prior / (p_post + p_prior);
    assert!((p_smooth - 2.0 / 9.0).abs() < 1e-15);
    let mut kf = Kf::with_observer(vector![0.0], matrix![25.0], Recording::new()).unwrap();
    for i in 0..200 {
        kf.predict(&matrix![1.0], &matrix![q]).unwrap();
        kf.update(&matrix![1.0], &vector![(i as f64 * 0.1).sin()], &matrix![r])
            .unwrap();
    }
    let smoothed = kf.observer().smooth(kf.estimate()).unwrap();
    let filtered = kf.observer().filtered(kf.estimate());
    assert!((filtered[100].P[(0, 0)] - p_post).abs() < 1e-12);
    assert!((smoothed[100].P[(0, 0)] - p_smooth).abs() < 1e-12);
}
