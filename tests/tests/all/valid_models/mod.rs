//! Valid models: each module declares models the way a user would, compiles with this test
//! binary and checks what the macro generated (layouts, Jacobians against finite differences,
//! the typed filters). The macro's compile errors are the trybuild cases of `tests/ui.rs`.

mod composition;
mod generated_locals;
mod navigation;
mod no_dead_code_in_a_binary;
mod params_name_unused;
mod pendulum;
mod rotation;
