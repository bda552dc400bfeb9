//! The book builds with mdbook, and its listings are included from the code (not copied).

use std::path::Path;
use std::process::Command;

#[test]
fn book_builds_and_includes_the_code() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let book = root.join("book");
    let out = std::env::temp_dir().join(format!("estimator-book-{}", std::process::id()));
    let run = Command::new("mdbook")
        .arg("build")
        .arg(&book)
        .arg("--dest-dir")
        .arg(&out)
        .output();
    let run = match run {
        Ok(r) => r,
        Err(e) => panic!(
            "mdbook could not be run ({e}): install it with `cargo install mdbook --locked --version 0.5.4` (.ci/run does)"
        ),
    };
    let stderr = String::from_utf8_lossy(&run.stderr);
    assert!(run.status.success(), "mdbook build failed:\n{stderr}");
    assert!(
        !stderr.contains("[WARN]") && !stderr.contains("WARN"),
        "mdbook warned:\n{stderr}"
    );
    let page = std::fs::read_to_string(out.join("model-language.html")).expect("the page is built");
    // The crane listing comes from models/src/crane.rs through an anchor.
    assert!(
        page.contains("pub mod crane"),
        "the crane listing was not included"
    );
    assert!(
        page.contains("fn step"),
        "the crane listing was not included"
    );
    // The crane chapter: the Jacobians generated from the models' symbolic output
    // (book/src/generated, kept current by tests/tests/book_generated.rs), the code by anchor.
    let crane = std::fs::read_to_string(out.join("kalman-crane.html"))
        .expect("the Kalman filter chapter is built");
    assert!(
        crane.contains("F = \\begin{bmatrix}"),
        "the generated Jacobians were not included"
    );
    // The accelerating crane's F, row by row (mdBook escapes `&` and turns `\\` into `\`).
    assert!(
        crane.contains("1 &amp; \\Delta t &amp; 0"),
        "the accelerating crane's F is not on the page"
    );
    for listing in [
        "pub mod stationary",
        "pub mod constant_velocity",
        "pub mod four_state",
        "ekf.predict(&amp;crane::Step",
        "fn stationary_crane_reproduces_the_running_mean",
    ] {
        assert!(
            crane.contains(listing),
            "the listing with `{listing}` was not included"
        );
    }
    assert!(
        crane.contains("Steps with every error inside its 3σ bound"),
        "the example's output was not included"
    );
    assert!(
        !crane.contains("{{#include"),
        "an include was left unexpanded"
    );
    let _ = std::fs::remove_dir_all(&out);
}
