//! The symbolic data of a model function: outputs, Jacobians, entries in infix and LaTeX.

use proc_macro2::TokenStream;
use quote::quote;

use crate::ir::rule::Rule;
use crate::model::FnKind;
use crate::passes::{Lowered, Place};

fn strs(v: &[String]) -> TokenStream {
    quote!(&[#(#v),*])
}

/// A `SymbolicFunction` constant expression for one compiled function.
pub fn symbolic(l: &Lowered) -> TokenStream {
    let p = quote!(::estimator_core::__private);
    let name = l.func.ident.to_string();
    let kind = match l.func.kind {
        FnKind::Process => quote!(#p::Kind::Process),
        _ => quote!(#p::Kind::Measurement),
    };
    // A function of a state with rotations takes the nominal state `x` (and the process its
    // input `u`) among its parameters (`rotation::At`).
    let nominal: &[&str] = match (l.rotation, l.func.kind, l.nu) {
        (false, _, _) => &[],
        (true, FnKind::Process, nu) if nu > 0 => &["x", "u"],
        (true, _, _) => &["x"],
    };
    let params: Vec<String> = nominal
        .iter()
        .map(|s| s.to_string())
        .chain(
            l.params
                .iter()
                .flat_map(|p| p.fields.iter().map(|(n, _)| n.clone())),
        )
        .collect();
    let params = strs(&params);
    let outputs = strs(&l.output_names);
    let values = l.outputs.iter().map(|&id| {
        let (infix, latex) = l.print(id);
        quote!(#p::Expr { infix: #infix, latex: #latex })
    });
    let deps = l.g.dependencies();
    let mut roots = l.outputs.clone();
    roots.extend(crate::emit::function::jacobian_roots(l));
    let operations =
        crate::passes::cse::operations(&l.g, &crate::passes::cse::schedule(&l.g, &roots));
    let n_state_input = (l.ns + l.nu) as u32;
    let of = match l.func.kind {
        FnKind::Process => "f(x, u)".to_owned(),
        _ => format!("{name}(x)"),
    };
    // A Jacobian with no columns (G of a process without input) is left out of the data.
    let jacobians = l
        .jacobians
        .iter()
        .filter(|j| !j.col_names.is_empty())
        .map(|j| {
            let jname = j.name;
            let wrt = j.wrt;
            let cols = strs(&j.col_names);
            let rows = strs(&j.row_names);
            let mut entries = Vec::new();
            for (r, row) in j.rows.iter().enumerate() {
                for (c, &id) in row.iter().enumerate() {
                    if l.g.is_const(id, 0.0) {
                        continue;
                    }
                    let (infix, latex) = l.print(id);
                    let d = &deps[id.index()];
                    let constant = d.is_empty();
                    let state_independent = d.iter().all(|&s| s >= n_state_input);
                    entries.push(quote!(#p::Entry {
                        row: #r, col: #c,
                        expr: #p::Expr { infix: #infix, latex: #latex },
                        constant: #constant,
                        state_independent: #state_independent,
                    }));
                }
            }
            quote!(#p::Jacobian {
                name: #jname, of: #of, wrt: #wrt,
                row_names: #rows, col_names: #cols,
                entries: &[#(#entries),*],
            })
        });
    let uses = l.rule_uses.iter().map(|u| {
        let rule = u.rule.name();
        let rewrite = u.rule.rewrite().replace('`', "");
        let changes = u.rule.changes();
        let input = &u.input;
        let place = match u.place {
            Place::Value => quote!(#p::Place::Value),
            Place::Entry { jacobian, row, col } => {
                quote!(#p::Place::Entry { jacobian: #jacobian, row: #row, col: #col })
            }
        };
        quote!(#p::RuleUse {
            rule: #rule, rewrite: #rewrite, changes: #changes, input: #input, place: #place,
        })
    });
    let applied = Rule::ALL
        .iter()
        .map(|&r| (r.name(), l.g.applied(r)))
        .filter(|&(_, n)| n > 0)
        .map(|(name, n)| quote!((#name, #n)));
    quote! {
        #p::SymbolicFunction {
            name: #name,
            kind: #kind,
            params: #params,
            outputs: #outputs,
            values: &[#(#values),*],
            jacobians: &[#(#jacobians),*],
            operations: #operations,
            value_changing_rules: &[#(#uses),*],
            rules_applied: &[#(#applied),*],
        }
    }
}
