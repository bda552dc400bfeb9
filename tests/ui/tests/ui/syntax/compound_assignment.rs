use estimator_core::model;

#[model]
mod m {
    pub struct State {
        pub a: f64,
    }

    #[measurement]
    pub fn range(x: &State) -> f64 {
        let mut b = x.a;
        b += 1.0;
        b
    }
}

fn main() {}
