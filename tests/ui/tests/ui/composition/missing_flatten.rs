// A field whose type is another model struct must say that it embeds it.
use estimator_core::model;

#[model]
mod m {
    pub struct Inner {
        pub p: f64,
    }

    pub struct State {
        pub inner: Inner,
        pub v: f64,
    }

    #[measurement]
    pub fn range(x: &State) -> f64 {
        x.v
    }
}

fn main() {}
