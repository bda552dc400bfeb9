//! The [`pv`](super::pv) EKF over a RINEX file, one epoch at a time, through outages.

#![allow(non_snake_case)]

use estimator_core::gating::Gate;
use estimator_core::run_loop::{self, Source, Step};
use estimator_core::{Ekf, Update};
use nalgebra::{Matrix1, SMatrix, SVector, Vector1, Vector3};

use crate::gnss::geodesy::{ecef_to_enu, ecef_to_geodetic, enu_rotation};
use crate::gnss::pseudorange::{discrete_q, pv, ProcessNoiseDensities};
use crate::gnss::rinex::{NavFile, ObsEpoch, ObsFile};
use crate::gnss::time::GpsTime;

use super::spp::{pv_state, solve_epoch, EpochSolution, Fix};
use super::{iono_params, line_of_sight, prepare_epoch, NoSolution, SppOptions};

/// Settings of [`run_ekf`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EkfOptions {
    /// The measurement side (mask, weights, corrections), shared with SPP.
    pub spp: SppOptions,
    /// Process noise densities; default: a nearly static receiver (q_v = 10⁻⁴ m²/s³) and the
    /// TCXO of [`pv`].
    pub noise: ProcessNoiseDensities,
    /// Initial velocity σ (m/s); default 1.
    pub initial_velocity_std: f64,
    /// Initial clock drift σ (m/s); default 1000 (a receiver's drift is unknown to a few ppm).
    pub initial_drift_std: f64,
    /// χ² gate probability of each scalar update; `None` fuses everything. Default 0.9999.
    pub gate: Option<f64>,
    /// A simulated outage: no measurement is fused from `start` for `duration` seconds.
    pub outage: Option<(GpsTime, f64)>,
}

impl Default for EkfOptions {
    fn default() -> Self {
        EkfOptions {
            spp: SppOptions::default(),
            noise: ProcessNoiseDensities::from_allan(1e-4, 2e-19, 2e-20),
            initial_velocity_std: 1.0,
            initial_drift_std: 1000.0,
            gate: Some(0.9999),
            outage: None,
        }
    }
}

/// The filter at one epoch, after its updates (or its prediction alone).
#[derive(Debug, Clone, PartialEq)]
pub struct EkfEpoch {
    /// The epoch's time tag.
    pub time: GpsTime,
    /// The state (p, v, b, d).
    pub x: SVector<f64, 8>,
    /// The standard deviations of the state.
    pub sigma: SVector<f64, 8>,
    /// Satellites fused.
    pub used: usize,
    /// Satellites refused by the gate.
    pub rejected: usize,
    /// No measurement was fused (outage, or nothing usable).
    pub predicted_only: bool,
}

impl EkfEpoch {
    /// The position.
    pub fn position(&self) -> Vector3<f64> {
        Vector3::new(self.x[0], self.x[1], self.x[2])
    }

    /// The ENU error of the position against a reference ECEF point.
    pub fn enu_error(&self, reference: &Vector3<f64>) -> Vector3<f64> {
        ecef_to_enu(&self.position(), reference)
    }

    /// The position σ in ENU at the estimate: √diag(R P_pp Rᵀ) (m), from the full P.
    pub fn enu_sigma(&self, P: &SMatrix<f64, 8, 8>) -> Vector3<f64> {
        let g = ecef_to_geodetic(&self.position());
        let R = enu_rotation(g.lat, g.lon);
        let Ppp = P.fixed_view::<3, 3>(0, 0).into_owned();
        (R * Ppp * R.transpose()).diagonal().map(f64::sqrt)
    }
}

/// The [`pv`] EKF over a whole file.
///
/// Started at the first epoch with a single-point fix: x = (r, 0, b, 0) with the fix's
/// covariance, velocity σ and drift σ from the options. Then at each epoch: predict over the
/// time since the previous one with the exact [`discrete_q`] (when it is positive: an epoch at
/// the previous one's time is fused without a prediction), and — outside the outage — fuse the
/// satellites above the mask one scalar pseudorange at a time (corrections and Sagnac at the
/// current estimate, R from the weights), each behind the χ² gate if one is set. An epoch with
/// nothing usable is a prediction only. Errors of the filter (a non-finite reading, a refused
/// update) leave it unchanged and skip that satellite. The epochs go through
/// [the run loop](estimator_core::run_loop) ([`spp_and_ekf`] is the same pass with the
/// single-point solution of every epoch).
///
/// Returns `Err` if no epoch gives a first fix (the last epoch's reason), or if the first fix
/// does not start the filter ([`PvFilter::start`]).
///
/// # Example
///
/// ```
/// use estimator_models::gnss::positioning::{run_ekf, EkfOptions};
/// use estimator_models::gnss::rinex;
/// use std::path::Path;
///
/// let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../tests/data/gnss/rtklib-0759");
/// let obs = rinex::read_obs(&dir.join("07590920.05o")).unwrap();
/// let nav = rinex::read_nav(&dir.join("07590920.05n")).unwrap();
/// let (epochs, _) = run_ekf(&obs, &nav, &EkfOptions::default()).unwrap();
/// assert_eq!(epochs.len(), obs.epochs.len());
/// ```
pub fn run_ekf(
    obs: &ObsFile,
    nav: &NavFile,
    options: &EkfOptions,
) -> Result<(Vec<EkfEpoch>, Vec<SMatrix<f64, 8, 8>>), NoSolution> {
    let run = pass(obs, nav, options, false);
    match run.ekf_not_started {
        Some(e) => Err(e),
        None => Ok((run.ekf, run.P)),
    }
}

/// Single-point positioning of every epoch ([`spp`](fn@super::spp)) and the pv EKF over them ([`run_ekf`]), in
/// one pass over the epochs on [the run loop](estimator_core::run_loop).
///
/// # Example
///
/// ```
/// use estimator_models::gnss::positioning::{run_ekf, spp, spp_and_ekf, EkfOptions};
/// use estimator_models::gnss::rinex;
/// use std::path::Path;
///
/// let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../tests/data/gnss/rtklib-0759");
/// let obs = rinex::read_obs(&dir.join("07590920.05o")).unwrap();
/// let nav = rinex::read_nav(&dir.join("07590920.05n")).unwrap();
/// let options = EkfOptions::default();
/// let run = spp_and_ekf(&obs, &nav, &options);
/// assert_eq!(run.spp, spp(&obs, &nav, &options.spp));
/// assert_eq!((run.ekf, run.P), run_ekf(&obs, &nav, &options).unwrap());
/// assert_eq!(run.ekf_not_started, None);
/// ```
pub fn spp_and_ekf(obs: &ObsFile, nav: &NavFile, options: &EkfOptions) -> SppAndEkf {
    pass(obs, nav, options, true)
}

/// What [`spp_and_ekf`] returns.
#[derive(Debug, Clone, PartialEq)]
pub struct SppAndEkf {
    /// The single-point solution of every epoch.
    pub spp: Vec<EpochSolution>,
    /// The EKF's epochs, from the first with a fix on (empty if it did not start).
    pub ekf: Vec<EkfEpoch>,
    /// The EKF's covariance at each of its epochs.
    pub P: Vec<SMatrix<f64, 8, 8>>,
    /// Why the EKF did not start: no epoch gives a first fix (the last epoch's reason), or the
    /// first fix did not start it ([`PvFilter::start`]).
    pub ekf_not_started: Option<NoSolution>,
}

/// The pass over the epochs: the EKF, and the single-point solution of every epoch if `spp`
/// (else [`SppAndEkf::spp`] is empty, and only the epochs until the EKF starts are solved).
fn pass(obs: &ObsFile, nav: &NavFile, options: &EkfOptions, spp: bool) -> SppAndEkf {
    let mut step = Epochs {
        obs,
        nav,
        options,
        spp,
        pv: Pv::Waiting(NoSolution::TooFewSatellites { usable: 0 }),
    };
    let Ok(run) = run_loop::run(obs, &mut step, &mut |_| {});
    let mut out = SppAndEkf {
        spp: Vec::with_capacity(if spp { run.out.len() } else { 0 }),
        ekf: Vec::with_capacity(run.out.len()),
        P: Vec::with_capacity(run.out.len()),
        ekf_not_started: match step.pv {
            Pv::Waiting(e) | Pv::Failed(e) => Some(e),
            Pv::Running(_) => None,
        },
    };
    for (fix, ekf) in run.out {
        out.spp.extend(fix);
        if let Some((e, P)) = ekf {
            out.ekf.push(e);
            out.P.push(P);
        }
    }
    out
}

impl Source for ObsFile {
    fn len(&self) -> usize {
        self.epochs.len()
    }

    /// Seconds since the GPS epoch.
    fn time(&self, k: usize) -> f64 {
        let t = &self.epochs[k].time;
        f64::from(t.week) * 604_800.0 + t.tow
    }

    /// [`GpsTime::diff`] of the two epochs' time tags.
    fn interval(&self, k: usize) -> f64 {
        self.epochs[k].time.diff(&self.epochs[k - 1].time)
    }
}

/// The pv EKF before, during and after its start.
enum Pv {
    /// No epoch has given a fix yet: the last epoch's reason.
    Waiting(NoSolution),
    Running(Box<PvFilter>),
    /// The first fix did not start it ([`PvFilter::start`]); it stays stopped.
    Failed(NoSolution),
}

/// The step over the epochs of an observation file: the single-point fix of each epoch
/// ([`solve_epoch`], as [`spp`] computes it; only until the EKF starts unless `spp`), and the
/// pv EKF: started at the first epoch with a fix, then predicted from epoch to epoch and
/// updated with each.
struct Epochs<'a> {
    obs: &'a ObsFile,
    nav: &'a NavFile,
    options: &'a EkfOptions,
    spp: bool,
    pv: Pv,
}

impl Step for Epochs<'_> {
    /// The epoch's fix (if computed), and the EKF's epoch with its covariance once it runs.
    type Out = (
        Option<EpochSolution>,
        Option<(EkfEpoch, SMatrix<f64, 8, 8>)>,
    );
    type Error = std::convert::Infallible;

    fn predict(&mut self, _: usize, dt: f64) -> Result<(), Self::Error> {
        if let Pv::Running(f) = &mut self.pv {
            f.predict(dt);
        }
        Ok(())
    }

    fn fuse(&mut self, k: usize) -> Result<Self::Out, Self::Error> {
        let epoch = &self.obs.epochs[k];
        let waiting = matches!(self.pv, Pv::Waiting(_));
        let result = (self.spp || waiting).then(|| solve_epoch(epoch, self.nav, &self.options.spp));
        if let (Pv::Waiting(last), Some(fix)) = (&mut self.pv, &result) {
            match fix {
                Ok(fix) => {
                    self.pv = match PvFilter::start(fix, self.nav, self.options) {
                        Ok(f) => Pv::Running(Box::new(f)),
                        Err(e) => Pv::Failed(e),
                    }
                }
                Err(e) => *last = e.clone(),
            }
        }
        let ekf = match &mut self.pv {
            Pv::Running(f) => Some((f.update(epoch, self.nav), *f.covariance())),
            _ => None,
        };
        let spp = result.filter(|_| self.spp).map(|result| EpochSolution {
            time: epoch.time,
            result,
        });
        Ok((spp, ekf))
    }
}

/// The [`pv`] EKF of [`run_ekf`], one epoch at a time: started from a first fix, predicted
/// over the time from one epoch to the next, updated with each epoch's pseudoranges.
#[derive(Debug, Clone)]
pub struct PvFilter {
    ekf: Ekf<8>,
    gate: Option<Gate>,
    iono: Option<([f64; 4], [f64; 4])>,
    options: EkfOptions,
}

impl PvFilter {
    /// The filter at the single-point fix `fix`: x = (r, 0, b, 0) with the fix's covariance,
    /// velocity σ and drift σ from the options; the ionosphere of `nav`.
    ///
    /// Fails (as [`NoSolution::Solver`]) if the fix's covariance is not one or the gate
    /// probability is out of range.
    pub fn start(fix: &Fix, nav: &NavFile, options: &EkfOptions) -> Result<PvFilter, NoSolution> {
        let mut P0 = SMatrix::<f64, 8, 8>::zeros();
        for i in 0..3 {
            for j in 0..3 {
                P0[(i, j)] = fix.covariance[(i, j)];
            }
            P0[(i, pv::State::B)] = fix.covariance[(i, 3)];
            P0[(pv::State::B, i)] = fix.covariance[(3, i)];
            P0[(i + 3, i + 3)] = options.initial_velocity_std.powi(2);
        }
        P0[(pv::State::B, pv::State::B)] = fix.covariance[(3, 3)];
        P0[(pv::State::D, pv::State::D)] = options.initial_drift_std.powi(2);
        let ekf =
            Ekf::new(pv_state(&fix.position, fix.clock_bias), P0).map_err(NoSolution::Solver)?;
        let gate = match options.gate {
            Some(p) => Some(Gate::new(p).map_err(NoSolution::Solver)?),
            None => None,
        };
        Ok(PvFilter {
            ekf,
            gate,
            iono: iono_params(nav),
            options: *options,
        })
    }

    /// Predicts over `dt` (s) with the exact [`discrete_q`]; a failing prediction (dt ≤ 0 or
    /// non-finite) leaves the filter where it was.
    pub fn predict(&mut self, dt: f64) {
        let Q = discrete_q(dt, &self.options.noise);
        let _ = self
            .ekf
            .predict_with_q(&pv::Step, &SVector::zeros(), &pv::StepParams { dt }, &Q);
    }

    /// Fuses `epoch` (unless it is in the outage or an event): each satellite above the mask
    /// one scalar pseudorange at a time, corrections and Sagnac at the current estimate, R from
    /// the weights, behind the gate if one is set; a satellite whose update fails is skipped.
    /// The filter after it.
    pub fn update(&mut self, epoch: &ObsEpoch, nav: &NavFile) -> EkfEpoch {
        let (ekf, options) = (&mut self.ekf, &self.options);
        let t = epoch.time;
        let in_outage = options
            .outage
            .is_some_and(|(s, d)| t.diff(&s) >= 0.0 && t.diff(&s) < d);
        let (mut used, mut rejected) = (0, 0);
        if !in_outage && epoch.flag <= 1 {
            // ANCHOR: ekf_gnss_positioning
            let (sats, _) = prepare_epoch(epoch, &nav.ephemerides);
            for s in &sats {
                // ANCHOR: real_spp_ekf_update
                let x = pv::State::from_vector(ekf.state());
                let los = line_of_sight(s, &x.p, t, self.iono.as_ref(), &options.spp, true);
                if los.el < options.spp.elevation_mask {
                    continue;
                }
                let mut var = options.spp.weighting.variance(los.el, los.iono);
                if options.spp.ephemeris_variance {
                    var += s.ura_variance;
                }
                let z = Vector1::new(s.pseudorange + s.clock - los.iono - los.tropo);
                let params = pv::PseudorangeParams { sat: los.sat };
                let R = Matrix1::new(var);
                // ANCHOR_END: ekf_gnss_positioning
                // ANCHOR_END: real_spp_ekf_update
                match &self.gate {
                    Some(g) => {
                        let update = Update::with_r(&R).gate(*g);
                        match ekf.fuse(&pv::Pseudorange, &z, &params, &update) {
                            Ok(report) if report.accepted => used += 1,
                            Ok(_) => rejected += 1,
                            Err(_) => {}
                        }
                    }
                    None => {
                        if ekf.update(&pv::Pseudorange, &z, &params, &R).is_ok() {
                            used += 1;
                        }
                    }
                }
            }
        }
        EkfEpoch {
            time: t,
            x: *ekf.state(),
            sigma: ekf.standard_deviations(),
            used,
            rejected,
            predicted_only: used == 0,
        }
    }

    /// The covariance P of the state.
    pub fn covariance(&self) -> &SMatrix<f64, 8, 8> {
        self.ekf.covariance()
    }
}
