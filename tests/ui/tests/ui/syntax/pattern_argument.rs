use estimator_core::model;

#[model]
mod m {
    pub struct State {
        pub a: f64,
    }

    #[measurement]
    pub fn range(&State { a }: &State) -> f64 {
        a
    }
}

fn main() {}
