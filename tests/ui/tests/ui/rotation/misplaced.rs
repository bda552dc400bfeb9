// A rotation where the model language has no use for one: in the process input, marked as an
// angle, and as a measurement's value.
use estimator_core::model;

#[model]
mod m {
    use estimator_core::nalgebra::{UnitQuaternion, Vector3};

    #[derive(Clone, Copy)] pub struct State {
        #[angle]
        pub q: UnitQuaternion<f64>,
    }

    #[derive(Clone, Copy)] pub struct Input {
        pub turn: UnitQuaternion<f64>,
        pub w: Vector3<f64>,
    }

    #[process]
    pub fn step(x: &State, u: &Input) -> State {
        State { q: x.q * u.turn }
    }

    #[measurement(std = 0.1)]
    pub fn attitude(x: &State) -> UnitQuaternion<f64> {
        x.q
    }
}

fn main() {}
