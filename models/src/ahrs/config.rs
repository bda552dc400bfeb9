//! The settings of the [`Ahrs`](super::Ahrs): how the magnetometer is fused, the noise and
//! the robustness measures, and those used on the BROAD trials.

use super::GRAVITY;
use estimator_core::Result;

/// How the magnetometer is fused.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MagMode {
    /// The full field vector against the reference field
    /// ([`attitude::Magnetometer`](super::attitude::Magnetometer)).
    Vector,
    /// The heading of the measured field alone, as a rotation about the vertical
    /// ([`attitude::MagYaw`](super::attitude::MagYaw)): a disturbed field can turn the
    /// heading but never tilt.
    Heading,
}

/// Noise and settings of the [`Ahrs`](super::Ahrs).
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
    /// 0.5 µT. Its noise model is exactly that of [`simulate`](super::simulate).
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
