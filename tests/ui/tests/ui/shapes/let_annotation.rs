use estimator_core::model;

#[model]
mod m {
    use estimator_core::nalgebra::Vector3;

    pub struct State {
        pub a: f64,
    }

    #[measurement]
    pub fn range(x: &State) -> f64 {
        let b: Vector3<f64> = x.a;
        b.x
    }
}

fn main() {}
