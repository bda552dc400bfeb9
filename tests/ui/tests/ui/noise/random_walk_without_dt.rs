use estimator_core::model;

#[model]
mod m {
    pub struct State {
        #[random_walk(std = 0.1)]
        pub a: f64,
    }

    #[process]
    pub fn step(x: &State, h: f64) -> State {
        State { a: x.a * h }
    }
}

fn main() {}
