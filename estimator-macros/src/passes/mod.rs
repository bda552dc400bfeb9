//! The passes over the IR. [`compile`] runs them in order: lower (syn → graph), diff (Jacobians,
//! simplified as nodes are built), for a state with rotations the contraction into its tangent
//! space ([`tangent`]) and the polynomial normal form of the entries ([`poly`]), the first-order
//! form of `#[process(first_order)]` ([`first_order`]), and cse (what becomes a `let`),
//! verifying the graph after each.

pub mod cse;
pub mod diff;
mod first_order;
pub mod lower;
mod poly;
pub mod simplify;
mod tangent;

use proc_macro2::Span;
use syn::Ident;

use crate::check::{first_param, Checked};
use crate::diag::Errors;
use crate::ir::print::{Names, Printer};
use crate::ir::rule::Rule;
use crate::ir::{Graph, Id};
use crate::model::Struct;
use crate::model::{FnKind, Function, Shape, Ty};
use diff::Differentiator;
use lower::{symbolic_value, Lowerer, Value};

/// Where a symbol's value comes from in generated code.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Source {
    /// Component i of the state vector.
    State(usize),
    /// Component i of the input vector.
    Input(usize),
    /// A runtime parameter, the fields leading to the value in a struct of parameters, and
    /// the component for a vector or matrix (column-major).
    Param(Ident, Vec<Ident>, Option<usize>),
    /// Component (w, i, j, k by 0..4) of a rotation parameter, with the fields leading to it.
    ParamRotation(Ident, Vec<Ident>, usize),
}

/// A runtime parameter of a model function.
#[derive(Debug, Clone)]
pub struct Param {
    /// Its name.
    pub ident: Ident,
    /// Its type as written (without `&`).
    pub ty: syn::Type,
    /// Its components' names and sizes: itself, or the fields of a struct of parameters
    /// (embedded structs flattened).
    pub fields: Vec<(String, usize)>,
}

/// A Jacobian: dense rows of nodes, zero nodes being structural zeros.
#[derive(Debug, Clone)]
pub struct JacobianIr {
    /// `F`, `G` or `H`.
    pub name: &'static str,
    /// `x` or `u`.
    pub wrt: &'static str,
    /// Column names.
    pub col_names: Vec<String>,
    /// Row names (the outputs; for a process of a state with rotations, the tangent's).
    pub row_names: Vec<String>,
    /// Entries, row-major.
    pub rows: Vec<Vec<Id>>,
}

impl JacobianIr {
    /// Structurally nonzero entries of row i with whether each is exactly one.
    pub fn row_structure(&self, g: &Graph, i: usize) -> Vec<(usize, bool)> {
        self.rows[i]
            .iter()
            .enumerate()
            .filter(|(_, &id)| !g.is_const(id, 0.0))
            .map(|(k, &id)| (k, g.is_const(id, 1.0)))
            .collect()
    }
}

/// Where a rewrite was applied.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Place {
    /// While lowering the body: the function's value (and so every Jacobian derived from it).
    Value,
    /// While differentiating: entry (row, col) of the Jacobian named `jacobian`.
    Entry {
        /// `F`, `G` or `H`.
        jacobian: &'static str,
        /// The output.
        row: usize,
        /// The component differentiated by.
        col: usize,
    },
}

/// An application of a rule that can change a value at a finite point, and where it was made.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RuleUse {
    /// The rule.
    pub rule: Rule,
    /// The quotient it rewrote, printed (`(a - b)/(a - b)`).
    pub input: String,
    /// Where.
    pub place: Place,
}

/// A model function compiled to a graph with its outputs and Jacobians.
pub struct Lowered {
    /// The user's function.
    pub func: Function,
    /// The graph.
    pub g: Graph,
    /// Printable symbol names.
    pub names: Names,
    /// How generated code loads each symbol.
    pub sources: Vec<Source>,
    /// Runtime parameters.
    pub params: Vec<Param>,
    /// Output nodes (flattened).
    pub outputs: Vec<Id>,
    /// Output names.
    pub output_names: Vec<String>,
    /// `[F, G]` or `[H]`.
    pub jacobians: Vec<JacobianIr>,
    /// State dimension: of its error (tangent) space where it has rotations, the dimension of F.
    pub nx: usize,
    /// Number of stored state components (the state's symbols; `nx` without rotations).
    pub ns: usize,
    /// Whether the state has rotation fields: the generated functions are then the error-state
    /// model at a nominal point.
    pub rotation: bool,
    /// Input dimension (0 for measurements and input-less processes).
    pub nu: usize,
    /// The applications of rules that can change a value at a finite point, each once per
    /// place, in the order made.
    pub rule_uses: Vec<RuleUse>,
}

impl Lowered {
    /// Infix and LaTeX of one node.
    pub fn print(&self, id: Id) -> (String, String) {
        (
            Printer::infix(&self.g, &self.names).print(id),
            Printer::latex(&self.g, &self.names).print(id),
        )
    }
}

fn verify(g: &Graph, stage: &str, span: Span, errors: &mut Errors) -> bool {
    if cfg!(any(test, debug_assertions)) {
        if let Err(e) = g.verify() {
            errors.at(
                span,
                format!("internal error in #[model] after {stage}: {e}; please report this model"),
            );
            return false;
        }
    }
    true
}

/// Lower, differentiate and verify one model function.
pub fn compile(c: &Checked<'_>, f: &Function, errors: &mut Errors) -> Option<Lowered> {
    let model = c.model;
    // Only a function whose signature passed the checks is lowered (its problems are reported
    // already): the state first, the input (if any) second, structs without field errors.
    let state_ok =
        matches!(f.args.first().map(|a| &a.ty), Some(Ty::Struct(n)) if c.state.ident == n);
    let input_ok = match (f.kind, f.args.get(1).map(|a| &a.ty)) {
        (FnKind::Process, Some(Ty::Struct(n))) => c.input.is_some_and(|i| i.ident == n),
        _ => true,
    };
    let ret_ok = match &f.ret {
        Ty::Struct(n) => model.struct_ok(n),
        Ty::Shape(_) => true,
    };
    let structs_ok = model.struct_ok(&c.state.ident.to_string())
        && c.input
            .is_none_or(|i: &Struct| model.struct_ok(&i.ident.to_string()));
    let params_ok = f.args.iter().skip(first_param(f)).all(|a| match &a.ty {
        Ty::Shape(_) => true,
        Ty::Struct(n) => model.struct_ok(n),
    });
    if !(state_ok && input_ok && ret_ok && structs_ok && params_ok) {
        return None;
    }
    let mut g = Graph::new();
    let mut names_raw: Vec<(String, &str)> = Vec::new();
    // The parameter whose struct a name is a field of (a duplicate gets it as its prefix).
    let mut owners: Vec<Option<String>> = Vec::new();
    let mut sources = Vec::new();
    let mut next = 0u32;
    let state_ty = Ty::Struct(c.state.ident.to_string());
    let x = symbolic_value(model, &state_ty, &mut g, &mut next);
    for (i, n) in c.state.component_names().into_iter().enumerate() {
        names_raw.push((n, "x"));
        sources.push(Source::State(i));
    }
    let nx = next as usize;
    let mut args = vec![x];
    let mut nu = 0;
    if f.kind == FnKind::Process {
        if let Some(input) = c.input {
            let start = next;
            let u = symbolic_value(
                model,
                &Ty::Struct(input.ident.to_string()),
                &mut g,
                &mut next,
            );
            nu = (next - start) as usize;
            for (i, n) in input.component_names().into_iter().enumerate() {
                names_raw.push((n, "u"));
                sources.push(Source::Input(i));
            }
            args.push(u);
        }
    }
    let mut params = Vec::new();
    let p_start = names_raw.len();
    for a in f.args.iter().skip(first_param(f)) {
        let v = symbolic_value(model, &a.ty, &mut g, &mut next);
        // The components: the value itself, or each field of a struct of parameters.
        let leaves: Vec<(Vec<Ident>, Ident, Shape)> = match &a.ty {
            Ty::Shape(shape) => vec![(Vec::new(), a.ident.clone(), *shape)],
            Ty::Struct(n) => model
                .struct_named(n)
                .map(|s| {
                    s.leaves
                        .iter()
                        .map(|l| {
                            let mut path = l.path.clone();
                            path.push(l.field.ident.clone());
                            (path, l.field.ident.clone(), l.field.shape)
                        })
                        .collect()
                })
                .unwrap_or_default(),
        };
        let fields: Vec<(String, usize)> = leaves
            .iter()
            .map(|(_, n, sh)| (n.to_string(), sh.len()))
            .collect();
        for (path, name, shape) in leaves {
            match shape {
                Shape::Scalar => {
                    names_raw.push((name.to_string(), "p"));
                    owners.push((!path.is_empty()).then(|| a.ident.to_string()));
                    sources.push(Source::Param(a.ident.clone(), path, None));
                }
                Shape::Rotation => {
                    for (k, c) in ["w", "i", "j", "k"].iter().enumerate() {
                        names_raw.push((format!("{name}.{c}"), "p"));
                        owners.push((!path.is_empty()).then(|| a.ident.to_string()));
                        sources.push(Source::ParamRotation(a.ident.clone(), path.clone(), k));
                    }
                }
                Shape::Matrix(r, cols) => {
                    for j in 0..cols {
                        for i in 0..r {
                            let k = j * r + i;
                            let n = if cols == 1 || r == 1 {
                                format!("{name}[{k}]")
                            } else {
                                format!("{name}[{i},{j}]")
                            };
                            names_raw.push((n, "p"));
                            owners.push((!path.is_empty()).then(|| a.ident.to_string()));
                            sources.push(Source::Param(a.ident.clone(), path.clone(), Some(k)));
                        }
                    }
                }
            }
        }
        params.push(Param {
            ident: a.ident.clone(),
            ty: a.ty_tokens.clone(),
            fields,
        });
        args.push(v);
    }
    // Names that occur twice (a state and an input field of one name) get their argument prefix.
    let mut names = Names::default();
    for (k, (n, who)) in names_raw.iter().enumerate() {
        let dup = names_raw.iter().filter(|(m, _)| m == n).count() > 1;
        let arg = match *who {
            "x" => f.args.first().map(|a| a.ident.to_string()),
            "u" => f.args.get(1).map(|a| a.ident.to_string()),
            _ => k
                .checked_sub(p_start)
                .and_then(|i| owners.get(i).cloned().flatten()),
        };
        match (dup, arg) {
            (true, Some(a)) => names.push(&format!("{a}.{n}")),
            _ => names.push(n),
        }
    }

    let before = errors.list.len();
    let out = {
        let mut l = Lowerer::new(model, &mut g, errors);
        l.call(f, args, &f.ident)
    };
    if errors.list.len() > before || matches!(out, Value::Poison) {
        return None;
    }
    if !verify(&g, "lowering", f.ident.span(), errors) {
        return None;
    }
    let mut outputs = Vec::new();
    if !out.flatten(&mut outputs) {
        errors.at(f.ret_site, "the function's value could not be flattened");
        return None;
    }
    let output_names = match &f.ret {
        Ty::Struct(n) => model
            .struct_named(n)
            .map(|s| s.component_names())
            .unwrap_or_default(),
        Ty::Shape(Shape::Scalar) => vec![f.ident.to_string()],
        Ty::Shape(s) => (0..s.len()).map(|i| format!("{}[{i}]", f.ident)).collect(),
    };

    // Every rewrite made while lowering is in the value; one made while differentiating is in
    // each entry whose derivative it went into.
    let mut places: Vec<(usize, Place)> = (0..g.singular_rewrites().len())
        .map(|k| (k, Place::Value))
        .collect();
    let mut d = Differentiator::new();
    let mut jac = |name: &'static str,
                   wrt: &'static str,
                   range: std::ops::Range<usize>,
                   g: &mut Graph,
                   places: &mut Vec<(usize, Place)>| {
        let mut rows = Vec::with_capacity(outputs.len());
        for (row, &o) in outputs.iter().enumerate() {
            let mut entries = Vec::with_capacity(range.len());
            for (col, s) in range.clone().enumerate() {
                entries.push(d.diff(g, o, s as u32));
                let at = Place::Entry {
                    jacobian: name,
                    row,
                    col,
                };
                places.extend(d.rewrites(o, s as u32).iter().map(|&k| (k, at)));
            }
            rows.push(entries);
        }
        JacobianIr {
            name,
            wrt,
            col_names: range.map(|s| names.infix[s].clone()).collect(),
            row_names: output_names.clone(),
            rows,
        }
    };
    let mut jacobians = if f.kind == FnKind::Process {
        vec![
            jac("F", "x", 0..nx, &mut g, &mut places),
            jac("G", "u", nx..nx + nu, &mut g, &mut places),
        ]
    } else {
        vec![jac("H", "x", 0..nx, &mut g, &mut places)]
    };
    let ns = nx;
    let rotation = c.state.has_rotation();
    let nx = if rotation {
        tangent::contract(&mut g, c.state, &outputs, f.kind, &mut jacobians);
        c.state.tangent_dim()
    } else {
        nx
    };
    if f.first_order {
        let dt = f.dt.as_ref().and_then(|dt| {
            sources.iter().position(
                |s| matches!(s, Source::Param(p, path, None) if p == dt && path.is_empty()),
            )
        });
        match dt {
            Some(k) => first_order::linearise(&mut g, k as u32, &mut jacobians),
            None => {
                errors.at(
                    f.ident.span(),
                    "#[process(first_order)] takes F and G to first order in the step length: the process needs a runtime parameter `dt: f64` (or another f64 argument marked `#[dt]`)",
                );
                return None;
            }
        }
    }
    if rotation {
        // The entries in polynomial normal form, each rotation (of the state or a parameter)
        // of unit norm.
        let mut units: Vec<[Id; 4]> = Vec::new();
        let mut s = 0u32;
        for l in &c.state.leaves {
            if l.field.shape == Shape::Rotation {
                units.push([g.sym(s), g.sym(s + 1), g.sym(s + 2), g.sym(s + 3)]);
            }
            s += l.field.shape.len() as u32;
        }
        for (k, src) in sources.iter().enumerate() {
            if matches!(src, Source::ParamRotation(_, _, 0)) {
                let k = k as u32;
                units.push([g.sym(k), g.sym(k + 1), g.sym(k + 2), g.sym(k + 3)]);
            }
        }
        let mut memo = std::collections::HashMap::new();
        for j in jacobians.iter_mut() {
            for row in j.rows.iter_mut() {
                for e in row.iter_mut() {
                    *e = poly::normalize(&mut g, *e, &units, &mut memo);
                }
            }
        }
    }
    if !verify(&g, "differentiation", f.ident.span(), errors) {
        return None;
    }
    let printer = Printer::infix(&g, &names);
    let mut rule_uses: Vec<RuleUse> = Vec::new();
    for (k, place) in places {
        let r = g.singular_rewrites()[k];
        let used = RuleUse {
            rule: r.rule,
            input: printer.quotient(r.num, r.den),
            place,
        };
        if !rule_uses.contains(&used) {
            rule_uses.push(used);
        }
    }
    Some(Lowered {
        func: f.clone(),
        g,
        names,
        sources,
        params,
        outputs,
        output_names,
        jacobians,
        nx,
        ns,
        rotation,
        nu,
        rule_uses,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use quote::quote;

    /// Every function of a model, compiled; the model must have no errors.
    fn compiled(module: proc_macro2::TokenStream) -> Vec<Lowered> {
        let module: syn::ItemMod = syn::parse2(module).expect("a module");
        let mut errors = Errors::default();
        let model = crate::model::parse(module, &[], &mut errors).expect("the model parses");
        let c = crate::check::check(&model, &mut errors).expect("the model checks");
        let functions = c.process.iter().chain(&c.measurements).copied();
        let out: Vec<Lowered> = functions
            .filter_map(|f| compile(&c, f, &mut errors))
            .collect();
        assert!(errors.is_empty(), "{:?}", errors.combined());
        out
    }

    fn uses(l: &Lowered) -> Vec<(Rule, &str, Place)> {
        l.rule_uses
            .iter()
            .map(|u| (u.rule, u.input.as_str(), u.place))
            .collect()
    }

    #[test]
    fn value_changing_rewrites_are_recorded_with_their_place() {
        let lowered = compiled(quote! {
            mod m {
                pub struct State { pub a: f64, pub b: f64 }
                #[process]
                pub fn step(x: &State) -> State {
                    State { a: x.a, b: 0.5 * x.a * x.a / x.a + x.b }
                }
                #[measurement(std = 1.0)]
                pub fn z(x: &State) -> f64 {
                    (x.a - x.b) / (x.a - x.b) + x.b
                }
                #[measurement(std = 1.0)]
                pub fn plain(x: &State) -> f64 {
                    x.a / x.b
                }
            }
        });
        let [step, z, plain] = lowered.as_slice() else {
            panic!("three functions")
        };
        // F[1,0] = ∂b'/∂a = a/a − (0.5 a²)/a²: both quotients rewritten, in that entry only.
        let f10 = Place::Entry {
            jacobian: "F",
            row: 1,
            col: 0,
        };
        assert_eq!(
            uses(step),
            [
                (Rule::DivSelf, "a/a", f10),
                (Rule::DivCancel, "(0.5*a^2)/a^2", f10)
            ]
        );
        assert_eq!(uses(z), [(Rule::DivSelf, "(a - b)/(a - b)", Place::Value)]);
        assert!(uses(plain).is_empty());
        // The counts include every rule applied, value-changing or not.
        assert_eq!(z.g.applied(Rule::DivSelf), 1);
        assert!(step.g.applied(Rule::CollectPowers) >= 1);
    }
}
