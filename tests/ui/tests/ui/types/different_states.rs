use estimator_core::model;

#[model]
mod m {
    pub struct State {
        pub a: f64,
    }

    pub struct Other {
        pub b: f64,
    }

    #[process]
    pub fn step(x: &State) -> State {
        State { a: x.a }
    }

    #[measurement]
    pub fn range(y: &Other) -> f64 {
        y.b
    }
}

fn main() {}
