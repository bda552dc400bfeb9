//! Gating measurements by the χ² probability of their NIS.
//!
//! For a consistent filter the normalised innovation squared NIS = νᵀ S⁻¹ ν of an NZ-dimensional
//! measurement is χ²(NZ)-distributed. A [`Gate`] at probability p rejects a measurement whose
//! NIS exceeds the χ²(NZ) quantile at p, so a consistent filter rejects a fraction 1 − p of good
//! measurements and almost every gross outlier. The quantile is computed for the measurement's
//! dimension ([`crate::chi2::quantile`]), never tabulated.
//!
//! A rejection is never silent: [`Ekf::fuse`] with [`Update::gate`] reports it
//! ([`UpdateReport::accepted`](crate::ekf::UpdateReport::accepted) is `false`, and
//! [`into_gated`](crate::ekf::UpdateReport::into_gated) gives [`Gated::Rejected`] with the
//! innovation and the threshold), leaves the filter unchanged, and a [`GateLog`] counts accepted
//! and rejected measurements and keeps every rejection with its NIS.
//!
//! # Example
//!
//! ```
//! use estimator_core::gating::{Gate, GateLog};
//! use estimator_core::model;
//! use estimator_core::nalgebra::{Matrix1, Vector1};
//! use estimator_core::{Ekf, Update};
//!
//! #[model]
//! mod level {
//!     pub struct State {
//!         pub h: f64,
//!     }
//!     #[measurement(std = 0.1)]
//!     pub fn gauge(x: &State) -> f64 {
//!         x.h
//!     }
//! }
//!
//! let mut ekf = Ekf::new(Vector1::new(1.0), Matrix1::new(0.01)).unwrap();
//! let gate = Gate::new(0.99).unwrap();
//! let R = Matrix1::new(0.01);
//! let mut log = GateLog::new();
//! for (t, z) in [(0.0, 1.05), (1.0, 7.0), (2.0, 0.98)] {
//!     let update = Update::with_r(&R).gate(gate);
//!     let outcome = ekf.fuse(&level::Gauge, &Vector1::new(z), &(), &update).unwrap();
//!     log.record("gauge", t, &outcome.into_gated());
//! }
//! // The 7.0 reading is 42σ off: rejected, with its NIS kept.
//! assert_eq!(log.accepted, 2);
//! assert_eq!(log.rejections[0].t, 1.0);
//! assert!(log.rejections[0].nis > log.rejections[0].threshold);
//! ```
#![allow(non_snake_case)]

use nalgebra::{SMatrix, SVector};

use crate::chi2;
use crate::ekf::Update;
use crate::error::{Error, Result};
use crate::model::Measurement;
use crate::smoother::Observer;
use crate::{Ekf, Innovation};

/// A χ² gate: accept a measurement when its NIS is at most the χ²(NZ) quantile at `probability`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Gate {
    probability: f64,
}

impl Gate {
    /// A gate at `probability` (e.g. 0.99: a consistent filter rejects 1 % of good measurements).
    ///
    /// Fails unless 0 < probability < 1.
    pub fn new(probability: f64) -> Result<Gate> {
        if !(probability > 0.0 && probability < 1.0) {
            return Err(Error::InvalidArgument {
                what: "gate probability",
                reason: "must be in (0, 1)",
            });
        }
        Ok(Gate { probability })
    }

    /// The probability of the gate.
    pub fn probability(&self) -> f64 {
        self.probability
    }

    /// The NIS threshold for a measurement of `dim` components: the χ²(dim) quantile.
    ///
    /// Fails if `dim` is 0.
    pub fn threshold(&self, dim: usize) -> Result<f64> {
        chi2::quantile(dim, self.probability)
    }

    /// Whether an innovation passes the gate, with the threshold it was held to.
    pub fn judge<const NZ: usize>(&self, innovation: &Innovation<NZ>) -> Result<(bool, f64)> {
        let threshold = self.threshold(NZ)?;
        Ok((innovation.nis <= threshold, threshold))
    }
}

/// The outcome of a gated update.
#[derive(Debug, Clone, PartialEq)]
pub enum Gated<const NZ: usize> {
    /// The measurement passed the gate and was fused.
    Accepted(Innovation<NZ>),
    /// The measurement failed the gate; the filter is unchanged.
    Rejected {
        /// The innovation at the prior, whose NIS exceeded the threshold.
        innovation: Innovation<NZ>,
        /// The NIS threshold (the χ²(NZ) quantile at the gate's probability).
        threshold: f64,
    },
}

impl<const NZ: usize> Gated<NZ> {
    /// The innovation, whether the measurement was fused or not.
    pub fn innovation(&self) -> &Innovation<NZ> {
        match self {
            Gated::Accepted(i) | Gated::Rejected { innovation: i, .. } => i,
        }
    }

    /// Whether the measurement was fused.
    pub fn is_accepted(&self) -> bool {
        matches!(self, Gated::Accepted(_))
    }
}

/// One rejected measurement, as kept by a [`GateLog`].
#[derive(Debug, Clone, PartialEq)]
pub struct Rejection {
    /// Name of the measurement model ([`Measurement::NAME`]) or of the sensor.
    pub sensor: &'static str,
    /// The time (or index) the caller gave for the measurement.
    pub t: f64,
    /// Its NIS.
    pub nis: f64,
    /// The threshold it exceeded.
    pub threshold: f64,
}

/// Counts of accepted and rejected measurements, and every rejection with its NIS.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct GateLog {
    /// Measurements that passed the gate.
    pub accepted: usize,
    /// Measurements that failed it, in the order they came.
    pub rejections: Vec<Rejection>,
}

impl GateLog {
    /// An empty log.
    pub fn new() -> GateLog {
        GateLog::default()
    }

    /// Records the outcome of a gated update of `sensor` at time `t`.
    pub fn record<const NZ: usize>(&mut self, sensor: &'static str, t: f64, outcome: &Gated<NZ>) {
        match outcome {
            Gated::Accepted(_) => self.accepted += 1,
            Gated::Rejected {
                innovation,
                threshold,
            } => self.rejections.push(Rejection {
                sensor,
                t,
                nis: innovation.nis,
                threshold: *threshold,
            }),
        }
    }

    /// Number of rejected measurements.
    pub fn rejected(&self) -> usize {
        self.rejections.len()
    }

    /// Number of measurements judged.
    pub fn total(&self) -> usize {
        self.accepted + self.rejections.len()
    }

    /// Fraction of measurements rejected (0 when none were judged).
    pub fn rejection_rate(&self) -> f64 {
        if self.total() == 0 {
            0.0
        } else {
            self.rejected() as f64 / self.total() as f64
        }
    }
}

impl<const NX: usize, O: Observer<NX>> Ekf<NX, O> {
    /// [`update`](Ekf::update) behind a χ² gate: the measurement is fused only if its NIS at the
    /// prior is at most `gate.threshold(NZ)`. A rejected measurement leaves the filter unchanged
    /// and is returned as [`Gated::Rejected`] with its innovation and the threshold.
    ///
    /// Fails as `update` does (non-finite z or R, S not positive definite, …).
    ///
    /// Deprecated: it is [`fuse`](Ekf::fuse) with one choice, bit for bit:
    /// `ekf.fuse(model, z, params, &Update::with_r(R).gate(*gate))?.into_gated()` (see the
    /// [module example](self)).
    #[deprecated(
        since = "0.1.0",
        note = "use `Ekf::fuse(model, z, params, &Update::with_r(R).gate(*gate))` and its `.into_gated()`"
    )]
    pub fn update_gated<M: Measurement<NX, NZ>, const NZ: usize>(
        &mut self,
        model: &M,
        z: &SVector<f64, NZ>,
        params: &M::Params,
        R: &SMatrix<f64, NZ, NZ>,
        gate: &Gate,
    ) -> Result<Gated<NZ>> {
        let update = Update::with_r(R).gate(*gate);
        Ok(self.fuse(model, z, params, &update)?.into_gated())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn thresholds_are_chi2_quantiles_of_the_dimension() {
        let gate = Gate::new(0.95).unwrap();
        assert!((gate.threshold(1).unwrap() - 3.841).abs() < 1e-3);
        assert!((gate.threshold(3).unwrap() - 7.815).abs() < 1e-3);
        assert!(gate.threshold(0).is_err());
        assert!(Gate::new(1.0).is_err());
        assert!(Gate::new(0.0).is_err());
        assert!(Gate::new(f64::NAN).is_err());
    }

    #[test]
    fn log_counts() {
        let mut log = GateLog::new();
        let i = Innovation {
            nu: SVector::<f64, 1>::new(3.0),
            S: SMatrix::<f64, 1, 1>::new(1.0),
            nis: 9.0,
        };
        log.record("a", 0.5, &Gated::Accepted(i.clone()));
        log.record(
            "a",
            1.5,
            &Gated::Rejected {
                innovation: i,
                threshold: 6.6,
            },
        );
        assert_eq!((log.accepted, log.rejected(), log.total()), (1, 1, 2));
        assert_eq!(log.rejection_rate(), 0.5);
        assert_eq!(log.rejections[0].nis, 9.0);
    }
}
