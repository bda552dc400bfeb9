// What a rotation does not do: negation, addition, an unknown method or constructor, a
// rotation vector of the wrong size; and `first_order` without a step length.
use estimator_core::model;

#[model]
mod m {
    use estimator_core::nalgebra::{UnitQuaternion, Vector2, Vector3};

    #[derive(Clone, Copy)] pub struct State {
        pub q: UnitQuaternion<f64>,
    }

    #[process(first_order)]
    pub fn step(x: &State) -> State {
        State { q: x.q * UnitQuaternion::from_scaled_axis(Vector3::new(0.1, 0.0, 0.0)) }
    }

    #[measurement(std = 0.1)]
    pub fn a(x: &State) -> Vector3<f64> {
        let n = -x.q;
        let s = x.q + x.q;
        let e = x.q.euler_angles();
        let r = UnitQuaternion::from_euler_angles(0.1, 0.2, 0.3);
        let v = UnitQuaternion::from_scaled_axis(Vector2::new(0.1, 0.2));
        x.q * Vector3::new(1.0, 0.0, 0.0)
    }
}

fn main() {}
