//! A model using much of the language: consts (one a `usize` dimension), helpers, tuple lets,
//! `Matrix3::new` (row-major), `transpose`, `cross`, `dot`, `norm`, `std::f64::consts::PI`,
//! `f64::sin(x)`, a struct-valued measurement and every noise declaration. The test checks the
//! generated value and Jacobians against the user's own functions.

use estimator_core::model;
use estimator_core::nalgebra::{SMatrix, SVector, Vector2, Vector3};
use estimator_core::{Measurement, Process};

#[model]
pub mod nav {
    use estimator_core::nalgebra::{Matrix3, SVector, Vector2, Vector3};

    /// Number of calibration weights.
    pub const N: usize = 4;
    /// Drag coefficient.
    pub const DRAG: f64 = 0.5;
    /// A full turn.
    pub const TURN: f64 = 2.0 * std::f64::consts::PI;

    pub struct State {
        pub p: Vector3<f64>,
        pub v: Vector3<f64>,
        pub heading: f64,
        #[random_walk(std = 0.01)]
        pub w: SVector<f64, N>,
    }

    pub struct Input {
        #[noise(std = [0.1, 0.1, 0.2])]
        pub acc: Vector3<f64>,
        #[noise(std = 0.01)]
        pub rate: f64,
    }

    pub struct Polar {
        pub range: f64,
        pub bearing: f64,
    }

    pub fn rot_z(a: f64) -> Matrix3<f64> {
        let (s, c) = (a.sin(), f64::cos(a));
        Matrix3::new(c, -s, 0.0, s, c, 0.0, 0.0, 0.0, 1.0)
    }

    pub fn drag(v: &Vector3<f64>) -> Vector3<f64> {
        v * (-DRAG * v.norm())
    }

    #[process]
    pub fn step(x: &State, u: &Input, dt: f64) -> State {
        let r = rot_z(x.heading);
        let spin = Vector3::new(0.0, 0.0, u.rate);
        let a = r * u.acc + drag(&x.v) + x.v.cross(&spin);
        let shear = Matrix3::new(1.0, 0.2, 0.3, 0.0, 1.0, 0.4, 0.0, 0.0, 1.0);
        State {
            p: x.p + shear.transpose() * x.v * dt,
            v: x.v + a * dt,
            heading: x.heading + (u.rate + 0.01 * f64::sin(TURN * x.heading)) * dt,
            w: x.w * (1.0 - dt),
        }
    }

    #[measurement(std = [0.5, 0.01])]
    pub fn sighting(x: &State, beacon: &Vector2<f64>) -> Polar {
        let d = Vector2::new(x.p.x - beacon.x, x.p.y - beacon.y);
        Polar {
            range: d.norm(),
            bearing: d.y.atan2(d.x),
        }
    }

    #[measurement(std = 0.1)]
    pub fn weights(x: &State) -> f64 {
        let ones = SVector::<f64, N>::new(1.0, 1.0, 1.0, 1.0);
        x.w.dot(&ones) + x.w[3] * x.v.dot(&x.p)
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
fn navigation() {
    let x = nav::State {
        p: Vector3::new(1.0, -2.0, 0.5),
        v: Vector3::new(0.3, 0.2, -0.1),
        heading: 0.7,
        w: SVector::<f64, 4>::new(0.1, 0.2, 0.3, 0.4),
    };
    let u = nav::Input {
        acc: Vector3::new(0.5, -0.2, 9.8),
        rate: 0.05,
    };
    let dt = 0.1;
    let (xv, uv) = (x.to_vector(), u.to_vector());

    // The process: value, F and G against the user's function.
    let t = nav::Step.transition(&xv, &uv, &nav::StepParams { dt });
    let f = |x: &SVector<f64, 11>, u: &SVector<f64, 4>| {
        nav::step(&nav::State::from_vector(x), &nav::Input::from_vector(u), dt).to_vector()
    };
    assert!((t.x - f(&xv, &uv)).norm() < 1e-12);
    assert!((t.F - jacobian(|x| f(x, &uv), &xv)).norm() < 1e-6);
    assert!((t.G - jacobian(|u| f(&xv, u), &uv)).norm() < 1e-6);
    let noise = nav::Step.default_noise();
    assert_eq!(noise.input_variance[2], 0.2 * 0.2);
    assert_eq!(noise.random_walk[nav::State::W], 0.01 * 0.01);
    assert_eq!(noise.random_walk[nav::State::P], 0.0);

    // The struct-valued measurement.
    let beacon = Vector2::new(4.0, 2.0);
    let o = nav::Sighting.observe(&xv, &nav::SightingParams { beacon });
    let h = |x: &SVector<f64, 11>| nav::sighting(&nav::State::from_vector(x), &beacon).to_vector();
    assert!((o.z - h(&xv)).norm() < 1e-12);
    assert!((o.H - jacobian(h, &xv)).norm() < 1e-6);
    assert_eq!(
        nav::Sighting.default_variance(),
        Some(Vector2::new(0.25, 0.0001))
    );

    // The scalar measurement, without parameters.
    let o = nav::Weights.observe(&xv, &());
    let h =
        |x: &SVector<f64, 11>| SVector::<f64, 1>::new(nav::weights(&nav::State::from_vector(x)));
    assert!((o.z - h(&xv)).norm() < 1e-12);
    assert!((o.H - jacobian(h, &xv)).norm() < 1e-6);
}
