//! The lever-arm INS of `estimator_models::lever_arm`: the strapdown 15-state closed-loop
//! error-state filter with the lever arm from the IMU to the GNSS antenna as three more states
//! ([`lever_arm::Ins`], 18 in all), on the strapdown simulator's figure-of-eight, which turns
//! the body through every heading so that the horizontal lever arm becomes observable.
//!
//! The log's states are the strapdown INS's (see [`crate::registry_ins`]) and the estimated
//! lever arm l̂ = (lx, ly, lz) in the body frame (m), its σ that of P's lever arm block. The
//! NEES is the filter's own, of [`lever_arm::Ins::error_against`] against the 18×18 P.
#![allow(non_snake_case)]

use std::fmt::Write;

use estimator_core::nalgebra::{Matrix3, SVector, Vector3};
use estimator_core::{Gated, Measurement, Process};
use estimator_models::lever_arm::{self, error_state as es};
use estimator_models::strapdown::{self, Switches};

use crate::registry::{
    layout_names, param, rows, vars, vector, Estimate, Evaluation, Info, Log, Model, Params,
    SensorInfo, Sim, SimOptions,
};
use crate::registry_ins::{
    imu_noise, initial_sigmas, ins_sigma, nominal_of, origin, start, truth_row, FixTuning,
    InsTuning, LEVER, STATES,
};
use crate::tuning::{typed_tuning, Tuning};
use crate::CliError;

/// The lever-arm INS model.
pub struct LeverArm;

typed_tuning! {
    /// The lever arm's keys (the others are the strapdown's).
    #[derive(Debug, Clone, PartialEq)]
    struct LeverArmTuning {
        /// initial lever arm estimate from the IMU to the GNSS antenna, body axis x (m)
        lx: f64 = "x0.lx",
        /// initial lever arm estimate from the IMU to the GNSS antenna, body axis y (m)
        ly: f64 = "x0.ly",
        /// initial lever arm estimate from the IMU to the GNSS antenna, body axis z (m)
        lz: f64 = "x0.lz",
        /// initial σ of each lever arm component (m)
        sigma: f64 = "sigma0.lever",
        /// random walk of each lever arm component (m/√s); the lever arm is constant, the
        /// walk only keeps the filter from locking on its first estimate
        walk: f64 = "random_walk.lever",
    }
}

impl Default for LeverArmTuning {
    /// The simulator's lever arm, known to 0.3 m.
    fn default() -> LeverArmTuning {
        let lever = strapdown::SimConfig::default().lever;
        LeverArmTuning {
            lx: lever[0],
            ly: lever[1],
            lz: lever[2],
            sigma: 0.3,
            walk: 1e-5,
        }
    }
}

fn info() -> &'static Info {
    static INFO: std::sync::OnceLock<Info> = std::sync::OnceLock::new();
    INFO.get_or_init(|| {
        let mut names: Vec<&str> = STATES.to_vec();
        names.extend(LEVER);
        Info {
            name: "lever-arm",
            description: "strapdown INS with the lever arm estimated, 18-state error-state EKF \
                          (the strapdown 15 and the IMU-to-antenna lever arm in the body \
                          frame) with the IMU as input and GNSS antenna position and velocity \
                          fixes (1 Hz); simulated on a figure-of-eight",
            states: vars(
                &names,
                &[
                    "m", "m", "m", "m/s", "m/s", "m/s", "rad", "rad", "rad", "m/s²", "m/s²",
                    "m/s²", "rad/s", "rad/s", "rad/s", "m", "m", "m",
                ],
            ),
            inputs: vars(
                &["fx", "fy", "fz", "wx", "wy", "wz"],
                &["m/s²", "m/s²", "m/s²", "rad/s", "rad/s", "rad/s"],
            ),
            sensors: vec![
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
            ],
            symbolic: es::SYMBOLIC.to_vec(),
        }
    })
}

impl Model for LeverArm {
    fn info(&self) -> &Info {
        info()
    }

    fn tuning(&self) -> Tuning {
        Tuning::from_keys(
            [
                InsTuning::default().keys(),
                LeverArmTuning::default().keys(),
                FixTuning::default().keys(),
            ]
            .concat(),
        )
    }

    fn param_len(&self, name: &str) -> usize {
        match name {
            "c" => 9,
            "v" | "f" | "lever" | "w" | "w_in" => 3,
            _ => 1,
        }
    }

    fn point_names(&self) -> (Vec<String>, Vec<String>) {
        layout_names::<es::State, es::Input>()
    }

    fn evaluate(&self, x: &[f64], u: &[f64], p: &Params) -> Result<Vec<Evaluation>, CliError> {
        crate::registry_ins::loosely_coupled_evaluate!(es, 18, x, u, p)
    }

    fn simulate(&self, opts: &SimOptions) -> Result<Sim, CliError> {
        crate::registry_ins::simulate(opts, true)
    }

    fn run(
        &self,
        log: &Log,
        tuning: &Tuning,
        progress: &mut dyn FnMut(usize),
    ) -> Result<Vec<Estimate>, CliError> {
        let t = InsTuning::from_tuning(tuning)?;
        let l = LeverArmTuning::from_tuning(tuning)?;
        let (o, x0, noise) = (origin(&t), start(&t), imu_noise(&t)?);
        let sigmas = lever_arm::Ins::initial_sigmas(&initial_sigmas(&t), l.sigma);
        let lever0 = Vector3::new(l.lx, l.ly, l.lz);
        let walk = l.walk;
        if !(walk.is_finite() && walk >= 0.0) {
            return Err(CliError::Usage(format!(
                "random_walk.lever = {walk}: a σ (m/√s), finite and not negative"
            )));
        }
        let (Rp, Rv) = FixTuning::from_tuning(tuning)?.r();
        let gate = tuning.gate()?;
        let at = |k: usize, e: estimator_core::Error| {
            CliError::Run(format!("lever-arm at t = {} s: {e}", log.t[k]))
        };
        let mut ins = lever_arm::Ins::new(x0, lever0, sigmas, noise, walk, Switches::ALL)
            .map_err(|e| at(0, e))?;
        let outcome = |g: Gated<3>| (g.innovation().nis, !g.is_accepted());
        let mut out = Vec::with_capacity(log.t.len());
        for k in 0..log.t.len() {
            progress(k);
            if k > 0 {
                let dt = log.t[k] - log.t[k - 1];
                if dt > 0.0 {
                    let u = &log.u[k - 1];
                    ins.predict(
                        &Vector3::from_column_slice(&u[..3]),
                        &Vector3::from_column_slice(&u[3..6]),
                        dt,
                    )
                    .map_err(|e| at(k, e))?;
                }
            }
            let mut nis = vec![None, None];
            if let Some(z) = &log.z[k][0] {
                let g = ins
                    .update_position(&Vector3::from_column_slice(z), &Rp, gate.as_ref())
                    .map_err(|e| at(k, e))?;
                nis[0] = Some(outcome(g));
            }
            if let Some(z) = &log.z[k][1] {
                let g = ins
                    .update_velocity(&Vector3::from_column_slice(z), &Rv, gate.as_ref())
                    .map_err(|e| at(k, e))?;
                nis[1] = Some(outcome(g));
            }
            let n = *ins.nominal();
            let P = *ins.covariance();
            let nees = match &log.truth {
                None => None,
                Some(truth) => {
                    let (x, lever) = truth[k].split_at(STATES.len());
                    let e =
                        ins.error_against(&nominal_of(&o, x), &Vector3::from_column_slice(lever));
                    Some(
                        estimator_core::consistency::nees(&e, &SVector::zeros(), &P)
                            .map_err(|e| at(k, e))?,
                    )
                }
            };
            let sigma = ins_sigma(&P, &n.q);
            let mut x = truth_row(&o, &n);
            x.extend(ins.lever().iter());
            out.push(Estimate {
                x,
                sigma,
                nis,
                nees,
            });
        }
        Ok(out)
    }

    fn report(&self, last: &Estimate) -> Option<String> {
        let mut s = String::from("estimated lever arm (body frame, IMU to antenna):");
        for (i, name) in LEVER.iter().enumerate() {
            let (v, sg) = (last.x.get(15 + i)?, last.sigma.get(15 + i)?);
            let _ = write!(s, " {name} = {v:.4} ± {sg:.4} m");
            if i < 2 {
                s.push(',');
            }
        }
        Some(s)
    }
}
