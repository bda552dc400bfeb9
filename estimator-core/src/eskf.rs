//! The closed-loop error-state filter: a nominal state and an EKF on its error δx, injected
//! into the nominal state and reset to zero after every accepted update.
//!
//! The error-state (indirect) Kalman filter of the course: the nominal state x̂ is propagated
//! by its own (nonlinear, often hand-written) mechanisation, and the EKF carries only the
//! error δx with its covariance P, through an error model linearised about x̂. After an
//! update the estimate δx̂ is *injected*, x̂ ← x̂ ⊕ δx̂, and *reset*, δx̂ ← 0, with P kept (the
//! reset Jacobian taken as the identity, to first order) unless the nominal state gives its
//! reset Jacobian G, and then P ← G P Gᵀ ([`Inject::reset_jacobian`]; the AHRS does).
//!
//! [`Eskf`] is that loop once, for any nominal state that knows how to take an error
//! ([`Inject`]). A model's filter (the INS, its lever-arm and tightly-coupled extensions, the
//! AHRS) holds an `Eskf` and adds only what is its own: the mechanisation, the measurement
//! parameters, the diagnostics.
//!
//! # Example
//!
//! A 1-D nominal position with an error model of constant velocity error; the fix is fused
//! and injected, so the error estimate is zero again and the nominal state moved.
//!
//! ```
//! use estimator_core::eskf::{Eskf, Inject};
//! use estimator_core::nalgebra::{matrix, vector, SVector};
//! use estimator_core::{model, Update};
//!
//! #[model]
//! mod error {
//!     pub struct State {
//!         pub dp: f64,
//!         pub dv: f64,
//!     }
//!     #[process]
//!     pub fn step(x: &State, dt: f64) -> State {
//!         State { dp: x.dp + x.dv * dt, dv: x.dv }
//!     }
//!     #[measurement(std = 0.1)]
//!     pub fn position(x: &State) -> f64 {
//!         x.dp
//!     }
//! }
//!
//! struct Nominal {
//!     p: f64,
//!     v: f64,
//! }
//! impl Inject<2> for Nominal {
//!     fn inject(&mut self, dx: &SVector<f64, 2>) {
//!         let e = error::State::from_vector(dx);
//!         self.p += e.dp;
//!         self.v += e.dv;
//!     }
//! }
//!
//! # fn main() -> estimator_core::Result<()> {
//! let mut f = Eskf::new(Nominal { p: 0.0, v: 1.0 }, matrix![1.0, 0.0; 0.0, 0.25])?;
//! let dt = 0.1;
//! f.nominal_mut().p += f.nominal().v * dt; // the mechanisation
//! f.predict(&error::Step, &error::StepParams { dt }, estimator_core::QNoise::Declared)?;
//! // A fix 0.5 m ahead of the nominal position: z is the measured minus the nominal.
//! let z = vector![0.6 - f.nominal().p];
//! let report = f.fuse(&error::Position, &z, &(), &Update::declared())?;
//! assert!(report.accepted);
//! assert_eq!(f.error(), &SVector::<f64, 2>::zeros()); // reset
//! // P⁻ of δp is 1 + 0.25·dt² and R = 0.01, so the gain on δp is 1.0025/1.0125.
//! assert!((f.nominal().p - 0.1 - 0.5 * 1.0025 / 1.0125).abs() < 1e-12); // injected
//! # Ok(())
//! # }
//! ```
#![allow(non_snake_case)]

use nalgebra::{SMatrix, SVector};

use crate::ekf::{QNoise, Update, UpdateReport};
use crate::error::Result;
use crate::gating::{Gate, Gated};
use crate::model::{Measurement, Process};
use crate::smoother::Observer;
use crate::Ekf;

/// A nominal state that takes an error-state estimate of dimension N: x̂ ← x̂ ⊕ δx.
///
/// Implemented once per nominal state; a composite nominal state (an INS and a lever arm, an
/// INS and a receiver clock) injects each part through its own `Inject`.
pub trait Inject<const N: usize> {
    /// Moves the nominal state by the error estimate `dx`.
    fn inject(&mut self, dx: &SVector<f64, N>);

    /// The Jacobian G = ∂δx⁺/∂δx of the reset that follows the injection of `dx` (asked of the
    /// nominal state before the injection): the error covariance becomes G P Gᵀ, symmetrised.
    /// `None`, the default, takes G as the identity and keeps P.
    fn reset_jacobian(&self, dx: &SVector<f64, N>) -> Option<SMatrix<f64, N, N>> {
        let _ = dx;
        None
    }
}

/// A closed-loop error-state filter: a nominal state and an [`Ekf`] on its error (see the
/// [module documentation](self)).
#[derive(Debug, Clone, PartialEq)]
pub struct Eskf<Nom, const N: usize, O = ()> {
    nominal: Nom,
    ekf: Ekf<N, O>,
}

impl<Nom: Inject<N>, const N: usize> Eskf<Nom, N> {
    /// A filter at the nominal state `nominal`, its error zero with covariance `P0`.
    ///
    /// Fails unless `P0` is finite, symmetric and positive definite.
    pub fn new(nominal: Nom, P0: SMatrix<f64, N, N>) -> Result<Self> {
        Self::with_observer(nominal, P0, ())
    }
}

impl<Nom: Inject<N>, const N: usize, O: Observer<N>> Eskf<Nom, N, O> {
    /// [`new`](Eskf::new), telling `observer` of every step of the error filter.
    pub fn with_observer(nominal: Nom, P0: SMatrix<f64, N, N>, observer: O) -> Result<Self> {
        Ok(Self {
            nominal,
            ekf: Ekf::with_observer(SVector::zeros(), P0, observer)?,
        })
    }

    /// The nominal state (after the last injection).
    pub fn nominal(&self) -> &Nom {
        &self.nominal
    }

    /// The nominal state, for its mechanisation (or an external reset).
    pub fn nominal_mut(&mut self) -> &mut Nom {
        &mut self.nominal
    }

    /// The error estimate δx: zero after every injection.
    pub fn error(&self) -> &SVector<f64, N> {
        self.ekf.state()
    }

    /// The covariance P of the error.
    pub fn covariance(&self) -> &SMatrix<f64, N, N> {
        self.ekf.covariance()
    }

    /// Replaces the error covariance (e.g. to restart a component's uncertainty), with the
    /// checks of [`Ekf::set_covariance`].
    pub fn set_covariance(&mut self, P: SMatrix<f64, N, N>) -> Result<()> {
        self.ekf.set_covariance(P)
    }

    /// The error filter.
    pub fn ekf(&self) -> &Ekf<N, O> {
        &self.ekf
    }

    /// Propagates the error covariance through the error model `model` over a step with
    /// parameters `params`; the model's inputs are its noise inputs (their value is zero, their
    /// noise is in `noise`). The nominal state is propagated by the caller's mechanisation
    /// ([`nominal_mut`](Eskf::nominal_mut)), which this does not touch.
    pub fn predict<M: Process<N, NU>, const NU: usize>(
        &mut self,
        model: &M,
        params: &M::Params,
        noise: QNoise<'_, N, NU>,
    ) -> Result<()> {
        self.ekf.propagate(model, &SVector::zeros(), params, noise)
    }

    /// Fuses the measurement z of the error model `model` with the choices of `update`; on
    /// acceptance the error estimate is injected into the nominal state and reset. The
    /// innovation is z − h(δx = 0), so z is the measured value minus the nominal state's
    /// prediction of it whenever h is written as a function of the error alone.
    pub fn fuse<M: Measurement<N, NZ>, const NZ: usize>(
        &mut self,
        model: &M,
        z: &SVector<f64, NZ>,
        params: &M::Params,
        update: &Update<'_, NZ>,
    ) -> Result<UpdateReport<NZ>> {
        self.fuse_adjusted(model, z, params, update, |_, _| ())
    }

    /// [`fuse`](Eskf::fuse), with the accepted error estimate passed through `adjust` (given
    /// the nominal state) before it is injected: for a measurement that may correct only part
    /// of the state, e.g. an accelerometer that may tilt an attitude but not turn its heading.
    pub fn fuse_adjusted<M: Measurement<N, NZ>, const NZ: usize>(
        &mut self,
        model: &M,
        z: &SVector<f64, NZ>,
        params: &M::Params,
        update: &Update<'_, NZ>,
        adjust: impl FnOnce(&Nom, &mut SVector<f64, N>),
    ) -> Result<UpdateReport<NZ>> {
        let report = self.ekf.fuse(model, z, params, update)?;
        if report.accepted {
            let mut dx = *self.ekf.state();
            adjust(&self.nominal, &mut dx);
            self.inject(&dx)?;
        }
        Ok(report)
    }

    /// [`fuse`](Eskf::fuse) with a full R, the Joseph update and the gate if one is given.
    pub fn update<M: Measurement<N, NZ>, const NZ: usize>(
        &mut self,
        model: &M,
        z: &SVector<f64, NZ>,
        params: &M::Params,
        R: &SMatrix<f64, NZ, NZ>,
        gate: Option<&Gate>,
    ) -> Result<Gated<NZ>> {
        let mut update = Update::with_r(R);
        update.gate = gate.copied();
        Ok(self.fuse(model, z, params, &update)?.into_gated())
    }

    /// Injects the current error estimate into the nominal state and resets it to zero (and P
    /// by the reset Jacobian, if the nominal state gives one).
    pub fn inject_and_reset(&mut self) -> Result<()> {
        let dx = *self.ekf.state();
        self.inject(&dx)
    }

    /// Injects `dx` into the nominal state, resets P by the reset Jacobian if there is one, and
    /// the error estimate to zero.
    fn inject(&mut self, dx: &SVector<f64, N>) -> Result<()> {
        let G = self.nominal.reset_jacobian(dx);
        self.nominal.inject(dx);
        if let Some(G) = G {
            let P = G * self.ekf.covariance() * G.transpose();
            self.ekf.set_covariance(0.5 * (P + P.transpose()))?;
        }
        self.ekf.set_state(SVector::zeros())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::{Observation, Transition};
    use nalgebra::{matrix, vector};

    /// δx' = [1 dt; 0 1] δx + [0; dt] w.
    struct ErrorStep;
    impl Process<2, 1> for ErrorStep {
        type Params = f64;
        fn transition(
            &self,
            x: &SVector<f64, 2>,
            u: &SVector<f64, 1>,
            dt: &f64,
        ) -> Transition<2, 1> {
            Transition {
                x: vector![x[0] + dt * x[1], x[1] + dt * u[0]],
                F: matrix![1.0, *dt; 0.0, 1.0],
                G: matrix![0.0; *dt],
            }
        }
    }
    struct Fix;
    impl Measurement<2, 1> for Fix {
        type Params = ();
        fn observe(&self, x: &SVector<f64, 2>, _: &()) -> Observation<2, 1> {
            Observation {
                z: vector![x[0]],
                H: matrix![1.0, 0.0],
            }
        }
    }
    #[derive(Debug, Clone, PartialEq)]
    struct Nominal(SVector<f64, 2>);
    impl Inject<2> for Nominal {
        fn inject(&mut self, dx: &SVector<f64, 2>) {
            self.0 += dx;
        }
    }

    /// The loop written out by hand (an Ekf on the error, inject, reset) gives what the Eskf
    /// gives, bit for bit; a rejected reading injects nothing.
    #[test]
    fn eskf_is_the_hand_written_loop() {
        let P0 = matrix![1.0, 0.1; 0.1, 0.5];
        let noise = crate::ProcessNoise {
            input_variance: vector![0.04],
            random_walk: vector![0.0, 0.0],
        };
        let mut f = Eskf::new(Nominal(vector![0.0, 1.0]), P0).unwrap();
        let (mut nominal, mut ekf) = (vector![0.0, 1.0], Ekf::new(SVector::zeros(), P0).unwrap());
        let R = matrix![0.01];
        let gate = Gate::new(0.999).unwrap();
        for k in 1..=50 {
            let dt = 0.1;
            f.nominal_mut().0[0] += f.nominal().0[1] * dt;
            nominal[0] += nominal[1] * dt;
            f.predict(&ErrorStep, &dt, QNoise::Diagonal(&noise))
                .unwrap();
            ekf.predict(&ErrorStep, &vector![0.0], &dt, &noise).unwrap();
            // Truth p = 0.9 t; one reading in ten is 5 m off.
            let p = 0.9 * k as f64 * dt + if k % 10 == 0 { 5.0 } else { 0.0 };
            let z = vector![p - f.nominal().0[0]];
            let outcome = f.update(&Fix, &z, &(), &R, Some(&gate)).unwrap();
            let by_hand = ekf
                .fuse(&Fix, &z, &(), &crate::Update::with_r(&R).gate(gate))
                .unwrap()
                .into_gated();
            assert_eq!(outcome, by_hand);
            assert_eq!(outcome.is_accepted(), k % 10 != 0, "epoch {k}");
            if by_hand.is_accepted() {
                nominal += ekf.state();
                ekf.set_state(SVector::zeros()).unwrap();
            }
            assert_eq!(f.nominal().0, nominal);
            assert_eq!(f.covariance(), ekf.covariance());
            assert_eq!(f.error(), &SVector::<f64, 2>::zeros());
        }
        assert!((f.nominal().0[1] - 0.9).abs() < 0.05);
    }

    /// A nominal state whose reset is not the identity: G = [1 0; −δp/2 1].
    #[derive(Debug, Clone, PartialEq)]
    struct Reset(SVector<f64, 2>);
    impl Inject<2> for Reset {
        fn inject(&mut self, dx: &SVector<f64, 2>) {
            self.0 += dx;
        }
        fn reset_jacobian(&self, dx: &SVector<f64, 2>) -> Option<SMatrix<f64, 2, 2>> {
            Some(matrix![1.0, 0.0; -0.5 * dx[0], 1.0])
        }
    }

    /// An adjusted estimate is what is injected and what the reset Jacobian is taken at, and
    /// P becomes G P Gᵀ: the loop written out by hand, bit for bit.
    #[test]
    fn adjusted_estimate_and_reset_jacobian_are_the_hand_written_loop() {
        let P0 = matrix![1.0, 0.1; 0.1, 0.5];
        let mut f = Eskf::new(Reset(vector![0.0, 1.0]), P0).unwrap();
        let (mut nominal, mut ekf) = (vector![0.0, 1.0], Ekf::new(SVector::zeros(), P0).unwrap());
        let R = matrix![0.01];
        for k in 1..=20 {
            let z = vector![0.3 * k as f64 - f.nominal().0[0]];
            // Only the position may be corrected.
            let only_position = |_: &Reset, dx: &mut SVector<f64, 2>| dx[1] = 0.0;
            let report = f
                .fuse_adjusted(&Fix, &z, &(), &Update::with_r(&R), only_position)
                .unwrap();
            let by_hand = ekf.update(&Fix, &z, &(), &R).unwrap();
            assert_eq!(report.innovation, by_hand);
            let dx = vector![ekf.state()[0], 0.0];
            nominal += dx;
            let G = matrix![1.0, 0.0; -0.5 * dx[0], 1.0];
            let P = G * ekf.covariance() * G.transpose();
            ekf.set_covariance(0.5 * (P + P.transpose())).unwrap();
            ekf.set_state(SVector::zeros()).unwrap();
            assert_eq!(f.nominal().0, nominal);
            assert_eq!(f.nominal().0[1], 1.0);
            assert_eq!(f.covariance(), ekf.covariance());
            assert_eq!(f.error(), &SVector::<f64, 2>::zeros());
        }
    }
}
