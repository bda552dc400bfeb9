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
        .fields
        .iter()
        .flat_map(|f| std::iter::repeat_n(f.unit.clone().unwrap_or_default(), f.shape.len()))
        .collect();
    let mut offset = 0usize;
    let mut consts = Vec::new();
    let mut to = Vec::new();
    let mut from = Vec::new();
    for f in &s.fields {
        let fid = &f.ident;
        let cname = format_ident!(
            "{}",
            f.ident.to_string().to_uppercase(),
            span = f.ident.span()
        );
        let doc = format!("Offset of `{}` in the flattened vector.", f.ident);
        consts.push(quote!(#[doc = #doc] pub const #cname: usize = #offset;));
        let len = f.shape.len();
        let end = offset + len;
        match f.shape {
            Shape::Scalar => {
                to.push(quote!(__v[#offset] = self.#fid;));
                from.push(quote!(#fid: __v[#offset],));
            }
            Shape::Matrix(..) => {
                let ty = &f.ty;
                to.push(
                    quote!(__v.as_mut_slice()[#offset..#end].copy_from_slice(self.#fid.as_slice());),
                );
                from.push(quote!(#fid: <#ty>::from_column_slice(&__v.as_slice()[#offset..#end]),));
            }
        }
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
    }
}
