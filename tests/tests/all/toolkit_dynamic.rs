//! The faer path against independent answers: batch least squares equal to the nalgebra
//! `lsq::wls` (SVD) on seeded random problems, the dynamic filter equal to the fixed-size `Kf`
//! and to the `Ekf` on a generated model, and a 200-state cooperative-positioning run (50
//! vehicles, inter-vehicle ranges, a few position fixes) that is consistent: errors inside 3σ for
//! the Gaussian fraction, NEES and the summed NIS inside their χ² intervals.
#![allow(non_snake_case)]

use approx::assert_relative_eq;
use estimator_core::dynamic::faer::{Col, Mat, MatRef};
use estimator_core::dynamic::{
    col_from_nalgebra, col_to_nalgebra, dyn_wls, mat_from_nalgebra, mat_to_nalgebra, DynEkf,
    DynObservation, DynTransition,
};
use estimator_core::nalgebra::{
    matrix, DMatrix, DVector, Matrix1, Matrix2, Matrix4, SMatrix, SVector, Vector1, Vector4,
};
use estimator_core::noise::van_loan;
use estimator_core::{chi2, lsq, model, Ekf, Error, Kf};
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};
use rand_distr::{Distribution, Normal, StandardNormal};

fn normal(rng: &mut StdRng) -> f64 {
    StandardNormal.sample(rng)
}

/// Entry-wise relative comparison of two nalgebra matrices, with an absolute floor scaled to
/// the largest entry (off-diagonal covariances can be near zero).
fn assert_close(a: &DMatrix<f64>, b: &DMatrix<f64>, rtol: f64) {
    assert_eq!(a.shape(), b.shape());
    let scale = b.amax();
    for (x, y) in a.iter().zip(b.iter()) {
        assert_relative_eq!(*x, *y, max_relative = rtol, epsilon = rtol * scale);
    }
}

fn check_wls_against_nalgebra(A: DMatrix<f64>, b: DVector<f64>, w: DVector<f64>, rtol: f64) {
    let reference = lsq::wls(&A, &b, &w).unwrap();
    let sol = dyn_wls(
        mat_from_nalgebra(&A).as_ref(),
        col_from_nalgebra(&b).as_ref(),
        col_from_nalgebra(&w).as_ref(),
    )
    .unwrap();
    assert_eq!(sol.dof, reference.dof);
    assert_close(
        &DMatrix::from_column_slice(A.ncols(), 1, col_to_nalgebra(sol.x.as_ref()).as_slice()),
        &DMatrix::from_column_slice(A.ncols(), 1, reference.x.as_slice()),
        rtol,
    );
    assert_close(
        &mat_to_nalgebra(sol.covariance.as_ref()),
        &reference.covariance,
        rtol,
    );
    assert_close(
        &DMatrix::from_column_slice(
            A.nrows(),
            1,
            col_to_nalgebra(sol.residuals.as_ref()).as_slice(),
        ),
        &DMatrix::from_column_slice(A.nrows(), 1, reference.residuals.as_slice()),
        rtol,
    );
    assert_relative_eq!(sol.chi2, reference.chi2, max_relative = rtol);
}

#[test]
fn batch_wls_equals_nalgebra_wls_on_a_random_problem() {
    let mut rng = StdRng::seed_from_u64(31);
    let (m, n) = (120, 12);
    let A = DMatrix::from_fn(m, n, |_, _| normal(&mut rng));
    let x_true = DVector::from_fn(n, |_, _| 10.0 * normal(&mut rng));
    let sigma = DVector::from_fn(m, |_, _| rng.gen_range(0.1..2.0));
    let b = &A * &x_true + DVector::from_fn(m, |i, _| sigma[i] * normal(&mut rng));
    let w = sigma.map(|s| 1.0 / (s * s));
    check_wls_against_nalgebra(A, b, w, 1e-10);
}

/// Columns of very different scales (a polynomial fit in t ∈ [0, 100]): the pivoted QR reorders
/// the columns, and the covariance has to be mapped back.
#[test]
fn batch_wls_equals_nalgebra_wls_with_pivoting() {
    let mut rng = StdRng::seed_from_u64(7);
    let m = 60;
    let t: Vec<f64> = (0..m).map(|i| 100.0 * i as f64 / m as f64).collect();
    let A = DMatrix::from_fn(m, 4, |i, j| t[i].powi(j as i32));
    let b = DVector::from_fn(m, |i, _| {
        1.0 - 0.5 * t[i] + 0.01 * t[i] * t[i] + 1e-4 * t[i].powi(3) + 0.2 * normal(&mut rng)
    });
    let w = DVector::from_fn(m, |_, _| rng.gen_range(1.0..25.0));
    check_wls_against_nalgebra(A, b, w, 1e-8);
}

/// Two-dimensional constant velocity, state (px, py, vx, vy), Q from Van Loan.
fn planar_cv(dt: f64, q: f64) -> (Matrix4<f64>, Matrix4<f64>) {
    let d = van_loan(
        &matrix![0.0, 1.0; 0.0, 0.0],
        &matrix![0.0; 1.0],
        &matrix![q],
        dt,
    )
    .unwrap();
    let mut F = Matrix4::identity();
    let mut Q = Matrix4::zeros();
    for axis in 0..2 {
        let (p, v) = (axis, axis + 2);
        F[(p, v)] = d.Phi[(0, 1)];
        Q[(p, p)] = d.Qd[(0, 0)];
        Q[(p, v)] = d.Qd[(0, 1)];
        Q[(v, p)] = d.Qd[(1, 0)];
        Q[(v, v)] = d.Qd[(1, 1)];
    }
    (F, Q)
}

fn fmat<const R: usize, const C: usize>(M: &SMatrix<f64, R, C>) -> Mat<f64> {
    mat_from_nalgebra(M)
}

fn assert_mat_eq<const R: usize, const C: usize>(
    a: MatRef<'_, f64>,
    b: &SMatrix<f64, R, C>,
    rtol: f64,
) {
    assert_close(
        &mat_to_nalgebra(a),
        &DMatrix::from_fn(R, C, |i, j| b[(i, j)]),
        rtol,
    );
}

#[test]
fn dynamic_filter_equals_fixed_size_kf() {
    let (dt, q) = (0.5, 0.2);
    let (F, Q) = planar_cv(dt, q);
    let H = matrix![1.0, 0.0, 0.0, 0.0; 0.0, 1.0, 0.0, 0.0];
    let R = matrix![0.25, 0.05; 0.05, 0.16];
    let x0 = Vector4::new(1.0, -2.0, 0.0, 0.0);
    let P0 = Matrix4::from_diagonal(&Vector4::new(10.0, 10.0, 4.0, 4.0));
    let mut kf = Kf::new(x0, P0).unwrap();
    let mut dynkf = DynEkf::new(col_from_nalgebra(&x0), fmat(&P0)).unwrap();
    let (Ff, Qf, Hf, Rf) = (fmat(&F), fmat(&Q), fmat(&H), fmat(&R));

    let mut rng = StdRng::seed_from_u64(5);
    let mut truth = Vector4::new(0.0, 0.0, 1.5, -0.5);
    for k in 0..100 {
        truth = F * truth;
        kf.predict(&F, &Q).unwrap();
        dynkf.predict(Ff.as_ref(), Qf.as_ref()).unwrap();
        // Every third step has no measurement.
        if k % 3 == 2 {
            continue;
        }
        let z = H * truth + Vector2::new(0.5 * normal(&mut rng), 0.4 * normal(&mut rng));
        let a = kf.update(&H, &z, &R).unwrap();
        let b = dynkf
            .update(Hf.as_ref(), col_from_nalgebra(&z).as_ref(), Rf.as_ref())
            .unwrap();
        assert_mat_eq(b.nu.as_mat(), &a.nu, 1e-12);
        assert_mat_eq(b.S.as_ref(), &a.S, 1e-12);
        assert_relative_eq!(b.nis, a.nis, max_relative = 1e-11);
        assert_mat_eq(dynkf.state().as_mat(), kf.state(), 1e-12);
        assert_mat_eq(dynkf.covariance().as_ref(), kf.covariance(), 1e-12);
    }
}

use estimator_core::nalgebra::Vector2;

#[model]
#[allow(dead_code)]
mod planar {
    /// Position and velocity in the plane.
    pub struct State {
        pub px: f64,
        pub py: f64,
        pub vx: f64,
        pub vy: f64,
    }

    #[process]
    pub fn step(x: &State, dt: f64) -> State {
        State {
            px: x.px + x.vx * dt,
            py: x.py + x.vy * dt,
            vx: x.vx,
            vy: x.vy,
        }
    }

    /// The range to a beacon at (bx, by).
    #[measurement]
    pub fn range(x: &State, bx: f64, by: f64) -> f64 {
        ((x.px - bx).powi(2) + (x.py - by).powi(2)).sqrt()
    }
}

/// The extended path: closures giving f(x), F and h(x), H against the `Ekf` running the
/// generated model, one range at a time to alternating beacons.
#[test]
fn dynamic_filter_equals_fixed_size_ekf_on_a_generated_model() {
    use estimator_core::{Measurement, Process};
    let (dt, q) = (1.0, 0.05);
    let (_, Q) = planar_cv(dt, q);
    let beacons = [(0.0, 100.0), (100.0, 0.0), (-50.0, -80.0)];
    let R = Matrix1::new(0.09);
    let x0 = Vector4::new(5.0, 5.0, 0.0, 0.0);
    let P0 = Matrix4::from_diagonal(&Vector4::new(25.0, 25.0, 4.0, 4.0));
    let mut ekf = Ekf::new(x0, P0).unwrap();
    let mut dynekf = DynEkf::new(col_from_nalgebra(&x0), fmat(&P0)).unwrap();
    let (Qf, Rf) = (fmat(&Q), fmat(&R));
    let params = planar::StepParams { dt };
    let u = SVector::<f64, 0>::zeros();

    let mut rng = StdRng::seed_from_u64(11);
    let mut truth = Vector4::new(0.0, 0.0, 1.0, 0.5);
    for k in 0..80 {
        truth = planar::Step.value(&truth, &u, &params);
        ekf.predict_with_q(&planar::Step, &u, &params, &Q).unwrap();
        dynekf
            .predict_with(
                |x| {
                    let x = col_to_nalgebra(x);
                    let t = planar::Step.transition(
                        &Vector4::from_column_slice(x.as_slice()),
                        &u,
                        &params,
                    );
                    DynTransition {
                        x: col_from_nalgebra(&t.x),
                        F: fmat(&t.F),
                    }
                },
                Qf.as_ref(),
            )
            .unwrap();

        let (bx, by) = beacons[k % beacons.len()];
        let rp = planar::RangeParams { bx, by };
        let z = planar::Range.value(&truth, &rp) + Vector1::new(0.3 * normal(&mut rng));
        let a = ekf.update(&planar::Range, &z, &rp, &R).unwrap();
        let b = dynekf
            .update_with(
                col_from_nalgebra(&z).as_ref(),
                |x| {
                    let x = Vector4::from_column_slice(col_to_nalgebra(x).as_slice());
                    let o = planar::Range.observe(&x, &rp);
                    DynObservation {
                        z: col_from_nalgebra(&o.z),
                        H: fmat(&o.H),
                    }
                },
                Rf.as_ref(),
            )
            .unwrap();
        assert_relative_eq!(b.nu[0], a.nu[0], max_relative = 1e-10, epsilon = 1e-12);
        assert_relative_eq!(b.nis, a.nis, max_relative = 1e-10, epsilon = 1e-14);
        assert_mat_eq(dynekf.state().as_mat(), ekf.state(), 1e-11);
        assert_mat_eq(dynekf.covariance().as_ref(), ekf.covariance(), 1e-11);
    }
    // It also tracks the truth.
    for i in 0..4 {
        let e = ekf.state()[i] - truth[i];
        assert!(
            e.abs() < 4.0 * ekf.standard_deviations()[i],
            "component {i}: error {e}"
        );
    }
}

/// Cooperative positioning: 50 vehicles on a jittered 10 × 5 grid (spacing 100 m), each
/// (px, py, vx, vy) with white acceleration noise, 200 states in all. Each step, every vehicle
/// ranges to its right, lower and lower-right neighbours (σ = 0.5 m) and five vehicles get a
/// position fix (σ = 1 m); all measurements of a step form one update of about 130 rows.
#[test]
fn two_hundred_states_cooperative_positioning_is_consistent() {
    let (cols, rows) = (10usize, 5usize);
    let nv = cols * rows;
    let n = 4 * nv;
    let (dt, q, sigma_range, sigma_fix) = (1.0, 0.01, 0.5, 1.0);
    let (steps, burn_in) = (60, 20);
    // Vehicle i has states 4i..4i+4 = (px, py, vx, vy).
    let px = |i: usize| 4 * i;
    let py = |i: usize| 4 * i + 1;

    // The discrete model, built directly as faer matrices: block diagonal F and Q.
    let d = van_loan(
        &matrix![0.0, 1.0; 0.0, 0.0],
        &matrix![0.0; 1.0],
        &matrix![q],
        dt,
    )
    .unwrap();
    let L = d.Qd.cholesky().unwrap().l();
    let mut F = Mat::<f64>::identity(n, n);
    let mut Q = Mat::<f64>::zeros(n, n);
    for i in 0..nv {
        for axis in 0..2 {
            let (p, v) = (4 * i + axis, 4 * i + 2 + axis);
            F[(p, v)] = d.Phi[(0, 1)];
            Q[(p, p)] = d.Qd[(0, 0)];
            Q[(p, v)] = d.Qd[(0, 1)];
            Q[(v, p)] = d.Qd[(1, 0)];
            Q[(v, v)] = d.Qd[(1, 1)];
        }
    }

    let mut pairs = Vec::new();
    for r in 0..rows {
        for c in 0..cols {
            let i = r * cols + c;
            if c + 1 < cols {
                pairs.push((i, i + 1));
            }
            if r + 1 < rows {
                pairs.push((i, i + cols));
            }
            if c + 1 < cols && r + 1 < rows {
                pairs.push((i, i + cols + 1));
            }
        }
    }
    let fixed = [0, cols - 1, nv - cols, nv - 1, 2 * cols + cols / 2];
    let m = pairs.len() + 2 * fixed.len();

    let mut rng = StdRng::seed_from_u64(2024);
    let prior_sigma = [3.0, 3.0, 0.5, 0.5];
    let mut truth = Col::<f64>::zeros(n);
    for i in 0..nv {
        let (r, c) = (i / cols, i % cols);
        truth[px(i)] = 100.0 * c as f64 + rng.gen_range(-20.0..20.0);
        truth[py(i)] = 100.0 * r as f64 + rng.gen_range(-20.0..20.0);
        truth[4 * i + 2] = 1.0 + 0.2 * normal(&mut rng);
        truth[4 * i + 3] = -0.5 + 0.2 * normal(&mut rng);
    }
    let x0 = Col::<f64>::from_fn(n, |k| truth[k] + prior_sigma[k % 4] * normal(&mut rng));
    let P0 = Mat::<f64>::from_fn(n, n, |a, b| {
        if a == b {
            prior_sigma[a % 4] * prior_sigma[a % 4]
        } else {
            0.0
        }
    });
    let mut ekf = DynEkf::new(x0, P0).unwrap();
    let R = Mat::<f64>::from_fn(m, m, |a, b| match (a == b, a < pairs.len()) {
        (false, _) => 0.0,
        (true, true) => sigma_range * sigma_range,
        (true, false) => sigma_fix * sigma_fix,
    });

    let (mut inside, mut total) = (0usize, 0usize);
    let (mut nis_sum, mut nis_dof) = (0.0, 0usize);
    for step in 0..steps {
        // Truth: x ← Φ x + w, w ~ N(0, Q_d) per vehicle and axis.
        truth = &F * &truth;
        for i in 0..nv {
            for axis in 0..2 {
                let w = L * Vector2::new(normal(&mut rng), normal(&mut rng));
                truth[4 * i + axis] += w[0];
                truth[4 * i + 2 + axis] += w[1];
            }
        }
        ekf.predict(F.as_ref(), Q.as_ref()).unwrap();

        // Measurements, and h(x⁻), H at the prior, built row by row.
        let x = ekf.state().clone();
        let mut z = Col::<f64>::zeros(m);
        let mut hx = Col::<f64>::zeros(m);
        let mut H = Mat::<f64>::zeros(m, n);
        for (row, &(i, j)) in pairs.iter().enumerate() {
            let dist = |s: &Col<f64>| (s[px(i)] - s[px(j)]).hypot(s[py(i)] - s[py(j)]);
            z[row] = dist(&truth) + sigma_range * normal(&mut rng);
            let r = dist(&x);
            hx[row] = r;
            let (ux, uy) = ((x[px(i)] - x[px(j)]) / r, (x[py(i)] - x[py(j)]) / r);
            H[(row, px(i))] = ux;
            H[(row, py(i))] = uy;
            H[(row, px(j))] = -ux;
            H[(row, py(j))] = -uy;
        }
        for (f, &i) in fixed.iter().enumerate() {
            for (axis, k) in [px(i), py(i)].into_iter().enumerate() {
                let row = pairs.len() + 2 * f + axis;
                z[row] = truth[k] + sigma_fix * normal(&mut rng);
                hx[row] = x[k];
                H[(row, k)] = 1.0;
            }
        }
        let innovation = ekf
            .update_linearised(z.as_ref(), hx.as_ref(), H.as_ref(), R.as_ref())
            .unwrap();
        assert_eq!(innovation.nu.nrows(), m);

        if step >= burn_in {
            nis_sum += innovation.nis;
            nis_dof += m;
            let sd = ekf.standard_deviations();
            for k in 0..n {
                total += 1;
                if (ekf.state()[k] - truth[k]).abs() <= 3.0 * sd[k] {
                    inside += 1;
                }
            }
        }
    }

    // A Gaussian error is within 3σ with probability 0.9973.
    let fraction = inside as f64 / total as f64;
    assert!(fraction >= 0.99, "{inside} of {total} errors within 3σ");

    // NEES at the last step: χ²(200), inside its central 99.9 % interval.
    let e = Col::<f64>::from_fn(n, |k| ekf.state()[k] - truth[k]);
    let llt = ekf
        .covariance()
        .llt(estimator_core::dynamic::faer::Side::Lower)
        .unwrap();
    let nees = {
        use estimator_core::dynamic::faer::linalg::solvers::Solve;
        e.transpose() * llt.solve(&e)
    };
    let (lo, hi) = chi2::interval(n, 0.999).unwrap();
    assert!(lo < nees && nees < hi, "NEES {nees} outside ({lo}, {hi})");

    // Innovations of a consistent filter are white, so the NIS of the steps after the burn-in
    // add up to a χ² with Σ m degrees of freedom.
    let (lo, hi) = chi2::interval(nis_dof, 0.999).unwrap();
    assert!(
        lo < nis_sum && nis_sum < hi,
        "summed NIS {nis_sum} outside ({lo}, {hi}) for {nis_dof} dof"
    );

    // Cooperation helps: a vehicle without a fix is located to better than its prior.
    let sd = ekf.standard_deviations();
    assert!(sd[px(cols + 3)] < 1.0 && sd[py(cols + 3)] < 1.0);
}

#[test]
fn dimension_mismatch_is_reported_and_leaves_the_filter_unchanged() {
    let n = 300;
    let mut ekf = DynEkf::new(Col::zeros(n), Mat::<f64>::identity(n, n)).unwrap();
    let before = ekf.clone();
    assert_eq!(
        ekf.predict(
            Mat::<f64>::identity(n, n).as_ref(),
            Mat::<f64>::zeros(n - 1, n - 1).as_ref()
        ),
        Err(Error::DimensionMismatch {
            what: "process noise Q",
            expected: n,
            found: n - 1
        })
    );
    let H = Mat::<f64>::zeros(3, n + 1);
    assert_eq!(
        ekf.update(
            H.as_ref(),
            Col::<f64>::zeros(3).as_ref(),
            Mat::<f64>::identity(3, 3).as_ref()
        ),
        Err(Error::DimensionMismatch {
            what: "measurement matrix H",
            expected: n,
            found: n + 1
        })
    );
    assert_eq!(
        ekf.update_linearised(
            Col::<f64>::zeros(3).as_ref(),
            Col::<f64>::zeros(2).as_ref(),
            Mat::<f64>::zeros(3, n).as_ref(),
            Mat::<f64>::identity(3, 3).as_ref()
        ),
        Err(Error::DimensionMismatch {
            what: "predicted measurement h(x)",
            expected: 3,
            found: 2
        })
    );
    assert_eq!(ekf, before);
}

/// The nalgebra conversions are exact both ways.
#[test]
fn conversions_round_trip() {
    let mut rng = StdRng::seed_from_u64(1);
    let normal = Normal::new(0.0, 3.0).unwrap();
    let A = DMatrix::from_fn(7, 5, |_, _| normal.sample(&mut rng));
    assert_eq!(mat_to_nalgebra(mat_from_nalgebra(&A).as_ref()), A);
    let v = DVector::from_fn(9, |_, _| normal.sample(&mut rng));
    assert_eq!(col_to_nalgebra(col_from_nalgebra(&v).as_ref()), v);
    let M = mat_from_nalgebra(&Matrix2::new(1.0, 2.0, 3.0, 4.0));
    assert_eq!(M[(0, 1)], 2.0);
}
