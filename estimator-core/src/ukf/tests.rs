//! Tests of the unscented transform and the UKF.

use super::*;
use approx::assert_relative_eq;
use nalgebra::{matrix, vector};

/// The one-pass moments about f(m) equal the textbook two-pass sums over stored points.
#[test]
fn one_pass_moments_equal_two_pass_sums() {
    let m = vector![0.3, -1.2, 2.0];
    let P = matrix![0.5, 0.1, 0.0; 0.1, 0.3, -0.05; 0.0, -0.05, 0.2];
    let f = |x: &SVector<f64, 3>| vector![x[0] * x[1].sin(), (x[2] * x[0]).exp(), x.norm()];
    for params in [
        UnscentedParameters::default(),
        UnscentedParameters {
            alpha: 0.1,
            beta: 2.0,
            kappa: 0.0,
        },
        UnscentedParameters {
            alpha: 1.0,
            beta: 0.0,
            kappa: 2.0,
        },
    ] {
        let ut = unscented_transform(&m, &P, &params, f).unwrap();
        let w = params.weights(3).unwrap();
        let L = P.cholesky().unwrap().unpack();
        let mut points = vec![(m, w.mean0, w.cov0)];
        for j in 0..3 {
            let d = L.column(j) * w.spread;
            points.push((m + d, w.other, w.other));
            points.push((m - d, w.other, w.other));
        }
        let mean: SVector<f64, 3> = points.iter().map(|(x, wm, _)| f(x) * *wm).sum();
        let cov: SMatrix<f64, 3, 3> = points
            .iter()
            .map(|(x, _, wc)| (f(x) - mean) * (f(x) - mean).transpose() * *wc)
            .sum();
        let cross: SMatrix<f64, 3, 3> = points
            .iter()
            .map(|(x, _, wc)| (x - m) * (f(x) - mean).transpose() * *wc)
            .sum();
        assert_relative_eq!(ut.mean, mean, max_relative = 1e-9, epsilon = 1e-12);
        assert_relative_eq!(ut.covariance, cov, max_relative = 1e-7, epsilon = 1e-10);
        assert_relative_eq!(
            ut.cross_covariance,
            cross,
            max_relative = 1e-7,
            epsilon = 1e-10
        );
    }
}

#[test]
fn invalid_parameters_are_refused() {
    let bad = [
        (0.0, 2.0, 0.0),
        (f64::NAN, 2.0, 0.0),
        (1.0, f64::INFINITY, 0.0),
        (1.0, 2.0, -3.0),
    ];
    for (alpha, beta, kappa) in bad {
        let p = UnscentedParameters { alpha, beta, kappa };
        assert!(
            matches!(p.weights(3), Err(Error::InvalidArgument { .. })),
            "{p:?}"
        );
        assert!(Ukf::with_parameters(vector![0.0, 0.0, 0.0], SMatrix::identity(), p).is_err());
    }
    assert!(UnscentedParameters::default().weights(0).is_err());
}

#[test]
fn bad_covariance_is_refused() {
    let f = |x: &SVector<f64, 2>| *x;
    assert_eq!(
        unscented_transform(
            &vector![0.0, 0.0],
            &matrix![1.0, 2.0; 2.0, 1.0],
            &Default::default(),
            f
        ),
        Err(Error::NotPositiveDefinite {
            what: "covariance P"
        })
    );
    let mut ukf = Ukf::new(vector![0.0, 0.0], SMatrix::identity()).unwrap();
    let before = ukf.clone();
    assert!(ukf.set_covariance(matrix![1.0, 0.0; 0.0, -1.0]).is_err());
    assert_eq!(ukf, before);
}

/// x' = F x for a constant-velocity cart, written by hand with `transition` alone.
struct Cart;
impl Process<2, 1> for Cart {
    type Params = ();
    fn transition(
        &self,
        x: &SVector<f64, 2>,
        _: &SVector<f64, 1>,
        _: &(),
    ) -> crate::model::Transition<2, 1> {
        crate::model::Transition {
            x: vector![x[0] + 0.1 * x[1], x[1]],
            F: matrix![1.0, 0.1; 0.0, 1.0],
            G: SMatrix::zeros(),
        }
    }
}
/// z = p.
struct Position;
impl Measurement<2, 1> for Position {
    type Params = ();
    fn observe(&self, x: &SVector<f64, 2>, _: &()) -> crate::model::Observation<2, 1> {
        crate::model::Observation {
            z: vector![x[0]],
            H: matrix![1.0, 0.0],
        }
    }
}

/// The pure forms give the in-place filter's numbers bit for bit and leave their prior as
/// it was.
#[test]
fn pure_forms_equal_the_in_place_steps() {
    let parameters = UnscentedParameters::default();
    let prior = Estimate {
        x: vector![0.5, 1.0],
        P: matrix![4.0, 0.5; 0.5, 1.0],
    };
    let mut ukf = Ukf::with_parameters(prior.x, prior.P, parameters).unwrap();
    let noise = ProcessNoise {
        input_variance: vector![0.04],
        random_walk: vector![0.0, 0.0],
    };
    let predicted = Ukf::predicted(&prior, &parameters, &Cart, &vector![0.2], &(), &noise).unwrap();
    ukf.predict(&Cart, &vector![0.2], &(), &noise).unwrap();
    assert_eq!(&predicted, ukf.estimate());
    let (z, R) = (vector![0.7], matrix![0.09]);
    let (updated, innovation) =
        Ukf::updated(&predicted, &parameters, &Position, &z, &(), &R).unwrap();
    assert_eq!(innovation, ukf.update(&Position, &z, &(), &R).unwrap());
    assert_eq!(&updated, ukf.estimate());
    assert_eq!(prior.x, vector![0.5, 1.0]);
    assert!(Ukf::updated(&predicted, &parameters, &Position, &z, &(), &matrix![-1.0]).is_err());
}

/// On a linear model the unscented RTS smoother (the UKF with a `Recording`) is the exact
/// smoother: it equals the linear KF's RTS smoother at every epoch.
#[test]
fn unscented_rts_equals_the_exact_smoother_on_a_linear_model() {
    use crate::smoother::Recording;
    use crate::Kf;
    let (x0, P0) = (vector![0.5, 1.0], matrix![4.0, 0.5; 0.5, 1.0]);
    let F = matrix![1.0, 0.1; 0.0, 1.0];
    let Q = matrix![1e-4, 5e-4; 5e-4, 1e-2];
    let (H, R) = (matrix![1.0, 0.0], matrix![0.09]);
    let mut ukf =
        Ukf::with_observer(x0, P0, UnscentedParameters::default(), Recording::new()).unwrap();
    let mut kf = Kf::with_observer(x0, P0, Recording::new()).unwrap();
    for k in 1..=60 {
        ukf.predict_with_q(&Cart, &vector![0.0], &(), &Q).unwrap();
        kf.predict(&F, &Q).unwrap();
        if k % 3 == 0 && !(20..40).contains(&k) {
            let z = vector![0.5 + 0.1 * k as f64 + 0.05 * (k as f64).sin()];
            ukf.update(&Position, &z, &(), &R).unwrap();
            kf.update(&H, &z, &R).unwrap();
        }
    }
    let (u, e) = (
        ukf.observer().smooth(ukf.estimate()).unwrap(),
        kf.observer().smooth(kf.estimate()).unwrap(),
    );
    assert_eq!(u.len(), 61);
    for (a, b) in u.iter().zip(&e) {
        assert_relative_eq!(a.x, b.x, max_relative = 1e-10, epsilon = 1e-12);
        assert_relative_eq!(a.P, b.P, max_relative = 1e-9, epsilon = 1e-14);
    }
    // The smoother changed the estimates: the outage epochs are much better known.
    let f = kf.observer().filtered(kf.estimate());
    assert!(e[30].P[(0, 0)] < 0.5 * f[30].P[(0, 0)]);
}

/// A heading measured as an angle in (−π, π] near ±π: with the component marked as an
/// angle the UKF takes the circular mean of its sigma points and wraps the innovation, and
/// its update equals the one made without wrapping anything (a reading moved by 2π).
#[test]
fn angle_measurements_use_the_circular_mean() {
    use std::f64::consts::PI;
    struct Heading;
    impl Measurement<1, 1> for Heading {
        type Params = ();
        fn observe(&self, x: &SVector<f64, 1>, _: &()) -> crate::model::Observation<1, 1> {
            crate::model::Observation {
                z: vector![wrap_angle(x[0])],
                H: matrix![1.0],
            }
        }
        fn angles(&self) -> &'static [usize] {
            &[0]
        }
    }
    struct Unwrapped;
    impl Measurement<1, 1> for Unwrapped {
        type Params = ();
        fn observe(&self, x: &SVector<f64, 1>, _: &()) -> crate::model::Observation<1, 1> {
            crate::model::Observation {
                z: vector![x[0]],
                H: matrix![1.0],
            }
        }
    }
    let (x0, P0, R) = (vector![PI - 0.01], matrix![0.04], matrix![0.01]);
    let mut wrapped = Ukf::new(x0, P0).unwrap();
    let i = wrapped
        .update(&Heading, &vector![-PI + 0.02], &(), &R)
        .unwrap();
    let mut reference = Ukf::new(x0, P0).unwrap();
    let j = reference
        .update(&Unwrapped, &vector![PI + 0.02], &(), &R)
        .unwrap();
    assert_relative_eq!(i.nu, j.nu, epsilon = 1e-12);
    assert_relative_eq!(i.S, j.S, epsilon = 1e-12);
    assert_relative_eq!(wrapped.state(), reference.state(), epsilon = 1e-12);
    assert_relative_eq!(
        wrapped.covariance(),
        reference.covariance(),
        epsilon = 1e-12
    );
    // Without the angle marking the sigma points' plain mean lands near 0 instead.
    let mut naive = Ukf::new(x0, P0).unwrap();
    let k = naive
        .update(&Unwrapped, &vector![-PI + 0.02], &(), &R)
        .unwrap();
    assert!(k.nu[0].abs() > 6.0);
}

/// A state angle (a heading turning through ±π): the predicted mean is the circular mean,
/// wrapped, and the covariance that of the same motion without wrapping.
#[test]
fn angle_states_use_the_circular_mean_in_the_prediction() {
    use std::f64::consts::PI;
    struct Turn<const WRAP: bool>;
    impl<const WRAP: bool> Process<1, 1> for Turn<WRAP> {
        type Params = ();
        fn transition(
            &self,
            x: &SVector<f64, 1>,
            u: &SVector<f64, 1>,
            _: &(),
        ) -> crate::model::Transition<1, 1> {
            let t = x[0] + 0.1 * u[0];
            crate::model::Transition {
                x: vector![if WRAP { wrap_angle(t) } else { t }],
                F: matrix![1.0],
                G: matrix![0.1],
            }
        }
        fn angles(&self) -> &'static [usize] {
            if WRAP {
                &[0]
            } else {
                &[]
            }
        }
    }
    let (x0, P0) = (vector![PI - 0.05], matrix![0.09]);
    let noise = ProcessNoise {
        input_variance: vector![0.25],
        random_walk: vector![0.0],
    };
    let mut wrapped = Ukf::new(x0, P0).unwrap();
    let mut plain = Ukf::new(x0, P0).unwrap();
    wrapped
        .predict(&Turn::<true>, &vector![1.0], &(), &noise)
        .unwrap();
    plain
        .predict(&Turn::<false>, &vector![1.0], &(), &noise)
        .unwrap();
    assert_relative_eq!(plain.state()[0], PI + 0.05, epsilon = 1e-12);
    assert_relative_eq!(wrapped.state()[0], -PI + 0.05, epsilon = 1e-12);
    assert_relative_eq!(wrapped.covariance(), plain.covariance(), epsilon = 1e-12);
}
