use estimator_core::model;

#[model]
mod m {
    use estimator_core::nalgebra::Vector2;

    pub struct State {
        pub a: f64,
    }

    #[process]
    pub fn step(x: &State) -> State {
        State {
            a: Vector2::new(x.a, x.a),
        }
    }
}

fn main() {}
