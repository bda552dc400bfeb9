//! Multi-rate, asynchronous fusion of time-stamped inputs and measurements.
//!
//! A [`Fusion`] runner owns an [`Ekf`], a process model and any number of sensors, each
//! registered by name with its own measurement model, noise R and optional χ² [`Gate`]. Inputs
//! (e.g. IMU samples at 100–400 Hz) and measurements (ranges at 10 Hz, GNSS at 1 Hz, …) are pushed
//! as time-stamped events in any order; [`Fusion::run`] processes them sorted by time, predicting
//! the filter to each event's time and recording what happened in a [`Record`].
//!
//! A sensor's model parameters are given at registration; a reading whose parameters change
//! from one reading to the next (the satellite of a pseudorange, the beacon of a range) carries
//! its own with [`Fusion::push_measurement_with`].
//!
//! # The time model
//!
//! - The filter is at a time t_f (the start time, then the time of the last event processed).
//! - **Inputs are held** (zero-order hold): an input with time stamp t_i drives the process from
//!   t_i until the next input. Predicting over [t_f, t] uses the input held at t_f; an input at
//!   t only affects the process after t. Before the first input of a model with inputs, there is
//!   no input to hold and a prediction is an error (give one with [`Fusion::set_input`]).
//! - **A measurement at t ≥ t_f** is fused after predicting the filter from t_f to t. A prediction
//!   of length Δ is one step, or, with a [maximum step](Fusion::set_max_step), ⌈Δ / max_step⌉
//!   equal sub-steps. Each step builds the process parameters from its length with the user's
//!   closure (`|dt| StepParams { dt }`) and its process noise from the same length.
//! - **A measurement at t < t_f is stale**: it is never fused as if it were current. It is
//!   rejected with a [`StepKind::Stale`] record holding both times and leaves the filter
//!   unchanged. The same holds for a stale input. Events pushed before a `run` are sorted, so a
//!   measurement becomes stale only if it arrives after the filter has passed its time (a later
//!   `run`, [`run_until`](Fusion::run_until) or [`predict_to`](Fusion::predict_to)).
//!
//! # Order of events at the same time
//!
//! Events are processed by time; at equal times **inputs come before measurements**, and events
//! of the same kind keep the order in which they were pushed (the sort is stable). Because an
//! input at t only acts after t, the estimate does not depend on whether an input at t is taken
//! before or after a measurement at t; measurements at the same time are fused one after the
//! other in push order.
//!
//! # Records, rejections and errors
//!
//! Every event leaves a trace, none is lost:
//!
//! - each prediction step gives a [`StepKind::Predict`] record (unless turned off with
//!   [`set_record_predictions`](Fusion::set_record_predictions));
//! - each measurement gives exactly one record: [`StepKind::Accepted`],
//!   [`StepKind::RejectedGate`] (with its NIS and threshold, also kept in the runner's
//!   [`GateLog`]), [`StepKind::Stale`] or [`StepKind::Error`];
//! - an input that is stale or fails (non-finite) gives a record; an input taken gives none of
//!   its own (the prediction records show its effect).
//!
//! Per-sensor counts are in [`SensorStats`]. A filter error (a NaN measurement, a
//! non-positive-definite S, a prediction that comes out non-finite) leaves the filter as it was
//! before the failing step. With [`OnError::Stop`] (the default) `run` then returns the error as
//! an [`EventError`], after recording it, with the remaining events still queued; with
//! [`OnError::Record`] the error is only recorded and the run goes on. Structural mistakes — a
//! measurement slice of the wrong length, an unknown sensor, a non-finite time stamp — are
//! refused when the event is pushed.
#![allow(non_snake_case)]

use std::any::Any;
use std::cmp::Reverse;
use std::collections::BinaryHeap;
use std::fmt;

use nalgebra::{SMatrix, SVector};

use crate::ekf::{check_finite, check_noise_covariance, Ekf};
use crate::error::{Error, Result};
use crate::gating::{Gate, GateLog};
use crate::model::{Measurement, Process};

mod sensor;
#[cfg(test)]
mod tests;
mod types;

use sensor::*;
pub use types::*;

/// The largest number of sub-steps one prediction may be split into. A gap needing more (a time
/// stamp off by orders of magnitude) is an error rather than a run that seems to hang.
pub const MAX_SUBSTEPS: usize = 10_000_000;

/// Relative slack of the sub-step count: a gap of exactly k · max_step is k steps even when the
/// division rounds up slightly.
const SUBSTEP_RTOL: f64 = 1e-9;

/// Relative tolerance of the check that the process parameters carry the step length.
const STEP_LENGTH_RTOL: f64 = 1e-12;

/// One prediction step of length dt with the held input: the process model, its params closure
/// and its noise, with the model type erased.
type Predictor<const NX: usize, const NU: usize> =
    Box<dyn Fn(&mut Ekf<NX>, &SVector<f64, NU>, f64) -> Result<()>>;

/// A multi-rate, asynchronous fusion runner: an [`Ekf`] with its process model and named sensors,
/// fed time-stamped inputs and measurements in any order (see the [module docs](self) for the
/// time model, the tie rule and how rejections and errors are reported).
///
/// # Example
///
/// A cart driven by a measured acceleration (the input, 100 Hz), with a position fix at 1 Hz and
/// a speed sensor at 10 Hz. The events are pushed in an arbitrary order; a position fix that
/// arrives after the filter has passed its time is rejected as stale.
///
/// ```
/// use approx::assert_relative_eq;
/// use estimator_core::fusion::{Fusion, StepKind};
/// use estimator_core::gating::Gate;
/// use estimator_core::model;
/// use estimator_core::nalgebra::{Matrix1, Matrix2, Vector2};
/// use estimator_core::{Ekf, Process};
///
/// #[model]
/// mod cart {
///     pub struct State {
///         pub p: f64,
///         pub v: f64,
///     }
///     pub struct Input {
///         #[noise(std = 0.05)]
///         pub a: f64,
///     }
///     #[process]
///     pub fn step(x: &State, u: &Input, dt: f64) -> State {
///         State { p: x.p + x.v * dt, v: x.v + u.a * dt }
///     }
///     #[measurement]
///     pub fn position(x: &State) -> f64 {
///         x.p
///     }
///     #[measurement]
///     pub fn speed(x: &State) -> f64 {
///         x.v
///     }
/// }
///
/// # fn main() -> Result<(), Box<dyn std::error::Error>> {
/// let ekf = Ekf::new(Vector2::new(0.0, 0.0), Matrix2::from_diagonal(&Vector2::new(25.0, 1.0)))?;
/// let noise = cart::Step.default_noise();
/// let mut fusion = Fusion::new(ekf, 0.0, cart::Step, |dt| cart::StepParams { dt }, noise)?;
/// let gate = Gate::new(0.999)?;
/// let fix = fusion.add_sensor("fix", cart::Position, (), Matrix1::new(0.25), Some(gate))?;
/// let speed = fusion.add_sensor("speed", cart::Speed, (), Matrix1::new(0.01), None)?;
///
/// // The cart accelerates at 0.5 m/s² from rest for 10 s: p = t²/4, v = t/2 (noise-free data).
/// for k in (0..=1000).rev() {
///     let t = k as f64 * 0.01;
///     fusion.push_input(t, &[0.5])?;
///     if k % 10 == 0 {
///         fusion.push_measurement(t, speed, &[t / 2.0])?;
///     }
///     if k % 100 == 0 {
///         fusion.push_measurement(t, fix, &[t * t / 4.0])?;
///     }
/// }
/// fusion.run()?;
/// assert_eq!(fusion.time(), 10.0);
/// assert_relative_eq!(fusion.ekf().state()[0], 25.0, epsilon = 0.05);
/// assert_relative_eq!(fusion.ekf().state()[1], 5.0, epsilon = 0.01);
/// assert_eq!(fusion.stats(fix).unwrap().accepted, 11);
///
/// // A fix for t = 9.5 s arriving now is stale: recorded with both times, not applied.
/// let before = fusion.ekf().clone();
/// fusion.push_measurement(9.5, fix, &[22.56])?;
/// fusion.run()?;
/// let last = fusion.records().last().unwrap();
/// assert_eq!(last.kind, StepKind::Stale { t_event: 9.5, t_filter: 10.0 });
/// assert_eq!(fusion.ekf(), &before);
/// # Ok(())
/// # }
/// ```
pub struct Fusion<const NX: usize, const NU: usize> {
    ekf: Ekf<NX>,
    t: f64,
    u: Option<SVector<f64, NU>>,
    predictor: Predictor<NX, NU>,
    sensors: Vec<SensorEntry<NX>>,
    input_stats: SensorStats,
    queue: BinaryHeap<Reverse<Queued<NU>>>,
    seq: u64,
    records: Vec<Record<NX>>,
    gate_log: GateLog,
    max_step: Option<f64>,
    on_error: OnError,
    keep_covariance: bool,
    record_predictions: bool,
}

impl<const NX: usize, const NU: usize> fmt::Debug for Fusion<NX, NU> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("Fusion")
            .field("t", &self.t)
            .field("ekf", &self.ekf)
            .field("u", &self.u)
            .field(
                "sensors",
                &self.sensors.iter().map(|s| s.name).collect::<Vec<_>>(),
            )
            .field("pending", &self.queue.len())
            .field("records", &self.records.len())
            .field("max_step", &self.max_step)
            .field("on_error", &self.on_error)
            .finish_non_exhaustive()
    }
}

impl<const NX: usize, const NU: usize> Fusion<NX, NU> {
    /// A runner for a process whose only runtime parameter is its step length (the `dt` role):
    /// the parameters of each step are built from its length by the model itself
    /// ([`Process::params_for_step`]), so no closure is given and none is checked.
    ///
    /// Fails with [`Error::InvalidArgument`] for a process whose parameters need more than dt
    /// (use [`Fusion::new`] with a closure), and if `t0` is not finite.
    pub fn for_step<P>(
        ekf: Ekf<NX>,
        t0: f64,
        process: P,
        noise: impl Into<StepNoise<NX, NU>>,
    ) -> Result<Self>
    where
        P: Process<NX, NU> + 'static,
    {
        if process.params_for_step(0.0).is_none() {
            return Err(Error::InvalidArgument {
                what: "process",
                reason: "its parameters are more than the step length; give them with Fusion::new",
            });
        }
        let noise = noise.into();
        let predictor = move |ekf: &mut Ekf<NX>, u: &SVector<f64, NU>, dt: f64| -> Result<()> {
            let p = process.params_for_step(dt).ok_or(Error::InvalidArgument {
                what: "process",
                reason: "it gave no parameters for this step length",
            })?;
            match &noise {
                StepNoise::Diagonal(n) => ekf.predict(&process, u, &p, n),
                StepNoise::Full(Q) => ekf.predict_with_q(&process, u, &p, &Q(dt)),
            }
        };
        Self::with_predictor(ekf, t0, Box::new(predictor))
    }

    /// A runner with the filter `ekf` at time `t0`, the process model `process`, the closure
    /// building its parameters from a step length dt (e.g. `|dt| StepParams { dt }`), and the
    /// process noise of a step ([`ProcessNoise`](crate::ProcessNoise) such as `process.default_noise()`, or
    /// [`StepNoise::full`] with a closure Q(dt)).
    ///
    /// The parameters must carry the step length they are built from: for a model with a `dt`
    /// parameter, a step whose `process.step_length(&params(dt))` differs from dt fails (a
    /// closure that ignores its argument would otherwise predict every gap by a fixed length).
    /// Without a step length (a model without `dt`) each prediction is one step of the model,
    /// whatever its length.
    ///
    /// There is no held input at the start for a model with inputs (NU > 0); give one with
    /// [`set_input`](Fusion::set_input) or push an input at or before the first measurement.
    ///
    /// Fails if `t0` is not finite.
    pub fn new<P, F>(
        ekf: Ekf<NX>,
        t0: f64,
        process: P,
        params: F,
        noise: impl Into<StepNoise<NX, NU>>,
    ) -> Result<Self>
    where
        P: Process<NX, NU> + 'static,
        F: Fn(f64) -> P::Params + 'static,
    {
        if !t0.is_finite() {
            return Err(Error::NonFinite {
                what: "start time t0",
                index: 0,
            });
        }
        let noise = noise.into();
        let predictor = move |ekf: &mut Ekf<NX>, u: &SVector<f64, NU>, dt: f64| -> Result<()> {
            let p = params(dt);
            if let Some(length) = process.step_length(&p) {
                // NaN-safe: a NaN step length is not close to dt.
                let close = (length - dt).abs() <= STEP_LENGTH_RTOL * dt.abs();
                if !close {
                    return Err(Error::InvalidArgument {
                        what: "process params",
                        reason: "their step length differs from the dt they were built from; \
                                 build them from the closure's argument",
                    });
                }
            }
            match &noise {
                StepNoise::Diagonal(n) => ekf.predict(&process, u, &p, n),
                StepNoise::Full(Q) => ekf.predict_with_q(&process, u, &p, &Q(dt)),
            }
        };
        Self::with_predictor(ekf, t0, Box::new(predictor))
    }

    /// A runner at `t0` around a predictor; `t0` is checked by the constructors.
    fn with_predictor(ekf: Ekf<NX>, t0: f64, predictor: Predictor<NX, NU>) -> Result<Self> {
        if !t0.is_finite() {
            return Err(Error::NonFinite {
                what: "start time t0",
                index: 0,
            });
        }
        Ok(Fusion {
            ekf,
            t: t0,
            u: (NU == 0).then(SVector::zeros),
            predictor,
            sensors: Vec::new(),
            input_stats: SensorStats::default(),
            queue: BinaryHeap::new(),
            seq: 0,
            records: Vec::new(),
            gate_log: GateLog::new(),
            max_step: None,
            on_error: OnError::default(),
            keep_covariance: false,
            record_predictions: true,
        })
    }

    /// Registers a sensor under `name`: its measurement model, the model's parameters, the
    /// measurement noise R and an optional χ² gate. Returns the handle to push its readings with.
    ///
    /// With a gate, a reading whose NIS exceeds the gate's χ²(NZ) threshold is not fused; it is
    /// recorded as [`StepKind::RejectedGate`] with its innovation and counted in the runner's
    /// [`GateLog`] under `name` (gated sensors only).
    ///
    /// Fails if the name is taken, if NZ is 0, or if R is not finite or not symmetric.
    pub fn add_sensor<M, const NZ: usize>(
        &mut self,
        name: &'static str,
        model: M,
        params: M::Params,
        R: SMatrix<f64, NZ, NZ>,
        gate: Option<Gate>,
    ) -> Result<SensorId>
    where
        M: Measurement<NX, NZ> + 'static,
        M::Params: 'static,
    {
        if self.sensors.iter().any(|s| s.name == name) {
            return Err(Error::InvalidArgument {
                what: "sensor name",
                reason: "a sensor of this name is already registered",
            });
        }
        if NZ == 0 {
            return Err(Error::InvalidArgument {
                what: "sensor",
                reason: "a measurement needs at least one component",
            });
        }
        check_noise_covariance(&R, "measurement noise R")?;
        self.sensors.push(SensorEntry {
            name,
            sensor: Box::new(ModelSensor {
                model,
                params,
                R,
                gate,
            }),
            stats: SensorStats::default(),
        });
        Ok(SensorId(self.sensors.len() - 1))
    }

    /// The handle of the sensor registered under `name`.
    pub fn sensor_id(&self, name: &str) -> Option<SensorId> {
        self.sensors
            .iter()
            .position(|s| s.name == name)
            .map(SensorId)
    }

    /// The name of a sensor.
    pub fn sensor_name(&self, id: SensorId) -> Option<&'static str> {
        self.sensors.get(id.0).map(|s| s.name)
    }

    /// The number of components of a sensor's readings.
    pub fn sensor_dim(&self, id: SensorId) -> Option<usize> {
        self.sensors.get(id.0).map(|s| s.sensor.dim())
    }

    /// Queues an input sample u taken at time `t`, held until the next input.
    ///
    /// Fails with [`Error::DimensionMismatch`] (`what` = `"input u"`) unless `u` has NU
    /// components, and if `t` is not finite. Its values are checked when it is processed.
    pub fn push_input(&mut self, t: f64, u: &[f64]) -> Result<()> {
        check_event_time(t)?;
        if u.len() != NU {
            return Err(Error::DimensionMismatch {
                what: "input u",
                expected: NU,
                found: u.len(),
            });
        }
        self.enqueue(t, Event::Input(SVector::from_column_slice(u)));
        Ok(())
    }

    /// Queues a reading z of the sensor `sensor` taken at time `t`.
    ///
    /// Fails with [`Error::DimensionMismatch`] whose `what` is the sensor's name unless `z` has
    /// the sensor's number of components, with [`Error::InvalidArgument`] for a handle of
    /// another runner, and if `t` is not finite. Its values are checked when it is processed (a
    /// NaN reading is a filter error of that event).
    pub fn push_measurement(&mut self, t: f64, sensor: SensorId, z: &[f64]) -> Result<()> {
        self.push_reading(t, sensor, z, None)
    }

    /// Queues a reading z of the sensor `sensor` taken at time `t` with its own model
    /// parameters, used instead of those given at registration: the satellite position of a
    /// pseudorange, the beacon of a range. `params` must be of the type of the sensor model's
    /// parameters (`M::Params`).
    ///
    /// Fails as [`push_measurement`](Fusion::push_measurement) does, and with
    /// [`Error::InvalidArgument`] (`what` = the sensor's name) if `params` is of another type.
    pub fn push_measurement_with<T: Any>(
        &mut self,
        t: f64,
        sensor: SensorId,
        z: &[f64],
        params: T,
    ) -> Result<()> {
        self.push_reading(t, sensor, z, Some(Box::new(params)))
    }

    fn push_reading(
        &mut self,
        t: f64,
        sensor: SensorId,
        z: &[f64],
        params: Option<Box<dyn Any>>,
    ) -> Result<()> {
        check_event_time(t)?;
        let entry = self.sensors.get(sensor.0).ok_or(Error::InvalidArgument {
            what: "sensor id",
            reason: "not a sensor of this runner",
        })?;
        let dim = entry.sensor.dim();
        if z.len() != dim {
            return Err(Error::DimensionMismatch {
                what: entry.name,
                expected: dim,
                found: z.len(),
            });
        }
        if let Some(p) = &params {
            if !entry.sensor.accepts(p.as_ref()) {
                return Err(Error::InvalidArgument {
                    what: entry.name,
                    reason: "the reading's parameters are not of the type of the sensor model's",
                });
            }
        }
        self.enqueue(
            t,
            Event::Measurement {
                sensor: sensor.0,
                z: z.to_vec(),
                params,
            },
        );
        Ok(())
    }

    fn enqueue(&mut self, t: f64, event: Event<NU>) {
        self.queue.push(Reverse(Queued {
            t,
            seq: self.seq,
            event,
        }));
        self.seq += 1;
    }

    /// Processes every queued event in time order (see the module docs for the tie rule).
    ///
    /// Under [`OnError::Stop`] the first filter error is returned, after it has been recorded,
    /// with the events after it still queued; under [`OnError::Record`] this returns `Ok` and
    /// the errors are in the records and the stats.
    pub fn run(&mut self) -> std::result::Result<(), EventError> {
        self.run_until(f64::INFINITY)
    }

    /// Processes the queued events with a time stamp at most `t`, in time order, and keeps the
    /// later ones queued (for a real-time loop that waits out the sensors' latency before
    /// processing). Errors as [`run`](Fusion::run).
    pub fn run_until(&mut self, t: f64) -> std::result::Result<(), EventError> {
        while self.queue.peek().is_some_and(|Reverse(q)| q.t <= t) {
            let Some(Reverse(q)) = self.queue.pop() else {
                break;
            };
            if let Err(e) = self.process(q) {
                if self.on_error == OnError::Stop {
                    return Err(e);
                }
            }
        }
        Ok(())
    }

    /// Predicts the filter to time `t` without a measurement (e.g. for an output at a fixed
    /// rate), recording the prediction steps. Queued events are not processed: those older than
    /// `t` will be stale.
    ///
    /// Fails, whatever the [`OnError`] policy, if `t` is before the filter's time or not finite,
    /// or if a prediction step fails (the error is also recorded; the filter stays at the last
    /// step that succeeded).
    pub fn predict_to(&mut self, t: f64) -> std::result::Result<(), EventError> {
        let fail = |error| EventError {
            t,
            source: Source::Process,
            error,
        };
        check_event_time(t).map_err(fail)?;
        if t < self.t {
            return Err(fail(Error::InvalidArgument {
                what: "prediction time",
                reason: "is before the filter's time",
            }));
        }
        if let Err(error) = self.predict_gap(t) {
            self.push_record(Source::Process, StepKind::Error(error.clone()), None);
            return Err(fail(error));
        }
        Ok(())
    }

    /// Processes one event: predict to its time, then take the input or fuse the measurement.
    /// Records the outcome; returns a filter error (already recorded).
    fn process(&mut self, q: Queued<NU>) -> std::result::Result<(), EventError> {
        let t = q.t;
        let source = match &q.event {
            Event::Input(_) => Source::Input,
            Event::Measurement { sensor, .. } => Source::Sensor(self.sensors[*sensor].name),
        };
        let sensor = match &q.event {
            Event::Input(_) => None,
            Event::Measurement { sensor, .. } => Some(*sensor),
        };

        if t < self.t {
            let kind = StepKind::Stale {
                t_event: t,
                t_filter: self.t,
            };
            self.stats_mut(sensor).stale += 1;
            self.push_record(source, kind, None);
            return Ok(());
        }

        let result = match q.event {
            Event::Input(u) => check_finite(&u, "input u")
                .and_then(|()| self.predict_gap(t))
                .map(|()| {
                    self.u = Some(u);
                    self.input_stats.accepted += 1;
                }),
            Event::Measurement { sensor, z, params } => self.predict_gap(t).and_then(|()| {
                let entry = &mut self.sensors[sensor];
                let outcome = entry.sensor.update(
                    &mut self.ekf,
                    &z,
                    params.as_deref(),
                    entry.name,
                    t,
                    &mut self.gate_log,
                )?;
                let (kind, innovation) = match outcome {
                    SensorOutcome::Accepted(i) => {
                        entry.stats.accepted += 1;
                        (StepKind::Accepted, i)
                    }
                    SensorOutcome::Rejected(i, threshold) => {
                        entry.stats.rejected_gate += 1;
                        (StepKind::RejectedGate { threshold }, i)
                    }
                };
                self.push_record(source, kind, Some(innovation));
                Ok(())
            }),
        };
        result.map_err(|error| {
            self.stats_mut(sensor).errors += 1;
            self.push_record(source, StepKind::Error(error.clone()), None);
            EventError { t, source, error }
        })
    }

    /// Predicts from the filter's time to `t` ≥ it with the held input, in equal sub-steps of at
    /// most `max_step`, recording each step. On error the filter stays at the last good step.
    fn predict_gap(&mut self, t: f64) -> Result<()> {
        let gap = t - self.t;
        if gap <= 0.0 {
            return Ok(());
        }
        let u = self.u.ok_or(Error::InvalidArgument {
            what: "input u",
            reason: "no input has been given yet: push one at or before the first measurement, \
                     or call `set_input`",
        })?;
        let steps = match self.max_step {
            None => 1,
            Some(h) => {
                let steps = (gap / h * (1.0 - SUBSTEP_RTOL)).ceil().max(1.0);
                // An infinite count (a huge gap over a tiny step) does not fit either.
                let fits = steps <= MAX_SUBSTEPS as f64;
                if !fits {
                    return Err(Error::InvalidArgument {
                        what: "prediction gap",
                        reason: "needs more than MAX_SUBSTEPS steps of max_step; check the time \
                                 stamps",
                    });
                }
                steps as usize
            }
        };
        let dt = gap / steps as f64;
        let t0 = self.t;
        for i in 1..=steps {
            (self.predictor)(&mut self.ekf, &u, dt)?;
            self.t = if i == steps { t } else { t0 + i as f64 * dt };
            if self.record_predictions {
                self.push_record(Source::Process, StepKind::Predict { dt }, None);
            }
        }
        Ok(())
    }

    fn stats_mut(&mut self, sensor: Option<usize>) -> &mut SensorStats {
        match sensor {
            Some(i) => &mut self.sensors[i].stats,
            None => &mut self.input_stats,
        }
    }

    fn push_record(
        &mut self,
        source: Source,
        kind: StepKind,
        innovation: Option<RecordedInnovation>,
    ) {
        self.records.push(Record {
            t: self.t,
            source,
            kind,
            x: *self.ekf.state(),
            sigma: self.ekf.standard_deviations(),
            P: self.keep_covariance.then(|| *self.ekf.covariance()),
            innovation,
        });
    }

    /// Splits every prediction into equal sub-steps of at most `max_step` (a gap of Δ becomes
    /// ⌈Δ / max_step⌉ steps, counted with a relative slack of 1e-9 so that a gap of exactly
    /// k · max_step is k steps), or predicts each gap in one step (`None`, the default).
    ///
    /// Fails unless `max_step` is positive and finite.
    pub fn set_max_step(&mut self, max_step: Option<f64>) -> Result<()> {
        if let Some(h) = max_step {
            if !(h.is_finite() && h > 0.0) {
                return Err(Error::InvalidArgument {
                    what: "maximum prediction step",
                    reason: "must be positive and finite",
                });
            }
        }
        self.max_step = max_step;
        Ok(())
    }

    /// Whether a filter error stops the run ([`OnError::Stop`], the default) or is only
    /// recorded ([`OnError::Record`]).
    pub fn set_on_error(&mut self, on_error: OnError) {
        self.on_error = on_error;
    }

    /// Whether records keep the full covariance P (default: only σ).
    pub fn set_keep_covariance(&mut self, keep: bool) {
        self.keep_covariance = keep;
    }

    /// Whether each prediction step is recorded (default: yes). Measurement records, rejections
    /// and errors are recorded regardless.
    pub fn set_record_predictions(&mut self, record: bool) {
        self.record_predictions = record;
    }

    /// Sets the held input from now on, as an input event at the filter's time would.
    ///
    /// Fails if `u` holds a non-finite entry.
    pub fn set_input(&mut self, u: SVector<f64, NU>) -> Result<()> {
        check_finite(&u, "input u")?;
        self.u = Some(u);
        Ok(())
    }

    /// The input held now, if one has been given (always `Some` for a model without inputs).
    pub fn input(&self) -> Option<&SVector<f64, NU>> {
        self.u.as_ref()
    }

    /// The filter.
    pub fn ekf(&self) -> &Ekf<NX> {
        &self.ekf
    }

    /// The filter, to reset its state or covariance between runs. Its time stays
    /// [`time`](Fusion::time).
    pub fn ekf_mut(&mut self) -> &mut Ekf<NX> {
        &mut self.ekf
    }

    /// The filter's time: the start time, or the time of the last event or prediction processed.
    pub fn time(&self) -> f64 {
        self.t
    }

    /// Number of events queued and not yet processed.
    pub fn pending(&self) -> usize {
        self.queue.len()
    }

    /// The records so far, in the order of processing.
    pub fn records(&self) -> &[Record<NX>] {
        &self.records
    }

    /// Takes the records so far out of the runner (to write them out during a long run).
    pub fn take_records(&mut self) -> Vec<Record<NX>> {
        std::mem::take(&mut self.records)
    }

    /// Counts of what became of a sensor's readings.
    pub fn stats(&self, sensor: SensorId) -> Option<&SensorStats> {
        self.sensors.get(sensor.0).map(|s| &s.stats)
    }

    /// Counts of what became of the inputs (`accepted`: taken and held).
    pub fn input_stats(&self) -> &SensorStats {
        &self.input_stats
    }

    /// The gate log of all gated sensors: readings accepted by a gate, and every rejection with
    /// its sensor, time, NIS and threshold.
    pub fn gate_log(&self) -> &GateLog {
        &self.gate_log
    }
}

fn check_event_time(t: f64) -> Result<()> {
    if t.is_finite() {
        Ok(())
    } else {
        Err(Error::NonFinite {
            what: "event time",
            index: 0,
        })
    }
}
