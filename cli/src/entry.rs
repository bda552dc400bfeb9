//! A `#[model]` module on the command line: [`entry!`](crate::entry!) makes an [`Entry`] of it
//! (an [`EkfModel`] built from what the macro generates — the names and units of the state and
//! input, the symbolic forms, the process and the measurements with their parameter structs),
//! and [`main`] gives a binary crate the commands `list`, `explain`, `simulate` and `run` over
//! its entries. The `estimator` program registers its ready-made models the same way.
//!
//! The filter runs over a log row by row: the process predicts from one row's time to the next
//! with the earlier row's inputs (an input reading holds over [t, t + dt], as the simulators
//! define it), then every sensor with cells in the row is fused in the order the entry lists
//! them.
#![allow(non_snake_case)]

use std::marker::PhantomData;
use std::process::ExitCode;

use clap::{Parser, Subcommand};
use estimator_core::nalgebra::{Quaternion, SMatrix, SVector, UnitQuaternion, Vector3};
use estimator_core::spec::{MeasurementVisitor, ModelSpec, Nominal, ParamSet};
use estimator_core::symbolic::SymbolicFunction;
use estimator_core::{Ekf, Gate, Gated, Measurement, Process, ProcessNoise, Update};

use crate::registry::{
    each_row, euler_jacobian, param, rows, vars, vector, ErrorFrame, Estimate, Evaluation, Info,
    Log, Model, Params, Progress, RunResult, SensorInfo, Sim, SimOptions, Var,
};
use crate::tuning::{Tuning, Value};
use crate::CliError;

/// An [`Entry`] for the `#[model]` module at `path`, with options given as `key = value`, each
/// a method of [`EkfModel`] with one argument:
///
/// ```ignore
/// entry!(my_model)
/// entry!(my_model, name = "cart", x0 = [0.0, 1.0], sigma0 = [5.0, 1.0], simulate = my_sim)
/// entry!(my_model, sensor = SensorSpec::new("range").columns(&["r"], &["m"]))
/// ```
///
/// A model whose state holds rotations runs as an error-state filter: the program keeps the
/// nominal state, filters the error and injects each accepted correction, as the module's typed
/// `Filter` does. Its log gives each rotation `q` as `q_roll`, `q_pitch`, `q_yaw` (rad, the
/// Euler angles of `q` in nalgebra's convention, q = R_z(yaw) R_y(pitch) R_x(roll)), in `x0`, the
/// estimates and the truth alike; their σ are the Euler angles' through the error's covariance.
/// Its `sigma0` and `random_walk` keys of `q_roll`, `q_pitch`, `q_yaw` are those of the three
/// error angles δθ (rad, in the body frame: q ⊗ Exp(δθ)), the components P is kept in.
#[macro_export]
macro_rules! entry {
    ($($m:ident)::+ $(, $key:ident = $value:expr)* $(,)?) => {
        $crate::Entry::from($crate::EkfModel::of($($m)::+::Model)$(.$key($value))*)
    };
}

/// A model of the command-line program.
pub struct Entry(Box<dyn Model>);

impl Entry {
    /// A model written by hand, behind the [`Model`] trait.
    pub fn custom(model: impl Model + 'static) -> Entry {
        Entry(Box::new(model))
    }

    /// The model.
    pub fn model(&self) -> &dyn Model {
        self.0.as_ref()
    }

    /// Its names, units and symbolic functions.
    pub fn info(&self) -> &Info {
        self.0.info()
    }
}

impl std::fmt::Debug for Entry {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_tuple("Entry").field(&self.info().name).finish()
    }
}

impl<S: ModelSpec<NX, NU> + 'static, const NX: usize, const NU: usize> From<EkfModel<S, NX, NU>>
    for Entry
{
    fn from(mut m: EkfModel<S, NX, NU>) -> Entry {
        m.info = m.describe();
        Entry(Box::new(m))
    }
}

/// How a measurement appears on the command line: its CSV columns, its σ, an angle.
#[derive(Debug, Clone, PartialEq)]
pub struct SensorSpec {
    function: &'static str,
    columns: Option<Vec<Var>>,
    sigma: Option<Vec<f64>>,
    angle: Option<usize>,
}

impl SensorSpec {
    /// The measurement function `function` (its name in the module, `range`).
    pub fn new(function: &'static str) -> SensorSpec {
        SensorSpec {
            function,
            columns: None,
            sigma: None,
            angle: None,
        }
    }

    /// The CSV column of each component of z, with its unit (by default the function's output
    /// names, without units).
    pub fn columns(self, names: &[&str], units: &[&'static str]) -> SensorSpec {
        SensorSpec {
            columns: Some(vars(names, units)),
            ..self
        }
    }

    /// The default σ of each component (by default the declared one, or 1).
    pub fn sigma(self, sigma: &[f64]) -> SensorSpec {
        SensorSpec {
            sigma: Some(sigma.to_vec()),
            ..self
        }
    }

    /// Component `i` of z is an angle (rad): a reading is moved by whole turns to lie near the
    /// prediction before it is fused.
    pub fn angle(self, i: usize) -> SensorSpec {
        SensorSpec {
            angle: Some(i),
            ..self
        }
    }
}

/// Where a runtime parameter of the model's functions comes from (other than `dt`, the time
/// between rows): the tuning (a default, documented) or each row of the log (columns).
#[derive(Debug, Clone, PartialEq)]
pub struct Param {
    name: &'static str,
    source: Source,
}

#[derive(Debug, Clone, PartialEq)]
enum Source {
    Tuning(Vec<f64>, String),
    Row(Vec<Var>),
}

impl Param {
    /// Parameter `name` is the tuning key `params.<name>` with this default (a matrix row by
    /// row) and documentation. A parameter not given is a tuning key of zeros.
    pub fn tuning(name: &'static str, default: impl Into<Vec<f64>>, doc: &str) -> Param {
        Param {
            name,
            source: Source::Tuning(default.into(), doc.to_string()),
        }
    }

    /// Parameter `name` is read from these columns of each row that has the measurement.
    pub fn row(name: &'static str, columns: &[&str], units: &[&'static str]) -> Param {
        Param {
            name,
            source: Source::Row(vars(columns, units)),
        }
    }
}

/// A simulator: a log with truth (columns `t`, inputs, measurements, `true_<state>`).
pub type Simulator = fn(&SimOptions) -> Result<Sim, CliError>;

/// The exact discrete Q over dt from the random-walk σ.
pub type ExactQ<const NX: usize> = fn(f64, &[f64]) -> SMatrix<f64, NX, NX>;

/// The EKF of a `#[model]` module on the command line, with the defaults of its tuning, its
/// simulator and how its measurements and parameters map to CSV columns. Made by
/// [`EkfModel::of`] (or [`entry!`](crate::entry!)) with the defaults; each method replaces one.
pub struct EkfModel<S: ModelSpec<NX, NU>, const NX: usize, const NU: usize> {
    info: Info,
    name: &'static str,
    description: &'static str,
    process: S::Process,
    /// Every measurement of the module, in its order, with how it appears.
    sensors: Vec<(Box<dyn DynSensor<NX>>, SensorSpec)>,
    /// The measurements used, by name, in this order (`None`: all).
    selected: Option<Vec<&'static str>>,
    params: Vec<Param>,
    x0: [f64; NX],
    sigma0: [f64; NX],
    /// σ of the white noise on each input; `None`: the model's declared value.
    q: Option<[f64; NU]>,
    /// σ of each state's random walk per √s; `None`: the model's declared value.
    random_walk: Option<[f64; NX]>,
    exact_q: Option<ExactQ<NX>>,
    simulate: Option<Simulator>,
    state_units: Option<&'static [&'static str]>,
    input_units: Option<&'static [&'static str]>,
    spec: PhantomData<S>,
}

impl<S: ModelSpec<NX, NU>, const NX: usize, const NU: usize> EkfModel<S, NX, NU> {
    /// The model `spec` (a module's generated `Model`) with the defaults: named after its
    /// module, every measurement with its output names as columns, x₀ = 0, σ₀ = 1, the
    /// declared Q and R (σ = 1 where the model declares none), every parameter a tuning key of
    /// zeros, no simulator.
    pub fn of(spec: S) -> Self {
        let _ = spec;
        let sensors = sensors_of::<S, NX, NU>(None)
            .into_iter()
            .map(|s| {
                let spec = SensorSpec::new(s.symbolic().name);
                (s, spec)
            })
            .collect();
        EkfModel {
            info: Info {
                name: S::NAME,
                description: "",
                states: Vec::new(),
                inputs: Vec::new(),
                sensors: Vec::new(),
                symbolic: Vec::new(),
            },
            name: S::NAME,
            description: "",
            process: S::Process::default(),
            sensors,
            selected: None,
            params: Vec::new(),
            x0: [0.0; NX],
            sigma0: [1.0; NX],
            q: None,
            random_walk: None,
            exact_q: None,
            simulate: None,
            state_units: None,
            input_units: None,
            spec: PhantomData,
        }
    }

    /// The name on the command line (by default the module's).
    pub fn name(self, name: &'static str) -> Self {
        EkfModel { name, ..self }
    }

    /// One line for `list` and `explain`.
    pub fn description(self, description: &'static str) -> Self {
        EkfModel {
            description,
            ..self
        }
    }

    /// The default initial state x₀.
    pub fn x0(self, x0: [f64; NX]) -> Self {
        EkfModel { x0, ..self }
    }

    /// The default initial σ of each state (P₀ = diag σ²).
    pub fn sigma0(self, sigma0: [f64; NX]) -> Self {
        EkfModel { sigma0, ..self }
    }

    /// The default σ of the white noise on each input (instead of the declared one).
    pub fn q(self, q: [f64; NU]) -> Self {
        EkfModel { q: Some(q), ..self }
    }

    /// The default random-walk σ of each state per √s (instead of the declared one).
    pub fn random_walk(self, random_walk: [f64; NX]) -> Self {
        EkfModel {
            random_walk: Some(random_walk),
            ..self
        }
    }

    /// Q over dt from the random-walk σ, where the model has an exact discrete form (the cross
    /// terms a diagonal random walk leaves out).
    pub fn exact_q(self, exact_q: ExactQ<NX>) -> Self {
        EkfModel {
            exact_q: Some(exact_q),
            ..self
        }
    }

    /// The simulator of `simulate`.
    pub fn simulate(self, simulate: Simulator) -> Self {
        EkfModel {
            simulate: Some(simulate),
            ..self
        }
    }

    /// The measurements used, in this order (by default every one of the module).
    pub fn sensors(self, functions: &[&'static str]) -> Self {
        EkfModel {
            selected: Some(functions.to_vec()),
            ..self
        }
    }

    /// How one measurement appears (its columns, σ, angle).
    pub fn sensor(mut self, spec: SensorSpec) -> Self {
        if let Some(s) = self
            .sensors
            .iter_mut()
            .find(|s| s.1.function == spec.function)
        {
            s.1 = spec;
        }
        self
    }

    /// Where one runtime parameter comes from.
    pub fn param(mut self, param: Param) -> Self {
        self.params.retain(|p| p.name != param.name);
        self.params.push(param);
        self
    }

    /// The units of the state components (by default the model's `#[unit]`s).
    pub fn state_units(self, units: &'static [&'static str]) -> Self {
        EkfModel {
            state_units: Some(units),
            ..self
        }
    }

    /// The units of the input components (by default the model's `#[unit]`s).
    pub fn input_units(self, units: &'static [&'static str]) -> Self {
        EkfModel {
            input_units: Some(units),
            ..self
        }
    }

    /// The measurements used, in order.
    fn used(&self) -> Vec<&(Box<dyn DynSensor<NX>>, SensorSpec)> {
        match &self.selected {
            None => self.sensors.iter().collect(),
            Some(names) => names
                .iter()
                .filter_map(|n| self.sensors.iter().find(|s| s.1.function == *n))
                .collect(),
        }
    }

    fn row_param(&self, name: &str) -> Option<&[Var]> {
        self.params.iter().find_map(|p| match &p.source {
            Source::Row(c) if p.name == name => Some(c.as_slice()),
            _ => None,
        })
    }

    /// Names, units, columns and symbolic forms, from the module and the options.
    fn describe(&self) -> Info {
        let sensors = self
            .used()
            .iter()
            .map(|(s, spec)| SensorInfo {
                function: s.symbolic().name,
                columns: spec
                    .columns
                    .clone()
                    .unwrap_or_else(|| vars(s.symbolic().outputs, &[])),
                extra: s
                    .fields()
                    .iter()
                    .filter_map(|(name, _)| self.row_param(name))
                    .flat_map(|c| c.iter().cloned())
                    .collect(),
            })
            .collect();
        let mut symbolic = vec![self.process.symbolic()];
        symbolic.extend(self.used().iter().map(|s| s.0.symbolic()));
        let mut states = vars(S::STATE_NAMES, self.state_units.unwrap_or(S::STATE_UNITS));
        for &(t, _) in S::nominal().map_or(&[][..], |n| n.rotations) {
            let field = states[t]
                .name
                .split('[')
                .next()
                .unwrap_or_default()
                .to_string();
            for (k, angle) in ["roll", "pitch", "yaw"].into_iter().enumerate() {
                states[t + k] = Var {
                    name: format!("{field}_{angle}"),
                    unit: "rad",
                };
            }
        }
        Info {
            name: self.name,
            description: self.description,
            states,
            inputs: vars(S::INPUT_NAMES, self.input_units.unwrap_or(S::INPUT_UNITS)),
            sensors,
            symbolic,
        }
    }

    /// Every runtime parameter of the functions used, with its size, in order of first use.
    fn fields(&self) -> Vec<(&'static str, usize)> {
        let sensors: Vec<&dyn DynSensor<NX>> = self.used().iter().map(|s| s.0.as_ref()).collect();
        fields_of::<S::Process, NX, NU>(&sensors)
    }

    /// The parameters that are tuning keys: (name, default, doc).
    fn tuning_params(&self) -> Vec<(&'static str, Vec<f64>, String)> {
        self.fields()
            .into_iter()
            .filter(|(name, _)| {
                let nominal = S::nominal().is_some() && (*name == "x" || *name == "u");
                *name != "dt" && !nominal && self.row_param(name).is_none()
            })
            .map(|(name, n)| {
                match self.params.iter().find_map(|p| match &p.source {
                    Source::Tuning(d, doc) if p.name == name => Some((d.clone(), doc.clone())),
                    _ => None,
                }) {
                    Some((d, doc)) => (name, d, doc),
                    None => (
                        name,
                        vec![0.0; n],
                        format!("parameter `{name}` of the model's functions"),
                    ),
                }
            })
            .collect()
    }

    /// The defaults of Q: (input σ, random-walk σ).
    fn default_q(&self) -> (Vec<f64>, Vec<f64>) {
        let declared = self.process.default_noise();
        let q = match self.q {
            Some(q) => q.to_vec(),
            None => declared.input_variance.iter().map(|v| v.sqrt()).collect(),
        };
        let rw = match self.random_walk {
            Some(r) => r.to_vec(),
            None => declared.random_walk.iter().map(|v| v.sqrt()).collect(),
        };
        (q, rw)
    }

    fn params_of(&self, tuning: &Tuning) -> Result<Params, CliError> {
        let mut p = Params::new();
        for (name, default, _) in self.tuning_params() {
            let v = match tuning.params.get(name) {
                Some(Value::Num(v)) if default.len() == 1 => vec![*v],
                Some(Value::Array(a)) if a.len() == default.len() => a.clone(),
                _ => return Err(CliError::Run(format!("tuning: no `params.{name}`"))),
            };
            p.insert(name.to_string(), v);
        }
        Ok(p)
    }
}

/// The names of `vars`, in order.
fn names(vars: &[Var]) -> impl Iterator<Item = &str> {
    vars.iter().map(|v| v.name.as_str())
}

/// The values of `fields` in order, each from `get(name, size)`.
fn values(fields: &[(&str, usize)], mut get: impl FnMut(&str, usize) -> Vec<f64>) -> Vec<f64> {
    fields.iter().flat_map(|&(n, len)| get(n, len)).collect()
}

/// A parameter struct from its values.
fn build<P: ParamSet>(v: &[f64]) -> Result<P, CliError> {
    P::from_values(v).ok_or_else(|| {
        CliError::Run(format!(
            "internal: {} parameter values where {} are needed",
            v.len(),
            P::fields().iter().map(|f| f.1).sum::<usize>()
        ))
    })
}

/// Every runtime parameter of the process `P` and of `sensors`, with its size, in order of
/// first use.
fn fields_of<P, const NX: usize, const NU: usize>(
    sensors: &[&dyn DynSensor<NX>],
) -> Vec<(&'static str, usize)>
where
    P: Process<NX, NU, Params: ParamSet>,
{
    let mut all: Vec<(&'static str, usize)> = Vec::new();
    let lists = std::iter::once(P::Params::fields()).chain(sensors.iter().map(|s| s.fields()));
    for f in lists.flatten() {
        if !all.iter().any(|a| a.0 == f.0) {
            all.push(*f);
        }
    }
    all
}

/// The size of parameter `name` among `fields` (1 for a name none of them has).
fn field_len(fields: &[(&str, usize)], name: &str) -> usize {
    fields.iter().find(|f| f.0 == name).map_or(1, |f| f.1)
}

/// `explain --at`: the process at (`x`, `u`) with F and G, then each of `sensors` at `x` with
/// its H, every parameter by name from `params` (zeros where it has none).
fn evaluate_at<P, const NX: usize, const NU: usize>(
    process: &P,
    sensors: &[&dyn DynSensor<NX>],
    x: &[f64],
    u: &[f64],
    params: &Params,
) -> Result<Vec<Evaluation>, CliError>
where
    P: Process<NX, NU, Params: ParamSet>,
{
    let xv = vector::<NX>(x)?;
    let sp = build(&values(P::Params::fields(), |n, len| param(params, n, len)))?;
    let tr = process.transition(&xv, &vector::<NU>(u)?, &sp);
    let mut out = vec![Evaluation {
        function: process.symbolic().name,
        values: tr.x.iter().copied().collect(),
        jacobians: vec![("F", rows(&tr.F)), ("G", rows(&tr.G))],
    }];
    for s in sensors {
        let (z, H) = s.evaluate(&xv, &values(s.fields(), |n, len| param(params, n, len)))?;
        out.push(Evaluation {
            function: s.symbolic().name,
            values: z,
            jacobians: vec![("H", H)],
        });
    }
    Ok(out)
}

/// The measurements of the `#[model]` module `S`: those named in `functions`, in that order,
/// or every one in the module's order.
fn sensors_of<S, const NX: usize, const NU: usize>(
    functions: Option<&[&str]>,
) -> Vec<Box<dyn DynSensor<NX>>>
where
    S: ModelSpec<NX, NU>,
{
    let mut collect = Collect(Vec::new());
    S::measurements(&mut collect);
    let mut all = collect.0;
    match functions {
        None => all,
        Some(names) => names
            .iter()
            .filter_map(|n| {
                let i = all.iter().position(|s| s.symbolic().name == *n)?;
                Some(all.remove(i))
            })
            .collect(),
    }
}

/// A model written by hand on the `#[model]` module `S` (an error-state filter), with the
/// measurements `functions` (`None`: all): its [`Model::evaluate`] and [`Model::param_len`],
/// from what the module generates, as an [`EkfModel`] of it has them.
pub(crate) struct Spec<S, const NX: usize, const NU: usize> {
    sensors: Vec<Box<dyn DynSensor<NX>>>,
    spec: PhantomData<S>,
}

impl<S: ModelSpec<NX, NU>, const NX: usize, const NU: usize> Spec<S, NX, NU> {
    /// The module's measurements `functions` (`None`: all, in its order).
    pub(crate) fn new(functions: Option<&[&str]>) -> Self {
        Spec {
            sensors: sensors_of::<S, NX, NU>(functions),
            spec: PhantomData,
        }
    }

    fn sensors(&self) -> Vec<&dyn DynSensor<NX>> {
        self.sensors.iter().map(|s| s.as_ref()).collect()
    }

    /// [`Model::evaluate`]: the process and the measurements at the point.
    pub(crate) fn evaluate(
        &self,
        x: &[f64],
        u: &[f64],
        params: &Params,
    ) -> Result<Vec<Evaluation>, CliError> {
        evaluate_at(&S::Process::default(), &self.sensors(), x, u, params)
    }

    /// [`Model::param_len`]: the size of a parameter of the functions (1 for any other name).
    pub(crate) fn param_len(&self, name: &str) -> usize {
        field_len(&fields_of::<S::Process, NX, NU>(&self.sensors()), name)
    }
}

/// The [`Model`] methods of `explain --at` (`param_len`, `point_names`, `evaluate`) of a model
/// written by hand on the `#[model]` module `$es` (an error-state filter), from what the module
/// generates ([`Spec`]): its process and the measurements `$functions` (`&[…]`, by name; all of
/// them in the module's order where none are given), at a point of its error state and input.
macro_rules! explain_by_spec {
    ($es:ident) => {
        $crate::entry::explain_by_spec!($es, None);
    };
    ($es:ident, $functions:expr) => {
        fn param_len(&self, name: &str) -> usize {
            $crate::entry::Spec::<$es::Model, { $es::State::DIM }, { $es::Input::DIM }>::new(
                $functions,
            )
            .param_len(name)
        }

        fn point_names(&self) -> (Vec<String>, Vec<String>) {
            $crate::registry::layout_names::<$es::State, $es::Input>()
        }

        fn evaluate(
            &self,
            x: &[f64],
            u: &[f64],
            p: &$crate::registry::Params,
        ) -> Result<Vec<$crate::registry::Evaluation>, $crate::CliError> {
            $crate::entry::Spec::<$es::Model, { $es::State::DIM }, { $es::Input::DIM }>::new(
                $functions,
            )
            .evaluate(x, u, p)
        }
    };
}
pub(crate) use explain_by_spec;

impl<S: ModelSpec<NX, NU>, const NX: usize, const NU: usize> Model for EkfModel<S, NX, NU> {
    fn info(&self) -> &Info {
        &self.info
    }

    /// The tuning, built once from the model's names: each state, input, measurement column
    /// and parameter a key of its section, with the entry's default and the name's unit.
    fn tuning(&self) -> Tuning {
        let i = &self.info;
        let mut t = Tuning::new(
            0.9999,
            "probability of the χ² gate on every update (1: no gating)",
        );
        for (s, v) in i.states.iter().zip(self.x0) {
            t.x0.push(
                &s.name,
                Value::Num(v),
                format!("initial {} ({})", s.name, s.unit),
            );
        }
        for (s, v) in i.states.iter().zip(self.sigma0) {
            t.sigma0.push(
                &s.name,
                Value::Num(v),
                format!("initial σ of {} ({}); P₀ = diag(σ²)", s.name, s.unit),
            );
        }
        let (q, rw) = self.default_q();
        for (s, v) in i.inputs.iter().zip(q) {
            t.q.push(
                &s.name,
                Value::Num(v),
                format!("white-noise σ of input {} ({})", s.name, s.unit),
            );
        }
        for (s, v) in i.states.iter().zip(rw) {
            t.random_walk.push(
                &s.name,
                Value::Num(v),
                format!("random-walk σ of {} ({}/√s)", s.name, s.unit),
            );
        }
        for (sensor, (s, spec)) in i.sensors.iter().zip(self.used()) {
            let declared = s.default_sigma();
            for (c, col) in sensor.columns.iter().enumerate() {
                let v = spec
                    .sigma
                    .as_ref()
                    .or(declared.as_ref())
                    .and_then(|s| s.get(c).copied())
                    .unwrap_or(1.0);
                t.r.push(
                    &col.name,
                    Value::Num(v),
                    format!("measurement σ of {} ({})", col.name, col.unit),
                );
            }
        }
        for (name, default, doc) in self.tuning_params() {
            let default = if default.len() == 1 {
                Value::Num(default[0])
            } else {
                Value::Array(default)
            };
            t.params.push(name, default, doc);
        }
        t
    }

    fn param_len(&self, name: &str) -> usize {
        field_len(&self.fields(), name)
    }

    /// For a model whose state holds rotations, `x` is the nominal state in the log's form and
    /// `u` the input: F, G and H are the error-state model's at that point (δx = 0, δu = 0),
    /// the process's value is the error after the step (zero) and a measurement's h(x̂).
    fn evaluate(&self, x: &[f64], u: &[f64], params: &Params) -> Result<Vec<Evaluation>, CliError> {
        let sensors: Vec<&dyn DynSensor<NX>> = self.used().iter().map(|s| s.0.as_ref()).collect();
        match S::nominal() {
            None => evaluate_at(&self.process, &sensors, x, u, params),
            Some(nominal) => {
                let mut at = params.clone();
                at.insert("x".into(), stored(&nominal, x)?);
                at.insert("u".into(), u.to_vec());
                evaluate_at(&self.process, &sensors, &[0.0; NX], &[0.0; NU], &at)
            }
        }
    }

    fn simulate(&self, opts: &SimOptions) -> Result<Sim, CliError> {
        match self.simulate {
            Some(simulate) => simulate(opts),
            None => Err(CliError::Usage(format!(
                "model `{}` has no simulator",
                self.info.name
            ))),
        }
    }

    fn run(&self, log: &Log, tuning: &Tuning, progress: Progress<'_>) -> RunResult {
        let setup = self.setup(tuning)?;
        match S::nominal() {
            None => self.run_vector(log, &setup, progress),
            Some(nominal) => self.run_nominal(&nominal, log, &setup, progress),
        }
    }
}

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
        for (j, (s, spec)) in self.used().iter().enumerate() {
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
                angle: spec.angle,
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
fn stored<const NX: usize>(nominal: &Nominal<NX>, v: &[f64]) -> Result<Vec<f64>, CliError> {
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

// ---------------------------------------------------------------------------------------------
// A measurement, type-erased over its dimension.

/// A measurement function behind a trait object of the state dimension alone; its parameters
/// are given as the values of [`ParamSet::fields`] in order.
trait DynSensor<const NX: usize> {
    /// Its symbolic form (name, outputs, parameters).
    fn symbolic(&self) -> &'static SymbolicFunction;
    /// Its runtime parameters with their sizes.
    fn fields(&self) -> &'static [(&'static str, usize)];
    /// h(x) and H at `x`.
    fn evaluate(
        &self,
        x: &SVector<f64, NX>,
        params: &[f64],
    ) -> Result<(Vec<f64>, Vec<Vec<f64>>), CliError>;
    /// The declared σ of each component, if declared.
    fn default_sigma(&self) -> Option<Vec<f64>>;
    /// A (gated) update with a sample: the NIS and whether it was rejected.
    fn update(&self, ekf: &mut Ekf<NX>, sample: &Sample<'_>) -> Result<(f64, bool), CliError>;
}

/// One sensor's sample of a row, as a [`DynSensor`] fuses it.
struct Sample<'a> {
    /// The reading.
    z: &'a [f64],
    /// The measurement's runtime parameters, flattened in the order of its fields.
    params: &'a [f64],
    /// R = diag(σ²).
    sigma: &'a [f64],
    /// The gate, if any.
    gate: Option<&'a Gate>,
    /// The component of z that is an angle, moved by whole turns to lie near h(x).
    angle: Option<usize>,
}

/// A generated measurement model.
struct Sensor<M, const NX: usize, const NZ: usize>(M);

/// Collects a module's measurements.
struct Collect<const NX: usize>(Vec<Box<dyn DynSensor<NX>>>);

impl<const NX: usize> MeasurementVisitor<NX> for Collect<NX> {
    fn visit<M, const NZ: usize>(&mut self, m: M)
    where
        M: Measurement<NX, NZ, Params: ParamSet> + 'static,
    {
        self.0.push(Box::new(Sensor::<M, NX, NZ>(m)));
    }
}

/// An angle reading moved by whole turns to lie near the prediction.
fn near(reading: f64, predicted: f64) -> f64 {
    let tau = std::f64::consts::TAU;
    reading + tau * ((predicted - reading) / tau).round()
}

impl<M, const NX: usize, const NZ: usize> DynSensor<NX> for Sensor<M, NX, NZ>
where
    M: Measurement<NX, NZ, Params: ParamSet>,
{
    fn symbolic(&self) -> &'static SymbolicFunction {
        self.0.symbolic()
    }

    fn fields(&self) -> &'static [(&'static str, usize)] {
        M::Params::fields()
    }

    fn evaluate(
        &self,
        x: &SVector<f64, NX>,
        params: &[f64],
    ) -> Result<(Vec<f64>, Vec<Vec<f64>>), CliError> {
        let o = self.0.observe(x, &build(params)?);
        Ok((o.z.iter().copied().collect(), rows(&o.H)))
    }

    fn default_sigma(&self) -> Option<Vec<f64>> {
        self.0
            .default_variance()
            .map(|v| v.iter().map(|v| v.sqrt()).collect())
    }

    fn update(&self, ekf: &mut Ekf<NX>, sample: &Sample<'_>) -> Result<(f64, bool), CliError> {
        let params = build(sample.params)?;
        let mut z = vector::<NZ>(sample.z)?;
        if let Some(i) = sample.angle.filter(|&i| i < NZ) {
            let zhat = self.0.value(ekf.state(), &params);
            z[i] = near(z[i], zhat[i]);
        }
        let R = SMatrix::<f64, NZ, NZ>::from_diagonal(&vector::<NZ>(sample.sigma)?.map(|s| s * s));
        match sample.gate {
            None => {
                let nu = ekf.update(&self.0, &z, &params, &R)?;
                Ok((nu.nis, false))
            }
            Some(g) => match ekf
                .fuse(&self.0, &z, &params, &Update::with_r(&R).gate(*g))?
                .into_gated()
            {
                Gated::Accepted(nu) => Ok((nu.nis, false)),
                Gated::Rejected { innovation, .. } => Ok((innovation.nis, true)),
            },
        }
    }
}

// ---------------------------------------------------------------------------------------------
// The program for a binary crate's own models.

/// The commands for a binary crate's own models.
#[derive(Debug, Parser)]
#[command(version, about = "State estimation over this program's own models.", long_about = None)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// The models, with their states, inputs and measurements.
    List(crate::list::ListArgs),
    /// A model's states, inputs, equations and symbolic Jacobians (F, G, each H).
    Explain(crate::explain::ExplainArgs),
    /// Truth and noisy sensor data of a model as CSV (a model with a simulator).
    Simulate(crate::simulate::SimulateArgs),
    /// Runs a model's filter over a CSV log.
    Run(crate::run::RunArgs),
}

/// The command-line program over `models`: `list`, `explain`, `simulate`, `run` (with
/// `--plot`), parsed from the process's arguments; the exit code is 0 on success, 1 on a
/// failure at run time (including bad input data), 2 on bad usage.
///
/// ```ignore
/// fn main() -> std::process::ExitCode {
///     estimator_cli::main(&[estimator_cli::entry!(my_model)])
/// }
/// ```
pub fn main(models: &[Entry]) -> ExitCode {
    run_with(models, std::env::args_os())
}

/// [`main`] with the arguments given (the first is the program's name).
pub fn run_with<I, T>(models: &[Entry], args: I) -> ExitCode
where
    I: IntoIterator<Item = T>,
    T: Into<std::ffi::OsString> + Clone,
{
    let cli = match Cli::try_parse_from(args) {
        Ok(c) => c,
        Err(e) => {
            let _ = e.print();
            return ExitCode::from(if e.use_stderr() { 2 } else { 0 });
        }
    };
    let result = match cli.command {
        Command::List(a) => crate::list::list(models, &a),
        Command::Explain(a) => crate::explain::explain(models, &a),
        Command::Simulate(a) => crate::simulate::simulate(models, &a),
        Command::Run(a) => crate::run::run(models, &a),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(e.exit_code())
        }
    }
}

/// The model named `name` among `models`, or a usage error listing the known names.
pub fn find<'a>(models: &'a [Entry], name: &str) -> Result<&'a dyn Model, CliError> {
    match models.iter().find(|m| m.info().name == name) {
        Some(m) => Ok(m.model()),
        None => {
            let names: Vec<&str> = models.iter().map(|m| m.info().name).collect();
            Err(CliError::Usage(format!(
                "unknown model `{name}`; the models are: {}",
                names.join(", ")
            )))
        }
    }
}
