use estimator_core::model;

#[model]
mod m {
    use estimator_core::nalgebra::Vector2;

    pub struct State {
        #[random_walk(std = [0.1, 0.2, 0.3])]
        pub p: Vector2<f64>,
    }

    #[process]
    pub fn step(x: &State, dt: f64) -> State {
        State { p: x.p * dt }
    }
}

fn main() {}
