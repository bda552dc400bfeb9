// rustc's own error about `self` is inherent: the signature is not valid Rust.
use estimator_core::model;

#[model]
mod m {
    pub struct State {
        pub a: f64,
    }

    #[measurement]
    pub fn range(&self) -> f64 {
        1.0
    }
}

fn main() {}
