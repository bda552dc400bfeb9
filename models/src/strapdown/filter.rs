//! The closed-loop error-state INS: the injection into the nominal state, the error model's step parameters, the propagation of the nominal state, and the filter.

use super::*;

// ANCHOR: gnss_ins_inject
/// The closed loop's injection x̂ ← x̂ ⊕ δx: the position moved by δp (NED metres), the velocity
/// and the biases corrected by δv, δb_a, δb_g, the attitude turned by δθ (q ← Exp(δθ) ⊗ q, the
/// rotation of C_true = (I + [δθ×]) Ĉ). [`Ins`] injects after every accepted update and resets
/// the error to zero; the lever-arm and tightly coupled filters inject their first 15
/// components through this.
impl Inject<15> for Nominal {
    fn inject(&mut self, dx: &SVector<f64, 15>) {
        let e = State::from_vector(dx);
        let lla = self.displaced(&e.dp);
        self.lat = lla.x;
        self.lon = lla.y;
        self.h = lla.z;
        self.v += e.dv;
        self.q = UnitQuaternion::from_scaled_axis(e.dth) * self.q;
        self.ba += e.dba;
        self.bg += e.dbg;
    }
}
// ANCHOR_END: gnss_ins_inject

/// The closed-loop error-state INS: a nominal state propagated by [`mechanise`] and a 15-state
/// EKF on its error, injected into the nominal state and reset after every update (an
/// [`Eskf`]).
#[derive(Debug, Clone)]
pub struct Ins {
    eskf: Eskf<Nominal, 15>,
    noise: ImuNoise,
    switches: Switches,
    /// The last bias-corrected body rate (for the lever arm's velocity).
    w: Vector3<f64>,
}

/// The parameters of the error model [`error_state::Step`] for a step of `dt` from the nominal
/// state `n` with the specific-force reading `f_meas` (the bias estimate `n.ba` is removed), the
/// effects `switches` and the bias Gauss–Markov factors of `noise`. [`Ins::step_params`] is this
/// at the filter's own nominal state; an open-loop filter calls it at its free-running one.
///
/// # Errors
///
/// A `dt` that is not finite and nonnegative (from the Gauss–Markov discretisation).
pub fn step_params(
    n: &Nominal,
    noise: &ImuNoise,
    switches: Switches,
    f_meas: &Vector3<f64>,
    dt: f64,
) -> Result<error_state::StepParams> {
    let (rm, rn) = radii(n.lat);
    let (earth, transport, coriolis) = switches.factors();
    Ok(error_state::StepParams {
        dt,
        n: error_state::StepNominal {
            lat: n.lat,
            h: n.h,
            rm,
            rn,
            v: n.v,
            c: n.rotation(),
            f: f_meas - n.ba,
            earth,
            transport,
            coriolis,
            phi_a: noise.accel_bias.discretise(dt)?.phi,
            phi_g: noise.gyro_bias.discretise(dt)?.phi,
        },
    })
}

/// The nominal state through one step of [`mechanise`] with the IMU sample (`f_meas`,
/// `w_meas`) taken at the start of the step, its bias estimates decayed by the Gauss–Markov
/// factors of the error model's step `n`, as the error model assumes. Gives the bias-corrected
/// body rate at the start, ŵ = ω_meas − b̂_g. Every INS filter of the crate propagates its
/// nominal state this way.
pub(crate) fn advance(
    nominal: &mut Nominal,
    f_meas: &Vector3<f64>,
    w_meas: &Vector3<f64>,
    dt: f64,
    switches: Switches,
    n: &error_state::StepNominal,
) -> Vector3<f64> {
    let mut next = mechanise(nominal, f_meas, w_meas, dt, switches);
    next.ba *= n.phi_a;
    next.bg *= n.phi_g;
    let w = w_meas - nominal.bg;
    *nominal = next;
    w
}

impl Ins {
    /// Standard deviations of the initial error: position (m), velocity (m/s), roll and pitch
    /// (rad), heading (rad), accelerometer bias (m/s²), gyro bias (rad/s).
    pub fn initial_sigmas(
        position: f64,
        velocity: f64,
        tilt: f64,
        heading: f64,
        accel_bias: f64,
        gyro_bias: f64,
    ) -> SVector<f64, 15> {
        State {
            dp: Vector3::repeat(position),
            dv: Vector3::repeat(velocity),
            dth: Vector3::new(tilt, tilt, heading),
            dba: Vector3::repeat(accel_bias),
            dbg: Vector3::repeat(gyro_bias),
        }
        .to_vector()
    }

    /// A filter starting at `nominal` with independent initial errors of standard deviations
    /// `sigmas` (see [`Ins::initial_sigmas`]). Fails if a σ is negative or non-finite.
    pub fn new(
        nominal: Nominal,
        sigmas: SVector<f64, 15>,
        noise: ImuNoise,
        switches: Switches,
    ) -> Result<Ins> {
        let P0 = SMatrix::<f64, 15, 15>::from_diagonal(&sigmas.component_mul(&sigmas));
        Ins::with_covariance(nominal, P0, noise, switches)
    }

    /// A filter starting at `nominal` with the initial error covariance `P0` (e.g.
    /// [`Alignment::initial_covariance`], which correlates the levelled tilt with the
    /// accelerometer bias). Fails unless `P0` is finite, symmetric and positive definite.
    pub fn with_covariance(
        nominal: Nominal,
        P0: SMatrix<f64, 15, 15>,
        noise: ImuNoise,
        switches: Switches,
    ) -> Result<Ins> {
        Ok(Ins {
            eskf: Eskf::new(nominal, P0)?,
            noise,
            switches,
            w: Vector3::zeros(),
        })
    }

    /// The nominal state (after the last injection).
    pub fn nominal(&self) -> &Nominal {
        self.eskf.nominal()
    }

    /// The covariance P of the error state.
    pub fn covariance(&self) -> &SMatrix<f64, 15, 15> {
        self.eskf.covariance()
    }

    /// The switches the filter runs with.
    pub fn switches(&self) -> Switches {
        self.switches
    }

    /// The last bias-corrected body rate ω̂_ib (rad/s).
    pub fn body_rate(&self) -> Vector3<f64> {
        self.w
    }

    /// The parameters of the error model for a step from the current nominal state.
    pub fn step_params(&self, f_meas: &Vector3<f64>, dt: f64) -> Result<error_state::StepParams> {
        step_params(self.eskf.nominal(), &self.noise, self.switches, f_meas, dt)
    }

    /// Propagates over `dt` with the IMU sample (`f_meas`, `w_meas`) taken at the start of the
    /// step: the error covariance through the error model at the current nominal state, then
    /// the nominal state through [`mechanise`] (the bias estimates decay with their
    /// Gauss–Markov factor, as the error model assumes).
    pub fn predict(&mut self, f_meas: &Vector3<f64>, w_meas: &Vector3<f64>, dt: f64) -> Result<()> {
        let params = self.step_params(f_meas, dt)?;
        let noise = self.noise.process_noise(dt)?;
        self.eskf
            .predict(&error_state::Step, &params, QNoise::Diagonal(&noise))?;
        self.w = advance(
            self.eskf.nominal_mut(),
            f_meas,
            w_meas,
            dt,
            self.switches,
            &params.n,
        );
        Ok(())
    }

    /// Fuses a GNSS antenna position `lla` (latitude, longitude in rad, height in m) with NED
    /// covariance `R` (m²) through the lever arm `lever` (body frame, m), behind `gate` if one
    /// is given; on acceptance the error is injected and reset.
    pub fn update_position(
        &mut self,
        lla: &Vector3<f64>,
        R: &Matrix3<f64>,
        lever: &Vector3<f64>,
        gate: Option<&Gate>,
    ) -> Result<Gated<3>> {
        let n = self.eskf.nominal();
        let z = n.ned_offset_of(lla);
        let params = error_state::PositionParams {
            c: n.rotation(),
            lever: *lever,
        };
        self.eskf
            .update(&error_state::Position, &z, &params, R, gate)
    }

    /// Fuses a GNSS antenna velocity `v` (NED, m/s) with covariance `R` through the lever arm,
    /// behind `gate` if one is given; on acceptance the error is injected and reset.
    pub fn update_velocity(
        &mut self,
        v: &Vector3<f64>,
        R: &Matrix3<f64>,
        lever: &Vector3<f64>,
        gate: Option<&Gate>,
    ) -> Result<Gated<3>> {
        let n = self.eskf.nominal();
        let z = v - n.v;
        let (wie, wen) = n.rates(self.switches);
        let params = error_state::VelocityParams {
            c: n.rotation(),
            w: self.w,
            w_in: wie + wen,
            lever: *lever,
        };
        self.eskf
            .update(&error_state::Velocity, &z, &params, R, gate)
    }

    /// Fuses a measurement `z` of any error-state model `model` (e.g. a vehicle constraint
    /// written in the model language over the same 15 states) with covariance `R`, behind `gate`
    /// if one is given; on acceptance the error is injected and reset. The innovation is
    /// z − h(δx = 0), so `z` is the measured value minus the nominal state's prediction of it
    /// whenever the model's h is written as a function of the error alone.
    pub fn update_with<M: estimator_core::Measurement<15, NZ>, const NZ: usize>(
        &mut self,
        model: &M,
        z: &SVector<f64, NZ>,
        params: &M::Params,
        R: &SMatrix<f64, NZ, NZ>,
        gate: Option<&Gate>,
    ) -> Result<Gated<NZ>> {
        self.eskf.update(model, z, params, R, gate)
    }

    /// Sets the nominal heading to `heading` (rad), keeping roll and pitch (a rotation of the
    /// attitude about the NED down axis), and restarts the heading error's uncertainty at
    /// `sigma` (rad): its variance becomes σ² and its covariances with the other states zero.
    /// The tilt error turns with the heading: it is an error of the levelled frame, so the
    /// horizontal attitude error δθ_N, δθ_E and its covariances are rotated by the same turn
    /// about down (P ← T P Tᵀ with T = R_z(ψ − ψ̂) on the attitude block) before the heading's
    /// are restarted; a large turn would otherwise leave the tilt's covariance with the
    /// accelerometer bias pointing the wrong way.
    /// For a heading alignment made once the vehicle moves (e.g. from the GNSS velocity).
    ///
    /// It does not undo what a wrong heading did before: an INS propagated with its heading
    /// wrong by Δ compensates the horizontal Earth rate in the wrong direction and tilts by up
    /// to 2 Ω cos φ |sin(Δ/2)| per second (0.1 mrad/s at 40°), and a linearisation about the
    /// wrong heading does not describe that for a large Δ; so set the heading as soon as the
    /// filter starts (after [`level`]ling), or while its error is still small. The position
    /// and velocity integrated along a wrong heading are restarted by [`Ins::reset_to_fix`].
    ///
    /// Fails if `heading` is not finite or `sigma` is not finite and positive.
    pub fn set_heading(&mut self, heading: f64, sigma: f64) -> Result<()> {
        if !(heading.is_finite() && sigma.is_finite() && sigma > 0.0) {
            return Err(estimator_core::Error::InvalidArgument {
                what: "heading",
                reason: "the heading must be finite and its σ finite and positive",
            });
        }
        let yaw = self.eskf.nominal().q.euler_angles().2;
        let turn = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), heading - yaw);
        let mut T = SMatrix::<f64, 15, 15>::identity();
        T.fixed_view_mut::<3, 3>(State::DTH, State::DTH)
            .copy_from(&turn.to_rotation_matrix().into_inner());
        let P = T * self.eskf.covariance() * T.transpose();
        let mut P = (P + P.transpose()) * 0.5;
        // The heading error: the rotation about down, the third component of δθ.
        let heading_error = State::DTH + 2;
        P.row_mut(heading_error).fill(0.0);
        P.column_mut(heading_error).fill(0.0);
        P[(heading_error, heading_error)] = sigma * sigma;
        self.eskf.set_covariance(P)?;
        let n = self.eskf.nominal_mut();
        n.q = turn * n.q;
        Ok(())
    }

    /// Restarts the position and velocity at the GNSS fix `fix` of the antenna, moved to the IMU
    /// through the lever arm `lever` (body frame) at the current attitude and body rate (the
    /// inverse of [`Nominal::antenna`]), and their uncertainty at the fix's covariances: the
    /// position and velocity variances become R_p and R_v, their covariances with the other
    /// states zero. For the heading alignment once moving: a filter that ran with its heading
    /// unknown integrated the accelerations in a wrong direction, an error no linearisation
    /// about that heading describes, so after [`Ins::set_heading`] the position and velocity
    /// are taken afresh from the same fix (which is then not fused again). Fails if the fix
    /// is not finite or its σ are negative.
    pub fn reset_to_fix(&mut self, fix: &Fix, lever: &Vector3<f64>) -> Result<()> {
        let finite = fix
            .lla
            .iter()
            .chain(fix.velocity.iter())
            .chain(lever.iter());
        if !finite.into_iter().all(|v| v.is_finite()) {
            return Err(estimator_core::Error::NonFinite {
                what: "fix or lever arm",
                index: 0,
            });
        }
        let nominal = *self.eskf.nominal();
        let c = nominal.rotation();
        let cl = c * lever;
        let at = Nominal {
            lat: fix.lla.x,
            lon: fix.lla.y,
            h: fix.lla.z,
            ..nominal
        };
        let lla = at.displaced(&-cl);
        // The rates at the new position and velocity: the transport rate depends on the
        // velocity being solved for, so two fixed-point steps (each shrinks the error by
        // |C l|/R ≈ 10⁻⁷).
        let mut n = Nominal {
            lat: lla.x,
            lon: lla.y,
            h: lla.z,
            v: fix.velocity,
            ..nominal
        };
        for _ in 0..2 {
            let (wie, wen) = n.rates(self.switches);
            n.v = fix.velocity - c * self.w.cross(lever) + (wie + wen).cross(&cl);
        }
        // Position and velocity: the rows and columns from δp to the end of δv.
        let mut P = *self.eskf.covariance();
        for i in State::DP..State::DV + 3 {
            P.row_mut(i).fill(0.0);
            P.column_mut(i).fill(0.0);
        }
        P.fixed_view_mut::<3, 3>(State::DP, State::DP)
            .copy_from(&fix.position_covariance());
        P.fixed_view_mut::<3, 3>(State::DV, State::DV)
            .copy_from(&fix.velocity_covariance());
        self.eskf.set_covariance(P)?;
        *self.eskf.nominal_mut() = n;
        Ok(())
    }

    /// The current error estimate δx (zero after every injection).
    pub fn error_estimate(&self) -> &SVector<f64, 15> {
        self.eskf.error()
    }

    /// The error of this filter against a true state, in the error state's coordinates
    /// (truth − estimate, the attitude as the rotation vector of C_true Ĉᵀ), including any
    /// error estimate not yet injected: the vector whose NEES against P measures consistency.
    pub fn error_against(&self, truth: &Nominal) -> SVector<f64, 15> {
        self.eskf.nominal().error_to(truth) - self.eskf.error()
    }
}
