use estimator_core::model;

#[model]
mod m {
    pub struct State {
        pub names: f64,
    }

    #[measurement]
    pub fn range(x: &State) -> f64 {
        x.names
    }
}

fn main() {}
