use estimator_core::model;

#[model]
mod m {
    pub struct State {
        pub a: f64,
    }

    #[process]
    #[measurement]
    pub fn step(x: &State) -> State {
        State { a: x.a }
    }
}

fn main() {}
