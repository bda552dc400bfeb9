use estimator_core::model;

#[model]
mod m {
    pub struct State {
        pub a: f64,
    }

    #[measurement]
    pub fn range(x: &State) -> f64 {
        f64::from(x.a > 0.0) * x.a
    }
}

fn main() {}
