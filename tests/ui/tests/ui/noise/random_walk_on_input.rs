use estimator_core::model;

#[model]
mod m {
    pub struct State {
        pub a: f64,
    }

    pub struct Input {
        #[random_walk(std = 0.1)]
        pub f: f64,
    }

    #[process]
    pub fn step(x: &State, u: &Input, dt: f64) -> State {
        State { a: x.a + u.f * dt }
    }
}

fn main() {}
