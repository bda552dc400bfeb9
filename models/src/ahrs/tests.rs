use super::*;
use approx::assert_relative_eq;
use estimator_core::nalgebra::{UnitQuaternion, Vector2, Vector3};
use rand::{Rng, SeedableRng};
use rand_distr::StandardNormal;

/// The hand-derived error-state AHRS model the attitude model replaced, kept as the reference
/// its generated Jacobians are checked against: attitude error δθ (body frame, R = R̂ Exp(δθ))
/// and gyro-bias error δb, with the nominal attitude and rates as runtime parameters.
#[estimator_core::model]
mod error_state {
    use estimator_core::nalgebra::{Matrix3, Vector3};

    /// The error state: zero after every reset.
    pub struct State {
        /// Small body-frame rotation from the nominal to the true attitude (rad).
        pub dtheta: Vector3<f64>,
        /// Gyro-bias error b − b̂ (rad/s).
        pub db: Vector3<f64>,
    }

    /// The gyro's white noise, the noise input of the process (zero in the filter).
    pub struct Input {
        /// Rate noise (rad/s) on one reading.
        pub ng: Vector3<f64>,
    }

    /// δθ' = δθ − ω̂ × δθ dt − (δb + n_g) dt, δb' = δb (first order in dt), ω̂ the corrected rate.
    #[process]
    pub fn step(x: &State, u: &Input, w: &Vector3<f64>, dt: f64) -> State {
        State {
            dtheta: x.dtheta - w.cross(&x.dtheta) * dt - (x.db + u.ng) * dt,
            db: x.db,
        }
    }

    /// A reference vector v_n (ENU) seen in the body frame: (I − \[δθ]×) R̂ᵀ v_n.
    pub fn seen_in_body(x: &State, r: &Matrix3<f64>, v: &Vector3<f64>) -> Vector3<f64> {
        let b = r.transpose() * v;
        b - x.dtheta.cross(&b)
    }

    /// The accelerometer at rest: the specific force Rᵀ (0, 0, g), `g_n` = (0, 0, g).
    #[measurement]
    pub fn accelerometer(x: &State, r: &Matrix3<f64>, g_n: &Vector3<f64>) -> Vector3<f64> {
        seen_in_body(x, r, g_n)
    }

    /// The magnetometer: the Earth field `m_n` (ENU) in the body frame, Rᵀ m_n.
    #[measurement]
    pub fn magnetometer(x: &State, r: &Matrix3<f64>, m_n: &Vector3<f64>) -> Vector3<f64> {
        seen_in_body(x, r, m_n)
    }

    /// The heading (rad, from north towards east) of the measured field `m_b` rotated into
    /// ENU by R ≈ R̂ (I + \[δθ]×); it reads the declination.
    #[measurement]
    pub fn mag_heading(x: &State, r: &Matrix3<f64>, m_b: &Vector3<f64>) -> f64 {
        let n = r * (m_b + x.dtheta.cross(m_b));
        n[0].atan2(n[1])
    }

    /// The heading of the measured field taken as a measurement of the rotation about the
    /// navigation vertical alone: with R = Exp(φ) R̂ (φ = R̂ δθ the error in ENU), the field
    /// rotated by R̂ reads the heading `psi` + φ_z, `psi` the declination. Its H is
    /// e_zᵀ R̂ on δθ, so a heading innovation turns the attitude about the vertical and never
    /// tilts it.
    #[measurement]
    pub fn mag_yaw(x: &State, r: &Matrix3<f64>, psi: f64) -> f64 {
        let phi = r * x.dtheta;
        psi + phi[2]
    }

    /// The gyro at rest: it reads its bias b̂ + δb alone (a zero-rate update).
    #[measurement]
    pub fn gyro_at_rest(x: &State, b: &Vector3<f64>) -> Vector3<f64> {
        b + x.db
    }
}

#[test]
fn levelling_inverts_the_specific_force_at_rest() {
    for (roll, pitch) in [(0.0, 0.0), (0.3, -0.2), (-2.5, 1.2), (3.0, -1.4)] {
        let f = specific_force_at_rest(roll, pitch, GRAVITY);
        let t = tilt_from_specific_force(&f);
        assert_relative_eq!(t[0], roll, epsilon = 1e-12);
        assert_relative_eq!(t[1], pitch, epsilon = 1e-12);
        // And the ZYX rotation gives the same reading.
        let q = UnitQuaternion::from_euler_angles(roll, pitch, 0.7);
        assert_relative_eq!(
            q.inverse() * Vector3::new(0.0, 0.0, GRAVITY),
            f,
            epsilon = 1e-12
        );
    }
}

#[test]
fn tilt_jacobian_matches_finite_differences() {
    let f = Vector3::new(1.3, -2.0, 9.1);
    let J = tilt_jacobian(&f);
    for j in 0..3 {
        let mut hi = f;
        let mut lo = f;
        hi[j] += 1e-6;
        lo[j] -= 1e-6;
        let d = (tilt_from_specific_force(&hi) - tilt_from_specific_force(&lo)) / 2e-6;
        assert_relative_eq!(J[(0, j)], d[0], epsilon = 1e-8);
        assert_relative_eq!(J[(1, j)], d[1], epsilon = 1e-8);
    }
}

#[test]
fn triad_recovers_the_attitude_and_the_declination() {
    let cfg = SimConfig::default();
    let q = UnitQuaternion::from_euler_angles(0.4, -0.3, 2.0);
    let f = q.inverse() * Vector3::new(0.0, 0.0, GRAVITY);
    let m = q.inverse() * cfg.field();
    let est = attitude_from_acc_mag(&f, &m, cfg.declination).unwrap();
    assert!(est.angle_to(&q) < 1e-12);
    assert!(attitude_from_acc_mag(&f, &f, 0.0).is_none());
}

#[test]
#[allow(deprecated)] // the deprecated `ahrs::wrap_angle` still works
fn wrap_angle_range() {
    assert_relative_eq!(wrap_angle(3.5), 3.5 - 2.0 * std::f64::consts::PI);
    assert_relative_eq!(wrap_angle(-std::f64::consts::PI), std::f64::consts::PI);
    assert_relative_eq!(wrap_angle(0.25), 0.25);
}

/// The course's quasi-static case: the KF's roll and pitch converge to the truth and its
/// variance falls as 1/k of the single-reading variance (Q small).
#[test]
fn tilt_kf_averages_noisy_readings() {
    let mut rng = rand::rngs::StdRng::seed_from_u64(3);
    let (roll, pitch, s) = (0.3, -0.5, 0.05);
    let f = specific_force_at_rest(roll, pitch, GRAVITY);
    let mut noisy = || f + Vector3::from_fn(|_, _| s * rng.sample::<f64, _>(StandardNormal));
    let mut kf = TiltKf::new(&noisy(), 1e-9, s).unwrap();
    for _ in 0..399 {
        kf.step(&noisy(), 0.01).unwrap();
    }
    let single = TiltKf::measurement_covariance(&f, s);
    assert_relative_eq!(
        kf.covariance()[(0, 0)],
        single[(0, 0)] / 400.0,
        max_relative = 0.02
    );
    let e = kf.roll_pitch() - Vector2::new(roll, pitch);
    assert!(e[0].abs() < 4.0 * kf.covariance()[(0, 0)].sqrt(), "{e}");
    assert!(e[1].abs() < 4.0 * kf.covariance()[(1, 1)].sqrt(), "{e}");
}

/// The attitude model's step with its exact F and G (no `first_order`), composed from the
/// model's own state, input and step.
#[estimator_core::model]
mod exact {
    #[helpers]
    use crate::ahrs::attitude::{step as attitude_step, Input, State};

    #[process]
    pub fn step(x: &State, u: &Input, dt: f64) -> State {
        attitude_step(x, u, dt)
    }
}

/// The attitude model's generated Jacobians are those of the error state: against central
/// differences through ⊕ and ⊖ (F = ∂(f(x̂ ⊕ δx) ⊖ f(x̂))/∂δx, G through the gyro reading,
/// H = ∂h(x̂ ⊕ δx)/∂δx), at attitudes including pitch 90°, rates from zero to fast; F and G of
/// the exact step, and of the first-order one to second order in dt.
#[test]
fn attitude_model_jacobians_match_differences_through_retract_and_local() {
    use estimator_core::nalgebra::SVector;
    use estimator_core::rotation::At;
    use estimator_core::{Measurement, Process};
    let cases = [
        (
            UnitQuaternion::from_euler_angles(0.4, -0.3, 2.0),
            Vector3::new(0.3, -0.2, 0.5),
        ),
        (
            UnitQuaternion::from_euler_angles(0.0, std::f64::consts::FRAC_PI_2, 0.1),
            Vector3::zeros(),
        ),
        (UnitQuaternion::identity(), Vector3::new(4.0, -3.0, 6.0)),
    ];
    let h = 1e-6;
    for (q, w) in cases {
        let x = attitude::State {
            q,
            b: Vector3::new(0.01, -0.02, 0.005),
        };
        let u = attitude::Input { gyro: w + x.b };
        let params = attitude::StepParams { dt: 0.01 };
        let at = At { x, u, params };
        let exact_at = At {
            x,
            u,
            params: exact::StepParams { dt: 0.01 },
        };
        let t = exact::Step.transition(&SVector::zeros(), &SVector::zeros(), &exact_at);
        let first = attitude::Step.transition(&SVector::zeros(), &SVector::zeros(), &at);
        let (a, g) = ((w.norm() * 0.01).powi(2), w.norm() * 1e-4);
        assert!(
            (t.F - first.F).abs().max() <= a + g + 1e-15,
            "{}",
            t.F - first.F
        );
        assert!(
            (t.G - first.G).abs().max() <= g + 1e-15,
            "{}",
            t.G - first.G
        );
        let y0 = attitude::Step.next(&x, &u, &params);
        for j in 0..6 {
            let mut e = SVector::<f64, 6>::zeros();
            e[j] = h;
            let hi = y0.local(&attitude::Step.next(&x.retract(&e), &u, &params));
            let lo = y0.local(&attitude::Step.next(&x.retract(&-e), &u, &params));
            let d = (hi - lo) / (2.0 * h);
            for i in 0..6 {
                assert_relative_eq!(t.F[(i, j)], d[i], epsilon = 1e-8);
            }
        }
        for j in 0..3 {
            let mut du = Vector3::zeros();
            du[j] = h;
            let hi =
                y0.local(&attitude::Step.next(&x, &attitude::Input { gyro: u.gyro + du }, &params));
            let lo =
                y0.local(&attitude::Step.next(&x, &attitude::Input { gyro: u.gyro - du }, &params));
            let d = (hi - lo) / (2.0 * h);
            for i in 0..6 {
                assert_relative_eq!(t.G[(i, j)], d[i], epsilon = 1e-8);
            }
        }
        let g_n = Vector3::new(0.0, 0.0, GRAVITY);
        let p = attitude::AccelerometerParams { g_n };
        let o = attitude::Accelerometer.observe(
            &SVector::zeros(),
            &At {
                x,
                u: (),
                params: p,
            },
        );
        assert_relative_eq!(o.z, q.inverse() * g_n, epsilon = 1e-12);
        let yaw = attitude::MagYawParams { q_ref: q, psi: 0.2 };
        let oy = attitude::MagYaw.observe(
            &SVector::zeros(),
            &At {
                x,
                u: (),
                params: yaw,
            },
        );
        assert_relative_eq!(oy.z[0], 0.2, epsilon = 1e-15);
        for j in 0..6 {
            let mut e = SVector::<f64, 6>::zeros();
            e[j] = h;
            let d = (attitude::Accelerometer.predict(&x.retract(&e), &p)
                - attitude::Accelerometer.predict(&x.retract(&-e), &p))
                / (2.0 * h);
            for i in 0..3 {
                assert_relative_eq!(o.H[(i, j)], d[i], epsilon = 1e-7);
            }
            let d = (attitude::MagYaw.predict(&x.retract(&e), &yaw)
                - attitude::MagYaw.predict(&x.retract(&-e), &yaw))
                / (2.0 * h);
            assert_relative_eq!(oy.H[(0, j)], d[0], epsilon = 1e-8);
        }
        // The heading's H is e_zᵀ R̂ on δθ, exactly what the hand-derived model wrote.
        let r = q.to_rotation_matrix().into_inner();
        for j in 0..3 {
            assert_relative_eq!(oy.H[(0, j)], r[(2, j)], epsilon = 1e-15);
        }
    }
}

/// Against the hand-derived error-state model it replaces: H of the accelerometer and the
/// magnetometer, and the first-order F and G, equal to rounding (the hand model is
/// δθ' = (I − [ω̂]× dt) δθ − dt δb − dt n_g); the exact F and G (Exp(−ω̂ dt) and the right
/// Jacobian J_r(ω̂ dt) dt) differ from them at second order in dt.
#[test]
fn attitude_model_agrees_with_the_hand_derived_error_state_to_first_order() {
    use estimator_core::nalgebra::SVector;
    use estimator_core::rotation::At;
    use estimator_core::{Measurement, Process};
    let q = UnitQuaternion::from_euler_angles(0.4, -0.3, 2.0);
    let b = Vector3::new(0.01, -0.02, 0.005);
    let x = attitude::State { q, b };
    let r = q.to_rotation_matrix().into_inner();
    for (w, dt) in [
        (Vector3::new(0.3, -0.2, 0.5), 0.01),
        (Vector3::new(2.0, 1.0, -3.0), 0.0035),
    ] {
        let u = attitude::Input { gyro: w + b };
        let at = At {
            x,
            u,
            params: attitude::StepParams { dt },
        };
        let first = attitude::Step.transition(&SVector::zeros(), &SVector::zeros(), &at);
        let exact_at = At {
            x,
            u,
            params: exact::StepParams { dt },
        };
        let t = exact::Step.transition(&SVector::zeros(), &SVector::zeros(), &exact_at);
        let hand = error_state::Step.transition(
            &SVector::zeros(),
            &SVector::zeros(),
            &error_state::StepParams { w, dt },
        );
        // Second order in dt: ½ (|ω̂| dt)² on δθ/δθ, ½ |ω̂| dt² on δθ/δb and on G.
        let (a, g) = ((w.norm() * dt).powi(2), w.norm() * dt * dt);
        assert!((t.F - hand.F).abs().max() < a + g, "{}", t.F - hand.F);
        // G: the hand model writes the noise as −n_g dt, the derived one as the reading's.
        assert!((t.G + hand.G).abs().max() < g, "{}", t.G + hand.G);
        assert!((t.F - hand.F).abs().max() > 1e-3 * (a + g));
        assert_relative_eq!(first.F, hand.F, epsilon = 1e-15);
        assert_relative_eq!(first.G, -hand.G, epsilon = 1e-15);
    }
    let v = Vector3::new(0.2, 0.1, -0.4);
    let a = attitude::Magnetometer.observe(
        &SVector::zeros(),
        &At {
            x,
            u: (),
            params: attitude::MagnetometerParams { m_n: v },
        },
    );
    let hand = error_state::Magnetometer.observe(
        &SVector::zeros(),
        &error_state::MagnetometerParams { r, m_n: v },
    );
    assert_relative_eq!(a.z, hand.z, epsilon = 1e-15);
    assert_relative_eq!(a.H, hand.H, epsilon = 1e-15);
}
