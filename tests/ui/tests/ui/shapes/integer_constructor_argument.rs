use estimator_core::model;

#[model]
mod m {
    use estimator_core::nalgebra::Vector2;

    pub struct State {
        pub a: f64,
    }

    #[measurement]
    pub fn range(x: &State) -> Vector2<f64> {
        Vector2::new(x.a, 0)
    }
}

fn main() {}
