use estimator_core::model;

#[model]
mod m {
    pub struct State {
        pub a: f32,
    }

    #[measurement]
    pub fn range(x: &State) -> f64 {
        f64::from(x.a)
    }
}

fn main() {}
