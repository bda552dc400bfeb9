use estimator_core::model;

#[model]
mod m {
    pub struct State {
        pub a: f64,
    }

    #[measurement]
    pub fn range(x: &State, w: Vec<f64>) -> f64 {
        x.a * w[0]
    }
}

fn main() {}
