use estimator_core::model;

#[model]
mod m {
    pub struct State {
        pub a: f64,
    }

    #[measurement]
    pub fn range(x: &State) -> f64 {
        x.a
    }

    #[measurement]
    pub fn range_(x: &State) -> f64 {
        2.0 * x.a
    }
}

fn main() {}
