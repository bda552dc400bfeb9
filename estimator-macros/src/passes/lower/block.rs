//! Statements: `let` bindings (plain names, typed, tuples), the final expression of a block,
//! and the items, macros and statements a model function cannot have.

use std::collections::HashMap;

use syn::{Expr, Pat, Stmt};

use super::{conforms, describe_ty, Env, Lowerer, Value};
use crate::model::Ty;

impl Lowerer<'_> {
    pub(super) fn block(&mut self, b: &syn::Block, env: &mut Env) -> Value {
        env.push(HashMap::new());
        let mut result = None;
        // Whether the last statement already had an error: then a missing value is not reported.
        let mut last_poison = false;
        let n = b.stmts.len();
        for (i, stmt) in b.stmts.iter().enumerate() {
            match stmt {
                Stmt::Local(local) => {
                    // `let (a, b) = (e1, e2);` binds each name to its expression.
                    let tuple_pat = match &local.pat {
                        Pat::Tuple(pt) => Some(pt),
                        Pat::Type(pty) => match &*pty.pat {
                            Pat::Tuple(pt) => Some(pt),
                            _ => None,
                        },
                        _ => None,
                    };
                    if let (Some(pt), Some(init)) = (tuple_pat, &local.init) {
                        if let Expr::Tuple(et) = &*init.expr {
                            if pt.elems.len() != et.elems.len() {
                                self.err(
                                    local,
                                    format!(
                                        "the pattern binds {} names but the tuple has {} values",
                                        pt.elems.len(),
                                        et.elems.len()
                                    ),
                                );
                                poison_names(&local.pat, env);
                                last_poison = true;
                                continue;
                            }
                            if init.diverge.is_none() {
                                for (p, e) in pt.elems.iter().zip(&et.elems) {
                                    let v = self.expr(e, env);
                                    match p {
                                        Pat::Ident(pi)
                                            if pi.by_ref.is_none()
                                                && pi.subpat.is_none()
                                                && pi.mutability.is_none() =>
                                        {
                                            if let Some(s) = env.last_mut() {
                                                s.insert(pi.ident.to_string(), v);
                                            }
                                        }
                                        other => {
                                            self.err(&other, "only plain names can be bound: write `let (a, b) = (…, …);`");
                                            poison_names(other, env);
                                        }
                                    }
                                }
                                continue;
                            }
                        }
                    }
                    let value = match &local.init {
                        Some(init) => {
                            if let Some((_, diverge)) = &init.diverge {
                                self.err(&diverge, "`let … else` is not supported in a model: the function must be one expression");
                            }
                            self.expr(&init.expr, env)
                        }
                        None => self.err(
                            &local,
                            "a `let` needs a value: write `let name = expression;`",
                        ),
                    };
                    let (pat, declared) = match &local.pat {
                        Pat::Type(pt) => (&*pt.pat, Some(&pt.ty)),
                        p => (p, None),
                    };
                    match pat {
                        Pat::Ident(pi) if pi.by_ref.is_none() && pi.subpat.is_none() => {
                            if pi.mutability.is_some() {
                                self.err(&pi.mutability, "mutable bindings are not supported: model functions are pure; bind a new name with `let` instead of changing one");
                            }
                            let mut value = value;
                            if let Some(ty) = declared {
                                let names = self.model.struct_names_in(self.ns());
                                let structs: Vec<String> =
                                    names.iter().map(|(n, _)| n.clone()).collect();
                                let consts = self.model.consts_of(self.ns());
                                let canonical = |t: Ty| match t {
                                    Ty::Struct(n) => Ty::Struct(
                                        names
                                            .iter()
                                            .find(|(w, _)| *w == n)
                                            .map_or(n, |(_, c)| c.clone()),
                                    ),
                                    t => t,
                                };
                                match crate::model::parse_type(ty, &structs, consts).map(canonical)
                                {
                                    Ok(t) if !conforms(self.model, &value, &t) => {
                                        value = self.err(
                                            &ty,
                                            format!(
                                                "this `let` is annotated as {} but its value is {}",
                                                describe_ty(&t),
                                                value.describe()
                                            ),
                                        );
                                    }
                                    Ok(_) => {}
                                    Err(e) => {
                                        self.errors.list.push(e);
                                        value = Value::Poison;
                                    }
                                }
                            }
                            if let Some(s) = env.last_mut() {
                                s.insert(pi.ident.to_string(), value);
                            }
                        }
                        p => {
                            self.err(&p, "only plain names can be bound: write `let name = …;` or `let (a, b) = (…, …);`");
                            poison_names(p, env);
                        }
                    }
                }
                Stmt::Expr(e, semi) => {
                    let v = self.expr(e, env);
                    last_poison = matches!(v, Value::Poison);
                    if semi.is_none() && i + 1 == n {
                        result = Some(v);
                    } else if semi.is_some() && !matches!(v, Value::Poison) {
                        self.err(&e,
                            "this statement has no effect: a model function is one expression; remove it or bind it with `let`",
                        );
                    }
                }
                Stmt::Item(item) => {
                    // Bind the item's name, so that its uses are not reported again.
                    let name = match item {
                        syn::Item::Const(c) => Some(c.ident.to_string()),
                        syn::Item::Fn(f) => Some(f.sig.ident.to_string()),
                        syn::Item::Static(st) => Some(st.ident.to_string()),
                        _ => None,
                    };
                    if let (Some(name), Some(scope)) = (name, env.last_mut()) {
                        scope.insert(name, Value::Poison);
                    }
                    last_poison = true;
                    self.err(&item, "items inside a model function are not supported: declare functions and consts at module level");
                }
                Stmt::Macro(m) => {
                    last_poison = true;
                    self.err(
                        &m,
                        "macros are not supported in a model function: write the expression out",
                    );
                }
            }
        }
        env.pop();
        match result {
            Some(v) => v,
            None if last_poison => Value::Poison,
            None => self.err(
                &b,
                "this block gives no value: end it with an expression (no trailing `;`)",
            ),
        }
    }
}

/// Bind every name of a pattern to poison, so that an unsupported `let` gives one error only.
pub(super) fn poison_names(p: &Pat, env: &mut Env) {
    match p {
        Pat::Ident(pi) => {
            if let Some(s) = env.last_mut() {
                s.insert(pi.ident.to_string(), Value::Poison);
            }
        }
        Pat::Tuple(t) => t.elems.iter().for_each(|e| poison_names(e, env)),
        Pat::Type(t) => poison_names(&t.pat, env),
        Pat::Paren(pp) => poison_names(&pp.pat, env),
        Pat::Slice(sl) => sl.elems.iter().for_each(|e| poison_names(e, env)),
        Pat::TupleStruct(ts) => ts.elems.iter().for_each(|e| poison_names(e, env)),
        Pat::Struct(ps) => ps.fields.iter().for_each(|f| poison_names(&f.pat, env)),
        _ => {}
    }
}
