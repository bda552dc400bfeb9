use super::*;
use crate::error::Error;
use crate::kf::Kf;
use crate::model::{Observation, Transition};
use crate::symbolic::SymbolicFunction;
use approx::assert_relative_eq;
use nalgebra::{matrix, vector};
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};
use rand_distr::{Distribution, Normal};

/// The course's accelerating crane: state (d, v, b) = (height, vertical speed, accelerometer
/// bias), input the accelerometer reading f: d' = d + v dt, v' = v + (f − b) dt, b' = b.
struct Crane;

impl Process<3, 1> for Crane {
    type Params = f64; // dt
    const NAME: &'static str = "crane";

    fn value(&self, x: &SVector<f64, 3>, u: &SVector<f64, 1>, dt: &f64) -> SVector<f64, 3> {
        vector![x[0] + x[1] * dt, x[1] + (u[0] - x[2]) * dt, x[2]]
    }
    fn transition(&self, x: &SVector<f64, 3>, u: &SVector<f64, 1>, dt: &f64) -> Transition<3, 1> {
        Transition {
            x: self.value(x, u, dt),
            F: matrix![1.0, *dt, 0.0; 0.0, 1.0, -dt; 0.0, 0.0, 1.0],
            G: matrix![0.0; *dt; 0.0],
        }
    }
    fn propagate_covariance(
        &self,
        F: &SMatrix<f64, 3, 3>,
        P: &SMatrix<f64, 3, 3>,
    ) -> SMatrix<f64, 3, 3> {
        symmetrise(F * P * F.transpose())
    }
    fn input_noise_covariance(
        &self,
        G: &SMatrix<f64, 3, 1>,
        var: &SVector<f64, 1>,
    ) -> SMatrix<f64, 3, 3> {
        G * G.transpose() * var[0]
    }
    fn step_length(&self, dt: &f64) -> Option<f64> {
        Some(*dt)
    }
    fn default_noise(&self) -> ProcessNoise<3, 1> {
        ProcessNoise::zeros()
    }
    fn symbolic(&self) -> &'static SymbolicFunction {
        unimplemented!("the filters never ask for the symbolic form")
    }
}

/// The crane with a process function that has no `dt` parameter.
struct CraneWithoutDt;

impl Process<3, 1> for CraneWithoutDt {
    type Params = f64;
    const NAME: &'static str = "crane_without_dt";
    fn value(&self, x: &SVector<f64, 3>, u: &SVector<f64, 1>, dt: &f64) -> SVector<f64, 3> {
        Crane.value(x, u, dt)
    }
    fn transition(&self, x: &SVector<f64, 3>, u: &SVector<f64, 1>, dt: &f64) -> Transition<3, 1> {
        Crane.transition(x, u, dt)
    }
    fn propagate_covariance(
        &self,
        F: &SMatrix<f64, 3, 3>,
        P: &SMatrix<f64, 3, 3>,
    ) -> SMatrix<f64, 3, 3> {
        Crane.propagate_covariance(F, P)
    }
    fn input_noise_covariance(
        &self,
        G: &SMatrix<f64, 3, 1>,
        var: &SVector<f64, 1>,
    ) -> SMatrix<f64, 3, 3> {
        Crane.input_noise_covariance(G, var)
    }
    fn step_length(&self, _: &f64) -> Option<f64> {
        None
    }
    fn default_noise(&self) -> ProcessNoise<3, 1> {
        ProcessNoise::zeros()
    }
    fn symbolic(&self) -> &'static SymbolicFunction {
        unimplemented!("the filters never ask for the symbolic form")
    }
}

/// The height reading z = d, σ = 0.5 m; the product with H = [1 0 0] picks a row/column.
struct Height;

impl Measurement<3, 1> for Height {
    type Params = ();
    const NAME: &'static str = "height";
    fn value(&self, x: &SVector<f64, 3>, _: &()) -> SVector<f64, 1> {
        vector![x[0]]
    }
    fn observe(&self, x: &SVector<f64, 3>, _: &()) -> Observation<3, 1> {
        Observation {
            z: vector![x[0]],
            H: matrix![1.0, 0.0, 0.0],
        }
    }
    fn h_mul<const C: usize>(
        &self,
        _H: &SMatrix<f64, 1, 3>,
        M: &SMatrix<f64, 3, C>,
    ) -> SMatrix<f64, 1, C> {
        M.row(0).into_owned()
    }
    fn mul_ht<const C: usize>(
        &self,
        M: &SMatrix<f64, C, 3>,
        _H: &SMatrix<f64, 1, 3>,
    ) -> SMatrix<f64, C, 1> {
        M.column(0).into_owned()
    }
    fn default_variance(&self) -> Option<SVector<f64, 1>> {
        Some(vector![0.25])
    }
    fn symbolic(&self) -> &'static SymbolicFunction {
        unimplemented!("the filters never ask for the symbolic form")
    }
}

/// A nonlinear three-component measurement: the slant range to a point at height `h` above
/// the crane's base, v + b, and d. No default variance.
struct RangeSpeedHeight;

impl Measurement<3, 3> for RangeSpeedHeight {
    type Params = f64;
    const NAME: &'static str = "range_speed_height";
    fn value(&self, x: &SVector<f64, 3>, h: &f64) -> SVector<f64, 3> {
        self.observe(x, h).z
    }
    fn observe(&self, x: &SVector<f64, 3>, h: &f64) -> Observation<3, 3> {
        let rho = (x[0] * x[0] + h * h).sqrt();
        Observation {
            z: vector![rho, x[1] + x[2], x[0]],
            H: matrix![x[0] / rho, 0.0, 0.0; 0.0, 1.0, 1.0; 1.0, 0.0, 0.0],
        }
    }
    fn h_mul<const C: usize>(
        &self,
        H: &SMatrix<f64, 3, 3>,
        M: &SMatrix<f64, 3, C>,
    ) -> SMatrix<f64, 3, C> {
        H * M
    }
    fn mul_ht<const C: usize>(
        &self,
        M: &SMatrix<f64, C, 3>,
        H: &SMatrix<f64, 3, 3>,
    ) -> SMatrix<f64, C, 3> {
        M * H.transpose()
    }
    fn default_variance(&self) -> Option<SVector<f64, 3>> {
        None
    }
    fn symbolic(&self) -> &'static SymbolicFunction {
        unimplemented!("the filters never ask for the symbolic form")
    }
}

/// A seeded symmetric positive definite matrix.
fn random_spd(rng: &mut StdRng) -> SMatrix<f64, 3, 3> {
    let L = SMatrix::<f64, 3, 3>::from_fn(|_, _| rng.gen_range(-1.0..1.0));
    symmetrise(L * L.transpose() + SMatrix::identity() * 0.5)
}

fn prior(seed: u64) -> Ekf<3> {
    let mut rng = StdRng::seed_from_u64(seed);
    let x = vector![
        rng.gen_range(5.0..10.0),
        rng.gen_range(-1.0..1.0),
        rng.gen_range(-0.2..0.2)
    ];
    Ekf::new(x, random_spd(&mut rng)).unwrap()
}

/// Simulated crane: the filter, started 5 m, 2 m/s and 0.2 m/s² off, ends within 3σ of the
/// truth in every component, with errors much smaller than at the start, and its average
/// NIS is that of a χ²(1) variable (mean 1).
#[test]
fn crane_ekf_converges_on_simulated_data() {
    let mut rng = StdRng::seed_from_u64(2024);
    let (dt, sigma_f, sigma_z) = (0.1, 0.05, 0.5);
    let accel_noise = Normal::new(0.0, sigma_f).unwrap();
    let height_noise = Normal::new(0.0, sigma_z).unwrap();
    let mut truth = vector![0.0, 1.0, 0.2];
    let x0 = vector![5.0, -1.0, 0.0];
    let initial_error = x0 - truth;
    let mut ekf = Ekf::new(x0, SMatrix::from_diagonal(&vector![25.0, 4.0, 0.25])).unwrap();
    let noise = ProcessNoise {
        input_variance: vector![sigma_f * sigma_f],
        random_walk: vector![0.0, 0.0, 1e-10],
    };
    let (mut nis_sum, mut fixes) = (0.0, 0);
    for k in 1..=3000 {
        let t = k as f64 * dt;
        let a = 0.5 * (0.1 * t).sin();
        let f = a + truth[2] + accel_noise.sample(&mut rng);
        ekf.predict(&Crane, &vector![f], &dt, &noise).unwrap();
        truth = vector![truth[0] + truth[1] * dt, truth[1] + a * dt, truth[2]];
        if k % 10 == 0 {
            let z = vector![truth[0] + height_noise.sample(&mut rng)];
            let innovation = ekf.update_default(&Height, &z, &()).unwrap();
            nis_sum += innovation.nis;
            fixes += 1;
        }
    }
    let error = ekf.state() - truth;
    let sigma = ekf.standard_deviations();
    for i in 0..3 {
        assert!(
            error[i].abs() <= 3.0 * sigma[i],
            "component {i}: error {} > 3σ = {}",
            error[i],
            3.0 * sigma[i]
        );
        assert!(
            error[i].abs() < 0.25 * initial_error[i].abs(),
            "component {i}: error {} not much below the initial {}",
            error[i],
            initial_error[i]
        );
    }
    assert!(error.norm() < 0.1 * initial_error.norm());
    // 300 fixes: the mean of χ²(1) samples has standard deviation √(2/300) ≈ 0.08.
    let mean_nis = nis_sum / fixes as f64;
    assert!((0.7..1.3).contains(&mean_nis), "mean NIS {mean_nis}");
}

#[test]
fn sequential_update_equals_batch_update() {
    for seed in 0..20 {
        let mut batch = prior(seed);
        let mut sequential = batch.clone();
        let mut rng = StdRng::seed_from_u64(100 + seed);
        let z = vector![
            rng.gen_range(5.0..12.0),
            rng.gen_range(-1.0..1.0),
            rng.gen_range(5.0..10.0)
        ];
        let r = vector![
            rng.gen_range(0.1..2.0),
            rng.gen_range(0.1..2.0),
            rng.gen_range(0.1..2.0)
        ];
        let height = 3.0;
        let a = batch
            .update(&RangeSpeedHeight, &z, &height, &SMatrix::from_diagonal(&r))
            .unwrap();
        let update = Update::with_variances(&r).method(Method::Sequential);
        let b = sequential
            .fuse(&RangeSpeedHeight, &z, &height, &update)
            .unwrap()
            .innovation;
        assert_relative_eq!(sequential.state(), batch.state(), max_relative = 1e-10);
        assert_relative_eq!(
            sequential.covariance(),
            batch.covariance(),
            epsilon = 1e-12,
            max_relative = 1e-9
        );
        assert_relative_eq!(a.nu, b.nu, max_relative = 1e-14);
        assert_relative_eq!(a.S, b.S, max_relative = 1e-14);
        assert_relative_eq!(a.nis, b.nis, max_relative = 1e-12);
        assert_eq!(
            sequential.covariance(),
            &sequential.covariance().transpose()
        );
    }
}

/// The structured Joseph update equals (I − KH) P (I − KH)ᵀ + K R Kᵀ formed densely, with
/// K = P Hᵀ S⁻¹ from an explicit inverse.
#[test]
fn joseph_form_matches_dense_textbook_formula() {
    let mut rng = StdRng::seed_from_u64(77);
    for seed in 0..20 {
        let mut ekf = prior(seed);
        let (x, P) = (*ekf.state(), *ekf.covariance());
        let R = random_spd(&mut rng);
        let z = vector![9.0, 0.3, 7.5];
        let height = 2.0;
        let o = RangeSpeedHeight.observe(&x, &height);
        let H = o.H;
        let S = H * P * H.transpose() + R;
        let K = P * H.transpose() * S.try_inverse().unwrap();
        let A = SMatrix::<f64, 3, 3>::identity() - K * H;
        let P_dense = A * P * A.transpose() + K * R * K.transpose();
        let x_dense = x + K * (z - o.z);
        let nis = ((z - o.z).transpose() * S.try_inverse().unwrap() * (z - o.z))[0];

        let innovation = ekf.update(&RangeSpeedHeight, &z, &height, &R).unwrap();
        assert_relative_eq!(*ekf.state(), x_dense, max_relative = 1e-11);
        assert_relative_eq!(
            *ekf.covariance(),
            P_dense,
            epsilon = 1e-12,
            max_relative = 1e-9
        );
        assert_relative_eq!(innovation.nis, nis, max_relative = 1e-10);
        assert_eq!(ekf.covariance(), &ekf.covariance().transpose());
    }
}

#[test]
fn structured_height_update_equals_dense_kf_update() {
    let mut ekf = prior(5);
    let mut kf = Kf::new(*ekf.state(), *ekf.covariance()).unwrap();
    let dt = 0.1;
    let noise = ProcessNoise {
        input_variance: vector![0.01],
        random_walk: vector![0.0, 0.0, 1e-4],
    };
    let t = Crane.transition(ekf.state(), &vector![0.3], &dt);
    let Q = t.G * t.G.transpose() * 0.01 + SMatrix::from_diagonal(&(noise.random_walk * dt));
    for k in 0..50 {
        ekf.predict(&Crane, &vector![0.3], &dt, &noise).unwrap();
        kf.predict_with_input(&t.F, &t.G, &vector![0.3], &Q)
            .unwrap();
        if k % 5 == 0 {
            let z = vector![0.1 * k as f64];
            let a = ekf.update(&Height, &z, &(), &matrix![0.25]).unwrap();
            let b = kf
                .update(&matrix![1.0, 0.0, 0.0], &z, &matrix![0.25])
                .unwrap();
            assert_relative_eq!(a.nis, b.nis, max_relative = 1e-10);
        }
    }
    assert_relative_eq!(ekf.state(), kf.state(), max_relative = 1e-10);
    assert_relative_eq!(ekf.covariance(), kf.covariance(), max_relative = 1e-10);
}

#[test]
fn predict_with_q_equals_predict_with_the_same_noise() {
    let mut a = prior(3);
    let mut b = a.clone();
    let dt = 0.2;
    let u = vector![1.5];
    let noise = ProcessNoise {
        input_variance: vector![0.04],
        random_walk: vector![0.0, 0.01, 0.001],
    };
    let t = Crane.transition(a.state(), &u, &dt);
    let Q = t.G * t.G.transpose() * 0.04 + SMatrix::from_diagonal(&(noise.random_walk * dt));
    a.predict(&Crane, &u, &dt, &noise).unwrap();
    b.predict_with_q(&Crane, &u, &dt, &Q).unwrap();
    assert_relative_eq!(a.state(), b.state(), max_relative = 1e-14);
    assert_relative_eq!(a.covariance(), b.covariance(), max_relative = 1e-14);
    assert_eq!(a.covariance(), &a.covariance().transpose());
}

/// `QNoise::Variances(q)` is `QNoise::Full(diag(q))` to the bit, and a negative or non-finite
/// variance is refused with the filter unchanged.
#[test]
fn diagonal_q_as_variances_equals_the_full_diagonal_q() {
    let (mut a, mut b) = (prior(5), prior(5));
    let (u, dt) = (vector![0.7], 0.1);
    let q = vector![1e-4, 0.0, 2.5e-3];
    a.propagate(&Crane, &u, &dt, QNoise::Variances(&q)).unwrap();
    b.propagate(&Crane, &u, &dt, QNoise::Full(&SMatrix::from_diagonal(&q)))
        .unwrap();
    assert_eq!(a, b);
    for bad in [vector![1e-4, -1e-9, 0.0], vector![f64::NAN, 0.0, 0.0]] {
        let before = a.clone();
        let e = a
            .propagate(&Crane, &u, &dt, QNoise::Variances(&bad))
            .unwrap_err();
        assert!(
            matches!(
                e,
                Error::InvalidArgument {
                    what: "process noise variance",
                    ..
                } | Error::NonFinite {
                    what: "process noise variance",
                    ..
                }
            ),
            "{e:?}"
        );
        assert_eq!(a, before);
    }
}

#[test]
fn negative_noise_variances_are_refused_and_leave_the_filter_unchanged() {
    let mut ekf = prior(1);
    let before = ekf.clone();
    // With P_dd = 1, R = −0.5 would still give a positive S: only the check on R catches it.
    assert_eq!(
        ekf.update(&Height, &vector![1.0], &(), &matrix![-0.5]),
        Err(Error::InvalidArgument {
            what: "measurement noise R",
            reason: "has a negative variance on its diagonal"
        })
    );
    let mut Q = SMatrix::<f64, 3, 3>::identity();
    Q[(2, 2)] = -1e-3;
    assert!(matches!(
        ekf.predict_with_q(&Crane, &vector![0.0], &0.1, &Q),
        Err(Error::InvalidArgument {
            what: "process noise Q",
            ..
        })
    ));
    assert_eq!(ekf, before);
}

#[test]
fn nan_measurement_is_refused_and_leaves_the_filter_unchanged() {
    let mut ekf = prior(1);
    let before = ekf.clone();
    let z = vector![f64::NAN];
    assert_eq!(
        ekf.update(&Height, &z, &(), &matrix![0.25]),
        Err(Error::NonFinite {
            what: "measurement z",
            index: 0
        })
    );
    assert!(matches!(
        ekf.fuse(
            &Height,
            &z,
            &(),
            &Update::with_variances(&vector![0.25]).method(Method::Sequential)
        ),
        Err(Error::NonFinite { .. })
    ));
    assert!(matches!(
        ekf.update(&Height, &vector![1.0], &(), &matrix![f64::INFINITY]),
        Err(Error::NonFinite {
            what: "measurement noise R",
            ..
        })
    ));
    assert!(matches!(
        ekf.predict(&Crane, &vector![f64::NAN], &0.1, &ProcessNoise::zeros()),
        Err(Error::NonFinite {
            what: "input u",
            ..
        })
    ));
    assert_eq!(ekf, before);
}

#[test]
fn non_positive_definite_covariances_are_refused() {
    let bad = SMatrix::from_diagonal(&vector![1.0, -1.0, 1.0]);
    assert_eq!(
        Ekf::new(vector![0.0, 0.0, 0.0], bad),
        Err(Error::NotPositiveDefinite {
            what: "initial covariance P0"
        })
    );
    assert_eq!(
        Ekf::new(
            vector![0.0, 0.0, 0.0],
            matrix![1.0, 0.5, 0.0; 0.0, 1.0, 0.0; 0.0, 0.0, 1.0]
        ),
        Err(Error::NotSymmetric {
            what: "initial covariance P0"
        })
    );
    assert_eq!(
        Ekf::new(vector![0.0, f64::NAN, 0.0], SMatrix::identity()),
        Err(Error::NonFinite {
            what: "initial state x0",
            index: 1
        })
    );

    let mut ekf = prior(2);
    let before = ekf.clone();
    // A negative R large enough to make S = H P Hᵀ + R negative: refused as a negative
    // variance before S is formed.
    let R = matrix![-(before.covariance()[(0, 0)] + 1.0)];
    assert_eq!(
        ekf.update(&Height, &vector![7.0], &(), &R),
        Err(Error::InvalidArgument {
            what: "measurement noise R",
            reason: "has a negative variance on its diagonal"
        })
    );
    assert!(matches!(
        ekf.fuse(
            &Height,
            &vector![7.0],
            &(),
            &Update::with_variances(&vector![-1.0]).method(Method::Sequential)
        ),
        Err(Error::InvalidArgument { .. })
    ));
    assert!(ekf.set_covariance(bad).is_err());
    assert_eq!(ekf, before);
}

#[test]
fn model_failures_and_missing_declarations_are_errors() {
    let mut ekf = Ekf::new(vector![0.0, 0.0, 0.0], SMatrix::identity()).unwrap();
    let before = ekf.clone();
    // At d = 0 with the point at height 0 the range has no derivative: H holds NaN.
    assert_eq!(
        ekf.update(
            &RangeSpeedHeight,
            &vector![1.0, 0.0, 0.0],
            &0.0,
            &SMatrix::identity()
        ),
        Err(Error::NumericalFailure {
            what: "measurement Jacobian H"
        })
    );
    assert!(matches!(
        ekf.update_default(&RangeSpeedHeight, &vector![1.0, 0.0, 0.0], &1.0),
        Err(Error::InvalidArgument {
            what: "measurement noise",
            ..
        })
    ));
    let random_walk = ProcessNoise {
        input_variance: vector![0.0],
        random_walk: vector![0.0, 0.0, 1e-6],
    };
    assert!(matches!(
        ekf.predict(&CraneWithoutDt, &vector![0.0], &0.1, &random_walk),
        Err(Error::InvalidArgument {
            what: "process noise",
            ..
        })
    ));
    assert!(matches!(
        ekf.predict(&Crane, &vector![0.0], &f64::NAN, &random_walk),
        Err(Error::InvalidArgument {
            what: "step length dt",
            ..
        })
    ));
    assert_eq!(ekf, before);
    // Without random walks, no step length is needed.
    ekf.predict(&CraneWithoutDt, &vector![0.0], &0.1, &ProcessNoise::zeros())
        .unwrap();
}

#[test]
fn update_default_uses_the_declared_variance() {
    let mut a = prior(4);
    let mut b = a.clone();
    let ia = a.update_default(&Height, &vector![6.0], &()).unwrap();
    let ib = b
        .update(&Height, &vector![6.0], &(), &matrix![0.25])
        .unwrap();
    assert_eq!(a, b);
    assert_eq!(ia, ib);
}

/// A process written by hand with the one required method, `transition`: every other method
/// comes from the dense defaults.
struct MinimalCrane;

impl Process<3, 1> for MinimalCrane {
    type Params = f64;
    fn transition(&self, x: &SVector<f64, 3>, u: &SVector<f64, 1>, dt: &f64) -> Transition<3, 1> {
        Crane.transition(x, u, dt)
    }
    fn step_length(&self, dt: &f64) -> Option<f64> {
        Some(*dt)
    }
}

/// A measurement written by hand with the one required method, `observe`.
struct MinimalRangeSpeedHeight;

impl Measurement<3, 3> for MinimalRangeSpeedHeight {
    type Params = f64;
    fn observe(&self, x: &SVector<f64, 3>, h: &f64) -> Observation<3, 3> {
        RangeSpeedHeight.observe(x, h)
    }
}

/// The dense defaults give what the full hand-written models give: the same predictions and
/// updates, to rounding, and the defaults' names and empty symbolic forms.
#[test]
fn one_method_models_run_on_the_dense_defaults() {
    let noise = ProcessNoise {
        input_variance: vector![0.04],
        random_walk: vector![0.0, 0.0, 1e-4],
    };
    let R = matrix![0.3, 0.0, 0.0; 0.0, 0.2, 0.05; 0.0, 0.05, 0.4];
    for seed in 0..20 {
        let (mut full, mut minimal) = (prior(seed), prior(seed));
        full.predict(&Crane, &vector![0.3], &0.1, &noise).unwrap();
        minimal
            .predict(&MinimalCrane, &vector![0.3], &0.1, &noise)
            .unwrap();
        assert_relative_eq!(full.state(), minimal.state(), max_relative = 1e-14);
        assert_relative_eq!(
            full.covariance(),
            minimal.covariance(),
            max_relative = 1e-12
        );
        let z = vector![9.0, 0.5, 8.0];
        let a = full.update(&RangeSpeedHeight, &z, &2.0, &R).unwrap();
        let b = minimal
            .update(&MinimalRangeSpeedHeight, &z, &2.0, &R)
            .unwrap();
        assert_relative_eq!(a.nis, b.nis, max_relative = 1e-12);
        assert_relative_eq!(full.state(), minimal.state(), max_relative = 1e-12);
        assert_relative_eq!(
            full.covariance(),
            minimal.covariance(),
            max_relative = 1e-10
        );
    }
    assert_eq!(<MinimalCrane as Process<3, 1>>::NAME, "process");
    assert_eq!(MinimalCrane.default_noise(), ProcessNoise::zeros());
    assert!(MinimalCrane.symbolic().jacobians.is_empty());
    assert_eq!(MinimalRangeSpeedHeight.default_variance(), None);
    assert!(MinimalRangeSpeedHeight.angles().is_empty());
    assert!(MinimalRangeSpeedHeight.symbolic().outputs.is_empty());
    // No declared variance: the declared-noise update says so.
    let mut ekf = prior(1);
    assert!(matches!(
        ekf.update_default(&MinimalRangeSpeedHeight, &vector![1.0, 2.0, 3.0], &2.0),
        Err(Error::InvalidArgument { .. })
    ));
}

/// Every named update is the kernel with one choice of values, bit for bit; the pure form
/// leaves the prior as it was and gives what the in-place filter holds after the call.
#[test]
#[allow(deprecated)] // the deprecated named updates are checked against the kernel
fn named_updates_are_the_kernel_with_one_choice_each() {
    use crate::gating::Gate;
    use crate::iterated::IteratedOptions;
    let R = matrix![0.3, 0.0, 0.0; 0.0, 0.2, 0.0; 0.0, 0.0, 0.4];
    let r = R.diagonal();
    let z = vector![9.0, 0.5, 8.0];
    for seed in 0..10 {
        let start = prior(seed);
        type Named = fn(&mut Ekf<3>) -> Innovation<3>;
        let cases: [(Update<'_, 3>, Named); 3] = [
            (Update::with_r(&R), |e| {
                e.update(
                    &RangeSpeedHeight,
                    &vector![9.0, 0.5, 8.0],
                    &2.0,
                    &matrix![0.3, 0.0, 0.0; 0.0, 0.2, 0.0; 0.0, 0.0, 0.4],
                )
                .unwrap()
            }),
            (Update::with_variances(&r).method(Method::Sequential), |e| {
                e.update_sequential(
                    &RangeSpeedHeight,
                    &vector![9.0, 0.5, 8.0],
                    &2.0,
                    &vector![0.3, 0.2, 0.4],
                )
                .unwrap()
            }),
            (
                Update::with_r(&R).method(Method::Iterated(IteratedOptions::default())),
                |e| {
                    e.update_iterated(
                        &RangeSpeedHeight,
                        &vector![9.0, 0.5, 8.0],
                        &2.0,
                        &matrix![0.3, 0.0, 0.0; 0.0, 0.2, 0.0; 0.0, 0.0, 0.4],
                        &IteratedOptions::default(),
                    )
                    .unwrap()
                    .innovation
                },
            ),
        ];
        for (update, named) in cases {
            let before = start.estimate().clone();
            let (posterior, report) =
                kernel::update(start.estimate(), &RangeSpeedHeight, &z, &2.0, &update).unwrap();
            assert_eq!(start.estimate(), &before, "the pure form changed its prior");
            let mut ekf = start.clone();
            let innovation = named(&mut ekf);
            assert_eq!(ekf.estimate(), &posterior);
            assert_eq!(innovation, report.innovation);
            assert!(report.accepted);
        }
        // The gate: a reading far off is rejected by the kernel, which returns the prior.
        let gate = Gate::new(0.99).unwrap();
        let far = vector![90.0, 0.5, 8.0];
        let update = Update::with_r(&R).gate(gate);
        let (posterior, report) =
            kernel::update(start.estimate(), &RangeSpeedHeight, &far, &2.0, &update).unwrap();
        assert!(!report.accepted);
        assert_eq!(&posterior, start.estimate());
        assert_eq!(report.threshold, Some(gate.threshold(3).unwrap()));
        assert!(report.innovation.nis > report.threshold.unwrap());
        let mut gated = start.clone();
        let outcome = gated
            .update_gated(&RangeSpeedHeight, &far, &2.0, &R, &gate)
            .unwrap();
        assert_eq!(outcome, report.into_gated());
        assert_eq!(gated, start);
        // The declared noise is `update_default`.
        let (posterior, report) = kernel::update(
            start.estimate(),
            &Height,
            &vector![7.0],
            &(),
            &Update::declared(),
        )
        .unwrap();
        let mut ekf = start.clone();
        assert_eq!(
            ekf.update_default(&Height, &vector![7.0], &()).unwrap(),
            report.innovation
        );
        assert_eq!(ekf.estimate(), &posterior);
    }
}

/// The kernel's values are checked: a sequential update refuses a full R, and the declared
/// noise of a prediction is the model's.
#[test]
fn kernel_refuses_what_a_method_cannot_do() {
    let R = matrix![0.3, 0.1, 0.0; 0.1, 0.2, 0.0; 0.0, 0.0, 0.4];
    let mut ekf = prior(3);
    let before = ekf.clone();
    let update = Update::with_r(&R).method(Method::Sequential);
    assert_eq!(
        ekf.fuse(&RangeSpeedHeight, &vector![9.0, 0.5, 8.0], &2.0, &update),
        Err(Error::InvalidArgument {
            what: "measurement noise R",
            reason: "sequential fusion needs a diagonal R",
        })
    );
    assert_eq!(ekf, before);
    // A full R that happens to be diagonal is fused sequentially, as its diagonal would be.
    let D = matrix![0.3, 0.0, 0.0; 0.0, 0.2, 0.0; 0.0, 0.0, 0.4];
    let mut a = prior(3);
    let mut b = prior(3);
    a.fuse(
        &RangeSpeedHeight,
        &vector![9.0, 0.5, 8.0],
        &2.0,
        &Update::with_r(&D).method(Method::Sequential),
    )
    .unwrap();
    b.fuse(
        &RangeSpeedHeight,
        &vector![9.0, 0.5, 8.0],
        &2.0,
        &Update::with_variances(&D.diagonal()).method(Method::Sequential),
    )
    .unwrap();
    assert_eq!(a, b);
    // QNoise::Declared is the model's declared noise.
    let (mut declared, mut given) = (prior(4), prior(4));
    declared
        .propagate(&Crane, &vector![0.1], &0.1, QNoise::Declared)
        .unwrap();
    given
        .predict(&Crane, &vector![0.1], &0.1, &Crane.default_noise())
        .unwrap();
    assert_eq!(declared, given);
}

/// A bearing-like measurement whose reading and prediction straddle ±π: with the component
/// marked as an angle the innovation is the short way round (−0.08 rad, not 6.2), and the
/// update equals the one made with the reading unwrapped by hand.
#[test]
fn angle_innovations_are_wrapped_by_the_model() {
    struct Heading;
    impl Measurement<1, 1> for Heading {
        type Params = ();
        fn observe(&self, x: &SVector<f64, 1>, _: &()) -> Observation<1, 1> {
            Observation {
                z: vector![x[0]],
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
        fn observe(&self, x: &SVector<f64, 1>, _: &()) -> Observation<1, 1> {
            Heading.observe(x, &())
        }
    }
    let pi = std::f64::consts::PI;
    let x0 = pi - 0.03;
    let z = -pi + 0.05; // the same direction as π + 0.05
    let mut wrapped = Ekf::new(vector![x0], matrix![0.01]).unwrap();
    let innovation = wrapped
        .update(&Heading, &vector![z], &(), &matrix![0.01])
        .unwrap();
    assert_relative_eq!(innovation.nu[0], 0.08, epsilon = 1e-12);
    let mut by_hand = Ekf::new(vector![x0], matrix![0.01]).unwrap();
    by_hand
        .update(&Unwrapped, &vector![z + 2.0 * pi], &(), &matrix![0.01])
        .unwrap();
    assert_relative_eq!(wrapped.state(), by_hand.state(), epsilon = 1e-12);
    assert_relative_eq!(wrapped.state()[0], pi + 0.01, epsilon = 1e-12);
    // wrap_angle itself: (−π, π], periodic.
    use crate::model::wrap_angle;
    assert_eq!(wrap_angle(pi), pi);
    assert_relative_eq!(wrap_angle(-pi), pi, epsilon = 1e-15);
    assert_relative_eq!(wrap_angle(3.0 * pi + 0.5), -pi + 0.5, epsilon = 1e-12);
    assert_relative_eq!(wrap_angle(-7.0), -7.0 + 2.0 * pi, epsilon = 1e-12);
    assert_eq!(wrap_angle(0.25), 0.25);
}

/// The observer is told of every step; the recording of an EKF run smooths to what the older
/// `Recorder` gives, bit for bit.
#[test]
#[allow(deprecated)] // the deprecated `Recorder` is checked against the observer
fn recording_observer_smooths_as_the_recorder_does() {
    use crate::smoother::{Recorder, Recording};
    let noise = ProcessNoise {
        input_variance: vector![0.04],
        random_walk: vector![0.0, 0.0, 1e-4],
    };
    let start = prior(7);
    let mut observed =
        Ekf::with_observer(*start.state(), *start.covariance(), Recording::new()).unwrap();
    let mut recorder = Recorder::new(start);
    for k in 0..40 {
        let u = vector![0.1 * (k as f64).sin()];
        observed.predict(&Crane, &u, &0.1, &noise).unwrap();
        recorder.predict(&Crane, &u, &0.1, &noise).unwrap();
        if k % 5 == 4 {
            let z = vector![7.0 + 0.01 * k as f64];
            observed.update_default(&Height, &z, &()).unwrap();
            recorder.update_default(&Height, &z, &()).unwrap();
        }
    }
    assert_eq!(observed.observer().epochs(), 41);
    assert_eq!(
        observed.observer().smooth(observed.estimate()).unwrap(),
        recorder.smooth().unwrap()
    );
    assert_eq!(
        observed.observer().filtered(observed.estimate()),
        recorder.filtered()
    );
}
