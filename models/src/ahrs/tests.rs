use super::*;
use approx::assert_relative_eq;
use estimator_core::nalgebra::{UnitQuaternion, Vector2, Vector3};
use rand::{Rng, SeedableRng};
use rand_distr::StandardNormal;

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
