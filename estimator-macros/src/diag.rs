//! Diagnostics: where an error points ([`Site`]) and the errors of one expansion, collected
//! so that they are reported together ([`Errors`]). Every other module reports through these;
//! this one depends on none of them.

use proc_macro2::{Span, TokenStream};
use quote::{quote_spanned, ToTokens};

/// Where a diagnostic points: the first and last token of a syntax node, so that the whole node
/// is underlined (stable proc macros cannot join spans, but an error spanning two tokens covers
/// everything between them).
#[derive(Debug, Clone, Copy)]
pub struct Site {
    start: Span,
    end: Span,
}

impl Site {
    /// The whole of a syntax node.
    pub fn of(node: &impl ToTokens) -> Site {
        let mut tokens = node.to_token_stream().into_iter();
        let start = tokens.next().map_or_else(Span::call_site, |t| t.span());
        let end = tokens.last().map_or(start, |t| t.span());
        Site { start, end }
    }
}

impl From<Span> for Site {
    fn from(span: Span) -> Site {
        Site {
            start: span,
            end: span,
        }
    }
}

impl ToTokens for Site {
    fn to_tokens(&self, out: &mut TokenStream) {
        let (start, end) = (self.start, self.end);
        out.extend(quote_spanned!(start=> __site_start));
        out.extend(quote_spanned!(end=> __site_end));
    }
}

/// Collects errors; they are reported together.
#[derive(Default)]
pub struct Errors {
    /// The errors, in the order found.
    pub list: Vec<syn::Error>,
    /// Items in error whose definition the compiler would complain about again in its own
    /// words: consts with a bad value (a cycle, the wrong shape) and structs with bad field
    /// types. The module is given back with placeholders for them.
    pub stubs: Vec<String>,
}

impl Errors {
    /// Record an error at a span.
    pub fn at(&mut self, site: impl Into<Site>, msg: impl std::fmt::Display) {
        self.list.push(syn::Error::new_spanned(site.into(), msg));
    }
    /// Record an error spanning a syntax node.
    pub fn spanned(&mut self, node: &impl quote::ToTokens, msg: impl std::fmt::Display) {
        self.list.push(syn::Error::new_spanned(node, msg));
    }
    /// Whether any error was recorded.
    pub fn is_empty(&self) -> bool {
        self.list.is_empty()
    }
    /// All errors as one `syn::Error`.
    pub fn combined(self) -> Option<syn::Error> {
        let mut it = self.list.into_iter();
        let mut first = it.next()?;
        for e in it {
            first.combine(e);
        }
        Some(first)
    }
}
