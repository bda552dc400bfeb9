//! An entry's filter over a log: the prior, noise and σ read from the tuning ([`Setup`]), then
//! the EKF over the state itself or, for a model with rotations, over the error of a stored
//! nominal state that each accepted correction is injected into.

use estimator_core::nalgebra::{Quaternion, SMatrix, SVector, UnitQuaternion, Vector3};
use estimator_core::spec::{ModelSpec, Nominal, ParamSet};
use estimator_core::{Ekf, Gate, Process, ProcessNoise};

use super::explain::{build, names, values};
use super::sensor::Sample;
use super::EkfModel;
use crate::registry::{
    each_row, euler_jacobian, param, vector, ErrorFrame, Estimate, Log, Params, Progress, RunResult,
};
use crate::tuning::Tuning;
use crate::CliError;

/// What a run reads from the tuning: the prior, the noise, each sensor's σ, the parameters and
/// the gate.
struct Setup<const NX: usize, const NU: usize> {
    /// x₀ as the log gives it (a rotation as roll, pitch, yaw).
    x0: Vec<f64>,
    P0: SMatrix<f64, NX, NX>,
    noise: ProcessNoise<NX, NU>,
    /// Each state's random-walk σ (for an exact Q).
    rw: Vec<f64>,
    /// Each used sensor's σ per column.
    r: Vec<Vec<f64>>,
    params: Params,
    gate: Option<Gate>,
}

impl<S: ModelSpec<NX, NU>, const NX: usize, const NU: usize> EkfModel<S, NX, NU> {
    /// [`Model::run`](crate::registry::Model::run): the filter over the state itself, or over
    /// the error of a nominal state where the model has rotations.
    pub(super) fn run_log(&self, log: &Log, tuning: &Tuning, progress: Progress<'_>) -> RunResult {
        let setup = self.setup(tuning)?;
        match S::nominal() {
            None => self.run_vector(log, &setup, progress),
            Some(nominal) => self.run_nominal(&nominal, log, &setup, progress),
        }
    }

    fn setup(&self, tuning: &Tuning) -> Result<Setup<NX, NU>, CliError> {
        let i = &self.info;
        let x0 = tuning.x0.numbers("x0", names(&i.states))?;
        let s0 = tuning.sigma0.numbers("sigma0", names(&i.states))?;
        let q = tuning.q.numbers("q", names(&i.inputs))?;
        let rw = tuning
            .random_walk
            .numbers("random_walk", names(&i.states))?;
        let r: Vec<Vec<f64>> = i
            .sensors
            .iter()
            .map(|s| tuning.r.numbers("r", names(&s.columns)))
            .collect::<Result<_, _>>()?;
        Ok(Setup {
            x0,
            P0: SMatrix::<f64, NX, NX>::from_diagonal(&vector::<NX>(&s0)?.map(|s| s * s)),
            noise: ProcessNoise {
                input_variance: vector::<NU>(&q)?.map(|s| s * s),
                random_walk: vector::<NX>(&rw)?.map(|s| s * s),
            },
            rw,
            r,
            params: self.params_of(tuning)?,
            gate: tuning.gate()?,
        })
    }

    /// Fuses the samples of row `k`, each sensor's NIS and whether the gate rejected it. For
    /// a model with rotations, `nominal` is the nominal state (the measurements' parameter
    /// `x`), into which each accepted correction is injected before the next sensor.
    fn fuse_samples(
        &self,
        ekf: &mut Ekf<NX>,
        mut nominal: Option<(&Nominal<NX>, &mut Vec<f64>)>,
        log: &Log,
        k: usize,
        setup: &Setup<NX, NU>,
    ) -> Result<Vec<Option<(f64, bool)>>, CliError> {
        let i = &self.info;
        let mut nis = Vec::with_capacity(i.sensors.len());
        for (j, (s, _)) in self.used().iter().enumerate() {
            let Some(z) = &log.z[k][j] else {
                nis.push(None);
                continue;
            };
            // z, then the cells of the parameters read from the row.
            let (z, mut extra) = z.split_at(i.sensors[j].columns.len().min(z.len()));
            let p = values(s.fields(), |n, len| match (&nominal, n) {
                (Some((_, x)), "x") => x.to_vec(),
                _ if self.row_param(n).is_none() => param(&setup.params, n, len),
                _ => {
                    let (v, rest) = extra.split_at(len.min(extra.len()));
                    extra = rest;
                    v.to_vec()
                }
            });
            let sample = Sample {
                z,
                params: &p,
                sigma: &setup.r[j],
                gate: setup.gate.as_ref(),
            };
            let (value, rejected) = s.update(ekf, &sample)?;
            if let (Some((n, x)), false) = (nominal.as_mut(), rejected) {
                inject(n, x, ekf)?;
            }
            nis.push(Some((value, rejected)));
        }
        Ok(nis)
    }

    /// The filter of a model with a vector state: an EKF over it.
    fn run_vector(&self, log: &Log, setup: &Setup<NX, NU>, progress: Progress<'_>) -> RunResult {
        let mut ekf = Ekf::new(vector::<NX>(&setup.x0)?, setup.P0)?;
        let step_fields = <S::Process as Process<NX, NU>>::Params::fields();
        // ANCHOR: cli_run_loop
        let predict = |ekf: &mut Ekf<NX>, k: usize, dt: f64, u: &[f64]| {
            let u = vector::<NU>(u)?;
            let sp = build(&values(step_fields, |n, len| match n {
                "dt" => vec![dt],
                _ => param(&setup.params, n, len),
            }))?;
            match self.exact_q {
                None => ekf.predict(&self.process, &u, &sp, &setup.noise),
                Some(q) => ekf.predict_with_q(&self.process, &u, &sp, &q(dt, &setup.rw)),
            }
            .map_err(|e| at_time(log, k, e.into()))
        };
        let fuse = |ekf: &mut Ekf<NX>, k: usize| {
            let nis = self
                .fuse_samples(ekf, None, log, k, setup)
                .map_err(|e| at_time(log, k, e))?;
            let nees = match &log.truth {
                None => None,
                Some(truth) => Some(
                    estimator_core::consistency::nees(
                        &vector::<NX>(&truth[k])?,
                        ekf.state(),
                        ekf.covariance(),
                    )
                    .map_err(|e| at_time(log, k, e.into()))?,
                ),
            };
            Ok(Estimate {
                x: ekf.state().iter().copied().collect(),
                sigma: ekf.standard_deviations().iter().copied().collect(),
                nis,
                nees,
            })
        };
        let out = each_row(log, &mut ekf, progress, predict, fuse)?;
        // ANCHOR_END: cli_run_loop
        Ok(out)
    }

    /// The filter of a model whose state holds rotations: the nominal state, stored, and an
    /// EKF over the error δx about it, zero after every injection — the steps of
    /// [`Eskf`](estimator_core::Eskf), with the state as numbers. Each prediction propagates
    /// P through the error model's F and G at the nominal state and input and moves the nominal
    /// state by the step; each accepted update injects δx and resets P.
    fn run_nominal(
        &self,
        nominal: &Nominal<NX>,
        log: &Log,
        setup: &Setup<NX, NU>,
        progress: Progress<'_>,
    ) -> RunResult {
        let x0 = stored(nominal, &setup.x0)?;
        let mut filter = (Ekf::new(SVector::zeros(), setup.P0)?, x0);
        let step_fields = <S::Process as Process<NX, NU>>::Params::fields();
        let own: Vec<(&str, usize)> = step_fields
            .iter()
            .filter(|(n, _)| *n != "x" && *n != "u")
            .copied()
            .collect();
        let predict = |f: &mut (Ekf<NX>, Vec<f64>), k: usize, dt: f64, u: &[f64]| {
            let value = |n: &str, len: usize| match n {
                "dt" => vec![dt],
                _ => param(&setup.params, n, len),
            };
            let sp = build(&values(step_fields, |n, len| match n {
                "x" => f.1.clone(),
                "u" => u.to_vec(),
                _ => value(n, len),
            }))?;
            let du = SVector::<f64, NU>::zeros();
            match self.exact_q {
                None => f.0.predict(&self.process, &du, &sp, &setup.noise),
                Some(q) => {
                    f.0.predict_with_q(&self.process, &du, &sp, &q(dt, &setup.rw))
                }
            }
            .map_err(|e| at_time(log, k, e.into()))?;
            f.1 = (nominal.next)(&f.1, u, &values(&own, value)).ok_or_else(|| {
                CliError::Run("internal: the step's parameters do not build".into())
            })?;
            Ok(())
        };
        let fuse = |f: &mut (Ekf<NX>, Vec<f64>), k: usize| {
            let (ekf, x) = (&mut f.0, &mut f.1);
            let nis = self
                .fuse_samples(ekf, Some((nominal, x)), log, k, setup)
                .map_err(|e| at_time(log, k, e))?;
            let nees = match &log.truth {
                None => None,
                Some(truth) => {
                    let error = (nominal.local)(x, &stored(nominal, &truth[k])?);
                    Some(
                        estimator_core::consistency::nees(
                            &error,
                            &SVector::zeros(),
                            ekf.covariance(),
                        )
                        .map_err(|e| at_time(log, k, e.into()))?,
                    )
                }
            };
            let (x, sigma) = log_form(nominal, x, ekf.covariance());
            Ok(Estimate {
                x,
                sigma,
                nis,
                nees,
            })
        };
        each_row(log, &mut filter, progress, predict, fuse)
    }
}

/// An error at row `k` of `log`, with its time.
fn at_time(log: &Log, k: usize, e: CliError) -> CliError {
    match e {
        CliError::Run(m) => CliError::Run(format!("at t = {} s: {m}", log.t[k])),
        e => e,
    }
}

/// Injects the error estimate into the nominal state `x` and resets it: P ← J P Jᵀ
/// (symmetrised) with the reset Jacobian, δx ← 0; as [`Eskf`](estimator_core::Eskf) does.
fn inject<const NX: usize>(
    nominal: &Nominal<NX>,
    x: &mut Vec<f64>,
    ekf: &mut Ekf<NX>,
) -> Result<(), CliError> {
    let dx = *ekf.state();
    let J = (nominal.reset_jacobian)(x, &dx);
    *x = (nominal.retract)(x, &dx);
    if let Some(J) = J {
        let P = J * ekf.covariance() * J.transpose();
        ekf.set_covariance(0.5 * (P + P.transpose()))?;
    }
    ekf.set_state(SVector::zeros())?;
    Ok(())
}

/// The stored state of a state in the log's form: each rotation from its roll, pitch and yaw.
pub(super) fn stored<const NX: usize>(
    nominal: &Nominal<NX>,
    v: &[f64],
) -> Result<Vec<f64>, CliError> {
    vector::<NX>(v)?;
    let mut out = Vec::with_capacity(nominal.storage_dim);
    let mut t = 0;
    while t < NX {
        if nominal.rotations.iter().any(|r| r.0 == t) {
            let q = UnitQuaternion::from_euler_angles(v[t], v[t + 1], v[t + 2]);
            out.extend([q.w, q.i, q.j, q.k]);
            t += 3;
        } else {
            out.push(v[t]);
            t += 1;
        }
    }
    Ok(out)
}

/// A stored state in the log's form (each rotation as its roll, pitch and yaw), with the σ of
/// each component: a rotation's the Euler angles' through the Jacobian of their change with the
/// body-frame error, by central differences of 10⁻⁶ rad; the others √P_ii.
fn log_form<const NX: usize>(
    nominal: &Nominal<NX>,
    x: &[f64],
    P: &SMatrix<f64, NX, NX>,
) -> (Vec<f64>, Vec<f64>) {
    let euler = |q: &UnitQuaternion<f64>| {
        let (r, p, y) = q.euler_angles();
        Vector3::new(r, p, y)
    };
    let (mut out, mut sigma) = (Vec::with_capacity(NX), Vec::with_capacity(NX));
    let (mut t, mut s) = (0, 0);
    while t < NX {
        if let Some(&(_, so)) = nominal.rotations.iter().find(|r| r.0 == t) {
            let q = UnitQuaternion::from_quaternion(Quaternion::new(
                x[so],
                x[so + 1],
                x[so + 2],
                x[so + 3],
            ));
            let J = euler_jacobian(&q, ErrorFrame::Body, euler);
            let C = J * P.fixed_view::<3, 3>(t, t) * J.transpose();
            out.extend(euler(&q).iter());
            sigma.extend((0..3).map(|i| C[(i, i)].max(0.0).sqrt()));
            (t, s) = (t + 3, so + 4);
        } else {
            out.push(x[s]);
            sigma.push(P[(t, t)].max(0.0).sqrt());
            (t, s) = (t + 1, s + 1);
        }
    }
    (out, sigma)
}
