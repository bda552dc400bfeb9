//! A `#[model]` module as one value, for generic code over any model (the command-line program
//! `estimator-cli` is one): [`ModelSpec`] names the process, the state and input components and
//! the symbolic forms, and hands each measurement to a [`MeasurementVisitor`]; [`ParamSet`]
//! builds a model function's runtime parameters from plain numbers.
//!
//! `#[model]` implements [`ModelSpec`] for the unit struct `Model` it adds to a module with a
//! process, and [`ParamSet`] for every `…Params` struct.
//!
//! # Example
//!
//! ```
//! use estimator_core::model;
//! use estimator_core::spec::{MeasurementVisitor, ModelSpec, ParamSet};
//! use estimator_core::Measurement;
//!
//! #[model]
//! pub mod cart {
//!     pub struct State {
//!         pub p: f64,
//!         pub v: f64,
//!     }
//!     #[process]
//!     pub fn step(x: &State, dt: f64) -> State {
//!         State { p: x.p + x.v * dt, v: x.v }
//!     }
//!     #[measurement(std = 0.5)]
//!     pub fn position(x: &State) -> f64 {
//!         x.p
//!     }
//! }
//!
//! struct Names(Vec<&'static str>);
//! impl MeasurementVisitor<2> for Names {
//!     fn visit<M, const NZ: usize>(&mut self, m: M)
//!     where
//!         M: Measurement<2, NZ, Params: ParamSet> + 'static,
//!     {
//!         self.0.push(m.symbolic().name);
//!     }
//! }
//! let mut names = Names(Vec::new());
//! cart::Model::measurements(&mut names);
//! assert_eq!(names.0, ["position"]);
//! assert_eq!(<cart::Model as ModelSpec<2, 0>>::STATE_NAMES, ["p", "v"]);
//! assert_eq!(cart::StepParams::FIELDS, [("dt", 1)]);
//! assert_eq!(cart::StepParams::from_values(&[0.1]), Some(cart::StepParams { dt: 0.1 }));
//! ```

use nalgebra::{SMatrix, SVector};

use crate::model::{Measurement, Process};
use crate::symbolic::SymbolicFunction;

/// A model of `NX` states and `NU` inputs: its process, names, units and measurements.
pub trait ModelSpec<const NX: usize, const NU: usize> {
    /// The process model.
    type Process: Process<NX, NU, Params: ParamSet> + Default + 'static;
    /// The module's name (`crane`).
    const NAME: &'static str;
    /// The state components, flattened.
    const STATE_NAMES: &'static [&'static str];
    /// The unit of each state component (empty where none is declared).
    const STATE_UNITS: &'static [&'static str];
    /// The input components, flattened (none without an input).
    const INPUT_NAMES: &'static [&'static str];
    /// The unit of each input component.
    const INPUT_UNITS: &'static [&'static str];
    /// The symbolic form of every function: the process first, then the measurements.
    const SYMBOLIC: &'static [&'static SymbolicFunction];
    /// For a model whose state holds rotations, how to keep its nominal state in plain numbers
    /// (`None`, the default, for a vector state). Then the process and measurements are the
    /// error-state forms about the nominal state and input (their parameters `x` and `u`), NX
    /// is the size of the error, and a filter injects each correction into the nominal state
    /// and resets the error, as [`Eskf`](crate::eskf::Eskf) (the module's typed `Filter`) does.
    fn nominal() -> Option<Nominal<NX>> {
        None
    }
    /// Hands every measurement to `visitor`, in the module's order.
    fn measurements<V: MeasurementVisitor<NX>>(visitor: &mut V);
}

/// The nominal state of a model whose state holds rotations, for generic code that keeps it
/// as numbers (the command-line program does): its stored form, each rotation a unit
/// quaternion's w, i, j, k and the rest as declared, and the maps between it and the error δx.
/// `#[model]` gives it as [`ModelSpec::nominal`]. Each function takes stored vectors of
/// `storage_dim` numbers and panics on another length.
#[derive(Debug, Clone, Copy)]
#[allow(clippy::type_complexity)]
pub struct Nominal<const NX: usize> {
    /// Number of stored components.
    pub storage_dim: usize,
    /// Each rotation field: the offset of its three error components (the rotation vector in
    /// the body frame) and of its four stored ones.
    pub rotations: &'static [(usize, usize)],
    /// x̂ ⊕ δx: each rotation q ⊗ Exp(δθ), the rest added.
    pub retract: fn(&[f64], &SVector<f64, NX>) -> Vec<f64>,
    /// `local(x̂, y)` = y ⊖ x̂, the error that takes x̂ to y.
    pub local: fn(&[f64], &[f64]) -> SVector<f64, NX>,
    /// The reset Jacobian at x̂ after injecting δx (P ← J P Jᵀ), if the state has one.
    pub reset_jacobian: fn(&[f64], &SVector<f64, NX>) -> Option<SMatrix<f64, NX, NX>>,
    /// The nominal step `next(x̂, u, params)` = f(x̂, u): `u` the input's components (none
    /// without an input), `params` the values of the process's own parameters in the order of
    /// its `…Params` fields; `None` where they are not as many as it takes.
    pub next: fn(&[f64], &[f64], &[f64]) -> Option<Vec<f64>>,
}

/// Generic code run on each measurement of a [`ModelSpec`].
pub trait MeasurementVisitor<const NX: usize> {
    /// Called once per measurement, in the module's order.
    fn visit<M, const NZ: usize>(&mut self, m: M)
    where
        M: Measurement<NX, NZ, Params: ParamSet> + 'static;
}

/// A model function's runtime parameters, built from numbers.
pub trait ParamSet: Sized {
    /// Each parameter's name and number of components, in argument order.
    const FIELDS: &'static [(&'static str, usize)];
    /// The parameters from the concatenation of their components in
    /// [`fields`](Self::fields) order (a matrix row by row); `None` when `values` has the wrong
    /// length.
    fn from_values(values: &[f64]) -> Option<Self>;
    /// The parameters by name and size, in the order [`from_values`](Self::from_values) takes
    /// them: [`FIELDS`](Self::FIELDS), unless the set is built from others at run time (the
    /// `At` of a model with rotations: `x`, `u`, then the function's own).
    fn fields() -> &'static [(&'static str, usize)] {
        Self::FIELDS
    }
}

impl ParamSet for () {
    const FIELDS: &'static [(&'static str, usize)] = &[];
    fn from_values(values: &[f64]) -> Option<Self> {
        values.is_empty().then_some(())
    }
}

/// A runtime parameter's type: `f64` or a fixed-size nalgebra matrix.
pub trait ParamValue: Sized {
    /// The number of components.
    const LEN: usize;
    /// The value from its components (a matrix row by row); `values` has [`LEN`](Self::LEN).
    fn from_row_slice(values: &[f64]) -> Self;
}

impl ParamValue for () {
    const LEN: usize = 0;
    fn from_row_slice(_: &[f64]) -> Self {}
}

/// A rotation by its components (w, i, j, k), normalised.
impl ParamValue for nalgebra::UnitQuaternion<f64> {
    const LEN: usize = 4;
    fn from_row_slice(values: &[f64]) -> Self {
        crate::rotation::from_storage(values)
    }
}

/// The sum of the components of a parameter list.
const fn total(fields: &[(&str, usize)]) -> usize {
    let (mut k, mut n) = (0, 0);
    while k < fields.len() {
        n += fields[k].1;
        k += 1;
    }
    n
}

/// The parameters of a model function of a state with rotations: the nominal state `x` (its
/// stored components, a rotation as w, i, j, k), the input `u`, then the function's own
/// parameters by their own names ([`ParamSet::fields`]).
impl<X: ParamValue + 'static, U: ParamValue + 'static, P: ParamSet + 'static> ParamSet
    for crate::rotation::At<X, U, P>
{
    const FIELDS: &'static [(&'static str, usize)] =
        &[("x", X::LEN), ("u", U::LEN), ("params", total(P::FIELDS))];
    fn from_values(values: &[f64]) -> Option<Self> {
        let (nx, nu) = (X::LEN, U::LEN);
        if values.len() != nx + nu + total(P::fields()) {
            return None;
        }
        Some(Self {
            x: X::from_row_slice(&values[..nx]),
            u: U::from_row_slice(&values[nx..nx + nu]),
            params: P::from_values(&values[nx + nu..])?,
        })
    }
    fn fields() -> &'static [(&'static str, usize)] {
        use std::any::TypeId;
        use std::collections::HashMap;
        use std::sync::{Mutex, OnceLock};
        type Lists = HashMap<TypeId, &'static [(&'static str, usize)]>;
        static LISTS: OnceLock<Mutex<Lists>> = OnceLock::new();
        let lists = LISTS.get_or_init(|| Mutex::new(HashMap::new()));
        let mut lists = lists.lock().unwrap_or_else(|e| e.into_inner());
        lists.entry(TypeId::of::<Self>()).or_insert_with(|| {
            let mut v = vec![("x", X::LEN)];
            if U::LEN > 0 {
                v.push(("u", U::LEN));
            }
            v.extend_from_slice(P::fields());
            // Built once per parameter type and kept for the program's life.
            Box::leak(v.into_boxed_slice())
        })
    }
}

impl ParamValue for f64 {
    const LEN: usize = 1;
    fn from_row_slice(values: &[f64]) -> Self {
        values[0]
    }
}

impl<const R: usize, const C: usize> ParamValue for SMatrix<f64, R, C> {
    const LEN: usize = R * C;
    fn from_row_slice(values: &[f64]) -> Self {
        SMatrix::<f64, R, C>::from_row_slice(values)
    }
}
