// The fields of an embedded struct keep their names: one that is also a field of the outer
// struct would give two offset constants of one name.
use estimator_core::model;

#[model]
mod inner {
    pub struct State {
        pub p: f64,
        pub v: f64,
    }

    #[measurement]
    pub fn position(x: &State) -> f64 {
        x.p
    }
}

#[model]
mod outer {
    #[helpers]
    use super::inner::State as Kinematics;

    pub struct State {
        #[flatten]
        pub k: Kinematics,
        pub v: f64,
    }

    #[measurement]
    pub fn speed(x: &State) -> f64 {
        x.v
    }
}

fn main() {}
