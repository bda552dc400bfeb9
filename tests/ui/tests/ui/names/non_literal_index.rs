use estimator_core::model;

#[model]
mod m {
    use estimator_core::nalgebra::Vector3;

    pub struct State {
        pub a: f64,
        pub v: Vector3<f64>,
    }

    #[measurement]
    pub fn range(x: &State) -> f64 {
        let i = 1;
        x.v[i]
    }
}

fn main() {}
