use estimator_core::model;

#[model]
mod m {
    pub struct State {
        pub a: f64,
    }

    pub const K: f64 = 2.0 * K;

    #[measurement]
    pub fn range(x: &State) -> f64 {
        x.a * K
    }
}

fn main() {}
