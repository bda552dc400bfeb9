//! Listings of the chapter "Checking a filter; sensors at different rates"
//! (`book/src/kalman-checking.md`).
//!
//! The accelerating crane ([`estimator_models::crane`], case 3) with a slow laser: the filter
//! predicts at the accelerometer's rate and corrects when a laser reading comes. It runs in four
//! tunings ([`Tuning`]) — well tuned, Q too small, R too large, and the accelerometer bias left
//! out of the state — and each is checked three ways: the NEES against its χ² bounds over Monte
//! Carlo runs, the NIS against its χ² bounds, and the whiteness of the innovations.
//! `book/listings/tests/kalman_checking.rs` asserts the verdicts and renders the tables and the
//! figures into `book/src/generated/kalman-checking-*`.
#![allow(non_snake_case)]

use std::fmt::Write;

use estimator_core::consistency::{nees, whiteness_scalar, ChiSquareSeries, Whiteness};
use estimator_core::monte_carlo::{ChaCha8Rng, MonteCarlo};
use estimator_core::nalgebra::{
    Matrix1, Matrix2, Matrix3, Matrix4, SMatrix, SVector, Vector1, Vector2, Vector3, Vector4,
};
use estimator_core::smoother::Recording;
use estimator_core::{chi2, Ekf, Error, Innovation, Kf, Process, ProcessNoise, Result};
use estimator_models::crane::{crane, four_state, simulate, Sample, SimConfig};
use rand::Rng;
use rand_distr::StandardNormal;
use statrs::distribution::{ContinuousCDF, StudentsT};

use crate::figure::{band, dashed, panel, plus_minus, series, svg, with_headroom};

/// The crane of this chapter: 60 s, the accelerometer at 100 Hz with σ 0.1 m/s² (a cheaper one
/// than the crane chapter's 0.02), the laser at 2 Hz (a reading every 50 accelerometer
/// samples); otherwise the crane chapter's [`SimConfig::default`].
// ANCHOR: kalman_checking_config
pub fn config() -> SimConfig {
    SimConfig {
        steps: 6000,
        range_every: 50,
        accel_std: 0.1,
        ..SimConfig::default()
    }
}
// ANCHOR_END: kalman_checking_config

/// The standard deviations of the initial estimate's error: distance (m), speed (m/s),
/// bias (m/s²). Each Monte Carlo run draws its initial error from N(0, P0).
pub const INITIAL_STD: [f64; 3] = [1.0, 0.2, 0.1];

/// The intensity of the accelerometer bias's random walk (m²/s⁵): the truth's bias drifts by
/// this much variance per second, and the filter's Q says so.
pub const BIAS_WALK: f64 = 1e-8;

/// The crane's data for one run: [`simulate`]'s samples (seed `seed`), with the accelerometer
/// bias made a random walk of intensity [`BIAS_WALK`] from `cfg.accel_bias` (drawn with `rng`),
/// so that the truth is what the filter's model says; and the true bias at every sample.
pub fn crane_data(cfg: &SimConfig, seed: u64, rng: &mut ChaCha8Rng) -> (Vec<Sample>, Vec<f64>) {
    let mut data = simulate(cfg, seed);
    let mut walk = 0.0;
    let mut bias = Vec::with_capacity(data.len());
    for sample in &mut data {
        sample.accel += walk;
        bias.push(cfg.accel_bias + walk);
        walk += (BIAS_WALK * cfg.dt).sqrt() * rng.sample::<f64, _>(StandardNormal);
    }
    (data, bias)
}

/// How the filter is tuned.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Tuning {
    /// Q from the accelerometer's true noise, R from the laser's, the bias in the state.
    Tuned,
    /// The accelerometer noise in Q taken 100 times too small (its σ ten times too small).
    QTooSmall,
    /// The laser's R taken 25 times too large (σ 0.25 m for 0.05).
    RTooLarge,
    /// A two-state filter (d, v): the accelerometer bias is not modelled.
    BiasNotModelled,
    /// The accelerometer noise in Q taken 100 times too large (Exercise 4).
    QTooLarge,
    /// The laser's R taken 25 times too small (Exercise 4).
    RTooSmall,
}

impl Tuning {
    /// The four tunings, in the order of the chapter's table.
    pub const ALL: [Tuning; 4] = [
        Tuning::Tuned,
        Tuning::QTooSmall,
        Tuning::RTooLarge,
        Tuning::BiasNotModelled,
    ];

    /// A short name for tables and legends.
    pub fn name(self) -> &'static str {
        match self {
            Tuning::Tuned => "well tuned",
            Tuning::QTooSmall => "Q 100× too small",
            Tuning::RTooLarge => "R 25× too large",
            Tuning::BiasNotModelled => "bias not modelled",
            Tuning::QTooLarge => "Q 100× too large",
            Tuning::RTooSmall => "R 25× too small",
        }
    }

    // ANCHOR: kalman_checking_tunings
    /// The accelerometer variance the filter assumes (m²/s⁴).
    fn accel_var(self, cfg: &SimConfig) -> f64 {
        match self {
            Tuning::QTooSmall => (cfg.accel_std / 10.0).powi(2),
            Tuning::QTooLarge => (cfg.accel_std * 10.0).powi(2),
            _ => cfg.accel_std.powi(2),
        }
    }

    /// The laser variance the filter assumes (m²).
    fn range_var(self, cfg: &SimConfig) -> f64 {
        match self {
            Tuning::RTooLarge => 25.0 * cfg.range_std.powi(2),
            Tuning::RTooSmall => cfg.range_std.powi(2) / 25.0,
            _ => cfg.range_std.powi(2),
        }
    }
    // ANCHOR_END: kalman_checking_tunings
}

/// What one run records for the checks.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Record {
    /// The degrees of freedom of the NEES: the state dimension (3, or 2 without the bias).
    pub dof: usize,
    /// The NEES at every accelerometer step.
    pub nees: Vec<f64>,
    /// The NIS of every laser reading.
    pub nis: Vec<f64>,
    /// The normalised innovations ν/√S of the laser readings.
    pub nu: Vec<f64>,
    /// The time of every laser reading (s).
    pub t: Vec<f64>,
    /// The distance error d − d̂ and its σ just before each laser reading (the prediction).
    pub d_prior: Vec<(f64, f64)>,
    /// The distance error and its σ just after each laser reading (the filtered estimate).
    pub d_post: Vec<(f64, f64)>,
    /// The bias estimate b̂ and its σ just after each laser reading (empty without a bias state).
    pub b_post: Vec<(f64, f64)>,
    /// The true bias at each laser reading.
    pub b_true: Vec<f64>,
}

impl Record {
    /// Records the estimate against the truth at one step: its NEES.
    ///
    /// # Errors
    ///
    /// If P is not positive definite (see [`nees`]).
    pub fn state<const N: usize>(
        &mut self,
        truth: &SVector<f64, N>,
        x: &SVector<f64, N>,
        P: &SMatrix<f64, N, N>,
    ) -> Result<()> {
        self.dof = N;
        self.nees.push(nees(truth, x, P)?);
        Ok(())
    }

    /// Records a laser reading's innovation: its NIS and its normalised value ν/√S.
    pub fn innovation(&mut self, t: f64, innovation: &Innovation<1>) {
        self.t.push(t);
        self.nis.push(innovation.nis);
        self.nu.push(innovation.nu[0] / innovation.S[(0, 0)].sqrt());
    }

    /// The distance error and its σ of an estimate (x, P), truth d.
    fn distance<const N: usize>(d: f64, x: &SVector<f64, N>, P: &SMatrix<f64, N, N>) -> (f64, f64) {
        (d - x[0], P[(0, 0)].sqrt())
    }
}

/// The initial estimate of a run: the truth plus an error drawn from N(0, P0).
fn initial<const N: usize>(
    truth: &[f64; 3],
    rng: &mut ChaCha8Rng,
) -> (SVector<f64, N>, SMatrix<f64, N, N>) {
    let x = SVector::<f64, N>::from_fn(|i, _| {
        truth[i] + INITIAL_STD[i] * rng.sample::<f64, _>(StandardNormal)
    });
    let P = SMatrix::<f64, N, N>::from_diagonal(&SVector::from_fn(|i, _| INITIAL_STD[i].powi(2)));
    (x, P)
}

/// One run of the accelerating crane's filter with the given tuning on [`simulate`]'s data
/// (seed `seed`), the initial error drawn with `rng`.
///
/// # Errors
///
/// A filter error (none for these data).
pub fn run(tuning: Tuning, cfg: &SimConfig, seed: u64, rng: &mut ChaCha8Rng) -> Result<Record> {
    let (data, bias) = crane_data(cfg, seed, rng);
    let truth0 = [data[0].d, data[0].v, bias[0]];
    if tuning == Tuning::BiasNotModelled {
        return run_without_bias(cfg, &data, initial::<2>(&truth0, rng));
    }
    // ANCHOR: kalman_checking_setup
    // x̂0 and P0: the truth plus an error drawn from N(0, P0).
    let (x0, P0) = initial::<3>(&truth0, rng);
    let mut ekf = Ekf::new(x0, P0)?;
    // Q: the accelerometer's white noise through G, and the bias's random walk.
    let noise = ProcessNoise {
        input_variance: Vector1::new(tuning.accel_var(cfg)),
        random_walk: Vector3::new(0.0, 0.0, BIAS_WALK),
    };
    // R: the laser's variance.
    let R = Matrix1::new(tuning.range_var(cfg));
    let params = crane::StepParams { dt: cfg.dt };
    // ANCHOR_END: kalman_checking_setup
    let mut record = Record::default();
    // ANCHOR: kalman_checking_loop
    for (k, w) in data.windows(2).enumerate() {
        // Predict at the accelerometer's rate (100 Hz), its reading the input …
        let u = crane::Input { f: w[0].accel }.to_vector();
        ekf.predict(&crane::Step, &u, &params, &noise)?;
        // … and correct only when the slow laser (2 Hz) has a reading.
        if let Some(z) = w[1].range {
            let prior = Record::distance(w[1].d, ekf.state(), ekf.covariance());
            let innovation = ekf.update(&crane::Range, &Vector1::new(z), &(), &R)?;
            record.innovation(w[1].t, &innovation);
            // ANCHOR_END: kalman_checking_loop
            record.d_prior.push(prior);
            record
                .d_post
                .push(Record::distance(w[1].d, ekf.state(), ekf.covariance()));
            record
                .b_post
                .push((ekf.state()[2], ekf.covariance()[(2, 2)].sqrt()));
            record.b_true.push(bias[k + 1]);
        }
        // ANCHOR: kalman_checking_nees
        // … and the NEES of every step:
        let truth = Vector3::new(w[1].d, w[1].v, bias[k + 1]);
        record.state(&truth, ekf.state(), ekf.covariance())?;
    }
    // ANCHOR_END: kalman_checking_nees
    Ok(record)
}

/// The same crane with a two-state linear Kalman filter (d, v) that has no bias state: the
/// accelerometer reading drives the speed as it is, bias and all.
fn run_without_bias(
    cfg: &SimConfig,
    data: &[Sample],
    (x0, P0): (Vector2<f64>, Matrix2<f64>),
) -> Result<Record> {
    let dt = cfg.dt;
    // ANCHOR: kalman_checking_no_bias
    let F = Matrix2::new(1.0, dt, 0.0, 1.0);
    let G = Vector2::new(0.0, dt);
    let Q = G * cfg.accel_std.powi(2) * G.transpose();
    let H = SMatrix::<f64, 1, 2>::new(1.0, 0.0);
    // ANCHOR_END: kalman_checking_no_bias
    let R = Matrix1::new(cfg.range_std.powi(2));
    let mut kf = Kf::new(x0, P0)?;
    let mut record = Record::default();
    for w in data.windows(2) {
        kf.predict_with_input(&F, &G, &Vector1::new(w[0].accel), &Q)?;
        if let Some(z) = w[1].range {
            let prior = Record::distance(w[1].d, kf.state(), kf.covariance());
            let innovation = kf.update(&H, &Vector1::new(z), &R)?;
            record.innovation(w[1].t, &innovation);
            record.d_prior.push(prior);
            record
                .d_post
                .push(Record::distance(w[1].d, kf.state(), kf.covariance()));
        }
        record.state(&Vector2::new(w[1].d, w[1].v), kf.state(), kf.covariance())?;
    }
    Ok(record)
}

/// `runs` Monte Carlo runs of one tuning: run i simulates the crane with seed `seed + i` and
/// draws its initial error from its own generator.
///
/// # Errors
///
/// The first failing run's filter error (none for these data).
pub fn monte_carlo(tuning: Tuning, cfg: &SimConfig, runs: usize, seed: u64) -> Result<Vec<Record>> {
    MonteCarlo::new(runs, seed)?
        .run(|i, rng| run(tuning, cfg, seed + i as u64, rng))
        .map_err(|failures| {
            failures
                .failures
                .into_iter()
                .next()
                .map(|f| f.error)
                .unwrap_or(Error::NumericalFailure {
                    what: "Monte Carlo run",
                })
        })
}

/// The largest lag of the whiteness test.
pub const MAX_LAG: usize = 20;

/// The probability of every check's bounds.
pub const PROBABILITY: f64 = 0.95;

/// The three checks of one tuning over its Monte Carlo runs.
#[derive(Debug, Clone, PartialEq)]
pub struct Verdict {
    /// The tuning.
    pub tuning: Tuning,
    /// Number of runs.
    pub runs: usize,
    /// NEES degrees of freedom (the state dimension).
    pub dof: usize,
    /// The NEES averaged over the runs, its time average (ANEES).
    pub anees: f64,
    /// The per-step 95 % bounds of the run-averaged NEES.
    pub nees_bounds: (f64, f64),
    /// The fraction of steps whose run-averaged NEES is inside its bounds.
    pub nees_inside: f64,
    /// The NIS averaged over every run and every reading.
    pub nis_mean: f64,
    /// The 95 % bounds of that average: χ²(N K)/(N K).
    pub nis_bounds: (f64, f64),
    /// The fraction of (run, lag) autocorrelations outside the ±z/√(K − l) band.
    pub lags_outside: f64,
    /// The most that fraction may be for a white sequence: the 99.9 % point of the binomial
    /// number of lags outside, by its normal approximation.
    pub lags_limit: f64,
}

impl Verdict {
    /// The NEES check passes: at least 90 % of the steps inside the 95 % bounds.
    pub fn nees_passes(&self) -> bool {
        self.nees_inside >= 0.9
    }

    /// The NIS check passes: the average NIS inside its bounds.
    pub fn nis_passes(&self) -> bool {
        (self.nis_bounds.0..=self.nis_bounds.1).contains(&self.nis_mean)
    }

    /// The whiteness check passes: no more lags outside the band than white noise gives.
    pub fn whiteness_passes(&self) -> bool {
        self.lags_outside <= self.lags_limit
    }
}

/// The whiteness test of a run's normalised innovations, lags 1 … [`MAX_LAG`].
///
/// # Errors
///
/// Too few innovations for the lags (see [`whiteness_scalar`]).
pub fn whiteness_of(record: &Record) -> Result<Whiteness> {
    whiteness_scalar(&record.nu, MAX_LAG, PROBABILITY)
}

/// The three checks of one tuning over its Monte Carlo records.
///
/// # Errors
///
/// If the records are empty or differ in length.
pub fn verdict(tuning: Tuning, records: &[Record]) -> Result<Verdict> {
    let runs = records.len();
    let dof = records.first().map_or(0, |r| r.dof);
    // ANCHOR: kalman_checking_checks
    // NEES: averaged over the runs at every step, against χ²(N n)/N.
    let nees_runs: Vec<&[f64]> = records.iter().map(|r| r.nees.as_slice()).collect();
    let nees = ChiSquareSeries::monte_carlo(&nees_runs, dof)?.summary(PROBABILITY)?;
    // NIS: averaged over the runs and the readings, against χ²(N K)/(N K).
    let nis_runs: Vec<&[f64]> = records.iter().map(|r| r.nis.as_slice()).collect();
    let nis = ChiSquareSeries::monte_carlo(&nis_runs, 1)?.summary(PROBABILITY)?;
    // Whiteness: the autocorrelation of each run's ν/√S at lags 1 … 20, against ±1.96/√(K − l).
    let mut outside = 0;
    for record in records {
        outside += whiteness_of(record)?.outside().len();
    }
    // ANCHOR_END: kalman_checking_checks
    let trials = (runs * MAX_LAG) as f64;
    let p = 1.0 - PROBABILITY;
    Ok(Verdict {
        tuning,
        runs,
        dof,
        anees: nees.time_average,
        nees_bounds: (nees.bounds.lower, nees.bounds.upper),
        nees_inside: nees.fraction_inside,
        nis_mean: nis.time_average,
        nis_bounds: (nis.time_average_bounds.lower, nis.time_average_bounds.upper),
        lags_outside: outside as f64 / trials,
        lags_limit: p + 3.09 * (p * (1.0 - p) / trials).sqrt(),
    })
}

/// The table of verdicts.
pub fn verdict_table(verdicts: &[Verdict], cfg: &SimConfig) -> String {
    let pass = |ok: bool| if ok { "pass" } else { "FAIL" };
    let mut s = String::new();
    let first = &verdicts[0];
    let _ = writeln!(
        s,
        "The accelerating crane, {:.0} s: accelerometer at {:.0} Hz (σ {} m/s²),\n\
         laser at {:.0} Hz (σ {} m); {} Monte Carlo runs per filter, each with its\n\
         initial error drawn from N(0, P0).\n",
        cfg.steps as f64 * cfg.dt,
        1.0 / cfg.dt,
        cfg.accel_std,
        1.0 / (cfg.dt * cfg.range_every as f64),
        cfg.range_std,
        first.runs
    );
    let _ = writeln!(
        s,
        "{:<21} {:-^21} {:-^14} {:-^15}",
        "", " NEES ", " NIS ", " whiteness "
    );
    let _ = writeln!(
        s,
        "{:<18} {:>2} {:>7} {:>7} {:>5} {:>8} {:>5} {:>9} {:>5}",
        "filter", "n", "ANEES", "inside", "", "mean", "", "outside", ""
    );
    for v in verdicts {
        let _ = writeln!(
            s,
            "{:<18} {:>2} {:>7.2} {:>6.1}% {:>5} {:>8.3} {:>5} {:>8.1}% {:>5}",
            v.tuning.name(),
            v.dof,
            v.anees,
            100.0 * v.nees_inside,
            pass(v.nees_passes()),
            v.nis_mean,
            pass(v.nis_passes()),
            100.0 * v.lags_outside,
            pass(v.whiteness_passes())
        );
    }
    let mut nees_bounds: Vec<(usize, (f64, f64))> =
        verdicts.iter().map(|v| (v.dof, v.nees_bounds)).collect();
    nees_bounds.sort_by_key(|b| std::cmp::Reverse(b.0));
    nees_bounds.dedup_by_key(|b| b.0);
    let nees: Vec<String> = nees_bounds
        .iter()
        .map(|(n, (lo, hi))| format!("[{lo:.2}, {hi:.2}] for n = {n}"))
        .collect();
    let _ = writeln!(
        s,
        "\nNEES: the run-averaged NEES at each step against its 95 % bounds χ²(N n)/N,\n\
         {};\n\
         passes with at least 90 % of the steps inside.",
        nees.join(", ")
    );
    let _ = writeln!(
        s,
        "NIS: the NIS averaged over all runs and readings against χ²(N K)/(N K) at 95 %,\n\
         [{:.3}, {:.3}].",
        first.nis_bounds.0, first.nis_bounds.1
    );
    let _ = writeln!(
        s,
        "Whiteness: the share of the autocorrelations ρ(l), l = 1 … {MAX_LAG}, outside\n\
         ±1.96/√(K − l); white noise puts 5 % there, and passes up to {:.1} %\n\
         (the binomial 99.9 % point).",
        100.0 * first.lags_limit
    );
    let lines: Vec<&str> = s.lines().map(str::trim_end).collect();
    lines.join("\n") + "\n"
}

/// The time-averaged NEES of one filter over its Monte Carlo runs, and the two bounds it can be
/// judged by.
#[derive(Debug, Clone, PartialEq)]
pub struct TimeAverage {
    /// Number of runs N.
    pub runs: usize,
    /// Steps K of each run.
    pub steps: usize,
    /// NEES degrees of freedom n (the state dimension).
    pub dof: usize,
    /// Each run's own time-averaged NEES, ε̄⁽ʳ⁾ = (1/K) Σₖ εₖ⁽ʳ⁾.
    pub run_averages: Vec<f64>,
    /// Their mean, the ANEES.
    pub anees: f64,
    /// Their sample standard deviation s.
    pub spread: f64,
    /// The Student-t quantile with N − 1 degrees of freedom at (1 + p)/2.
    pub t: f64,
    /// The run-to-run bound n ± t·s/√N at probability p.
    pub run_to_run: (f64, f64),
    /// The χ² bound χ²(N K n)/(N K), which treats all N·K values as independent.
    pub chi2: (f64, f64),
    /// What the spread would be if the K steps of a run were independent: √(2n/K).
    pub independent_spread: f64,
}

/// The time-averaged NEES of `records` with its run-to-run bound and, for comparison, the χ²
/// bound of independent steps, both at `probability`.
///
/// # Errors
///
/// Fewer than two runs, runs of different lengths, runs whose averages are all equal, or a
/// probability outside (0, 1).
pub fn time_average(records: &[Record], probability: f64) -> Result<TimeAverage> {
    let bad = |reason| Error::InvalidArgument {
        what: "time-averaged NEES",
        reason,
    };
    let steps = records.first().map_or(0, |r| r.nees.len());
    if records.len() < 2 || steps == 0 || records.iter().any(|r| r.nees.len() != steps) {
        return Err(bad("needs two or more runs of the same, nonzero length"));
    }
    let dof = records[0].dof;
    // ANCHOR: kalman_checking_run_to_run
    // One number per run: its own time average. The K steps of a run are correlated (an error
    // persists from one step to the next), but the N runs are independent of one another.
    let run_averages: Vec<f64> = records
        .iter()
        .map(|r| r.nees.iter().sum::<f64>() / steps as f64)
        .collect();
    let N = run_averages.len() as f64;
    let anees = run_averages.iter().sum::<f64>() / N;
    // Their spread, measured rather than assumed.
    let s = (run_averages
        .iter()
        .map(|a| (a - anees).powi(2))
        .sum::<f64>()
        / (N - 1.0))
        .sqrt();
    // The mean of N independent values with sample spread s lies within t·s/√N of the true
    // mean (n, for a consistent filter) with the given probability.
    let t = StudentsT::new(0.0, 1.0, N - 1.0)
        .map_err(|_| bad("no Student-t distribution for that many runs"))?
        .inverse_cdf(0.5 * (1.0 + probability));
    let half = t * s / N.sqrt();
    let run_to_run = (dof as f64 - half, dof as f64 + half);
    // ANCHOR_END: kalman_checking_run_to_run
    if !(half.is_finite() && half > 0.0) {
        return Err(bad("the runs' averages have no spread"));
    }
    let values = records.len() * steps;
    let (lo, hi) = chi2::interval(values * dof, probability)?;
    Ok(TimeAverage {
        runs: records.len(),
        steps,
        dof,
        run_averages,
        anees,
        spread: s,
        t,
        run_to_run,
        chi2: (lo / values as f64, hi / values as f64),
        independent_spread: (2.0 * dof as f64 / steps as f64).sqrt(),
    })
}

/// The text of [`time_average`]: the two bounds side by side.
pub fn time_average_text(a: &TimeAverage, probability: f64) -> String {
    let inside = |b: (f64, f64)| {
        if (b.0..=b.1).contains(&a.anees) {
            "inside"
        } else {
            "OUTSIDE"
        }
    };
    let (lo, hi) = a
        .run_averages
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &v| {
            (lo.min(v), hi.max(v))
        });
    let pct = 100.0 * probability;
    let mut s = String::new();
    let _ = writeln!(
        s,
        "The well-tuned filter: N = {} runs of K = {} steps, n = {} states.\n\
         Each run's time-averaged NEES: from {lo:.2} to {hi:.2}, sample spread s = {:.3}\n\
         (were the steps of a run independent, it would be √(2n/K) = {:.3}).\n\
         ANEES, their mean: {:.3}\n",
        a.runs, a.steps, a.dof, a.spread, a.independent_spread, a.anees
    );
    let _ = writeln!(
        s,
        "{pct:.0} % run-to-run bound, n ± t·s/√N with t = {:.3} (N − 1 = {} dof):
    [{:.3}, {:.3}]  {}",
        a.t,
        a.runs - 1,
        a.run_to_run.0,
        a.run_to_run.1,
        inside(a.run_to_run)
    );
    let _ = writeln!(
        s,
        "{pct:.0} % χ² bound of N·K independent values, χ²(N K n)/(N K):
    [{:.3}, {:.3}]  {}",
        a.chi2.0,
        a.chi2.1,
        inside(a.chi2)
    );
    s
}

/// The points of a sawtooth: for each reading the value just before it and just after it, at
/// the same time.
fn sawtooth(t: &[f64], prior: &[f64], post: &[f64]) -> Vec<(f64, f64)> {
    t.iter()
        .zip(prior.iter().zip(post))
        .flat_map(|(&t, (&a, &b))| [(t, a), (t, b)])
        .collect()
}

/// The figure of the distance error with its ±3σ bounds, one panel per record, from `from`
/// seconds on: the error and the bound just before and just after each laser reading.
pub fn position_figure(records: &[(Tuning, &Record)], from: f64) -> String {
    let panels: Vec<_> = records
        .iter()
        .map(|(tuning, r)| {
            let i0 = r.t.iter().position(|&t| t >= from).unwrap_or(0);
            let pick = |v: &[(f64, f64)], f: &dyn Fn(&(f64, f64)) -> f64| -> Vec<f64> {
                v[i0..].iter().map(f).collect()
            };
            let t = &r.t[i0..];
            let e_prior = pick(&r.d_prior, &|p| p.0);
            let e_post = pick(&r.d_post, &|p| p.0);
            let s_prior = pick(&r.d_prior, &|p| 3.0 * p.1);
            let s_post = pick(&r.d_post, &|p| 3.0 * p.1);
            let p = panel(
                &format!("Distance error, {}", tuning.name()),
                "t (s)",
                "d − d̂ (m)",
                vec![
                    series("error", sawtooth(t, &e_prior, &e_post)),
                    plus_minus("±3σ", sawtooth(t, &s_prior, &s_post)),
                ],
            );
            with_headroom(p, 0.2)
        })
        .collect();
    svg(&panels)
}

/// The figure of the bias estimate with ±3σ about it and the true bias, one panel per
/// (tuning, record, start time in s); records without a bias state are skipped.
pub fn bias_figure(records: &[(Tuning, &Record, f64)]) -> String {
    let panels: Vec<_> = records
        .iter()
        .filter(|(_, r, _)| !r.b_post.is_empty())
        .map(|(tuning, r, from)| {
            let i0 = r.t.iter().position(|t| t >= from).unwrap_or(0);
            let pts = |f: &dyn Fn(&(f64, f64)) -> f64| -> Vec<(f64, f64)> {
                r.t[i0..]
                    .iter()
                    .zip(&r.b_post[i0..])
                    .map(|(&t, b)| (t, f(b)))
                    .collect()
            };
            let title = if *from > 0.0 {
                format!("Accelerometer bias, {}, from {from:.0} s", tuning.name())
            } else {
                format!("Accelerometer bias, {}", tuning.name())
            };
            panel(
                &title,
                "t (s)",
                "b (m/s²)",
                vec![
                    series("estimate b̂", pts(&|b| b.0)),
                    band(
                        "b̂ ± 3σ",
                        pts(&|b| b.0 + 3.0 * b.1),
                        pts(&|b| b.0 - 3.0 * b.1),
                    ),
                    series(
                        "true bias",
                        r.t[i0..]
                            .iter()
                            .zip(&r.b_true[i0..])
                            .map(|(&t, &b)| (t, b))
                            .collect(),
                    ),
                ],
            )
        })
        .collect();
    svg(&panels)
}

/// The figure of the innovations' autocorrelation ρ(l) with its ±1.96/√(K − l) band, one panel
/// per record.
///
/// # Errors
///
/// Too few innovations for the lags.
pub fn whiteness_figure(records: &[(Tuning, &Record)]) -> Result<String> {
    let mut panels = Vec::new();
    for (tuning, r) in records {
        let w = whiteness_of(r)?;
        let rho: Vec<(f64, f64)> = w.lags.iter().map(|l| (l.lag as f64, l.rho)).collect();
        let up: Vec<(f64, f64)> = w.lags.iter().map(|l| (l.lag as f64, l.bound)).collect();
        let down: Vec<(f64, f64)> = w.lags.iter().map(|l| (l.lag as f64, -l.bound)).collect();
        let p = panel(
            &format!("Innovation autocorrelation, {}", tuning.name()),
            "lag l (laser readings)",
            "ρ(l)",
            vec![
                series("ρ(l)", rho),
                dashed("+1.96/√(K−l)", up),
                dashed("−1.96/√(K−l)", down),
            ],
        );
        panels.push(with_headroom(p, 0.2));
    }
    Ok(svg(&panels))
}

/// The whiteness test of one record, as text: each lag's ρ and bound, and the portmanteau
/// statistic Σ (K − l) ρ(l)² against its χ²(L) 95 % point.
///
/// # Errors
///
/// Too few innovations for the lags.
pub fn whiteness_text(records: &[(Tuning, &Record)]) -> Result<String> {
    let mut s = String::new();
    let q95 = chi2::quantile(MAX_LAG, PROBABILITY)?;
    let _ = writeln!(
        s,
        "One run's {} laser innovations, normalised by √S: ρ(l) at l = 1 … {MAX_LAG}\n\
         against ±1.96/√(K − l).\n",
        records[0].1.nu.len()
    );
    let _ = writeln!(
        s,
        "{:<18} {:>7} {:>6} {:>20} {:>10}",
        "filter", "ρ(1)", "bound", "lags outside", "Σ(K−l)ρ²"
    );
    for (tuning, r) in records {
        let w = whiteness_of(r)?;
        let portmanteau: f64 = w.lags.iter().map(|l| l.terms as f64 * l.rho * l.rho).sum();
        let outside = w.outside();
        let which = match outside.len() {
            0 => String::new(),
            n if n == MAX_LAG => " (all)".to_string(),
            1..=3 => {
                let lags: Vec<String> = outside.iter().map(usize::to_string).collect();
                format!(" (lag {})", lags.join(", "))
            }
            _ => String::new(),
        };
        let _ = writeln!(
            s,
            "{:<18} {:>7.3} {:>6.3} {:>20} {:>10.2}",
            tuning.name(),
            w.lags[0].rho,
            w.lags[0].bound,
            format!("{} of {MAX_LAG}{which}", outside.len()),
            portmanteau,
        );
    }
    let _ = writeln!(
        s,
        "\nΣ(K−l)ρ² is the Box–Pierce statistic, χ²({MAX_LAG}) for a white sequence;\n\
         its 95 % point is {q95:.2}."
    );
    Ok(s)
}

/// A predicted estimate at a laser reading: the epoch, x̂⁻ and P⁻.
type Predicted = (usize, Vector3<f64>, Matrix3<f64>);

/// Prediction, filtering and smoothing on one well-tuned run: the RMS distance error and the
/// mean σ of the predicted estimate just before each laser reading, of the filtered estimate
/// just after it, and of the smoothed estimate at the same instants; and the figure of the three
/// σ's over the first `window` seconds.
///
/// # Errors
///
/// A filter or smoother error (none for these data).
pub fn prediction_filtering_smoothing(
    cfg: &SimConfig,
    seed: u64,
    rng: &mut ChaCha8Rng,
    window: f64,
) -> Result<(String, String)> {
    let (data, bias) = crane_data(cfg, seed, rng);
    let (x0, P0) = initial::<3>(&[data[0].d, data[0].v, bias[0]], rng);
    let noise = ProcessNoise {
        input_variance: Vector1::new(cfg.accel_std.powi(2)),
        random_walk: Vector3::new(0.0, 0.0, BIAS_WALK),
    };
    let R = Matrix1::new(cfg.range_std.powi(2));
    let params = crane::StepParams { dt: cfg.dt };
    // ANCHOR: kalman_checking_smoother
    let mut ekf = Ekf::with_observer(x0, P0, Recording::with_capacity(data.len()))?;
    // (epoch, x̂⁻, P⁻) at each laser reading.
    let mut predicted: Vec<Predicted> = Vec::new();
    for (k, w) in data.windows(2).enumerate() {
        let u = crane::Input { f: w[0].accel }.to_vector();
        ekf.predict(&crane::Step, &u, &params, &noise)?;
        if let Some(z) = w[1].range {
            predicted.push((k + 1, *ekf.state(), *ekf.covariance()));
            ekf.update(&crane::Range, &Vector1::new(z), &(), &R)?;
        }
    }
    // x̂(k|k), from the readings up to k, and x̂(k|N), from all of them.
    let filtered = ekf.observer().filtered(ekf.estimate());
    let smoothed = ekf.observer().smooth(ekf.estimate())?;
    // ANCHOR_END: kalman_checking_smoother

    // Statistics after the first 10 s, when the initial error is forgotten.
    let after: Vec<&Predicted> = predicted
        .iter()
        .filter(|(k, _, _)| data[*k].t >= 10.0)
        .collect();
    let stats = |get: &dyn Fn(usize, &Predicted) -> (f64, f64)| {
        let (mut sq, mut sd) = (0.0, 0.0);
        for p in &after {
            let (x, P) = get(p.0, p);
            sq += (data[p.0].d - x).powi(2);
            sd += P.sqrt();
        }
        let n = after.len() as f64;
        ((sq / n).sqrt(), sd / n)
    };
    let rows = [
        (
            "predicted (k|k−1)",
            "up to the one before",
            stats(&|_, p| (p.1[0], p.2[(0, 0)])),
        ),
        (
            "filtered (k|k)",
            "up to this one",
            stats(&|k, _| (filtered[k].x[0], filtered[k].P[(0, 0)])),
        ),
        (
            "smoothed (k|N)",
            "all, past and future",
            stats(&|k, _| (smoothed[k].x[0], smoothed[k].P[(0, 0)])),
        ),
    ];
    let mut s = String::new();
    let _ = writeln!(
        s,
        "One well-tuned run, laser at {:.0} Hz: the distance at the {} laser readings after 10 s.\n",
        1.0 / (cfg.dt * cfg.range_every as f64),
        after.len()
    );
    let _ = writeln!(
        s,
        "{:<20} {:<22} {:>15} {:>14}",
        "estimate", "laser readings used", "RMS error (mm)", "mean σ (mm)"
    );
    for (name, used, (rms, sd)) in rows {
        let _ = writeln!(
            s,
            "{:<20} {:<22} {:>15.2} {:>14.2}",
            name,
            used,
            1e3 * rms,
            1e3 * sd
        );
    }

    // The figure: 3σ of the distance over the window, at every accelerometer step.
    let start = 20.0;
    let steps: Vec<usize> = (0..data.len())
        .filter(|&k| data[k].t >= start && data[k].t <= start + window)
        .collect();
    let line = |est: &[estimator_core::smoother::Estimate<3>]| -> Vec<(f64, f64)> {
        steps
            .iter()
            .map(|&k| (data[k].t, 3e3 * est[k].P[(0, 0)].sqrt()))
            .collect()
    };
    let figure = svg(&[with_headroom(
        panel(
            &format!(
                "3σ of the distance, accelerometer at {:.0} Hz, laser at {:.0} Hz",
                1.0 / cfg.dt,
                1.0 / (cfg.dt * cfg.range_every as f64)
            ),
            "t (s)",
            "3σ (mm)",
            vec![
                series("filter: 3σ(k|k)", line(&filtered)),
                dashed("smoother: 3σ(k|N)", line(&smoothed)),
            ],
        ),
        0.25,
    )]);
    Ok((s, figure))
}

/// The verdicts of `tunings` on the crane `cfg`, each over `runs` Monte Carlo runs from `seed`.
///
/// # Errors
///
/// A filter error (none for these data).
pub fn verdicts(
    cfg: &SimConfig,
    tunings: &[Tuning],
    runs: usize,
    seed: u64,
) -> Result<Vec<Verdict>> {
    tunings
        .iter()
        .map(|&tuning| verdict(tuning, &monte_carlo(tuning, cfg, runs, seed)?))
        .collect()
}

/// Case 4 of the crane, both sensors as measurements at their own rates: the four-state model
/// ([`four_state`]) updated with the accelerometer at every step (100 Hz) and with the laser
/// when it has a reading (2 Hz). Returns the text: updates and mean NIS per sensor, the RMS
/// distance error after 10 s with its mean σ, and the bias estimate at the end against the
/// truth.
///
/// # Errors
///
/// A filter error (none for these data).
pub fn four_state_multirate(cfg: &SimConfig, seed: u64, rng: &mut ChaCha8Rng) -> Result<String> {
    let (data, bias) = crane_data(cfg, seed, rng);
    let mut x0 = Vector4::new(data[0].d, data[0].v, data[0].a, bias[0]);
    let std0 = Vector4::new(INITIAL_STD[0], INITIAL_STD[1], 0.3, INITIAL_STD[2]);
    for i in 0..4 {
        x0[i] += std0[i] * rng.sample::<f64, _>(StandardNormal);
    }
    let mut ekf = Ekf::new(x0, Matrix4::from_diagonal(&std0.component_mul(&std0)))?;
    let noise = four_state::Step.default_noise();
    let params = four_state::StepParams { dt: cfg.dt };
    let R_laser = Matrix1::new(cfg.range_std.powi(2));
    let R_accel = Matrix1::new(cfg.accel_std.powi(2));
    let (mut nis_laser, mut nis_accel) = (Vec::new(), Vec::new());
    let (mut sq, mut sd, mut n) = (0.0, 0.0, 0usize);
    // ANCHOR: kalman_checking_four_state
    for w in data.windows(2) {
        // No input: the motion model alone carries the state to the next instant …
        ekf.predict(&four_state::Step, &Default::default(), &params, &noise)?;
        // … the accelerometer is a measurement, f = a + b, at every instant …
        let f = Vector1::new(w[1].accel);
        nis_accel.push(
            ekf.update(&four_state::Accelerometer, &f, &(), &R_accel)?
                .nis,
        );
        // … and the laser, d, only when it has a reading.
        if let Some(z) = w[1].range {
            nis_laser.push(
                ekf.update(&four_state::Range, &Vector1::new(z), &(), &R_laser)?
                    .nis,
            );
        }
        // ANCHOR_END: kalman_checking_four_state
        if w[1].t >= 10.0 {
            sq += (w[1].d - ekf.state()[0]).powi(2);
            sd += ekf.covariance()[(0, 0)].sqrt();
            n += 1;
        }
    }
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
    let x = ekf.state();
    let sb = ekf.covariance()[(3, 3)].sqrt();
    let mut s = String::new();
    let _ = writeln!(
        s,
        "Case 4, the four-state crane (d, v, a, b) with both sensors as measurements,\n\
         one run of {:.0} s:\n",
        cfg.steps as f64 * cfg.dt
    );
    let _ = writeln!(
        s,
        "{:<15} {:>8} {:>9} {:>10}",
        "sensor", "rate", "updates", "mean NIS"
    );
    for (name, rate, v) in [
        ("accelerometer", 1.0 / cfg.dt, &nis_accel),
        ("laser", 1.0 / (cfg.dt * cfg.range_every as f64), &nis_laser),
    ] {
        let _ = writeln!(
            s,
            "{:<15} {:>5.0} Hz {:>9} {:>10.3}",
            name,
            rate,
            v.len(),
            mean(v)
        );
    }
    let _ = writeln!(
        s,
        "\nAfter 10 s: RMS distance error {:.1} mm, mean σ {:.1} mm.",
        1e3 * (sq / n as f64).sqrt(),
        1e3 * sd / n as f64
    );
    let _ = writeln!(
        s,
        "At the end: bias b̂ = {:.4} ± {:.4} m/s² (1σ), truth {:.4} m/s².",
        x[3],
        sb,
        bias[bias.len() - 1]
    );
    Ok(s)
}
