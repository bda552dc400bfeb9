//! The AHRS of `estimator_models::ahrs`: an error-state filter (attitude error δθ, gyro-bias
//! error δb) around a nominal quaternion, so it is run through [`ahrs::Ahrs`] itself rather than
//! the generic EKF of [`crate::registry::EkfModel`].
//!
//! The filter starts at the attitude of the first accelerometer and magnetometer readings
//! (TRIAD) with zero gyro bias, and fuses the magnetometer against the reference field
//! `params.field` (the simulator's by default).
//!
//! The log's states are the nominal attitude as roll, pitch, yaw (ZYX, ENU, yaw from east
//! towards north) and the gyro bias; their σ are the attitude-error covariance carried to the
//! Euler angles to first order (σ² = diag(J P_δθ Jᵀ), J = ∂(roll, pitch, yaw)/∂δθ by central
//! differences at the estimate). The NEES is the filter's own: of (Log(q̂⁻¹ q), b − b̂) against
//! the 6×6 error covariance, with the true q from the `true_` Euler angles.
#![allow(non_snake_case)]

use estimator_core::nalgebra::{SMatrix, UnitQuaternion, Vector3};
use estimator_models::ahrs::{self, attitude};

use crate::entry::explain_by_spec;
use crate::registry::{
    at_row, each_row, euler_jacobian, steps, vars, ErrorFrame, Estimate, Info, Log, Model,
    Progress, RunResult, SensorInfo, Sim, SimOptions, Var,
};
use crate::tuning::{typed_tuning, Tuning};
use crate::CliError;

/// The AHRS model.
pub struct Ahrs;

typed_tuning! {
    /// The AHRS's tuning, each key declared once.
    #[derive(Debug, Clone, PartialEq)]
    struct AhrsTuning {
        /// probability of the χ² gate on the magnetometer (1: no gating)
        gate: f64 = "gate" => f.mag_gate.unwrap_or(1.0),
        /// initial σ of each attitude-error axis (rad)
        attitude0: f64 = "sigma0.attitude" => f.initial_attitude_std,
        /// initial σ of each gyro-bias axis (rad/s); the bias starts at zero
        bias0: f64 = "sigma0.bias" => f.initial_bias_std,
        /// gyro angle random walk N (rad/√s); one reading has σ = N/√dt
        gyro: f64 = "q.gyro" => f.gyro_arw,
        /// gyro-bias random walk (rad/s/√s)
        bias_walk: f64 = "random_walk.bias" => f.gyro_bias_rw,
        /// accelerometer σ per axis (m/s²), with any allowance for motion
        accelerometer: f64 = "r.accelerometer" => f.accel_std,
        /// magnetometer σ per axis (µT)
        magnetometer: f64 = "r.magnetometer" => f.mag_std,
        /// magnetic declination (rad, east positive) of the frame's north
        declination: f64 = "params.declination" => sim.declination,
        /// gravity g (m/s²)
        gravity: f64 = "params.gravity" => f.gravity,
        /// the Earth's magnetic field in the frame (ENU, µT), the magnetometer's
        /// reference
        field: [f64; 3] = "params.field" => sim.field().into(),
    }
    /// The library's filter configuration for the simulator's sensors.
    defaults {
        let f = sim_config().filter_config();
        let sim = sim_config();
    }
}

fn info() -> &'static Info {
    static INFO: std::sync::OnceLock<Info> = std::sync::OnceLock::new();
    INFO.get_or_init(|| Info {
        name: "ahrs",
        description: "attitude and heading reference: an error-state EKF on a quaternion with \
                      the gyro as input, the accelerometer as gravity and the vector \
                      magnetometer (100 Hz each); the magnetometer is gated",
        states: vars(
            &["roll", "pitch", "yaw", "bx", "by", "bz"],
            &["rad", "rad", "rad", "rad/s", "rad/s", "rad/s"],
        ),
        inputs: vars(&["wx", "wy", "wz"], &["rad/s"; 3]),
        sensors: vec![
            SensorInfo {
                function: "accelerometer",
                columns: vars(&["ax", "ay", "az"], &["m/s²"; 3]),
                extra: vec![],
            },
            SensorInfo {
                function: "magnetometer",
                columns: vars(&["mx", "my", "mz"], &["µT"; 3]),
                extra: vec![],
            },
        ],
        symbolic: attitude::SYMBOLIC.to_vec(),
    })
}

fn sim_config() -> ahrs::SimConfig {
    ahrs::SimConfig::default()
}

/// The attitude from roll, pitch, yaw.
fn quaternion(e: &[f64]) -> UnitQuaternion<f64> {
    UnitQuaternion::from_euler_angles(e[0], e[1], e[2])
}

impl Model for Ahrs {
    fn info(&self) -> &Info {
        info()
    }

    fn tuning(&self) -> Tuning {
        AhrsTuning::default().to_tuning()
    }

    // The accelerometer and the two forms of the magnetometer.
    explain_by_spec!(
        attitude,
        Some(&["accelerometer", "magnetometer", "mag_yaw"])
    );

    fn simulate(&self, opts: &SimOptions) -> Result<Sim, CliError> {
        let mut cfg = sim_config();
        cfg.steps = steps(opts.duration, cfg.dt)?;
        let samples = ahrs::simulate(&cfg, opts.seed);
        let mut out = Vec::with_capacity(samples.len());
        for (k, s) in samples.iter().enumerate() {
            // The gyro reading held over [t, t + dt] is the next sample's `gyro_prev`.
            let gyro = samples.get(k + 1).map_or(s.gyro_prev, |n| n.gyro_prev);
            let mut r: Vec<Option<f64>> = vec![Some(s.t)];
            r.extend(gyro.iter().map(|&v| Some(v)));
            r.extend(s.acc.iter().map(|&v| Some(v)));
            let mag_out = opts.out(s.t);
            r.extend(s.mag.iter().map(|&v| (!mag_out).then_some(v)));
            r.extend(ahrs::euler_zyx(&s.q).iter().map(|&v| Some(v)));
            r.extend(s.gyro_bias.iter().map(|&v| Some(v)));
            out.push(r);
        }
        let mut columns: Vec<String> = ["t", "wx", "wy", "wz", "ax", "ay", "az", "mx", "my", "mz"]
            .iter()
            .map(|s| s.to_string())
            .collect();
        columns.extend(
            info()
                .states
                .iter()
                .map(|v: &Var| format!("true_{}", v.name)),
        );
        Ok(Sim { columns, rows: out })
    }

    fn run(&self, log: &Log, tuning: &Tuning, progress: Progress<'_>) -> RunResult {
        let t = AhrsTuning::from_tuning(tuning)?;
        let cfg = ahrs::AhrsConfig {
            gyro_arw: t.gyro,
            gyro_bias_rw: t.bias_walk,
            accel_std: t.accelerometer,
            mag_std: t.magnetometer,
            gravity: t.gravity,
            declination: t.declination,
            mag_gate: (t.gate < 1.0).then_some(t.gate),
            initial_attitude_std: t.attitude0,
            initial_bias_std: t.bias0,
            ..ahrs::AhrsConfig::plain()
        };
        let (Some(f0), Some(m0)) = (&log.z[0][0], &log.z[0][1]) else {
            return Err(CliError::Run(
                "ahrs: the first row needs an accelerometer and a magnetometer reading \
                 (they give the initial attitude)"
                    .into(),
            ));
        };
        let at = |k: usize, e: estimator_core::Error| at_row(self.info().name, log, k, e);
        let field = Vector3::from(t.field);
        let q0 = ahrs::attitude_from_acc_mag(
            &Vector3::from_column_slice(f0),
            &Vector3::from_column_slice(m0),
            cfg.declination,
        )
        .ok_or_else(|| {
            CliError::Run(
                "ahrs: the first accelerometer and magnetometer readings are zero or \
                 parallel: no initial attitude"
                    .into(),
            )
        })?;
        let mut filter = ahrs::Ahrs::new(q0, Vector3::zeros(), field, cfg).map_err(|e| at(0, e))?;
        let predict = |filter: &mut ahrs::Ahrs, k: usize, dt: f64, u: &[f64]| {
            filter
                .predict(&Vector3::from_column_slice(u), dt)
                .map_err(|e| at(k, e))
        };
        let fuse = |filter: &mut ahrs::Ahrs, k: usize| {
            let mut nis = vec![None, None];
            if let Some(f) = &log.z[k][0] {
                let nu = filter
                    .update_accelerometer(&Vector3::from_column_slice(f))
                    .map_err(|e| at(k, e))?;
                nis[0] = Some((nu.nis, false));
            }
            if let Some(m) = &log.z[k][1] {
                let o = filter
                    .update_magnetometer(&Vector3::from_column_slice(m), log.t[k])
                    .map_err(|e| at(k, e))?;
                nis[1] = Some((o.nis, !o.accepted));
            }
            let q = filter.attitude();
            let P = *filter.covariance();
            let euler = ahrs::euler_zyx(&q);
            let J = euler_jacobian(&q, ErrorFrame::Body, ahrs::euler_zyx);
            let th = attitude::State::Q;
            let Pe = J * P.fixed_view::<3, 3>(th, th) * J.transpose();
            let b = filter.gyro_bias();
            let nees = match &log.truth {
                None => None,
                Some(truth) => {
                    let tq = quaternion(&truth[k]);
                    let tb = Vector3::from_column_slice(&truth[k][3..6]);
                    let e = filter.error_of(&tq, &tb);
                    Some(
                        estimator_core::consistency::nees(&e, &SMatrix::zeros(), &P)
                            .map_err(|e| at(k, e))?,
                    )
                }
            };
            Ok(Estimate {
                x: euler.iter().chain(b.iter()).copied().collect(),
                sigma: (0..3)
                    .map(|i| Pe[(i, i)].max(0.0).sqrt())
                    .chain(
                        (attitude::State::B..attitude::State::DIM)
                            .map(|i| P[(i, i)].max(0.0).sqrt()),
                    )
                    .collect(),
                nis,
                nees,
            })
        };
        each_row(log, &mut filter, progress, predict, fuse)
    }
}
