//! `explain --at` of an entry: the sizes and values of a model's parameters, and its process
//! and measurements evaluated at a point; [`Spec`] gives the same to the error-state models
//! written by hand on a `#[model]` module.

use std::marker::PhantomData;

use estimator_core::spec::{ModelSpec, ParamSet};
use estimator_core::Process;

use super::sensor::{sensors_of, DynSensor};
use crate::registry::{param, rows, vector, Evaluation, Params, Var};
use crate::CliError;

/// The names of `vars`, in order.
pub(super) fn names(vars: &[Var]) -> impl Iterator<Item = &str> {
    vars.iter().map(|v| v.name.as_str())
}

/// The values of `fields` in order, each from `get(name, size)`.
pub(super) fn values(
    fields: &[(&str, usize)],
    mut get: impl FnMut(&str, usize) -> Vec<f64>,
) -> Vec<f64> {
    fields.iter().flat_map(|&(n, len)| get(n, len)).collect()
}

/// A parameter struct from its values.
pub(super) fn build<P: ParamSet>(v: &[f64]) -> Result<P, CliError> {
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
pub(super) fn fields_of<P, const NX: usize, const NU: usize>(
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
pub(super) fn field_len(fields: &[(&str, usize)], name: &str) -> usize {
    fields.iter().find(|f| f.0 == name).map_or(1, |f| f.1)
}

/// `explain --at`: the process at (`x`, `u`) with F and G, then each of `sensors` at `x` with
/// its H, every parameter by name from `params` (zeros where it has none).
pub(super) fn evaluate_at<P, const NX: usize, const NU: usize>(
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
