use estimator_core::model;

#[model]
mod m {
    use estimator_core::nalgebra::Vector2;

    pub struct State {
        pub a: f64,
    }

    pub fn twice(t: f64) -> Vector2<f64> {
        2.0 * t
    }

    #[measurement]
    pub fn range(x: &State) -> f64 {
        twice(x.a).x
    }
}

fn main() {}
