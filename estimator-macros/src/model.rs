//! syn → model: the module's structs, consts and functions, with their spans, and the noise
//! declarations. Our own attributes are removed from the items given back to the compiler.

use syn::spanned::Spanned;
use syn::{Attribute, Expr, FnArg, Ident, Item, ItemMod, Pat, ReturnType, Type};

use crate::diag::{Errors, Site};
use crate::share::{self, Arrival};

/// The shape of a value: a scalar, or an r×c matrix (a vector is r×1).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Shape {
    /// `f64`.
    Scalar,
    /// An r×c nalgebra matrix; vectors are r×1, row vectors 1×c.
    Matrix(usize, usize),
}

impl Shape {
    /// Number of scalar components.
    pub fn len(self) -> usize {
        match self {
            Shape::Scalar => 1,
            Shape::Matrix(r, c) => r * c,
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
    /// Its shape.
    pub shape: Shape,
    /// Its type as written.
    pub ty: Type,
    /// `#[noise(std = …)]`: white noise on an input.
    pub noise: Option<NoiseSpec>,
    /// `#[random_walk(std = …)]`: random-walk driving noise on a state.
    pub random_walk: Option<NoiseSpec>,
    /// `#[unit("m/s")]`: the unit of every component of the field.
    pub unit: Option<String>,
}

/// A struct of the module whose fields are all f64 or fixed-size matrices.
#[derive(Debug, Clone)]
pub struct Struct {
    /// Its name.
    pub ident: Ident,
    /// Its fields in declaration order.
    pub fields: Vec<Field>,
    /// Problems with its fields, reported when a model function uses the struct.
    pub errors: Vec<syn::Error>,
    /// Positions (among the declared fields) of the fields whose type is in error.
    pub bad_fields: Vec<usize>,
}

impl Struct {
    /// Flattened dimension.
    pub fn dim(&self) -> usize {
        self.fields.iter().map(|f| f.shape.len()).sum()
    }

    /// Component names in flattened order: `d`, `p[0]`, `m[0,1]` (matrices column-major).
    pub fn component_names(&self) -> Vec<String> {
        let mut out = Vec::new();
        for f in &self.fields {
            match f.shape {
                Shape::Scalar => out.push(f.ident.to_string()),
                Shape::Matrix(r, 1) | Shape::Matrix(1, r) => {
                    out.extend((0..r).map(|i| format!("{}[{i}]", f.ident)));
                }
                Shape::Matrix(r, c) => {
                    for j in 0..c {
                        for i in 0..r {
                            out.push(format!("{}[{i},{j}]", f.ident));
                        }
                    }
                }
            }
        }
        out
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
    /// Its consts.
    pub consts: Vec<Const>,
    /// Its helper functions that can be inlined.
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
    /// A struct by name.
    pub fn struct_named(&self, name: &str) -> Option<&Struct> {
        self.structs.iter().find(|s| s.ident == name)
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
            Ns::Imported(k) => imported(self.imports.get(k)?, name).map(|t| (ns, t)),
            Ns::Local => {
                if let Some(t) = local(name) {
                    return Some((Ns::Local, t));
                }
                let explicit = self.bindings.iter().filter(|b| b.local == name);
                let globs = self.globs.iter().map(|&k| (k, name));
                explicit
                    .map(|b| (b.import, b.name.as_str()))
                    .chain(globs)
                    .find_map(|(k, n)| Some((Ns::Imported(k), imported(self.imports.get(k)?, n)?)))
            }
        }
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

/// Names of nalgebra's fixed-size aliases → shape. `None` for other names.
pub fn alias_shape(name: &str) -> Option<Shape> {
    let digit = |s: &str| s.parse::<usize>().ok().filter(|n| (1..=6).contains(n));
    if let Some(n) = name.strip_prefix("RowVector").and_then(digit) {
        return Some(Shape::Matrix(1, n));
    }
    if let Some(n) = name.strip_prefix("Vector").and_then(digit) {
        return Some(Shape::Matrix(n, 1));
    }
    if let Some(rest) = name.strip_prefix("Matrix") {
        if let Some(n) = digit(rest) {
            return Some(Shape::Matrix(n, n));
        }
        if let Some((r, c)) = rest.split_once('x') {
            if let (Some(r), Some(c)) = (digit(r), digit(c)) {
                return Some(Shape::Matrix(r, c));
            }
        }
    }
    None
}

const SUPPORTED_TYPES: &str = "supported types are f64, Vector1..Vector6<f64>, RowVector1..6<f64>, \
     Matrix1..Matrix6<f64>, MatrixRxC<f64>, SVector<f64, N>, SMatrix<f64, R, C> and structs of this module";

/// Resolve a dimension argument: a literal or a `usize` const of the module.
fn dimension(arg: &syn::GenericArgument, consts: &[Const]) -> Option<usize> {
    match arg {
        syn::GenericArgument::Const(Expr::Lit(l)) => match &l.lit {
            syn::Lit::Int(i) => i.base10_parse().ok(),
            _ => None,
        },
        syn::GenericArgument::Const(Expr::Path(p)) => p
            .path
            .get_ident()
            .and_then(|id| consts.iter().find(|c| c.ident == *id))
            .and_then(|c| c.int),
        syn::GenericArgument::Type(Type::Path(p)) => p
            .path
            .get_ident()
            .and_then(|id| consts.iter().find(|c| c.ident == *id))
            .and_then(|c| c.int),
        syn::GenericArgument::Const(Expr::Block(b)) => match b.block.stmts.as_slice() {
            [syn::Stmt::Expr(Expr::Lit(l), None)] => match &l.lit {
                syn::Lit::Int(i) => i.base10_parse().ok(),
                _ => None,
            },
            _ => None,
        },
        _ => None,
    }
}

fn is_f64(arg: &syn::GenericArgument) -> bool {
    matches!(arg, syn::GenericArgument::Type(Type::Path(p)) if p.path.is_ident("f64"))
}

/// The shape named by a path segment such as `Vector3<f64>` or `SMatrix<f64, 2, 3>`. Used for
/// types and for constructor paths (`Vector3::new`, `SVector::<f64, 4>::zeros`).
pub fn segment_shape(seg: &syn::PathSegment, consts: &[Const]) -> Option<Result<Shape, String>> {
    let name = seg.ident.to_string();
    let args: Vec<&syn::GenericArgument> = match &seg.arguments {
        syn::PathArguments::AngleBracketed(a) => a.args.iter().collect(),
        _ => Vec::new(),
    };
    if let Some(shape) = alias_shape(&name) {
        if args.len() > 1 || args.first().is_some_and(|a| !is_f64(a)) {
            return Some(Err(format!("`{name}` must hold f64: write `{name}<f64>`")));
        }
        return Some(Ok(shape));
    }
    match name.as_str() {
        "SVector" => Some(match args.as_slice() {
            [t, n] if is_f64(t) => dimension(n, consts)
                .map(|n| Shape::Matrix(n, 1))
                .ok_or_else(|| {
                    "the size of an SVector must be an integer literal or a usize const of this module"
                        .to_owned()
                }),
            [] => Err("write the size: `SVector<f64, N>`".into()),
            _ => Err("write `SVector<f64, N>`".into()),
        }),
        "SMatrix" => Some(match args.as_slice() {
            [t, r, c] if is_f64(t) => match (dimension(r, consts), dimension(c, consts)) {
                (Some(r), Some(c)) => Ok(Shape::Matrix(r, c)),
                _ => Err(
                    "the sizes of an SMatrix must be integer literals or usize consts of this module"
                        .into(),
                ),
            },
            [] => Err("write the sizes: `SMatrix<f64, R, C>`".into()),
            _ => Err("write `SMatrix<f64, R, C>`".into()),
        }),
        _ => None,
    }
}

/// A type as the user wrote it, without the spaces token printing puts in (`Vec<f64>`).
pub fn show(ty: &Type) -> String {
    let s = quote::quote!(#ty).to_string();
    s.replace(" < ", "<")
        .replace("< ", "<")
        .replace(" >", ">")
        .replace(" :: ", "::")
        .replace(" ,", ",")
        .replace("& ", "&")
        .replace(" ;", ";")
        .replace("[ ", "[")
        .replace(" ]", "]")
}

/// Parse a type; `structs` are the struct names of the module.
pub fn parse_type(ty: &Type, structs: &[String], consts: &[Const]) -> Result<Ty, syn::Error> {
    match ty {
        Type::Reference(r) => {
            if r.mutability.is_some() {
                return Err(syn::Error::new_spanned(
                    r,
                    "`&mut` arguments are not supported: model functions are pure; take `&T` or `T`",
                ));
            }
            parse_type(&r.elem, structs, consts)
        }
        Type::Paren(p) => parse_type(&p.elem, structs, consts),
        Type::Path(p) if p.qself.is_none() => {
            let Some(seg) = p.path.segments.last() else {
                return Err(syn::Error::new_spanned(ty, "empty type"));
            };
            if p.path.is_ident("f64") {
                return Ok(Ty::Shape(Shape::Scalar));
            }
            if p.path.is_ident("f32") {
                return Err(syn::Error::new_spanned(
                    ty,
                    "models compute in f64: write `f64` instead of `f32`",
                ));
            }
            if let Some(r) = segment_shape(seg, consts) {
                return r.map(Ty::Shape).map_err(|m| syn::Error::new_spanned(ty, m));
            }
            let name = seg.ident.to_string();
            if p.path.segments.len() == 1 && structs.contains(&name) {
                return Ok(Ty::Struct(name));
            }
            Err(syn::Error::new_spanned(
                ty,
                format!("unsupported type `{}`: {SUPPORTED_TYPES}", show(ty)),
            ))
        }
        _ => Err(syn::Error::new_spanned(
            ty,
            format!("unsupported type `{}`: {SUPPORTED_TYPES}", show(ty)),
        )),
    }
}

fn strip_ref(ty: &Type) -> Type {
    match ty {
        Type::Reference(r) => strip_ref(&r.elem),
        t => t.clone(),
    }
}

/// Parse `#[name(std = EXPR)]` or `#[name(std = [E, E, …])]`; `#[name]` alone gives `None` stds.
fn parse_noise(attr: &Attribute, errors: &mut Errors) -> Option<NoiseSpec> {
    let name = attr
        .path()
        .get_ident()
        .map(ToString::to_string)
        .unwrap_or_default();
    if matches!(attr.meta, syn::Meta::Path(_)) {
        return None;
    }
    let mut spec = None;
    let res = attr.parse_nested_meta(|meta| {
        if meta.path.is_ident("std") {
            let value: Expr = meta.value()?.parse()?;
            let stds = match &value {
                Expr::Array(a) => a.elems.iter().cloned().collect(),
                e => vec![e.clone()],
            };
            spec = Some(NoiseSpec {
                stds,
                site: Site::of(attr),
            });
            Ok(())
        } else {
            Err(meta.error(format!(
                "unknown key in #[{name}(…)]: write `#[{name}(std = σ)]` or `#[{name}(std = [σ1, σ2, …])]`"
            )))
        }
    });
    if let Err(e) = res {
        errors.list.push(e);
    }
    spec
}

fn ours(attr: &Attribute, names: &[&str]) -> bool {
    names.iter().any(|n| attr.path().is_ident(n))
}

/// The value of an integer constant expression: literals, earlier `usize` consts, `+ - *` and
/// parentheses.
fn int_const(e: &Expr, consts: &[Const]) -> Option<usize> {
    match e {
        Expr::Lit(l) => match &l.lit {
            syn::Lit::Int(i) => i.base10_parse().ok(),
            _ => None,
        },
        Expr::Paren(p) => int_const(&p.expr, consts),
        Expr::Path(p) => p
            .path
            .get_ident()
            .and_then(|id| consts.iter().find(|c| c.ident == *id))
            .and_then(|c| c.int),
        Expr::Binary(b) => {
            let (l, r) = (int_const(&b.left, consts)?, int_const(&b.right, consts)?);
            match b.op {
                syn::BinOp::Add(_) => l.checked_add(r),
                syn::BinOp::Sub(_) => l.checked_sub(r),
                syn::BinOp::Mul(_) => l.checked_mul(r),
                _ => None,
            }
        }
        _ => None,
    }
}

/// The consts of a module's items: integer values first (they give dimensions), then the types.
fn parse_consts(items: &[Item], struct_names: &[String]) -> Vec<Const> {
    let mut consts: Vec<Const> = Vec::new();
    for item in items.iter() {
        if let Item::Const(c) = item {
            let int = match &*c.ty {
                Type::Path(p) if p.path.is_ident("usize") => int_const(&c.expr, &consts),
                _ => None,
            };
            consts.push(Const {
                ident: c.ident.clone(),
                ty: None,
                int,
                expr: (*c.expr).clone(),
                ty_site: Site::of(&*c.ty),
            });
        }
    }
    for (c, item) in consts.iter_mut().zip(items.iter().filter_map(|i| match i {
        Item::Const(c) => Some(c),
        _ => None,
    })) {
        if c.int.is_none() {
            match parse_type(&item.ty, struct_names, &[]) {
                Ok(t) => c.ty = Some(t),
                Err(_) => c.ty = None, // not usable in model expressions; reported when used
            }
        }
    }
    consts
}

/// The helpers and consts another model handed over, parsed as that model's own would be.
/// A helper that takes or returns one of that model's structs cannot be shared: its structs are
/// not part of the importing model.
fn parse_imported(path: String, arrival: &Arrival) -> Imported {
    let consts = parse_consts(&arrival.items, &[]);
    let mut functions = Vec::new();
    let mut helper_errors = Vec::new();
    for item in &arrival.items {
        let Item::Fn(f) = item else { continue };
        let mut local = Errors::default();
        let types = f
            .sig
            .inputs
            .iter()
            .filter_map(|a| match a {
                FnArg::Typed(pt) => Some(&*pt.ty),
                FnArg::Receiver(_) => None,
            })
            .chain(match &f.sig.output {
                ReturnType::Type(_, t) => Some(&**t),
                ReturnType::Default => None,
            });
        for ty in types {
            let bare = match ty {
                Type::Reference(r) => &*r.elem,
                t => t,
            };
            if let Type::Path(p) = bare {
                if let Some(id) = p.path.get_ident() {
                    if arrival.structs.iter().any(|s| id == s) {
                        local.spanned(ty, format!(
                            "`{id}` is a struct of model `{path}`: a helper shared with another model takes and returns f64 and fixed-size nalgebra types only"
                        ));
                    }
                }
            }
        }
        if local.is_empty() {
            if let Some(func) = parse_function(f, FnKind::Helper, None, &[], &consts, &mut local) {
                functions.push(func);
                continue;
            }
        }
        helper_errors.push((f.sig.ident.to_string(), local.list));
    }
    Imported {
        path,
        consts,
        functions,
        helper_errors,
    }
}

/// Parse the module. `arrivals` are the helpers of the models its `#[helpers] use`s name, in
/// the order of [`share::model_paths`] (missing ones count as models without helpers).
pub fn parse(mut module: ItemMod, arrivals: &[Arrival], errors: &mut Errors) -> Option<Model> {
    let Some((_, items)) = module.content.as_mut() else {
        errors.spanned(
            &module,
            "#[model] needs an inline module: `#[model] pub mod name { … }`",
        );
        return None;
    };

    let struct_names: Vec<String> = items
        .iter()
        .filter_map(|i| match i {
            Item::Struct(s) => Some(s.ident.to_string()),
            _ => None,
        })
        .collect();
    let consts = parse_consts(items, &struct_names);

    // `#[helpers] use`: the imported models, then the names they bind.
    let paths = share::model_paths(items);
    let imports: Vec<Imported> = paths
        .iter()
        .enumerate()
        .map(|(k, p)| {
            let empty = Arrival {
                structs: Vec::new(),
                items: Vec::new(),
            };
            parse_imported(share::key(p), arrivals.get(k).unwrap_or(&empty))
        })
        .collect();
    let mut uses: Vec<(usize, Vec<share::Leaf>)> = Vec::new();
    for (index, item) in items.iter().enumerate() {
        if let Some(u) = share::helpers_use(item) {
            for a in u.attrs.iter().filter(|a| a.path().is_ident(share::ATTR)) {
                if !matches!(a.meta, syn::Meta::Path(_)) {
                    errors.spanned(
                        a,
                        "#[helpers] takes no arguments: write `#[helpers] use path::to::model::{…};`",
                    );
                }
            }
            uses.push((index, share::leaves(u, errors)));
        }
    }

    let mut structs = Vec::new();
    let mut functions = Vec::new();
    let mut item_names = Vec::new();
    let mut helper_errors = Vec::new();
    let mut rejected = 0;
    for item in items.iter_mut() {
        match item {
            Item::Struct(s) => {
                item_names.push(s.ident.clone());
                let mut fields = Vec::new();
                let mut field_errors = Vec::new();
                let mut bad_fields = Vec::new();
                let generic = !s.generics.params.is_empty();
                match &mut s.fields {
                    syn::Fields::Named(named) => {
                        for (index, f) in named.named.iter_mut().enumerate() {
                            let mut noise = None;
                            let mut random_walk = None;
                            for a in &f.attrs {
                                for (name, slot) in
                                    [("noise", &mut noise), ("random_walk", &mut random_walk)]
                                {
                                    if a.path().is_ident(name) {
                                        if matches!(a.meta, syn::Meta::Path(_)) {
                                            errors
                                                .spanned(a, format!("write `#[{name}(std = σ)]`"));
                                        }
                                        *slot = parse_noise(a, errors);
                                    }
                                }
                            }
                            let mut unit = None;
                            for a in f.attrs.iter().filter(|a| a.path().is_ident("unit")) {
                                match a.parse_args::<syn::LitStr>() {
                                    Ok(l) => unit = Some(l.value()),
                                    Err(_) => errors.spanned(
                                        a,
                                        "write the unit as a string: `#[unit(\"m/s\")]`",
                                    ),
                                }
                            }
                            f.attrs
                                .retain(|a| !ours(a, &["noise", "random_walk", "unit"]));
                            let ident =
                                f.ident.clone().unwrap_or_else(|| Ident::new("_", f.span()));
                            if let Type::Reference(r) = &f.ty {
                                field_errors.push(syn::Error::new_spanned(
                                    r,
                                    "fields of model structs are values: write the type without `&`",
                                ));
                                bad_fields.push(index);
                                continue;
                            }
                            match parse_type(&f.ty, &[], &consts) {
                                Ok(Ty::Shape(shape)) => fields.push(Field {
                                    ident,
                                    shape,
                                    ty: f.ty.clone(),
                                    noise,
                                    random_walk,
                                    unit,
                                }),
                                Ok(Ty::Struct(_)) => {}
                                // A generic struct is reported as such, not field by field.
                                Err(_) if generic => {}
                                Err(e) => {
                                    field_errors.push(e);
                                    bad_fields.push(index);
                                }
                            }
                        }
                    }
                    other => field_errors.push(syn::Error::new_spanned(
                        other.clone(),
                        "a model struct needs named fields: `struct State { pub d: f64, … }`",
                    )),
                }
                if generic {
                    field_errors.push(syn::Error::new_spanned(
                        &s.generics,
                        "model structs cannot be generic: their fields are f64 or fixed-size nalgebra types",
                    ));
                }
                structs.push(Struct {
                    ident: s.ident.clone(),
                    fields,
                    errors: field_errors,
                    bad_fields,
                });
            }
            Item::Fn(f) => {
                item_names.push(f.sig.ident.clone());
                let mut kind = FnKind::Helper;
                let mut noise = None;
                let kinds = f
                    .attrs
                    .iter()
                    .filter(|a| ours(a, &["process", "measurement"]))
                    .count();
                if kinds > 1 {
                    errors.spanned(
                        &f.sig.ident,
                        "a function is either the #[process] or a #[measurement], not both (nor either twice)",
                    );
                }
                for a in &f.attrs {
                    if a.path().is_ident("process") {
                        if !matches!(a.meta, syn::Meta::Path(_)) {
                            errors.spanned(a, "#[process] takes no arguments; declare input noise with #[noise(std = σ)] on input fields and random walks with #[random_walk(std = σ)] on state fields");
                        }
                        kind = FnKind::Process;
                    } else if a.path().is_ident("measurement") {
                        kind = FnKind::Measurement;
                        noise = parse_noise(a, errors);
                    }
                }
                f.attrs.retain(|a| !ours(a, &["process", "measurement"]));
                // Helpers are parsed leniently: a helper the model never calls may use any Rust;
                // its problems are reported where it is called.
                let mut local = Errors::default();
                let sink = if kind == FnKind::Helper {
                    &mut local
                } else {
                    &mut *errors
                };
                if let Some(func) = parse_function(f, kind, noise, &struct_names, &consts, sink) {
                    functions.push(func);
                } else if kind == FnKind::Helper {
                    helper_errors.push((f.sig.ident.to_string(), local.list));
                } else {
                    rejected += 1;
                }
            }
            Item::Const(c) => item_names.push(c.ident.clone()),
            Item::Enum(e) => item_names.push(e.ident.clone()),
            Item::Type(t) => item_names.push(t.ident.clone()),
            Item::Static(s) => item_names.push(s.ident.clone()),
            Item::Mod(m) => item_names.push(m.ident.clone()),
            Item::Trait(t) => item_names.push(t.ident.clone()),
            _ => {}
        }
    }

    // Bind the names of the `#[helpers] use`s. A name that is also an item of the module is
    // reported at the item, and left out of the `use` given back (the compiler would report the
    // clash again).
    let mut bindings: Vec<Binding> = Vec::new();
    let mut globs: Vec<usize> = Vec::new();
    let mut replaced: Vec<(usize, Vec<Item>)> = Vec::new();
    for (index, leaves) in uses {
        let Some(Item::Use(original)) = items.get(index).cloned() else {
            continue;
        };
        let mut kept = Vec::new();
        for leaf in leaves {
            let Some(k) = paths
                .iter()
                .position(|p| share::key(p) == share::key(&leaf.model))
            else {
                continue;
            };
            let from = &imports[k];
            if let share::LeafKind::Name { name, local } = &leaf.kind {
                let known = from.functions.iter().any(|f| f.ident == *name)
                    || from.consts.iter().any(|c| c.ident == *name)
                    || from.helper_errors.iter().any(|(n, _)| name == n);
                if !known {
                    errors.at(leaf.site, format!(
                        "`{name}` is not a helper function or const of model `{}`: `#[helpers] use` brings in those only (import other items with a plain `use`)",
                        from.path
                    ));
                }
                if let Some(own) = item_names.iter().find(|i| *i == local) {
                    errors.at(own.span(), format!(
                        "`{local}` is defined here and also imported from model `{}` by `#[helpers] use`; rename one, or remove this copy",
                        from.path
                    ));
                    continue;
                }
                if bindings.iter().any(|b| *local == b.local) {
                    errors.at(
                        leaf.site,
                        format!("`{local}` is imported twice by `#[helpers] use`; remove one"),
                    );
                    continue;
                }
                if known {
                    bindings.push(Binding {
                        local: local.to_string(),
                        import: k,
                        name: name.to_string(),
                    });
                }
            } else if !globs.contains(&k) {
                globs.push(k);
            }
            kept.push(leaf.to_use(&original));
        }
        replaced.push((index, kept));
    }
    // Each `#[helpers] use` becomes one plain `use` per name it keeps.
    for (index, kept) in replaced.into_iter().rev() {
        items.splice(index..=index, kept);
    }

    let model = Model {
        module: module.clone(),
        structs,
        consts,
        functions,
        item_names,
        helper_errors,
        rejected,
        imports,
        bindings,
        globs,
    };
    Some(model)
}

fn parse_function(
    f: &syn::ItemFn,
    kind: FnKind,
    noise: Option<NoiseSpec>,
    structs: &[String],
    consts: &[Const],
    errors: &mut Errors,
) -> Option<Function> {
    let report = true;
    let mut ok = true;
    if !f.sig.generics.params.is_empty() {
        if report {
            errors.spanned(
                &f.sig.generics,
                "model functions cannot be generic: use f64 and fixed-size nalgebra types",
            );
        }
        ok = false;
    }
    if f.sig.asyncness.is_some() || f.sig.unsafety.is_some() {
        if report {
            errors.spanned(&f.sig, "model functions must be plain `fn`s");
        }
        ok = false;
    }
    let mut args = Vec::new();
    for a in &f.sig.inputs {
        match a {
            FnArg::Receiver(r) => {
                if report {
                    errors.spanned(r, "model functions are free functions: remove `self`");
                }
                ok = false;
            }
            FnArg::Typed(pt) => {
                let ident = match &*pt.pat {
                    Pat::Ident(pi) if pi.by_ref.is_none() && pi.subpat.is_none() => {
                        if pi.mutability.is_some() && report {
                            errors.spanned(pi, "`mut` arguments are not supported: model functions are pure; bind a new name with `let` instead");
                            ok = false;
                        }
                        pi.ident.clone()
                    }
                    p => {
                        if report {
                            errors.spanned(
                                p,
                                "write a plain argument name (patterns are not supported)",
                            );
                        }
                        ok = false;
                        continue;
                    }
                };
                match parse_type(&pt.ty, structs, consts) {
                    Ok(ty) => args.push(Arg {
                        ident,
                        ty,
                        ty_tokens: strip_ref(&pt.ty),
                        site: Site::of(&*pt.ty),
                    }),
                    Err(e) => {
                        if report {
                            errors.list.push(e);
                        }
                        ok = false;
                    }
                }
            }
        }
    }
    let (ret, ret_site) = match &f.sig.output {
        ReturnType::Default => {
            if report {
                errors.spanned(&f.sig, "a model function must return a value: add `-> State`, `-> f64` or a vector type");
            }
            return None;
        }
        ReturnType::Type(_, t) => match parse_type(t, structs, consts) {
            Ok(ty) => (ty, Site::of(t)),
            Err(e) => {
                if report {
                    errors.list.push(e);
                }
                return None;
            }
        },
    };
    if !ok {
        return None;
    }
    Some(Function {
        ident: f.sig.ident.clone(),
        kind,
        args,
        ret,
        ret_site,
        body: (*f.block).clone(),
        noise,
    })
}
