//! What the data say about the settings, independent of the filter: the lever arm from the
//! antenna's accelerations, and whether the GNSS velocity is the positions' difference.

use std::fmt;

use estimator_core::nalgebra::{Matrix3, SMatrix, SVector, Vector3};

use super::frame::{ned_positions, percentile};
use super::outage::Outage;
use super::read::GnssEpoch;
use crate::strapdown::error_state;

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
/// course l_x / |v| early): fitted with a time offset that
/// [`imu_time_offset`](super::imu_time_offset) took from a wrong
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
/// ([`velocity_lag`](super::velocity_lag)): it is the positions' difference.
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::gnss_ins::frame::euler_to_ctm;
    use crate::gnss_ins::testing::{circle, epoch};
    use crate::strapdown::Nominal;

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
}
