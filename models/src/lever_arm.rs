//! The lever arm between the IMU and the GNSS antenna estimated as three extra states of the
//! strapdown error-state INS: 18 states, closed loop.
//!
//! # Design
//!
//! - **Error state** ([`error_state`], written in the model language): the 15 states of
//!   [`crate::strapdown::error_state`] (δp, δv, δθ, δb_a, δb_g) and δl, the error of the lever
//!   arm estimate in the body frame (m), a random walk of very small intensity (the lever arm is
//!   constant; the walk only keeps the filter from locking on its first estimate). The process is
//!   the strapdown one, term for term, with δl⁺ = δl; the nominal quantities are runtime
//!   parameters ([`error_state::StepParams`] has the fields of the strapdown one). The test
//!   `tests/tests/all/lever_arm.rs` checks the upper-left 15 × 15 block of F and G against the
//!   strapdown model's at random points, so the two cannot drift apart.
//! - **Measurements**: the GNSS antenna position z = δp + C_true (l̂ + δl) and velocity
//!   z = δv + C_true (ω_true × (l̂ + δl)) − ω_in × (C_true (l̂ + δl)) about the nominal IMU
//!   position and velocity, with the estimated lever arm l̂ as a parameter.
//! - **Closed loop** ([`Ins`]): after each update the error estimate, δl included, is injected
//!   into the nominal state and the lever arm estimate and reset to zero.
//!
//! # Observability
//!
//! The antenna position is p + C l: a lever-arm error is told apart from a position error only
//! by the rotation C, and the velocity sees l only through ω × l. On a straight line at constant
//! speed C is constant and ω = 0, so δl is one with δp and stays at its prior. A
//! figure-of-eight turns C about the vertical through every heading: the horizontal components
//! of l become observable and converge. The vertical component is turned only by the roll and
//! pitch (small for a car), so it stays poorly determined on a flat figure-of-eight too; the
//! filter reports both through its covariance ([`Ins::lever_sigma`]).
//!
//! # Example
//!
//! Two figures of eight starting 0.3 m off in every component of the lever arm.
//!
//! ```
//! use estimator_core::nalgebra::Vector3;
//! use estimator_models::lever_arm::Ins;
//! use estimator_models::strapdown::{simulate, Ins as Ins15, Nominal, SimConfig, Switches};
//!
//! let cfg = SimConfig { duration: 130.0, imu_rate: 50.0, ..SimConfig::default() };
//! let data = simulate(&cfg, 7).unwrap();
//! let start = Nominal { ba: Vector3::zeros(), bg: Vector3::zeros(), ..data[0].truth };
//! let sigmas = Ins::initial_sigmas(
//!     &Ins15::initial_sigmas(0.5, 0.05, 0.005, 0.01, 1e-3, 1e-5), 0.3);
//! let guess = cfg.lever + Vector3::new(0.3, -0.3, 0.3);
//! let mut ins = Ins::new(start, guess, sigmas, cfg.noise, 1e-5, Switches::ALL).unwrap();
//! for e in &data[..data.len() - 1] {
//!     if let Some(fix) = &e.gnss {
//!         ins.update_position(&fix.lla, &fix.position_covariance(), None).unwrap();
//!         ins.update_velocity(&fix.velocity, &fix.velocity_covariance(), None).unwrap();
//!     }
//!     ins.predict(&e.f, &e.w, cfg.imu_dt()).unwrap();
//! }
//! let (error, sigma) = (ins.lever() - cfg.lever, ins.lever_sigma());
//! // The horizontal components are calibrated to centimetres...
//! assert!(error.x.abs() < 3.0 * sigma.x && error.y.abs() < 3.0 * sigma.y);
//! assert!(sigma.x < 0.04 && sigma.y < 0.04);
//! // ...the vertical one, turned only by the small roll and pitch, much less so.
//! assert!(sigma.z > 3.0 * sigma.x.max(sigma.y));
//! ```
#![allow(non_snake_case)]

use crate::strapdown::{
    advance, ins_part, simulate_with, with_ins_part, Epoch, ImuNoise, Nominal, SimConfig, Switches,
};
use error_state::State;
use estimator_core::eskf::{Eskf, Inject};
use estimator_core::gating::{Gate, Gated};
use estimator_core::model;
use estimator_core::nalgebra::{Matrix3, SMatrix, SVector, Vector3};
use estimator_core::{ProcessNoise, QNoise, Result};

/// The 18-state error model: the strapdown 15 and the lever arm error, the IMU noise as input,
/// the GNSS antenna position and velocity through the estimated lever arm.
#[model]
pub mod error_state {
    use estimator_core::nalgebra::{Matrix3, Vector3};

    // ANCHOR: lever_arm_composed
    /// The strapdown model's error state and its step, inlined from it.
    #[helpers]
    use crate::strapdown::error_state::{step as ins_step, State as Ins15};
    /// The strapdown model's IMU noise input and the nominal quantities its step takes: this
    /// model's input and step parameters too.
    #[helpers]
    pub use crate::strapdown::error_state::{Input, StepNominal};

    /// The error state: the strapdown 15 (true = nominal + error; attitude:
    /// C_true = (I + [δθ×]) Ĉ), then the lever arm: l_true = l̂ + δl.
    pub struct State {
        /// The strapdown error state δp, δv, δθ, δb_a, δb_g, its components by their own names.
        #[flatten]
        pub ins: Ins15,
        /// Lever arm error, body frame (m): constant up to a very small random walk.
        #[random_walk(std = 1e-5)]
        pub dl: Vector3<f64>,
    }

    /// One step of the error: the strapdown model's step (same parameters), with the lever arm
    /// error carried over: δl⁺ = δl.
    #[process]
    pub fn step(x: &State, u: &Input, dt: f64, n: &StepNominal) -> State {
        State {
            ins: ins_step(&x.ins, u, dt, n),
            dl: x.dl,
        }
    }
    // ANCHOR_END: lever_arm_composed

    // ANCHOR: lever_arm_measurements
    /// The strapdown model's antenna position and velocity, through a known lever arm.
    #[helpers]
    use crate::strapdown::error_state::{position as ins_position, velocity as ins_velocity};

    /// GNSS antenna position in NED about the nominal IMU position through the estimated lever
    /// arm `lever` (l̂): the strapdown model's z = δp + C_true l with l = l̂ + δl. The innovation
    /// is z − Ĉ l̂.
    #[measurement(std = 0.5)]
    pub fn position(x: &State, c: &Matrix3<f64>, lever: &Vector3<f64>) -> Vector3<f64> {
        ins_position(&x.ins, c, &(lever + x.dl))
    }

    /// GNSS antenna velocity minus the nominal IMU velocity through the estimated lever arm:
    /// the strapdown model's z = δv + C_true (ω_true × l) − ω_in × (C_true l) with l = l̂ + δl,
    /// ω_true = ŵ − δb_g (`w` the bias-corrected gyro rate, `w_in` the nominal ω_in in NED).
    #[measurement(std = 0.05)]
    pub fn velocity(
        x: &State,
        c: &Matrix3<f64>,
        w: &Vector3<f64>,
        w_in: &Vector3<f64>,
        lever: &Vector3<f64>,
    ) -> Vector3<f64> {
        ins_velocity(&x.ins, c, w, w_in, &(lever + x.dl))
    }
    // ANCHOR_END: lever_arm_measurements
}

// The 18 states are the strapdown 15, in its order, then δl.
const _: () = assert!(
    State::DBG == crate::strapdown::error_state::State::DBG
        && State::DL == crate::strapdown::error_state::State::DIM
);

/// The nominal state of the lever-arm INS: the strapdown one and the lever arm estimate l̂.
#[derive(Debug, Clone, Copy, PartialEq)]
struct WithLever {
    ins: Nominal,
    lever: Vector3<f64>,
}

impl Inject<18> for WithLever {
    /// The strapdown injection of the first 15 components, then l̂ ← l̂ + δl.
    fn inject(&mut self, dx: &SVector<f64, 18>) {
        self.ins.inject(&ins_part(dx));
        self.lever += State::from_vector(dx).dl;
    }
}

/// The closed-loop error-state INS with the lever arm estimated: a nominal state propagated by
/// [`mechanise`](crate::strapdown::mechanise), a lever arm estimate l̂, and an 18-state EKF on their errors, injected and
/// reset after every update (an [`Eskf`]).
#[derive(Debug, Clone)]
pub struct Ins {
    eskf: Eskf<WithLever, 18>,
    noise: ImuNoise,
    lever_walk: f64,
    switches: Switches,
    /// The last bias-corrected body rate (for the lever arm's velocity).
    w: Vector3<f64>,
}

impl Ins {
    /// The 18 initial σ: the strapdown 15 (see [`crate::strapdown::Ins::initial_sigmas`]) and
    /// `lever` (m) on each lever arm component.
    pub fn initial_sigmas(strapdown: &SVector<f64, 15>, lever: f64) -> SVector<f64, 18> {
        let mut s = with_ins_part::<18>(strapdown);
        s.fixed_rows_mut::<3>(State::DL).fill(lever);
        s
    }

    /// A filter starting at `nominal` with the lever arm estimate `lever` (body frame, m),
    /// independent initial errors of standard deviations `sigmas` (see [`Ins::initial_sigmas`]),
    /// and a lever arm random walk of `lever_walk` m/√s. Fails if a σ is negative or
    /// non-finite.
    pub fn new(
        nominal: Nominal,
        lever: Vector3<f64>,
        sigmas: SVector<f64, 18>,
        noise: ImuNoise,
        lever_walk: f64,
        switches: Switches,
    ) -> Result<Ins> {
        let P0 = SMatrix::<f64, 18, 18>::from_diagonal(&sigmas.component_mul(&sigmas));
        Ok(Ins {
            eskf: Eskf::new(
                WithLever {
                    ins: nominal,
                    lever,
                },
                P0,
            )?,
            noise,
            lever_walk,
            switches,
            w: Vector3::zeros(),
        })
    }

    /// The nominal state (after the last injection).
    pub fn nominal(&self) -> &Nominal {
        &self.eskf.nominal().ins
    }

    /// The lever arm estimate l̂ (body frame, m, after the last injection).
    pub fn lever(&self) -> Vector3<f64> {
        self.eskf.nominal().lever
    }

    /// The standard deviations of the lever arm estimate (m), from the covariance.
    pub fn lever_sigma(&self) -> Vector3<f64> {
        self.eskf
            .covariance()
            .fixed_view::<3, 3>(State::DL, State::DL)
            .diagonal()
            .map(f64::sqrt)
    }

    /// The covariance P of the error state.
    pub fn covariance(&self) -> &SMatrix<f64, 18, 18> {
        self.eskf.covariance()
    }

    /// The parameters of the error model for a step from the current nominal state.
    pub fn step_params(&self, f_meas: &Vector3<f64>, dt: f64) -> Result<error_state::StepParams> {
        let sp =
            crate::strapdown::step_params(self.nominal(), &self.noise, self.switches, f_meas, dt)?;
        Ok(error_state::StepParams { dt, n: sp.n })
    }

    /// The process noise over `dt`: the IMU's ([`ImuNoise::process_noise`]) and the lever
    /// arm's random walk.
    pub fn process_noise(&self, dt: f64) -> Result<ProcessNoise<18, 6>> {
        let imu = self.noise.process_noise(dt)?;
        let mut random_walk = with_ins_part::<18>(&imu.random_walk);
        random_walk
            .fixed_rows_mut::<3>(State::DL)
            .fill(self.lever_walk * self.lever_walk);
        Ok(ProcessNoise {
            input_variance: imu.input_variance,
            random_walk,
        })
    }

    /// Propagates over `dt` with the IMU sample taken at the start of the step, as
    /// [`crate::strapdown::Ins::predict`] does.
    pub fn predict(&mut self, f_meas: &Vector3<f64>, w_meas: &Vector3<f64>, dt: f64) -> Result<()> {
        let params = self.step_params(f_meas, dt)?;
        let noise = self.process_noise(dt)?;
        self.eskf
            .predict(&error_state::Step, &params, QNoise::Diagonal(&noise))?;
        let nominal = &mut self.eskf.nominal_mut().ins;
        self.w = advance(nominal, f_meas, w_meas, dt, self.switches, &params.n);
        Ok(())
    }

    /// Fuses a GNSS antenna position `lla` (latitude, longitude in rad, height in m) with NED
    /// covariance `R` (m²) through the estimated lever arm, behind `gate` if one is given; on
    /// acceptance the error is injected and reset.
    pub fn update_position(
        &mut self,
        lla: &Vector3<f64>,
        R: &Matrix3<f64>,
        gate: Option<&Gate>,
    ) -> Result<Gated<3>> {
        let WithLever { ins: n, lever } = self.eskf.nominal();
        let z = n.ned_offset_of(lla);
        let params = error_state::PositionParams {
            c: n.rotation(),
            lever: *lever,
        };
        self.eskf
            .update(&error_state::Position, &z, &params, R, gate)
    }

    /// Fuses a GNSS antenna velocity `v` (NED, m/s) with covariance `R` through the estimated
    /// lever arm, behind `gate` if one is given; on acceptance the error is injected and reset.
    pub fn update_velocity(
        &mut self,
        v: &Vector3<f64>,
        R: &Matrix3<f64>,
        gate: Option<&Gate>,
    ) -> Result<Gated<3>> {
        let WithLever { ins: n, lever } = self.eskf.nominal();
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

    /// The error of this filter against a true state and lever arm, in the error state's
    /// coordinates (as [`crate::strapdown::Ins::error_against`], then l − l̂), including any
    /// error estimate not yet injected: the vector whose NEES against P measures consistency.
    pub fn error_against(&self, truth: &Nominal, lever: &Vector3<f64>) -> SVector<f64, 18> {
        let n = self.eskf.nominal();
        let mut e = with_ins_part::<18>(&n.ins.error_to(truth));
        e.fixed_rows_mut::<3>(State::DL)
            .copy_from(&(lever - n.lever));
        e - self.eskf.error()
    }
}

/// Simulates a straight run at constant `speed` (m/s) along the initial heading of `cfg`, the
/// attitude held fixed in the local-level frame: the motion that leaves the lever arm
/// unobservable. Otherwise as [`crate::strapdown::simulate`] (its `motion` is ignored): the truth
/// by [`mechanise`](crate::strapdown::mechanise) with every rotation term, a biased noisy IMU, GNSS of the antenna through
/// `cfg.lever` outside the outages. Seeded.
///
/// # Example
///
/// ```
/// use estimator_models::lever_arm::simulate_straight;
/// use estimator_models::strapdown::SimConfig;
///
/// let cfg = SimConfig { duration: 10.0, ..SimConfig::default() };
/// let data = simulate_straight(&cfg, 10.0, 1).unwrap();
/// let (first, last) = (&data[0].truth, &data.last().unwrap().truth);
/// assert!((last.v.norm() - 10.0).abs() < 1e-6);
/// assert!((first.q.inverse() * last.q).angle() < 1e-5);
/// ```
pub fn simulate_straight(
    cfg: &SimConfig,
    speed: f64,
    seed: u64,
) -> estimator_core::Result<Vec<Epoch>> {
    let heading = cfg.attitude.z;
    let v0 = Vector3::new(heading.cos(), heading.sin(), 0.0) * speed;
    // Zero NED acceleration and zero rate relative to NED; no magnetometer.
    simulate_with(cfg, seed, v0, false, |_, _| {
        (Vector3::zeros(), Vector3::zeros())
    })
}

/// Tightly coupled GNSS/INS: the strapdown error state with the receiver clock, and one
/// pseudorange per satellite fused into it.
///
/// # Design
///
/// - **Error state** ([`tight::error_state`], in the model language): the 15 states of
///   [`crate::strapdown::error_state`] (δp, δv, δθ, δb_a, δb_g) and the receiver clock errors
///   δb (m) and δd (m/s) of [`crate::gnss::pseudorange::pv`], with its declared noise (white
///   frequency noise on b, a random walk of d): δb⁺ = δb + δd dt, δd⁺ = δd. The process is the
///   strapdown one: its state is embedded (`#[flatten]`) and its step called, both imported
///   by `#[helpers] use`; the test `tests/tests/all/tight.rs` checks the 15 × 15 block of F and G
///   against it.
/// - **Measurement**: the pseudorange ρ = |r_a + C_en (δp + δθ × (Ĉ l)) − s| + b̂ + δb, with
///   r_a the nominal antenna ECEF position (nominal geodetic position displaced by Ĉ l), C_en
///   the NED→ECEF rotation at the antenna, l the known lever arm and s the satellite's
///   position at the signal's transmit time t − τ turned into the ECEF frame of the receive
///   time t, s = R_z(−ω_e τ) s_ecef(t − τ) with c τ = |s − r_a| (the travel-time iteration and
///   the Sagnac correction of [`crate::gnss::corrections::travel_time`], applied at the
///   current estimate by [`tight::TightIns::transmit_position`]); all runtime parameters. The
///   model gives the full ρ, so the value to fuse is the measured pseudorange itself.
/// - **Closed loop** ([`tight::TightIns`]): one scalar update per satellite, each followed by
///   injection into the nominal state and clock and a reset, so every satellite in view is
///   used, however few.
///
/// # Example
///
/// ```
/// use estimator_core::nalgebra::Vector3;
/// use estimator_models::gnss::geodesy::{geodetic_to_ecef, Geodetic};
/// use estimator_models::lever_arm::tight::TightIns;
/// use estimator_models::strapdown::{Ins, ImuNoise, Nominal, Switches};
///
/// let truth = Nominal::at_rest(0.7, -1.8, 1600.0);
/// let sigmas = TightIns::initial_sigmas(&Ins::initial_sigmas(5.0, 0.1, 0.01, 0.1, 1e-3, 1e-5), 30.0, 1.0);
/// let mut ins = TightIns::new(truth, (0.0, 0.0), sigmas, ImuNoise::tactical(), Switches::ALL).unwrap();
/// // One satellite straight overhead, a receiver clock 20 m ahead: the pseudorange moves the
/// // clock and the height, nothing horizontal.
/// let up = geodetic_to_ecef(&Geodetic { lat: 0.7, lon: -1.8, h: 2.02e7 });
/// let r = geodetic_to_ecef(&Geodetic { lat: 0.7, lon: -1.8, h: 1600.0 });
/// let rho = (up - r).norm() + 20.0;
/// ins.update_pseudorange(&up, rho, 3.0, &Vector3::zeros(), None).unwrap();
/// assert!(ins.clock().0 > 10.0);
/// assert!(ins.nominal().lat == 0.7 && ins.nominal().lon == -1.8);
/// ```
pub mod tight {
    use crate::gnss::corrections::{travel_time, Travel};
    use crate::gnss::geodesy::{az_el, enu_rotation, geodetic_to_ecef, Geodetic};
    use crate::gnss::pseudorange::{discrete_q, pv, CircularOrbit, ProcessNoiseDensities};
    use crate::strapdown::{
        advance, ins_part, with_ins_part, Epoch, ImuNoise, Nominal, SimConfig, Switches,
    };
    use error_state::State;
    use estimator_core::eskf::{Eskf, Inject};
    use estimator_core::gating::{Gate, Gated};
    use estimator_core::model;
    use estimator_core::nalgebra::{
        Matrix1, Matrix2, Matrix3, SMatrix, SVector, Vector1, Vector2, Vector3,
    };
    use estimator_core::{Error, ProcessNoise, QNoise, Result};
    use rand::Rng;
    use rand_distr::StandardNormal;

    /// The 17-state error model: the strapdown 15 and the receiver clock errors, the IMU noise
    /// as input, the pseudorange to one satellite as the measurement.
    #[model]
    pub mod error_state {
        use estimator_core::nalgebra::{Matrix3, Vector3};

        /// The strapdown model's error state and its step, inlined from it.
        #[helpers]
        use crate::strapdown::error_state::{step as ins_step, State as Ins15};
        /// The strapdown model's IMU noise input and the nominal quantities its step takes: this
        /// model's input and step parameters too.
        #[helpers]
        pub use crate::strapdown::error_state::{Input, StepNominal};

        /// The error state: the strapdown 15 (true = nominal + error; attitude:
        /// C_true = (I + [δθ×]) Ĉ), then the clock: b = b̂ + δb, d = d̂ + δd.
        pub struct State {
            /// The strapdown error state δp, δv, δθ, δb_a, δb_g, its components by their own
            /// names.
            #[flatten]
            pub ins: Ins15,
            /// Receiver clock bias error c·δt (m), white frequency noise (as `pv`'s b).
            #[random_walk(std = 0.0948)]
            pub db: f64,
            /// Receiver clock drift error c·δṫ (m/s), a random walk (as `pv`'s d).
            #[random_walk(std = 0.1884)]
            pub dd: f64,
        }

        /// One step of the error: the strapdown model's step (same parameters), with the
        /// clock: δb⁺ = δb + δd dt, δd⁺ = δd.
        #[process]
        pub fn step(x: &State, u: &Input, dt: f64, n: &StepNominal) -> State {
            State {
                ins: ins_step(&x.ins, u, dt, n),
                db: x.db + x.dd * dt,
                dd: x.dd,
            }
        }

        // ANCHOR: gnss_ins_pseudorange
        /// The pseudorange to a satellite at the ECEF point `sat` (its position at the transmit
        /// time in the ECEF frame of the receive time, see
        /// [`crate::lever_arm::tight::TightIns::transmit_position`]):
        /// |r_a + C_en (δp + δθ × (Ĉ l)) − sat| + b̂ + δb, with `r_ant` the nominal antenna
        /// ECEF position r_a, `c_en` the NED→ECEF rotation, `c` the nominal attitude Ĉ,
        /// `lever` the lever arm l (body frame) and `b` the nominal clock bias b̂ (m).
        #[measurement(std = 3.0)]
        pub fn pseudorange(
            x: &State,
            r_ant: &Vector3<f64>,
            c_en: &Matrix3<f64>,
            c: &Matrix3<f64>,
            lever: &Vector3<f64>,
            sat: &Vector3<f64>,
            b: f64,
        ) -> f64 {
            let cl = c * lever;
            let d = x.ins.dp + x.ins.dth.cross(&cl);
            (r_ant + c_en * d - sat).norm() + b + x.db
        }
        // ANCHOR_END: gnss_ins_pseudorange
    }

    /// Settings of the pseudorange simulator [`simulate_pseudoranges`].
    #[derive(Debug, Clone, Copy, PartialEq)]
    pub struct PseudorangeSim {
        /// Pseudorange white-noise σ (m).
        pub sigma: f64,
        /// Elevation mask (rad).
        pub mask: f64,
        /// The true receiver clock at t = 0: bias (m) and drift (m/s).
        pub clock0: (f64, f64),
        /// The clock's noise densities (`pv`'s).
        pub densities: ProcessNoiseDensities,
    }

    impl Default for PseudorangeSim {
        /// σ 2 m, a 10° mask (0.17 rad), the clock at 50 m and 0.3 m/s, `pv`'s TCXO densities.
        fn default() -> Self {
            PseudorangeSim {
                sigma: 2.0,
                mask: 0.17,
                clock0: (50.0, 0.3),
                densities: ProcessNoiseDensities::default(),
            }
        }
    }

    /// One satellite's simulated pseudorange at a GNSS epoch.
    #[derive(Debug, Clone, Copy, PartialEq)]
    pub struct SatObs {
        /// Index in the constellation.
        pub index: usize,
        /// Its orbit.
        pub orbit: CircularOrbit,
        /// The pseudorange (m).
        pub rho: f64,
        /// The geometric range |s_tx − r| (m) from the true antenna, without clock and noise.
        pub range: f64,
        /// The true antenna position in ECEF (m).
        pub antenna: Vector3<f64>,
    }

    /// A simulated GNSS epoch: the satellites in view with their pseudoranges, and the true
    /// clock.
    #[derive(Debug, Clone, PartialEq)]
    pub struct Observations {
        /// Index of the IMU epoch (in the strapdown simulation) it belongs to.
        pub k: usize,
        /// Receive time (s).
        pub t: f64,
        /// The satellites above the mask.
        pub sats: Vec<SatObs>,
        /// The true clock bias (m) and drift (m/s).
        pub clock: (f64, f64),
    }

    /// The output of [`simulate_pseudoranges`].
    #[derive(Debug, Clone, PartialEq)]
    pub struct SimulatedPseudoranges {
        /// The true clock bias (m) and drift (m/s) at every IMU epoch.
        pub clock: Vec<(f64, f64)>,
        /// The GNSS epochs.
        pub epochs: Vec<Observations>,
    }

    /// Pseudoranges for a strapdown simulation (`data` from [`crate::strapdown::simulate`] with
    /// `cfg`): the true receiver clock at every IMU epoch, the exact discrete two-state clock of
    /// `sim.densities` stepped at the IMU interval from `sim.clock0`; and at the GNSS rate, for
    /// every satellite of [`CircularOrbit::gps_like`] above the mask, the range from the true
    /// antenna to the satellite at its transmit time in the receive-time ECEF frame,
    /// |R_z(−ω_e τ) s(t − τ) − r_a(t)| with c τ equal to it (models I's
    /// [`travel_time`], the code the filter uses at its estimate), plus the clock bias and
    /// white noise of σ `sim.sigma`. The draws come from `rng`: the same state gives the same
    /// data. Fails if the clock's
    /// covariance is not positive definite (a density that is zero or negative) or a travel
    /// time does not converge.
    pub fn simulate_pseudoranges(
        cfg: &SimConfig,
        data: &[Epoch],
        sim: &PseudorangeSim,
        rng: &mut impl Rng,
    ) -> Result<SimulatedPseudoranges> {
        let dt = cfg.imu_dt();
        let Q = discrete_q(dt, &sim.densities)
            .fixed_view::<2, 2>(pv::State::B, pv::State::B)
            .into_owned();
        let L = Q
            .cholesky()
            .ok_or(Error::NumericalFailure {
                what: "the simulated clock's noise covariance (not positive definite)",
            })?
            .l();
        let mut c = Vector2::new(sim.clock0.0, sim.clock0.1);
        let mut clock = Vec::with_capacity(data.len());
        for _ in 0..data.len() {
            clock.push((c.x, c.y));
            let w = Vector2::new(
                rng.sample::<f64, _>(StandardNormal),
                rng.sample::<f64, _>(StandardNormal),
            );
            c = Matrix2::new(1.0, dt, 0.0, 1.0) * c + L * w;
        }
        let every = (cfg.imu_rate / cfg.gnss_rate).round().max(1.0) as usize;
        let orbits = CircularOrbit::gps_like();
        let mut out = Vec::new();
        for (k, e) in data.iter().enumerate().step_by(every) {
            let lla = e
                .truth
                .antenna(&cfg.lever, &Vector3::zeros(), Switches::ALL)
                .0;
            let antenna = geodetic_to_ecef(&Geodetic {
                lat: lla.x,
                lon: lla.y,
                h: lla.z,
            });
            let mut sats = Vec::new();
            for (index, orbit) in orbits.iter().enumerate() {
                let travel = travel_time(&antenna, |tau| Some(orbit.state(e.t - tau).0)).ok_or(
                    Error::NumericalFailure {
                        what: "the simulated signal travel time (did not converge)",
                    },
                )?;
                if az_el(&antenna, &travel.sat).el > sim.mask {
                    sats.push(SatObs {
                        index,
                        orbit: *orbit,
                        rho: travel.range
                            + clock[k].0
                            + sim.sigma * rng.sample::<f64, _>(StandardNormal),
                        range: travel.range,
                        antenna,
                    });
                }
            }
            out.push(Observations {
                k,
                t: e.t,
                sats,
                clock: clock[k],
            });
        }
        Ok(SimulatedPseudoranges { clock, epochs: out })
    }

    /// The rotation from NED to ECEF at latitude `lat`, longitude `lon`: its columns are the
    /// north, east and down unit vectors in ECEF.
    pub fn ned_to_ecef(lat: f64, lon: f64) -> Matrix3<f64> {
        let enu = enu_rotation(lat, lon);
        Matrix3::from_columns(&[
            enu.row(1).transpose(),
            enu.row(0).transpose(),
            -enu.row(2).transpose(),
        ])
    }

    // The 17 states are the strapdown 15, in its order, then δb and δd.
    const _: () = assert!(
        State::DBG == crate::strapdown::error_state::State::DBG
            && State::DB == crate::strapdown::error_state::State::DIM
    );

    /// The nominal state of the tightly coupled INS: the strapdown one and the receiver clock
    /// (b̂ in m, d̂ in m/s).
    #[derive(Debug, Clone, Copy, PartialEq)]
    struct WithClock {
        ins: Nominal,
        clock: (f64, f64),
    }

    impl Inject<17> for WithClock {
        /// The strapdown injection of the first 15 components, then b̂ ← b̂ + δb, d̂ ← d̂ + δd.
        fn inject(&mut self, dx: &SVector<f64, 17>) {
            self.ins.inject(&ins_part(dx));
            let e = State::from_vector(dx);
            self.clock.0 += e.db;
            self.clock.1 += e.dd;
        }
    }

    /// The closed-loop tightly coupled INS: a nominal state propagated by [`mechanise`](crate::strapdown::mechanise), a
    /// nominal receiver clock (b̂, d̂) propagated at constant drift, and a 17-state EKF on
    /// their errors, injected and reset after every pseudorange (an [`Eskf`]).
    #[derive(Debug, Clone)]
    pub struct TightIns {
        eskf: Eskf<WithClock, 17>,
        noise: ImuNoise,
        clock_noise: ProcessNoiseDensities,
        switches: Switches,
    }

    impl TightIns {
        /// The 17 initial σ: the strapdown 15 (see [`crate::strapdown::Ins::initial_sigmas`]),
        /// the clock bias (m) and the clock drift (m/s).
        pub fn initial_sigmas(
            strapdown: &SVector<f64, 15>,
            bias: f64,
            drift: f64,
        ) -> SVector<f64, 17> {
            let mut s = with_ins_part(strapdown);
            s[State::DB] = bias;
            s[State::DD] = drift;
            s
        }

        /// A filter starting at `nominal` with the clock estimate `clock` = (b̂ in m, d̂ in
        /// m/s), independent initial errors of standard deviations `sigmas` (see
        /// [`TightIns::initial_sigmas`]), the clock noise of `pv` (its default densities).
        /// Fails if a σ is negative or non-finite.
        pub fn new(
            nominal: Nominal,
            clock: (f64, f64),
            sigmas: SVector<f64, 17>,
            noise: ImuNoise,
            switches: Switches,
        ) -> Result<TightIns> {
            let P0 = SMatrix::<f64, 17, 17>::from_diagonal(&sigmas.component_mul(&sigmas));
            Ok(TightIns {
                eskf: Eskf::new(
                    WithClock {
                        ins: nominal,
                        clock,
                    },
                    P0,
                )?,
                noise,
                clock_noise: ProcessNoiseDensities::default(),
                switches,
            })
        }

        /// The nominal state (after the last injection).
        pub fn nominal(&self) -> &Nominal {
            &self.eskf.nominal().ins
        }

        /// The clock estimate (b̂ in m, d̂ in m/s), after the last injection.
        pub fn clock(&self) -> (f64, f64) {
            self.eskf.nominal().clock
        }

        /// The covariance P of the error state.
        pub fn covariance(&self) -> &SMatrix<f64, 17, 17> {
            self.eskf.covariance()
        }

        /// The parameters of the error model for a step from the current nominal state.
        pub fn step_params(
            &self,
            f_meas: &Vector3<f64>,
            dt: f64,
        ) -> Result<error_state::StepParams> {
            let sp = crate::strapdown::step_params(
                self.nominal(),
                &self.noise,
                self.switches,
                f_meas,
                dt,
            )?;
            Ok(error_state::StepParams { dt, n: sp.n })
        }

        /// The process noise over `dt`: the IMU's ([`ImuNoise::process_noise`]) and the
        /// clock's, as random-walk intensities (the filter multiplies them by dt): S_b + S_d dt²/3
        /// on δb and S_d on δd, the diagonal of [`crate::gnss::pseudorange::discrete_q`] (its
        /// S_d dt²/2 cross term is left out: at IMU rates it is below 10⁻³ of the diagonal).
        pub fn process_noise(&self, dt: f64) -> Result<ProcessNoise<17, 6>> {
            let imu = self.noise.process_noise(dt)?;
            let mut random_walk = with_ins_part(&imu.random_walk);
            let n = &self.clock_noise;
            random_walk[State::DB] = n.s_b + n.s_d * dt * dt / 3.0;
            random_walk[State::DD] = n.s_d;
            Ok(ProcessNoise {
                input_variance: imu.input_variance,
                random_walk,
            })
        }

        /// Propagates over `dt` with the IMU sample taken at the start of the step, as
        /// [`crate::strapdown::Ins::predict`] does; the clock bias advances by d̂ dt.
        pub fn predict(
            &mut self,
            f_meas: &Vector3<f64>,
            w_meas: &Vector3<f64>,
            dt: f64,
        ) -> Result<()> {
            let params = self.step_params(f_meas, dt)?;
            let noise = self.process_noise(dt)?;
            self.eskf
                .predict(&error_state::Step, &params, QNoise::Diagonal(&noise))?;
            let nominal = self.eskf.nominal_mut();
            advance(
                &mut nominal.ins,
                f_meas,
                w_meas,
                dt,
                self.switches,
                &params.n,
            );
            nominal.clock.0 += nominal.clock.1 * dt;
            Ok(())
        }

        /// The nominal antenna position in ECEF for the lever arm `lever` (body frame, m).
        pub fn antenna_ecef(&self, lever: &Vector3<f64>) -> Vector3<f64> {
            let n = self.nominal();
            let lla = n.displaced(&(n.rotation() * lever));
            geodetic_to_ecef(&Geodetic {
                lat: lla.x,
                lon: lla.y,
                h: lla.z,
            })
        }

        /// The parameters of the pseudorange to a satellite at `sat` (ECEF of the receive time,
        /// at the transmit time) for the lever arm `lever`, at the current nominal state and
        /// clock.
        pub fn pseudorange_params(
            &self,
            sat: &Vector3<f64>,
            lever: &Vector3<f64>,
        ) -> error_state::PseudorangeParams {
            let WithClock { ins: n, clock } = self.eskf.nominal();
            let c = n.rotation();
            let lla = n.displaced(&(c * lever));
            error_state::PseudorangeParams {
                r_ant: geodetic_to_ecef(&Geodetic {
                    lat: lla.x,
                    lon: lla.y,
                    h: lla.z,
                }),
                c_en: ned_to_ecef(lla.x, lla.y),
                c,
                lever: *lever,
                sat: *sat,
                b: clock.0,
            }
        }

        /// The satellite's position at the transmit time of a signal received now, in the ECEF
        /// frame of the receive time, seen from the current nominal antenna position for the
        /// lever arm `lever`: [`travel_time`] (the travel-time iteration and the Earth's
        /// rotation during the travel, the Sagnac correction, of [`crate::gnss`]) with
        /// `sat_at(τ)` the satellite's ECEF position τ seconds before the receive time.
        ///
        /// The travel time is taken at the estimate, not at the truth: a position error δr
        /// changes τ by |δr|/c and the satellite by |δr| |ṡ|/c, 10⁻⁵ of the error, which the
        /// filter leaves out of its H.
        ///
        /// Fails with [`Error::InvalidArgument`] if `sat_at` gives no position (no ephemeris at
        /// that time) or the range comes out non-finite.
        ///
        /// # Example
        ///
        /// ```
        /// use approx::assert_relative_eq;
        /// use estimator_core::nalgebra::Vector3;
        /// use estimator_models::gnss::corrections::sagnac_range;
        /// use estimator_models::gnss::geodesy::SPEED_OF_LIGHT;
        /// use estimator_models::lever_arm::tight::TightIns;
        /// use estimator_models::strapdown::{Ins, ImuNoise, Nominal, Switches};
        ///
        /// let sigmas = TightIns::initial_sigmas(&Ins::initial_sigmas(5.0, 0.1, 0.01, 0.1, 1e-3, 1e-5), 30.0, 1.0);
        /// let ins = TightIns::new(Nominal::at_rest(0.6, 2.4, 50.0), (0.0, 0.0), sigmas,
        ///                         ImuNoise::tactical(), Switches::ALL).unwrap();
        /// let lever = Vector3::zeros();
        /// let r = ins.antenna_ecef(&lever);
        /// // A satellite fixed in ECEF: only the Earth's rotation during the travel moves it,
        /// // by RTKLIB's first-order Sagnac term in range.
        /// let s = Vector3::new(-1.2e7, 2.0e7, 1.1e7);
        /// let travel = ins.transmit_position(&lever, |_| Some(s)).unwrap();
        /// assert_relative_eq!(travel.range, SPEED_OF_LIGHT * travel.tau, epsilon = 1e-6);
        /// assert_relative_eq!(travel.range - (s - r).norm(), sagnac_range(&s, &r), epsilon = 0.01);
        /// assert!(sagnac_range(&s, &r).abs() > 1.0);
        /// assert!(ins.transmit_position(&lever, |_| None).is_err());
        /// ```
        pub fn transmit_position(
            &self,
            lever: &Vector3<f64>,
            sat_at: impl FnMut(f64) -> Option<Vector3<f64>>,
        ) -> Result<Travel> {
            travel_time(&self.antenna_ecef(lever), sat_at).ok_or(Error::InvalidArgument {
                what: "satellite position",
                reason: "missing or non-finite at the signal's transmit time",
            })
        }

        /// Fuses one pseudorange `rho` (m, σ `sigma`) to a satellite whose ECEF position τ
        /// seconds before the receive time is `sat_at(τ)`: the signal's travel time and the
        /// Earth's rotation during it are applied at the current estimate
        /// ([`TightIns::transmit_position`]), then the pseudorange is fused as by
        /// [`TightIns::update_pseudorange`].
        pub fn update_pseudorange_from(
            &mut self,
            sat_at: impl FnMut(f64) -> Option<Vector3<f64>>,
            rho: f64,
            sigma: f64,
            lever: &Vector3<f64>,
            gate: Option<&Gate>,
        ) -> Result<Gated<1>> {
            let travel = self.transmit_position(lever, sat_at)?;
            self.update_pseudorange(&travel.sat, rho, sigma, lever, gate)
        }

        /// Fuses one pseudorange `rho` (m, σ `sigma`) through the lever arm `lever`, behind
        /// `gate` if one is given; on acceptance the error is injected and reset. `sat` is the
        /// satellite's position at the transmit time in the ECEF frame of the receive time (m),
        /// as [`TightIns::transmit_position`] gives it; the satellite's position at the receive
        /// time instead is tens of metres off in range (the travel time and the Sagnac effect).
        pub fn update_pseudorange(
            &mut self,
            sat: &Vector3<f64>,
            rho: f64,
            sigma: f64,
            lever: &Vector3<f64>,
            gate: Option<&Gate>,
        ) -> Result<Gated<1>> {
            let params = self.pseudorange_params(sat, lever);
            let (z, R) = (Vector1::new(rho), Matrix1::new(sigma * sigma));
            self.eskf
                .update(&error_state::Pseudorange, &z, &params, &R, gate)
        }

        /// The error of this filter against a true state and clock (b, d), in the error
        /// state's coordinates (as [`crate::strapdown::Ins::error_against`], then the clock),
        /// including any error estimate not yet injected.
        pub fn error_against(&self, truth: &Nominal, clock: (f64, f64)) -> SVector<f64, 17> {
            let n = self.eskf.nominal();
            let mut e = with_ins_part(&n.ins.error_to(truth));
            e[State::DB] = clock.0 - n.clock.0;
            e[State::DD] = clock.1 - n.clock.1;
            e - self.eskf.error()
        }
    }
}
