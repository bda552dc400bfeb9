//! The Rauch–Tung–Striebel smoother against outside answers: the closed-form steady state of
//! a scalar random walk, and the batch least-squares (MAP) solution of a whole constant-velocity
//! run, stacked into one linear problem and solved by `lsq::wls_full`.
#![allow(non_snake_case)]

use approx::assert_relative_eq;
use estimator_core::lsq::wls_full;
use estimator_core::nalgebra::{matrix, vector, DMatrix, DVector, Matrix2, SVector, Vector2};
use estimator_core::smoother::{Estimate, Recording};
use estimator_core::{Ekf, Kf};
use estimator_models::crane::constant_velocity;
use rand::rngs::StdRng;
use rand::SeedableRng;
use rand_distr::{Distribution, Normal};

/// Scalar random walk x_{k+1} = x_k + w, w ~ N(0, q), z_k = x_k + v, v ~ N(0, r).
///
/// Filter, in steady state: P⁻ = P⁺ + q and P⁺ = P⁻ r/(P⁻ + r) give P⁻² − q P⁻ − q r = 0, so
/// P⁻ = (q + √(q² + 4 q r))/2, K = P⁻/(P⁻ + r), P⁺ = (1 − K) P⁻.
///
/// Smoother, far from both ends: with C = P⁺ F/P⁻ = P⁺/P⁻ the variance recursion
/// P_s = P⁺ + C² (P_s − P⁻) has the fixed point P_s = (P⁺ − C² P⁻)/(1 − C²) = P⁺/(1 + C)
/// = P⁺ P⁻/(P⁺ + P⁻). The same number comes from combining two independent estimates: the
/// forward filter's (variance P⁺, data up to k) and the backward filter's prediction (by the
/// time symmetry of the random walk, variance P⁻, data after k): 1/P_s = 1/P⁺ + 1/P⁻.
#[test]
fn scalar_random_walk_steady_state_matches_closed_forms() {
    for (q, r) in [(0.1_f64, 2.0_f64), (1.0, 0.5), (0.01, 0.01)] {
        let P_prior = (q + (q * q + 4.0 * q * r).sqrt()) / 2.0;
        let K = P_prior / (P_prior + r);
        let P_post = (1.0 - K) * P_prior;
        let C = P_post / P_prior;
        let P_smooth = P_post / (1.0 + C);
        assert_relative_eq!(
            P_smooth,
            1.0 / (1.0 / P_post + 1.0 / P_prior),
            max_relative = 1e-14
        );

        let mut rng = StdRng::seed_from_u64(31);
        let w = Normal::new(0.0, q.sqrt()).unwrap();
        let v = Normal::new(0.0, r.sqrt()).unwrap();
        let n = 400;
        let mut truth = 0.0;
        let record = Recording::with_capacity(n);
        let mut run = Kf::with_observer(vector![0.0], matrix![25.0], record).unwrap();
        for _ in 0..n {
            truth += w.sample(&mut rng);
            run.predict(&matrix![1.0], &matrix![q]).unwrap();
            run.update(
                &matrix![1.0],
                &vector![truth + v.sample(&mut rng)],
                &matrix![r],
            )
            .unwrap();
        }
        let filtered = run.observer().filtered(run.estimate());
        let smoothed = run.observer().smooth(run.estimate()).unwrap();
        assert_eq!(smoothed.len(), n + 1);
        // The filter reaches its steady state ...
        assert_relative_eq!(filtered[n / 2].P[(0, 0)], P_post, max_relative = 1e-12);
        // ... the smoother its own in the interior ...
        for k in [n / 4, n / 2, 3 * n / 4] {
            assert_relative_eq!(smoothed[k].P[(0, 0)], P_smooth, max_relative = 1e-12);
        }
        // ... and at the last epoch it is the filter.
        assert_relative_eq!(smoothed[n].P[(0, 0)], P_post, max_relative = 1e-12);
        assert_eq!(smoothed[n].x, filtered[n].x);
    }
}

/// The stacked linear problem of a whole run: unknowns X = (x_0, …, x_N); equations
/// x_0 = x̂_0 (covariance P0), x_{k+1} − F x_k = 0 (covariance Q) and z_k = H x_k (covariance R)
/// for each epoch with a reading. Its weighted least-squares solution is the MAP estimate of
/// all states given all data, and its covariance's diagonal blocks are the smoothed
/// covariances.
struct Stacked {
    A: DMatrix<f64>,
    b: DVector<f64>,
    W: DMatrix<f64>,
}

impl Stacked {
    fn new(x0: Vector2<f64>, P0: Matrix2<f64>, epochs: usize) -> Self {
        let mut s = Stacked {
            A: DMatrix::zeros(0, 2 * epochs),
            b: DVector::zeros(0),
            W: DMatrix::zeros(0, 0),
        };
        let mut rows = DMatrix::zeros(2, 2 * epochs);
        rows.view_mut((0, 0), (2, 2))
            .copy_from(&Matrix2::identity());
        s.push(
            rows,
            DVector::from_column_slice(x0.as_slice()),
            P0.try_inverse().unwrap(),
        );
        s
    }

    fn push(&mut self, rows: DMatrix<f64>, rhs: DVector<f64>, weight: Matrix2<f64>) {
        self.push_block(
            rows,
            rhs,
            DMatrix::from_column_slice(2, 2, weight.as_slice()),
        );
    }

    fn push_block(&mut self, rows: DMatrix<f64>, rhs: DVector<f64>, weight: DMatrix<f64>) {
        let (m, k, n) = (self.A.nrows(), rows.nrows(), self.A.ncols());
        let mut A = DMatrix::zeros(m + k, n);
        A.view_mut((0, 0), (m, n)).copy_from(&self.A);
        A.view_mut((m, 0), (k, n)).copy_from(&rows);
        let mut b = DVector::zeros(m + k);
        b.rows_mut(0, m).copy_from(&self.b);
        b.rows_mut(m, k).copy_from(&rhs);
        let mut W = DMatrix::zeros(m + k, m + k);
        W.view_mut((0, 0), (m, m)).copy_from(&self.W);
        W.view_mut((m, m), (k, k)).copy_from(&weight);
        (self.A, self.b, self.W) = (A, b, W);
    }

    fn process(&mut self, k: usize, F: &Matrix2<f64>, Q: &Matrix2<f64>) {
        let mut rows = DMatrix::zeros(2, self.A.ncols());
        rows.view_mut((0, 2 * k), (2, 2)).copy_from(&(-F));
        rows.view_mut((0, 2 * k + 2), (2, 2))
            .copy_from(&Matrix2::identity());
        self.push(rows, DVector::zeros(2), Q.try_inverse().unwrap());
    }

    fn reading(&mut self, k: usize, z: f64, r: f64) {
        let mut rows = DMatrix::zeros(1, self.A.ncols());
        rows[(0, 2 * k)] = 1.0; // H = [1 0]
        self.push_block(
            rows,
            DVector::from_element(1, z),
            DMatrix::from_element(1, 1, 1.0 / r),
        );
    }
}

/// A constant-velocity run with gaps, its readings and its batch solution.
struct Run {
    dt: f64,
    F: Matrix2<f64>,
    Q: Matrix2<f64>,
    r: f64,
    x0: Vector2<f64>,
    P0: Matrix2<f64>,
    /// The reading at each epoch 0..=N, or none (predict-only).
    readings: Vec<Option<f64>>,
}

fn constant_velocity_run(seed: u64) -> Run {
    let (dt, qa, r): (f64, f64, f64) = (0.5, 0.04, 0.09);
    // White-noise acceleration of spectral density qa: Q = qa [dt³/3, dt²/2; dt²/2, dt], PD.
    let Q = matrix![dt * dt * dt / 3.0, dt * dt / 2.0; dt * dt / 2.0, dt] * qa;
    let F = matrix![1.0, dt; 0.0, 1.0];
    let mut rng = StdRng::seed_from_u64(seed);
    let noise = Normal::new(0.0, r.sqrt()).unwrap();
    let n = 40;
    // The truth drawn from the model itself.
    let LQ = Q.cholesky().unwrap().unpack();
    let std = Normal::new(0.0, 1.0).unwrap();
    let mut truth = vector![2.0, 0.8];
    let mut readings = Vec::new();
    for k in 0..=n {
        if k > 0 {
            truth = F * truth + LQ * vector![std.sample(&mut rng), std.sample(&mut rng)];
        }
        // A reading at epoch 0 (before any prediction), an outage over 12..18, and every
        // seventh epoch missing.
        let missing = (12..18).contains(&k) || k % 7 == 3;
        readings.push((!missing).then(|| truth[0] + noise.sample(&mut rng)));
    }
    Run {
        dt,
        F,
        Q,
        r,
        x0: vector![0.0, 0.0],
        P0: matrix![4.0, 0.5; 0.5, 1.0],
        readings,
    }
}

fn batch_solution(run: &Run) -> (DVector<f64>, DMatrix<f64>) {
    let epochs = run.readings.len();
    let mut s = Stacked::new(run.x0, run.P0, epochs);
    for (k, z) in run.readings.iter().enumerate() {
        if k > 0 {
            s.process(k - 1, &run.F, &run.Q);
        }
        if let Some(z) = z {
            s.reading(k, *z, run.r);
        }
    }
    let sol = wls_full(&s.A, &s.b, &s.W).unwrap();
    (sol.x, sol.covariance)
}

fn assert_equals_batch(smoothed: &[Estimate<2>], run: &Run) {
    let (X, cov) = batch_solution(run);
    assert_eq!(smoothed.len(), run.readings.len());
    for (k, s) in smoothed.iter().enumerate() {
        let xb = Vector2::new(X[2 * k], X[2 * k + 1]);
        let Pb = Matrix2::from_fn(|i, j| cov[(2 * k + i, 2 * k + j)]);
        assert_relative_eq!(s.x, xb, epsilon = 1e-10, max_relative = 1e-9);
        assert_relative_eq!(s.P, Pb, epsilon = 1e-12, max_relative = 1e-9);
    }
}

/// The linear KF run smoothed by RTS equals the batch MAP solution at every epoch, in mean and
/// covariance, through an outage and scattered predict-only epochs.
#[test]
fn kf_smoothing_equals_batch_map_solution() {
    for seed in [1, 2, 3] {
        let run = constant_velocity_run(seed);
        let H = matrix![1.0, 0.0];
        let mut rec = Kf::with_observer(run.x0, run.P0, Recording::new()).unwrap();
        for (k, z) in run.readings.iter().enumerate() {
            if k > 0 {
                rec.predict(&run.F, &run.Q).unwrap();
            }
            if let Some(z) = z {
                rec.update(&H, &vector![*z], &matrix![run.r]).unwrap();
            }
        }
        let smoothed = rec.observer().smooth(rec.estimate()).unwrap();
        assert_equals_batch(&smoothed, &run);
        // Smoothing never loses information: P_{k|N} ≤ P_{k|k} (the difference is PSD).
        for (s, f) in smoothed.iter().zip(rec.observer().filtered(rec.estimate())) {
            let gap = f.P - s.P;
            assert!(gap.symmetric_eigenvalues().min() > -1e-12);
        }
    }
}

/// The same run through the `#[model]`-generated constant-velocity crane (d' = d + v dt) in an
/// EKF: for a linear model the extended RTS smoother is the RTS smoother, so it too equals the
/// batch solution.
#[test]
fn ekf_smoothing_of_a_linear_model_equals_batch_map_solution() {
    let run = constant_velocity_run(4);
    let step = constant_velocity::StepParams { dt: run.dt };
    let none = SVector::<f64, 0>::zeros();
    let mut rec = Ekf::with_observer(run.x0, run.P0, Recording::new()).unwrap();
    let mut plain = Ekf::new(run.x0, run.P0).unwrap();
    for (k, z) in run.readings.iter().enumerate() {
        if k > 0 {
            rec.predict_with_q(&constant_velocity::Step, &none, &step, &run.Q)
                .unwrap();
            plain
                .predict_with_q(&constant_velocity::Step, &none, &step, &run.Q)
                .unwrap();
        }
        if let Some(z) = z {
            let R = matrix![run.r];
            let a = rec
                .update(&constant_velocity::Range, &vector![*z], &(), &R)
                .unwrap();
            let b = plain
                .update(&constant_velocity::Range, &vector![*z], &(), &R)
                .unwrap();
            assert_eq!(a, b);
        }
    }
    // Recording does not change the filter.
    assert_eq!(rec.estimate(), plain.estimate());
    assert_equals_batch(&rec.observer().smooth(rec.estimate()).unwrap(), &run);
}
