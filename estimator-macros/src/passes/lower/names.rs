//! Names and places: arguments, `let` bindings, consts (this module's, imported ones and
//! `std::f64::consts`), struct fields, vector components and indices.

use std::collections::HashMap;

use syn::{Expr, Member};

use super::{conforms, describe_ty, lookup, At, Env, Lowerer, Value};
use crate::model::Ns;

impl Lowerer<'_> {
    pub(super) fn path(&mut self, p: &syn::ExprPath, env: &mut Env) -> Value {
        if let Some(id) = p.path.get_ident() {
            let name = id.to_string();
            if let Some(v) = lookup(env, &name) {
                return v.clone();
            }
            if let Some(v) = self.const_value(&name, p) {
                return v;
            }
            return self.err(&p,
                format!("unknown name `{name}`: not an argument, a `let` binding or a const of this module"),
            );
        }
        let segs: Vec<String> = p
            .path
            .segments
            .iter()
            .map(|s| s.ident.to_string())
            .collect();
        if segs.iter().any(|s| s == "consts") {
            if let Some(last) = segs.last() {
                if let Some(v) = std_const(last) {
                    return Value::Scalar(self.g.constant(v));
                }
            }
        }
        if let [.., t, c] = segs.as_slice() {
            if t == "f64" {
                if let Some(v) = std_const(c) {
                    return Value::Scalar(self.g.constant(v));
                }
            }
        }
        let shown = segs.join("::");
        self.err(&p,
            format!("unknown path `{shown}`: use arguments, `let` bindings, consts of this module or `std::f64::consts::…`"),
        )
    }

    pub(super) fn const_value(&mut self, name: &str, at: At<'_>) -> Option<Value> {
        let (ns, c) = self.model.resolve_const(self.ns(), name)?;
        let c = c.clone();
        let name = &c.ident.to_string();
        let cache = (ns, name.clone());
        if let Some(v) = self.consts.get(&cache) {
            return Some(v.clone());
        }
        // Only the module's own consts are given placeholders on a cycle (below).
        let key = match ns {
            Ns::Local => format!("const {name}"),
            Ns::Imported(k) => format!("imported const {k} {name}"),
        };
        if self.stack.contains(&key) {
            // Every const on the cycle is given a placeholder value when the module is emitted.
            let on_cycle = self.stack.iter().filter_map(|k| k.strip_prefix("const "));
            self.errors.stubs.extend(on_cycle.map(str::to_owned));
            return Some(self.err(at, format!("const `{name}` refers to itself")));
        }
        if let Some(i) = c.int {
            let v = Value::Int(i64::try_from(i).unwrap_or(i64::MAX));
            return Some(v);
        }
        if c.ty.is_none() {
            let v = self.err(&c.ty_site,
                format!("const `{name}` has a type the model language does not know: use f64, a fixed-size nalgebra type, or usize for sizes"),
            );
            self.consts.insert(cache, v.clone());
            return Some(v);
        }
        self.stack.push(key);
        let mut env: Env = vec![HashMap::new()];
        self.scopes.push(ns);
        let mut v = self.expr(&c.expr, &mut env);
        self.scopes.pop();
        self.stack.pop();
        match &c.ty {
            Some(t) if !conforms(self.model, &v, t) => {
                if ns == Ns::Local {
                    self.errors.stubs.push(name.to_owned());
                }
                v = self.err(
                    &c.ty_site,
                    format!(
                        "const `{name}` is declared as {} but its value is {}",
                        describe_ty(t),
                        v.describe()
                    ),
                );
            }
            _ => {}
        }
        self.consts.insert(cache, v.clone());
        Some(v)
    }

    pub(super) fn field(&mut self, base: Value, member: &Member, at: At<'_>) -> Value {
        match (&base, member) {
            (Value::Poison, _) => Value::Poison,
            (Value::Struct { name, fields }, Member::Named(id)) => {
                match fields.iter().find(|(n, _)| id == n) {
                    Some((_, v)) => v.clone(),
                    None => {
                        let known: Vec<&str> = fields.iter().map(|(n, _)| n.as_str()).collect();
                        self.err(
                            &id,
                            format!(
                                "`{name}` has no field `{id}`; its fields are: {}",
                                known.join(", ")
                            ),
                        )
                    }
                }
            }
            (Value::Quat(q), Member::Named(id)) => match id.to_string().as_str() {
                "w" => Value::Scalar(q[0]),
                "i" => Value::Scalar(q[1]),
                "j" => Value::Scalar(q[2]),
                "k" => Value::Scalar(q[3]),
                other => self.err(
                    &id,
                    format!("a rotation has the components `w`, `i`, `j`, `k`, not `{other}`"),
                ),
            },
            (Value::Mat { rows, cols, data }, Member::Named(id)) if *rows == 1 || *cols == 1 => {
                let idx = match id.to_string().as_str() {
                    "x" => 0,
                    "y" => 1,
                    "z" => 2,
                    "w" => 3,
                    other => {
                        return self.err(&id,
                            format!("vectors have the components `x`, `y`, `z`, `w`, not `{other}`; or index them with `[i]`"),
                        );
                    }
                };
                match data.get(idx) {
                    Some(&v) => Value::Scalar(v),
                    None => self.err(
                        &id,
                        format!("`.{id}` is out of range for {}", base.describe()),
                    ),
                }
            }
            _ => self.err(
                at,
                format!(
                    "{} has no field `{}`",
                    base.describe(),
                    quote::quote!(#member)
                ),
            ),
        }
    }

    pub(super) fn index(&mut self, base: Value, index: &Expr, at: At<'_>) -> Value {
        let Value::Mat { rows, cols, data } = &base else {
            if matches!(base, Value::Poison) {
                return Value::Poison;
            }
            return self.err(
                at,
                format!(
                    "cannot index {}: only vectors and matrices can be indexed",
                    base.describe()
                ),
            );
        };
        let (rows, cols) = (*rows, *cols);
        let at = |i: usize, j: usize| data.get(j * rows + i).copied();
        let pos = match index {
            Expr::Tuple(t) if t.elems.len() == 2 => {
                let i = self.int_value(&t.elems[0]);
                let j = self.int_value(&t.elems[1]);
                match (i, j) {
                    (Some(i), Some(j))
                        if i >= 0 && j >= 0 && (i as usize) < rows && (j as usize) < cols =>
                    {
                        at(i as usize, j as usize)
                    }
                    (Some(i), Some(j)) => {
                        return self.err(
                            &index,
                            format!("index ({i}, {j}) is out of range for {}", base.describe()),
                        );
                    }
                    _ => None,
                }
            }
            e => match self.int_value(e) {
                Some(i) if i >= 0 && (i as usize) < rows * cols => data.get(i as usize).copied(),
                Some(i) => {
                    return self.err(
                        &index,
                        format!("index {i} is out of range for {}", base.describe()),
                    );
                }
                None => None,
            },
        };
        match pos {
            Some(id) => Value::Scalar(id),
            None => self.err(
                &index,
                "indices must be integer literals or usize consts (`x.p[0]`, `m[(0, 1)]`)",
            ),
        }
    }
}

fn std_const(name: &str) -> Option<f64> {
    use std::f64::consts as c;
    Some(match name {
        "PI" => c::PI,
        "TAU" => c::TAU,
        "E" => c::E,
        "FRAC_PI_2" => c::FRAC_PI_2,
        "FRAC_PI_3" => c::FRAC_PI_3,
        "FRAC_PI_4" => c::FRAC_PI_4,
        "FRAC_PI_6" => c::FRAC_PI_6,
        "FRAC_PI_8" => c::FRAC_PI_8,
        "FRAC_1_PI" => c::FRAC_1_PI,
        "FRAC_2_PI" => c::FRAC_2_PI,
        "SQRT_2" => c::SQRT_2,
        "FRAC_1_SQRT_2" => c::FRAC_1_SQRT_2,
        "LN_2" => c::LN_2,
        "LN_10" => c::LN_10,
        "LOG2_E" => c::LOG2_E,
        "LOG10_E" => c::LOG10_E,
        _ => return None,
    })
}
