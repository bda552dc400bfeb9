//! The AHRS simulator: a truth attitude trajectory with a biased noisy gyro, a noisy
//! accelerometer and a magnetometer with declination and an optional disturbance.

use super::{AhrsConfig, GRAVITY};
use estimator_core::nalgebra::{UnitQuaternion, Vector3};
use rand::{Rng, SeedableRng};
use rand_distr::StandardNormal;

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
