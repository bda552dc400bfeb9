use super::*;
use faer::{col, mat};

fn filter() -> DynEkf {
    DynEkf::new(col![0.0, 1.0], mat![[2.0, 0.5], [0.5, 1.0]]).unwrap()
}

#[test]
fn construction_checks() {
    assert_eq!(
        DynEkf::new(col![0.0, 0.0], mat![[1.0, 2.0], [2.0, 1.0]]),
        Err(Error::NotPositiveDefinite {
            what: "initial covariance P0"
        })
    );
    assert_eq!(
        DynEkf::new(col![0.0, 0.0, 0.0], mat![[1.0, 0.0], [0.0, 1.0]]),
        Err(Error::DimensionMismatch {
            what: "initial covariance P0",
            expected: 3,
            found: 2
        })
    );
    assert_eq!(
        DynEkf::new(col![0.0, f64::NAN], mat![[1.0, 0.0], [0.0, 1.0]]),
        Err(Error::NonFinite {
            what: "initial state x0",
            index: 1
        })
    );
    assert_eq!(
        DynEkf::new(col![0.0, 0.0], mat![[1.0, 0.1], [0.0, 1.0]]),
        Err(Error::NotSymmetric {
            what: "initial covariance P0"
        })
    );
}

#[test]
fn errors_leave_the_filter_unchanged() {
    let mut kf = filter();
    let before = kf.clone();
    let H = mat![[1.0, 0.0]];
    let R = mat![[1.0]];
    assert_eq!(
        kf.update(H.as_ref(), col![1.0, 2.0].as_ref(), R.as_ref()),
        Err(Error::DimensionMismatch {
            what: "measurement matrix H",
            expected: 2,
            found: 1
        })
    );
    assert_eq!(
        kf.update(H.as_ref(), col![f64::NAN].as_ref(), R.as_ref()),
        Err(Error::NonFinite {
            what: "measurement z",
            index: 0
        })
    );
    // A negative variance is refused as the fixed-size filters refuse it (the one check of
    // both); an S that is not positive definite is refused at the Cholesky factorisation.
    assert_eq!(
        kf.update(H.as_ref(), col![1.0].as_ref(), mat![[-5.0]].as_ref()),
        Err(Error::InvalidArgument {
            what: "measurement noise R",
            reason: "has a negative variance on its diagonal"
        })
    );
    assert_eq!(
        kf.update(
            mat![[0.0, 0.0]].as_ref(),
            col![1.0].as_ref(),
            mat![[0.0]].as_ref()
        ),
        Err(Error::NotPositiveDefinite {
            what: "innovation covariance S"
        })
    );
    assert_eq!(
        kf.update(
            H.as_ref(),
            col![1.0].as_ref(),
            mat![[1.0, 0.0], [0.0, 1.0]].as_ref()
        ),
        Err(Error::DimensionMismatch {
            what: "measurement noise R",
            expected: 1,
            found: 2
        })
    );
    let F = mat![[1.0, 1.0], [0.0, 1.0]];
    assert_eq!(
        kf.predict(F.as_ref(), mat![[1.0, 0.1], [0.0, 1.0]].as_ref()),
        Err(Error::NotSymmetric {
            what: "process noise Q"
        })
    );
    assert_eq!(
        kf.predict(
            mat![[1e300, 0.0], [0.0, 1.0]].as_ref(),
            Mat::zeros(2, 2).as_ref()
        ),
        Err(Error::NumericalFailure {
            what: "predicted covariance"
        })
    );
    assert_eq!(
        kf.predict_with(
            |x| DynTransition {
                x: x.to_owned(),
                F: Mat::identity(3, 3)
            },
            Mat::zeros(2, 2).as_ref()
        ),
        Err(Error::DimensionMismatch {
            what: "process Jacobian F",
            expected: 2,
            found: 3
        })
    );
    assert_eq!(
        kf.update_with(
            col![1.0].as_ref(),
            |_| DynObservation {
                z: col![f64::INFINITY],
                H: mat![[1.0, 0.0]]
            },
            R.as_ref()
        ),
        Err(Error::NumericalFailure {
            what: "predicted measurement h(x)"
        })
    );
    assert!(kf.set_state(col![1.0]).is_err());
    assert!(kf.set_covariance(mat![[1.0, 0.0], [0.0, 0.0]]).is_err());
    assert_eq!(kf, before);
}

#[test]
fn wls_refuses_rank_deficient_and_bad_input() {
    let A = mat![[1.0, 2.0], [2.0, 4.0], [3.0, 6.0]];
    let b = col![1.0, 2.0, 3.0];
    let w = col![1.0, 1.0, 1.0];
    assert_eq!(
        dyn_wls(A.as_ref(), b.as_ref(), w.as_ref()),
        Err(Error::Underdetermined {
            equations: 1,
            unknowns: 2
        })
    );
    let A = mat![[1.0, 0.0], [0.0, 1.0], [1.0, 1.0]];
    assert!(matches!(
        dyn_wls(A.as_ref(), b.as_ref(), col![1.0, 0.0, 1.0].as_ref()),
        Err(Error::InvalidArgument { .. })
    ));
    assert!(matches!(
        dyn_wls(A.as_ref(), col![1.0, 2.0].as_ref(), w.as_ref()),
        Err(Error::DimensionMismatch { .. })
    ));
    assert!(matches!(
        dyn_wls(
            A.transpose(),
            col![1.0, 2.0].as_ref(),
            col![1.0, 1.0].as_ref()
        ),
        Err(Error::Underdetermined {
            equations: 2,
            unknowns: 3
        })
    ));
}

// ---------------------------------------------------------------------------------------------
// The dynamic filter against the fixed-size one: the same model, data, estimates and errors

mod against_the_fixed_filter {
    use super::*;
    use crate::model::{Measurement, Observation, Process, Transition};
    use crate::smoother::Recording;
    use crate::{Ekf, Estimate, Gate, IteratedOptions, Kf, Ukf, Update};
    use nalgebra::{matrix, vector, SMatrix, SVector};
    use rand::rngs::StdRng;
    use rand::SeedableRng;
    use rand_distr::{Distribution, Normal};

    const G_L: f64 = 9.81;

    /// A pendulum with a biased torque input: x = (θ, ω, b), θ' = θ + ω dt,
    /// ω' = ω + (u − b − (g/l) sin θ) dt, b' = b. The parameter is dt.
    struct Pendulum;

    impl Process<3, 1> for Pendulum {
        type Params = f64;
        fn transition(
            &self,
            x: &SVector<f64, 3>,
            u: &SVector<f64, 1>,
            dt: &f64,
        ) -> Transition<3, 1> {
            Transition {
                x: vector![
                    x[0] + x[1] * dt,
                    x[1] + (u[0] - x[2] - G_L * x[0].sin()) * dt,
                    x[2]
                ],
                F: matrix![1.0, *dt, 0.0; -G_L * x[0].cos() * dt, 1.0, -dt; 0.0, 0.0, 1.0],
                G: matrix![0.0; *dt; 0.0],
            }
        }
        fn step_length(&self, dt: &f64) -> Option<f64> {
            Some(*dt)
        }
    }

    /// The distance from the bob (at angle θ on a unit rod) to a camera at (2, −1), and a rate
    /// gyro reading ω + b.
    struct Camera;

    impl Measurement<3, 2> for Camera {
        type Params = ();
        fn observe(&self, x: &SVector<f64, 3>, _: &()) -> Observation<3, 2> {
            let (dx, dy) = (x[0].sin() - 2.0, -x[0].cos() + 1.0);
            let rho = dx.hypot(dy);
            let drho = (dx * x[0].cos() + dy * x[0].sin()) / rho;
            Observation {
                z: vector![rho, x[1] + x[2]],
                H: matrix![drho, 0.0, 0.0; 0.0, 1.0, 1.0],
            }
        }
    }

    fn sv<const N: usize>(x: ColRef<'_, f64>) -> SVector<f64, N> {
        SVector::from_fn(|i, _| x[i])
    }

    /// The fixed-size model as the dynamic filter's closures.
    fn transition(u: f64, dt: f64) -> impl FnOnce(ColRef<'_, f64>) -> DynTransition {
        move |x| {
            let t = Pendulum.transition(&sv(x), &vector![u], &dt);
            DynTransition {
                x: col_from_nalgebra(&t.x),
                F: mat_from_nalgebra(&t.F),
            }
        }
    }

    fn camera(x: ColRef<'_, f64>) -> DynObservation {
        let o = Camera.observe(&sv(x), &());
        DynObservation {
            z: col_from_nalgebra(&o.z),
            H: mat_from_nalgebra(&o.H),
        }
    }

    /// The largest entry-wise difference of a faer matrix from a nalgebra one, relative to
    /// max(1, |entry|).
    fn difference<const R: usize, const C: usize>(
        dynamic: MatRef<'_, f64>,
        fixed: &SMatrix<f64, R, C>,
    ) -> f64 {
        assert_eq!(dynamic.shape(), (R, C));
        (0..C)
            .flat_map(|j| (0..R).map(move |i| (i, j)))
            .map(|(i, j)| (dynamic[(i, j)] - fixed[(i, j)]).abs() / fixed[(i, j)].abs().max(1.0))
            .fold(0.0, f64::max)
    }

    /// The estimates agree to `TOL`, relative: the two libraries sum the same products in
    /// other orders (faer's kernels, nalgebra's unrolled ones), so they differ by rounding
    /// alone, which over these runs stays below 1e-15 (measured: 9.7e-16 at worst); 1e-12
    /// leaves room for other machines' kernels, while a slip in the arithmetic (a missing
    /// term, a wrong transpose, a different linearisation point) is larger by orders of
    /// magnitude.
    const TOL: f64 = 1e-12;

    fn assert_same(dynamic: &DynEstimate, fixed: &Estimate<3>, what: &str) {
        let dx = difference(dynamic.x.as_mat(), &fixed.x);
        let dP = difference(dynamic.P.as_ref(), &fixed.P);
        assert!(
            dx <= TOL && dP <= TOL,
            "{what}: x differs by {dx:e}, P by {dP:e}"
        );
    }

    /// A seeded run of the pendulum: the inputs and the readings of each epoch (none at every
    /// third one, a predict-only epoch).
    fn simulate(seed: u64, epochs: usize) -> Vec<(f64, Option<SVector<f64, 2>>)> {
        let mut rng = StdRng::seed_from_u64(seed);
        let (noise, reading) = (
            Normal::new(0.0, 0.05).unwrap(),
            Normal::new(0.0, 0.02).unwrap(),
        );
        let mut truth = vector![0.6, 0.0, 0.1];
        (0..epochs)
            .map(|k| {
                let u = (0.3 * k as f64).sin();
                truth = Pendulum.transition(&truth, &vector![u], &DT).x;
                truth[1] += noise.sample(&mut rng) * DT.sqrt();
                let z = Camera.observe(&truth, &()).z
                    + vector![reading.sample(&mut rng), reading.sample(&mut rng)];
                (u, (k % 3 != 2).then_some(z))
            })
            .collect()
    }

    const DT: f64 = 0.05;

    fn prior() -> (SVector<f64, 3>, SMatrix<f64, 3, 3>) {
        (
            vector![0.4, 0.2, 0.0],
            matrix![0.2, 0.01, 0.0; 0.01, 0.3, 0.0; 0.0, 0.0, 0.04],
        )
    }

    /// Q = G diag(q_u) Gᵀ + diag(q_b) dt, given to both filters as a full matrix.
    fn process_noise() -> SMatrix<f64, 3, 3> {
        let G = vector![0.0, DT, 0.0];
        G * G.transpose() * 0.05 + SMatrix::from_diagonal(&vector![0.0, 0.0, 1e-4 * DT])
    }

    /// The update of epoch k: each method of the kernel in turn, one of them gated tightly
    /// enough that it rejects some readings.
    fn choice(k: usize) -> Method {
        match k % 4 {
            0 | 3 => Method::Joseph,
            1 => Method::Sequential,
            _ => Method::Iterated(IteratedOptions::default()),
        }
    }

    fn gate(k: usize) -> Option<Gate> {
        (k % 4 == 3).then(|| Gate::new(0.5).unwrap())
    }

    /// A `DynEkf` and an `Ekf` fed the same nonlinear model and the same seeded data — every
    /// update method, a gate, predict-only epochs — hold the same x and P after every step, to
    /// rounding, and report the same updates.
    #[test]
    fn dyn_ekf_equals_ekf_on_the_same_model_and_data() {
        let (x0, P0) = prior();
        let (Q, r) = (process_noise(), vector![0.02 * 0.02, 0.02 * 0.02]);
        let R = SMatrix::from_diagonal(&r);
        let (Qd, Rd, rd) = (
            mat_from_nalgebra(&Q),
            mat_from_nalgebra(&R),
            col_from_nalgebra(&r),
        );
        let mut ekf = Ekf::new(x0, P0).unwrap();
        let mut dynekf = DynEkf::new(col_from_nalgebra(&x0), mat_from_nalgebra(&P0)).unwrap();
        assert_same(dynekf.estimate(), ekf.estimate(), "the prior");
        let (mut rejected, mut iterated) = (0, 0);
        for (k, (u, z)) in simulate(7, 120).into_iter().enumerate() {
            ekf.predict_with_q(&Pendulum, &vector![u], &DT, &Q).unwrap();
            dynekf.predict_with(transition(u, DT), Qd.as_ref()).unwrap();
            assert_same(dynekf.estimate(), ekf.estimate(), "a prediction");
            let Some(z) = z else { continue };
            let (fixed, dynamic) = match choice(k) {
                Method::Sequential => (
                    Update::with_variances(&r),
                    DynUpdate::with_variances(rd.as_ref()),
                ),
                _ => (Update::with_r(&R), DynUpdate::with_r(Rd.as_ref())),
            };
            let (mut fixed, mut dynamic) = (fixed.method(choice(k)), dynamic.method(choice(k)));
            if let Some(g) = gate(k) {
                (fixed, dynamic) = (fixed.gate(g), dynamic.gate(g));
            }
            let a = ekf.fuse(&Camera, &z, &(), &fixed).unwrap();
            let b = dynekf
                .fuse(col_from_nalgebra(&z).as_ref(), camera, &dynamic)
                .unwrap();
            assert_same(dynekf.estimate(), ekf.estimate(), "an update");
            assert_eq!(
                (a.accepted, a.threshold, a.iterations, a.converged),
                (b.accepted, b.threshold, b.iterations, b.converged)
            );
            assert!((a.innovation.nis - b.innovation.nis).abs() <= TOL * a.innovation.nis.max(1.0));
            assert!(difference(b.innovation.S.as_ref(), &a.innovation.S) <= TOL);
            rejected += usize::from(!a.accepted);
            if let Method::Iterated(_) = choice(k) {
                assert!(a.iterations > 1, "the iterated update did not iterate");
                iterated += 1;
            }
        }
        // The run exercised what it claims to: the gate rejected some readings, and the
        // iterated update ran (20 times, 3 to 5 linearisations each).
        assert!(rejected > 0, "the gate rejected nothing");
        assert_eq!(iterated, 20);
    }

    /// The recorded `DynEkf` run, smoothed by the RTS machinery, equals the fixed-size smoother
    /// of the same run: the filtered and the smoothed estimates of every epoch, to rounding.
    #[test]
    fn recorded_dyn_run_smooths_as_the_fixed_smoother() {
        let (x0, P0) = prior();
        let (Q, R) = (process_noise(), matrix![4e-4, 0.0; 0.0, 4e-4]);
        let (Qd, Rd) = (mat_from_nalgebra(&Q), mat_from_nalgebra(&R));
        let mut ekf = Ekf::with_observer(x0, P0, Recording::new()).unwrap();
        let mut dynekf = DynEkf::with_observer(
            col_from_nalgebra(&x0),
            mat_from_nalgebra(&P0),
            DynRecording::new(),
        )
        .unwrap();
        let data = simulate(11, 90);
        for (u, z) in &data {
            ekf.predict_with_q(&Pendulum, &vector![*u], &DT, &Q)
                .unwrap();
            dynekf
                .predict_with(transition(*u, DT), Qd.as_ref())
                .unwrap();
            if let Some(z) = z {
                ekf.update(&Camera, z, &(), &R).unwrap();
                dynekf
                    .update_with(col_from_nalgebra(z).as_ref(), camera, Rd.as_ref())
                    .unwrap();
            }
        }
        let (fixed, dynamic) = (ekf.observer(), dynekf.observer());
        assert_eq!(dynamic.epochs(), data.len() + 1);
        assert_eq!(dynamic.epochs(), fixed.epochs());
        let filtered = fixed.filtered(ekf.estimate());
        let smoothed = fixed.smooth(ekf.estimate()).unwrap();
        let dyn_filtered = dynamic.filtered(dynekf.estimate());
        let dyn_smoothed = dynamic.smooth(dynekf.estimate()).unwrap();
        assert_eq!(dyn_smoothed.len(), smoothed.len());
        for k in 0..smoothed.len() {
            assert_same(&dyn_filtered[k], &filtered[k], "a filtered epoch");
            assert_same(&dyn_smoothed[k], &smoothed[k], "a smoothed epoch");
        }
        // The smoother revised the run: the first epoch's bias is learned from all of it.
        assert!(smoothed[0].P[(2, 2)] < 0.5 * filtered[0].P[(2, 2)]);
    }

    /// The checks of an estimate are one function: every filter, of fixed or dynamic size,
    /// refuses the same bad initial estimate, covariance and noise with the same error.
    #[test]
    fn invalid_inputs_are_refused_with_the_same_errors() {
        let x0 = vector![0.0, 1.0, 2.0];
        let good = matrix![2.0, 0.1, 0.0; 0.1, 1.0, 0.0; 0.0, 0.0, 1.0];
        let mut nan = good;
        nan[(1, 2)] = f64::NAN;
        let cases = [
            (
                matrix![1.0, 2.0, 0.0; 2.0, 1.0, 0.0; 0.0, 0.0, 1.0],
                Error::NotPositiveDefinite {
                    what: "initial covariance P0",
                },
            ),
            (
                matrix![1.0, 0.1, 0.0; 0.0, 1.0, 0.0; 0.0, 0.0, 1.0],
                Error::NotSymmetric {
                    what: "initial covariance P0",
                },
            ),
            (
                nan,
                Error::NonFinite {
                    what: "initial covariance P0",
                    index: 7,
                },
            ),
        ];
        for (P0, expected) in cases {
            let Pd = mat_from_nalgebra(&P0);
            let xd = col_from_nalgebra(&x0);
            assert_eq!(Estimate::new(x0, P0), Err(expected.clone()));
            assert_eq!(Ekf::new(x0, P0), Err(expected.clone()));
            assert_eq!(Kf::new(x0, P0), Err(expected.clone()));
            assert_eq!(Ukf::new(x0, P0).unwrap_err(), expected);
            assert_eq!(
                DynEstimate::new(xd.clone(), Pd.clone()),
                Err(expected.clone())
            );
            assert_eq!(DynEkf::new(xd, Pd.clone()), Err(expected.clone()));
            // Replacing the covariance is the same check under another name.
            let (mut ekf, mut dynekf) = (
                Ekf::new(x0, good).unwrap(),
                DynEkf::new(col_from_nalgebra(&x0), mat_from_nalgebra(&good)).unwrap(),
            );
            let (a, b) = (ekf.set_covariance(P0), dynekf.set_covariance(Pd));
            assert_eq!(a, b);
            assert!(matches!(
                a,
                Err(Error::NotPositiveDefinite {
                    what: "covariance P"
                } | Error::NotSymmetric {
                    what: "covariance P"
                } | Error::NonFinite {
                    what: "covariance P",
                    ..
                })
            ));
        }
        let bad_x0 = vector![0.0, f64::INFINITY, 2.0];
        assert_eq!(
            DynEkf::new(col_from_nalgebra(&bad_x0), mat_from_nalgebra(&good)),
            Err(Error::NonFinite {
                what: "initial state x0",
                index: 1
            })
        );
        assert_eq!(
            Ekf::new(bad_x0, good),
            DynEkf::new(col_from_nalgebra(&bad_x0), mat_from_nalgebra(&good))
                .map(|_| unreachable!())
        );

        // The noise and method checks of the updates and predictions are shared too.
        let mut kf = Kf::new(x0, good).unwrap();
        let mut ekf = Ekf::new(x0, good).unwrap();
        let mut dynekf = DynEkf::new(col_from_nalgebra(&x0), mat_from_nalgebra(&good)).unwrap();
        let H = matrix![1.0, 0.0, 0.0; 0.0, 1.0, 0.0];
        let z = vector![0.1, 0.9];
        let negative = matrix![-1.0, 0.0; 0.0, 1.0];
        assert_eq!(
            kf.update(&H, &z, &negative).unwrap_err(),
            dynekf
                .update(
                    mat_from_nalgebra(&H).as_ref(),
                    col_from_nalgebra(&z).as_ref(),
                    mat_from_nalgebra(&negative).as_ref()
                )
                .unwrap_err()
        );
        let asymmetric = matrix![1.0, 0.5, 0.0; 0.0, 1.0, 0.0; 0.0, 0.0, 1.0];
        let F = SMatrix::<f64, 3, 3>::identity();
        assert_eq!(
            kf.predict(&F, &asymmetric).unwrap_err(),
            dynekf
                .predict(
                    mat_from_nalgebra(&F).as_ref(),
                    mat_from_nalgebra(&asymmetric).as_ref()
                )
                .unwrap_err()
        );
        let correlated = matrix![1.0, 0.5; 0.5, 1.0];
        let bad_options = IteratedOptions {
            max_iter: 0,
            ..IteratedOptions::default()
        };
        let zc = z + vector![0.0, 0.0];
        for (fixed, dynamic) in [
            (
                Update::with_r(&correlated).method(Method::Sequential),
                DynUpdate::with_r(mat_from_nalgebra(&correlated).as_ref())
                    .method(Method::Sequential),
            ),
            (
                Update::with_r(&correlated).method(Method::Iterated(bad_options)),
                DynUpdate::with_r(mat_from_nalgebra(&correlated).as_ref())
                    .method(Method::Iterated(bad_options)),
            ),
        ] {
            let position = |x: ColRef<'_, f64>| DynObservation {
                z: col![x[0], x[1]],
                H: mat_from_nalgebra(&H),
            };
            let a = ekf.fuse(&Linear(H), &zc, &(), &fixed).unwrap_err();
            let b = dynekf
                .fuse(col_from_nalgebra(&zc).as_ref(), position, &dynamic)
                .unwrap_err();
            assert_eq!(a, b);
            assert!(matches!(a, Error::InvalidArgument { .. }));
        }
        assert_eq!(
            dynekf.estimate(),
            &DynEstimate::new(col_from_nalgebra(&x0), mat_from_nalgebra(&good)).unwrap()
        );
    }

    /// z = H x with a given H, as a measurement model.
    struct Linear(SMatrix<f64, 2, 3>);

    impl Measurement<3, 2> for Linear {
        type Params = ();
        fn observe(&self, x: &SVector<f64, 3>, _: &()) -> Observation<3, 2> {
            Observation {
                z: self.0 * x,
                H: self.0,
            }
        }
    }

    /// The observer is told of every successful prediction and accepted update, and of
    /// nothing else: a failed step and a rejected reading leave the filter and its record as
    /// they were.
    #[test]
    fn the_observer_sees_only_what_the_filter_keeps() {
        #[derive(Debug, Default, PartialEq)]
        struct Count {
            predicted: usize,
            updated: usize,
        }
        impl DynObserver for Count {
            fn predicted(&mut self, _: &DynEstimate, _: &DynEstimate, cross_t: Option<&Mat<f64>>) {
                assert!(cross_t.is_none(), "CROSS is not set");
                self.predicted += 1;
            }
            fn updated(&mut self, prior: &DynEstimate, posterior: &DynEstimate) {
                assert!(posterior.P[(0, 0)] < prior.P[(0, 0)]);
                self.updated += 1;
            }
        }
        let mut ekf = DynEkf::with_observer(
            col![0.0, 1.0],
            mat![[2.0, 0.5], [0.5, 1.0]],
            Count::default(),
        )
        .unwrap();
        let (F, Q) = (mat![[1.0, 0.1], [0.0, 1.0]], mat![[0.01, 0.0], [0.0, 0.01]]);
        ekf.predict(F.as_ref(), Q.as_ref()).unwrap();
        assert!(ekf
            .predict(F.as_ref(), mat![[f64::NAN, 0.0], [0.0, 1.0]].as_ref())
            .is_err());
        let R = mat![[0.1]];
        let h = |x: ColRef<'_, f64>| DynObservation {
            z: col![x[0]],
            H: mat![[1.0, 0.0]],
        };
        let gated = DynUpdate::with_r(R.as_ref()).gate(Gate::new(0.9).unwrap());
        let before = ekf.estimate().clone();
        let far = ekf.fuse(col![100.0].as_ref(), h, &gated).unwrap();
        assert!(!far.accepted);
        assert_eq!(ekf.estimate(), &before);
        let near = ekf.fuse(col![0.2].as_ref(), h, &gated).unwrap();
        assert!(near.accepted);
        assert_eq!(
            ekf.observer(),
            &Count {
                predicted: 1,
                updated: 1
            }
        );
        // A failed prediction records nothing in a `DynRecording` either.
        let mut run = DynEkf::with_observer(col![1.0], mat![[1.0]], DynRecording::new()).unwrap();
        run.predict(mat![[1.0]].as_ref(), mat![[0.5]].as_ref())
            .unwrap();
        let before = run.clone();
        assert!(run
            .predict(mat![[f64::NAN]].as_ref(), mat![[0.5]].as_ref())
            .is_err());
        assert_eq!(run, before);
        assert_eq!(run.observer().epochs(), 2);
    }
}
