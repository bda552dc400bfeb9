use estimator_core::model;

#[model]
mod m {
    pub struct State {
        pub a: f64,
    }

    pub struct Input {
        #[noise(var = 0.01)]
        pub f: f64,
    }

    #[process]
    pub fn step(x: &State, u: &Input, dt: f64) -> State {
        State { a: x.a + u.f * dt }
    }
}

fn main() {}
