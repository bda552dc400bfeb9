//! Listings of the chapter "Beyond the EKF: iterated EKF, UKF and smoothing"
//! (`book/src/toolkit.md`).
//!
//! - a strongly nonlinear update: a precise range and a coarse bearing to a target 100 m away
//!   whose prior is wide across the line of sight, fused once by the EKF, the iterated EKF and
//!   the UKF over many seeded trials ([`range_bearing_trials`]);
//! - the same three filters on the 2D car, a mildly nonlinear problem ([`car_comparison`]);
//! - the Rauch–Tung–Striebel smoother on the car through a sensor outage, forward against
//!   smoothed error ([`smoothed_car`], [`smoother_figure`]).
#![allow(non_snake_case)]

use std::fmt::Write;

use estimator_core::consistency::{mean_bounds, nees};
use estimator_core::iterated::IteratedOptions;
use estimator_core::model;
use estimator_core::monte_carlo::RunRecord;
use estimator_core::nalgebra::{Matrix2, SMatrix, SVector, Vector2};
use estimator_core::smoother::Recording;
use estimator_core::ukf::Ukf;
use estimator_core::{Ekf, Measurement, Method, Process, Update, UpdateReport};
use estimator_models::car::{both, simulate, Sample, SimConfig};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;

use crate::ekf::{figure_of_eight, imu, ranges_and_compass, sd0_both, truth8};
use crate::figure::{dashed, panel, plus_minus, series, svg};

// ANCHOR: toolkit_tracker
/// A target in the plane seen from a sensor at the origin: its range and bearing.
#[model]
pub mod tracker {
    use estimator_core::nalgebra::Vector2;

    /// The target's position (m).
    pub struct State {
        /// East (m).
        pub px: f64,
        /// North (m).
        pub py: f64,
    }

    /// Range (σ = 0.5 m) and bearing (σ = 0.1 rad) from the origin.
    #[measurement(std = [0.5, 0.1])]
    pub fn range_bearing(x: &State) -> Vector2<f64> {
        Vector2::new((x.px * x.px + x.py * x.py).sqrt(), x.py.atan2(x.px))
    }
}
// ANCHOR_END: toolkit_tracker

/// The prior of the range–bearing problem: 100 m east of the sensor, σ 2 m along the line of
/// sight and 30 m across it (a bearing known to 0.3 rad).
pub fn tracker_prior() -> (Vector2<f64>, Matrix2<f64>) {
    (
        Vector2::new(100.0, 0.0),
        Matrix2::from_diagonal(&Vector2::new(2.0 * 2.0, 30.0 * 30.0)),
    )
}

/// The outcome of one filter over the trials.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrialSummary {
    /// The filter's name.
    pub name: &'static str,
    /// NEES averaged over the trials (2 degrees of freedom).
    pub anees: f64,
    /// RMS of the position error (m).
    pub rms: f64,
    /// RMS of the error along the line of sight (x, m).
    pub rms_along: f64,
    /// Mean of the filter's own σ along the line of sight (m).
    pub sigma_along: f64,
    /// Mean number of linearisations (1 for the EKF, 0 for the UKF, which makes none).
    pub iterations: f64,
    /// Share of the trials whose iterated update met its tolerance (1 for the others).
    pub converged: f64,
}

// ANCHOR: toolkit_three_updates
/// The same reading `z` fused from the same prior (`x0`, `P0`) three ways: the EKF, the iterated
/// EKF (with the outcome of its iterations) and the UKF, each after its update.
///
/// # Panics
///
/// If a filter fails (it does not on this problem: the test runs it).
fn three_updates(
    x0: Vector2<f64>,
    P0: Matrix2<f64>,
    z: &Vector2<f64>,
    R: &Matrix2<f64>,
) -> (Ekf<2>, Ekf<2>, UpdateReport<2>, Ukf<2>) {
    let mut ekf = Ekf::new(x0, P0).expect("a valid prior");
    ekf.update(&tracker::RangeBearing, z, &(), R)
        .expect("the EKF update");
    let mut iekf = Ekf::new(x0, P0).expect("a valid prior");
    let iterated = Update::with_r(R).method(Method::Iterated(IteratedOptions::default()));
    let it = iekf
        .fuse(&tracker::RangeBearing, z, &(), &iterated)
        .expect("the iterated update");
    let mut ukf = Ukf::new(x0, P0).expect("a valid prior");
    ukf.update(&tracker::RangeBearing, z, &(), R)
        .expect("the UKF update");
    (ekf, iekf, it, ukf)
}
// ANCHOR_END: toolkit_three_updates

/// The range–bearing comparison: `trials` seeded trials, each a truth drawn from the prior and
/// one noisy measurement, fused once by each filter. Returns the EKF's, the iterated EKF's and
/// the UKF's summaries, in that order.
///
/// # Panics
///
/// If a filter fails (it does not on this problem: the test runs it).
pub fn range_bearing_trials(trials: usize, seed: u64) -> [TrialSummary; 3] {
    let (x0, P0) = tracker_prior();
    let L = P0.cholesky().expect("P0 is positive definite").l();
    let R = Matrix2::from_diagonal(&tracker::RangeBearing.default_variance().expect("declared"));
    let sd = R.diagonal().map(f64::sqrt);
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let n =
        |rng: &mut ChaCha8Rng| Vector2::new(rng.sample(StandardNormal), rng.sample(StandardNormal));
    let mut sums = [[0.0; 6]; 3];
    for _ in 0..trials {
        let truth = x0 + L * n(&mut rng);
        let z = tracker::RangeBearing.value(&truth, &()) + sd.component_mul(&n(&mut rng));
        let (ekf, iekf, it, ukf) = three_updates(x0, P0, &z, &R);
        let results = [
            (*ekf.state(), *ekf.covariance(), 1.0, true),
            (
                *iekf.state(),
                *iekf.covariance(),
                it.iterations as f64,
                it.converged,
            ),
            (*ukf.state(), *ukf.covariance(), 0.0, true),
        ];
        for (sum, (x, P, iterations, converged)) in sums.iter_mut().zip(results) {
            let e = truth - x;
            sum[0] += nees(&truth, &x, &P).expect("P is positive definite");
            sum[1] += e.norm_squared();
            sum[2] += e.x * e.x;
            sum[3] += P[(0, 0)].sqrt();
            sum[4] += iterations;
            sum[5] += f64::from(u8::from(converged));
        }
    }
    let n = trials as f64;
    let names = ["EKF", "iterated EKF", "UKF"];
    std::array::from_fn(|i| TrialSummary {
        name: names[i],
        anees: sums[i][0] / n,
        rms: (sums[i][1] / n).sqrt(),
        rms_along: (sums[i][2] / n).sqrt(),
        sigma_along: sums[i][3] / n,
        iterations: sums[i][4] / n,
        converged: sums[i][5] / n,
    })
}

/// The number of trials and the seed of the chapter's range–bearing comparison.
pub const TRIALS: (usize, u64) = (2000, 42);

/// The printed table of the range–bearing comparison, with the 99 % bounds of the ANEES.
pub fn range_bearing_report(summaries: &[TrialSummary; 3], trials: usize) -> String {
    let b = mean_bounds(2, trials, 0.99).expect("valid bounds");
    let mut s = format!(
        "One update of a range (σ 0.5 m) and bearing (σ 0.1 rad) to a target 100 m away,\n\
         prior σ 2 m along and 30 m across the line of sight; {trials} seeded trials.\n\
         A consistent filter's ANEES (2 states) lies in [{:.3}, {:.3}] (99 %).\n\n",
        b.lower, b.upper
    );
    let _ = writeln!(
        s,
        "{:<14} {:>8} {:>9} {:>15} {:>13} {:>11} {:>10}",
        "filter", "ANEES", "RMS (m)", "RMS along (m)", "σ along (m)", "linearised", "converged"
    );
    for t in summaries {
        let lin = if t.iterations == 0.0 {
            "none".to_string()
        } else {
            format!("{:.2}×", t.iterations)
        };
        let converged = if t.name == "iterated EKF" {
            format!("{:.1} %", 100.0 * t.converged)
        } else {
            "–".to_string()
        };
        let _ = writeln!(
            s,
            "{:<14} {:>8.3} {:>9.3} {:>15.3} {:>13.3} {:>11} {:>10}",
            t.name, t.anees, t.rms, t.rms_along, t.sigma_along, lin, converged
        );
    }
    s
}

/// The truth of the chapter's single range–bearing picture: 0.35 rad (20°) off the prior's
/// bearing, 100.5 m away — a little over one prior σ across the line of sight.
pub fn picture_truth() -> Vector2<f64> {
    let (r, b) = (100.5_f64, 0.35_f64);
    Vector2::new(r * b.cos(), r * b.sin())
}

/// The 3σ ellipse of (x, P) as points.
fn ellipse(x: &Vector2<f64>, P: &Matrix2<f64>) -> Vec<(f64, f64)> {
    let L = P.cholesky().expect("a covariance").l();
    (0..=100)
        .map(|i| {
            let t = std::f64::consts::TAU * i as f64 / 100.0;
            let p = x + L * Vector2::new(t.cos(), t.sin()) * 3.0;
            (p.x, p.y)
        })
        .collect()
}

/// The picture of one range–bearing update: the prior's 3σ ellipse, the circle of the measured
/// range, the truth, and each filter's estimate with its 3σ ellipse. The measurement is the
/// truth's, noise-free, so that the circle passes through the truth.
pub fn range_bearing_figure() -> String {
    let (x0, P0) = tracker_prior();
    let R = Matrix2::from_diagonal(&tracker::RangeBearing.default_variance().expect("declared"));
    let truth = picture_truth();
    let z = tracker::RangeBearing.value(&truth, &());
    let (ekf, iekf, _, ukf) = three_updates(x0, P0, &z, &R);
    let circle: Vec<(f64, f64)> = (0..=100)
        .map(|i| {
            let b = -0.25 + 1.0 * i as f64 / 100.0;
            (z[0] * f64::cos(b), z[0] * f64::sin(b))
        })
        .collect();
    let point = |p: &Vector2<f64>| {
        vec![
            (p.x - 1.5, p.y),
            (p.x + 1.5, p.y),
            (f64::NAN, f64::NAN),
            (p.x, p.y - 4.0),
            (p.x, p.y + 4.0),
        ]
    };
    let picture = panel(
        "One update: prior (3σ), measured range, and each filter's estimate with its 3σ ellipse",
        "east (m)",
        "north (m)",
        vec![
            dashed("prior 3σ", ellipse(&x0, &P0)),
            series("measured range", circle),
            series("truth", point(&truth)),
            series("EKF", ellipse(ekf.state(), ekf.covariance())),
            series("iterated EKF", ellipse(iekf.state(), iekf.covariance())),
            series("UKF", ellipse(ukf.state(), ukf.covariance())),
        ],
    );
    // The same without the prior, the arc cut to the posteriors' span: a closer look.
    let arc: Vec<(f64, f64)> = (0..=60)
        .map(|i| {
            let b = 0.6 * i as f64 / 60.0;
            (z[0] * f64::cos(b), z[0] * f64::sin(b))
        })
        .collect();
    let closer = panel(
        "Closer: the measured range, the truth and the three posteriors (3σ)",
        "east (m)",
        "north (m)",
        vec![
            // An empty, unnamed first line keeps each filter's colour that of the panel above.
            dashed("", Vec::new()),
            series("measured range", arc),
            series("truth", point(&truth)),
            series("EKF", ellipse(ekf.state(), ekf.covariance())),
            series("iterated EKF", ellipse(iekf.state(), iekf.covariance())),
            series("UKF", ellipse(ukf.state(), ukf.covariance())),
        ],
    );
    svg(&[picture, closer])
}

// ---------------------------------------------------------------------------------------------
// The car: EKF, iterated EKF and UKF on a mildly nonlinear problem.

/// Which filter runs the car.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CarFilter {
    /// The EKF.
    Ekf,
    /// The EKF with the iterated update.
    Iterated,
    /// The UKF (input noise through f by augmentation).
    Ukf,
}

/// The figure-of-eight drive of `seconds` ([`figure_of_eight`]) simulated with `seed`, and case
/// 3's prior about its truth: the start drawn from σ [`sd0_both`] with `rng`, and P0.
fn car_start(
    seconds: f64,
    seed: u64,
    rng: &mut ChaCha8Rng,
) -> (SimConfig, Vec<Sample>, SVector<f64, 8>, SMatrix<f64, 8, 8>) {
    let cfg = figure_of_eight(seconds);
    let data = simulate(&cfg, seed);
    let sd0 = sd0_both();
    let x0 = truth8(&data[0]) + sd0.map(|s| s * rng.sample::<f64, _>(StandardNormal));
    let P0 = SMatrix::<f64, 8, 8>::from_diagonal(&sd0.component_mul(&sd0));
    (cfg, data, x0, P0)
}

/// Case 3 of the car (gyro and compass) on the figure-of-eight, `seconds` long, by one of the
/// filters; the initial estimate drawn from N(truth, P0) with `rng`. Returns the NEES record at
/// the updates.
///
/// # Errors
///
/// What the filter returns.
pub fn car_run(
    filter: CarFilter,
    seconds: f64,
    seed: u64,
    rng: &mut ChaCha8Rng,
) -> estimator_core::Result<RunRecord<8>> {
    let (cfg, data, x0, P0) = car_start(seconds, seed, rng);
    let step = both::StepParams { dt: cfg.dt };
    let params = both::RangesAndHeadingParams {
        stations: cfg.stations,
    };
    let noise = both::Step.default_noise();
    let R = SMatrix::<f64, 5, 5>::from_diagonal(
        &both::RangesAndHeading.default_variance().expect("declared"),
    );
    let mut record = RunRecord::new();
    let mut ekf = Ekf::new(x0, P0)?;
    let mut ukf = Ukf::new(x0, P0)?;
    for w in data.windows(2) {
        let u = imu(&w[0]);
        let x = if filter == CarFilter::Ukf {
            ukf.predict(&both::Step, &u, &step, &noise)?;
            *ukf.state()
        } else {
            ekf.predict(&both::Step, &u, &step, &noise)?;
            *ekf.state()
        };
        if let Some(z) = ranges_and_compass(&w[1], &x) {
            let truth = truth8(&w[1]);
            match filter {
                CarFilter::Ekf => {
                    ekf.update(&both::RangesAndHeading, &z, &params, &R)?;
                    record.record_filter(&truth, &ekf)?;
                }
                CarFilter::Iterated => {
                    let options = IteratedOptions::default();
                    let update = Update::with_r(&R).method(Method::Iterated(options));
                    ekf.fuse(&both::RangesAndHeading, &z, &params, &update)?;
                    record.record_filter(&truth, &ekf)?;
                }
                CarFilter::Ukf => {
                    ukf.update(&both::RangesAndHeading, &z, &params, &R)?;
                    record.record_filter(&truth, &ukf)?;
                }
            }
        }
    }
    Ok(record)
}

/// The car comparison: for each filter, the ANEES over `runs` seeded runs of `seconds`, and the
/// RMS position error at the updates.
pub fn car_comparison(runs: usize, seconds: f64, seed: u64) -> Vec<(CarFilter, f64, f64)> {
    [CarFilter::Ekf, CarFilter::Iterated, CarFilter::Ukf]
        .into_iter()
        .map(|filter| {
            let mut master = ChaCha8Rng::seed_from_u64(seed);
            let (mut nees, mut sq, mut count) = (0.0, 0.0, 0usize);
            for _ in 0..runs {
                let run_seed: u64 = master.gen();
                let mut rng = ChaCha8Rng::seed_from_u64(run_seed);
                let record = car_run(filter, seconds, run_seed, &mut rng).expect("the car runs");
                nees += record.nees().iter().sum::<f64>();
                sq += record
                    .errors()
                    .iter()
                    .map(|e| e[0] * e[0] + e[1] * e[1])
                    .sum::<f64>();
                count += record.nees().len();
            }
            let n = count as f64;
            (filter, nees / n, (sq / n).sqrt())
        })
        .collect()
}

/// The printed table of the car comparison.
pub fn car_comparison_report(rows: &[(CarFilter, f64, f64)], runs: usize, seconds: f64) -> String {
    let mut s = format!(
        "Case 3 of the car (gyro and compass), {runs} seeded runs of {seconds:.0} s on the figure-of-eight.\n\
         Each run's start drawn from P0; 8 states, so a consistent filter's ANEES is near 8.\n\n"
    );
    let _ = writeln!(
        s,
        "{:<14} {:>8} {:>20}",
        "filter", "ANEES", "RMS position (m)"
    );
    for (filter, anees, rms) in rows {
        let name = match filter {
            CarFilter::Ekf => "EKF",
            CarFilter::Iterated => "iterated EKF",
            CarFilter::Ukf => "UKF",
        };
        let _ = writeln!(s, "{name:<14} {anees:>8.3} {rms:>20.4}");
    }
    s
}

// ---------------------------------------------------------------------------------------------
// Smoothing.

/// The car through an outage, filtered and smoothed.
#[derive(Debug, Clone)]
pub struct Smoothed {
    /// Time of each epoch (s).
    pub t: Vec<f64>,
    /// Forward (filtered) error truth − x̂_{k|k} at each epoch.
    pub forward: Vec<SVector<f64, 8>>,
    /// Forward σ.
    pub forward_sigma: Vec<SVector<f64, 8>>,
    /// Smoothed error truth − x̂_{k|N} at each epoch.
    pub smoothed: Vec<SVector<f64, 8>>,
    /// Smoothed σ.
    pub smoothed_sigma: Vec<SVector<f64, 8>>,
    /// NEES of the smoothed estimates, every 10th epoch.
    pub smoothed_record: RunRecord<8>,
    /// The outage (start, end) (s).
    pub outage: (f64, f64),
}

/// The outage of the smoothing example: no ranges and no compass from 10 s to 20 s.
pub const OUTAGE: (f64, f64) = (10.0, 20.0);

/// Case 3 of the car on the figure-of-eight for `seconds`, with no ranges and no compass during
/// [`OUTAGE`]: the EKF run forward with a [`Recording`] observer, then smoothed.
///
/// # Errors
///
/// What the filter or the smoother returns.
pub fn smoothed_car(
    seconds: f64,
    seed: u64,
    rng: &mut ChaCha8Rng,
) -> estimator_core::Result<Smoothed> {
    let (cfg, data, x0, P0) = car_start(seconds, seed, rng);
    let step = both::StepParams { dt: cfg.dt };
    let params = both::RangesAndHeadingParams {
        stations: cfg.stations,
    };
    let noise = both::Step.default_noise();
    let in_outage = |t: f64| t >= OUTAGE.0 && t < OUTAGE.1;
    // ANCHOR: toolkit_smoother
    // The forward pass: the EKF, every prediction recorded (x⁺, P⁺, F, x⁻, P⁻).
    let mut ekf = Ekf::with_observer(x0, P0, Recording::with_capacity(data.len()))?;
    for w in data.windows(2) {
        ekf.predict(&both::Step, &imu(&w[0]), &step, &noise)?;
        if in_outage(w[1].t) {
            continue; // an outage: predict only
        }
        if let Some(z) = ranges_and_compass(&w[1], ekf.state()) {
            ekf.update_default(&both::RangesAndHeading, &z, &params)?;
        }
    }
    // The backward pass: x̂_{k|N}, P_{k|N} for every epoch k, from all the data.
    let filtered = ekf.observer().filtered(ekf.estimate());
    let smoothed = ekf.observer().smooth(ekf.estimate())?;
    // ANCHOR_END: toolkit_smoother
    let mut out = Smoothed {
        t: Vec::with_capacity(data.len()),
        forward: Vec::with_capacity(data.len()),
        forward_sigma: Vec::with_capacity(data.len()),
        smoothed: Vec::with_capacity(data.len()),
        smoothed_sigma: Vec::with_capacity(data.len()),
        smoothed_record: RunRecord::new(),
        outage: OUTAGE,
    };
    for (k, (s, (f, sm))) in data.iter().zip(filtered.iter().zip(&smoothed)).enumerate() {
        let truth = truth8(s);
        out.t.push(s.t);
        out.forward.push(truth - f.x);
        out.forward_sigma.push(f.P.diagonal().map(f64::sqrt));
        out.smoothed.push(truth - sm.x);
        out.smoothed_sigma.push(sm.P.diagonal().map(f64::sqrt));
        if k % 10 == 5 {
            out.smoothed_record.record_state(&truth, &sm.x, &sm.P)?;
        }
    }
    Ok(out)
}

/// RMS of the position error (both axes) over the epochs whose time satisfies `when`.
pub fn position_rms(t: &[f64], errors: &[SVector<f64, 8>], when: impl Fn(f64) -> bool) -> f64 {
    let (mut sq, mut n) = (0.0, 0usize);
    for (t, e) in t.iter().zip(errors) {
        if when(*t) {
            sq += e[0] * e[0] + e[1] * e[1];
            n += 1;
        }
    }
    (sq / n as f64).sqrt()
}

/// The share of (epoch, state) pairs whose error is inside ±3σ.
pub fn share_inside(errors: &[SVector<f64, 8>], sigma: &[SVector<f64, 8>]) -> f64 {
    let inside: usize = errors
        .iter()
        .zip(sigma)
        .map(|(e, s)| (0..8).filter(|&i| e[i].abs() <= 3.0 * s[i]).count())
        .sum();
    inside as f64 / (8 * errors.len()) as f64
}

/// The seed and length of the chapter's smoothing example.
pub const SMOOTHING: (u64, f64) = (7, 30.0);

/// The printed summary of the smoothing example.
pub fn smoother_report(s: &Smoothed) -> String {
    let (a, b) = s.outage;
    let all = |_: f64| true;
    let inside = |t: f64| t >= a && t < b;
    let first = |t: f64| t < 5.0;
    let mut out = format!(
        "Case 3 of the car, {:.0} s on the figure-of-eight (seed {}),\nno ranges and no compass from {a:.0} s to {b:.0} s.\n\n",
        SMOOTHING.1, SMOOTHING.0
    );
    let _ = writeln!(
        out,
        "{:<28} {:>12} {:>12}",
        "RMS position error (m)", "forward", "smoothed"
    );
    for (name, when) in [
        ("whole run", &all as &dyn Fn(f64) -> bool),
        ("inside the outage", &inside),
        ("first 5 s", &first),
    ] {
        let _ = writeln!(
            out,
            "{name:<28} {:>12.4} {:>12.4}",
            position_rms(&s.t, &s.forward, when),
            position_rms(&s.t, &s.smoothed, when)
        );
    }
    let worst = |e: &[SVector<f64, 8>]| {
        s.t.iter()
            .zip(e)
            .filter(|(t, _)| inside(**t))
            .map(|(_, e)| e[0].hypot(e[1]))
            .fold(0.0_f64, f64::max)
    };
    let _ = writeln!(
        out,
        "{:<28} {:>12.4} {:>12.4}",
        "largest in the outage (m)",
        worst(&s.forward),
        worst(&s.smoothed)
    );
    let mid = s.t.iter().position(|t| *t >= 0.5 * (a + b)).unwrap_or(0);
    let _ = writeln!(
        out,
        "{:<28} {:>12.4} {:>12.4}",
        format!("σ_x at {:.1} s (m)", s.t[mid]),
        s.forward_sigma[mid][0],
        s.smoothed_sigma[mid][0]
    );
    let end = s.t.iter().rposition(|t| inside(*t)).unwrap_or(0);
    let _ = writeln!(
        out,
        "{:<28} {:>12.4} {:>12.4}",
        format!("σ_x at {:.2} s (m)", s.t[end]),
        s.forward_sigma[end][0],
        s.smoothed_sigma[end][0]
    );
    let _ = writeln!(
        out,
        "{:<28} {:>12.5} {:>12.5}",
        "gyro bias error at 0 s", s.forward[0][7], s.smoothed[0][7]
    );
    let _ = writeln!(
        out,
        "{:<28} {:>11.1}% {:>11.1}%",
        "errors inside 3σ",
        100.0 * share_inside(&s.forward, &s.forward_sigma),
        100.0 * share_inside(&s.smoothed, &s.smoothed_sigma)
    );
    out
}

/// The figure of the smoothing example: the east position error, forward and smoothed, with
/// their ±3σ, through the outage.
pub fn smoother_figure(s: &Smoothed) -> String {
    let thin = |v: &dyn Fn(usize) -> f64| -> Vec<(f64, f64)> {
        (0..s.t.len()).step_by(10).map(|i| (s.t[i], v(i))).collect()
    };
    let pm = |name: &str, sd: &dyn Fn(usize) -> f64| plus_minus(name, thin(&|i| 3.0 * sd(i)));
    let outage = vec![s.outage];
    let east = panel(
        &format!(
            "East position error through an outage ({:.0}–{:.0} s): forward filter and RTS smoother",
            s.outage.0, s.outage.1
        ),
        "t (s)",
        "error (m)",
        vec![
            series("forward e_x", thin(&|i| s.forward[i][0])),
            pm("forward ±3σ", &|i| s.forward_sigma[i][0]),
            series("smoothed e_x", thin(&|i| s.smoothed[i][0])),
            pm("smoothed ±3σ", &|i| s.smoothed_sigma[i][0]),
        ],
    )
    .with_shading("outage (no ranges, no compass)", outage.clone());
    let heading = panel(
        "Heading error: forward filter and RTS smoother",
        "t (s)",
        "error (rad)",
        vec![
            series("forward e_θ", thin(&|i| s.forward[i][2])),
            pm("forward ±3σ", &|i| s.forward_sigma[i][2]),
            series("smoothed e_θ", thin(&|i| s.smoothed[i][2])),
            pm("smoothed ±3σ", &|i| s.smoothed_sigma[i][2]),
        ],
    )
    .with_shading("outage (no ranges, no compass)", outage);
    svg(&[east, heading])
}
