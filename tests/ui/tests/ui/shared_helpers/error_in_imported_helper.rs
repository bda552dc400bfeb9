// A helper that its own model never calls may use any Rust; a model that imports it and calls it
// gets the error at the helper's body (in the other model) and, at its own call, which model's
// helper that is.
use estimator_core::model;

#[model]
mod a {
    pub struct State {
        pub d: f64,
    }

    pub fn clamp(t: f64) -> f64 {
        if t > 0.0 {
            t
        } else {
            0.0
        }
    }

    pub fn damp(mut t: f64) -> f64 {
        t *= 0.5;
        t
    }

    #[measurement]
    pub fn range(x: &State) -> f64 {
        x.d
    }
}

#[model]
mod b {
    #[helpers]
    use super::a::*;

    pub struct State {
        pub h: f64,
    }

    #[measurement]
    pub fn clamped(x: &State) -> f64 {
        clamp(x.h)
    }

    #[measurement]
    pub fn damped(x: &State) -> f64 {
        damp(x.h)
    }
}

fn main() {}
