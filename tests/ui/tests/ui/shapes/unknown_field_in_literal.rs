use estimator_core::model;

#[model]
mod m {
    pub struct State {
        pub a: f64,
    }

    #[process]
    pub fn step(x: &State) -> State {
        State { a: x.a, c: 1.0 }
    }
}

fn main() {}
