//! Sharing helpers between models. A proc macro sees only its own item, so the helpers of
//! another `#[model]` module travel through a `macro_rules!` callback:
//!
//! 1. Every `#[model]` module exports its plain functions and consts: it gets a hidden
//!    `#[macro_export] macro_rules! __estimator_model_<name>_<hash>` that hands their tokens to a
//!    callback, re-exported inside the module as `__estimator_helpers` ([`export`]).
//! 2. A module with `#[helpers] use path::to::model::{…};` items expands to its own shell around
//!    `path::to::model::__estimator_helpers! { [callback] { module } }` ([`invocation`]); the path
//!    is resolved inside the module, exactly as the `use` is.
//! 3. The callback, `::estimator_core::__private::model_with_helpers!`, receives the module and
//!    one group of helper tokens per model imported so far ([`Arrival`]). While models remain it
//!    invokes the next one's macro; then it expands the module with all of them in hand.

use std::hash::{Hash, Hasher};

use proc_macro2::{Span, TokenStream, TokenTree};
use quote::{format_ident, quote, quote_spanned, ToTokens};
use syn::{Ident, Item, ItemMod, ItemUse, UseTree};

use crate::diag::{Errors, Site};

/// The attribute that marks a `use` of another model's helpers.
pub const ATTR: &str = "helpers";

/// The name under which a model module re-exports its helper macro.
pub const REEXPORT: &str = "__estimator_helpers";

/// What one leaf of a `#[helpers] use` brings in.
#[derive(Debug, Clone)]
pub enum LeafKind {
    /// `model::name` or `model::name as local`.
    Name {
        /// The name in the model.
        name: Ident,
        /// The name in this module.
        local: Ident,
    },
    /// `model::*`.
    Glob(syn::Token![*]),
}

/// One leaf of a `#[helpers] use` tree, with the path of the model it names.
#[derive(Debug, Clone)]
pub struct Leaf {
    /// The model module's path (`::`-leading if the `use` is).
    pub model: syn::Path,
    /// What it brings in.
    pub kind: LeafKind,
    /// The name (or `*`) as written, for diagnostics.
    pub site: Site,
}

impl Leaf {
    /// The `use` item that brings the leaf into the module for the compiler, with the
    /// attributes (but `#[helpers]`) and visibility of the original.
    pub fn to_use(&self, original: &ItemUse) -> Item {
        let attrs = original.attrs.iter().filter(|a| !a.path().is_ident(ATTR));
        let vis = &original.vis;
        let model = &self.model;
        let tail = match &self.kind {
            LeafKind::Name { name, local } if name == local => quote!(#name),
            LeafKind::Name { name, local } => quote!(#name as #local),
            LeafKind::Glob(star) => quote!(#star),
        };
        let tokens = quote!(#(#attrs)* #vis use #model :: #tail;);
        // A typed item, so that attributes can be added to it later.
        syn::parse2(tokens.clone()).unwrap_or(Item::Verbatim(tokens))
    }
}

/// Whether an item is a `#[helpers] use`.
pub fn helpers_use(item: &Item) -> Option<&ItemUse> {
    match item {
        Item::Use(u) if u.attrs.iter().any(|a| a.path().is_ident(ATTR)) => Some(u),
        _ => None,
    }
}

/// The leaves of a `#[helpers] use`; malformed ones are reported.
pub fn leaves(u: &ItemUse, errors: &mut Errors) -> Vec<Leaf> {
    let mut out = Vec::new();
    let mut prefix = syn::Path {
        leading_colon: u.leading_colon,
        segments: Default::default(),
    };
    walk(&u.tree, &mut prefix, &mut out, errors);
    out
}

const SHAPE: &str = "`#[helpers] use` names a `#[model]` module and helpers of it: \
     `use path::to::model::{gravity, earth_rate};` or `use path::to::model::*;`";

fn walk(tree: &UseTree, prefix: &mut syn::Path, out: &mut Vec<Leaf>, errors: &mut Errors) {
    let mut leaf = |kind: LeafKind, at: &dyn ToTokens, errors: &mut Errors| {
        if prefix.segments.is_empty() {
            errors.spanned(&at.to_token_stream(), SHAPE);
            return;
        }
        out.push(Leaf {
            model: prefix.clone(),
            kind,
            site: Site::of(&at.to_token_stream()),
        });
    };
    match tree {
        UseTree::Path(p) => {
            prefix.segments.push(p.ident.clone().into());
            walk(&p.tree, prefix, out, errors);
            prefix.segments.pop();
        }
        UseTree::Name(n) if n.ident == "self" => errors.spanned(n, SHAPE),
        UseTree::Name(n) => leaf(
            LeafKind::Name {
                name: n.ident.clone(),
                local: n.ident.clone(),
            },
            n,
            errors,
        ),
        UseTree::Rename(r) if r.ident == "self" => errors.spanned(r, SHAPE),
        UseTree::Rename(r) => leaf(
            LeafKind::Name {
                name: r.ident.clone(),
                local: r.rename.clone(),
            },
            r,
            errors,
        ),
        UseTree::Glob(g) => leaf(LeafKind::Glob(g.star_token), g, errors),
        UseTree::Group(g) => {
            for t in &g.items {
                walk(t, prefix, out, errors);
            }
        }
    }
}

/// A model path as a key: the same path written twice is one model.
pub fn key(path: &syn::Path) -> String {
    path.to_token_stream().to_string().replace(' ', "")
}

/// The model paths that the `#[helpers] use`s of a module name, each once, in order.
pub fn model_paths(items: &[Item]) -> Vec<syn::Path> {
    let mut ignored = Errors::default();
    let mut out: Vec<syn::Path> = Vec::new();
    for u in items.iter().filter_map(helpers_use) {
        for l in leaves(u, &mut ignored) {
            if !out.iter().any(|p| key(p) == key(&l.model)) {
                out.push(l.model);
            }
        }
    }
    out
}

/// What one imported model's macro hands over:
/// `{ id [ nested… ] [ bindings… ] { items… } }` — the model's identity (the name of its
/// macro), what its own `#[helpers] use`s brought it (each an arrival, in the order of its
/// model paths), the names those bind (`local = k name;`, `* k;` for a glob, `k` an index into
/// the nested arrivals), and its structs, functions and consts.
pub struct Arrival {
    /// The model's identity: two arrivals of one id are one model.
    pub id: String,
    /// The arrivals of the models it imports itself.
    pub nested: Vec<Arrival>,
    /// The names its `#[helpers] use`s bind: (name in it, nested index, name there).
    pub bindings: Vec<(String, usize, String)>,
    /// The nested models it imports with a glob.
    pub globs: Vec<usize>,
    /// Its structs, functions and consts.
    pub items: Vec<Item>,
}

impl syn::parse::Parse for Arrival {
    fn parse(input: syn::parse::ParseStream<'_>) -> syn::Result<Self> {
        let body;
        syn::braced!(body in input);
        let id: Ident = body.parse()?;
        let nested_tokens;
        syn::bracketed!(nested_tokens in body);
        let mut nested = Vec::new();
        while !nested_tokens.is_empty() {
            nested.push(nested_tokens.parse::<Arrival>()?);
        }
        let binding_tokens;
        syn::bracketed!(binding_tokens in body);
        let mut bindings = Vec::new();
        let mut globs = Vec::new();
        while !binding_tokens.is_empty() {
            if binding_tokens.peek(syn::Token![*]) {
                let _: syn::Token![*] = binding_tokens.parse()?;
                let k: syn::LitInt = binding_tokens.parse()?;
                globs.push(k.base10_parse()?);
            } else {
                let local: Ident = binding_tokens.parse()?;
                let _: syn::Token![=] = binding_tokens.parse()?;
                let k: syn::LitInt = binding_tokens.parse()?;
                let name: Ident = binding_tokens.parse()?;
                bindings.push((local.to_string(), k.base10_parse()?, name.to_string()));
            }
            let _: syn::Token![;] = binding_tokens.parse()?;
        }
        let items;
        syn::braced!(items in body);
        let mut list = Vec::new();
        while !items.is_empty() {
            list.push(items.parse::<Item>()?);
        }
        Ok(Arrival {
            id: id.to_string(),
            nested,
            bindings,
            globs,
            items: list,
        })
    }
}

/// What a module hands on of its own imports, in its payload: the arrivals it received (as
/// tokens) and the names its `#[helpers] use`s bind in them.
#[derive(Default)]
pub struct Reexport<'a> {
    /// The arrivals, in the order of its model paths.
    pub raw: &'a [TokenStream],
    /// (name here, arrival index, name there).
    pub bindings: Vec<(String, usize, String)>,
    /// Arrival indices imported with a glob.
    pub globs: Vec<usize>,
}

/// The input of the callback: the module and the helpers that arrived so far, one group per
/// model in the order of [`model_paths`].
pub struct CallbackInput {
    /// The importing module, as the user wrote it.
    pub module: ItemMod,
    /// The groups that arrived, as tokens (handed on to the next model's macro).
    pub raw: Vec<TokenStream>,
    /// The same, parsed.
    pub arrivals: Vec<Arrival>,
}

impl syn::parse::Parse for CallbackInput {
    fn parse(input: syn::parse::ParseStream<'_>) -> syn::Result<Self> {
        let body;
        syn::braced!(body in input);
        let module: ItemMod = body.parse()?;
        let mut raw = Vec::new();
        let mut arrivals = Vec::new();
        while !input.is_empty() {
            let group: TokenTree = input.parse()?;
            arrivals.push(syn::parse2::<Arrival>(group.to_token_stream())?);
            raw.push(group.into_token_stream());
        }
        Ok(CallbackInput {
            module,
            raw,
            arrivals,
        })
    }
}

/// The module's shell around an invocation of the macro of the model at `path`, handing it the
/// module and what arrived so far; that macro calls the callback with its own helpers appended.
pub fn invocation(module: &ItemMod, path: &syn::Path, raw: &[TokenStream]) -> TokenStream {
    let mut shell = module.clone();
    shell.content = Some((
        Default::default(),
        vec![Item::Verbatim(call(module, path, raw))],
    ));
    // Outer attributes stay on the shell; inner ones (`#![…]`) too, and the module inside the
    // invocation is only read.
    quote!(#shell)
}

/// The invocation of the macro of the model at `path` alone, handing it the module and what
/// arrived so far: the callback gives it for the second and later models, inside the shell
/// the first stage left.
pub fn call(module: &ItemMod, path: &syn::Path, raw: &[TokenStream]) -> TokenStream {
    // The macro's name carries the span of the model path, so that a path that names no model
    // is reported there.
    let span = path
        .segments
        .last()
        .map_or_else(Span::call_site, |s| s.ident.span());
    let name = Ident::new(REEXPORT, span);
    let callback = quote!(::estimator_core::__private::model_with_helpers);
    quote_spanned! {span=>
        #path :: #name ! { [#callback] { #module } #(#raw)* }
    }
}

/// Where a span is, as `file:line:column` (empty outside a macro expansion, in unit tests).
pub fn location(span: Span) -> String {
    if !proc_macro::is_available() {
        return String::new();
    }
    let s = span.unwrap();
    format!("{}:{}:{}", s.file(), s.line(), s.column())
}

/// Whether a token stream contains `$` (which a `macro_rules!` body cannot carry verbatim).
fn has_dollar(ts: TokenStream) -> bool {
    ts.into_iter().any(|t| match t {
        TokenTree::Punct(p) => p.as_char() == '$',
        TokenTree::Group(g) => has_dollar(g.stream()),
        _ => false,
    })
}

/// What a model hands over to the callback (an [`Arrival`]): its identity `id`, what it
/// imports itself (`imports`), and its structs, functions (helpers, the process and the
/// measurements) and consts, as the user wrote them (doc comments dropped). `original` is the
/// module with our attributes still on, which carry the structs' noise, units and angles and
/// the functions' roles over.
pub fn payload(original: &ItemMod, id: &Ident, imports: &Reexport<'_>) -> TokenStream {
    let raw = imports.raw;
    let bindings = imports.bindings.iter().map(|(local, k, name)| {
        let (local, name) = (
            Ident::new(local, Span::call_site()),
            Ident::new(name, Span::call_site()),
        );
        let k = proc_macro2::Literal::usize_unsuffixed(*k);
        quote!(#local = #k #name;)
    });
    let globs = imports.globs.iter().map(|k| {
        let k = proc_macro2::Literal::usize_unsuffixed(*k);
        quote!(* #k;)
    });
    let Some((_, items)) = &original.content else {
        return quote!({ #id [#(#raw)*] [#(#bindings)* #(#globs)*] {} });
    };
    let doc = |a: &syn::Attribute| !a.path().is_ident("doc");
    let mut shared = TokenStream::new();
    for item in items {
        let mut item = item.clone();
        match &mut item {
            Item::Struct(s) => {
                s.attrs.retain(doc);
                s.fields.iter_mut().for_each(|f| f.attrs.retain(doc));
            }
            Item::Fn(f) => f.attrs.retain(doc),
            Item::Const(c) => c.attrs.retain(doc),
            _ => continue,
        }
        let tokens = item.to_token_stream();
        // An item with a `$` (a macro inside) could not be inlined anyway.
        if !has_dollar(tokens.clone()) {
            shared.extend(tokens);
        }
    }
    quote!({ #id [#(#raw)*] [#(#bindings)* #(#globs)*] { #shared } })
}

/// The hidden macro that hands the module's helpers to a callback, and its re-export as
/// `__estimator_helpers` (both to be placed inside the module). `original` is the module as the
/// user wrote it; `location` tells apart two modules with the same tokens in one crate.
pub fn export(original: &ItemMod, location: &str, imports: &Reexport<'_>) -> TokenStream {
    let mut hasher = std::collections::hash_map::DefaultHasher::new();
    original.to_token_stream().to_string().hash(&mut hasher);
    location.hash(&mut hasher);
    let ident = original.ident.to_string();
    let name = format_ident!(
        "__estimator_model_{}_{:016x}",
        ident.trim_start_matches("r#"),
        hasher.finish()
    );
    let payload = payload(original, &name, imports);
    let reexport = Ident::new(REEXPORT, Span::call_site());
    quote! {
        #[doc(hidden)]
        #[macro_export]
        #[allow(non_local_definitions)]
        macro_rules! #name {
            ([$($callback:tt)*] $($state:tt)*) => {
                $($callback)*! { $($state)* #payload }
            };
        }
        #[doc(hidden)]
        #[allow(unused_imports)]
        pub use #name as #reexport;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn use_item(ts: TokenStream) -> ItemUse {
        syn::parse2(ts).expect("a use item")
    }

    #[test]
    fn leaves_flatten_groups_renames_and_globs() {
        let u = use_item(quote!(
            #[helpers]
            use super::a::{
                g, h as k,
                inner::{*, f},
            };
        ));
        let mut errors = Errors::default();
        let got: Vec<String> = leaves(&u, &mut errors)
            .iter()
            .map(|l| match &l.kind {
                LeafKind::Name { name, local } => format!("{} {name} {local}", key(&l.model)),
                LeafKind::Glob(_) => format!("{} *", key(&l.model)),
            })
            .collect();
        assert!(errors.is_empty());
        assert_eq!(
            got,
            [
                "super::a g g",
                "super::a h k",
                "super::a::inner *",
                "super::a::inner f f"
            ]
        );
    }

    #[test]
    fn a_use_without_a_model_path_is_an_error() {
        for u in [
            quote!(
                use gravity;
            ),
            quote!(
                use a::{self};
            ),
            quote!(
                use *;
            ),
        ] {
            let mut errors = Errors::default();
            assert!(leaves(&use_item(u), &mut errors).is_empty());
            assert_eq!(errors.list.len(), 1);
        }
    }

    #[test]
    fn model_paths_are_distinct_and_in_order() {
        let file: syn::File = syn::parse2(quote! {
            #[helpers] use b::x;
            use not_ours::y;
            #[helpers] use a::{y, z};
            #[helpers] use b::*;
        })
        .expect("items");
        let paths: Vec<String> = model_paths(&file.items).iter().map(key).collect();
        assert_eq!(paths, ["b", "a"]);
    }

    #[test]
    fn the_payload_parses_as_an_arrival() {
        let m: ItemMod = syn::parse2(quote! {
            mod a {
                pub struct State { pub d: f64 }
                /// Documented.
                pub const K: f64 = 2.0;
                pub fn twice(v: f64) -> f64 { v * K }
                #[process]
                pub fn step(x: &State) -> State { State { d: twice(x.d) } }
            }
        })
        .expect("a module");
        let payload = payload(&m, &format_ident!("__id"), &Reexport::default());
        assert!(!payload.to_string().contains("Documented"));
        let arrival: Arrival = syn::parse2(payload).expect("the payload parses");
        let names: Vec<String> = arrival
            .items
            .iter()
            .map(|i| match i {
                Item::Fn(f) => f.sig.ident.to_string(),
                Item::Const(c) => c.ident.to_string(),
                Item::Struct(s) => s.ident.to_string(),
                _ => "other".into(),
            })
            .collect();
        // The struct, the const, the helper and the process, in order.
        assert_eq!(names, ["State", "K", "twice", "step"]);
        // Another location, another macro.
        assert_ne!(
            export(&m, "here", &Reexport::default()).to_string(),
            export(&m, "there", &Reexport::default()).to_string()
        );
    }
}
