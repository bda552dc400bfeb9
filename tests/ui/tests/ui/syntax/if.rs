use estimator_core::model;

#[model]
mod m {
    pub struct State {
        pub a: f64,
    }

    #[measurement]
    pub fn range(x: &State) -> f64 {
        if x.a > 0.0 {
            x.a
        } else {
            -x.a
        }
    }
}

fn main() {}
