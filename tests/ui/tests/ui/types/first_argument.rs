use estimator_core::model;

#[model]
mod m {
    #[measurement]
    pub fn range(a: f64) -> f64 {
        a
    }
}

fn main() {}
