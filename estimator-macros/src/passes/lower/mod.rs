//! Lowering: symbolic evaluation of a model function's body into the expression graph.
//!
//! Every Rust value of the model language becomes a [`Value`]: a scalar node, a matrix of nodes
//! (column-major, as nalgebra stores it), or a struct of values. Operations follow nalgebra's
//! meaning and check shapes; calls to the module's plain functions are inlined. Anything outside
//! the language is reported at its span with what to write instead, and lowering goes on so that
//! all errors of a model are reported together.

//!
//! [`Lowerer::call`] is the entry point; a body is lowered by statements ([`block`]),
//! expressions and operators ([`expr`]), names, fields and indices ([`names`]), method calls
//! ([`method`]) and calls of functions, constructors and struct literals ([`call`]).

mod block;
mod call;
mod expr;
mod method;
mod names;
pub mod rotation;

use std::collections::HashMap;

use quote::ToTokens;

use crate::diag::{Errors, Site};
use crate::ir::{Graph, Id};
use crate::model::{Function, Model, Ns, Shape, Ty};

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
    /// A rotation, `UnitQuaternion<f64>`: (w, i, j, k).
    Quat([Id; 4]),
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
            Value::Quat(_) => Shape::Rotation.describe(),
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
            Value::Quat(q) => {
                out.extend_from_slice(q);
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
        Ty::Shape(Shape::Rotation) => Value::Quat([take(g), take(g), take(g), take(g)]),
        Ty::Struct(name) => {
            let fields = model
                .struct_named(name)
                .map(|s| {
                    s.fields
                        .iter()
                        .map(|f| {
                            let v = symbolic_value(model, &f.model_ty(), g, next);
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
        (Value::Quat(_), Ty::Shape(Shape::Rotation)) => true,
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
}
