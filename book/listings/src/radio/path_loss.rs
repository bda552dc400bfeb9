//! The log-distance path-loss model with its seeded simulator and least-squares fit, ranging from
//! RSSI and its lognormal error, and the chapter's figures and tables of both.

use std::fmt::Write;

use estimator_core::lsq::wls;
use estimator_core::nalgebra::{DMatrix, DVector, Matrix2};
use estimator_core::Result;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;

use crate::figure::{dashed, panel, series, svg};

/// A draw from N(0, σ²).
pub(super) fn gauss(rng: &mut impl Rng, sigma: f64) -> f64 {
    sigma * rng.sample::<f64, _>(StandardNormal)
}

// ANCHOR: radio_path_loss
/// The log-distance path-loss model: the mean received power at distance d is
/// P(d) = P0 − 10 n log10(d / d0) (dBm), P0 the power at the reference distance d0 and n the
/// path-loss exponent (2 in free space, 2–4 indoors). A reading adds shadowing X ~ N(0, σ²) in dB.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PathLoss {
    /// Power at the reference distance (dBm).
    pub p0: f64,
    /// Path-loss exponent.
    pub n: f64,
    /// Reference distance (m).
    pub d0: f64,
}

impl PathLoss {
    /// The mean power at distance d (dBm).
    pub fn rssi(&self, d: f64) -> f64 {
        self.p0 - 10.0 * self.n * (d / self.d0).log10()
    }

    /// The distance at which the mean power is `rssi`: the inverse of [`PathLoss::rssi`],
    /// d̂ = d0 · 10^((P0 − P) / (10 n)).
    pub fn range(&self, rssi: f64) -> f64 {
        self.d0 * 10f64.powf((self.p0 - rssi) / (10.0 * self.n))
    }
}

/// The chapter's access point: P0 = −40 dBm at 1 m, n = 2.5; shadowing σ = 4 dB.
pub const WIFI: PathLoss = PathLoss {
    p0: -40.0,
    n: 2.5,
    d0: 1.0,
};

/// The shadowing σ of the chapter's readings (dB).
pub const SHADOWING_STD: f64 = 4.0;

/// A survey: `count` readings at distances drawn log-uniformly in [1, 40] m, each the model's
/// mean power plus shadowing of σ `sigma` dB. Returns (d, P) pairs.
pub fn survey(model: &PathLoss, sigma: f64, count: usize, rng: &mut impl Rng) -> Vec<(f64, f64)> {
    (0..count)
        .map(|_| {
            let d = 10f64.powf(rng.gen_range(0.0..40f64.log10()));
            (d, model.rssi(d) + gauss(rng, sigma))
        })
        .collect()
}
// ANCHOR_END: radio_path_loss

// ANCHOR: radio_fit
/// A fitted path-loss model with its covariance.
#[derive(Debug, Clone, PartialEq)]
pub struct PathLossFit {
    /// The fitted model (d0 as given).
    pub model: PathLoss,
    /// Covariance of (P̂0, n̂) from least squares, σ² (AᵀA)⁻¹.
    pub covariance: Matrix2<f64>,
    /// The shadowing σ estimated from the residuals, √(rᵀr / (m − 2)) (dB).
    pub sigma: f64,
}

/// Fits P0 and n to (d, P) readings by least squares. The model is linear in them: with
/// xᵢ = −10 log10(dᵢ / d0), Pᵢ = P0 + n xᵢ + Xᵢ, so row i of A is [1, xᵢ]. The readings have the
/// same σ (given, dB), so the weights are all 1/σ².
pub fn fit_path_loss(readings: &[(f64, f64)], d0: f64, sigma: f64) -> Result<PathLossFit> {
    let m = readings.len();
    let A = DMatrix::from_fn(m, 2, |i, j| {
        if j == 0 {
            1.0
        } else {
            -10.0 * (readings[i].0 / d0).log10()
        }
    });
    let b = DVector::from_iterator(m, readings.iter().map(|r| r.1));
    let sol = wls(&A, &b, &DVector::repeat(m, 1.0 / (sigma * sigma)))?;
    Ok(PathLossFit {
        model: PathLoss {
            p0: sol.x[0],
            n: sol.x[1],
            d0,
        },
        covariance: Matrix2::from_fn(|i, j| sol.covariance[(i, j)]),
        sigma: (sol.residuals.norm_squared() / (m - 2) as f64).sqrt(),
    })
}
// ANCHOR_END: radio_fit

// ANCHOR: radio_ranging_closed_form
/// The error of the RSSI range d̂ = d · 10^(−X / (10 n)), X ~ N(0, σ²): d̂ / d is lognormal with
/// log-σ β = σ ln 10 / (10 n). Returns (mean error E[d̂] − d, standard deviation of d̂, RMS error
/// √E[(d̂ − d)²]) at distance d — all three proportional to d.
pub fn rssi_range_error(d: f64, sigma: f64, n: f64) -> (f64, f64, f64) {
    let beta = sigma * std::f64::consts::LN_10 / (10.0 * n);
    let b2 = beta * beta;
    let mean = d * (b2 / 2.0).exp();
    let std = mean * (b2.exp() - 1.0).sqrt();
    let rms = d * ((2.0 * b2).exp() - 2.0 * (b2 / 2.0).exp() + 1.0).sqrt();
    (mean - d, std, rms)
}
// ANCHOR_END: radio_ranging_closed_form

/// A Monte Carlo of RSSI ranging at distance d: `samples` readings with shadowing σ, each turned
/// into a range by the true model. Returns (mean error, standard deviation, RMS error).
pub fn rssi_range_monte_carlo(
    model: &PathLoss,
    d: f64,
    sigma: f64,
    samples: usize,
    rng: &mut impl Rng,
) -> (f64, f64, f64) {
    let r: Vec<f64> = (0..samples)
        .map(|_| model.range(model.rssi(d) + gauss(rng, sigma)))
        .collect();
    let n = samples as f64;
    let mean = r.iter().sum::<f64>() / n;
    let var = r.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0);
    let ms = r.iter().map(|x| (x - d).powi(2)).sum::<f64>() / n;
    (mean - d, var.sqrt(), ms.sqrt())
}

/// The path-loss fit of the chapter: 200 readings (seed 1) and the fitted model, as text.
pub fn path_loss_fit_output() -> Result<String> {
    let r = survey(&WIFI, SHADOWING_STD, 200, &mut ChaCha8Rng::seed_from_u64(1));
    let fit = fit_path_loss(&r, 1.0, SHADOWING_STD)?;
    let mut s = String::new();
    let _ = writeln!(
        s,
        "200 readings, d in [1, 40] m, shadowing σ = {SHADOWING_STD} dB"
    );
    let _ = writeln!(s, "          truth    fit      σ (from (AᵀWA)⁻¹)");
    let _ = writeln!(
        s,
        "P0 (dBm)  {:7.2}  {:7.2}  {:6.3}",
        WIFI.p0,
        fit.model.p0,
        fit.covariance[(0, 0)].sqrt()
    );
    let _ = writeln!(
        s,
        "n         {:7.2}  {:7.3}  {:6.3}",
        WIFI.n,
        fit.model.n,
        fit.covariance[(1, 1)].sqrt()
    );
    let rho = fit.covariance[(0, 1)] / (fit.covariance[(0, 0)] * fit.covariance[(1, 1)]).sqrt();
    let _ = writeln!(s, "correlation of P0 and n: {rho:.3}");
    let e = estimator_core::nalgebra::Vector2::new(fit.model.p0 - WIFI.p0, fit.model.n - WIFI.n);
    let maha = fit
        .covariance
        .try_inverse()
        .map_or(f64::NAN, |Ci| (e.transpose() * Ci * e)[(0, 0)]);
    let p = estimator_core::chi2::survival(2, maha).unwrap_or(f64::NAN);
    let _ = writeln!(
        s,
        "joint error eᵀ P⁻¹ e = {maha:.2}; probability of a larger one under χ²(2): {p:.3}"
    );
    let _ = writeln!(s, "shadowing σ from the residuals: {:.3} dB", fit.sigma);
    Ok(s)
}

/// The path-loss figure: the readings, the true and the fitted mean power against log distance.
pub fn path_loss_figure() -> Result<String> {
    let r = survey(&WIFI, SHADOWING_STD, 200, &mut ChaCha8Rng::seed_from_u64(1));
    let fit = fit_path_loss(&r, 1.0, SHADOWING_STD)?;
    let mut pts: Vec<(f64, f64)> = r.iter().map(|&(d, p)| (d.log10(), p)).collect();
    pts.sort_by(|a, b| a.0.total_cmp(&b.0));
    let line = |m: &PathLoss| {
        (0..=40)
            .map(|i| {
                let l = i as f64 / 40.0 * 40f64.log10();
                (l, m.rssi(10f64.powf(l)))
            })
            .collect::<Vec<_>>()
    };
    Ok(svg(&[panel(
        "RSSI against distance: readings (joined in order of distance), true and fitted model",
        "log10(d / 1 m)",
        "RSSI (dBm)",
        vec![
            series("readings", pts),
            dashed("true P0 - 10 n log10 d", line(&WIFI)),
            series("least-squares fit", line(&fit.model)),
        ],
    )]))
}

/// The distances of the ranging table and figure (m).
pub const RANGING_DISTANCES: [f64; 6] = [1.0, 2.0, 5.0, 10.0, 20.0, 30.0];

/// The RSSI-ranging table: mean error, σ and RMS error of d̂ at each distance, Monte Carlo
/// (20 000 readings each, seed 2) against the lognormal closed form.
pub fn ranging_table() -> String {
    let mut rng = ChaCha8Rng::seed_from_u64(2);
    let mut s = String::new();
    let _ = writeln!(
        s,
        "RSSI ranging with the true model; shadowing σ = {SHADOWING_STD} dB, n = {}\n(the last column: the closed form's RMS divided by d)",
        WIFI.n
    );
    let _ = writeln!(
        s,
        "  d (m)   bias MC / closed (m)   σ MC / closed (m)   RMS MC / closed (m)   RMS/d"
    );
    for &d in &RANGING_DISTANCES {
        let (bm, sm, rm) = rssi_range_monte_carlo(&WIFI, d, SHADOWING_STD, 20_000, &mut rng);
        let (bc, sc, rc) = rssi_range_error(d, SHADOWING_STD, WIFI.n);
        let _ = writeln!(
            s,
            "{d:7.1}   {bm:8.3} / {bc:<8.3}   {sm:8.3} / {sc:<8.3}   {rm:8.3} / {rc:<8.3} {:>7.3}",
            rc / d
        );
    }
    s
}

/// The ranging figure: RMS error of the RSSI range against distance, Monte Carlo (2000 readings
/// per metre, seed 4) and closed form, with the UWB σ of 0.1 m for scale.
pub fn ranging_figure() -> String {
    let mut rng = ChaCha8Rng::seed_from_u64(4);
    let ds: Vec<f64> = (1..=30).map(f64::from).collect();
    let mc = ds
        .iter()
        .map(|&d| {
            (
                d,
                rssi_range_monte_carlo(&WIFI, d, SHADOWING_STD, 2000, &mut rng).2,
            )
        })
        .collect();
    let closed = ds
        .iter()
        .map(|&d| (d, rssi_range_error(d, SHADOWING_STD, WIFI.n).2))
        .collect();
    let uwb = ds.iter().map(|&d| (d, 0.1)).collect();
    svg(&[panel(
        "Range error against distance: RSSI (σ = 4 dB, n = 2.5) and UWB",
        "true distance d (m)",
        "RMS range error (m)",
        vec![
            series("RSSI, Monte Carlo", mc),
            dashed("RSSI, lognormal closed form", closed),
            series("UWB two-way ranging, 0.1 m", uwb),
        ],
    )])
}
