//! Rotations as state fields: a `UnitQuaternion<f64>` field of a model's state is an attitude
//! whose error is a 3-vector.
//!
//! A state with a rotation field is not a vector: its filter estimates a *nominal* state x̂ and
//! an error δx in the tangent space at x̂, three components per rotation (the rotation vector
//! δθ of the body-frame perturbation) and one per scalar otherwise. The maps between the two are
//! the retraction and its inverse,
//!
//! - x ⊕ δx: q ⊗ Exp(δθ) for a rotation, x + δx for the rest;
//! - y ⊖ x: Log(q_x⁻¹ ⊗ q_y) for a rotation, y − x for the rest;
//!
//! and `#[model]` derives the Jacobians of a model with rotation fields in those coordinates, as
//! SymForce does with its Lie-group tangent spaces: F = ∂(f(x̂ ⊕ δx) ⊖ f(x̂))/∂δx at δx = 0, H =
//! ∂h(x̂ ⊕ δx)/∂δx at δx = 0. It differentiates the user's function in the quaternion's four
//! components and contracts with the tangent maps at the nominal point:
//!
//! - into the tangent at x̂, ∂(q ⊗ Exp(δθ))/∂δθ = ½ (q ⊗ (0, e_k)) for k = x, y, z (4×3);
//! - out of the tangent at y = f(x̂), ∂ 2 vec(q_y⁻¹ ⊗ q)/∂q at q = q_y (3×4), the derivative
//!   of Log at the identity;
//!
//! so F = M(f(x̂)) ∂f/∂q E(x̂). Their product is the identity on unit quaternions.
//!
//! The exponential map itself is written with the smooth functions of t = |v|² below, so that
//! `UnitQuaternion::from_scaled_axis(v)` has a value and a derivative at v = 0 (there, sin|v|/|v|
//! is 0/0 in its textbook form): Exp(v) = (cos(√t/2), S(t) v) with S(t) = sin(√t/2)/√t.
//!
//! The generated process of such a model is the error-state model at a nominal point
//! ([`At`]): its state is δx, its input the noise δu on the input, its value the linearised
//! F δx + G δu (zero in the closed loop, where δx is reset to zero after every update), and the
//! nominal state moves by the generated `next`. The state struct implements
//! [`Inject`](crate::eskf::Inject), so [`Eskf`](crate::eskf::Eskf) injects and resets it, and the
//! generated typed `Filter` wraps that loop.
//!
//! # Example
//!
//! An attitude driven by a gyro, corrected by a gravity reading. The printed F is the one of
//! the derivation on paper, I − \[ω\]× dt on δθ (with `first_order`).
//!
//! ```
//! use estimator_core::model;
//! use estimator_core::nalgebra::{SMatrix, UnitQuaternion, Vector3};
//!
//! #[model]
//! mod attitude {
//!     use estimator_core::nalgebra::{UnitQuaternion, Vector3};
//!
//!     #[derive(Debug, Clone, Copy, PartialEq)]
//!     pub struct State {
//!         pub q: UnitQuaternion<f64>,
//!     }
//!
//!     #[derive(Debug, Clone, Copy, PartialEq)]
//!     pub struct Input {
//!         #[noise(std = 0.01)]
//!         pub w: Vector3<f64>,
//!     }
//!
//!     #[process(first_order)]
//!     pub fn step(x: &State, u: &Input, dt: f64) -> State {
//!         State { q: x.q * UnitQuaternion::from_scaled_axis(u.w * dt) }
//!     }
//!
//!     /// Gravity in the body frame.
//!     #[measurement(std = 0.1)]
//!     pub fn gravity(x: &State) -> Vector3<f64> {
//!         x.q.inverse() * Vector3::new(0.0, 0.0, 9.81)
//!     }
//! }
//!
//! # fn main() -> estimator_core::Result<()> {
//! let f_rows = &attitude::Step::SYMBOLIC.jacobians[0];
//! assert_eq!(f_rows.col_names, ["q[0]", "q[1]", "q[2]"]);
//! let tilted = attitude::State { q: UnitQuaternion::from_euler_angles(0.2, 0.0, 0.0) };
//! let mut f = attitude::Filter::new(&tilted, &(SMatrix::identity() * 0.1))?;
//! let level = Vector3::new(0.0, 0.0, 9.81);
//! for _ in 0..50 {
//!     f.predict(&attitude::Input { w: Vector3::zeros() }, 0.01)?;
//!     f.update_gravity(&level)?;
//! }
//! // The reading of a level body levels the attitude; the heading is not observed.
//! let (roll, pitch, _) = f.state().q.euler_angles();
//! assert!(roll.abs() < 1e-3 && pitch.abs() < 1e-3, "{roll} {pitch}");
//! # Ok(())
//! # }
//! ```
#![allow(non_snake_case)]

use nalgebra::{Matrix3, UnitQuaternion, Vector3};

/// Below this t = θ² the series of [`half_sinc`] and [`half_sinc_derivative`] are used (their
/// truncation error there is below 1e-16 relative, the closed forms' cancellation is not).
const SERIES_BELOW: f64 = 0.02;

/// cos(√t / 2), the scalar part of Exp(v) with t = |v|² (t ≥ 0).
pub fn half_cos(t: f64) -> f64 {
    (0.5 * t.sqrt()).cos()
}

/// S(t) = sin(√t / 2) / √t, the factor of v in the vector part of Exp(v), t = |v|²: smooth at
/// t = 0, where it is ½.
pub fn half_sinc(t: f64) -> f64 {
    if t < SERIES_BELOW {
        // ½ − t/48 + t²/3840 − t³/645120 (the Taylor series of sin(x/2)/x in t = x²).
        0.5 + t * (-1.0 / 48.0 + t * (1.0 / 3840.0 - t / 645_120.0))
    } else {
        let x = t.sqrt();
        (0.5 * x).sin() / x
    }
}

/// dS/dt = (cos(√t/2)/4 − S(t)/2) / t, smooth at t = 0, where it is −1/48.
pub fn half_sinc_derivative(t: f64) -> f64 {
    if t < SERIES_BELOW {
        -1.0 / 48.0 + t * (2.0 / 3840.0 + t * (-3.0 / 645_120.0 + t * 4.0 / 185_794_560.0))
    } else {
        (0.25 * half_cos(t) - 0.5 * half_sinc(t)) / t
    }
}

/// d²S/dt² = −(S(t)/16 + 3/2 dS/dt) / t (only a derivative of a derivative needs it).
pub fn half_sinc_second_derivative(t: f64) -> f64 {
    if t < SERIES_BELOW {
        2.0 / 3840.0 + t * (-6.0 / 645_120.0 + t * 12.0 / 185_794_560.0)
    } else {
        -(half_sinc(t) / 16.0 + 1.5 * half_sinc_derivative(t)) / t
    }
}

/// Exp(v): the unit quaternion of the rotation vector v, (cos(|v|/2), S(|v|²) v), as the
/// generated code computes `UnitQuaternion::from_scaled_axis(v)`.
pub fn exp(v: &Vector3<f64>) -> UnitQuaternion<f64> {
    let t = v.norm_squared();
    let s = half_sinc(t);
    UnitQuaternion::new_normalize(nalgebra::Quaternion::new(
        half_cos(t),
        s * v.x,
        s * v.y,
        s * v.z,
    ))
}

/// x ⊕ δθ for a rotation: q ⊗ Exp(δθ) (δθ in the body frame).
pub fn retract(q: &UnitQuaternion<f64>, dtheta: &Vector3<f64>) -> UnitQuaternion<f64> {
    q * UnitQuaternion::from_scaled_axis(*dtheta)
}

/// y ⊖ x for rotations: Log(q_x⁻¹ ⊗ q_y), the body-frame rotation vector from x to y.
pub fn local(x: &UnitQuaternion<f64>, y: &UnitQuaternion<f64>) -> Vector3<f64> {
    (x.inverse() * y).scaled_axis()
}

/// The Jacobian ∂δθ⁺/∂δθ of the reset after δθ is injected (the error is re-expressed about the
/// new nominal attitude): I − [δθ/2]×, to first order.
pub fn reset_jacobian(dtheta: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::identity() - (0.5 * dtheta).cross_matrix()
}

/// The quaternion's components in the storage order of a model's state: (w, i, j, k).
pub fn to_storage(q: &UnitQuaternion<f64>) -> [f64; 4] {
    [q.w, q.i, q.j, q.k]
}

/// A unit quaternion from (w, i, j, k), normalised.
pub fn from_storage(c: &[f64]) -> UnitQuaternion<f64> {
    let at = |k: usize| c.get(k).copied().unwrap_or(0.0);
    UnitQuaternion::new_normalize(nalgebra::Quaternion::new(at(0), at(1), at(2), at(3)))
}

/// The parameters of a model function of a state with rotation fields: the nominal state `x`,
/// the input `u` (`()` for a measurement or an input-less process) and the function's own
/// runtime parameters `params` (`()` where it has none).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct At<X, U, P> {
    /// The nominal state the error is linearised about.
    pub x: X,
    /// The input (the process's reading; its noise is the process input δu).
    pub u: U,
    /// The function's runtime parameters.
    pub params: P,
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    /// The series and the closed forms agree where they meet, and with central differences.
    #[test]
    fn half_angle_functions_are_smooth_and_consistent() {
        for &t in &[1e-12, 1e-6, 1e-3, 0.019_999, 0.020_001, 0.5, 2.0, 9.0] {
            let x: f64 = f64::sqrt(t);
            let closed = (0.5 * x).sin() / x;
            assert_relative_eq!(half_sinc(t), closed, max_relative = 1e-12);
            let h = 1e-5 * t.max(1.0);
            let fd = (half_sinc(t + h) - half_sinc(t - h)) / (2.0 * h);
            assert_relative_eq!(half_sinc_derivative(t), fd, max_relative = 1e-6);
            let fd2 = (half_sinc_derivative(t + h) - half_sinc_derivative(t - h)) / (2.0 * h);
            assert_relative_eq!(half_sinc_second_derivative(t), fd2, max_relative = 1e-5);
        }
        assert_eq!(half_sinc(0.0), 0.5);
        assert_eq!(half_sinc_derivative(0.0), -1.0 / 48.0);
        // Across the switch the series and the closed form agree to rounding.
        let (a, b) = (
            half_sinc(SERIES_BELOW * (1.0 - 1e-12)),
            half_sinc(SERIES_BELOW),
        );
        assert_relative_eq!(a, b, max_relative = 1e-13);
        let (a, b) = (
            half_sinc_derivative(SERIES_BELOW * (1.0 - 1e-12)),
            half_sinc_derivative(SERIES_BELOW),
        );
        assert_relative_eq!(a, b, max_relative = 1e-11);
    }

    /// Exp is nalgebra's `from_scaled_axis`; ⊖ undoes ⊕.
    #[test]
    fn exp_retract_and_local_agree_with_nalgebra() {
        for v in [
            Vector3::new(0.0, 0.0, 0.0),
            Vector3::new(1e-9, -2e-9, 3e-9),
            Vector3::new(0.3, -0.2, 0.1),
            Vector3::new(2.0, 1.0, -0.5),
        ] {
            let q = UnitQuaternion::from_scaled_axis(v);
            assert!(exp(&v).angle_to(&q) < 1e-15);
            let x = UnitQuaternion::from_euler_angles(0.4, -0.3, 2.0);
            assert_relative_eq!(local(&x, &retract(&x, &v)), v, epsilon = 1e-12);
        }
        let q = UnitQuaternion::from_euler_angles(0.1, 0.2, 0.3);
        assert_eq!(from_storage(&to_storage(&q)), q);
    }
}
