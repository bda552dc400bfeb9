use estimator_core::model;

#[model]
mod m {
    use estimator_core::nalgebra::Vector2;

    pub struct State {
        pub p: Vector2<f64>,
    }

    #[measurement]
    pub fn range(x: &State) -> Vector2<f64> {
        x.p.cross(&x.p)
    }
}

fn main() {}
