//! The settings of a run: the IMU's noise and mounting, the lever arm, the timing, the gate,
//! the alignment, the initial σ and the vehicle constraints.

use estimator_core::nalgebra::{Matrix3, Vector3};

use super::noise::datasheet_noise;
use super::outage::Outage;
use crate::strapdown::ImuNoise;

/// Non-holonomic constraint settings: the lateral and vertical body velocity are zero with
/// σ = `sigma` + `per_rate` · |ω̂_ib| (the IMU sits on the roof, away from the rear axle, so
/// turning and rolling move it sideways), fused every `every` IMU samples.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Nhc {
    /// σ at no rotation (m/s).
    pub sigma: f64,
    /// σ per unit body rate (m/s per rad/s, i.e. a length in m).
    pub per_rate: f64,
    /// Fuse every this many IMU samples.
    pub every: usize,
}

impl Default for Nhc {
    fn default() -> Self {
        Nhc {
            sigma: 0.1,
            per_rate: 1.5,
            every: 10,
        }
    }
}

/// Zero-velocity and zero-rate updates at rest, upstream's detector: after `window` consecutive
/// samples with | |f| − g | < `accel` and |ω − b̂_g| < `rate`, every `every` samples a velocity
/// update (σ `velocity_sigma`) and a gyro-bias update (σ `rate_sigma`).
///
/// Upstream runs it on IMU data low-passed at 5–10 Hz. On the unfiltered drive-0708 samples the
/// engine's vibration (0.04 rad/s per sample on one gyro axis at rest, against the 0.25 deg/s
/// threshold) keeps the detector from ever firing with these thresholds:
/// [`Counts::zupt`](super::Counts::zupt) is 0.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Zupt {
    /// Samples at rest before the updates start.
    pub window: usize,
    /// Threshold on | |f| − g | (m/s²).
    pub accel: f64,
    /// Threshold on |ω − b̂_g| (rad/s).
    pub rate: f64,
    /// Velocity σ (m/s).
    pub velocity_sigma: f64,
    /// Rate σ (rad/s).
    pub rate_sigma: f64,
    /// Fuse every this many samples.
    pub every: usize,
}

impl Default for Zupt {
    fn default() -> Self {
        Zupt {
            window: 50,
            accel: 0.25,
            rate: 0.25f64.to_radians(),
            velocity_sigma: 0.01,
            rate_sigma: 0.01f64.to_radians(),
            every: 10,
        }
    }
}

/// Settings of a run.
#[derive(Debug, Clone, PartialEq)]
pub struct RunConfig {
    /// The IMU noise.
    pub noise: ImuNoise,
    /// The IMU-to-body rotation: f_body = C f_imu, ω_body = C ω_imu, the body frame
    /// forward-right-down ([`euler_to_ctm`](super::euler_to_ctm) from roll, pitch, yaw).
    pub c_bi: Matrix3<f64>,
    /// Lever arm IMU → antenna, body frame (m): r_antenna = r_imu + C_nb · lever.
    pub lever: Vector3<f64>,
    /// Withhold the GNSS epochs of these outages.
    pub outages: Vec<Outage>,
    /// The IMU's time offset (s): the sample at `t_gps_s` is at GPS time `t_gps_s` + this.
    /// [`imu_time_offset`](super::imu_time_offset) estimates it from the data.
    pub time_offset: f64,
    /// The drift of the IMU's time offset (s/s): the sample at `t_gps_s` is at GPS time
    /// `t_gps_s` + [`RunConfig::time_offset`] + this · (`t_gps_s` − the log's first
    /// `t_gps_s`), for a clock whose rate is off
    /// ([`imu_time_drift`](super::imu_time_drift) estimates both).
    pub time_drift: f64,
    /// Fuse the GNSS velocity as well as the position.
    pub velocity: bool,
    /// Latency of the GNSS velocity (s): the velocity tagged t is the velocity at t − lag
    /// (a receiver's Doppler or position-difference velocity lags its position). It is fused
    /// at t as z + (v̂(t) − v̂(t − lag)), the change of the INS velocity over the lag from its
    /// mechanisation alone (the corrections of updates in between are not motion).
    /// [`velocity_lag`](super::velocity_lag) estimates it from the GNSS solution itself.
    pub velocity_lag: f64,
    /// χ² gate probability on the GNSS updates (None: no gate).
    pub gate: Option<f64>,
    /// Timing uncertainty of the IMU against GNSS (s): the GNSS position σ becomes
    /// √(σ² + (|v| σ_t)²) per axis. The README puts the IMU time mapping at about 0.15 s
    /// (worst), against a position σ of 1 cm at 14 m/s.
    pub timing_sigma: f64,
    /// After this many GNSS positions rejected in a row, the next rejected one is fused
    /// without the gate (a gate that locks out the only absolute sensor never recovers:
    /// on this drive a 0.9999 gate alone rejects 1595 of 2184 positions after the start of
    /// motion, where the filter is briefly overconfident).
    pub gate_lockout: usize,
    /// Samples at the start, at rest, for coarse levelling and the initial gyro bias.
    pub level_samples: usize,
    /// The initial heading (rad) if it is known; `None`: it is kept uncertain until the GNSS
    /// velocity makes it observable (`align_course_sigma`).
    pub heading: Option<f64>,
    /// Heading from the GNSS velocity at the first fixed epoch whose course is known to better
    /// than this (rad): σ_ψ = σ_v / |v_h|, σ_v from the epoch's velocity σ. Until then the
    /// heading is unobservable (at rest) and starts at 0 with its initial σ.
    pub align_course_sigma: f64,
    /// The least heading σ after the alignment (rad): the side slip of a vehicle, the sway of
    /// a walker; the course's own σ is used where larger.
    pub align_sigma: f64,
    /// Window (s) over which the GNSS innovations are checked for consistency (mean NIS
    /// against its χ² bounds) to warn about a wrong mounting, lever arm or time offset.
    pub consistency_window: f64,
    /// Initial σ: position (m), velocity (m/s), tilt (rad), heading before alignment (rad),
    /// accelerometer bias (m/s²), gyro bias (rad/s).
    pub initial: [f64; 6],
    /// Non-holonomic constraints, if any.
    pub nhc: Option<Nhc>,
    /// Zero-velocity and zero-rate updates, if any.
    pub zupt: Option<Zupt>,
    /// Record the error-state steps for the RTS smoother (about 100 MB for this drive).
    pub smooth: bool,
}

impl Default for RunConfig {
    /// Consumer MEMS noise ([`datasheet_noise`]), the IMU axes the body axes, no lever arm,
    /// no time offset, GNSS position and velocity behind a 99.99 % gate, levelling over the
    /// first 300 samples, heading once the GNSS course is known to 5° with σ at least 2°,
    /// initial σ 0.2 m/s² for the accelerometer bias and 0.02 deg/s for the gyro bias (from
    /// the levelling mean), no outages, no constraints, no smoother record.
    fn default() -> Self {
        RunConfig {
            noise: datasheet_noise(),
            c_bi: Matrix3::identity(),
            lever: Vector3::zeros(),
            outages: Vec::new(),
            time_offset: 0.0,
            time_drift: 0.0,
            velocity: true,
            velocity_lag: 0.0,
            gate: Some(0.9999),
            timing_sigma: 0.0,
            gate_lockout: 4,
            level_samples: 300,
            heading: None,
            align_course_sigma: 5f64.to_radians(),
            align_sigma: 2f64.to_radians(),
            consistency_window: 30.0,
            initial: [
                0.05,
                0.05,
                1f64.to_radians(),
                1.0,
                0.2,
                0.02f64.to_radians(),
            ],
            nhc: None,
            zupt: None,
            smooth: false,
        }
    }
}
