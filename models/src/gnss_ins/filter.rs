//! The filter of a run: the strapdown INS with its GNSS updates, the vehicle constraints in the
//! model language, the record the smoother needs, and what the filter gives at every epoch.

use std::fmt;

use estimator_core::gating::Gate;
use estimator_core::model;
use estimator_core::nalgebra::{Cholesky, Matrix3, SMatrix, SVector, UnitQuaternion, Vector3};
use estimator_core::Process;

use super::config::RunConfig;
use super::read::GnssEpoch;
use crate::strapdown::{error_state, Ins, Nominal, Switches};

/// Vehicle constraints over the 15 error states of the strapdown INS ([`error_state::State`],
/// imported), for [`Ins::update_with`].
// ANCHOR: real_gnss_ins_constraints
#[model]
pub mod constraints {
    use estimator_core::nalgebra::{Matrix3, Vector2, Vector3};

    /// The error state of the strapdown INS: δp, δv, δθ, δb_a, δb_g.
    #[helpers]
    pub use crate::strapdown::error_state::State;

    /// Non-holonomic constraints: the lateral and vertical body velocities of the true state,
    /// C_trueᵀ v_true with C_trueᵀ = Ĉᵀ (I − [δθ×]) (`ct` = Ĉᵀ, `v` the nominal NED velocity).
    /// A car that neither slides nor jumps measures them as zero.
    #[measurement(std = 0.1)]
    pub fn nhc(x: &State, ct: &Matrix3<f64>, v: &Vector3<f64>) -> Vector2<f64> {
        let vt = v + x.dv;
        let vb = ct * (vt - x.dth.cross(&vt));
        Vector2::new(vb.y, vb.z)
    }

    /// Zero-rate update at rest: the gyro bias error, measured as ω_meas − b̂_g − Ĉᵀ ω_ie.
    #[measurement(std = 0.001)]
    pub fn zero_rate(x: &State) -> Vector3<f64> {
        x.dbg
    }
}
// ANCHOR_END: real_gnss_ins_constraints

/// One output epoch: the antenna's position and velocity at an IMU epoch.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Output {
    /// Time: the IMU epoch's `t_gps_s` plus the time offset (s).
    pub t: f64,
    /// The antenna's latitude, longitude (rad), height (m).
    pub lla: Vector3<f64>,
    /// The antenna's NED velocity (m/s).
    pub velocity: Vector3<f64>,
    /// The body attitude: roll, pitch, yaw (rad).
    pub attitude: Vector3<f64>,
    /// σ of the position error N, E, D (m), from the filter's P (NaN where not computed: the
    /// smoothed output).
    pub sigma_position: Vector3<f64>,
    /// σ of the velocity error N, E, D (m/s).
    pub sigma_velocity: Vector3<f64>,
    /// σ of the attitude error about N, E, D (rad); about D it is the heading's.
    pub sigma_attitude: Vector3<f64>,
}

/// Counts of the updates of a run.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Counts {
    /// GNSS position updates fused.
    pub position: usize,
    /// GNSS position updates rejected by the gate.
    pub position_rejected: usize,
    /// Rejected GNSS positions fused anyway after [`RunConfig::gate_lockout`] rejections in a row.
    pub position_forced: usize,
    /// GNSS velocity updates fused.
    pub velocity: usize,
    /// GNSS velocity updates rejected by the gate.
    pub velocity_rejected: usize,
    /// GNSS epochs withheld by the outages.
    pub withheld: usize,
    /// NHC updates.
    pub nhc: usize,
    /// ZUPT epochs.
    pub zupt: usize,
}

/// Errors of a run: bad data, or a numerical failure of the filter.
#[derive(Debug, Clone, PartialEq)]
pub enum RunError {
    /// Too few samples, no GNSS before the IMU starts, …
    Data(String),
    /// The filter failed.
    Filter(estimator_core::Error),
}

impl fmt::Display for RunError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            RunError::Data(m) => write!(f, "data: {m}"),
            RunError::Filter(e) => write!(f, "filter: {e}"),
        }
    }
}

impl std::error::Error for RunError {}

impl From<estimator_core::Error> for RunError {
    fn from(e: estimator_core::Error) -> Self {
        RunError::Filter(e)
    }
}

/// The record of one predict step for the smoother: C_k and the correction injected at the
/// epoch it leads to.
pub(super) struct SmootherStep {
    pub(super) C: SMatrix<f64, 15, 15>,
    pub(super) correction: SVector<f64, 15>,
}

/// The filter and what the smoother needs of it.
pub(super) struct Filter<'a> {
    pub(super) ins: Ins,
    pub(super) cfg: &'a RunConfig,
    pub(super) gate: Option<Gate>,
    pub(super) steps: Vec<SmootherStep>,
    pub(super) counts: Counts,
    pub(super) rejected_in_row: usize,
    /// The filter's time (s).
    pub(super) t: f64,
    /// (time, the sum of the INS velocity changes of all predict steps up to it), over the
    /// last [`RunConfig::velocity_lag`] and a little more.
    pub(super) dv: std::collections::VecDeque<(f64, Vector3<f64>)>,
    /// (time, NIS) of every GNSS position fused or gated.
    pub(super) nis: Vec<(f64, f64)>,
    /// … and of every GNSS velocity.
    pub(super) nis_velocity: Vec<(f64, f64)>,
    /// Whether the heading is known (given, or aligned).
    pub(super) aligned: bool,

    /// The longest run of rejected positions: (length, time of its first), and the current
    /// run's start.
    pub(super) longest_rejected: (usize, f64),
    pub(super) run_start: f64,
}

impl Filter<'_> {
    pub(super) fn predict(
        &mut self,
        f: &Vector3<f64>,
        w: &Vector3<f64>,
        dt: f64,
    ) -> Result<(), RunError> {
        let v0 = self.ins.nominal().v;
        self.step(f, w, dt)?;
        self.t += dt;
        if self.cfg.velocity_lag > 0.0 {
            let sum = self.dv.back().map_or(Vector3::zeros(), |b| b.1);
            let dv = self.ins.nominal().v - v0;
            self.dv.push_back((self.t, sum + dv));
            while self
                .dv
                .get(1)
                .is_some_and(|d| d.0 < self.t - self.cfg.velocity_lag)
            {
                self.dv.pop_front();
            }
        }
        Ok(())
    }

    /// v̂(t) − v̂(t − lag) from the mechanisation (zero if the record is shorter than the lag:
    /// at the start, where the vehicle is at rest).
    fn motion_over_lag(&self) -> Vector3<f64> {
        let lag = self.cfg.velocity_lag;
        let (Some(first), Some(last)) = (self.dv.front(), self.dv.back()) else {
            return Vector3::zeros();
        };
        let t = self.t - lag;
        if lag <= 0.0 || t < first.0 {
            return Vector3::zeros();
        }
        let i = self.dv.partition_point(|d| d.0 <= t);
        let at = match (i.checked_sub(1).map(|j| self.dv[j]), self.dv.get(i)) {
            (Some(a), Some(b)) if b.0 > a.0 => a.1 + (b.1 - a.1) * ((t - a.0) / (b.0 - a.0)),
            (Some(a), _) => a.1,
            (None, _) => first.1,
        };
        last.1 - at
    }

    fn step(&mut self, f: &Vector3<f64>, w: &Vector3<f64>, dt: f64) -> Result<(), RunError> {
        if self.cfg.smooth {
            // ANCHOR: real_gnss_ins_smoother_step
            let params = self.ins.step_params(f, dt)?;
            let F = error_state::Step
                .transition(&SVector::zeros(), &SVector::zeros(), &params)
                .F;
            let P = *self.ins.covariance();
            self.ins.predict(f, w, dt)?;
            let Pm = *self.ins.covariance();
            let chol = Cholesky::new(Pm).ok_or(estimator_core::Error::NumericalFailure {
                what: "predicted covariance for the smoother",
            })?;
            let C = chol.solve(&(F * P)).transpose();
            self.steps.push(SmootherStep {
                C,
                correction: SVector::zeros(),
            });
            // ANCHOR_END: real_gnss_ins_smoother_step
        } else {
            self.ins.predict(f, w, dt)?;
        }
        Ok(())
    }

    /// Adds the correction the last update injected (the nominal state's change, in error
    /// coordinates) to the current epoch's record.
    pub(super) fn note(&mut self, before: &Nominal) {
        if let Some(step) = self.steps.last_mut() {
            step.correction += difference(before, self.ins.nominal());
        }
    }

    pub(super) fn gnss(&mut self, g: &GnssEpoch) -> Result<(), RunError> {
        let before = *self.ins.nominal();
        let lever = self.cfg.lever;
        // ANCHOR: real_gnss_ins_gnss
        let st = g.velocity.norm() * self.cfg.timing_sigma;
        let mut Rp = g.position_covariance() + Matrix3::identity() * (st * st);
        // Before the heading is known the lever arm points anywhere in the horizontal: its
        // length is added to the σ, and the gate waits for the alignment.
        let gate = if self.aligned {
            self.gate.as_ref()
        } else {
            let l2 = lever.xy().norm_squared();
            Rp[(0, 0)] += l2;
            Rp[(1, 1)] += l2;
            None
        };
        let r = self.ins.update_position(&g.lla, &Rp, &lever, gate)?;
        self.nis.push((g.t, r.innovation().nis));
        if r.is_accepted() {
            self.counts.position += 1;
        } else {
            self.counts.position_rejected += 1;
            if self.rejected_in_row == 0 {
                self.run_start = g.t;
            }
            self.rejected_in_row += 1;
            if self.rejected_in_row > self.longest_rejected.0 {
                self.longest_rejected = (self.rejected_in_row, self.run_start);
            }
            if self.rejected_in_row > self.cfg.gate_lockout {
                // The only absolute sensor must not be locked out: fuse it ungated.
                self.ins.update_position(&g.lla, &Rp, &lever, None)?;
                self.counts.position_forced += 1;
                self.rejected_in_row = 0;
            }
        }
        if r.is_accepted() {
            self.rejected_in_row = 0;
        }
        if self.cfg.velocity {
            let z = g.velocity + self.motion_over_lag();

            let r = self.ins.update_velocity(
                &z,
                &g.velocity_covariance(),
                &lever,
                self.gate.as_ref(),
            )?;
            self.nis_velocity.push((g.t, r.innovation().nis));

            if r.is_accepted() {
                self.counts.velocity += 1;
            } else {
                self.counts.velocity_rejected += 1;
            }
        }
        self.note(&before);
        // ANCHOR_END: real_gnss_ins_gnss
        Ok(())
    }
}

/// The nominal state `after` minus `before` in the error state's coordinates.
fn difference(before: &Nominal, after: &Nominal) -> SVector<f64, 15> {
    before.error_to(after)
}

/// The nominal state `n` corrected by the error `e`.
pub(super) fn corrected(n: &Nominal, e: &SVector<f64, 15>) -> Nominal {
    let lla = n.displaced(&e.fixed_rows::<3>(0).into_owned());
    Nominal {
        lat: lla.x,
        lon: lla.y,
        h: lla.z,
        v: n.v + e.fixed_rows::<3>(3),
        q: UnitQuaternion::from_scaled_axis(e.fixed_rows::<3>(6).into_owned()) * n.q,
        ba: n.ba + e.fixed_rows::<3>(9),
        bg: n.bg + e.fixed_rows::<3>(12),
    }
}

pub(super) fn output_of(
    n: &Nominal,
    w: &Vector3<f64>,
    lever: &Vector3<f64>,
    t: f64,
    P: Option<&SMatrix<f64, 15, 15>>,
) -> Output {
    let (lla, velocity) = n.antenna(lever, w, Switches::ALL);
    let (r, p, y) = n.q.euler_angles();
    let sd = |i: usize| Vector3::from_fn(|k, _| P.map_or(f64::NAN, |P| P[(i + k, i + k)].sqrt()));
    Output {
        t,
        lla,
        velocity,
        attitude: Vector3::new(r, p, y),
        sigma_position: sd(0),
        sigma_velocity: sd(3),
        sigma_attitude: sd(6),
    }
}
