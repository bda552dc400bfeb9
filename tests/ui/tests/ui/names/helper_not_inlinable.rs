use estimator_core::model;

#[model]
mod m {
    pub struct State {
        pub a: f64,
    }

    pub fn damp(mut t: f64) -> f64 {
        t *= 0.5;
        t
    }

    #[measurement]
    pub fn range(x: &State) -> f64 {
        damp(x.a)
    }
}

fn main() {}
