//! Part (b) of the module docs: the closed-loop error-state [`Ahrs`], its start from one
//! accelerometer and magnetometer reading (TRIAD), and the angle helpers.

use super::attitude::{self, State};
use super::{AhrsConfig, MagMode};
use estimator_core::eskf::Eskf;
use estimator_core::gating::{Gate, GateLog};
use estimator_core::nalgebra::{
    Matrix1, Matrix3, SMatrix, SVector, UnitQuaternion, Vector1, Vector3,
};
use estimator_core::rotation::At;
use estimator_core::{Innovation, ProcessNoise, QNoise, Result, Update};

/// The rotation about the vertical (z) axis by `angle`.
fn rot_z(angle: f64) -> UnitQuaternion<f64> {
    UnitQuaternion::from_axis_angle(&Vector3::z_axis(), angle)
}

/// The attitude q_nav←body (ENU) from one accelerometer and one magnetometer reading (TRIAD:
/// up along f, east along m × up, north = up × east), with the frame's north `declination`
/// west of magnetic north. Fails (returns `None`) if either reading is zero or they are
/// parallel.
pub fn attitude_from_acc_mag(
    f: &Vector3<f64>,
    m: &Vector3<f64>,
    declination: f64,
) -> Option<UnitQuaternion<f64>> {
    // ANCHOR: real_ahrs_triad
    let up = f.try_normalize(1e-12)?;
    let east = m.cross(&up).try_normalize(1e-9)?;
    let north = up.cross(&east);
    let R_bn = Matrix3::from_columns(&[east, north, up]);
    let q_mag = UnitQuaternion::from_matrix(&R_bn.transpose());
    Some(rot_z(-declination) * q_mag)
    // ANCHOR_END: real_ahrs_triad
}

// ANCHOR: ahrs_reset
/// Clamps each axis of the bias estimate of `x` to ±`max` (after an injection); whether one was
/// beyond it. (The injection x̂ ← x̂ ⊕ δx and the reset P ← J P Jᵀ, J = blockdiag(I − [δθ/2]×,
/// I), are generated for [`attitude::State`], a state with a rotation field.)
fn clamp_bias(x: &mut State, max: f64) -> bool {
    let beyond = x.b.iter().any(|b| b.abs() > max);
    if beyond {
        x.b = x.b.map(|b| b.clamp(-max, max));
    }
    beyond
}
// ANCHOR_END: ahrs_reset

/// The error-state AHRS of part (b): the nominal [`attitude::State`] (quaternion and gyro
/// bias) and the EKF over its error (δθ, δb), injected and reset after every accepted update
/// (an [`Eskf`]).
#[derive(Debug, Clone)]
pub struct Ahrs {
    eskf: Eskf<State, 6>,
    cfg: AhrsConfig,
    m_n: Vector3<f64>,
    gate: Option<Gate>,
    log: GateLog,
    /// Reference magnitude and dip (rad) of the field for the disturbance detector.
    mag_reference: (f64, f64),
    /// Time of the last accepted magnetometer reading (or of the start).
    last_mag_accept: f64,
    /// Time and heading innovation (rad) of the detector-clean readings the gate rejected
    /// since then, over the last `mag_reacquire_after`.
    rejected_innovations: std::collections::VecDeque<(f64, f64)>,
    /// Time the body has been at rest so far (s).
    rest_for: f64,
    /// The recent mean of (|f| − g)² and the step it is averaged over.
    motion: f64,
    last_dt: f64,
    stats: AhrsStats,
}

/// What the robustness measures of an [`Ahrs`] did, counted over its run.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct AhrsStats {
    /// Magnetometer readings not fused because the disturbance detector flagged them (the
    /// magnitude or dip far from the reference).
    pub mag_disturbed: usize,
    /// Re-acquisitions of the heading (variance inflated after a run of gate rejections).
    pub mag_reacquisitions: usize,
    /// The first re-acquisition time (s).
    pub first_reacquisition: Option<f64>,
    /// Zero-rate updates fused at rest.
    pub rest_updates: usize,
    /// Bias estimates clamped to `max_gyro_bias`.
    pub bias_clamps: usize,
}

impl Ahrs {
    /// A filter at attitude `q` (q_nav←body, ENU), gyro bias `bias`, with the Earth field `m_n`
    /// in ENU (the vector magnetometer mode's reference, and the disturbance detector's first
    /// magnitude and dip); P0 from the config's initial σ.
    ///
    /// Fails if a setting is out of range ([`AhrsConfig::validate`]).
    pub fn new(
        q: UnitQuaternion<f64>,
        bias: Vector3<f64>,
        m_n: Vector3<f64>,
        cfg: AhrsConfig,
    ) -> Result<Ahrs> {
        cfg.validate()?;
        let gate = cfg.mag_gate.map(Gate::new).transpose()?;
        let (sa, sb) = (cfg.initial_attitude_std, cfg.initial_bias_std);
        let mut variances = SVector::<f64, 6>::zeros();
        variances.fixed_rows_mut::<3>(State::Q).fill(sa * sa);
        variances.fixed_rows_mut::<3>(State::B).fill(sb * sb);
        let P0 = SMatrix::<f64, 6, 6>::from_diagonal(&variances);
        Ok(Ahrs {
            eskf: Eskf::new(State { q, b: bias }, P0)?,
            cfg,
            m_n,
            gate,
            log: GateLog::new(),
            mag_reference: (m_n.norm(), dip(&m_n)),
            last_mag_accept: 0.0,
            rejected_innovations: std::collections::VecDeque::new(),
            rest_for: 0.0,
            motion: 0.0,
            last_dt: 0.0,
            stats: AhrsStats::default(),
        })
    }

    /// Initialises from the first accelerometer and magnetometer readings, as the published
    /// Madgwick/Mahony filters do: the attitude by [`attitude_from_acc_mag`], zero gyro bias,
    /// and the reference field m_n = R₀ m (its magnitude and inclination as read).
    ///
    /// Fails if the readings are non-finite, zero or parallel, or as [`Ahrs::new`].
    pub fn from_first_sample(f: &Vector3<f64>, m: &Vector3<f64>, cfg: AhrsConfig) -> Result<Ahrs> {
        let bad = estimator_core::Error::InvalidArgument {
            what: "first accelerometer/magnetometer sample",
            reason: "non-finite, zero or parallel readings give no attitude",
        };
        if !(f.iter().chain(m.iter()).all(|c| c.is_finite())) {
            return Err(bad);
        }
        let q = attitude_from_acc_mag(f, m, cfg.declination).ok_or(bad)?;
        Ahrs::new(q, Vector3::zeros(), q * m, cfg)
    }

    /// Propagates over dt with the gyro reading `gyro` (rad/s, body frame), held over the step:
    /// the error covariance through [`attitude::Step`] at the nominal state, with the rate
    /// noise N²/dt + (k |ω̂|)² on the reading (k = `gyro_scale_std`, ω̂ = gyro − b̂), then the
    /// nominal state by the same step, q̂ ← q̂ ⊗ Exp(ω̂ dt).
    pub fn predict(&mut self, gyro: &Vector3<f64>, dt: f64) -> Result<()> {
        let x = *self.eskf.nominal();
        let w = gyro - x.b;
        let k = self.cfg.gyro_scale_std * w.norm();
        let sg2 = self.cfg.gyro_arw * self.cfg.gyro_arw / dt + k * k;
        let sb2 = self.cfg.gyro_bias_rw * self.cfg.gyro_bias_rw;
        let mut random_walk = SVector::<f64, 6>::zeros();
        random_walk.fixed_rows_mut::<3>(State::B).fill(sb2);
        let noise = ProcessNoise {
            input_variance: Vector3::repeat(sg2),
            random_walk,
        };
        let at = At {
            x,
            u: attitude::Input { gyro: *gyro },
            params: attitude::StepParams { dt },
        };
        self.eskf
            .predict(&attitude::Step, &at, QNoise::Diagonal(&noise))?;
        *self.eskf.nominal_mut() = attitude::Step.next(&at.x, &at.u, &at.params);
        self.last_dt = dt;
        // The rest detector and, at rest, the zero-rate update.
        if self.cfg.rest_rate > 0.0 && w.norm() < self.cfg.rest_rate {
            self.rest_for += dt;
        } else {
            self.rest_for = 0.0;
        }
        Ok(())
    }

    /// Fuses an accelerometer reading (m/s², body frame) as gravity, with σ² =
    /// `accel_std`² + k² mean((|f| − g)²) (k = `accel_motion_gain`, the mean over the last
    /// `accel_motion_time`), then resets. With the rest
    /// detector on, a reading far from g also ends a rest, and a gyro reading at rest is fused
    /// as the bias (call [`Ahrs::update_rest`] after this).
    pub fn update_accelerometer(&mut self, f: &Vector3<f64>) -> Result<Innovation<3>> {
        let dev = f.norm() - self.cfg.gravity;
        if dev.abs() > self.cfg.rest_accel {
            self.rest_for = 0.0;
        }
        let a = (self.last_dt / self.cfg.accel_motion_time).min(1.0);
        self.motion += a * (dev * dev - self.motion);
        let k2 = self.cfg.accel_motion_gain * self.cfg.accel_motion_gain;
        let s2 = self.cfg.accel_std * self.cfg.accel_std + k2 * self.motion;
        let params = At {
            x: *self.eskf.nominal(),
            u: (),
            params: attitude::AccelerometerParams {
                g_n: Vector3::new(0.0, 0.0, self.cfg.gravity),
            },
        };
        let R = Matrix3::identity() * s2;
        let tilt_only = self.cfg.accel_tilt_only;
        // Tilt only: the correction's part about the navigation vertical u = R̂ᵀ e_z dropped.
        let tilt = |n: &State, dx: &mut SVector<f64, 6>| {
            if tilt_only {
                let u = n.q.inverse() * Vector3::z();
                let mut dtheta = dx.fixed_rows_mut::<3>(State::Q);
                let vertical = u * u.dot(&dtheta);
                dtheta -= vertical;
            }
        };
        let report = self.eskf.fuse_adjusted(
            &attitude::Accelerometer,
            f,
            &params,
            &Update::with_r(&R),
            tilt,
        )?;
        self.bound_bias();
        Ok(report.innovation)
    }

    /// Whether the rest detector holds: |ω − b̂| below `rest_rate` and ||f| − g| below
    /// `rest_accel` for `rest_time` (never with `rest_rate` = 0).
    pub fn at_rest(&self) -> bool {
        self.cfg.rest_rate > 0.0 && self.rest_for >= self.cfg.rest_time
    }

    /// At rest ([`Ahrs::at_rest`]), fuses the gyro reading `gyro` as its bias (the zero-rate
    /// update [`attitude::GyroAtRest`], σ = `rest_rate_std`) and returns its innovation;
    /// otherwise does nothing and returns `None`.
    pub fn update_rest(&mut self, gyro: &Vector3<f64>) -> Result<Option<Innovation<3>>> {
        if !self.at_rest() {
            return Ok(None);
        }
        let s2 = self.cfg.rest_rate_std * self.cfg.rest_rate_std;
        let params = At {
            x: *self.eskf.nominal(),
            u: (),
            params: (),
        };
        let R = Matrix3::identity() * s2;
        let report = self
            .eskf
            .fuse(&attitude::GyroAtRest, gyro, &params, &Update::with_r(&R))?;
        self.bound_bias();
        self.stats.rest_updates += 1;
        Ok(Some(report.innovation))
    }

    /// Holds the gyro-bias estimate within `max_gyro_bias` after an injection, counting the
    /// clamps in [`AhrsStats::bias_clamps`].
    fn bound_bias(&mut self) {
        if clamp_bias(self.eskf.nominal_mut(), self.cfg.max_gyro_bias) {
            self.stats.bias_clamps += 1;
        }
    }

    /// Magnitude and dip of a magnetometer reading `m` (body frame) with the current tilt.
    fn magnitude_and_dip(&self, m: &Vector3<f64>) -> (f64, f64) {
        (m.norm(), dip(&(self.eskf.nominal().q * m)))
    }

    /// Whether the disturbance detector flags a reading of magnitude `norm` and dip `dip`:
    /// either too far from the reference.
    fn disturbed(&self, norm: f64, dip: f64) -> bool {
        let (n0, d0) = self.mag_reference;
        (norm - n0).abs() > self.cfg.mag_norm_tolerance * n0
            || (dip - d0).abs() > self.cfg.mag_dip_tolerance
    }

    /// Inflates the variance of the heading (the rotation about the navigation vertical, in
    /// the body frame u = R̂ᵀ e_z) to σ²: P_θθ += (σ² − uᵀ P_θθ u) u uᵀ when that is positive.
    fn inflate_heading(&mut self, std: f64) -> Result<()> {
        let u = self.eskf.nominal().q.inverse() * Vector3::z();
        let mut P = *self.eskf.covariance();
        let (i, j) = (State::Q, State::Q);
        let current = (u.transpose() * P.fixed_view::<3, 3>(i, j) * u)[(0, 0)];
        let add = std * std - current;
        if add > 0.0 {
            let mut block = P.fixed_view_mut::<3, 3>(i, j);
            block += u * u.transpose() * add;
            self.eskf.set_covariance(P)?;
        }
        Ok(())
    }

    /// Fuses a magnetometer reading (body frame) in the configured [`MagMode`] and returns its
    /// outcome with its NIS. In turn:
    ///
    /// 1. the disturbance detector: a reading whose magnitude or dip is far from the reference
    ///    is not fused (counted in [`AhrsStats::mag_disturbed`], NIS not computed: 0);
    /// 2. the gate, if one is configured, logged at time `t`;
    /// 3. re-acquisition: a reading that passed the detector but not the gate, more than
    ///    `mag_reacquire_after` after the last accepted reading, when the heading innovations
    ///    of the readings rejected over that window agree (circular spread below
    ///    `mag_reacquire_spread`), inflates the heading variance to `mag_reacquire_std`² and
    ///    goes through the gate again.
    ///
    /// An accepted reading is injected and reset, and moves the reference magnitude and dip
    /// towards its own with the time constant `mag_reference_time`; a rejected one leaves the
    /// filter unchanged.
    pub fn update_magnetometer(&mut self, m: &Vector3<f64>, t: f64) -> Result<MagOutcome> {
        // At the attitude before the update: the detector's magnitude and dip, and what an
        // accepted reading moves the reference towards.
        let (norm, dip) = self.magnitude_and_dip(m);
        if self.disturbed(norm, dip) {
            self.stats.mag_disturbed += 1;
            return Ok(MagOutcome {
                accepted: false,
                nis: 0.0,
                disturbed: true,
            });
        }
        let mut outcome = self.fuse_magnetometer(m, t)?;
        if !outcome.accepted {
            let window = self.cfg.mag_reacquire_after;
            let n = self.eskf.nominal().q * m;
            let nu = estimator_core::wrap_angle(n.x.atan2(n.y) - self.cfg.declination);
            let r = &mut self.rejected_innovations;
            r.push_back((t, nu));
            while r.front().is_some_and(|(t0, _)| *t0 < t - window) {
                r.pop_front();
            }
            let span = r.front().map_or(0.0, |(t0, _)| t - t0);
            if t - self.last_mag_accept > window && span >= 0.8 * window && r.len() >= 10 {
                // Circular spread: √(−2 ln |mean e^{iν}|).
                let (sin, cos) = r
                    .iter()
                    .fold((0.0, 0.0), |(s, c), (_, v)| (s + v.sin(), c + v.cos()));
                let resultant = sin.hypot(cos) / r.len() as f64;
                let spread = (-2.0 * resultant.min(1.0).ln()).max(0.0).sqrt();
                if spread < self.cfg.mag_reacquire_spread {
                    self.inflate_heading(self.cfg.mag_reacquire_std)?;
                    self.stats.mag_reacquisitions += 1;
                    self.stats.first_reacquisition.get_or_insert(t);
                    outcome = self.fuse_magnetometer(m, t)?;
                }
            }
        }
        if outcome.accepted {
            self.rejected_innovations.clear();
            let a = ((t - self.last_mag_accept).max(0.0) / self.cfg.mag_reference_time).min(1.0);
            let (n0, d0) = self.mag_reference;
            self.mag_reference = (n0 + a * (norm - n0), d0 + a * (dip - d0));
            self.last_mag_accept = t;
            self.bound_bias();
        }
        Ok(outcome)
    }

    /// One magnetometer update behind the gate (no detector, no re-acquisition), injected and
    /// reset if accepted.
    fn fuse_magnetometer(&mut self, m: &Vector3<f64>, t: f64) -> Result<MagOutcome> {
        let x = *self.eskf.nominal();
        let s2 = self.cfg.mag_std * self.cfg.mag_std;
        let o = match self.cfg.mag_mode {
            MagMode::Vector => {
                let params = At {
                    x,
                    u: (),
                    params: attitude::MagnetometerParams { m_n: self.m_n },
                };
                let R = Matrix3::identity() * s2;
                let gate = self.gate.as_ref();
                let o = self
                    .eskf
                    .update(&attitude::Magnetometer, m, &params, &R, gate)?;
                self.log.record("magnetometer", t, &o);
                (o.is_accepted(), o.innovation().nis)
            }
            MagMode::Heading => {
                // ANCHOR: real_ahrs_heading
                let n = x.q * m;
                let h2 = n.x * n.x + n.y * n.y;
                let psi = n.x.atan2(n.y);
                let d = self.cfg.declination;
                // An angle: its innovation z − h is wrapped by the measurement itself.
                let z = Vector1::new(psi);
                let floor = self.cfg.heading_floor_std;
                let R = Matrix1::new(s2 / h2 + floor * floor);
                let params = At {
                    x,
                    u: (),
                    params: attitude::MagYawParams { q_ref: x.q, psi: d },
                };
                // ANCHOR_END: real_ahrs_heading
                let gate = self.gate.as_ref();
                let o = self.eskf.update(&attitude::MagYaw, &z, &params, &R, gate)?;
                self.log.record("mag_heading", t, &o);
                (o.is_accepted(), o.innovation().nis)
            }
        };
        Ok(MagOutcome {
            accepted: o.0,
            nis: o.1,
            disturbed: false,
        })
    }

    /// What the robustness measures did so far.
    pub fn stats(&self) -> &AhrsStats {
        &self.stats
    }

    /// The reference magnitude and dip (rad, positive below the horizontal) of the
    /// disturbance detector.
    pub fn mag_reference(&self) -> (f64, f64) {
        self.mag_reference
    }

    /// The attitude estimate q_nav←body (ENU).
    pub fn attitude(&self) -> UnitQuaternion<f64> {
        self.eskf.nominal().q
    }

    /// The gyro-bias estimate (rad/s).
    pub fn gyro_bias(&self) -> Vector3<f64> {
        self.eskf.nominal().b
    }

    /// The covariance of the error state (δθ, δb).
    pub fn covariance(&self) -> &SMatrix<f64, 6, 6> {
        self.eskf.covariance()
    }

    /// The reference field m_n (ENU) of the vector magnetometer mode.
    pub fn reference_field(&self) -> Vector3<f64> {
        self.m_n
    }

    /// Accepted and rejected magnetometer updates.
    pub fn gate_log(&self) -> &GateLog {
        &self.log
    }

    /// The error state of a true attitude `q` and bias `b` relative to this filter's nominal:
    /// (Log(q̂⁻¹ q), b − b̂), the quantity its covariance describes.
    pub fn error_of(&self, q: &UnitQuaternion<f64>, b: &Vector3<f64>) -> SVector<f64, 6> {
        self.eskf.nominal().local(&State { q: *q, b: *b })
    }
}

/// The outcome of one magnetometer update.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MagOutcome {
    /// Whether it was fused.
    pub accepted: bool,
    /// Its NIS at the prior (0 when the disturbance detector stopped it before the gate).
    pub nis: f64,
    /// Whether the disturbance detector flagged it.
    pub disturbed: bool,
}

/// The dip of a field n given in ENU: the angle below the horizontal (rad).
fn dip(n: &Vector3<f64>) -> f64 {
    (-n.z).atan2(n.x.hypot(n.y))
}

/// An angle wrapped to (−π, π].
#[deprecated(since = "0.1.0", note = "use `estimator_core::wrap_angle`")]
pub fn wrap_angle(a: f64) -> f64 {
    estimator_core::wrap_angle(a)
}

/// Roll, pitch, yaw (ZYX, ENU; yaw from east towards north) of an attitude, for display.
pub fn euler_zyx(q: &UnitQuaternion<f64>) -> Vector3<f64> {
    let (r, p, y) = q.euler_angles();
    Vector3::new(r, p, y)
}
