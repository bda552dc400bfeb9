use estimator_core::model;

#[model]
mod m {
    pub struct State {
        pub a: f64,
    }

    #[measurement]
    pub fn range(x: &State) -> f64 {
        let (b, c) = (x.a, 2.0, 3.0);
        b * c
    }
}

fn main() {}
