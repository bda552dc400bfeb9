use estimator_core::model;

#[model]
mod m {
    #[allow(non_snake_case)]
    pub struct State {
        pub a: f64,
        pub A: f64,
    }

    #[measurement]
    pub fn range(x: &State) -> f64 {
        x.a + x.A
    }
}

fn main() {}
