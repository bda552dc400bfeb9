// `#[flatten]` on a field that is not a struct, noise declared on an embedded struct itself
// rather than on its fields, and a struct that embeds itself through another.
use estimator_core::model;

#[model]
mod m {
    pub struct Inner {
        pub p: f64,
    }

    pub struct State {
        #[flatten]
        pub v: f64,
        #[flatten]
        #[random_walk(std = 0.1)]
        pub inner: Inner,
    }

    pub struct A {
        #[flatten]
        pub b: B,
    }

    pub struct B {
        #[flatten]
        pub a: A,
    }

    #[process]
    pub fn step(x: &State, dt: f64, a: &A) -> State {
        State { v: x.v + dt, inner: x.inner }
    }
}

fn main() {}
