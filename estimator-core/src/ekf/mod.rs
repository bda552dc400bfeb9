//! The extended Kalman filter over models that implement [`Process`] and [`Measurement`].
//!
//! Notation follows the course: state x, covariance P, process Jacobians F = ∂f/∂x and
//! G = ∂f/∂u, process noise Q, measurement Jacobian H = ∂h/∂x, measurement noise R, innovation
//! nu = z − h(x), innovation covariance S = H P Hᵀ + R and gain K = P Hᵀ S⁻¹.
//!
//! Every call checks its inputs and its results. On error it returns an [`Error`](crate::Error) and leaves the
//! filter exactly as it was, so a bad measurement can be dropped and the filter used on.
#![allow(non_snake_case)]

use nalgebra::{SMatrix, SVector};

use crate::error::Result;
use crate::model::{Measurement, Process, ProcessNoise};
use crate::smoother::Observer;

pub mod kernel;
mod numerics;
#[cfg(test)]
mod tests;

pub use kernel::{Estimate, Method, QNoise, RNoise, Update, UpdateReport};
pub(crate) use numerics::*;

/// The innovation of one measurement update, for gating and consistency checks.
///
/// All three quantities are taken at the prior (before the update).
#[derive(Debug, Clone, PartialEq)]
pub struct Innovation<const NZ: usize> {
    /// Innovation nu = z − h(x⁻).
    pub nu: SVector<f64, NZ>,
    /// Innovation covariance S = H P⁻ Hᵀ + R.
    pub S: SMatrix<f64, NZ, NZ>,
    /// Normalised innovation squared, NIS = nuᵀ S⁻¹ nu. For a consistent filter it is
    /// χ²-distributed with NZ degrees of freedom.
    pub nis: f64,
}

/// An extended Kalman filter: a state estimate x with its covariance P.
///
/// The filter holds no model; each [`predict`](Ekf::predict) and [`update`](Ekf::update) is given
/// the model to use. This makes multi-rate use direct: call `predict` at the rate of the process
/// (e.g. each accelerometer sample) and `update` only when a measurement arrives. A step without
/// a measurement is simply a `predict` not followed by an `update`; different sensors are
/// different [`Measurement`] models passed to `update` when their readings come in.
///
/// # Example
///
/// A cart with state (position p, velocity v) driven by a measured acceleration a (the input)
/// and observed in position. The model is written by hand here (the `#[model]` macro generates
/// the same implementations); the methods the filter uses are shown, the rest are hidden.
///
/// ```
/// use approx::assert_relative_eq;
/// use estimator_core::nalgebra::{matrix, vector, SMatrix, SVector};
/// use estimator_core::{Ekf, Measurement, Observation, Process, ProcessNoise, Transition};
/// # use estimator_core::symbolic::SymbolicFunction;
///
/// /// p' = p + v dt, v' = v + a dt; the parameter is dt.
/// struct Cart;
/// impl Process<2, 1> for Cart {
///     type Params = f64;
///     const NAME: &'static str = "cart";
///     fn transition(&self, x: &SVector<f64, 2>, u: &SVector<f64, 1>, dt: &f64) -> Transition<2, 1> {
///         Transition {
///             x: vector![x[0] + x[1] * dt, x[1] + u[0] * dt],
///             F: matrix![1.0, *dt; 0.0, 1.0],
///             G: matrix![0.0; *dt],
///         }
///     }
/// #   fn value(&self, x: &SVector<f64, 2>, u: &SVector<f64, 1>, dt: &f64) -> SVector<f64, 2> {
/// #       self.transition(x, u, dt).x
/// #   }
/// #   fn propagate_covariance(&self, F: &SMatrix<f64, 2, 2>, P: &SMatrix<f64, 2, 2>) -> SMatrix<f64, 2, 2> {
/// #       F * P * F.transpose()
/// #   }
/// #   fn input_noise_covariance(&self, G: &SMatrix<f64, 2, 1>, var: &SVector<f64, 1>) -> SMatrix<f64, 2, 2> {
/// #       G * SMatrix::from_diagonal(var) * G.transpose()
/// #   }
///     fn step_length(&self, dt: &f64) -> Option<f64> {
///         Some(*dt)
///     }
/// #   fn default_noise(&self) -> ProcessNoise<2, 1> { ProcessNoise::zeros() }
/// #   fn symbolic(&self) -> &'static SymbolicFunction { unimplemented!("no symbolic form for a hand-written model") }
/// }
///
/// /// z = p.
/// struct Position;
/// impl Measurement<2, 1> for Position {
///     type Params = ();
///     const NAME: &'static str = "position";
///     fn observe(&self, x: &SVector<f64, 2>, _: &()) -> Observation<2, 1> {
///         Observation { z: vector![x[0]], H: matrix![1.0, 0.0] }
///     }
/// #   fn value(&self, x: &SVector<f64, 2>, _: &()) -> SVector<f64, 1> { vector![x[0]] }
/// #   fn h_mul<const C: usize>(&self, H: &SMatrix<f64, 1, 2>, M: &SMatrix<f64, 2, C>) -> SMatrix<f64, 1, C> { H * M }
/// #   fn mul_ht<const C: usize>(&self, M: &SMatrix<f64, C, 2>, H: &SMatrix<f64, 1, 2>) -> SMatrix<f64, C, 1> { M * H.transpose() }
///     fn default_variance(&self) -> Option<SVector<f64, 1>> {
///         Some(vector![0.25]) // σ = 0.5 m
///     }
/// #   fn symbolic(&self) -> &'static SymbolicFunction { unimplemented!("no symbolic form for a hand-written model") }
/// }
///
/// # fn main() -> estimator_core::Result<()> {
/// let mut ekf = Ekf::new(vector![0.0, 0.0], SMatrix::from_diagonal(&vector![100.0, 10.0]))?;
/// let noise = ProcessNoise { input_variance: vector![0.01], random_walk: vector![0.0, 0.0] };
/// let dt = 0.1;
/// // The cart moves at 1 m/s; ten accelerometer samples per position fix.
/// for k in 1..=500 {
///     ekf.predict(&Cart, &vector![0.0], &dt, &noise)?;
///     if k % 10 == 0 {
///         let z = vector![k as f64 * dt]; // noise-free fix, for the example
///         let innovation = ekf.update_default(&Position, &z, &())?;
///         assert!(innovation.nis >= 0.0);
///     }
/// }
/// assert_relative_eq!(ekf.state()[0], 50.0, epsilon = 1e-3);
/// assert_relative_eq!(ekf.state()[1], 1.0, epsilon = 1e-3);
/// # Ok(())
/// # }
/// ```
///
/// # Observers
///
/// The second type parameter is an [`Observer`] told of every prediction and update; the
/// default, `()`, does nothing and costs nothing. [`Recording`](crate::smoother::Recording)
/// records a run for the RTS smoother: `Ekf::with_observer(x0, P0, Recording::new())?`, then
/// `ekf.observer().smooth(ekf.estimate())`.
#[derive(Debug, Clone, PartialEq)]
pub struct Ekf<const NX: usize, O = ()> {
    pub(crate) est: Estimate<NX>,
    pub(crate) observer: O,
}

/// A filter holding a Gaussian estimate: the state x and its covariance P.
///
/// Implemented by [`Ekf`], [`crate::Kf`] and [`crate::Ukf`]; tools that only read the estimate
/// (state records, the deprecated [`crate::smoother::Recorder`]) work with any of them.
pub trait GaussianEstimate<const NX: usize> {
    /// The state estimate x.
    fn state(&self) -> &SVector<f64, NX>;
    /// Its covariance P.
    fn covariance(&self) -> &SMatrix<f64, NX, NX>;
}

/// The constructor and accessors shared by [`Ekf`], [`crate::Kf`],
/// [`crate::dynamic::DynEkf`] and (the accessors alone) [`crate::Ukf`]: each holds a Gaussian
/// estimate ([`Estimate`] or [`DynEstimate`](crate::dynamic::DynEstimate)) in `est` and an
/// observer in `observer`, and each accessor is the estimate's own method, so that all of them
/// check the same way.
///
/// - `gaussian_estimate!(Ekf)`: a fixed-size filter `Ekf<NX, O>`, constructor and accessors;
/// - `gaussian_estimate!(@read Ukf)`: a fixed-size filter with its own constructor and
///   `set_covariance`, the other accessors;
/// - `gaussian_estimate!([generics] Filter [args], Estimate, Vector, Matrix)`: the long form,
///   naming the generics, the estimate and its vector and matrix types.
macro_rules! gaussian_estimate {
    ($filter:ident) => {
        crate::ekf::gaussian_estimate!(@trait $filter);
        crate::ekf::gaussian_estimate!(
            [const NX: usize,] $filter [NX,],
            crate::ekf::Estimate<NX>, SVector<f64, NX>, SMatrix<f64, NX, NX>
        );
    };
    (@read $filter:ident) => {
        crate::ekf::gaussian_estimate!(@trait $filter);
        crate::ekf::gaussian_estimate!(
            @access [const NX: usize,] $filter [NX,],
            crate::ekf::Estimate<NX>, SVector<f64, NX>, SMatrix<f64, NX, NX>
        );
    };
    (@trait $filter:ident) => {
        impl<const NX: usize, O> crate::ekf::GaussianEstimate<NX> for $filter<NX, O> {
            fn state(&self) -> &SVector<f64, NX> {
                &self.est.x
            }
            fn covariance(&self) -> &SMatrix<f64, NX, NX> {
                &self.est.P
            }
        }
    };
    ([$($generics:tt)*] $filter:ident [$($args:tt)*], $E:ty, $V:ty, $M:ty) => {
        impl<$($generics)*> $filter<$($args)* ()> {
            /// A filter at the initial estimate x0 with covariance P0.
            ///
            /// Fails as the estimate's `new` does ([`Estimate::new`](crate::Estimate::new),
            /// [`DynEstimate::new`](crate::dynamic::DynEstimate::new)): if x0 or P0 holds a
            /// non-finite entry, P0 is not square of x0's size, not symmetric (to a relative
            /// tolerance of 1e-9) or not positive definite. P0 is stored exactly symmetrised.
            pub fn new(x0: $V, P0: $M) -> Result<Self> {
                Self::with_observer(x0, P0, ())
            }
        }

        impl<$($generics)* O> $filter<$($args)* O> {
            /// A filter at the initial estimate x0 with covariance P0, telling `observer` of
            /// every step. Fails as `new` does.
            pub fn with_observer(x0: $V, P0: $M, observer: O) -> Result<Self> {
                Ok(Self {
                    est: <$E>::new(x0, P0)?,
                    observer,
                })
            }

            /// Replaces the covariance, with the checks of `new`.
            pub fn set_covariance(&mut self, P: $M) -> Result<()> {
                self.est.set_covariance(P)
            }
        }

        crate::ekf::gaussian_estimate!(
            @access [$($generics)*] $filter [$($args)*], $E, $V, $M
        );
    };
    (@access [$($generics:tt)*] $filter:ident [$($args:tt)*], $E:ty, $V:ty, $M:ty) => {
        impl<$($generics)* O> $filter<$($args)* O> {
            /// The number of states.
            pub fn dim(&self) -> usize {
                self.est.dim()
            }

            /// The state estimate x.
            pub fn state(&self) -> &$V {
                &self.est.x
            }

            /// The covariance P of the state estimate (exactly symmetric, positive definite).
            pub fn covariance(&self) -> &$M {
                &self.est.P
            }

            /// The Gaussian estimate (x, P).
            pub fn estimate(&self) -> &$E {
                &self.est
            }

            /// The standard deviations of the state components, √diag(P).
            pub fn standard_deviations(&self) -> $V {
                self.est.standard_deviations()
            }

            /// Replaces the state estimate (e.g. after an external reset). Fails on a wrong
            /// size or a non-finite entry.
            pub fn set_state(&mut self, x: $V) -> Result<()> {
                self.est.set_state(x)
            }

            /// The observer.
            pub fn observer(&self) -> &O {
                &self.observer
            }

            /// The observer, to change it (e.g. to clear a recording).
            pub fn observer_mut(&mut self) -> &mut O {
                &mut self.observer
            }

            /// The estimate and the observer, ending the filter.
            pub fn into_parts(self) -> ($E, O) {
                (self.est, self.observer)
            }
        }
    };
}
pub(crate) use gaussian_estimate;

gaussian_estimate!(Ekf);

impl<const NX: usize, O: Observer<NX>> Ekf<NX, O> {
    /// Propagates the estimate through the process model, with the process noise given as a
    /// value ([`QNoise`]: declared, diagonal or full). The one prediction of the filter: every
    /// other `predict` is this with one choice of noise. On error the filter is unchanged.
    pub fn propagate<M: Process<NX, NU>, const NU: usize>(
        &mut self,
        model: &M,
        u: &SVector<f64, NU>,
        params: &M::Params,
        noise: QNoise<'_, NX, NU>,
    ) -> Result<()> {
        let (x, P, F) = kernel::predict_unsymmetrised(&self.est, model, u, params, noise)?;
        if O::CROSS || O::OBSERVES {
            let predicted = Estimate {
                x,
                P: symmetrise(P),
            };
            if O::CROSS {
                // Cov(x_{k+1}, x_k) = F P_k.
                let cross_t = F * self.est.P;
                self.observer
                    .predicted(&self.est, &predicted, Some(&cross_t));
            } else {
                self.observer.predicted(&self.est, &predicted, None);
            }
            self.est = predicted;
        } else {
            // Without an observer P⁻ is symmetrised where it is stored, and F is not kept.
            self.est.x = x;
            self.est.P = P;
            symmetrise_mut(&mut self.est.P);
        }
        Ok(())
    }

    /// Fuses the measurement z with the choices of `update` (noise, method, gate; see
    /// [`kernel`]). The one update of the filter: every other `update` is this with one choice
    /// of values. On error, or when the gate rejects z, the filter is unchanged.
    #[inline]
    pub fn fuse<M: Measurement<NX, NZ>, const NZ: usize>(
        &mut self,
        model: &M,
        z: &SVector<f64, NZ>,
        params: &M::Params,
        update: &Update<'_, NZ>,
    ) -> Result<UpdateReport<NZ>> {
        kernel::update_into(&mut self.est, &mut self.observer, model, z, params, update)
    }

    /// Propagates the estimate through the process model with diagonal process noise:
    ///
    /// x⁻ = f(x, u), P⁻ = F P Fᵀ + G diag(`noise.input_variance`) Gᵀ + diag(`noise.random_walk`) · dt,
    ///
    /// with F and G evaluated at the current x and u, and dt = `model.step_length(params)`.
    ///
    /// Fails if u or the noise is non-finite or negative, if a random walk is given for a model
    /// without a step length, or if the model's value or Jacobians come out non-finite.
    pub fn predict<M: Process<NX, NU>, const NU: usize>(
        &mut self,
        model: &M,
        u: &SVector<f64, NU>,
        params: &M::Params,
        noise: &ProcessNoise<NX, NU>,
    ) -> Result<()> {
        self.propagate(model, u, params, QNoise::Diagonal(noise))
    }

    /// Propagates the estimate with a full process noise covariance Q:
    /// x⁻ = f(x, u), P⁻ = F P Fᵀ + Q.
    ///
    /// Fails if u or Q is non-finite, if Q is not symmetric, or if the model's value or
    /// Jacobians come out non-finite.
    pub fn predict_with_q<M: Process<NX, NU>, const NU: usize>(
        &mut self,
        model: &M,
        u: &SVector<f64, NU>,
        params: &M::Params,
        Q: &SMatrix<f64, NX, NX>,
    ) -> Result<()> {
        self.propagate(model, u, params, QNoise::Full(Q))
    }

    /// Fuses the measurement z with noise covariance R, all components at once.
    ///
    /// nu = z − h(x⁻), S = H P⁻ Hᵀ + R, K = P⁻ Hᵀ S⁻¹ (by a Cholesky solve), x⁺ = x⁻ + K nu, and
    /// the Joseph form P⁺ = (I − KH) P⁻ (I − KH)ᵀ + K R Kᵀ, which stays symmetric positive
    /// semidefinite for any gain. The products with H use its structural zeros
    /// ([`Measurement::h_mul`], [`Measurement::mul_ht`]).
    ///
    /// Fails if z or R is non-finite, R is not symmetric, h(x) or H come out non-finite, or S is
    /// not positive definite ([`Error::NotPositiveDefinite`](crate::Error::NotPositiveDefinite)
    /// with `what` = `"innovation covariance S"`).
    pub fn update<M: Measurement<NX, NZ>, const NZ: usize>(
        &mut self,
        model: &M,
        z: &SVector<f64, NZ>,
        params: &M::Params,
        R: &SMatrix<f64, NZ, NZ>,
    ) -> Result<Innovation<NZ>> {
        Ok(self.fuse(model, z, params, &Update::with_r(R))?.innovation)
    }

    /// [`update`](Ekf::update) with R = diag of the variances the model declares
    /// ([`Measurement::default_variance`]).
    ///
    /// Fails with [`Error::InvalidArgument`](crate::Error::InvalidArgument) if the model
    /// declares none.
    pub fn update_default<M: Measurement<NX, NZ>, const NZ: usize>(
        &mut self,
        model: &M,
        z: &SVector<f64, NZ>,
        params: &M::Params,
    ) -> Result<Innovation<NZ>> {
        Ok(self.fuse(model, z, params, &Update::declared())?.innovation)
    }

    /// Fuses the measurement one scalar component at a time, for a diagonal R = diag(`r_diag`)
    /// (the scalar fusion of PX4's EKF): no matrix inverse, only NZ scalar divisions
    /// ([`Method::Sequential`]).
    ///
    /// The model is linearised once, at the prior x⁻. Component i is fused with the innovation
    /// nu_i − H_i (x − x⁻), x being the estimate after components 0..i, its scalar variance
    /// s_i = H_i P Hᵢᵀ + r_i and gain K = P Hᵢᵀ / s_i, followed by a scalar Joseph update. The
    /// result equals [`update`](Ekf::update) with R = diag(`r_diag`) up to rounding.
    ///
    /// The returned [`Innovation`] is that of the whole measurement at the prior (full nu,
    /// S = H P⁻ Hᵀ + R and NIS), as `update` returns. Fails as `update` does, and also if an
    /// entry of `r_diag` is negative.
    ///
    /// Deprecated: it is [`fuse`](Ekf::fuse) with one choice, bit for bit:
    /// `ekf.fuse(model, z, params, &Update::with_variances(r_diag).method(Method::Sequential))?.innovation`.
    #[deprecated(
        since = "0.1.0",
        note = "use `Ekf::fuse(model, z, params, &Update::with_variances(r_diag).method(Method::Sequential))` and its `.innovation`"
    )]
    pub fn update_sequential<M: Measurement<NX, NZ>, const NZ: usize>(
        &mut self,
        model: &M,
        z: &SVector<f64, NZ>,
        params: &M::Params,
        r_diag: &SVector<f64, NZ>,
    ) -> Result<Innovation<NZ>> {
        let update = Update::with_variances(r_diag).method(Method::Sequential);
        Ok(self.fuse(model, z, params, &update)?.innovation)
    }
}
