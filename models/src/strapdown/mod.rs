//! The 15-state strapdown INS in NED with an error-state (multiplicative) attitude, and its
//! loosely coupled GNSS integration.
//!
//! # Design
//!
//! - **Nominal state** ([`Nominal`]): geodetic position (latitude, longitude, ellipsoidal
//!   height), NED velocity, the body-to-NED attitude as a unit quaternion, and the accelerometer
//!   and gyro bias estimates. Geodetic rather than a local tangent-plane position because the
//!   local-level NED frame *moves* with the vehicle: gravity, the Earth rate and the transport
//!   rate are functions of latitude and height, and GNSS delivers latitude, longitude and height.
//!   [`mechanise`] integrates it with full-precision nonlinear equations (quaternion update
//!   q' = exp(−ω_in dt) ⊗ q ⊗ exp(ω_ib dt), so nothing is singular at pitch ±90°).
//! - **Error state** ([`error_state`], written in the model language): 15 states
//!   δp (NED metres), δv (m/s), δθ (rad, C_true = (I + [δθ×]) Ĉ), δb_a, δb_g. Its process is
//!   the propagation of the *true* state written as nominal + error through one step of the
//!   same discrete mechanisation, minus the nominal propagation; the nominal quantities (Ĉ,
//!   bias-corrected f and ω, latitude, height, velocity, radii, dt, the switches) are runtime
//!   parameters. The macro differentiates it at δx = 0, so F and G are the exact linearisation
//!   of the mechanisation the filter runs, not a hand-derived copy of it.
//! - **Measurements** ([`error_state::position`], [`error_state::velocity`]): the GNSS antenna
//!   position z = p + C l and velocity z = v + C (ω_ib × l) − ω_in × (C l), with the known lever
//!   arm l (body frame), in NED about the nominal IMU position.
//! - **Closed loop** ([`Ins`], an [`Eskf`] on [`Nominal`]): after each update the error estimate
//!   is injected into the nominal state (its [`Inject`]) and reset to zero. The reset Jacobian (I − ½[δθ×] on the attitude block) is
//!   taken as identity, as KF-GINS does: δθ is of order of the attitude σ, so it is a
//!   second-order effect.
//! - **Noise** from datasheet figures through [`estimator_core::noise`]: VRW and ARW as white
//!   input noise, bias instabilities as first-order Gauss–Markov biases ([`ImuNoise`]).
//! - **Alignment** ([`align`], [`level`]): at rest, roll and pitch by the course's coarse
//!   levelling of the mean specific force ([`coarse_level`]: tan φ = −f_y/f_z,
//!   tan θ = f_x/√(f_y² + f_z²)) and the heading from the levelled mean magnetometer reading
//!   plus the declination ([`heading_from_magnetometer`], the course's ψ_true = ψ_magnetic
//!   corrected by the declination); each with a σ from the sensor noise, the averaging and
//!   the accelerometer bias, and an initial covariance that keeps the tilt's correlation
//!   with the accelerometer bias ([`Alignment::initial_covariance`]). Once moving, the
//!   heading from the GNSS velocity ([`heading_from_velocity`], σ from
//!   [`heading_sigma_from_velocity`]) through [`Ins::set_heading`] and [`Ins::reset_to_fix`].
//! - **Simulator** ([`simulate`]): a truth trajectory integrated with [`mechanise`] itself,
//!   a biased, noisy IMU, GNSS with outages and a magnetometer reading the Earth field
//!   ([`SimConfig::mag_field`], by default the field near Boulder, [`BOULDER_FIELD`]),
//!   seeded.
//!
//! # Example
//!
//! A stationary IMU at an attitude nobody told the filter, aligned from its accelerometers
//! and magnetometer, then filtered with GNSS fixes.
//!
//! ```
//! use estimator_core::nalgebra::Vector3;
//! use estimator_models::strapdown::{
//!     align, simulate, AlignmentConfig, Ins, Motion, Nominal, SimConfig, Switches,
//! };
//!
//! let cfg = SimConfig { duration: 20.0, motion: Motion::Stationary, ..SimConfig::default() };
//! let data = simulate(&cfg, 1).unwrap();
//! // Roll, pitch and heading from the first two seconds (200 IMU samples, 20 magnetometer
//! // readings), with the declination of the simulated field.
//! let sensors =
//!     AlignmentConfig::new(&cfg.noise, cfg.imu_dt(), cfg.mag_std, cfg.declination()).unwrap();
//! let a = align(&data[..200], &sensors).unwrap();
//! let (r0, p0, y0) = data[0].truth.q.euler_angles();
//! let s = a.sigmas(); // σ of roll, pitch, heading: about 0.1, 0.1 and 1 mrad
//! assert!((a.roll - r0).abs() < 3.0 * s.x && (a.pitch - p0).abs() < 3.0 * s.y);
//! assert!((a.heading - y0).abs() < 3.0 * s.z && s.z < 2e-3);
//!
//! let truth = &data[200].truth;
//! let start = Nominal { q: a.attitude(), ..Nominal::at_rest(truth.lat, truth.lon, truth.h) };
//! let P0 = a.initial_covariance(1.0, 0.1, 1e-4);
//! let mut ins = Ins::with_covariance(start, P0, cfg.noise, Switches::ALL).unwrap();
//! // Fuse the fix of an epoch (if any), then propagate with its IMU sample to the next one.
//! for e in &data[200..data.len() - 1] {
//!     if let Some(fix) = &e.gnss {
//!         ins.update_position(&fix.lla, &fix.position_covariance(), &cfg.lever, None).unwrap();
//!     }
//!     ins.predict(&e.f, &e.w, cfg.imu_dt()).unwrap();
//! }
//! let last = &data.last().unwrap().truth;
//! let error = ins.error_against(last);
//! assert!(error.fixed_rows::<2>(0).norm() < 1.0); // horizontal position within 1 m
//! ```
#![allow(non_snake_case)]
// The error model's process takes the nominal quantities as its parameters, one by one.
#![allow(clippy::too_many_arguments)]

use estimator_core::eskf::{Eskf, Inject};
use estimator_core::gating::{Gate, Gated};
use estimator_core::model;
use estimator_core::nalgebra::{Matrix3, SMatrix, SVector, UnitQuaternion, Vector3};
use estimator_core::noise::{AngleRandomWalk, GaussMarkov, VelocityRandomWalk};
use estimator_core::{ProcessNoise, QNoise, Result};
use rand::{Rng, SeedableRng};
use rand_distr::StandardNormal;

/// The error-state model: 15 states, the IMU noise as input, the GNSS antenna position and
/// velocity through a known lever arm.
#[model]
pub mod error_state {
    use estimator_core::nalgebra::{Matrix3, Vector3};

    /// Earth rotation rate (WGS84), rad/s.
    pub const OMEGA_IE: f64 = 7.292115e-5;
    /// WGS84 semi-major axis a (m).
    pub const A: f64 = 6378137.0;
    /// WGS84 flattening f.
    pub const FLAT: f64 = 1.0 / 298.257223563;
    /// WGS84 first eccentricity squared e².
    pub const E2: f64 = 0.00669437999014;
    /// Normal gravity at the equator γ_e (m/s²).
    pub const GAMMA_E: f64 = 9.7803253359;
    /// Somigliana's constant k = b γ_p / (a γ_e) − 1.
    pub const SOMIGLIANA_K: f64 = 0.00193185265241;
    /// m = ω² a² b / GM.
    pub const M_RATIO: f64 = 0.00344978650684;

    /// The error state: true = nominal + error (attitude: C_true = (I + [δθ×]) Ĉ).
    pub struct State {
        /// Position error in NED (m).
        pub dp: Vector3<f64>,
        /// Velocity error in NED (m/s).
        pub dv: Vector3<f64>,
        /// Attitude error, a small rotation of the NED frame (rad).
        pub dth: Vector3<f64>,
        /// Accelerometer bias error (m/s²), Gauss–Markov.
        #[random_walk(std = 1e-5)]
        pub dba: Vector3<f64>,
        /// Gyro bias error (rad/s), Gauss–Markov.
        #[random_walk(std = 1e-7)]
        pub dbg: Vector3<f64>,
    }

    /// The IMU's white noise over one sample (its value is zero; only its covariance is used).
    pub struct Input {
        /// Specific-force noise (m/s²).
        #[noise(std = 0.01)]
        pub na: Vector3<f64>,
        /// Angular-rate noise (rad/s).
        #[noise(std = 0.001)]
        pub ng: Vector3<f64>,
    }

    // ANCHOR: sensors_gravity
    /// Normal gravity (m/s², positive down) at latitude `lat` (rad) and ellipsoidal height `h`
    /// (m): Somigliana's formula with the second-order height term,
    /// γ = γ₀(φ) (1 − 2/a (1 + f + m − 2 f sin²φ) h + 3 h²/a²).
    pub fn gravity(lat: f64, h: f64) -> f64 {
        let s2 = lat.sin() * lat.sin();
        let g0 = GAMMA_E * (1.0 + SOMIGLIANA_K * s2) / (1.0 - E2 * s2).sqrt();
        g0 * (1.0 - 2.0 / A * (1.0 + FLAT + M_RATIO - 2.0 * FLAT * s2) * h + 3.0 * h * h / (A * A))
    }
    // ANCHOR_END: sensors_gravity

    // ANCHOR: sensors_earth_rate
    /// The Earth rate in NED, ω_ie = Ω (cos φ, 0, −sin φ).
    pub fn earth_rate(lat: f64) -> Vector3<f64> {
        Vector3::new(OMEGA_IE * lat.cos(), 0.0, -OMEGA_IE * lat.sin())
    }
    // ANCHOR_END: sensors_earth_rate

    /// The transport rate in NED, ω_en = (v_E/(R_N+h), −v_N/(R_M+h), −v_E tan φ/(R_N+h)).
    pub fn transport_rate(lat: f64, h: f64, v: &Vector3<f64>, rm: f64, rn: f64) -> Vector3<f64> {
        Vector3::new(v.y / (rn + h), -v.x / (rm + h), -v.y * lat.tan() / (rn + h))
    }

    // ANCHOR: sensors_acceleration
    /// The NED acceleration: C f − (2ω_ie + ω_en) × v + γ.
    pub fn acceleration(
        c_f: &Vector3<f64>,
        wie: &Vector3<f64>,
        wen: &Vector3<f64>,
        v: &Vector3<f64>,
        g: f64,
        coriolis: f64,
    ) -> Vector3<f64> {
        c_f - (wie * 2.0 + wen).cross(v) * coriolis + Vector3::new(0.0, 0.0, g)
    }
    // ANCHOR_END: sensors_acceleration

    /// The nominal quantities one step of the error model is linearised about, grouped: the
    /// nominal latitude `lat`, height `h`, meridian and normal radii `rm`, `rn`, velocity `v`,
    /// attitude `c` (body to NED); the bias-corrected specific force `f`; the switches `earth`,
    /// `transport`, `coriolis` (1 on, 0 off); the Gauss–Markov factors e^{−dt/τ} of the biases
    /// `phi_a`, `phi_g`. The lever-arm and tightly coupled models take the same struct.
    #[derive(Debug, Clone, Copy, PartialEq)]
    pub struct StepNominal {
        /// Nominal latitude φ (rad).
        pub lat: f64,
        /// Nominal ellipsoidal height (m).
        pub h: f64,
        /// Meridian radius of curvature R_M (m).
        pub rm: f64,
        /// Normal radius of curvature R_N (m).
        pub rn: f64,
        /// Nominal NED velocity (m/s).
        pub v: Vector3<f64>,
        /// Nominal attitude, body to NED.
        pub c: Matrix3<f64>,
        /// Bias-corrected specific force (m/s²).
        pub f: Vector3<f64>,
        /// 1 with the Earth rate, 0 without.
        pub earth: f64,
        /// 1 with the transport rate, 0 without.
        pub transport: f64,
        /// 1 with the Coriolis term, 0 without.
        pub coriolis: f64,
        /// Accelerometer-bias Gauss–Markov factor e^{−dt/τ_a}.
        pub phi_a: f64,
        /// Gyro-bias Gauss–Markov factor e^{−dt/τ_g}.
        pub phi_g: f64,
    }

    // ANCHOR: gnss_ins_error_step
    /// One step of the error: the true state (nominal + error, with the true IMU errors)
    /// through one step of the discrete mechanisation, minus the nominal through the same step
    /// `dt` from the nominal quantities `n`.
    #[process]
    pub fn step(x: &State, u: &Input, dt: f64, n: &StepNominal) -> State {
        let (lat, h, rm, rn) = (n.lat, n.h, n.rm, n.rn);
        let (v, c, f) = (&n.v, &n.c, &n.f);
        let (earth, transport, coriolis) = (n.earth, n.transport, n.coriolis);
        // The truth in terms of nominal + error.
        let lat_t = lat + x.dp.x / (rm + h);
        let h_t = h - x.dp.z;
        let v_t = v + x.dv;
        let f_t = f - x.dba - u.na;
        // Rates of the nominal and of the truth.
        let wie = earth_rate(lat) * earth;
        let wen = transport_rate(lat, h, v, rm, rn) * transport;
        let wie_t = earth_rate(lat_t) * earth;
        let wen_t = transport_rate(lat_t, h_t, &v_t, rm, rn) * transport;
        // Accelerations.
        let cf = c * f;
        let cf_t = c * f_t;
        let a = acceleration(&cf, &wie, &wen, v, gravity(lat, h), coriolis);
        let a_t = acceleration(
            &(cf_t + x.dth.cross(&cf_t)),
            &wie_t,
            &wen_t,
            &v_t,
            gravity(lat_t, h_t),
            coriolis,
        );
        let clat = lat.cos();
        let clat_t = lat_t.cos();
        State {
            dp: Vector3::new(
                x.dp.x + (rm + h) * (v_t.x / (rm + h_t) - v.x / (rm + h)) * dt,
                x.dp.y
                    + (rn + h)
                        * clat
                        * (v_t.y / ((rn + h_t) * clat_t) - v.y / ((rn + h) * clat))
                        * dt,
                x.dp.z + x.dv.z * dt,
            ),
            dv: x.dv + (a_t - a) * dt,
            dth: x.dth
                - (wie_t + wen_t - wie - wen) * dt
                - (wie + wen).cross(&x.dth) * dt
                - c * (x.dbg + u.ng) * dt,
            dba: x.dba * n.phi_a,
            dbg: x.dbg * n.phi_g,
        }
    }

    // ANCHOR_END: gnss_ins_error_step
    // ANCHOR: gnss_ins_position
    /// GNSS antenna position in NED about the nominal IMU position: z = δp + C_true l, with
    /// C_true l = Ĉ l + δθ × Ĉ l. The innovation is z − Ĉ l.
    #[measurement(std = 0.5)]
    pub fn position(x: &State, c: &Matrix3<f64>, lever: &Vector3<f64>) -> Vector3<f64> {
        let l = c * lever;
        x.dp + l + x.dth.cross(&l)
    }

    // ANCHOR_END: gnss_ins_position
    /// GNSS antenna velocity minus the nominal IMU velocity:
    /// z = δv + C_true (ω_true × l) − ω_in × (C_true l), with ω_true = ŵ − δb_g (`w` the
    /// bias-corrected gyro rate, `w_in` the nominal ω_in in NED).
    #[measurement(std = 0.05)]
    pub fn velocity(
        x: &State,
        c: &Matrix3<f64>,
        w: &Vector3<f64>,
        w_in: &Vector3<f64>,
        lever: &Vector3<f64>,
    ) -> Vector3<f64> {
        let cl = c * lever;
        let cl_t = cl + x.dth.cross(&cl);
        let rot = c * (w - x.dbg).cross(lever);
        x.dv + rot + x.dth.cross(&rot) - w_in.cross(&cl_t)
    }
}

use error_state::{earth_rate, gravity, transport_rate, State, A, E2};

/// The strapdown part of an error state that extends [`error_state::State`] by components after
/// its 15 (the lever arm, the receiver clock): its first 15 components.
pub(crate) fn ins_part<const N: usize>(x: &SVector<f64, N>) -> SVector<f64, 15> {
    const {
        assert!(
            N >= State::DIM,
            "an extended error state has the strapdown 15 first"
        )
    };
    x.fixed_rows::<15>(0).into_owned()
}

/// The vector of an error state that extends [`error_state::State`] whose strapdown part is `x`
/// and whose other components are zero (the inverse of [`ins_part`] on its part).
pub(crate) fn with_ins_part<const N: usize>(x: &SVector<f64, 15>) -> SVector<f64, N> {
    const {
        assert!(
            N >= State::DIM,
            "an extended error state has the strapdown 15 first"
        )
    };
    let mut v = SVector::<f64, N>::zeros();
    v.fixed_rows_mut::<15>(0).copy_from(x);
    v
}

mod align;
mod filter;
mod noise;
mod nominal;
mod sim;
#[cfg(test)]
mod tests;

pub use align::*;
pub use filter::*;
pub use noise::*;
pub use nominal::*;
pub use sim::*;
