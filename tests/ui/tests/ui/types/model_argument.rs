use estimator_core::model;

#[model(ekf)]
mod m {
    pub struct State {
        pub a: f64,
    }

    #[measurement]
    pub fn range(x: &State) -> f64 {
        x.a
    }
}

fn main() {}
