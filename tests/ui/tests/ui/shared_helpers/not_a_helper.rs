// `#[helpers] use` names what the other model does not share (an enum, a name it does not
// have), and a shared helper over that model's struct is called with a scalar.
use estimator_core::model;

#[model]
mod a {
    pub struct State {
        pub d: f64,
    }

    pub enum Mode {
        On,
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
    use super::a::{halve, missing, Mode, State as Other};

    pub struct State {
        pub h: f64,
    }

    #[measurement]
    pub fn m(x: &State) -> f64 {
        halve(x.h)
    }
}

fn main() {}
