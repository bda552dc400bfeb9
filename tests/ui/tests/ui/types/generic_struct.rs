use estimator_core::model;

#[model]
mod m {
    pub struct State<T> {
        pub a: T,
    }

    #[measurement]
    pub fn range(x: &State<f64>) -> f64 {
        x.a
    }
}

fn main() {}
