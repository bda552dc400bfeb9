//! The settings of a GNSS/INS run as a user writes them: a TOML file read into serde-derived
//! structs ([`Settings`]), every key documented in the template `examples/gnss-ins.toml`
//! ([`TEMPLATE`]), a misspelt key an error naming it, its line and the valid keys. What the
//! settings leave to the data ([`Estimable::Estimate`]: the IMU time offset, the GNSS velocity
//! latency; the white noise "from_data") is estimated from the logs by [`Settings::resolve`],
//! which returns the [`RunConfig`] of [`run`](super::run) with a note of every estimate.
//!
//! ```
//! use estimator_models::gnss_ins::settings::Settings;
//!
//! let s = Settings::from_toml("[gnss]\nlever_arm_m = [0.0, 0.05, 0.0]\n", "run.toml").unwrap();
//! assert_eq!(s.gnss.lever_arm_m, [0.0, 0.05, 0.0]);
//! let e = Settings::from_toml("[gnss]\nlever_arm = [0.0, 0.05, 0.0]\n", "run.toml").unwrap_err();
//! assert!(e.contains("run.toml:2:1") && e.contains("unknown field `lever_arm`"), "{e}");
//! assert!(e.contains("lever_arm_m"), "{e}");
//! ```

use std::fmt;

use estimator_core::nalgebra::{Matrix3, Vector3};
use estimator_core::noise::{AngleRandomWalk, GaussMarkov, VelocityRandomWalk};
use serde::de::{self, Visitor};
use serde::{Deserialize, Deserializer, Serialize, Serializer};

use super::{
    euler_to_ctm, imu_time_drift, median_interval, noise_from_differences, outages_from_windows,
    velocity_lag, velocity_origin, GnssEpoch, ImuSample, Nhc, RunConfig, Zupt,
};
use crate::strapdown::ImuNoise;

/// The documented template: every key with its default.
pub const TEMPLATE: &str = include_str!("../../../examples/gnss-ins.toml");

/// A value given in the settings, or estimated from the data.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Estimable {
    /// The value given.
    Value(f64),
    /// Estimated from the data (written `"estimate"`).
    Estimate,
}

impl Serialize for Estimable {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        match self {
            Estimable::Value(v) => s.serialize_f64(*v),
            Estimable::Estimate => s.serialize_str("estimate"),
        }
    }
}

impl<'de> Deserialize<'de> for Estimable {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl Visitor<'_> for V {
            type Value = Estimable;
            fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
                f.write_str("a number (seconds) or \"estimate\"")
            }
            fn visit_f64<E: de::Error>(self, v: f64) -> Result<Estimable, E> {
                if v.is_finite() {
                    Ok(Estimable::Value(v))
                } else {
                    Err(E::custom(format!("{v} is not a finite number")))
                }
            }
            fn visit_i64<E: de::Error>(self, v: i64) -> Result<Estimable, E> {
                Ok(Estimable::Value(v as f64))
            }
            fn visit_u64<E: de::Error>(self, v: u64) -> Result<Estimable, E> {
                Ok(Estimable::Value(v as f64))
            }
            fn visit_str<E: de::Error>(self, v: &str) -> Result<Estimable, E> {
                if v == "estimate" {
                    Ok(Estimable::Estimate)
                } else {
                    Err(E::custom(format!(
                        "expected a number (seconds) or \"estimate\", found \"{v}\""
                    )))
                }
            }
        }
        d.deserialize_any(V)
    }
}

/// Where the IMU's white noise comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum WhiteNoise {
    /// From the samples' first differences ([`noise_from_differences`]): the vibration the
    /// IMU feels in this log.
    FromData,
    /// The datasheet densities of [`ImuSettings`].
    Datasheet,
}

/// `[imu]`: the IMU's mounting, timing and noise.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ImuSettings {
    /// IMU-to-body rotation as roll, pitch, yaw (deg), Groves' `Euler_to_CTM`, body
    /// forward-right-down: f_body = C f_imu. Unset (and `to_body` unset): the identity.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub to_body_euler_deg: Option<[f64; 3]>,
    /// The same rotation as three rows of a 3×3 matrix (instead of the angles).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub to_body: Option<[[f64; 3]; 3]>,
    /// Added to the IMU time stamps (s), or `"estimate"`: from the gyro's yaw rate against
    /// the GNSS course rate, at any speed the course is known.
    pub time_offset_s: Estimable,
    /// The estimate's centre (s).
    pub time_offset_guess_s: f64,
    /// The estimate searches ± this around its centre (s).
    pub time_offset_search_s: f64,
    /// The drift of the time offset (s per s of the log: a clock whose rate is off), or
    /// `"estimate"`: with the offset, from the same yaw-rate fit with the shift growing
    /// linearly over the log. The offset is then the one at the log's first sample.
    pub time_drift_s_per_s: Estimable,
    /// `"from_data"` or `"datasheet"`.
    pub white_noise: WhiteNoise,
    /// Datasheet accelerometer noise density (µg/√Hz).
    pub accel_noise_ug_per_sqrt_hz: f64,
    /// Datasheet gyro noise density (deg/s/√Hz).
    pub gyro_noise_deg_s_per_sqrt_hz: f64,
    /// Accelerometer bias random-walk intensity (µg/√Hz, i.e. µg/√s).
    pub accel_bias_ug_per_sqrt_hz: f64,
    /// Gyro bias random-walk intensity (deg/s/√Hz).
    pub gyro_bias_deg_s_per_sqrt_hz: f64,
    /// Correlation time of the biases (s; first-order Gauss–Markov).
    pub bias_correlation_time_s: f64,
}

impl Default for ImuSettings {
    fn default() -> Self {
        ImuSettings {
            to_body_euler_deg: None,
            to_body: None,
            time_offset_s: Estimable::Estimate,
            time_offset_guess_s: 0.0,
            time_offset_search_s: 0.4,
            time_drift_s_per_s: Estimable::Value(0.0),
            white_noise: WhiteNoise::FromData,
            accel_noise_ug_per_sqrt_hz: 70.0,
            gyro_noise_deg_s_per_sqrt_hz: 0.0038,
            accel_bias_ug_per_sqrt_hz: 7.0,
            gyro_bias_deg_s_per_sqrt_hz: 3.8e-5,
            bias_correlation_time_s: 3600.0,
        }
    }
}

/// `[gnss]`: the antenna and how the fixes are fused.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct GnssSettings {
    /// Lever arm IMU → antenna in the body frame (m; forward, right, down):
    /// r_antenna = r_imu + C_body→nav · lever_arm_m.
    pub lever_arm_m: [f64; 3],
    /// Fuse the GNSS velocity as well as the position.
    pub velocity: bool,
    /// Latency of the GNSS velocity against its time tag (s), or `"estimate"` (from the
    /// solution's positions).
    pub velocity_lag_s: Estimable,
    /// The latency estimate searches 0 to this (s).
    pub velocity_lag_max_s: f64,
    /// Probability of the χ² gate on the GNSS updates (1: no gate).
    pub gate_probability: f64,
    /// After this many positions rejected in a row the next is fused ungated.
    pub gate_lockout: usize,
    /// Timing uncertainty of the IMU against GNSS (s), added to the position σ as |v| σ_t.
    pub timing_sigma_s: f64,
}

impl Default for GnssSettings {
    fn default() -> Self {
        GnssSettings {
            lever_arm_m: [0.0; 3],
            velocity: true,
            velocity_lag_s: Estimable::Estimate,
            velocity_lag_max_s: 0.5,
            gate_probability: 0.9999,
            gate_lockout: 4,
            timing_sigma_s: 0.0,
        }
    }
}

/// `[init]`: the start of the filter.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct InitSettings {
    /// Seconds of samples at the start, at rest, for levelling and the gyro bias.
    pub level_s: f64,
    /// The initial heading (deg) if known; unset: kept uncertain until the GNSS course is
    /// known to `align_course_sigma_deg`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub heading_deg: Option<f64>,
    /// Align the heading at the first fixed epoch whose course σ (σ_v / speed) is below this (deg).
    pub align_course_sigma_deg: f64,
    /// The least heading σ after the alignment (deg).
    pub align_sigma_deg: f64,
    /// Initial σ: position (m).
    pub position_sigma_m: f64,
    /// Velocity (m/s).
    pub velocity_sigma_mps: f64,
    /// Roll and pitch (deg).
    pub tilt_sigma_deg: f64,
    /// Heading before the alignment (deg).
    pub heading_sigma_deg: f64,
    /// Accelerometer bias (m/s²).
    pub accel_bias_sigma_mps2: f64,
    /// Gyro bias (deg/s).
    pub gyro_bias_sigma_deg_s: f64,
}

impl Default for InitSettings {
    fn default() -> Self {
        InitSettings {
            level_s: 3.0,
            heading_deg: None,
            align_course_sigma_deg: 5.0,
            align_sigma_deg: 2.0,
            position_sigma_m: 0.05,
            velocity_sigma_mps: 0.05,
            tilt_sigma_deg: 1.0,
            heading_sigma_deg: 1f64.to_degrees(),
            accel_bias_sigma_mps2: 0.2,
            gyro_bias_sigma_deg_s: 0.02,
        }
    }
}

/// `[constraints]`: vehicle constraints.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ConstraintSettings {
    /// Non-holonomic constraints (a wheeled vehicle: no lateral or vertical body velocity).
    pub nhc: bool,
    /// Their σ at no rotation (m/s).
    pub nhc_sigma_mps: f64,
    /// … plus this times |ω| (m).
    pub nhc_per_rate_m: f64,
    /// Fused every this many IMU samples.
    pub nhc_every: usize,
    /// Zero-velocity and zero-rate updates at rest.
    pub zupt: bool,
    /// Samples at rest before they start.
    pub zupt_window: usize,
    /// Threshold on | |f| − g | (m/s²).
    pub zupt_accel_mps2: f64,
    /// Threshold on |ω − b̂_g| (deg/s).
    pub zupt_rate_deg_s: f64,
    /// Velocity σ (m/s).
    pub zupt_velocity_sigma_mps: f64,
    /// Rate σ (deg/s).
    pub zupt_rate_sigma_deg_s: f64,
    /// Fused every this many samples.
    pub zupt_every: usize,
}

impl Default for ConstraintSettings {
    fn default() -> Self {
        let (n, z) = (Nhc::default(), Zupt::default());
        ConstraintSettings {
            nhc: false,
            nhc_sigma_mps: n.sigma,
            nhc_per_rate_m: n.per_rate,
            nhc_every: n.every,
            zupt: false,
            zupt_window: z.window,
            zupt_accel_mps2: z.accel,
            zupt_rate_deg_s: z.rate.to_degrees(),
            zupt_velocity_sigma_mps: z.velocity_sigma,
            zupt_rate_sigma_deg_s: z.rate_sigma.to_degrees(),
            zupt_every: z.every,
        }
    }
}

/// `[evaluation]`: outages and references.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct EvaluationSettings {
    /// GNSS withheld in these windows, seconds after the first GNSS epoch ([start, end)).
    pub outages_s: Vec<[f64; 2]>,
    /// A reference trajectory (RTKLIB `.pos`) to evaluate against, relative to the settings
    /// file.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub reference: Option<String>,
    /// Also the RTS-smoothed trajectory (about 2 kB of memory per IMU sample).
    pub smooth: bool,
    /// Window of the innovation consistency check (s; 0: off).
    pub consistency_window_s: f64,
}

impl Default for EvaluationSettings {
    fn default() -> Self {
        EvaluationSettings {
            outages_s: Vec::new(),
            reference: None,
            smooth: false,
            consistency_window_s: 30.0,
        }
    }
}

/// The settings of a GNSS/INS run.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Settings {
    /// `[imu]`.
    pub imu: ImuSettings,
    /// `[gnss]`.
    pub gnss: GnssSettings,
    /// `[init]`.
    pub init: InitSettings,
    /// `[constraints]`.
    pub constraints: ConstraintSettings,
    /// `[evaluation]`.
    pub evaluation: EvaluationSettings,
}

/// What [`Settings::resolve`] took from the data.
#[derive(Debug, Clone, PartialEq)]
pub struct Resolved {
    /// The configuration of the run.
    pub config: RunConfig,
    /// The median IMU sample interval (s).
    pub sample_interval: f64,
    /// The time offset estimated (s), if it was.
    pub time_offset_estimated: Option<f64>,
    /// The drift of the time offset estimated (s/s), if it was.
    pub time_drift_estimated: Option<f64>,
    /// The velocity latency estimated (s), if it was.
    pub velocity_lag_estimated: Option<f64>,
    /// What the data could not give, with the value used instead.
    pub warnings: Vec<String>,
}

impl Settings {
    /// Reads settings from TOML; `file` names the file in errors (`file:line:column: …`).
    pub fn from_toml(text: &str, file: &str) -> Result<Settings, String> {
        Settings::parse(text).map_err(|(line, column, m)| format!("{file}:{line}:{column}: {m}"))
    }

    /// Reads settings from TOML; an error gives its line and column (from 1; 0 where the
    /// parser gives no place) and what is wrong.
    pub fn parse(text: &str) -> Result<Settings, (usize, usize, String)> {
        toml::from_str(text).map_err(|e: toml::de::Error| {
            let (line, col) = e.span().map_or((0, 0), |s| {
                let before = &text[..s.start.min(text.len())];
                let line = before.matches('\n').count() + 1;
                let col = before.len() - before.rfind('\n').map_or(0, |i| i + 1) + 1;
                (line, col)
            });
            (line, col, e.message().trim_end().to_string())
        })
    }

    /// The IMU-to-body rotation; fails if both forms are given, or the matrix is not a rotation.
    pub fn imu_to_body(&self) -> Result<Matrix3<f64>, String> {
        match (self.imu.to_body_euler_deg, self.imu.to_body) {
            (Some(_), Some(_)) => {
                Err("[imu] gives both to_body_euler_deg and to_body: give one".into())
            }
            (Some([r, p, y]), None) => {
                if [r, p, y].iter().all(|v| v.is_finite()) {
                    Ok(euler_to_ctm(r.to_radians(), p.to_radians(), y.to_radians()))
                } else {
                    Err("[imu] to_body_euler_deg: the angles must be finite".into())
                }
            }
            (None, Some(rows)) => {
                let c = Matrix3::from_fn(|i, j| rows[i][j]);
                let err = (c * c.transpose() - Matrix3::identity()).abs().max();
                if !(err < 1e-3 && (c.determinant() - 1.0).abs() < 1e-3) {
                    return Err(format!(
                        "[imu] to_body is not a rotation: |C Cᵀ − I| = {err:.2e}, det C = {:.4} \
                         (rows of an orthonormal matrix with determinant +1 are needed)",
                        c.determinant()
                    ));
                }
                Ok(c)
            }
            (None, None) => Ok(Matrix3::identity()),
        }
    }

    /// The run's configuration for these logs: the settings, and what they leave to the data
    /// estimated from it. Fails on a setting that cannot be used (with its key) or logs too
    /// short to estimate from.
    pub fn resolve(&self, imu: &[ImuSample], gnss: &[GnssEpoch]) -> Result<Resolved, String> {
        let (i, g, n, c, e) = (
            &self.imu,
            &self.gnss,
            &self.init,
            &self.constraints,
            &self.evaluation,
        );
        let mut warnings = Vec::new();
        let c_bi = self.imu_to_body()?;
        if imu.len() < 3 || gnss.len() < 5 {
            return Err(format!(
                "{} IMU samples and {} GNSS epochs: too few for a run",
                imu.len(),
                gnss.len()
            ));
        }
        let dt = median_interval(imu);
        if !(dt.is_finite() && dt > 0.0) {
            return Err(format!("the IMU sample interval {dt} s is not positive"));
        }
        let positive = |v: f64, key: &str| {
            if v.is_finite() && v > 0.0 {
                Ok(v)
            } else {
                Err(format!("{key} = {v}: must be finite and positive"))
            }
        };
        let tau = positive(i.bias_correlation_time_s, "[imu] bias_correlation_time_s")?;
        let finite = |v: f64, key: &str| {
            if v.is_finite() {
                Ok(v)
            } else {
                Err(format!("{key} = {v}: must be finite"))
            }
        };
        let nonnegative = |v: f64, key: &str| {
            if v.is_finite() && v >= 0.0 {
                Ok(v)
            } else {
                Err(format!("{key} = {v}: must be finite and not negative"))
            }
        };
        for (k, v) in g.lever_arm_m.iter().enumerate() {
            finite(*v, &format!("[gnss] lever_arm_m[{k}]"))?;
        }
        nonnegative(g.timing_sigma_s, "[gnss] timing_sigma_s")?;
        if let Some(h) = n.heading_deg {
            finite(h, "[init] heading_deg")?;
        }
        positive(n.align_course_sigma_deg, "[init] align_course_sigma_deg")?;
        positive(n.align_sigma_deg, "[init] align_sigma_deg")?;
        nonnegative(e.consistency_window_s, "[evaluation] consistency_window_s")?;
        for (v, key) in [
            (n.position_sigma_m, "[init] position_sigma_m"),
            (n.velocity_sigma_mps, "[init] velocity_sigma_mps"),
            (n.tilt_sigma_deg, "[init] tilt_sigma_deg"),
            (n.heading_sigma_deg, "[init] heading_sigma_deg"),
            (n.accel_bias_sigma_mps2, "[init] accel_bias_sigma_mps2"),
            (n.gyro_bias_sigma_deg_s, "[init] gyro_bias_sigma_deg_s"),
            (c.nhc_sigma_mps, "[constraints] nhc_sigma_mps"),
            (c.zupt_accel_mps2, "[constraints] zupt_accel_mps2"),
            (c.zupt_rate_deg_s, "[constraints] zupt_rate_deg_s"),
            (
                c.zupt_velocity_sigma_mps,
                "[constraints] zupt_velocity_sigma_mps",
            ),
            (
                c.zupt_rate_sigma_deg_s,
                "[constraints] zupt_rate_sigma_deg_s",
            ),
        ] {
            positive(v, key)?;
        }
        nonnegative(c.nhc_per_rate_m, "[constraints] nhc_per_rate_m")?;
        finite(i.time_offset_guess_s, "[imu] time_offset_guess_s")?;
        positive(g.velocity_lag_max_s, "[gnss] velocity_lag_max_s")?;
        if let Estimable::Value(v) = g.velocity_lag_s {
            nonnegative(v, "[gnss] velocity_lag_s")?;
        }
        let g0 = 9.80665;
        let bias = |q: f64| q * (tau / 2.0).sqrt();
        let datasheet = ImuNoise {
            vrw: VelocityRandomWalk::micro_g_per_sqrt_hz(positive(
                i.accel_noise_ug_per_sqrt_hz,
                "[imu] accel_noise_ug_per_sqrt_hz",
            )?)
            .map_err(|e| e.to_string())?,
            arw: AngleRandomWalk::deg_per_second_per_sqrt_hz(positive(
                i.gyro_noise_deg_s_per_sqrt_hz,
                "[imu] gyro_noise_deg_s_per_sqrt_hz",
            )?)
            .map_err(|e| e.to_string())?,
            accel_bias: GaussMarkov::new(
                bias(
                    positive(
                        i.accel_bias_ug_per_sqrt_hz,
                        "[imu] accel_bias_ug_per_sqrt_hz",
                    )? * 1e-6
                        * g0,
                ),
                tau,
            )
            .map_err(|e| e.to_string())?,
            gyro_bias: GaussMarkov::new(
                bias(
                    positive(
                        i.gyro_bias_deg_s_per_sqrt_hz,
                        "[imu] gyro_bias_deg_s_per_sqrt_hz",
                    )?
                    .to_radians(),
                ),
                tau,
            )
            .map_err(|e| e.to_string())?,
        };
        // ANCHOR: real_gnss_ins_from_data
        let noise = match i.white_noise {
            WhiteNoise::Datasheet => datasheet,
            WhiteNoise::FromData => {
                noise_from_differences(imu, dt, datasheet).map_err(|e| e.to_string())?
            }
        };
        let (velocity_lag, velocity_lag_estimated) = match g.velocity_lag_s {
            Estimable::Value(v) => (v, None),
            Estimable::Estimate => match velocity_lag(gnss, g.velocity_lag_max_s, 0.01) {
                Some(v) => (v, Some(v)),
                None => {
                    warnings.push(format!(
                        "the GNSS velocity latency could not be estimated (no minimum inside \
                         0–{} s): taken as 0; set [gnss] velocity_lag_s",
                        g.velocity_lag_max_s
                    ));
                    (0.0, None)
                }
            },
        };
        if g.velocity {
            if let Some(o) = velocity_origin(gnss).filter(|o| o.derived_from_positions()) {
                warnings.push(format!(
                    "the GNSS velocity looks derived from the positions: over {} epochs it \
                     follows their backward difference to {:.3} m/s RMS (the central difference \
                     to {:.3} m/s), closer than the {:.3} m/s that noise independent of the \
                     positions at the stated σ would allow{}; fusing both counts the positions \
                     twice: set [gnss] velocity = false",
                    o.epochs,
                    o.rms_backward,
                    o.rms_central,
                    o.rms_independent,
                    if velocity_lag > 0.0 {
                        format!(", and it lags them by {velocity_lag:.3} s")
                    } else {
                        String::new()
                    }
                ));
            }
        }
        let lever = Vector3::from(g.lever_arm_m);
        let drift_given = match i.time_drift_s_per_s {
            Estimable::Value(v) if v.is_finite() && v.abs() <= 1e-3 => Some(v),
            Estimable::Value(v) => {
                return Err(format!(
                    "[imu] time_drift_s_per_s = {v}: must be finite and at most 1e-3 in size \
                     (a 0.1 % clock rate error)"
                ))
            }
            Estimable::Estimate => None,
        };
        let (time_offset, time_drift, time_offset_estimated, time_drift_estimated) =
            match (i.time_offset_s, drift_given) {
                (Estimable::Value(v), Some(rho)) => (v, rho, None, None),
                (Estimable::Value(_), None) => {
                    return Err(
                        "[imu] time_drift_s_per_s = \"estimate\" needs time_offset_s = \
                                \"estimate\" (the two are fitted together)"
                            .into(),
                    )
                }
                (Estimable::Estimate, drift) => {
                    let search = positive(i.time_offset_search_s, "[imu] time_offset_search_s")?;
                    match imu_time_drift(
                        imu,
                        gnss,
                        &c_bi,
                        &lever,
                        i.time_offset_guess_s,
                        drift,
                        10f64.to_radians(),
                        search,
                        0.005,
                    ) {
                        Some((d, rho)) => {
                            let v = i.time_offset_guess_s + d;
                            (v, rho, Some(v), drift.is_none().then_some(rho))
                        }
                        None => {
                            warnings.push(format!(
                                "the IMU time offset could not be estimated (too few turns with \
                                 a known course, or the best fit at the edge of ±{search} s \
                                 around {} s): using {} s; set [imu] time_offset_s",
                                i.time_offset_guess_s, i.time_offset_guess_s
                            ));
                            (i.time_offset_guess_s, drift.unwrap_or(0.0), None, None)
                        }
                    }
                }
            };
        // ANCHOR_END: real_gnss_ins_from_data
        let windows: Vec<(f64, f64)> = e.outages_s.iter().map(|w| (w[0], w[1])).collect();
        let outages =
            outages_from_windows(gnss, &windows).map_err(|m| format!("[evaluation] {m}"))?;
        let gate = if g.gate_probability >= 1.0 {
            None
        } else if g.gate_probability > 0.0 {
            Some(g.gate_probability)
        } else {
            return Err(format!(
                "[gnss] gate_probability = {}: must be in (0, 1] (1: no gate)",
                g.gate_probability
            ));
        };
        let level_samples = (positive(n.level_s, "[init] level_s")? / dt)
            .round()
            .max(2.0) as usize;
        let deg = f64::to_radians;
        let config = RunConfig {
            noise,
            c_bi,
            lever,
            outages,
            time_offset,
            time_drift,
            velocity: g.velocity,
            velocity_lag,
            gate,
            timing_sigma: g.timing_sigma_s,
            gate_lockout: g.gate_lockout,
            level_samples,
            heading: n.heading_deg.map(deg),
            align_course_sigma: deg(n.align_course_sigma_deg),
            align_sigma: deg(n.align_sigma_deg),
            consistency_window: e.consistency_window_s,
            initial: [
                n.position_sigma_m,
                n.velocity_sigma_mps,
                deg(n.tilt_sigma_deg),
                deg(n.heading_sigma_deg),
                n.accel_bias_sigma_mps2,
                deg(n.gyro_bias_sigma_deg_s),
            ],
            nhc: c.nhc.then_some(Nhc {
                sigma: c.nhc_sigma_mps,
                per_rate: c.nhc_per_rate_m,
                every: c.nhc_every,
            }),
            zupt: c.zupt.then_some(Zupt {
                window: c.zupt_window,
                accel: c.zupt_accel_mps2,
                rate: deg(c.zupt_rate_deg_s),
                velocity_sigma: c.zupt_velocity_sigma_mps,
                rate_sigma: deg(c.zupt_rate_sigma_deg_s),
                every: c.zupt_every,
            }),
            smooth: e.smooth,
        };
        Ok(Resolved {
            config,
            sample_interval: dt,
            time_offset_estimated,
            time_drift_estimated,
            velocity_lag_estimated,
            warnings,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_template_documents_every_key_at_its_default() {
        // The template parses to the defaults, and holds every key the defaults serialise to
        // (the optional keys are in it as comments).
        assert_eq!(
            Settings::from_toml(TEMPLATE, "gnss-ins.toml").unwrap(),
            Settings::default()
        );
        let template: toml::Table = toml::from_str(TEMPLATE).unwrap();
        let defaults = toml::Table::try_from(Settings::default()).unwrap();
        assert_eq!(template, defaults);
        for key in ["to_body_euler_deg", "to_body", "heading_deg", "reference"] {
            assert!(TEMPLATE.contains(&format!("# {key} = ")), "{key}");
        }
    }

    #[test]
    fn errors_name_the_key_line_and_column() {
        let e = Settings::parse("[imu]\ntime_offset_s = \"estimat\"\n").unwrap_err();
        assert_eq!((e.0, e.1), (2, 17), "{e:?}");
        assert!(e.2.contains("\"estimate\""), "{e:?}");
        let e = Settings::parse("[init]\nlevel = 3.0\n").unwrap_err();
        assert_eq!(e.0, 2, "{e:?}");
        assert!(
            e.2.contains("unknown field `level`") && e.2.contains("level_s"),
            "{e:?}"
        );
        let e = Settings::parse("[imus]\n").unwrap_err();
        assert!(e.2.contains("unknown field `imus`"), "{e:?}");
        let s = Settings::parse("[imu]\ntime_offset_s = -0.125\n").unwrap();
        assert_eq!(s.imu.time_offset_s, Estimable::Value(-0.125));
        let s = Settings::parse("[imu]\ntime_offset_s = 0\n").unwrap();
        assert_eq!(s.imu.time_offset_s, Estimable::Value(0.0));
    }

    #[test]
    fn the_time_drift_is_estimated_only_with_the_offset() {
        // The simulated walk: a clock offset of 0.05 s that does not drift.
        let cfg = crate::gnss_ins::sim::WalkConfig {
            duration: 120.0,
            ..Default::default()
        };
        let log = crate::gnss_ins::sim::walk(&cfg, 3);
        let resolve = |text: &str| Settings::parse(text).unwrap().resolve(&log.imu, &log.gnss);
        let e = resolve("[imu]\ntime_offset_s = 0.05\ntime_drift_s_per_s = \"estimate\"\n")
            .unwrap_err();
        assert!(e.contains("needs time_offset_s"), "{e}");
        let e = resolve("[imu]\ntime_drift_s_per_s = 0.01\n").unwrap_err();
        assert!(e.contains("time_drift_s_per_s = 0.01"), "{e}");
        let r = resolve("[imu]\ntime_drift_s_per_s = 2e-4\n").unwrap();
        assert_eq!(r.config.time_drift, 2e-4);
        assert_eq!(r.time_drift_estimated, None);
        // Estimated on a clock that keeps time: a drift of less than 1 ms over the log.
        let r = resolve("[imu]\ntime_drift_s_per_s = \"estimate\"\n").unwrap();
        let rho = r.time_drift_estimated.expect("estimated");
        assert!((rho * cfg.duration).abs() < 1e-3, "{rho}");
        assert_eq!(r.config.time_drift, rho);
    }

    #[test]
    fn values_out_of_range_name_their_key() {
        let cfg = crate::gnss_ins::sim::WalkConfig {
            duration: 60.0,
            ..Default::default()
        };
        let log = crate::gnss_ins::sim::walk(&cfg, 2);
        for (text, key) in [
            (
                "[gnss]\nlever_arm_m = [nan, 0.0, 0.0]\n",
                "[gnss] lever_arm_m[0] = NaN",
            ),
            ("[init]\nheading_deg = nan\n", "[init] heading_deg = NaN"),
            (
                "[init]\ntilt_sigma_deg = 0.0\n",
                "[init] tilt_sigma_deg = 0",
            ),
            (
                "[constraints]\nnhc_sigma_mps = -1.0\n",
                "[constraints] nhc_sigma_mps = -1",
            ),
            (
                "[constraints]\nnhc_per_rate_m = -1.0\n",
                "[constraints] nhc_per_rate_m = -1",
            ),
            (
                "[gnss]\nvelocity_lag_s = -0.1\n",
                "[gnss] velocity_lag_s = -0.1",
            ),
            (
                "[gnss]\ntiming_sigma_s = inf\n",
                "[gnss] timing_sigma_s = inf",
            ),
            (
                "[evaluation]\nconsistency_window_s = -30.0\n",
                "consistency_window_s = -30",
            ),
        ] {
            let e = Settings::parse(text)
                .unwrap()
                .resolve(&log.imu, &log.gnss)
                .unwrap_err();
            assert!(e.contains(key), "{text}: {e}");
        }
        // The defaults resolve on the same log.
        assert!(Settings::default().resolve(&log.imu, &log.gnss).is_ok());
    }

    #[test]
    fn the_rotation_is_checked() {
        let mut s = Settings::default();
        assert_eq!(s.imu_to_body().unwrap(), Matrix3::identity());
        s.imu.to_body = Some([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, -1.0]]);
        assert!(s.imu_to_body().unwrap_err().contains("not a rotation"));
        s.imu.to_body = Some([[-1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, -1.0]]);
        let c = euler_to_ctm(std::f64::consts::PI, 0.0, std::f64::consts::PI);
        assert!((s.imu_to_body().unwrap() - c).abs().max() < 1e-12);
        s.imu.to_body_euler_deg = Some([0.0; 3]);
        assert!(s.imu_to_body().unwrap_err().contains("both"));
    }
}
