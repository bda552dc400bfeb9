//! Alignment at rest: coarse levelling from the specific force, heading from the magnetometer or the GNSS velocity, and the initial covariance they give.

use super::*;

// ANCHOR: sensors_coarse_level
/// Roll and pitch (rad) of a body (forward-right-down) at rest from its averaged specific force
/// `f` (at rest f = −Cᵀ γ, i.e. (0, 0, −g) when level): the course's coarse levelling,
/// φ = atan2(−f_y, −f_z), θ = atan2(f_x, √(f_y² + f_z²)). (The course writes them for the
/// reading of gravity, −f, with tan φ = −f_y/f_z and tan θ = f_x/√(f_y² + f_z²) up to the sign
/// convention of its axes.)
pub fn coarse_level(f: &Vector3<f64>) -> (f64, f64) {
    let roll = (-f.y).atan2(-f.z);
    let pitch = f.x.atan2((f.y * f.y + f.z * f.z).sqrt());
    (roll, pitch)
}
// ANCHOR_END: sensors_coarse_level

/// Heading (rad, from north towards east) of a horizontal NED velocity: atan2(v_E, v_N). Only
/// meaningful when the vehicle moves forward at a speed well above the velocity noise.
pub fn heading_from_velocity(v: &Vector3<f64>) -> f64 {
    v.y.atan2(v.x)
}

/// Heading (rad) from a magnetometer reading `m` (body frame) given roll and pitch and the
/// magnetic declination (rad, east positive): the reading is levelled and
/// ψ = atan2(−m_y', m_x') + declination.
pub fn heading_from_magnetometer(m: &Vector3<f64>, roll: f64, pitch: f64, declination: f64) -> f64 {
    let level = UnitQuaternion::from_euler_angles(roll, pitch, 0.0) * m;
    (-level.y).atan2(level.x) + declination
}

/// The Earth's magnetic field in NED from its elements: total intensity `total` (any field
/// unit, e.g. µT), inclination (dip) `inclination` (rad, positive down) and declination
/// `declination` (rad, east positive): B_n = F (cos I cos D, cos I sin D, sin I).
pub fn earth_field(total: f64, inclination: f64, declination: f64) -> Vector3<f64> {
    let (i, d) = (inclination, declination);
    Vector3::new(i.cos() * d.cos(), i.cos() * d.sin(), i.sin()) * total
}

/// The σ (rad) of [`heading_from_velocity`] for a velocity `v` with white noise σ
/// `velocity_std` per axis: the noise across the track over the horizontal speed,
/// σ_ψ = σ_v / √(v_N² + v_E²) (first order, and for a vehicle moving along its heading, no
/// side-slip). Infinite at rest.
pub fn heading_sigma_from_velocity(v: &Vector3<f64>, velocity_std: f64) -> f64 {
    velocity_std / v.xy().norm()
}

/// What an [`align`]ment knows about the sensors it averages.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AlignmentConfig {
    /// White noise σ of one accelerometer sample, per axis (m/s²).
    pub accel_std: f64,
    /// σ of the accelerometer bias, per axis (m/s²). The alignment takes the bias estimate as
    /// zero, as the filter it starts does, so the bias tilts the levelled frame.
    pub accel_bias_std: f64,
    /// White noise σ of one magnetometer reading, per axis (field units).
    pub mag_std: f64,
    /// σ of the magnetometer's residual hard-iron bias, per axis (field units); 0 for a
    /// calibrated magnetometer.
    pub mag_bias_std: f64,
    /// Magnetic declination D (rad, east positive): true heading = magnetic heading + D.
    pub declination: f64,
    /// σ of the declination (rad).
    pub declination_std: f64,
    /// The steepest field that still gives a heading (rad): a levelled mean field whose
    /// inclination is above this is refused, its horizontal part being too small.
    pub max_inclination: f64,
}

impl AlignmentConfig {
    /// For an IMU of noise `noise` sampled every `dt` (s): the accelerometer's white σ
    /// √(VRW²/dt) and its bias σ; a calibrated magnetometer of white σ `mag_std` (no hard-iron
    /// residual), a known `declination` (rad), fields up to 85° of inclination. Fails unless
    /// `dt` is finite and positive.
    pub fn new(
        noise: &ImuNoise,
        dt: f64,
        mag_std: f64,
        declination: f64,
    ) -> Result<AlignmentConfig> {
        Ok(AlignmentConfig {
            accel_std: noise.vrw.sample_variance(dt)?.sqrt(),
            accel_bias_std: noise.accel_bias.sigma(),
            mag_std,
            mag_bias_std: 0.0,
            declination,
            declination_std: 0.0,
            max_inclination: 85f64.to_radians(),
        })
    }

    fn check(&self) -> Result<()> {
        let sigmas = [
            self.accel_std,
            self.accel_bias_std,
            self.mag_std,
            self.mag_bias_std,
            self.declination_std,
        ];
        if !sigmas.iter().all(|s| s.is_finite() && *s >= 0.0) {
            return Err(estimator_core::Error::InvalidArgument {
                what: "alignment configuration",
                reason: "a σ is negative or not finite",
            });
        }
        let inclination =
            self.max_inclination > 0.0 && self.max_inclination < std::f64::consts::FRAC_PI_2;
        if !(self.declination.is_finite() && inclination) {
            return Err(estimator_core::Error::InvalidArgument {
                what: "alignment configuration",
                reason: "the declination must be finite and the maximum inclination in (0, π/2)",
            });
        }
        Ok(())
    }
}

/// An initial attitude from a stationary span: roll and pitch by coarse levelling, the heading
/// from the magnetometer ([`align`]) or given ([`level`]), and the covariance of their errors.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Alignment {
    /// Roll φ (rad).
    pub roll: f64,
    /// Pitch θ (rad).
    pub pitch: f64,
    /// Heading ψ (rad, in (−π, π]).
    pub heading: f64,
    /// The covariance of the errors (estimate − truth) of (roll, pitch, heading) (rad²).
    pub covariance: Matrix3<f64>,
    /// ∂(φ, θ, ψ)/∂f̄: how an error of the mean specific force (the accelerometer bias among
    /// its causes) moves the three angles (rad per m/s²).
    pub accel_jacobian: Matrix3<f64>,
    /// The accelerometer bias σ the covariance assumes (m/s²).
    pub accel_bias_std: f64,
    /// The accelerometer samples averaged.
    pub accel_samples: usize,
    /// The magnetometer readings averaged (0 for a heading given to [`level`]).
    pub mag_samples: usize,
}

impl Alignment {
    /// The standard deviations of roll, pitch and heading (rad).
    pub fn sigmas(&self) -> Vector3<f64> {
        self.covariance.diagonal().map(f64::sqrt)
    }

    /// The attitude (body to NED) of the three angles.
    pub fn attitude(&self) -> UnitQuaternion<f64> {
        UnitQuaternion::from_euler_angles(self.roll, self.pitch, self.heading)
    }

    /// The map M from small Euler-angle changes (δφ, δθ, δψ) to the rotation vector of the
    /// NED frame they make, C(e + δe) C(e)ᵀ ≈ I + [(M δe)×]: its columns are the roll axis
    /// R_z(ψ) R_y(θ) x, the pitch axis R_z(ψ) y and the down axis z, in NED.
    pub fn euler_to_rotation(&self) -> Matrix3<f64> {
        let (st, ct) = self.pitch.sin_cos();
        let (sp, cp) = self.heading.sin_cos();
        Matrix3::new(ct * cp, -sp, 0.0, ct * sp, cp, 0.0, -st, 0.0, 1.0)
    }

    /// The covariance of the attitude error in the error state's coordinates, δθ with
    /// C_true = (I + [δθ×]) Ĉ: M Σ Mᵀ for Σ = [`Alignment::covariance`] and
    /// M = [`Alignment::euler_to_rotation`].
    pub fn attitude_covariance(&self) -> Matrix3<f64> {
        let M = self.euler_to_rotation();
        let P = M * self.covariance * M.transpose();
        (P + P.transpose()) * 0.5
    }

    /// The initial covariance P0 of an [`Ins`] started at this attitude with zero bias
    /// estimates: independent position (m), velocity (m/s) and gyro-bias (rad/s) errors of
    /// σ `position`, `velocity`, `gyro_bias`; the attitude block
    /// [`Alignment::attitude_covariance`]; the accelerometer bias σ of the alignment; and the
    /// covariance of the attitude with the accelerometer bias, Cov(δθ, δb_a) = −σ_ba² M J_f
    /// (J_f = [`Alignment::accel_jacobian`]). The last is what levelling leaves behind: a
    /// horizontal accelerometer bias b tilts the levelled frame by about b/g, so tilt and bias
    /// are known together far better than each alone (at rest only their sum is observable).
    ///
    /// For [`Ins::with_covariance`]; it is positive definite when the accelerometer's white
    /// noise and the heading's variance are nonzero.
    pub fn initial_covariance(
        &self,
        position: f64,
        velocity: f64,
        gyro_bias: f64,
    ) -> SMatrix<f64, 15, 15> {
        let s = Ins::initial_sigmas(position, velocity, 0.0, 0.0, self.accel_bias_std, gyro_bias);
        let mut P = SMatrix::<f64, 15, 15>::from_diagonal(&s.component_mul(&s));
        let cross = -(self.euler_to_rotation() * self.accel_jacobian) * self.accel_bias_std.powi(2);
        P.fixed_view_mut::<3, 3>(State::DTH, State::DTH)
            .copy_from(&self.attitude_covariance());
        P.fixed_view_mut::<3, 3>(State::DTH, State::DBA)
            .copy_from(&cross);
        P.fixed_view_mut::<3, 3>(State::DBA, State::DTH)
            .copy_from(&cross.transpose());
        P
    }
}

/// The mean of `read` over the epochs of `span` that have a reading, and their number; an
/// error names the first non-finite reading by its epoch's index.
fn span_mean(
    span: &[Epoch],
    read: impl Fn(&Epoch) -> Option<Vector3<f64>>,
    what: &'static str,
) -> Result<(Vector3<f64>, usize)> {
    let mut sum = Vector3::zeros();
    let mut n = 0;
    for (index, e) in span.iter().enumerate() {
        if let Some(v) = read(e) {
            if !v.iter().all(|x| x.is_finite()) {
                return Err(estimator_core::Error::NonFinite { what, index });
            }
            sum += v;
            n += 1;
        }
    }
    if n == 0 {
        return Err(estimator_core::Error::InvalidArgument {
            what: "alignment span",
            reason: "holds no reading to average",
        });
    }
    Ok((sum / n as f64, n))
}

/// Coarse levelling of a mean specific force and its Jacobian ∂(φ, θ)/∂f (rows):
/// ∂φ/∂f = (0, f_z, −f_y)/(f_y² + f_z²), ∂θ/∂f = (ρ, −f_x f_y/ρ, −f_x f_z/ρ)/|f|² with
/// ρ = √(f_y² + f_z²). Fails where roll is undefined (ρ = 0: pitch ±90° or no force).
fn level_with_jacobian(f: &Vector3<f64>) -> Result<(f64, f64, Matrix3<f64>)> {
    let rho2 = f.y * f.y + f.z * f.z;
    let rho = rho2.sqrt();
    let n2 = f.norm_squared();
    if !(rho > 0.0 && rho2.is_finite()) {
        return Err(estimator_core::Error::InvalidArgument {
            what: "mean specific force",
            reason: "has no component across the body x axis (pitch ±90° or free fall): no roll",
        });
    }
    let (roll, pitch) = coarse_level(f);
    let mut J = Matrix3::zeros();
    J[(0, 1)] = f.z / rho2;
    J[(0, 2)] = -f.y / rho2;
    J[(1, 0)] = rho / n2;
    J[(1, 1)] = -f.x * f.y / (rho * n2);
    J[(1, 2)] = -f.x * f.z / (rho * n2);
    Ok((roll, pitch, J))
}

/// Roll and pitch by coarse levelling of the mean specific force of the stationary span `span`
/// (the course's tan φ = −f_y/f_z, tan θ = f_x/√(f_y² + f_z²), see [`coarse_level`]), with a
/// heading `heading` (rad) of σ `heading_std` given by the caller: a guess with a large σ when
/// it is unknown, to be set later (e.g. by [`Ins::set_heading`] from the GNSS velocity once
/// moving).
///
/// The error of each angle is first order in the error δf̄ of the mean specific force, whose
/// covariance is (σ_f²/N + σ_ba²) I for N samples of white σ_f and a bias of σ_ba:
/// Σ = J_f Σ_f J_fᵀ, which for a body at rest is σ_θ = √(σ_f²/N + σ_ba²)/g and
/// σ_φ = √(σ_f²/N + σ_ba²)/(g cos θ), independent.
///
/// Fails on an empty span, a non-finite reading, a mean force with no component across the
/// body x axis, a bad configuration or a heading σ that is negative or not finite.
pub fn level(
    span: &[Epoch],
    cfg: &AlignmentConfig,
    heading: f64,
    heading_std: f64,
) -> Result<Alignment> {
    cfg.check()?;
    if !(heading.is_finite() && heading_std.is_finite() && heading_std >= 0.0) {
        return Err(estimator_core::Error::InvalidArgument {
            what: "given heading",
            reason: "the heading and its σ must be finite, the σ nonnegative",
        });
    }
    let (f, n) = span_mean(span, |e| Some(e.f), "accelerometer reading")?;
    let (roll, pitch, J) = level_with_jacobian(&f)?;
    let var_f = cfg.accel_std.powi(2) / n as f64 + cfg.accel_bias_std.powi(2);
    let mut covariance = J * J.transpose() * var_f;
    covariance[(2, 2)] = heading_std * heading_std;
    Ok(Alignment {
        roll,
        pitch,
        heading: estimator_core::wrap_angle(heading),
        covariance,
        accel_jacobian: J,
        accel_bias_std: cfg.accel_bias_std,
        accel_samples: n,
        mag_samples: 0,
    })
}

/// The initial alignment at rest: roll and pitch by coarse levelling of the span's mean
/// specific force (as [`level`]), the heading from its mean magnetometer reading m̄ levelled
/// by them plus the declination (as [`heading_from_magnetometer`]:
/// m_l = R_y(θ) R_x(φ) m̄, ψ = atan2(−m_l,y, m_l,x) + D), each with its σ.
///
/// The heading's error is first order in the magnetometer's error, in the roll and pitch
/// errors and in the declination's: with B_h = |m_l,xy| the horizontal field,
/// ∂ψ/∂m = (m_l,y L₁ − m_l,x L₂)/B_h² (L₁, L₂ the first two rows of the levelling rotation),
/// ∂ψ/∂φ = sin θ + cos θ m_l,x m_l,z / B_h², ∂ψ/∂θ = m_l,y m_l,z / B_h², so
///
/// σ_ψ² = (σ_m²/N_m + σ_mb²)/B_h² + (∂ψ/∂φ, ∂ψ/∂θ) Σ_φθ (∂ψ/∂φ, ∂ψ/∂θ)ᵀ + σ_D²,
///
/// for N_m readings of white σ_m, a hard-iron residual σ_mb and a declination σ_D. For a
/// level body the middle term is tan² I (σ_f²/N + σ_ba²)/g²: a tilt error leaks the vertical
/// field into the horizontal one, tan I ≈ 2.2 times at 66° of inclination. The heading's
/// error is correlated with the roll and pitch errors through it, and [`Alignment::covariance`]
/// keeps that.
///
/// Fails (never panics) on an empty span or one without magnetometer readings, a non-finite
/// reading, a mean force with no component across the body x axis, a bad configuration, or a
/// levelled field steeper than [`AlignmentConfig::max_inclination`] (too close to vertical to
/// give a heading).
pub fn align(span: &[Epoch], cfg: &AlignmentConfig) -> Result<Alignment> {
    let mut a = level(span, cfg, 0.0, 0.0)?;
    let (m, n_m) = span_mean(span, |e| e.mag, "magnetometer reading")?;
    let L = UnitQuaternion::from_euler_angles(a.roll, a.pitch, 0.0)
        .to_rotation_matrix()
        .into_inner();
    let ml = L * m;
    let bh2 = ml.x * ml.x + ml.y * ml.y;
    let bh = bh2.sqrt();
    // The readings are finite, so neither side is NaN.
    if bh <= ml.norm() * cfg.max_inclination.cos() {
        return Err(estimator_core::Error::InvalidArgument {
            what: "magnetic field",
            reason: "too close to vertical (or zero) to give a heading",
        });
    }
    let (st, ct) = a.pitch.sin_cos();
    let d_roll = st + ct * ml.x * ml.z / bh2;
    let d_pitch = ml.y * ml.z / bh2;
    // The heading row of ∂(φ, θ, ψ)/∂f̄ through the levelling.
    let row = a.accel_jacobian.row(0) * d_roll + a.accel_jacobian.row(1) * d_pitch;
    a.accel_jacobian.set_row(2, &row);
    let var_f = cfg.accel_std.powi(2) / a.accel_samples as f64 + cfg.accel_bias_std.powi(2);
    let var_m = (cfg.mag_std.powi(2) / n_m as f64 + cfg.mag_bias_std.powi(2)) / bh2;
    let mut covariance = a.accel_jacobian * a.accel_jacobian.transpose() * var_f;
    covariance[(2, 2)] += var_m + cfg.declination_std.powi(2);
    a.covariance = covariance;
    a.heading = estimator_core::wrap_angle(heading_from_magnetometer(
        &m,
        a.roll,
        a.pitch,
        cfg.declination,
    ));
    a.mag_samples = n_m;
    Ok(a)
}
