// `#[helpers] use` of a module that is not a `#[model]`: the compiler finds no helper macro in it
// and says so at the module's name in the path.
use estimator_core::model;

pub mod plain {
    pub fn twice(v: f64) -> f64 {
        2.0 * v
    }
}

#[model]
mod m {
    #[helpers]
    use super::plain::twice;

    pub struct State {
        pub a: f64,
    }

    #[measurement]
    pub fn range(x: &State) -> f64 {
        twice(x.a)
    }
}

fn main() {}
