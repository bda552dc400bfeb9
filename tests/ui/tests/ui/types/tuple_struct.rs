use estimator_core::model;

#[model]
mod m {
    pub struct State(pub f64);

    #[measurement]
    pub fn range(x: &State) -> f64 {
        x.0
    }
}

fn main() {}
