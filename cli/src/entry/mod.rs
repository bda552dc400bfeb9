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

use estimator_core::nalgebra::SMatrix;
use estimator_core::spec::ModelSpec;
use estimator_core::Process;

use crate::registry::{
    vars, Evaluation, Info, Log, Model, Params, Progress, RunResult, SensorInfo, Sim, SimOptions,
    Var,
};
use crate::tuning::{Tuning, Value};
use crate::CliError;

mod explain;
mod filter;
mod sensor;

use explain::{evaluate_at, field_len, fields_of};
pub(crate) use explain::{explain_by_spec, Spec};
use filter::stored;
use sensor::{sensors_of, DynSensor};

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

/// How a measurement appears on the command line: its CSV columns and its σ. (An angle is
/// declared in the model, `#[measurement(angle)]` or `angle = [i, …]`; the filter wraps its
/// innovation.)
#[derive(Debug, Clone, PartialEq)]
pub struct SensorSpec {
    function: &'static str,
    columns: Option<Vec<Var>>,
    sigma: Option<Vec<f64>>,
}

impl SensorSpec {
    /// The measurement function `function` (its name in the module, `range`).
    pub fn new(function: &'static str) -> SensorSpec {
        SensorSpec {
            function,
            columns: None,
            sigma: None,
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

    /// How one measurement appears (its columns and σ).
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

    fn point_params(&self) -> Vec<&'static str> {
        let nominal = S::nominal().is_some();
        let mut p = self.info.params();
        p.retain(|n| !(nominal && (*n == "x" || *n == "u")));
        p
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
        self.run_log(log, tuning, progress)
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
