use estimator_core::model;

#[model]
mod m {
    pub struct State {
        pub a: f64,
    }

    #[measurement]
    pub fn range(x: &State) -> f64 {
        while x.a > 1.0 {}
        x.a
    }
}

fn main() {}
