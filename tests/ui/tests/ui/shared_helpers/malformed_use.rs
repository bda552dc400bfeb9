// `#[helpers] use` needs the model's path and the names (or `*`).
use estimator_core::model;

#[model]
mod b {
    #[helpers(all)]
    use super::b::{self};
    #[helpers]
    use gravity;

    pub struct State {
        pub h: f64,
    }

    #[measurement]
    pub fn m(x: &State) -> f64 {
        x.h
    }
}

fn main() {}
