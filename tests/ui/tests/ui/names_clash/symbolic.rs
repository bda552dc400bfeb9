use estimator_core::model;

#[model]
mod m {
    pub struct State {
        pub a: f64,
    }

    pub const SYMBOLIC: f64 = 1.0;

    #[measurement]
    pub fn range(x: &State) -> f64 {
        x.a
    }
}

fn main() {}
