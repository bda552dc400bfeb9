use estimator_core::model;

#[model]
mod m {
    pub struct State {
        pub dim: f64,
    }

    #[measurement]
    pub fn range(x: &State) -> f64 {
        x.dim
    }
}

fn main() {}
