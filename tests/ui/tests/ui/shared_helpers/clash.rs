// A helper imported by name and defined in the module too: one error, at the module's own
// definition.
use estimator_core::model;

#[model]
mod a {
    pub struct State {
        pub d: f64,
    }

    pub fn gravity(h: f64) -> f64 {
        9.81 - 3e-6 * h
    }

    #[measurement]
    pub fn g(x: &State) -> f64 {
        gravity(x.d)
    }
}

#[model]
mod b {
    #[helpers]
    use super::a::gravity;

    pub struct State {
        pub h: f64,
    }

    pub fn gravity(h: f64) -> f64 {
        9.8 - 3e-6 * h
    }

    #[measurement]
    pub fn g(x: &State) -> f64 {
        gravity(x.h)
    }
}

fn main() {}
