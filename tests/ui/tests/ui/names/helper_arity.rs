use estimator_core::model;

#[model]
mod m {
    pub struct State {
        pub a: f64,
    }

    pub fn square(t: f64) -> f64 {
        t * t
    }

    #[measurement]
    pub fn range(x: &State) -> f64 {
        square(x.a, 2.0)
    }
}

fn main() {}
