//! The public types of the fusion runner: step noise, error policy, sensors, records, stats.
#![allow(non_snake_case)]

use std::fmt;

use nalgebra::{DMatrix, DVector, SMatrix, SVector};

use crate::ekf::Innovation;
use crate::error::Error;
use crate::model::ProcessNoise;

/// The process noise of one prediction step of length dt.
pub enum StepNoise<const NX: usize, const NU: usize> {
    /// Diagonal noise: Q = G diag(`input_variance`) Gᵀ + diag(`random_walk`) · dt, through
    /// [`Ekf::predict`](crate::Ekf::predict). The model's declared noise is
    /// [`Process::default_noise`](crate::Process::default_noise).
    Diagonal(ProcessNoise<NX, NU>),
    /// A full Q built from the step length, through [`Ekf::predict_with_q`](crate::Ekf::predict_with_q).
    Full(Box<dyn Fn(f64) -> SMatrix<f64, NX, NX>>),
}

impl<const NX: usize, const NU: usize> StepNoise<NX, NU> {
    /// A full process noise covariance Q(dt) from a closure of the step length.
    pub fn full(Q: impl Fn(f64) -> SMatrix<f64, NX, NX> + 'static) -> Self {
        StepNoise::Full(Box::new(Q))
    }
}

impl<const NX: usize, const NU: usize> From<ProcessNoise<NX, NU>> for StepNoise<NX, NU> {
    fn from(noise: ProcessNoise<NX, NU>) -> Self {
        StepNoise::Diagonal(noise)
    }
}

impl<const NX: usize, const NU: usize> fmt::Debug for StepNoise<NX, NU> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            StepNoise::Diagonal(n) => f.debug_tuple("Diagonal").field(n).finish(),
            StepNoise::Full(_) => f.write_str("Full(<closure of dt>)"),
        }
    }
}

/// What to do when the filter fails on an event.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub enum OnError {
    /// Record the error, then stop the run and return it as an [`EventError`]; the events after
    /// it stay queued, so a later `run` goes on from there.
    #[default]
    Stop,
    /// Record the error and go on with the next event (a command line's `--skip-bad-rows`).
    Record,
}

/// A handle to a sensor registered with [`Fusion::add_sensor`](super::Fusion::add_sensor).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct SensorId(pub(super) usize);

/// Where a record comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Source {
    /// A prediction step of the process model.
    Process,
    /// An input event.
    Input,
    /// A measurement event of the sensor of this name.
    Sensor(&'static str),
}

impl Source {
    /// The sensor's name, for a measurement.
    pub fn sensor(&self) -> Option<&'static str> {
        match self {
            Source::Sensor(name) => Some(name),
            Source::Process | Source::Input => None,
        }
    }
}

impl fmt::Display for Source {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Source::Process => f.write_str("prediction"),
            Source::Input => f.write_str("input"),
            Source::Sensor(name) => write!(f, "sensor `{name}`"),
        }
    }
}

/// The innovation of a measurement, of any dimension (an [`Innovation`] with its size erased).
#[derive(Debug, Clone, PartialEq)]
pub struct RecordedInnovation {
    /// Innovation nu = z − h(x⁻).
    pub nu: DVector<f64>,
    /// Innovation covariance S = H P⁻ Hᵀ + R.
    pub S: DMatrix<f64>,
    /// Normalised innovation squared nuᵀ S⁻¹ nu.
    pub nis: f64,
}

impl<const NZ: usize> From<&Innovation<NZ>> for RecordedInnovation {
    fn from(i: &Innovation<NZ>) -> Self {
        RecordedInnovation {
            nu: DVector::from_column_slice(i.nu.as_slice()),
            S: DMatrix::from_column_slice(NZ, NZ, i.S.as_slice()),
            nis: i.nis,
        }
    }
}

/// What a [`Record`] reports.
#[derive(Debug, Clone, PartialEq)]
pub enum StepKind {
    /// A prediction step of length `dt`, without a measurement.
    Predict {
        /// Step length (s).
        dt: f64,
    },
    /// The measurement was fused.
    Accepted,
    /// The measurement failed its gate and was not fused; the filter is unchanged.
    RejectedGate {
        /// The NIS threshold it exceeded (the record's innovation holds the NIS).
        threshold: f64,
    },
    /// The event is older than the filter and was not applied; the filter is unchanged.
    Stale {
        /// The event's time stamp.
        t_event: f64,
        /// The filter's time when the event came, later than `t_event`.
        t_filter: f64,
    },
    /// The filter failed on the event (on the prediction to its time or on the update) and is
    /// as it was before the failing step.
    Error(Error),
}

/// One step of a run: what happened, and the estimate after it.
#[derive(Debug, Clone, PartialEq)]
pub struct Record<const NX: usize> {
    /// The time of the estimate x (the filter's time after the step).
    pub t: f64,
    /// The process, the input or the sensor.
    pub source: Source,
    /// What happened.
    pub kind: StepKind,
    /// The state estimate after the step.
    pub x: SVector<f64, NX>,
    /// Standard deviations √diag(P) after the step.
    pub sigma: SVector<f64, NX>,
    /// The full covariance after the step, when kept ([`Fusion::set_keep_covariance`](super::Fusion::set_keep_covariance)).
    pub P: Option<SMatrix<f64, NX, NX>>,
    /// The innovation at the prior, for a measurement that was fused or gated out.
    pub innovation: Option<RecordedInnovation>,
}

/// What became of the events of one sensor (or of the inputs).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct SensorStats {
    /// Events fused (for inputs: taken and held).
    pub accepted: usize,
    /// Measurements rejected by the gate.
    pub rejected_gate: usize,
    /// Events rejected as older than the filter.
    pub stale: usize,
    /// Events on which the filter failed.
    pub errors: usize,
}

impl SensorStats {
    /// All events processed: accepted + rejected (gate or stale) + errors.
    pub fn total(&self) -> usize {
        self.accepted + self.rejected_gate + self.stale + self.errors
    }
}

/// A filter error on one event, as returned by [`Fusion::run`](super::Fusion::run) under [`OnError::Stop`].
#[derive(Debug, Clone, PartialEq)]
pub struct EventError {
    /// The event's time stamp.
    pub t: f64,
    /// The input or sensor of the event ([`Source::Process`] for [`Fusion::predict_to`](super::Fusion::predict_to)).
    pub source: Source,
    /// What failed.
    pub error: Error,
}

impl fmt::Display for EventError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{} at t = {}: {}", self.source, self.t, self.error)
    }
}

impl std::error::Error for EventError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        Some(&self.error)
    }
}
