use estimator_core::model;

#[model]
mod m {
    pub struct State {}

    #[measurement]
    pub fn range(_x: &State) -> f64 {
        1.0
    }
}

fn main() {}
