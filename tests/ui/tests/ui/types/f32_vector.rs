use estimator_core::model;

#[model]
mod m {
    use estimator_core::nalgebra::Vector3;

    pub struct State {
        pub v: Vector3<f32>,
    }

    #[measurement]
    pub fn range(x: &State) -> f64 {
        f64::from(x.v.x)
    }
}

fn main() {}
