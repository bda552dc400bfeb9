use estimator_core::model;

#[model]
mod m {
    pub struct State {
        pub a: f64,
    }

    pub struct Step;

    #[process]
    pub fn step(x: &State) -> State {
        State { a: x.a }
    }
}

fn main() {}
