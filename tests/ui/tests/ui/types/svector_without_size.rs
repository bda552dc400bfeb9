use estimator_core::model;

#[model]
mod m {
    use estimator_core::nalgebra::SVector;

    pub struct State {
        pub v: SVector<f64>,
    }

    #[measurement]
    pub fn range(x: &State) -> f64 {
        x.v.x
    }
}

fn main() {}
