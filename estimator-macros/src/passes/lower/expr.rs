//! Expressions: literals, unary and binary operators with nalgebra's shapes, and the Rust
//! constructs a model cannot use, each reported with what to write instead.

use syn::{BinOp, Expr, Lit, UnOp};

use super::{At, Env, Lowerer, Value};

impl Lowerer<'_> {
    pub(super) fn int_value(&mut self, e: &Expr) -> Option<i64> {
        match e {
            Expr::Lit(l) => match &l.lit {
                Lit::Int(i) => i.base10_parse().ok(),
                _ => None,
            },
            Expr::Unary(u) if matches!(u.op, UnOp::Neg(_)) => self.int_value(&u.expr).map(|v| -v),
            Expr::Paren(p) => self.int_value(&p.expr),
            Expr::Path(p) => p
                .path
                .get_ident()
                .and_then(|id| self.model.resolve_const(self.ns(), &id.to_string()))
                .and_then(|(_, c)| c.int)
                .and_then(|v| i64::try_from(v).ok()),
            _ => None,
        }
    }

    /// Lower an expression.
    pub fn expr(&mut self, e: &Expr, env: &mut Env) -> Value {
        match e {
            Expr::Lit(l) => match &l.lit {
                Lit::Float(f) => match f.base10_parse::<f64>() {
                    Ok(v) if v.is_finite() => Value::Scalar(self.g.constant(v)),
                    _ => self.err(&f, "this number is not a finite f64"),
                },
                Lit::Int(i) => match i.base10_parse::<i64>() {
                    Ok(v) => Value::Int(v),
                    Err(_) => self.err(&i, "integer literal out of range"),
                },
                other => self.err(&other, "only numbers are allowed here"),
            },
            Expr::Paren(p) => self.expr(&p.expr, env),
            Expr::Group(g) => self.expr(&g.expr, env),
            Expr::Reference(r) => {
                if r.mutability.is_some() {
                    return self.err(&r, "`&mut` is not supported: model functions are pure");
                }
                self.expr(&r.expr, env)
            }
            Expr::Block(b) if b.label.is_none() => self.block(&b.block, env),
            Expr::Unary(u) => {
                let v = self.expr(&u.expr, env);
                match u.op {
                    UnOp::Neg(_) => self.neg(v, u),
                    UnOp::Deref(_) => v,
                    _ => self.err(u, "`!` is not supported in a model: there are no booleans in a smooth model"),
                }
            }
            Expr::Binary(b) => {
                let l = self.expr(&b.left, env);
                let r = self.expr(&b.right, env);
                // An integer operand is underlined alone, not the whole operation.
                match (&l, &r) {
                    (Value::Int(i), _) => self.int_in_float(&b.left, *i),
                    (_, Value::Int(i)) => self.int_in_float(&b.right, *i),
                    _ => self.binary(&b.op, l, r, b),
                }
            }
            Expr::Path(p) => self.path(p, env),
            Expr::Field(f) => {
                let base = self.expr(&f.base, env);
                self.field(base, &f.member, f)
            }
            Expr::Index(ix) => {
                let base = self.expr(&ix.expr, env);
                self.index(base, &ix.index, ix)
            }
            Expr::MethodCall(mc) => {
                let recv = self.expr(&mc.receiver, env);
                let args: Vec<Value> = mc.args.iter().map(|a| self.expr(a, env)).collect();
                let int_args: Vec<Option<i64>> = mc.args.iter().map(|a| self.int_value(a)).collect();
                self.method(recv, &mc.method, args, &int_args, mc)
            }
            Expr::Call(c) => self.call_expr(c, env),
            Expr::Struct(s) => self.struct_lit(s, env),
            Expr::If(i) => self.err_at(i.if_token.span, "`if` is not supported in a model: a Jacobian needs one smooth expression. Write a branch-free form (e.g. with `abs`, `signum`, `hypot`), or use two measurement functions"),
            Expr::Match(m) => self.err_at(m.match_token.span, "`match` is not supported in a model: a Jacobian needs one smooth expression. Write a branch-free form, or use separate measurement functions"),
            Expr::ForLoop(f) => self.err_at(f.for_token.span, "loops are not supported in a model: write the terms out, or use vector and matrix operations (`*`, `dot`, `norm`)"),
            Expr::While(w) => self.err_at(w.while_token.span, "loops are not supported in a model: write the terms out, or use vector and matrix operations (`*`, `dot`, `norm`)"),
            Expr::Loop(l) => self.err_at(l.loop_token.span, "loops are not supported in a model: write the terms out, or use vector and matrix operations (`*`, `dot`, `norm`)"),
            Expr::Closure(c) => self.err(c, "closures are not supported in a model: write a plain function in this module and call it (it is inlined)"),
            Expr::Assign(a) => self.err(a, "mutation is not supported in a model: bind a new name with `let` instead of assigning"),
            Expr::Return(r) => self.err(r, "`return` is not supported in a model: end the function with its value as the last expression"),
            Expr::Cast(c) => self.err(c, "casts are not supported in a model: everything is f64 already; write float literals such as `2.0`"),
            Expr::Macro(m) => self.err(&m, "macros are not supported in a model function: write the expression out"),
            Expr::Tuple(t) => self.err(&t, "tuples are not supported in a model: return a struct of this module or a vector"),
            Expr::Array(a) => self.err(&a, "arrays are not supported in a model: use `Vector3::new(…)` or another nalgebra constructor"),
            other => self.err(&other, "this expression is not supported in a model: use arithmetic, the supported f64 and nalgebra methods, constructors, and calls to functions of this module"),
        }
    }

    pub(super) fn neg(&mut self, v: Value, at: At<'_>) -> Value {
        match v {
            Value::Scalar(a) => Value::Scalar(self.g.neg(a)),
            Value::Int(i) => Value::Int(-i),
            Value::Mat { rows, cols, data } => Value::mat(
                rows,
                cols,
                data.into_iter().map(|a| self.g.neg(a)).collect(),
            ),
            Value::Struct { name, .. } => self.err(
                at,
                format!(
                    "cannot negate a `{name}`: arithmetic works on scalars, vectors and matrices"
                ),
            ),
            Value::Quat(_) => self.err(
                at,
                "cannot negate a rotation (−q is the same rotation): for the opposite rotation write `q.inverse()`",
            ),
            Value::Poison => Value::Poison,
        }
    }

    pub(super) fn int_in_float(&mut self, at: At<'_>, i: i64) -> Value {
        self.err(
            at,
            format!("integer `{i}` in floating-point arithmetic: write `{i}.0`"),
        )
    }

    pub(super) fn binary(&mut self, op: &BinOp, l: Value, r: Value, at: At<'_>) -> Value {
        if matches!(l, Value::Poison) || matches!(r, Value::Poison) {
            return Value::Poison;
        }
        if let Value::Int(i) = l {
            return self.int_in_float(at, i);
        }
        if let Value::Int(i) = r {
            return self.int_in_float(at, i);
        }
        let sym = match op {
            BinOp::Add(_) => "+",
            BinOp::Sub(_) => "-",
            BinOp::Mul(_) => "*",
            BinOp::Div(_) => "/",
            BinOp::AddAssign(_)
            | BinOp::SubAssign(_)
            | BinOp::MulAssign(_)
            | BinOp::DivAssign(_) => {
                return self.err(at, "mutation is not supported in a model: bind a new name with `let` instead of assigning");
            }
            BinOp::Lt(_)
            | BinOp::Le(_)
            | BinOp::Gt(_)
            | BinOp::Ge(_)
            | BinOp::Eq(_)
            | BinOp::Ne(_) => {
                return self.err(at, "comparisons are not supported in a model: a Jacobian needs one smooth expression");
            }
            _ => {
                return self.err(
                    at,
                    "this operator is not supported in a model: use `+ - * /`",
                );
            }
        };
        let mismatch = |s: &mut Self, l: &Value, r: &Value| {
            s.err(
                at,
                format!(
                    "shape mismatch: cannot compute {} {sym} {}",
                    l.describe(),
                    r.describe()
                ),
            )
        };
        match (sym, &l, &r) {
            (_, Value::Struct { .. }, _) | (_, _, Value::Struct { .. }) => self.err(
                at,
                format!(
                    "cannot compute {} {sym} {}: arithmetic works on scalars, vectors and matrices, not structs",
                    l.describe(),
                    r.describe()
                ),
            ),
            ("*", Value::Quat(a), Value::Quat(b)) => Value::Quat(super::rotation::mul(self.g, *a, *b)),
            ("*", Value::Quat(q), Value::Mat { rows: 3, cols: 1, data }) => {
                let v = [data[0], data[1], data[2]];
                Value::mat(3, 1, super::rotation::rotate(self.g, *q, v).to_vec())
            }
            (_, Value::Quat(_), _) | (_, _, Value::Quat(_)) => self.err(
                at,
                format!(
                    "cannot compute {} {sym} {}: a rotation multiplies a rotation (`q1 * q2`) or a 3-vector (`q * v`, the vector rotated)",
                    l.describe(),
                    r.describe()
                ),
            ),
            ("+" | "-", Value::Scalar(a), Value::Scalar(b)) => Value::Scalar(if sym == "+" {
                self.g.add(*a, *b)
            } else {
                self.g.sub(*a, *b)
            }),
            (
                "+" | "-",
                Value::Mat { rows, cols, data: a },
                Value::Mat {
                    rows: r2,
                    cols: c2,
                    data: b,
                },
            ) if rows == r2 && cols == c2 => {
                let data = a
                    .iter()
                    .zip(b)
                    .map(|(&x, &y)| if sym == "+" { self.g.add(x, y) } else { self.g.sub(x, y) })
                    .collect();
                Value::mat(*rows, *cols, data)
            }
            ("*", Value::Scalar(a), Value::Scalar(b)) => Value::Scalar(self.g.mul(*a, *b)),
            ("/", Value::Scalar(a), Value::Scalar(b)) => Value::Scalar(self.g.div(*a, *b)),
            ("*", Value::Scalar(s), Value::Mat { rows, cols, data })
            | ("*", Value::Mat { rows, cols, data }, Value::Scalar(s)) => {
                let data = data.iter().map(|&x| self.g.mul(*s, x)).collect();
                Value::mat(*rows, *cols, data)
            }
            ("/", Value::Mat { rows, cols, data }, Value::Scalar(s)) => {
                let data = data.iter().map(|&x| self.g.div(x, *s)).collect();
                Value::mat(*rows, *cols, data)
            }
            (
                "*",
                Value::Mat {
                    rows: r1,
                    cols: c1,
                    data: a,
                },
                Value::Mat {
                    rows: r2,
                    cols: c2,
                    data: b,
                },
            ) if c1 == r2 => {
                let mut data = Vec::with_capacity(r1 * c2);
                for j in 0..*c2 {
                    for i in 0..*r1 {
                        let mut acc = self.g.constant(0.0);
                        for k in 0..*c1 {
                            let p = self.g.mul(a[k * r1 + i], b[j * r2 + k]);
                            acc = self.g.add(acc, p);
                        }
                        data.push(acc);
                    }
                }
                Value::mat(*r1, *c2, data)
            }
            _ => mismatch(self, &l, &r),
        }
    }
}
