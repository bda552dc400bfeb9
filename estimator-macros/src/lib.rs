//! The `#[model]` procedural macro of estimator.
//!
//! This crate is a shell around a plain generator so that every stage is unit-tested without
//! macro expansion: [`model`] (syn → model), [`check`] (cross-cutting checks), [`ir`] (the
//! hash-consed expression arena), [`passes`] (lower, diff, simplify, the tangent contraction of rotations, cse) and [`emit`];
//! [`share`] carries helpers from one model to another; [`diag`] holds what they all report
//! errors with. The modules depend one way: `diag` ← `share` ← `model` ← `check` ← `passes` ←
//! `emit` ← `expand` (and `ir` below `passes`).
//! Users depend on `estimator-core`, which re-exports the macro with its documentation.
//! (The links above are to private modules: `cargo doc --document-private-items` shows them.)
#![allow(rustdoc::private_intra_doc_links)]

mod check;
mod diag;
mod emit;
mod expand;
mod ir;
mod model;
mod passes;
mod share;

use proc_macro::TokenStream;

/// Turn a module declaring a state-estimation model into a model with symbolic Jacobians and
/// generated filter code. See the `estimator-core` documentation for the model language.
///
/// # Models that compose
///
/// A model can use the structs, functions and consts of another `#[model]` module, in this
/// crate or another one, with a `use` marked `#[helpers]` inside the module:
///
/// ```ignore
/// #[model]
/// pub mod lever_arm {
///     #[helpers]
///     pub use crate::strapdown::error_state::{Input, StepNominal};
///     #[helpers]
///     use crate::strapdown::error_state::{step as ins_step, State as Ins15};
///     // or everything: `#[helpers] use crate::strapdown::error_state::*;`
///
///     pub struct State {
///         #[flatten]
///         pub ins: Ins15,
///         #[random_walk(std = 1e-5)]
///         pub dl: Vector3<f64>,
///     }
///
///     #[process]
///     pub fn step(x: &State, u: &Input, dt: f64, n: &StepNominal) -> State {
///         State { ins: ins_step(&x.ins, u, dt, n), dl: x.dl }
///     }
///     // … the measurements
/// }
/// ```
///
/// The path is resolved inside the module, like any `use` there, and the `use` stays an ordinary
/// `use` for the compiler. An imported function (a helper, or the other model's process or a
/// measurement) is inlined as if it were written in the module, but its body sees the names of
/// its own model. An imported struct can be this model's state or input as it is, a struct of
/// parameters, or embedded in a struct with `#[flatten]`: its components come first at that
/// place, under their own names (with offset constants of those names), units, angles and
/// random walks. A runtime parameter may be a struct of f64 and fixed-size nalgebra fields
/// (`n: &StepNominal` above), given field by field to the generated parameter set. What the
/// imported model imports itself comes along: its step may call a helper of a third model, its
/// state may embed a third model's, and the names it binds can be imported from it (each
/// model once, however it is reached). A name both imported by name and defined in the module is an error at the
/// definition; a glob import is shadowed by the module's own items, as in Rust.
#[proc_macro_attribute]
pub fn model(attr: TokenStream, item: TokenStream) -> TokenStream {
    let attr = proc_macro2::TokenStream::from(attr);
    let item = proc_macro2::TokenStream::from(item);
    let fallback = item.clone();
    guard(fallback, move || expand::expand(attr, item))
}

/// The second stage of `#[model]` for a module with `#[helpers] use`s: called back by the
/// helper macros of the models it imports. Not a public API.
#[doc(hidden)]
#[proc_macro]
pub fn __model_with_helpers(input: TokenStream) -> TokenStream {
    let input = proc_macro2::TokenStream::from(input);
    guard(proc_macro2::TokenStream::new(), move || {
        expand::callback(input)
    })
}

/// Run an expansion; a bug of ours reaches the user as a compile error, never as a panic.
fn guard(
    fallback: proc_macro2::TokenStream,
    run: impl FnOnce() -> proc_macro2::TokenStream + std::panic::UnwindSafe,
) -> TokenStream {
    match std::panic::catch_unwind(run) {
        Ok(ts) => ts.into(),
        Err(cause) => {
            let what = cause
                .downcast_ref::<&str>()
                .map(|s| (*s).to_owned())
                .or_else(|| cause.downcast_ref::<String>().cloned())
                .unwrap_or_default();
            let msg = format!("internal error in #[model]: {what}; please report this model");
            quote::quote!(::core::compile_error!(#msg); #fallback).into()
        }
    }
}
