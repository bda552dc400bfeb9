//! Rotations as state fields: a rigid body with its attitude (a `UnitQuaternion<f64>`, embedded
//! with a gyro bias from a struct of its own), position and velocity. `#[model]` derives F, G
//! and H in the error (tangent) coordinates (δθ of q = q̂ ⊗ Exp(δθ), then the vectors); they
//! match central differences through ⊕ and ⊖ of the user's own functions, the `first_order`
//! form is within its second-order bound of the exact one, and the generated `Inject` makes
//! `Eskf` inject and reset as the hand-written loop does, bit for bit; the generated typed
//! `Filter` is that loop.

// A model body may borrow a reference again (`&l` of `l: &Vector3`); the macro reads it
// either way, and this case keeps the form users write.
#![allow(clippy::needless_borrow)]

use estimator_core::check::{self, CheckOptions, Which};
use estimator_core::eskf::Eskf;
use estimator_core::model;
use estimator_core::nalgebra::{SMatrix, SVector, UnitQuaternion, Vector3};
use estimator_core::rotation::At;
use estimator_core::{Inject, Layout, Measurement, Process, QNoise, Update};

#[model]
pub mod body {
    use estimator_core::nalgebra::{UnitQuaternion, Vector3};

    /// An attitude and its gyro's bias.
    #[derive(Debug, Clone, Copy, PartialEq)]
    pub struct Attitude {
        #[unit("rad")]
        pub q: UnitQuaternion<f64>,
        #[unit("rad/s")]
        #[random_walk(std = 1e-3)]
        pub bg: Vector3<f64>,
    }

    #[derive(Debug, Clone, Copy, PartialEq)]
    pub struct State {
        #[flatten]
        pub att: Attitude,
        #[unit("m")]
        pub p: Vector3<f64>,
        #[unit("m/s")]
        pub v: Vector3<f64>,
    }

    #[derive(Debug, Clone, Copy, PartialEq)]
    pub struct Input {
        #[noise(std = 0.01)]
        pub gyro: Vector3<f64>,
        #[noise(std = 0.1)]
        pub acc: Vector3<f64>,
    }

    const G: f64 = 9.81;

    /// Strapdown in a flat world: attitude by the corrected rate, velocity by the specific force
    /// rotated into the navigation frame plus gravity.
    #[process]
    pub fn step(x: &State, u: &Input, dt: f64) -> State {
        let w = u.gyro - x.att.bg;
        let a = x.att.q * u.acc + Vector3::new(0.0, 0.0, -G);
        State {
            att: Attitude {
                q: x.att.q * UnitQuaternion::from_scaled_axis(w * dt),
                bg: x.att.bg,
            },
            p: x.p + x.v * dt,
            v: x.v + a * dt,
        }
    }

    /// A position fix.
    #[measurement(std = 0.5)]
    pub fn position(x: &State) -> Vector3<f64> {
        x.p
    }

    /// The velocity in the body frame, by the rotation matrix.
    #[measurement(std = 0.1)]
    pub fn body_velocity(x: &State) -> Vector3<f64> {
        x.att.q.to_rotation_matrix().transpose() * x.v
    }

    /// The direction of a landmark at `l`, seen in the body frame, relative to a reference
    /// attitude `r` (a rotation parameter); and the quaternion's scalar part.
    #[measurement(std = 0.01)]
    pub fn landmark(x: &State, l: &Vector3<f64>, r: &UnitQuaternion<f64>) -> Vector3<f64> {
        let q = r.inverse() * x.att.q * UnitQuaternion::identity();
        q.inverse_transform_vector(&(l - x.p)) + q.transform_vector(&l) * x.att.q.w
    }
}

/// The same model's step with F and G to first order in dt.
#[model]
pub mod first {
    #[helpers]
    use super::body::{step as body_step, Input, State};

    #[process(first_order)]
    pub fn step(x: &State, u: &Input, dt: f64) -> State {
        body_step(x, u, dt)
    }
}

#[allow(non_snake_case)]
fn check_tangent<const R: usize, const C: usize>(
    which: Which,
    J: &SMatrix<f64, R, C>,
    f: impl Fn(&SVector<f64, C>) -> SVector<f64, R>,
    names: &'static estimator_core::symbolic::SymbolicFunction,
) {
    let opts = CheckOptions::default().with_names(names);
    let report = check::jacobian(which, J, &f, &SVector::zeros(), &opts).unwrap();
    assert!(report.is_ok(), "{report}");
}

#[allow(non_snake_case)]
#[test]
fn rotation() {
    // The layout: the tangent's names, units and offsets; the stored form (q as w, i, j, k).
    assert_eq!(body::State::DIM, 12);
    assert_eq!(body::State::STORAGE_DIM, 13);
    assert_eq!(
        <body::State as Layout>::NAMES,
        [
            "q[0]", "q[1]", "q[2]", "bg[0]", "bg[1]", "bg[2]", "p[0]", "p[1]", "p[2]", "v[0]",
            "v[1]", "v[2]"
        ]
    );
    assert_eq!(&body::State::UNITS[..4], ["rad", "rad", "rad", "rad/s"]);
    assert_eq!(
        (
            body::State::ATT,
            body::State::Q,
            body::State::BG,
            body::State::P,
            body::State::V
        ),
        (0, 0, 3, 6, 9)
    );

    let x = body::State {
        att: body::Attitude {
            q: UnitQuaternion::from_euler_angles(0.3, -1.2, 2.5),
            bg: Vector3::new(0.01, -0.02, 0.03),
        },
        p: Vector3::new(10.0, -5.0, 2.0),
        v: Vector3::new(3.0, 1.0, -0.5),
    };
    assert_eq!(body::State::from_storage(&x.to_storage()), x);
    let dx = SVector::<f64, 12>::from_fn(|i, _| {
        0.01 * (i as f64 + 1.0) * if i % 2 == 0 { 1.0 } else { -1.0 }
    });
    let back = x.local(&x.retract(&dx));
    assert!((back - dx).abs().max() < 1e-14, "{back}");

    // F and G against central differences through ⊕ and ⊖ of the user's step.
    let u = body::Input {
        gyro: Vector3::new(0.5, -1.0, 2.0),
        acc: Vector3::new(0.3, 0.2, 9.6),
    };
    let params = body::StepParams { dt: 0.02 };
    let at = At { x, u, params };
    let t = body::Step.transition(&SVector::zeros(), &SVector::zeros(), &at);
    let y0 = body::Step.next(&x, &u, &params);
    let user = |x: &body::State, u: &body::Input| body::step(x, u, params.dt);
    assert!(y0.local(&user(&x, &u)).abs().max() < 1e-14);
    check_tangent(
        Which::F,
        &t.F,
        |dx| y0.local(&user(&x.retract(dx), &u)),
        body::SYMBOLIC[0],
    );
    check_tangent(
        Which::G,
        &t.G,
        |du| {
            let v = u.to_vector() + du;
            y0.local(&user(&x, &body::Input::from_vector(&v)))
        },
        body::SYMBOLIC[0],
    );
    // The first-order F and G: within second order in dt of the exact ones.
    let f1 = first::Step.transition(
        &SVector::zeros(),
        &SVector::zeros(),
        &At {
            x,
            u,
            params: first::StepParams { dt: params.dt },
        },
    );
    let (e, dt) = ((t.F - f1.F).abs().max(), params.dt);
    assert!(
        e > 0.0 && e < 10.0 * dt * dt * (1.0 + u.gyro.norm() + u.acc.norm()),
        "{e}"
    );
    // The declared noise: the random walk on the bias's three tangent components.
    let rw = body::Step.default_noise().random_walk;
    assert_eq!(rw.fixed_rows::<3>(body::State::BG), Vector3::repeat(1e-6));
    assert_eq!(rw.fixed_rows::<3>(body::State::Q), Vector3::zeros());

    // Every H against central differences through ⊕.
    let o = body::Position.observe(
        &SVector::zeros(),
        &At {
            x,
            u: (),
            params: (),
        },
    );
    check_tangent(
        Which::H,
        &o.H,
        |dx| body::position(&x.retract(dx)),
        body::Position.symbolic(),
    );
    let o = body::BodyVelocity.observe(
        &SVector::zeros(),
        &At {
            x,
            u: (),
            params: (),
        },
    );
    check_tangent(
        Which::H,
        &o.H,
        |dx| body::body_velocity(&x.retract(dx)),
        body::BodyVelocity.symbolic(),
    );
    let lp = body::LandmarkParams {
        l: Vector3::new(50.0, 20.0, -3.0),
        r: UnitQuaternion::from_euler_angles(0.1, 0.2, 0.3),
    };
    let o = body::Landmark.observe(
        &SVector::zeros(),
        &At {
            x,
            u: (),
            params: lp,
        },
    );
    assert!((o.z - body::landmark(&x, &lp.l, &lp.r)).abs().max() < 1e-12);
    check_tangent(
        Which::H,
        &o.H,
        |dx| body::landmark(&x.retract(dx), &lp.l, &lp.r),
        body::Landmark.symbolic(),
    );

    // The error-state filter: predict, fuse a fix, inject and reset, as the loop by hand.
    let P0 =
        SMatrix::<f64, 12, 12>::from_diagonal(&SVector::from_fn(|i, _| 0.01 + 0.001 * i as f64));
    let mut f = Eskf::new(x, P0).unwrap();
    f.predict(&body::Step, &at, QNoise::Declared).unwrap();
    *f.nominal_mut() = body::Step.next(&x, &u, &params);
    let mut ekf = estimator_core::Ekf::<12>::new(SVector::zeros(), P0).unwrap();
    ekf.propagate(&body::Step, &SVector::zeros(), &at, QNoise::Declared)
        .unwrap();
    let z = y0.p + Vector3::new(0.3, -0.2, 0.1);
    let pat = At {
        x: y0,
        u: (),
        params: (),
    };
    let report = f
        .fuse(&body::Position, &z, &pat, &Update::declared())
        .unwrap();
    assert!(report.accepted);
    ekf.fuse(&body::Position, &z, &pat, &Update::declared())
        .unwrap();
    let dx = *ekf.state();
    let J = y0.reset_jacobian(&dx).unwrap();
    let mut nominal = y0;
    nominal.inject(&dx);
    let P = J * ekf.covariance() * J.transpose();
    assert_eq!(f.nominal(), &nominal);
    assert_eq!(f.covariance(), &(0.5 * (P + P.transpose())));
    assert_eq!(f.error(), &SVector::<f64, 12>::zeros());
    // The reset Jacobian is I − [δθ/2]× on the attitude block and the identity elsewhere.
    let th = Vector3::new(dx[0], dx[1], dx[2]);
    assert_eq!(
        J.fixed_view::<3, 3>(0, 0),
        estimator_core::rotation::reset_jacobian(&th)
    );
    assert_eq!(J.fixed_view::<9, 9>(3, 3), SMatrix::<f64, 9, 9>::identity());

    // The typed filter: the same predict, fix, injection and reset, with the model's types.
    let mut typed = body::Filter::new(&x, &P0).unwrap();
    typed.predict(&u, params.dt).unwrap();
    let innovation = typed.update_position(&z).unwrap();
    assert_eq!(innovation, report.innovation);
    assert_eq!(typed.state(), f.nominal());
    assert_eq!(typed.covariance(), f.covariance());
    assert_eq!(typed.sigma()[body::State::P], f.covariance()[(6, 6)].sqrt());
}
