use estimator_core::model;

#[model]
mod m {
    pub struct State {
        pub a: f64,
    }

    #[process]
    pub fn step(x: &State, u: &State) -> State {
        State { a: x.a + u.a }
    }
}

fn main() {}
