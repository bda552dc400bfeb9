use estimator_core::model;

#[model]
mod m {
    pub struct State {
        pub a: f64,
    }

    #[measurement(var = 1.0)]
    pub fn range(x: &State) -> f64 {
        x.a
    }
}

fn main() {}
