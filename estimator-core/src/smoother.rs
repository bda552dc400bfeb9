//! The fixed-interval Rauch–Tung–Striebel smoother: "go back and revise the past".
//!
//! A filter estimates the state at epoch k from the measurements up to k (x̂_{k|k}); the
//! smoother, run after the last epoch N, estimates it from all of them (x̂_{k|N}). It needs, at
//! every epoch, the filtered estimate (x_k⁺, P_k⁺), the cross covariance D_k = Cov(x_k, x_{k+1})
//! of the step to k + 1 (P_k⁺ F_kᵀ for the EKF and the KF; the sigma-point sum
//! Σ wᵢ (χᵢ − x_k⁺)(f(χᵢ) − x_{k+1}⁻)ᵀ for the UKF) and the predicted estimate
//! (x_{k+1}⁻, P_{k+1}⁻) of that step. Recording them is one [`Observer`], [`Recording`], that any
//! filter of the crate takes (`Ekf::with_observer(x0, P0, Recording::new())`, the same for
//! [`Kf`] and [`crate::Ukf`]); [`Recording::smooth`] then runs the backward pass from
//! x_{N|N} = x_N⁺, P_{N|N} = P_N⁺:
//!
//! C_k = D_k (P_{k+1}⁻)⁻¹,
//! x_{k|N} = x_k⁺ + C_k (x_{k+1|N} − x_{k+1}⁻),
//! P_{k|N} = P_k⁺ + C_k (P_{k+1|N} − P_{k+1}⁻) C_kᵀ.
//!
//! For the [`Kf`] this is the exact smoother of the linear Gaussian model: its estimates are the
//! batch least-squares (MAP) solution of all measurements and the prior together. For the
//! [`Ekf`] it is the extended RTS smoother, linearised where the filter linearised (F at x_k⁺,
//! x_{k+1}⁻ = f(x_k⁺)); for the [`crate::Ukf`] the unscented RTS smoother (Särkkä, 2008), which
//! equals the exact one on a linear model.
//!
//! The dynamic-size filter [`DynEkf`](crate::dynamic::DynEkf) takes the same mechanism on
//! faer: a [`DynObserver`], and [`DynRecording`] to record its run
//! (`DynEkf::with_observer(x0, P0, DynRecording::new())`). Both records are one type,
//! [`Record`], over the estimate they hold ([`Estimate`] or [`DynEstimate`]), so the record,
//! the backward pass and its errors are written once; only the arithmetic of one epoch is
//! written in each library ([`Smoothable`]).
//!
//! A [`Recorder`] is the older, deprecated form: it wraps an [`Ekf`] or a [`Kf`] and records
//! the same way, bit for bit.
//!
//! An epoch is what a `predict` starts: the record holds one epoch before the first `predict`
//! and one more after each. Any number of updates may be made at an epoch, none included, so
//! predict-only epochs (a sensor outage, multi-rate sensors) need nothing special.
//!
//! # Cost
//!
//! Recording is a copy of x, P, D and the predicted x, P per `predict`, pushed onto a `Vec`
//! (amortised allocation; [`Recording::with_capacity`] reserves it up front); updates record
//! nothing. The backward pass takes one NX × NX Cholesky factorisation and solve per epoch and
//! allocates the `Vec` of smoothed estimates it returns.
#![allow(non_snake_case)]

use nalgebra::{Cholesky, SMatrix, SVector};

use crate::dynamic::faer::Mat;
pub use crate::dynamic::DynEstimate;
pub use crate::ekf::Estimate;
use crate::ekf::{check_result, kernel, symmetrise, GaussianEstimate, Innovation, QNoise};
use crate::error::{Error, Result};
use crate::model::{Measurement, Process, ProcessNoise};
use crate::{Ekf, Kf};

/// Told of every step a filter takes: the one observer mechanism of the crate's filters.
///
/// A filter (`Ekf<NX, O>`, `Kf<NX, O>`, `Ukf<NX, O>`) calls [`predicted`](Observer::predicted)
/// after each successful prediction and [`updated`](Observer::updated) after each accepted
/// update; a failed or rejected step is not reported. The default observer `()` does nothing
/// and costs nothing.
pub trait Observer<const NX: usize> {
    /// Whether the observer looks at the steps at all (`false` only for `()`, so that the
    /// filter skips even the call).
    const OBSERVES: bool = true;

    /// Whether [`predicted`](Observer::predicted) needs the cross covariance of the step (it
    /// costs an NX × NX product in the EKF, a sum per sigma point in the UKF); when `false` it
    /// is given `None`.
    const CROSS: bool = false;

    /// After a prediction from `prior` (x_k, P_k) to `predicted` (x_{k+1}⁻, P_{k+1}⁻), with
    /// `cross_t` = D_kᵀ = Cov(x_{k+1}, x_k) (F P_k for the EKF and the KF) when
    /// [`CROSS`](Observer::CROSS) is set.
    fn predicted(
        &mut self,
        prior: &Estimate<NX>,
        predicted: &Estimate<NX>,
        cross_t: Option<&SMatrix<f64, NX, NX>>,
    ) {
        let _ = (prior, predicted, cross_t);
    }

    /// After an accepted update from `prior` to `posterior`.
    fn updated(&mut self, prior: &Estimate<NX>, posterior: &Estimate<NX>) {
        let _ = (prior, posterior);
    }
}

/// The observer that observes nothing.
impl<const NX: usize> Observer<NX> for () {
    const OBSERVES: bool = false;
}

/// [`Observer`] for the dynamic-size filter [`DynEkf`](crate::dynamic::DynEkf): told of every
/// step in terms of a [`DynEstimate`], with the same contract (called after each successful
/// prediction and each accepted update, never after a failed or rejected one; `()` observes
/// nothing and costs nothing). [`DynRecording`] records a run for the RTS smoother.
pub trait DynObserver {
    /// Whether the observer looks at the steps at all (`false` only for `()`).
    const OBSERVES: bool = true;

    /// Whether [`predicted`](DynObserver::predicted) needs the cross covariance of the step (an
    /// n × n product); when `false` it is given `None`.
    const CROSS: bool = false;

    /// After a prediction from `prior` to `predicted`, with `cross_t` = D_kᵀ = Cov(x_{k+1}, x_k)
    /// = F P_k when [`CROSS`](DynObserver::CROSS) is set.
    fn predicted(
        &mut self,
        prior: &DynEstimate,
        predicted: &DynEstimate,
        cross_t: Option<&Mat<f64>>,
    ) {
        let _ = (prior, predicted, cross_t);
    }

    /// After an accepted update from `prior` to `posterior`.
    fn updated(&mut self, prior: &DynEstimate, posterior: &DynEstimate) {
        let _ = (prior, posterior);
    }
}

/// The observer that observes nothing.
impl DynObserver for () {
    const OBSERVES: bool = false;
}

pub(crate) mod sealed {
    /// Only the crate's estimates are [`Smoothable`](super::Smoothable).
    pub trait Sealed {}
}

/// An estimate the RTS smoother revises: [`Estimate`] (fixed size, nalgebra) and
/// [`DynEstimate`] (dynamic size, faer). The record, the backward pass and its errors are
/// written once, in [`Record`]; each estimate gives the arithmetic of one epoch in its own
/// library. Sealed.
pub trait Smoothable: Clone + sealed::Sealed {
    /// The cross covariance of a step, D_kᵀ = Cov(x_{k+1}, x_k).
    type Cross: Clone + std::fmt::Debug + PartialEq;

    /// One epoch of the backward pass: the smoothed estimate at epoch k from the filtered
    /// estimate at k, the step's cross covariance, the predicted estimate at k + 1 and the
    /// smoothed one at k + 1 (see the [module documentation](self)).
    #[doc(hidden)]
    fn smoothed(
        filtered: &Self,
        cross_t: &Self::Cross,
        predicted: &Self,
        next: &Self,
    ) -> Result<Self>;
}

impl<const NX: usize> sealed::Sealed for Estimate<NX> {}

impl<const NX: usize> Smoothable for Estimate<NX> {
    type Cross = SMatrix<f64, NX, NX>;

    fn smoothed(
        filtered: &Self,
        cross_t: &SMatrix<f64, NX, NX>,
        predicted: &Self,
        next: &Self,
    ) -> Result<Self> {
        // ANCHOR: toolkit_rts
        let (xf, Pf) = (&filtered.x, &filtered.P);
        let (xp, Pp) = (&predicted.x, &predicted.P);
        let chol = Cholesky::new(*Pp).ok_or(Error::NotPositiveDefinite {
            what: "predicted covariance P⁻",
        })?;
        // Cᵀ = (P⁻)⁻¹ Dᵀ, P⁻ symmetric (Dᵀ = F P⁺ for the EKF and the KF).
        let Ct = chol.solve(cross_t);
        let C = Ct.transpose();
        let x = xf + C * (next.x - xp);
        let P = symmetrise(Pf + C * (next.P - Pp) * Ct);
        check_result(&x, "smoothed state")?;
        check_result(&P, "smoothed covariance")?;
        Ok(Estimate { x, P })
        // ANCHOR_END: toolkit_rts
    }
}

/// The record of a run for the RTS smoother: an [`Observer`] that keeps, at every prediction,
/// the estimate before it, the cross covariance of the step and the predicted estimate.
///
/// ```
/// use estimator_core::nalgebra::{matrix, vector};
/// use estimator_core::smoother::Recording;
/// use estimator_core::Kf;
///
/// let mut kf = Kf::with_observer(vector![0.0], matrix![1.0], Recording::new()).unwrap();
/// kf.predict(&matrix![1.0], &matrix![1.0]).unwrap();
/// kf.update(&matrix![1.0], &vector![2.0], &matrix![2.0]).unwrap();
/// let smoothed = kf.observer().smooth(kf.estimate()).unwrap();
/// assert!((smoothed[0].x[0] - 0.5).abs() < 1e-15); // the one-step case worked by hand
/// assert!((smoothed[0].P[(0, 0)] - 0.75).abs() < 1e-15);
/// ```
///
/// A scalar random walk x_{k+1} = x_k + w observed directly, with a gap in the measurements.
/// Smoothing the run shrinks the variance at every epoch but the last, where the filter already
/// had all the data.
///
/// ```
/// use approx::assert_relative_eq;
/// use estimator_core::nalgebra::{matrix, vector};
/// use estimator_core::smoother::Recording;
/// use estimator_core::Kf;
///
/// # fn main() -> estimator_core::Result<()> {
/// let (F, Q, H, R) = (matrix![1.0], matrix![0.1], matrix![1.0], matrix![1.0]);
/// let mut kf = Kf::with_observer(vector![0.0], matrix![10.0], Recording::new())?;
/// let readings = [0.3, 0.1, 0.4, f64::NAN, f64::NAN, 0.2, 0.5, 0.3];
/// for z in readings {
///     kf.predict(&F, &Q)?;
///     if z.is_finite() {
///         kf.update(&H, &vector![z], &R)?;
///     } // else a predict-only epoch
/// }
/// assert_eq!(kf.observer().epochs(), readings.len() + 1);
/// let filtered = kf.observer().filtered(kf.estimate());
/// let smoothed = kf.observer().smooth(kf.estimate())?;
/// for k in 0..readings.len() {
///     assert!(smoothed[k].P[(0, 0)] < filtered[k].P[(0, 0)]);
/// }
/// let last = readings.len();
/// assert_relative_eq!(smoothed[last].x, filtered[last].x);
/// assert_relative_eq!(smoothed[last].P, filtered[last].P);
/// # Ok(())
/// # }
/// ```
///
/// An [`Ekf`] run of a `#[model]`: a cart observed by its range to a beacon 2 m beside the
/// track, smoothed by the extended RTS smoother. The smoothed speed at the start, which the
/// filter knew only from its prior, is learned from the whole run.
///
/// ```
/// use approx::assert_relative_eq;
/// use estimator_core::nalgebra::{matrix, vector, Vector1};
/// use estimator_core::smoother::Recording;
/// use estimator_core::{model, Ekf, Process};
///
/// #[model]
/// mod cart {
///     pub struct State {
///         pub p: f64,
///         #[random_walk(std = 0.01)]
///         pub v: f64,
///     }
///
///     #[process]
///     pub fn step(x: &State, dt: f64) -> State {
///         State { p: x.p + x.v * dt, v: x.v }
///     }
///
///     #[measurement(std = 0.01)]
///     pub fn range(x: &State) -> f64 {
///         (x.p * x.p + 4.0).sqrt()
///     }
/// }
///
/// # fn main() -> estimator_core::Result<()> {
/// let (x0, P0) = (vector![1.0, 0.0], matrix![0.25, 0.0; 0.0, 1.0]);
/// let mut ekf = Ekf::with_observer(x0, P0, Recording::new())?;
/// let (params, noise) = (cart::StepParams { dt: 0.1 }, cart::Step.default_noise());
/// for k in 1..=50 {
///     ekf.predict(&cart::Step, &Default::default(), &params, &noise)?;
///     let p = 1.5 + 0.1 * k as f64; // the truth: 1 m/s from 1.5 m
///     ekf.update_default(&cart::Range, &Vector1::new((p * p + 4.0).sqrt()), &())?;
/// }
/// let record = ekf.observer();
/// let (filtered, smoothed) = (record.filtered(ekf.estimate()), record.smooth(ekf.estimate())?);
/// assert!((filtered[0].x[1] - 1.0).abs() > 0.9); // the prior's speed, 0
/// assert_relative_eq!(smoothed[0].x[1], 1.0, epsilon = 0.05);
/// assert!(smoothed[0].P[(1, 1)] < 1e-2 * filtered[0].P[(1, 1)]);
/// # Ok(())
/// # }
/// ```
pub type Recording<const NX: usize> = Record<Estimate<NX>>;

/// The record of a [`DynEkf`](crate::dynamic::DynEkf) run for the RTS smoother: the
/// [`DynObserver`] counterpart of [`Recording`], the same type over a [`DynEstimate`]
/// (`DynEkf::with_observer(x0, P0, DynRecording::new())?`, then
/// `ekf.observer().smooth(ekf.estimate())`).
pub type DynRecording = Record<DynEstimate>;

/// The record of a run for the RTS smoother, for either estimate ([`Recording`] for the
/// fixed-size filters, [`DynRecording`] for the dynamic-size one): at every prediction, the
/// estimate before it, the cross covariance of the step and the predicted estimate.
#[derive(Debug, Clone, PartialEq)]
pub struct Record<E: Smoothable> {
    steps: Vec<Step<E>>,
}

impl<E: Smoothable> Default for Record<E> {
    fn default() -> Self {
        Self::new()
    }
}

impl<E: Smoothable> Record<E> {
    /// An empty record.
    pub fn new() -> Self {
        Self { steps: Vec::new() }
    }

    /// An empty record with room for `steps` predictions before it reallocates.
    pub fn with_capacity(steps: usize) -> Self {
        Self {
            steps: Vec::with_capacity(steps),
        }
    }

    /// The number of epochs recorded: one more than the number of predictions.
    pub fn epochs(&self) -> usize {
        self.steps.len() + 1
    }

    /// The filtered estimates x̂_{k|k}, P_{k|k} at every epoch k = 0, …, N, `last` being the
    /// filter's estimate now.
    pub fn filtered(&self, last: &E) -> Vec<E> {
        filtered(&self.steps, last.clone())
    }

    /// The smoothed estimates x̂_{k|N}, P_{k|N} at every epoch k = 0, …, N, from `last`, the
    /// filter's estimate now (see the [module documentation](self) for the equations).
    ///
    /// Fails with [`Error::NotPositiveDefinite`] (`what` = `"predicted covariance P⁻"`) if a
    /// recorded predicted covariance is not positive definite (e.g. F singular with Q = 0), and
    /// with [`Error::NumericalFailure`] if a smoothed estimate comes out non-finite.
    pub fn smooth(&self, last: &E) -> Result<Vec<E>> {
        rts(&self.steps, last.clone())
    }

    /// Records a prediction (the one body of both observers' `predicted`).
    fn record(&mut self, prior: &E, predicted: &E, cross_t: Option<&E::Cross>) {
        if let Some(cross_t) = cross_t {
            self.steps.push(Step {
                filtered: prior.clone(),
                cross_t: cross_t.clone(),
                predicted: predicted.clone(),
            });
        }
    }
}

impl<const NX: usize> Observer<NX> for Recording<NX> {
    const CROSS: bool = true;

    fn predicted(
        &mut self,
        prior: &Estimate<NX>,
        predicted: &Estimate<NX>,
        cross_t: Option<&SMatrix<f64, NX, NX>>,
    ) {
        self.record(prior, predicted, cross_t);
    }
}

impl DynObserver for DynRecording {
    const CROSS: bool = true;

    fn predicted(
        &mut self,
        prior: &DynEstimate,
        predicted: &DynEstimate,
        cross_t: Option<&Mat<f64>>,
    ) {
        self.record(prior, predicted, cross_t);
    }
}

/// One recorded step, from epoch k to epoch k + 1.
#[derive(Debug, Clone, PartialEq)]
struct Step<E: Smoothable> {
    /// The filtered estimate at epoch k, just before the prediction.
    filtered: E,
    /// D_kᵀ = Cov(x_{k+1}, x_k): F_k P_k⁺ for the EKF and the KF.
    cross_t: E::Cross,
    /// The predicted estimate at epoch k + 1, just after the prediction.
    predicted: E,
}

/// A filter run recorded for smoothing: wraps an [`Ekf`] or a [`Kf`], forwards its predictions
/// and updates, and keeps what the backward pass of [`smooth`](Recorder::smooth) needs.
///
/// `Recorder<Ekf<NX>, NX>` and `Recorder<Kf<NX>, NX>` have the `predict` and `update` methods of
/// their filter, with the same arguments, checks and errors (on error nothing is recorded and
/// the filter is unchanged). Other kinds of update (sequential, gated, iterated) go through
/// [`update_with`](Recorder::update_with). Predictions must go through the recorder: the filter
/// itself is only lent out immutably ([`filter`](Recorder::filter)).
///
/// Deprecated: [`Recording`] does the same as the filter's [`Observer`], bit for bit, and needs
/// no forwarding: `Ekf::with_observer(x0, P0, Recording::new())` (or [`Kf::with_observer`]), the
/// filter's own `predict` and updates (any kind, [`Ekf::fuse`] included), then
/// `filter.observer().smooth(filter.estimate())` and `filter.observer().filtered(filter.estimate())`.
#[deprecated(
    since = "0.1.0",
    note = "use `Recording` as the filter's observer: `Ekf::with_observer(x0, P0, Recording::new())` (or `Kf::with_observer`), then `filter.observer().smooth(filter.estimate())`"
)]
#[derive(Debug, Clone, PartialEq)]
pub struct Recorder<Filt, const NX: usize> {
    filter: Filt,
    steps: Vec<Step<Estimate<NX>>>,
}

#[allow(deprecated)]
impl<Filt, const NX: usize> Recorder<Filt, NX> {
    /// Starts a record at the filter's current estimate, epoch 0.
    pub fn new(filter: Filt) -> Self {
        Self {
            filter,
            steps: Vec::new(),
        }
    }

    /// Starts a record with room for `steps` predictions before it reallocates.
    pub fn with_capacity(filter: Filt, steps: usize) -> Self {
        Self {
            filter,
            steps: Vec::with_capacity(steps),
        }
    }

    /// The filter, at the latest epoch.
    pub fn filter(&self) -> &Filt {
        &self.filter
    }

    /// Ends the record, returning the filter.
    pub fn into_filter(self) -> Filt {
        self.filter
    }

    /// The number of epochs recorded: one more than the number of predictions.
    pub fn epochs(&self) -> usize {
        self.steps.len() + 1
    }

    /// A measurement update of any kind, made by `update` on the filter at the current epoch
    /// (e.g. [`Ekf::fuse`] with a sequential, gated or iterated [`Update`](crate::Update)).
    /// Returns what `update` returns.
    ///
    /// `update` must not predict: a prediction made here is not recorded, and the smoother
    /// would silently treat the two epochs as one.
    pub fn update_with<T>(&mut self, update: impl FnOnce(&mut Filt) -> T) -> T {
        update(&mut self.filter)
    }
}

/// Reading the record, for any filter holding a Gaussian estimate.
#[allow(deprecated)]
impl<Filt: GaussianEstimate<NX>, const NX: usize> Recorder<Filt, NX> {
    /// The filtered estimates x̂_{k|k}, P_{k|k} at every epoch k = 0, …, N.
    pub fn filtered(&self) -> Vec<Estimate<NX>> {
        filtered(&self.steps, self.current())
    }

    /// The smoothed estimates x̂_{k|N}, P_{k|N} at every epoch k = 0, …, N (see the
    /// [module documentation](self) for the equations).
    ///
    /// Fails with [`Error::NotPositiveDefinite`] (`what` = `"predicted covariance P⁻"`) if a
    /// recorded predicted covariance is not positive definite (e.g. F singular with Q = 0), and
    /// with [`Error::NumericalFailure`] if a smoothed estimate comes out non-finite.
    pub fn smooth(&self) -> Result<Vec<Estimate<NX>>> {
        rts(&self.steps, self.current())
    }

    fn current(&self) -> Estimate<NX> {
        Estimate {
            x: *self.filter.state(),
            P: *self.filter.covariance(),
        }
    }

    fn push(&mut self, filtered: Estimate<NX>, F: SMatrix<f64, NX, NX>) {
        let predicted = self.current();
        let cross_t = F * filtered.P;
        self.steps.push(Step {
            filtered,
            cross_t,
            predicted,
        });
    }
}

#[allow(deprecated)]
impl<const NX: usize> Recorder<Ekf<NX>, NX> {
    /// [`Ekf::predict`], recorded: starts a new epoch.
    pub fn predict<M: Process<NX, NU>, const NU: usize>(
        &mut self,
        model: &M,
        u: &SVector<f64, NU>,
        params: &M::Params,
        noise: &ProcessNoise<NX, NU>,
    ) -> Result<()> {
        self.predict_by(|prior| kernel::predict(prior, model, u, params, QNoise::Diagonal(noise)))
    }

    /// [`Ekf::predict_with_q`], recorded: starts a new epoch.
    pub fn predict_with_q<M: Process<NX, NU>, const NU: usize>(
        &mut self,
        model: &M,
        u: &SVector<f64, NU>,
        params: &M::Params,
        Q: &SMatrix<f64, NX, NX>,
    ) -> Result<()> {
        self.predict_by(|prior| kernel::predict(prior, model, u, params, QNoise::Full(Q)))
    }

    fn predict_by(
        &mut self,
        predict: impl FnOnce(&Estimate<NX>) -> Result<kernel::Predicted<NX>>,
    ) -> Result<()> {
        let predicted = predict(&self.filter.est)?;
        let filtered = std::mem::replace(&mut self.filter.est, predicted.estimate);
        self.push(filtered, predicted.F);
        Ok(())
    }

    /// [`Ekf::update`] at the current epoch.
    pub fn update<M: Measurement<NX, NZ>, const NZ: usize>(
        &mut self,
        model: &M,
        z: &SVector<f64, NZ>,
        params: &M::Params,
        R: &SMatrix<f64, NZ, NZ>,
    ) -> Result<Innovation<NZ>> {
        self.filter.update(model, z, params, R)
    }

    /// [`Ekf::update_default`] at the current epoch.
    pub fn update_default<M: Measurement<NX, NZ>, const NZ: usize>(
        &mut self,
        model: &M,
        z: &SVector<f64, NZ>,
        params: &M::Params,
    ) -> Result<Innovation<NZ>> {
        self.filter.update_default(model, z, params)
    }
}

#[allow(deprecated)]
impl<const NX: usize> Recorder<Kf<NX>, NX> {
    /// [`Kf::predict`], recorded: starts a new epoch.
    pub fn predict(&mut self, F: &SMatrix<f64, NX, NX>, Q: &SMatrix<f64, NX, NX>) -> Result<()> {
        let filtered = self.current();
        self.filter.predict(F, Q)?;
        self.push(filtered, *F);
        Ok(())
    }

    /// [`Kf::predict_with_input`], recorded: starts a new epoch.
    pub fn predict_with_input<const NU: usize>(
        &mut self,
        F: &SMatrix<f64, NX, NX>,
        G: &SMatrix<f64, NX, NU>,
        u: &SVector<f64, NU>,
        Q: &SMatrix<f64, NX, NX>,
    ) -> Result<()> {
        let filtered = self.current();
        self.filter.predict_with_input(F, G, u, Q)?;
        self.push(filtered, *F);
        Ok(())
    }

    /// [`Kf::update`] at the current epoch.
    pub fn update<const NZ: usize>(
        &mut self,
        H: &SMatrix<f64, NZ, NX>,
        z: &SVector<f64, NZ>,
        R: &SMatrix<f64, NZ, NZ>,
    ) -> Result<Innovation<NZ>> {
        self.filter.update(H, z, R)
    }
}

/// The filtered estimates of every epoch: each step's, then the last.
fn filtered<E: Smoothable>(steps: &[Step<E>], last: E) -> Vec<E> {
    let mut out = Vec::with_capacity(steps.len() + 1);
    out.extend(steps.iter().map(|s| s.filtered.clone()));
    out.push(last);
    out
}

/// The backward pass of the RTS smoother, from the filtered estimate at the last epoch: one
/// [`Smoothable::smoothed`] per recorded step, last to first.
fn rts<E: Smoothable>(steps: &[Step<E>], last: E) -> Result<Vec<E>> {
    let mut out = Vec::with_capacity(steps.len() + 1);
    out.push(last);
    for step in steps.iter().rev() {
        let next = out.last().expect("the last epoch is pushed first");
        let smoothed = E::smoothed(&step.filtered, &step.cross_t, &step.predicted, next)?;
        out.push(smoothed);
    }
    out.reverse();
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;
    use nalgebra::{matrix, vector};

    /// Without measurements the smoother has nothing to revise: it returns the filter's run.
    #[test]
    fn predict_only_run_is_its_own_smoothing() {
        let F = matrix![1.0, 0.5; 0.0, 1.0];
        let Q = matrix![0.01, 0.02; 0.02, 0.08];
        let (x0, P0) = (vector![1.0, -2.0], matrix![2.0, 0.3; 0.3, 1.0]);
        let mut run = Kf::with_observer(x0, P0, Recording::new()).unwrap();
        for _ in 0..10 {
            run.predict(&F, &Q).unwrap();
        }
        let record = run.observer();
        let (f, s) = (
            record.filtered(run.estimate()),
            record.smooth(run.estimate()).unwrap(),
        );
        assert_eq!(s.len(), 11);
        for k in 0..11 {
            assert_relative_eq!(s[k].x, f[k].x, max_relative = 1e-12);
            assert_relative_eq!(s[k].P, f[k].P, max_relative = 1e-10);
        }
    }

    /// One step by hand: x⁺ = 0, P⁺ = 1; F = 1, Q = 1 gives P⁻ = 2; a reading z = 2 with R = 2
    /// gives x₁ = 1, P₁ = 1. Then C = 1/2, x_{0|1} = 0 + (1 − 0)/2 = 1/2 and
    /// P_{0|1} = 1 + (1 − 2)/4 = 3/4.
    #[test]
    fn one_step_by_hand() {
        let mut run = Kf::with_observer(vector![0.0], matrix![1.0], Recording::new()).unwrap();
        run.predict(&matrix![1.0], &matrix![1.0]).unwrap();
        run.update(&matrix![1.0], &vector![2.0], &matrix![2.0])
            .unwrap();
        let s = run.observer().smooth(run.estimate()).unwrap();
        assert_relative_eq!(s[1].x[0], 1.0, epsilon = 1e-15);
        assert_relative_eq!(s[1].P[(0, 0)], 1.0, epsilon = 1e-15);
        assert_relative_eq!(s[0].x[0], 0.5, epsilon = 1e-15);
        assert_relative_eq!(s[0].P[(0, 0)], 0.75, epsilon = 1e-15);
    }

    #[test]
    fn singular_predicted_covariance_is_an_error() {
        let mut run = Kf::with_observer(vector![1.0], matrix![1.0], Recording::new()).unwrap();
        run.predict(&matrix![1.0], &matrix![0.5]).unwrap();
        // F = 0 and Q = 0: the predicted covariance is 0.
        run.predict(&matrix![0.0], &matrix![0.0]).unwrap();
        assert_eq!(
            run.observer().smooth(run.estimate()),
            Err(Error::NotPositiveDefinite {
                what: "predicted covariance P⁻"
            })
        );
    }

    /// A failed prediction records nothing and leaves the filter as it was.
    #[test]
    fn failed_prediction_is_not_recorded() {
        let mut run = Kf::with_observer(vector![1.0], matrix![1.0], Recording::new()).unwrap();
        run.predict(&matrix![1.0], &matrix![0.5]).unwrap();
        let before = run.clone();
        assert!(run.predict(&matrix![f64::NAN], &matrix![0.5]).is_err());
        assert_eq!(run, before);
    }
}
