//! The iterated EKF update against outside answers: Gauss–Newton (`lsq::gauss_newton`) on the
//! static problem of one nonlinear measurement with the prior as a pseudo-measurement, the
//! plain EKF update (one iteration), and the linear Kalman update (a linear measurement).
#![allow(non_snake_case)]

use crate::common;

use common::{rng, spd, uniform};
use estimator_core::iterated::IteratedOptions;
use estimator_core::lsq::{gauss_newton, GaussNewtonOptions};
use estimator_core::model;
use estimator_core::nalgebra::{matrix, vector, DMatrix, DVector, Matrix2, Vector2};
use estimator_core::{Ekf, Kf, Measurement, Method, Update};
use estimator_models::crane::constant_velocity;
use rand::Rng;
use rand_distr::{Distribution, StandardNormal};

/// A position in the plane observed by its ranges to two beacons a and b.
#[model]
mod beacons {
    use estimator_core::nalgebra::Vector2;

    pub struct State {
        pub px: f64,
        pub py: f64,
    }

    #[measurement]
    pub fn ranges(x: &State, ax: f64, ay: f64, bx: f64, by: f64) -> Vector2<f64> {
        let (dax, day) = (x.px - ax, x.py - ay);
        let (dbx, dby) = (x.px - bx, x.py - by);
        Vector2::new(
            (dax * dax + day * day).sqrt(),
            (dbx * dbx + dby * dby).sqrt(),
        )
    }
}

/// A seeded problem: a prior (x⁻, P⁻), beacons, and ranges from a truth drawn from the prior.
struct Problem {
    x: Vector2<f64>,
    P: Matrix2<f64>,
    params: beacons::RangesParams,
    z: Vector2<f64>,
    r: Vector2<f64>,
}

fn problem(seed: u64) -> Problem {
    let mut g = rng(seed);
    let x: Vector2<f64> = uniform(&mut g, -2.0, 2.0);
    // Prior σ of about a metre, beacons 6–10 m away: the ranges are visibly nonlinear over the
    // prior, yet the MAP problem is well posed (Gauss–Newton converges).
    let P: Matrix2<f64> = spd(&mut g);
    let params = beacons::RangesParams {
        ax: g.gen_range(-10.0..-6.0),
        ay: g.gen_range(-2.0..2.0),
        bx: g.gen_range(-2.0..2.0),
        by: g.gen_range(6.0..10.0),
    };
    let L = P.cholesky().unwrap().unpack();
    let n = |g: &mut rand::rngs::StdRng| -> f64 { StandardNormal.sample(g) };
    let t = x + L * vector![n(&mut g), n(&mut g)];
    let truth = beacons::State { px: t[0], py: t[1] };
    let exact = beacons::ranges(&truth, params.ax, params.ay, params.bx, params.by);
    // The user's function and the generated model agree.
    common::assert_close(
        &beacons::Ranges.value(&truth.to_vector(), &params),
        &exact,
        0.0,
        1e-15,
        "generated ranges",
    );
    let r = vector![0.01, 0.04];
    let z = exact + vector![0.1 * n(&mut g), 0.2 * n(&mut g)];
    Problem { x, P, params, z, r }
}

/// Gauss–Newton on the stacked residuals [L⁻¹ (x⁻ − x); z − h(x)] with unit and 1/r weights
/// (the prior whitened by P⁻ = L Lᵀ, as `gauss_newton` takes diagonal weights), from x⁻.
fn gauss_newton_map(
    p: &Problem,
    options: &GaussNewtonOptions,
) -> (Vector2<f64>, Matrix2<f64>, usize) {
    let Linv = p.P.cholesky().unwrap().unpack().try_inverse().unwrap();
    let params = beacons::RangesParams { ..p.params };
    let model = |x: &DVector<f64>| {
        let xs = Vector2::new(x[0], x[1]);
        let o = beacons::Ranges.observe(&xs, &params);
        let w = Linv * xs;
        let g = DVector::from_column_slice(&[w[0], w[1], o.z[0], o.z[1]]);
        let mut J = DMatrix::zeros(4, 2);
        for j in 0..2 {
            for i in 0..2 {
                J[(i, j)] = Linv[(i, j)];
                J[(i + 2, j)] = o.H[(i, j)];
            }
        }
        (g, J)
    };
    let w = Linv * p.x;
    let z = DVector::from_column_slice(&[w[0], w[1], p.z[0], p.z[1]]);
    let weights = DVector::from_column_slice(&[1.0, 1.0, 1.0 / p.r[0], 1.0 / p.r[1]]);
    let x0 = DVector::from_column_slice(p.x.as_slice());
    let sol = gauss_newton(model, &x0, &z, &weights, options).unwrap();
    (
        Vector2::new(sol.x[0], sol.x[1]),
        Matrix2::from_fn(|i, j| sol.covariance[(i, j)]),
        sol.iterations,
    )
}

/// The iterated update equals Gauss–Newton on the MAP problem: the same estimate, the same
/// covariance (JᵀWJ)⁻¹ = (P⁻⁻¹ + Hᵀ R⁻¹ H)⁻¹, and — with the same stopping rule — the same
/// number of linearisations.
#[test]
fn iterated_update_equals_gauss_newton_with_the_prior_as_pseudo_measurement() {
    let mut max_iterations = 0;
    for seed in 0..30 {
        let p = problem(seed);
        let (x_gn, P_gn, it_gn) = gauss_newton_map(
            &p,
            &GaussNewtonOptions {
                max_iter: 50,
                tol: 1e-10,
            },
        );
        let mut ekf = Ekf::new(p.x, p.P).unwrap();
        let options = IteratedOptions {
            max_iter: 50,
            tol: 1e-10,
            require_convergence: true,
        };
        let out = ekf
            .fuse(
                &beacons::Ranges,
                &p.z,
                &p.params,
                &Update::with_r(&Matrix2::from_diagonal(&p.r)).method(Method::Iterated(options)),
            )
            .unwrap();
        assert!(out.converged);
        assert_eq!(out.iterations, it_gn, "seed {seed}");
        common::assert_close(ekf.state(), &x_gn, 1e-12, 1e-9, "state");
        common::assert_close(ekf.covariance(), &P_gn, 1e-12, 1e-8, "covariance");
        // The innovation reported is the plain update's, at the prior.
        let mut plain = Ekf::new(p.x, p.P).unwrap();
        let innovation = plain
            .update(
                &beacons::Ranges,
                &p.z,
                &p.params,
                &Matrix2::from_diagonal(&p.r),
            )
            .unwrap();
        assert_eq!(out.innovation, innovation);
        max_iterations = max_iterations.max(out.iterations);
    }
    // The problems are nonlinear enough to need several linearisations.
    assert!(max_iterations >= 4, "at most {max_iterations} iterations");
}

/// With one linearisation the iterated update is the plain EKF update, to the last bit.
#[test]
fn one_iteration_is_the_plain_ekf_update() {
    for seed in 0..20 {
        let p = problem(100 + seed);
        let R = Matrix2::from_diagonal(&p.r);
        let mut iterated = Ekf::new(p.x, p.P).unwrap();
        let mut plain = iterated.clone();
        let once = IteratedOptions {
            max_iter: 1,
            ..Default::default()
        };
        let out = iterated
            .fuse(
                &beacons::Ranges,
                &p.z,
                &p.params,
                &Update::with_r(&R).method(Method::Iterated(once)),
            )
            .unwrap();
        let innovation = plain.update(&beacons::Ranges, &p.z, &p.params, &R).unwrap();
        assert_eq!(iterated, plain);
        assert_eq!(out.innovation, innovation);
        assert_eq!(out.iterations, 1);
        // One step from a nonlinear prior is not a converged solution, and says so.
        assert!(!out.converged);
    }
}

/// For a linear measurement the second linearisation changes nothing: converged after two,
/// at the Kalman update.
#[test]
fn linear_measurement_converges_in_two_iterations_to_the_kalman_update() {
    let (x, P) = (vector![1.0, -0.5], matrix![2.0, 0.3; 0.3, 0.5]);
    let (z, R) = (vector![3.2], matrix![0.04]);
    let mut ekf = Ekf::new(x, P).unwrap();
    let out = ekf
        .fuse(
            &constant_velocity::Range,
            &z,
            &(),
            &Update::with_r(&R).method(Method::Iterated(Default::default())),
        )
        .unwrap();
    assert!(out.converged);
    assert_eq!(out.iterations, 2);
    let mut kf = Kf::new(x, P).unwrap();
    kf.update(&matrix![1.0, 0.0], &z, &R).unwrap();
    common::assert_close(ekf.state(), kf.state(), 1e-15, 1e-14, "state");
    common::assert_close(
        ekf.covariance(),
        kf.covariance(),
        1e-15,
        1e-14,
        "covariance",
    );
}
