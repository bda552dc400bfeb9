use super::*;
use approx::assert_relative_eq;

#[test]
fn normal_gravity_at_equator_and_pole() {
    // WGS84 normal gravity: γ_e = 9.7803253359, γ_p = 9.8321849378 m/s².
    assert_relative_eq!(gravity(0.0, 0.0), 9.7803253359, epsilon = 1e-10);
    assert_relative_eq!(
        gravity(std::f64::consts::FRAC_PI_2, 0.0),
        9.8321849378,
        epsilon = 1e-9
    );
    // Free-air gradient about −3.086e-6 s⁻² at mid latitudes.
    let grad = (gravity(0.7, 1000.0) - gravity(0.7, 0.0)) / 1000.0;
    assert!((grad + 3.086e-6).abs() < 0.01e-6, "{grad}");
}

#[test]
fn radii_at_equator_and_pole() {
    let (rm, rn) = radii(0.0);
    assert_relative_eq!(rn, A, epsilon = 1e-6);
    assert_relative_eq!(rm, A * (1.0 - E2), epsilon = 1e-6);
    let (rm, rn) = radii(std::f64::consts::FRAC_PI_2);
    assert_relative_eq!(rm, rn, epsilon = 1e-6);
}

#[test]
fn levelling_inverts_the_specific_force_at_rest() {
    for &(roll, pitch) in &[(0.1, -0.2), (-1.0, 0.5), (2.5, 1.2), (0.0, 0.0)] {
        let c = UnitQuaternion::from_euler_angles(roll, pitch, 0.7);
        let f = c.inverse() * Vector3::new(0.0, 0.0, -9.8);
        let (r, p) = coarse_level(&f);
        assert_relative_eq!(r, roll, epsilon = 1e-12);
        assert_relative_eq!(p, pitch, epsilon = 1e-12);
    }
    assert_relative_eq!(
        heading_from_velocity(&Vector3::new(1.0, 1.0, 0.0)),
        0.25 * std::f64::consts::PI
    );
    // A field pointing north and down, seen from a tilted body heading 0.4 rad.
    let c = UnitQuaternion::from_euler_angles(0.2, -0.1, 0.4);
    let m = c.inverse() * Vector3::new(0.2, 0.0, 0.45);
    assert_relative_eq!(
        heading_from_magnetometer(&m, 0.2, -0.1, 0.0),
        0.4,
        epsilon = 1e-12
    );
}

/// One stationary epoch reading `f` and `m`.
fn still(f: Vector3<f64>, m: Option<Vector3<f64>>) -> Epoch {
    Epoch {
        t: 0.0,
        truth: Nominal::at_rest(0.7, 0.1, 0.0),
        f,
        w: Vector3::zeros(),
        gnss: None,
        mag: m,
    }
}

fn angles(f: Vector3<f64>, m: Vector3<f64>, cfg: &AlignmentConfig) -> Vector3<f64> {
    let a = align(&[still(f, Some(m))], cfg).unwrap();
    Vector3::new(a.roll, a.pitch, a.heading)
}

/// The closed-form Jacobians of the alignment (levelling, and the heading through the
/// levelling and the magnetometer) against central differences of the angles it computes.
#[test]
fn alignment_jacobians_against_finite_differences() {
    let field = earth_field(50.0, 1.1, 0.2);
    let cfg = AlignmentConfig {
        accel_std: 0.0,
        accel_bias_std: 1.0,
        mag_std: 0.0,
        mag_bias_std: 0.0,
        declination: 0.2,
        declination_std: 0.0,
        max_inclination: 1.5,
    };
    for &(roll, pitch, yaw) in &[(0.1, -0.2, 0.4), (-0.7, 0.5, -2.5), (2.0, 1.2, 3.0)] {
        let c = UnitQuaternion::from_euler_angles(roll, pitch, yaw);
        let f = c.inverse() * Vector3::new(0.0, 0.0, -9.8);
        let m = c.inverse() * field;
        let a = align(&[still(f, Some(m))], &cfg).unwrap();
        assert_relative_eq!(a.roll, roll, epsilon = 1e-12);
        assert_relative_eq!(a.pitch, pitch, epsilon = 1e-12);
        assert_relative_eq!(a.heading, yaw, epsilon = 1e-12);
        let h = 1e-6;
        for j in 0..3 {
            let d = Vector3::ith(j, h);
            let fd = (angles(f + d, m, &cfg) - angles(f - d, m, &cfg)) / (2.0 * h);
            for i in 0..3 {
                assert!(
                    (fd[i] - a.accel_jacobian[(i, j)]).abs() < 1e-7,
                    "∂{i}/∂f{j}: {} vs {}",
                    fd[i],
                    a.accel_jacobian[(i, j)]
                );
            }
        }
        // With the accelerometer exact, the heading's variance is σ_m² |∂ψ/∂m|².
        let noisy = AlignmentConfig {
            accel_bias_std: 0.0,
            mag_std: 0.3,
            ..cfg
        };
        let a = align(&[still(f, Some(m))], &noisy).unwrap();
        let grad = Vector3::from_fn(|j, _| {
            let d = Vector3::ith(j, h);
            (angles(f, m + d, &noisy).z - angles(f, m - d, &noisy).z) / (2.0 * h)
        });
        assert_relative_eq!(
            a.covariance[(2, 2)],
            0.09 * grad.norm_squared(),
            max_relative = 1e-6
        );
    }
}

/// M maps small Euler-angle changes to the rotation vector of C(e + δe) C(e)ᵀ.
#[test]
fn euler_to_rotation_against_finite_differences() {
    let a = Alignment {
        roll: 0.3,
        pitch: -0.8,
        heading: 2.2,
        covariance: Matrix3::identity(),
        accel_jacobian: Matrix3::zeros(),
        accel_bias_std: 0.0,
        accel_samples: 1,
        mag_samples: 1,
    };
    let M = a.euler_to_rotation();
    let e = Vector3::new(a.roll, a.pitch, a.heading);
    let q = |e: Vector3<f64>| UnitQuaternion::from_euler_angles(e.x, e.y, e.z);
    let h = 1e-6;
    for j in 0..3 {
        let d = Vector3::ith(j, h);
        let fd = ((q(e + d) * q(e).inverse()).scaled_axis()
            - (q(e - d) * q(e).inverse()).scaled_axis())
            / (2.0 * h);
        assert!(
            (fd - M.column(j)).norm() < 1e-8,
            "column {j}: {fd} vs {}",
            M.column(j)
        );
    }
}

#[test]
fn at_rest_the_mechanisation_stays_at_rest() {
    // With the exact specific force and Earth rate, one hour at rest moves < 1 mm.
    let mut n = Nominal {
        q: UnitQuaternion::from_euler_angles(0.1, -0.05, 1.0),
        ..Nominal::at_rest(0.7, 0.1, 300.0)
    };
    let c = n.rotation();
    let f = c.transpose() * Vector3::new(0.0, 0.0, -gravity(n.lat, n.h));
    let w = c.transpose() * earth_rate(n.lat);
    let start = n;
    for _ in 0..3600 {
        n = mechanise(&n, &f, &w, 1.0, Switches::ALL);
    }
    assert!(start.ned_offset_of(&Vector3::new(n.lat, n.lon, n.h)).norm() < 1e-3);
    assert!((n.q * start.q.inverse()).angle() < 1e-9);
}
