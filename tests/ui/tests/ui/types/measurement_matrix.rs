use estimator_core::model;

#[model]
mod m {
    use estimator_core::nalgebra::Matrix2;

    pub struct State {
        pub a: f64,
    }

    #[measurement]
    pub fn range(x: &State) -> Matrix2<f64> {
        Matrix2::identity() * x.a
    }
}

fn main() {}
