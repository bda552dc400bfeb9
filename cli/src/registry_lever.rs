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

use estimator_core::nalgebra::Vector3;
use estimator_models::lever_arm::{self, error_state as es};
use estimator_models::strapdown::{self, Nominal, Switches};

use crate::entry::explain_by_spec;
use crate::registry::{at_row, Estimate, Info, Log, Model, Progress, RunResult, Sim, SimOptions};
use crate::registry_ins::{
    fix_sensors, fuse_fixes, imu_inputs, imu_noise, initial_sigmas, ins_filter, ins_states,
    ins_tuning, origin, run_ins, start, FixTuning, InsTuning, LEVER,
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
        lx: f64 = "x0.lx" => lever[0],
        /// initial lever arm estimate from the IMU to the GNSS antenna, body axis y (m)
        ly: f64 = "x0.ly" => lever[1],
        /// initial lever arm estimate from the IMU to the GNSS antenna, body axis z (m)
        lz: f64 = "x0.lz" => lever[2],
        /// initial σ of each lever arm component (m)
        sigma: f64 = "sigma0.lever" => 0.3,
        /// random walk of each lever arm component (m/√s); the lever arm is constant, the
        /// walk only keeps the filter from locking on its first estimate
        walk: f64 = "random_walk.lever" => 1e-5,
    }
    /// The simulator's lever arm, known to 0.3 m.
    defaults {
        let lever = strapdown::SimConfig::default().lever;
    }
}

fn info() -> &'static Info {
    static INFO: std::sync::OnceLock<Info> = std::sync::OnceLock::new();
    INFO.get_or_init(|| Info {
        name: "lever-arm",
        description: "strapdown INS with the lever arm estimated, 18-state error-state EKF \
                      (the strapdown 15 and the IMU-to-antenna lever arm in the body \
                      frame) with the IMU as input and GNSS antenna position and velocity \
                      fixes (1 Hz); simulated on a figure-of-eight",
        states: ins_states(&LEVER, &["m"; 3]),
        inputs: imu_inputs(),
        sensors: fix_sensors(),
        symbolic: es::SYMBOLIC.to_vec(),
    })
}

ins_filter!(lever_arm::Ins, es::State::DIM);

impl Model for LeverArm {
    fn info(&self) -> &Info {
        info()
    }

    fn tuning(&self) -> Tuning {
        ins_tuning([
            LeverArmTuning::default().keys(),
            FixTuning::default().keys(),
        ])
    }

    explain_by_spec!(es);

    fn simulate(&self, opts: &SimOptions) -> Result<Sim, CliError> {
        crate::registry_ins::simulate(opts, true)
    }

    fn run(&self, log: &Log, tuning: &Tuning, progress: Progress<'_>) -> RunResult {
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
        let name = self.info().name;
        let ins = lever_arm::Ins::new(x0, lever0, sigmas, noise, walk, Switches::ALL)
            .map_err(|e| at_row(name, log, 0, e))?;
        let fuse = |ins: &mut lever_arm::Ins, k: usize| {
            fuse_fixes(
                ins,
                &log.z[k],
                [
                    &|ins, z| ins.update_position(z, &Rp, gate.as_ref()),
                    &|ins, z| ins.update_velocity(z, &Rv, gate.as_ref()),
                ],
            )
            .map_err(|e| at_row(name, log, k, e))
        };
        let error = |ins: &lever_arm::Ins, n: &Nominal, lever: &[f64]| {
            ins.error_against(n, &Vector3::from_column_slice(lever))
        };
        let lever = |ins: &lever_arm::Ins| ins.lever().iter().copied().collect();
        run_ins(name, log, progress, &o, ins, fuse, error, lever)
    }

    fn report(&self, last: &Estimate) -> Option<String> {
        let mut s = String::from("estimated lever arm (body frame, IMU to antenna):");
        for (i, name) in LEVER.iter().enumerate() {
            let (v, sg) = (
                last.x.get(es::State::DL + i)?,
                last.sigma.get(es::State::DL + i)?,
            );
            let _ = write!(s, " {name} = {v:.4} ± {sg:.4} m");
            if i < 2 {
                s.push(',');
            }
        }
        Some(s)
    }
}
