//! A struct named `RangeParams` next to a `#[measurement] fn range` without runtime parameters:
//! no `RangeParams` is generated (the parameters are `()`), so there is no clash.

use estimator_core::model;
use estimator_core::nalgebra::SMatrix;
use estimator_core::Measurement;

#[model]
pub mod m {
    pub struct State {
        pub a: f64,
    }

    pub struct RangeParams {
        pub k: f64,
    }

    #[measurement]
    pub fn range(x: &State) -> f64 {
        2.0 * x.a
    }

    #[measurement]
    pub fn scaled(x: &State, k: f64) -> f64 {
        k * x.a
    }
}

#[test]
fn params_name_unused() {
    let x = m::State { a: 0.25 };
    let xv = x.to_vector();
    let o = m::Range.observe(&xv, &());
    assert!((o.z[0] - m::range(&x)).abs() < 1e-12);
    assert!((o.H - SMatrix::<f64, 1, 1>::new(2.0)).norm() < 1e-12);
    let o = m::Scaled.observe(&xv, &m::ScaledParams { k: 3.0 });
    assert!((o.z[0] - 0.75).abs() < 1e-12);
    let p = m::RangeParams { k: 1.0 };
    assert_eq!(p.k, 1.0);
}
