//! The IMU's noise: the datasheet's figures, and the white noise measured from the samples (at
//! rest, or from first differences in motion); the sampling interval.

use estimator_core::nalgebra::Vector3;
use estimator_core::noise::{AngleRandomWalk, GaussMarkov, VelocityRandomWalk};

use super::frame::percentile;
use super::read::ImuSample;
use crate::strapdown::ImuNoise;

/// The median interval between consecutive IMU samples (s); NaN for fewer than two samples.
pub fn median_interval(imu: &[ImuSample]) -> f64 {
    let d: Vec<f64> = imu.windows(2).map(|w| w[1].t - w[0].t).collect();
    percentile(&d, 50.0)
}

/// The IMU's noise from datasheet figures. The README does not name the part; its
/// `drive_config.py` figures, gyro 0.0038 deg/s/√Hz and accelerometer 70 µg/√Hz, are the
/// typical rate and acceleration noise densities of ST's LSM6DSO family (our identification).
/// That datasheet has no bias instability; the bias figures are the README's bias PSDs (7 µg/√Hz
/// and 3.8e-5 deg/s/√s), taken as random-walk intensities over a correlation time of 1 h
/// (σ = q √(τ/2)). The turn-on biases (datasheet zero-g offset ±20 mg, zero-rate level ±1 dps)
/// belong in the initial σ of [`RunConfig`](super::RunConfig), not here.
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

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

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
