//! User items named like the locals of the generated code (`F`, `G`, `H`, `P`, `M`, `t0`): the
//! `#[process] fn f` and the `#[measurement]`s `h`, `p` and `m` generate the structs `F`, `H`,
//! `P` and `M`, next to the consts `G` and `t0`. The test evaluates every generated function.

use estimator_core::model;
use estimator_core::nalgebra::{SMatrix, SVector};
use estimator_core::{Measurement, Process};

#[model]
pub mod clash {
    /// A gain named like the input Jacobian.
    pub const G: f64 = 0.5;
    /// A time named like the first graph node.
    #[allow(non_upper_case_globals)]
    pub const t0: f64 = 2.0;

    pub struct State {
        pub a: f64,
        #[random_walk(std = 0.1)]
        pub b: f64,
    }

    pub struct Input {
        #[noise(std = 0.2)]
        pub u: f64,
    }

    #[process]
    pub fn f(x: &State, u: &Input, dt: f64) -> State {
        State {
            a: x.a + G * x.b * dt,
            b: x.b + u.u * dt,
        }
    }

    #[measurement(std = 0.1)]
    pub fn h(x: &State) -> f64 {
        t0 * x.a * x.b
    }

    #[measurement]
    pub fn p(x: &State) -> f64 {
        x.a.sin()
    }

    #[measurement]
    pub fn m(x: &State) -> f64 {
        x.b.exp()
    }
}

#[test]
fn generated_locals() {
    let x = clash::State { a: 0.3, b: -0.4 };
    let u = clash::Input { u: 1.5 };
    let (xv, uv) = (x.to_vector(), u.to_vector());
    let dt = 0.1;

    let t = clash::F.transition(&xv, &uv, &clash::FParams { dt });
    let next = clash::f(&x, &u, dt);
    assert!((t.x - next.to_vector()).norm() < 1e-12);
    assert!((t.F - SMatrix::<f64, 2, 2>::new(1.0, clash::G * dt, 0.0, 1.0)).norm() < 1e-12);
    assert!((t.G - SMatrix::<f64, 2, 1>::new(0.0, dt)).norm() < 1e-12);
    let p = SMatrix::<f64, 2, 2>::new(2.0, 0.5, 0.5, 1.0);
    assert!((clash::F.propagate_covariance(&t.F, &p) - t.F * p * t.F.transpose()).norm() < 1e-12);
    let var = SVector::<f64, 1>::new(0.04);
    let q = clash::F.input_noise_covariance(&t.G, &var);
    assert!((q - t.G * t.G.transpose() * 0.04).norm() < 1e-12);

    let o = clash::H.observe(&xv, &());
    assert!((o.z[0] - clash::h(&x)).abs() < 1e-12);
    assert!((o.H - SMatrix::<f64, 1, 2>::new(clash::t0 * x.b, clash::t0 * x.a)).norm() < 1e-12);

    let o = clash::P.observe(&xv, &());
    assert!((o.z[0] - x.a.sin()).abs() < 1e-12);
    assert!((o.H - SMatrix::<f64, 1, 2>::new(x.a.cos(), 0.0)).norm() < 1e-12);

    let o = clash::M.observe(&xv, &());
    assert!((o.z[0] - x.b.exp()).abs() < 1e-12);
    assert!((o.H - SMatrix::<f64, 1, 2>::new(0.0, x.b.exp())).norm() < 1e-12);
}
