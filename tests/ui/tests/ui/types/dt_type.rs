use estimator_core::model;

#[model]
mod m {
    use estimator_core::nalgebra::Vector2;

    pub struct State {
        pub a: f64,
    }

    #[process]
    pub fn step(x: &State, dt: Vector2<f64>) -> State {
        State { a: x.a + dt.x }
    }
}

fn main() {}
