use estimator_core::model;

#[model]
mod m {
    pub struct State {
        pub a: f64,
    }

    #[process]
    pub fn step(x: &State) -> f64 {
        x.a
    }
}

fn main() {}
