//! Calls: the module's functions and imported helpers (inlined), `f64::method(x)`, nalgebra
//! constructors (`new`, `zeros`, `identity`), and struct literals.

use syn::{Expr, Member};

use super::{conforms, describe_ty, lookup, Env, Lowerer, Value};
use crate::model::{segment_shape, Ns, Shape};

impl Lowerer<'_> {
    pub(super) fn call_expr(&mut self, c: &syn::ExprCall, env: &mut Env) -> Value {
        let Expr::Path(p) = &*c.func else {
            return self.err(
                &c.func,
                "only functions of this module and nalgebra constructors can be called",
            );
        };
        let segs: Vec<&syn::PathSegment> = p.path.segments.iter().collect();
        let args: Vec<Value> = c.args.iter().map(|a| self.expr(a, env)).collect();
        if args.iter().any(|a| matches!(a, Value::Poison)) {
            return Value::Poison;
        }
        if let [only] = segs.as_slice() {
            let name = only.ident.to_string();
            if let Some(v) = lookup(env, &name) {
                if matches!(v, Value::Poison) {
                    return Value::Poison;
                }
                let what = v.describe();
                return self.err(
                    &c.func,
                    format!("`{name}` is a local value ({what}), not a function"),
                );
            }
            if let Some((ns, f)) = self.model.resolve_fn(self.ns(), &name) {
                let f = f.clone();
                if f.args.len() != args.len() {
                    return self.err(
                        &c,
                        format!(
                            "`{name}` takes {} argument{} but {} {} given",
                            f.args.len(),
                            if f.args.len() == 1 { "" } else { "s" },
                            args.len(),
                            if args.len() == 1 { "was" } else { "were" }
                        ),
                    );
                }
                for (a, v) in f.args.iter().zip(&args) {
                    if !conforms(self.model, v, &a.ty) {
                        return self.err(
                            &c,
                            format!(
                                "argument `{}` of `{name}` is {} but {} was given",
                                a.ident,
                                describe_ty(&a.ty),
                                v.describe()
                            ),
                        );
                    }
                }
                let before = self.errors.list.len();
                let out = self.call_in(ns, &f, args, c);
                // Errors in the body of another model's helper point into that model: say at
                // the call which helper they belong to (once, where the module calls in).
                if let (Ns::Local, Some(path)) = (self.ns(), self.model.origin(ns)) {
                    if self.errors.list.len() > before {
                        return self.err(&c.func, format!(
                            "`{name}` of model `{path}` cannot be inlined here (see the errors in its body)"
                        ));
                    }
                }
                return out;
            }
            if let Some((ns, errs)) = self.model.resolve_helper_errors(self.ns(), &name) {
                let errs = errs.to_vec();
                self.errors.list.extend(errs);
                let msg = match self.model.origin(ns) {
                    None => format!("`{name}` cannot be inlined into the model (see the errors at its definition)"),
                    Some(path) => format!("`{name}` of model `{path}` cannot be inlined into the model (see the errors at its definition)"),
                };
                return self.err(&c.func, msg);
            }
            let msg = match self.model.origin(self.ns()) {
                None => format!("unknown function `{name}`: a model can call the functions of its own module (they are inlined) and nalgebra constructors"),
                Some(path) => format!("unknown function `{name}` in a helper of model `{path}`: a helper of another model can call the helpers of its own model (not those it imports) and nalgebra constructors"),
            };
            return self.err(&c.func, msg);
        }
        let (ty_seg, method) = (segs[segs.len() - 2], segs[segs.len() - 1].ident.to_string());
        if ty_seg.ident == "f64" {
            // f64::sin(x) and friends.
            let mut it = args.into_iter();
            let Some(recv) = it.next() else {
                return self.err(
                    &c,
                    format!("`f64::{method}` needs its receiver as the first argument"),
                );
            };
            let rest: Vec<Value> = it.collect();
            let ints: Vec<Option<i64>> = c.args.iter().skip(1).map(|a| self.int_value(a)).collect();
            return self.method(recv, &segs[segs.len() - 1].ident, rest, &ints, c);
        }
        let Some(shape) = segment_shape(ty_seg, self.model.consts_of(self.ns())) else {
            let shown: Vec<String> = segs.iter().map(|s| s.ident.to_string()).collect();
            return self.err(&c.func,
                format!("unknown function `{}`: a model can call the functions of its own module and the nalgebra constructors `new`, `zeros`, `identity`", shown.join("::")),
            );
        };
        let (rows, cols) = match shape {
            Ok(Shape::Matrix(r, c)) => (r, c),
            Ok(Shape::Rotation) => {
                return self.rotation_constructor(&segs[segs.len() - 1].ident, &args, c)
            }
            Ok(Shape::Scalar) => return Value::Poison,
            Err(m) => return self.err(&ty_seg, m),
        };
        match method.as_str() {
            "new" => {
                if args.len() != rows * cols {
                    return self.err(&c,
                        format!("`{}::new` takes {} argument{}, {} {} given", ty_seg.ident, rows * cols, if rows * cols == 1 { "" } else { "s" }, args.len(), if args.len() == 1 { "was" } else { "were" }),
                    );
                }
                let mut ids = Vec::with_capacity(args.len());
                for (k, a) in args.iter().enumerate() {
                    match a {
                        Value::Scalar(id) => ids.push(*id),
                        Value::Int(i) => return self.int_in_float(&c.args[k], *i),
                        v => return self.err(&c.args[k], format!("a constructor takes scalars, not {}", v.describe())),
                    }
                }
                // Arguments are row-major (as written); storage is column-major.
                let mut data = Vec::with_capacity(ids.len());
                for j in 0..cols {
                    for i in 0..rows {
                        data.push(ids[i * cols + j]);
                    }
                }
                Value::mat(rows, cols, data)
            }
            "zeros" | "identity" => {
                if !args.is_empty() {
                    return self.err(&c, format!("`{method}` takes no arguments"));
                }
                let zero = self.g.constant(0.0);
                let one = self.g.constant(1.0);
                let mut data = vec![zero; rows * cols];
                if method == "identity" {
                    for i in 0..rows.min(cols) {
                        data[i * rows + i] = one;
                    }
                }
                Value::mat(rows, cols, data)
            }
            _ => self.err(&segs[segs.len() - 1],
                format!("unknown constructor `{method}`: the model language supports `new`, `zeros` and `identity`"),
            ),
        }
    }

    pub(super) fn struct_lit(&mut self, s: &syn::ExprStruct, env: &mut Env) -> Value {
        let name = s
            .path
            .segments
            .last()
            .map(|x| x.ident.to_string())
            .unwrap_or_default();
        let Some(def) = self.model.resolve_struct(self.ns(), &name).cloned() else {
            return self.err(&s.path, format!("`{name}` is not a struct of this module"));
        };
        // The canonical name: an imported struct is one value type wherever it is named.
        let name = def.ident.to_string();
        if let Some(rest) = &s.rest {
            let dots = &s.dot2_token;
            return self.err(
                &quote::quote!(#dots #rest),
                "`..` is not supported in a struct literal: give every field",
            );
        }
        let mut given: Vec<(String, Value, &syn::FieldValue)> = Vec::new();
        for fv in &s.fields {
            let Member::Named(id) = &fv.member else {
                self.err(&fv, "use field names");
                continue;
            };
            let v = self.expr(&fv.expr, env);
            given.push((id.to_string(), v, fv));
        }
        let mut fields = Vec::new();
        let mut ok = true;
        for (n, _, sp) in &given {
            if !def.fields.iter().any(|f| f.ident == n) {
                self.err(sp, format!("`{name}` has no field `{n}`"));
                ok = false;
            }
        }
        for f in &def.fields {
            let fname = f.ident.to_string();
            match given.iter().find(|(n, _, _)| *n == fname) {
                Some((_, v, sp)) => {
                    if !conforms(self.model, v, &f.model_ty()) {
                        self.err(
                            sp,
                            format!(
                                "field `{fname}` of `{name}` is {} but the value is {}",
                                describe_ty(&f.model_ty()),
                                v.describe()
                            ),
                        );
                        ok = false;
                    }
                    fields.push((fname, v.clone()));
                }
                None => {
                    self.err(&s, format!("missing field `{fname}` in `{name}`"));
                    ok = false;
                }
            }
        }
        if !ok {
            return Value::Poison;
        }
        Value::Struct { name, fields }
    }
}
