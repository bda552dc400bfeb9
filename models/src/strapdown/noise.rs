//! The IMU noise from datasheet figures and the process noise of the error model it gives.

use super::*;

/// IMU noise from datasheet figures: white noise (VRW, ARW) and bias instabilities as
/// first-order Gauss–Markov processes.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ImuNoise {
    /// Accelerometer velocity random walk.
    pub vrw: VelocityRandomWalk,
    /// Gyro angle random walk.
    pub arw: AngleRandomWalk,
    /// Accelerometer bias.
    pub accel_bias: GaussMarkov,
    /// Gyro bias.
    pub gyro_bias: GaussMarkov,
}

impl ImuNoise {
    // ANCHOR: sensors_tactical
    /// A tactical-grade IMU: VRW 0.05 m/s/√h, ARW 0.1 deg/√h, accelerometer bias instability
    /// 100 µg and gyro bias instability 2 deg/h, both with τ = 1 h.
    pub fn tactical() -> ImuNoise {
        ImuNoise {
            vrw: VelocityRandomWalk::mps_per_sqrt_hour(0.05).expect("valid figure"),
            arw: AngleRandomWalk::deg_per_sqrt_hour(0.1).expect("valid figure"),
            accel_bias: GaussMarkov::accel_bias_micro_g(100.0, 3600.0).expect("valid figure"),
            gyro_bias: GaussMarkov::gyro_bias_deg_per_hour(2.0, 3600.0).expect("valid figure"),
        }
    }
    // ANCHOR_END: sensors_tactical

    /// The error model's process noise over a step `dt`: the sample variances of the white
    /// noise and, on the bias states, the random-walk equivalent of the Gauss–Markov step.
    pub fn process_noise(&self, dt: f64) -> Result<ProcessNoise<15, 6>> {
        let (qa, qg) = (self.vrw.sample_variance(dt)?, self.arw.sample_variance(dt)?);
        let (ra, rg) = (
            self.accel_bias.random_walk_equivalent(dt)?,
            self.gyro_bias.random_walk_equivalent(dt)?,
        );
        let random_walk = State {
            dp: Vector3::zeros(),
            dv: Vector3::zeros(),
            dth: Vector3::zeros(),
            dba: Vector3::repeat(ra),
            dbg: Vector3::repeat(rg),
        };
        let input = error_state::Input {
            na: Vector3::repeat(qa),
            ng: Vector3::repeat(qg),
        };
        Ok(ProcessNoise {
            input_variance: input.to_vector(),
            random_walk: random_walk.to_vector(),
        })
    }
}
