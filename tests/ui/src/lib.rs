//! The compile-fail cases of `#[model]` live in `tests/ui/`; `tests/ui.rs` runs them.
