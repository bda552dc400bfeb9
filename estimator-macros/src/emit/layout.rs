//! The layout of a model struct: dimension, component names, field offsets, and conversion to
//! and from the flattened vector the filters work on.

use proc_macro2::TokenStream;
use quote::{format_ident, quote};

use crate::model::{Shape, Struct};

/// The inherent constants and conversions of one struct, and its `Layout` impl.
pub fn layout(s: &Struct) -> TokenStream {
    let na = quote!(::estimator_core::__private::nalgebra);
    let ident = &s.ident;
    let n = s.dim();
    let names = s.component_names();
    let units: Vec<String> = s
        .leaves
        .iter()
        .flat_map(|l| {
            std::iter::repeat_n(
                l.field.unit.clone().unwrap_or_default(),
                l.field.shape.len(),
            )
        })
        .collect();
    let upper =
        |id: &syn::Ident| format_ident!("{}", id.to_string().to_uppercase(), span = id.span());
    let mut consts = Vec::new();
    let mut to = Vec::new();
    let mut from = Vec::new();
    let mut reads = Vec::new();
    let mut offset = 0usize;
    for f in &s.fields {
        let fid = &f.ident;
        let ty = &f.ty;
        let cname = upper(fid);
        let doc = format!("Offset of `{}` in the flattened vector.", f.ident);
        consts.push(quote!(#[doc = #doc] pub const #cname: usize = #offset;));
        let len = f.shape.len();
        let end = offset + len;
        match (f.embed.is_some(), f.shape) {
            (true, _) => {
                // The embedded struct's own fields keep their names (and get constants here).
                let mut inner = offset;
                for l in s.leaves.iter().filter(|l| l.path.first() == Some(fid)) {
                    let (lid, lname) = (upper(&l.field.ident), &l.field.ident);
                    let doc = format!(
                        "Offset of `{lname}` (in the embedded `{fid}`) in the flattened vector."
                    );
                    consts.push(quote!(#[doc = #doc] pub const #lid: usize = #inner;));
                    inner += l.field.shape.len();
                }
                to.push(quote!(__v.as_mut_slice()[#offset..#end].copy_from_slice(self.#fid.to_vector().as_slice());));
                from.push(quote!(#fid: <#ty>::from_vector(&#na::SVector::<f64, #len>::from_column_slice(&__v.as_slice()[#offset..#end])),));
            }
            (false, Shape::Scalar) => {
                to.push(quote!(__v[#offset] = self.#fid;));
                from.push(quote!(#fid: __v[#offset],));
            }
            (false, Shape::Matrix(..)) => {
                to.push(
                    quote!(__v.as_mut_slice()[#offset..#end].copy_from_slice(self.#fid.as_slice());),
                );
                from.push(quote!(#fid: <#ty>::from_column_slice(&__v.as_slice()[#offset..#end]),));
            }
        }
        reads.push(quote! {
            #fid: {
                let __n = <#ty as ::estimator_core::__private::ParamValue>::LEN;
                let __x = <#ty as ::estimator_core::__private::ParamValue>::from_row_slice(&__values[__at..__at + __n]);
                __at += __n;
                __x
            },
        });
        offset = end;
    }
    let dim_doc = format!("Number of scalar components of `{ident}`.");
    quote! {
        #[automatically_derived]
        #[allow(clippy::all)]
        impl #ident {
            #[doc = #dim_doc]
            pub const DIM: usize = #n;
            /// Component names in flattened (declaration) order; matrices column-major.
            pub const NAMES: [&'static str; #n] = [#(#names),*];
            /// The unit of each component (`#[unit("m/s")]` on its field; empty where none).
            pub const UNITS: [&'static str; #n] = [#(#units),*];
            #(#consts)*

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

        #[automatically_derived]
        impl ::estimator_core::__private::Layout for #ident {
            const DIM: usize = #n;
            const NAMES: &'static [&'static str] = &[#(#names),*];
            const UNITS: &'static [&'static str] = &[#(#units),*];
        }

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
