//! Timing from the data, without any truth: the IMU's time offset and its drift (the gyro's yaw
//! rate against the GNSS course rate) and the latency of the GNSS velocity against the GNSS
//! position.

use estimator_core::nalgebra::{Matrix2, Matrix3, Vector2, Vector3};

use super::frame::ned_positions;
use super::read::{GnssEpoch, ImuSample};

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
                let d = estimator_core::wrap_angle(b - a);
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::gnss_ins::testing::{circle, epoch};
    use crate::strapdown::Nominal;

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
}
