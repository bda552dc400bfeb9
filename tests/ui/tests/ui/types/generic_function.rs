use estimator_core::model;

#[model]
mod m {
    pub struct State {
        pub a: f64,
    }

    #[measurement]
    pub fn range<T>(x: &State) -> f64 {
        x.a
    }
}

fn main() {}
