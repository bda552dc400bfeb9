use estimator_core::model;

#[model]
mod m {
    use estimator_core::nalgebra::Vector3;

    pub struct State {
        pub a: f64,
        pub v: Vector3<f64>,
    }

    #[process]
    pub fn step(x: &State, dt: f64) -> State {
        State {
            a: x.a.max(0.0),
            v: x.v * dt,
        }
    }

    #[measurement]
    pub fn range(x: &State) -> f64 {
        x.v.norm() + gain
    }

    #[measurement]
    pub fn speed(x: &State) -> f64 {
        if x.a > 0.0 {
            x.v.norm()
        } else {
            0.0
        }
    }
}

fn main() {}
