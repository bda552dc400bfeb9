use estimator_core::model;

#[model]
mod m {
    pub struct State {
        #[angle(deg)]
        pub a: f64,
    }

    #[process]
    pub fn step(x: &State, #[dt] h: f64, #[dt] k: f64) -> State {
        State { a: x.a * h * k }
    }

    #[measurement(std = 0.1)]
    pub fn gauge(x: &State, #[dt] g: f64) -> f64 {
        x.a * g
    }
}

fn main() {}
