//! Sensors with their measurement dimension erased, and the time-ordered event queue.
#![allow(non_snake_case)]

use std::any::Any;
use std::cmp::Ordering;

use nalgebra::{SMatrix, SVector};

use crate::ekf::Ekf;
use crate::error::{Error, Result};
use crate::gating::{Gate, GateLog, Gated};
use crate::model::Measurement;

use super::*;

/// The outcome of one sensor update, its size erased.
pub(super) enum SensorOutcome {
    Accepted(RecordedInnovation),
    Rejected(RecordedInnovation, f64),
}

/// A sensor with its measurement dimension erased: its model, params, R and gate.
pub(super) trait ErasedSensor<const NX: usize> {
    /// Number of components of a reading.
    fn dim(&self) -> usize;

    /// Whether `params` are of the type of the model's parameters.
    fn accepts(&self, params: &dyn Any) -> bool;

    /// Fuses the reading z (of length `dim`) with the reading's own parameters, or the
    /// sensor's when `params` is `None`, recording a gated outcome in `log`.
    fn update(
        &self,
        ekf: &mut Ekf<NX>,
        z: &[f64],
        params: Option<&dyn Any>,
        name: &'static str,
        t: f64,
        log: &mut GateLog,
    ) -> Result<SensorOutcome>;
}

pub(super) struct ModelSensor<M: Measurement<NX, NZ>, const NX: usize, const NZ: usize>
where
    M::Params: 'static,
{
    pub(super) model: M,
    pub(super) params: M::Params,
    pub(super) R: SMatrix<f64, NZ, NZ>,
    pub(super) gate: Option<Gate>,
}

impl<M: Measurement<NX, NZ>, const NX: usize, const NZ: usize> ErasedSensor<NX>
    for ModelSensor<M, NX, NZ>
where
    M::Params: 'static,
{
    fn dim(&self) -> usize {
        NZ
    }

    fn accepts(&self, params: &dyn Any) -> bool {
        params.is::<M::Params>()
    }

    fn update(
        &self,
        ekf: &mut Ekf<NX>,
        z: &[f64],
        params: Option<&dyn Any>,
        name: &'static str,
        t: f64,
        log: &mut GateLog,
    ) -> Result<SensorOutcome> {
        let params = match params {
            None => &self.params,
            Some(p) => p
                .downcast_ref::<M::Params>()
                .ok_or(Error::InvalidArgument {
                    what: name,
                    reason: "the reading's parameters are not of the type of the sensor model's",
                })?,
        };
        if z.len() != NZ {
            return Err(Error::DimensionMismatch {
                what: name,
                expected: NZ,
                found: z.len(),
            });
        }
        let z = SVector::<f64, NZ>::from_column_slice(z);
        match &self.gate {
            None => {
                let innovation = ekf.update(&self.model, &z, params, &self.R)?;
                Ok(SensorOutcome::Accepted((&innovation).into()))
            }
            Some(gate) => {
                let update = crate::Update::with_r(&self.R).gate(*gate);
                let outcome = ekf.fuse(&self.model, &z, params, &update)?.into_gated();
                log.record(name, t, &outcome);
                Ok(match &outcome {
                    Gated::Accepted(i) => SensorOutcome::Accepted(i.into()),
                    Gated::Rejected {
                        innovation,
                        threshold,
                    } => SensorOutcome::Rejected(innovation.into(), *threshold),
                })
            }
        }
    }
}

pub(super) struct SensorEntry<const NX: usize> {
    pub(super) name: &'static str,
    pub(super) sensor: Box<dyn ErasedSensor<NX>>,
    pub(super) stats: SensorStats,
}

pub(super) enum Event<const NU: usize> {
    Input(SVector<f64, NU>),
    Measurement {
        sensor: usize,
        z: Vec<f64>,
        /// The reading's own model parameters (e.g. a satellite position), if given.
        params: Option<Box<dyn Any>>,
    },
}

/// A queued event, ordered by (time, inputs before measurements, push order).
pub(super) struct Queued<const NU: usize> {
    pub(super) t: f64,
    pub(super) seq: u64,
    pub(super) event: Event<NU>,
}

impl<const NU: usize> Queued<NU> {
    fn class(&self) -> u8 {
        match self.event {
            Event::Input(_) => 0,
            Event::Measurement { .. } => 1,
        }
    }
}

impl<const NU: usize> Ord for Queued<NU> {
    fn cmp(&self, other: &Self) -> Ordering {
        self.t
            .total_cmp(&other.t)
            .then(self.class().cmp(&other.class()))
            .then(self.seq.cmp(&other.seq))
    }
}

impl<const NU: usize> PartialOrd for Queued<NU> {
    fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
        Some(self.cmp(other))
    }
}

impl<const NU: usize> PartialEq for Queued<NU> {
    fn eq(&self, other: &Self) -> bool {
        self.cmp(other) == Ordering::Equal
    }
}

impl<const NU: usize> Eq for Queued<NU> {}
