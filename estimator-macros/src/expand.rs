//! The order of the stages: parse → check → compile (lower, diff, simplify, cse) → emit.

use proc_macro2::TokenStream;
use quote::quote;
use syn::spanned::Spanned;
use syn::{Item, ItemMod};

use crate::diag::Errors;
use crate::share::{self, CallbackInput};
use crate::{check, emit, model, passes};

/// Expand `#[model]` on `item`. Never panics on user input: every problem is a spanned error.
/// A module with `#[helpers] use`s first fetches the helpers it names (see [`share`]).
pub fn expand(attr: TokenStream, item: TokenStream) -> TokenStream {
    let mut errors = Errors::default();
    if !attr.is_empty() {
        errors.at(attr.span(), "#[model] takes no arguments: write `#[model]`");
    }
    let module: ItemMod = match syn::parse2(item.clone()) {
        Ok(m) => m,
        Err(_) => {
            let e = syn::Error::new_spanned(
                &item,
                "#[model] goes on an inline module: `#[model] pub mod name { … }`",
            )
            .to_compile_error();
            return quote!(#e #item);
        }
    };
    if errors.is_empty() {
        if let Some((_, items)) = &module.content {
            if let Some(first) = share::model_paths(items).first() {
                return share::invocation(&module, first, &[]);
            }
        }
    }
    expand_module(module, &[], &[], errors, Output::Module)
}

/// Expand the callback that the helper macros of imported models call: fetch the next model's
/// helpers, or expand the module with all of them.
pub fn callback(input: TokenStream) -> TokenStream {
    let CallbackInput {
        module,
        raw,
        arrivals,
    } = match syn::parse2(input) {
        Ok(i) => i,
        Err(e) => {
            let msg = format!(
                "internal error in #[model] while importing helpers: {e}; please report this model"
            );
            return quote!(::core::compile_error!(#msg););
        }
    };
    let paths = module
        .content
        .as_ref()
        .map(|(_, items)| share::model_paths(items))
        .unwrap_or_default();
    if let Some(next) = paths.get(raw.len()) {
        // Inside the shell of the first stage: the next model's macro, without another shell.
        return share::call(&module, next, &raw);
    }
    expand_module(module, &arrivals, &raw, Errors::default(), Output::Items)
}

/// What [`expand_module`] gives back.
#[derive(Clone, Copy, PartialEq, Eq)]
enum Output {
    /// The module.
    Module,
    /// The module's items, for the module's shell that the helper import left in place.
    Items,
}

/// Parse, check, compile and emit a module whose imported helpers are in hand.
fn expand_module(
    module: ItemMod,
    arrivals: &[share::Arrival],
    raw: &[TokenStream],
    mut errors: Errors,
    output: Output,
) -> TokenStream {
    let Some(model) = model::parse(module.clone(), arrivals, &mut errors) else {
        let e = errors.combined().map(|e| e.to_compile_error());
        return quote!(#e #module);
    };
    // What this module imports is handed on with it, so that a model importing its functions
    // and structs can resolve theirs.
    let reexport = share::Reexport {
        raw,
        bindings: model
            .bindings
            .iter()
            .filter(|b| b.import < raw.len())
            .map(|b| (b.local.clone(), b.import, b.name.clone()))
            .collect(),
        globs: model
            .globs
            .iter()
            .copied()
            .filter(|&k| k < raw.len())
            .collect(),
    };
    let export = share::export(&module, &share::location(module.ident.span()), &reexport);

    let mut generated = TokenStream::new();
    if let Some(c) = check::check(&model, &mut errors) {
        let mut lowered = Vec::new();
        for f in c
            .process
            .iter()
            .copied()
            .chain(c.measurements.iter().copied())
        {
            if let Some(l) = passes::compile(&c, f, &mut errors) {
                lowered.push(l);
            }
        }
        if errors.is_empty() {
            generated = emit::items(&c, &lowered);
        }
    }

    let mut out = model.module.clone();
    let mut failed = false;
    if let Some((_, items)) = out.content.as_mut() {
        if !generated.is_empty() {
            items.push(Item::Verbatim(generated));
        }
        items.push(Item::Verbatim(export));
        let stubs = std::mem::take(&mut errors.stubs);
        if let Some(e) = errors.combined() {
            // The model had errors of ours: give the compiler stub bodies and placeholder
            // values, so that it does not report the same problems again in its own words
            // (signatures and types are kept), and no lints on what the stubs leave unused.
            for item in items.iter_mut() {
                match item {
                    Item::Fn(f) => {
                        *f.block = syn::parse_quote!({
                            ::core::unimplemented!("this #[model] has errors")
                        });
                    }
                    Item::Const(c) if stubs.iter().any(|n| c.ident == n) => {
                        // Only consts of f64, fixed-size nalgebra or model-struct type are
                        // stubbed: all-zero bits are a valid value of each.
                        *c.expr = syn::parse_quote!(unsafe { ::core::mem::zeroed() });
                    }
                    Item::Struct(st) if stubs.iter().any(|n| st.ident == n) => {
                        // Field types in error become f64 (the error says what to write).
                        let bad = model
                            .struct_named(&st.ident.to_string())
                            .map(|s| s.bad_fields.clone())
                            .unwrap_or_default();
                        for (i, f) in st.fields.iter_mut().enumerate() {
                            if bad.contains(&i) {
                                f.ty = syn::parse_quote!(f64);
                            }
                        }
                    }
                    _ => {}
                }
            }
            items.push(Item::Verbatim(e.to_compile_error()));
            out.attrs.push(syn::parse_quote!(#[allow(unused)]));
            failed = true;
        }
    }
    match (output, out.content) {
        (Output::Items, Some((_, mut items))) => {
            if failed {
                // The shell's attributes are fixed: each item says it instead.
                for item in &mut items {
                    if let Some(attrs) = item_attrs(item) {
                        attrs.push(syn::parse_quote!(#[allow(unused)]));
                    }
                }
            }
            quote!(#(#items)*)
        }
        (_, content) => {
            out.content = content;
            quote!(#out)
        }
    }
}

/// The attributes of an item that can carry `#[allow(…)]`.
fn item_attrs(item: &mut Item) -> Option<&mut Vec<syn::Attribute>> {
    Some(match item {
        Item::Fn(i) => &mut i.attrs,
        Item::Const(i) => &mut i.attrs,
        Item::Struct(i) => &mut i.attrs,
        Item::Enum(i) => &mut i.attrs,
        Item::Use(i) => &mut i.attrs,
        Item::Static(i) => &mut i.attrs,
        Item::Type(i) => &mut i.attrs,
        Item::Mod(i) => &mut i.attrs,
        Item::Trait(i) => &mut i.attrs,
        Item::Impl(i) => &mut i.attrs,
        _ => return None,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Expand every `#[model]` module of a source file; return the expansions.
    fn expand_file(src: &str) -> Vec<TokenStream> {
        let file = syn::parse_file(src).expect("the source parses");
        let mut out = Vec::new();
        for item in file.items {
            if let Item::Mod(mut m) = item {
                if let Some(pos) = m.attrs.iter().position(|a| a.path().is_ident("model")) {
                    m.attrs.remove(pos);
                    out.push(expand(TokenStream::new(), quote!(#m)));
                }
            }
        }
        out
    }

    #[test]
    fn ready_made_models_expand_without_errors() {
        for src in [
            include_str!("../../models/src/crane.rs"),
            include_str!("../../models/src/ins.rs"),
        ] {
            let expansions = expand_file(src);
            assert!(!expansions.is_empty());
            for e in expansions {
                let text = e.to_string();
                assert!(!text.contains("compile_error"), "{text}");
                // The expansion is valid Rust.
                syn::parse2::<ItemMod>(e).expect("the expansion parses as a module");
            }
        }
    }

    /// How long the symbolic work takes for the 15-state INS (parse, lower, differentiate,
    /// simplify, emit). Printed, not asserted: timing is measured, never tested.
    /// `cargo test -p estimator-macros --release ins_expansion_time -- --nocapture`
    #[test]
    fn ins_expansion_time() {
        let src = include_str!("../../models/src/ins.rs");
        let start = std::time::Instant::now();
        let n = 5;
        for _ in 0..n {
            assert_eq!(expand_file(src).len(), 1);
        }
        let per = start.elapsed().as_secs_f64() / f64::from(n);
        eprintln!("INS15 expansion: {:.1} ms per expansion", per * 1e3);
    }

    /// What the helper macro of model `a` does with an invocation: append `a`'s payload.
    /// What the macro of model `a` does with an invocation: the first stage gives a shell
    /// module holding the invocation, a later one the invocation alone (inside that shell).
    fn hop(invocation: TokenStream, a: &ItemMod) -> TokenStream {
        let call = match syn::parse2::<Item>(invocation).expect("an item") {
            Item::Mod(shell) => {
                let Some((_, items)) = shell.content else {
                    panic!("the shell has content")
                };
                let [Item::Macro(call)] = items.as_slice() else {
                    panic!("the shell holds one invocation: {items:?}")
                };
                call.clone()
            }
            Item::Macro(call) => call,
            other => panic!("a shell or an invocation: {other:?}"),
        };
        let mut tokens = call.mac.tokens.clone().into_iter();
        let _callback = tokens.next();
        let mut state: TokenStream = tokens.collect();
        state.extend(share::payload(
            a,
            &quote::format_ident!("__estimator_model_{}", a.ident),
            &share::Reexport::default(),
        ));
        state
    }

    fn module(ts: TokenStream) -> ItemMod {
        syn::parse2(ts).expect("a module")
    }

    fn helpers_model() -> ItemMod {
        module(quote! {
            mod a {
                pub struct State { pub d: f64 }
                pub const K: f64 = 3.0;
                pub fn cube(v: f64) -> f64 { v * v * v * K }
                pub fn twice(v: f64) -> f64 { 2.0 * cube(v) }
                #[measurement]
                pub fn m(x: &State) -> f64 { twice(x.d) }
            }
        })
    }

    /// The generated items of an expansion (impls and the `SYMBOLIC` consts), as text.
    fn generated(ts: TokenStream) -> Vec<String> {
        let file: syn::File = syn::parse2(ts).expect("the expansion parses");
        let items = match file.items.as_slice() {
            [Item::Mod(m)] => m.content.clone().map(|(_, i)| i).unwrap_or_default(),
            _ => file.items,
        };
        items
            .iter()
            .filter(|i| matches!(i, Item::Impl(_)))
            .map(|i| quote!(#i).to_string())
            .collect()
    }

    #[test]
    fn imported_helpers_are_inlined_as_if_copied_in() {
        let a = helpers_model();
        let b = quote! {
            mod b {
                #[helpers]
                use super::a::{twice as double, K};
                pub struct State { pub h: f64 }
                #[measurement]
                pub fn m(x: &State) -> f64 { double(x.h) + K }
            }
        };
        let first = expand(TokenStream::new(), b);
        let text = first.to_string();
        assert!(
            text.contains("super :: a :: __estimator_helpers !")
                && text.contains("model_with_helpers"),
            "{text}"
        );
        let shared = callback(hop(first, &a));
        assert!(!shared.to_string().contains("compile_error"), "{shared}");
        let copied = expand(
            TokenStream::new(),
            quote! {
                mod b {
                    pub const K: f64 = 3.0;
                    pub fn cube(v: f64) -> f64 { v * v * v * K }
                    pub fn double(v: f64) -> f64 { 2.0 * cube(v) }
                    pub struct State { pub h: f64 }
                    #[measurement]
                    pub fn m(x: &State) -> f64 { double(x.h) + K }
                }
            },
        );
        let shared = generated(shared);
        assert!(!shared.is_empty());
        assert_eq!(shared, generated(copied));
    }

    #[test]
    fn an_imported_helper_sees_the_names_of_its_own_model() {
        // `b` has its own `K` and `cube`; the imported `twice` still uses `a`'s.
        let b = quote! {
            mod b {
                #[helpers]
                use super::a::twice;
                pub const K: f64 = 100.0;
                pub fn cube(v: f64) -> f64 { v }
                pub struct State { pub h: f64 }
                #[measurement]
                pub fn m(x: &State) -> f64 { twice(x.h) + cube(K) }
            }
        };
        let shared = callback(hop(expand(TokenStream::new(), b), &helpers_model()));
        let copied = expand(
            TokenStream::new(),
            quote! {
                mod b {
                    pub const K: f64 = 100.0;
                    pub const A_K: f64 = 3.0;
                    pub fn a_cube(v: f64) -> f64 { v * v * v * A_K }
                    pub fn twice(v: f64) -> f64 { 2.0 * a_cube(v) }
                    pub fn cube(v: f64) -> f64 { v }
                    pub struct State { pub h: f64 }
                    #[measurement]
                    pub fn m(x: &State) -> f64 { twice(x.h) + cube(K) }
                }
            },
        );
        assert_eq!(generated(shared), generated(copied));
    }

    #[test]
    fn two_models_are_fetched_one_after_the_other() {
        let a = helpers_model();
        let c = module(quote! {
            mod c {
                pub struct State { pub d: f64 }
                pub fn half(v: f64) -> f64 { 0.5 * v }
                #[measurement]
                pub fn m(x: &State) -> f64 { half(x.d) }
            }
        });
        let b = quote! {
            mod b {
                #[helpers]
                use super::a::twice;
                #[helpers]
                use crate::c::*;
                pub struct State { pub h: f64 }
                #[measurement]
                pub fn m(x: &State) -> f64 { twice(half(x.h)) }
            }
        };
        let second = callback(hop(expand(TokenStream::new(), b), &a));
        assert!(
            second
                .to_string()
                .contains("crate :: c :: __estimator_helpers !"),
            "{second}"
        );
        // The second model's macro is called inside the first stage's shell, not in another
        // one (where `super::` would name the shell).
        assert!(
            syn::parse2::<syn::ItemMacro>(second.clone()).is_ok(),
            "{second}"
        );
        let done = callback(hop(second, &c)).to_string();
        assert!(
            !done.contains("compile_error") && done.contains("impl"),
            "{done}"
        );
    }

    #[test]
    fn an_imported_name_defined_in_the_module_is_an_error() {
        let b = quote! {
            mod b {
                #[helpers]
                use super::a::twice;
                pub struct State { pub h: f64 }
                pub fn twice(v: f64) -> f64 { v + v }
                #[measurement]
                pub fn m(x: &State) -> f64 { twice(x.h) }
            }
        };
        let out = callback(hop(expand(TokenStream::new(), b), &helpers_model())).to_string();
        assert!(
            out.contains("compile_error") && out.contains("also imported from model `super::a`"),
            "{out}"
        );
        // The clashing name is left out of the `use` given back.
        assert!(!out.contains("use super :: a :: twice"), "{out}");
    }

    #[test]
    fn errors_are_reported_not_panicked() {
        let e = expand(
            quote!(x),
            quote!(
                fn f() {}
            ),
        );
        assert!(e.to_string().contains("compile_error"));
        let e = expand(
            TokenStream::new(),
            quote!(
                mod m {
                    pub struct State {
                        pub d: f64,
                    }
                    #[process]
                    pub fn step(x: &State) -> State {
                        if x.d > 0.0 {
                            State { d: x.d }
                        } else {
                            State { d: 0.0 }
                        }
                    }
                }
            ),
        );
        let text = e.to_string();
        assert!(
            text.contains("compile_error") && text.contains("`if` is not supported"),
            "{text}"
        );
    }
}
