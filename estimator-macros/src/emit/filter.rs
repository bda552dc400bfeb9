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

/// The update methods of the typed `Filter` of a model whose process is `process`, for each of
/// its measurements: `fuse_<m>` with every choice of the step kernel, `update_<m>_with` with an
/// R, and `update_<m>` with the declared noise where the measurement declares one. `fuse_doc`
/// documents `fuse_<m>` from the measurement's name, `prior` is how the docs write the
/// estimate h is evaluated at, and `fuse(type, z, params, update)` is the call into the
/// generic filter underneath (`params` a reference to the measurement's params struct,
/// `update` one to an `Update`).
pub(crate) fn update_methods(
    lowered: &[Lowered],
    process: &syn::Ident,
    fuse_doc: impl Fn(&str) -> String,
    prior: &str,
    fuse: impl Fn(&syn::Ident, &TokenStream, &TokenStream, &TokenStream) -> TokenStream,
) -> Vec<TokenStream> {
    let (na, core) = (super::na(), quote!(::estimator_core::__private));
    let mut updates = Vec::new();
    for l in lowered.iter().filter(|l| &l.func.ident != process) {
        let nz = l.outputs.len();
        let fname = l.func.ident.to_string();
        let ty = type_ident(&l.func);
        let (zty, zvec) = measurement_z(l, &na, nz);
        let (margs, mexpr) = params(l, &["z", "R", "update", "self"]);
        // One method: its name, doc, the arguments after z, what it returns and its body.
        let method = |name: syn::Ident, doc: String, args: TokenStream, ret, body| {
            quote! {
                #[doc = #doc]
                #[allow(non_snake_case, clippy::too_many_arguments)]
                pub fn #name(
                    &mut self,
                    z: #zty,
                    #args
                ) -> ::core::result::Result<#ret, #core::Error> {
                    #body
                }
            }
        };
        let innovation = quote!(#core::Innovation<#nz>);
        updates.push(method(
            format_ident!("fuse_{}", l.func.ident),
            fuse_doc(&fname),
            quote!(#(#margs,)* update: &#core::Update<'_, #nz>,),
            quote!(#core::UpdateReport<#nz>),
            fuse(&ty, &zvec, &mexpr, &quote!(update)),
        ));
        let call = fuse(&ty, &zvec, &mexpr, &quote!(&update));
        updates.push(method(
            format_ident!("update_{}_with", l.func.ident),
            format!(
                "Fuses a measurement z of [`{fname}`] with the measurement noise covariance `R` \
                 ({nz}×{nz}); returns the innovation ν = z − h({prior}), S and the NIS."
            ),
            quote!(R: &#na::SMatrix<f64, #nz, #nz>, #(#margs),*),
            innovation.clone(),
            quote!(let update = #core::Update::with_r(R); Ok(#call?.innovation)),
        ));
        if l.func.noise.is_some() {
            updates.push(method(
                format_ident!("update_{}", l.func.ident),
                format!(
                    "Fuses a measurement z of [`{fname}`] with its declared noise; returns the \
                     innovation ν = z − h({prior}), S and the NIS."
                ),
                quote!(#(#margs),*),
                innovation.clone(),
                quote!(let update = #core::Update::declared(); Ok(#call?.innovation)),
            ));
        }
    }
    updates
}

/// `Filter` and its methods, for a model with process `p`.
pub fn filter(c: &Checked<'_>, lowered: &[Lowered], p: &Lowered) -> TokenStream {
    let na = quote!(::estimator_core::__private::nalgebra);
    let core = quote!(::estimator_core::__private);
    let nx = p.nx;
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
    let updates = update_methods(
        lowered,
        &p.func.ident,
        |fname| {
            format!(
                "Fuses a measurement z of [`{fname}`] with the choices of `update` (its noise: \
                 declared, diagonal or full; the method: Joseph, sequential or iterated; an \
                 optional χ² gate), through the filter's one step kernel; returns what the \
                 update did."
            )
        },
        "x⁻",
        |ty, z, params, update| quote!(self.ekf.fuse(&#ty, &#z, #params, #update)),
    );
    let doc = format!(
        "The extended Kalman filter of this model with its own types, generated by `#[model]`: \
         `predict` takes {input_doc}the runtime parameters of [`{}`], one `update_…` per \
         measurement takes z as the measurement function returns it, and [`Filter::state`] \
         gives a [`{state}`]. The generic [`Ekf`]({core}::Ekf) it wraps is [`Filter::ekf`].",
        p.func.ident,
        core = "::estimator_core"
    );
    let methods = quote! {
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
    };
    shell(
        &Shell {
            doc,
            field: format_ident!("ekf"),
            ty: quote!(#core::Ekf<#nx>),
            new_doc: "A filter at the initial estimate `x0` with covariance `P0`, and the \
                      declared process noise; fails where `x0` is not finite or `P0` not \
                      symmetric positive semi-definite.",
            make: quote!(#core::Ekf::new(x0.to_vector(), *P0)?),
            covariance_doc: "The covariance P.",
            filter_doc: "The generic filter underneath, for what the typed methods do not cover.",
        },
        c,
        p,
        methods,
    )
}

/// What the typed `Filter` of a vector state and that of a state with rotations differ in.
pub(crate) struct Shell {
    /// The doc of `Filter`.
    pub doc: String,
    /// The field holding the generic filter (also the name of its accessor).
    pub field: syn::Ident,
    /// The generic filter's type.
    pub ty: TokenStream,
    /// The doc of `new`.
    pub new_doc: &'static str,
    /// The generic filter from `x0` (the state struct) and `P0`.
    pub make: TokenStream,
    /// The doc of `covariance`.
    pub covariance_doc: &'static str,
    /// The doc of the generic filter's accessor.
    pub filter_doc: &'static str,
}

/// The typed `Filter` of the model `c` with process `p`: the struct (the generic filter and the
/// process noise `predict` uses), `new` from x₀ and P₀ with the declared noise, the `methods`,
/// and what both kinds share: the covariance, the noise and its setter, and the generic filter
/// itself (`field()`, `field_mut()`).
pub(crate) fn shell(s: &Shell, c: &Checked<'_>, p: &Lowered, methods: TokenStream) -> TokenStream {
    let (na, core) = (super::na(), quote!(::estimator_core::__private));
    let Shell {
        doc,
        field,
        ty,
        new_doc,
        make,
        covariance_doc,
        filter_doc,
    } = s;
    let (nx, nu) = (p.nx, p.nu);
    let state = &c.state.ident;
    let step = type_ident(&p.func);
    let field_mut = format_ident!("{field}_mut");
    quote! {
        #[doc = #doc]
        #[derive(Debug, Clone)]
        #[allow(dead_code)]
        pub struct Filter {
            #field: #ty,
            noise: #core::ProcessNoise<#nx, #nu>,
        }

        #[automatically_derived]
        #[allow(dead_code, clippy::all)]
        impl Filter {
            #[doc = #new_doc]
            #[allow(non_snake_case)]
            pub fn new(
                x0: &#state,
                P0: &#na::SMatrix<f64, #nx, #nx>,
            ) -> ::core::result::Result<Self, #core::Error> {
                Ok(Filter {
                    #field: #make,
                    noise: <#step as #core::Process<#nx, #nu>>::default_noise(&#step),
                })
            }

            #methods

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
}
