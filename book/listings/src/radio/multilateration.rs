//! Multilateration by Gauss–Newton, its DOP, and the Monte Carlo of both over the hall.

use std::fmt::Write;

use estimator_core::lsq::{gauss_newton, GaussNewtonOptions, GaussNewtonSolution};
use estimator_core::nalgebra::{DMatrix, DVector, Matrix2, Vector2};
use estimator_core::Result;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::path_loss::gauss;

// ANCHOR: radio_multilateration
/// Position from ranges to anchors at known positions by Gauss–Newton
/// ([`estimator_core::lsq::gauss_newton`]): h_i(p) = ‖p − a_i‖, row i of the Jacobian the unit
/// vector (p − a_i)ᵀ / ‖p − a_i‖, weights 1/σ_i². The solution's covariance is (HᵀWH)⁻¹.
pub fn multilaterate(
    anchors: &[Vector2<f64>],
    ranges: &[f64],
    sigmas: &[f64],
    start: Vector2<f64>,
) -> Result<GaussNewtonSolution> {
    let m = anchors.len();
    let model = |x: &DVector<f64>| {
        let p = Vector2::new(x[0], x[1]);
        let h = DVector::from_iterator(m, anchors.iter().map(|a| (p - a).norm()));
        let H = DMatrix::from_fn(m, 2, |i, j| (p[j] - anchors[i][j]) / h[i]);
        (h, H)
    };
    let z = DVector::from_column_slice(ranges);
    let w = DVector::from_iterator(m, sigmas.iter().map(|s| 1.0 / (s * s)));
    gauss_newton(
        model,
        &DVector::from_column_slice(start.as_slice()),
        &z,
        &w,
        &GaussNewtonOptions::default(),
    )
}

/// The horizontal dilution of precision at p: HDOP = √tr (HᵀH)⁻¹ with H the unit vectors from
/// the anchors. With equal range σ, the RMS position error is σ · HDOP. `None` if the geometry is
/// degenerate (all anchors on one line through p).
pub fn hdop(anchors: &[Vector2<f64>], p: &Vector2<f64>) -> Option<f64> {
    let mut HtH = Matrix2::zeros();
    for a in anchors {
        let u = (p - a).normalize();
        HtH += u * u.transpose();
    }
    HtH.try_inverse().map(|C| C.trace().sqrt())
}
// ANCHOR_END: radio_multilateration

/// The UWB anchors of the chapter: the corners of a 20 m × 20 m hall.
pub fn hall_anchors() -> Vec<Vector2<f64>> {
    vec![
        Vector2::new(0.0, 0.0),
        Vector2::new(20.0, 0.0),
        Vector2::new(20.0, 20.0),
        Vector2::new(0.0, 20.0),
    ]
}

/// One row of the multilateration Monte Carlo.
#[derive(Debug, Clone, PartialEq)]
pub struct DopRow {
    /// The true position (m).
    pub p: Vector2<f64>,
    /// HDOP there.
    pub hdop: f64,
    /// The predicted RMS error σ · HDOP (m).
    pub predicted: f64,
    /// The Monte Carlo RMS error (m).
    pub rms: f64,
    /// The mean of the error covariance trace the solver reports, √tr P, over the trials (m).
    pub reported: f64,
}

/// Multilateration at `points` from the four [`hall_anchors`] with range σ `sigma`, `trials`
/// noisy solves each, started 3 m off the truth.
pub fn dop_monte_carlo(
    points: &[Vector2<f64>],
    sigma: f64,
    trials: usize,
    rng: &mut impl Rng,
) -> Result<Vec<DopRow>> {
    let anchors = hall_anchors();
    let sigmas = vec![sigma; anchors.len()];
    points
        .iter()
        .map(|p| {
            let h = hdop(&anchors, p).unwrap_or(f64::INFINITY);
            let (mut sq, mut rep) = (0.0, 0.0);
            for _ in 0..trials {
                let ranges: Vec<f64> = anchors
                    .iter()
                    .map(|a| (p - a).norm() + gauss(rng, sigma))
                    .collect();
                let sol = multilaterate(&anchors, &ranges, &sigmas, p + Vector2::new(3.0, -3.0))?;
                sq += (Vector2::new(sol.x[0], sol.x[1]) - p).norm_squared();
                rep += sol.covariance.trace().sqrt();
            }
            Ok(DopRow {
                p: *p,
                hdop: h,
                predicted: sigma * h,
                rms: (sq / trials as f64).sqrt(),
                reported: rep / trials as f64,
            })
        })
        .collect()
}

/// The points of the DOP table: the centre of the hall, near a wall, near a corner, outside.
pub fn dop_points() -> Vec<Vector2<f64>> {
    vec![
        Vector2::new(10.0, 10.0),
        Vector2::new(10.0, 2.0),
        Vector2::new(2.0, 2.0),
        Vector2::new(30.0, 10.0),
        Vector2::new(60.0, 10.0),
    ]
}

/// The DOP table as the chapter prints it (UWB ranges, σ = 0.1 m, 2000 trials, seed 3).
pub fn dop_table() -> Result<String> {
    let sigma = 0.1;
    let rows = dop_monte_carlo(
        &dop_points(),
        sigma,
        2000,
        &mut ChaCha8Rng::seed_from_u64(3),
    )?;
    let mut s = String::new();
    let _ = writeln!(
        s,
        "four anchors at the corners of a 20 m hall; range σ = {sigma} m; 2000 trials per point"
    );
    let _ = writeln!(
        s,
        "position (m)     HDOP   σ·HDOP (m)   Monte Carlo RMS (m)   solver √tr P (m)"
    );
    for r in rows {
        let _ = writeln!(
            s,
            "({:5.1}, {:4.1})  {:6.3}   {:10.4}   {:19.4}   {:16.4}",
            r.p.x, r.p.y, r.hdop, r.predicted, r.rms, r.reported
        );
    }
    Ok(s)
}
