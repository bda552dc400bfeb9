//! A model without input: helpers calling helpers and taking the state, shadowing, blocks,
//! `identity`/`zeros`, matrix indexing, `component_mul`, `scale`, `mul_add`, `powi`, a matrix
//! parameter. The test checks the generated value and Jacobians against the user's functions.

// The case module and its model are both `pendulum`, as a user would name them.
#![allow(clippy::module_inception)]

use estimator_core::model;
use estimator_core::nalgebra::{Matrix2x3, SMatrix, SVector, Vector2};
use estimator_core::{Measurement, Process};

#[model]
pub mod pendulum {
    use estimator_core::nalgebra::{Matrix2, Matrix2x3, Vector2, Vector3};

    /// Gravity (m/s²).
    pub const GRAVITY: f64 = 9.81;
    /// Arm length (m).
    pub const L: f64 = 1.5;

    pub struct State {
        pub angle: f64,
        pub rate: f64,
        #[random_walk(std = 1e-3)]
        pub damping: f64,
    }

    pub fn square(t: f64) -> f64 {
        t.powi(2)
    }

    pub fn energy(x: &State) -> f64 {
        0.5 * square(L * x.rate) + GRAVITY * L * (1.0 - x.angle.cos())
    }

    #[process]
    pub fn step(x: &State, dt: f64) -> State {
        let accel = -(GRAVITY / L) * f64::sin(x.angle) - x.damping * x.rate;
        let rate = accel.mul_add(dt, x.rate);
        let rate = {
            let k = 1.0 - 0.5 * x.damping * dt;
            k * rate
        };
        State {
            angle: x.angle + rate * dt,
            rate,
            damping: x.damping,
        }
    }

    #[measurement(std = [0.01, 0.02])]
    pub fn bob(x: &State, pivot: &Vector2<f64>) -> Vector2<f64> {
        let arm = Vector2::new(x.angle.sin(), -x.angle.cos()).scale(L);
        let tilt = Matrix2::identity() + Matrix2::new(0.0, 0.01, -0.01, 0.0);
        pivot + tilt * arm + Vector2::zeros()
    }

    #[measurement(std = 0.5)]
    pub fn energy_meter(x: &State) -> f64 {
        energy(x)
    }

    #[measurement]
    pub fn gyro(x: &State, mount: &Matrix2x3<f64>) -> Vector2<f64> {
        let w = Vector3::new(0.1, 0.0, x.rate);
        mount * w.component_mul(&w) + Vector2::new(mount[(1, 2)] * x.angle, 0.0)
    }
}

/// Central finite differences of `f` at `x`.
fn jacobian<const N: usize, const M: usize>(
    f: impl Fn(&SVector<f64, N>) -> SVector<f64, M>,
    x: &SVector<f64, N>,
) -> SMatrix<f64, M, N> {
    let mut out = SMatrix::<f64, M, N>::zeros();
    for j in 0..N {
        let h = 1e-6 * (1.0 + x[j].abs());
        let (mut hi, mut lo) = (*x, *x);
        hi[j] += h;
        lo[j] -= h;
        out.set_column(j, &((f(&hi) - f(&lo)) / (2.0 * h)));
    }
    out
}

#[test]
fn pendulum() {
    let x = pendulum::State {
        angle: 0.4,
        rate: -0.3,
        damping: 0.05,
    };
    let xv = x.to_vector();
    let dt = 0.01;

    let t = pendulum::Step.transition(&xv, &SVector::zeros(), &pendulum::StepParams { dt });
    let f = |x: &SVector<f64, 3>| pendulum::step(&pendulum::State::from_vector(x), dt).to_vector();
    assert!((t.x - f(&xv)).norm() < 1e-12);
    assert!((t.F - jacobian(f, &xv)).norm() < 1e-6);
    assert_eq!(
        pendulum::Step.step_length(&pendulum::StepParams { dt }),
        Some(dt)
    );

    let pivot = Vector2::new(0.0, 2.0);
    let o = pendulum::Bob.observe(&xv, &pendulum::BobParams { pivot });
    let h = |x: &SVector<f64, 3>| pendulum::bob(&pendulum::State::from_vector(x), &pivot);
    assert!((o.z - h(&xv)).norm() < 1e-12);
    assert!((o.H - jacobian(h, &xv)).norm() < 1e-6);

    let o = pendulum::EnergyMeter.observe(&xv, &());
    let h = |x: &SVector<f64, 3>| {
        SVector::<f64, 1>::new(pendulum::energy_meter(&pendulum::State::from_vector(x)))
    };
    assert!((o.z - h(&xv)).norm() < 1e-12);
    assert!((o.H - jacobian(h, &xv)).norm() < 1e-6);

    let mount = Matrix2x3::new(1.0, 2.0, 3.0, 4.0, 5.0, 6.0);
    let o = pendulum::Gyro.observe(&xv, &pendulum::GyroParams { mount });
    let h = |x: &SVector<f64, 3>| pendulum::gyro(&pendulum::State::from_vector(x), &mount);
    assert!((o.z - h(&xv)).norm() < 1e-12);
    assert!((o.H - jacobian(h, &xv)).norm() < 1e-6);
    assert_eq!(pendulum::Gyro.default_variance(), None);
}
