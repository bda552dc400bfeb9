use estimator_core::model;

#[model]
mod m {
    pub struct State {
        pub a: f64,
    }

    #[measurement]
    pub fn range(x: &State) -> f64 {
        let t = (x.a, 2.0 * x.a);
        t.0
    }
}

fn main() {}
