//! The one step kernel of the EKF: every prediction and every update of [`Ekf`](super::Ekf) goes through
//! [`predict`] and [`update`] here, and both are pure, (x, P) → (x′, P′).
//!
//! A prediction is linearise → propagate → check:
//! x⁻ = f(x, u), P⁻ = F P Fᵀ + Q, with Q given as a value ([`QNoise`]): the noise the model
//! declares, a diagonal [`ProcessNoise`] (Q = G diag(q_u) Gᵀ + diag(q_x)·dt), a full Q, or a
//! diagonal Q as its variances (added to the diagonal of P⁻ alone).
//!
//! An update is linearise → method → gate → commit:
//! - **linearise**: check z and R (given as a value, [`RNoise`]), evaluate h(x⁻) and H, and form
//!   the innovation ν = z − h(x⁻) through [`Measurement::residual`] (so an angle is wrapped);
//! - **method** ([`Method`]): the Joseph-form matrix update, sequential scalar fusion, or the
//!   iterated update;
//! - **gate**: with a [`Gate`], a measurement whose NIS at the prior exceeds the χ² quantile is
//!   rejected and the prior returned unchanged;
//! - **commit**: the caller stores the posterior (an [`Ekf`](super::Ekf) does so only on `Ok`).
//!
//! The named methods of [`Ekf`](super::Ekf) (`update`, `update_default`, `predict`, `predict_with_q`, and
//! the deprecated `update_sequential`, `update_gated` and `update_iterated`) are this kernel
//! with one choice of values each; [`Ekf::fuse`](super::Ekf::fuse) and [`Ekf::propagate`](super::Ekf::propagate) take the values
//! themselves.
#![allow(non_snake_case)]

use nalgebra::{Cholesky, SMatrix, SVector};

use super::numerics::{
    check_estimate, check_finite, check_noise_covariance, check_process_noise, check_result,
    check_sized_covariance, check_state, check_variances, joseph_update, joseph_update_in_place,
    symmetrise, symmetrise_mut, StructuredH,
};
use crate::error::{Error, Result};
use crate::gating::{Gate, Gated};
use crate::iterated::{self, IteratedOptions};
use crate::model::{Measurement, Process, ProcessNoise};
use crate::smoother::Observer;
use crate::Innovation;

/// A Gaussian estimate: the state x and its covariance P. Every fixed-size filter of the crate
/// holds one; [`DynEstimate`](crate::dynamic::DynEstimate) is its dynamic-size counterpart,
/// with the same methods, checks and errors (both are checked by one function).
///
/// The fields are public, for reading and for the pure step functions; [`new`](Estimate::new),
/// [`set_state`](Estimate::set_state) and [`set_covariance`](Estimate::set_covariance) keep the
/// invariants of a filter's estimate: x finite, P finite, symmetric (stored exactly so) and
/// positive definite.
///
/// # Example
///
/// ```
/// use estimator_core::nalgebra::{matrix, vector};
/// use estimator_core::{Error, Estimate};
///
/// let est = Estimate::new(vector![1.0, 2.0], matrix![4.0, 0.0; 0.0, 9.0]).unwrap();
/// assert_eq!(est.standard_deviations(), vector![2.0, 3.0]);
/// assert_eq!(
///     Estimate::new(vector![0.0, 0.0], matrix![1.0, 2.0; 2.0, 1.0]),
///     Err(Error::NotPositiveDefinite { what: "initial covariance P0" })
/// );
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct Estimate<const NX: usize> {
    /// The state estimate.
    pub x: SVector<f64, NX>,
    /// Its covariance (symmetric).
    pub P: SMatrix<f64, NX, NX>,
}

impl<const NX: usize> Estimate<NX> {
    /// The estimate x0, P0, checked as a filter's initial estimate.
    ///
    /// Fails if x0 or P0 holds a non-finite entry ([`Error::NonFinite`], `what` =
    /// `"initial state x0"` or `"initial covariance P0"`), if P0 is not symmetric (to a relative
    /// tolerance of 1e-9) or not positive definite. P0 is stored exactly symmetrised.
    pub fn new(x0: SVector<f64, NX>, P0: SMatrix<f64, NX, NX>) -> Result<Self> {
        let P = check_estimate(&x0, &P0, "initial state x0", "initial covariance P0")?;
        Ok(Self { x: x0, P })
    }

    /// The number of states, NX.
    pub fn dim(&self) -> usize {
        NX
    }

    /// The standard deviations of the state components, √diag(P).
    pub fn standard_deviations(&self) -> SVector<f64, NX> {
        self.P.diagonal().map(f64::sqrt)
    }

    /// Replaces the state (e.g. after an external reset). Fails on a non-finite entry.
    pub fn set_state(&mut self, x: SVector<f64, NX>) -> Result<()> {
        check_state(&x, NX, "state x")?;
        self.x = x;
        Ok(())
    }

    /// Replaces the covariance, with the checks of [`new`](Estimate::new) (`what` =
    /// `"covariance P"`).
    pub fn set_covariance(&mut self, P: SMatrix<f64, NX, NX>) -> Result<()> {
        self.P = check_sized_covariance(&P, NX, "covariance P")?;
        Ok(())
    }
}

/// The process noise of a prediction, as a value.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum QNoise<'a, const NX: usize, const NU: usize> {
    /// The noise the model declares ([`Process::default_noise`]).
    Declared,
    /// White noise on the inputs and random walks on states:
    /// Q = G diag(`input_variance`) Gᵀ + diag(`random_walk`) · dt.
    Diagonal(&'a ProcessNoise<NX, NU>),
    /// A full process noise covariance Q, added as given.
    Full(&'a SMatrix<f64, NX, NX>),
    /// A diagonal Q = diag(`variances`), added to P⁻'s diagonal as given (not scaled by the step
    /// length): the form of a Q that is diagonal, without the 15×15 (NX×NX) matrix, its
    /// symmetry check and its addition.
    Variances(&'a SVector<f64, NX>),
}

/// The measurement noise of an update, as a value.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum RNoise<'a, const NZ: usize> {
    /// The variances the model declares ([`Measurement::default_variance`]); an error if it
    /// declares none.
    Declared,
    /// R = diag(variances).
    Diagonal(&'a SVector<f64, NZ>),
    /// A full measurement noise covariance R.
    Full(&'a SMatrix<f64, NZ, NZ>),
}

/// How an update fuses the measurement.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub enum Method {
    /// All components at once: K = P Hᵀ S⁻¹ by a Cholesky solve, and the Joseph form
    /// P⁺ = (I − KH) P (I − KH)ᵀ + K R Kᵀ.
    #[default]
    Joseph,
    /// One scalar component at a time, for a diagonal R: no matrix inverse (the scalar fusion
    /// of PX4's EKF). Equal to `Joseph` up to rounding.
    Sequential,
    /// Re-linearise at the updated state until it settles ([`crate::iterated`]).
    Iterated(IteratedOptions),
}

/// The choices of one update: its noise, its method and an optional gate.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Update<'a, const NZ: usize> {
    /// The measurement noise R.
    pub noise: RNoise<'a, NZ>,
    /// How the measurement is fused.
    pub method: Method,
    /// Reject the measurement when its NIS at the prior exceeds the gate's χ² quantile.
    pub gate: Option<Gate>,
}

impl<const NZ: usize> Default for Update<'_, NZ> {
    fn default() -> Self {
        Self::declared()
    }
}

impl<'a, const NZ: usize> Update<'a, NZ> {
    /// The declared noise, the Joseph update, no gate.
    pub fn declared() -> Self {
        Self {
            noise: RNoise::Declared,
            method: Method::Joseph,
            gate: None,
        }
    }

    /// A full R, the Joseph update, no gate.
    pub fn with_r(R: &'a SMatrix<f64, NZ, NZ>) -> Self {
        Self {
            noise: RNoise::Full(R),
            ..Self::declared()
        }
    }

    /// R = diag(variances), the Joseph update, no gate.
    pub fn with_variances(variances: &'a SVector<f64, NZ>) -> Self {
        Self {
            noise: RNoise::Diagonal(variances),
            ..Self::declared()
        }
    }

    update_builders!();
}

/// The builders that [`Update`] and [`DynUpdate`](crate::dynamic::DynUpdate) share: the same
/// choices with another method, or with a gate.
macro_rules! update_builders {
    () => {
        /// The same choices with another method.
        pub fn method(self, method: crate::ekf::Method) -> Self {
            Self { method, ..self }
        }

        /// The same choices with a gate.
        pub fn gate(self, gate: crate::gating::Gate) -> Self {
            Self {
                gate: Some(gate),
                ..self
            }
        }
    };
}
pub(crate) use update_builders;

/// What an update did.
#[derive(Debug, Clone, PartialEq)]
pub struct UpdateReport<const NZ: usize> {
    /// The innovation at the prior: ν = z − h(x⁻), S = H P⁻ Hᵀ + R and the NIS.
    pub innovation: Innovation<NZ>,
    /// Whether the measurement was fused (always, without a gate).
    pub accepted: bool,
    /// The gate's threshold on the NIS, if there was a gate.
    pub threshold: Option<f64>,
    /// Linearisations made: 1 except for the iterated method.
    pub iterations: usize,
    /// Whether the iterated method met its tolerance (always true for the others).
    pub converged: bool,
    /// The iterated method's last step ‖x_{i+1} − x_i‖; `None` for the others.
    pub last_step: Option<f64>,
}

impl<const NZ: usize> UpdateReport<NZ> {
    /// The outcome as a [`Gated`] (an update without a gate is always accepted).
    pub fn into_gated(self) -> Gated<NZ> {
        match (self.accepted, self.threshold) {
            (false, Some(threshold)) => Gated::Rejected {
                innovation: self.innovation,
                threshold,
            },
            _ => Gated::Accepted(self.innovation),
        }
    }
}

/// A prediction: the predicted estimate and the process Jacobian F it used.
#[derive(Debug, Clone, PartialEq)]
pub struct Predicted<const NX: usize> {
    /// x⁻ and P⁻.
    pub estimate: Estimate<NX>,
    /// F = ∂f/∂x at the prior.
    pub F: SMatrix<f64, NX, NX>,
}

/// The prediction x⁻ = f(x, u), P⁻ = F P Fᵀ + Q, from the prior alone (pure).
///
/// Fails if u or the noise is non-finite, a variance is negative, Q is not symmetric, a random
/// walk is given for a model without a step length, or the model's value or Jacobians come out
/// non-finite.
pub fn predict<M: Process<NX, NU>, const NX: usize, const NU: usize>(
    prior: &Estimate<NX>,
    model: &M,
    u: &SVector<f64, NU>,
    params: &M::Params,
    noise: QNoise<'_, NX, NU>,
) -> Result<Predicted<NX>> {
    predict_parts(prior, model, u, params, noise).map(|(estimate, F)| Predicted { estimate, F })
}

/// [`predict`] as a pair (x⁻ and P⁻, F), inlined into the filters so that nothing is copied
/// that the caller does not use.
#[inline(always)]
pub(crate) fn predict_parts<M: Process<NX, NU>, const NX: usize, const NU: usize>(
    prior: &Estimate<NX>,
    model: &M,
    u: &SVector<f64, NU>,
    params: &M::Params,
    noise: QNoise<'_, NX, NU>,
) -> Result<(Estimate<NX>, SMatrix<f64, NX, NX>)> {
    let (x, P, F) = predict_unsymmetrised(prior, model, u, params, noise)?;
    Ok((
        Estimate {
            x,
            P: symmetrise(P),
        },
        F,
    ))
}

/// The checked prediction before the last step: x⁻, F P Fᵀ + Q (checked finite, not yet
/// symmetrised: the caller symmetrises it where it stores it) and F. Inlined, so that a caller
/// that stores P⁻ in place copies it once, and one that does not use F never copies it.
#[inline(always)]
pub(crate) fn predict_unsymmetrised<M: Process<NX, NU>, const NX: usize, const NU: usize>(
    prior: &Estimate<NX>,
    model: &M,
    u: &SVector<f64, NU>,
    params: &M::Params,
    noise: QNoise<'_, NX, NU>,
) -> Result<(SVector<f64, NX>, SMatrix<f64, NX, NX>, SMatrix<f64, NX, NX>)> {
    match noise {
        QNoise::Declared => predict_diagonal(prior, model, u, params, &model.default_noise()),
        QNoise::Diagonal(noise) => predict_diagonal(prior, model, u, params, noise),
        QNoise::Full(Q) => {
            check_finite(u, "input u")?;
            check_noise_covariance(Q, "process noise Q")?;
            predict_added(prior, model, u, params, |P| *P += Q)
        }
        QNoise::Variances(q) => {
            check_finite(u, "input u")?;
            check_variances(q, "process noise variance")?;
            predict_added(prior, model, u, params, |P| {
                for i in 0..NX {
                    P[(i, i)] += q[i];
                }
            })
        }
    }
}

/// x⁻ = f(x, u) and F P Fᵀ with a checked Q added by `add_q`, for a Q given as a value (u and Q
/// checked by the caller).
#[inline(always)]
fn predict_added<M: Process<NX, NU>, const NX: usize, const NU: usize>(
    prior: &Estimate<NX>,
    model: &M,
    u: &SVector<f64, NU>,
    params: &M::Params,
    add_q: impl FnOnce(&mut SMatrix<f64, NX, NX>),
) -> Result<(SVector<f64, NX>, SMatrix<f64, NX, NX>, SMatrix<f64, NX, NX>)> {
    let t = model.transition(&prior.x, u, params);
    check_result(&t.x, "predicted state f(x, u)")?;
    check_result(&t.F, "process Jacobian F")?;
    let mut P = model.propagate_covariance(&t.F, &prior.P);
    add_q(&mut P);
    // x⁻ = f(x, u) is checked above; P⁻ is checked here, before its symmetrisation, as
    // `finish_prediction` does.
    check_result(&P, "predicted covariance")?;
    Ok((t.x, P, t.F))
}

#[inline(always)]
fn predict_diagonal<M: Process<NX, NU>, const NX: usize, const NU: usize>(
    prior: &Estimate<NX>,
    model: &M,
    u: &SVector<f64, NU>,
    params: &M::Params,
    noise: &ProcessNoise<NX, NU>,
) -> Result<(SVector<f64, NX>, SMatrix<f64, NX, NX>, SMatrix<f64, NX, NX>)> {
    let random_walk = check_process_noise(model, u, params, noise)?;
    let t = model.transition(&prior.x, u, params);
    check_result(&t.x, "predicted state f(x, u)")?;
    check_result(&t.F, "process Jacobian F")?;
    check_result(&t.G, "input Jacobian G")?;
    let mut P = model.propagate_covariance(&t.F, &prior.P)
        + model.input_noise_covariance(&t.G, &noise.input_variance);
    if let Some(Qrw) = random_walk {
        P += Qrw;
    }
    check_result(&P, "predicted covariance")?;
    Ok((t.x, P, t.F))
}

/// R resolved from an [`RNoise`] and checked: a full R as given (not copied), or built from
/// variances.
enum ResolvedR<'a, const NZ: usize> {
    Given(&'a SMatrix<f64, NZ, NZ>),
    Variances(SVector<f64, NZ>, SMatrix<f64, NZ, NZ>),
}

impl<const NZ: usize> ResolvedR<'_, NZ> {
    /// The full R.
    fn full(&self) -> &SMatrix<f64, NZ, NZ> {
        match self {
            ResolvedR::Given(R) => R,
            ResolvedR::Variances(_, R) => R,
        }
    }

    /// The diagonal of R, if R is diagonal.
    fn diagonal(&self) -> Option<SVector<f64, NZ>> {
        match self {
            ResolvedR::Given(R) => {
                let diagonal = (0..NZ).all(|j| (0..NZ).all(|i| i == j || R[(i, j)] == 0.0));
                diagonal.then(|| R.diagonal())
            }
            ResolvedR::Variances(r, _) => Some(*r),
        }
    }
}

#[inline(always)]
fn resolve_r<'a, M: Measurement<NX, NZ>, const NX: usize, const NZ: usize>(
    model: &M,
    noise: RNoise<'a, NZ>,
) -> Result<ResolvedR<'a, NZ>> {
    match noise {
        RNoise::Declared => {
            let r = model.default_variance().ok_or(Error::InvalidArgument {
                what: "measurement noise",
                reason: "the model declares no default variance; pass R to `update`",
            })?;
            let R = SMatrix::from_diagonal(&r);
            check_noise_covariance(&R, "measurement noise R")?;
            Ok(ResolvedR::Variances(r, R))
        }
        RNoise::Diagonal(r) => {
            check_variances(r, "measurement noise variance")?;
            Ok(ResolvedR::Variances(*r, SMatrix::from_diagonal(r)))
        }
        RNoise::Full(R) => {
            check_noise_covariance(R, "measurement noise R")?;
            Ok(ResolvedR::Given(R))
        }
    }
}

/// The update of the prior by the measurement z (pure): linearise → method → gate.
///
/// Returns the posterior (the prior itself when the gate rejects the measurement) and what the
/// update did. Fails if z or R is non-finite or invalid, the model declares no noise for
/// [`RNoise::Declared`], R is not diagonal for [`Method::Sequential`], h(x) or H come out
/// non-finite, or S is not positive definite.
pub fn update<M: Measurement<NX, NZ>, const NX: usize, const NZ: usize>(
    prior: &Estimate<NX>,
    model: &M,
    z: &SVector<f64, NZ>,
    params: &M::Params,
    options: &Update<'_, NZ>,
) -> Result<(Estimate<NX>, UpdateReport<NZ>)> {
    let mut estimate = prior.clone();
    let report = update_into(&mut estimate, &mut (), model, z, params, options)?;
    Ok((estimate, report))
}

/// [`update`] in place: linearise → method → gate → commit. The estimate is written, and the
/// observer told, only when the update succeeds and the gate accepts it; on error or
/// rejection `estimate` is untouched. Inlined into the filters, so the posterior is built
/// where it is stored.
#[inline(always)]
pub(crate) fn update_into<M, Obs, const NX: usize, const NZ: usize>(
    estimate: &mut Estimate<NX>,
    observer: &mut Obs,
    model: &M,
    z: &SVector<f64, NZ>,
    params: &M::Params,
    options: &Update<'_, NZ>,
) -> Result<UpdateReport<NZ>>
where
    M: Measurement<NX, NZ>,
    Obs: Observer<NX>,
{
    // Linearise.
    check_finite(z, "measurement z")?;
    let R = resolve_r(model, options.noise)?;
    let threshold = options.gate.map(|g| g.threshold(NZ)).transpose()?;
    let o = model.observe(&estimate.x, params);
    check_result(&o.z, "predicted measurement h(x)")?;
    check_result(&o.H, "measurement Jacobian H")?;
    let nu = model.residual(z, &o.z);
    // Gate and commit.
    let commit = |estimate: &mut Estimate<NX>,
                  observer: &mut Obs,
                  x: &SVector<f64, NX>,
                  P: &SMatrix<f64, NX, NX>,
                  innovation: Innovation<NZ>,
                  iterations: usize,
                  converged: bool,
                  last_step: Option<f64>| {
        let accepted = threshold.is_none_or(|t| innovation.nis <= t);
        if accepted {
            if Obs::OBSERVES {
                let posterior = Estimate { x: *x, P: *P };
                observer.updated(estimate, &posterior);
                *estimate = posterior;
            } else {
                estimate.x = *x;
                estimate.P = *P;
            }
        }
        UpdateReport {
            innovation,
            accepted,
            threshold,
            iterations,
            converged,
            last_step,
        }
    };
    // Method.
    Ok(match options.method {
        // The common case: no gate and no observer, so the posterior is stored whenever the
        // update succeeds, and written in place.
        Method::Joseph if threshold.is_none() && !Obs::OBSERVES => {
            let innovation = joseph_update_in_place(
                &StructuredH(model),
                &mut estimate.x,
                &mut estimate.P,
                nu,
                &o.H,
                R.full(),
            )?;
            UpdateReport {
                innovation,
                accepted: true,
                threshold: None,
                iterations: 1,
                converged: true,
                last_step: None,
            }
        }
        Method::Joseph => {
            let (x, P, innovation) = joseph_update(
                &StructuredH(model),
                &estimate.x,
                &estimate.P,
                nu,
                &o.H,
                R.full(),
            )?;
            commit(estimate, observer, &x, &P, innovation, 1, true, None)
        }
        Method::Sequential => {
            let r = R.diagonal().ok_or(Error::InvalidArgument {
                what: "measurement noise R",
                reason: "sequential fusion needs a diagonal R",
            })?;
            let (x, P, innovation) = sequential(model, estimate, nu, &o.H, &r)?;
            commit(estimate, observer, &x, &P, innovation, 1, true, None)
        }
        Method::Iterated(opts) => {
            let it = iterated::iterate(model, z, params, estimate, &o, nu, R.full(), &opts)?;
            let Estimate { x, P } = it.posterior;
            commit(
                estimate,
                observer,
                &x,
                &P,
                it.innovation,
                it.iterations,
                it.converged,
                Some(it.last_step),
            )
        }
    })
}

/// Sequential scalar fusion with R = diag(`r`), linearised once at the prior.
///
/// Component i is fused with the innovation ν_i − H_i (x − x⁻), x being the estimate after
/// components 0..i, its scalar variance s_i = H_i P Hᵢᵀ + r_i and gain K = P Hᵢᵀ / s_i,
/// followed by a scalar Joseph update. The returned innovation is that of the whole
/// measurement at the prior (full ν, S = H P⁻ Hᵀ + R and NIS), as the matrix update returns.
#[inline(always)]
fn sequential<M: Measurement<NX, NZ>, const NX: usize, const NZ: usize>(
    model: &M,
    prior: &Estimate<NX>,
    nu: SVector<f64, NZ>,
    H: &SMatrix<f64, NZ, NX>,
    r_diag: &SVector<f64, NZ>,
) -> Result<(SVector<f64, NX>, SMatrix<f64, NX, NX>, Innovation<NZ>)> {
    // The innovation of the whole measurement at the prior, as `update` reports it.
    let S = symmetrise(model.h_mul(H, &model.mul_ht(&prior.P, H)) + SMatrix::from_diagonal(r_diag));
    check_result(&S, "innovation covariance S")?;
    let cholS = Cholesky::new(S).ok_or(Error::NotPositiveDefinite {
        what: "innovation covariance S",
    })?;
    let nis = nu.dot(&cholS.solve(&nu));

    let x_prior = prior.x;
    let mut x = prior.x;
    let mut P = prior.P;
    for i in 0..NZ {
        let h = H.row(i).into_owned();
        let r = r_diag[i];
        let PHt = P * h.transpose();
        let s = (h * PHt)[0] + r;
        if s.is_nan() || s <= 0.0 {
            return Err(Error::NotPositiveDefinite {
                what: "innovation covariance S",
            });
        }
        let K = PHt / s;
        let nu_i = nu[i] - (h * (x - x_prior))[0];
        x += K * nu_i;
        // Joseph form with A = I − K h: A P = P − K (h P), (A P) Aᵀ = A P − (A P hᵀ) Kᵀ.
        let AP = P - K * PHt.transpose();
        let APAt = AP - (AP * h.transpose()) * K.transpose();
        // Symmetrised in place, where it is stored: `symmetrise` by value, whose body (the
        // `Covariance` method) is not inlined in this loop, copied P in and out of each call
        // (about 490 more instructions on the INS15 sequential update).
        P = APAt + K * K.transpose() * r;
        symmetrise_mut(&mut P);
    }
    check_result(&x, "updated state")?;
    check_result(&P, "updated covariance")?;
    Ok((x, P, Innovation { nu, S, nis }))
}
