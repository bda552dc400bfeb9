use estimator_core::model;

#[model]
fn f() {}

fn main() {}
