// rustc itself rejects a non-inline module in macro input (E0658, E0583) before #[model] runs.
use estimator_core::model;

#[model]
mod m;

fn main() {}
