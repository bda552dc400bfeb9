//! The diagnostics of `#[model]`: one compile-fail case per error under `tests/ui/<category>/`,
//! each with the `.stderr` it must print. Regenerate the `.stderr` files with
//! `TRYBUILD=overwrite cargo test --test ui`, then review them like code. A case whose recorded
//! output is known to be wrong (a follow-on error, a badly placed span) says so in a
//! `// KNOWN ISSUE:` comment at its top.
//!
//! Valid models compile and run as modules of the `all` test binary
//! (`tests/all/valid_models/`): a trybuild run of compile-fail cases alone checks them all in
//! one `cargo check`, where a single pass case would make it build every case on its own.

use std::path::Path;

#[test]
fn ui() {
    let t = trybuild::TestCases::new();
    // Every category directory holds compile-fail cases.
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/ui");
    let mut categories: Vec<String> = std::fs::read_dir(&root)
        .expect("tests/ui exists")
        .filter_map(|e| e.ok())
        .filter(|e| e.path().is_dir())
        .filter_map(|e| e.file_name().into_string().ok())
        .collect();
    categories.sort();
    assert!(
        !categories.is_empty(),
        "no ui categories under {}",
        root.display()
    );
    for c in &categories {
        t.compile_fail(format!("tests/ui/{c}/*.rs"));
    }
}
