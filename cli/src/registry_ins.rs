//! The strapdown INS of `estimator_models::strapdown`: the closed-loop 15-state error-state
//! filter ([`strapdown::Ins`]) on a nominal state propagated by the mechanisation, fusing GNSS
//! antenna positions and velocities through the lever arm.
//!
//! The log's states are the nominal position as north, east, down (m) from `params.origin`
//! (the simulator's start by default; first order, good to millimetres over kilometres), the NED
//! velocity, roll, pitch, yaw (ZYX, body forward-right-down to NED) and the accelerometer and
//! gyro biases. Their σ are P's, the attitude's carried to the Euler angles to first order
//! (σ² = diag(J P_δθ Jᵀ), J = ∂(roll, pitch, yaw)/∂δθ for C = (I + [δθ×]) Ĉ). The NEES is the
//! filter's own, of [`strapdown::Ins::error_against`] against the 15×15 P.
#![allow(non_snake_case)]

use estimator_core::nalgebra::{Matrix3, SMatrix, SVector, UnitQuaternion, Vector3};
use estimator_core::noise::{AngleRandomWalk, GaussMarkov, VelocityRandomWalk};
use estimator_core::Gated;
use estimator_models::strapdown::{self, error_state as es, ImuNoise, Nominal, Switches};

use crate::entry::explain_by_spec;
use crate::registry::{
    at_row, each_row, euler_jacobian, steps, vars, ErrorFrame, Estimate, Info, Log, Model,
    Progress, RunResult, SensorInfo, Sim, SimOptions, Var,
};
use crate::tuning::{typed_tuning, Key, Tuning};
use crate::CliError;

/// The strapdown INS model.
pub struct Strapdown;

pub(crate) const STATES: [&str; 15] = [
    "n", "e", "d", "vn", "ve", "vd", "roll", "pitch", "yaw", "bax", "bay", "baz", "bgx", "bgy",
    "bgz",
];

/// The units of the log's 15 strapdown values ([`STATES`]).
const UNITS: [&str; 15] = [
    "m", "m", "m", "m/s", "m/s", "m/s", "rad", "rad", "rad", "m/s²", "m/s²", "m/s²", "rad/s",
    "rad/s", "rad/s",
];

/// The states of an INS: the strapdown 15, then `more` in `units`.
pub(crate) fn ins_states(more: &[&str], units: &[&'static str]) -> Vec<Var> {
    let mut states = vars(&STATES, &UNITS);
    states.extend(vars(more, units));
    states
}

/// The IMU, the input of every INS.
pub(crate) fn imu_inputs() -> Vec<Var> {
    vars(
        &["fx", "fy", "fz", "wx", "wy", "wz"],
        &["m/s²", "m/s²", "m/s²", "rad/s", "rad/s", "rad/s"],
    )
}

/// The GNSS antenna position and velocity fixes of the loosely coupled INS.
pub(crate) fn fix_sensors() -> Vec<SensorInfo> {
    vec![
        SensorInfo {
            function: "position",
            columns: vars(&["gnss_lat", "gnss_lon", "gnss_h"], &["rad", "rad", "m"]),
            extra: vec![],
        },
        SensorInfo {
            function: "velocity",
            columns: vars(&["gnss_vn", "gnss_ve", "gnss_vd"], &["m/s"; 3]),
            extra: vec![],
        },
    ]
}

/// The tuning of an INS: the keys the three share, then `more`.
pub(crate) fn ins_tuning(more: impl IntoIterator<Item = Vec<Key>>) -> Tuning {
    let mut keys = InsTuning::default().keys();
    keys.extend(more.into_iter().flatten());
    Tuning::from_keys(keys)
}

fn info() -> &'static Info {
    static INFO: std::sync::OnceLock<Info> = std::sync::OnceLock::new();
    INFO.get_or_init(|| Info {
        name: "strapdown",
        description: "strapdown INS, 15-state error-state EKF (position, velocity, attitude, \
                      accelerometer and gyro biases) with the IMU as input and GNSS antenna \
                      position and velocity fixes (1 Hz) through the lever arm",
        states: ins_states(&[], &[]),
        inputs: imu_inputs(),
        sensors: fix_sensors(),
        symbolic: es::SYMBOLIC.to_vec(),
    })
}

pub(crate) fn sim_config(opts: &SimOptions) -> Result<strapdown::SimConfig, CliError> {
    let mut cfg = strapdown::SimConfig::default();
    steps(opts.duration, cfg.imu_dt())?;
    cfg.duration = opts.duration;
    cfg.outages = opts.outages.clone();
    Ok(cfg)
}

/// Roll, pitch, yaw of a body-to-NED attitude.
pub(crate) fn euler(q: &UnitQuaternion<f64>) -> Vector3<f64> {
    let (r, p, y) = q.euler_angles();
    Vector3::new(r, p, y)
}

/// The σ of the log's values of an INS at attitude `q` whose error state (covariance `P`)
/// starts with the strapdown 15: √diag(P), the attitude's as roll, pitch and yaw (J P_θθ Jᵀ,
/// J = ∂(roll, pitch, yaw)/∂δθ).
pub(crate) fn ins_sigma<const N: usize>(
    P: &SMatrix<f64, N, N>,
    q: &UnitQuaternion<f64>,
) -> Vec<f64> {
    const TH: usize = es::State::DTH;
    let J = euler_jacobian(q, ErrorFrame::Navigation, euler);
    let Pe = J * P.fixed_view::<3, 3>(TH, TH) * J.transpose();
    (0..N)
        .map(|i| match i {
            TH..es::State::DBA => Pe[(i - TH, i - TH)],
            _ => P[(i, i)],
        })
        .map(|v| v.max(0.0).sqrt())
        .collect()
}

/// The origin of n, e, d.
pub(crate) fn origin(t: &InsTuning) -> Nominal {
    let o = t.origin;
    Nominal::at_rest(o[0], o[1], o[2])
}

/// The start point.
pub(crate) fn start(t: &InsTuning) -> Nominal {
    let q = UnitQuaternion::from_euler_angles(t.roll, t.pitch, t.yaw);
    Nominal {
        v: Vector3::new(t.vn, t.ve, t.vd),
        q,
        ..Nominal::at_rest(t.lat, t.lon, t.h)
    }
}

pub(crate) fn imu_noise(t: &InsTuning) -> Result<ImuNoise, CliError> {
    let tau = t.bias_tau;
    let bad = |e: estimator_core::Error| CliError::Usage(format!("IMU noise tuning: {e}"));
    Ok(ImuNoise {
        vrw: VelocityRandomWalk::mps_per_sqrt_hour(t.vrw).map_err(bad)?,
        arw: AngleRandomWalk::deg_per_sqrt_hour(t.arw).map_err(bad)?,
        accel_bias: GaussMarkov::accel_bias_micro_g(t.accel_bias_instability, tau).map_err(bad)?,
        gyro_bias: GaussMarkov::gyro_bias_deg_per_hour(t.gyro_bias_instability, tau)
            .map_err(bad)?,
    })
}

/// The initial σ of the 15 error states.
pub(crate) fn initial_sigmas(t: &InsTuning) -> SVector<f64, 15> {
    strapdown::Ins::initial_sigmas(
        t.sigma_position,
        t.sigma_velocity,
        t.sigma_tilt,
        t.sigma_heading,
        t.sigma_accel_bias,
        t.sigma_gyro_bias,
    )
}

typed_tuning! {
    /// The tuning the strapdown INS, the lever-arm INS and the tight INS share: the start, the
    /// initial σ of the 15 error states, the IMU noise, the origin.
    #[derive(Debug, Clone, PartialEq)]
    pub(crate) struct InsTuning {
        /// probability of the χ² gate on every GNSS update (1: no gating)
        gate: f64 = "gate" => 0.9999,
        /// initial latitude (rad); the origin of n, e, d
        lat: f64 = "x0.lat" => cfg.start.x,
        /// initial longitude (rad)
        lon: f64 = "x0.lon" => cfg.start.y,
        /// initial ellipsoidal height (m)
        h: f64 = "x0.h" => cfg.start.z,
        /// initial north velocity (m/s)
        vn: f64 = "x0.vn" => 0.0,
        /// initial east velocity (m/s)
        ve: f64 = "x0.ve" => 0.0,
        /// initial down velocity (m/s)
        vd: f64 = "x0.vd" => 0.0,
        /// initial roll (rad)
        roll: f64 = "x0.roll" => cfg.attitude.x,
        /// initial pitch (rad)
        pitch: f64 = "x0.pitch" => cfg.attitude.y,
        /// initial yaw (rad)
        yaw: f64 = "x0.yaw" => cfg.attitude.z,
        /// initial position σ per axis (m)
        sigma_position: f64 = "sigma0.position" => 0.5,
        /// initial velocity σ per axis (m/s)
        sigma_velocity: f64 = "sigma0.velocity" => 0.05,
        /// initial roll and pitch σ (rad)
        sigma_tilt: f64 = "sigma0.tilt" => 0.005,
        /// initial heading σ (rad)
        sigma_heading: f64 = "sigma0.heading" => 0.01,
        /// initial accelerometer-bias σ (m/s²); the biases start at zero
        sigma_accel_bias: f64 = "sigma0.accel_bias" => n.accel_bias.sigma(),
        /// initial gyro-bias σ (rad/s)
        sigma_gyro_bias: f64 = "sigma0.gyro_bias" => n.gyro_bias.sigma(),
        /// accelerometer velocity random walk (m/s/√h)
        vrw: f64 = "q.vrw" => 0.05,
        /// gyro angle random walk (deg/√h)
        arw: f64 = "q.arw" => 0.1,
        /// accelerometer bias instability (µg), a Gauss–Markov process of time constant
        /// params.bias_tau
        accel_bias_instability: f64 = "random_walk.accel_bias" => 100.0,
        /// gyro bias instability (deg/h), Gauss–Markov
        gyro_bias_instability: f64 = "random_walk.gyro_bias" => 2.0,
        /// time constant of the Gauss–Markov biases (s)
        bias_tau: f64 = "params.bias_tau" => 3600.0,
        /// the origin of n, e, d: latitude, longitude (rad), height (m)
        origin: [f64; 3] = "params.origin" => cfg.start.into(),
    }
    /// The simulator's start and a tactical-grade IMU.
    defaults {
        let cfg = strapdown::SimConfig::default();
        let n = ImuNoise::tactical();
    }
}

typed_tuning! {
    /// The σ of the GNSS fixes (the loosely coupled filters).
    #[derive(Debug, Clone, PartialEq)]
    pub(crate) struct FixTuning {
        /// GNSS position σ north (m)
        position_n: f64 = "r.position_n" => p.x,
        /// GNSS position σ east (m)
        position_e: f64 = "r.position_e" => p.y,
        /// GNSS position σ down (m)
        position_d: f64 = "r.position_d" => p.z,
        /// GNSS velocity σ per axis (m/s)
        velocity: f64 = "r.velocity" => cfg.gnss_velocity_std,
    }
    /// The simulator's.
    defaults {
        let cfg = strapdown::SimConfig::default();
        let p = cfg.gnss_position_std;
    }
}

impl FixTuning {
    /// R of a position fix and of a velocity fix.
    pub(crate) fn r(&self) -> (Matrix3<f64>, Matrix3<f64>) {
        let sp = Vector3::new(self.position_n, self.position_e, self.position_d);
        (
            Matrix3::from_diagonal(&sp.component_mul(&sp)),
            Matrix3::identity() * self.velocity.powi(2),
        )
    }
}

typed_tuning! {
    /// The known lever arm from the IMU to the GNSS antenna (the strapdown and tight models).
    #[derive(Debug, Clone, PartialEq)]
    pub(crate) struct LeverTuning {
        /// lever arm from the IMU to the GNSS antenna, body frame (m)
        lever: [f64; 3] = "params.lever" => strapdown::SimConfig::default().lever.into(),
    }
    /// The simulator's.
    defaults {
    }
}

impl Model for Strapdown {
    fn info(&self) -> &Info {
        info()
    }

    fn tuning(&self) -> Tuning {
        ins_tuning([FixTuning::default().keys(), LeverTuning::default().keys()])
    }

    explain_by_spec!(es);

    fn simulate(&self, opts: &SimOptions) -> Result<Sim, CliError> {
        simulate(opts, false)
    }

    fn run(&self, log: &Log, tuning: &Tuning, progress: Progress<'_>) -> RunResult {
        let t = InsTuning::from_tuning(tuning)?;
        let (o, x0, noise) = (origin(&t), start(&t), imu_noise(&t)?);
        let sigmas = initial_sigmas(&t);
        let lever = Vector3::from(LeverTuning::from_tuning(tuning)?.lever);
        let (Rp, Rv) = FixTuning::from_tuning(tuning)?.r();
        let gate = tuning.gate()?;
        let name = self.info().name;
        let ins = strapdown::Ins::new(x0, sigmas, noise, Switches::ALL)
            .map_err(|e| at_row(name, log, 0, e))?;
        let fuse = |ins: &mut strapdown::Ins, k: usize| {
            fuse_fixes(
                ins,
                &log.z[k],
                [
                    &|ins, z| ins.update_position(z, &Rp, &lever, gate.as_ref()),
                    &|ins, z| ins.update_velocity(z, &Rv, &lever, gate.as_ref()),
                ],
            )
            .map_err(|e| at_row(name, log, k, e))
        };
        let error = |ins: &strapdown::Ins, n: &Nominal, _: &[f64]| ins.error_against(n);
        run_ins(name, log, progress, &o, ins, fuse, error, |_| vec![])
    }
}

/// What running an INS needs of its filter, whose error state (`N` components) starts with the
/// strapdown 15: the strapdown, lever-arm and tight INS.
pub(crate) trait InsFilter<const N: usize> {
    /// The nominal state.
    fn nominal(&self) -> &Nominal;
    /// The error covariance P.
    fn covariance(&self) -> &SMatrix<f64, N, N>;
    /// The step over `dt` with the accelerometer `f` and gyro `w` readings.
    fn predict(
        &mut self,
        f: &Vector3<f64>,
        w: &Vector3<f64>,
        dt: f64,
    ) -> estimator_core::Result<()>;
}

/// [`InsFilter`] for an INS type of `estimator_models` with `$n` error states.
macro_rules! ins_filter {
    ($ty:ty, $n:expr) => {
        impl $crate::registry_ins::InsFilter<{ $n }> for $ty {
            fn nominal(&self) -> &estimator_models::strapdown::Nominal {
                <$ty>::nominal(self)
            }
            fn covariance(&self) -> &estimator_core::nalgebra::SMatrix<f64, { $n }, { $n }> {
                <$ty>::covariance(self)
            }
            fn predict(
                &mut self,
                f: &estimator_core::nalgebra::Vector3<f64>,
                w: &estimator_core::nalgebra::Vector3<f64>,
                dt: f64,
            ) -> estimator_core::Result<()> {
                <$ty>::predict(self, f, w, dt)
            }
        }
    };
}
pub(crate) use ins_filter;

ins_filter!(strapdown::Ins, es::State::DIM);

/// The NIS of a GNSS update and whether the gate rejected it.
pub(crate) fn outcome<const M: usize>(g: Gated<M>) -> (f64, bool) {
    (g.innovation().nis, !g.is_accepted())
}

/// A GNSS fix update of a loosely coupled INS `F` with the fix z.
pub(crate) type FixUpdate<'a, F> =
    &'a dyn Fn(&mut F, &Vector3<f64>) -> estimator_core::Result<Gated<3>>;

/// The GNSS position and velocity fixes of a row (`z`), each fused by its update where the
/// row has it: their NIS and whether the gate rejected them.
pub(crate) fn fuse_fixes<F>(
    ins: &mut F,
    z: &[Option<Vec<f64>>],
    updates: [FixUpdate<'_, F>; 2],
) -> estimator_core::Result<Vec<Option<(f64, bool)>>> {
    let mut nis = vec![None, None];
    for (j, update) in updates.into_iter().enumerate() {
        if let Some(z) = &z[j] {
            nis[j] = Some(outcome(update(ins, &Vector3::from_column_slice(z))?));
        }
    }
    Ok(nis)
}

/// The INS `ins` of model `name` over `log` ([`each_row`]): each row's IMU reading predicts,
/// `fuse` fuses the row's GNSS samples (their NIS and whether the gate rejected them). A row's
/// estimate is the nominal state's 15 values ([`truth_row`] about the origin `o`), then
/// `more` of the filter, with σ of P ([`ins_sigma`]) and the NEES of `error` (of the filter
/// against the true nominal state and the truth's other values) against P.
#[allow(clippy::too_many_arguments)]
pub(crate) fn run_ins<F: InsFilter<N>, const N: usize>(
    name: &str,
    log: &Log,
    progress: Progress<'_>,
    o: &Nominal,
    mut ins: F,
    mut fuse: impl FnMut(&mut F, usize) -> Result<Vec<Option<(f64, bool)>>, CliError>,
    error: impl Fn(&F, &Nominal, &[f64]) -> SVector<f64, N>,
    more: impl Fn(&F) -> Vec<f64>,
) -> RunResult {
    let at = |k: usize, e: estimator_core::Error| at_row(name, log, k, e);
    let predict = |ins: &mut F, k: usize, dt: f64, u: &[f64]| {
        ins.predict(
            &Vector3::from_column_slice(&u[..3]),
            &Vector3::from_column_slice(&u[3..6]),
            dt,
        )
        .map_err(|e| at(k, e))
    };
    let row = |ins: &mut F, k: usize| {
        let nis = fuse(ins, k)?;
        let n = *ins.nominal();
        let P = *ins.covariance();
        let nees = match &log.truth {
            None => None,
            Some(truth) => {
                let (x, rest) = truth[k].split_at(STATES.len());
                let e = error(ins, &nominal_of(o, x), rest);
                Some(
                    estimator_core::consistency::nees(&e, &SVector::zeros(), &P)
                        .map_err(|e| at(k, e))?,
                )
            }
        };
        let mut x = truth_row(o, &n);
        x.extend(more(ins));
        Ok(Estimate {
            x,
            sigma: ins_sigma(&P, &n.q),
            nis,
            nees,
        })
    };
    each_row(log, &mut ins, progress, predict, row)
}

/// A strapdown log: IMU, GNSS, the truth; with `lever`, the true lever arm as three more
/// states.
pub(crate) fn simulate(opts: &SimOptions, lever: bool) -> Result<Sim, CliError> {
    let cfg = sim_config(opts)?;
    let data = strapdown::simulate(&cfg, opts.seed)?;
    let o = Nominal::at_rest(cfg.start.x, cfg.start.y, cfg.start.z);
    let mut out = Vec::with_capacity(data.len());
    for e in &data {
        let mut r: Vec<Option<f64>> = vec![Some(e.t)];
        r.extend(e.f.iter().chain(e.w.iter()).map(|&v| Some(v)));
        match &e.gnss {
            Some(fix) => r.extend(fix.lla.iter().chain(fix.velocity.iter()).map(|&v| Some(v))),
            None => r.extend(std::iter::repeat_n(None, 6)),
        }
        r.extend(truth_row(&o, &e.truth).into_iter().map(Some));
        if lever {
            r.extend(cfg.lever.iter().map(|&v| Some(v)));
        }
        out.push(r);
    }
    let mut columns: Vec<String> = [
        "t", "fx", "fy", "fz", "wx", "wy", "wz", "gnss_lat", "gnss_lon", "gnss_h", "gnss_vn",
        "gnss_ve", "gnss_vd",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    columns.extend(STATES.iter().map(|s| format!("true_{s}")));
    if lever {
        columns.extend(LEVER.iter().map(|s| format!("true_{s}")));
    }
    Ok(Sim { columns, rows: out })
}

/// The lever arm's components as states of the lever-arm INS.
pub(crate) const LEVER: [&str; 3] = ["lx", "ly", "lz"];

/// The log's 15 values of a nominal state: n, e, d from the origin, v, roll, pitch, yaw, biases.
pub(crate) fn truth_row(o: &Nominal, n: &Nominal) -> Vec<f64> {
    let ned = o.ned_offset_of(&Vector3::new(n.lat, n.lon, n.h));
    ned.iter()
        .chain(n.v.iter())
        .chain(euler(&n.q).iter())
        .chain(n.ba.iter())
        .chain(n.bg.iter())
        .copied()
        .collect()
}

/// The nominal state of a row of 15 log values (the inverse of [`truth_row`]).
pub(crate) fn nominal_of(o: &Nominal, x: &[f64]) -> Nominal {
    let lla = o.displaced(&Vector3::new(x[0], x[1], x[2]));
    Nominal {
        lat: lla.x,
        lon: lla.y,
        h: lla.z,
        v: Vector3::new(x[3], x[4], x[5]),
        q: UnitQuaternion::from_euler_angles(x[6], x[7], x[8]),
        ba: Vector3::new(x[9], x[10], x[11]),
        bg: Vector3::new(x[12], x[13], x[14]),
    }
}
