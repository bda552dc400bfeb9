//! Emission: the generated items appended to the user's module. One file per generated item:
//! [`layout`] (struct layouts), [`function`] (value and Jacobians), [`covariance`] (structured
//! covariance products), [`symbolic`] (the symbolic data), [`filter`] (the typed filter),
//! [`spec`] (the model as one value for generic code), [`rotation`] (the process and
//! measurements of a state with rotations, as the error-state model at a nominal point).

pub mod covariance;
pub mod filter;
pub mod function;
pub mod layout;
mod rotation;
pub mod spec;
pub mod symbolic;

use proc_macro2::TokenStream;
use quote::quote;
use syn::Expr;

use crate::check::{params_ident, type_ident, Checked};
use crate::model::{FnKind, NoiseSpec, Struct};
use crate::passes::Lowered;

pub(crate) fn na() -> TokenStream {
    quote!(::estimator_core::__private::nalgebra)
}

/// Variances (σ²) for the components of a struct's fields, from a per-field declaration.
pub(crate) fn variances(
    s: &Struct,
    pick: impl Fn(&crate::model::Field) -> Option<&NoiseSpec>,
) -> Vec<TokenStream> {
    let mut out = Vec::new();
    for f in s.leaves.iter().map(|l| &l.field) {
        let n = f.shape.tangent_len();
        match pick(f) {
            None => out.extend((0..n).map(|_| quote!(0.0f64))),
            Some(spec) => {
                for k in 0..n {
                    let e: &Expr = if spec.stds.len() == 1 {
                        &spec.stds[0]
                    } else {
                        &spec.stds[k]
                    };
                    out.push(quote!({ let __s: f64 = #e; __s * __s }));
                }
            }
        }
    }
    out
}

pub(crate) fn params_struct(l: &Lowered) -> (TokenStream, TokenStream) {
    if l.params.is_empty() {
        return (TokenStream::new(), quote!(()));
    }
    let name = params_ident(&l.func);
    let fname = l.func.ident.to_string();
    let doc =
        format!("Runtime parameters of the model function [`{fname}`], in its argument order.");
    let fields = l.params.iter().map(|p| {
        let id = &p.ident;
        let ty = &p.ty;
        let d = format!("Argument `{id}` of `{fname}`.");
        quote!(#[doc = #d] pub #id: #ty,)
    });
    (
        quote! {
            #[doc = #doc]
            #[derive(Debug, Clone, Copy, PartialEq)]
            pub struct #name { #(#fields)* }
        },
        quote!(#name),
    )
}

/// The parameter struct, the unit struct with its documentation and its `SYMBOLIC` constant.
pub(crate) fn model_type(l: &Lowered, doc: &str, what: &str) -> TokenStream {
    let ty = type_ident(&l.func);
    let (pstruct, _) = params_struct(l);
    let symbolic = symbolic::symbolic(l);
    let sdoc = format!("The symbolic {what}.");
    quote! {
        #pstruct

        #[doc = #doc]
        #[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
        pub struct #ty;

        impl #ty {
            #[doc = #sdoc]
            pub const SYMBOLIC: ::estimator_core::__private::SymbolicFunction = #symbolic;
        }
    }
}

/// The output operands, the `let`s for the value alone, and the `let`s for value and Jacobians.
pub(crate) fn bodies(l: &Lowered) -> (Vec<TokenStream>, TokenStream, TokenStream) {
    let outs = l
        .outputs
        .iter()
        .map(|&o| function::operand(&l.g, o))
        .collect();
    let value_lets = function::lets(l, &l.outputs);
    let mut roots = l.outputs.clone();
    roots.extend(function::jacobian_roots(l));
    (outs, value_lets, function::lets(l, &roots))
}

fn process_impl(c: &Checked<'_>, l: &Lowered) -> TokenStream {
    if l.rotation {
        return rotation::process_impl(c, l);
    }
    let na = na();
    let (nx, nu) = (l.nx, l.nu);
    let ty = type_ident(&l.func);
    let (_, pty) = params_struct(l);
    let name = l.func.ident.to_string();
    let (outs, value_lets, all_lets) = bodies(l);
    let fill_f = function::fill(l, 0, &quote!(__F));
    let fill_g = function::fill(l, 1, &quote!(__G));
    let propagate = covariance::propagate(l);
    let input_noise = covariance::input_noise(l);
    // The step length is the argument with the `dt` role (`#[dt]`, or the one named `dt`).
    let dt = l
        .func
        .dt
        .as_ref()
        .filter(|dt| l.params.iter().any(|p| p.ident == **dt));
    let step = match dt {
        Some(dt) => quote!(Some(__params.#dt)),
        None => quote!(None),
    };
    // A process whose only parameter is the step length builds its parameters from it.
    let for_step = match (dt, l.params.len()) {
        (Some(dt), 1) => {
            let (_, pty) = params_struct(l);
            quote! {
                fn params_for_step(&self, __dt: f64) -> Option<Self::Params> {
                    Some(#pty { #dt: __dt })
                }
            }
        }
        _ => TokenStream::new(),
    };
    let input_var = match c.input {
        Some(s) => variances(s, |f| f.noise.as_ref()),
        None => Vec::new(),
    };
    let rw = variances(c.state, |f| f.random_walk.as_ref());
    let angles = angles_fn(&c.state.angle_components());
    let doc = format!(
        "The process model [`{name}`]: x' = f(x, u), F = ∂f/∂x ({nx}×{nx}) and G = ∂f/∂u ({nx}×{nu}), generated by `#[model]`."
    );
    let header = model_type(l, &doc, "value, F and G");
    quote! {
        #header

        #[automatically_derived]
        #[allow(unused_variables, non_snake_case, clippy::all, clippy::pedantic)]
        impl ::estimator_core::__private::Process<#nx, #nu> for #ty {
            type Params = #pty;
            const NAME: &'static str = #name;

            #[inline]
            fn value(
                &self,
                __x: &#na::SVector<f64, #nx>,
                __u: &#na::SVector<f64, #nu>,
                __params: &Self::Params,
            ) -> #na::SVector<f64, #nx> {
                #value_lets
                #na::SVector::<f64, #nx>::from_column_slice(&[#(#outs),*])
            }

            #[inline]
            fn transition(
                &self,
                __x: &#na::SVector<f64, #nx>,
                __u: &#na::SVector<f64, #nu>,
                __params: &Self::Params,
            ) -> ::estimator_core::__private::Transition<#nx, #nu> {
                #all_lets
                let mut __F = #na::SMatrix::<f64, #nx, #nx>::zeros();
                #fill_f
                let mut __G = #na::SMatrix::<f64, #nx, #nu>::zeros();
                #fill_g
                ::estimator_core::__private::Transition {
                    x: #na::SVector::<f64, #nx>::from_column_slice(&[#(#outs),*]),
                    F: __F,
                    G: __G,
                }
            }

            #[inline]
            #propagate

            #[inline]
            #input_noise

            #angles

            fn step_length(&self, __params: &Self::Params) -> Option<f64> {
                #step
            }

            #for_step

            fn default_noise(&self) -> ::estimator_core::__private::ProcessNoise<#nx, #nu> {
                ::estimator_core::__private::ProcessNoise {
                    input_variance: #na::SVector::<f64, #nu>::from_column_slice(&[#(#input_var),*]),
                    random_walk: #na::SVector::<f64, #nx>::from_column_slice(&[#(#rw),*]),
                }
            }

            fn symbolic(&self) -> &'static ::estimator_core::__private::SymbolicFunction {
                &Self::SYMBOLIC
            }
        }
    }
}

/// `fn angles` of a Process or Measurement impl for the components marked as angles, or
/// nothing (the trait's default, none).
pub(crate) fn angles_fn(angles: &[usize]) -> TokenStream {
    if angles.is_empty() {
        return TokenStream::new();
    }
    quote! {
        fn angles(&self) -> &'static [usize] {
            &[#(#angles),*]
        }
    }
}

fn measurement_impl(c: &Checked<'_>, l: &Lowered) -> TokenStream {
    if l.rotation {
        return rotation::measurement_impl(c, l);
    }
    let na = na();
    let nx = l.nx;
    let nz = l.outputs.len();
    let ty = type_ident(&l.func);
    let (_, pty) = params_struct(l);
    let name = l.func.ident.to_string();
    let (outs, value_lets, all_lets) = bodies(l);
    let fill_h = function::fill(l, 0, &quote!(__H));
    let products = covariance::measurement_products(l);
    let variance = match &l.func.noise {
        None => quote!(None),
        Some(spec) => {
            let v: Vec<TokenStream> = (0..nz)
                .map(|k| {
                    let e = if spec.stds.len() == 1 {
                        &spec.stds[0]
                    } else {
                        &spec.stds[k]
                    };
                    quote!({ let __s: f64 = #e; __s * __s })
                })
                .collect();
            quote!(Some(#na::SVector::<f64, #nz>::from_column_slice(&[#(#v),*])))
        }
    };
    let angles: Vec<usize> = if l.func.angle {
        (0..nz).collect()
    } else if let crate::model::Ty::Struct(n) = &l.func.ret {
        c.model
            .struct_named(n)
            .map(|s| s.angle_components())
            .unwrap_or_default()
    } else {
        Vec::new()
    };
    let angles = angles_fn(&angles);
    let doc = format!(
        "The measurement model [`{name}`]: z = h(x) ({nz} components) and H = ∂h/∂x ({nz}×{nx}), generated by `#[model]`."
    );
    let header = model_type(l, &doc, "value and H");
    quote! {
        #header

        #[automatically_derived]
        #[allow(unused_variables, non_snake_case, clippy::all, clippy::pedantic)]
        impl ::estimator_core::__private::Measurement<#nx, #nz> for #ty {
            type Params = #pty;
            const NAME: &'static str = #name;

            #[inline]
            fn value(&self, __x: &#na::SVector<f64, #nx>, __params: &Self::Params) -> #na::SVector<f64, #nz> {
                #value_lets
                #na::SVector::<f64, #nz>::from_column_slice(&[#(#outs),*])
            }

            #[inline]
            fn observe(
                &self,
                __x: &#na::SVector<f64, #nx>,
                __params: &Self::Params,
            ) -> ::estimator_core::__private::Observation<#nx, #nz> {
                #all_lets
                let mut __H = #na::SMatrix::<f64, #nz, #nx>::zeros();
                #fill_h
                ::estimator_core::__private::Observation {
                    z: #na::SVector::<f64, #nz>::from_column_slice(&[#(#outs),*]),
                    H: __H,
                }
            }

            #[inline]
            #products

            fn default_variance(&self) -> Option<#na::SVector<f64, #nz>> {
                #variance
            }

            #angles

            fn symbolic(&self) -> &'static ::estimator_core::__private::SymbolicFunction {
                &Self::SYMBOLIC
            }
        }
    }
}

/// Every generated item of a checked, compiled model.
pub fn items(c: &Checked<'_>, lowered: &[Lowered]) -> TokenStream {
    let mut out = TokenStream::new();
    let mut structs: Vec<&Struct> = vec![c.state];
    if let Some(i) = c.input {
        structs.push(i);
    }
    // Measurement values and parameter structs, then the structs these embed.
    let named = lowered.iter().flat_map(|l| {
        let ret = std::iter::once(&l.func.ret);
        ret.chain(
            l.func
                .args
                .iter()
                .skip(crate::check::first_param(&l.func))
                .map(|a| &a.ty),
        )
    });
    for ty in named {
        if let crate::model::Ty::Struct(n) = ty {
            if let Some(s) = c.model.struct_named(n) {
                if !structs.iter().any(|x| x.ident == s.ident) {
                    structs.push(s);
                }
            }
        }
    }
    let mut k = 0;
    while k < structs.len() {
        for f in &structs[k].fields {
            if let Some(s) = f.embed.as_deref().and_then(|n| c.model.struct_named(n)) {
                if !structs.iter().any(|x| x.ident == s.ident) {
                    structs.push(s);
                }
            }
        }
        k += 1;
    }
    // Another model's struct has its layout from its own model.
    for s in structs.into_iter().filter(|s| s.origin.is_none()) {
        out.extend(layout::layout(s));
    }
    let mut all = Vec::new();
    for l in lowered {
        let ty = type_ident(&l.func);
        all.push(quote!(&#ty::SYMBOLIC));
        out.extend(match l.func.kind {
            FnKind::Process => process_impl(c, l),
            _ => measurement_impl(c, l),
        });
    }
    // A state with rotations is filtered as its nominal state and the error (an `Eskf`).
    if c.state.has_rotation() {
        out.extend(rotation::filter(c, lowered));
    } else {
        out.extend(filter::filter(c, lowered));
    }
    out.extend(spec::spec(c, lowered));
    // The generated code evaluates the user's functions symbolically and never calls them; a
    // reference here makes them (and the helpers and consts they use) live, so a model in a
    // binary crate compiles without dead-code warnings.
    let used = lowered.iter().map(|l| &l.func.ident);
    out.extend(quote! {
        const _: () = { #(let _ = #used;)* };
    });
    out.extend(quote! {
        /// The symbolic form of every model function: the process first, then the measurements.
        pub const SYMBOLIC: &[&::estimator_core::__private::SymbolicFunction] = &[#(#all),*];
    });
    out
}
