use estimator_core::model;

#[model]
mod m {
    pub struct State {
        pub a: f64,
    }

    pub fn f(t: f64) -> f64 {
        g(t)
    }

    pub fn g(t: f64) -> f64 {
        f(t)
    }

    #[measurement]
    pub fn range(x: &State) -> f64 {
        f(x.a)
    }
}

fn main() {}
