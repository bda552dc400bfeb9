use estimator_core::model;

#[model]
mod m {
    pub struct State {
        #[noise(std = 0.1)]
        pub a: f64,
    }

    pub struct Input {
        pub f: f64,
    }

    #[process]
    pub fn step(x: &State, u: &Input, dt: f64) -> State {
        State { a: x.a + u.f * dt }
    }
}

fn main() {}
