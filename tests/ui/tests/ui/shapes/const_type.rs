use estimator_core::model;

#[model]
mod m {
    use estimator_core::nalgebra::Vector2;

    pub struct State {
        pub a: f64,
    }

    pub const K: Vector2<f64> = 1.0;

    #[measurement]
    pub fn range(x: &State) -> f64 {
        K.x * x.a
    }
}

fn main() {}
