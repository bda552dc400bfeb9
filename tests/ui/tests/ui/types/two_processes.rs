use estimator_core::model;

#[model]
mod m {
    pub struct State {
        pub a: f64,
    }

    #[process]
    pub fn step(x: &State) -> State {
        State { a: x.a }
    }

    #[process]
    pub fn step2(x: &State) -> State {
        State { a: 2.0 * x.a }
    }
}

fn main() {}
