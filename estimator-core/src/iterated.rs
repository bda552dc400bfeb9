//! The iterated EKF update: re-linearise the measurement about the updated state.
//!
//! The EKF update linearises h at the prior x⁻. When h is strongly nonlinear over the spread of
//! the prior, the posterior lands where that linearisation is poor; the iterated update
//! linearises again at the new estimate and repeats. With H_i = ∂h/∂x at the iterate x_i
//! (x_0 = x⁻):
//!
//! nu_i = z − h(x_i) − H_i (x⁻ − x_i), S_i = H_i P⁻ H_iᵀ + R, K_i = P⁻ H_iᵀ S_i⁻¹,
//! x_{i+1} = x⁻ + K_i nu_i,
//!
//! until ‖x_{i+1} − x_i‖ ≤ `tol` · (1 + ‖x_{i+1}‖) or `max_iter` linearisations have been made.
//! The covariance is the Joseph form with the last K_i and H_i. This is Gauss–Newton on
//! ‖z − h(x)‖²_R⁻¹ + ‖x − x⁻‖²_P⁻⁻¹, the prior acting as a pseudo-measurement (Bell and Cathey,
//! 1993): the iterates, the stopping rule and the iteration count are those of
//! [`crate::lsq::gauss_newton`] started at x⁻. One iteration is the plain [`Ekf::update`].
//!
//! # Example
//!
//! Through [`Ekf::fuse`] with [`Method::Iterated`], the form to use. A range r = ‖p‖ to a
//! beacon at the origin, measured to σ = 1 mm, from a prior whose range is 0.74 m too long
//! and whose uncertainty is larger across the range than along it. The plain update,
//! linearised at the prior, misses the measured range by almost 9σ; the iterated update meets
//! it.
//!
//! ```
//! use estimator_core::iterated::IteratedOptions;
//! use estimator_core::nalgebra::{matrix, vector, SMatrix, SVector};
//! use estimator_core::{Ekf, Measurement, Method, Observation, Update};
//! # use estimator_core::symbolic::SymbolicFunction;
//!
//! struct Range;
//! impl Measurement<2, 1> for Range {
//!     type Params = ();
//!     const NAME: &'static str = "range";
//!     fn observe(&self, x: &SVector<f64, 2>, _: &()) -> Observation<2, 1> {
//!         let r = x.norm();
//!         Observation { z: vector![r], H: matrix![x[0] / r, x[1] / r] }
//!     }
//! #   fn value(&self, x: &SVector<f64, 2>, _: &()) -> SVector<f64, 1> { vector![x.norm()] }
//! #   fn h_mul<const C: usize>(&self, H: &SMatrix<f64, 1, 2>, M: &SMatrix<f64, 2, C>) -> SMatrix<f64, 1, C> { H * M }
//! #   fn mul_ht<const C: usize>(&self, M: &SMatrix<f64, C, 2>, H: &SMatrix<f64, 1, 2>) -> SMatrix<f64, C, 1> { M * H.transpose() }
//! #   fn default_variance(&self) -> Option<SVector<f64, 1>> { None }
//! #   fn symbolic(&self) -> &'static SymbolicFunction { unimplemented!() }
//! }
//!
//! # fn main() -> estimator_core::Result<()> {
//! let prior = Ekf::new(vector![1.0, 2.0], matrix![0.5, 0.0; 0.0, 1.0])?;
//! let (z, R) = (vector![1.5], matrix![1e-6]);
//! let mut iterated = prior.clone();
//! let update = Update::with_r(&R).method(Method::Iterated(IteratedOptions::default()));
//! let result = iterated.fuse(&Range, &z, &(), &update)?;
//! assert!(result.converged && result.iterations > 2);
//! assert!((iterated.state().norm() - 1.5).abs() < 1e-5);
//! let mut plain = prior.clone();
//! let innovation = plain.update(&Range, &z, &(), &R)?;
//! assert!((plain.state().norm() - 1.5).abs() > 8e-3);
//! // Both report the innovation at the prior.
//! assert_eq!(result.innovation, innovation);
//! # Ok(())
//! # }
//! ```
#![allow(non_snake_case)]

use nalgebra::{Cholesky, SMatrix, SVector};

use crate::ekf::kernel::{Estimate, Method, Update};
use crate::ekf::{check_result, joseph_update, symmetrise, Innovation, StructuredH};
use crate::error::{Error, Result};
use crate::model::{Measurement, Observation};
use crate::smoother::Observer;
use crate::Ekf;

/// Stopping rule of the iterated update, [`Method::Iterated`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IteratedOptions {
    /// Maximum number of linearisations, at least 1. With 1 the update is the plain EKF update.
    pub max_iter: usize,
    /// Converged when the step satisfies ‖x_{i+1} − x_i‖ ≤ `tol` · (1 + ‖x_{i+1}‖), the rule of
    /// [`crate::lsq::GaussNewtonOptions`]. Finite and nonnegative.
    pub tol: f64,
    /// What to do when `max_iter` linearisations do not reach `tol`: with `false`, keep the last
    /// iterate and report [`UpdateReport::converged`](crate::ekf::UpdateReport::converged) = `false`; with `true`, fail with
    /// [`Error::NotConverged`] and leave the filter unchanged.
    pub require_convergence: bool,
}

impl IteratedOptions {
    /// Fails with [`Error::InvalidArgument`] if `max_iter` is 0 or `tol` is not finite and
    /// nonnegative; the one check of both iterated updates (fixed and dynamic size).
    pub(crate) fn validate(&self) -> Result<()> {
        if self.max_iter == 0 {
            return Err(Error::InvalidArgument {
                what: "max_iter",
                reason: "must be at least 1",
            });
        }
        if !(self.tol.is_finite() && self.tol >= 0.0) {
            return Err(Error::InvalidArgument {
                what: "tol",
                reason: "must be finite and nonnegative",
            });
        }
        Ok(())
    }

    /// The stopping rule: a step of norm `step` to an iterate of norm `norm` has settled when
    /// `step` ≤ `tol` · (1 + `norm`).
    pub(crate) fn settled(&self, step: f64, norm: f64) -> bool {
        step <= self.tol * (1.0 + norm)
    }

    /// The outcome of the iterations: [`Error::NotConverged`] if they did not converge and
    /// convergence is required.
    pub(crate) fn accept(&self, converged: bool, iterations: usize, last_step: f64) -> Result<()> {
        if !converged && self.require_convergence {
            return Err(Error::NotConverged {
                iterations,
                last_step,
            });
        }
        Ok(())
    }
}

impl Default for IteratedOptions {
    /// 20 linearisations, `tol` = 1e-10, `require_convergence` = `false`.
    fn default() -> Self {
        Self {
            max_iter: 20,
            tol: 1e-10,
            require_convergence: false,
        }
    }
}

/// The outcome of [`Ekf::update_iterated`] (the [`UpdateReport`](crate::ekf::UpdateReport) of
/// [`Ekf::fuse`] holds the same).
///
/// Deprecated with [`Ekf::update_iterated`]: [`Ekf::fuse`] returns an
/// [`UpdateReport`](crate::ekf::UpdateReport), with the same four fields.
#[deprecated(
    since = "0.1.0",
    note = "the result of the deprecated `Ekf::update_iterated`; `Ekf::fuse` returns an `UpdateReport` with `innovation`, `iterations`, `converged` and `last_step`"
)]
#[derive(Debug, Clone, PartialEq)]
pub struct IteratedUpdate<const NZ: usize> {
    /// The innovation at the prior, as [`Ekf::update`] returns it: nu = z − h(x⁻),
    /// S = H P⁻ Hᵀ + R with H at x⁻, and the NIS.
    pub innovation: Innovation<NZ>,
    /// Number of linearisations made (1 ≤ `iterations` ≤ `max_iter`).
    pub iterations: usize,
    /// Whether the last step was within the tolerance. When `false` (only possible with
    /// `require_convergence` = `false`) the filter holds the last iterate, which need not be
    /// the minimiser.
    pub converged: bool,
    /// Size ‖x_{i+1} − x_i‖ of the last step.
    pub last_step: f64,
}

#[allow(deprecated)]
impl<const NX: usize, O: Observer<NX>> Ekf<NX, O> {
    /// Fuses the measurement z with noise covariance R by the iterated EKF update (see the
    /// [module documentation](crate::iterated)).
    ///
    /// Fails as [`update`](Ekf::update) does — also when h(x), H or S go wrong at a later
    /// iterate — and with [`Error::InvalidArgument`] on bad options, and (if
    /// `options.require_convergence`) with [`Error::NotConverged`]. On error the filter is
    /// unchanged.
    ///
    /// Deprecated: it is [`fuse`](Ekf::fuse) with one choice, bit for bit:
    /// `ekf.fuse(model, z, params, &Update::with_r(R).method(Method::Iterated(*options)))`,
    /// whose [`UpdateReport`](crate::ekf::UpdateReport) holds the innovation, the iterations,
    /// `converged` and `last_step`; the [module example](crate::iterated) shows it.
    #[deprecated(
        since = "0.1.0",
        note = "use `Ekf::fuse(model, z, params, &Update::with_r(R).method(Method::Iterated(*options)))`; its `UpdateReport` has `innovation`, `iterations`, `converged` and `last_step`"
    )]
    pub fn update_iterated<M: Measurement<NX, NZ>, const NZ: usize>(
        &mut self,
        model: &M,
        z: &SVector<f64, NZ>,
        params: &M::Params,
        R: &SMatrix<f64, NZ, NZ>,
        options: &IteratedOptions,
    ) -> Result<IteratedUpdate<NZ>> {
        let update = Update::with_r(R).method(Method::Iterated(*options));
        let report = self.fuse(model, z, params, &update)?;
        Ok(IteratedUpdate {
            innovation: report.innovation,
            iterations: report.iterations,
            converged: report.converged,
            last_step: report.last_step.unwrap_or(0.0),
        })
    }
}

/// What [`iterate`] found: the posterior of the last linearisation and how it got there.
pub(crate) struct Iterated<const NX: usize, const NZ: usize> {
    pub(crate) posterior: Estimate<NX>,
    pub(crate) innovation: Innovation<NZ>,
    pub(crate) iterations: usize,
    pub(crate) converged: bool,
    pub(crate) last_step: f64,
}

/// The iterated update of the step kernel ([`crate::ekf::kernel`]), from the first
/// linearisation `o` at the prior and its innovation `nu0`. Pure: the prior is not touched.
#[allow(clippy::too_many_arguments)]
pub(crate) fn iterate<M: Measurement<NX, NZ>, const NX: usize, const NZ: usize>(
    model: &M,
    z: &SVector<f64, NZ>,
    params: &M::Params,
    prior: &Estimate<NX>,
    o: &Observation<NX, NZ>,
    nu0: SVector<f64, NZ>,
    R: &SMatrix<f64, NZ, NZ>,
    options: &IteratedOptions,
) -> Result<Iterated<NX, NZ>> {
    options.validate()?;
    let ops = StructuredH(model);
    let (x_prior, P) = (prior.x, prior.P);

    let mut x_i = x_prior;
    let mut first: Option<Innovation<NZ>> = None;
    let mut iterations = 0;
    let mut converged = false;
    let mut last_step = f64::INFINITY;
    let (mut H, mut nu) = (o.H, nu0);
    // ANCHOR: toolkit_iterated_loop
    while iterations < options.max_iter {
        iterations += 1;
        if iterations > 1 {
            let o = model.observe(&x_i, params);
            check_result(&o.z, "predicted measurement h(x)")?;
            check_result(&o.H, "measurement Jacobian H")?;
            H = o.H;
            // nu_i = z − h(x_i) − H_i (x⁻ − x_i); at x_0 = x⁻ it is z − h(x⁻), given.
            nu = model.residual(z, &o.z) - model.h_mul(&H, &(x_prior - x_i));
        }
        check_result(&nu, "innovation nu")?;
        // The gain step alone; the covariance is formed once, after the last step.
        let PHt = model.mul_ht(&P, &H);
        let S = symmetrise(model.h_mul(&H, &PHt) + R);
        check_result(&S, "innovation covariance S")?;
        let cholS = Cholesky::new(S).ok_or(Error::NotPositiveDefinite {
            what: "innovation covariance S",
        })?;
        let x_next = x_prior + PHt * cholS.solve(&nu);
        check_result(&x_next, "iterated state")?;
        if first.is_none() {
            let nis = nu.dot(&cholS.solve(&nu));
            check_result(&nis, "normalised innovation squared")?;
            first = Some(Innovation { nu, S, nis });
        }
        last_step = (x_next - x_i).norm();
        x_i = x_next;
        if options.settled(last_step, x_i.norm()) {
            converged = true;
            break;
        }
    }
    // ANCHOR_END: toolkit_iterated_loop
    options.accept(converged, iterations, last_step)?;
    // The posterior of the last linearisation: x⁻ + K nu (= x_i) and its Joseph covariance.
    let (x, P, _) = joseph_update(&ops, &x_prior, &P, nu, &H, R)?;
    let innovation = first.ok_or(Error::NumericalFailure {
        what: "iterated update",
    })?;
    Ok(Iterated {
        posterior: Estimate { x, P },
        innovation,
        iterations,
        converged,
        last_step,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::Observation;
    use crate::symbolic::SymbolicFunction;
    use approx::assert_relative_eq;
    use nalgebra::{matrix, vector};

    /// z = x², a scalar: the minimiser of (z − x²)²/r + (x − x⁻)²/p solves a cubic.
    struct Square;

    impl Measurement<1, 1> for Square {
        type Params = ();
        const NAME: &'static str = "square";
        fn value(&self, x: &SVector<f64, 1>, _: &()) -> SVector<f64, 1> {
            vector![x[0] * x[0]]
        }
        fn observe(&self, x: &SVector<f64, 1>, _: &()) -> Observation<1, 1> {
            Observation {
                z: vector![x[0] * x[0]],
                H: matrix![2.0 * x[0]],
            }
        }
        fn h_mul<const C: usize>(
            &self,
            H: &SMatrix<f64, 1, 1>,
            M: &SMatrix<f64, 1, C>,
        ) -> SMatrix<f64, 1, C> {
            H * M
        }
        fn mul_ht<const C: usize>(
            &self,
            M: &SMatrix<f64, C, 1>,
            H: &SMatrix<f64, 1, 1>,
        ) -> SMatrix<f64, C, 1> {
            M * H.transpose()
        }
        fn default_variance(&self) -> Option<SVector<f64, 1>> {
            None
        }
        fn symbolic(&self) -> &'static SymbolicFunction {
            unimplemented!("the filters never ask for the symbolic form")
        }
    }

    /// The converged iterate is a stationary point of the cost:
    /// 2x (z − x²)/r = (x − x⁻)/p (the gradient of the MAP cost vanishes).
    #[test]
    fn converged_iterate_zeroes_the_gradient_of_the_map_cost() {
        let (xp, p, z, r) = (1.5, 0.5, 4.0, 0.01);
        let mut ekf = Ekf::new(vector![xp], matrix![p]).unwrap();
        let out = ekf
            .fuse(
                &Square,
                &vector![z],
                &(),
                &Update::with_r(&matrix![r]).method(Method::Iterated(Default::default())),
            )
            .unwrap();
        assert!(out.converged);
        let x = ekf.state()[0];
        let gradient = -2.0 * x * (z - x * x) / r + (x - xp) / p;
        assert!(gradient.abs() < 1e-8, "gradient {gradient} at x = {x}");
        // And the covariance is (1/p + H²/r)⁻¹ with H = 2x at the last linearisation, which
        // agrees with H at x to the tolerance.
        let H = 2.0 * x;
        assert_relative_eq!(
            ekf.covariance()[(0, 0)],
            1.0 / (1.0 / p + H * H / r),
            max_relative = 1e-8
        );
    }

    #[test]
    fn non_convergence_is_reported_or_refused() {
        let prior = Ekf::new(vector![1.5], matrix![0.5]).unwrap();
        let opts = IteratedOptions {
            max_iter: 2,
            tol: 1e-14,
            require_convergence: false,
        };
        let mut a = prior.clone();
        let out = a
            .fuse(
                &Square,
                &vector![4.0],
                &(),
                &Update::with_r(&matrix![0.01]).method(Method::Iterated(opts)),
            )
            .unwrap();
        assert!(!out.converged);
        assert_eq!(out.iterations, 2);
        assert!(out.last_step.unwrap() > 0.0);
        assert_ne!(a, prior);

        let mut b = prior.clone();
        let strict = IteratedOptions {
            require_convergence: true,
            ..opts
        };
        assert!(matches!(
            b.fuse(
                &Square,
                &vector![4.0],
                &(),
                &Update::with_r(&matrix![0.01]).method(Method::Iterated(strict))
            ),
            Err(Error::NotConverged { iterations: 2, .. })
        ));
        assert_eq!(b, prior);
    }

    #[test]
    fn bad_input_is_refused_without_touching_the_filter() {
        let prior = Ekf::new(vector![1.5], matrix![0.5]).unwrap();
        let mut ekf = prior.clone();
        let zero = IteratedOptions {
            max_iter: 0,
            ..Default::default()
        };
        assert!(matches!(
            ekf.fuse(
                &Square,
                &vector![4.0],
                &(),
                &Update::with_r(&matrix![0.01]).method(Method::Iterated(zero))
            ),
            Err(Error::InvalidArgument {
                what: "max_iter",
                ..
            })
        ));
        assert!(matches!(
            ekf.fuse(
                &Square,
                &vector![f64::NAN],
                &(),
                &Update::with_r(&matrix![0.01]).method(Method::Iterated(Default::default()))
            ),
            Err(Error::NonFinite { .. })
        ));
        // A negative R (it would make S negative at the prior) is refused.
        assert_eq!(
            ekf.fuse(
                &Square,
                &vector![4.0],
                &(),
                &Update::with_r(&matrix![-100.0]).method(Method::Iterated(Default::default()))
            ),
            Err(Error::InvalidArgument {
                what: "measurement noise R",
                reason: "has a negative variance on its diagonal"
            })
        );
        assert_eq!(ekf, prior);
    }
}
