//! Listings of the chapter "Cooperative positioning": the distributed filters (each vehicle its
//! own 4-state EKF, fusing a neighbour's estimate and the range to it), naive and with
//! covariance intersection, against the centralized joint filter of
//! [`estimator_models::coop`] on the same simulated readings.
//!
//! A vehicle of a distributed network knows only its own estimate (x̂ᵢ, Pᵢ). When it measures
//! the range to vehicle j and receives j's position estimate (p̂ⱼ, Pⱼ), it fuses the range as a
//! range to an anchor at p̂ⱼ whose own uncertainty adds to the range noise:
//! R = σ_r² + uᵀ Pⱼ u, u the unit vector from p̂ⱼ to p̂ᵢ. The *naive* filter does this as if the two
//! estimates were independent, and they are not: after a few exchanges each vehicle's estimate
//! contains the other's information, so the same information is counted again and again. The
//! *covariance intersection* (CI) filter fuses the same quantities in a way that is consistent
//! for any correlation.
#![allow(non_snake_case)]

use std::fmt::Write;

use estimator_core::monte_carlo::{aggregate, RunRecord};
use estimator_core::nalgebra::{Matrix2, SMatrix, SVector, Vector1, Vector2};
use estimator_core::{Ekf, Process, Result};
use estimator_models::coop::{
    simulate, vehicle, Centralized, Reading, SimConfig, Simulation, VEHICLE_DIM,
};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use crate::figure::{panel, plus_minus, series, svg};

// ANCHOR: cooperative_ci
/// The result of a covariance intersection: the fused estimate, its covariance and the weight ω.
#[derive(Debug, Clone, PartialEq)]
pub struct Intersection<const N: usize> {
    /// The fused estimate c = C (ω A⁻¹ a + (1 − ω) B⁻¹ b).
    pub x: SVector<f64, N>,
    /// Its covariance C = (ω A⁻¹ + (1 − ω) B⁻¹)⁻¹.
    pub P: SMatrix<f64, N, N>,
    /// The weight ω ∈ [0, 1] that minimises tr C.
    pub omega: f64,
}

/// Minimises `f` over [0, 1] by golden-section search (f unimodal): the ω of an intersection.
pub fn golden_section(f: impl Fn(f64) -> f64) -> f64 {
    let g = 0.5 * (5f64.sqrt() - 1.0);
    let (mut a, mut b) = (0.0, 1.0);
    let (mut c, mut d) = (b - g * (b - a), a + g * (b - a));
    let (mut fc, mut fd) = (f(c), f(d));
    for _ in 0..40 {
        if fc < fd {
            (b, d, fd) = (d, c, fc);
            c = b - g * (b - a);
            fc = f(c);
        } else {
            (a, c, fc) = (c, d, fd);
            d = a + g * (b - a);
            fd = f(d);
        }
    }
    0.5 * (a + b)
}

/// Covariance intersection of two estimates (a, A) and (b, B) of the same quantity whose
/// cross-covariance is unknown (Julier and Uhlmann, 1997):
///
/// C⁻¹ = ω A⁻¹ + (1 − ω) B⁻¹,   c = C (ω A⁻¹ a + (1 − ω) B⁻¹ b),
///
/// with ω chosen to minimise tr C. For every ω, C is at least the covariance of c whatever the
/// correlation of the two errors is (C − E[(c − x)(c − x)ᵀ] is positive semidefinite), so the
/// result is never overconfident. Returns `None` if A or B is not positive definite.
pub fn covariance_intersection<const N: usize>(
    a: &SVector<f64, N>,
    A: &SMatrix<f64, N, N>,
    b: &SVector<f64, N>,
    B: &SMatrix<f64, N, N>,
) -> Option<Intersection<N>> {
    let Ai = A.cholesky()?.inverse();
    let Bi = B.cholesky()?.inverse();
    let fused = |w: f64| (Ai * w + Bi * (1.0 - w)).try_inverse();
    let omega = golden_section(|w| fused(w).map_or(f64::INFINITY, |C| C.trace()));
    let P = fused(omega)?;
    let x = P * (Ai * a * omega + Bi * b * (1.0 - omega));
    Some(Intersection { x, P, omega })
}
// ANCHOR_END: cooperative_ci

/// How a distributed vehicle fuses a neighbour's estimate with the range to it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Fusion {
    /// As if the neighbour's estimate were independent of its own.
    Naive,
    /// By covariance intersection: consistent for any correlation.
    Intersection,
}

/// One vehicle of a distributed network: its own 4-state EKF over (p, v), the
/// [`estimator_models::coop::vehicle`] model.
#[derive(Debug, Clone, PartialEq)]
pub struct Node {
    /// The vehicle's filter.
    pub ekf: Ekf<VEHICLE_DIM>,
}

impl Node {
    /// The position estimate.
    pub fn position(&self) -> Vector2<f64> {
        self.ekf.state().fixed_rows::<2>(0).into_owned()
    }

    /// The position covariance.
    pub fn position_covariance(&self) -> Matrix2<f64> {
        self.ekf.covariance().fixed_view::<2, 2>(0, 0).into_owned()
    }
}

// ANCHOR: cooperative_neighbour
/// Fuses the range `z` to a neighbour whose position estimate is (`pj`, `Pj`) into `node`:
/// the neighbour is an anchor at p̂ⱼ, and its uncertainty along the line of sight u is added to
/// the range noise, R = σ_r² + uᵀ Pⱼ u.
///
/// [`Fusion::Naive`] is the Kalman update with that R — right only if the errors of the two
/// estimates were uncorrelated. [`Fusion::Intersection`] is the covariance intersection of the
/// prior with the range's information, which is the Kalman update with the prior covariance
/// inflated to P/ω and the noise to R/(1 − ω), ω minimising the trace of the updated position
/// covariance.
pub fn fuse_neighbour(
    node: &mut Node,
    pj: &Vector2<f64>,
    Pj: &Matrix2<f64>,
    z: f64,
    range_std: f64,
    fusion: Fusion,
) -> Result<()> {
    let d = node.position() - pj;
    let u = d / d.norm();
    let R = range_std * range_std + (u.transpose() * Pj * u)[(0, 0)];
    let params = vehicle::AnchorRangeParams { anchor: *pj };
    let z = Vector1::new(z);
    match fusion {
        Fusion::Naive => {
            node.ekf
                .update(&vehicle::AnchorRange, &z, &params, &Vector1::new(R))?;
        }
        Fusion::Intersection => {
            let P = *node.ekf.covariance();
            let updated = |w: f64| -> Result<Ekf<VEHICLE_DIM>> {
                let mut e = node.ekf.clone();
                e.set_covariance(P / w)?;
                e.update(
                    &vehicle::AnchorRange,
                    &z,
                    &params,
                    &Vector1::new(R / (1.0 - w)),
                )?;
                Ok(e)
            };
            let trace = |w: f64| {
                let w = w.clamp(1e-6, 1.0 - 1e-6);
                updated(w).map_or(f64::INFINITY, |e| {
                    e.covariance().fixed_view::<2, 2>(0, 0).trace()
                })
            };
            let w = golden_section(trace).clamp(1e-6, 1.0 - 1e-6);
            node.ekf = updated(w)?;
        }
    }
    Ok(())
}
// ANCHOR_END: cooperative_neighbour

/// The distributed network: one [`Node`] per vehicle, each with its own filter, no joint
/// covariance anywhere.
#[derive(Debug, Clone, PartialEq)]
pub struct Distributed {
    /// The vehicles.
    pub nodes: Vec<Node>,
    /// How the vehicles fuse their neighbours' estimates.
    pub fusion: Fusion,
    /// Whether the vehicles use the inter-vehicle ranges at all (false: each vehicle alone,
    /// with its own GNSS if it has one).
    pub cooperate: bool,
}

impl Distributed {
    /// The network at the simulation's prior, split into per-vehicle priors (the joint prior is
    /// block diagonal, so nothing is lost).
    pub fn new(sim: &Simulation, fusion: Fusion, cooperate: bool) -> Result<Self> {
        let N = sim.x0.nrows() / VEHICLE_DIM;
        let nodes = (0..N)
            .map(|i| {
                let o = VEHICLE_DIM * i;
                let x = SVector::<f64, 4>::from_fn(|r, _| sim.x0[o + r]);
                let P = SMatrix::<f64, 4, 4>::from_fn(|r, c| sim.P0[(o + r, o + c)]);
                Ok(Node {
                    ekf: Ekf::new(x, P)?,
                })
            })
            .collect::<Result<Vec<_>>>()?;
        Ok(Self {
            nodes,
            fusion,
            cooperate,
        })
    }

    // ANCHOR: cooperative_step
    /// One epoch: every vehicle predicts and fuses its own GNSS fix; then, for each range
    /// between two vehicles, both exchange the estimates they hold and each fuses the other's
    /// with the range.
    pub fn step(&mut self, dt: f64, readings: &[Reading], range_std: f64) -> Result<()> {
        let noise = vehicle::Step.default_noise();
        for node in &mut self.nodes {
            let u = SVector::<f64, 2>::zeros();
            node.ekf
                .predict(&vehicle::Step, &u, &vehicle::StepParams { dt }, &noise)?;
        }
        for reading in readings {
            if let Reading::Gnss { vehicle: i, z } = *reading {
                self.nodes[i].ekf.update_default(&vehicle::Gnss, &z, &())?;
            }
        }
        if !self.cooperate {
            return Ok(());
        }
        for reading in readings {
            if let Reading::Range { a, b, z } = *reading {
                let (pa, Pa) = (
                    self.nodes[a].position(),
                    self.nodes[a].position_covariance(),
                );
                let (pb, Pb) = (
                    self.nodes[b].position(),
                    self.nodes[b].position_covariance(),
                );
                fuse_neighbour(&mut self.nodes[a], &pb, &Pb, z, range_std, self.fusion)?;
                fuse_neighbour(&mut self.nodes[b], &pa, &Pa, z, range_std, self.fusion)?;
            }
        }
        Ok(())
    }
    // ANCHOR_END: cooperative_step
}

/// The network of the chapter: four vehicles on a 25 m square, GNSS on two opposite corners
/// (0 and 3), every pair within radio range, 60 s at 1 Hz.
pub fn scenario() -> SimConfig {
    SimConfig {
        vehicles: 4,
        gnss: vec![0, 3],
        steps: 60,
        ..SimConfig::default()
    }
}

/// The four estimators compared in the chapter.
pub const METHODS: [&str; 4] = ["alone", "naive", "CI", "centralized"];

/// The position error (estimate − truth) and covariance of each vehicle at each epoch, for one
/// estimator: `[epoch][vehicle]`.
pub type Track = Vec<Vec<(Vector2<f64>, Matrix2<f64>)>>;

/// Runs the four estimators of [`METHODS`] on one simulation.
pub fn run_all(sim: &Simulation) -> Result<[Track; 4]> {
    let range_std = sim.noise.range_std;
    let truth_p = |t: &estimator_core::dynamic::faer::Col<f64>, i: usize| {
        Vector2::new(t[VEHICLE_DIM * i], t[VEHICLE_DIM * i + 1])
    };
    let mut nets = [
        Distributed::new(sim, Fusion::Naive, false)?,
        Distributed::new(sim, Fusion::Naive, true)?,
        Distributed::new(sim, Fusion::Intersection, true)?,
    ];
    let mut central: Centralized = sim.filter()?;
    let N = central.vehicles();
    let mut tracks: [Track; 4] = Default::default();
    for epoch in &sim.epochs {
        for (net, track) in nets.iter_mut().zip(tracks.iter_mut()) {
            net.step(sim.dt, &epoch.readings, range_std)?;
            track.push(
                net.nodes
                    .iter()
                    .enumerate()
                    .map(|(i, n)| {
                        (
                            n.position() - truth_p(&epoch.truth, i),
                            n.position_covariance(),
                        )
                    })
                    .collect(),
            );
        }
        central.predict(sim.dt)?;
        central.update(&epoch.readings)?;
        tracks[3].push(
            (0..N)
                .map(|i| {
                    (
                        central.position(i) - truth_p(&epoch.truth, i),
                        central.position_covariance(i),
                    )
                })
                .collect(),
        );
    }
    Ok(tracks)
}

/// The position NEES eᵀ P⁻¹ e (2 degrees of freedom).
pub fn nees(e: &Vector2<f64>, P: &Matrix2<f64>) -> f64 {
    P.try_inverse()
        .map_or(f64::INFINITY, |Pi| (e.transpose() * Pi * e)[(0, 0)])
}

/// Summary of a Monte Carlo comparison of the estimators of [`METHODS`].
#[derive(Debug, Clone, PartialEq)]
pub struct Comparison {
    /// Number of runs.
    pub runs: usize,
    /// Per method: the position NEES averaged over the runs, the vehicles and the last half of
    /// the epochs.
    pub nees: [f64; 4],
    /// Per method: the RMS position error (m) of the vehicles with GNSS, then without, over the
    /// runs and the last half of the epochs.
    pub rms: [[f64; 2]; 4],
    /// Per method: the mean of the σ each filter claims (√tr P, m), same split.
    pub claimed: [[f64; 2]; 4],
    /// Per method: the 99 % bound of a consistent filter's mean NEES, 2 ± t·s/√runs from the
    /// spread of the runs' own averages (the epochs and vehicles of one run are correlated, so
    /// the χ² bound of independent values would be far too narrow).
    pub bounds: [(f64, f64); 4],
}

/// Runs `runs` seeded simulations of [`scenario`] (seeds 0..runs) and compares the estimators.
pub fn compare(runs: usize) -> Result<Comparison> {
    let cfg = scenario();
    let half = cfg.steps / 2;
    let mut nees_sum = [0.0; 4];
    let mut sq = [[0.0; 2]; 4];
    let mut claimed = [[0.0; 2]; 4];
    let mut count = [0usize; 2];
    let mut records: [Vec<RunRecord<2>>; 4] = Default::default();
    for seed in 0..runs {
        let sim = simulate(&cfg, &mut ChaCha8Rng::seed_from_u64(seed as u64))?;
        let tracks = run_all(&sim)?;
        let mut run: [RunRecord<2>; 4] = Default::default();
        for k in half..cfg.steps {
            for i in 0..cfg.vehicles {
                let g = usize::from(!cfg.gnss.contains(&i));
                for (m, track) in tracks.iter().enumerate() {
                    let (e, P) = &track[k][i];
                    nees_sum[m] += nees(e, P);
                    run[m].record_state(e, &Vector2::zeros(), P)?;
                    sq[m][g] += e.norm_squared();
                    claimed[m][g] += P.trace().sqrt();
                }
                count[g] += 1;
            }
        }
        for (m, r) in run.into_iter().enumerate() {
            records[m].push(r);
        }
    }
    let mut bounds = [(0.0, 0.0); 4];
    for (m, r) in records.iter().enumerate() {
        let b = aggregate(r)?.nees_time_average_bounds(0.99)?;
        bounds[m] = (b.lower, b.upper);
    }
    let total = (count[0] + count[1]) as f64;
    let mut rms = [[0.0; 2]; 4];
    for m in 0..4 {
        for g in 0..2 {
            rms[m][g] = (sq[m][g] / count[g] as f64).sqrt();
            claimed[m][g] /= count[g] as f64;
        }
    }
    Ok(Comparison {
        runs,
        nees: nees_sum.map(|s| s / total),
        rms,
        claimed,
        bounds,
    })
}

/// The comparison as the chapter prints it.
pub fn comparison_table(c: &Comparison) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "{} runs of 60 s; 4 vehicles, GNSS on 0 and 3; statistics over the last 30 s",
        c.runs
    );
    let _ = writeln!(
        s,
        "NEES: of the position (2 dof), averaged; its 99 % bound for a consistent filter is\n2 ± t·s/√{} from the spread of the runs' own averages",
        c.runs
    );
    let _ = writeln!(
        s,
        "{:<12} {:>9}  {:<13}  {:<18} {:<18}\n{:<39}{:<18} {:<18}",
        "method",
        "NEES",
        "99 % bound",
        "RMS error (m)",
        "claimed σ (m)",
        "",
        "GNSS / no GNSS",
        "GNSS / no GNSS"
    );
    for (m, name) in METHODS.iter().enumerate() {
        let (lo, hi) = c.bounds[m];
        // A bound from runs that spread over thousands says nothing: leave it out.
        let bound = if hi - lo < 10.0 {
            format!("[{lo:.2}, {hi:.2}]")
        } else {
            "–".to_string()
        };
        let _ = writeln!(
            s,
            "{:<12} {:>9.2}  {:<13}  {:>6.3} / {:<9.3} {:>6.3} / {:<9.3}",
            name, c.nees[m], bound, c.rms[m][0], c.rms[m][1], c.claimed[m][0], c.claimed[m][1]
        );
    }
    s
}

/// The figure: for vehicle 1 (no GNSS), its x error and ±3σ bound over time, from the naive
/// distributed filter, the CI filter and the centralized filter, on seed 0.
pub fn error_figure() -> Result<String> {
    let sim = simulate(&scenario(), &mut ChaCha8Rng::seed_from_u64(0))?;
    let tracks = run_all(&sim)?;
    let panels = [1usize, 2, 3]
        .iter()
        .map(|&m| {
            let t = |k: usize| (k + 1) as f64 * sim.dt;
            let err: Vec<(f64, f64)> = tracks[m]
                .iter()
                .enumerate()
                .map(|(k, v)| (t(k), v[1].0.x))
                .collect();
            let s3: Vec<(f64, f64)> = tracks[m]
                .iter()
                .enumerate()
                .map(|(k, v)| (t(k), 3.0 * v[1].1[(0, 0)].sqrt()))
                .collect();
            panel(
                &format!("vehicle 1 (no GNSS), {}: x error and ±3σ", METHODS[m]),
                "t (s)",
                "x error (m)",
                vec![series("error", err), plus_minus("±3σ", s3)],
            )
        })
        .collect::<Vec<_>>();
    Ok(svg(&panels))
}

/// The estimators' final estimates on seed 0 as a small table (the chapter's first look).
pub fn first_look() -> Result<String> {
    let sim = simulate(&scenario(), &mut ChaCha8Rng::seed_from_u64(0))?;
    let tracks = run_all(&sim)?;
    let last = sim.epochs.len() - 1;
    let mut s = String::new();
    let _ = writeln!(
        s,
        "seed 0, t = 60 s: position error |e| / claimed σ = √tr P (m)"
    );
    let _ = writeln!(
        s,
        "vehicle GNSS  {:^15} {:^15} {:^15} {:^15}",
        METHODS[0], METHODS[1], METHODS[2], METHODS[3]
    );
    for i in 0..4 {
        let _ = write!(
            s,
            "{i:>7} {:<4}",
            if scenario().gnss.contains(&i) {
                "yes"
            } else {
                "no"
            }
        );
        for track in &tracks {
            let (e, P) = &track[last][i];
            let _ = write!(s, " {:>7.3}/{:<7.3}", e.norm(), P.trace().sqrt());
        }
        let _ = writeln!(s);
    }
    Ok(s)
}

/// The Jacobian page of the vehicle and pair models of [`estimator_models::coop`], from their
/// `SYMBOLIC`.
pub fn jacobians() -> String {
    let mut s = String::new();
    s.push_str(crate::jacobians::PATTERN_LEGEND);
    crate::jacobians::case_section(
        &mut s,
        "One vehicle",
        "estimator_models::coop::vehicle",
        vehicle::SYMBOLIC,
    );
    crate::jacobians::case_section(
        &mut s,
        "A pair of vehicles",
        "estimator_models::coop::pair",
        estimator_models::coop::pair::SYMBOLIC,
    );
    s
}
