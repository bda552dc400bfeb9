//! Simulated logs in the formats of real ones, for the cases the shipped data lack: a walk
//! with a handheld consumer IMU ([`walk`]): 1–1.5 m/s with standing phases, turns, the step's
//! bounce, the IMU held at an angle to the walker's body, a lever arm to the antenna, a time
//! offset between the IMU's clock and GPS time, turn-on biases. The IMU log is written as
//! `imu.csv` ([`imu_csv`]), the GNSS solution and the truth as RTKLIB `.pos` files
//! ([`pos_text`]), so that `estimator gnss-ins` reads them as it reads a receiver's.
//!
//! The IMU samples come from the truth by the inverse of the strapdown mechanisation on the
//! ellipsoid: the body rate ω_ib = ω_nb + C_bn (ω_ie + ω_en) and the specific force
//! f_b = C_bn (a_n + (2 ω_ie + ω_en) × v_n − γ_n), with the same gravity γ (Somigliana) and
//! radii of curvature as the filter, evaluated at the middle of each sample interval.

use std::fmt::Write as _;

use estimator_core::nalgebra::{Matrix3, Rotation3, Vector3};
use rand::SeedableRng;
use rand_distr::{Distribution, Normal};

use super::{euler_to_ctm, GnssEpoch, ImuSample};
use crate::strapdown::{error_state, radii};

/// The walk and its sensors.
#[derive(Debug, Clone, PartialEq)]
pub struct WalkConfig {
    /// Length (s).
    pub duration: f64,
    /// IMU sample rate (Hz).
    pub imu_rate: f64,
    /// GNSS solution rate (Hz).
    pub gnss_rate: f64,
    /// Start: latitude, longitude (deg), height (m).
    pub start: [f64; 3],
    /// IMU-to-body rotation as roll, pitch, yaw (deg; [`euler_to_ctm`]).
    pub to_body_euler_deg: [f64; 3],
    /// Lever arm IMU → antenna, body frame (m).
    pub lever_arm: [f64; 3],
    /// The IMU's time stamps lag GPS time by this (s): the sample of GPS time t is stamped
    /// t − offset, so the time offset to add is +offset.
    pub time_offset: f64,
    /// Accelerometer white noise (m/s per √s) and gyro white noise (rad per √s).
    pub accel_noise: f64,
    /// Gyro white noise (rad/√s).
    pub gyro_noise: f64,
    /// Turn-on bias σ: accelerometer (m/s²).
    pub accel_bias: f64,
    /// Turn-on bias σ: gyro (rad/s).
    pub gyro_bias: f64,
    /// GNSS position σ north/east and down (m).
    pub gnss_sigma: [f64; 2],
    /// GNSS velocity σ (m/s).
    pub gnss_velocity_sigma: f64,
    /// Step bounce: vertical amplitude (m) at the step frequency (Hz).
    pub bounce: (f64, f64),
}

impl Default for WalkConfig {
    /// Five minutes at 152 Hz (a phone's IMU) and 5 Hz GNSS near 48° N; the phone held in
    /// front at 30° pitch, turned 90° (its x axis to the walker's right), 30 cm ahead of the
    /// antenna on the walker's shoulder; a consumer IMU (0.003 m/s/√s, 0.0005 rad/√s, turn-on
    /// biases 0.05 m/s² and 0.3 deg/s); an RTK-grade solution (2 cm, 4 cm; 0.03 m/s); the
    /// IMU clock 50 ms behind GPS time; a 1 cm bounce at 1.8 steps/s.
    fn default() -> Self {
        WalkConfig {
            duration: 300.0,
            imu_rate: 152.0,
            gnss_rate: 5.0,
            start: [48.1372, 11.5755, 519.0],
            to_body_euler_deg: [0.0, -30.0, 90.0],
            lever_arm: [-0.3, 0.1, -0.4],
            time_offset: 0.05,
            accel_noise: 0.003,
            gyro_noise: 0.0005,
            accel_bias: 0.05,
            gyro_bias: 0.3f64.to_radians(),
            gnss_sigma: [0.02, 0.04],
            gnss_velocity_sigma: 0.03,
            bounce: (0.01, 1.8),
        }
    }
}

/// The walker's speeds: (start time s, speed m/s) of each segment, blended over 2 s (smooth
/// starts and stops): standing at the start (for the levelling) and three stops.
const SPEEDS: [(f64, f64); 9] = [
    (0.0, 0.0),
    (20.0, 1.2),
    (55.0, 1.4),
    (80.0, 0.0),
    (95.0, 1.0),
    (125.0, 1.5),
    (165.0, 0.0),
    (180.0, 1.1),
    (240.0, 1.35),
];

/// The corners: (start time s, angle deg, duration s), the turn rate a raised cosine over the
/// duration; gentle bends and street corners both ways. Repeated every 300 s.
const CORNERS: [(f64, f64, f64); 14] = [
    (32.0, 90.0, 2.0),
    (47.0, -45.0, 1.5),
    (62.0, 120.0, 3.0),
    (71.0, -90.0, 2.0),
    (102.0, -90.0, 2.0),
    (111.0, 30.0, 6.0),
    (133.0, 90.0, 1.5),
    (141.0, 180.0, 4.0),
    (155.0, -60.0, 2.0),
    (190.0, -90.0, 2.0),
    (205.0, 45.0, 1.0),
    (222.0, 90.0, 2.5),
    (250.0, -120.0, 3.0),
    (275.0, 75.0, 2.0),
];

/// The speed and turn rate (rad/s) at time t.
fn plan_at(t: f64) -> (f64, f64) {
    let blend = 2.0;
    let mut speed = 0.0;
    for (k, &(t0, s)) in SPEEDS.iter().enumerate() {
        let prev = if k == 0 { 0.0 } else { SPEEDS[k - 1].1 };
        if t >= t0 {
            let w = ((t - t0) / blend).clamp(0.0, 1.0);
            let w = w * w * (3.0 - 2.0 * w);
            speed = prev + (s - prev) * w;
        }
    }
    let tc = t.rem_euclid(300.0);
    let rate: f64 = CORNERS
        .iter()
        .filter(|(t0, _, d)| (*t0..t0 + d).contains(&tc))
        .map(|(t0, a, d)| {
            a.to_radians() * (1.0 - (2.0 * std::f64::consts::PI * (tc - t0) / d).cos()) / d
        })
        .sum();
    // Turning only while walking.
    (speed, if speed > 0.3 { rate } else { 0.0 })
}

/// The walker's NED position about the start (m, without the bounce) and heading (rad) on
/// the fine grid.
struct Truth {
    p: Vector3<f64>,
    psi: f64,
}

/// A simulated log: the IMU samples (time stamps in the IMU's clock), the GNSS solution of the
/// antenna, and the truth of the antenna at the GNSS epochs (noise-free).
#[derive(Debug, Clone, PartialEq)]
pub struct Log {
    /// The IMU samples.
    pub imu: Vec<ImuSample>,
    /// The GNSS solution.
    pub gnss: Vec<GnssEpoch>,
    /// The antenna's true position and velocity at 10 Hz.
    pub truth: Vec<GnssEpoch>,
}

/// Simulates the walk of `cfg` with `seed` (the same seed, the same log).
pub fn walk(cfg: &WalkConfig, seed: u64) -> Log {
    let mut rng = rand::rngs::StdRng::seed_from_u64(seed);
    let unit = Normal::new(0.0, 1.0).expect("unit normal");
    let mut n = || unit.sample(&mut rng);
    let c_bi = euler_to_ctm(
        cfg.to_body_euler_deg[0].to_radians(),
        cfg.to_body_euler_deg[1].to_radians(),
        cfg.to_body_euler_deg[2].to_radians(),
    );
    let c_ib = c_bi.transpose();
    let lever = Vector3::from(cfg.lever_arm);
    let (lat0, lon0, h0) = (
        cfg.start[0].to_radians(),
        cfg.start[1].to_radians(),
        cfg.start[2],
    );
    let (rm, rn) = radii(lat0);
    let ba = Vector3::new(n(), n(), n()) * cfg.accel_bias;
    let bg = Vector3::new(n(), n(), n()) * cfg.gyro_bias;
    // The truth on a fine grid (1 kHz) by the midpoint rule; everything else is read off it.
    let fine = 1000.0;
    let steps = (cfg.duration * fine).ceil() as usize;
    let dt = 1.0 / fine;
    let (a_b, f_b) = cfg.bounce;
    let bounce = |t: f64, s: f64| {
        // The bounce grows with the speed (none standing).
        let amp = a_b * (s / 1.2).min(1.0);
        let w = 2.0 * std::f64::consts::PI * f_b;
        (
            amp * (w * t).sin(),
            amp * w * (w * t).cos(),
            -amp * w * w * (w * t).sin(),
        )
    };
    let mut states: Vec<Truth> = Vec::with_capacity(steps + 1);
    let mut x = Truth {
        p: Vector3::zeros(),
        psi: 30f64.to_radians(),
    };
    for k in 0..=steps {
        states.push(Truth { p: x.p, psi: x.psi });
        let tm = (k as f64 + 0.5) * dt;
        let (s, r) = plan_at(tm);
        let psi_m = x.psi + 0.5 * r * dt;
        x.p += Vector3::new(s * psi_m.cos(), s * psi_m.sin(), 0.0) * dt;
        x.psi += r * dt;
    }
    // Kinematics at time t: position (with the bounce), velocity, acceleration, heading, rate.
    let at = |t: f64| {
        let i = ((t * fine).floor() as usize).min(steps - 1);
        let frac = t * fine - i as f64;
        let (a, b) = (&states[i], &states[i + 1]);
        let mut p = a.p + (b.p - a.p) * frac;
        let psi = a.psi + (b.psi - a.psi) * frac;
        let (s, r) = plan_at(t);
        let (sd, _) = {
            let e = 1e-3;
            let (s1, _) = plan_at(t + e);
            let (s0, _) = plan_at(t - e);
            ((s1 - s0) / (2.0 * e), ())
        };
        let (z, vz, az) = bounce(t, s);
        p.z -= z;
        let (c, sn) = (psi.cos(), psi.sin());
        let v = Vector3::new(s * c, s * sn, -vz);
        let acc = Vector3::new(sd * c - s * r * sn, sd * sn + s * r * c, -az);
        (p, v, acc, psi, r)
    };
    let lla_of = |p: &Vector3<f64>| {
        Vector3::new(
            lat0 + p.x / (rm + h0),
            lon0 + p.y / ((rn + h0) * lat0.cos()),
            h0 - p.z,
        )
    };
    // IMU: ideal samples at the middle of each interval's start (a sample held over the
    // interval to the next, as the filter uses it: the value at the interval's midpoint).
    let dt_imu = 1.0 / cfg.imu_rate;
    let n_imu = (cfg.duration * cfg.imu_rate).floor() as usize;
    let t_gps0 = 1_400_000_000.0;
    let mut imu = Vec::with_capacity(n_imu);
    for k in 0..n_imu.saturating_sub(1) {
        let t = k as f64 * dt_imu;
        let (p, v, a, psi, r) = at(t + 0.5 * dt_imu);
        let lla = lla_of(&p);
        let c_nb = Rotation3::from_euler_angles(0.0, 0.0, psi).into_inner();
        let c_bn: Matrix3<f64> = c_nb.transpose();
        let (rm_, rn_) = radii(lla.x);
        let wie = error_state::earth_rate(lla.x);
        let wen = error_state::transport_rate(lla.x, lla.z, &v, rm_, rn_);
        let gamma = Vector3::new(0.0, 0.0, error_state::gravity(lla.x, lla.z));
        let f_n = a + (2.0 * wie + wen).cross(&v) - gamma;
        let w_b = Vector3::new(0.0, 0.0, r) + c_bn * (wie + wen);
        let f_b = c_bn * f_n;
        let f = c_ib * f_b + ba + Vector3::new(n(), n(), n()) * (cfg.accel_noise / dt_imu.sqrt());
        let w = c_ib * w_b + bg + Vector3::new(n(), n(), n()) * (cfg.gyro_noise / dt_imu.sqrt());
        imu.push(ImuSample {
            t: t_gps0 + t - cfg.time_offset,
            f,
            w,
        });
    }
    // The antenna: position and velocity at the epochs.
    let antenna = |t: f64| {
        let (p, v, _, psi, r) = at(t);
        let c_nb = Rotation3::from_euler_angles(0.0, 0.0, psi).into_inner();
        let pa = p + c_nb * lever;
        let va = v + c_nb * Vector3::new(0.0, 0.0, r).cross(&lever);
        (pa, va)
    };
    let epoch =
        |t: f64, pa: Vector3<f64>, va: Vector3<f64>, sd: Vector3<f64>, sdv: f64| GnssEpoch {
            t: t_gps0 + t,
            lla: lla_of(&pa),
            q: 1,
            ns: 12,
            sd,
            velocity: va,
            sdv: Vector3::repeat(sdv),
        };
    let [sh, sv] = cfg.gnss_sigma;
    let sd = Vector3::new(sh, sh, sv);
    let mut gnss = Vec::new();
    let n_gnss = (cfg.duration * cfg.gnss_rate).floor() as usize;
    for k in 0..n_gnss {
        let t = k as f64 / cfg.gnss_rate;
        let (pa, va) = antenna(t);
        let noise = Vector3::new(n() * sh, n() * sh, n() * sv);
        let vnoise = Vector3::new(n(), n(), n()) * cfg.gnss_velocity_sigma;
        gnss.push(epoch(
            t,
            pa + noise,
            va + vnoise,
            sd,
            cfg.gnss_velocity_sigma,
        ));
    }
    let truth = (0..(cfg.duration * 10.0).floor() as usize)
        .map(|k| {
            let t = k as f64 / 10.0;
            let (pa, va) = antenna(t);
            epoch(t, pa, va, Vector3::repeat(0.001), 0.001)
        })
        .collect();
    Log { imu, gnss, truth }
}

/// The IMU samples as `imu.csv` (the header [`super::IMU_HEADER`]).
pub fn imu_csv(imu: &[ImuSample]) -> String {
    let mut s = format!("{}\n", super::IMU_HEADER);
    for x in imu {
        let _ = writeln!(
            s,
            "{:.4},{:.6},{:.6},{:.6},{:.7},{:.7},{:.7}",
            x.t, x.f.x, x.f.y, x.f.z, x.w.x, x.w.y, x.w.z
        );
    }
    s
}

/// The civil date of a day count from 1980-01-06 (the inverse of the reader's).
fn civil_from_days(days: i64) -> (i64, i64, i64) {
    // Howard Hinnant's civil_from_days, from 1970-01-01.
    let z = days + 3657 + 719468;
    let era = z.div_euclid(146097);
    let doe = z - era * 146097;
    let yoe = (doe - doe / 1460 + doe / 36524 - doe / 146096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = doy - (153 * mp + 2) / 5 + 1;
    let m = if mp < 10 { mp + 3 } else { mp - 9 };
    let y = yoe + era * 400 + i64::from(m <= 2);
    (y, m, d)
}

/// Epochs as an RTKLIB `.pos` file with the 24 columns [`super::parse_pos`] reads (GPST).
pub fn pos_text(epochs: &[GnssEpoch], comment: &str) -> String {
    let mut s = format!(
        "% {comment}\n%  GPST                  latitude(deg) longitude(deg)  height(m)   Q  ns   \
         sdn(m)   sde(m)   sdu(m)  sdne(m)  sdeu(m)  sdun(m) age(s)  ratio  vn(m/s) ve(m/s) \
         vu(m/s) sdvn sdve sdvu sdvne sdveu sdvun\n"
    );
    for g in epochs {
        let days = (g.t / 86400.0).floor();
        let sod = g.t - days * 86400.0;
        let (y, m, d) = civil_from_days(days as i64);
        let (hh, rem) = ((sod / 3600.0).floor(), sod % 3600.0);
        let (mm, ss) = ((rem / 60.0).floor(), rem % 60.0);
        let _ = writeln!(
            s,
            "{y:04}/{m:02}/{d:02} {:02}:{:02}:{:06.3} {:.9} {:.9} {:.4} {} {} {:.4} {:.4} {:.4} \
             0.0000 0.0000 0.0000 0.00 0.0 {:.4} {:.4} {:.4} {:.4} {:.4} {:.4} 0.0000 0.0000 \
             0.0000",
            hh as i64,
            mm as i64,
            ss,
            g.lla.x.to_degrees(),
            g.lla.y.to_degrees(),
            g.lla.z,
            g.q,
            g.ns,
            g.sd.x,
            g.sd.y,
            g.sd.z,
            g.velocity.x,
            g.velocity.y,
            -g.velocity.z,
            g.sdv.x,
            g.sdv.y,
            g.sdv.z
        );
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_files_read_back() {
        let cfg = WalkConfig {
            duration: 30.0,
            ..WalkConfig::default()
        };
        let log = walk(&cfg, 7);
        let imu = super::super::parse_imu(&imu_csv(&log.imu), "imu.csv").unwrap();
        assert_eq!(imu.len(), log.imu.len());
        assert!((imu[10].f - log.imu[10].f).abs().max() < 1e-6);
        let pos = super::super::parse_pos(&pos_text(&log.gnss, "sim"), "gnss.pos").unwrap();
        assert_eq!(pos.len(), log.gnss.len());
        for (a, b) in pos.iter().zip(&log.gnss) {
            assert!((a.t - b.t).abs() < 1e-3, "{} {}", a.t, b.t);
            assert!((a.lla.x - b.lla.x).abs() < 1e-10 && (a.lla.z - b.lla.z).abs() < 1e-4);
            assert!((a.velocity - b.velocity).abs().max() < 1e-4);
        }
        for days in [0, 1, 59, 365, 366, 10_000, 16_620] {
            let (y, m, d) = civil_from_days(days);
            assert_eq!(super::super::read::days_since_gps_epoch(y, m, d), days);
        }
    }

    #[test]
    fn at_rest_the_imu_reads_gravity_and_the_earth_rate() {
        let cfg = WalkConfig {
            duration: 10.0,
            accel_noise: 0.0,
            gyro_noise: 0.0,
            accel_bias: 0.0,
            gyro_bias: 0.0,
            ..WalkConfig::default()
        };
        let log = walk(&cfg, 1);
        let c_bi = euler_to_ctm(0.0, (-30f64).to_radians(), 90f64.to_radians());
        let lat = cfg.start[0].to_radians();
        let g = error_state::gravity(lat, cfg.start[2]);
        let s = &log.imu[100];
        let f_b = c_bi * s.f;
        // Level body at rest: f = (0, 0, −γ) less the Earth rate's centripetal (in γ).
        assert!((f_b - Vector3::new(0.0, 0.0, -g)).norm() < 1e-9, "{f_b}");
        let w_b = c_bi * s.w;
        let psi = 30f64.to_radians();
        let wie = error_state::earth_rate(lat);
        let expect = Rotation3::from_euler_angles(0.0, 0.0, psi).inverse() * wie;
        assert!((w_b - expect).norm() < 1e-12, "{w_b} {expect}");
    }
}
