//! The unscented transform and the UKF against outside answers: exactness for affine maps, the
//! closed-form moments of polar → Cartesian for a Gaussian bearing (checked in turn by a seeded
//! Monte Carlo), the fourth-order accuracy of κ = 3 − n, and the linear Kalman filter (and the
//! EKF on a model linear in state and input) as the UKF's limit.
#![allow(non_snake_case)]

use crate::common;

use approx::assert_relative_eq;
use common::{assert_close, rng, spd, uniform};
use estimator_core::model;
use estimator_core::nalgebra::{
    matrix, vector, Matrix1, Matrix2, Matrix3, SMatrix, SVector, Vector1, Vector2, Vector3,
};
use estimator_core::ukf::{unscented_transform, Transformed, Ukf, UnscentedParameters};
use estimator_core::{Ekf, Error, Kf, ProcessNoise};
use estimator_models::crane::{constant_velocity, crane};
use rand::Rng;
use rand_distr::{Distribution, Normal};

/// A range-bearing sensor's reading of a state held in polar form, returned in Cartesian form.
#[model]
mod polar {
    use estimator_core::nalgebra::Vector2;

    /// Range (m) and bearing (rad).
    pub struct State {
        pub r: f64,
        pub theta: f64,
    }

    #[measurement]
    pub fn cartesian(x: &State) -> Vector2<f64> {
        Vector2::new(x.r * x.theta.cos(), x.r * x.theta.sin())
    }
}

fn cartesian(x: &Vector2<f64>) -> Vector2<f64> {
    polar::cartesian(&polar::State::from_vector(x))
}

const PARAMETER_SETS: [UnscentedParameters; 4] = [
    UnscentedParameters {
        alpha: 1.0,
        beta: 2.0,
        kappa: 0.0,
    },
    UnscentedParameters {
        alpha: 1e-3,
        beta: 2.0,
        kappa: 0.0,
    },
    UnscentedParameters {
        alpha: 0.5,
        beta: 0.0,
        kappa: 1.0,
    },
    UnscentedParameters {
        alpha: 1.0,
        beta: 2.0,
        kappa: -1.0,
    },
];

/// Rounding of the UT relative to the size of its result: about ε/α². The points lie α √(n + κ)
/// σ from the mean, so each difference f(χ) − f(m) carries an absolute rounding error of order
/// ε |y|, and the weights 1/(2 α² (n + κ)) multiply it by 1/α²: about five digits lost at
/// α = 1e-3. Allowed: 50 ε/α², and never below 1e-12.
fn rounding_tolerance(params: &UnscentedParameters) -> f64 {
    (50.0 * f64::EPSILON / (params.alpha * params.alpha)).max(1e-12)
}

/// For y = A x + b the UT is exact for any parameters: ȳ = A m + b, P_yy = A P Aᵀ and
/// P_xy = P Aᵀ.
#[test]
fn unscented_transform_is_exact_for_affine_maps() {
    for seed in 0..10 {
        let mut g = rng(seed);
        let m: Vector3<f64> = uniform(&mut g, -5.0, 5.0);
        let P: Matrix3<f64> = spd(&mut g);
        let A = SMatrix::<f64, 2, 3>::from_fn(|_, _| g.gen_range(-2.0..2.0));
        let b: Vector2<f64> = uniform(&mut g, -1.0, 1.0);
        for params in PARAMETER_SETS {
            let t: Transformed<3, 2> = unscented_transform(&m, &P, &params, |x| A * x + b).unwrap();
            let rtol = rounding_tolerance(&params);
            assert_close(&t.mean, &(A * m + b), 10.0 * rtol, rtol, "mean");
            assert_close(
                &t.covariance,
                &(A * P * A.transpose()),
                10.0 * rtol,
                rtol,
                "covariance",
            );
            assert_close(
                &t.cross_covariance,
                &(P * A.transpose()),
                10.0 * rtol,
                rtol,
                "cross-covariance",
            );
        }
    }
}

/// The range-bearing case: r̄ = 100 m, θ̄ = 36°, σ_r = 1 m, σ_θ = 0.3 rad.
const R_MEAN: f64 = 100.0;
const THETA_MEAN: f64 = std::f64::consts::PI / 5.0;
const SIGMA_R: f64 = 1.0;
const SIGMA_THETA: f64 = 0.3;

fn polar_prior() -> (Vector2<f64>, Matrix2<f64>) {
    (
        vector![R_MEAN, THETA_MEAN],
        Matrix2::from_diagonal(&vector![SIGMA_R * SIGMA_R, SIGMA_THETA * SIGMA_THETA]),
    )
}

/// The exact mean and covariance of (r cos θ, r sin θ) for independent Gaussian r and θ:
/// E[cos θ] = cos θ̄ e^(−σ²/2), E[sin θ] = sin θ̄ e^(−σ²/2), E[cos² θ] = (1 + cos 2θ̄ e^(−2σ²))/2,
/// E[sin² θ] = (1 − cos 2θ̄ e^(−2σ²))/2, E[sin θ cos θ] = sin 2θ̄ e^(−2σ²)/2, E[r²] = r̄² + σ_r².
fn polar_exact() -> (Vector2<f64>, Matrix2<f64>) {
    let (s2, t) = (SIGMA_THETA * SIGMA_THETA, THETA_MEAN);
    let (e1, e2) = ((-s2 / 2.0).exp(), (-2.0 * s2).exp());
    let mean = vector![R_MEAN * t.cos() * e1, R_MEAN * t.sin() * e1];
    let second = matrix![
        1.0 + (2.0 * t).cos() * e2, (2.0 * t).sin() * e2;
        (2.0 * t).sin() * e2, 1.0 - (2.0 * t).cos() * e2
    ] * (0.5 * (R_MEAN * R_MEAN + SIGMA_R * SIGMA_R));
    (mean, second - mean * mean.transpose())
}

/// The reference itself, checked: 400 000 seeded samples agree with the closed form within
/// four standard errors (of the mean: √(P_ii/N); of a covariance entry: √((P_ii P_jj + P_ij²)/N)).
#[test]
fn polar_closed_form_agrees_with_monte_carlo() {
    let (mean, cov) = polar_exact();
    let mut g = rng(2718);
    let (nr, nt) = (
        Normal::new(R_MEAN, SIGMA_R).unwrap(),
        Normal::new(THETA_MEAN, SIGMA_THETA).unwrap(),
    );
    let n = 400_000;
    let (mut sum, mut sum2) = (Vector2::zeros(), Matrix2::zeros());
    for _ in 0..n {
        let y = cartesian(&vector![nr.sample(&mut g), nt.sample(&mut g)]);
        sum += y;
        sum2 += y * y.transpose();
    }
    let mc_mean = sum / n as f64;
    let mc_cov = sum2 / n as f64 - mc_mean * mc_mean.transpose();
    let nf = n as f64;
    for i in 0..2 {
        let se = (cov[(i, i)] / nf).sqrt();
        assert!((mc_mean[i] - mean[i]).abs() < 4.0 * se, "mean {i}");
        for j in 0..2 {
            let se = ((cov[(i, i)] * cov[(j, j)] + cov[(i, j)].powi(2)) / nf).sqrt();
            assert!(
                (mc_cov[(i, j)] - cov[(i, j)]).abs() < 4.0 * se,
                "cov ({i}, {j})"
            );
        }
    }
    // The closed form differs from the linearisation far beyond the Monte Carlo error, so the
    // comparison below is not against noise: the bias of f(m) is 4.4 m, the standard error 3 cm.
    assert!((cartesian(&vector![R_MEAN, THETA_MEAN]) - mean).norm() > 4.0);
}

/// The UT, through the free function and through the filters' innovations, is far closer to
/// the exact moments than the EKF's linearisation (ẑ = h(m), H P Hᵀ). Measured: mean errors
/// 0.033 m (UT) against 4.40 m (linearised); covariance errors (Frobenius) 32 m² against 85 m².
#[test]
fn unscented_transform_beats_the_linearisation_on_polar_to_cartesian() {
    let (m, P) = polar_prior();
    let (mean, cov) = polar_exact();
    let ut = unscented_transform(&m, &P, &UnscentedParameters::default(), cartesian).unwrap();

    // The EKF's view, from its update: nu = z − h(m), S = H P Hᵀ + R.
    let (z, R) = (vector![80.0, 55.0], Matrix2::identity() * 0.25);
    let mut ekf = Ekf::new(m, P).unwrap();
    let e = ekf.update(&polar::Cartesian, &z, &(), &R).unwrap();
    let (ekf_mean, ekf_cov) = (z - e.nu, e.S - R);
    // The UKF's view, from its update: nu = z − ẑ, S = P_zz + R; it is the UT's.
    let mut ukf = Ukf::new(m, P).unwrap();
    let u = ukf.update(&polar::Cartesian, &z, &(), &R).unwrap();
    assert_close(
        &(z - u.nu),
        &ut.mean,
        1e-12,
        1e-12,
        "UKF predicted measurement",
    );
    assert_close(&(u.S - R), &ut.covariance, 1e-10, 1e-12, "UKF P_zz");

    let (ut_mean_err, lin_mean_err) = ((ut.mean - mean).norm(), (ekf_mean - mean).norm());
    let (ut_cov_err, lin_cov_err) = ((ut.covariance - cov).norm(), (ekf_cov - cov).norm());
    assert!(
        ut_mean_err < 0.01 * lin_mean_err,
        "mean errors: UT {ut_mean_err}, linearised {lin_mean_err}"
    );
    assert!(
        ut_cov_err < 0.5 * lin_cov_err,
        "covariance errors: UT {ut_cov_err}, linearised {lin_cov_err}"
    );
}

/// With α = 1 and κ = 3 − n (n + λ = 3) the points ±√3 σ match the fourth moment of a Gaussian.
/// In the polar case the UT mean is then r̄ (cos θ̄, sin θ̄) (2/3 + cos(√3 σ_θ)/3) (the centre
/// weight 1/3, the two range points 1/6 each at θ̄, the two bearing points 1/6 each), whose
/// series agrees with e^(−σ²/2) = 1 − σ²/2 + σ⁴/8 − σ⁶/48 + … up to σ⁴, differing by σ⁶/120 at
/// leading order (the next term, +0.0019 σ⁸, has the opposite sign). The covariance is checked
/// against the same points summed by hand.
#[test]
fn kappa_three_minus_n_is_accurate_to_fourth_order() {
    let (m, P) = polar_prior();
    let (mean, _) = polar_exact();
    let params = UnscentedParameters {
        alpha: 1.0,
        beta: 2.0,
        kappa: 1.0,
    };
    let ut = unscented_transform(&m, &P, &params, cartesian).unwrap();
    let factor = 2.0 / 3.0 + (3f64.sqrt() * SIGMA_THETA).cos() / 3.0;
    let by_hand = vector![THETA_MEAN.cos(), THETA_MEAN.sin()] * (R_MEAN * factor);
    assert_close(&ut.mean, &by_hand, 0.0, 1e-14, "UT mean by hand");
    // Its covariance from the five points written out (P is diagonal, so they lie on the
    // axes), the textbook two-pass sum with W₀ᶜ = 1/3 + 1 − α² + β = 7/3 and Wᵢ = 1/6.
    let c = 3f64.sqrt();
    let points = [
        (m, 7.0 / 3.0),
        (m + vector![c * SIGMA_R, 0.0], 1.0 / 6.0),
        (m - vector![c * SIGMA_R, 0.0], 1.0 / 6.0),
        (m + vector![0.0, c * SIGMA_THETA], 1.0 / 6.0),
        (m - vector![0.0, c * SIGMA_THETA], 1.0 / 6.0),
    ];
    let cov_by_hand: Matrix2<f64> = points
        .iter()
        .map(|(x, w)| (cartesian(x) - by_hand) * (cartesian(x) - by_hand).transpose() * *w)
        .sum();
    assert_close(
        &ut.covariance,
        &cov_by_hand,
        1e-12,
        1e-12,
        "UT covariance by hand",
    );
    let leading = R_MEAN * SIGMA_THETA.powi(6) / 120.0;
    let error = (ut.mean - mean).norm();
    assert!(
        error <= leading && error > 0.9 * leading,
        "error {error}, leading term {leading}"
    );
}

/// For a linear model the UKF is the Kalman filter: the constant-velocity crane
/// (`#[model]`-generated, run through `Process::value` and `Measurement::value` only) against
/// `Kf` with F = [1 dt; 0 1], H = [1 0], step by step, innovations included.
#[test]
fn ukf_on_a_linear_model_is_the_kalman_filter() {
    let dt = 0.1;
    let F = matrix![1.0, dt; 0.0, 1.0];
    let Q = matrix![dt * dt * dt / 3.0, dt * dt / 2.0; dt * dt / 2.0, dt] * 0.01;
    let (x0, P0) = (vector![1.0, 0.5], matrix![1.0, 0.2; 0.2, 0.5]);
    let R = matrix![0.0025];
    let none = SVector::<f64, 0>::zeros();
    let step = constant_velocity::StepParams { dt };
    for params in PARAMETER_SETS {
        let mut ukf = Ukf::with_parameters(x0, P0, params).unwrap();
        let mut kf = Kf::new(x0, P0).unwrap();
        let mut g = rng(5);
        // nu = z − ẑ cancels the digits z and ẑ share and the NIS squares it: ten times one
        // transform's rounding.
        let rtol = 10.0 * rounding_tolerance(&params);
        for k in 0..50 {
            ukf.predict_with_q(&constant_velocity::Step, &none, &step, &Q)
                .unwrap();
            kf.predict(&F, &Q).unwrap();
            if k % 3 != 2 {
                let z = vector![1.0 + 0.5 * dt * k as f64 + g.gen_range(-0.05..0.05)];
                let a = ukf.update(&constant_velocity::Range, &z, &(), &R).unwrap();
                let b = kf.update(&matrix![1.0, 0.0], &z, &R).unwrap();
                assert_close(&a.nu, &b.nu, rtol, rtol, "nu");
                assert_close(&a.S, &b.S, rtol, rtol, "S");
                assert_relative_eq!(a.nis, b.nis, epsilon = rtol, max_relative = rtol);
            }
            assert_close(ukf.state(), kf.state(), rtol, rtol, "state");
            assert_close(ukf.covariance(), kf.covariance(), rtol, rtol, "covariance");
        }
    }
}

/// Input noise by augmentation: for the accelerating crane, linear in state and input, the
/// UKF's `predict` with white noise on the accelerometer and a random walk on the bias equals
/// the EKF's (Q = G diag(σ²) Gᵀ + diag(q) dt), with no Jacobian evaluated by the UKF.
#[test]
fn input_noise_by_augmentation_equals_the_ekf_for_a_model_linear_in_the_input() {
    let dt = 0.1;
    let noise = ProcessNoise {
        input_variance: vector![0.04],
        random_walk: vector![0.0, 0.0, 1e-4],
    };
    let (x0, P0) = (
        vector![5.0, 0.2, 0.05],
        matrix![0.5, 0.1, 0.0; 0.1, 0.3, 0.01; 0.0, 0.01, 0.02],
    );
    let mut ukf = Ukf::new(x0, P0).unwrap();
    let mut ekf = Ekf::new(x0, P0).unwrap();
    let R = matrix![1e-4];
    for k in 0..40 {
        let u = crane::Input {
            f: (0.3 * k as f64).sin(),
        }
        .to_vector();
        ukf.predict(&crane::Step, &u, &crane::StepParams { dt }, &noise)
            .unwrap();
        ekf.predict(&crane::Step, &u, &crane::StepParams { dt }, &noise)
            .unwrap();
        assert_close(
            ukf.covariance(),
            ekf.covariance(),
            1e-13,
            1e-11,
            "predicted P",
        );
        if k % 4 == 0 {
            let z = vector![5.0 + 0.02 * k as f64];
            ukf.update(&crane::Range, &z, &(), &R).unwrap();
            ekf.update(&crane::Range, &z, &(), &R).unwrap();
        }
    }
    assert_close(ukf.state(), ekf.state(), 1e-12, 1e-10, "state");
    assert_close(
        ukf.covariance(),
        ekf.covariance(),
        1e-13,
        1e-10,
        "covariance",
    );
}

/// Bad measurements are refused and the filter is left as it was.
#[test]
fn refused_updates_leave_the_ukf_unchanged() {
    let (m, P) = polar_prior();
    let mut ukf = Ukf::new(m, P).unwrap();
    let before = ukf.clone();
    assert!(matches!(
        ukf.update(
            &polar::Cartesian,
            &vector![f64::NAN, 1.0],
            &(),
            &Matrix2::identity()
        ),
        Err(Error::NonFinite { .. })
    ));
    assert_eq!(
        ukf.update(
            &polar::Cartesian,
            &vector![80.0, 55.0],
            &(),
            &(Matrix2::identity() * -1e6)
        ),
        Err(Error::InvalidArgument {
            what: "measurement noise R",
            reason: "has a negative variance on its diagonal"
        })
    );
    // An indefinite R with a nonnegative diagonal gets past the check on R; S = P_zz + R is
    // then indefinite.
    assert_eq!(
        ukf.update(
            &polar::Cartesian,
            &vector![80.0, 55.0],
            &(),
            &Matrix2::new(0.0, 1e6, 1e6, 0.0)
        ),
        Err(Error::NotPositiveDefinite {
            what: "innovation covariance S"
        })
    );
    assert!(matches!(
        ukf.update_default(&polar::Cartesian, &vector![80.0, 55.0], &()),
        Err(Error::InvalidArgument { .. })
    ));
    assert_eq!(ukf, before);

    // x = 1 with σ = 1: the default sigma points (n = 1, spread 1) are 0, 1 and 2, and
    // ln 0 = −∞.
    assert_eq!(log::step(&log::State { x: 0.0 }).x, f64::NEG_INFINITY);
    let mut one = Ukf::new(Vector1::new(1.0), Matrix1::identity()).unwrap();
    let one_before = one.clone();
    assert_eq!(
        one.predict(
            &log::Step,
            &SVector::<f64, 0>::zeros(),
            &(),
            &ProcessNoise::zeros()
        ),
        Err(Error::NumericalFailure {
            what: "transformed sigma point"
        })
    );
    assert_eq!(one, one_before);
}

/// x' = ln x, undefined at 0.
#[model]
mod log {
    pub struct State {
        pub x: f64,
    }

    #[process]
    pub fn step(s: &State) -> State {
        State { x: s.x.ln() }
    }
}

/// A turning vehicle's heading, declared as an angle: `#[angle]` on the state field and on a
/// field of a measurement struct, `#[measurement(angle)]` on a scalar one,
/// `#[measurement(angle = [1])]` on one component of a vector one, and the step length
/// given the `#[dt]` role under another name.
#[model]
mod turning {
    use estimator_core::nalgebra::Vector2;

    pub struct State {
        #[angle]
        #[random_walk(std = 0.01)]
        pub psi: f64,
        pub omega: f64,
    }

    pub struct Fix {
        pub speed: f64,
        #[angle]
        pub course: f64,
    }

    #[process]
    pub fn turn(x: &State, #[dt] h: f64) -> State {
        State {
            psi: x.psi + x.omega * h,
            omega: x.omega,
        }
    }

    #[measurement(std = 0.02, angle)]
    pub fn compass(x: &State) -> f64 {
        x.psi
    }

    #[measurement(std = [0.1, 0.05])]
    pub fn course(x: &State) -> Fix {
        Fix {
            speed: x.omega,
            course: x.psi,
        }
    }

    #[measurement(std = [0.1, 0.1])]
    pub fn plain(x: &State) -> Vector2<f64> {
        Vector2::new(x.psi, x.omega)
    }

    /// The rate and the heading in one vector, the heading (component 1) an angle.
    #[measurement(std = [0.1, 0.02], angle = [1])]
    pub fn rate_and_heading(x: &State) -> Vector2<f64> {
        Vector2::new(x.omega, x.psi)
    }
}

/// The angle and step-length roles reach the filters: the declared angle components, the step
/// length from the `#[dt]` argument (so its random walk is allowed), an EKF innovation taken
/// the short way round ±π, and a UKF prediction whose sigma points straddle ±π that equals the
/// same prediction made away from the cut, turned by 2π.
#[test]
fn declared_angles_and_step_length_reach_the_filters() {
    use estimator_core::{Measurement, Process};
    use std::f64::consts::PI;
    assert_eq!(turning::Compass.angles(), &[0]);
    assert_eq!(turning::Course.angles(), &[1]);
    assert!(turning::Plain.angles().is_empty());
    assert_eq!(turning::RateAndHeading.angles(), &[1]);
    assert_eq!(turning::Turn.angles(), &[0]);
    let params = turning::TurnParams { h: 0.1 };
    assert_eq!(turning::Turn.step_length(&params), Some(0.1));
    assert_eq!(turning::Turn.default_noise().random_walk[0], 1e-4);

    let P0 = matrix![0.01, 0.0; 0.0, 0.04];
    let mut ekf = Ekf::new(vector![PI - 0.01, 0.0], P0).unwrap();
    let i = ekf
        .update_default(&turning::Compass, &Vector1::new(-PI + 0.01), &())
        .unwrap();
    assert_relative_eq!(i.nu[0], 0.02, epsilon = 1e-12);
    let i = ekf
        .update_default(&turning::Course, &vector![0.0, -PI + 0.03], &())
        .unwrap();
    assert!(i.nu[1].abs() < 0.1, "course innovation {}", i.nu[1]);
    // Only the marked component is wrapped: a heading read a whole turn away is the same
    // reading, a rate read 2π away is not.
    let at = Ekf::new(vector![PI - 0.01, 0.0], P0).unwrap();
    let nu = |z: SVector<f64, 2>| {
        let mut f = at.clone();
        f.update_default(&turning::RateAndHeading, &z, &())
            .unwrap()
            .nu
    };
    let near = nu(vector![0.05, PI - 0.03]);
    assert_relative_eq!(near, vector![0.05, -0.02], epsilon = 1e-12);
    assert_relative_eq!(
        nu(vector![0.05, PI - 0.03 - 2.0 * PI]),
        near,
        epsilon = 1e-12
    );
    assert_relative_eq!(
        nu(vector![0.05 + 2.0 * PI, PI - 0.03])[0],
        0.05 + 2.0 * PI,
        epsilon = 1e-12
    );

    // A heading at 179° turning at 20°/s for 0.5 s, its σ 0.3 rad: the sigma points fall on
    // both sides of the cut.
    let noise = turning::Turn.default_noise();
    let (omega, h) = (0.35, 0.5);
    let mut across = Ukf::new(vector![PI - 0.02, omega], matrix![0.09, 0.0; 0.0, 0.01]).unwrap();
    across
        .predict(
            &turning::Turn,
            &SVector::<f64, 0>::zeros(),
            &turning::TurnParams { h },
            &noise,
        )
        .unwrap();
    let mut away = Ukf::new(vector![-0.02, omega], matrix![0.09, 0.0; 0.0, 0.01]).unwrap();
    away.predict(
        &turning::Turn,
        &SVector::<f64, 0>::zeros(),
        &turning::TurnParams { h },
        &noise,
    )
    .unwrap();
    let turned = estimator_core::wrap_angle(away.state()[0] + PI);
    assert_relative_eq!(across.state()[0], turned, epsilon = 1e-12);
    assert_relative_eq!(across.covariance(), away.covariance(), epsilon = 1e-12);
}
