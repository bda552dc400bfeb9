// `#[helpers] use` names what the other model does not share: a model function, a struct, a
// helper over that model's structs, and a name it does not have.
use estimator_core::model;

#[model]
mod a {
    pub struct State {
        pub d: f64,
    }

    pub fn halve(x: &State) -> f64 {
        0.5 * x.d
    }

    #[measurement]
    pub fn range(x: &State) -> f64 {
        x.d
    }
}

#[model]
mod b {
    #[helpers]
    use super::a::{halve, range, State as Other};

    pub struct State {
        pub h: f64,
    }

    #[measurement]
    pub fn m(x: &State) -> f64 {
        halve(x.h)
    }
}

fn main() {}
