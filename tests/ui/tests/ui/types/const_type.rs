use estimator_core::model;

#[model]
mod m {
    pub struct State {
        pub a: f64,
    }

    pub const K: f32 = 2.0;

    #[measurement]
    pub fn range(x: &State) -> f64 {
        f64::from(K) * x.a
    }
}

fn main() {}
