//! Cooperative positioning, centralized (issue 4 §3): the small models against finite
//! differences and as reviewed snapshots, the joint assembly against a finite-difference
//! Jacobian of the stacked measurement function, and the course's claims on simulated networks —
//! ranges position the vehicles without GNSS, cooperation shrinks the uncertainty, with no GNSS
//! and no anchors only the relative geometry is recovered, and the filter scales to fifty
//! vehicles and stays consistent.
#![allow(non_snake_case)]

use crate::common;

use common::{check_measurement, check_process, listing, proptest_config as config, rng};
use estimator_core::dynamic::faer::linalg::solvers::Solve;
use estimator_core::dynamic::faer::{Col, Mat, Side};
use estimator_core::monte_carlo::MonteCarlo;
use estimator_core::nalgebra::{DMatrix, Matrix2, SVector, Vector1, Vector2};
use estimator_core::{chi2, consistency, Error};
use estimator_models::coop::{
    joint_measurement, joint_observation, joint_process, pair, simulate, vehicle, Centralized,
    Noise, Reading, SimConfig, Simulation, VEHICLE_DIM,
};
use proptest::prelude::*;
use rand::{Rng, SeedableRng};

// ---------------------------------------------------------------------------------------------
// Helpers

/// The largest standard deviation of a 2 × 2 covariance (its major semi-axis).
fn major_sigma(C: &Matrix2<f64>) -> f64 {
    C.symmetric_eigenvalues().max().sqrt()
}

/// The true position of vehicle i in a joint state.
fn true_position(x: &Col<f64>, i: usize) -> Vector2<f64> {
    Vector2::new(x[VEHICLE_DIM * i], x[VEHICLE_DIM * i + 1])
}

/// NEES (x̂ − x)ᵀ P⁻¹ (x̂ − x) of the joint state.
fn joint_nees(filter: &Centralized, truth: &Col<f64>) -> f64 {
    let e = filter.ekf().state() - truth;
    let llt = filter.ekf().covariance().llt(Side::Lower).unwrap();
    let y = llt.solve(&e);
    e.transpose() * &y
}

/// What a run of the centralized filter over a simulation leaves: the position σ of every
/// vehicle and the error-inside-3σ count at every epoch, the NIS of every epoch with its
/// degrees of freedom, and the filter at the end.
struct Run {
    /// sigma[k][i]: major position σ of vehicle i after epoch k.
    sigma: Vec<Vec<f64>>,
    /// outside[i]: number of (epoch, axis) errors of vehicle i beyond 3σ of that axis.
    outside: Vec<usize>,
    /// (NIS, number of measurements) of each epoch with readings.
    nis: Vec<(f64, usize)>,
    filter: Centralized,
}

/// The first epochs are the EKF's linearisation transient: the ranges (25–50 m) are linearised
/// about a prior 3 m off, whose curvature error σ²/2d ≈ 0.1–0.2 m is as large as the 0.1 m range
/// noise, so the first innovations are larger than S says (NIS/m of 4–7 at the first epoch, back
/// to 1 within about ten). The consistency checks start after them.
const TRANSIENT: usize = 10;

impl Run {
    /// The NIS summed over the epochs after the transient, with its χ² 99 % interval.
    fn summed_nis(&self) -> (f64, usize, (f64, f64)) {
        let (nis, dof) = self.nis[TRANSIENT..]
            .iter()
            .fold((0.0, 0), |(s, d), &(nis, m)| (s + nis, d + m));
        (nis, dof, chi2::interval(dof, 0.99).unwrap())
    }
}

fn run(sim: &Simulation) -> Run {
    let mut filter = sim.filter().unwrap();
    let N = filter.vehicles();
    let (mut sigma, mut outside, mut nis) = (Vec::new(), vec![0; N], Vec::new());
    for epoch in &sim.epochs {
        filter.predict(sim.dt).unwrap();
        if let Some(innovation) = filter.update(&epoch.readings).unwrap() {
            nis.push((innovation.nis, innovation.nu.nrows()));
        }
        sigma.push(
            (0..N)
                .map(|i| major_sigma(&filter.position_covariance(i)))
                .collect(),
        );
        for (i, count) in outside.iter_mut().enumerate() {
            let e = filter.position(i) - true_position(&epoch.truth, i);
            let C = filter.position_covariance(i);
            *count += (0..2)
                .filter(|&a| e[a].abs() > 3.0 * C[(a, a)].sqrt())
                .count();
        }
    }
    Run {
        sigma,
        outside,
        nis,
        filter,
    }
}

/// The network of the first tests: nine vehicles on a 3 × 3 grid 25 m apart, moving east at
/// 5 m/s, GNSS on the four corners only, ranges within 50 m (each vehicle hears its grid
/// neighbours and diagonals, and some at two spacings), 90 s at 1 Hz.
fn nine_vehicles() -> SimConfig {
    SimConfig {
        steps: 90,
        ..SimConfig::default()
    }
}

const CORNERS: [usize; 4] = [0, 2, 6, 8];
const WITHOUT_GNSS: [usize; 5] = [1, 3, 4, 5, 7];

// ---------------------------------------------------------------------------------------------
// (1) and (2): ranges position the vehicles without GNSS; cooperation shrinks the uncertainty

#[test]
fn ranges_position_the_vehicles_without_gnss() {
    let cfg = nine_vehicles();
    assert_eq!(cfg.gnss, CORNERS);
    let sim = simulate(&cfg, &mut rng(1)).unwrap();
    let r = run(&sim);
    let (mid, last) = (cfg.steps / 2 - 1, cfg.steps - 1);
    let epochs = cfg.steps;
    for &i in &WITHOUT_GNSS {
        let (s_mid, s_end) = (r.sigma[mid][i], r.sigma[last][i]);
        // Positioned: from a 3 m prior to well under the GNSS σ of 1.5 m, and staying there.
        assert!(s_end < 1.0, "vehicle {i}: σ {s_end:.3} m at the end");
        let peak = r.sigma[mid..].iter().map(|s| s[i]).fold(0.0, f64::max);
        assert!(
            peak < 1.0,
            "vehicle {i}: σ reaches {peak:.3} m in the second half"
        );
        assert!(
            s_end < 1.25 * s_mid,
            "vehicle {i}: σ {s_mid:.3} → {s_end:.3} m, still growing"
        );
        // The errors inside 3σ: at the end, and at (nearly) every epoch — a consistent filter
        // is outside on 0.27 % of the axis-epochs.
        let e = r.filter.position(i) - true_position(&sim.epochs[last].truth, i);
        let C = r.filter.position_covariance(i);
        for a in 0..2 {
            assert!(
                e[a].abs() < 3.0 * C[(a, a)].sqrt(),
                "vehicle {i}, axis {a}: error {:.3} m, σ {:.3} m",
                e[a],
                C[(a, a)].sqrt()
            );
        }
        let fraction = r.outside[i] as f64 / (2 * epochs) as f64;
        assert!(
            fraction <= 0.01,
            "vehicle {i}: {:.1} % outside 3σ",
            100.0 * fraction
        );
    }
    // The NIS summed over the run is χ²(Σ m) for a consistent filter (the innovations are
    // white).
    let (nis, dof, (lo, hi)) = r.summed_nis();
    assert!(
        (lo..=hi).contains(&nis),
        "summed NIS {nis:.1}, χ²({dof}) 99 % interval [{lo:.1}, {hi:.1}]"
    );
}

#[test]
fn cooperation_shrinks_the_uncertainty() {
    let cfg = nine_vehicles();
    let with = simulate(&cfg, &mut rng(1)).unwrap();
    let without = with.retain(|r| !r.is_inter_vehicle());
    assert!(with
        .epochs
        .iter()
        .all(|e| e.readings.iter().any(Reading::is_inter_vehicle)));
    let (a, b) = (run(&with), run(&without));
    let (mid, last) = (cfg.steps / 2 - 1, cfg.steps - 1);
    // Without ranges, a vehicle without GNSS only predicts: its covariance is exactly that of a
    // constant-velocity model propagated from the prior, growing without bound.
    let dt = cfg.dt;
    let F = Matrix2::new(1.0, dt, 0.0, 1.0);
    let g = Vector2::new(0.5 * dt * dt, dt);
    let mut C = Matrix2::new(
        cfg.initial_position_std.powi(2),
        0.0,
        0.0,
        cfg.initial_velocity_std.powi(2),
    );
    let mut predicted = Vec::new();
    for _ in 0..cfg.steps {
        C = F * C * F.transpose() + g * g.transpose() * cfg.noise.accel_std.powi(2);
        predicted.push(C[(0, 0)].sqrt());
    }
    for &i in &WITHOUT_GNSS {
        for (k, s) in b.sigma.iter().enumerate() {
            assert!(
                (s[i] - predicted[k]).abs() <= 1e-9 * predicted[k],
                "vehicle {i} without ranges, epoch {k}: σ {} vs predicted {}",
                s[i],
                predicted[k]
            );
        }
        assert!(b.sigma.windows(2).all(|w| w[1][i] > w[0][i]));
        // With ranges it is bounded (as the test above shows), and an order of magnitude
        // smaller already at the middle of the run.
        for k in [mid, last] {
            assert!(
                a.sigma[k][i] < b.sigma[k][i] / 10.0,
                "vehicle {i}, epoch {k}: σ {:.3} m with ranges, {:.1} m without",
                a.sigma[k][i],
                b.sigma[k][i]
            );
        }
    }
    // The equipped vehicles gain too: their neighbours' GNSS reaches them through the ranges.
    for &i in &CORNERS {
        let mean = |r: &Run| r.sigma[mid..].iter().map(|s| s[i]).sum::<f64>();
        assert!(
            mean(&a) < 0.9 * mean(&b),
            "vehicle {i}: σ with ranges {:.3} m, without {:.3} m (second-half means)",
            mean(&a) / (last - mid + 1) as f64,
            mean(&b) / (last - mid + 1) as f64
        );
    }
}

// ---------------------------------------------------------------------------------------------
// (3): with no GNSS and no anchors only the relative geometry is recovered

/// The position block (2N × 2N) of the joint covariance, as nalgebra.
fn position_block(filter: &Centralized) -> DMatrix<f64> {
    let P = filter.ekf().covariance();
    let N = filter.vehicles();
    DMatrix::from_fn(2 * N, 2 * N, |r, c| {
        P[(VEHICLE_DIM * (r / 2) + r % 2, VEHICLE_DIM * (c / 2) + c % 2)]
    })
}

/// An orthonormal basis (2N × 3) of the rigid motions of the estimated formation: the two
/// translations and the rotation about its centroid.
fn rigid_basis(filter: &Centralized) -> DMatrix<f64> {
    let N = filter.vehicles();
    let centroid = (0..N).map(|i| filter.position(i)).sum::<Vector2<f64>>() / N as f64;
    let mut B = DMatrix::<f64>::zeros(2 * N, 3);
    for i in 0..N {
        let d = filter.position(i) - centroid;
        B[(2 * i, 0)] = 1.0;
        B[(2 * i + 1, 1)] = 1.0;
        B[(2 * i, 2)] = -d.y;
        B[(2 * i + 1, 2)] = d.x;
    }
    // The rotation column is orthogonal to the translations (the centroid is removed).
    for j in 0..3 {
        let norm = B.column(j).norm();
        B.column_mut(j).unscale_mut(norm);
    }
    B
}

#[test]
fn without_gnss_only_the_relative_geometry_is_recovered() {
    let cfg = SimConfig {
        gnss: vec![],
        steps: 90,
        ..SimConfig::default()
    };
    let N = cfg.vehicles;
    let sim = simulate(&cfg, &mut rng(3)).unwrap();
    assert!(sim
        .epochs
        .iter()
        .all(|e| e.readings.iter().all(Reading::is_inter_vehicle)));
    let mut filter = sim.filter().unwrap();

    // The mean position is not observed at all: the ranges' Jacobians are blind to a common
    // translation (H T = 0 exactly), and the prior and process noise are the same for every
    // vehicle, so the mean stays uncorrelated with what the ranges see and its covariance evolves
    // as predictions alone would — a constant-velocity model with P0/N and Q/N, per axis.
    let (dt, q) = (cfg.dt, cfg.noise.accel_std.powi(2) / N as f64);
    let F = Matrix2::new(1.0, dt, 0.0, 1.0);
    let g = Vector2::new(0.5 * dt * dt, dt);
    let mut mean = Matrix2::new(
        cfg.initial_position_std.powi(2),
        0.0,
        0.0,
        cfg.initial_velocity_std.powi(2),
    ) / N as f64;
    let (mut sigma_mean, mut sigma_rotation) = (Vec::new(), Vec::new());
    for epoch in &sim.epochs {
        filter.predict(sim.dt).unwrap();
        filter.update(&epoch.readings).unwrap();
        mean = F * mean * F.transpose() + g * g.transpose() * q;
        let C = filter.mean_position_covariance();
        for (a, b) in [(0, 0), (1, 1)] {
            assert!(
                (C[(a, b)] - mean[(0, 0)]).abs() <= 1e-6 * mean[(0, 0)],
                "mean position variance {} vs closed form {}",
                C[(a, b)],
                mean[(0, 0)]
            );
        }
        assert!(C[(0, 1)].abs() <= 1e-6 * mean[(0, 0)]);
        sigma_mean.push(C[(0, 0)].sqrt());
        // The rotation about the centroid, in radians: a rotation by θ moves the formation by
        // θ ρ r̂, with r̂ the unit rotation mode and ρ² = Σ |p_i − p̄|², so σ_θ = √(r̂ᵀ P r̂) / ρ.
        let B = rigid_basis(&filter);
        let r = B.column(2);
        let centroid = (0..N).map(|i| filter.position(i)).sum::<Vector2<f64>>() / N as f64;
        let rho = (0..N)
            .map(|i| (filter.position(i) - centroid).norm_squared())
            .sum::<f64>()
            .sqrt();
        sigma_rotation.push((r.transpose() * position_block(&filter) * r)[(0, 0)].sqrt() / rho);
    }
    let (mid, last) = (cfg.steps / 3 - 1, cfg.steps - 1);
    // The absolute position's σ keeps growing, far beyond the 1 m of the prior's mean.
    assert!(sigma_mean.windows(2).all(|w| w[1] > w[0]));
    assert!(
        sigma_mean[last] > 10.0 * cfg.initial_position_std / (N as f64).sqrt(),
        "σ of the mean position {:.1} → {:.1} m",
        sigma_mean[mid],
        sigma_mean[last]
    );
    // So does the rotation's (weakly: nothing observes it either).
    assert!(
        sigma_rotation[last] > sigma_rotation[mid],
        "σ of the rotation {:.4} → {:.4} rad",
        sigma_rotation[mid],
        sigma_rotation[last]
    );

    // The shape is known: with the rigid motions projected out, the position covariance is at
    // the level of the ranges.
    let Pp = position_block(&filter);
    let B = rigid_basis(&filter);
    let Pi = DMatrix::<f64>::identity(2 * N, 2 * N) - &B * B.transpose();
    let shape = &Pi * &Pp * &Pi;
    let shape_sigma = shape.symmetric_eigenvalues().max().sqrt();
    assert!(shape_sigma < 0.3, "σ of the shape {shape_sigma:.3} m");
    // The largest eigenvalues of P (positions) are those rigid motions: the eigenvectors of the
    // three largest lie in their span, and the fourth is far below.
    let eigen = Pp.clone().symmetric_eigen();
    let mut order: Vec<usize> = (0..2 * N).collect();
    order.sort_by(|&a, &b| eigen.eigenvalues[b].total_cmp(&eigen.eigenvalues[a]));
    for &k in &order[..3] {
        let v = eigen.eigenvectors.column(k);
        let inside = (B.transpose() * v).norm();
        assert!(
            inside > 0.99,
            "eigenvector of σ {:.2} m: {inside:.4} in the rigid motions",
            eigen.eigenvalues[k].sqrt()
        );
    }
    assert!(
        eigen.eigenvalues[order[3]] < 1e-2 * eigen.eigenvalues[order[2]],
        "the 3rd and 4th eigenvalues: {:.3e}, {:.3e}",
        eigen.eigenvalues[order[2]],
        eigen.eigenvalues[order[3]]
    );

    // Every inter-vehicle distance, measured or not, is known to within the ranges' level, and
    // its error is inside 3σ; the vehicles' own positions are lost.
    let truth = &sim.epochs[last].truth;
    for i in 0..N {
        assert!(major_sigma(&filter.position_covariance(i)) > 10.0);
        for j in (i + 1)..N {
            let d = filter.position(i) - filter.position(j);
            let u = d.normalize();
            let sigma =
                (u.transpose() * filter.relative_position_covariance(i, j) * u)[(0, 0)].sqrt();
            let error = d.norm() - (true_position(truth, i) - true_position(truth, j)).norm();
            assert!(sigma < 0.3, "distance {i}–{j}: σ {sigma:.3} m");
            assert!(
                error.abs() < 3.0 * sigma,
                "distance {i}–{j}: error {error:.3} m, σ {sigma:.3} m"
            );
        }
    }
}

// ---------------------------------------------------------------------------------------------
// (4): fifty vehicles

#[test]
fn fifty_vehicles_converge_and_are_consistent() {
    // 50 vehicles (200 states) on an 8-column grid, GNSS on every fifth, two anchors by the
    // road; 30 s at 1 Hz; two seeded runs (in parallel). In a debug build a step costs about
    // 0.3 s, nearly all of it DynEkf's own O(n²) input checks and symmetrisations (unoptimised
    // element-wise faer indexing), not the O(n² m) products.
    let cfg = SimConfig {
        vehicles: 50,
        gnss: (0..50).step_by(5).collect(),
        anchors: vec![Vector2::new(60.0, -20.0), Vector2::new(160.0, 170.0)],
        steps: 30,
        ..SimConfig::default()
    };
    let n = VEHICLE_DIM * cfg.vehicles;
    let mc = MonteCarlo::new(2, 50).unwrap();
    let runs = mc
        .run(|_, rng| {
            let sim = simulate(&cfg, rng)?;
            let r = run(&sim);
            let nees = joint_nees(&r.filter, &sim.epochs.last().unwrap().truth);
            let anchors = sim
                .epochs
                .iter()
                .flat_map(|e| &e.readings)
                .filter(|r| matches!(r, Reading::Anchor { .. }))
                .count();
            Ok::<_, Error>((r, nees, anchors))
        })
        .unwrap();
    let single = consistency::bounds(n, 0.99).unwrap();
    for (k, (r, nees, anchors)) in runs.iter().enumerate() {
        assert_eq!(r.filter.ekf().dim(), 200);
        assert!(*anchors > 0, "run {k}: no anchor was ever in range");
        // Converged: from the 3 m prior to well under the GNSS σ, for every vehicle.
        let worst = r.sigma.last().unwrap().iter().copied().fold(0.0, f64::max);
        assert!(worst < 1.0, "run {k}: worst position σ {worst:.3} m");
        // Consistent: the final joint NEES inside χ²(200), the summed NIS inside χ²(Σ m).
        assert!(
            single.contains(*nees),
            "run {k}: NEES {nees:.1} outside [{:.1}, {:.1}]",
            single.lower,
            single.upper
        );
        let (nis, dof, (lo, hi)) = r.summed_nis();
        assert!(
            (lo..=hi).contains(&nis),
            "run {k}: summed NIS {nis:.1}, χ²({dof}) interval [{lo:.1}, {hi:.1}]"
        );
    }
    let average = runs.iter().map(|(_, nees, _)| nees).sum::<f64>() / runs.len() as f64;
    let bounds = consistency::mean_bounds(n, runs.len(), 0.99).unwrap();
    assert!(
        bounds.contains(average),
        "NEES averaged over the runs {average:.1} outside [{:.1}, {:.1}]",
        bounds.lower,
        bounds.upper
    );
}

// ---------------------------------------------------------------------------------------------
// (5): the small models — snapshots and finite differences

#[test]
fn snapshot_vehicle() {
    insta::assert_snapshot!(listing(vehicle::SYMBOLIC));
}

#[test]
fn snapshot_pair() {
    insta::assert_snapshot!(listing(pair::SYMBOLIC));
}

proptest! {
    #![proptest_config(config(300))]

    #[test]
    fn vehicle_models(x in prop::array::uniform4(-100.0..100.0f64), a in prop::array::uniform2(-3.0..3.0f64),
                      anchor in prop::array::uniform2(-100.0..100.0f64), dt in 0.001..2.0f64, seed in any::<u64>()) {
        let x = SVector::from(x);
        let u = SVector::from(a);
        let anchor = Vector2::from(anchor);
        prop_assume!((x.fixed_rows::<2>(0) - anchor).norm() > 1e-3);
        let user = |x: &SVector<f64, 4>, u: &SVector<f64, 2>| {
            vehicle::step(&vehicle::State::from_vector(x), &vehicle::Input::from_vector(u), dt).to_vector()
        };
        check_process(&vehicle::Step, user, &x, &u, &vehicle::StepParams { dt }, seed);
        let h = |x: &SVector<f64, 4>| vehicle::gnss(&vehicle::State::from_vector(x));
        check_measurement(&vehicle::Gnss, h, &x, &(), seed);
        let h = |x: &SVector<f64, 4>| Vector1::new(vehicle::anchor_range(&vehicle::State::from_vector(x), &anchor));
        check_measurement(&vehicle::AnchorRange, h, &x, &vehicle::AnchorRangeParams { anchor }, seed);
    }

    #[test]
    fn pair_range(x in prop::array::uniform8(-100.0..100.0f64), seed in any::<u64>()) {
        let x = SVector::from(x);
        prop_assume!((x.fixed_rows::<2>(0) - x.fixed_rows::<2>(4)).norm() > 1e-3);
        let h = |x: &SVector<f64, 8>| Vector1::new(pair::range(&pair::State::from_vector(x)));
        check_measurement(&pair::Range, h, &x, &(), seed);
    }
}

// ---------------------------------------------------------------------------------------------
// (6): the joint assembly against finite differences of the stacked functions

/// Central finite-difference Jacobian of a function of a faer column.
fn fd_jacobian(f: impl Fn(&Col<f64>) -> Col<f64>, x: &Col<f64>) -> Mat<f64> {
    let m = f(x).nrows();
    let mut J = Mat::<f64>::zeros(m, x.nrows());
    for j in 0..x.nrows() {
        let h = 1e-6 * x[j].abs().max(1.0);
        let (mut hi, mut lo) = (x.clone(), x.clone());
        hi[j] += h;
        lo[j] -= h;
        let (fh, fl) = (f(&hi), f(&lo));
        for i in 0..m {
            J[(i, j)] = (fh[i] - fl[i]) / (2.0 * h);
        }
    }
    J
}

/// Every reading kind on `N` vehicles: GNSS on the even ones, two anchors seen by all, ranges
/// between all pairs — in a shuffled order, so rows and vehicles are not aligned.
fn all_readings(N: usize, r: &mut impl Rng) -> Vec<Reading> {
    let mut readings = Vec::new();
    for i in (0..N).step_by(2) {
        readings.push(Reading::Gnss {
            vehicle: i,
            z: Vector2::new(r.gen(), r.gen()),
        });
    }
    for anchor in [Vector2::new(-70.0, 10.0), Vector2::new(30.0, 80.0)] {
        for i in 0..N {
            readings.push(Reading::Anchor {
                vehicle: i,
                anchor,
                z: r.gen(),
            });
        }
    }
    for a in 0..N {
        for b in (a + 1)..N {
            let (a, b) = if r.gen() { (a, b) } else { (b, a) };
            readings.push(Reading::Range { a, b, z: r.gen() });
        }
    }
    for k in (1..readings.len()).rev() {
        readings.swap(k, r.gen_range(0..=k));
    }
    readings
}

#[test]
fn joint_h_equals_finite_differences_of_the_stacked_measurement() {
    let mut r = rng(6);
    let noise = Noise::default();
    for _ in 0..20 {
        let N = r.gen_range(2..=6);
        let x = Col::<f64>::from_fn(VEHICLE_DIM * N, |k| {
            if k % VEHICLE_DIM < 2 {
                r.gen_range(-50.0..50.0)
            } else {
                r.gen_range(-5.0..5.0)
            }
        });
        let readings = all_readings(N, &mut r);
        let o = joint_observation(x.as_ref(), &readings, &noise).unwrap();
        let m = o.z.nrows();
        assert_eq!(m, readings.iter().map(Reading::dim).sum::<usize>());
        let J = fd_jacobian(|x| joint_measurement(x.as_ref(), &readings).unwrap(), &x);
        for i in 0..m {
            for j in 0..VEHICLE_DIM * N {
                assert!(
                    (o.H[(i, j)] - J[(i, j)]).abs() <= 1e-6,
                    "H ({i}, {j}) = {}, finite differences {}",
                    o.H[(i, j)],
                    J[(i, j)]
                );
            }
        }
        // The values, z and R row by row against the readings, computed here from scratch.
        let mut row = 0;
        for reading in &readings {
            let p = |i: usize| true_position(&x, i);
            let (h, z, var): (Vec<f64>, Vec<f64>, f64) = match *reading {
                Reading::Gnss { vehicle, z } => {
                    (vec![p(vehicle).x, p(vehicle).y], vec![z.x, z.y], 1.5 * 1.5)
                }
                Reading::Anchor { vehicle, anchor, z } => {
                    (vec![(p(vehicle) - anchor).norm()], vec![z], 0.1 * 0.1)
                }
                Reading::Range { a, b, z } => (vec![(p(a) - p(b)).norm()], vec![z], 0.1 * 0.1),
            };
            for k in 0..h.len() {
                assert!((o.hx[row + k] - h[k]).abs() <= 1e-12 * h[k].abs().max(1.0));
                assert_eq!(o.z[row + k], z[k]);
                assert!((o.R[(row + k, row + k)] - var).abs() < 1e-15);
            }
            row += h.len();
        }
        for i in 0..m {
            for j in 0..m {
                if i != j {
                    assert_eq!(o.R[(i, j)], 0.0);
                }
            }
        }
    }
}

#[test]
fn joint_process_equals_finite_differences_and_the_closed_form_noise() {
    let mut r = rng(7);
    let noise = Noise::default();
    let s2 = noise.accel_std.powi(2);
    for _ in 0..20 {
        let N = r.gen_range(1..=6);
        let dt = r.gen_range(0.01..2.0);
        let x = Col::<f64>::from_fn(VEHICLE_DIM * N, |_| r.gen_range(-50.0..50.0));
        let (t, Q) = joint_process(x.as_ref(), dt, &noise).unwrap();
        let J = fd_jacobian(|x| joint_process(x.as_ref(), dt, &noise).unwrap().0.x, &x);
        // The discrete white-acceleration model per axis: Q = σ² [dt⁴/4, dt³/2; dt³/2, dt²].
        let (qpp, qpv, qvv) = (s2 * dt.powi(4) / 4.0, s2 * dt.powi(3) / 2.0, s2 * dt * dt);
        for i in 0..VEHICLE_DIM * N {
            for j in 0..VEHICLE_DIM * N {
                assert!((t.F[(i, j)] - J[(i, j)]).abs() <= 1e-6, "F ({i}, {j})");
                let same = i / VEHICLE_DIM == j / VEHICLE_DIM && i % 2 == j % 2;
                let (a, b) = (i % VEHICLE_DIM / 2, j % VEHICLE_DIM / 2);
                let expected = match (same, a, b) {
                    (false, _, _) => 0.0,
                    (true, 0, 0) => qpp,
                    (true, 1, 1) => qvv,
                    _ => qpv,
                };
                assert!(
                    (Q[(i, j)] - expected).abs() <= 1e-15 * expected.abs().max(1.0),
                    "Q ({i}, {j}) = {}, expected {expected}",
                    Q[(i, j)]
                );
            }
        }
        let x1 = joint_process(x.as_ref(), dt, &noise).unwrap().0.x;
        for i in 0..N {
            let o = VEHICLE_DIM * i;
            assert!((x1[o] - (x[o] + x[o + 2] * dt)).abs() < 1e-12);
            assert!((x1[o + 3] - x[o + 3]).abs() < 1e-12);
        }
    }
}

#[test]
fn bad_input_is_refused_and_leaves_the_filter_unchanged() {
    let noise = Noise::default();
    assert!(matches!(
        joint_process(Col::<f64>::zeros(6).as_ref(), 1.0, &noise),
        Err(Error::InvalidArgument { .. })
    ));
    assert!(Centralized::new(Col::zeros(0), Mat::zeros(0, 0), noise).is_err());
    let sim = simulate(
        &SimConfig {
            vehicles: 3,
            gnss: vec![0],
            steps: 1,
            ..SimConfig::default()
        },
        &mut rand::rngs::StdRng::seed_from_u64(2),
    )
    .unwrap();
    assert!(simulate(
        &SimConfig {
            gnss: vec![9],
            ..SimConfig::default()
        },
        &mut rng(0)
    )
    .is_err());
    let mut filter = sim.filter().unwrap();
    let before = filter.clone();
    for bad in [
        Reading::Gnss {
            vehicle: 3,
            z: Vector2::zeros(),
        },
        Reading::Range { a: 1, b: 1, z: 1.0 },
        Reading::Range { a: 0, b: 7, z: 1.0 },
    ] {
        assert!(matches!(
            filter.update(&[bad]),
            Err(Error::InvalidArgument { .. })
        ));
    }
    assert_eq!(filter, before);
    assert_eq!(filter.update(&[]), Ok(None));
    assert_eq!(filter, before);
}
