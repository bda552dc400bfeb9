use estimator_core::model;

#[model]
mod m {
    use estimator_core::nalgebra::Vector3;

    pub struct State {
        pub a: f64,
    }

    pub struct Input {
        #[noise(std = [0.1, 0.2])]
        pub f: Vector3<f64>,
    }

    #[process]
    pub fn step(x: &State, u: &Input, dt: f64) -> State {
        State {
            a: x.a + u.f.z * dt,
        }
    }
}

fn main() {}
