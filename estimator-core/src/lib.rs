//! estimator: declare a state-estimation model in plain Rust, get symbolic Jacobians and
//! specialised, allocation-free Extended Kalman Filter code at compile time.
//!
//! Users depend on this crate alone: it re-exports the [`macro@model`] attribute macro and
//! nalgebra.
//!
//! # Example
//!
//! ```
//! use estimator_core::model;
//! use estimator_core::nalgebra::{Matrix2, Vector1, Vector2};
//! use estimator_core::{Ekf, Process, Measurement};
//!
//! #[model]
//! pub mod cart {
//!     /// Position and speed.
//!     pub struct State {
//!         pub p: f64,
//!         #[random_walk(std = 0.1)]
//!         pub v: f64,
//!     }
//!
//!     #[process]
//!     pub fn step(x: &State, dt: f64) -> State {
//!         State { p: x.p + x.v * dt, v: x.v }
//!     }
//!
//!     /// A range to a beacon at height `h` above the track.
//!     #[measurement(std = 0.05)]
//!     pub fn range(x: &State, h: f64) -> f64 {
//!         (x.p * x.p + h * h).sqrt()
//!     }
//! }
//!
//! // The user's functions still run as written.
//! let x = cart::State { p: 3.0, v: 1.0 };
//! assert_eq!(cart::range(&x, 4.0), 5.0);
//!
//! // The generated filter code.
//! let mut ekf = Ekf::new(Vector2::new(2.5, 0.0), Matrix2::identity()).unwrap();
//! let noise = cart::Step.default_noise();
//! ekf.predict(&cart::Step, &Default::default(), &cart::StepParams { dt: 0.1 }, &noise).unwrap();
//! let innovation = ekf
//!     .update_default(&cart::Range, &Vector1::new(5.0), &cart::RangeParams { h: 4.0 })
//!     .unwrap();
//! assert!(innovation.nis.is_finite());
//!
//! // The symbolic Jacobians, as data.
//! let H = cart::Range.symbolic().jacobian("H").unwrap();
//! assert_eq!(H.get(0, 0).unwrap().expr.infix, "p/sqrt(p^2 + h^2)");
//! ```
//!
//! # The model language
//!
//! `#[model]` goes on an inline module. Inside it:
//!
//! - **Structs** whose fields are `f64` or fixed-size nalgebra types (`Vector1`…`Vector6`,
//!   `RowVector1`…`6`, `Matrix1`…`Matrix6`, `MatrixRxC`, `SVector<f64, N>`, `SMatrix<f64, R, C>`,
//!   with `N` a literal or a `usize` const of the module). The state is the first argument of
//!   every model function; the input is the second argument of the process. Each struct used gets
//!   `DIM`, `NAMES` (flattened component names, declaration order, matrices column-major), one
//!   offset constant per field (the field name in upper case), `to_vector` and `from_vector`.
//! - **`#[process]`**: `fn step(x: &State, u: &Input, dt: f64, …) -> State`. The input is optional;
//!   the remaining arguments are runtime parameters (f64, fixed-size types or a struct of them).
//!   A parameter named `dt` is the step length.
//! - **`#[measurement]`**: `fn name(x: &State, params…) -> f64 | VectorN<f64> | Struct`. Any
//!   number of them.
//! - **Plain functions**, called from model functions and inlined symbolically, and **consts**.
//! - **Other models**, composed: `#[helpers] use path::to::model::{State as Ins15, step, …};`
//!   brings in another `#[model]`'s structs, process, measurements, helpers and consts.
//!   `#[flatten] pub ins: Ins15` embeds its state (its components, names, offset constants,
//!   units and random walks at that place); an imported struct may also be the state or input
//!   as it is, or a struct of runtime parameters (`n: &StepNominal`, given field by field).
//!   What the imported model imports itself comes along.
//! - **Rotations**: a `UnitQuaternion<f64>` field of the state is an attitude whose error is a
//!   3-vector. Bodies multiply rotations (`q1 * q2`), rotate vectors (`q * v`,
//!   `transform_vector`, `inverse_transform_vector`), take `inverse`, `to_rotation_matrix`,
//!   `.w .i .j .k`, `UnitQuaternion::from_scaled_axis(v)` and `identity()`. The Jacobians come
//!   out in the error (tangent) coordinates — δθ of q = q̂ ⊗ Exp(δθ) — the generated process and
//!   measurements are the error-state model at a nominal point ([`rotation::At`]), the state gets
//!   `retract` (⊕), `local` (⊖) and [`Inject`], [`Eskf`] injects and resets it, and the typed
//!   `Filter` wraps that loop (see [`rotation`]). `#[process(first_order)]` takes F and G to first order in the step length,
//!   F ≈ I + F_c dt, as error-state models on paper do.
//! - **Bodies**: `let` (also `let (a, b) = (…, …);`), blocks, float literals, consts, `+ - * /`
//!   and unary `-` with nalgebra's meaning on scalars, vectors and matrices, field access and
//!   indexing (`x.p`, `x.p[0]`, `x.p.x`, `m[(0, 1)]`), the f64 methods `sin cos tan asin acos
//!   atan atan2 sinh cosh tanh exp ln log10 sqrt cbrt powi powf abs signum hypot recip mul_add
//!   to_radians to_degrees` (also as `f64::sin(x)`), the matrix methods `norm norm_squared dot
//!   cross transpose component_mul scale`, the constructors `new` (row-major arguments, as in
//!   nalgebra), `zeros` and `identity`, and `std::f64::consts`.
//! - Anything else — `if`, `match`, loops, closures, mutation, casts, macros, unknown functions
//!   or methods, shape mismatches — is a compile error at its span saying what to write instead;
//!   all errors of a model are reported together.
//!
//! # Noise
//!
//! - `#[noise(std = σ)]` on an input field: white noise on that input (one σ, or `[σ1, σ2, …]`
//!   per component). With G = ∂f/∂u, its share of Q is G diag(σ²) Gᵀ.
//! - `#[random_walk(std = σ)]` on a state field: a random walk of intensity σ² per second
//!   (σ in units/√s), adding σ² dt to Q's diagonal; the process needs a step length: a
//!   parameter named `dt`, or an `f64` argument of any name marked `#[dt]`.
//! - `#[measurement(std = σ)]`: the measurement's R = diag(σ²).
//!
//! # Roles
//!
//! - `#[unit("m/s")]` on a field: the unit of its components (`UNITS`, shown by the program).
//! - `#[angle]` on a state field or a field of a measurement's struct, or
//!   `#[measurement(angle)]` for every component of z, or `#[measurement(angle = [i, …])]` for
//!   components i, … of z (from 0): angles in radians. Every filter forms
//!   the innovation through [`Measurement::residual`], which wraps them to (−π, π], and the UKF
//!   takes their circular mean ([`Measurement::angles`], [`Process::angles`]); no caller wraps
//!   an angle by hand.
//! - `#[dt]` on an argument of the process: the step length, whatever its name
//!   ([`Process::step_length`]).
//!
//! [`Process::default_noise`] and [`Measurement::default_variance`] return the declared values;
//! every value can be replaced at run time ([`Ekf::predict`] takes a [`ProcessNoise`],
//! [`Ekf::predict_with_q`] a full Q, [`Ekf::update`] a full R). A model that declares no noise
//! takes Q and R at run time.
//!
//! # What is generated
//!
//! For each model function a unit struct named after it in CamelCase (`step` → `Step`) with a
//! `…Params` struct for its runtime parameters (or `()` when it has none), implementing
//! [`Process`] or [`Measurement`]: the value and its Jacobians from one common-subexpression-
//! eliminated expression graph as straight-line code; covariance products that skip structural
//! zeros, do not multiply by structural ones and compute only the upper triangle of symmetric
//! results; and the symbolic Jacobians as data ([`symbolic::SymbolicFunction`], in infix and
//! LaTeX). The module also gets `SYMBOLIC`, the list of all its functions' symbolic forms.
//!
//! Each model struct gets its layout: `DIM`, the component `NAMES`, the `UNITS` of each
//! component (from `#[unit("m/s")]` on a field; empty where none is given), one offset constant
//! per field, and `to_vector` / `from_vector`. A model with a process also gets `Filter`, the
//! extended Kalman filter with the model's own types: `Filter::new(&State, &P0)`,
//! `predict(&Input, dt, …)` with the declared noise unless `set_noise` replaces it, one
//! `update_<measurement>(z, …)` per measurement with a declared σ and
//! `update_<measurement>_with(z, &R, …)` for every one (z as the measurement function returns
//! it), `fuse_<measurement>(z, …, &Update)` with every choice of the step kernel, and
//! `state()` / `sigma()` as the state struct. It also gets `Model`, the module as one value for
//! generic code ([`spec::ModelSpec`]: its process, names, units and measurements), and every
//! `…Params` struct implements [`spec::ParamSet`] (built from plain numbers).
//!
//! A hand-written model implements [`Process::transition`] or [`Measurement::observe`] alone;
//! the other methods have dense defaults.
//!
//! # The runtime
//!
//! Filters and solvers, all working with any generated model, all returning errors as values
//! and leaving their state unchanged on error:
//!
//! | module | what it gives |
//! |---|---|
//! | [`ekf`] | the extended Kalman filter on one step kernel ([`ekf::kernel`], pure (x, P) → (x′, P′)): noise and method (Joseph, sequential, iterated) as values, an optional gate |
//! | [`eskf`] | the closed-loop error-state filter: a nominal state, an EKF on its error, inject and reset |
//! | [`kf`] | the linear Kalman filter with F, G, H given as matrices (pure forms [`Kf::predicted`], [`Kf::updated`]) |
//! | [`lsq`] | batch weighted least squares, Gauss–Newton, sequential least squares |
//! | [`iterated`] | the iterated EKF update, re-linearising about the updated state |
//! | [`ukf`] | the unscented transform and the UKF, from the model's values alone (pure forms [`Ukf::predicted`], [`Ukf::updated`]) |
//! | [`smoother`] | the filters' [`Observer`]s; [`Recording`] and the fixed-interval RTS smoother (extended, unscented, exact) |
//! | [`fusion`] | time-ordered fusion of inputs and measurements from sensors at different rates |
//! | [`gating`] | rejecting measurements whose NIS exceeds a χ² quantile, with a log of rejections |
//! | [`check`] | F, G and H of any model against central differences, worst entries by name |
//! | [`chi2`] | the χ² CDF and quantiles for any dimension and probability |
//! | [`consistency`] | NEES and NIS with their χ² bounds, innovation whiteness, state records |
//! | [`monte_carlo`] | seeded Monte Carlo runs on all cores, identical for any thread count |
//! | [`noise`] | process noise from datasheets (VRW, ARW, Gauss–Markov bias), Van Loan |
//! | [`dynamic`] | dynamic-size least squares and filter on faer, for hundreds of states: [`DynEkf`] holds a [`DynEstimate`], takes a [`DynObserver`] ([`DynRecording`] for the RTS smoother) and fuses with the kernel's [`Method`]s and a [`Gate`] |
//! | [`run_loop`] | one filter run over time-ordered events: predict over each positive step, fuse, record |
//! | [`rotation`] | rotations as state fields: the exponential map, ⊕ and ⊖, the nominal point `At` |
#![allow(non_snake_case)]

extern crate self as estimator_core;

pub mod check;
pub mod chi2;
pub mod consistency;
pub mod dynamic;
pub mod ekf;
pub mod error;
pub mod eskf;
pub mod fusion;
pub mod gating;
pub mod iterated;
pub mod kf;
pub mod lsq;
pub mod model;
pub mod monte_carlo;
pub mod noise;
pub mod rotation;
pub mod run_loop;
pub mod smoother;
pub mod spec;
pub mod symbolic;
pub mod ukf;

pub use dynamic::{dyn_wls, DynEkf, DynEstimate};
pub use ekf::{
    Ekf, Estimate, GaussianEstimate, Innovation, Method, QNoise, RNoise, Update, UpdateReport,
};
pub use error::{Error, Result};
pub use eskf::{Eskf, Inject};
pub use estimator_macros::model;
pub use fusion::Fusion;
pub use gating::{Gate, GateLog, Gated};
pub use iterated::IteratedOptions;
#[allow(deprecated)]
pub use iterated::IteratedUpdate;
pub use kf::Kf;
pub use lsq::{
    gauss_newton, wls, wls_full, GaussNewtonOptions, GaussNewtonSolution, SequentialLs, WlsSolution,
};
pub use model::{wrap_angle, Layout, Measurement, Observation, Process, ProcessNoise, Transition};
pub use monte_carlo::MonteCarlo;
pub use nalgebra;
pub use noise::van_loan;
#[allow(deprecated)]
pub use smoother::Recorder;
pub use smoother::{DynObserver, DynRecording, Observer, Recording};
pub use ukf::{unscented_transform, Ukf, UnscentedParameters};

/// Items used by generated code. Not a public API: names and contents may change at any time.
#[doc(hidden)]
pub mod __private {
    pub use crate::ekf::{Ekf, Innovation, QNoise, Update, UpdateReport};
    pub use crate::error::Error;
    pub use crate::eskf::{Eskf, Inject};
    pub use crate::model::{Layout, Measurement, Observation, Process, ProcessNoise, Transition};
    pub use crate::rotation;
    pub use crate::spec::{MeasurementVisitor, ModelSpec, Nominal, ParamSet, ParamValue};
    pub use crate::symbolic::{Entry, Expr, Jacobian, Kind, Place, RuleUse, SymbolicFunction};
    pub use estimator_macros::__model_with_helpers as model_with_helpers;
    pub use nalgebra;
}
