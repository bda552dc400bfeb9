use estimator_core::model;

#[model]
mod m {
    pub struct State {
        pub a: f64,
    }

    #[measurement]
    pub fn range(x: &State) -> f64 {
        const K: f64 = 2.0;
        K * x.a
    }
}

fn main() {}
