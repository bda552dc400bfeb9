//! Consistency checks of a filter: NEES and NIS with their χ² bounds, innovation whiteness, and
//! state records for bias-versus-time plots.
//!
//! Notation (Bar-Shalom, Li and Kirubarajan, *Estimation with Applications to Tracking and
//! Navigation*, §5.4): the estimation error is e = x − x̂ (truth minus estimate), the normalised
//! estimation error squared NEES ε = eᵀ P⁻¹ e, the innovation ν (`nu`) with covariance S and the
//! normalised innovation squared NIS = νᵀ S⁻¹ ν.
//!
//! For a consistent filter ε is χ²(n)-distributed, n the state dimension, and the NIS is
//! χ²(nz)-distributed. Averaged over N independent Monte Carlo runs, N ε̄ ~ χ²(N n), so the
//! two-sided bounds of the average at probability p are the χ²(N n) interval divided by N
//! ([`mean_bounds`]); the time average over K steps uses K (or N K) the same way. A
//! [`ChiSquareSeries`] holds such a sequence with its degrees of freedom and number of runs, and
//! gives its bounds and a [`Summary`] of the fraction of steps inside them.
//!
//! [`whiteness`] tests an innovation sequence for whiteness by its time-averaged normalised
//! autocorrelation; [`StateHistory`] keeps x, σ and the truth per step, with one state's series
//! by name or index.
//!
//! Every function checks its input and returns an [`Error`] on empty sequences, mismatched
//! lengths, non-finite values or a covariance that is not symmetric positive definite.
#![allow(non_snake_case)]

use nalgebra::{Cholesky, SMatrix, SVector};
use statrs::distribution::{ContinuousCDF, Normal};

use crate::chi2;
pub(crate) use crate::ekf::check_length;
use crate::ekf::{check_covariance, check_finite};
use crate::error::{Error, Result};
use crate::{GaussianEstimate, Innovation};

/// NEES ε = eᵀ P⁻¹ e of one estimate, e = `x_true` − `x_hat`, by a Cholesky solve.
///
/// Fails if a vector holds a non-finite entry, or P is non-finite, not symmetric or not positive
/// definite.
///
/// # Example
///
/// ```
/// use approx::assert_relative_eq;
/// use estimator_core::consistency::nees;
/// use estimator_core::nalgebra::{Matrix2, Vector2};
///
/// // Errors of 1σ and 2σ on two independent states: ε = 1 + 4.
/// let P = Matrix2::new(4.0, 0.0, 0.0, 0.25);
/// let eps = nees(&Vector2::new(3.0, 1.0), &Vector2::new(1.0, 0.0), &P).unwrap();
/// assert_relative_eq!(eps, 5.0, epsilon = 1e-12);
/// ```
pub fn nees<const N: usize>(
    x_true: &SVector<f64, N>,
    x_hat: &SVector<f64, N>,
    P: &SMatrix<f64, N, N>,
) -> Result<f64> {
    check_finite(x_true, "true state")?;
    check_finite(x_hat, "state estimate")?;
    normalised_square(&(x_true - x_hat), P, "covariance P")
}

/// NIS = νᵀ S⁻¹ ν of one innovation, by a Cholesky solve.
///
/// Fails if ν is non-finite or S is non-finite, not symmetric or not positive definite.
///
/// # Example
///
/// ```
/// use approx::assert_relative_eq;
/// use estimator_core::consistency::nis;
/// use estimator_core::nalgebra::{Matrix1, Vector1};
///
/// // An innovation of 3σ: NIS = 9.
/// assert_relative_eq!(nis(&Vector1::new(0.3), &Matrix1::new(0.01)).unwrap(), 9.0, epsilon = 1e-12);
/// ```
pub fn nis<const NZ: usize>(nu: &SVector<f64, NZ>, S: &SMatrix<f64, NZ, NZ>) -> Result<f64> {
    check_finite(nu, "innovation nu")?;
    normalised_square(nu, S, "innovation covariance S")
}

/// vᵀ M⁻¹ v for a user-given covariance M (checked finite, symmetric, positive definite).
fn normalised_square<const N: usize>(
    v: &SVector<f64, N>,
    M: &SMatrix<f64, N, N>,
    what: &'static str,
) -> Result<f64> {
    let M = check_covariance(M, what)?;
    let L = Cholesky::new(M).ok_or(Error::NotPositiveDefinite { what })?;
    let w = L
        .l_dirty()
        .solve_lower_triangular(v)
        .ok_or(Error::NotPositiveDefinite { what })?;
    let value = w.norm_squared();
    if !value.is_finite() {
        return Err(Error::NumericalFailure { what: "NEES/NIS" });
    }
    Ok(value)
}

/// The NEES of each step of one run: `truth[k]`, `estimates[k]`, `covariances[k]`.
///
/// Fails on empty or unequal-length slices and as [`nees`] does at any step.
///
/// # Example
///
/// ```
/// use estimator_core::consistency::nees_sequence;
/// use estimator_core::nalgebra::{Matrix1, Vector1};
///
/// let truth = [Vector1::new(1.0), Vector1::new(2.0)];
/// let est = [Vector1::new(1.5), Vector1::new(1.0)];
/// let P = [Matrix1::new(0.25), Matrix1::new(1.0)];
/// assert_eq!(nees_sequence(&truth, &est, &P).unwrap(), vec![1.0, 1.0]);
/// ```
pub fn nees_sequence<const N: usize>(
    truth: &[SVector<f64, N>],
    estimates: &[SVector<f64, N>],
    covariances: &[SMatrix<f64, N, N>],
) -> Result<Vec<f64>> {
    check_nonempty(truth.len(), "true states")?;
    check_length(estimates.len(), truth.len(), "state estimates")?;
    check_length(covariances.len(), truth.len(), "covariances")?;
    truth
        .iter()
        .zip(estimates)
        .zip(covariances)
        .map(|((x, x_hat), P)| nees(x, x_hat, P))
        .collect()
}

/// The NIS of each innovation of one run, recomputed from its ν and S (so a hand-made
/// [`Innovation`] is checked like any other input).
///
/// Fails on an empty slice and as [`nis`] does at any step.
///
/// # Example
///
/// ```
/// use estimator_core::consistency::nis_sequence;
/// use estimator_core::nalgebra::{Matrix1, Vector1};
/// use estimator_core::Innovation;
///
/// let i = Innovation { nu: Vector1::new(2.0), S: Matrix1::new(4.0), nis: 1.0 };
/// assert_eq!(nis_sequence(&[i.clone(), i]).unwrap(), vec![1.0, 1.0]);
/// ```
pub fn nis_sequence<const NZ: usize>(innovations: &[Innovation<NZ>]) -> Result<Vec<f64>> {
    check_nonempty(innovations.len(), "innovations")?;
    innovations.iter().map(|i| nis(&i.nu, &i.S)).collect()
}

/// A two-sided confidence interval [lower, upper] at `probability`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Bounds {
    /// Lower bound.
    pub lower: f64,
    /// Upper bound.
    pub upper: f64,
    /// Probability that a value of a consistent filter falls inside (e.g. 0.95).
    pub probability: f64,
}

impl Bounds {
    /// Whether `value` lies in [lower, upper].
    pub fn contains(&self, value: f64) -> bool {
        (self.lower..=self.upper).contains(&value)
    }
}

/// Bounds of a single NEES or NIS value with `dof` degrees of freedom: the central
/// `probability` interval of χ²(dof).
///
/// Fails if `dof` is 0 or the probability is not in (0, 1).
///
/// # Example
///
/// ```
/// use estimator_core::consistency::bounds;
///
/// // χ²(3) at 95 %: [0.216, 9.348] (published table values).
/// let b = bounds(3, 0.95).unwrap();
/// assert!((b.lower - 0.216).abs() < 1e-3 && (b.upper - 9.348).abs() < 1e-3);
/// ```
pub fn bounds(dof: usize, probability: f64) -> Result<Bounds> {
    mean_bounds(dof, 1, probability)
}

/// Bounds of the mean of `samples` independent χ²(dof) values (the NEES averaged over N Monte
/// Carlo runs, or over K steps, or over both with `samples` = N·K): since the sum is
/// χ²(samples·dof), the bounds are its central `probability` interval divided by `samples`.
///
/// Fails if `dof` or `samples` is 0, their product overflows, or the probability is not in (0, 1).
///
/// # Example
///
/// ```
/// use estimator_core::consistency::mean_bounds;
///
/// // NEES of a 3-state filter averaged over 20 runs: χ²(60) at 95 % is [40.48, 83.30], / 20.
/// let b = mean_bounds(3, 20, 0.95).unwrap();
/// assert!((b.lower - 40.482 / 20.0).abs() < 1e-3 && (b.upper - 83.298 / 20.0).abs() < 1e-3);
/// ```
pub fn mean_bounds(dof: usize, samples: usize, probability: f64) -> Result<Bounds> {
    check_nonempty(samples, "number of averaged values")?;
    let total = dof.checked_mul(samples).ok_or(Error::InvalidArgument {
        what: "χ² degrees of freedom",
        reason: "dof × number of averaged values overflows",
    })?;
    let (lo, hi) = chi2::interval(total, probability)?;
    let n = samples as f64;
    Ok(Bounds {
        lower: lo / n,
        upper: hi / n,
        probability,
    })
}

/// A NEES or NIS sequence over time, each value the average over `runs` Monte Carlo runs
/// (`runs` = 1 for a single run), of a quantity with `dof` degrees of freedom (the state
/// dimension for NEES, the measurement dimension for NIS).
///
/// Construction checks that the sequence is non-empty and every value finite and nonnegative.
#[derive(Debug, Clone, PartialEq)]
pub struct ChiSquareSeries {
    values: Vec<f64>,
    dof: usize,
    runs: usize,
}

impl ChiSquareSeries {
    /// A series of `values`, each averaged over `runs` runs, of `dof` degrees of freedom.
    ///
    /// Fails if `values` is empty, holds a non-finite or negative value, or `dof` or `runs` is 0.
    ///
    /// # Example
    ///
    /// ```
    /// use estimator_core::consistency::ChiSquareSeries;
    ///
    /// let s = ChiSquareSeries::new(vec![0.8, 1.3, 0.9], 1, 1).unwrap();
    /// assert!((s.time_average() - 1.0).abs() < 1e-12);
    /// assert!(ChiSquareSeries::new(vec![], 1, 1).is_err());
    /// assert!(ChiSquareSeries::new(vec![f64::NAN], 1, 1).is_err());
    /// ```
    pub fn new(values: Vec<f64>, dof: usize, runs: usize) -> Result<ChiSquareSeries> {
        check_nonempty(values.len(), "χ² sequence")?;
        check_positive(dof, "degrees of freedom")?;
        check_positive(runs, "number of runs")?;
        if let Some(index) = values.iter().position(|v| !v.is_finite()) {
            return Err(Error::NonFinite {
                what: "χ² sequence",
                index,
            });
        }
        if values.iter().any(|&v| v < 0.0) {
            return Err(Error::InvalidArgument {
                what: "χ² sequence",
                reason: "NEES and NIS values are nonnegative",
            });
        }
        Ok(ChiSquareSeries { values, dof, runs })
    }

    /// The Monte Carlo average of per-run sequences of equal length: value k is the mean over
    /// the runs of their value k.
    ///
    /// Fails if there are no runs, the runs differ in length, or as [`ChiSquareSeries::new`].
    ///
    /// # Example
    ///
    /// ```
    /// use estimator_core::consistency::ChiSquareSeries;
    ///
    /// let s = ChiSquareSeries::monte_carlo(&[vec![1.0, 2.0], vec![3.0, 0.0]], 2).unwrap();
    /// assert_eq!(s.values(), &[2.0, 1.0]);
    /// assert_eq!(s.runs(), 2);
    /// ```
    pub fn monte_carlo<S: AsRef<[f64]>>(runs: &[S], dof: usize) -> Result<ChiSquareSeries> {
        check_nonempty(runs.len(), "Monte Carlo runs")?;
        let len = runs[0].as_ref().len();
        let mut sum = vec![0.0; len];
        for run in runs {
            let run = run.as_ref();
            check_length(run.len(), len, "a Monte Carlo run's sequence")?;
            for (s, v) in sum.iter_mut().zip(run) {
                *s += v;
            }
        }
        let n = runs.len() as f64;
        sum.iter_mut().for_each(|s| *s /= n);
        ChiSquareSeries::new(sum, dof, runs.len())
    }

    /// The values, one per step.
    pub fn values(&self) -> &[f64] {
        &self.values
    }

    /// Degrees of freedom of one value of one run.
    pub fn dof(&self) -> usize {
        self.dof
    }

    /// Number of runs each value is averaged over.
    pub fn runs(&self) -> usize {
        self.runs
    }

    /// Number of steps.
    pub fn len(&self) -> usize {
        self.values.len()
    }

    /// Always false: a series is never empty.
    pub fn is_empty(&self) -> bool {
        self.values.is_empty()
    }

    /// Bounds of each step's value: χ²(runs·dof) interval / runs ([`mean_bounds`]).
    pub fn bounds(&self, probability: f64) -> Result<Bounds> {
        mean_bounds(self.dof, self.runs, probability)
    }

    /// The average over the steps (for NEES, the ANEES of Bar-Shalom §5.4.2).
    pub fn time_average(&self) -> f64 {
        self.values.iter().sum::<f64>() / self.values.len() as f64
    }

    /// Bounds of the time average: χ²(K·runs·dof) interval / (K·runs) for K steps.
    ///
    /// This treats the K·runs values as independent, as Bar-Shalom's time-average test does. That
    /// holds for the NIS of a consistent filter (its innovations are white) but not for the NEES,
    /// whose errors are correlated in time; for the NEES this bound is too narrow, use
    /// [`crate::monte_carlo::Aggregate::nees_time_average_bounds`] (from the run-to-run spread).
    pub fn time_average_bounds(&self, probability: f64) -> Result<Bounds> {
        let samples = self
            .runs
            .checked_mul(self.values.len())
            .ok_or(Error::InvalidArgument {
                what: "χ² sequence",
                reason: "steps × runs overflows",
            })?;
        mean_bounds(self.dof, samples, probability)
    }

    /// How many steps fall inside, below and above the bounds at `probability`, and the time
    /// average with its bounds. For a consistent filter about a fraction `probability` of the
    /// steps is inside.
    ///
    /// # Example
    ///
    /// ```
    /// use estimator_core::consistency::ChiSquareSeries;
    ///
    /// // Averages of 10 runs of a scalar NIS; the 95 % bounds are [0.325, 2.048].
    /// let s = ChiSquareSeries::new(vec![1.1, 0.9, 3.0, 0.2, 1.0], 1, 10).unwrap();
    /// let summary = s.summary(0.95).unwrap();
    /// assert_eq!((summary.inside, summary.below, summary.above), (3, 1, 1));
    /// assert!((summary.fraction_inside - 0.6).abs() < 1e-12);
    /// assert!(summary.time_average_inside());
    /// ```
    pub fn summary(&self, probability: f64) -> Result<Summary> {
        let bounds = self.bounds(probability)?;
        let below = self.values.iter().filter(|&&v| v < bounds.lower).count();
        let above = self.values.iter().filter(|&&v| v > bounds.upper).count();
        let steps = self.values.len();
        let inside = steps - below - above;
        Ok(Summary {
            bounds,
            steps,
            inside,
            below,
            above,
            fraction_inside: inside as f64 / steps as f64,
            time_average: self.time_average(),
            time_average_bounds: self.time_average_bounds(probability)?,
        })
    }
}

/// How a [`ChiSquareSeries`] sits in its bounds.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Summary {
    /// The per-step bounds.
    pub bounds: Bounds,
    /// Number of steps.
    pub steps: usize,
    /// Steps inside the bounds.
    pub inside: usize,
    /// Steps below the lower bound (the filter is pessimistic there: P or S too large).
    pub below: usize,
    /// Steps above the upper bound (the filter is optimistic there: P or S too small).
    pub above: usize,
    /// `inside / steps`.
    pub fraction_inside: f64,
    /// The average over the steps.
    pub time_average: f64,
    /// Bounds of the time average.
    pub time_average_bounds: Bounds,
}

impl Summary {
    /// Whether the time average lies inside its bounds.
    pub fn time_average_inside(&self) -> bool {
        self.time_average_bounds.contains(self.time_average)
    }
}

/// The normalised autocorrelation of an innovation sequence at one lag.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Lag {
    /// The lag l (in steps).
    pub lag: usize,
    /// ρ̄(l), in [−1, 1].
    pub rho: f64,
    /// Number of products summed, K − l.
    pub terms: usize,
    /// The bound z/√(K − l): a white sequence has |ρ̄(l)| above it with probability at most
    /// 1 − p.
    pub bound: f64,
}

impl Lag {
    /// Whether |ρ̄(l)| exceeds its bound.
    pub fn is_outside(&self) -> bool {
        self.rho.abs() > self.bound
    }
}

/// The result of a whiteness test: the normalised autocorrelation at lags 1..=max_lag.
#[derive(Debug, Clone, PartialEq)]
pub struct Whiteness {
    /// The two-sided probability of the bounds (e.g. 0.95).
    pub probability: f64,
    /// The standard normal quantile z at (1 + probability)/2.
    pub z: f64,
    /// One entry per lag, lag 1 first.
    pub lags: Vec<Lag>,
}

impl Whiteness {
    /// The lags whose autocorrelation falls outside the bound.
    pub fn outside(&self) -> Vec<usize> {
        self.lags
            .iter()
            .filter(|l| l.is_outside())
            .map(|l| l.lag)
            .collect()
    }

    /// Whether every lag is inside its bound.
    pub fn is_white(&self) -> bool {
        self.lags.iter().all(|l| !l.is_outside())
    }
}

/// Whiteness test of an innovation sequence by its time-averaged normalised autocorrelation
/// (Bar-Shalom, Li and Kirubarajan §5.4.2):
///
/// ρ̄(l) = Σₖ νₖᵀ νₖ₊ₗ / √(Σₖ νₖᵀ νₖ · Σₖ νₖ₊ₗᵀ νₖ₊ₗ), k = 0 … K − l − 1,
///
/// for l = 1 …= `max_lag`, with the bound ±z/√(K − l), z the standard normal quantile at
/// (1 + `probability`)/2. For a zero-mean white sequence ρ̄(l) is asymptotically normal with
/// variance 1/(K − l) in the scalar case, so each lag falls outside with probability
/// 1 − `probability`. For vector innovations the variance is tr(S²)/((K − l) tr(S)²) ≤ 1/(K − l),
/// so the same bound is conservative (it falls outside at most as often). The mean is not
/// removed: a biased innovation sequence shows as correlated, which is also an inconsistency.
///
/// Fails if the sequence holds a non-finite entry or is all zeros, if `max_lag` is 0 or leaves
/// fewer than 2 products (`max_lag` ≥ K − 1), or the probability is not in (0, 1).
///
/// # Example
///
/// ```
/// use estimator_core::consistency::whiteness;
/// use estimator_core::nalgebra::Vector1;
///
/// // A sequence alternating in sign is as far from white as can be: ρ̄(1) = −1.
/// let nu: Vec<_> = (0..100).map(|k| Vector1::new(if k % 2 == 0 { 1.0 } else { -1.0 })).collect();
/// let w = whiteness(&nu, 3, 0.95).unwrap();
/// assert!((w.lags[0].rho + 1.0).abs() < 1e-12);
/// assert!((w.lags[0].bound - 1.96 / 99f64.sqrt()).abs() < 1e-3);
/// assert_eq!(w.outside(), vec![1, 2, 3]);
/// ```
pub fn whiteness<const NZ: usize>(
    innovations: &[SVector<f64, NZ>],
    max_lag: usize,
    probability: f64,
) -> Result<Whiteness> {
    check_nonempty(innovations.len(), "innovations")?;
    for (k, nu) in innovations.iter().enumerate() {
        if let Some(i) = nu.iter().position(|v| !v.is_finite()) {
            return Err(Error::NonFinite {
                what: "innovations",
                index: k * NZ + i,
            });
        }
    }
    let K = innovations.len();
    check_positive(max_lag, "maximum lag")?;
    if max_lag + 2 > K {
        return Err(Error::InvalidArgument {
            what: "maximum lag",
            reason: "must leave at least 2 products (max_lag ≤ K − 2)",
        });
    }
    if !(probability > 0.0 && probability < 1.0) {
        return Err(Error::InvalidArgument {
            what: "whiteness probability",
            reason: "must be in (0, 1)",
        });
    }
    let z = Normal::standard().inverse_cdf(0.5 * (1.0 + probability));
    // Prefix sums of νₖᵀνₖ give both denominators of every lag.
    let energy: Vec<f64> = innovations.iter().map(|nu| nu.norm_squared()).collect();
    let mut prefix = Vec::with_capacity(K + 1);
    prefix.push(0.0);
    for e in &energy {
        prefix.push(prefix[prefix.len() - 1] + e);
    }
    let mut lags = Vec::with_capacity(max_lag);
    for l in 1..=max_lag {
        let terms = K - l;
        let head = prefix[terms];
        let tail = prefix[K] - prefix[l];
        if !(head > 0.0 && tail > 0.0) {
            return Err(Error::InvalidArgument {
                what: "innovations",
                reason: "are all zero over the span of a lag; the autocorrelation is undefined",
            });
        }
        let num: f64 = innovations[..terms]
            .iter()
            .zip(&innovations[l..])
            .map(|(a, b)| a.dot(b))
            .sum();
        let rho = num / (head * tail).sqrt();
        if !rho.is_finite() {
            return Err(Error::NumericalFailure {
                what: "innovation autocorrelation",
            });
        }
        lags.push(Lag {
            lag: l,
            rho,
            terms,
            bound: z / (terms as f64).sqrt(),
        });
    }
    Ok(Whiteness {
        probability,
        z,
        lags,
    })
}

/// [`whiteness`] of a scalar innovation sequence.
///
/// # Example
///
/// ```
/// use estimator_core::consistency::whiteness_scalar;
///
/// let nu = [1.0, -0.5, 0.25, 2.0, -1.0, 0.5, -2.0, 1.5, 0.1, -0.3];
/// let w = whiteness_scalar(&nu, 2, 0.95).unwrap();
/// assert_eq!(w.lags.len(), 2);
/// assert_eq!(w.lags[1].terms, 8);
/// ```
pub fn whiteness_scalar(
    innovations: &[f64],
    max_lag: usize,
    probability: f64,
) -> Result<Whiteness> {
    let v: Vec<SVector<f64, 1>> = innovations
        .iter()
        .map(|&x| SVector::<f64, 1>::new(x))
        .collect();
    whiteness(&v, max_lag, probability)
}

/// One step of a [`StateHistory`]: time, estimate, standard deviations and, if known, the truth.
#[derive(Debug, Clone, PartialEq)]
pub struct StateRecord<const N: usize> {
    /// Time (or step index) of the record.
    pub t: f64,
    /// The state estimate x̂.
    pub x: SVector<f64, N>,
    /// Standard deviations σ = √diag(P).
    pub sigma: SVector<f64, N>,
    /// The true state, when known (simulations).
    pub truth: Option<SVector<f64, N>>,
}

/// The estimate of every state over time, for bias-versus-time plots (error with ±σ, ±3σ).
///
/// Either every record carries the truth or none does.
///
/// # Example
///
/// ```
/// use approx::assert_relative_eq;
/// use estimator_core::consistency::StateHistory;
/// use estimator_core::nalgebra::{Matrix2, Vector2};
///
/// let mut history = StateHistory::<2>::new(&["d", "v"]).unwrap();
/// let P = Matrix2::new(0.04, 0.0, 0.0, 0.01);
/// history.push(0.0, Vector2::new(1.0, 0.5), &P, Some(Vector2::new(1.1, 0.5))).unwrap();
/// history.push(0.1, Vector2::new(1.05, 0.5), &P, Some(Vector2::new(1.15, 0.4))).unwrap();
/// let d = history.series_by_name("d").unwrap();
/// assert_eq!(d.t, vec![0.0, 0.1]);
/// assert_relative_eq!(d.sigma[0], 0.2, epsilon = 1e-12);
/// let e = d.error().unwrap(); // truth − estimate
/// assert_relative_eq!(e[1], 0.1, epsilon = 1e-12);
/// assert!(history.series_by_name("b").is_err());
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct StateHistory<const N: usize> {
    names: &'static [&'static str],
    records: Vec<StateRecord<N>>,
}

impl<const N: usize> StateHistory<N> {
    /// An empty history of states named `names` (e.g. a model's `State::NAMES`).
    ///
    /// Fails unless there are N names.
    pub fn new(names: &'static [&'static str]) -> Result<StateHistory<N>> {
        check_length(names.len(), N, "state names")?;
        Ok(StateHistory {
            names,
            records: Vec::new(),
        })
    }

    /// Records the estimate x with covariance P at time t, and the truth if known.
    ///
    /// Fails on a non-finite t, x, P or truth, a P that is not symmetric positive definite, or
    /// truth given for some records and not others. On error nothing is recorded.
    pub fn push(
        &mut self,
        t: f64,
        x: SVector<f64, N>,
        P: &SMatrix<f64, N, N>,
        truth: Option<SVector<f64, N>>,
    ) -> Result<()> {
        if !t.is_finite() {
            return Err(Error::NonFinite {
                what: "record time t",
                index: 0,
            });
        }
        check_finite(&x, "state estimate")?;
        let P = check_covariance(P, "covariance P")?;
        if let Some(truth) = &truth {
            check_finite(truth, "true state")?;
        }
        if let Some(first) = self.records.first() {
            if first.truth.is_some() != truth.is_some() {
                return Err(Error::InvalidArgument {
                    what: "true state",
                    reason: "given for some records and not others",
                });
            }
        }
        self.records.push(StateRecord {
            t,
            x,
            sigma: P.diagonal().map(f64::sqrt),
            truth,
        });
        Ok(())
    }

    /// Records the current estimate of a filter, as [`push`](StateHistory::push).
    pub fn push_filter(
        &mut self,
        t: f64,
        filter: &impl GaussianEstimate<N>,
        truth: Option<SVector<f64, N>>,
    ) -> Result<()> {
        self.push(t, *filter.state(), filter.covariance(), truth)
    }

    /// The state names.
    pub fn names(&self) -> &'static [&'static str] {
        self.names
    }

    /// The records, in the order they were pushed.
    pub fn records(&self) -> &[StateRecord<N>] {
        &self.records
    }

    /// The index of the state called `name`.
    pub fn index_of(&self, name: &str) -> Result<usize> {
        self.names
            .iter()
            .position(|n| *n == name)
            .ok_or(Error::InvalidArgument {
                what: "state name",
                reason: "no state of that name",
            })
    }

    /// The series of state `index` over time.
    ///
    /// Fails if the index is not below N or nothing is recorded.
    pub fn series(&self, index: usize) -> Result<StateSeries> {
        if index >= N {
            return Err(Error::InvalidArgument {
                what: "state index",
                reason: "must be below the state dimension",
            });
        }
        check_nonempty(self.records.len(), "state history")?;
        let truth = self
            .records
            .iter()
            .map(|r| r.truth.map(|x| x[index]))
            .collect::<Option<Vec<f64>>>();
        Ok(StateSeries {
            name: self.names[index],
            t: self.records.iter().map(|r| r.t).collect(),
            estimate: self.records.iter().map(|r| r.x[index]).collect(),
            sigma: self.records.iter().map(|r| r.sigma[index]).collect(),
            truth,
        })
    }

    /// The series of the state called `name`.
    pub fn series_by_name(&self, name: &str) -> Result<StateSeries> {
        self.series(self.index_of(name)?)
    }
}

/// One state's estimate over time, from a [`StateHistory`].
#[derive(Debug, Clone, PartialEq)]
pub struct StateSeries {
    /// The state's name.
    pub name: &'static str,
    /// Times.
    pub t: Vec<f64>,
    /// Estimates x̂.
    pub estimate: Vec<f64>,
    /// Standard deviations σ.
    pub sigma: Vec<f64>,
    /// True values, when every record has them.
    pub truth: Option<Vec<f64>>,
}

impl StateSeries {
    /// The estimation error e = truth − estimate at each step, when the truth is known.
    pub fn error(&self) -> Option<Vec<f64>> {
        self.truth.as_ref().map(|truth| {
            truth
                .iter()
                .zip(&self.estimate)
                .map(|(x, x_hat)| x - x_hat)
                .collect()
        })
    }
}

fn check_nonempty(len: usize, what: &'static str) -> Result<()> {
    if len == 0 {
        return Err(Error::InvalidArgument {
            what,
            reason: "is empty",
        });
    }
    Ok(())
}

fn check_positive(n: usize, what: &'static str) -> Result<()> {
    if n == 0 {
        return Err(Error::InvalidArgument {
            what,
            reason: "must be at least 1",
        });
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;
    use nalgebra::{matrix, vector, Matrix2, Matrix3, Vector2, Vector3};

    #[test]
    fn nees_matches_the_explicit_inverse() {
        let P = matrix![2.0, 0.3, 0.1; 0.3, 1.0, -0.2; 0.1, -0.2, 0.5];
        let e = vector![0.4, -1.2, 0.7];
        let direct = (e.transpose() * P.try_inverse().unwrap() * e)[0];
        let eps = nees(&(e + vector![1.0, 2.0, 3.0]), &vector![1.0, 2.0, 3.0], &P).unwrap();
        assert_relative_eq!(eps, direct, max_relative = 1e-12);
    }

    #[test]
    fn bad_input_is_an_error() {
        let x = Vector2::new(1.0, 2.0);
        let not_pd = Matrix2::new(1.0, 2.0, 2.0, 1.0);
        assert!(matches!(
            nees(&x, &x, &not_pd),
            Err(Error::NotPositiveDefinite { .. })
        ));
        assert!(matches!(
            nees(&x, &x, &Matrix2::new(1.0, 0.5, 0.0, 1.0)),
            Err(Error::NotSymmetric { .. })
        ));
        assert!(matches!(
            nees(&Vector2::new(f64::NAN, 0.0), &x, &Matrix2::identity()),
            Err(Error::NonFinite { .. })
        ));
        assert!(nis(&x, &Matrix2::zeros()).is_err());
        assert!(nees_sequence::<2>(&[], &[], &[]).is_err());
        assert!(matches!(
            nees_sequence(&[x, x], &[x], &[Matrix2::identity(); 2]),
            Err(Error::DimensionMismatch {
                expected: 2,
                found: 1,
                ..
            })
        ));
        assert!(nis_sequence::<1>(&[]).is_err());
        assert!(mean_bounds(3, 0, 0.95).is_err());
        assert!(mean_bounds(0, 3, 0.95).is_err());
        assert!(mean_bounds(usize::MAX, 2, 0.95).is_err());
        assert!(bounds(3, 1.0).is_err());
        assert!(ChiSquareSeries::new(vec![-1.0], 1, 1).is_err());
        assert!(ChiSquareSeries::new(vec![1.0], 0, 1).is_err());
        assert!(ChiSquareSeries::new(vec![1.0], 1, 0).is_err());
        assert!(ChiSquareSeries::monte_carlo(&[vec![1.0], vec![1.0, 2.0]], 1).is_err());
        assert!(ChiSquareSeries::monte_carlo::<Vec<f64>>(&[], 1).is_err());
    }

    /// χ² table values (NIST/SEMATECH e-Handbook 1.3.6.7.4): χ²(60) at 2.5 % and 97.5 % is
    /// 40.482 and 83.298; χ²(1) at 2.5 % and 97.5 % is 0.000982 and 5.024.
    #[test]
    fn bounds_are_chi2_intervals_over_the_number_of_runs() {
        let b = mean_bounds(3, 20, 0.95).unwrap();
        assert_relative_eq!(b.lower, 40.482 / 20.0, epsilon = 1e-4);
        assert_relative_eq!(b.upper, 83.298 / 20.0, epsilon = 1e-4);
        let b = bounds(1, 0.95).unwrap();
        assert_relative_eq!(b.lower, 0.000982, epsilon = 1e-6);
        assert_relative_eq!(b.upper, 5.024, epsilon = 1e-3);
        // Time average of 20 steps of a 3-dof series averaged over 1 run: the same χ²(60).
        let s = ChiSquareSeries::new(vec![3.0; 20], 3, 1).unwrap();
        assert_eq!(
            s.time_average_bounds(0.95).unwrap(),
            mean_bounds(3, 20, 0.95).unwrap()
        );
        // Large dof: the interval narrows around the mean n like ±1.96·√(2n/N).
        let b = mean_bounds(3, 100_000, 0.95).unwrap();
        let half = 1.96 * (2.0 * 3.0 / 100_000.0f64).sqrt();
        assert_relative_eq!(b.lower, 3.0 - half, epsilon = 1e-3);
        assert_relative_eq!(b.upper, 3.0 + half, epsilon = 1e-3);
    }

    #[test]
    fn whiteness_matches_the_formula() {
        let nu = [
            vector![1.0, 0.5],
            vector![-0.3, 0.2],
            vector![0.8, -1.0],
            vector![0.1, 0.4],
            vector![-0.6, -0.2],
        ];
        let w = whiteness(&nu, 2, 0.99).unwrap();
        // Lag 1 by hand.
        let num: f64 = (0..4).map(|k| nu[k].dot(&nu[k + 1])).sum();
        let a: f64 = (0..4).map(|k| nu[k].norm_squared()).sum();
        let b: f64 = (1..5).map(|k| nu[k].norm_squared()).sum();
        assert_relative_eq!(w.lags[0].rho, num / (a * b).sqrt(), max_relative = 1e-12);
        assert_eq!(w.lags[1].terms, 3);
        // z at 99 % two-sided is 2.5758 (normal table).
        assert_relative_eq!(w.z, 2.575_829, epsilon = 1e-5);
        assert_relative_eq!(w.lags[1].bound, w.z / 3f64.sqrt(), max_relative = 1e-12);
    }

    #[test]
    fn whiteness_refuses_bad_input() {
        let nu = [Vector3::new(1.0, 0.0, 0.0); 4];
        assert!(whiteness(&nu, 0, 0.95).is_err());
        assert!(whiteness(&nu, 3, 0.95).is_err());
        assert!(whiteness(&nu, 2, 0.95).is_ok());
        assert!(whiteness(&nu, 1, 1.0).is_err());
        assert!(whiteness::<3>(&[], 1, 0.95).is_err());
        assert!(whiteness(&[Vector3::zeros(); 5], 1, 0.95).is_err());
        assert!(matches!(
            whiteness_scalar(&[1.0, 2.0, f64::INFINITY, 1.0], 1, 0.95),
            Err(Error::NonFinite { index: 2, .. })
        ));
    }

    #[test]
    fn state_history_checks_its_records() {
        let mut h = StateHistory::<3>::new(&["d", "v", "b"]).unwrap();
        assert!(StateHistory::<2>::new(&["d", "v", "b"]).is_err());
        assert!(h.series(0).is_err());
        let P = Matrix3::identity() * 4.0;
        h.push(0.0, Vector3::new(1.0, 2.0, 3.0), &P, None).unwrap();
        assert!(h
            .push(1.0, Vector3::zeros(), &P, Some(Vector3::zeros()))
            .is_err());
        assert!(h.push(f64::NAN, Vector3::zeros(), &P, None).is_err());
        assert!(h.push(1.0, Vector3::zeros(), &(-P), None).is_err());
        assert_eq!(h.records().len(), 1);
        let v = h.series(1).unwrap();
        assert_eq!((v.name, v.estimate[0], v.sigma[0]), ("v", 2.0, 2.0));
        assert_eq!(v.truth, None);
        assert_eq!(v.error(), None);
        assert!(h.series(3).is_err());
        assert_eq!(h.index_of("b").unwrap(), 2);
    }
}
