//! Lowering: symbolic evaluation of a model function's body into the expression graph.
//!
//! Every Rust value of the model language becomes a [`Value`]: a scalar node, a matrix of nodes
//! (column-major, as nalgebra stores it), or a struct of values. Operations follow nalgebra's
//! meaning and check shapes; calls to the module's plain functions are inlined. Anything outside
//! the language is reported at its span with what to write instead, and lowering goes on so that
//! all errors of a model are reported together.

use std::collections::HashMap;

use quote::ToTokens;
use syn::{BinOp, Expr, Lit, Member, Pat, Stmt, UnOp};

use crate::diag::{Errors, Site};
use crate::ir::{Fun, Fun2, Graph, Id};
use crate::model::{segment_shape, Function, Model, Ns, Shape, Ty};

/// A symbolic value.
#[derive(Debug, Clone, PartialEq)]
pub enum Value {
    /// An f64 expression.
    Scalar(Id),
    /// An integer literal (indices, `powi` exponents).
    Int(i64),
    /// An r×c matrix of expressions, column-major.
    Mat {
        /// Rows.
        rows: usize,
        /// Columns.
        cols: usize,
        /// Entries, column-major.
        data: Vec<Id>,
    },
    /// A struct of the module.
    Struct {
        /// Struct name.
        name: String,
        /// Field values in declaration order.
        fields: Vec<(String, Value)>,
    },
    /// The result of an expression that already had an error: operations on it give it back
    /// without reporting again.
    Poison,
}

impl Value {
    /// Describe for diagnostics.
    pub fn describe(&self) -> String {
        match self {
            Value::Scalar(_) => Shape::Scalar.describe(),
            Value::Int(_) => "an integer".into(),
            Value::Mat { rows, cols, .. } => Shape::Matrix(*rows, *cols).describe(),
            Value::Struct { name, .. } => format!("a `{name}`"),
            Value::Poison => "an erroneous value".into(),
        }
    }

    /// Flatten into scalar nodes in layout order, if the value has no poison or integers.
    pub fn flatten(&self, out: &mut Vec<Id>) -> bool {
        match self {
            Value::Scalar(id) => {
                out.push(*id);
                true
            }
            Value::Mat { data, .. } => {
                out.extend_from_slice(data);
                true
            }
            Value::Struct { fields, .. } => fields.iter().all(|(_, v)| v.flatten(out)),
            Value::Int(_) | Value::Poison => false,
        }
    }

    fn mat(rows: usize, cols: usize, data: Vec<Id>) -> Self {
        Value::Mat { rows, cols, data }
    }
}

/// Build the value of a type from consecutive symbols starting at `next`.
pub fn symbolic_value(model: &Model, ty: &Ty, g: &mut Graph, next: &mut u32) -> Value {
    let mut take = |g: &mut Graph| {
        let id = g.sym(*next);
        *next += 1;
        id
    };
    match ty {
        Ty::Shape(Shape::Scalar) => Value::Scalar(take(g)),
        Ty::Shape(Shape::Matrix(r, c)) => Value::mat(*r, *c, (0..r * c).map(|_| take(g)).collect()),
        Ty::Struct(name) => {
            let fields = model
                .struct_named(name)
                .map(|s| {
                    s.fields
                        .iter()
                        .map(|f| {
                            let v = symbolic_value(model, &Ty::Shape(f.shape), g, next);
                            (f.ident.to_string(), v)
                        })
                        .collect()
                })
                .unwrap_or_default();
            Value::Struct {
                name: name.clone(),
                fields,
            }
        }
    }
}

/// Whether a value has the shape of a type.
pub fn conforms(model: &Model, v: &Value, ty: &Ty) -> bool {
    match (v, ty) {
        (Value::Poison, _) => true,
        (Value::Scalar(_), Ty::Shape(Shape::Scalar)) => true,
        (Value::Mat { rows, cols, .. }, Ty::Shape(Shape::Matrix(r, c))) => rows == r && cols == c,
        (Value::Struct { name, .. }, Ty::Struct(n)) => name == n,
        _ => {
            let _ = model;
            false
        }
    }
}

fn describe_ty(ty: &Ty) -> String {
    match ty {
        Ty::Shape(s) => s.describe(),
        Ty::Struct(n) => format!("a `{n}`"),
    }
}

const SCALAR_METHODS: &str = "sin cos tan asin acos atan atan2 sinh cosh tanh exp ln log10 sqrt cbrt powi powf abs signum hypot recip mul_add to_radians to_degrees";
const MATRIX_METHODS: &str = "norm norm_squared dot cross transpose component_mul scale";

/// Lowers function bodies of one model into one graph.
pub struct Lowerer<'a> {
    model: &'a Model,
    /// The graph being built.
    pub g: &'a mut Graph,
    errors: &'a mut Errors,
    stack: Vec<String>,
    /// Where the names of the body being lowered are resolved (an inlined helper of another
    /// model sees that model's names).
    scopes: Vec<Ns>,
    consts: HashMap<(Ns, String), Value>,
}

type Env = Vec<HashMap<String, Value>>;

/// Where an error is reported: a syntax node, underlined whole.
type At<'a> = &'a dyn ToTokens;

fn lookup<'e>(env: &'e Env, name: &str) -> Option<&'e Value> {
    env.iter().rev().find_map(|s| s.get(name))
}

impl<'a> Lowerer<'a> {
    /// A lowerer writing into `g` and reporting into `errors`.
    pub fn new(model: &'a Model, g: &'a mut Graph, errors: &'a mut Errors) -> Self {
        Self {
            model,
            g,
            errors,
            stack: Vec::new(),
            scopes: Vec::new(),
            consts: HashMap::new(),
        }
    }

    /// The namespace of the body being lowered.
    fn ns(&self) -> Ns {
        self.scopes.last().copied().unwrap_or(Ns::Local)
    }

    /// Report at a syntax node (the whole node is underlined) and give poison.
    fn err(&mut self, at: At<'_>, msg: impl std::fmt::Display) -> Value {
        self.errors.list.push(syn::Error::new_spanned(at, msg));
        Value::Poison
    }

    /// Report at one span and give poison.
    fn err_at(&mut self, span: impl Into<Site>, msg: impl std::fmt::Display) -> Value {
        self.errors.at(span, msg);
        Value::Poison
    }

    /// Lower a call of the module's function `f` with argument values; checks the result against
    /// the return type.
    pub fn call(&mut self, f: &Function, args: Vec<Value>, at: At<'_>) -> Value {
        self.call_in(Ns::Local, f, args, at)
    }

    /// Lower a call of `f`, a function of namespace `ns`.
    fn call_in(&mut self, ns: Ns, f: &Function, args: Vec<Value>, at: At<'_>) -> Value {
        let name = f.ident.to_string();
        let key = match ns {
            Ns::Local => name.clone(),
            Ns::Imported(k) => format!("{k}::{name}"),
        };
        if self.stack.contains(&key) {
            return self.err(
                at,
                format!("`{name}` calls itself: recursion cannot be inlined into a model"),
            );
        }
        self.stack.push(key);
        let mut scope = HashMap::new();
        for (a, v) in f.args.iter().zip(args) {
            scope.insert(a.ident.to_string(), v);
        }
        let mut env = vec![scope];
        self.scopes.push(ns);
        let out = self.block(&f.body, &mut env);
        self.scopes.pop();
        self.stack.pop();
        if !conforms(self.model, &out, &f.ret) {
            return self.err_at(
                f.ret_site,
                format!(
                    "`{name}` is declared to return {} but its body gives {}",
                    describe_ty(&f.ret),
                    out.describe()
                ),
            );
        }
        out
    }

    fn block(&mut self, b: &syn::Block, env: &mut Env) -> Value {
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
                                let structs: Vec<String> = match self.ns() {
                                    Ns::Local => self
                                        .model
                                        .structs
                                        .iter()
                                        .map(|s| s.ident.to_string())
                                        .collect(),
                                    Ns::Imported(_) => Vec::new(),
                                };
                                let consts = self.model.consts_of(self.ns());
                                match crate::model::parse_type(ty, &structs, consts) {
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

    fn int_value(&mut self, e: &Expr) -> Option<i64> {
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

    fn neg(&mut self, v: Value, at: At<'_>) -> Value {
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
            Value::Poison => Value::Poison,
        }
    }

    fn int_in_float(&mut self, at: At<'_>, i: i64) -> Value {
        self.err(
            at,
            format!("integer `{i}` in floating-point arithmetic: write `{i}.0`"),
        )
    }

    fn binary(&mut self, op: &BinOp, l: Value, r: Value, at: At<'_>) -> Value {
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

    fn path(&mut self, p: &syn::ExprPath, env: &mut Env) -> Value {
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

    fn const_value(&mut self, name: &str, at: At<'_>) -> Option<Value> {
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

    fn field(&mut self, base: Value, member: &Member, at: At<'_>) -> Value {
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

    fn index(&mut self, base: Value, index: &Expr, at: At<'_>) -> Value {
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

    fn method(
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

    fn call_expr(&mut self, c: &syn::ExprCall, env: &mut Env) -> Value {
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

    fn struct_lit(&mut self, s: &syn::ExprStruct, env: &mut Env) -> Value {
        let name = s
            .path
            .segments
            .last()
            .map(|x| x.ident.to_string())
            .unwrap_or_default();
        let own = self.ns() == Ns::Local;
        let Some(def) = self.model.struct_named(&name).filter(|_| own).cloned() else {
            return self.err(&s.path, format!("`{name}` is not a struct of this module"));
        };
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
                    if !conforms(self.model, v, &Ty::Shape(f.shape)) {
                        self.err(
                            sp,
                            format!(
                                "field `{fname}` of `{name}` is {} but the value is {}",
                                f.shape.describe(),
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

/// Bind every name of a pattern to poison, so that an unsupported `let` gives one error only.
fn poison_names(p: &Pat, env: &mut Env) {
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
