use estimator_core::model;

#[model]
mod m {
    pub struct State {
        pub a: f64,
    }

    #[measurement]
    pub fn range(x: &State) -> f64 {
        let n = 2;
        x.a.powi(n)
    }
}

fn main() {}
