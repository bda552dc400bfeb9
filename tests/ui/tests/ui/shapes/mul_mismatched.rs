use estimator_core::model;

#[model]
mod m {
    use estimator_core::nalgebra::{Matrix2, Vector3};

    pub struct State {
        pub a: f64,
        pub v: Vector3<f64>,
    }

    #[measurement]
    pub fn range(x: &State, m: &Matrix2<f64>) -> Vector3<f64> {
        m * x.v
    }
}

fn main() {}
