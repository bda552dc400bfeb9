//! Attitude and heading reference systems: roll and pitch from the accelerometer, and a gyro +
//! accelerometer + magnetometer filter with gyro-bias states.
//!
//! Frames: the navigation frame is **ENU** (x East, y North, z Up); the body frame is the
//! sensor's. An attitude is the unit quaternion q = q_nav←body (it maps body coordinates to
//! navigation coordinates, Hamilton product, scalar first), R its rotation matrix. At rest the
//! accelerometer reads the specific force f = Rᵀ (0, 0, g): +g on an axis pointing up.
//!
//! # (a) Roll and pitch from the accelerometer alone, with a linear KF
//!
//! The course's quiz problem (an accelerometer on a vehicle moving at constant velocity in a
//! straight line), with its assumptions:
//!
//! 1. the errors are additive, white and Gaussian;
//! 2. no rotation to speak of and no linear acceleration (quasi-static): the accelerometer sees
//!    gravity alone;
//! 3. the Earth's rotation is not considered;
//! 4. no accelerometer biases;
//! 5. roll and pitch change gradually: each is a random walk, θ_k = θ_{k−1} + ε.
//!
//! State x = (roll θ, pitch α); F = I, Q = diag(σ_θ², σ_α²)·dt. Yaw is not observable: rotating
//! about the vertical does not change what the accelerometer sees. The course notes that with
//! roll and pitch computed from the accelerometer by its levelling formulas the model is linear
//! ("θ, α → KF since linear model"); so the measurement is z = (θ, α) from
//! [`tilt_from_specific_force`], H = I, and R = J diag(σ_f²) Jᵀ with J = ∂(θ, α)/∂f the
//! Jacobian of those formulas at the reading (the accelerometer noise carried through them).
//! With the rotation R = Rz(ψ) Ry(α) Rx(θ) (ZYX, z up) the reading is
//! f = g (−sin α, sin θ cos α, cos θ cos α), so θ = atan2(f_y, f_z) and
//! α = atan2(−f_x, √(f_y² + f_z²)). (The course writes the same formulas with the other sign
//! of the pitch, f_x = g sin α.) [`TiltKf`] is this filter.
//!
//! # (b) Roll, pitch and yaw from gyro + accelerometer + magnetometer
//!
//! An error-state (multiplicative) EKF whose model is written on the attitude itself:
//! [`attitude::State`] holds the attitude q̂ (a `UnitQuaternion<f64>` field, a *rotation*) and
//! the gyro bias b̂, the input is the gyro reading, and the process is the mechanisation
//! q̂ ← q̂ ⊗ Exp((ω_m − b̂) dt). `#[model]` derives the error-state Jacobians in the tangent
//! space of the state: a small body-frame rotation δθ (q = q̂ ⊗ Exp(δθ)) and the bias error δb
//! (see [`estimator_core::rotation`]); no error model is written by hand. With
//! `#[process(first_order)]` they are taken to first order in dt:
//!
//! - process: δθ' = (I − [ω̂]× dt) δθ − δb dt − n_g dt, δb' = δb + random walk, with n_g the
//!   gyro's white noise (angle random walk) on the reading;
//! - accelerometer: f = Rᵀ g_n, H = [R̂ᵀ g_n]× on δθ, g_n = (0, 0, g);
//! - magnetometer: m = Rᵀ m_n, m_n the Earth field in ENU (with the declination D:
//!   m_n = B (cos I sin D, cos I cos D, −sin I)), or the heading of the measured field alone
//!   ([`attitude::mag_yaw`]: the rotation about the navigation vertical, H = e_zᵀ R̂ on δθ, the
//!   declination as a parameter and the field's inclination left out, so an uncertain dip
//!   cannot tilt the attitude).
//!
//! After every update the error is injected, q̂ ← q̂ ⊗ Exp(δθ), b̂ ← b̂ + δb, and reset to zero
//! with P ← J P Jᵀ, J = blockdiag(I − [δθ/2]×, I): both generated for the state, which
//! implements [`estimator_core::Inject`]. Nothing in the filter is an Euler angle, so pitch ±90°
//! is an attitude like any other.
//!
//! Magnetometer updates go through an [`estimator_core::Gate`]: an update whose NIS exceeds
//! the χ² quantile is rejected and logged ([`Ahrs::gate_log`]), which keeps a magnetic
//! disturbance from pulling the heading off.
//!
//! [`simulate`] produces a truth attitude trajectory with a biased noisy gyro, a noisy
//! accelerometer and a magnetometer with declination and optional disturbance, from the same
//! model.
//!
//! # Example
//!
//! ```
//! use approx::assert_relative_eq;
//! use estimator_models::ahrs::{simulate, Ahrs, AhrsConfig, SimConfig};
//!
//! let sim = SimConfig::default();
//! let data = simulate(&sim, 7);
//! let cfg = sim.filter_config();
//! let mut ahrs = Ahrs::from_first_sample(&data[0].acc, &data[0].mag, cfg).unwrap();
//! for s in &data[1..] {
//!     ahrs.predict(&s.gyro_prev, sim.dt).unwrap();
//!     ahrs.update_accelerometer(&s.acc).unwrap();
//!     ahrs.update_magnetometer(&s.mag, s.t).unwrap();
//! }
//! let last = data.last().unwrap();
//! // Attitude error below a degree, the gyro bias found to a fraction of its size.
//! assert!(ahrs.attitude().angle_to(&last.q) < 1f64.to_radians());
//! assert_relative_eq!(ahrs.gyro_bias(), last.gyro_bias, epsilon = 1e-3);
//! assert_eq!(ahrs.gate_log().total(), data.len() - 1);
//! ```
#![allow(non_snake_case)]

pub mod broad;
mod config;
mod filter;
mod sim;
#[cfg(test)]
mod tests;
mod tilt;

pub use config::{broad_config, AhrsConfig, MagMode};
#[allow(deprecated)]
pub use filter::wrap_angle;
pub use filter::{attitude_from_acc_mag, euler_zyx, Ahrs, AhrsStats, MagOutcome};
pub use sim::{simulate, Disturbance, Sample, SimConfig};
pub use tilt::{specific_force_at_rest, tilt_from_specific_force, tilt_jacobian, TiltKf};

use estimator_core::model;

/// Standard gravity (m/s²).
pub const GRAVITY: f64 = 9.80665;

// ---------------------------------------------------------------------------------------------
// (b) The AHRS: its model, declared on the attitude itself (the filter is in filter.rs).
// ---------------------------------------------------------------------------------------------

/// The AHRS model, written on the attitude itself: the state is the attitude q (a rotation
/// field, q_nav←body, ENU) and the gyro bias b; the input is the gyro reading. `#[model]`
/// derives its error-state Jacobians in the tangent space (δθ in the body frame, q = q̂ ⊗
/// Exp(δθ), and δb), so no error model is written by hand. No noise is declared: [`Ahrs`]
/// supplies Q and R from its [`AhrsConfig`].
// ANCHOR: ahrs_attitude_model
// ANCHOR: real_ahrs_attitude_model
#[model]
pub mod attitude {
    use estimator_core::nalgebra::{UnitQuaternion, Vector3};

    /// The attitude and the gyro bias.
    #[derive(Debug, Clone, Copy, PartialEq)]
    pub struct State {
        /// The attitude q_nav←body (ENU); its error is a body-frame rotation vector (rad).
        #[unit("rad")]
        pub q: UnitQuaternion<f64>,
        /// The gyro bias (rad/s).
        #[unit("rad/s")]
        pub b: Vector3<f64>,
    }

    /// The gyro reading, held over the step; its white noise is the process noise.
    #[derive(Debug, Clone, Copy, PartialEq)]
    pub struct Input {
        /// Angular rate (rad/s, body frame).
        pub gyro: Vector3<f64>,
    }

    /// q' = q ⊗ Exp((ω − b) dt), b' = b. F and G are taken to first order in dt, F ≈ I + F_c dt
    /// as the textbook error-state AHRS writes it (`first_order`; without it they are exact,
    /// Exp(−ω̂ dt) and J_r(ω̂ dt) dt).
    #[process(first_order)]
    pub fn step(x: &State, u: &Input, dt: f64) -> State {
        State {
            q: x.q * UnitQuaternion::from_scaled_axis((u.gyro - x.b) * dt),
            b: x.b,
        }
    }

    /// The accelerometer at rest: the specific force Rᵀ g_n, `g_n` = (0, 0, g) in ENU.
    #[measurement]
    pub fn accelerometer(x: &State, g_n: &Vector3<f64>) -> Vector3<f64> {
        x.q.inverse() * g_n
    }

    /// The magnetometer: the Earth field `m_n` (ENU) in the body frame, Rᵀ m_n.
    #[measurement]
    pub fn magnetometer(x: &State, m_n: &Vector3<f64>) -> Vector3<f64> {
        x.q.inverse() * m_n
    }

    /// The heading of the measured field taken as a measurement of the rotation about the
    /// navigation vertical alone: `psi` (the declination) plus the vertical component of
    /// Log(q ⊗ q_ref⁻¹), the rotation from the reference attitude `q_ref` (the nominal one) in
    /// ENU, to first order 2 vec(q ⊗ q_ref⁻¹). Its H on δθ is e_zᵀ R̂, so a heading innovation
    /// turns the attitude about the vertical and never tilts it. An angle: its innovations are
    /// wrapped to (−π, π].
    #[measurement(angle)]
    pub fn mag_yaw(x: &State, q_ref: &UnitQuaternion<f64>, psi: f64) -> f64 {
        psi + 2.0 * (x.q * q_ref.inverse()).k
    }

    /// The gyro at rest: it reads its bias alone (a zero-rate update).
    #[measurement]
    pub fn gyro_at_rest(x: &State) -> Vector3<f64> {
        x.b
    }
}
// ANCHOR_END: real_ahrs_attitude_model
// ANCHOR_END: ahrs_attitude_model
