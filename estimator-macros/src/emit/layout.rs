//! The layout of a model struct: dimension, component names, field offsets, and conversion to
//! and from the flattened vector the filters work on.

use proc_macro2::TokenStream;
use quote::{format_ident, quote};

use crate::model::{Shape, Struct};

/// What both layouts share: the names and units of the components (a rotation's three tangent
/// components where the struct has rotations), the offset constants of its fields and of an
/// embedded struct's fields, and the conversions to and from the stored vector.
struct Components {
    /// Number of components (of the tangent where the struct has rotations).
    n: usize,
    names: Vec<String>,
    units: Vec<String>,
    consts: Vec<TokenStream>,
    /// Statements writing each field into the stored vector `__v`.
    to: Vec<TokenStream>,
    /// Field initialisers reading each field from the stored vector `__v`.
    from: Vec<TokenStream>,
}

impl Components {
    /// The components of `s`, whose offsets are documented as positions in `space`.
    fn of(s: &Struct, space: &str) -> Self {
        let (na, p) = (
            quote!(::estimator_core::__private::nalgebra),
            quote!(::estimator_core::__private),
        );
        let units = s
            .leaves
            .iter()
            .flat_map(|l| {
                std::iter::repeat_n(
                    l.field.unit.clone().unwrap_or_default(),
                    l.field.shape.tangent_len(),
                )
            })
            .collect();
        let upper =
            |id: &syn::Ident| format_ident!("{}", id.to_string().to_uppercase(), span = id.span());
        let (mut consts, mut to, mut from) = (Vec::new(), Vec::new(), Vec::new());
        let (mut offset, mut stored) = (0usize, 0usize);
        for f in &s.fields {
            let (fid, ty) = (&f.ident, &f.ty);
            let cname = upper(fid);
            let doc = format!("Offset of `{fid}` in the {space}.");
            consts.push(quote!(#[doc = #doc] pub const #cname: usize = #offset;));
            let inner: Vec<&crate::model::LeafField> = s
                .leaves
                .iter()
                .filter(|l| f.embed.is_some() && l.path.first() == Some(fid))
                .collect();
            let (len, slen) = if f.embed.is_some() {
                // The embedded struct's own fields keep their names (and get constants here).
                let mut at = offset;
                for l in &inner {
                    let (lid, lname) = (upper(&l.field.ident), &l.field.ident);
                    let doc =
                        format!("Offset of `{lname}` (in the embedded `{fid}`) in the {space}.");
                    consts.push(quote!(#[doc = #doc] pub const #lid: usize = #at;));
                    at += l.field.shape.tangent_len();
                }
                (
                    inner.iter().map(|l| l.field.shape.tangent_len()).sum(),
                    inner.iter().map(|l| l.field.shape.len()).sum(),
                )
            } else {
                (f.shape.tangent_len(), f.shape.len())
            };
            let end = stored + slen;
            match (f.embed.is_some(), f.shape) {
                (true, _) => {
                    let (to_fn, from_fn) = if inner.iter().any(|l| l.field.shape == Shape::Rotation)
                    {
                        (quote!(to_storage), quote!(from_storage))
                    } else {
                        (quote!(to_vector), quote!(from_vector))
                    };
                    to.push(quote!(__v.as_mut_slice()[#stored..#end].copy_from_slice(self.#fid.#to_fn().as_slice());));
                    from.push(quote!(#fid: <#ty>::#from_fn(&#na::SVector::<f64, #slen>::from_column_slice(&__v.as_slice()[#stored..#end])),));
                }
                (false, Shape::Scalar) => {
                    to.push(quote!(__v[#stored] = self.#fid;));
                    from.push(quote!(#fid: __v[#stored],));
                }
                (false, Shape::Matrix(..)) => {
                    to.push(quote!(__v.as_mut_slice()[#stored..#end].copy_from_slice(self.#fid.as_slice());));
                    from.push(
                        quote!(#fid: <#ty>::from_column_slice(&__v.as_slice()[#stored..#end]),),
                    );
                }
                (false, Shape::Rotation) => {
                    to.push(quote!(__v.as_mut_slice()[#stored..#end].copy_from_slice(&#p::rotation::to_storage(&self.#fid));));
                    from.push(
                        quote!(#fid: #p::rotation::from_storage(&__v.as_slice()[#stored..#end]),),
                    );
                }
            }
            offset += len;
            stored = end;
        }
        Components {
            n: s.tangent_dim(),
            names: s.tangent_names(),
            units,
            consts,
            to,
            from,
        }
    }

    /// The inherent `DIM` (documented by `dim_doc`), `NAMES`, `UNITS` and offset constants.
    fn inherent_consts(&self, dim_doc: &str, names_doc: &str) -> TokenStream {
        let Components {
            n,
            names,
            units,
            consts,
            ..
        } = self;
        quote! {
            #[doc = #dim_doc]
            pub const DIM: usize = #n;
            #[doc = #names_doc]
            pub const NAMES: [&'static str; #n] = [#(#names),*];
            /// The unit of each component (`#[unit("m/s")]` on its field; empty where none).
            pub const UNITS: [&'static str; #n] = [#(#units),*];
            #(#consts)*
        }
    }

    /// The struct's `Layout` impl.
    fn layout_impl(&self, ident: &syn::Ident) -> TokenStream {
        let Components {
            n, names, units, ..
        } = self;
        quote! {
            #[automatically_derived]
            impl ::estimator_core::__private::Layout for #ident {
                const DIM: usize = #n;
                const NAMES: &'static [&'static str] = &[#(#names),*];
                const UNITS: &'static [&'static str] = &[#(#units),*];
            }
        }
    }
}

/// The inherent constants and conversions of one struct, and its `Layout` impl.
pub fn layout(s: &Struct) -> TokenStream {
    if s.has_rotation() {
        return rotation_layout(s);
    }
    let na = quote!(::estimator_core::__private::nalgebra);
    let ident = &s.ident;
    let c = Components::of(s, "flattened vector");
    let n = c.n;
    let reads = s.fields.iter().map(|f| {
        let (fid, ty) = (&f.ident, &f.ty);
        quote! {
            #fid: {
                let __n = <#ty as ::estimator_core::__private::ParamValue>::LEN;
                let __x = <#ty as ::estimator_core::__private::ParamValue>::from_row_slice(&__values[__at..__at + __n]);
                __at += __n;
                __x
            },
        }
    });
    let consts = c.inherent_consts(
        &format!("Number of scalar components of `{ident}`."),
        "Component names in flattened (declaration) order; matrices column-major.",
    );
    let layout_impl = c.layout_impl(ident);
    let (to, from) = (&c.to, &c.from);
    quote! {
        #[automatically_derived]
        #[allow(clippy::all)]
        impl #ident {
            #consts

            /// The flattened vector, in declaration order.
            pub fn to_vector(&self) -> #na::SVector<f64, #n> {
                let mut __v = #na::SVector::<f64, #n>::zeros();
                #(#to)*
                __v
            }

            /// The struct from its flattened vector.
            pub fn from_vector(__v: &#na::SVector<f64, #n>) -> Self {
                Self { #(#from)* }
            }
        }

        #layout_impl

        /// A struct of parameters: its fields in declaration order, a matrix row by row.
        #[automatically_derived]
        #[allow(clippy::all)]
        impl ::estimator_core::__private::ParamValue for #ident {
            const LEN: usize = #n;
            fn from_row_slice(__values: &[f64]) -> Self {
                let mut __at = 0usize;
                let __s = Self { #(#reads)* };
                let _ = __at;
                __s
            }
        }
    }
}

/// The layout of a struct with rotation fields: its error (tangent) space is what `DIM`,
/// `NAMES`, `UNITS` and the offsets describe (a rotation takes three components there); its
/// stored form (a rotation's w, i, j, k) is `to_storage`/`from_storage`; ⊕ and ⊖ are `retract`
/// and `local`, and the error-state filter injects through its `Inject` impl.
fn rotation_layout(s: &Struct) -> TokenStream {
    let na = quote!(::estimator_core::__private::nalgebra);
    let p = quote!(::estimator_core::__private);
    let ident = &s.ident;
    let c = Components::of(s, "error (tangent) vector");
    let (n, ns) = (c.n, s.dim());
    // ⊕, ⊖ and the reset, leaf by leaf over the stored and tangent vectors.
    let (mut retract, mut local, mut reset) = (Vec::new(), Vec::new(), Vec::new());
    let (mut so, mut to_) = (0usize, 0usize);
    for l in &s.leaves {
        let (len, tlen) = (l.field.shape.len(), l.field.shape.tangent_len());
        if l.field.shape == Shape::Rotation {
            let se = so + 4;
            retract.push(quote! {
                let __q = #p::rotation::retract(
                    &#p::rotation::from_storage(&__s.as_slice()[#so..#se]),
                    &#na::Vector3::new(__dx[#to_], __dx[#to_ + 1], __dx[#to_ + 2]),
                );
                __s.as_mut_slice()[#so..#se].copy_from_slice(&#p::rotation::to_storage(&__q));
            });
            local.push(quote! {
                let __d = #p::rotation::local(
                    &#p::rotation::from_storage(&__a.as_slice()[#so..#se]),
                    &#p::rotation::from_storage(&__b.as_slice()[#so..#se]),
                );
                __v.as_mut_slice()[#to_..#to_ + 3].copy_from_slice(__d.as_slice());
            });
            reset.push(quote! {
                let __r = #p::rotation::reset_jacobian(
                    &#na::Vector3::new(__dx[#to_], __dx[#to_ + 1], __dx[#to_ + 2]),
                );
                __J.fixed_view_mut::<3, 3>(#to_, #to_).copy_from(&__r);
            });
        } else {
            retract.push(quote! {
                for __k in 0..#len { __s[#so + __k] += __dx[#to_ + __k]; }
            });
            local.push(quote! {
                for __k in 0..#len { __v[#to_ + __k] = __b[#so + __k] - __a[#so + __k]; }
            });
        }
        so += len;
        to_ += tlen;
    }
    let consts = c.inherent_consts(
        &format!(
            "Dimension of the error (tangent) space of `{ident}`: a rotation counts three ({ns} stored components)."
        ),
        "Names of the error (tangent) components: a rotation `q` is `q[0..3]`, its rotation vector in the body frame.",
    );
    let layout_impl = c.layout_impl(ident);
    let (to, from) = (&c.to, &c.from);
    quote! {
        #[automatically_derived]
        #[allow(clippy::all)]
        impl #ident {
            #consts
            /// Number of stored components (a rotation's four: w, i, j, k).
            pub const STORAGE_DIM: usize = #ns;

            /// The stored components in declaration order, a rotation as (w, i, j, k).
            pub fn to_storage(&self) -> #na::SVector<f64, #ns> {
                let mut __v = #na::SVector::<f64, #ns>::zeros();
                #(#to)*
                __v
            }

            /// The struct from its stored components (each rotation normalised).
            pub fn from_storage(__v: &#na::SVector<f64, #ns>) -> Self {
                Self { #(#from)* }
            }

            /// x ⊕ δx: each rotation q ⊗ Exp(δθ) (δθ in the body frame), the rest added.
            pub fn retract(&self, __dx: &#na::SVector<f64, #n>) -> Self {
                let mut __s = self.to_storage();
                #(#retract)*
                Self::from_storage(&__s)
            }

            /// y ⊖ x (`other` ⊖ `self`): each rotation Log(q_x⁻¹ ⊗ q_y), the rest subtracted.
            pub fn local(&self, other: &Self) -> #na::SVector<f64, #n> {
                let (__a, __b) = (self.to_storage(), other.to_storage());
                let mut __v = #na::SVector::<f64, #n>::zeros();
                #(#local)*
                __v
            }
        }

        #layout_impl

        /// The error-state filter's injection x ← x ⊕ δx and reset: P ← J P Jᵀ with
        /// J = I − [δθ/2]× on each rotation's block, the identity elsewhere.
        #[automatically_derived]
        #[allow(non_snake_case, clippy::all)]
        impl #p::Inject<#n> for #ident {
            fn inject(&mut self, __dx: &#na::SVector<f64, #n>) {
                *self = self.retract(__dx);
            }

            fn reset_jacobian(&self, __dx: &#na::SVector<f64, #n>) -> Option<#na::SMatrix<f64, #n, #n>> {
                let mut __J = #na::SMatrix::<f64, #n, #n>::identity();
                #(#reset)*
                Some(__J)
            }
        }

        /// A struct of parameters: its stored components in declaration order.
        #[automatically_derived]
        #[allow(clippy::all)]
        impl ::estimator_core::__private::ParamValue for #ident {
            const LEN: usize = #ns;
            fn from_row_slice(__values: &[f64]) -> Self {
                Self::from_storage(&#na::SVector::<f64, #ns>::from_column_slice(&__values[..#ns]))
            }
        }
    }
}
