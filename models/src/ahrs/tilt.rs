//! Part (a) of the module docs: roll and pitch from the accelerometer alone, and the course's
//! linear KF over them.

use estimator_core::nalgebra::{Matrix2, SMatrix, Vector2, Vector3};
use estimator_core::{Innovation, Kf, Result};

// ANCHOR: sensors_tilt
/// Roll θ and pitch α (rad) from one specific-force reading f (the course's levelling formulas,
/// ZYX, z up): θ = atan2(f_y, f_z), α = atan2(−f_x, √(f_y² + f_z²)).
pub fn tilt_from_specific_force(f: &Vector3<f64>) -> Vector2<f64> {
    let h = f.y.hypot(f.z);
    Vector2::new(f.y.atan2(f.z), (-f.x).atan2(h))
}
// ANCHOR_END: sensors_tilt

/// The Jacobian ∂(θ, α)/∂f of [`tilt_from_specific_force`] at f.
pub fn tilt_jacobian(f: &Vector3<f64>) -> SMatrix<f64, 2, 3> {
    let h2 = f.y * f.y + f.z * f.z;
    let h = h2.sqrt();
    let n2 = h2 + f.x * f.x;
    SMatrix::<f64, 2, 3>::new(
        0.0,
        f.z / h2,
        -f.y / h2,
        -h / n2,
        f.x * f.y / (h * n2),
        f.x * f.z / (h * n2),
    )
}

// ANCHOR: sensors_specific_force_at_rest
/// The specific force at rest for roll θ and pitch α: g (−sin α, sin θ cos α, cos θ cos α).
pub fn specific_force_at_rest(roll: f64, pitch: f64, g: f64) -> Vector3<f64> {
    g * Vector3::new(
        -pitch.sin(),
        roll.sin() * pitch.cos(),
        roll.cos() * pitch.cos(),
    )
}
// ANCHOR_END: sensors_specific_force_at_rest

/// The course's linear KF for roll and pitch from the accelerometer alone (part (a) of the
/// module docs: quasi-static, no linear acceleration, no biases, roll and pitch random walks).
///
/// # Example
///
/// ```
/// use approx::assert_relative_eq;
/// use estimator_models::ahrs::{specific_force_at_rest, TiltKf, GRAVITY};
///
/// let f = specific_force_at_rest(0.2, -0.1, GRAVITY);
/// let mut kf = TiltKf::new(&f, 1e-3, 0.05).unwrap();
/// for _ in 0..100 {
///     kf.step(&f, 0.01).unwrap();
/// }
/// assert_relative_eq!(kf.roll_pitch()[0], 0.2, epsilon = 1e-12);
/// assert_relative_eq!(kf.roll_pitch()[1], -0.1, epsilon = 1e-12);
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct TiltKf {
    kf: Kf<2>,
    rate_std: f64,
    accel_std: f64,
}

impl TiltKf {
    /// Starts from the first reading f0 (x0 = its roll and pitch, P0 = its R). `rate_std` is
    /// the random-walk intensity σ of roll and pitch (rad/√s), `accel_std` the accelerometer's
    /// white noise σ_f per reading (m/s²).
    ///
    /// Fails if f0 is non-finite or along the body x axis (roll undefined), or a σ is not
    /// positive.
    pub fn new(f0: &Vector3<f64>, rate_std: f64, accel_std: f64) -> Result<TiltKf> {
        if !(rate_std > 0.0 && accel_std > 0.0 && rate_std.is_finite() && accel_std.is_finite()) {
            return Err(estimator_core::Error::InvalidArgument {
                what: "TiltKf noise",
                reason: "standard deviations must be finite and positive",
            });
        }
        let R = Self::measurement_covariance(f0, accel_std);
        Ok(TiltKf {
            kf: Kf::new(tilt_from_specific_force(f0), R)?,
            rate_std,
            accel_std,
        })
    }

    /// R = J σ_f² Jᵀ: the accelerometer noise carried through the levelling formulas.
    pub fn measurement_covariance(f: &Vector3<f64>, accel_std: f64) -> Matrix2<f64> {
        let J = tilt_jacobian(f);
        let R = J * J.transpose() * (accel_std * accel_std);
        0.5 * (R + R.transpose())
    }

    // ANCHOR: ahrs_tilt_step
    /// One step of length dt: predict (F = I, Q = σ² dt I), then fuse the reading f.
    pub fn step(&mut self, f: &Vector3<f64>, dt: f64) -> Result<Innovation<2>> {
        let Q = Matrix2::identity() * (self.rate_std * self.rate_std * dt);
        self.kf.predict(&Matrix2::identity(), &Q)?;
        let R = Self::measurement_covariance(f, self.accel_std);
        self.kf
            .update(&Matrix2::identity(), &tilt_from_specific_force(f), &R)
    }

    // ANCHOR_END: ahrs_tilt_step
    /// The estimate (roll, pitch) in rad.
    pub fn roll_pitch(&self) -> Vector2<f64> {
        *self.kf.state()
    }

    /// Its covariance.
    pub fn covariance(&self) -> Matrix2<f64> {
        *self.kf.covariance()
    }
}
