//! Noise from datasheets and Van Loan discretisation, against outside answers: the closed forms
//! of the constant-velocity model and of the first-order Gauss–Markov process, hand-computed unit
//! conversions, the definition of a random-walk coefficient (σ after one hour), and the
//! semigroup property of an exact discretisation.
#![allow(non_snake_case)]

use approx::assert_relative_eq;
use estimator_core::model;
use estimator_core::nalgebra::{matrix, vector, Matrix1, Matrix2, Vector1};
use estimator_core::noise::{
    van_loan, AngleRandomWalk, GaussMarkov, RandomWalk, VelocityRandomWalk, STANDARD_GRAVITY,
};
use estimator_core::{Ekf, Error, ProcessNoise};
use std::f64::consts::PI;

/// Φ = [[1, dt], [0, 1]], Q_d = q [[dt³/3, dt²/2], [dt²/2, dt]] for F = [[0, 1], [0, 0]],
/// G = [0, 1]ᵀ, Q_c = q.
#[test]
fn van_loan_constant_velocity_equals_closed_form() {
    let F = matrix![0.0, 1.0; 0.0, 0.0];
    let G = matrix![0.0; 1.0];
    for &q in &[1e-4, 0.3, 25.0] {
        for &dt in &[1e-3, 0.01, 0.1, 1.0, 2.5, 10.0] {
            let d = van_loan(&F, &G, &matrix![q], dt).unwrap();
            let Phi = matrix![1.0, dt; 0.0, 1.0];
            let Qd = q * matrix![
                dt.powi(3) / 3.0, dt * dt / 2.0;
                dt * dt / 2.0, dt
            ];
            assert_relative_eq!(d.Phi, Phi, max_relative = 1e-14, epsilon = 1e-300);
            for (a, b) in d.Qd.iter().zip(Qd.iter()) {
                assert_relative_eq!(*a, *b, max_relative = 1e-12);
            }
            assert_eq!(d.Qd, d.Qd.transpose());
        }
    }
}

/// ḃ = −b/τ + w with Q_c = 2σ²/τ: Φ = e^{−dt/τ} and Q_d = σ² (1 − e^{−2dt/τ}); also what
/// `GaussMarkov::discretise` gives.
#[test]
fn van_loan_gauss_markov_equals_closed_form() {
    for &(sigma, tau) in &[(0.01, 100.0), (1.0, 1.0), (3.0, 0.2)] {
        let gm = GaussMarkov::new(sigma, tau).unwrap();
        assert_relative_eq!(gm.continuous_f(), -1.0 / tau, max_relative = 1e-15);
        assert_relative_eq!(gm.psd(), 2.0 * sigma * sigma / tau, max_relative = 1e-15);
        for &dt in &[1e-3, 0.1, 1.0, 5.0] {
            let d = van_loan(
                &matrix![gm.continuous_f()],
                &matrix![1.0],
                &matrix![gm.psd()],
                dt,
            )
            .unwrap();
            let phi = (-dt / tau).exp();
            let var = sigma * sigma * (1.0 - (-2.0 * dt / tau).exp());
            assert_relative_eq!(d.Phi[0], phi, max_relative = 1e-13);
            assert_relative_eq!(d.Qd[0], var, max_relative = 1e-11);
            let step = gm.discretise(dt).unwrap();
            assert_relative_eq!(step.phi, phi, max_relative = 1e-15);
            assert_relative_eq!(step.variance, var, max_relative = 1e-12);
            assert_relative_eq!(
                gm.random_walk_equivalent(dt).unwrap() * dt,
                var,
                max_relative = 1e-12
            );
        }
    }
}

/// An exact discretisation composes: two steps of dt are one step of 2 dt,
/// Φ(2dt) = Φ(dt)², Q_d(2dt) = Φ(dt) Q_d(dt) Φ(dt)ᵀ + Q_d(dt). Checked on a coupled model
/// (position, velocity, Gauss–Markov acceleration) with two noise inputs.
#[test]
fn van_loan_two_half_steps_are_one_step() {
    let tau = 3.0;
    let F = matrix![
        0.0, 1.0, 0.0;
        0.0, 0.0, 1.0;
        0.0, 0.0, -1.0 / tau
    ];
    let G = matrix![0.0, 0.0; 1.0, 0.0; 0.0, 1.0];
    let Qc = matrix![0.04, 0.01; 0.01, 0.5];
    let dt = 0.7;
    let half = van_loan(&F, &G, &Qc, dt).unwrap();
    let full = van_loan(&F, &G, &Qc, 2.0 * dt).unwrap();
    assert_relative_eq!(full.Phi, half.Phi * half.Phi, max_relative = 1e-13);
    let composed = half.Phi * half.Qd * half.Phi.transpose() + half.Qd;
    assert_relative_eq!(full.Qd, composed, max_relative = 1e-12);
}

/// Hand-computed datasheet conversions.
#[test]
fn datasheet_conversions_by_hand() {
    // 0.1 deg/√h = 0.1 · π/180 / 60 rad/√s.
    let arw = AngleRandomWalk::deg_per_sqrt_hour(0.1).unwrap();
    let N = 0.1 * PI / 180.0 / 60.0;
    assert_relative_eq!(arw.coefficient(), N, max_relative = 1e-15);
    assert_relative_eq!(
        arw.coefficient(),
        2.908_882_086_657_216e-5,
        max_relative = 1e-15
    );
    assert_relative_eq!(arw.psd(), N * N, max_relative = 1e-15);
    assert_relative_eq!(
        arw.sample_variance(0.01).unwrap(),
        N * N * 100.0,
        max_relative = 1e-15
    );
    // 0.005 deg/s/√Hz (a MEMS gyro) = 0.005 · π/180 rad/√s = 0.3 deg/√h (√h = 60 √s).
    let mems = AngleRandomWalk::deg_per_second_per_sqrt_hz(0.005).unwrap();
    assert_relative_eq!(mems.coefficient(), 0.005 * PI / 180.0, max_relative = 1e-15);
    assert_relative_eq!(
        mems.coefficient(),
        AngleRandomWalk::deg_per_sqrt_hour(0.3)
            .unwrap()
            .coefficient(),
        max_relative = 1e-15
    );
    // 6 deg/h/√Hz = 0.1 deg/√h.
    assert_relative_eq!(
        AngleRandomWalk::deg_per_hour_per_sqrt_hz(6.0)
            .unwrap()
            .coefficient(),
        N,
        max_relative = 1e-15
    );

    // 0.03 m/s/√h = 0.0005 m/s/√s.
    let vrw = VelocityRandomWalk::mps_per_sqrt_hour(0.03).unwrap();
    assert_relative_eq!(vrw.coefficient(), 5e-4, max_relative = 1e-15);
    assert_relative_eq!(
        vrw.sample_variance(0.005).unwrap(),
        2.5e-7 / 0.005,
        max_relative = 1e-15
    );
    // 60 µg/√Hz = 60e-6 · 9.80665 m/s²/√Hz = 5.88399e-4 m/s/√s.
    let acc = VelocityRandomWalk::micro_g_per_sqrt_hz(60.0).unwrap();
    assert_relative_eq!(acc.coefficient(), 5.883_99e-4, max_relative = 1e-15);
    assert_relative_eq!(
        acc.coefficient(),
        60e-6 * STANDARD_GRAVITY,
        max_relative = 1e-15
    );
    assert_relative_eq!(
        VelocityRandomWalk::mps_per_sqrt_second(5e-4)
            .unwrap()
            .coefficient(),
        vrw.coefficient(),
        max_relative = 1e-15
    );

    // 3 deg/h/√h of rate random walk: (3 · π/180 / 3600)² / 3600 (rad/s)²/s.
    let rrw = RandomWalk::gyro_bias_deg_per_hour_per_sqrt_hour(3.0).unwrap();
    let k = 3.0 * PI / 180.0 / 3600.0;
    assert_relative_eq!(rrw.intensity(), k * k / 3600.0, max_relative = 1e-15);
    assert_relative_eq!(
        rrw.variance(10.0).unwrap(),
        10.0 * k * k / 3600.0,
        max_relative = 1e-15
    );
    assert_relative_eq!(
        RandomWalk::per_sqrt_hour(60.0).unwrap().intensity(),
        1.0,
        max_relative = 1e-15
    );
    // Bias instability of 10 deg/h as a rate in rad/s; 50 µg as m/s².
    assert_relative_eq!(
        GaussMarkov::gyro_bias_deg_per_hour(10.0, 100.0)
            .unwrap()
            .sigma(),
        10.0 * PI / 180.0 / 3600.0,
        max_relative = 1e-15
    );
    assert_relative_eq!(
        GaussMarkov::accel_bias_micro_g(50.0, 100.0)
            .unwrap()
            .sigma(),
        50e-6 * 9.80665,
        max_relative = 1e-15
    );
}

#[model]
#[allow(dead_code)]
mod gyro {
    /// Heading, integrated from a gyro reading.
    pub struct State {
        pub psi: f64,
    }
    /// The measured rate.
    pub struct Input {
        pub w: f64,
    }
    #[process]
    pub fn step(x: &State, u: &Input, dt: f64) -> State {
        State {
            psi: x.psi + u.w * dt,
        }
    }
}

/// The definition of a random-walk coefficient: with 0.1 deg/√h of angle random walk the heading
/// integrated from the gyro has σ = 0.1 deg after one hour, 0.2 deg after four. Checked through
/// the filter, with the reading's noise as `input_variance` (σ² = N²/dt per sample) and,
/// alternatively, as a random walk of the heading (`random_walk` = N²).
#[test]
fn angle_random_walk_gives_its_sigma_after_one_hour() {
    let arw = AngleRandomWalk::deg_per_sqrt_hour(0.1).unwrap();
    let dt = 0.1;
    let as_input = ProcessNoise {
        input_variance: Vector1::new(arw.sample_variance(dt).unwrap()),
        random_walk: Vector1::zeros(),
    };
    let as_walk = ProcessNoise {
        input_variance: Vector1::zeros(),
        random_walk: Vector1::new(arw.psd()),
    };
    let p = gyro::StepParams { dt };
    let mut a = Ekf::new(vector![0.0], Matrix1::new(1e-30)).unwrap();
    let mut b = a.clone();
    let steps_per_hour = 36_000;
    for k in 1..=4 * steps_per_hour {
        a.predict(&gyro::Step, &vector![0.0], &p, &as_input)
            .unwrap();
        b.predict(&gyro::Step, &vector![0.0], &p, &as_walk).unwrap();
        if k == steps_per_hour {
            let deg = a.standard_deviations()[0] * 180.0 / PI;
            assert_relative_eq!(deg, 0.1, max_relative = 1e-9);
        }
    }
    assert_relative_eq!(
        a.standard_deviations()[0] * 180.0 / PI,
        0.2,
        max_relative = 1e-9
    );
    assert_relative_eq!(
        b.standard_deviations()[0],
        a.standard_deviations()[0],
        max_relative = 1e-9
    );
}

/// Velocity random walk the same way, through Van Loan with F = 0: 0.03 m/s/√h gives
/// σ_v = 0.03 m/s after an hour, and the position (the integral of the velocity) gets
/// N² T³/3.
#[test]
fn velocity_random_walk_gives_its_sigma_after_one_hour() {
    let vrw = VelocityRandomWalk::mps_per_sqrt_hour(0.03).unwrap();
    let T = 3600.0;
    let d = van_loan(
        &matrix![0.0, 1.0; 0.0, 0.0],
        &matrix![0.0; 1.0],
        &matrix![vrw.psd()],
        T,
    )
    .unwrap();
    assert_relative_eq!(d.Qd[(1, 1)].sqrt(), 0.03, max_relative = 1e-12);
    assert_relative_eq!(
        d.Qd[(0, 0)],
        vrw.psd() * T.powi(3) / 3.0,
        max_relative = 1e-12
    );
}

/// A Gauss–Markov bias started at its stationary variance stays there under the discrete step,
/// and one started at zero reaches it: P_{k+1} = φ² P_k + σ²(1 − φ²).
#[test]
fn gauss_markov_discrete_step_is_stationary() {
    let gm = GaussMarkov::accel_bias_micro_g(200.0, 60.0).unwrap();
    let s = gm.discretise(0.5).unwrap();
    let F = Matrix1::new(s.phi);
    let Q = Matrix1::new(s.variance);
    let sigma2 = gm.sigma() * gm.sigma();
    let mut stationary = estimator_core::Kf::new(vector![0.0], Matrix1::new(sigma2)).unwrap();
    let mut from_zero = estimator_core::Kf::new(vector![0.0], Matrix1::new(1e-30)).unwrap();
    for _ in 0..10_000 {
        stationary.predict(&F, &Q).unwrap();
        from_zero.predict(&F, &Q).unwrap();
    }
    assert_relative_eq!(stationary.covariance()[0], sigma2, max_relative = 1e-12);
    assert_relative_eq!(from_zero.covariance()[0], sigma2, max_relative = 1e-12);
}

#[test]
fn bad_input_is_an_error_value() {
    assert!(matches!(
        AngleRandomWalk::deg_per_sqrt_hour(-1.0),
        Err(Error::InvalidArgument { .. })
    ));
    assert!(matches!(
        VelocityRandomWalk::mps_per_sqrt_hour(f64::INFINITY),
        Err(Error::NonFinite { .. })
    ));
    assert!(matches!(
        GaussMarkov::new(1.0, -2.0),
        Err(Error::InvalidArgument { .. })
    ));
    assert!(matches!(
        GaussMarkov::new(f64::NAN, 2.0),
        Err(Error::NonFinite { .. })
    ));
    assert!(matches!(
        van_loan(&Matrix2::zeros(), &matrix![0.0; 1.0], &matrix![1.0], -0.1),
        Err(Error::InvalidArgument { .. })
    ));
    assert!(matches!(
        van_loan(
            &Matrix2::zeros(),
            &matrix![0.0; 1.0],
            &matrix![f64::NAN],
            0.1
        ),
        Err(Error::NonFinite { .. })
    ));
}
