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
//! An error-state (multiplicative) EKF. The nominal attitude q̂ is a unit quaternion
//! propagated with the bias-corrected gyro, q̂ ← q̂ ⊗ Exp(ω̂ dt), ω̂ = ω_m − b̂. The filter's state
//! is the error [`error_state::State`]: a small body-frame rotation δθ (R = R̂ Exp(δθ)) and the
//! gyro-bias error δb (b = b̂ + δb). Its process and measurement models are written in the model
//! language in [`error_state`], with R̂, ω̂, dt and the reference fields as runtime parameters, so
//! the macro derives F, G and H:
//!
//! - process: δθ' = δθ − ω̂ × δθ dt − (δb + n_g) dt, δb' = δb + random walk, with n_g the gyro's
//!   white noise (angle random walk) as the noise input;
//! - accelerometer: f = Rᵀ g_n ≈ (I − \[δθ]×) R̂ᵀ g_n, g_n = (0, 0, g);
//! - magnetometer: m = Rᵀ m_n, m_n the Earth field in ENU (with the declination D:
//!   m_n = B (cos I sin D, cos I cos D, −sin I)), or the heading of the measured field
//!   alone, atan2(east, north) of R m, which should read D (the declination as a parameter and
//!   the field's inclination left out, so an uncertain dip cannot tilt the attitude).
//!
//! After every update δθ is injected, q̂ ← q̂ ⊗ Exp(δθ), b̂ ← b̂ + δb, and the error is reset
//! to zero with P ← J P Jᵀ, J = blockdiag(I − [δθ/2]×, I). Nothing in the filter is an Euler
//! angle, so pitch ±90° is an attitude like any other.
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

use error_state::State;
use estimator_core::eskf::{Eskf, Inject};
use estimator_core::gating::{Gate, GateLog};
use estimator_core::nalgebra::{
    Matrix1, Matrix2, Matrix3, SMatrix, SVector, UnitQuaternion, Vector1, Vector2, Vector3,
};
use estimator_core::{model, Innovation, Kf, ProcessNoise, QNoise, Result, Update};
use rand::{Rng, SeedableRng};
use rand_distr::StandardNormal;

/// Standard gravity (m/s²).
pub const GRAVITY: f64 = 9.80665;

// ---------------------------------------------------------------------------------------------
// (a) Roll and pitch from the accelerometer.
// ---------------------------------------------------------------------------------------------

// ANCHOR: sensors_tilt
/// Roll θ and pitch α (rad) from one specific-force reading f (the course's levelling formulas,
/// ZYX, z up): θ = atan2(f_y, f_z), α = atan2(−f_x, √(f_y² + f_z²)).
pub fn tilt_from_specific_force(f: &Vector3<f64>) -> Vector2<f64> {
    let h = f.y.hypot(f.z);
    Vector2::new(f.y.atan2(f.z), (-f.x).atan2(h))
}
// ANCHOR_END: sensors_tilt

/// The Jacobian ∂(θ, α)/∂f of [`tilt_from_specific_force`] at f.
pub fn tilt_jacobian(f: &Vector3<f64>) -> SMatrix<f64, 2, 3> {
    let h2 = f.y * f.y + f.z * f.z;
    let h = h2.sqrt();
    let n2 = h2 + f.x * f.x;
    SMatrix::<f64, 2, 3>::new(
        0.0,
        f.z / h2,
        -f.y / h2,
        -h / n2,
        f.x * f.y / (h * n2),
        f.x * f.z / (h * n2),
    )
}

// ANCHOR: sensors_specific_force_at_rest
/// The specific force at rest for roll θ and pitch α: g (−sin α, sin θ cos α, cos θ cos α).
pub fn specific_force_at_rest(roll: f64, pitch: f64, g: f64) -> Vector3<f64> {
    g * Vector3::new(
        -pitch.sin(),
        roll.sin() * pitch.cos(),
        roll.cos() * pitch.cos(),
    )
}
// ANCHOR_END: sensors_specific_force_at_rest

/// The course's linear KF for roll and pitch from the accelerometer alone (part (a) of the
/// module docs: quasi-static, no linear acceleration, no biases, roll and pitch random walks).
///
/// # Example
///
/// ```
/// use approx::assert_relative_eq;
/// use estimator_models::ahrs::{specific_force_at_rest, TiltKf, GRAVITY};
///
/// let f = specific_force_at_rest(0.2, -0.1, GRAVITY);
/// let mut kf = TiltKf::new(&f, 1e-3, 0.05).unwrap();
/// for _ in 0..100 {
///     kf.step(&f, 0.01).unwrap();
/// }
/// assert_relative_eq!(kf.roll_pitch()[0], 0.2, epsilon = 1e-12);
/// assert_relative_eq!(kf.roll_pitch()[1], -0.1, epsilon = 1e-12);
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct TiltKf {
    kf: Kf<2>,
    rate_std: f64,
    accel_std: f64,
}

impl TiltKf {
    /// Starts from the first reading f0 (x0 = its roll and pitch, P0 = its R). `rate_std` is
    /// the random-walk intensity σ of roll and pitch (rad/√s), `accel_std` the accelerometer's
    /// white noise σ_f per reading (m/s²).
    ///
    /// Fails if f0 is non-finite or along the body x axis (roll undefined), or a σ is not
    /// positive.
    pub fn new(f0: &Vector3<f64>, rate_std: f64, accel_std: f64) -> Result<TiltKf> {
        if !(rate_std > 0.0 && accel_std > 0.0 && rate_std.is_finite() && accel_std.is_finite()) {
            return Err(estimator_core::Error::InvalidArgument {
                what: "TiltKf noise",
                reason: "standard deviations must be finite and positive",
            });
        }
        let R = Self::measurement_covariance(f0, accel_std);
        Ok(TiltKf {
            kf: Kf::new(tilt_from_specific_force(f0), R)?,
            rate_std,
            accel_std,
        })
    }

    /// R = J σ_f² Jᵀ: the accelerometer noise carried through the levelling formulas.
    pub fn measurement_covariance(f: &Vector3<f64>, accel_std: f64) -> Matrix2<f64> {
        let J = tilt_jacobian(f);
        let R = J * J.transpose() * (accel_std * accel_std);
        0.5 * (R + R.transpose())
    }

    // ANCHOR: ahrs_tilt_step
    /// One step of length dt: predict (F = I, Q = σ² dt I), then fuse the reading f.
    pub fn step(&mut self, f: &Vector3<f64>, dt: f64) -> Result<Innovation<2>> {
        let Q = Matrix2::identity() * (self.rate_std * self.rate_std * dt);
        self.kf.predict(&Matrix2::identity(), &Q)?;
        let R = Self::measurement_covariance(f, self.accel_std);
        self.kf
            .update(&Matrix2::identity(), &tilt_from_specific_force(f), &R)
    }

    // ANCHOR_END: ahrs_tilt_step
    /// The estimate (roll, pitch) in rad.
    pub fn roll_pitch(&self) -> Vector2<f64> {
        *self.kf.state()
    }

    /// Its covariance.
    pub fn covariance(&self) -> Matrix2<f64> {
        *self.kf.covariance()
    }
}

// ---------------------------------------------------------------------------------------------
// (b) The error-state AHRS.
// ---------------------------------------------------------------------------------------------

/// The error-state AHRS model: attitude error δθ (body frame, R = R̂ Exp(δθ)) and gyro-bias
/// error δb, with the nominal attitude and rates as runtime parameters. No noise is declared:
/// [`Ahrs`] supplies Q and R from its [`AhrsConfig`].
// ANCHOR: real_ahrs_error_state
// ANCHOR: ahrs_error_model
#[model]
pub mod error_state {
    use estimator_core::nalgebra::{Matrix3, Vector3};

    /// The error state: zero after every reset.
    pub struct State {
        /// Small body-frame rotation from the nominal to the true attitude (rad).
        pub dtheta: Vector3<f64>,
        /// Gyro-bias error b − b̂ (rad/s).
        pub db: Vector3<f64>,
    }

    /// The gyro's white noise, the noise input of the process (zero in the filter).
    pub struct Input {
        /// Rate noise (rad/s) on one reading.
        pub ng: Vector3<f64>,
    }

    /// δθ' = δθ − ω̂ × δθ dt − (δb + n_g) dt, δb' = δb (first order in dt), ω̂ the corrected rate.
    #[process]
    pub fn step(x: &State, u: &Input, w: &Vector3<f64>, dt: f64) -> State {
        State {
            dtheta: x.dtheta - w.cross(&x.dtheta) * dt - (x.db + u.ng) * dt,
            db: x.db,
        }
    }

    /// A reference vector v_n (ENU) seen in the body frame: (I − \[δθ]×) R̂ᵀ v_n.
    pub fn seen_in_body(x: &State, r: &Matrix3<f64>, v: &Vector3<f64>) -> Vector3<f64> {
        let b = r.transpose() * v;
        b - x.dtheta.cross(&b)
    }

    /// The accelerometer at rest: the specific force Rᵀ (0, 0, g), `g_n` = (0, 0, g).
    #[measurement]
    pub fn accelerometer(x: &State, r: &Matrix3<f64>, g_n: &Vector3<f64>) -> Vector3<f64> {
        seen_in_body(x, r, g_n)
    }

    /// The magnetometer: the Earth field `m_n` (ENU) in the body frame, Rᵀ m_n.
    #[measurement]
    pub fn magnetometer(x: &State, r: &Matrix3<f64>, m_n: &Vector3<f64>) -> Vector3<f64> {
        seen_in_body(x, r, m_n)
    }

    /// The heading (rad, from north towards east) of the measured field `m_b` rotated into
    /// ENU by R ≈ R̂ (I + \[δθ]×); it reads the declination.
    #[measurement]
    pub fn mag_heading(x: &State, r: &Matrix3<f64>, m_b: &Vector3<f64>) -> f64 {
        let n = r * (m_b + x.dtheta.cross(m_b));
        n[0].atan2(n[1])
    }

    /// The heading of the measured field taken as a measurement of the rotation about the
    /// navigation vertical alone: with R = Exp(φ) R̂ (φ = R̂ δθ the error in ENU), the field
    /// rotated by R̂ reads the heading `psi` + φ_z, `psi` the declination. Its H is
    /// e_zᵀ R̂ on δθ, so a heading innovation turns the attitude about the vertical and never
    /// tilts it.
    #[measurement]
    pub fn mag_yaw(x: &State, r: &Matrix3<f64>, psi: f64) -> f64 {
        let phi = r * x.dtheta;
        psi + phi[2]
    }

    /// The gyro at rest: it reads its bias b̂ + δb alone (a zero-rate update).
    #[measurement]
    pub fn gyro_at_rest(x: &State, b: &Vector3<f64>) -> Vector3<f64> {
        b + x.db
    }
}
// ANCHOR_END: ahrs_error_model
// ANCHOR_END: real_ahrs_error_state

/// How the magnetometer is fused.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MagMode {
    /// The full field vector against the reference field ([`error_state::Magnetometer`]).
    Vector,
    /// The heading of the measured field alone, as a rotation about the vertical
    /// ([`error_state::MagYaw`]): a disturbed field can turn the heading but never tilt.
    Heading,
}

/// Noise and settings of the [`Ahrs`].
///
/// The defaults ([`AhrsConfig::default`]) are those of a consumer MEMS IMU moved by hand, with
/// every robustness measure on; [`AhrsConfig::plain`] turns them all off (the textbook filter
/// whose noise model is exactly its simulator's).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AhrsConfig {
    /// Gyro angle random walk N (rad/√s); one reading has σ = N/√dt.
    pub gyro_arw: f64,
    /// Gyro-bias random walk (rad/s/√s).
    pub gyro_bias_rw: f64,
    /// Relative rate error of the gyro (scale factor, axis misalignment): the rate noise of a
    /// step gets (k |ω̂|)² on top of N²/dt, so the attitude uncertainty grows faster in fast
    /// rotation. 0 turns it off.
    pub gyro_scale_std: f64,
    /// Bound on each axis of the gyro-bias estimate (rad/s): a bias estimate is clamped to
    /// ±this, so a heading error cannot be absorbed into an absurd bias.
    pub max_gyro_bias: f64,
    /// Accelerometer white noise σ per reading (m/s²), including any allowance for
    /// unmodelled (non-gravitational) acceleration.
    pub accel_std: f64,
    /// Linear-acceleration allowance: the accelerometer σ² of a reading gets k² times the
    /// recent mean of (|f| − g)² (averaged with the time constant `accel_motion_time`) on
    /// top of `accel_std`², so while the body shakes or translates fast the accelerometer
    /// barely tilts the attitude, and the gyro carries it. 0 turns it off.
    pub accel_motion_gain: f64,
    /// The time constant (s) of that mean.
    pub accel_motion_time: f64,
    /// Whether an accelerometer update may only tilt: the part of its correction about the
    /// navigation vertical (which gravity cannot observe, and which large innovations from
    /// linear acceleration would otherwise feed through the covariance) is dropped.
    pub accel_tilt_only: bool,
    /// Magnetometer white noise σ per reading, per axis (field units, e.g. µT).
    pub mag_std: f64,
    /// Heading mode only: a floor on the heading σ (rad) for field-direction errors that the
    /// per-axis noise does not cover (local disturbances, calibration residuals).
    pub heading_floor_std: f64,
    /// Gravity g (m/s²).
    pub gravity: f64,
    /// Magnetic declination D (rad, east positive): magnetic north is D east of the frame's y
    /// axis. 0 gives a magnetic-north ENU frame.
    pub declination: f64,
    /// How the magnetometer is fused.
    pub mag_mode: MagMode,
    /// The magnetometer gate: `Some(p)` rejects updates whose NIS exceeds the χ² quantile at p.
    pub mag_gate: Option<f64>,
    /// Magnetic disturbance detector: a reading whose magnitude differs from the reference
    /// magnitude by more than this fraction is not fused (∞ turns the test off).
    pub mag_norm_tolerance: f64,
    /// … or whose dip (the angle below the horizontal, from the estimated tilt) differs from
    /// the reference dip by more than this (rad; ∞ turns the test off).
    pub mag_dip_tolerance: f64,
    /// Time constant (s) with which the reference magnitude and dip follow the accepted
    /// readings (they start at the first reading's).
    pub mag_reference_time: f64,
    /// Re-acquisition: when the gate has rejected every reading that passed the disturbance
    /// test for this long (s) since the last accepted one, the heading variance is inflated to
    /// `mag_reacquire_std`² and the reading fused, so the filter cannot lock itself out.
    /// ∞ turns it off.
    pub mag_reacquire_after: f64,
    /// The heading σ (rad) set at a re-acquisition.
    pub mag_reacquire_std: f64,
    /// Re-acquisition only when the heading innovations of the readings rejected over the
    /// last `mag_reacquire_after` agree: their circular standard deviation below this (rad).
    /// A filter whose heading is off sees one consistent innovation, a field disturbed by a
    /// magnet that moves with the sensor (which passes the detector at some attitudes)
    /// scattered ones.
    pub mag_reacquire_spread: f64,
    /// Rest detector: the body is at rest when |ω − b̂| stays below this (rad/s) …
    /// (0 turns the zero-rate update off).
    pub rest_rate: f64,
    /// … and ||f| − g| below this (m/s²) …
    pub rest_accel: f64,
    /// … for this long (s); then each gyro reading is fused as its bias (a zero-rate update).
    pub rest_time: f64,
    /// The σ of a zero-rate update (rad/s): the gyro's white noise plus what a body "at rest"
    /// (held by hand, on a table that shakes) still turns.
    pub rest_rate_std: f64,
    /// Initial σ of each attitude-error axis (rad).
    pub initial_attitude_std: f64,
    /// Initial σ of each gyro-bias axis (rad/s).
    pub initial_bias_std: f64,
}

impl Default for AhrsConfig {
    /// A consumer MEMS IMU moved by hand: ARW 1e-4 rad/√s (0.34 °/√h), bias random walk
    /// 1e-5 rad/s/√s, a rate error of 0.25 % of the rate; accelerometer 0.4 m/s² (its white
    /// noise is about 0.05 m/s², the rest is the allowance for hand-held linear acceleration:
    /// the gyro carries the attitude through motion), its corrections tilt only;
    /// magnetometer 0.7 µT per axis with a heading floor of 0.05 rad; heading-only magnetometer
    /// behind a disturbance detector, a gate at 0.999 and re-acquisition; zero-rate updates at
    /// rest; the allowances for gyro scale error and linear acceleration. Every figure is
    /// documented on its field; `estimator ahrs --print-config` prints them.
    fn default() -> Self {
        AhrsConfig {
            gyro_arw: 1e-4,
            gyro_bias_rw: 1e-5,
            gyro_scale_std: 0.0025,
            max_gyro_bias: 0.05,
            accel_std: 0.4,
            accel_motion_gain: 0.0,
            accel_motion_time: 1.0,
            accel_tilt_only: true,
            mag_std: 0.7,
            heading_floor_std: 0.05,
            gravity: GRAVITY,
            declination: 0.0,
            mag_mode: MagMode::Heading,
            mag_gate: Some(0.999),
            mag_norm_tolerance: 0.05,
            mag_dip_tolerance: 3f64.to_radians(),
            mag_reference_time: 60.0,
            mag_reacquire_after: 2.0,
            mag_reacquire_std: 0.5,
            mag_reacquire_spread: 0.05,
            rest_rate: 0.02,
            rest_accel: 0.3,
            rest_time: 0.5,
            rest_rate_std: 0.005,
            initial_attitude_std: 0.1,
            initial_bias_std: 0.01,
        }
    }
}

impl AhrsConfig {
    /// The textbook filter: vector magnetometer behind a gate at 0.999, no disturbance
    /// detector, no re-acquisition, no zero-rate update, no gyro-scale or linear-acceleration
    /// allowance, an unbounded bias, the accelerometer at 0.05 m/s² and the magnetometer at
    /// 0.5 µT. Its noise model is exactly that of [`simulate`].
    pub fn plain() -> Self {
        AhrsConfig {
            gyro_scale_std: 0.0,
            max_gyro_bias: f64::INFINITY,
            accel_std: 0.05,
            accel_motion_gain: 0.0,
            accel_tilt_only: false,
            mag_std: 0.5,
            heading_floor_std: 0.0,
            mag_mode: MagMode::Vector,
            mag_norm_tolerance: f64::INFINITY,
            mag_dip_tolerance: f64::INFINITY,
            mag_reacquire_after: f64::INFINITY,
            rest_rate: 0.0,
            ..AhrsConfig::default()
        }
    }

    /// Checks every setting: σ and times positive (or zero where zero turns a measure off),
    /// probabilities in (0, 1). Fails naming the first bad field.
    pub fn validate(&self) -> Result<()> {
        let bad = |what: &'static str, reason: &'static str| {
            Err(estimator_core::Error::InvalidArgument { what, reason })
        };
        let positive = [
            ("gyro_arw", self.gyro_arw),
            ("accel_std", self.accel_std),
            ("mag_std", self.mag_std),
            ("gravity", self.gravity),
            ("max_gyro_bias", self.max_gyro_bias),
            ("mag_norm_tolerance", self.mag_norm_tolerance),
            ("mag_dip_tolerance", self.mag_dip_tolerance),
            ("mag_reference_time", self.mag_reference_time),
            ("accel_motion_time", self.accel_motion_time),
            ("mag_reacquire_after", self.mag_reacquire_after),
            ("mag_reacquire_std", self.mag_reacquire_std),
            ("mag_reacquire_spread", self.mag_reacquire_spread),
            ("rest_rate_std", self.rest_rate_std),
            ("initial_attitude_std", self.initial_attitude_std),
            ("initial_bias_std", self.initial_bias_std),
        ];
        for (what, v) in positive {
            if v.is_nan() || v <= 0.0 {
                return bad(what, "must be positive");
            }
        }
        let non_negative = [
            ("gyro_bias_rw", self.gyro_bias_rw),
            ("gyro_scale_std", self.gyro_scale_std),
            ("accel_motion_gain", self.accel_motion_gain),
            ("heading_floor_std", self.heading_floor_std),
            ("rest_rate", self.rest_rate),
            ("rest_accel", self.rest_accel),
            ("rest_time", self.rest_time),
        ];
        for (what, v) in non_negative {
            if !(v >= 0.0 && v.is_finite()) {
                return bad(what, "must be finite and not negative");
            }
        }
        for (what, v) in [
            ("gyro_arw", self.gyro_arw),
            ("accel_std", self.accel_std),
            ("mag_std", self.mag_std),
            ("gravity", self.gravity),
            ("mag_reacquire_std", self.mag_reacquire_std),
            ("rest_rate_std", self.rest_rate_std),
            ("initial_attitude_std", self.initial_attitude_std),
            ("initial_bias_std", self.initial_bias_std),
            ("declination", self.declination),
        ] {
            if !v.is_finite() {
                return bad(what, "must be finite");
            }
        }
        if let Some(p) = self.mag_gate {
            if !(p > 0.0 && p < 1.0) {
                return bad("mag_gate", "must be a probability in (0, 1)");
            }
        }
        Ok(())
    }
}

/// The rotation about the vertical (z) axis by `angle`.
fn rot_z(angle: f64) -> UnitQuaternion<f64> {
    UnitQuaternion::from_axis_angle(&Vector3::z_axis(), angle)
}

/// The attitude q_nav←body (ENU) from one accelerometer and one magnetometer reading (TRIAD:
/// up along f, east along m × up, north = up × east), with the frame's north `declination`
/// west of magnetic north. Fails (returns `None`) if either reading is zero or they are
/// parallel.
pub fn attitude_from_acc_mag(
    f: &Vector3<f64>,
    m: &Vector3<f64>,
    declination: f64,
) -> Option<UnitQuaternion<f64>> {
    // ANCHOR: real_ahrs_triad
    let up = f.try_normalize(1e-12)?;
    let east = m.cross(&up).try_normalize(1e-9)?;
    let north = up.cross(&east);
    let R_bn = Matrix3::from_columns(&[east, north, up]);
    let q_mag = UnitQuaternion::from_matrix(&R_bn.transpose());
    Some(rot_z(-declination) * q_mag)
    // ANCHOR_END: real_ahrs_triad
}

/// [x]×, the cross-product matrix.
fn skew(v: &Vector3<f64>) -> Matrix3<f64> {
    v.cross_matrix()
}

/// The nominal state of the [`Ahrs`]: the attitude q̂ (q_nav←body, ENU) and the gyro bias b̂.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Nominal {
    q: UnitQuaternion<f64>,
    bias: Vector3<f64>,
}

// ANCHOR: ahrs_reset
/// The injection of the error state into the nominal, q̂ ← q̂ ⊗ Exp(δθ), b̂ ← b̂ + δb, and the
/// reset of the error to zero with P ← J P Jᵀ, J = blockdiag(I − [δθ/2]×, I).
impl Inject<6> for Nominal {
    fn inject(&mut self, dx: &SVector<f64, 6>) {
        let e = State::from_vector(dx);
        self.q *= UnitQuaternion::from_scaled_axis(e.dtheta);
        self.bias += e.db;
    }

    fn reset_jacobian(&self, dx: &SVector<f64, 6>) -> Option<SMatrix<f64, 6, 6>> {
        let dtheta = State::from_vector(dx).dtheta;
        let mut J = SMatrix::<f64, 6, 6>::identity();
        J.fixed_view_mut::<3, 3>(State::DTHETA, State::DTHETA)
            .copy_from(&(Matrix3::identity() - skew(&(0.5 * dtheta))));
        Some(J)
    }
}

impl Nominal {
    /// Clamps each axis of the bias estimate to ±`max` (after an injection); whether one was
    /// beyond it.
    fn clamp_bias(&mut self, max: f64) -> bool {
        let beyond = self.bias.iter().any(|b| b.abs() > max);
        if beyond {
            self.bias = self.bias.map(|b| b.clamp(-max, max));
        }
        beyond
    }
}
// ANCHOR_END: ahrs_reset

/// The error-state AHRS of part (b): nominal quaternion and gyro bias, and the EKF over the
/// error state [`error_state::State`], injected and reset after every accepted update (an
/// [`Eskf`]).
#[derive(Debug, Clone)]
pub struct Ahrs {
    eskf: Eskf<Nominal, 6>,
    cfg: AhrsConfig,
    m_n: Vector3<f64>,
    gate: Option<Gate>,
    log: GateLog,
    /// Reference magnitude and dip (rad) of the field for the disturbance detector.
    mag_reference: (f64, f64),
    /// Time of the last accepted magnetometer reading (or of the start).
    last_mag_accept: f64,
    /// Time and heading innovation (rad) of the detector-clean readings the gate rejected
    /// since then, over the last `mag_reacquire_after`.
    rejected_innovations: std::collections::VecDeque<(f64, f64)>,
    /// Time the body has been at rest so far (s).
    rest_for: f64,
    /// The recent mean of (|f| − g)² and the step it is averaged over.
    motion: f64,
    last_dt: f64,
    stats: AhrsStats,
}

/// What the robustness measures of an [`Ahrs`] did, counted over its run.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct AhrsStats {
    /// Magnetometer readings not fused because the disturbance detector flagged them (the
    /// magnitude or dip far from the reference).
    pub mag_disturbed: usize,
    /// Re-acquisitions of the heading (variance inflated after a run of gate rejections).
    pub mag_reacquisitions: usize,
    /// The first re-acquisition time (s).
    pub first_reacquisition: Option<f64>,
    /// Zero-rate updates fused at rest.
    pub rest_updates: usize,
    /// Bias estimates clamped to `max_gyro_bias`.
    pub bias_clamps: usize,
}

impl Ahrs {
    /// A filter at attitude `q` (q_nav←body, ENU), gyro bias `bias`, with the Earth field `m_n`
    /// in ENU (the vector magnetometer mode's reference, and the disturbance detector's first
    /// magnitude and dip); P0 from the config's initial σ.
    ///
    /// Fails if a setting is out of range ([`AhrsConfig::validate`]).
    pub fn new(
        q: UnitQuaternion<f64>,
        bias: Vector3<f64>,
        m_n: Vector3<f64>,
        cfg: AhrsConfig,
    ) -> Result<Ahrs> {
        cfg.validate()?;
        let gate = cfg.mag_gate.map(Gate::new).transpose()?;
        let (sa, sb) = (cfg.initial_attitude_std, cfg.initial_bias_std);
        let variances = State {
            dtheta: Vector3::repeat(sa * sa),
            db: Vector3::repeat(sb * sb),
        };
        let P0 = SMatrix::<f64, 6, 6>::from_diagonal(&variances.to_vector());
        Ok(Ahrs {
            eskf: Eskf::new(Nominal { q, bias }, P0)?,
            cfg,
            m_n,
            gate,
            log: GateLog::new(),
            mag_reference: (m_n.norm(), dip(&m_n)),
            last_mag_accept: 0.0,
            rejected_innovations: std::collections::VecDeque::new(),
            rest_for: 0.0,
            motion: 0.0,
            last_dt: 0.0,
            stats: AhrsStats::default(),
        })
    }

    /// Initialises from the first accelerometer and magnetometer readings, as the published
    /// Madgwick/Mahony filters do: the attitude by [`attitude_from_acc_mag`], zero gyro bias,
    /// and the reference field m_n = R₀ m (its magnitude and inclination as read).
    ///
    /// Fails if the readings are non-finite, zero or parallel, or as [`Ahrs::new`].
    pub fn from_first_sample(f: &Vector3<f64>, m: &Vector3<f64>, cfg: AhrsConfig) -> Result<Ahrs> {
        let bad = estimator_core::Error::InvalidArgument {
            what: "first accelerometer/magnetometer sample",
            reason: "non-finite, zero or parallel readings give no attitude",
        };
        if !(f.iter().chain(m.iter()).all(|c| c.is_finite())) {
            return Err(bad);
        }
        let q = attitude_from_acc_mag(f, m, cfg.declination).ok_or(bad)?;
        Ahrs::new(q, Vector3::zeros(), q * m, cfg)
    }

    /// Propagates over dt with the gyro reading `gyro` (rad/s, body frame), held over the step:
    /// the covariance through [`error_state::Step`] at ω̂ = gyro − b̂, with the rate noise
    /// N²/dt + (k |ω̂|)² (k = `gyro_scale_std`), then the nominal q̂ ← q̂ ⊗ Exp(ω̂ dt).
    pub fn predict(&mut self, gyro: &Vector3<f64>, dt: f64) -> Result<()> {
        let w = gyro - self.eskf.nominal().bias;
        let k = self.cfg.gyro_scale_std * w.norm();
        let sg2 = self.cfg.gyro_arw * self.cfg.gyro_arw / dt + k * k;
        let sb2 = self.cfg.gyro_bias_rw * self.cfg.gyro_bias_rw;
        let random_walk = State {
            dtheta: Vector3::zeros(),
            db: Vector3::repeat(sb2),
        };
        let noise = ProcessNoise {
            input_variance: Vector3::repeat(sg2),
            random_walk: random_walk.to_vector(),
        };
        self.eskf.predict(
            &error_state::Step,
            &error_state::StepParams { w, dt },
            QNoise::Diagonal(&noise),
        )?;
        let q = &mut self.eskf.nominal_mut().q;
        *q *= UnitQuaternion::from_scaled_axis(w * dt);
        q.renormalize();
        self.last_dt = dt;
        // The rest detector and, at rest, the zero-rate update.
        if self.cfg.rest_rate > 0.0 && w.norm() < self.cfg.rest_rate {
            self.rest_for += dt;
        } else {
            self.rest_for = 0.0;
        }
        Ok(())
    }

    /// Fuses an accelerometer reading (m/s², body frame) as gravity, with σ² =
    /// `accel_std`² + k² mean((|f| − g)²) (k = `accel_motion_gain`, the mean over the last
    /// `accel_motion_time`), then resets. With the rest
    /// detector on, a reading far from g also ends a rest, and a gyro reading at rest is fused
    /// as the bias (call [`Ahrs::update_rest`] after this).
    pub fn update_accelerometer(&mut self, f: &Vector3<f64>) -> Result<Innovation<3>> {
        let dev = f.norm() - self.cfg.gravity;
        if dev.abs() > self.cfg.rest_accel {
            self.rest_for = 0.0;
        }
        let a = (self.last_dt / self.cfg.accel_motion_time).min(1.0);
        self.motion += a * (dev * dev - self.motion);
        let k2 = self.cfg.accel_motion_gain * self.cfg.accel_motion_gain;
        let s2 = self.cfg.accel_std * self.cfg.accel_std + k2 * self.motion;
        let params = error_state::AccelerometerParams {
            r: self.eskf.nominal().q.to_rotation_matrix().into_inner(),
            g_n: Vector3::new(0.0, 0.0, self.cfg.gravity),
        };
        let R = Matrix3::identity() * s2;
        let tilt_only = self.cfg.accel_tilt_only;
        // Tilt only: the correction's part about the navigation vertical u = R̂ᵀ e_z dropped.
        let tilt = |n: &Nominal, dx: &mut SVector<f64, 6>| {
            if tilt_only {
                let u = n.q.inverse() * Vector3::z();
                let mut e = State::from_vector(dx);
                let vertical = u * u.dot(&e.dtheta);
                e.dtheta -= vertical;
                *dx = e.to_vector();
            }
        };
        let report = self.eskf.fuse_adjusted(
            &error_state::Accelerometer,
            f,
            &params,
            &Update::with_r(&R),
            tilt,
        )?;
        self.bound_bias();
        Ok(report.innovation)
    }

    /// Whether the rest detector holds: |ω − b̂| below `rest_rate` and ||f| − g| below
    /// `rest_accel` for `rest_time` (never with `rest_rate` = 0).
    pub fn at_rest(&self) -> bool {
        self.cfg.rest_rate > 0.0 && self.rest_for >= self.cfg.rest_time
    }

    /// At rest ([`Ahrs::at_rest`]), fuses the gyro reading `gyro` as its bias (the zero-rate
    /// update [`error_state::GyroAtRest`], σ = `rest_rate_std`) and returns its innovation;
    /// otherwise does nothing and returns `None`.
    pub fn update_rest(&mut self, gyro: &Vector3<f64>) -> Result<Option<Innovation<3>>> {
        if !self.at_rest() {
            return Ok(None);
        }
        let s2 = self.cfg.rest_rate_std * self.cfg.rest_rate_std;
        let params = error_state::GyroAtRestParams {
            b: self.eskf.nominal().bias,
        };
        let R = Matrix3::identity() * s2;
        let report =
            self.eskf
                .fuse(&error_state::GyroAtRest, gyro, &params, &Update::with_r(&R))?;
        self.bound_bias();
        self.stats.rest_updates += 1;
        Ok(Some(report.innovation))
    }

    /// Holds the gyro-bias estimate within `max_gyro_bias` after an injection, counting the
    /// clamps in [`AhrsStats::bias_clamps`].
    fn bound_bias(&mut self) {
        if self.eskf.nominal_mut().clamp_bias(self.cfg.max_gyro_bias) {
            self.stats.bias_clamps += 1;
        }
    }

    /// Magnitude and dip of a magnetometer reading `m` (body frame) with the current tilt.
    fn magnitude_and_dip(&self, m: &Vector3<f64>) -> (f64, f64) {
        (m.norm(), dip(&(self.eskf.nominal().q * m)))
    }

    /// Whether the disturbance detector flags a reading of magnitude `norm` and dip `dip`:
    /// either too far from the reference.
    fn disturbed(&self, norm: f64, dip: f64) -> bool {
        let (n0, d0) = self.mag_reference;
        (norm - n0).abs() > self.cfg.mag_norm_tolerance * n0
            || (dip - d0).abs() > self.cfg.mag_dip_tolerance
    }

    /// Inflates the variance of the heading (the rotation about the navigation vertical, in
    /// the body frame u = R̂ᵀ e_z) to σ²: P_θθ += (σ² − uᵀ P_θθ u) u uᵀ when that is positive.
    fn inflate_heading(&mut self, std: f64) -> Result<()> {
        let u = self.eskf.nominal().q.inverse() * Vector3::z();
        let mut P = *self.eskf.covariance();
        let (i, j) = (State::DTHETA, State::DTHETA);
        let current = (u.transpose() * P.fixed_view::<3, 3>(i, j) * u)[(0, 0)];
        let add = std * std - current;
        if add > 0.0 {
            let mut block = P.fixed_view_mut::<3, 3>(i, j);
            block += u * u.transpose() * add;
            self.eskf.set_covariance(P)?;
        }
        Ok(())
    }

    /// Fuses a magnetometer reading (body frame) in the configured [`MagMode`] and returns its
    /// outcome with its NIS. In turn:
    ///
    /// 1. the disturbance detector: a reading whose magnitude or dip is far from the reference
    ///    is not fused (counted in [`AhrsStats::mag_disturbed`], NIS not computed: 0);
    /// 2. the gate, if one is configured, logged at time `t`;
    /// 3. re-acquisition: a reading that passed the detector but not the gate, more than
    ///    `mag_reacquire_after` after the last accepted reading, when the heading innovations
    ///    of the readings rejected over that window agree (circular spread below
    ///    `mag_reacquire_spread`), inflates the heading variance to `mag_reacquire_std`² and
    ///    goes through the gate again.
    ///
    /// An accepted reading is injected and reset, and moves the reference magnitude and dip
    /// towards its own with the time constant `mag_reference_time`; a rejected one leaves the
    /// filter unchanged.
    pub fn update_magnetometer(&mut self, m: &Vector3<f64>, t: f64) -> Result<MagOutcome> {
        // At the attitude before the update: the detector's magnitude and dip, and what an
        // accepted reading moves the reference towards.
        let (norm, dip) = self.magnitude_and_dip(m);
        if self.disturbed(norm, dip) {
            self.stats.mag_disturbed += 1;
            return Ok(MagOutcome {
                accepted: false,
                nis: 0.0,
                disturbed: true,
            });
        }
        let mut outcome = self.fuse_magnetometer(m, t)?;
        if !outcome.accepted {
            let window = self.cfg.mag_reacquire_after;
            let n = self.eskf.nominal().q * m;
            let nu = wrap_angle(n.x.atan2(n.y) - self.cfg.declination);
            let r = &mut self.rejected_innovations;
            r.push_back((t, nu));
            while r.front().is_some_and(|(t0, _)| *t0 < t - window) {
                r.pop_front();
            }
            let span = r.front().map_or(0.0, |(t0, _)| t - t0);
            if t - self.last_mag_accept > window && span >= 0.8 * window && r.len() >= 10 {
                // Circular spread: √(−2 ln |mean e^{iν}|).
                let (sin, cos) = r
                    .iter()
                    .fold((0.0, 0.0), |(s, c), (_, v)| (s + v.sin(), c + v.cos()));
                let resultant = sin.hypot(cos) / r.len() as f64;
                let spread = (-2.0 * resultant.min(1.0).ln()).max(0.0).sqrt();
                if spread < self.cfg.mag_reacquire_spread {
                    self.inflate_heading(self.cfg.mag_reacquire_std)?;
                    self.stats.mag_reacquisitions += 1;
                    self.stats.first_reacquisition.get_or_insert(t);
                    outcome = self.fuse_magnetometer(m, t)?;
                }
            }
        }
        if outcome.accepted {
            self.rejected_innovations.clear();
            let a = ((t - self.last_mag_accept).max(0.0) / self.cfg.mag_reference_time).min(1.0);
            let (n0, d0) = self.mag_reference;
            self.mag_reference = (n0 + a * (norm - n0), d0 + a * (dip - d0));
            self.last_mag_accept = t;
            self.bound_bias();
        }
        Ok(outcome)
    }

    /// One magnetometer update behind the gate (no detector, no re-acquisition), injected and
    /// reset if accepted.
    fn fuse_magnetometer(&mut self, m: &Vector3<f64>, t: f64) -> Result<MagOutcome> {
        let r = self.eskf.nominal().q.to_rotation_matrix().into_inner();
        let s2 = self.cfg.mag_std * self.cfg.mag_std;
        let o = match self.cfg.mag_mode {
            MagMode::Vector => {
                let params = error_state::MagnetometerParams { r, m_n: self.m_n };
                let R = Matrix3::identity() * s2;
                let gate = self.gate.as_ref();
                let o = self
                    .eskf
                    .update(&error_state::Magnetometer, m, &params, &R, gate)?;
                self.log.record("magnetometer", t, &o);
                (o.is_accepted(), o.innovation().nis)
            }
            MagMode::Heading => {
                // ANCHOR: real_ahrs_heading
                let n = r * m;
                let h2 = n.x * n.x + n.y * n.y;
                let psi = n.x.atan2(n.y);
                let d = self.cfg.declination;
                // z chosen so that z − h(0) is the wrapped heading difference.
                let z = Vector1::new(d + wrap_angle(psi - d));
                let floor = self.cfg.heading_floor_std;
                let R = Matrix1::new(s2 / h2 + floor * floor);
                let params = error_state::MagYawParams { r, psi: d };
                // ANCHOR_END: real_ahrs_heading
                let gate = self.gate.as_ref();
                let o = self
                    .eskf
                    .update(&error_state::MagYaw, &z, &params, &R, gate)?;
                self.log.record("mag_heading", t, &o);
                (o.is_accepted(), o.innovation().nis)
            }
        };
        Ok(MagOutcome {
            accepted: o.0,
            nis: o.1,
            disturbed: false,
        })
    }

    /// What the robustness measures did so far.
    pub fn stats(&self) -> &AhrsStats {
        &self.stats
    }

    /// The reference magnitude and dip (rad, positive below the horizontal) of the
    /// disturbance detector.
    pub fn mag_reference(&self) -> (f64, f64) {
        self.mag_reference
    }

    /// The attitude estimate q_nav←body (ENU).
    pub fn attitude(&self) -> UnitQuaternion<f64> {
        self.eskf.nominal().q
    }

    /// The gyro-bias estimate (rad/s).
    pub fn gyro_bias(&self) -> Vector3<f64> {
        self.eskf.nominal().bias
    }

    /// The covariance of the error state (δθ, δb).
    pub fn covariance(&self) -> &SMatrix<f64, 6, 6> {
        self.eskf.covariance()
    }

    /// The reference field m_n (ENU) of the vector magnetometer mode.
    pub fn reference_field(&self) -> Vector3<f64> {
        self.m_n
    }

    /// Accepted and rejected magnetometer updates.
    pub fn gate_log(&self) -> &GateLog {
        &self.log
    }

    /// The error state of a true attitude `q` and bias `b` relative to this filter's nominal:
    /// (Log(q̂⁻¹ q), b − b̂), the quantity its covariance describes.
    pub fn error_of(&self, q: &UnitQuaternion<f64>, b: &Vector3<f64>) -> SVector<f64, 6> {
        let n = self.eskf.nominal();
        State {
            dtheta: (n.q.inverse() * q).scaled_axis(),
            db: b - n.bias,
        }
        .to_vector()
    }
}

/// The outcome of one magnetometer update.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MagOutcome {
    /// Whether it was fused.
    pub accepted: bool,
    /// Its NIS at the prior (0 when the disturbance detector stopped it before the gate).
    pub nis: f64,
    /// Whether the disturbance detector flagged it.
    pub disturbed: bool,
}

/// The dip of a field n given in ENU: the angle below the horizontal (rad).
fn dip(n: &Vector3<f64>) -> f64 {
    (-n.z).atan2(n.x.hypot(n.y))
}

/// An angle wrapped to (−π, π].
pub fn wrap_angle(a: f64) -> f64 {
    let two_pi = 2.0 * std::f64::consts::PI;
    let w = a - two_pi * (a / two_pi).round();
    if w <= -std::f64::consts::PI {
        w + two_pi
    } else {
        w
    }
}

/// Roll, pitch, yaw (ZYX, ENU; yaw from east towards north) of an attitude, for display.
pub fn euler_zyx(q: &UnitQuaternion<f64>) -> Vector3<f64> {
    let (r, p, y) = q.euler_angles();
    Vector3::new(r, p, y)
}

// ---------------------------------------------------------------------------------------------
// Simulator.
// ---------------------------------------------------------------------------------------------

/// A magnetic disturbance: a field `field` (ENU, field units) added between `start` and `end`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Disturbance {
    /// Start time (s).
    pub start: f64,
    /// End time (s).
    pub end: f64,
    /// The added field in ENU (at full strength).
    pub field: Vector3<f64>,
    /// Time (s) over which the field grows from zero after `start` and falls back to zero
    /// before `end` (a magnet brought near and taken away); 0: a step.
    pub ramp: f64,
}

impl Disturbance {
    /// The added field at time t (zero outside [start, end)).
    pub fn at(&self, t: f64) -> Vector3<f64> {
        if t < self.start || t >= self.end {
            return Vector3::zeros();
        }
        let w = if self.ramp > 0.0 {
            ((t - self.start).min(self.end - t) / self.ramp).min(1.0)
        } else {
            1.0
        };
        self.field * w
    }
}

/// Settings of the AHRS simulator.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SimConfig {
    /// Time step (s).
    pub dt: f64,
    /// Number of samples.
    pub steps: usize,
    /// Initial attitude q_nav←body (ENU).
    pub q0: UnitQuaternion<f64>,
    /// Amplitude of the body rate on each axis (rad/s): ω_i(t) = A_i sin(2π t/T_i + φ_i).
    pub rate_amplitude: Vector3<f64>,
    /// Period of each axis (s).
    pub rate_period: Vector3<f64>,
    /// Phase of each axis (rad).
    pub rate_phase: Vector3<f64>,
    /// Initial gyro bias (rad/s).
    pub gyro_bias: Vector3<f64>,
    /// Gyro angle random walk (rad/√s).
    pub gyro_arw: f64,
    /// Gyro-bias random walk (rad/s/√s).
    pub gyro_bias_rw: f64,
    /// Accelerometer σ (m/s²).
    pub accel_std: f64,
    /// Magnetometer σ per axis (µT).
    pub mag_std: f64,
    /// Gravity (m/s²).
    pub gravity: f64,
    /// Field strength (µT).
    pub field_strength: f64,
    /// Inclination (dip) of the field, rad, positive down.
    pub inclination: f64,
    /// Declination, rad, east positive.
    pub declination: f64,
    /// An optional magnetic disturbance.
    pub disturbance: Option<Disturbance>,
    /// Amplitude (m/s², ENU) of a linear acceleration a(t) = A sin(2π t / T) on each axis (a
    /// hand moving the sensor about), seen by the accelerometer: f = Rᵀ (g_n + a).
    pub linear_accel_amplitude: Vector3<f64>,
    /// Its period T (s).
    pub linear_accel_period: f64,
}

impl Default for SimConfig {
    /// 30 s at 100 Hz of a slow three-axis tumble, a consumer MEMS IMU, a mid-latitude field
    /// (50 µT, dip 65°, declination 4°), no disturbance.
    fn default() -> Self {
        SimConfig {
            dt: 0.01,
            steps: 3000,
            q0: UnitQuaternion::from_euler_angles(0.1, -0.2, 0.5),
            rate_amplitude: Vector3::new(0.5, 0.4, 0.6),
            rate_period: Vector3::new(7.0, 11.0, 13.0),
            rate_phase: Vector3::new(0.0, 1.0, 2.0),
            gyro_bias: Vector3::new(0.01, -0.008, 0.005),
            gyro_arw: 1e-3,
            gyro_bias_rw: 1e-4,
            accel_std: 0.05,
            mag_std: 0.5,
            gravity: GRAVITY,
            field_strength: 50.0,
            inclination: 65f64.to_radians(),
            declination: 4f64.to_radians(),
            disturbance: None,
            linear_accel_amplitude: Vector3::zeros(),
            linear_accel_period: 1.0,
        }
    }
}

impl SimConfig {
    /// The Earth field in ENU: B (cos I sin D, cos I cos D, −sin I).
    pub fn field(&self) -> Vector3<f64> {
        let (i, d) = (self.inclination, self.declination);
        self.field_strength * Vector3::new(i.cos() * d.sin(), i.cos() * d.cos(), -i.sin())
    }

    /// The filter configuration matching this simulator's sensors (vector magnetometer).
    pub fn filter_config(&self) -> AhrsConfig {
        AhrsConfig {
            gyro_arw: self.gyro_arw,
            gyro_bias_rw: self.gyro_bias_rw,
            accel_std: self.accel_std,
            mag_std: self.mag_std,
            gravity: self.gravity,
            declination: self.declination,
            ..AhrsConfig::plain()
        }
    }
}

/// One simulated sample.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sample {
    /// Time (s).
    pub t: f64,
    /// True attitude q_nav←body at t.
    pub q: UnitQuaternion<f64>,
    /// True gyro bias at t (rad/s).
    pub gyro_bias: Vector3<f64>,
    /// The gyro reading of the previous step, held from t − dt to t (rad/s): ω + b + noise
    /// (zero at the first sample).
    pub gyro_prev: Vector3<f64>,
    /// Accelerometer reading at t (m/s²).
    pub acc: Vector3<f64>,
    /// Magnetometer reading at t (µT).
    pub mag: Vector3<f64>,
    /// Whether the disturbance is on at t.
    pub disturbed: bool,
}

/// Simulates the attitude, gyro bias and sensors, seeded. The body rate ω is held over each
/// step and the truth propagated exactly, q ← q ⊗ Exp(ω dt); the gyro reads ω + b + n with
/// n ~ N(0, N²/dt); the bias follows its random walk; the accelerometer reads
/// Rᵀ ((0, 0, g) + a) + v (a the optional linear acceleration) and the magnetometer
/// Rᵀ (m_n + disturbance) + v.
pub fn simulate(cfg: &SimConfig, seed: u64) -> Vec<Sample> {
    let mut rng = rand::rngs::StdRng::seed_from_u64(seed);
    let mut gauss3 = |s: f64| -> Vector3<f64> {
        Vector3::new(
            rng.sample::<f64, _>(StandardNormal),
            rng.sample::<f64, _>(StandardNormal),
            rng.sample::<f64, _>(StandardNormal),
        ) * s
    };
    let g_n = Vector3::new(0.0, 0.0, cfg.gravity);
    let m_n = cfg.field();
    let two_pi = 2.0 * std::f64::consts::PI;
    let mut q = cfg.q0;
    let mut b = cfg.gyro_bias;
    let mut gyro_prev = Vector3::zeros();
    let mut out = Vec::with_capacity(cfg.steps);
    for k in 0..cfg.steps {
        let t = k as f64 * cfg.dt;
        let disturbance = cfg.disturbance.filter(|d| t >= d.start && t < d.end);
        let field = m_n + disturbance.map_or(Vector3::zeros(), |d| d.at(t));
        let a = cfg.linear_accel_amplitude * (two_pi * t / cfg.linear_accel_period).sin();
        let Rt = q.inverse();
        out.push(Sample {
            t,
            q,
            gyro_bias: b,
            gyro_prev,
            acc: Rt * (g_n + a) + gauss3(cfg.accel_std),
            mag: Rt * field + gauss3(cfg.mag_std),
            disturbed: disturbance.is_some(),
        });
        let w = Vector3::from_fn(|i, _| {
            cfg.rate_amplitude[i] * (two_pi * t / cfg.rate_period[i] + cfg.rate_phase[i]).sin()
        });
        gyro_prev = w + b + gauss3(cfg.gyro_arw / cfg.dt.sqrt());
        q *= UnitQuaternion::from_scaled_axis(w * cfg.dt);
        b += gauss3(cfg.gyro_bias_rw * cfg.dt.sqrt());
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn levelling_inverts_the_specific_force_at_rest() {
        for (roll, pitch) in [(0.0, 0.0), (0.3, -0.2), (-2.5, 1.2), (3.0, -1.4)] {
            let f = specific_force_at_rest(roll, pitch, GRAVITY);
            let t = tilt_from_specific_force(&f);
            assert_relative_eq!(t[0], roll, epsilon = 1e-12);
            assert_relative_eq!(t[1], pitch, epsilon = 1e-12);
            // And the ZYX rotation gives the same reading.
            let q = UnitQuaternion::from_euler_angles(roll, pitch, 0.7);
            assert_relative_eq!(
                q.inverse() * Vector3::new(0.0, 0.0, GRAVITY),
                f,
                epsilon = 1e-12
            );
        }
    }

    #[test]
    fn tilt_jacobian_matches_finite_differences() {
        let f = Vector3::new(1.3, -2.0, 9.1);
        let J = tilt_jacobian(&f);
        for j in 0..3 {
            let mut hi = f;
            let mut lo = f;
            hi[j] += 1e-6;
            lo[j] -= 1e-6;
            let d = (tilt_from_specific_force(&hi) - tilt_from_specific_force(&lo)) / 2e-6;
            assert_relative_eq!(J[(0, j)], d[0], epsilon = 1e-8);
            assert_relative_eq!(J[(1, j)], d[1], epsilon = 1e-8);
        }
    }

    #[test]
    fn triad_recovers_the_attitude_and_the_declination() {
        let cfg = SimConfig::default();
        let q = UnitQuaternion::from_euler_angles(0.4, -0.3, 2.0);
        let f = q.inverse() * Vector3::new(0.0, 0.0, GRAVITY);
        let m = q.inverse() * cfg.field();
        let est = attitude_from_acc_mag(&f, &m, cfg.declination).unwrap();
        assert!(est.angle_to(&q) < 1e-12);
        assert!(attitude_from_acc_mag(&f, &f, 0.0).is_none());
    }

    #[test]
    fn wrap_angle_range() {
        assert_relative_eq!(wrap_angle(3.5), 3.5 - 2.0 * std::f64::consts::PI);
        assert_relative_eq!(wrap_angle(-std::f64::consts::PI), std::f64::consts::PI);
        assert_relative_eq!(wrap_angle(0.25), 0.25);
    }

    /// The course's quasi-static case: the KF's roll and pitch converge to the truth and its
    /// variance falls as 1/k of the single-reading variance (Q small).
    #[test]
    fn tilt_kf_averages_noisy_readings() {
        let mut rng = rand::rngs::StdRng::seed_from_u64(3);
        let (roll, pitch, s) = (0.3, -0.5, 0.05);
        let f = specific_force_at_rest(roll, pitch, GRAVITY);
        let mut noisy = || f + Vector3::from_fn(|_, _| s * rng.sample::<f64, _>(StandardNormal));
        let mut kf = TiltKf::new(&noisy(), 1e-9, s).unwrap();
        for _ in 0..399 {
            kf.step(&noisy(), 0.01).unwrap();
        }
        let single = TiltKf::measurement_covariance(&f, s);
        assert_relative_eq!(
            kf.covariance()[(0, 0)],
            single[(0, 0)] / 400.0,
            max_relative = 0.02
        );
        let e = kf.roll_pitch() - Vector2::new(roll, pitch);
        assert!(e[0].abs() < 4.0 * kf.covariance()[(0, 0)].sqrt(), "{e}");
        assert!(e[1].abs() < 4.0 * kf.covariance()[(1, 1)].sqrt(), "{e}");
    }
}

/// The BROAD benchmark (Laidig et al., *Data* 6(7):72, 2021, CC BY 4.0): reading a trial
/// converted to CSV (or a log of one's own in the same columns, without the truth) and its
/// orientation-error metric.
pub mod broad {
    use super::{Ahrs, AhrsConfig};
    use estimator_core::nalgebra::{Quaternion, UnitQuaternion, Vector3};
    use std::fmt;

    /// The IMU columns, in order; the header may go on with [`TRUTH_COLUMNS`].
    pub const IMU_COLUMNS: [&str; 10] = [
        "t", "gyr_x", "gyr_y", "gyr_z", "acc_x", "acc_y", "acc_z", "mag_x", "mag_y", "mag_z",
    ];
    /// The optional truth columns after the IMU ones.
    pub const TRUTH_COLUMNS: [&str; 5] = ["q_w", "q_x", "q_y", "q_z", "movement"];

    /// The largest plausible |reading|: gyro (rad/s), accelerometer (m/s²), magnetometer (µT).
    /// Anything beyond is not a sensor reading (a unit error, a corrupt cell).
    pub const PLAUSIBLE: [f64; 3] = [1e3, 1e4, 1e5];

    /// One row of a trial: IMU readings and the optical truth.
    #[derive(Debug, Clone, Copy, PartialEq)]
    pub struct Row {
        /// Time (s).
        pub t: f64,
        /// Gyro (rad/s).
        pub gyr: Vector3<f64>,
        /// Accelerometer (m/s²).
        pub acc: Vector3<f64>,
        /// Magnetometer (µT).
        pub mag: Vector3<f64>,
        /// Truth q_ENU←IMU (magnetic-north ENU), `None` where the optical tracking is missing
        /// or the file has no truth columns.
        pub truth: Option<UnitQuaternion<f64>>,
        /// Whether the sample counts for the metric (`movement == 1`; false without truth
        /// columns).
        pub movement: bool,
    }

    /// A malformed trial file: what is wrong and where (line and column from 1; column 0: the
    /// whole line).
    #[derive(Debug, Clone, PartialEq, Eq)]
    pub struct ParseError {
        /// Line, from 1.
        pub line: usize,
        /// Column (character), from 1; 0 for the whole line.
        pub column: usize,
        /// What is wrong.
        pub message: String,
    }

    impl fmt::Display for ParseError {
        fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
            match self.column {
                0 => write!(f, "line {}: {}", self.line, self.message),
                c => write!(f, "line {}, column {c}: {}", self.line, self.message),
            }
        }
    }

    impl std::error::Error for ParseError {}

    /// A parsed trial: its rows and whether it carries the truth columns.
    #[derive(Debug, Clone, PartialEq)]
    pub struct Trial {
        /// The rows, in time order.
        pub rows: Vec<Row>,
        /// Whether the header had the truth columns.
        pub has_truth: bool,
    }

    /// Parses a trial CSV with the header `t,gyr_x,gyr_y,gyr_z,acc_x,acc_y,acc_z,mag_x,mag_y,mag_z`
    /// optionally followed by `q_w,q_x,q_y,q_z,movement` (the BROAD truth; `NaN` where missing).
    ///
    /// Fails with the line, the column and the field on a wrong header, a wrong number of
    /// fields, a cell that is not a number, a non-finite or implausible IMU value
    /// ([`PLAUSIBLE`]), a `movement` other than 0 or 1, or a time not after the previous row's
    /// (equal times are accepted; [`filter`] warns about them).
    pub fn parse_trial(text: &str) -> Result<Trial, ParseError> {
        let err = |line, column, message: String| ParseError {
            line,
            column,
            message,
        };
        let mut lines = text.lines();
        let header = lines
            .next()
            .ok_or_else(|| err(1, 0, "empty file: expected a header".into()))?;
        let names: Vec<&str> = header.trim_end_matches('\r').split(',').collect();
        let expected: Vec<&str> = IMU_COLUMNS.iter().chain(&TRUTH_COLUMNS).copied().collect();
        let mut column = 1;
        for (j, name) in names.iter().enumerate() {
            if j >= expected.len() || name.trim() != expected[j] {
                return Err(err(
                    1,
                    column,
                    format!(
                        "header field {} is {name:?}, expected {}; the header is {:?}, \
                         optionally followed by {:?}",
                        j + 1,
                        expected
                            .get(j)
                            .map_or("the end of the line".to_string(), |e| format!("{e:?}")),
                        IMU_COLUMNS.join(","),
                        TRUTH_COLUMNS.join(",")
                    ),
                ));
            }
            column += name.chars().count() + 1;
        }
        let width = names.len();
        if width != IMU_COLUMNS.len() && width != expected.len() {
            return Err(err(
                1,
                0,
                format!(
                    "the header has {width} columns: expected the 10 IMU columns, or those and \
                     the 5 truth columns"
                ),
            ));
        }
        let has_truth = width == expected.len();
        let mut rows: Vec<Row> = Vec::new();
        let mut v = [0.0f64; 15];
        for (i, line) in lines.enumerate() {
            let n = i + 2;
            let line = line.trim_end_matches('\r');
            if line.trim().is_empty() {
                continue;
            }
            let mut count = 0;
            let mut column = 1;
            for (j, field) in line.split(',').enumerate() {
                if j >= width {
                    return Err(err(
                        n,
                        column,
                        format!("more than the header's {width} fields"),
                    ));
                }
                let x = field.trim().parse::<f64>().map_err(|_| {
                    err(
                        n,
                        column,
                        format!("{}: {field:?} is not a number", expected[j]),
                    )
                })?;
                let limit = match j {
                    0 => f64::INFINITY,
                    1..=3 => PLAUSIBLE[0],
                    4..=6 => PLAUSIBLE[1],
                    7..=9 => PLAUSIBLE[2],
                    _ => f64::NAN,
                };
                if j < 10 && !(x.is_finite() && x.abs() <= limit) {
                    return Err(err(
                        n,
                        column,
                        format!(
                            "{} = {field}: {}",
                            expected[j],
                            if x.is_finite() {
                                format!("not a plausible reading (|value| > {limit:e})")
                            } else {
                                "not a finite number".to_string()
                            }
                        ),
                    ));
                }
                if j == 14 && x != 0.0 && x != 1.0 {
                    return Err(err(
                        n,
                        column,
                        format!("movement = {field}: expected 0 or 1"),
                    ));
                }
                v[j] = x;
                count += 1;
                column += field.chars().count() + 1;
            }
            if count != width {
                return Err(err(
                    n,
                    0,
                    format!("{count} fields, expected the header's {width}"),
                ));
            }
            if let Some(prev) = rows.last() {
                if v[0] < prev.t {
                    return Err(err(
                        n,
                        1,
                        format!(
                            "t = {} goes back in time from the previous row's {}",
                            v[0], prev.t
                        ),
                    ));
                }
            }
            let (truth, movement) = if has_truth {
                let q = Quaternion::new(v[10], v[11], v[12], v[13]);
                let truth = (q.coords.iter().all(|c| c.is_finite()) && q.norm() > 0.5)
                    .then(|| UnitQuaternion::from_quaternion(q));
                (truth, v[14] == 1.0)
            } else {
                (None, false)
            };
            rows.push(Row {
                t: v[0],
                gyr: Vector3::new(v[1], v[2], v[3]),
                acc: Vector3::new(v[4], v[5], v[6]),
                mag: Vector3::new(v[7], v[8], v[9]),
                truth,
                movement,
            });
        }
        if rows.is_empty() {
            return Err(err(1, 0, "no data rows after the header".into()));
        }
        Ok(Trial { rows, has_truth })
    }

    /// [`parse_trial`]'s rows, the error as text (`line L, column C: …`).
    pub fn parse(text: &str) -> Result<Vec<Row>, String> {
        parse_trial(text).map(|t| t.rows).map_err(|e| e.to_string())
    }

    /// The BROAD error of one sample (rad): (total, heading, inclination) of
    /// q_err = q_est ⊗ conj(q_truth), as `broad_utils.py` computes them: total 2 acos|w|,
    /// heading 2 atan|z/w|, inclination 2 acos √(w² + z²).
    pub fn errors(est: &UnitQuaternion<f64>, truth: &UnitQuaternion<f64>) -> [f64; 3] {
        // ANCHOR: real_ahrs_metric
        let e = est.quaternion() * truth.quaternion().conjugate();
        let e = e.normalize();
        let (w, z) = (e.w, e.k);
        let total = 2.0 * w.abs().clamp(0.0, 1.0).acos();
        let heading = 2.0 * (z / w).abs().atan();
        let inclination = 2.0 * (w * w + z * z).sqrt().clamp(0.0, 1.0).acos();
        [total, heading, inclination]
        // ANCHOR_END: real_ahrs_metric
    }

    /// The RMSE (degrees) of total, heading and inclination error.
    #[derive(Debug, Clone, Copy, PartialEq)]
    pub struct Rmse {
        /// Total rotation error.
        pub total: f64,
        /// Heading (rotation about the global vertical).
        pub heading: f64,
        /// Inclination (the remaining tilt).
        pub inclination: f64,
        /// Samples counted (movement == 1 and truth present).
        pub samples: usize,
    }

    /// Legal but suspicious things seen in a run, each with its count and first place.
    #[derive(Debug, Clone, PartialEq)]
    pub enum Warning {
        /// Rows with the same time as the previous row (not propagated, only fused).
        DuplicateTimes {
            /// How many.
            count: usize,
            /// The first one's time (s) and row (from 0).
            first: (f64, usize),
        },
        /// Steps longer than 5 times the median step (the gyro reading held over the gap).
        TimeJumps {
            /// How many.
            count: usize,
            /// The longest (s) and the time it starts at (s).
            longest: (f64, f64),
        },
        /// The longest run of consecutive magnetometer readings not fused (rejected by the
        /// gate or flagged as disturbed), if it lasted 1 s or more.
        MagRejectionRun {
            /// Readings in the run.
            readings: usize,
            /// First and last time (s).
            from: f64,
            /// Last time (s).
            to: f64,
        },
        /// Readings whose field magnitude or dip was far from the reference.
        MagDisturbed {
            /// How many.
            count: usize,
            /// Fraction of the readings that were not held repeats.
            fraction: f64,
        },
        /// Heading re-acquisitions after a run of gate rejections.
        Reacquisitions {
            /// How many.
            count: usize,
            /// The first one's time (s).
            first: f64,
        },
        /// Gyro-bias estimates that hit the bound `max_gyro_bias`.
        BiasClamped {
            /// How many updates clamped it.
            count: usize,
        },
    }

    impl fmt::Display for Warning {
        fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
            match self {
                Warning::DuplicateTimes { count, first } => write!(
                    f,
                    "{count} rows repeat the previous row's time (first at t = {} s, data row {})",
                    first.0, first.1
                ),
                Warning::TimeJumps { count, longest } => write!(
                    f,
                    "{count} time steps longer than 5 times the median step (longest {:.4} s \
                     from t = {} s)",
                    longest.0, longest.1
                ),
                Warning::MagRejectionRun { readings, from, to } => write!(
                    f,
                    "a run of {readings} magnetometer readings not fused from t = {from:.3} s \
                     to t = {to:.3} s ({:.1} s)",
                    to - from
                ),
                Warning::MagDisturbed { count, fraction } => write!(
                    f,
                    "{count} magnetometer readings ({:.1} %) had a magnitude or dip far from \
                     the reference (a magnetic disturbance) and were not fused",
                    100.0 * fraction
                ),
                Warning::Reacquisitions { count, first } => write!(
                    f,
                    "the heading was re-acquired {count} times after runs of gate rejections \
                     (first at t = {first:.3} s)"
                ),
                Warning::BiasClamped { count } => write!(
                    f,
                    "the gyro-bias estimate hit its bound (max_gyro_bias) on {count} updates"
                ),
            }
        }
    }

    /// The result of filtering a log.
    #[derive(Debug, Clone)]
    pub struct Filtered {
        /// The metric, when the log has truth to score (`movement == 1` with a truth).
        pub rmse: Option<Rmse>,
        /// Rows processed.
        pub rows: usize,
        /// Magnetometer updates accepted.
        pub mag_accepted: usize,
        /// Magnetometer updates rejected (by the gate or the disturbance detector).
        pub mag_rejected: usize,
        /// … of which the disturbance detector flagged.
        pub mag_disturbed: usize,
        /// Magnetometer readings not fused because they repeat the previous one (the logger
        /// holds the last value between magnetometer samples).
        pub mag_repeats: usize,
        /// Zero-rate updates at rest.
        pub rest_updates: usize,
        /// Final gyro-bias estimate (rad/s).
        pub gyro_bias: Vector3<f64>,
        /// Suspicious things seen, with evidence.
        pub warnings: Vec<Warning>,
    }

    /// Runs the AHRS over the rows, initialised from the first acc/mag sample
    /// ([`Ahrs::from_first_sample`]); at each later row: predict over the time step from the
    /// time column with that row's gyro (no prediction for a repeated time), fuse its
    /// accelerometer, the zero-rate update if at rest, then its magnetometer unless the
    /// reading is a repeat of the previous one (the logger holds values). `inspect` sees each
    /// row and the filter after it. The estimate after each row is scored against the truth by
    /// [`errors`] over the `movement == 1` rows with a truth.
    ///
    /// Fails if there are no rows or a filter step fails.
    pub fn filter(
        rows: &[Row],
        cfg: AhrsConfig,
        mut inspect: impl FnMut(&Row, &Ahrs),
    ) -> estimator_core::Result<Filtered> {
        let first = rows.first().ok_or(estimator_core::Error::InvalidArgument {
            what: "trial",
            reason: "has no rows",
        })?;
        let mut ahrs = Ahrs::from_first_sample(&first.acc, &first.mag, cfg)?;
        let mut sums = [0.0f64; 3];
        let mut samples = 0;
        let mut mag_repeats = 0;
        let mut score = |ahrs: &Ahrs, row: &Row| {
            inspect(row, ahrs);
            if let (true, Some(truth)) = (row.movement, row.truth) {
                let e = errors(&ahrs.attitude(), &truth);
                for (s, e) in sums.iter_mut().zip(e) {
                    *s += e * e;
                }
                samples += 1;
            }
        };
        score(&ahrs, first);
        let mut steps: Vec<f64> = rows.windows(2).map(|w| w[1].t - w[0].t).collect();
        let mut duplicates = (0, None);
        let mut run = (0usize, 0.0, 0.0);
        let mut longest_run = (0usize, 0.0, 0.0);
        for (k, w) in rows.windows(2).enumerate() {
            let (prev, row) = (&w[0], &w[1]);
            let dt = row.t - prev.t;
            if dt > 0.0 {
                ahrs.predict(&row.gyr, dt)?;
            } else {
                duplicates.0 += 1;
                duplicates.1.get_or_insert((row.t, k + 1));
            }
            ahrs.update_accelerometer(&row.acc)?;
            ahrs.update_rest(&row.gyr)?;
            if row.mag != prev.mag {
                let o = ahrs.update_magnetometer(&row.mag, row.t)?;
                if o.accepted {
                    run.0 = 0;
                } else {
                    if run.0 == 0 {
                        run.1 = row.t;
                    }
                    run.0 += 1;
                    run.2 = row.t;
                    if run.2 - run.1 > longest_run.2 - longest_run.1 {
                        longest_run = run;
                    }
                }
            } else {
                mag_repeats += 1;
            }
            score(&ahrs, row);
        }
        let rmse = (samples > 0).then(|| {
            let rms = |s: f64| (s / samples as f64).sqrt().to_degrees();
            Rmse {
                total: rms(sums[0]),
                heading: rms(sums[1]),
                inclination: rms(sums[2]),
                samples,
            }
        });
        let stats = *ahrs.stats();
        let mag_rejected = ahrs.gate_log().rejected() + stats.mag_disturbed;
        let mut warnings = Vec::new();
        if let (n, Some(first)) = duplicates {
            warnings.push(Warning::DuplicateTimes { count: n, first });
        }
        let jumps: Vec<(f64, f64)> = {
            steps.retain(|d| *d > 0.0);
            steps.sort_by(f64::total_cmp);
            let median = steps.get(steps.len() / 2).copied().unwrap_or(0.0);
            rows.windows(2)
                .filter(|w| median > 0.0 && w[1].t - w[0].t > 5.0 * median)
                .map(|w| (w[1].t - w[0].t, w[0].t))
                .collect()
        };
        if let Some(longest) = jumps.iter().copied().max_by(|a, b| a.0.total_cmp(&b.0)) {
            warnings.push(Warning::TimeJumps {
                count: jumps.len(),
                longest,
            });
        }
        if longest_run.2 - longest_run.1 >= 1.0 {
            warnings.push(Warning::MagRejectionRun {
                readings: longest_run.0,
                from: longest_run.1,
                to: longest_run.2,
            });
        }
        let fused_or_not = ahrs.gate_log().total() + stats.mag_disturbed;
        if stats.mag_disturbed > 0 {
            warnings.push(Warning::MagDisturbed {
                count: stats.mag_disturbed,
                fraction: stats.mag_disturbed as f64 / fused_or_not.max(1) as f64,
            });
        }
        if let Some(first) = stats.first_reacquisition {
            warnings.push(Warning::Reacquisitions {
                count: stats.mag_reacquisitions,
                first,
            });
        }
        if stats.bias_clamps > 0 {
            warnings.push(Warning::BiasClamped {
                count: stats.bias_clamps,
            });
        }
        Ok(Filtered {
            rmse,
            rows: rows.len(),
            mag_accepted: ahrs.gate_log().accepted,
            mag_rejected,
            mag_disturbed: stats.mag_disturbed,
            mag_repeats,
            rest_updates: stats.rest_updates,
            gyro_bias: ahrs.gyro_bias(),
            warnings,
        })
    }

    /// The result of running the AHRS over a trial with truth.
    #[derive(Debug, Clone)]
    pub struct Run {
        /// The metric.
        pub rmse: Rmse,
        /// Magnetometer updates accepted and rejected.
        pub mag_accepted: usize,
        /// Rejected magnetometer updates (by the gate or the disturbance detector).
        pub mag_rejected: usize,
        /// Magnetometer readings not fused because they repeat the previous one (the logger
        /// holds the last value between magnetometer samples).
        pub mag_repeats: usize,
        /// Final gyro-bias estimate (rad/s).
        pub gyro_bias: Vector3<f64>,
    }

    /// [`filter`] over a trial with truth, the metric required.
    ///
    /// Fails if the trial is empty, if no sample counts for the metric (`movement == 1` with a
    /// truth), or if a filter step fails.
    pub fn run(rows: &[Row], cfg: AhrsConfig) -> estimator_core::Result<Run> {
        run_with(rows, cfg, |_, _| {})
    }

    /// [`run`], calling `inspect` with each row and the filter after that row.
    pub fn run_with(
        rows: &[Row],
        cfg: AhrsConfig,
        inspect: impl FnMut(&Row, &Ahrs),
    ) -> estimator_core::Result<Run> {
        let f = filter(rows, cfg, inspect)?;
        let rmse = f.rmse.ok_or(estimator_core::Error::InvalidArgument {
            what: "BROAD trial",
            reason: "has no sample with movement == 1 and a truth quaternion to score",
        })?;
        Ok(Run {
            rmse,
            mag_accepted: f.mag_accepted,
            mag_rejected: f.mag_rejected,
            mag_repeats: f.mag_repeats,
            gyro_bias: f.gyro_bias,
        })
    }
}

/// The filter settings used on the BROAD trials: [`AhrsConfig::default`] with the magnetometer
/// in `mag_mode`, the same for every trial.
///
/// The white-noise figures of the defaults match the BROAD IMU (myon aktos-t, 285.7 Hz): its
/// rest phases before the movement (outside the scored samples) show a gyro σ ≈ 0.0017 rad/s
/// per reading, i.e. an ARW of 1.0e-4 rad/√s, an accelerometer σ ≈ 0.05 m/s² and a
/// magnetometer σ ≈ 0.7 µT per axis. The allowances for what white noise does not cover (the
/// accelerometer σ raised to 0.4 m/s² for hand-held motion, the heading floor of 0.05 rad, the
/// gyro scale allowance, the disturbance detector's tolerances) are documented on
/// [`AhrsConfig`]'s fields. Declination 0: the truth frame is magnetic-north ENU.
pub fn broad_config(mag_mode: MagMode) -> AhrsConfig {
    AhrsConfig {
        mag_mode,
        ..AhrsConfig::default()
    }
}
