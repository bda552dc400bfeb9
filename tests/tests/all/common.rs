//! Shared helpers of the integration tests: matrix comparison, the checks of a generated model
//! against the user's own functions (the Jacobians by the runtime's `check::jacobian`), and the
//! symbolic listing that the insta snapshots hold.
#![allow(dead_code, non_snake_case)]

use estimator_core::check::{self, CheckOptions, Which};
use estimator_core::nalgebra::{SMatrix, SVector};
use estimator_core::symbolic::SymbolicFunction;
use estimator_core::{Measurement, Process};
use proptest::test_runner::{Config, RngSeed};
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};

/// Assert |a − b| ≤ atol + rtol·|b| entrywise, naming the first bad entry.
pub fn assert_close<const R: usize, const C: usize>(
    a: &SMatrix<f64, R, C>,
    b: &SMatrix<f64, R, C>,
    atol: f64,
    rtol: f64,
    what: &str,
) {
    for i in 0..R {
        for j in 0..C {
            let (x, y) = (a[(i, j)], b[(i, j)]);
            assert!(
                (x - y).abs() <= atol + rtol * y.abs(),
                "{what}: entry ({i}, {j}) is {x}, expected {y}"
            );
        }
    }
}

/// A seeded generator.
pub fn rng(seed: u64) -> StdRng {
    StdRng::seed_from_u64(seed)
}

/// A vector with entries uniform in [lo, hi].
pub fn uniform<const N: usize>(rng: &mut StdRng, lo: f64, hi: f64) -> SVector<f64, N> {
    SVector::<f64, N>::from_fn(|_, _| rng.gen_range(lo..=hi))
}

/// A random symmetric positive definite matrix: A Aᵀ + I/10.
pub fn spd<const N: usize>(rng: &mut StdRng) -> SMatrix<f64, N, N> {
    let A = SMatrix::<f64, N, N>::from_fn(|_, _| rng.gen_range(-1.0..=1.0));
    A * A.transpose() + SMatrix::<f64, N, N>::identity() * 0.1
}

/// A proptest configuration with a fixed seed and `cases` cases.
pub fn proptest_config(cases: u32) -> Config {
    Config {
        cases,
        rng_seed: RngSeed::Fixed(0x5eed),
        failure_persistence: None,
        ..Config::default()
    }
}

/// The generated process against the user's function `user` (on flattened vectors).
pub fn check_process<P: Process<NX, NU>, const NX: usize, const NU: usize>(
    model: &P,
    user: impl Fn(&SVector<f64, NX>, &SVector<f64, NU>) -> SVector<f64, NX>,
    x: &SVector<f64, NX>,
    u: &SVector<f64, NU>,
    params: &P::Params,
    seed: u64,
) {
    let t = model.transition(x, u, params);
    let expect = user(x, u);
    assert_close(&model.value(x, u, params), &expect, 1e-12, 1e-12, "value");
    assert_close(&t.x, &expect, 1e-12, 1e-12, "transition value");
    // F and G against central differences of the user's function, by the runtime's self-check
    // (|error| ≤ 10⁻⁶ + 10⁻⁶·|numerical|), its entries named by the model's symbolic form.
    let opts = CheckOptions::default().with_names(model.symbolic());
    let F = check::jacobian(Which::F, &t.F, |x| user(x, u), x, &opts).unwrap();
    let G = check::jacobian(Which::G, &t.G, |u| user(x, u), u, &opts).unwrap();
    let report = F.merge(G);
    assert!(report.is_ok(), "{}: {report}", P::NAME);
    // Structured products against dense ones.
    let mut r = rng(seed);
    let P = spd::<NX>(&mut r);
    let dense = t.F * P * t.F.transpose();
    assert_close(
        &model.propagate_covariance(&t.F, &P),
        &dense,
        1e-12,
        1e-12,
        "F P Fᵀ",
    );
    let var = uniform::<NU>(&mut r, 0.0, 2.0);
    let dense = t.G * SMatrix::<f64, NU, NU>::from_diagonal(&var) * t.G.transpose();
    assert_close(
        &model.input_noise_covariance(&t.G, &var),
        &dense,
        1e-12,
        1e-12,
        "G Σ Gᵀ",
    );
}

/// The generated measurement against the user's function.
pub fn check_measurement<M: Measurement<NX, NZ>, const NX: usize, const NZ: usize>(
    model: &M,
    user: impl Fn(&SVector<f64, NX>) -> SVector<f64, NZ>,
    x: &SVector<f64, NX>,
    params: &M::Params,
    seed: u64,
) {
    let o = model.observe(x, params);
    assert_close(&model.value(x, params), &user(x), 1e-12, 1e-12, "value");
    assert_close(&o.z, &user(x), 1e-12, 1e-12, "observe value");
    let opts = CheckOptions::default().with_names(model.symbolic());
    let report = check::jacobian(Which::H, &o.H, &user, x, &opts).unwrap();
    assert!(report.is_ok(), "{}: {report}", M::NAME);
    let mut r = rng(seed);
    let P = spd::<NX>(&mut r);
    let M = SMatrix::<f64, NX, 4>::from_fn(|i, j| P[(i, j % NX)] - 0.3 * j as f64);
    assert_close(&model.h_mul(&o.H, &M), &(o.H * M), 1e-12, 1e-12, "H M");
    let Mt = M.transpose();
    assert_close(
        &model.mul_ht(&Mt, &o.H),
        &(Mt * o.H.transpose()),
        1e-12,
        1e-12,
        "M Hᵀ",
    );
}

/// The symbolic listing of a model's functions as a person reviews it: the value, the structure
/// and each nonzero entry in infix, then the matrices in LaTeX.
pub fn listing(functions: &[&SymbolicFunction]) -> String {
    let mut s = String::new();
    for f in functions {
        s.push_str(&f.to_string());
        for j in f.jacobians {
            s.push_str(&format!("{} in LaTeX:\n{}\n", j.name, j.to_latex()));
        }
        s.push('\n');
    }
    s
}

/// The Monte Carlo consistency check of the navigation models' tests: the averaged NEES and the
/// NIS inside their 95 % χ² bounds at ≥ 90 % of the epochs, and their time averages inside
/// their bounds (printed, then asserted).
pub fn assert_nees_and_nis_consistent<const NX: usize>(
    records: &[estimator_core::monte_carlo::RunRecord<NX>],
) {
    let agg = estimator_core::monte_carlo::aggregate(records).unwrap();
    let nees = agg.nees.summary(0.95).unwrap();
    let bound = agg.nees_time_average_bounds(0.95).unwrap();
    println!(
        "ANEES {:.2} in {:?}, inside at {:.3}",
        nees.time_average, bound, nees.fraction_inside
    );
    let nis = agg.nis.as_ref().unwrap().summary(0.95).unwrap();
    println!(
        "NIS {:.3} in {:?}, inside at {:.3}",
        nis.time_average, nis.time_average_bounds, nis.fraction_inside
    );
    assert!(
        nees.fraction_inside >= 0.9,
        "NEES inside {:.3}",
        nees.fraction_inside
    );
    assert!(
        bound.contains(nees.time_average),
        "ANEES {} not in {:?}",
        nees.time_average,
        bound
    );
    assert!(
        nis.fraction_inside >= 0.9,
        "NIS inside {:.3}",
        nis.fraction_inside
    );
    assert!(
        nis.time_average_inside(),
        "NIS {} not in {:?}",
        nis.time_average,
        nis.time_average_bounds
    );
}

/// A random rotation matrix (a rotation vector uniform in [−3, 3]³).
pub fn random_rotation(r: &mut StdRng) -> estimator_core::nalgebra::Matrix3<f64> {
    let axis: estimator_core::nalgebra::Vector3<f64> = uniform(r, -3.0, 3.0);
    estimator_core::nalgebra::UnitQuaternion::from_scaled_axis(axis)
        .to_rotation_matrix()
        .into_inner()
}

/// Random nominal parameters of the strapdown error step for the finite-difference property
/// tests, as the `StepParams` of any model that shares the strapdown process (strapdown,
/// lever_arm, lever_arm::tight): latitude within ±1.3 rad, height −100 to 5000 m, speed up to
/// 30 m/s, specific force up to 20 m/s², each Earth-rate / transport / Coriolis switch on
/// with probability 0.7.
#[macro_export]
macro_rules! random_strapdown_params {
    ($($ty:ident)::+, $r:expr) => {{
        let r: &mut rand::rngs::StdRng = $r;
        let lat = rand::Rng::gen_range(r, -1.3..1.3);
        let h = rand::Rng::gen_range(r, -100.0..5000.0);
        let (rm, rn) = estimator_models::strapdown::radii(lat);
        let flag = |r: &mut rand::rngs::StdRng| if rand::Rng::gen_bool(r, 0.7) { 1.0 } else { 0.0 };
        $($ty)::+ {
            dt: rand::Rng::gen_range(r, 0.001..0.1),
            n: estimator_models::strapdown::error_state::StepNominal {
            lat,
            h,
            rm,
            rn,
            v: $crate::common::uniform(r, -30.0, 30.0),
            c: $crate::common::random_rotation(r),
            f: $crate::common::uniform::<3>(r, -20.0, 20.0),
            earth: flag(r),
            transport: flag(r),
            coriolis: flag(r),
            phi_a: rand::Rng::gen_range(r, 0.9..1.0),
            phi_g: rand::Rng::gen_range(r, 0.9..1.0),
            },
        }
    }};
}
