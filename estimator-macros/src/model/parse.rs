//! Reading the module's items: structs with their noise and unit attributes, consts, model
//! functions and helpers, and the helpers other models hand over through `#[helpers] use`.

use syn::spanned::Spanned;
use syn::{Attribute, Expr, FnArg, Ident, Item, ItemMod, Pat, ReturnType, Type};

use super::types::{parse_type, strip_ref};
use super::{Arg, Binding, Const, Field, FnKind, Function, Imported, Model, NoiseSpec, Struct, Ty};
use crate::diag::{Errors, Site};
use crate::share::{self, Arrival};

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
        if name == "measurement" && meta.path.is_ident("angle") {
            Ok(()) // read by `measurement_angle`
        } else if meta.path.is_ident("std") {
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
            let angle = if name == "measurement" {
                ", and `angle` for an angle measurement"
            } else {
                ""
            };
            Err(meta.error(format!(
                "unknown key in #[{name}(…)]: write `#[{name}(std = σ)]` or `#[{name}(std = [σ1, σ2, …])]`{angle}"
            )))
        }
    });
    if let Err(e) = res {
        errors.list.push(e);
    }
    spec
}

/// Whether `#[measurement(…)]` carries the `angle` flag.
fn measurement_angle(attr: &Attribute) -> bool {
    let mut angle = false;
    if !matches!(attr.meta, syn::Meta::Path(_)) {
        let _ = attr.parse_nested_meta(|meta| {
            if meta.path.is_ident("angle") {
                angle = true;
            } else if meta.input.peek(syn::Token![=]) {
                let _: Expr = meta.value()?.parse()?;
            }
            Ok(())
        });
    }
    angle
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
                            let mut angle = false;
                            for a in f.attrs.iter().filter(|a| a.path().is_ident("angle")) {
                                if !matches!(a.meta, syn::Meta::Path(_)) {
                                    errors.spanned(a, "#[angle] takes no arguments: the field's components are angles in radians");
                                }
                                angle = true;
                            }
                            f.attrs
                                .retain(|a| !ours(a, &["noise", "random_walk", "unit", "angle"]));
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
                                    angle,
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
                let mut angle = false;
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
                        angle = measurement_angle(a);
                    }
                }
                f.attrs.retain(|a| !ours(a, &["process", "measurement"]));
                // `#[dt]` on an argument gives it the step-length role; taken off the signature.
                let mut dt = None;
                for arg in f.sig.inputs.iter_mut() {
                    let FnArg::Typed(pt) = arg else { continue };
                    let marked: Vec<Attribute> = pt
                        .attrs
                        .iter()
                        .filter(|a| a.path().is_ident("dt"))
                        .cloned()
                        .collect();
                    pt.attrs.retain(|a| !a.path().is_ident("dt"));
                    for a in &marked {
                        if !matches!(a.meta, syn::Meta::Path(_)) {
                            errors.spanned(a, "#[dt] takes no arguments: it marks the step length");
                        }
                        if kind != FnKind::Process {
                            errors.spanned(a, "#[dt] marks the step length of the #[process] function; a measurement has none");
                        }
                        match (&dt, &*pt.pat) {
                            (Some(_), _) => {
                                errors.spanned(a, "only one argument can be the step length #[dt]")
                            }
                            (None, Pat::Ident(pi)) => dt = Some(pi.ident.clone()),
                            (None, _) => {}
                        }
                    }
                }
                // Helpers are parsed leniently: a helper the model never calls may use any Rust;
                // its problems are reported where it is called.
                let mut local = Errors::default();
                let sink = if kind == FnKind::Helper {
                    &mut local
                } else {
                    &mut *errors
                };
                if let Some(mut func) = parse_function(f, kind, noise, &struct_names, &consts, sink)
                {
                    func.angle = angle;
                    if kind == FnKind::Process {
                        func.dt = dt.or_else(|| {
                            func.args
                                .iter()
                                .find(|a| a.ident == "dt")
                                .map(|a| a.ident.clone())
                        });
                    }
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
        angle: false,
        dt: None,
    })
}
