// A state with a rotation is copied into the parameters of every step (`At`), so it and the
// input derive Clone.
use estimator_core::model;

#[model]
mod m {
    use estimator_core::nalgebra::{UnitQuaternion, Vector3};

    pub struct State {
        pub q: UnitQuaternion<f64>,
    }

    pub struct Input {
        pub w: Vector3<f64>,
    }

    #[process]
    pub fn step(x: &State, u: &Input, dt: f64) -> State {
        State { q: x.q * UnitQuaternion::from_scaled_axis(u.w * dt) }
    }
}

fn main() {}
