//! The symbolic Jacobians of every ready-made model, as a person reviews them: the value, the
//! structure and each nonzero entry in infix, then the matrices in LaTeX. Reviewed with
//! `cargo insta review`; checked against finite differences in `jacobians.rs`.

use crate::common;

use common::listing;
use estimator_models::crane::{constant_velocity, crane, four_state, stationary};
use estimator_models::ins::ins15;

#[test]
fn crane_stationary() {
    insta::assert_snapshot!(listing(stationary::SYMBOLIC));
}

#[test]
fn crane_constant_velocity() {
    insta::assert_snapshot!(listing(constant_velocity::SYMBOLIC));
}

#[test]
fn crane_accelerating() {
    insta::assert_snapshot!(listing(crane::SYMBOLIC));
}

#[test]
fn crane_four_state() {
    insta::assert_snapshot!(listing(four_state::SYMBOLIC));
}

#[test]
fn ins15() {
    insta::assert_snapshot!(listing(ins15::SYMBOLIC));
}
