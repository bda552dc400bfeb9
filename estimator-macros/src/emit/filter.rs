//! The typed filter of a model: `Filter`, an [`Ekf`](estimator_core::Ekf) that takes and gives
//! the model's own types. `predict` takes the input struct and the process's runtime parameters
//! as arguments, with the declared noise unless replaced; one `update_<measurement>` per
//! `#[measurement]` takes z as the function returns it (an `f64`, a struct of the module or a
//! nalgebra matrix) with the declared R, `update_<measurement>_with` takes an R, and
//! `fuse_<measurement>` takes every choice of the step kernel (noise, method, gate);
//! `state()` and `sigma()` give the state struct (the estimate, and the σ of each component in
//! the same shape).

use proc_macro2::TokenStream;
use quote::{format_ident, quote};

use crate::check::{params_ident, type_ident, Checked};
use crate::model::{Shape, Ty};
use crate::passes::{Lowered, Param};

/// The argument list and the params-struct expression of a model function's runtime
/// parameters; names in `taken` (the filter's own arguments) are prefixed.
pub(crate) fn params(l: &Lowered, taken: &[&str]) -> (Vec<TokenStream>, TokenStream) {
    if l.params.is_empty() {
        return (Vec::new(), quote!(&()));
    }
    let name = params_ident(&l.func);
    let arg = |p: &Param| {
        let id = &p.ident;
        if taken.contains(&id.to_string().as_str()) {
            format_ident!("param_{}", id)
        } else {
            id.clone()
        }
    };
    let args = l
        .params
        .iter()
        .map(|p| {
            let a = arg(p);
            let ty = &p.ty;
            quote!(#a: #ty)
        })
        .collect();
    let fields = l.params.iter().map(|p| {
        let (id, a) = (&p.ident, arg(p));
        quote!(#id: #a)
    });
    (args, quote!(&#name { #(#fields),* }))
}

/// The type of z as a measurement function returns it, and the expression of z as a vector.
pub(crate) fn measurement_z(
    l: &Lowered,
    na: &TokenStream,
    nz: usize,
) -> (TokenStream, TokenStream) {
    match &l.func.ret {
        Ty::Shape(Shape::Scalar) => (quote!(f64), quote!(#na::SVector::<f64, 1>::new(z))),
        Ty::Shape(Shape::Matrix(..)) | Ty::Shape(Shape::Rotation) => {
            let (r, c) = match l.func.ret {
                Ty::Shape(Shape::Matrix(r, c)) => (r, c),
                _ => (nz, 1),
            };
            (
                quote!(&#na::SMatrix<f64, #r, #c>),
                quote!(#na::SVector::<f64, #nz>::from_column_slice(z.as_slice())),
            )
        }
        Ty::Struct(s) => {
            let s = format_ident!("{}", s);
            (quote!(&#s), quote!(z.to_vector()))
        }
    }
}

/// `Filter` and its methods, for a model with a process; nothing without one, or where the
/// module defines its own `Filter`.
pub fn filter(c: &Checked<'_>, lowered: &[Lowered]) -> TokenStream {
    let Some(process) = c.process else {
        return TokenStream::new();
    };
    if c.model.item_names.iter().any(|i| i == "Filter") {
        return TokenStream::new();
    }
    let Some(p) = lowered.iter().find(|l| l.func.ident == process.ident) else {
        return TokenStream::new();
    };
    let na = quote!(::estimator_core::__private::nalgebra);
    let core = quote!(::estimator_core::__private);
    let (nx, nu) = (p.nx, p.nu);
    let state = &c.state.ident;
    let step = type_ident(&p.func);
    let (pargs, pexpr) = params(p, &["u", "self"]);
    let (input_arg, input_vec, input_doc) = match c.input {
        Some(i) => {
            let id = &i.ident;
            (
                quote!(u: &#id,),
                quote!(u.to_vector()),
                format!("the input `{id}` and "),
            )
        }
        None => (
            TokenStream::new(),
            quote!(#na::SVector::<f64, 0>::zeros()),
            String::new(),
        ),
    };
    let pnames: Vec<String> = p.params.iter().map(|q| format!("`{}`", q.ident)).collect();
    let predict_doc = format!(
        "Propagates the estimate through [`{}`] with {input_doc}{} and the process noise \
         ([`Filter::noise`]: the declared one unless replaced).",
        p.func.ident,
        if pnames.is_empty() {
            "no runtime parameter".to_string()
        } else {
            format!("its runtime parameters {}", pnames.join(", "))
        }
    );
    let mut updates = Vec::new();
    for l in lowered.iter().filter(|l| l.func.ident != process.ident) {
        let nz = l.outputs.len();
        let fname = l.func.ident.to_string();
        let ty = type_ident(&l.func);
        let (zty, zvec) = measurement_z(l, &na, nz);
        let (margs, mexpr) = params(l, &["z", "R", "update", "self"]);
        let fuse = format_ident!("fuse_{}", l.func.ident);
        let fuse_doc = format!(
            "Fuses a measurement z of [`{fname}`] with the choices of `update` (its noise: \
             declared, diagonal or full; the method: Joseph, sequential or iterated; an optional \
             χ² gate), through the filter's one step kernel; returns what the update did."
        );
        updates.push(quote! {
            #[doc = #fuse_doc]
            #[allow(clippy::too_many_arguments)]
            pub fn #fuse(
                &mut self,
                z: #zty,
                #(#margs,)*
                update: &#core::Update<'_, #nz>,
            ) -> ::core::result::Result<#core::UpdateReport<#nz>, #core::Error> {
                self.ekf.fuse(&#ty, &#zvec, #mexpr, update)
            }
        });
        let with = format_ident!("update_{}_with", l.func.ident);
        let with_doc = format!(
            "Fuses a measurement z of [`{fname}`] with the measurement noise covariance `R` \
             ({nz}×{nz}); returns the innovation ν = z − h(x⁻), S and the NIS."
        );
        updates.push(quote! {
            #[doc = #with_doc]
            #[allow(non_snake_case, clippy::too_many_arguments)]
            pub fn #with(
                &mut self,
                z: #zty,
                R: &#na::SMatrix<f64, #nz, #nz>,
                #(#margs),*
            ) -> ::core::result::Result<#core::Innovation<#nz>, #core::Error> {
                let update = #core::Update::with_r(R);
                Ok(self.ekf.fuse(&#ty, &#zvec, #mexpr, &update)?.innovation)
            }
        });
        if l.func.noise.is_some() {
            let plain = format_ident!("update_{}", l.func.ident);
            let doc = format!(
                "Fuses a measurement z of [`{fname}`] with its declared noise; returns the \
                 innovation ν = z − h(x⁻), S and the NIS."
            );
            updates.push(quote! {
                #[doc = #doc]
                #[allow(clippy::too_many_arguments)]
                pub fn #plain(
                    &mut self,
                    z: #zty,
                    #(#margs),*
                ) -> ::core::result::Result<#core::Innovation<#nz>, #core::Error> {
                    let update = #core::Update::declared();
                    Ok(self.ekf.fuse(&#ty, &#zvec, #mexpr, &update)?.innovation)
                }
            });
        }
    }
    let doc = format!(
        "The extended Kalman filter of this model with its own types, generated by `#[model]`: \
         `predict` takes {input_doc}the runtime parameters of [`{}`], one `update_…` per \
         measurement takes z as the measurement function returns it, and [`Filter::state`] \
         gives a [`{state}`]. The generic [`Ekf`]({core}::Ekf) it wraps is [`Filter::ekf`].",
        p.func.ident,
        core = "::estimator_core"
    );
    let accessors = accessors(
        &format_ident!("ekf"),
        &quote!(#core::Ekf<#nx>),
        "The covariance P.",
        "The generic filter underneath, for what the typed methods do not cover.",
        nx,
        nu,
    );
    quote! {
        #[doc = #doc]
        #[derive(Debug, Clone)]
        #[allow(dead_code)]
        pub struct Filter {
            ekf: #core::Ekf<#nx>,
            noise: #core::ProcessNoise<#nx, #nu>,
        }

        #[automatically_derived]
        #[allow(dead_code, clippy::all)]
        impl Filter {
            /// A filter at the initial estimate `x0` with covariance `P0`, and the declared
            /// process noise; fails where `x0` is not finite or `P0` not symmetric positive
            /// semi-definite.
            #[allow(non_snake_case)]
            pub fn new(
                x0: &#state,
                P0: &#na::SMatrix<f64, #nx, #nx>,
            ) -> ::core::result::Result<Self, #core::Error> {
                Ok(Filter {
                    ekf: #core::Ekf::new(x0.to_vector(), *P0)?,
                    noise: <#step as #core::Process<#nx, #nu>>::default_noise(&#step),
                })
            }

            /// A filter at `x0` whose covariance is diagonal with the σ of each component
            /// given in the state's own shape.
            pub fn with_sigma(
                x0: &#state,
                sigma: &#state,
            ) -> ::core::result::Result<Self, #core::Error> {
                let s = sigma.to_vector();
                Self::new(x0, &#na::SMatrix::<f64, #nx, #nx>::from_diagonal(&s.component_mul(&s)))
            }

            #[doc = #predict_doc]
            pub fn predict(
                &mut self,
                #input_arg
                #(#pargs),*
            ) -> ::core::result::Result<(), #core::Error> {
                self.ekf.predict(&#step, &#input_vec, #pexpr, &self.noise)
            }

            #(#updates)*

            /// The estimate as the state struct.
            pub fn state(&self) -> #state {
                #state::from_vector(self.ekf.state())
            }

            /// The σ of each state component, √diag P, in the state's own shape.
            pub fn sigma(&self) -> #state {
                #state::from_vector(&self.ekf.covariance().diagonal().map(f64::sqrt))
            }

            #accessors
        }
    }
}

/// The methods the typed `Filter` of a vector state and of a state with rotations share: the
/// covariance of the generic filter in field `field` (of type `ty`), the process noise `predict`
/// uses and its setter, and the generic filter itself (`field()`, `field_mut()`).
pub(crate) fn accessors(
    field: &syn::Ident,
    ty: &TokenStream,
    covariance_doc: &str,
    filter_doc: &str,
    nx: usize,
    nu: usize,
) -> TokenStream {
    let (na, core) = (super::na(), quote!(::estimator_core::__private));
    let field_mut = format_ident!("{field}_mut");
    quote! {
        #[doc = #covariance_doc]
        pub fn covariance(&self) -> &#na::SMatrix<f64, #nx, #nx> {
            self.#field.covariance()
        }

        /// The process noise `predict` uses.
        pub fn noise(&self) -> &#core::ProcessNoise<#nx, #nu> {
            &self.noise
        }

        /// Replaces the process noise `predict` uses.
        pub fn set_noise(&mut self, noise: #core::ProcessNoise<#nx, #nu>) {
            self.noise = noise;
        }

        #[doc = #filter_doc]
        pub fn #field(&self) -> &#ty {
            &self.#field
        }

        /// The generic filter underneath, mutably.
        pub fn #field_mut(&mut self) -> &mut #ty {
            &mut self.#field
        }
    }
}
