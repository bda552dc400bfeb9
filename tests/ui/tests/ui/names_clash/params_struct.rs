use estimator_core::model;

#[model]
mod m {
    pub struct State {
        pub a: f64,
    }

    pub struct StepParams {
        pub dt: f64,
    }

    #[process]
    pub fn step(x: &State, dt: f64) -> State {
        State { a: x.a * dt }
    }
}

fn main() {}
