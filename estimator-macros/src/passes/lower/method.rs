//! Method calls: the supported f64 methods on scalars and nalgebra methods on vectors and
//! matrices; non-smooth and unknown methods are reported.

use super::{At, Lowerer, Value};
use crate::ir::{Fun, Fun2, Id};
use crate::model::Shape;

impl Lowerer<'_> {
    pub(super) fn method(
        &mut self,
        recv: Value,
        method: &syn::Ident,
        args: Vec<Value>,
        int_args: &[Option<i64>],
        at: At<'_>,
    ) -> Value {
        if matches!(recv, Value::Poison) || args.iter().any(|a| matches!(a, Value::Poison)) {
            return Value::Poison;
        }
        let name = method.to_string();
        if name == "clone" && args.is_empty() {
            return recv;
        }
        let arity = |s: &mut Self, n: usize| -> bool {
            if args.len() != n {
                s.err(
                    at,
                    format!(
                        "`{name}` takes {n} argument{}",
                        if n == 1 { "" } else { "s" }
                    ),
                );
                false
            } else {
                true
            }
        };
        match recv {
            Value::Int(i) => self.int_in_float(at, i),
            Value::Quat(q) => self.rotation_method(q, method, &args, at),
            Value::Scalar(x) => {
                let unary = match name.as_str() {
                    "sin" => Some(Fun::Sin),
                    "cos" => Some(Fun::Cos),
                    "tan" => Some(Fun::Tan),
                    "asin" => Some(Fun::Asin),
                    "acos" => Some(Fun::Acos),
                    "atan" => Some(Fun::Atan),
                    "sinh" => Some(Fun::Sinh),
                    "cosh" => Some(Fun::Cosh),
                    "tanh" => Some(Fun::Tanh),
                    "exp" => Some(Fun::Exp),
                    "ln" => Some(Fun::Ln),
                    "log10" => Some(Fun::Log10),
                    "sqrt" => Some(Fun::Sqrt),
                    "cbrt" => Some(Fun::Cbrt),
                    "abs" => Some(Fun::Abs),
                    "signum" => Some(Fun::Signum),
                    _ => None,
                };
                if let Some(f) = unary {
                    if !arity(self, 0) {
                        return Value::Poison;
                    }
                    return Value::Scalar(self.g.fun(f, x));
                }
                let scalar_arg = |s: &mut Self, k: usize| -> Option<Id> {
                    match args.get(k) {
                        Some(Value::Scalar(a)) => Some(*a),
                        Some(Value::Int(i)) => {
                            s.int_in_float(at, *i);
                            None
                        }
                        Some(v) => {
                            s.err(at, format!("`{name}` takes a scalar, not {}", v.describe()));
                            None
                        }
                        None => None,
                    }
                };
                match name.as_str() {
                    "recip" => {
                        if !arity(self, 0) {
                            return Value::Poison;
                        }
                        let one = self.g.constant(1.0);
                        Value::Scalar(self.g.div(one, x))
                    }
                    "to_radians" | "to_degrees" => {
                        if !arity(self, 0) {
                            return Value::Poison;
                        }
                        let k = if name == "to_radians" {
                            std::f64::consts::PI / 180.0
                        } else {
                            180.0 / std::f64::consts::PI
                        };
                        let c = self.g.constant(k);
                        Value::Scalar(self.g.mul(c, x))
                    }
                    "atan2" | "hypot" | "powf" => {
                        if !arity(self, 1) {
                            return Value::Poison;
                        }
                        let Some(a) = scalar_arg(self, 0) else { return Value::Poison };
                        let f = match name.as_str() {
                            "atan2" => Fun2::Atan2,
                            "hypot" => Fun2::Hypot,
                            _ => Fun2::Powf,
                        };
                        Value::Scalar(self.g.fun2(f, x, a))
                    }
                    "powi" => {
                        if !arity(self, 1) {
                            return Value::Poison;
                        }
                        match int_args.first().copied().flatten().and_then(|n| i32::try_from(n).ok()) {
                            Some(n) => Value::Scalar(self.g.powi(x, n)),
                            None => self.err(at, "`powi` takes an integer literal exponent, e.g. `x.powi(2)`; for a variable exponent use `powf`"),
                        }
                    }
                    "mul_add" => {
                        if !arity(self, 2) {
                            return Value::Poison;
                        }
                        let (Some(a), Some(b)) = (scalar_arg(self, 0), scalar_arg(self, 1)) else {
                            return Value::Poison;
                        };
                        let p = self.g.mul(x, a);
                        Value::Scalar(self.g.add(p, b))
                    }
                    "max" | "min" | "clamp" | "floor" | "ceil" | "round" | "trunc" | "fract" | "rem_euclid" => self.err(&method,
                        format!("`{name}` is not supported in a model: it is not smooth, so its Jacobian is not defined everywhere; write a smooth form"),
                    ),
                    _ if MATRIX_METHODS.split(' ').any(|m| m == name) => self.err(&method,
                        format!("`{name}` is a vector/matrix method, but its receiver is a scalar"),
                    ),
                    _ => self.err(&method,
                        format!("unknown method `{name}` on a scalar: the model language supports {SCALAR_METHODS}"),
                    ),
                }
            }
            Value::Mat {
                rows,
                cols,
                ref data,
            } => {
                let data = data.clone();
                let same_shape = |s: &mut Self, v: Option<&Value>| -> Option<Vec<Id>> {
                    match v {
                        Some(Value::Mat {
                            rows: r,
                            cols: c,
                            data,
                        }) if *r == rows && *c == cols => Some(data.clone()),
                        Some(v) => {
                            s.err(
                                at,
                                format!(
                                    "shape mismatch: `{name}` of {} with {}",
                                    Shape::Matrix(rows, cols).describe(),
                                    v.describe()
                                ),
                            );
                            None
                        }
                        None => None,
                    }
                };
                match name.as_str() {
                    "norm_squared" | "norm" => {
                        if !arity(self, 0) {
                            return Value::Poison;
                        }
                        let mut acc = self.g.constant(0.0);
                        for &d in &data {
                            let sq = self.g.powi(d, 2);
                            acc = self.g.add(acc, sq);
                        }
                        if name == "norm" {
                            acc = self.g.fun(Fun::Sqrt, acc);
                        }
                        Value::Scalar(acc)
                    }
                    "dot" => {
                        if !arity(self, 1) {
                            return Value::Poison;
                        }
                        let Some(other) = same_shape(self, args.first()) else { return Value::Poison };
                        let mut acc = self.g.constant(0.0);
                        for (&a, &b) in data.iter().zip(&other) {
                            let p = self.g.mul(a, b);
                            acc = self.g.add(acc, p);
                        }
                        Value::Scalar(acc)
                    }
                    "component_mul" => {
                        if !arity(self, 1) {
                            return Value::Poison;
                        }
                        let Some(other) = same_shape(self, args.first()) else { return Value::Poison };
                        let out = data.iter().zip(&other).map(|(&a, &b)| self.g.mul(a, b)).collect();
                        Value::mat(rows, cols, out)
                    }
                    "cross" => {
                        if !arity(self, 1) {
                            return Value::Poison;
                        }
                        if rows * cols != 3 || (rows != 1 && cols != 1) {
                            return self.err(at, format!("`cross` needs 3-vectors, not {}", Shape::Matrix(rows, cols).describe()));
                        }
                        let Some(b) = same_shape(self, args.first()) else { return Value::Poison };
                        let a = &data;
                        let mut c = Vec::with_capacity(3);
                        for (i, j) in [(1, 2), (2, 0), (0, 1)] {
                            let l = self.g.mul(a[i], b[j]);
                            let r = self.g.mul(a[j], b[i]);
                            c.push(self.g.sub(l, r));
                        }
                        Value::mat(rows, cols, c)
                    }
                    "transpose" => {
                        if !arity(self, 0) {
                            return Value::Poison;
                        }
                        let mut out = Vec::with_capacity(data.len());
                        // Result is cols×rows; entry (i, j) = original (j, i).
                        for j in 0..rows {
                            for i in 0..cols {
                                out.push(data[i * rows + j]);
                            }
                        }
                        Value::mat(cols, rows, out)
                    }
                    "scale" => {
                        if !arity(self, 1) {
                            return Value::Poison;
                        }
                        match args.first() {
                            Some(Value::Scalar(s)) => {
                                let out = data.iter().map(|&d| self.g.mul(*s, d)).collect();
                                Value::mat(rows, cols, out)
                            }
                            Some(v) => self.err(at, format!("`scale` takes a scalar, not {}", v.describe())),
                            None => Value::Poison,
                        }
                    }
                    _ if SCALAR_METHODS.split(' ').any(|m| m == name) => self.err(&method,
                        format!("`{name}` applies to scalars, but its receiver is {}: apply it to each component", Shape::Matrix(rows, cols).describe()),
                    ),
                    _ => self.err(&method,
                        format!("unknown method `{name}` on {}: the model language supports {MATRIX_METHODS}", Shape::Matrix(rows, cols).describe()),
                    ),
                }
            }
            Value::Struct { name: s, .. } => self.err(
                &method,
                format!("a `{s}` has no method `{name}`: access its fields instead"),
            ),
            Value::Poison => Value::Poison,
        }
    }
}

const SCALAR_METHODS: &str = "sin cos tan asin acos atan atan2 sinh cosh tanh exp ln log10 sqrt cbrt powi powf abs signum hypot recip mul_add to_radians to_degrees";
const MATRIX_METHODS: &str = "norm norm_squared dot cross transpose component_mul scale";
