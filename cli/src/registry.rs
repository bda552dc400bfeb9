//! The models the program knows, each behind the object-safe [`Model`] trait: its names and
//! units, symbolic functions, tuning defaults, simulator and filter.
//!
//! Every `#[model]` module is registered through [`crate::entry!`] (the ready-made ones in
//! [`crate::builtin`], a user's in their own binary); the error-state models (strapdown, lever
//! arm, tight, AHRS) implement [`Model`] by hand in `registry_*.rs`.

use std::collections::BTreeMap;

use estimator_core::nalgebra::{Matrix3, SMatrix, SVector, UnitQuaternion, Vector3};
use estimator_core::run_loop::{self, Source, Step};
use estimator_core::symbolic::SymbolicFunction;
use estimator_core::Layout;

use crate::tuning::Tuning;
use crate::CliError;

/// A named quantity with its unit.
#[derive(Debug, Clone, PartialEq)]
pub struct Var {
    /// Name (a CSV column, a state component).
    pub name: String,
    /// Unit, e.g. `m/s²`.
    pub unit: &'static str,
}

/// A sensor: one measurement function and the CSV columns of its components.
#[derive(Debug, Clone, PartialEq)]
pub struct SensorInfo {
    /// The measurement function's name (`range`).
    pub function: &'static str,
    /// One column per component of z.
    pub columns: Vec<Var>,
    /// Columns of per-row parameters the sample needs (e.g. the satellite's position), read
    /// whenever z is present.
    pub extra: Vec<Var>,
}

/// What a model is: names, units and symbolic functions.
#[derive(Debug, Clone)]
pub struct Info {
    /// The name used on the command line.
    pub name: &'static str,
    /// One line.
    pub description: &'static str,
    /// The state components.
    pub states: Vec<Var>,
    /// The input components.
    pub inputs: Vec<Var>,
    /// The sensors.
    pub sensors: Vec<SensorInfo>,
    /// The symbolic functions: the process, then the measurements.
    pub symbolic: Vec<&'static SymbolicFunction>,
}

impl Info {
    /// Every CSV column a log of this model has: `t`, inputs, measurements (no truth).
    pub fn data_columns(&self) -> Vec<String> {
        let mut c = vec!["t".to_string()];
        c.extend(self.inputs.iter().map(|v| v.name.clone()));
        for s in &self.sensors {
            for v in s.columns.iter().chain(&s.extra) {
                if !c.contains(&v.name) {
                    c.push(v.name.clone());
                }
            }
        }
        c
    }

    /// The parameters of the symbolic functions, in order of first use, without repeats.
    pub fn params(&self) -> Vec<&'static str> {
        let mut p: Vec<&'static str> = Vec::new();
        for f in &self.symbolic {
            for &name in f.params {
                if !p.contains(&name) {
                    p.push(name);
                }
            }
        }
        p
    }
}

/// Model parameters by name, each flattened (matrices row by row).
pub type Params = BTreeMap<String, Vec<f64>>;

/// A function evaluated at a point: its values and Jacobians.
#[derive(Debug, Clone, PartialEq)]
pub struct Evaluation {
    /// The function's name.
    pub function: &'static str,
    /// f(x, u) or h(x), named by the function's outputs.
    pub values: Vec<f64>,
    /// (`F`, rows), (`G`, rows) or (`H`, rows).
    pub jacobians: Vec<(&'static str, Vec<Vec<f64>>)>,
}

/// Options of `simulate`.
#[derive(Debug, Clone, PartialEq)]
pub struct SimOptions {
    /// Length (s).
    pub duration: f64,
    /// Seed.
    pub seed: u64,
    /// Outages of the absolute sensor, (start, end) in s: no sample with start ≤ t < end.
    pub outages: Vec<(f64, f64)>,
}

impl SimOptions {
    /// Whether `t` is in an outage.
    pub fn out(&self, t: f64) -> bool {
        self.outages.iter().any(|&(a, b)| a <= t && t < b)
    }
}

/// A simulated log: columns `t`, inputs, measurements, `true_<state>`.
#[derive(Debug, Clone, PartialEq)]
pub struct Sim {
    /// Column names.
    pub columns: Vec<String>,
    /// Rows.
    pub rows: Vec<Vec<Option<f64>>>,
}

/// A log ready for a filter: for every row its time, the inputs (held), and each sensor's z.
#[derive(Debug, Clone, PartialEq)]
pub struct Log {
    /// Times (s), nondecreasing.
    pub t: Vec<f64>,
    /// Input values of each row (the last reading held where a cell is empty).
    pub u: Vec<Vec<f64>>,
    /// For each row and sensor, z when the sensor has a sample.
    pub z: Vec<Vec<Option<Vec<f64>>>>,
    /// For each row, the true state when the log has every `true_<state>` column.
    pub truth: Option<Vec<Vec<f64>>>,
}

/// Called with each row's index as a run reaches it.
pub type Progress<'a> = &'a mut dyn FnMut(usize);

/// What a run gives: an estimate per row of the log.
pub type RunResult = Result<Vec<Estimate>, CliError>;

/// The filter's result at one row.
#[derive(Debug, Clone, PartialEq)]
pub struct Estimate {
    /// The state after the row's updates.
    pub x: Vec<f64>,
    /// Its σ (square roots of P's diagonal).
    pub sigma: Vec<f64>,
    /// For each sensor with a sample at this row, its NIS and whether the gate rejected it.
    pub nis: Vec<Option<(f64, bool)>>,
    /// NEES against the truth, when the log has it.
    pub nees: Option<f64>,
}

/// A model of the program: a `#[model]` module registered with [`crate::entry!`], or a model
/// written by hand (the error-state filters).
pub trait Model {
    /// Names, units, symbolic functions.
    fn info(&self) -> &Info;
    /// The tuning with its defaults: every key documented, the names the model's own.
    fn tuning(&self) -> Tuning;
    /// The size of each parameter of [`Info::params`] (1 for a number).
    fn param_len(&self, name: &str) -> usize;
    /// Evaluates every function at state `x`, input `u` and `params`.
    fn evaluate(&self, x: &[f64], u: &[f64], params: &Params) -> Result<Vec<Evaluation>, CliError>;
    /// The state and input component names a point of `explain --at` gives (the names of the
    /// symbolic functions' x and u; for an error-state filter, the error state's).
    fn point_names(&self) -> (Vec<String>, Vec<String>) {
        let i = self.info();
        let names = |v: &[Var]| v.iter().map(|v| v.name.clone()).collect();
        (names(&i.states), names(&i.inputs))
    }
    /// The parameters a point of `explain --at` gives (those of [`Info::params`]; a model with
    /// rotations takes its nominal state and input from the point's state and input instead).
    fn point_params(&self) -> Vec<&'static str> {
        self.info().params()
    }
    /// Simulates a log with truth (an error for a model without a simulator).
    fn simulate(&self, opts: &SimOptions) -> Result<Sim, CliError>;
    /// Runs the filter over `log`, calling `progress` with each row's index.
    fn run(&self, log: &Log, tuning: &Tuning, progress: Progress<'_>) -> RunResult;
    /// A line on the last estimate the summary adds, for a model with a quantity worth naming
    /// (the lever-arm INS's lever arm).
    fn report(&self, last: &Estimate) -> Option<String> {
        let _ = last;
        None
    }
}

/// The state and input names of an error-state model declared with `#[model]` (its
/// [`Layout::NAMES`]): the point names of `explain --at` for the hand-registered INS and AHRS
/// entries.
pub(crate) fn layout_names<S: Layout, U: Layout>() -> (Vec<String>, Vec<String>) {
    let names = |n: &[&str]| n.iter().map(|s| s.to_string()).collect();
    (names(S::NAMES), names(U::NAMES))
}

/// A slice as a fixed-size vector.
pub(crate) fn vector<const N: usize>(v: &[f64]) -> Result<SVector<f64, N>, CliError> {
    if v.len() != N {
        return Err(CliError::Run(format!(
            "internal: {} values where {N} are needed",
            v.len()
        )));
    }
    Ok(SVector::<f64, N>::from_column_slice(v))
}

/// A matrix as nested rows.
pub(crate) fn rows<const R: usize, const C: usize>(m: &SMatrix<f64, R, C>) -> Vec<Vec<f64>> {
    (0..R)
        .map(|r| (0..C).map(|c| m[(r, c)]).collect())
        .collect()
}

/// Parameter `name` from `p`, zero-padded to `n` (the callers check the keys first).
pub(crate) fn param(p: &Params, name: &str, n: usize) -> Vec<f64> {
    let mut v = p.get(name).cloned().unwrap_or_default();
    v.resize(n, 0.0);
    v
}

/// The state, input and measurement names of a generated function, with units.
pub(crate) fn vars(names: &[&str], units: &[&'static str]) -> Vec<Var> {
    names
        .iter()
        .zip(units.iter().chain(std::iter::repeat(&"")))
        .map(|(n, u)| Var {
            name: n.to_string(),
            unit: u,
        })
        .collect()
}

/// The number of steps of length `dt` in `duration`, or a usage error.
pub(crate) fn steps(duration: f64, dt: f64) -> Result<usize, CliError> {
    if !(duration.is_finite() && duration > 0.0 && duration <= 1e6) {
        return Err(CliError::Usage(format!(
            "--duration {duration}: a length in seconds in (0, 10⁶]"
        )));
    }
    let n = (duration / dt).round();
    if n > MAX_ROWS as f64 {
        return Err(CliError::Usage(format!(
            "--duration {duration}: {n} steps of {dt} s; at most {MAX_ROWS} rows are simulated"
        )));
    }
    Ok((n as usize).max(1))
}

/// The most rows a simulation writes (about a gigabyte of CSV).
const MAX_ROWS: usize = 10_000_000;

/// `data` followed by `true_<state>` for every state.
pub(crate) fn columns(data: &[&str], states: &[&str]) -> Vec<String> {
    data.iter()
        .map(|s| s.to_string())
        .chain(states.iter().map(|s| format!("true_{s}")))
        .collect()
}

/// A filter over `log` row by row, as every model runs, on
/// [the run loop](estimator_core::run_loop): at each row after the first, `predict` over the
/// time `dt` since the previous row (when it is positive) with that row's inputs (an input
/// reading holds over [t, t + dt]), then `fuse` the row's samples into the row's estimate;
/// `progress` is called with each row's index first.
pub(crate) fn each_row<F>(
    log: &Log,
    filter: &mut F,
    progress: Progress<'_>,
    predict: impl FnMut(&mut F, usize, f64, &[f64]) -> Result<(), CliError>,
    fuse: impl FnMut(&mut F, usize) -> Result<Estimate, CliError>,
) -> RunResult {
    let mut step = Rows {
        log,
        filter,
        predict,
        fuse,
    };
    Ok(run_loop::run(log, &mut step, progress)?.out)
}

impl Source for Log {
    fn len(&self) -> usize {
        self.t.len()
    }

    fn time(&self, k: usize) -> f64 {
        self.t[k]
    }
}

/// A model's step over the rows of a log, from its two functions.
struct Rows<'a, F, P, U> {
    log: &'a Log,
    filter: &'a mut F,
    predict: P,
    fuse: U,
}

impl<F, P, U> Step for Rows<'_, F, P, U>
where
    P: FnMut(&mut F, usize, f64, &[f64]) -> Result<(), CliError>,
    U: FnMut(&mut F, usize) -> Result<Estimate, CliError>,
{
    type Out = Estimate;
    type Error = CliError;

    fn predict(&mut self, k: usize, dt: f64) -> Result<(), CliError> {
        (self.predict)(self.filter, k, dt, &self.log.u[k - 1])
    }

    fn fuse(&mut self, k: usize) -> Result<Estimate, CliError> {
        (self.fuse)(self.filter, k)
    }
}

/// The error `e` of the filter of model `name` at row `k` of `log`.
pub(crate) fn at_row(name: &str, log: &Log, k: usize, e: impl std::fmt::Display) -> CliError {
    CliError::Run(format!("{name} at t = {} s: {e}", log.t[k]))
}

/// The frame an attitude error δθ is taken in.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum ErrorFrame {
    /// q ⊗ Exp(δθ): the body frame (the AHRS).
    Body,
    /// Exp(δθ) ⊗ q: the navigation frame (the strapdown INS).
    Navigation,
}

/// ∂(roll, pitch, yaw)/∂δθ at `q` for an error δθ in `frame`, by central differences of
/// step 10⁻⁶ rad (the angle differences wrapped), the angles as `euler` gives them.
#[allow(non_snake_case)]
pub(crate) fn euler_jacobian(
    q: &UnitQuaternion<f64>,
    frame: ErrorFrame,
    euler: impl Fn(&UnitQuaternion<f64>) -> Vector3<f64>,
) -> Matrix3<f64> {
    let h = 1e-6;
    let at = |d: Vector3<f64>| {
        let e = UnitQuaternion::from_scaled_axis(d);
        euler(&match frame {
            ErrorFrame::Body => q * e,
            ErrorFrame::Navigation => e * q,
        })
    };
    let mut J = Matrix3::zeros();
    for c in 0..3 {
        let mut d = Vector3::zeros();
        d[c] = h;
        let (plus, minus) = (at(d), at(-d));
        for r in 0..3 {
            J[(r, c)] = estimator_core::wrap_angle(plus[r] - minus[r]) / (2.0 * h);
        }
    }
    J
}
