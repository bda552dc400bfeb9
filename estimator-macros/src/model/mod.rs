//! syn → model: the module's structs, consts and functions, with their spans, and the noise
//! declarations. Our own attributes are removed from the items given back to the compiler.
//!
//! This file holds what the model is; [`types`] reads the types the model language knows
//! (f64, nalgebra's fixed-size matrices, the module's structs) and [`parse`] reads the module's
//! items into a [`Model`].

mod parse;
mod types;

use syn::{Expr, Ident, ItemMod, Type};

use crate::diag::Site;

pub use parse::parse;
pub use types::{parse_type, segment_shape};

/// The shape of a value: a scalar, or an r×c matrix (a vector is r×1).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Shape {
    /// `f64`.
    Scalar,
    /// An r×c nalgebra matrix; vectors are r×1, row vectors 1×c.
    Matrix(usize, usize),
    /// `UnitQuaternion<f64>`: a rotation, stored as its four components (w, i, j, k), whose
    /// error (tangent) is a 3-vector.
    Rotation,
}

impl Shape {
    /// Number of scalar components stored (a rotation's four).
    pub fn len(self) -> usize {
        match self {
            Shape::Scalar => 1,
            Shape::Matrix(r, c) => r * c,
            Shape::Rotation => 4,
        }
    }

    /// Number of components of its error, the tangent space (a rotation's three).
    pub fn tangent_len(self) -> usize {
        match self {
            Shape::Rotation => 3,
            s => s.len(),
        }
    }

    /// Human description for diagnostics.
    pub fn describe(self) -> String {
        match self {
            Shape::Scalar => "a scalar (f64)".into(),
            Shape::Matrix(1, 1) => "a 1×1 matrix".into(),
            Shape::Matrix(r, 1) => format!("a {r}-vector"),
            Shape::Matrix(1, c) => format!("a {c}-row vector"),
            Shape::Matrix(r, c) => format!("a {r}×{c} matrix"),
            Shape::Rotation => "a rotation (UnitQuaternion<f64>)".into(),
        }
    }
}

/// A type as the model language knows it.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Ty {
    /// f64 or a fixed-size nalgebra matrix.
    Shape(Shape),
    /// A struct of the module, by name.
    Struct(String),
}

/// The components of a measurement that `#[measurement(…)]` marks as angles.
#[derive(Debug, Clone, Default)]
pub enum Angle {
    /// None (a struct's `#[angle]` fields still are).
    #[default]
    None,
    /// `angle`: every component.
    All,
    /// `angle = [i, …]`: these components of z (0-based), each with its span.
    Components(Vec<(usize, proc_macro2::Span)>),
}

/// A noise declaration: one standard deviation for every component, or one per component.
#[derive(Debug, Clone)]
pub struct NoiseSpec {
    /// The expressions given (one, or one per component).
    pub stds: Vec<Expr>,
    /// The whole attribute.
    pub site: Site,
}

/// A field of a model struct.
#[derive(Debug, Clone)]
pub struct Field {
    /// Its name.
    pub ident: Ident,
    /// Its shape (for an embedded struct, its components as one column).
    pub shape: Shape,
    /// `#[flatten] pub ins: Ins15`: the field embeds the model struct of that (canonical) name;
    /// its components, names, units and noise carry over.
    pub embed: Option<String>,
    /// Its type as written.
    pub ty: Type,
    /// `#[noise(std = …)]`: white noise on an input.
    pub noise: Option<NoiseSpec>,
    /// `#[random_walk(std = …)]`: random-walk driving noise on a state.
    pub random_walk: Option<NoiseSpec>,
    /// `#[unit("m/s")]`: the unit of every component of the field.
    pub unit: Option<String>,
    /// `#[angle]`: every component is an angle in radians (wrapped innovations, circular means).
    pub angle: bool,
}

impl Field {
    /// Its type in the model language.
    pub fn model_ty(&self) -> Ty {
        match &self.embed {
            Some(s) => Ty::Struct(s.clone()),
            None => Ty::Shape(self.shape),
        }
    }
}

/// A scalar, vector or matrix component block of a struct after embedded structs are
/// flattened: the field, and the fields leading to it (`x.ins.dp` is `[ins]` then `dp`).
#[derive(Debug, Clone)]
pub struct LeafField {
    /// The embedding fields, outermost first (empty for a field of the struct itself).
    pub path: Vec<Ident>,
    /// The field holding the components.
    pub field: Field,
}

/// A struct of the module (or one another model's `#[helpers] use` brings in) whose fields
/// are f64, fixed-size matrices or embedded model structs.
#[derive(Debug, Clone)]
pub struct Struct {
    /// Its name in this module (the canonical name, for an imported struct nobody named a
    /// hidden one).
    pub ident: Ident,
    /// Its fields in declaration order.
    pub fields: Vec<Field>,
    /// Problems with its fields, reported when a model function uses the struct.
    pub errors: Vec<syn::Error>,
    /// Positions (among the declared fields) of the fields whose type is in error.
    pub bad_fields: Vec<usize>,
    /// For a struct of another model: the index of that model in `Model::imports` and the
    /// struct's name there. Its layout is generated in its own model, not here.
    pub origin: Option<(usize, String)>,
    /// The fields with embedded structs flattened, in layout order.
    pub leaves: Vec<LeafField>,
    /// Whether it derives `Clone` (or `Copy`); an imported struct counts as deriving it (its
    /// own model checked what it needs).
    pub clone: bool,
}

impl Struct {
    /// The flattened (tangent) indices of the fields marked `#[angle]`.
    pub fn angle_components(&self) -> Vec<usize> {
        let mut out = Vec::new();
        let mut offset = 0;
        for l in &self.leaves {
            let len = l.field.shape.tangent_len();
            if l.field.angle {
                out.extend(offset..offset + len);
            }
            offset += len;
        }
        out
    }

    /// Flattened dimension (stored: a rotation counts four).
    pub fn dim(&self) -> usize {
        self.leaves.iter().map(|l| l.field.shape.len()).sum()
    }

    /// Dimension of the error (tangent) space: a rotation counts three.
    pub fn tangent_dim(&self) -> usize {
        self.leaves
            .iter()
            .map(|l| l.field.shape.tangent_len())
            .sum()
    }

    /// Whether a field (or an embedded one) is a rotation.
    pub fn has_rotation(&self) -> bool {
        self.leaves.iter().any(|l| l.field.shape == Shape::Rotation)
    }

    /// Names of the tangent components: a rotation `q` is `q[0]`, `q[1]`, `q[2]` (its rotation
    /// vector), every other field as in [`component_names`](Struct::component_names).
    pub fn tangent_names(&self) -> Vec<String> {
        let mut out = Vec::new();
        for f in self.leaves.iter().map(|l| &l.field) {
            match f.shape {
                Shape::Rotation => out.extend((0..3).map(|i| format!("{}[{i}]", f.ident))),
                _ => out.extend(component_names_of(f)),
            }
        }
        out
    }

    /// Component names in flattened order: `d`, `p[0]`, `m[0,1]` (matrices column-major);
    /// the fields of an embedded struct by their own names.
    /// A rotation `q` is `q.w`, `q.i`, `q.j`, `q.k`.
    pub fn component_names(&self) -> Vec<String> {
        self.leaves
            .iter()
            .flat_map(|l| component_names_of(&l.field))
            .collect()
    }
}

/// The stored component names of one field.
fn component_names_of(f: &Field) -> Vec<String> {
    match f.shape {
        Shape::Scalar => vec![f.ident.to_string()],
        Shape::Matrix(r, 1) | Shape::Matrix(1, r) => {
            (0..r).map(|i| format!("{}[{i}]", f.ident)).collect()
        }
        Shape::Matrix(r, c) => (0..c)
            .flat_map(|j| (0..r).map(move |i| format!("{}[{i},{j}]", f.ident)))
            .collect(),
        Shape::Rotation => ["w", "i", "j", "k"]
            .iter()
            .map(|c| format!("{}.{c}", f.ident))
            .collect(),
    }
}

/// What a function is for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FnKind {
    /// `#[process]`.
    Process,
    /// `#[measurement]`.
    Measurement,
    /// A plain function, inlined where it is called.
    Helper,
}

/// A function argument.
#[derive(Debug, Clone)]
pub struct Arg {
    /// Its name.
    pub ident: Ident,
    /// Its type.
    pub ty: Ty,
    /// The type as written, without a leading `&`.
    pub ty_tokens: Type,
    /// The type as written, with its `&`.
    pub site: Site,
}

/// A function of the module.
#[derive(Debug, Clone)]
pub struct Function {
    /// Its name.
    pub ident: Ident,
    /// What it is for.
    pub kind: FnKind,
    /// Its arguments.
    pub args: Vec<Arg>,
    /// Its return type.
    pub ret: Ty,
    /// The return type as written.
    pub ret_site: Site,
    /// Its body.
    pub body: syn::Block,
    /// `#[measurement(std = …)]`.
    pub noise: Option<NoiseSpec>,
    /// `#[measurement(angle)]` or `#[measurement(angle = [i, …])]`: which components of z are
    /// angles in radians.
    pub angle: Angle,
    /// The argument with the step-length role: marked `#[dt]`, else the one named `dt`.
    pub dt: Option<Ident>,
    /// `#[process(first_order)]`: F and G to first order in the step length.
    pub first_order: bool,
}

impl Function {
    /// The argument with the step-length role, if any.
    pub fn dt_arg(&self) -> Option<&Arg> {
        let dt = self.dt.as_ref()?;
        self.args.iter().find(|a| a.ident == *dt)
    }
}

/// A `const` of the module.
#[derive(Debug, Clone)]
pub struct Const {
    /// Its name.
    pub ident: Ident,
    /// Its type (`usize` consts are dimensions and carry `Ty::Shape(Scalar)` with `int`).
    pub ty: Option<Ty>,
    /// The value of a `usize`/integer const.
    pub int: Option<usize>,
    /// The initialiser.
    pub expr: Expr,
    /// The declared type.
    pub ty_site: Site,
}

/// The parsed module.
#[derive(Debug, Clone)]
pub struct Model {
    /// The module as it will be given back: our attributes removed.
    pub module: ItemMod,
    /// Structs usable as state, input or measurement types.
    pub structs: Vec<Struct>,
    /// Consts.
    pub consts: Vec<Const>,
    /// Functions.
    pub functions: Vec<Function>,
    /// Names of every item in the module (for clash checks).
    pub item_names: Vec<Ident>,
    /// Plain functions that cannot be inlined, with the reasons (reported where they are called).
    pub helper_errors: Vec<(String, Vec<syn::Error>)>,
    /// Model functions rejected while parsing (their errors are reported already).
    pub rejected: usize,
    /// The models whose helpers `#[helpers] use` brings in, in the order of their paths.
    pub imports: Vec<Imported>,
    /// The names those `use`s bind one by one (`use m::{gravity, earth_rate as rate}`).
    pub bindings: Vec<Binding>,
    /// The models imported with a glob (`use m::*`), by index into `imports`.
    pub globs: Vec<usize>,
}

/// The helper functions and consts of another `#[model]` module, brought in by
/// `#[helpers] use path::to::model::…;`. Their bodies are resolved among themselves: an imported
/// helper sees the consts and helpers of its own model, never those of the importing one.
#[derive(Debug, Clone)]
pub struct Imported {
    /// The model's path as the `use` writes it, for diagnostics.
    pub path: String,
    /// Its identity (the name of its helper macro): a model imported twice, directly and
    /// through another, is one.
    pub id: String,
    /// The names its own `#[helpers] use`s bind: (name in it, the model's index in
    /// `Model::imports`, name there).
    pub links: Vec<(String, usize, String)>,
    /// The models (indices in `Model::imports`) it imports with a glob.
    pub glob_links: Vec<usize>,
    /// Its consts.
    pub consts: Vec<Const>,
    /// The names of its structs (in `Model::structs` with their `origin`).
    pub structs: Vec<String>,
    /// Its helper functions that can be inlined (and its process and measurement functions,
    /// which another model calls as helpers).
    pub functions: Vec<Function>,
    /// Its helper functions that cannot, with the reasons (reported where they are called).
    pub helper_errors: Vec<(String, Vec<syn::Error>)>,
}

/// A name bound by a `#[helpers] use` in the module.
#[derive(Debug, Clone)]
pub struct Binding {
    /// The name in this module (after `as`).
    pub local: String,
    /// The model it comes from, an index into `Model::imports`.
    pub import: usize,
    /// Its name in that model.
    pub name: String,
}

/// Where names in a body are resolved: the model's own module or an imported model.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Ns {
    /// The `#[model]` module itself (and what its `#[helpers] use`s bring in).
    Local,
    /// An imported model, by index into `Model::imports`: its own helpers and consts only.
    Imported(usize),
}

impl Model {
    /// A struct by its canonical name.
    pub fn struct_named(&self, name: &str) -> Option<&Struct> {
        self.structs.iter().find(|s| s.ident == name)
    }

    /// The struct `name` as seen from a body in `ns`: in the module, its own structs and those
    /// its `#[helpers] use`s name; in an imported model, that model's structs.
    pub fn resolve_struct(&self, ns: Ns, name: &str) -> Option<&Struct> {
        match ns {
            Ns::Local => self.struct_named(name),
            Ns::Imported(k) => self.resolve_struct_in(k, name, 0),
        }
    }

    /// The struct `name` of imported model `k`, or the one its own imports bind under that
    /// name, followed to the model that defines it.
    pub fn resolve_struct_in(&self, k: usize, name: &str, depth: usize) -> Option<&Struct> {
        let own = |model: &Imported, n: &str| {
            let i = self.imports.iter().position(|m| std::ptr::eq(m, model))?;
            self.structs
                .iter()
                .find(|s| s.origin.as_ref().is_some_and(|(j, o)| *j == i && o == n))
        };
        self.resolve_in(k, name, &own, depth).map(|(_, s)| s)
    }

    /// Whether the struct `name` and every struct it embeds have no errors.
    pub fn struct_ok(&self, name: &str) -> bool {
        fn ok(m: &Model, name: &str, depth: usize) -> bool {
            let Some(s) = m.struct_named(name) else {
                return false;
            };
            depth < 64
                && s.errors.is_empty()
                && s.fields
                    .iter()
                    .filter_map(|f| f.embed.as_deref())
                    .all(|e| ok(m, e, depth + 1))
        }
        ok(self, name, 0)
    }

    /// The structs `name` embeds, directly or not, each once (with no cycle).
    pub fn embedded(&self, name: &str) -> Vec<&Struct> {
        let mut out: Vec<&Struct> = Vec::new();
        let mut todo = vec![name.to_owned()];
        while let Some(n) = todo.pop() {
            let Some(s) = self.struct_named(&n) else {
                continue;
            };
            for e in s.fields.iter().filter_map(|f| f.embed.as_deref()) {
                if let Some(t) = self.struct_named(e) {
                    if !out.iter().any(|o| o.ident == t.ident) && t.ident != name {
                        out.push(t);
                        todo.push(e.to_owned());
                    }
                }
            }
        }
        out
    }

    /// The struct names a type written in a body of `ns` may use, and each one's canonical
    /// name.
    pub fn struct_names_in(&self, ns: Ns) -> Vec<(String, String)> {
        match ns {
            Ns::Local => self
                .structs
                .iter()
                .map(|s| s.ident.to_string())
                .filter(|n| !n.starts_with("__estimator_import"))
                .map(|n| (n.clone(), n))
                .collect(),
            Ns::Imported(k) => {
                let mut out: Vec<(String, String)> = self
                    .structs
                    .iter()
                    .filter_map(|s| match &s.origin {
                        Some((i, n)) if *i == k => Some((n.clone(), s.ident.to_string())),
                        _ => None,
                    })
                    .collect();
                for (l, _, _) in self.imports.get(k).map_or(&[][..], |i| &i.links) {
                    if let Some(s) = self.resolve_struct_in(k, l, 0) {
                        out.push((l.clone(), s.ident.to_string()));
                    }
                }
                out
            }
        }
    }

    /// A function by name.
    pub fn function_named(&self, name: &str) -> Option<&Function> {
        self.functions.iter().find(|f| f.ident == name)
    }

    /// A const by name.
    pub fn const_named(&self, name: &str) -> Option<&Const> {
        self.consts.iter().find(|c| c.ident == name)
    }

    /// Resolve `name` as seen from a body in `ns`: the module's own item first, then a name
    /// bound by a `#[helpers] use`, then the glob-imported models in order (a local item shadows
    /// a glob import, as in Rust). `local` and `imported` look an item up by its own name in the
    /// module and in an imported model; the namespace of the item found is given with it.
    fn resolve<'a, T: 'a>(
        &'a self,
        ns: Ns,
        name: &str,
        local: impl Fn(&str) -> Option<T>,
        imported: impl Fn(&'a Imported, &str) -> Option<T>,
    ) -> Option<(Ns, T)> {
        match ns {
            Ns::Imported(k) => self.resolve_in(k, name, &imported, 0),
            Ns::Local => {
                if let Some(t) = local(name) {
                    return Some((Ns::Local, t));
                }
                let explicit = self.bindings.iter().filter(|b| b.local == name);
                let globs = self.globs.iter().map(|&k| (k, name));
                explicit
                    .map(|b| (b.import, b.name.as_str()))
                    .chain(globs)
                    .find_map(|(k, n)| self.resolve_in(k, n, &imported, 0))
            }
        }
    }

    /// `name` in imported model `k`: its own item, else what its own imports bind (by name or
    /// glob), followed to the model that defines it.
    fn resolve_in<'a, T: 'a>(
        &'a self,
        k: usize,
        name: &str,
        imported: &impl Fn(&'a Imported, &str) -> Option<T>,
        depth: usize,
    ) -> Option<(Ns, T)> {
        let here = self.imports.get(k)?;
        if let Some(t) = imported(here, name) {
            return Some((Ns::Imported(k), t));
        }
        if depth > 16 {
            return None;
        }
        let bound = here
            .links
            .iter()
            .filter(|(l, _, _)| l == name)
            .map(|(_, j, n)| (*j, n.as_str()));
        let globbed = here.glob_links.iter().map(|&j| (j, name));
        bound
            .chain(globbed)
            .find_map(|(j, n)| self.resolve_in(j, n, imported, depth + 1))
    }

    /// The function `name` as seen from a body in `ns`.
    pub fn resolve_fn(&self, ns: Ns, name: &str) -> Option<(Ns, &Function)> {
        self.resolve(
            ns,
            name,
            |n| self.function_named(n),
            |i, n| i.functions.iter().find(|f| f.ident == n),
        )
    }

    /// The const `name` as seen from a body in `ns`.
    pub fn resolve_const(&self, ns: Ns, name: &str) -> Option<(Ns, &Const)> {
        self.resolve(
            ns,
            name,
            |n| self.const_named(n),
            |i, n| i.consts.iter().find(|c| c.ident == n),
        )
    }

    /// Why the helper `name`, as seen from a body in `ns`, cannot be inlined.
    pub fn resolve_helper_errors(&self, ns: Ns, name: &str) -> Option<(Ns, &[syn::Error])> {
        fn find<'l>(list: &'l [(String, Vec<syn::Error>)], n: &str) -> Option<&'l [syn::Error]> {
            list.iter().find(|(h, _)| h == n).map(|(_, e)| e.as_slice())
        }
        self.resolve(
            ns,
            name,
            |n| find(&self.helper_errors, n),
            |i, n| find(&i.helper_errors, n),
        )
    }

    /// The consts of a namespace (for sizes in types).
    pub fn consts_of(&self, ns: Ns) -> &[Const] {
        match ns {
            Ns::Local => &self.consts,
            Ns::Imported(k) => self.imports.get(k).map_or(&[], |i| &i.consts),
        }
    }

    /// The path of the model a namespace belongs to, for diagnostics; `None` for the module itself.
    pub fn origin(&self, ns: Ns) -> Option<&str> {
        match ns {
            Ns::Local => None,
            Ns::Imported(k) => self.imports.get(k).map(|i| i.path.as_str()),
        }
    }

    /// The `#[measurement]` functions.
    pub fn measurements(&self) -> impl Iterator<Item = &Function> {
        self.functions
            .iter()
            .filter(|f| f.kind == FnKind::Measurement)
    }
}
