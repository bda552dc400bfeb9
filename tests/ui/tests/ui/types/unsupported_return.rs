use estimator_core::model;

#[model]
mod m {
    pub struct State {
        pub a: f64,
    }

    #[measurement]
    pub fn range(x: &State) -> Vec<f64> {
        vec![x.a]
    }
}

fn main() {}
