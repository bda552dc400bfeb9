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

/// Meridian and normal (prime vertical) radii of curvature (R_M, R_N) of the WGS84 ellipsoid at
/// latitude `lat` (rad).
pub fn radii(lat: f64) -> (f64, f64) {
    let w = 1.0 - E2 * lat.sin().powi(2);
    let rn = A / w.sqrt();
    let rm = A * (1.0 - E2) / (w * w.sqrt());
    (rm, rn)
}

/// Which rotation terms the mechanisation and the error model include.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Switches {
    /// The Earth rate ω_ie, in the attitude update and (with `coriolis`) in the velocity.
    pub earth: bool,
    /// The transport rate ω_en, in the attitude update and (with `coriolis`) in the velocity.
    pub transport: bool,
    /// The Coriolis and centripetal term −(2ω_ie + ω_en) × v of the velocity equation.
    pub coriolis: bool,
}

impl Switches {
    /// Every term on: the full NED mechanisation.
    pub const ALL: Switches = Switches {
        earth: true,
        transport: true,
        coriolis: true,
    };
    /// Every term off: a non-rotating flat Earth (gravity still from latitude and height).
    pub const NONE: Switches = Switches {
        earth: false,
        transport: false,
        coriolis: false,
    };

    fn factors(&self) -> (f64, f64, f64) {
        let f = |b: bool| if b { 1.0 } else { 0.0 };
        (f(self.earth), f(self.transport), f(self.coriolis))
    }
}

/// The nominal (whole) navigation state of the strapdown INS.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Nominal {
    /// Geodetic latitude (rad).
    pub lat: f64,
    /// Longitude (rad).
    pub lon: f64,
    /// Ellipsoidal height (m).
    pub h: f64,
    /// Velocity in NED (m/s).
    pub v: Vector3<f64>,
    /// Attitude, body (forward-right-down) to NED.
    pub q: UnitQuaternion<f64>,
    /// Accelerometer bias (m/s²).
    pub ba: Vector3<f64>,
    /// Gyro bias (rad/s).
    pub bg: Vector3<f64>,
}

impl Nominal {
    /// At rest at (`lat`, `lon`, `h`), level and heading north, with zero biases.
    pub fn at_rest(lat: f64, lon: f64, h: f64) -> Nominal {
        Nominal {
            lat,
            lon,
            h,
            v: Vector3::zeros(),
            q: UnitQuaternion::identity(),
            ba: Vector3::zeros(),
            bg: Vector3::zeros(),
        }
    }

    /// The rotation matrix C (body to NED).
    pub fn rotation(&self) -> Matrix3<f64> {
        self.q.to_rotation_matrix().into_inner()
    }

    /// The Earth rate and the transport rate in NED, each zero where switched off.
    pub fn rates(&self, switches: Switches) -> (Vector3<f64>, Vector3<f64>) {
        let (earth, transport, _) = switches.factors();
        let (rm, rn) = radii(self.lat);
        (
            earth_rate(self.lat) * earth,
            transport_rate(self.lat, self.h, &self.v, rm, rn) * transport,
        )
    }

    /// The offset of `lla` = (latitude, longitude, height) from this position, in NED metres
    /// (first order, good to millimetres over kilometres).
    pub fn ned_offset_of(&self, lla: &Vector3<f64>) -> Vector3<f64> {
        let (rm, rn) = radii(self.lat);
        Vector3::new(
            (lla.x - self.lat) * (rm + self.h),
            (lla.y - self.lon) * (rn + self.h) * self.lat.cos(),
            -(lla.z - self.h),
        )
    }

    /// The state `other` minus this one in the error state's coordinates: position as the NED
    /// offset of `other` from this one, then velocity, attitude (the rotation vector of
    /// C_other Cᵀ), accelerometer and gyro biases, each `other` − `self`.
    pub fn error_to(&self, other: &Nominal) -> SVector<f64, 15> {
        State {
            dp: self.ned_offset_of(&Vector3::new(other.lat, other.lon, other.h)),
            dv: other.v - self.v,
            dth: (other.q * self.q.inverse()).scaled_axis(),
            dba: other.ba - self.ba,
            dbg: other.bg - self.bg,
        }
        .to_vector()
    }

    /// This (true) state displaced by an error drawn from the prior σ `sd` — its first nine
    /// entries, position (NED m), velocity (m/s) and attitude (rad), drawn in that order from
    /// `rng` — with zero bias estimates (the simulator draws the true biases from the same σ): a
    /// filter's start whose error is what P0 says it is. `sd` must have at least nine entries; a
    /// shorter one is a compile error, not a panic.
    pub fn perturbed<const N: usize, R: Rng + ?Sized>(
        &self,
        sd: &SVector<f64, N>,
        rng: &mut R,
    ) -> Nominal {
        const {
            assert!(
                N >= 9,
                "perturbed needs the nine σ of position, velocity and attitude"
            )
        };
        let mut g = || rng.sample::<f64, _>(StandardNormal);
        let dp = Vector3::new(sd[0] * g(), sd[1] * g(), sd[2] * g());
        let dv = Vector3::new(sd[3] * g(), sd[4] * g(), sd[5] * g());
        let dth = Vector3::new(sd[6] * g(), sd[7] * g(), sd[8] * g());
        let lla = self.displaced(&-dp);
        Nominal {
            lat: lla.x,
            lon: lla.y,
            h: lla.z,
            v: self.v - dv,
            q: UnitQuaternion::from_scaled_axis(-dth) * self.q,
            ba: Vector3::zeros(),
            bg: Vector3::zeros(),
        }
    }

    /// The geodetic position displaced by `d` in NED metres.
    pub fn displaced(&self, d: &Vector3<f64>) -> Vector3<f64> {
        let (rm, rn) = radii(self.lat);
        Vector3::new(
            self.lat + d.x / (rm + self.h),
            self.lon + d.y / ((rn + self.h) * self.lat.cos()),
            self.h - d.z,
        )
    }

    /// The GNSS antenna's position (latitude, longitude, height) and NED velocity for the lever
    /// arm `lever` (body frame) and the bias-corrected body rate `w`.
    pub fn antenna(
        &self,
        lever: &Vector3<f64>,
        w: &Vector3<f64>,
        switches: Switches,
    ) -> (Vector3<f64>, Vector3<f64>) {
        let c = self.rotation();
        let cl = c * lever;
        let (wie, wen) = self.rates(switches);
        let v = self.v + c * w.cross(lever) - (wie + wen).cross(&cl);
        (self.displaced(&cl), v)
    }
}

// ANCHOR: sensors_mechanise
/// One step of the strapdown mechanisation in NED from the IMU sample (`f_meas`, `w_meas`)
/// over `dt`: the biases are subtracted, then
///
/// - attitude: q' = exp(−ω_in dt) ⊗ q ⊗ exp(ω_ib dt) (quaternion, no singularity),
/// - velocity: v' = v + (C f − (2ω_ie + ω_en) × v + γ(φ, h)) dt,
/// - position: φ' = φ + v̄_N/(R_M+h) dt, λ' = λ + v̄_E/((R_N+h) cos φ) dt, h' = h − v̄_D dt with
///   v̄ = (v + v')/2,
///
/// with the terms of `switches`. The biases are carried over unchanged.
pub fn mechanise(
    n: &Nominal,
    f_meas: &Vector3<f64>,
    w_meas: &Vector3<f64>,
    dt: f64,
    switches: Switches,
) -> Nominal {
    let (_, _, coriolis) = switches.factors();
    let c = n.rotation();
    let f = f_meas - n.ba;
    let w = w_meas - n.bg;
    let (rm, rn) = radii(n.lat);
    let (wie, wen) = n.rates(switches);
    let a = error_state::acceleration(&(c * f), &wie, &wen, &n.v, gravity(n.lat, n.h), coriolis);
    let v = n.v + a * dt;
    let vm = (n.v + v) * 0.5;
    let q = UnitQuaternion::from_scaled_axis(-(wie + wen) * dt)
        * n.q
        * UnitQuaternion::from_scaled_axis(w * dt);
    Nominal {
        lat: n.lat + vm.x / (rm + n.h) * dt,
        lon: n.lon + vm.y / ((rn + n.h) * n.lat.cos()) * dt,
        h: n.h - vm.z * dt,
        v,
        q,
        ba: n.ba,
        bg: n.bg,
    }
}
// ANCHOR_END: sensors_mechanise

// ANCHOR: sensors_coarse_level
/// Roll and pitch (rad) of a body (forward-right-down) at rest from its averaged specific force
/// `f` (at rest f = −Cᵀ γ, i.e. (0, 0, −g) when level): the course's coarse levelling,
/// φ = atan2(−f_y, −f_z), θ = atan2(f_x, √(f_y² + f_z²)). (The course writes them for the
/// reading of gravity, −f, with tan φ = −f_y/f_z and tan θ = f_x/√(f_y² + f_z²) up to the sign
/// convention of its axes.)
pub fn coarse_level(f: &Vector3<f64>) -> (f64, f64) {
    let roll = (-f.y).atan2(-f.z);
    let pitch = f.x.atan2((f.y * f.y + f.z * f.z).sqrt());
    (roll, pitch)
}
// ANCHOR_END: sensors_coarse_level

/// Heading (rad, from north towards east) of a horizontal NED velocity: atan2(v_E, v_N). Only
/// meaningful when the vehicle moves forward at a speed well above the velocity noise.
pub fn heading_from_velocity(v: &Vector3<f64>) -> f64 {
    v.y.atan2(v.x)
}

/// Heading (rad) from a magnetometer reading `m` (body frame) given roll and pitch and the
/// magnetic declination (rad, east positive): the reading is levelled and
/// ψ = atan2(−m_y', m_x') + declination.
pub fn heading_from_magnetometer(m: &Vector3<f64>, roll: f64, pitch: f64, declination: f64) -> f64 {
    let level = UnitQuaternion::from_euler_angles(roll, pitch, 0.0) * m;
    (-level.y).atan2(level.x) + declination
}

/// The Earth's magnetic field in NED from its elements: total intensity `total` (any field
/// unit, e.g. µT), inclination (dip) `inclination` (rad, positive down) and declination
/// `declination` (rad, east positive): B_n = F (cos I cos D, cos I sin D, sin I).
pub fn earth_field(total: f64, inclination: f64, declination: f64) -> Vector3<f64> {
    let (i, d) = (inclination, declination);
    Vector3::new(i.cos() * d.cos(), i.cos() * d.sin(), i.sin()) * total
}

/// The σ (rad) of [`heading_from_velocity`] for a velocity `v` with white noise σ
/// `velocity_std` per axis: the noise across the track over the horizontal speed,
/// σ_ψ = σ_v / √(v_N² + v_E²) (first order, and for a vehicle moving along its heading, no
/// side-slip). Infinite at rest.
pub fn heading_sigma_from_velocity(v: &Vector3<f64>, velocity_std: f64) -> f64 {
    velocity_std / v.xy().norm()
}

/// What an [`align`]ment knows about the sensors it averages.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AlignmentConfig {
    /// White noise σ of one accelerometer sample, per axis (m/s²).
    pub accel_std: f64,
    /// σ of the accelerometer bias, per axis (m/s²). The alignment takes the bias estimate as
    /// zero, as the filter it starts does, so the bias tilts the levelled frame.
    pub accel_bias_std: f64,
    /// White noise σ of one magnetometer reading, per axis (field units).
    pub mag_std: f64,
    /// σ of the magnetometer's residual hard-iron bias, per axis (field units); 0 for a
    /// calibrated magnetometer.
    pub mag_bias_std: f64,
    /// Magnetic declination D (rad, east positive): true heading = magnetic heading + D.
    pub declination: f64,
    /// σ of the declination (rad).
    pub declination_std: f64,
    /// The steepest field that still gives a heading (rad): a levelled mean field whose
    /// inclination is above this is refused, its horizontal part being too small.
    pub max_inclination: f64,
}

impl AlignmentConfig {
    /// For an IMU of noise `noise` sampled every `dt` (s): the accelerometer's white σ
    /// √(VRW²/dt) and its bias σ; a calibrated magnetometer of white σ `mag_std` (no hard-iron
    /// residual), a known `declination` (rad), fields up to 85° of inclination. Fails unless
    /// `dt` is finite and positive.
    pub fn new(
        noise: &ImuNoise,
        dt: f64,
        mag_std: f64,
        declination: f64,
    ) -> Result<AlignmentConfig> {
        Ok(AlignmentConfig {
            accel_std: noise.vrw.sample_variance(dt)?.sqrt(),
            accel_bias_std: noise.accel_bias.sigma(),
            mag_std,
            mag_bias_std: 0.0,
            declination,
            declination_std: 0.0,
            max_inclination: 85f64.to_radians(),
        })
    }

    fn check(&self) -> Result<()> {
        let sigmas = [
            self.accel_std,
            self.accel_bias_std,
            self.mag_std,
            self.mag_bias_std,
            self.declination_std,
        ];
        if !sigmas.iter().all(|s| s.is_finite() && *s >= 0.0) {
            return Err(estimator_core::Error::InvalidArgument {
                what: "alignment configuration",
                reason: "a σ is negative or not finite",
            });
        }
        let inclination =
            self.max_inclination > 0.0 && self.max_inclination < std::f64::consts::FRAC_PI_2;
        if !(self.declination.is_finite() && inclination) {
            return Err(estimator_core::Error::InvalidArgument {
                what: "alignment configuration",
                reason: "the declination must be finite and the maximum inclination in (0, π/2)",
            });
        }
        Ok(())
    }
}

/// An initial attitude from a stationary span: roll and pitch by coarse levelling, the heading
/// from the magnetometer ([`align`]) or given ([`level`]), and the covariance of their errors.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Alignment {
    /// Roll φ (rad).
    pub roll: f64,
    /// Pitch θ (rad).
    pub pitch: f64,
    /// Heading ψ (rad, in (−π, π]).
    pub heading: f64,
    /// The covariance of the errors (estimate − truth) of (roll, pitch, heading) (rad²).
    pub covariance: Matrix3<f64>,
    /// ∂(φ, θ, ψ)/∂f̄: how an error of the mean specific force (the accelerometer bias among
    /// its causes) moves the three angles (rad per m/s²).
    pub accel_jacobian: Matrix3<f64>,
    /// The accelerometer bias σ the covariance assumes (m/s²).
    pub accel_bias_std: f64,
    /// The accelerometer samples averaged.
    pub accel_samples: usize,
    /// The magnetometer readings averaged (0 for a heading given to [`level`]).
    pub mag_samples: usize,
}

impl Alignment {
    /// The standard deviations of roll, pitch and heading (rad).
    pub fn sigmas(&self) -> Vector3<f64> {
        self.covariance.diagonal().map(f64::sqrt)
    }

    /// The attitude (body to NED) of the three angles.
    pub fn attitude(&self) -> UnitQuaternion<f64> {
        UnitQuaternion::from_euler_angles(self.roll, self.pitch, self.heading)
    }

    /// The map M from small Euler-angle changes (δφ, δθ, δψ) to the rotation vector of the
    /// NED frame they make, C(e + δe) C(e)ᵀ ≈ I + [(M δe)×]: its columns are the roll axis
    /// R_z(ψ) R_y(θ) x, the pitch axis R_z(ψ) y and the down axis z, in NED.
    pub fn euler_to_rotation(&self) -> Matrix3<f64> {
        let (st, ct) = self.pitch.sin_cos();
        let (sp, cp) = self.heading.sin_cos();
        Matrix3::new(ct * cp, -sp, 0.0, ct * sp, cp, 0.0, -st, 0.0, 1.0)
    }

    /// The covariance of the attitude error in the error state's coordinates, δθ with
    /// C_true = (I + [δθ×]) Ĉ: M Σ Mᵀ for Σ = [`Alignment::covariance`] and
    /// M = [`Alignment::euler_to_rotation`].
    pub fn attitude_covariance(&self) -> Matrix3<f64> {
        let M = self.euler_to_rotation();
        let P = M * self.covariance * M.transpose();
        (P + P.transpose()) * 0.5
    }

    /// The initial covariance P0 of an [`Ins`] started at this attitude with zero bias
    /// estimates: independent position (m), velocity (m/s) and gyro-bias (rad/s) errors of
    /// σ `position`, `velocity`, `gyro_bias`; the attitude block
    /// [`Alignment::attitude_covariance`]; the accelerometer bias σ of the alignment; and the
    /// covariance of the attitude with the accelerometer bias, Cov(δθ, δb_a) = −σ_ba² M J_f
    /// (J_f = [`Alignment::accel_jacobian`]). The last is what levelling leaves behind: a
    /// horizontal accelerometer bias b tilts the levelled frame by about b/g, so tilt and bias
    /// are known together far better than each alone (at rest only their sum is observable).
    ///
    /// For [`Ins::with_covariance`]; it is positive definite when the accelerometer's white
    /// noise and the heading's variance are nonzero.
    pub fn initial_covariance(
        &self,
        position: f64,
        velocity: f64,
        gyro_bias: f64,
    ) -> SMatrix<f64, 15, 15> {
        let s = Ins::initial_sigmas(position, velocity, 0.0, 0.0, self.accel_bias_std, gyro_bias);
        let mut P = SMatrix::<f64, 15, 15>::from_diagonal(&s.component_mul(&s));
        let cross = -(self.euler_to_rotation() * self.accel_jacobian) * self.accel_bias_std.powi(2);
        P.fixed_view_mut::<3, 3>(State::DTH, State::DTH)
            .copy_from(&self.attitude_covariance());
        P.fixed_view_mut::<3, 3>(State::DTH, State::DBA)
            .copy_from(&cross);
        P.fixed_view_mut::<3, 3>(State::DBA, State::DTH)
            .copy_from(&cross.transpose());
        P
    }
}

/// The mean of `read` over the epochs of `span` that have a reading, and their number; an
/// error names the first non-finite reading by its epoch's index.
fn span_mean(
    span: &[Epoch],
    read: impl Fn(&Epoch) -> Option<Vector3<f64>>,
    what: &'static str,
) -> Result<(Vector3<f64>, usize)> {
    let mut sum = Vector3::zeros();
    let mut n = 0;
    for (index, e) in span.iter().enumerate() {
        if let Some(v) = read(e) {
            if !v.iter().all(|x| x.is_finite()) {
                return Err(estimator_core::Error::NonFinite { what, index });
            }
            sum += v;
            n += 1;
        }
    }
    if n == 0 {
        return Err(estimator_core::Error::InvalidArgument {
            what: "alignment span",
            reason: "holds no reading to average",
        });
    }
    Ok((sum / n as f64, n))
}

/// Coarse levelling of a mean specific force and its Jacobian ∂(φ, θ)/∂f (rows):
/// ∂φ/∂f = (0, f_z, −f_y)/(f_y² + f_z²), ∂θ/∂f = (ρ, −f_x f_y/ρ, −f_x f_z/ρ)/|f|² with
/// ρ = √(f_y² + f_z²). Fails where roll is undefined (ρ = 0: pitch ±90° or no force).
fn level_with_jacobian(f: &Vector3<f64>) -> Result<(f64, f64, Matrix3<f64>)> {
    let rho2 = f.y * f.y + f.z * f.z;
    let rho = rho2.sqrt();
    let n2 = f.norm_squared();
    if !(rho > 0.0 && rho2.is_finite()) {
        return Err(estimator_core::Error::InvalidArgument {
            what: "mean specific force",
            reason: "has no component across the body x axis (pitch ±90° or free fall): no roll",
        });
    }
    let (roll, pitch) = coarse_level(f);
    let mut J = Matrix3::zeros();
    J[(0, 1)] = f.z / rho2;
    J[(0, 2)] = -f.y / rho2;
    J[(1, 0)] = rho / n2;
    J[(1, 1)] = -f.x * f.y / (rho * n2);
    J[(1, 2)] = -f.x * f.z / (rho * n2);
    Ok((roll, pitch, J))
}

/// The angle `a` wrapped into (−π, π].
fn wrap(a: f64) -> f64 {
    let w = a.sin().atan2(a.cos());
    if w == -std::f64::consts::PI {
        std::f64::consts::PI
    } else {
        w
    }
}

/// Roll and pitch by coarse levelling of the mean specific force of the stationary span `span`
/// (the course's tan φ = −f_y/f_z, tan θ = f_x/√(f_y² + f_z²), see [`coarse_level`]), with a
/// heading `heading` (rad) of σ `heading_std` given by the caller: a guess with a large σ when
/// it is unknown, to be set later (e.g. by [`Ins::set_heading`] from the GNSS velocity once
/// moving).
///
/// The error of each angle is first order in the error δf̄ of the mean specific force, whose
/// covariance is (σ_f²/N + σ_ba²) I for N samples of white σ_f and a bias of σ_ba:
/// Σ = J_f Σ_f J_fᵀ, which for a body at rest is σ_θ = √(σ_f²/N + σ_ba²)/g and
/// σ_φ = √(σ_f²/N + σ_ba²)/(g cos θ), independent.
///
/// Fails on an empty span, a non-finite reading, a mean force with no component across the
/// body x axis, a bad configuration or a heading σ that is negative or not finite.
pub fn level(
    span: &[Epoch],
    cfg: &AlignmentConfig,
    heading: f64,
    heading_std: f64,
) -> Result<Alignment> {
    cfg.check()?;
    if !(heading.is_finite() && heading_std.is_finite() && heading_std >= 0.0) {
        return Err(estimator_core::Error::InvalidArgument {
            what: "given heading",
            reason: "the heading and its σ must be finite, the σ nonnegative",
        });
    }
    let (f, n) = span_mean(span, |e| Some(e.f), "accelerometer reading")?;
    let (roll, pitch, J) = level_with_jacobian(&f)?;
    let var_f = cfg.accel_std.powi(2) / n as f64 + cfg.accel_bias_std.powi(2);
    let mut covariance = J * J.transpose() * var_f;
    covariance[(2, 2)] = heading_std * heading_std;
    Ok(Alignment {
        roll,
        pitch,
        heading: wrap(heading),
        covariance,
        accel_jacobian: J,
        accel_bias_std: cfg.accel_bias_std,
        accel_samples: n,
        mag_samples: 0,
    })
}

/// The initial alignment at rest: roll and pitch by coarse levelling of the span's mean
/// specific force (as [`level`]), the heading from its mean magnetometer reading m̄ levelled
/// by them plus the declination (as [`heading_from_magnetometer`]:
/// m_l = R_y(θ) R_x(φ) m̄, ψ = atan2(−m_l,y, m_l,x) + D), each with its σ.
///
/// The heading's error is first order in the magnetometer's error, in the roll and pitch
/// errors and in the declination's: with B_h = |m_l,xy| the horizontal field,
/// ∂ψ/∂m = (m_l,y L₁ − m_l,x L₂)/B_h² (L₁, L₂ the first two rows of the levelling rotation),
/// ∂ψ/∂φ = sin θ + cos θ m_l,x m_l,z / B_h², ∂ψ/∂θ = m_l,y m_l,z / B_h², so
///
/// σ_ψ² = (σ_m²/N_m + σ_mb²)/B_h² + (∂ψ/∂φ, ∂ψ/∂θ) Σ_φθ (∂ψ/∂φ, ∂ψ/∂θ)ᵀ + σ_D²,
///
/// for N_m readings of white σ_m, a hard-iron residual σ_mb and a declination σ_D. For a
/// level body the middle term is tan² I (σ_f²/N + σ_ba²)/g²: a tilt error leaks the vertical
/// field into the horizontal one, tan I ≈ 2.2 times at 66° of inclination. The heading's
/// error is correlated with the roll and pitch errors through it, and [`Alignment::covariance`]
/// keeps that.
///
/// Fails (never panics) on an empty span or one without magnetometer readings, a non-finite
/// reading, a mean force with no component across the body x axis, a bad configuration, or a
/// levelled field steeper than [`AlignmentConfig::max_inclination`] (too close to vertical to
/// give a heading).
pub fn align(span: &[Epoch], cfg: &AlignmentConfig) -> Result<Alignment> {
    let mut a = level(span, cfg, 0.0, 0.0)?;
    let (m, n_m) = span_mean(span, |e| e.mag, "magnetometer reading")?;
    let L = UnitQuaternion::from_euler_angles(a.roll, a.pitch, 0.0)
        .to_rotation_matrix()
        .into_inner();
    let ml = L * m;
    let bh2 = ml.x * ml.x + ml.y * ml.y;
    let bh = bh2.sqrt();
    // The readings are finite, so neither side is NaN.
    if bh <= ml.norm() * cfg.max_inclination.cos() {
        return Err(estimator_core::Error::InvalidArgument {
            what: "magnetic field",
            reason: "too close to vertical (or zero) to give a heading",
        });
    }
    let (st, ct) = a.pitch.sin_cos();
    let d_roll = st + ct * ml.x * ml.z / bh2;
    let d_pitch = ml.y * ml.z / bh2;
    // The heading row of ∂(φ, θ, ψ)/∂f̄ through the levelling.
    let row = a.accel_jacobian.row(0) * d_roll + a.accel_jacobian.row(1) * d_pitch;
    a.accel_jacobian.set_row(2, &row);
    let var_f = cfg.accel_std.powi(2) / a.accel_samples as f64 + cfg.accel_bias_std.powi(2);
    let var_m = (cfg.mag_std.powi(2) / n_m as f64 + cfg.mag_bias_std.powi(2)) / bh2;
    let mut covariance = a.accel_jacobian * a.accel_jacobian.transpose() * var_f;
    covariance[(2, 2)] += var_m + cfg.declination_std.powi(2);
    a.covariance = covariance;
    a.heading = wrap(heading_from_magnetometer(
        &m,
        a.roll,
        a.pitch,
        cfg.declination,
    ));
    a.mag_samples = n_m;
    Ok(a)
}

/// IMU noise from datasheet figures: white noise (VRW, ARW) and bias instabilities as
/// first-order Gauss–Markov processes.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ImuNoise {
    /// Accelerometer velocity random walk.
    pub vrw: VelocityRandomWalk,
    /// Gyro angle random walk.
    pub arw: AngleRandomWalk,
    /// Accelerometer bias.
    pub accel_bias: GaussMarkov,
    /// Gyro bias.
    pub gyro_bias: GaussMarkov,
}

impl ImuNoise {
    // ANCHOR: sensors_tactical
    /// A tactical-grade IMU: VRW 0.05 m/s/√h, ARW 0.1 deg/√h, accelerometer bias instability
    /// 100 µg and gyro bias instability 2 deg/h, both with τ = 1 h.
    pub fn tactical() -> ImuNoise {
        ImuNoise {
            vrw: VelocityRandomWalk::mps_per_sqrt_hour(0.05).expect("valid figure"),
            arw: AngleRandomWalk::deg_per_sqrt_hour(0.1).expect("valid figure"),
            accel_bias: GaussMarkov::accel_bias_micro_g(100.0, 3600.0).expect("valid figure"),
            gyro_bias: GaussMarkov::gyro_bias_deg_per_hour(2.0, 3600.0).expect("valid figure"),
        }
    }
    // ANCHOR_END: sensors_tactical

    /// The error model's process noise over a step `dt`: the sample variances of the white
    /// noise and, on the bias states, the random-walk equivalent of the Gauss–Markov step.
    pub fn process_noise(&self, dt: f64) -> Result<ProcessNoise<15, 6>> {
        let (qa, qg) = (self.vrw.sample_variance(dt)?, self.arw.sample_variance(dt)?);
        let (ra, rg) = (
            self.accel_bias.random_walk_equivalent(dt)?,
            self.gyro_bias.random_walk_equivalent(dt)?,
        );
        let random_walk = State {
            dp: Vector3::zeros(),
            dv: Vector3::zeros(),
            dth: Vector3::zeros(),
            dba: Vector3::repeat(ra),
            dbg: Vector3::repeat(rg),
        };
        let input = error_state::Input {
            na: Vector3::repeat(qa),
            ng: Vector3::repeat(qg),
        };
        Ok(ProcessNoise {
            input_variance: input.to_vector(),
            random_walk: random_walk.to_vector(),
        })
    }
}

// ANCHOR: gnss_ins_inject
/// The closed loop's injection x̂ ← x̂ ⊕ δx: the position moved by δp (NED metres), the velocity
/// and the biases corrected by δv, δb_a, δb_g, the attitude turned by δθ (q ← Exp(δθ) ⊗ q, the
/// rotation of C_true = (I + [δθ×]) Ĉ). [`Ins`] injects after every accepted update and resets
/// the error to zero; the lever-arm and tightly coupled filters inject their first 15
/// components through this.
impl Inject<15> for Nominal {
    fn inject(&mut self, dx: &SVector<f64, 15>) {
        let e = State::from_vector(dx);
        let lla = self.displaced(&e.dp);
        self.lat = lla.x;
        self.lon = lla.y;
        self.h = lla.z;
        self.v += e.dv;
        self.q = UnitQuaternion::from_scaled_axis(e.dth) * self.q;
        self.ba += e.dba;
        self.bg += e.dbg;
    }
}
// ANCHOR_END: gnss_ins_inject

/// The closed-loop error-state INS: a nominal state propagated by [`mechanise`] and a 15-state
/// EKF on its error, injected into the nominal state and reset after every update (an
/// [`Eskf`]).
#[derive(Debug, Clone)]
pub struct Ins {
    eskf: Eskf<Nominal, 15>,
    noise: ImuNoise,
    switches: Switches,
    /// The last bias-corrected body rate (for the lever arm's velocity).
    w: Vector3<f64>,
}

/// The parameters of the error model [`error_state::Step`] for a step of `dt` from the nominal
/// state `n` with the specific-force reading `f_meas` (the bias estimate `n.ba` is removed), the
/// effects `switches` and the bias Gauss–Markov factors of `noise`. [`Ins::step_params`] is this
/// at the filter's own nominal state; an open-loop filter calls it at its free-running one.
///
/// # Errors
///
/// A `dt` that is not finite and nonnegative (from the Gauss–Markov discretisation).
pub fn step_params(
    n: &Nominal,
    noise: &ImuNoise,
    switches: Switches,
    f_meas: &Vector3<f64>,
    dt: f64,
) -> Result<error_state::StepParams> {
    let (rm, rn) = radii(n.lat);
    let (earth, transport, coriolis) = switches.factors();
    Ok(error_state::StepParams {
        dt,
        n: error_state::StepNominal {
            lat: n.lat,
            h: n.h,
            rm,
            rn,
            v: n.v,
            c: n.rotation(),
            f: f_meas - n.ba,
            earth,
            transport,
            coriolis,
            phi_a: noise.accel_bias.discretise(dt)?.phi,
            phi_g: noise.gyro_bias.discretise(dt)?.phi,
        },
    })
}

/// The nominal state through one step of [`mechanise`] with the IMU sample (`f_meas`,
/// `w_meas`) taken at the start of the step, its bias estimates decayed by the Gauss–Markov
/// factors of the error model's step `n`, as the error model assumes. Gives the bias-corrected
/// body rate at the start, ŵ = ω_meas − b̂_g. Every INS filter of the crate propagates its
/// nominal state this way.
pub(crate) fn advance(
    nominal: &mut Nominal,
    f_meas: &Vector3<f64>,
    w_meas: &Vector3<f64>,
    dt: f64,
    switches: Switches,
    n: &error_state::StepNominal,
) -> Vector3<f64> {
    let mut next = mechanise(nominal, f_meas, w_meas, dt, switches);
    next.ba *= n.phi_a;
    next.bg *= n.phi_g;
    let w = w_meas - nominal.bg;
    *nominal = next;
    w
}

impl Ins {
    /// Standard deviations of the initial error: position (m), velocity (m/s), roll and pitch
    /// (rad), heading (rad), accelerometer bias (m/s²), gyro bias (rad/s).
    pub fn initial_sigmas(
        position: f64,
        velocity: f64,
        tilt: f64,
        heading: f64,
        accel_bias: f64,
        gyro_bias: f64,
    ) -> SVector<f64, 15> {
        State {
            dp: Vector3::repeat(position),
            dv: Vector3::repeat(velocity),
            dth: Vector3::new(tilt, tilt, heading),
            dba: Vector3::repeat(accel_bias),
            dbg: Vector3::repeat(gyro_bias),
        }
        .to_vector()
    }

    /// A filter starting at `nominal` with independent initial errors of standard deviations
    /// `sigmas` (see [`Ins::initial_sigmas`]). Fails if a σ is negative or non-finite.
    pub fn new(
        nominal: Nominal,
        sigmas: SVector<f64, 15>,
        noise: ImuNoise,
        switches: Switches,
    ) -> Result<Ins> {
        let P0 = SMatrix::<f64, 15, 15>::from_diagonal(&sigmas.component_mul(&sigmas));
        Ins::with_covariance(nominal, P0, noise, switches)
    }

    /// A filter starting at `nominal` with the initial error covariance `P0` (e.g.
    /// [`Alignment::initial_covariance`], which correlates the levelled tilt with the
    /// accelerometer bias). Fails unless `P0` is finite, symmetric and positive definite.
    pub fn with_covariance(
        nominal: Nominal,
        P0: SMatrix<f64, 15, 15>,
        noise: ImuNoise,
        switches: Switches,
    ) -> Result<Ins> {
        Ok(Ins {
            eskf: Eskf::new(nominal, P0)?,
            noise,
            switches,
            w: Vector3::zeros(),
        })
    }

    /// The nominal state (after the last injection).
    pub fn nominal(&self) -> &Nominal {
        self.eskf.nominal()
    }

    /// The covariance P of the error state.
    pub fn covariance(&self) -> &SMatrix<f64, 15, 15> {
        self.eskf.covariance()
    }

    /// The switches the filter runs with.
    pub fn switches(&self) -> Switches {
        self.switches
    }

    /// The last bias-corrected body rate ω̂_ib (rad/s).
    pub fn body_rate(&self) -> Vector3<f64> {
        self.w
    }

    /// The parameters of the error model for a step from the current nominal state.
    pub fn step_params(&self, f_meas: &Vector3<f64>, dt: f64) -> Result<error_state::StepParams> {
        step_params(self.eskf.nominal(), &self.noise, self.switches, f_meas, dt)
    }

    /// Propagates over `dt` with the IMU sample (`f_meas`, `w_meas`) taken at the start of the
    /// step: the error covariance through the error model at the current nominal state, then
    /// the nominal state through [`mechanise`] (the bias estimates decay with their
    /// Gauss–Markov factor, as the error model assumes).
    pub fn predict(&mut self, f_meas: &Vector3<f64>, w_meas: &Vector3<f64>, dt: f64) -> Result<()> {
        let params = self.step_params(f_meas, dt)?;
        let noise = self.noise.process_noise(dt)?;
        self.eskf
            .predict(&error_state::Step, &params, QNoise::Diagonal(&noise))?;
        self.w = advance(
            self.eskf.nominal_mut(),
            f_meas,
            w_meas,
            dt,
            self.switches,
            &params.n,
        );
        Ok(())
    }

    /// Fuses a GNSS antenna position `lla` (latitude, longitude in rad, height in m) with NED
    /// covariance `R` (m²) through the lever arm `lever` (body frame, m), behind `gate` if one
    /// is given; on acceptance the error is injected and reset.
    pub fn update_position(
        &mut self,
        lla: &Vector3<f64>,
        R: &Matrix3<f64>,
        lever: &Vector3<f64>,
        gate: Option<&Gate>,
    ) -> Result<Gated<3>> {
        let n = self.eskf.nominal();
        let z = n.ned_offset_of(lla);
        let params = error_state::PositionParams {
            c: n.rotation(),
            lever: *lever,
        };
        self.eskf
            .update(&error_state::Position, &z, &params, R, gate)
    }

    /// Fuses a GNSS antenna velocity `v` (NED, m/s) with covariance `R` through the lever arm,
    /// behind `gate` if one is given; on acceptance the error is injected and reset.
    pub fn update_velocity(
        &mut self,
        v: &Vector3<f64>,
        R: &Matrix3<f64>,
        lever: &Vector3<f64>,
        gate: Option<&Gate>,
    ) -> Result<Gated<3>> {
        let n = self.eskf.nominal();
        let z = v - n.v;
        let (wie, wen) = n.rates(self.switches);
        let params = error_state::VelocityParams {
            c: n.rotation(),
            w: self.w,
            w_in: wie + wen,
            lever: *lever,
        };
        self.eskf
            .update(&error_state::Velocity, &z, &params, R, gate)
    }

    /// Fuses a measurement `z` of any error-state model `model` (e.g. a vehicle constraint
    /// written in the model language over the same 15 states) with covariance `R`, behind `gate`
    /// if one is given; on acceptance the error is injected and reset. The innovation is
    /// z − h(δx = 0), so `z` is the measured value minus the nominal state's prediction of it
    /// whenever the model's h is written as a function of the error alone.
    pub fn update_with<M: estimator_core::Measurement<15, NZ>, const NZ: usize>(
        &mut self,
        model: &M,
        z: &SVector<f64, NZ>,
        params: &M::Params,
        R: &SMatrix<f64, NZ, NZ>,
        gate: Option<&Gate>,
    ) -> Result<Gated<NZ>> {
        self.eskf.update(model, z, params, R, gate)
    }

    /// Sets the nominal heading to `heading` (rad), keeping roll and pitch (a rotation of the
    /// attitude about the NED down axis), and restarts the heading error's uncertainty at
    /// `sigma` (rad): its variance becomes σ² and its covariances with the other states zero.
    /// The tilt error turns with the heading: it is an error of the levelled frame, so the
    /// horizontal attitude error δθ_N, δθ_E and its covariances are rotated by the same turn
    /// about down (P ← T P Tᵀ with T = R_z(ψ − ψ̂) on the attitude block) before the heading's
    /// are restarted; a large turn would otherwise leave the tilt's covariance with the
    /// accelerometer bias pointing the wrong way.
    /// For a heading alignment made once the vehicle moves (e.g. from the GNSS velocity).
    ///
    /// It does not undo what a wrong heading did before: an INS propagated with its heading
    /// wrong by Δ compensates the horizontal Earth rate in the wrong direction and tilts by up
    /// to 2 Ω cos φ |sin(Δ/2)| per second (0.1 mrad/s at 40°), and a linearisation about the
    /// wrong heading does not describe that for a large Δ; so set the heading as soon as the
    /// filter starts (after [`level`]ling), or while its error is still small. The position
    /// and velocity integrated along a wrong heading are restarted by [`Ins::reset_to_fix`].
    ///
    /// Fails if `heading` is not finite or `sigma` is not finite and positive.
    pub fn set_heading(&mut self, heading: f64, sigma: f64) -> Result<()> {
        if !(heading.is_finite() && sigma.is_finite() && sigma > 0.0) {
            return Err(estimator_core::Error::InvalidArgument {
                what: "heading",
                reason: "the heading must be finite and its σ finite and positive",
            });
        }
        let yaw = self.eskf.nominal().q.euler_angles().2;
        let turn = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), heading - yaw);
        let mut T = SMatrix::<f64, 15, 15>::identity();
        T.fixed_view_mut::<3, 3>(State::DTH, State::DTH)
            .copy_from(&turn.to_rotation_matrix().into_inner());
        let P = T * self.eskf.covariance() * T.transpose();
        let mut P = (P + P.transpose()) * 0.5;
        // The heading error: the rotation about down, the third component of δθ.
        let heading_error = State::DTH + 2;
        P.row_mut(heading_error).fill(0.0);
        P.column_mut(heading_error).fill(0.0);
        P[(heading_error, heading_error)] = sigma * sigma;
        self.eskf.set_covariance(P)?;
        let n = self.eskf.nominal_mut();
        n.q = turn * n.q;
        Ok(())
    }

    /// Restarts the position and velocity at the GNSS fix `fix` of the antenna, moved to the IMU
    /// through the lever arm `lever` (body frame) at the current attitude and body rate (the
    /// inverse of [`Nominal::antenna`]), and their uncertainty at the fix's covariances: the
    /// position and velocity variances become R_p and R_v, their covariances with the other
    /// states zero. For the heading alignment once moving: a filter that ran with its heading
    /// unknown integrated the accelerations in a wrong direction, an error no linearisation
    /// about that heading describes, so after [`Ins::set_heading`] the position and velocity
    /// are taken afresh from the same fix (which is then not fused again). Fails if the fix
    /// is not finite or its σ are negative.
    pub fn reset_to_fix(&mut self, fix: &Fix, lever: &Vector3<f64>) -> Result<()> {
        let finite = fix
            .lla
            .iter()
            .chain(fix.velocity.iter())
            .chain(lever.iter());
        if !finite.into_iter().all(|v| v.is_finite()) {
            return Err(estimator_core::Error::NonFinite {
                what: "fix or lever arm",
                index: 0,
            });
        }
        let nominal = *self.eskf.nominal();
        let c = nominal.rotation();
        let cl = c * lever;
        let at = Nominal {
            lat: fix.lla.x,
            lon: fix.lla.y,
            h: fix.lla.z,
            ..nominal
        };
        let lla = at.displaced(&-cl);
        // The rates at the new position and velocity: the transport rate depends on the
        // velocity being solved for, so two fixed-point steps (each shrinks the error by
        // |C l|/R ≈ 10⁻⁷).
        let mut n = Nominal {
            lat: lla.x,
            lon: lla.y,
            h: lla.z,
            v: fix.velocity,
            ..nominal
        };
        for _ in 0..2 {
            let (wie, wen) = n.rates(self.switches);
            n.v = fix.velocity - c * self.w.cross(lever) + (wie + wen).cross(&cl);
        }
        // Position and velocity: the rows and columns from δp to the end of δv.
        let mut P = *self.eskf.covariance();
        for i in State::DP..State::DV + 3 {
            P.row_mut(i).fill(0.0);
            P.column_mut(i).fill(0.0);
        }
        P.fixed_view_mut::<3, 3>(State::DP, State::DP)
            .copy_from(&fix.position_covariance());
        P.fixed_view_mut::<3, 3>(State::DV, State::DV)
            .copy_from(&fix.velocity_covariance());
        self.eskf.set_covariance(P)?;
        *self.eskf.nominal_mut() = n;
        Ok(())
    }

    /// The current error estimate δx (zero after every injection).
    pub fn error_estimate(&self) -> &SVector<f64, 15> {
        self.eskf.error()
    }

    /// The error of this filter against a true state, in the error state's coordinates
    /// (truth − estimate, the attitude as the rotation vector of C_true Ĉᵀ), including any
    /// error estimate not yet injected: the vector whose NEES against P measures consistency.
    pub fn error_against(&self, truth: &Nominal) -> SVector<f64, 15> {
        self.eskf.nominal().error_to(truth) - self.eskf.error()
    }
}

/// The seed offset of the simulator's magnetometer noise stream (`seed ^ MAG_STREAM`).
pub const MAG_STREAM: u64 = 0x6d61_676e_6574_6f6d; // "magnetom"

/// The motion of the simulated vehicle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Motion {
    /// At rest for the whole run.
    Stationary,
    /// A car: 5 s at rest, 5 s accelerating at 2 m/s² to 10 m/s, then figures of eight
    /// (a left circle and a right circle of 30 s each, about 48 m radius) with a speed that
    /// varies by ±1 m/s.
    FigureOfEight,
    /// At rest in position while pitching up at `rate` (rad/s): through +90°, over the top and
    /// round, to test the attitude near the Euler singularity.
    Tumble {
        /// Pitch rate (rad/s).
        rate: f64,
    },
}

/// Settings of the strapdown simulator.
#[derive(Debug, Clone, PartialEq)]
pub struct SimConfig {
    /// Length of the run (s).
    pub duration: f64,
    /// IMU rate (Hz); also the truth's integration rate.
    pub imu_rate: f64,
    /// GNSS rate (Hz); a whole divisor of the IMU rate.
    pub gnss_rate: f64,
    /// GNSS outages as (start, end) times (s): no fix with start ≤ t < end.
    pub outages: Vec<(f64, f64)>,
    /// Start latitude, longitude (rad) and height (m).
    pub start: Vector3<f64>,
    /// Initial roll, pitch, heading (rad).
    pub attitude: Vector3<f64>,
    /// The motion.
    pub motion: Motion,
    /// Lever arm from the IMU to the GNSS antenna, body frame (m).
    pub lever: Vector3<f64>,
    /// The IMU's noise; the true biases start from their stationary distribution.
    pub noise: ImuNoise,
    /// GNSS position noise σ in N, E, D (m).
    pub gnss_position_std: Vector3<f64>,
    /// GNSS velocity noise σ per axis (m/s).
    pub gnss_velocity_std: f64,
    /// The Earth's magnetic field in NED (µT), taken as constant over the run (see
    /// [`earth_field`]).
    pub mag_field: Vector3<f64>,
    /// Magnetometer rate (Hz); a whole divisor of the IMU rate.
    pub mag_rate: f64,
    /// Magnetometer white noise σ per reading, per axis (µT).
    pub mag_std: f64,
    /// Magnetometer hard-iron bias, body frame (µT), constant.
    pub mag_bias: Vector3<f64>,
}

impl Default for SimConfig {
    fn default() -> Self {
        SimConfig {
            duration: 60.0,
            imu_rate: 100.0,
            gnss_rate: 1.0,
            outages: Vec::new(),
            start: Vector3::new(40.0966f64.to_radians(), (-105.1474f64).to_radians(), 1601.5),
            attitude: Vector3::new(0.02, -0.03, 0.5),
            motion: Motion::FigureOfEight,
            lever: Vector3::new(0.5, -0.2, -1.0),
            noise: ImuNoise::tactical(),
            gnss_position_std: Vector3::new(0.3, 0.3, 0.6),
            gnss_velocity_std: 0.05,
            mag_field: earth_field(
                BOULDER_FIELD.0,
                BOULDER_FIELD.1.to_radians(),
                BOULDER_FIELD.2.to_radians(),
            ),
            mag_rate: 10.0,
            mag_std: 0.1,
            mag_bias: Vector3::zeros(),
        }
    }
}

/// The geomagnetic elements used by [`SimConfig::default`] for its start near Boulder, CO
/// (40.10° N, 105.15° W, 1.6 km): total intensity 52 µT, inclination 66° (down), declination
/// +8° (east). These are rounded figures of the size the World Magnetic Model (NOAA/BGS)
/// gives there for the 2020s (D ≈ 8° E, I ≈ 66°, F ≈ 52 µT), good enough for a simulation;
/// the course notes give no field figures (only ψ_true = ψ_magnetic ± declination). For real
/// data take the elements from the WMM at the place and date.
pub const BOULDER_FIELD: (f64, f64, f64) = (52.0, 66.0, 8.0);

impl SimConfig {
    /// The IMU sampling interval (s).
    pub fn imu_dt(&self) -> f64 {
        1.0 / self.imu_rate
    }

    /// Whether GNSS is out at time `t`.
    pub fn in_outage(&self, t: f64) -> bool {
        self.outages.iter().any(|&(a, b)| a <= t && t < b)
    }

    /// The declination of [`SimConfig::mag_field`] (rad, east positive): atan2(B_E, B_N).
    pub fn declination(&self) -> f64 {
        self.mag_field.y.atan2(self.mag_field.x)
    }

    /// Fails unless the magnetometer settings are usable: a finite positive rate, a finite
    /// nonnegative σ, a finite field and bias.
    fn check_magnetometer(&self) -> Result<()> {
        let bad = |reason| {
            Err(estimator_core::Error::InvalidArgument {
                what: "simulated magnetometer",
                reason,
            })
        };
        if !(self.mag_rate.is_finite() && self.mag_rate > 0.0) {
            return bad("the rate must be finite and positive");
        }
        if !(self.mag_std.is_finite() && self.mag_std >= 0.0) {
            return bad("the noise σ must be finite and nonnegative");
        }
        if !(self.mag_field.iter().chain(self.mag_bias.iter())).all(|v| v.is_finite()) {
            return bad("the field and the bias must be finite");
        }
        Ok(())
    }
}

/// A GNSS fix of the antenna.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Fix {
    /// Latitude, longitude (rad), height (m).
    pub lla: Vector3<f64>,
    /// NED velocity (m/s).
    pub velocity: Vector3<f64>,
    /// Position σ in N, E, D (m).
    pub position_std: Vector3<f64>,
    /// Velocity σ per axis (m/s).
    pub velocity_std: f64,
}

impl Fix {
    /// The position's NED covariance R (m²).
    pub fn position_covariance(&self) -> Matrix3<f64> {
        Matrix3::from_diagonal(&self.position_std.component_mul(&self.position_std))
    }

    /// The velocity's covariance R ((m/s)²).
    pub fn velocity_covariance(&self) -> Matrix3<f64> {
        Matrix3::identity() * self.velocity_std.powi(2)
    }
}

/// One simulated IMU epoch.
#[derive(Debug, Clone, PartialEq)]
pub struct Epoch {
    /// Time (s).
    pub t: f64,
    /// The true state at `t` (with the true biases).
    pub truth: Nominal,
    /// The accelerometer reading over [t, t + dt] (m/s²).
    pub f: Vector3<f64>,
    /// The gyro reading over [t, t + dt] (rad/s).
    pub w: Vector3<f64>,
    /// The GNSS fix at `t`, if there is one.
    pub gnss: Option<Fix>,
    /// The magnetometer reading at `t` (body frame, µT), if there is one.
    pub mag: Option<Vector3<f64>>,
}

/// The desired NED acceleration and body rate relative to NED at `t` for `motion`.
fn motion_at(motion: Motion, t: f64, truth: &Nominal) -> (Vector3<f64>, Vector3<f64>) {
    match motion {
        Motion::Stationary => (Vector3::zeros(), Vector3::zeros()),
        Motion::Tumble { rate } => (Vector3::zeros(), Vector3::new(0.0, rate, 0.0)),
        Motion::FigureOfEight => {
            let heading = truth.q.euler_angles().2;
            let along = Vector3::new(heading.cos(), heading.sin(), 0.0);
            let (accel, r) = if t < 5.0 {
                (0.0, 0.0)
            } else if t < 10.0 {
                (2.0, 0.0)
            } else {
                let tau = t - 10.0;
                let omega = 2.0 * std::f64::consts::PI / 30.0;
                let turn = omega * (5.0 * (std::f64::consts::PI * tau / 30.0).sin()).tanh();
                (0.5 * (2.0 * std::f64::consts::PI * tau / 20.0).cos(), turn)
            };
            let lateral = Vector3::new(-truth.v.y, truth.v.x, 0.0) * r;
            (along * accel + lateral, Vector3::new(0.0, 0.0, r))
        }
    }
}

/// Simulates a run: the truth is integrated by [`mechanise`] itself (full Earth rate, transport
/// rate and Coriolis) from the IMU's true readings, f = Cᵀ(a − γ + (2ω_ie + ω_en) × v) and
/// ω_ib = ω_nb + Cᵀ ω_in for the motion's NED acceleration a and body rate ω_nb. The IMU
/// reads them plus Gauss–Markov biases (drawn from their stationary distribution) and white
/// noise of the datasheet densities; the GNSS gives the antenna's position and velocity plus
/// white noise at its rate, except in the outages; the magnetometer reads the Earth field in
/// the body frame, m = Cᵀ B_n + b_m + white noise, at its rate. Seeded: the same seed gives
/// the same data. The magnetometer's noise comes from a stream of its own (seeded from
/// `seed ^ MAG_STREAM`), so its settings do not change the IMU and GNSS draws of a seed.
///
/// Fails if the IMU rate gives a step the noise models refuse (not finite and positive), or
/// the magnetometer's settings are unusable (rate not finite and positive, σ negative or
/// non-finite, a non-finite field or bias).
pub fn simulate(cfg: &SimConfig, seed: u64) -> estimator_core::Result<Vec<Epoch>> {
    simulate_with(cfg, seed, Vector3::zeros(), true, |t, truth| {
        motion_at(cfg.motion, t, truth)
    })
}

/// The simulation of [`simulate`] from the initial NED velocity `v0`, along the motion
/// `motion(t, truth)` (NED acceleration and body rate relative to NED), with the
/// magnetometer or without it (`mag`; its stream is not drawn from then).
pub(crate) fn simulate_with(
    cfg: &SimConfig,
    seed: u64,
    v0: Vector3<f64>,
    mag: bool,
    mut motion: impl FnMut(f64, &Nominal) -> (Vector3<f64>, Vector3<f64>),
) -> estimator_core::Result<Vec<Epoch>> {
    let mut rng = rand::rngs::StdRng::seed_from_u64(seed);
    let mut gauss3 = move |s: f64| -> Vector3<f64> {
        Vector3::from_fn(|_, _| s * rng.sample::<f64, _>(StandardNormal))
    };
    let mut mag_rng = rand::rngs::StdRng::seed_from_u64(seed ^ MAG_STREAM);
    let mut mag_noise = move |s: f64| -> Vector3<f64> {
        Vector3::from_fn(|_, _| s * mag_rng.sample::<f64, _>(StandardNormal))
    };
    let dt = cfg.imu_dt();
    let steps = (cfg.duration * cfg.imu_rate).round() as usize;
    let every = (cfg.imu_rate / cfg.gnss_rate).round().max(1.0) as usize;
    let noise = &cfg.noise;
    let ga = noise.accel_bias.discretise(dt)?;
    let gg = noise.gyro_bias.discretise(dt)?;
    let (sf, sw) = (
        noise.vrw.sample_variance(dt)?.sqrt(),
        noise.arw.sample_variance(dt)?.sqrt(),
    );
    let mag_every = if mag {
        cfg.check_magnetometer()?;
        (cfg.imu_rate / cfg.mag_rate).round().max(1.0) as usize
    } else {
        0
    };
    let mut truth = Nominal {
        q: UnitQuaternion::from_euler_angles(cfg.attitude.x, cfg.attitude.y, cfg.attitude.z),
        v: v0,
        ..Nominal::at_rest(cfg.start.x, cfg.start.y, cfg.start.z)
    };
    truth.ba = gauss3(noise.accel_bias.sigma());
    truth.bg = gauss3(noise.gyro_bias.sigma());
    let mut out = Vec::with_capacity(steps);
    for k in 0..steps {
        let t = k as f64 * dt;
        let (a, w_nb) = motion(t, &truth);
        let c = truth.rotation();
        let (wie, wen) = truth.rates(Switches::ALL);
        let f_true = c.transpose()
            * (a - Vector3::new(0.0, 0.0, gravity(truth.lat, truth.h))
                + (wie * 2.0 + wen).cross(&truth.v));
        let w_true = w_nb + c.transpose() * (wie + wen);
        let gnss = (k % every == 0 && !cfg.in_outage(t)).then(|| {
            let (lla, v) = truth.antenna(&cfg.lever, &w_true, Switches::ALL);
            let at = Nominal {
                lat: lla.x,
                lon: lla.y,
                h: lla.z,
                ..truth
            };
            let dp = gauss3(1.0).component_mul(&cfg.gnss_position_std);
            Fix {
                lla: at.displaced(&dp),
                velocity: v + gauss3(cfg.gnss_velocity_std),
                position_std: cfg.gnss_position_std,
                velocity_std: cfg.gnss_velocity_std,
            }
        });
        let mag = (mag && k % mag_every == 0)
            .then(|| c.transpose() * cfg.mag_field + cfg.mag_bias + mag_noise(cfg.mag_std));
        out.push(Epoch {
            t,
            truth,
            f: f_true + truth.ba + gauss3(sf),
            w: w_true + truth.bg + gauss3(sw),
            gnss,
            mag,
        });
        let bias_free = Nominal {
            ba: Vector3::zeros(),
            bg: Vector3::zeros(),
            ..truth
        };
        let mut next = mechanise(&bias_free, &f_true, &w_true, dt, Switches::ALL);
        next.ba = truth.ba * ga.phi + gauss3(ga.variance.sqrt());
        next.bg = truth.bg * gg.phi + gauss3(gg.variance.sqrt());
        truth = next;
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn normal_gravity_at_equator_and_pole() {
        // WGS84 normal gravity: γ_e = 9.7803253359, γ_p = 9.8321849378 m/s².
        assert_relative_eq!(gravity(0.0, 0.0), 9.7803253359, epsilon = 1e-10);
        assert_relative_eq!(
            gravity(std::f64::consts::FRAC_PI_2, 0.0),
            9.8321849378,
            epsilon = 1e-9
        );
        // Free-air gradient about −3.086e-6 s⁻² at mid latitudes.
        let grad = (gravity(0.7, 1000.0) - gravity(0.7, 0.0)) / 1000.0;
        assert!((grad + 3.086e-6).abs() < 0.01e-6, "{grad}");
    }

    #[test]
    fn radii_at_equator_and_pole() {
        let (rm, rn) = radii(0.0);
        assert_relative_eq!(rn, A, epsilon = 1e-6);
        assert_relative_eq!(rm, A * (1.0 - E2), epsilon = 1e-6);
        let (rm, rn) = radii(std::f64::consts::FRAC_PI_2);
        assert_relative_eq!(rm, rn, epsilon = 1e-6);
    }

    #[test]
    fn levelling_inverts_the_specific_force_at_rest() {
        for &(roll, pitch) in &[(0.1, -0.2), (-1.0, 0.5), (2.5, 1.2), (0.0, 0.0)] {
            let c = UnitQuaternion::from_euler_angles(roll, pitch, 0.7);
            let f = c.inverse() * Vector3::new(0.0, 0.0, -9.8);
            let (r, p) = coarse_level(&f);
            assert_relative_eq!(r, roll, epsilon = 1e-12);
            assert_relative_eq!(p, pitch, epsilon = 1e-12);
        }
        assert_relative_eq!(
            heading_from_velocity(&Vector3::new(1.0, 1.0, 0.0)),
            0.25 * std::f64::consts::PI
        );
        // A field pointing north and down, seen from a tilted body heading 0.4 rad.
        let c = UnitQuaternion::from_euler_angles(0.2, -0.1, 0.4);
        let m = c.inverse() * Vector3::new(0.2, 0.0, 0.45);
        assert_relative_eq!(
            heading_from_magnetometer(&m, 0.2, -0.1, 0.0),
            0.4,
            epsilon = 1e-12
        );
    }

    /// One stationary epoch reading `f` and `m`.
    fn still(f: Vector3<f64>, m: Option<Vector3<f64>>) -> Epoch {
        Epoch {
            t: 0.0,
            truth: Nominal::at_rest(0.7, 0.1, 0.0),
            f,
            w: Vector3::zeros(),
            gnss: None,
            mag: m,
        }
    }

    fn angles(f: Vector3<f64>, m: Vector3<f64>, cfg: &AlignmentConfig) -> Vector3<f64> {
        let a = align(&[still(f, Some(m))], cfg).unwrap();
        Vector3::new(a.roll, a.pitch, a.heading)
    }

    /// The closed-form Jacobians of the alignment (levelling, and the heading through the
    /// levelling and the magnetometer) against central differences of the angles it computes.
    #[test]
    fn alignment_jacobians_against_finite_differences() {
        let field = earth_field(50.0, 1.1, 0.2);
        let cfg = AlignmentConfig {
            accel_std: 0.0,
            accel_bias_std: 1.0,
            mag_std: 0.0,
            mag_bias_std: 0.0,
            declination: 0.2,
            declination_std: 0.0,
            max_inclination: 1.5,
        };
        for &(roll, pitch, yaw) in &[(0.1, -0.2, 0.4), (-0.7, 0.5, -2.5), (2.0, 1.2, 3.0)] {
            let c = UnitQuaternion::from_euler_angles(roll, pitch, yaw);
            let f = c.inverse() * Vector3::new(0.0, 0.0, -9.8);
            let m = c.inverse() * field;
            let a = align(&[still(f, Some(m))], &cfg).unwrap();
            assert_relative_eq!(a.roll, roll, epsilon = 1e-12);
            assert_relative_eq!(a.pitch, pitch, epsilon = 1e-12);
            assert_relative_eq!(a.heading, yaw, epsilon = 1e-12);
            let h = 1e-6;
            for j in 0..3 {
                let d = Vector3::ith(j, h);
                let fd = (angles(f + d, m, &cfg) - angles(f - d, m, &cfg)) / (2.0 * h);
                for i in 0..3 {
                    assert!(
                        (fd[i] - a.accel_jacobian[(i, j)]).abs() < 1e-7,
                        "∂{i}/∂f{j}: {} vs {}",
                        fd[i],
                        a.accel_jacobian[(i, j)]
                    );
                }
            }
            // With the accelerometer exact, the heading's variance is σ_m² |∂ψ/∂m|².
            let noisy = AlignmentConfig {
                accel_bias_std: 0.0,
                mag_std: 0.3,
                ..cfg
            };
            let a = align(&[still(f, Some(m))], &noisy).unwrap();
            let grad = Vector3::from_fn(|j, _| {
                let d = Vector3::ith(j, h);
                (angles(f, m + d, &noisy).z - angles(f, m - d, &noisy).z) / (2.0 * h)
            });
            assert_relative_eq!(
                a.covariance[(2, 2)],
                0.09 * grad.norm_squared(),
                max_relative = 1e-6
            );
        }
    }

    /// M maps small Euler-angle changes to the rotation vector of C(e + δe) C(e)ᵀ.
    #[test]
    fn euler_to_rotation_against_finite_differences() {
        let a = Alignment {
            roll: 0.3,
            pitch: -0.8,
            heading: 2.2,
            covariance: Matrix3::identity(),
            accel_jacobian: Matrix3::zeros(),
            accel_bias_std: 0.0,
            accel_samples: 1,
            mag_samples: 1,
        };
        let M = a.euler_to_rotation();
        let e = Vector3::new(a.roll, a.pitch, a.heading);
        let q = |e: Vector3<f64>| UnitQuaternion::from_euler_angles(e.x, e.y, e.z);
        let h = 1e-6;
        for j in 0..3 {
            let d = Vector3::ith(j, h);
            let fd = ((q(e + d) * q(e).inverse()).scaled_axis()
                - (q(e - d) * q(e).inverse()).scaled_axis())
                / (2.0 * h);
            assert!(
                (fd - M.column(j)).norm() < 1e-8,
                "column {j}: {fd} vs {}",
                M.column(j)
            );
        }
    }

    #[test]
    fn at_rest_the_mechanisation_stays_at_rest() {
        // With the exact specific force and Earth rate, one hour at rest moves < 1 mm.
        let mut n = Nominal {
            q: UnitQuaternion::from_euler_angles(0.1, -0.05, 1.0),
            ..Nominal::at_rest(0.7, 0.1, 300.0)
        };
        let c = n.rotation();
        let f = c.transpose() * Vector3::new(0.0, 0.0, -gravity(n.lat, n.h));
        let w = c.transpose() * earth_rate(n.lat);
        let start = n;
        for _ in 0..3600 {
            n = mechanise(&n, &f, &w, 1.0, Switches::ALL);
        }
        assert!(start.ned_offset_of(&Vector3::new(n.lat, n.lon, n.h)).norm() < 1e-3);
        assert!((n.q * start.q.inverse()).angle() < 1e-9);
    }
}
