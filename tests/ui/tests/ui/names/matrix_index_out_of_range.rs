use estimator_core::model;

#[model]
mod m {
    use estimator_core::nalgebra::Matrix2;

    pub struct State {
        pub a: f64,
    }

    #[measurement]
    pub fn range(x: &State, m: &Matrix2<f64>) -> f64 {
        m[(0, 2)] * x.a
    }
}

fn main() {}
