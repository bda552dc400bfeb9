//! A measurement, type-erased over its dimension: what the filter and `explain` of an entry
//! need of each `#[measurement]` of a module.

use estimator_core::nalgebra::{SMatrix, SVector};
use estimator_core::spec::{MeasurementVisitor, ModelSpec, ParamSet};
use estimator_core::symbolic::SymbolicFunction;
use estimator_core::{Ekf, Gate, Gated, Measurement, Update};

use super::explain::build;
use crate::registry::{rows, vector};

use crate::CliError;

/// A measurement function behind a trait object of the state dimension alone; its parameters
/// are given as the values of [`ParamSet::fields`] in order.
pub(super) trait DynSensor<const NX: usize> {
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
pub(super) struct Sample<'a> {
    /// The reading.
    pub(super) z: &'a [f64],
    /// The measurement's runtime parameters, flattened in the order of its fields.
    pub(super) params: &'a [f64],
    /// R = diag(σ²).
    pub(super) sigma: &'a [f64],
    /// The gate, if any.
    pub(super) gate: Option<&'a Gate>,
}

/// A generated measurement model.
pub(super) struct Sensor<M, const NX: usize, const NZ: usize>(M);

/// Collects a module's measurements.
pub(super) struct Collect<const NX: usize>(Vec<Box<dyn DynSensor<NX>>>);

impl<const NX: usize> MeasurementVisitor<NX> for Collect<NX> {
    fn visit<M, const NZ: usize>(&mut self, m: M)
    where
        M: Measurement<NX, NZ, Params: ParamSet> + 'static,
    {
        self.0.push(Box::new(Sensor::<M, NX, NZ>(m)));
    }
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
        // An angle the model declares has its innovation wrapped by the filter.
        let z = vector::<NZ>(sample.z)?;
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

/// The measurements of the `#[model]` module `S`: those named in `functions`, in that order,
/// or every one in the module's order.
pub(super) fn sensors_of<S, const NX: usize, const NU: usize>(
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
