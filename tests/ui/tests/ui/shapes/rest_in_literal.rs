use estimator_core::model;

#[model]
mod m {
    pub struct State {
        pub a: f64,
        pub b: f64,
    }

    #[process]
    pub fn step(x: &State) -> State {
        State { a: 2.0 * x.a, ..*x }
    }
}

fn main() {}
