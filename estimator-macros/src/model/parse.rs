//! Reading the module's items: structs with their noise and unit attributes, consts, model
//! functions and helpers, and the helpers other models hand over through `#[helpers] use`.

use syn::spanned::Spanned;
use syn::{Attribute, Expr, FnArg, Ident, Item, ItemMod, Pat, ReturnType, Type};

use super::types::{parse_type, strip_ref};
use super::{
    Angle, Arg, Binding, Const, Field, FnKind, Function, Imported, LeafField, Model, NoiseSpec,
    Shape, Struct, Ty,
};
use crate::diag::{Errors, Site};
use crate::share::{self, Arrival};

/// Parse `#[name(std = EXPR)]` or `#[name(std = [E, E, …])]`; `#[name]` alone gives `None` stds.
/// On `#[measurement(…)]` also `angle` or `angle = [i, …]` (see [`Angle`]).
fn parse_noise(attr: &Attribute, errors: &mut Errors) -> (Option<NoiseSpec>, Angle) {
    let name = attr
        .path()
        .get_ident()
        .map(ToString::to_string)
        .unwrap_or_default();
    if matches!(attr.meta, syn::Meta::Path(_)) {
        return (None, Angle::None);
    }
    let mut spec = None;
    let mut angle = Angle::None;
    let res = attr.parse_nested_meta(|meta| {
        if name == "measurement" && meta.path.is_ident("angle") {
            if !meta.input.peek(syn::Token![=]) {
                angle = Angle::All;
                return Ok(());
            }
            let value: Expr = meta.value()?.parse()?;
            let Expr::Array(a) = &value else {
                return Err(syn::Error::new(
                    value.span(),
                    "write `angle` (every component of z is an angle) or `angle = [i, …]` (the components i, … of z, from 0)",
                ));
            };
            let mut components = Vec::new();
            for e in &a.elems {
                match e {
                    Expr::Lit(syn::ExprLit {
                        lit: syn::Lit::Int(i),
                        ..
                    }) => components.push((i.base10_parse::<usize>()?, i.span())),
                    e => {
                        return Err(syn::Error::new(
                            e.span(),
                            "a component of z in `angle = [i, …]` is an integer literal, from 0",
                        ))
                    }
                }
            }
            angle = Angle::Components(components);
            Ok(())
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
                ", and `angle` (or `angle = [i, …]`) for angle components"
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
    (spec, angle)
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

/// Parse a model struct: its fields' shapes, embedded structs (`#[flatten]`) and their noise,
/// unit and angle attributes, which are taken off the item. `structs` are the struct names a
/// field may embed.
fn parse_struct(
    s: &mut syn::ItemStruct,
    structs: &[String],
    consts: &[Const],
    errors: &mut Errors,
) -> Struct {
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
                    for (name, slot) in [("noise", &mut noise), ("random_walk", &mut random_walk)] {
                        if a.path().is_ident(name) {
                            if matches!(a.meta, syn::Meta::Path(_)) {
                                errors.spanned(a, format!("write `#[{name}(std = σ)]`"));
                            }
                            *slot = parse_noise(a, errors).0;
                        }
                    }
                }
                let mut unit = None;
                for a in f.attrs.iter().filter(|a| a.path().is_ident("unit")) {
                    match a.parse_args::<syn::LitStr>() {
                        Ok(l) => unit = Some(l.value()),
                        Err(_) => {
                            errors.spanned(a, "write the unit as a string: `#[unit(\"m/s\")]`")
                        }
                    }
                }
                let mut angle = false;
                for a in f.attrs.iter().filter(|a| a.path().is_ident("angle")) {
                    if !matches!(a.meta, syn::Meta::Path(_)) {
                        errors.spanned(
                            a,
                            "#[angle] takes no arguments: the field's components are angles in radians",
                        );
                    }
                    angle = true;
                }
                let mut flatten = None;
                for a in f.attrs.iter().filter(|a| a.path().is_ident("flatten")) {
                    if !matches!(a.meta, syn::Meta::Path(_)) {
                        errors.spanned(a, "#[flatten] takes no arguments: it embeds a model struct's components in this one");
                    }
                    flatten = Some(Site::of(a));
                }
                f.attrs
                    .retain(|a| !ours(a, &["noise", "random_walk", "unit", "angle", "flatten"]));
                let ident = f.ident.clone().unwrap_or_else(|| Ident::new("_", f.span()));
                if let Type::Reference(r) = &f.ty {
                    field_errors.push(syn::Error::new_spanned(
                        r,
                        "fields of model structs are values: write the type without `&`",
                    ));
                    bad_fields.push(index);
                    continue;
                }
                let field = |shape, embed| Field {
                    ident: ident.clone(),
                    shape,
                    embed,
                    ty: f.ty.clone(),
                    noise: noise.clone(),
                    random_walk: random_walk.clone(),
                    unit: unit.clone(),
                    angle,
                };
                match parse_type(&f.ty, structs, consts) {
                    Ok(Ty::Shape(shape)) => {
                        if let Some(site) = flatten {
                            errors.at(
                                site,
                                "#[flatten] embeds a model struct; this field is not one",
                            );
                        }
                        fields.push(field(shape, None));
                    }
                    Ok(Ty::Struct(name)) => {
                        if flatten.is_none() {
                            field_errors.push(syn::Error::new_spanned(&f.ty, format!(
                                "`{name}` is a model struct: embed its components with `#[flatten] pub {ident}: {name}`"
                            )));
                            bad_fields.push(index);
                            continue;
                        }
                        let own = [
                            (noise.as_ref(), "#[noise]"),
                            (random_walk.as_ref(), "#[random_walk]"),
                        ];
                        for (spec, what) in own {
                            if let Some(spec) = spec {
                                errors.at(spec.site, format!("{what} on an embedded struct: declare it on the fields of `{name}`"));
                            }
                        }
                        if unit.is_some() || angle {
                            errors.spanned(&f.ty, format!("units and angles of an embedded struct are declared on the fields of `{name}`"));
                        }
                        // The shape is set when the embedded struct's layout is known.
                        fields.push(field(Shape::Scalar, Some(name)));
                    }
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
    // `#[derive(…, Clone, …)]` (or `Copy`).
    let clone = s.attrs.iter().any(|a| {
        a.path().is_ident("derive")
            && a.parse_args_with(
                syn::punctuated::Punctuated::<syn::Path, syn::Token![,]>::parse_terminated,
            )
            .is_ok_and(|d| {
                d.iter().any(|p| {
                    p.segments
                        .last()
                        .is_some_and(|s| s.ident == "Clone" || s.ident == "Copy")
                })
            })
    });
    Struct {
        ident: s.ident.clone(),
        fields,
        errors: field_errors,
        bad_fields,
        origin: None,
        leaves: Vec::new(),
        clone,
    }
}

/// Flatten the embedded structs of every struct into its `leaves`, and give each embedding
/// field the shape of its components. A struct that embeds itself, directly or not, is an
/// error of the struct, reported where it is used.
fn resolve_leaves(structs: &mut [Struct]) {
    fn leaves_of(
        structs: &[Struct],
        name: &str,
        stack: &mut Vec<String>,
    ) -> Option<Vec<LeafField>> {
        let s = structs.iter().find(|s| s.ident == name)?;
        if stack.iter().any(|n| n == name) {
            return None;
        }
        stack.push(name.to_owned());
        let mut out = Vec::new();
        for f in &s.fields {
            match &f.embed {
                None => out.push(LeafField {
                    path: Vec::new(),
                    field: f.clone(),
                }),
                Some(inner) => match leaves_of(structs, inner, stack) {
                    Some(inner) => out.extend(inner.into_iter().map(|mut l| {
                        l.path.insert(0, f.ident.clone());
                        l
                    })),
                    None => {
                        stack.pop();
                        return None;
                    }
                },
            }
        }
        stack.pop();
        Some(out)
    }
    let all = structs.to_vec();
    for s in structs.iter_mut() {
        let name = s.ident.to_string();
        match leaves_of(&all, &name, &mut Vec::new()) {
            Some(leaves) => s.leaves = leaves,
            None => {
                // A cycle through one of its embedded fields (reported when the struct is used).
                let at = s
                    .fields
                    .iter()
                    .find(|f| f.embed.is_some())
                    .map(|f| f.ty.clone());
                let msg = format!("`{name}` contains itself through its #[flatten] fields: a struct cannot embed itself");
                s.errors.push(match at {
                    Some(ty) => syn::Error::new_spanned(ty, msg),
                    None => syn::Error::new(s.ident.span(), msg),
                });
            }
        }
        for f in &mut s.fields {
            if let Some(inner) = &f.embed {
                let len = leaves_of(&all, inner, &mut vec![name.clone()])
                    .map_or(0, |l| l.iter().map(|l| l.field.shape.len()).sum());
                f.shape = Shape::Matrix(len, 1);
            }
        }
    }
}

/// The structs, helpers and consts another model handed over, parsed as that model's own
/// would be (its process and measurement functions are helpers here). Its structs are named
/// by their names there; [`parse`] gives them their names in the importing module.
fn parse_imported(k: usize, path: String, arrival: &Arrival) -> (Imported, Vec<Struct>) {
    let mut ignored = Errors::default();
    let mut items = arrival.items.clone();
    let names: Vec<String> = items
        .iter()
        .filter_map(|i| match i {
            Item::Struct(s) => Some(s.ident.to_string()),
            _ => None,
        })
        .collect();
    // Types may also name the structs its own imports bind (resolved through its links).
    let mut type_names = names.clone();
    type_names.extend(arrival.bindings.iter().map(|(l, _, _)| l.clone()));
    let consts = parse_consts(&items, &names);
    let mut structs = Vec::new();
    let mut functions = Vec::new();
    let mut helper_errors = Vec::new();
    for item in &mut items {
        match item {
            Item::Struct(st) => {
                // Its problems were reported in its own model.
                let mut parsed = parse_struct(st, &type_names, &consts, &mut ignored);
                parsed.origin = Some((k, st.ident.to_string()));
                structs.push(parsed);
            }
            Item::Fn(f) => {
                f.attrs
                    .retain(|a| !ours(a, &["process", "measurement", "doc"]));
                for arg in f.sig.inputs.iter_mut() {
                    if let FnArg::Typed(pt) = arg {
                        pt.attrs.retain(|a| !a.path().is_ident("dt"));
                    }
                }
                let mut local = Errors::default();
                match parse_function(f, FnKind::Helper, None, &type_names, &consts, &mut local) {
                    Some(func) => functions.push(func),
                    None => helper_errors.push((f.sig.ident.to_string(), local.list)),
                }
            }
            _ => {}
        }
    }
    let imported = Imported {
        path,
        id: arrival.id.clone(),
        consts,
        structs: names,
        functions,
        helper_errors,
        links: Vec::new(),
        glob_links: Vec::new(),
    };
    (imported, structs)
}

/// The struct (an index into `structs`) that imported model `k` binds as `name` through its
/// own imports, if `name` is not one of its own structs.
fn linked_struct(imports: &[Imported], structs: &[Struct], k: usize, name: &str) -> Option<usize> {
    let mut at = (k, name.to_owned());
    for _ in 0..16 {
        if let Some(j) = structs.iter().position(|s| {
            s.origin
                .as_ref()
                .is_some_and(|(i, n)| *i == at.0 && *n == at.1)
        }) {
            return (at.0 != k).then_some(j);
        }
        let (_, t, n) = imports
            .get(at.0)?
            .links
            .iter()
            .find(|(l, _, _)| *l == at.1)?;
        at = (*t, n.clone());
    }
    None
}

/// A model's name from its identity `__estimator_model_<name>_<hash>`, for diagnostics.
fn model_name(id: &str) -> String {
    let rest = id.trim_start_matches("__estimator_model_");
    match rest.rsplit_once('_') {
        Some((name, _)) => name.to_owned(),
        None => rest.to_owned(),
    }
}

/// Rename the struct types of an imported model's functions and embedded fields from their
/// names there to their canonical names here.
fn canonical_types(
    k: usize,
    imported: &mut Imported,
    links: &[Vec<(String, usize, String)>],
    structs: &mut [Struct],
) {
    // A struct of model `k` by its name there, or one its own imports bind under that name.
    fn find(
        k: usize,
        name: &str,
        links: &[Vec<(String, usize, String)>],
        structs: &[Struct],
        depth: usize,
    ) -> Option<String> {
        if let Some(s) = structs
            .iter()
            .find(|s| s.origin.as_ref().is_some_and(|(i, n)| *i == k && n == name))
        {
            return Some(s.ident.to_string());
        }
        if depth > 16 {
            return None;
        }
        links
            .get(k)?
            .iter()
            .filter(|(l, _, _)| l == name)
            .find_map(|(_, j, n)| find(*j, n, links, structs, depth + 1))
    }
    let mut wanted: Vec<String> = structs
        .iter()
        .filter_map(|s| match &s.origin {
            Some((i, n)) if *i == k => Some(n.clone()),
            _ => None,
        })
        .collect();
    wanted.extend(
        links
            .get(k)
            .into_iter()
            .flatten()
            .map(|(l, _, _)| l.clone()),
    );
    let canonical: Vec<(String, String)> = wanted
        .into_iter()
        .filter_map(|n| find(k, &n, links, structs, 0).map(|c| (n, c)))
        .collect();
    let rename = |ty: &mut Ty| {
        if let Ty::Struct(n) = ty {
            if let Some((_, c)) = canonical.iter().find(|(o, _)| o == n) {
                *n = c.clone();
            }
        }
    };
    for f in &mut imported.functions {
        f.args.iter_mut().for_each(|a| rename(&mut a.ty));
        rename(&mut f.ret);
    }
    for c in &mut imported.consts {
        if let Some(t) = c.ty.as_mut() {
            rename(t);
        }
    }
    for s in structs
        .iter_mut()
        .filter(|s| s.origin.as_ref().is_some_and(|(i, _)| *i == k))
    {
        for f in &mut s.fields {
            if let Some(e) = f.embed.as_mut() {
                if let Some((_, c)) = canonical.iter().find(|(o, _)| o == e) {
                    *e = c.clone();
                }
            }
        }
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
    let mut imports: Vec<Imported> = Vec::new();
    let mut imported_structs: Vec<Struct> = Vec::new();
    // The models named here first, in the order of their paths (their indices are those of the
    // paths), then the models they import themselves, once each.
    let empty = Arrival {
        id: String::new(),
        nested: Vec::new(),
        bindings: Vec::new(),
        globs: Vec::new(),
        items: Vec::new(),
    };
    let mut todo: Vec<(usize, &Arrival)> = Vec::new();
    for (k, p) in paths.iter().enumerate() {
        let arrival = arrivals.get(k).unwrap_or(&empty);
        let (i, st) = parse_imported(k, share::key(p), arrival);
        imports.push(i);
        imported_structs.extend(st);
        todo.push((k, arrival));
    }
    let mut at = 0;
    while at < todo.len() {
        let (k, arrival) = todo[at];
        at += 1;
        let mut targets = Vec::new();
        for nested in &arrival.nested {
            let found = imports
                .iter()
                .position(|i| !nested.id.is_empty() && i.id == nested.id);
            let j = match found {
                Some(j) => j,
                None => {
                    let j = imports.len();
                    let label = format!(
                        "{} (imported by `{}`)",
                        model_name(&nested.id),
                        imports[k].path
                    );
                    let (i, st) = parse_imported(j, label, nested);
                    imports.push(i);
                    imported_structs.extend(st);
                    todo.push((j, nested));
                    j
                }
            };
            targets.push(j);
        }
        let links: Vec<(String, usize, String)> = arrival
            .bindings
            .iter()
            .filter_map(|(l, n, name)| Some((l.clone(), *targets.get(*n)?, name.clone())))
            .collect();
        let globs: Vec<usize> = arrival
            .globs
            .iter()
            .filter_map(|n| targets.get(*n).copied())
            .collect();
        imports[k].links = links;
        imports[k].glob_links = globs;
    }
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

    // The imported structs' names here: the name a `use` binds (`State as Ins15`), their own
    // for a glob import, else a hidden one (a struct only the imported functions use).
    let mut visible: Vec<String> = struct_names.clone();
    let mut named = vec![false; imported_structs.len()];
    for leaf in uses.iter().flat_map(|(_, l)| l) {
        let Some(k) = paths
            .iter()
            .position(|p| share::key(p) == share::key(&leaf.model))
        else {
            continue;
        };
        // A name the model binds from its own imports is the struct it names there.
        let through = match &leaf.kind {
            share::LeafKind::Name { name, .. } => {
                linked_struct(&imports, &imported_structs, k, &name.to_string())
            }
            share::LeafKind::Glob(_) => None,
        };
        for (j, st) in imported_structs.iter_mut().enumerate() {
            let Some((i, own)) = st.origin.clone() else {
                continue;
            };
            let local = match &leaf.kind {
                _ if named[j] => continue,
                share::LeafKind::Name { local, .. } if through == Some(j) => local.clone(),
                _ if i != k => continue,
                share::LeafKind::Name { name, local } if *name == own => local.clone(),
                share::LeafKind::Glob(_) => st.ident.clone(),
                share::LeafKind::Name { .. } => continue,
            };
            // A name taken here already is reported when the `use` is bound.
            if !visible.contains(&local.to_string()) {
                st.ident = local;
                named[j] = true;
                visible.push(st.ident.to_string());
            }
        }
    }
    for (st, named) in imported_structs.iter_mut().zip(&named) {
        if let (Some((i, own)), false) = (&st.origin, named) {
            st.ident = quote::format_ident!("__estimator_import{i}_{own}");
        }
    }
    let links: Vec<Vec<(String, usize, String)>> =
        imports.iter().map(|i| i.links.clone()).collect();
    for (k, import) in imports.iter_mut().enumerate() {
        canonical_types(k, import, &links, &mut imported_structs);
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
                structs.push(parse_struct(s, &visible, &consts, errors));
            }
            Item::Fn(f) => {
                item_names.push(f.sig.ident.clone());
                let mut kind = FnKind::Helper;
                let mut noise = None;
                let mut angle = Angle::None;
                let mut first_order = false;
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
                        match &a.meta {
                            syn::Meta::Path(_) => {}
                            syn::Meta::List(l)
                                if l.parse_args::<Ident>().is_ok_and(|i| i == "first_order") =>
                            {
                                first_order = true;
                            }
                            _ => errors.spanned(a, "#[process] takes no arguments but `first_order` (F and G to first order in the step length); declare input noise with #[noise(std = σ)] on input fields and random walks with #[random_walk(std = σ)] on state fields"),
                        }
                        kind = FnKind::Process;
                    } else if a.path().is_ident("measurement") {
                        kind = FnKind::Measurement;
                        (noise, angle) = parse_noise(a, errors);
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
                if let Some(mut func) = parse_function(f, kind, noise, &visible, &consts, sink) {
                    func.angle = angle;
                    func.first_order = first_order;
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
                    || from.structs.iter().any(|n| name == n)
                    || from.links.iter().any(|(l, _, _)| name == l)
                    || from.consts.iter().any(|c| c.ident == *name)
                    || from.helper_errors.iter().any(|(n, _)| name == n);
                if !known {
                    errors.at(leaf.site, format!(
                        "`{name}` is not a struct, function or const of model `{}`: `#[helpers] use` brings in those only (import other items with a plain `use`)",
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

    structs.extend(imported_structs);
    resolve_leaves(&mut structs);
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
        angle: Angle::None,
        dt: None,
        first_order: false,
    })
}
