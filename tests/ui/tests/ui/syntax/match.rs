use estimator_core::model;

#[model]
mod m {
    pub struct State {
        pub a: f64,
    }

    #[measurement]
    pub fn range(x: &State) -> f64 {
        match x.a {
            _ => x.a,
        }
    }
}

fn main() {}
