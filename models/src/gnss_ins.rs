//! GNSS/INS integration on real data: the drive-0708 IMU and GNSS logs, loosely coupled with
//! simulated outages, and the RTS-smoothed trajectory.
//!
//! The data are rtklibexplorer's `GNSS_IMU` car drive of 2025-07-08 (BSD 3-Clause), as described
//! in `shared/data/ins/drive-0708/README.md`: a 100 Hz MEMS IMU (`imu.csv`) and a 4 Hz RTK
//! solution (`gnss.pos`, RTKLIB format). This module has
//!
//! - readers for both files ([`parse_imu`], [`parse_pos`]) whose errors name the file, the
//!   line and the column ([`ReadError`]); they never panic on malformed input;
//! - the run's settings as a user writes them ([`settings`]: a TOML file, every key in the
//!   template `examples/gnss-ins.toml`; drive-0708's are `examples/drive-0708.toml`): the
//!   IMU-to-body rotation ([`euler_to_ctm`]), the lever arm, the IMU time offset, outage
//!   windows ([`outages_from_windows`]) and the IMU's noise ([`datasheet_noise`]);
//! - what the data tell about themselves, without any truth: the IMU's white noise in motion
//!   from first differences ([`noise_from_differences`]), the latency of the GNSS velocity
//!   against the GNSS position ([`velocity_lag`], 0.13 s here) and the IMU time offset from the
//!   gyro's yaw rate against the GNSS course rate ([`imu_time_offset`]; with its drift over the
//!   log, [`imu_time_drift`]: −0.110 s at the first sample and −2.89·10⁻⁴ s/s here, within the
//!   README's own timing check: the log received the IMU data up to 0.15 s late);
//! - the vehicle constraints in the model language ([`constraints`]: non-holonomic
//!   constraints and a zero-rate update over the 15 error states of
//!   [`strapdown::error_state`](crate::strapdown::error_state));
//! - the loosely coupled run ([`run`]): coarse levelling from the first stationary samples,
//!   heading from the GNSS velocity once the car moves, GNSS position and velocity at the
//!   antenna behind a χ² gate, the outages, optional ZUPT and NHC, and optionally a record of
//!   the error-state steps for the closed-loop RTS smoother ([`Run::smoothed`]);
//! - the README's evaluation ([`evaluate`]): the antenna's NED error against the GNSS solution
//!   interpolated to the output epochs, end-of-outage errors, and 95th percentiles per axis.
//!
//! # The closed-loop RTS smoother
//!
//! The filter injects its error estimate into the nominal state after every update, so the
//! filtered error is zero at every epoch and the predicted error of every step is zero. The
//! smoother then works on the error relative to the recorded nominal states: with C_k =
//! P_k⁺ F_kᵀ (P_{k+1}⁻)⁻¹ and δx_{k+1} the correction injected at epoch k+1 (zero where
//! nothing was fused), the smoothed error e relative to the nominal state after injection is
//!
//! e_N = 0,  e_k = C_k (δx_{k+1} + e_{k+1}),
//!
//! the RTS recursion x_{k|N} = x_k⁺ + C_k (x_{k+1|N} − x_{k+1}⁻) written in the frame of the
//! nominal states (x_k⁺ = 0 and x_{k+1}⁻ = 0 about the nominal before the injection, where
//! x_{k+1|N} = δx_{k+1} + e_{k+1}; the reset Jacobian is taken as identity, as in the filter).
//! [`estimator_core::smoother::Recorder`] cannot be used directly: it wraps an `Ekf` whose state
//! is the whole state, while [`Ins`] owns its `Ekf` and resets it after every injection.
//!
//! # Example
//!
//! The readers on two lines of each file:
//!
//! ```
//! use approx::assert_relative_eq;
//! use estimator_models::gnss_ins::{parse_imu, parse_pos};
//!
//! let imu = parse_imu(
//!     "t_gps_s,acc_x,acc_y,acc_z,gyr_x,gyr_y,gyr_z\n\
//!      1436038461.8540,1.137571,0.304006,9.659550,-0.0062657,0.0165108,0.0029322\n",
//!     "imu.csv",
//! )
//! .unwrap();
//! assert_relative_eq!(imu[0].f.z, 9.659550);
//! let pos = parse_pos(
//!     "% header\n2025/07/08 19:34:18.499 40.0966268 -105.1474483 1601.4740000 1.0000000 \
//!      21.0000000 0.0098995 0.0098995 0.0100000 0.0000000 0.0000000 0.0000000 0.0000000 \
//!      0.0000000 0.0100000 -0.0020000 0.0090000 0.0586899 0.0586899 0.0586899 0.0000000 \
//!      0.0000000 0.0000000\n",
//!     "gnss.pos",
//! )
//! .unwrap();
//! assert_relative_eq!(pos[0].t, 1436038458.499, epsilon = 1e-6);
//! assert_relative_eq!(pos[0].velocity.z, -0.009); // NED: down = −up
//! let bad = parse_pos("2025/07/08 19:34:18.499 40.09x 1 2 3\n", "gnss.pos").unwrap_err();
//! assert_eq!((bad.line, bad.column), (1, 3));
//! ```
#![allow(non_snake_case)]

#[path = "gnss_ins_settings.rs"]
pub mod settings;
#[path = "gnss_ins_sim.rs"]
pub mod sim;

use std::fmt;

use estimator_core::gating::Gate;
use estimator_core::model;
use estimator_core::nalgebra::{
    Cholesky, Matrix2, Matrix3, SMatrix, SVector, UnitQuaternion, Vector2, Vector3,
};
use estimator_core::noise::{AngleRandomWalk, GaussMarkov, VelocityRandomWalk};
use estimator_core::Process;

use crate::strapdown::{
    coarse_level, error_state, heading_from_velocity, ImuNoise, Ins, Nominal, Switches,
};

/// Vehicle constraints over the 15 error states of the strapdown INS (the same state as
/// [`crate::strapdown::error_state`], in the same order), for [`Ins::update_with`].
// ANCHOR: real_gnss_ins_constraints
#[model]
pub mod constraints {
    use estimator_core::nalgebra::{Matrix3, Vector2, Vector3};

    /// The error state of the strapdown INS: δp, δv, δθ, δb_a, δb_g.
    pub struct State {
        /// Position error in NED (m).
        pub dp: Vector3<f64>,
        /// Velocity error in NED (m/s).
        pub dv: Vector3<f64>,
        /// Attitude error, a small rotation of the NED frame (rad).
        pub dth: Vector3<f64>,
        /// Accelerometer bias error (m/s²).
        pub dba: Vector3<f64>,
        /// Gyro bias error (rad/s).
        pub dbg: Vector3<f64>,
    }

    /// Non-holonomic constraints: the lateral and vertical body velocities of the true state,
    /// C_trueᵀ v_true with C_trueᵀ = Ĉᵀ (I − [δθ×]) (`ct` = Ĉᵀ, `v` the nominal NED velocity).
    /// A car that neither slides nor jumps measures them as zero.
    #[measurement(std = 0.1)]
    pub fn nhc(x: &State, ct: &Matrix3<f64>, v: &Vector3<f64>) -> Vector2<f64> {
        let vt = v + x.dv;
        let vb = ct * (vt - x.dth.cross(&vt));
        Vector2::new(vb.y, vb.z)
    }

    /// Zero-rate update at rest: the gyro bias error, measured as ω_meas − b̂_g − Ĉᵀ ω_ie.
    #[measurement(std = 0.001)]
    pub fn zero_rate(x: &State) -> Vector3<f64> {
        x.dbg
    }
}
// ANCHOR_END: real_gnss_ins_constraints

/// Groves' `Euler_to_CTM(roll, pitch, yaw)`, angles in rad: the rotation matrix C with
/// v_b = C v_a for a frame b reached from a by yaw about z, then pitch about y, then roll about
/// x. As an IMU-to-body rotation ([`RunConfig::c_bi`]), f_body = C f_imu.
pub fn euler_to_ctm(roll: f64, pitch: f64, yaw: f64) -> Matrix3<f64> {
    let (sr, cr) = roll.sin_cos();
    let (sp, cp) = pitch.sin_cos();
    let (sy, cy) = yaw.sin_cos();
    Matrix3::new(
        cp * cy,
        cp * sy,
        -sp,
        -cr * sy + sr * sp * cy,
        cr * cy + sr * sp * sy,
        sr * cp,
        sr * sy + cr * sp * cy,
        -sr * cy + cr * sp * sy,
        cr * cp,
    )
}

/// A malformed line of a data file: which file, line (1-based) and column (1-based field
/// number), and what is wrong.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ReadError {
    /// The file's name (or path) as given to the reader.
    pub file: String,
    /// Line number, from 1.
    pub line: usize,
    /// Column: the 1-based number of the offending field (0 for the line as a whole).
    pub column: usize,
    /// What is wrong.
    pub message: String,
}

impl fmt::Display for ReadError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{}:{}:{}: {}",
            self.file, self.line, self.column, self.message
        )
    }
}

impl std::error::Error for ReadError {}

fn read_error(file: &str, line: usize, column: usize, message: impl Into<String>) -> ReadError {
    ReadError {
        file: file.to_string(),
        line,
        column,
        message: message.into(),
    }
}

fn parse_field(file: &str, line: usize, column: usize, field: &str) -> Result<f64, ReadError> {
    let v: f64 = field
        .parse()
        .map_err(|e| read_error(file, line, column, format!("{field:?}: {e}")))?;
    if v.is_finite() {
        Ok(v)
    } else {
        Err(read_error(
            file,
            line,
            column,
            format!("{field:?} is not finite"),
        ))
    }
}

/// One IMU sample, in the IMU's own axes.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ImuSample {
    /// `t_gps_s`: GPS time in continuous seconds since 1980-01-06 (without the time offset).
    pub t: f64,
    /// Specific force (m/s²), IMU axes.
    pub f: Vector3<f64>,
    /// Angular rate (rad/s), IMU axes.
    pub w: Vector3<f64>,
}

/// The header `imu.csv` must start with.
pub const IMU_HEADER: &str = "t_gps_s,acc_x,acc_y,acc_z,gyr_x,gyr_y,gyr_z";

/// Parses `imu.csv` (the README's format: the header [`IMU_HEADER`], then 7 comma-separated
/// numbers per line, times strictly increasing). `file` names the file in errors.
pub fn parse_imu(text: &str, file: &str) -> Result<Vec<ImuSample>, ReadError> {
    let mut lines = text.lines().enumerate();
    match lines.next() {
        Some((_, h)) if h.trim() == IMU_HEADER => {}
        Some((_, h)) => {
            return Err(read_error(
                file,
                1,
                0,
                format!("expected the header {IMU_HEADER:?}, found {h:?}"),
            ))
        }
        None => return Err(read_error(file, 1, 0, "empty file")),
    }
    let mut out: Vec<ImuSample> = Vec::new();
    for (i, line) in lines {
        let n = i + 1;
        if line.trim().is_empty() {
            continue;
        }
        let mut v = [0.0; 7];
        let mut count = 0;
        for (j, field) in line.split(',').enumerate() {
            if j >= 7 {
                return Err(read_error(file, n, j + 1, "more than 7 fields"));
            }
            v[j] = parse_field(file, n, j + 1, field.trim())?;
            count = j + 1;
        }
        if count != 7 {
            return Err(read_error(
                file,
                n,
                count + 1,
                format!("{count} fields, expected 7"),
            ));
        }
        if let Some(last) = out.last() {
            if v[0] <= last.t {
                return Err(read_error(
                    file,
                    n,
                    1,
                    format!("time {} not after the previous {}", v[0], last.t),
                ));
            }
        }
        out.push(ImuSample {
            t: v[0],
            f: Vector3::new(v[1], v[2], v[3]),
            w: Vector3::new(v[4], v[5], v[6]),
        });
    }
    Ok(out)
}

/// One epoch of the GNSS solution.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GnssEpoch {
    /// GPS time in continuous seconds since 1980-01-06 (the scale of `imu.csv`).
    pub t: f64,
    /// Latitude, longitude (rad), ellipsoidal height (m).
    pub lla: Vector3<f64>,
    /// Solution quality: 1 fix, 2 float, 5 single.
    pub q: u8,
    /// Number of satellites.
    pub ns: u32,
    /// Position σ north, east, up (m).
    pub sd: Vector3<f64>,
    /// Velocity in NED (m/s; the file's up velocity negated).
    pub velocity: Vector3<f64>,
    /// Velocity σ north, east, up (m/s).
    pub sdv: Vector3<f64>,
}

impl GnssEpoch {
    /// The README's (upstream's) σ factor for the solution quality: 1 fix, 2 float, 5 other.
    pub fn quality_factor(&self) -> f64 {
        match self.q {
            1 => 1.0,
            2 => 2.0,
            _ => 5.0,
        }
    }

    /// The position covariance R in NED (m²): the sd columns times the quality factor.
    pub fn position_covariance(&self) -> Matrix3<f64> {
        let s = self.sd * self.quality_factor();
        Matrix3::from_diagonal(&s.component_mul(&s))
    }

    /// The velocity covariance R in NED ((m/s)²): the sd columns times the quality factor.
    pub fn velocity_covariance(&self) -> Matrix3<f64> {
        let s = self.sdv * self.quality_factor();
        Matrix3::from_diagonal(&s.component_mul(&s))
    }
}

/// Days from 1980-01-06 to the civil date (proleptic Gregorian).
fn days_since_gps_epoch(y: i64, m: i64, d: i64) -> i64 {
    // Days from 1970-01-01 (Howard Hinnant's days_from_civil).
    let y = if m <= 2 { y - 1 } else { y };
    let era = y.div_euclid(400);
    let yoe = y - era * 400;
    let mp = (m + 9) % 12;
    let doy = (153 * mp + 2) / 5 + d - 1;
    let doe = yoe * 365 + yoe / 4 - yoe / 100 + doy;
    era * 146097 + doe - 719468 - 3657
}

fn parse_date_time(file: &str, n: usize, date: &str, time: &str) -> Result<f64, ReadError> {
    let ymd: Vec<&str> = date.split('/').collect();
    let hms: Vec<&str> = time.split(':').collect();
    if ymd.len() != 3 {
        return Err(read_error(file, n, 1, format!("date {date:?} not y/m/d")));
    }
    if hms.len() != 3 {
        return Err(read_error(file, n, 2, format!("time {time:?} not h:m:s")));
    }
    let int = |s: &str, col: usize, lo: i64, hi: i64| -> Result<i64, ReadError> {
        let v: i64 = s
            .parse()
            .map_err(|e| read_error(file, n, col, format!("{s:?}: {e}")))?;
        if (lo..=hi).contains(&v) {
            Ok(v)
        } else {
            Err(read_error(file, n, col, format!("{v} outside {lo}..={hi}")))
        }
    };
    let (y, m, d) = (
        int(ymd[0], 1, 1980, 9999)?,
        int(ymd[1], 1, 1, 12)?,
        int(ymd[2], 1, 1, 31)?,
    );
    let (hh, mm) = (int(hms[0], 2, 0, 23)?, int(hms[1], 2, 0, 59)?);
    let ss = parse_field(file, n, 2, hms[2])?;
    if !(0.0..61.0).contains(&ss) {
        return Err(read_error(
            file,
            n,
            2,
            format!("seconds {ss} outside [0, 61)"),
        ));
    }
    Ok(days_since_gps_epoch(y, m, d) as f64 * 86400.0 + (hh * 3600 + mm * 60) as f64 + ss)
}

/// Parses an RTKLIB `.pos` solution with the README's 24 columns (`%` lines are comments).
/// Times are converted to continuous GPS seconds, t = days since 1980-01-06 · 86400 + seconds
/// of day; the velocity to NED. `file` names the file in errors.
pub fn parse_pos(text: &str, file: &str) -> Result<Vec<GnssEpoch>, ReadError> {
    let mut out: Vec<GnssEpoch> = Vec::new();
    for (i, line) in text.lines().enumerate() {
        let n = i + 1;
        let line = line.trim();
        if line.is_empty() || line.starts_with('%') {
            continue;
        }
        let fields: Vec<&str> = line.split_whitespace().collect();
        let t = parse_date_time(file, n, fields[0], fields.get(1).copied().unwrap_or(""))?;
        let mut v = [0.0; 24];
        for (j, field) in fields.iter().enumerate().skip(2) {
            if j >= 24 {
                return Err(read_error(file, n, j + 1, "more than 24 columns"));
            }
            v[j] = parse_field(file, n, j + 1, field)?;
        }
        if fields.len() != 24 {
            return Err(read_error(
                file,
                n,
                fields.len() + 1,
                format!("{} columns, expected 24", fields.len()),
            ));
        }
        if !(-90.0..=90.0).contains(&v[2]) {
            return Err(read_error(file, n, 3, format!("latitude {}", v[2])));
        }
        let q = v[5];
        if q.fract() != 0.0 || !(1.0..=6.0).contains(&q) {
            return Err(read_error(file, n, 6, format!("quality {q} not 1..=6")));
        }
        if let Some(last) = out.last() {
            if t <= last.t {
                return Err(read_error(file, n, 2, "time not after the previous epoch"));
            }
        }
        out.push(GnssEpoch {
            t,
            lla: Vector3::new(v[2].to_radians(), v[3].to_radians(), v[4]),
            q: q as u8,
            ns: v[6].max(0.0) as u32,
            sd: Vector3::new(v[7], v[8], v[9]),
            velocity: Vector3::new(v[15], v[16], -v[17]),
            sdv: Vector3::new(v[18], v[19], v[20]),
        });
    }
    Ok(out)
}

/// Reads and parses `imu.csv` at `path`.
pub fn read_imu(path: &str) -> Result<Vec<ImuSample>, ReadError> {
    let text = std::fs::read_to_string(path).map_err(|e| read_error(path, 0, 0, e.to_string()))?;
    parse_imu(&text, path)
}

/// Reads and parses `gnss.pos` at `path`.
pub fn read_pos(path: &str) -> Result<Vec<GnssEpoch>, ReadError> {
    let text = std::fs::read_to_string(path).map_err(|e| read_error(path, 0, 0, e.to_string()))?;
    parse_pos(&text, path)
}

/// A simulated outage: the GNSS epochs strictly between `t_a` (the last used before) and `t_b`
/// (the first used after) are withheld. Times as in the files (continuous GPS seconds).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Outage {
    /// The last GNSS epoch used before the outage.
    pub t_a: f64,
    /// The first GNSS epoch used after it.
    pub t_b: f64,
    /// The number of epochs withheld.
    pub withheld: usize,
}

/// Resolves outage windows given in seconds after the first GNSS epoch: the GNSS epochs with
/// `start` ≤ t − t₀ < `end` of a window are withheld; the outage runs from the last epoch used
/// before them (`t_a`) to the first used after (`t_b`). With the windows of the drive-0708
/// README (40–55 s, 85–100 s, …) this gives its eleven outages of 60 epochs each, t_a 15.25 s
/// before t_b. Fails, naming the window, where a window is not finite or empty (end ≤ start),
/// holds no GNSS epoch, overlaps the one before it, or has no epoch after it (an outage must
/// end with GNSS back to be evaluated).
pub fn outages_from_windows(
    gnss: &[GnssEpoch],
    windows: &[(f64, f64)],
) -> Result<Vec<Outage>, String> {
    let Some(first) = gnss.first() else {
        return Err("no GNSS epochs".into());
    };
    let t0 = first.t;
    let mut out: Vec<Outage> = Vec::with_capacity(windows.len());
    for (k, &(a, b)) in windows.iter().enumerate() {
        let name = format!("outage {} [{a}, {b}) s", k + 1);
        if !(a.is_finite() && b.is_finite() && b > a) {
            return Err(format!(
                "{name}: the end must be finite and after the start"
            ));
        }
        // A millisecond of slack: epoch times are sums of large and small numbers.
        let inside = |t: f64| a - 1e-6 <= t - t0 && t - t0 < b - 1e-6;
        let i0 = gnss.partition_point(|g| !inside(g.t) && g.t - t0 < a - 1e-6);
        let i1 = i0 + gnss[i0..].iter().take_while(|g| inside(g.t)).count();
        let last = gnss[gnss.len() - 1].t - t0;
        if i1 == i0 && a > last {
            return Err(format!(
                "{name}: starts after the last GNSS epoch ({last:.3} s after the first)"
            ));
        }
        if i1 == i0 {
            return Err(format!("{name}: holds no GNSS epoch"));
        }
        let (Some(before), Some(after)) = (i0.checked_sub(1).map(|i| &gnss[i]), gnss.get(i1))
        else {
            return Err(format!(
                "{name}: needs a GNSS epoch before and after it (the first epoch is t₀ = 0 s, \
                 the last {last:.3} s)"
            ));
        };
        if let Some(prev) = out.last() {
            if before.t < prev.t_b {
                return Err(format!("{name}: overlaps or touches the outage before it"));
            }
        }
        out.push(Outage {
            t_a: before.t,
            t_b: after.t,
            withheld: i1 - i0,
        });
    }
    Ok(out)
}

/// The median interval between consecutive IMU samples (s); NaN for fewer than two samples.
pub fn median_interval(imu: &[ImuSample]) -> f64 {
    let d: Vec<f64> = imu.windows(2).map(|w| w[1].t - w[0].t).collect();
    percentile(&d, 50.0)
}

/// A correction to the IMU's time offset from the data: the δ that best aligns the gyro's
/// yaw rate with the GNSS course rate, the IMU sample at `t_gps_s` being at GPS time
/// `t_gps_s` + `offset` + δ. The course ψ_k = atan2(ṗ_E, ṗ_N) comes from the central differences
/// ṗ of the GNSS positions (not from the GNSS velocity, which lags: [`velocity_lag`]), and
/// its rate (ψ_{k+1} − ψ_{k−1})/(t_{k+1} − t_{k−1}) is compared with the mean rate of the
/// IMU's body z axis (down, through `c_bi`; the tilt of a road is a few degrees) over the same
/// interval shifted by δ (a vehicle's or a walker's course turns with its yaw: no side slip).
/// The course is the antenna's: an antenna a distance d behind the IMU follows its track d/|v|
/// later, so each course is moved to the IMU through the lever arm `lever` (body frame),
/// ψ_IMU = ψ_antenna − atan2(r l_x, |v| − r l_y) with r the gyro's yaw rate at the epoch.
///
/// Any speed serves: each epoch's course has the σ of its position differences across the
/// track, σ_ψ = √2 σ_p / (|ṗ| (t_{k+1} − t_{k−1})) (σ_p the horizontal σ of the solution), and
/// its rate enters a weighted mean square with weight 1/(σ_ψ̇² + σ_m²), where σ_ψ̇ combines the
/// two courses' σ over the interval and σ_m = 0.01 rad/s stands for what the model leaves out
/// (side slip, a turning mount); courses with σ_ψ above `max_course_sigma` (rad; they are not
/// linear in the noise) are left out. Returns the δ on a grid of `step` over [−`max`, `max`]
/// with the least weighted mean square, refined by a parabola; `None` with fewer than ten
/// usable epochs, a grid of fewer than three or more than 2·10⁵ points, or a minimum at the
/// grid's edge (no turn that fixes the offset).
#[allow(clippy::too_many_arguments)]
pub fn imu_time_offset(
    imu: &[ImuSample],
    gnss: &[GnssEpoch],
    c_bi: &Matrix3<f64>,
    lever: &Vector3<f64>,
    offset: f64,
    max_course_sigma: f64,
    max: f64,
    step: f64,
) -> Option<f64> {
    imu_time_drift(
        imu,
        gnss,
        c_bi,
        lever,
        offset,
        Some(0.0),
        max_course_sigma,
        max,
        step,
    )
    .map(|(delta, _)| delta)
}

/// The IMU's time offset and its drift from the data: [`imu_time_offset`]'s alignment of the
/// gyro's yaw rate with the GNSS course rate, with the shift growing linearly over the log,
/// for a clock whose rate is off. The IMU sample at `t_gps_s` is at GPS time `t_gps_s` +
/// `offset` + δ + ρ (`t_gps_s` − t₀), t₀ the first sample's `t_gps_s`; returns (δ, ρ) (s, s/s).
///
/// With `drift` `None` both are fitted: δ starts at [`imu_time_offset`]'s grid minimum (over
/// ±`max`, grid `step`) and ρ at 0, then Gauss–Newton steps on the same weighted mean square
/// (each rate's derivative in the shift by a central difference of `step`; a step is halved
/// until the mean square falls), the shift written about the middle of the log (where δ and ρ
/// are nearly uncorrelated), until the change of the shift over the log is below 10⁻⁶ s, no
/// halved step lowers it, or after 20 steps. With `drift` `Some(ρ)`, ρ is held and δ alone is
/// fitted on the grid.
///
/// A clock that maps the IMU's counter to GPS time from two time tags (the first and the last
/// sample, say) carries those tags' latency into its rate. On drive-0708 (the README's mounting
/// and lever arm) the offset alone, fitted to 100 s pieces of the drive (400 epochs each), goes
/// from −0.139 s (the first) to −0.274 s (the sixth); the drift fit gives −0.110 s at the
/// first sample (upstream's `imu_t_off` is −0.125 s) and ρ = −2.89·10⁻⁴. `None` where the grid fit fails, the normal
/// equations are singular, or |ρ| > 10⁻³ (a 0.1 % rate error is no time tag's latency).
#[allow(clippy::too_many_arguments)]
pub fn imu_time_drift(
    imu: &[ImuSample],
    gnss: &[GnssEpoch],
    c_bi: &Matrix3<f64>,
    lever: &Vector3<f64>,
    offset: f64,
    drift: Option<f64>,
    max_course_sigma: f64,
    max: f64,
    step: f64,
) -> Option<(f64, f64)> {
    let rates = CourseRates::new(imu, gnss, c_bi, lever, offset, max_course_sigma)?;
    if let Some(rho) = drift {
        return Some((rates.offset_on_grid(offset, rho, max, step)?, rho));
    }
    let delta0 = rates.offset_on_grid(offset, 0.0, max, step)?;
    let t_ref = rates.t_raw[0];
    let span = rates.t_raw[rates.t_raw.len() - 1] - t_ref;
    let t_mid = t_ref + 0.5 * span;
    // The shift at raw time t: offset + d + ρ (t − t_mid); each rate is taken at the raw time
    // of its interval's middle.
    let raw = |a: f64, b: f64, d: f64| 0.5 * (a + b) - offset - d;
    let cost =
        |d: f64, rho: f64| rates.mean_square(&|a, b| offset + d + rho * (raw(a, b, d) - t_mid));
    let (mut d, mut rho) = (delta0, 0.0);
    let mut c = cost(d, rho);
    for _ in 0..20 {
        let (mut jtj, mut jte) = (Matrix2::<f64>::zeros(), Vector2::<f64>::zeros());
        for &(a, b, r, w) in &rates.rates {
            let t = raw(a, b, d) - t_mid;
            let shift = offset + d + rho * t;
            let (Some(e), Some(ep), Some(em)) = (
                rates.imu_rate(a, b, shift),
                rates.imu_rate(a, b, shift + step),
                rates.imu_rate(a, b, shift - step),
            ) else {
                continue;
            };
            let de = (ep - em) / (2.0 * step);
            let j = Vector2::new(de, de * t);
            jtj += w * j * j.transpose();
            jte += w * j * (e - r);
        }
        let mut dx = jtj.try_inverse()? * jte;
        let mut better = None;
        for _ in 0..10 {
            let (dn, rn) = (d - dx.x, rho - dx.y);
            let cn = cost(dn, rn);
            if cn < c {
                better = Some((dn, rn, cn));
                break;
            }
            dx *= 0.5;
        }
        let Some((dn, rn, cn)) = better else {
            break;
        };
        (d, rho, c) = (dn, rn, cn);
        if dx.x.abs() + dx.y.abs() * span < 1e-6 {
            break;
        }
    }
    (d.is_finite() && rho.abs() <= 1e-3).then_some((d + rho * (t_ref - t_mid), rho))
}

/// The GNSS course rates and the IMU's body yaw-rate integral that [`imu_time_offset`] and
/// [`imu_time_drift`] align.
struct CourseRates {
    /// The IMU's raw times (`t_gps_s`).
    t_raw: Vec<f64>,
    /// The body yaw rate of each sample and its integral up to each sample (rectangle rule:
    /// each sample held to the next).
    wz: Vec<f64>,
    integral: Vec<f64>,
    /// (t_{k−1}, t_{k+1}, course rate, weight) for the usable epochs.
    rates: Vec<(f64, f64, f64, f64)>,
}

impl CourseRates {
    fn new(
        imu: &[ImuSample],
        gnss: &[GnssEpoch],
        c_bi: &Matrix3<f64>,
        lever: &Vector3<f64>,
        offset: f64,
        max_course_sigma: f64,
    ) -> Option<CourseRates> {
        let n = gnss.len();
        if n < 5 || imu.len() < 2 {
            return None;
        }
        let ned = ned_positions(gnss);
        let rate_at = |t: f64| {
            let i = imu.partition_point(|s| s.t + offset < t).min(imu.len() - 1);
            (c_bi * imu[i].w).z
        };
        // (course, its σ) at every epoch with neighbours on both sides.
        let course: Vec<Option<(f64, f64)>> = (0..n)
            .map(|k| {
                let (a, b) = (k.checked_sub(1)?, (k + 1 < n).then_some(k + 1)?);
                let dt = gnss[b].t - gnss[a].t;
                let v = (ned[b] - ned[a]) / dt;
                let sp = |g: &GnssEpoch| (0.5 * (g.sd.x * g.sd.x + g.sd.y * g.sd.y)).sqrt();
                let sp = (0.5 * (sp(&gnss[a]).powi(2) + sp(&gnss[b]).powi(2))).sqrt();
                let sigma = std::f64::consts::SQRT_2 * sp / (v.xy().norm() * dt);
                let (speed, r) = (v.xy().norm(), rate_at(gnss[k].t));
                let psi = v.y.atan2(v.x) - (r * lever.x).atan2(speed - r * lever.y);
                (sigma.is_finite() && sigma <= max_course_sigma).then_some((psi, sigma))
            })
            .collect();
        let rates: Vec<(f64, f64, f64, f64)> = (2..n.saturating_sub(2))
            .filter_map(|k| {
                let ((a, sa), (b, sb)) = (course[k - 1]?, course[k + 1]?);
                let d = crate::ahrs::wrap_angle(b - a);
                let dt = gnss[k + 1].t - gnss[k - 1].t;
                let var = (sa * sa + sb * sb) / (dt * dt) + 1e-4;
                Some((gnss[k - 1].t, gnss[k + 1].t, d / dt, 1.0 / var))
            })
            .collect();
        if rates.len() < 10 {
            return None;
        }
        let t_raw: Vec<f64> = imu.iter().map(|s| s.t).collect();
        let wz: Vec<f64> = imu.iter().map(|s| (c_bi * s.w).z).collect();
        let mut integral = vec![0.0; imu.len()];
        for k in 1..imu.len() {
            integral[k] = integral[k - 1] + wz[k - 1] * (t_raw[k] - t_raw[k - 1]);
        }
        Some(CourseRates {
            t_raw,
            wz,
            integral,
            rates,
        })
    }

    /// The yaw-rate integral at raw time `t`; `None` outside the samples.
    fn at(&self, t: f64) -> Option<f64> {
        let i = self.t_raw.partition_point(|&x| x <= t);
        if i == 0 || i >= self.t_raw.len() {
            return None;
        }
        Some(self.integral[i - 1] + self.wz[i - 1] * (t - self.t_raw[i - 1]))
    }

    /// The IMU's mean yaw rate over the GPS interval [`a`, `b`], the sample at `t_gps_s` being
    /// at GPS time `t_gps_s` + `shift`.
    fn imu_rate(&self, a: f64, b: f64, shift: f64) -> Option<f64> {
        Some((self.at(b - shift)? - self.at(a - shift)?) / (b - a))
    }

    /// The weighted mean square of the IMU's against the course's rates, the shift over the
    /// interval [a, b] being `shift(a, b)`; infinite where no interval has IMU samples.
    fn mean_square(&self, shift: &dyn Fn(f64, f64) -> f64) -> f64 {
        let (mut sum, mut weight) = (0.0, 0.0);
        for &(a, b, r, w) in &self.rates {
            if let Some(m) = self.imu_rate(a, b, shift(a, b)) {
                sum += w * (m - r) * (m - r);
                weight += w;
            }
        }
        if weight > 0.0 {
            sum / weight
        } else {
            f64::INFINITY
        }
    }

    /// The δ on a grid of `step` over ±`max` with the least mean square, the shift at raw time
    /// t being `offset` + δ + `drift` (t − the first sample's time), refined by a parabola.
    fn offset_on_grid(&self, offset: f64, drift: f64, max: f64, step: f64) -> Option<f64> {
        if !(step > 0.0 && max >= step && max / step <= 1e5) {
            return None;
        }
        let t_ref = self.t_raw[0];
        let steps = (max / step).floor() as i64;
        let grid: Vec<f64> = (-steps..=steps)
            .map(|i| {
                let d = offset + i as f64 * step;
                self.mean_square(&|a, b| d + drift * (0.5 * (a + b) - d - t_ref))
            })
            .collect();
        parabola_minimum(&grid).map(|x| (x - steps as f64) * step)
    }
}

/// The GNSS positions in NED about the first epoch (m); empty for no epochs.
fn ned_positions(gnss: &[GnssEpoch]) -> Vec<Vector3<f64>> {
    let Some(first) = gnss.first() else {
        return Vec::new();
    };
    let frame = LocalNed::new(&first.lla);
    gnss.iter().map(|g| frame.ned(&g.lla)).collect()
}

/// The fractional index of the least value of `grid`, refined by the vertex of the parabola
/// through it and its neighbours; `None` if it lies at an edge.
fn parabola_minimum(grid: &[f64]) -> Option<f64> {
    let best = (0..grid.len()).min_by(|&a, &b| grid[a].total_cmp(&grid[b]))?;
    if best == 0 || best + 1 >= grid.len() {
        return None;
    }
    let (a, b, c) = (grid[best - 1], grid[best], grid[best + 1]);
    let curvature = a - 2.0 * b + c;
    let offset = if curvature > 0.0 {
        0.5 * (a - c) / curvature
    } else {
        0.0
    };
    Some(best as f64 + offset)
}

/// A lever arm estimated from the accelerations ([`lever_arm_from_accelerations`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LeverFromData {
    /// The lever arm IMU → antenna, body frame (m).
    pub lever: Vector3<f64>,
    /// Its σ (m), scaled up by the residuals' reduced χ² where that exceeds 1.
    pub sigma: Vector3<f64>,
    /// GNSS epochs used.
    pub epochs: usize,
    /// The residual IMU time offset fitted with it (s).
    pub time_shift: f64,
}

impl fmt::Display for LeverFromData {
    /// `(x, y, z) ± (σx, σy, σz) m` (forward, right, down).
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let (l, s) = (self.lever, self.sigma);
        write!(
            f,
            "({:+.3}, {:+.3}, {:+.3}) ± ({:.3}, {:.3}, {:.3}) m",
            l.x, l.y, l.z, s.x, s.y, s.z
        )
    }
}

/// The lever arm from the accelerations: what the GNSS antenna's acceleration says about
/// where the antenna sits on the rotating body, independent of the filter's innovations (with
/// fixes every fraction of a second the filter follows the antenna whatever lever arm it is
/// given, so its innovations hardly see a wrong one).
///
/// The antenna's acceleration is the IMU's plus C (ω̇ × l + ω × (ω × l)) with C body → NED
/// and l the lever arm. At every GNSS epoch k with both neighbours an interval Δt away (to 1 %),
/// all three after `from` and outside the `outages`, the second difference of the positions
/// (p_{k+1} − 2 p_k + p_{k−1})/Δt² (NED about the first epoch) is the acceleration averaged with
/// the triangular weight of half-width Δt about t_k; the IMU side is averaged with the same
/// weight: C_i f_i + g (normal gravity, down) from each sample `imu` = (time, specific force,
/// angular rate, both body frame), with C_i from the `attitude` at the sample's time, and the
/// matrices C_i ([ω̇_i ×] + [ω_i ×]²) (ω̇ by central differences) and C_i. Their difference is
/// fitted, weighted by the second difference's σ (√6 σ_p / Δt² per axis, σ_p the solution's),
/// as M_k l + B_k b + [a_k ×] δθ + ȧ_k δt, with b a constant accelerometer error (body frame),
/// δθ a constant attitude error (NED) and δt a residual time offset (ȧ the IMU side's rate of
/// change): ten unknowns by least squares, each with a weak prior (see the code) so that what
/// the motion does not show comes out with a σ of that prior. `None` with fewer than 50 epochs.
///
/// The forward arm and the time offset trade against each other (an antenna l_x ahead runs the
/// course l_x / |v| early): fitted with a time offset that [`imu_time_offset`] took from a wrong
/// forward arm, the estimate follows the arm given. On drive-0708 (right arm, offset
/// estimated): (−0.02, 0.01, −0.03) ± (0.06, 0.06, 0.06) m against the README's (0, 0.05, 0).
pub fn lever_arm_from_accelerations(
    imu: &[(f64, Vector3<f64>, Vector3<f64>)],
    attitude: &dyn Fn(f64) -> Option<Matrix3<f64>>,
    gnss: &[GnssEpoch],
    outages: &[Outage],
    from: f64,
) -> Option<LeverFromData> {
    let n = gnss.len();
    if n < 5 || imu.len() < 3 {
        return None;
    }
    let ned = ned_positions(gnss);
    let usable = |t: f64| t > from && !outages.iter().any(|o| t > o.t_a && t < o.t_b);
    let times: Vec<f64> = imu.iter().map(|s| s.0).collect();
    let skew = |w: &Vector3<f64>| w.cross_matrix();
    let (mut a, mut rhs) = (SMatrix::<f64, 10, 10>::zeros(), SVector::<f64, 10>::zeros());
    let mut rows: Vec<(SMatrix<f64, 3, 10>, Vector3<f64>, Vector3<f64>)> = Vec::new();
    for k in 1..n - 1 {
        let (dt, db) = (gnss[k].t - gnss[k - 1].t, gnss[k + 1].t - gnss[k].t);
        let spaced = dt > 0.0 && (db - dt).abs() <= 0.01 * dt;
        if !(spaced && usable(gnss[k - 1].t) && usable(gnss[k].t) && usable(gnss[k + 1].t)) {
            continue;
        }
        let acc = (ned[k + 1] - 2.0 * ned[k] + ned[k - 1]) / (dt * dt);
        let lla = gnss[k].lla;
        let g = Vector3::new(0.0, 0.0, error_state::gravity(lla.x, lla.z));
        // The IMU side averaged with the triangular weight of half-width dt about `centre`.
        let average = |centre: f64| -> Option<(Vector3<f64>, Matrix3<f64>, Matrix3<f64>)> {
            let i0 = times.partition_point(|&t| t < centre - dt).max(1);
            let i1 = times.partition_point(|&t| t < centre + dt);
            if i1 + 1 >= imu.len() || i1 <= i0 + 2 {
                return None;
            }
            let (mut wsum, mut a_imu) = (0.0, Vector3::zeros());
            let (mut m, mut b) = (Matrix3::zeros(), Matrix3::zeros());
            for i in i0..i1 {
                let (t, f, w) = imu[i];
                let h = imu[i + 1].0 - t;
                let weight = (dt - (t + 0.5 * h - centre).abs()).max(0.0) * h;
                let c = attitude(t)?;
                let wdot = (imu[i + 1].2 - imu[i - 1].2) / (imu[i + 1].0 - imu[i - 1].0);
                a_imu += weight * (c * f + g);
                m += weight * c * (skew(&wdot) + skew(&w) * skew(&w));
                b += weight * c;
                wsum += weight;
            }
            (wsum > 0.0).then(|| (a_imu / wsum, m / wsum, b / wsum))
        };
        let (Some((a_imu, m, b)), Some((a_late, ..)), Some((a_early, ..))) = (
            average(gnss[k].t),
            average(gnss[k].t + 0.1 * dt),
            average(gnss[k].t - 0.1 * dt),
        ) else {
            continue;
        };
        // The IMU's jerk, for a residual time offset δt: the IMU side at t + δt.
        let jerk = (a_late - a_early) / (0.2 * dt);
        let r = acc - a_imu;
        let mut j = SMatrix::<f64, 3, 10>::zeros();
        j.fixed_view_mut::<3, 3>(0, 0).copy_from(&m);
        j.fixed_view_mut::<3, 3>(0, 3).copy_from(&b);
        j.fixed_view_mut::<3, 3>(0, 6)
            .copy_from(&(-skew(&(a_imu - g))));
        j.fixed_view_mut::<3, 1>(0, 9).copy_from(&jerk);
        let sd = |k: usize| Vector3::new(gnss[k].sd.x, gnss[k].sd.y, gnss[k].sd.z);
        let var = (sd(k - 1).component_mul(&sd(k - 1))
            + 4.0 * sd(k).component_mul(&sd(k))
            + sd(k + 1).component_mul(&sd(k + 1)))
            / (dt * dt * dt * dt);
        if !(var.iter().all(|v| v.is_finite() && *v > 0.0) && r.iter().all(|v| v.is_finite())) {
            continue;
        }
        let wgt = Matrix3::from_diagonal(&var.map(|v| 1.0 / v));
        a += j.transpose() * wgt * j;
        rhs += j.transpose() * wgt * r;
        rows.push((j, r, var));
    }
    if rows.len() < 50 {
        return None;
    }
    // A weak prior on each unknown (lever 100 m, bias 100 m/s², attitude 1 rad, shift 10 s),
    // so that what the motion does not show (the vertical arm when the body only yaws, a
    // rotation about the specific force) comes out with a huge σ instead of no answer.
    for (i, sd) in [
        100.0, 100.0, 100.0, 100.0, 100.0, 100.0, 1.0, 1.0, 1.0, 10.0,
    ]
    .iter()
    .enumerate()
    {
        a[(i, i)] += 1.0 / (sd * sd);
    }
    let cov = a.try_inverse()?;
    let x = cov * rhs;
    let chi2: f64 = rows
        .iter()
        .map(|(j, r, var)| (r - j * x).component_div(var).dot(&(r - j * x)))
        .sum();
    let reduced = chi2 / (3 * rows.len() - 10) as f64;
    let sigma = Vector3::from_fn(|i, _| (cov[(i, i)] * reduced.max(1.0)).sqrt());
    let lever = x.fixed_rows::<3>(0).into_owned();
    (lever.iter().chain(sigma.iter()).all(|v| v.is_finite())).then_some(LeverFromData {
        lever,
        sigma,
        epochs: rows.len(),
        time_shift: x[9],
    })
}

/// How a GNSS solution's velocity relates to its positions ([`velocity_origin`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VelocityOrigin {
    /// RMS of |v_k − (p_k − p_{k−1})/(t_k − t_{k−1})|, horizontal (m/s).
    pub rms_backward: f64,
    /// RMS of |v_k − (p_{k+1} − p_{k−1})/(t_{k+1} − t_{k−1})|, horizontal (m/s).
    pub rms_central: f64,
    /// The RMS the backward difference would have against a velocity whose noise is
    /// independent of the positions' at their stated σ: √(mean of σ_v² + (σ_{p,k}² +
    /// σ_{p,k−1}²)/Δt²), horizontal (m/s); the motion over the interval only adds to it.
    pub rms_independent: f64,
    /// Epochs compared.
    pub epochs: usize,
}

impl VelocityOrigin {
    /// Whether the velocity looks derived from the positions: it follows their backward
    /// difference more closely than the central one (a velocity measured at the epoch, from
    /// Doppler, follows the central difference), and closer than half of what independent
    /// noise of the stated σ allows.
    pub fn derived_from_positions(&self) -> bool {
        self.epochs >= 20
            && self.rms_backward < self.rms_central
            && self.rms_backward < 0.5 * self.rms_independent
    }
}

/// Compares the GNSS velocity with the backward and central differences of the positions (NED
/// about the first epoch) at every epoch whose neighbours are both within twice the median
/// epoch interval; `None` for fewer than five epochs. A receiver's or a post-processor's
/// velocity that is the difference of its own positions carries no information the positions
/// do not: fusing both counts the positions twice. On drive-0708 the velocity follows the
/// backward difference to 0.045 m/s RMS (the central one to 0.141 m/s), against 0.102 m/s for
/// independent noise of the stated σ, and lags the positions by half an epoch
/// ([`velocity_lag`]): it is the positions' difference.
pub fn velocity_origin(gnss: &[GnssEpoch]) -> Option<VelocityOrigin> {
    let n = gnss.len();
    if n < 5 {
        return None;
    }
    let ned = ned_positions(gnss);
    let intervals: Vec<f64> = gnss.windows(2).map(|w| w[1].t - w[0].t).collect();
    let max_gap = 2.0 * percentile(&intervals, 50.0);
    let (mut back, mut central, mut indep, mut count) = (0.0, 0.0, 0.0, 0usize);
    for k in 1..n - 1 {
        let (da, db) = (gnss[k].t - gnss[k - 1].t, gnss[k + 1].t - gnss[k].t);
        if !(da > 0.0 && db > 0.0 && da <= max_gap && db <= max_gap) {
            continue;
        }
        let v = gnss[k].velocity.xy();
        back += (v - (ned[k] - ned[k - 1]).xy() / da).norm_squared();
        central += (v - (ned[k + 1] - ned[k - 1]).xy() / (da + db)).norm_squared();
        let sp = |g: &GnssEpoch| g.sd.x * g.sd.x + g.sd.y * g.sd.y;
        indep += gnss[k].sdv.xy().norm_squared() + (sp(&gnss[k]) + sp(&gnss[k - 1])) / (da * da);
        count += 1;
    }
    let rms = |s: f64| (s / count.max(1) as f64).sqrt();
    Some(VelocityOrigin {
        rms_backward: rms(back),
        rms_central: rms(central),
        rms_independent: rms(indep),
        epochs: count,
    })
}

/// The latency of the GNSS velocity against the GNSS position, from the solution alone: the
/// lag τ on a grid of `step` over [0, `max`] that minimises the mean over the epochs of
/// |v(t_k) − ṗ(t_k − τ)|², where ṗ is the central difference of the positions (NED about the
/// first epoch) at each epoch, interpolated linearly in time, less the part of it that is the
/// positions' noise (interpolating between two differences averages their noise, which alone
/// would put the minimum half-way between epochs); refined by the vertex of the parabola
/// through the best grid point and its neighbours. 0 if the least value is at τ = 0 (no lag);
/// `None` for fewer than five epochs, a grid of fewer than three or more than 10⁵ points, or a
/// minimum at `max` (a lag beyond the search).
///
/// On drive-0708 the RMS falls from 0.152 m/s at τ = 0 to 0.053 m/s at τ ≈ 0.13 s: the
/// velocity lags its time tag by about half the 0.25 s epoch interval.
pub fn velocity_lag(gnss: &[GnssEpoch], max: f64, step: f64) -> Option<f64> {
    let n = gnss.len();
    if n < 5 || !(step > 0.0 && max >= 2.0 * step && max / step <= 1e5) {
        return None;
    }
    let ned = ned_positions(gnss);
    let rate: Vec<Vector3<f64>> = (0..n)
        .map(|k| {
            let (a, b) = (k.saturating_sub(1), (k + 1).min(n - 1));
            (ned[b] - ned[a]) / (gnss[b].t - gnss[a].t)
        })
        .collect();
    // The noise variance of each central difference (summed over the axes), from the
    // solution's σ: interpolating between two of them averages their noise, so the mean
    // square of a lag that falls between epochs is smaller by noise alone; it is subtracted.
    let rate_var: Vec<f64> = (0..n)
        .map(|k| {
            let (a, b) = (k.saturating_sub(1), (k + 1).min(n - 1));
            (gnss[a].sd.norm_squared() + gnss[b].sd.norm_squared())
                / (gnss[b].t - gnss[a].t).powi(2)
        })
        .collect();
    let rms = |tau: f64| {
        let mut sum = 0.0;
        let mut count = 0usize;
        for g in &gnss[1..n - 1] {
            let t = g.t - tau;
            let j = gnss.partition_point(|e| e.t <= t);
            if j == 0 || j >= n {
                continue;
            }
            let s = (t - gnss[j - 1].t) / (gnss[j].t - gnss[j - 1].t);
            let d = rate[j - 1] + (rate[j] - rate[j - 1]) * s;
            let noise = (1.0 - s).powi(2) * rate_var[j - 1] + s * s * rate_var[j];
            sum += (g.velocity - d).norm_squared() - noise;
            count += 1;
        }
        sum / count.max(1) as f64
    };
    let grid: Vec<f64> = (0..=(max / step).floor() as usize)
        .map(|i| rms(i as f64 * step))
        .collect();
    if grid.iter().skip(1).all(|&v| v >= grid[0]) {
        return Some(0.0);
    }
    parabola_minimum(&grid).map(|x| x * step)
}

/// The IMU's noise from datasheet figures. The README does not name the part; its
/// `drive_config.py` figures, gyro 0.0038 deg/s/√Hz and accelerometer 70 µg/√Hz, are the
/// typical rate and acceleration noise densities of ST's LSM6DSO family (our identification).
/// That datasheet has no bias instability; the bias figures are the README's bias PSDs (7 µg/√Hz
/// and 3.8e-5 deg/s/√s), taken as random-walk intensities over a correlation time of 1 h
/// (σ = q √(τ/2)). The turn-on biases (datasheet zero-g offset ±20 mg, zero-rate level ±1 dps)
/// belong in the initial σ of [`RunConfig`], not here.
pub fn datasheet_noise() -> ImuNoise {
    let tau: f64 = 3600.0;
    let g0 = 9.80665;
    let qa = 7e-6 * g0;
    let qg = 3.8e-5f64.to_radians();
    ImuNoise {
        vrw: VelocityRandomWalk::micro_g_per_sqrt_hz(70.0).expect("valid figure"),
        arw: AngleRandomWalk::deg_per_second_per_sqrt_hz(0.0038).expect("valid figure"),
        accel_bias: GaussMarkov::new(qa * (tau / 2.0).sqrt(), tau).expect("valid figure"),
        gyro_bias: GaussMarkov::new(qg * (tau / 2.0).sqrt(), tau).expect("valid figure"),
    }
}

/// The IMU's white noise as measured at rest: `base` with its VRW and ARW replaced by the
/// ones of the per-sample standard deviations of `samples` (body or IMU axes, RMS over the
/// three axes), N = σ √dt for a sampling interval `dt`. In the car the engine's vibration puts
/// 20 to 90 times the datasheet's white noise on every sample (first 30 s of drive-0708, at
/// rest); the biases keep `base`'s figures. Fails on fewer than two samples.
pub fn noise_at_rest(
    samples: &[ImuSample],
    dt: f64,
    base: ImuNoise,
) -> estimator_core::Result<ImuNoise> {
    let n = samples.len();
    if n < 2 {
        return Err(estimator_core::Error::InvalidArgument {
            what: "samples at rest",
            reason: "fewer than two",
        });
    }
    let sd = |get: &dyn Fn(&ImuSample) -> Vector3<f64>| {
        let mean = samples.iter().map(get).sum::<Vector3<f64>>() / n as f64;
        let var = samples
            .iter()
            .map(|s| (get(s) - mean).map(|x| x * x))
            .sum::<Vector3<f64>>()
            / (n - 1) as f64;
        (var.sum() / 3.0).sqrt()
    };
    Ok(ImuNoise {
        vrw: VelocityRandomWalk::mps_per_sqrt_second(sd(&|s| s.f) * dt.sqrt())?,
        arw: AngleRandomWalk::rad_per_sqrt_second(sd(&|s| s.w) * dt.sqrt())?,
        ..base
    })
}

/// The IMU's white noise as it is while the vehicle moves: `base` with its VRW and ARW
/// replaced by the ones of the per-sample standard deviation estimated from first differences,
/// σ = sd(x_{k+1} − x_k)/√2 (RMS over the three axes; the motion itself changes little from one
/// 10 ms sample to the next, the vibration does), N = σ √dt. On drive-0708 the road and the
/// engine at speed put 3.9 times the accelerometer noise and 2.5 times the gyro noise of the car
/// at rest on the samples (whole drive: 0.415 m/s² and 0.061 rad/s per sample, against 0.106
/// and 0.025 at rest). Fails on fewer than three samples.
pub fn noise_from_differences(
    samples: &[ImuSample],
    dt: f64,
    base: ImuNoise,
) -> estimator_core::Result<ImuNoise> {
    if samples.len() < 3 {
        return Err(estimator_core::Error::InvalidArgument {
            what: "samples",
            reason: "fewer than three",
        });
    }
    let diffs: Vec<ImuSample> = samples
        .windows(2)
        .map(|w| ImuSample {
            t: w[1].t,
            f: (w[1].f - w[0].f) / std::f64::consts::SQRT_2,
            w: (w[1].w - w[0].w) / std::f64::consts::SQRT_2,
        })
        .collect();
    noise_at_rest(&diffs, dt, base)
}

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
/// threshold) keeps the detector from ever firing with these thresholds: [`Counts::zupt`] is 0.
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
    /// forward-right-down ([`euler_to_ctm`] from roll, pitch, yaw).
    pub c_bi: Matrix3<f64>,
    /// Lever arm IMU → antenna, body frame (m): r_antenna = r_imu + C_nb · lever.
    pub lever: Vector3<f64>,
    /// Withhold the GNSS epochs of these outages.
    pub outages: Vec<Outage>,
    /// The IMU's time offset (s): the sample at `t_gps_s` is at GPS time `t_gps_s` + this.
    /// [`imu_time_offset`] estimates it from the data.
    pub time_offset: f64,
    /// The drift of the IMU's time offset (s/s): the sample at `t_gps_s` is at GPS time
    /// `t_gps_s` + [`RunConfig::time_offset`] + this · (`t_gps_s` − the log's first
    /// `t_gps_s`), for a clock whose rate is off ([`imu_time_drift`] estimates both).
    pub time_drift: f64,
    /// Fuse the GNSS velocity as well as the position.
    pub velocity: bool,
    /// Latency of the GNSS velocity (s): the velocity tagged t is the velocity at t − lag
    /// (a receiver's Doppler or position-difference velocity lags its position). It is fused
    /// at t as z + (v̂(t) − v̂(t − lag)), the change of the INS velocity over the lag from its
    /// mechanisation alone (the corrections of updates in between are not motion).
    /// [`velocity_lag`] estimates it from the GNSS solution itself.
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

/// One output epoch: the antenna's position and velocity at an IMU epoch.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Output {
    /// Time: the IMU epoch's `t_gps_s` plus the time offset (s).
    pub t: f64,
    /// The antenna's latitude, longitude (rad), height (m).
    pub lla: Vector3<f64>,
    /// The antenna's NED velocity (m/s).
    pub velocity: Vector3<f64>,
    /// The body attitude: roll, pitch, yaw (rad).
    pub attitude: Vector3<f64>,
    /// σ of the position error N, E, D (m), from the filter's P (NaN where not computed: the
    /// smoothed output).
    pub sigma_position: Vector3<f64>,
    /// σ of the velocity error N, E, D (m/s).
    pub sigma_velocity: Vector3<f64>,
    /// σ of the attitude error about N, E, D (rad); about D it is the heading's.
    pub sigma_attitude: Vector3<f64>,
}

/// Counts of the updates of a run.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Counts {
    /// GNSS position updates fused.
    pub position: usize,
    /// GNSS position updates rejected by the gate.
    pub position_rejected: usize,
    /// Rejected GNSS positions fused anyway after [`RunConfig::gate_lockout`] rejections in a row.
    pub position_forced: usize,
    /// GNSS velocity updates fused.
    pub velocity: usize,
    /// GNSS velocity updates rejected by the gate.
    pub velocity_rejected: usize,
    /// GNSS epochs withheld by the outages.
    pub withheld: usize,
    /// NHC updates.
    pub nhc: usize,
    /// ZUPT epochs.
    pub zupt: usize,
}

/// A finished run: the real-time output and, if recorded, the smoothed one.
#[derive(Debug, Clone, PartialEq)]
pub struct Run {
    /// The filter's output at every IMU epoch from the first to the last GNSS epoch.
    pub output: Vec<Output>,
    /// The RTS-smoothed output at the same epochs, if [`RunConfig::smooth`].
    pub smoothed: Option<Vec<Output>>,
    /// The update counts.
    pub counts: Counts,
    /// The time of the heading alignment (s), if it happened.
    pub aligned_at: Option<f64>,
    /// The final nominal state.
    pub last: Nominal,
    /// What looked wrong, each with its evidence: a body frame far from level at rest (a
    /// wrong IMU-to-body rotation), GNSS innovations inconsistent over whole windows (a wrong
    /// rotation, lever arm or time offset), the heading away from the course in motion, runs of
    /// rejected fixes, gaps in the IMU's time stamps.
    pub warnings: Vec<String>,
    /// The mean NIS of the GNSS position updates per [`RunConfig::consistency_window`] after
    /// the heading alignment: (window start, mean NIS, fixes), over the fixes fused or gated
    /// (not the withheld ones).
    pub nis_windows: Vec<(f64, f64, usize)>,
    /// The median of yaw − GNSS course (rad) over the epochs after the alignment whose course
    /// is known to 2°, and their number; NaN without any.
    pub yaw_minus_course: (f64, usize),
    /// The lever arm from the accelerations ([`lever_arm_from_accelerations`], from 10 s after
    /// the alignment, outside the outages), if the data give one.
    pub lever_from_data: Option<LeverFromData>,
}

/// Errors of a run: bad data, or a numerical failure of the filter.
#[derive(Debug, Clone, PartialEq)]
pub enum RunError {
    /// Too few samples, no GNSS before the IMU starts, …
    Data(String),
    /// The filter failed.
    Filter(estimator_core::Error),
}

impl fmt::Display for RunError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            RunError::Data(m) => write!(f, "data: {m}"),
            RunError::Filter(e) => write!(f, "filter: {e}"),
        }
    }
}

impl std::error::Error for RunError {}

impl From<estimator_core::Error> for RunError {
    fn from(e: estimator_core::Error) -> Self {
        RunError::Filter(e)
    }
}

/// The record of one predict step for the smoother: C_k and the correction injected at the
/// epoch it leads to.
struct SmootherStep {
    C: SMatrix<f64, 15, 15>,
    correction: SVector<f64, 15>,
}

/// The filter and what the smoother needs of it.
struct Filter<'a> {
    ins: Ins,
    cfg: &'a RunConfig,
    gate: Option<Gate>,
    steps: Vec<SmootherStep>,
    counts: Counts,
    rejected_in_row: usize,
    /// The filter's time (s).
    t: f64,
    /// (time, the sum of the INS velocity changes of all predict steps up to it), over the
    /// last [`RunConfig::velocity_lag`] and a little more.
    dv: std::collections::VecDeque<(f64, Vector3<f64>)>,
    /// (time, NIS) of every GNSS position fused or gated.
    nis: Vec<(f64, f64)>,
    /// … and of every GNSS velocity.
    nis_velocity: Vec<(f64, f64)>,
    /// Whether the heading is known (given, or aligned).
    aligned: bool,

    /// The longest run of rejected positions: (length, time of its first), and the current
    /// run's start.
    longest_rejected: (usize, f64),
    run_start: f64,
}

impl Filter<'_> {
    fn predict(&mut self, f: &Vector3<f64>, w: &Vector3<f64>, dt: f64) -> Result<(), RunError> {
        let v0 = self.ins.nominal().v;
        self.step(f, w, dt)?;
        self.t += dt;
        if self.cfg.velocity_lag > 0.0 {
            let sum = self.dv.back().map_or(Vector3::zeros(), |b| b.1);
            let dv = self.ins.nominal().v - v0;
            self.dv.push_back((self.t, sum + dv));
            while self
                .dv
                .get(1)
                .is_some_and(|d| d.0 < self.t - self.cfg.velocity_lag)
            {
                self.dv.pop_front();
            }
        }
        Ok(())
    }

    /// v̂(t) − v̂(t − lag) from the mechanisation (zero if the record is shorter than the lag:
    /// at the start, where the vehicle is at rest).
    fn motion_over_lag(&self) -> Vector3<f64> {
        let lag = self.cfg.velocity_lag;
        let (Some(first), Some(last)) = (self.dv.front(), self.dv.back()) else {
            return Vector3::zeros();
        };
        let t = self.t - lag;
        if lag <= 0.0 || t < first.0 {
            return Vector3::zeros();
        }
        let i = self.dv.partition_point(|d| d.0 <= t);
        let at = match (i.checked_sub(1).map(|j| self.dv[j]), self.dv.get(i)) {
            (Some(a), Some(b)) if b.0 > a.0 => a.1 + (b.1 - a.1) * ((t - a.0) / (b.0 - a.0)),
            (Some(a), _) => a.1,
            (None, _) => first.1,
        };
        last.1 - at
    }

    fn step(&mut self, f: &Vector3<f64>, w: &Vector3<f64>, dt: f64) -> Result<(), RunError> {
        if self.cfg.smooth {
            // ANCHOR: real_gnss_ins_smoother_step
            let params = self.ins.step_params(f, dt)?;
            let F = error_state::Step
                .transition(&SVector::zeros(), &SVector::zeros(), &params)
                .F;
            let P = *self.ins.covariance();
            self.ins.predict(f, w, dt)?;
            let Pm = *self.ins.covariance();
            let chol = Cholesky::new(Pm).ok_or(estimator_core::Error::NumericalFailure {
                what: "predicted covariance for the smoother",
            })?;
            let C = chol.solve(&(F * P)).transpose();
            self.steps.push(SmootherStep {
                C,
                correction: SVector::zeros(),
            });
            // ANCHOR_END: real_gnss_ins_smoother_step
        } else {
            self.ins.predict(f, w, dt)?;
        }
        Ok(())
    }

    /// Adds the correction the last update injected (the nominal state's change, in error
    /// coordinates) to the current epoch's record.
    fn note(&mut self, before: &Nominal) {
        if let Some(step) = self.steps.last_mut() {
            step.correction += difference(before, self.ins.nominal());
        }
    }

    fn gnss(&mut self, g: &GnssEpoch) -> Result<(), RunError> {
        let before = *self.ins.nominal();
        let lever = self.cfg.lever;
        // ANCHOR: real_gnss_ins_gnss
        let st = g.velocity.norm() * self.cfg.timing_sigma;
        let mut Rp = g.position_covariance() + Matrix3::identity() * (st * st);
        // Before the heading is known the lever arm points anywhere in the horizontal: its
        // length is added to the σ, and the gate waits for the alignment.
        let gate = if self.aligned {
            self.gate.as_ref()
        } else {
            let l2 = lever.xy().norm_squared();
            Rp[(0, 0)] += l2;
            Rp[(1, 1)] += l2;
            None
        };
        let r = self.ins.update_position(&g.lla, &Rp, &lever, gate)?;
        self.nis.push((g.t, r.innovation().nis));
        if r.is_accepted() {
            self.counts.position += 1;
        } else {
            self.counts.position_rejected += 1;
            if self.rejected_in_row == 0 {
                self.run_start = g.t;
            }
            self.rejected_in_row += 1;
            if self.rejected_in_row > self.longest_rejected.0 {
                self.longest_rejected = (self.rejected_in_row, self.run_start);
            }
            if self.rejected_in_row > self.cfg.gate_lockout {
                // The only absolute sensor must not be locked out: fuse it ungated.
                self.ins.update_position(&g.lla, &Rp, &lever, None)?;
                self.counts.position_forced += 1;
                self.rejected_in_row = 0;
            }
        }
        if r.is_accepted() {
            self.rejected_in_row = 0;
        }
        if self.cfg.velocity {
            let z = g.velocity + self.motion_over_lag();

            let r = self.ins.update_velocity(
                &z,
                &g.velocity_covariance(),
                &lever,
                self.gate.as_ref(),
            )?;
            self.nis_velocity.push((g.t, r.innovation().nis));

            if r.is_accepted() {
                self.counts.velocity += 1;
            } else {
                self.counts.velocity_rejected += 1;
            }
        }
        self.note(&before);
        // ANCHOR_END: real_gnss_ins_gnss
        Ok(())
    }
}

/// The nominal state `after` minus `before` in the error state's coordinates.
fn difference(before: &Nominal, after: &Nominal) -> SVector<f64, 15> {
    before.error_to(after)
}

/// The nominal state `n` corrected by the error `e`.
fn corrected(n: &Nominal, e: &SVector<f64, 15>) -> Nominal {
    let lla = n.displaced(&e.fixed_rows::<3>(0).into_owned());
    Nominal {
        lat: lla.x,
        lon: lla.y,
        h: lla.z,
        v: n.v + e.fixed_rows::<3>(3),
        q: UnitQuaternion::from_scaled_axis(e.fixed_rows::<3>(6).into_owned()) * n.q,
        ba: n.ba + e.fixed_rows::<3>(9),
        bg: n.bg + e.fixed_rows::<3>(12),
    }
}

fn output_of(
    n: &Nominal,
    w: &Vector3<f64>,
    lever: &Vector3<f64>,
    t: f64,
    P: Option<&SMatrix<f64, 15, 15>>,
) -> Output {
    let (lla, velocity) = n.antenna(lever, w, Switches::ALL);
    let (r, p, y) = n.q.euler_angles();
    let sd = |i: usize| Vector3::from_fn(|k, _| P.map_or(f64::NAN, |P| P[(i + k, i + k)].sqrt()));
    Output {
        t,
        lla,
        velocity,
        attitude: Vector3::new(r, p, y),
        sigma_position: sd(0),
        sigma_velocity: sd(3),
        sigma_attitude: sd(6),
    }
}

/// Runs the loosely coupled filter over a log.
///
/// - The IMU time is `t_gps_s` + [`RunConfig::time_offset`]; samples are rotated to the body
///   frame by [`RunConfig::c_bi`]; a sample is held over the interval to the next one, whatever
///   its length (irregular sampling); IMU samples before the first GNSS epoch are skipped.
/// - Alignment: roll and pitch by [`coarse_level`] from the mean of the first
///   `level_samples` (at rest), the gyro bias from their mean rate minus the Earth rate, the
///   position of the last GNSS epoch at or before the first IMU sample; the heading is the
///   given one ([`RunConfig::heading`]) or, unobservable at rest, starts at 0 with a large σ
///   and is set from the GNSS velocity ([`heading_from_velocity`]) at the first fixed epoch
///   whose course is known to [`RunConfig::align_course_sigma`], the position and velocity
///   restarted from that fix ([`Ins::reset_to_fix`]).
/// - GNSS: each epoch is fused at its own time (the IMU step is split there), position then
///   velocity, behind the gate; epochs in the outages are withheld.
/// - Output at every IMU epoch (after the updates at or before it) from the first to the last
///   GNSS epoch.
pub fn run(imu: &[ImuSample], gnss: &[GnssEpoch], cfg: &RunConfig) -> Result<Run, RunError> {
    let n_level = cfg.level_samples.max(1);
    let t_ref = imu.first().map_or(0.0, |s| s.t);
    let t_imu = |s: &ImuSample| s.t + cfg.time_offset + cfg.time_drift * (s.t - t_ref);
    let skip = gnss
        .first()
        .map_or(0, |g| imu.partition_point(|s| t_imu(s) < g.t));
    let imu = &imu[skip..];
    if imu.len() < n_level + 2 || gnss.is_empty() {
        return Err(RunError::Data(format!(
            "{} IMU samples from the first GNSS epoch on and {} GNSS epochs: too few (levelling \
             takes {n_level})",
            imu.len(),
            gnss.len()
        )));
    }
    let mut warnings = Vec::new();
    let C_bi = cfg.c_bi;
    let body = |s: &ImuSample| (C_bi * s.f, C_bi * s.w);
    let t0 = t_imu(&imu[0]);
    let i_start = gnss.partition_point(|g| g.t <= t0);
    let Some(g0) = i_start.checked_sub(1).map(|i| &gnss[i]) else {
        return Err(RunError::Data(
            "no GNSS epoch at or before the first IMU sample".into(),
        ));
    };
    // Coarse levelling.
    let (mut f_mean, mut w_mean) = (Vector3::zeros(), Vector3::zeros());
    for s in &imu[..n_level] {
        let (f, w) = body(s);
        f_mean += f;
        w_mean += w;
    }
    f_mean /= n_level as f64;
    w_mean /= n_level as f64;
    let f_sd = (imu[..n_level]
        .iter()
        .map(|s| (body(s).0 - f_mean).norm_squared())
        .sum::<f64>()
        / (3 * n_level.max(2) - 3) as f64)
        .sqrt();
    let (roll, pitch) = coarse_level(&f_mean);
    let level_span = (
        t_imu(&imu[0]) - gnss[0].t,
        t_imu(&imu[n_level - 1]) - gnss[0].t,
    );
    if roll.abs() > 30f64.to_radians() || pitch.abs() > 30f64.to_radians() {
        warnings.push(format!(
            "the IMU-to-body rotation looks wrong: levelling on the samples at {:.2}–{:.2} s \
             puts the body frame at roll {:.1}°, pitch {:.1}° (mean specific force in body axes \
             ({:.2}, {:.2}, {:.2}) m/s²; a body frame forward-right-down at rest reads about \
             (0, 0, −9.8)); check [imu] to_body_euler_deg",
            level_span.0,
            level_span.1,
            roll.to_degrees(),
            pitch.to_degrees(),
            f_mean.x,
            f_mean.y,
            f_mean.z
        ));
    }
    if f_sd > 0.5 {
        warnings.push(format!(
            "not at rest while levelling: the specific force over the samples at {:.2}–{:.2} s \
             varies by {f_sd:.2} m/s² per axis (RMS; at rest a few 0.1 m/s² of vibration), so \
             the initial roll, pitch and gyro bias are off; start the log at rest or set \
             [init] level_samples smaller",
            level_span.0, level_span.1
        ));
    }
    let yaw0 = cfg.heading.unwrap_or(0.0);
    let q = UnitQuaternion::from_euler_angles(roll, pitch, yaw0);
    let earth_b = q.inverse() * error_state::earth_rate(g0.lla.x);
    let start = Nominal {
        q,
        bg: w_mean - earth_b,
        ..Nominal::at_rest(g0.lla.x, g0.lla.y, g0.lla.z)
    };
    let [sp, sv, st, sh, sa, sg] = cfg.initial;
    let sh = if cfg.heading.is_some() {
        st.max(cfg.align_sigma)
    } else {
        sh
    };
    let mut sig = Ins::initial_sigmas(sp, sv, st, sh, sa, sg);
    sig[2] = 2.0 * sp;
    let ins = Ins::new(start, sig, cfg.noise, Switches::ALL)?;
    let gate = cfg.gate.map(Gate::new).transpose()?;
    let mut filt = Filter {
        ins,
        cfg,
        gate,
        steps: Vec::new(),
        counts: Counts::default(),
        rejected_in_row: 0,
        t: t0,
        dv: std::collections::VecDeque::new(),
        nis: Vec::new(),
        nis_velocity: Vec::new(),
        aligned: cfg.heading.is_some(),
        longest_rejected: (0, f64::NAN),
        run_start: f64::NAN,
    };
    if cfg.smooth {
        filt.steps.reserve(imu.len() + gnss.len());
    }
    let t_end = gnss[gnss.len() - 1].t;
    let withheld = |t: f64| cfg.outages.iter().any(|o| o.t_a < t && t < o.t_b);
    let mut out: Vec<Output> = Vec::with_capacity(imu.len());
    // Per output: (the filter's nominal state, its body rate, the number of predict steps).
    let mut record: Vec<(Nominal, Vector3<f64>, usize)> = Vec::new();
    let mut next_gnss = i_start;
    let lever = cfg.lever;
    let mut aligned_at = cfg.heading.map(|_| gnss[i_start - 1].t);
    let mut at_rest = 0usize;
    // (yaw − course) at the epochs after the alignment whose course is known to 2°.
    let mut yaw_course: Vec<f64> = Vec::new();
    let g_local = error_state::gravity(g0.lla.x, g0.lla.z);
    let emit = |filt: &Filter, t: f64, out: &mut Vec<Output>, rec: &mut Vec<_>| {
        let n = *filt.ins.nominal();
        let w = filt.ins.body_rate();
        out.push(output_of(
            &n,
            &w,
            &cfg.lever,
            t,
            Some(filt.ins.covariance()),
        ));
        if cfg.smooth {
            rec.push((n, w, filt.steps.len()));
        }
    };
    for k in 0..imu.len() - 1 {
        let (tk, tk1) = (t_imu(&imu[k]), t_imu(&imu[k + 1]));
        if tk > t_end {
            break;
        }
        if k == 0 {
            emit(&filt, tk, &mut out, &mut record);
        }
        let (f, w) = body(&imu[k]);
        let mut tc = tk;
        while next_gnss < gnss.len() && gnss[next_gnss].t <= tk1 {
            let g = &gnss[next_gnss];
            next_gnss += 1;
            if g.t - tc > 1e-9 {
                filt.predict(&f, &w, g.t - tc)?;
                tc = g.t;
            }
            let sv = (0.5 * (g.sdv.x * g.sdv.x + g.sdv.y * g.sdv.y)).sqrt();
            let course_sigma = sv.max(1e-3) / g.velocity.xy().norm();
            if withheld(g.t) {
                filt.counts.withheld += 1;
            } else if aligned_at.is_none() && g.q == 1 && course_sigma < cfg.align_course_sigma {
                // The course is observable: the heading from it, and the position and
                // velocity afresh from this fix (integrated along a wrong heading before).
                let psi = heading_from_velocity(&g.velocity);
                filt.ins
                    .set_heading(psi, cfg.align_sigma.max(course_sigma))?;
                let fix = crate::strapdown::Fix {
                    lla: g.lla,
                    velocity: g.velocity,
                    position_std: g.sd,
                    velocity_std: sv,
                };
                filt.ins.reset_to_fix(&fix, &lever)?;
                aligned_at = Some(g.t);
                filt.aligned = true;
            } else {
                filt.gnss(g)?;
                if aligned_at.is_some() && course_sigma < 2f64.to_radians() {
                    let yaw = filt.ins.nominal().q.euler_angles().2;
                    yaw_course.push(crate::ahrs::wrap_angle(
                        yaw - heading_from_velocity(&g.velocity),
                    ));
                }
            }
        }
        if tk1 - tc > 1e-9 {
            filt.predict(&f, &w, tk1 - tc)?;
        }
        // Constraints with the sample at the new epoch.
        let (f1, w1) = body(&imu[k + 1]);
        let wc = w1 - filt.ins.nominal().bg;
        if let Some(z) = &cfg.zupt {
            let still = (f1.norm() - g_local).abs() < z.accel && wc.norm() < z.rate;
            at_rest = if still { at_rest + 1 } else { 0 };
            if at_rest >= z.window && (at_rest - z.window).is_multiple_of(z.every.max(1)) {
                let before = *filt.ins.nominal();
                let Rv = Matrix3::identity() * z.velocity_sigma.powi(2);
                filt.ins
                    .update_velocity(&Vector3::zeros(), &Rv, &Vector3::zeros(), None)?;
                let n = *filt.ins.nominal();
                let earth = n.q.inverse() * error_state::earth_rate(n.lat);
                let zr = w1 - n.bg - earth;
                let Rr = Matrix3::identity() * z.rate_sigma.powi(2);
                filt.ins
                    .update_with(&constraints::ZeroRate, &zr, &(), &Rr, None)?;
                filt.note(&before);
                filt.counts.zupt += 1;
            }
        }
        // ANCHOR: real_gnss_ins_nhc
        if let Some(c) = &cfg.nhc {
            if aligned_at.is_some() && (k + 1).is_multiple_of(c.every.max(1)) {
                let before = *filt.ins.nominal();
                let n = *filt.ins.nominal();
                let s = c.sigma + c.per_rate * wc.norm();
                let params = constraints::NhcParams {
                    ct: n.rotation().transpose(),
                    v: n.v,
                };
                let R = Matrix2::identity() * s * s;
                filt.ins
                    .update_with(&constraints::Nhc, &Vector2::zeros(), &params, &R, None)?;
                filt.note(&before);
                filt.counts.nhc += 1;
            }
        }
        // ANCHOR_END: real_gnss_ins_nhc
        if tk1 <= t_end {
            emit(&filt, tk1, &mut out, &mut record);
        }
    }
    // ANCHOR: real_gnss_ins_smoother
    let smoothed = cfg.smooth.then(|| {
        // Backward pass over the predict steps; e is the smoothed error after step j.
        let mut e_at = vec![SVector::<f64, 15>::zeros(); filt.steps.len() + 1];
        for j in (0..filt.steps.len()).rev() {
            let s = &filt.steps[j];
            e_at[j] = s.C * (s.correction + e_at[j + 1]);
        }
        record
            .iter()
            .zip(&out)
            .map(|((n, w, j), o)| output_of(&corrected(n, &e_at[*j]), w, &cfg.lever, o.t, None))
            .collect()
    });
    // ANCHOR_END: real_gnss_ins_smoother
    // What looked wrong.
    let t_first = gnss[0].t;
    let window = cfg.consistency_window;
    let windows_of = |log: &[(f64, f64)]| {
        let mut windows: Vec<(f64, f64, usize)> = Vec::new();
        let Some(a) = aligned_at.filter(|_| window > 0.0) else {
            return windows;
        };
        let mut w0 = a;
        let mut acc = (0.0, 0usize);
        for &(t, nis) in log.iter().filter(|(t, _)| *t > a) {
            while t >= w0 + window {
                if acc.1 > 0 {
                    windows.push((w0, acc.0 / acc.1 as f64, acc.1));
                }
                acc = (0.0, 0);
                w0 += window;
            }
            acc.0 += nis;
            acc.1 += 1;
        }
        if acc.1 >= 10 {
            windows.push((w0, acc.0 / acc.1 as f64, acc.1));
        }
        windows
    };
    // The mean of n χ²(3) values is χ²(3n)/n: its 99.9 % quantile.
    let bound =
        |n: usize| estimator_core::chi2::quantile(3 * n, 0.999).map_or(f64::NAN, |q| q / n as f64);
    let nis_windows = windows_of(&filt.nis);
    for (what, windows) in [
        ("positions", &nis_windows),
        ("velocities", &windows_of(&filt.nis_velocity)),
    ] {
        let outside: Vec<&(f64, f64, usize)> =
            windows.iter().filter(|(_, m, n)| *m > bound(*n)).collect();
        let total: usize = windows.iter().map(|w| w.2).sum();
        let pooled = windows.iter().map(|w| w.1 * w.2 as f64).sum::<f64>() / total.max(1) as f64;
        if !windows.is_empty() && outside.len() * 4 > windows.len() && pooled > bound(total) {
            let worst = outside
                .iter()
                .max_by(|a, b| a.1.total_cmp(&b.1))
                .expect("not empty");
            warnings.push(format!(
                "the GNSS {what} do not fit the inertial solution: their mean NIS is {pooled:.2} \
                 over the {total} after the alignment (99.9 % bound {:.2}, 3 degrees of \
                 freedom), and above its bound (about {:.2}) in {} of {} windows of {window} s, \
                 first at {:.1} s, worst {:.1} at {:.1} s; a wrong IMU-to-body rotation, lever \
                 arm or time offset does this, and so do GNSS σ far too small",
                bound(total),
                bound(worst.2),
                outside.len(),
                windows.len(),
                outside[0].0 - t_first,
                worst.1,
                worst.0 - t_first
            ));
        }
    }
    let samples: Vec<(f64, Vector3<f64>, Vector3<f64>)> = imu
        .iter()
        .map(|s| {
            let (f, w) = body(s);
            (t_imu(s), f, w)
        })
        .collect();
    let attitude = |t: f64| {
        let j = out.partition_point(|o| o.t < t);
        let o = out.get(j.min(out.len().saturating_sub(1)))?;
        let a = o.attitude;
        Some(euler_to_ctm(a.x, a.y, a.z).transpose())
    };
    let lever_from_data = aligned_at.and_then(|a| {
        lever_arm_from_accelerations(&samples, &attitude, gnss, &cfg.outages, a + 10.0)
    });
    if let Some(l) = &lever_from_data {
        let off = l.lever - cfg.lever;
        // 5 σ on an axis: with a right lever arm, about one log in a million warns.
        if (0..3).any(|i| off[i].abs() > 5.0 * l.sigma[i]) {
            warnings.push(format!(
                "the lever arm looks wrong: the antenna's accelerations over {} GNSS epochs put \
                 it at {l} from the IMU (forward, right, down), not at the ({:+.3}, {:+.3}, \
                 {:+.3}) m of [gnss] lever_arm_m (with the time offset estimated, an arm wrong \
                 along the forward axis moves the offset instead: give time_offset_s to check \
                 it)",
                l.epochs, cfg.lever.x, cfg.lever.y, cfg.lever.z
            ));
        }
    }
    let yaw_minus_course = (percentile(&yaw_course, 50.0), yaw_course.len());
    if yaw_course.len() >= 20 && yaw_minus_course.0.abs() > 5f64.to_radians() {
        warnings.push(format!(
            "the body's forward axis is not along the direction of travel: the median of yaw − \
             GNSS course is {:+.1}° over {} epochs in motion after the alignment; a wrong yaw in \
             the IMU-to-body rotation does this (a vehicle or walker moves forward)",
            yaw_minus_course.0.to_degrees(),
            yaw_minus_course.1
        ));
    }
    if filt.longest_rejected.0 >= 5 {
        warnings.push(format!(
            "{} GNSS positions rejected by the gate ({} fused anyway after {} in a row); the \
             longest run is {} from {:.2} s",
            filt.counts.position_rejected,
            filt.counts.position_forced,
            cfg.gate_lockout.saturating_add(1),
            filt.longest_rejected.0,
            filt.longest_rejected.1 - t_first
        ));
    }
    if aligned_at.is_none() {
        warnings.push(format!(
            "the heading was never aligned: no fixed GNSS epoch had its course known to {:.1}°; \
             the heading stayed at its initial guess (give [init] heading_deg if it is known)",
            cfg.align_course_sigma.to_degrees()
        ));
    }
    let dt_med = median_interval(imu);
    let gaps: Vec<usize> = (1..imu.len())
        .filter(|&k| imu[k].t - imu[k - 1].t > 5.0 * dt_med)
        .collect();
    if let Some(&k) = gaps.first() {
        warnings.push(format!(
            "{} gaps in the IMU time stamps longer than 5 × the median interval {:.4} s; the \
             first {:.3} s long at {:.3} s (the sample before it is held over the gap)",
            gaps.len(),
            dt_med,
            imu[k].t - imu[k - 1].t,
            t_imu(&imu[k - 1]) - t_first
        ));
    }
    Ok(Run {
        output: out,
        smoothed,
        counts: filt.counts,
        aligned_at,
        last: *filt.ins.nominal(),
        warnings,
        nis_windows,
        yaw_minus_course,
        lever_from_data,
    })
}

/// WGS84 geodetic (rad, rad, m) to ECEF (m).
pub fn lla_to_ecef(lla: &Vector3<f64>) -> Vector3<f64> {
    let (a, e2) = (error_state::A, error_state::E2);
    let (sl, cl) = lla.x.sin_cos();
    let (so, co) = lla.y.sin_cos();
    let rn = a / (1.0 - e2 * sl * sl).sqrt();
    Vector3::new(
        (rn + lla.z) * cl * co,
        (rn + lla.z) * cl * so,
        (rn * (1.0 - e2) + lla.z) * sl,
    )
}

/// Local NED coordinates about a fixed origin (the README's evaluation frame: ECEF offsets
/// rotated at the origin's latitude and longitude).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LocalNed {
    origin: Vector3<f64>,
    R: Matrix3<f64>,
}

impl LocalNed {
    /// The frame about `lla`.
    pub fn new(lla: &Vector3<f64>) -> LocalNed {
        let (sl, cl) = lla.x.sin_cos();
        let (so, co) = lla.y.sin_cos();
        LocalNed {
            origin: lla_to_ecef(lla),
            R: Matrix3::new(
                -sl * co,
                -sl * so,
                cl,
                -so,
                co,
                0.0,
                -cl * co,
                -cl * so,
                -sl,
            ),
        }
    }

    /// The NED coordinates (m) of `lla`.
    pub fn ned(&self, lla: &Vector3<f64>) -> Vector3<f64> {
        self.R * (lla_to_ecef(lla) - self.origin)
    }
}

/// numpy's default (linear) percentile `p` (0–100) of `values`; NaN if empty.
pub fn percentile(values: &[f64], p: f64) -> f64 {
    if values.is_empty() {
        return f64::NAN;
    }
    let mut v = values.to_vec();
    v.sort_by(f64::total_cmp);
    let pos = p / 100.0 * (v.len() - 1) as f64;
    let lo = pos.floor() as usize;
    let hi = (lo + 1).min(v.len() - 1);
    v[lo] + (v[hi] - v[lo]) * (pos - lo as f64)
}

/// The errors at the end of one outage.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OutageError {
    /// The outage.
    pub outage: Outage,
    /// The end-of-outage epoch: the last output epoch before `t_b`.
    pub end_t: f64,
    /// Its error, fused − GNSS, NED (m).
    pub end: Vector3<f64>,
    /// Its horizontal error (m).
    pub end_horizontal: f64,
    /// The largest horizontal error over the outage epochs (m).
    pub max_horizontal: f64,
    /// The largest vertical error over the outage epochs (m).
    pub max_vertical: f64,
}

/// The README's evaluation of an output.
#[derive(Debug, Clone, PartialEq)]
pub struct Evaluation {
    /// Per outage.
    pub outages: Vec<OutageError>,
    /// Mean end-of-outage horizontal error (m; NaN without outages).
    pub mean_end_horizontal: f64,
    /// Mean end-of-outage vertical error (m).
    pub mean_end_vertical: f64,
    /// 95th percentile of |error| N, E, D over all evaluated epochs (m).
    pub p95_all: Vector3<f64>,
    /// … over the outage epochs (NaN without outages).
    pub p95_outage: Vector3<f64>,
    /// … over the other epochs.
    pub p95_rest: Vector3<f64>,
    /// The number of evaluated epochs.
    pub epochs: usize,
}

impl Evaluation {
    /// The largest end-of-outage horizontal error (m); NaN without outages.
    pub fn max_end_horizontal(&self) -> f64 {
        self.outages
            .iter()
            .map(|o| o.end_horizontal)
            .fold(f64::NAN, f64::max)
    }

    /// The outages as a text table, times in s after `t0` (its start t_a, end t_b and the
    /// epoch scored), errors in m, and a last line with the mean and max; empty without
    /// outages.
    pub fn outage_table(&self, t0: f64) -> String {
        use std::fmt::Write;
        let mut s = String::new();
        if self.outages.is_empty() {
            return s;
        }
        s.push_str("   #   start     end  scored      dN      dE      dD   horiz  max-h  max-v\n");
        for (i, o) in self.outages.iter().enumerate() {
            let _ = writeln!(
                s,
                "  {:2} {:7.2} {:7.2} {:7.2} {:7.2} {:7.2} {:7.2} {:7.2} {:6.2} {:6.2}",
                i + 1,
                o.outage.t_a - t0,
                o.outage.t_b - t0,
                o.end_t - t0,
                o.end.x,
                o.end.y,
                o.end.z,
                o.end_horizontal,
                o.max_horizontal,
                o.max_vertical
            );
        }
        let _ = writeln!(
            s,
            "  end-of-outage horizontal mean {:.3} m, max {:.3} m; vertical mean {:.3} m",
            self.mean_end_horizontal,
            self.max_end_horizontal(),
            self.mean_end_vertical
        );
        s
    }
}

/// Evaluates `output` as the README does: truth is the GNSS solution (all epochs, also the
/// withheld ones) in NED about the first GNSS epoch, interpolated linearly to each output
/// epoch (epochs outside the GNSS span are dropped); outage epochs have t_a < t < t_b.
pub fn evaluate(output: &[Output], gnss: &[GnssEpoch], outages: &[Outage]) -> Evaluation {
    let Some(first) = gnss.first() else {
        return Evaluation {
            outages: Vec::new(),
            mean_end_horizontal: f64::NAN,
            mean_end_vertical: f64::NAN,
            p95_all: Vector3::repeat(f64::NAN),
            p95_outage: Vector3::repeat(f64::NAN),
            p95_rest: Vector3::repeat(f64::NAN),
            epochs: 0,
        };
    };
    let frame = LocalNed::new(&first.lla);
    let truth: Vec<Vector3<f64>> = gnss.iter().map(|g| frame.ned(&g.lla)).collect();
    let mut errors: Vec<(f64, Vector3<f64>)> = Vec::with_capacity(output.len());
    for o in output {
        let i = gnss.partition_point(|g| g.t <= o.t);
        if i == 0 || (i == gnss.len() && o.t > gnss[i - 1].t) {
            continue;
        }
        let x = if i == gnss.len() {
            truth[i - 1]
        } else {
            let s = (o.t - gnss[i - 1].t) / (gnss[i].t - gnss[i - 1].t);
            truth[i - 1] + (truth[i] - truth[i - 1]) * s
        };
        errors.push((o.t, frame.ned(&o.lla) - x));
    }
    let in_outage = |t: f64| outages.iter().any(|o| o.t_a < t && t < o.t_b);
    let mut per = Vec::new();
    for o in outages {
        let inside: Vec<&(f64, Vector3<f64>)> = errors
            .iter()
            .filter(|(t, _)| o.t_a < *t && *t < o.t_b)
            .collect();
        let Some(&&(end_t, end)) = inside.last() else {
            continue;
        };
        per.push(OutageError {
            outage: *o,
            end_t,
            end,
            end_horizontal: end.xy().norm(),
            max_horizontal: inside
                .iter()
                .map(|(_, e)| e.xy().norm())
                .fold(0.0, f64::max),
            max_vertical: inside.iter().map(|(_, e)| e.z.abs()).fold(0.0, f64::max),
        });
    }
    let p95 = |sel: &dyn Fn(f64) -> bool| {
        Vector3::from_fn(|a, _| {
            let v: Vec<f64> = errors
                .iter()
                .filter(|(t, _)| sel(*t))
                .map(|(_, e)| e[a].abs())
                .collect();
            percentile(&v, 95.0)
        })
    };
    let mean = |f: &dyn Fn(&OutageError) -> f64| {
        if per.is_empty() {
            f64::NAN
        } else {
            per.iter().map(f).sum::<f64>() / per.len() as f64
        }
    };
    Evaluation {
        mean_end_horizontal: mean(&|o| o.end_horizontal),
        mean_end_vertical: mean(&|o| o.end.z.abs()),
        p95_all: p95(&|_| true),
        p95_outage: p95(&in_outage),
        p95_rest: p95(&|t| !in_outage(t)),
        epochs: errors.len(),
        outages: per,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn euler_to_ctm_gives_the_readme_matrix() {
        // drive-0708's README: Euler_to_CTM(180°, −6.79°, 185.35°).
        let c = euler_to_ctm(
            180f64.to_radians(),
            (-6.79f64).to_radians(),
            185.35f64.to_radians(),
        );
        let readme = Matrix3::new(
            -0.988660, -0.092586, 0.118231, -0.093239, 0.995644, 0.000000, -0.117716, -0.011024,
            -0.992986,
        );
        assert!((c - readme).abs().max() < 1e-6, "{c}");
        assert_relative_eq!(
            euler_to_ctm(std::f64::consts::PI, 0.0, std::f64::consts::PI),
            Matrix3::from_diagonal(&Vector3::new(-1.0, 1.0, -1.0)),
            epsilon = 1e-15
        );
    }

    #[test]
    fn outage_windows_resolve_to_epochs() {
        let g = |t: f64| GnssEpoch {
            t,
            lla: Vector3::zeros(),
            q: 1,
            ns: 10,
            sd: Vector3::repeat(0.01),
            velocity: Vector3::zeros(),
            sdv: Vector3::repeat(0.05),
        };
        // 4 Hz from t0 = 1000.499 for 120 s.
        let gnss: Vec<GnssEpoch> = (0..480).map(|k| g(1000.499 + 0.25 * k as f64)).collect();
        let o = outages_from_windows(&gnss, &[(40.0, 55.0), (85.0, 100.0)]).unwrap();
        assert_eq!(o.len(), 2);
        assert!((o[0].t_a - 1000.499 - 39.75).abs() < 1e-9, "{o:?}");
        assert!((o[0].t_b - 1000.499 - 55.0).abs() < 1e-9, "{o:?}");
        assert_eq!((o[0].withheld, o[1].withheld), (60, 60));
        // A window between epochs, one past the end, an empty one, overlapping ones.
        assert!(outages_from_windows(&gnss, &[(10.1, 10.2)])
            .unwrap_err()
            .contains("holds no GNSS epoch"));
        assert!(outages_from_windows(&gnss, &[(110.0, 130.0)])
            .unwrap_err()
            .contains("before and after"));
        assert!(outages_from_windows(&gnss, &[(5.0, 5.0)])
            .unwrap_err()
            .contains("after the start"));
        assert!(outages_from_windows(&gnss, &[(10.0, 20.0), (19.0, 30.0)])
            .unwrap_err()
            .contains("overlaps"));
    }

    #[test]
    fn gps_time_of_the_first_epoch() {
        // README: the first GNSS epoch 2025-07-08 19:34:18.499 is t_gps_s 1436038458.499, and
        // week 2374, TOW 243261.854 s is t 1436038461.854.
        let t = parse_date_time("x", 1, "2025/07/08", "19:34:18.499").unwrap();
        assert_relative_eq!(t, 1436038458.499, epsilon = 1e-6);
        assert_relative_eq!(2374.0 * 604800.0 + 243261.854, 1436038461.854);
        assert_eq!(days_since_gps_epoch(1980, 1, 6), 0);
    }

    #[test]
    fn readers_name_file_line_and_column() {
        let h = IMU_HEADER;
        let e = parse_imu(&format!("{h}\n1,2,3,4,5,6,7\n2,2,3,x,5,6,7\n"), "imu.csv").unwrap_err();
        assert_eq!((e.file.as_str(), e.line, e.column), ("imu.csv", 3, 4));
        assert!(e.to_string().starts_with("imu.csv:3:4: "), "{e}");
        let e = parse_imu(&format!("{h}\n1,2,3,4,5,6\n"), "imu.csv").unwrap_err();
        assert_eq!((e.line, e.column), (2, 7));
        let e = parse_imu(&format!("{h}\n1,2,3,4,5,6,7\n1,2,3,4,5,6,7\n"), "f").unwrap_err();
        assert_eq!((e.line, e.column), (3, 1));
        let e = parse_imu("t,a\n", "f").unwrap_err();
        assert_eq!((e.line, e.column), (1, 0));
        let e = parse_imu(&format!("{h}\n1,2,3,4,5,6,inf\n"), "f").unwrap_err();
        assert_eq!((e.line, e.column), (2, 7));
        let e = parse_pos("% c\n2025/07/08 19:34:18.499 40 -105 1601 1\n", "p").unwrap_err();
        assert_eq!((e.line, e.column), (2, 7));
        let e = parse_pos("2025/13/08 19:34:18.499\n", "p").unwrap_err();
        assert_eq!((e.line, e.column), (1, 1));
        let e = parse_pos("2025/07/08\n", "p").unwrap_err();
        assert_eq!((e.line, e.column), (1, 2));
    }

    #[test]
    fn percentile_is_numpys_linear() {
        // numpy.percentile([1, 2, 3, 4], 95) = 3.85.
        assert_relative_eq!(
            percentile(&[4.0, 1.0, 3.0, 2.0], 95.0),
            3.85,
            epsilon = 1e-12
        );
        assert_relative_eq!(percentile(&[7.0], 95.0), 7.0);
    }

    #[test]
    fn local_ned_of_a_displaced_point() {
        let o = Vector3::new(0.7, -1.8, 1600.0);
        let frame = LocalNed::new(&o);
        let n = Nominal::at_rest(o.x, o.y, o.z);
        let d = Vector3::new(30.0, -20.0, 5.0);
        assert!((frame.ned(&n.displaced(&d)) - d).norm() < 1e-3);
    }

    /// A car on a circle of radius `r` at speed `u` (clockwise seen from above, i.e. turning
    /// right), from north: NED position and velocity at t, and the yaw rate u / r.
    fn circle(t: f64, r: f64, u: f64) -> (Vector3<f64>, Vector3<f64>) {
        let a = u / r * t;
        (
            Vector3::new(r * a.sin(), r * (1.0 - a.cos()), 0.0),
            Vector3::new(u * a.cos(), u * a.sin(), 0.0),
        )
    }

    fn epoch(origin: &Nominal, t: f64, ned: Vector3<f64>, v: Vector3<f64>) -> GnssEpoch {
        GnssEpoch {
            t,
            lla: origin.displaced(&ned),
            q: 1,
            ns: 20,
            sd: Vector3::repeat(0.01),
            velocity: v,
            sdv: Vector3::repeat(0.05),
        }
    }

    #[test]
    fn velocity_lag_of_a_delayed_velocity() {
        // 4 Hz epochs on a speed-varying path whose velocity is tagged 0.1 s late.
        let origin = Nominal::at_rest(0.7, -1.8, 1600.0);
        let path = |t: f64| circle(t + 0.3 * (0.4 * t).sin(), 30.0, 8.0);
        let speed = |t: f64| 1.0 + 0.12 * (0.4 * t).cos();
        let gnss: Vec<GnssEpoch> = (0..400)
            .map(|k| {
                let t = 0.25 * k as f64;
                let (p, _) = path(t);
                let (_, v) = path(t - 0.1);
                epoch(&origin, t, p, v * speed(t - 0.1))
            })
            .collect();
        let lag = velocity_lag(&gnss, 0.5, 0.01).unwrap();
        assert!((lag - 0.1).abs() < 0.01, "{lag}");
        // No lag: the minimum at the grid's edge, so no estimate.
        let prompt: Vec<GnssEpoch> = (0..400)
            .map(|k| {
                let t = 0.25 * k as f64;
                let (p, _) = path(t);
                let (_, v) = path(t);
                epoch(&origin, t, p, v * speed(t))
            })
            .collect();
        let none = velocity_lag(&prompt, 0.5, 0.01);
        assert!(none.is_none_or(|l| l < 0.01), "{none:?}");
        assert_eq!(velocity_lag(&gnss[..4], 0.5, 0.01), None);
    }

    #[test]
    fn lever_arm_from_accelerations_of_a_turning_car() {
        // A car weaving (ψ(t), up to 0.6 rad/s) at a varying speed s(t), level; the IMU's samples are exact (held
        // over each 10 ms, so taken at its middle), the antenna l from the IMU.
        let origin = Nominal::at_rest(0.7, -1.8, 1600.0);
        let l = Vector3::new(0.7, -0.4, 0.0);
        let psi = |t: f64| 1.2 * (0.5 * t).sin() + 0.3 * (0.11 * t).sin();
        let dpsi = |t: f64| 0.6 * (0.5 * t).cos() + 0.033 * (0.11 * t).cos();
        let speed = |t: f64| 6.0 + 3.0 * (0.07 * t).sin();
        let dspeed = |t: f64| 0.21 * (0.07 * t).cos();
        let c_nb = |t: f64| euler_to_ctm(0.0, 0.0, psi(t)).transpose();
        let g = Vector3::new(0.0, 0.0, error_state::gravity(origin.lat, origin.h));
        let accel = |t: f64| {
            let (c, s) = (psi(t).cos(), psi(t).sin());
            Vector3::new(c, s, 0.0) * dspeed(t) + Vector3::new(-s, c, 0.0) * (speed(t) * dpsi(t))
        };
        let imu: Vec<(f64, Vector3<f64>, Vector3<f64>)> = (0..12_000)
            .map(|k| {
                let t = 0.01 * k as f64;
                let m = t + 0.005;
                (
                    t,
                    c_nb(m).transpose() * (accel(m) - g),
                    Vector3::new(0.0, 0.0, dpsi(m)),
                )
            })
            .collect();
        // The IMU's path integrated finely; the antenna at 4 Hz.
        let (mut p, mut gnss) = (Vector3::zeros(), Vec::new());
        let h = 0.0005;
        for k in 0..=240_000 {
            let t = k as f64 * h;
            if k % 500 == 0 {
                gnss.push(epoch(&origin, t, p + c_nb(t) * l, Vector3::zeros()));
            }
            let m = t + 0.5 * h;
            p += Vector3::new(psi(m).cos(), psi(m).sin(), 0.0) * (speed(m) * h);
        }
        let attitude = |t: f64| Some(c_nb(t));
        let e = lever_arm_from_accelerations(&imu, &attitude, &gnss, &[], 0.0).unwrap();
        assert!(e.epochs > 400, "{e:?}");
        for i in 0..2 {
            assert!((e.lever[i] - l[i]).abs() < 0.01, "{e:?}");
            // Observed: a σ far below the prior's 100 m (for 1 cm position noise).
            assert!(e.sigma[i] < 1.0, "{e:?}");
        }
        // Only yawing, the vertical arm is not observed: its σ is the prior's.
        assert!(e.sigma.z > 10.0, "{e:?}");
        // An outage over all of it leaves no epoch.
        let all = Outage {
            t_a: -1.0,
            t_b: 1e3,
            withheld: gnss.len(),
        };
        assert_eq!(
            lever_arm_from_accelerations(&imu, &attitude, &gnss, &[all], 0.0),
            None
        );
    }

    #[test]
    fn velocity_origin_tells_a_differenced_velocity_from_a_measured_one() {
        use rand::{Rng, SeedableRng};
        use rand_distr::StandardNormal;
        // 4 Hz epochs with 1 cm position noise on a speed-varying circle; the velocity either
        // the backward difference of the noisy positions, or the true velocity at the epoch
        // with its own 0.05 m/s noise (a Doppler velocity).
        let origin = Nominal::at_rest(0.7, -1.8, 1600.0);
        let path = |t: f64| circle(t + 0.3 * (0.4 * t).sin(), 30.0, 8.0);
        let speed = |t: f64| 1.0 + 0.12 * (0.4 * t).cos();
        let mut rng = rand::rngs::StdRng::seed_from_u64(11);
        let mut noise = |s: f64| {
            Vector3::from_fn(|i, _| {
                if i < 2 {
                    s * rng.sample::<f64, _>(StandardNormal)
                } else {
                    0.0
                }
            })
        };
        let truth: Vec<(f64, Vector3<f64>, Vector3<f64>)> = (0..400)
            .map(|k| {
                let t = 0.25 * k as f64;
                let (p, v) = path(t);
                (t, p + noise(0.01), v * speed(t) + noise(0.05))
            })
            .collect();
        let differenced: Vec<GnssEpoch> = (0..truth.len())
            .map(|k| {
                let (t, p, _) = truth[k];
                let v = if k == 0 {
                    Vector3::zeros()
                } else {
                    (p - truth[k - 1].1) / 0.25
                };
                epoch(&origin, t, p, v)
            })
            .collect();
        let measured: Vec<GnssEpoch> = truth
            .iter()
            .map(|&(t, p, v)| epoch(&origin, t, p, v))
            .collect();
        let d = velocity_origin(&differenced).unwrap();
        let m = velocity_origin(&measured).unwrap();
        assert!(d.rms_backward < 1e-3 && d.derived_from_positions(), "{d:?}");
        assert!(!m.derived_from_positions(), "{m:?}");
        // A measured velocity follows the central difference, to about its own noise and the
        // positions'.
        assert!(
            m.rms_central < m.rms_backward && m.rms_central < 0.1,
            "{m:?}"
        );
        assert!((d.rms_independent - m.rms_independent).abs() < 1e-12);
        assert_eq!(velocity_origin(&measured[..4]), None);
    }

    /// GNSS epochs every 0.25 s for `seconds` of a car at 8 m/s whose heading is `heading(t)`
    /// (its position integrated finely), about `origin`.
    fn weaving_car(
        origin: &Nominal,
        seconds: usize,
        heading: impl Fn(f64) -> f64,
    ) -> (Vec<GnssEpoch>, Vec<(f64, Vector3<f64>)>) {
        let mut p = Vector3::zeros();
        let mut ned = Vec::new();
        let h = 0.001;
        for k in 0..=seconds * 1000 {
            let t = k as f64 * h;
            if k % 250 == 0 {
                ned.push((t, p));
            }
            let psi = heading(t + 0.5 * h);
            p += Vector3::new(psi.cos(), psi.sin(), 0.0) * (8.0 * h);
        }
        let gnss = ned
            .iter()
            .map(|&(t, p)| epoch(origin, t, p, Vector3::zeros()))
            .collect();
        (gnss, ned)
    }

    #[test]
    fn imu_time_offset_recovers_a_shift() {
        // A car weaving (yaw rate 0.3 sin(0.5 t) rad/s) at 8 m/s; the IMU's body z is down
        // (c_bi = I) and its time stamps read 0.06 s early against `offset` = −0.1.
        let origin = Nominal::at_rest(0.7, -1.8, 1600.0);
        let rate = |t: f64| 0.3 * (0.5 * t).sin();
        let heading = |t: f64| 0.6 * (1.0 - (0.5 * t).cos());
        let (gnss, ned) = weaving_car(&origin, 60, heading);
        let (offset, truth) = (-0.1, -0.06);
        let imu: Vec<ImuSample> = (0..6000)
            .map(|k| {
                let t_gps = 0.01 * k as f64;
                ImuSample {
                    t: t_gps - offset - truth,
                    f: Vector3::zeros(),
                    w: Vector3::new(0.0, 0.0, rate(t_gps + 0.005)),
                }
            })
            .collect();
        let d = imu_time_offset(
            &imu,
            &gnss,
            &Matrix3::identity(),
            &Vector3::zeros(),
            offset,
            0.2,
            0.3,
            0.005,
        )
        .unwrap();
        assert!((d - truth).abs() < 0.005, "{d}");
        // Standing still: no course, no estimate.
        let still: Vec<GnssEpoch> = ned
            .iter()
            .map(|&(t, _)| epoch(&origin, t, Vector3::zeros(), Vector3::zeros()))
            .collect();
        assert_eq!(
            imu_time_offset(
                &imu,
                &still,
                &Matrix3::identity(),
                &Vector3::zeros(),
                offset,
                0.2,
                0.3,
                0.005
            ),
            None
        );
    }

    #[test]
    fn imu_time_drift_recovers_an_offset_and_a_drift() {
        // The weaving car of the test above for 300 s; the IMU's clock runs off by ρ, so its
        // time stamps read δ + ρ (t − t₀) early against `offset` = −0.1.
        let origin = Nominal::at_rest(0.7, -1.8, 1600.0);
        let rate = |t: f64| 0.3 * (0.5 * t).sin() + 0.1 * (0.23 * t).sin();
        let heading =
            |t: f64| 0.6 * (1.0 - (0.5 * t).cos()) + 0.1 / 0.23 * (1.0 - (0.23 * t).cos());
        let (gnss, ned) = weaving_car(&origin, 300, heading);
        let offset = -0.1;
        let imu_with = |delta: f64, rho: f64| -> Vec<ImuSample> {
            let t0 = 0.3;
            (0..29_800)
                .map(|k| {
                    let t = t0 + 0.01 * k as f64;
                    let t_gps = t + offset + delta + rho * (t - t0);
                    ImuSample {
                        t,
                        f: Vector3::zeros(),
                        w: Vector3::new(0.0, 0.0, rate(t_gps + 0.005)),
                    }
                })
                .collect()
        };
        let (c, l) = (Matrix3::identity(), Vector3::zeros());
        let fit = |imu: &[ImuSample], gnss: &[GnssEpoch], drift: Option<f64>| {
            imu_time_drift(imu, gnss, &c, &l, offset, drift, 0.2, 0.3, 0.005)
        };
        for (delta, rho) in [(-0.03, -3e-4), (0.02, 2e-4), (-0.05, 0.0)] {
            let (d, r) = fit(&imu_with(delta, rho), &gnss, None).unwrap();
            assert!((d - delta).abs() < 0.002, "δ {d} for {delta}");
            assert!((r - rho).abs() < 1e-5, "ρ {r} for {rho}");
            // With the drift given, the offset alone is fitted.
            let (d, r) = fit(&imu_with(delta, rho), &gnss, Some(rho)).unwrap();
            assert!((d - delta).abs() < 0.003 && r == rho, "δ {d} for {delta}");
        }
        // The offset alone lands on the mean shift, away from both ends' shifts.
        let imu = imu_with(-0.03, -3e-4);
        let mean = imu_time_offset(&imu, &gnss, &c, &l, offset, 0.2, 0.3, 0.005).unwrap();
        assert!((mean - (-0.03 - 3e-4 * 149.0)).abs() < 0.01, "{mean}");
        // Standing still: no course, no estimate.
        let still: Vec<GnssEpoch> = ned
            .iter()
            .map(|&(t, _)| epoch(&origin, t, Vector3::zeros(), Vector3::zeros()))
            .collect();
        assert_eq!(fit(&imu, &still, None), None);
    }

    #[test]
    fn noise_from_differences_of_white_noise_on_motion() {
        use rand::{Rng, SeedableRng};
        use rand_distr::StandardNormal;
        // σ 0.4 m/s² and 0.05 rad/s white noise on a slow sinusoidal motion of 2 m/s².
        let mut rng = rand::rngs::StdRng::seed_from_u64(7);
        let mut g = |s: f64| Vector3::from_fn(|_, _| s * rng.sample::<f64, _>(StandardNormal));
        let samples: Vec<ImuSample> = (0..20_000)
            .map(|k| {
                let t = 0.01 * k as f64;
                ImuSample {
                    t,
                    f: Vector3::new(2.0 * (0.5 * t).sin(), 0.0, -9.8) + g(0.4),
                    w: Vector3::new(0.0, 0.0, 0.3 * (0.5 * t).cos()) + g(0.05),
                }
            })
            .collect();
        let n = noise_from_differences(&samples, 0.01, datasheet_noise()).unwrap();
        assert_relative_eq!(n.vrw.psd().sqrt(), 0.4 * 0.1, max_relative = 0.02);
        assert_relative_eq!(n.arw.psd().sqrt(), 0.05 * 0.1, max_relative = 0.02);
        assert!(noise_from_differences(&samples[..2], 0.01, datasheet_noise()).is_err());
    }

    #[test]
    fn datasheet_noise_figures() {
        let n = datasheet_noise();
        assert_relative_eq!(n.arw.psd().sqrt(), 0.0038f64.to_radians(), epsilon = 1e-12);
        assert_relative_eq!(n.vrw.psd().sqrt(), 70e-6 * 9.80665, epsilon = 1e-12);
    }
}
