//! Straight-line code for a graph: one `let` per scheduled node, in topological order.

use proc_macro2::{Literal, TokenStream};
use quote::{format_ident, quote};

use crate::ir::{Graph, Id, Node};
use crate::passes::{cse, Lowered, Source};

/// A number literal; negative numbers in parentheses so they survive as one operand.
pub fn literal(v: f64) -> TokenStream {
    let lit = Literal::f64_suffixed(v.abs());
    if v.is_sign_negative() && v != 0.0 {
        quote!((-#lit))
    } else {
        quote!(#lit)
    }
}

/// The operand standing for a node: a literal for a constant, else its `let` name.
pub fn operand(g: &Graph, id: Id) -> TokenStream {
    match g.as_const(id) {
        Some(v) => literal(v),
        None => {
            let t = format_ident!("__t{}", id.0);
            quote!(#t)
        }
    }
}

fn load(src: &Source) -> TokenStream {
    match src {
        Source::State(i) => quote!(__x[#i]),
        Source::Input(i) => quote!(__u[#i]),
        Source::Param(p, path, None) => quote!(__params.#p #(.#path)*),
        Source::Param(p, path, Some(k)) => quote!(__params.#p #(.#path)* [#k]),
        Source::ParamRotation(p, path, k) => {
            let c = quote::format_ident!("{}", ["w", "i", "j", "k"][*k]);
            quote!(__params.#p #(.#path)* .#c)
        }
    }
}

// ANCHOR: performance_lets
/// The `let`s computing `roots` and all they depend on.
pub fn lets(l: &Lowered, roots: &[Id]) -> TokenStream {
    let g = &l.g;
    let order = cse::schedule(g, roots);
    let stmts = order.iter().map(|&id| {
        let t = format_ident!("__t{}", id.0);
        let rhs = match g.node(id) {
            Node::Const(_) => unreachable!("constants are not scheduled"),
            Node::Sym(s) => load(&l.sources[s as usize]),
            Node::Add(a, b) => {
                let (a, b) = (operand(g, a), operand(g, b));
                quote!(#a + #b)
            }
            Node::Mul(a, b) => {
                let (a, b) = (operand(g, a), operand(g, b));
                quote!(#a * #b)
            }
            Node::Div(a, b) => {
                let (a, b) = (operand(g, a), operand(g, b));
                quote!(#a / #b)
            }
            Node::Neg(a) => {
                let a = operand(g, a);
                quote!(-#a)
            }
            Node::Powi(a, n) => {
                let a = operand(g, a);
                match n {
                    2 => quote!(#a * #a),
                    3 => quote!(#a * #a * #a),
                    4 => quote!({ let __s = #a * #a; __s * __s }),
                    n => quote!(#a.powi(#n)),
                }
            }
            Node::Fun(f, a) if f.is_rotation() => {
                let a = operand(g, a);
                let m = format_ident!("{}", f.name());
                quote!(::estimator_core::__private::rotation::#m(#a))
            }
            Node::Fun(f, a) => {
                let a = operand(g, a);
                let m = format_ident!("{}", f.name());
                quote!(f64::#m(#a))
            }
            Node::Fun2(f, a, b) => {
                let (a, b) = (operand(g, a), operand(g, b));
                let m = format_ident!("{}", f.name());
                quote!(f64::#m(#a, #b))
            }
        };
        quote!(let #t: f64 = #rhs;)
    });
    quote!(#(#stmts)*)
}
// ANCHOR_END: performance_lets

// ANCHOR: performance_fill
/// Assignments of the structurally nonzero entries of a Jacobian into a zeroed matrix `name`.
pub fn fill(l: &Lowered, j: usize, name: &TokenStream) -> TokenStream {
    let jac = &l.jacobians[j];
    let mut out = TokenStream::new();
    for (i, row) in jac.rows.iter().enumerate() {
        for (k, &id) in row.iter().enumerate() {
            if !l.g.is_const(id, 0.0) {
                let v = operand(&l.g, id);
                out.extend(quote!(#name[(#i, #k)] = #v;));
            }
        }
    }
    out
}
// ANCHOR_END: performance_fill

/// Every node a Jacobian needs.
pub fn jacobian_roots(l: &Lowered) -> Vec<Id> {
    l.jacobians
        .iter()
        .flat_map(|j| j.rows.iter().flatten().copied())
        .filter(|&id| !l.g.is_const(id, 0.0))
        .collect()
}
