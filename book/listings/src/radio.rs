//! Listings of the chapter "Radio positioning: UWB, WiFi, cellular and signals of opportunity":
//! the log-distance path-loss model with a seeded simulator, its least-squares fit, ranging from
//! RSSI and its lognormal error, multilateration by Gauss–Newton with its DOP, WiFi
//! fingerprinting by k nearest neighbours over a simulated building, and an EKF on UWB ranges
//! declared with `#[model]`.
#![allow(non_snake_case)]

use std::fmt::Write;

use estimator_core::lsq::{gauss_newton, wls, GaussNewtonOptions, GaussNewtonSolution};
use estimator_core::nalgebra::{DMatrix, DVector, Matrix2, SMatrix, Vector1, Vector2};
use estimator_core::{model, Ekf, Process, Result};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;

use crate::figure::{dashed, panel, plus_minus, series, svg};

/// A draw from N(0, σ²).
fn gauss(rng: &mut impl Rng, sigma: f64) -> f64 {
    sigma * rng.sample::<f64, _>(StandardNormal)
}

// ---------------------------------------------------------------------------------------------
// The path-loss model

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

// ---------------------------------------------------------------------------------------------
// Ranging from RSSI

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

// ---------------------------------------------------------------------------------------------
// Multilateration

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

// ---------------------------------------------------------------------------------------------
// UWB two-way ranging with imperfect clocks

/// The speed of light (m/s).
pub const SPEED_OF_LIGHT: f64 = 299_792_458.0;

// ANCHOR: radio_twr
/// Single-sided two-way ranging: A times the round trip on its clock, B times its reply on
/// its own; half the difference is the time of flight (s).
pub fn ss_twr(t_round: f64, t_reply: f64) -> f64 {
    0.5 * (t_round - t_reply)
}

/// Double-sided two-way ranging: A polls, B replies, A replies again. A times its round 1 and
/// reply 2, B its reply 1 and round 2, each on its own clock. The clocks' rate errors cancel to
/// first order, whatever the two reply times (s).
pub fn ds_twr(t_round1: f64, t_reply1: f64, t_round2: f64, t_reply2: f64) -> f64 {
    (t_round1 * t_round2 - t_reply1 * t_reply2) / (t_round1 + t_round2 + t_reply1 + t_reply2)
}
// ANCHOR_END: radio_twr

/// The time stamps of one double-sided exchange over a time of flight `tof` (s), with the
/// replies waiting `reply` (s, true time) and the clocks of A and B running fast by `ppm`
/// (parts per million): a clock that runs fast by e reads an interval T as (1 + e) T.
/// Returns (round 1 by A, reply 1 by B, round 2 by B, reply 2 by A).
pub fn twr_timestamps(tof: f64, reply: (f64, f64), ppm: (f64, f64)) -> (f64, f64, f64, f64) {
    let (ea, eb) = (ppm.0 * 1e-6, ppm.1 * 1e-6);
    (
        (1.0 + ea) * (2.0 * tof + reply.0),
        (1.0 + eb) * reply.0,
        (1.0 + eb) * (2.0 * tof + reply.1),
        (1.0 + ea) * reply.1,
    )
}

/// The clock pairs (ppm) of the chapter's TWR table.
pub const TWR_CLOCKS: [(f64, f64); 5] = [
    (0.0, 0.0),
    (2.0, -2.0),
    (10.0, -10.0),
    (20.0, 0.0),
    (-15.0, 5.0),
];

/// The replies of the chapter's TWR table: 300 µs and 500 µs (true time).
pub const TWR_REPLIES: (f64, f64) = (300e-6, 500e-6);

/// The range error of single- and double-sided TWR at 10 m for each clock pair of
/// [`TWR_CLOCKS`], as the chapter prints it.
pub fn twr_table() -> String {
    let d = 10.0;
    let tof = d / SPEED_OF_LIGHT;
    let mut s = format!(
        "UWB two-way ranging at d = {d} m (time of flight {:.3} ns), replies {:.0} µs and {:.0} µs\n",
        tof * 1e9,
        TWR_REPLIES.0 * 1e6,
        TWR_REPLIES.1 * 1e6
    );
    let _ = writeln!(
        s,
        "clock A, B (ppm)   single-sided error (m)  double-sided error (mm)"
    );
    for (ea, eb) in TWR_CLOCKS {
        let (r1, p1, r2, p2) = twr_timestamps(tof, TWR_REPLIES, (ea, eb));
        let ss = SPEED_OF_LIGHT * ss_twr(r1, p1) - d;
        let ds = SPEED_OF_LIGHT * ds_twr(r1, p1, r2, p2) - d;
        // In millimetres, rounded first so that a rounding residue does not print as −0.
        let ds_mm = (ds * 1e7).round() / 1e4 + 0.0;
        let _ = writeln!(
            s,
            "{:>7} {:>+5}   {:>22.4} {:>24.4}",
            format!("{ea:+}"),
            eb,
            ss,
            ds_mm
        );
    }
    s
}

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

// ---------------------------------------------------------------------------------------------
// WiFi fingerprinting

// ANCHOR: radio_building
/// A simulated floor: access points, each with the path-loss model of [`WIFI`] plus a static
/// shadowing field — walls and furniture — that is the same every time you stand at the same
/// spot, and a temporal fluctuation (people, doors, fading) that is new at every scan.
#[derive(Debug, Clone, PartialEq)]
pub struct Building {
    /// Width × depth of the floor (m).
    pub size: Vector2<f64>,
    /// The access points' positions (m).
    pub aps: Vec<Vector2<f64>>,
    /// Per access point, the static field as a sum of cosines (wave vector, phase).
    fields: Vec<Vec<(Vector2<f64>, f64)>>,
    /// σ of the static field (dB).
    pub static_std: f64,
    /// σ of the temporal fluctuation of a scan (dB).
    pub scan_std: f64,
}

/// Number of cosines of each static field.
const FIELD_TERMS: usize = 64;

impl Building {
    /// The chapter's floor: 30 m × 20 m, five access points, a static field of σ 4 dB with a
    /// correlation length of 3 m, scans with σ 2 dB; the fields drawn from `seed`.
    pub fn new(seed: u64) -> Self {
        let aps = vec![
            Vector2::new(2.0, 2.0),
            Vector2::new(28.0, 3.0),
            Vector2::new(15.0, 18.0),
            Vector2::new(4.0, 17.0),
            Vector2::new(26.0, 16.0),
        ];
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let fields = aps.iter().map(|_| Self::field(3.0, &mut rng)).collect();
        Self {
            size: Vector2::new(30.0, 20.0),
            aps,
            fields,
            static_std: 4.0,
            scan_std: 2.0,
        }
    }

    /// A random smooth field with a squared-exponential correlation of length `ell`: cosines
    /// with wave vectors from N(0, I / ell²) and uniform phases.
    fn field(ell: f64, rng: &mut impl Rng) -> Vec<(Vector2<f64>, f64)> {
        (0..FIELD_TERMS)
            .map(|_| {
                let k = Vector2::new(gauss(rng, 1.0 / ell), gauss(rng, 1.0 / ell));
                (k, rng.gen_range(0.0..std::f64::consts::TAU))
            })
            .collect()
    }

    /// The mean RSSI of access point `ap` at p (dBm): path loss plus the static field.
    pub fn mean_rssi(&self, ap: usize, p: &Vector2<f64>) -> f64 {
        let d = (p - self.aps[ap]).norm().max(0.5);
        let s: f64 = self.fields[ap]
            .iter()
            .map(|(k, phi)| (k.dot(p) + phi).cos())
            .sum();
        WIFI.rssi(d) + self.static_std * (2.0 / FIELD_TERMS as f64).sqrt() * s
    }

    /// One scan at p: every access point's mean RSSI plus the temporal fluctuation.
    pub fn scan(&self, p: &Vector2<f64>, rng: &mut impl Rng) -> Vec<f64> {
        (0..self.aps.len())
            .map(|a| self.mean_rssi(a, p) + gauss(rng, self.scan_std))
            .collect()
    }

    /// The same floor after a change: access point `ap` moved to `to`, with a new static field
    /// (what a router moved to another room sees), drawn from `seed`.
    pub fn with_ap_moved(&self, ap: usize, to: Vector2<f64>, seed: u64) -> Self {
        let mut b = self.clone();
        b.aps[ap] = to;
        b.fields[ap] = Self::field(3.0, &mut ChaCha8Rng::seed_from_u64(seed));
        b
    }
}
// ANCHOR_END: radio_building

// ANCHOR: radio_fingerprint
/// The fingerprint map of the training phase: reference points and the RSSI vector recorded at
/// each (the mean of several scans).
#[derive(Debug, Clone, PartialEq)]
pub struct FingerprintMap {
    /// The reference points (m).
    pub points: Vec<Vector2<f64>>,
    /// The recorded RSSI vector at each, one entry per access point (dBm).
    pub rssi: Vec<Vec<f64>>,
}

impl FingerprintMap {
    /// Training: reference points on a grid of `spacing` (m) over the floor, `scans` scans
    /// averaged at each.
    pub fn survey(b: &Building, spacing: f64, scans: usize, rng: &mut impl Rng) -> Self {
        let mut points = Vec::new();
        let (nx, ny) = (
            (b.size.x / spacing).round() as usize,
            (b.size.y / spacing).round() as usize,
        );
        for j in 0..ny {
            for i in 0..nx {
                points.push(Vector2::new(
                    (i as f64 + 0.5) * spacing,
                    (j as f64 + 0.5) * spacing,
                ));
            }
        }
        Self::survey_at(b, points, scans, rng)
    }

    /// A survey at arbitrary reference points, `scans` scans averaged at each.
    pub fn survey_at(
        b: &Building,
        points: Vec<Vector2<f64>>,
        scans: usize,
        rng: &mut impl Rng,
    ) -> Self {
        let rssi = points
            .iter()
            .map(|p| {
                let mut mean = vec![0.0; b.aps.len()];
                for _ in 0..scans {
                    for (m, s) in mean.iter_mut().zip(b.scan(p, rng)) {
                        *m += s / scans as f64;
                    }
                }
                mean
            })
            .collect();
        Self { points, rssi }
    }

    /// Positioning: the mean position of the k reference points whose recorded RSSI vectors
    /// are nearest (Euclidean distance in dB) to the scan.
    pub fn knn(&self, scan: &[f64], k: usize) -> Vector2<f64> {
        let mut d: Vec<(f64, usize)> = self
            .rssi
            .iter()
            .enumerate()
            .map(|(i, r)| {
                let d2: f64 = r.iter().zip(scan).map(|(a, b)| (a - b).powi(2)).sum();
                (d2, i)
            })
            .collect();
        d.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
        let k = k.clamp(1, d.len());
        d[..k]
            .iter()
            .map(|&(_, i)| self.points[i])
            .sum::<Vector2<f64>>()
            / k as f64
    }
}
// ANCHOR_END: radio_fingerprint

/// Positioning by path loss: each RSSI of the scan turned into a range with `model`, the
/// ranges multilaterated with σ_i = β d̂_i (the lognormal spread), started at the centre of the
/// floor. The position is clamped to the floor.
pub fn rssi_multilateration(
    b: &Building,
    model: &PathLoss,
    sigma: f64,
    scan: &[f64],
) -> Vector2<f64> {
    let ranges: Vec<f64> = scan.iter().map(|&s| model.range(s)).collect();
    let beta = sigma * std::f64::consts::LN_10 / (10.0 * model.n);
    let sigmas: Vec<f64> = ranges.iter().map(|d| beta * d.max(0.5)).collect();
    let centre = b.size / 2.0;
    let p = multilaterate(&b.aps, &ranges, &sigmas, centre)
        .map_or(centre, |s| Vector2::new(s.x[0], s.x[1]));
    Vector2::new(p.x.clamp(0.0, b.size.x), p.y.clamp(0.0, b.size.y))
}

/// The errors of the positioning methods at the same random test points.
#[derive(Debug, Clone, PartialEq)]
pub struct FingerprintErrors {
    /// Per method (name, sorted errors in m).
    pub methods: Vec<(String, Vec<f64>)>,
}

impl FingerprintErrors {
    /// The q-quantile (0..1) of method m's errors.
    pub fn quantile(&self, m: usize, q: f64) -> f64 {
        let e = &self.methods[m].1;
        e[((q * e.len() as f64).ceil() as usize).clamp(1, e.len()) - 1]
    }
}

/// The fingerprinting experiment: the floor of seed 7, a survey on a 2 m grid with 10 scans per
/// point, `tests` test points drawn uniformly over the floor, one scan each; kNN (k = 1, 3),
/// path-loss multilateration with the model fitted to the survey, and kNN after one access point
/// was moved (the map not updated).
pub fn fingerprint_experiment(tests: usize) -> Result<FingerprintErrors> {
    let b = Building::new(7);
    let mut rng = ChaCha8Rng::seed_from_u64(8);
    let map = FingerprintMap::survey(&b, 2.0, 10, &mut rng);
    // The path-loss model fitted to the survey, all access points pooled.
    let readings: Vec<(f64, f64)> = map
        .points
        .iter()
        .zip(&map.rssi)
        .flat_map(|(p, r)| {
            b.aps
                .iter()
                .zip(r)
                .map(move |(a, &s)| ((p - a).norm().max(0.5), s))
        })
        .collect();
    let fit = fit_path_loss(&readings, 1.0, SHADOWING_STD)?;
    let moved = b.with_ap_moved(2, Vector2::new(15.0, 4.0), 99);
    let names = [
        "kNN, k = 1",
        "kNN, k = 3",
        "path loss + multilateration",
        "kNN, k = 3, AP moved",
    ];
    let mut errors: Vec<Vec<f64>> = vec![Vec::new(); names.len()];
    for _ in 0..tests {
        let p = Vector2::new(rng.gen_range(0.0..b.size.x), rng.gen_range(0.0..b.size.y));
        let scan = b.scan(&p, &mut rng);
        let scan_moved = moved.scan(&p, &mut rng);
        errors[0].push((map.knn(&scan, 1) - p).norm());
        errors[1].push((map.knn(&scan, 3) - p).norm());
        errors[2].push((rssi_multilateration(&b, &fit.model, fit.sigma, &scan) - p).norm());
        errors[3].push((map.knn(&scan_moved, 3) - p).norm());
    }
    for e in &mut errors {
        e.sort_by(f64::total_cmp);
    }
    Ok(FingerprintErrors {
        methods: names.iter().map(|n| n.to_string()).zip(errors).collect(),
    })
}

/// The fingerprinting table: median, 90 % and 95 % errors of each method; `map` says which map.
pub fn fingerprint_table(e: &FingerprintErrors, map: &str) -> String {
    let mut s = String::new();
    let n = e.methods[0].1.len();
    let _ = writeln!(
        s,
        "30 m x 20 m floor, 5 access points, {map};\n{n} test points, one scan each"
    );
    let _ = writeln!(s, "{:<42} median (m)   90 % (m)   95 % (m)", "method");
    for (m, (name, _)) in e.methods.iter().enumerate() {
        let _ = writeln!(
            s,
            "{name:<42} {:>10.2} {:>10.2} {:>10.2}",
            e.quantile(m, 0.5),
            e.quantile(m, 0.9),
            e.quantile(m, 0.95)
        );
    }
    s
}

/// The CDF figure of the fingerprinting errors.
pub fn fingerprint_figure(e: &FingerprintErrors) -> String {
    let lines = e
        .methods
        .iter()
        .map(|(name, err)| {
            let n = err.len() as f64;
            let pts = err
                .iter()
                .enumerate()
                .map(|(i, &x)| (x, (i + 1) as f64 / n))
                .collect();
            series(name, pts)
        })
        .collect();
    svg(&[panel(
        "WiFi positioning error, cumulative distribution",
        "error (m)",
        "fraction of test points",
        lines,
    )])
}

// ---------------------------------------------------------------------------------------------
// Path-loss fit and ranging figures and tables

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

// ---------------------------------------------------------------------------------------------
// The UWB EKF

// ANCHOR: radio_uwb_model
/// A UWB tag walking in the hall: constant velocity, ranges to anchors (two-way ranging) and
/// range differences (TDoA).
#[model]
pub mod uwb_tag {
    use estimator_core::nalgebra::Vector2;

    /// Position and velocity of the tag.
    pub struct State {
        /// Position (m).
        pub p: Vector2<f64>,
        /// Velocity (m/s).
        pub v: Vector2<f64>,
    }

    /// The unknown acceleration over a step (a walking person: σ = 0.5 m/s² per axis).
    pub struct Input {
        /// Acceleration (m/s²).
        #[noise(std = 0.5)]
        pub a: Vector2<f64>,
    }

    /// Constant velocity with the acceleration held over the step.
    #[process]
    pub fn step(x: &State, u: &Input, dt: f64) -> State {
        State {
            p: x.p + x.v * dt + u.a * (0.5 * dt * dt),
            v: x.v + u.a * dt,
        }
    }

    /// Two-way ranging to an anchor: the range (σ = 0.1 m).
    #[measurement(std = 0.1)]
    pub fn range(x: &State, anchor: &Vector2<f64>) -> f64 {
        (x.p - anchor).norm()
    }

    /// TDoA: the difference of the ranges to anchor `a` and to the reference anchor `b`.
    #[measurement(std = 0.15)]
    pub fn tdoa(x: &State, a: &Vector2<f64>, b: &Vector2<f64>) -> f64 {
        (x.p - a).norm() - (x.p - b).norm()
    }
}
// ANCHOR_END: radio_uwb_model

/// The Jacobian page of [`uwb_tag`], from its `SYMBOLIC`.
pub fn uwb_jacobians() -> String {
    let mut s = String::new();
    s.push_str(crate::jacobians::PATTERN_LEGEND);
    crate::jacobians::case_section(&mut s, "The UWB tag", "uwb_tag", uwb_tag::SYMBOLIC);
    s
}

/// One run of the UWB EKF: per step the time, the position error and the position covariance.
pub type UwbRun = Vec<(f64, Vector2<f64>, Matrix2<f64>)>;

// ANCHOR: radio_uwb_run
/// The tag walks a circle of radius 6 m about the hall's centre at 1 m/s, with a random
/// acceleration; the filter predicts at 10 Hz and fuses the range to each of the four anchors
/// (σ = 0.1 m) at every step, one after the other. `steps` steps, seeded.
pub fn uwb_run(steps: usize, seed: u64) -> Result<UwbRun> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let dt = 0.1;
    let anchors = hall_anchors();
    let noise = uwb_tag::Step.default_noise();
    let sa = noise.input_variance[0].sqrt();
    let params = uwb_tag::StepParams { dt };
    // The truth starts on the circle, moving along it.
    let mut truth = uwb_tag::State {
        p: Vector2::new(16.0, 10.0),
        v: Vector2::new(0.0, 1.0),
    };
    let x0 = truth.to_vector()
        + SMatrix::<f64, 4, 1>::from_fn(|i, _| gauss(&mut rng, if i < 2 { 1.0 } else { 0.3 }));
    let P0 = SMatrix::<f64, 4, 4>::from_diagonal(&SMatrix::<f64, 4, 1>::new(1.0, 1.0, 0.09, 0.09));
    let mut ekf = Ekf::new(x0, P0)?;
    let r_std = 0.1;
    let mut out = Vec::with_capacity(steps);
    for k in 1..=steps {
        // Truth: centripetal acceleration to keep to the circle, plus the random one.
        let centre = Vector2::new(10.0, 10.0);
        let a_c = (centre - truth.p).normalize() * (truth.v.norm_squared() / 6.0);
        let u = uwb_tag::Input {
            a: a_c + Vector2::new(gauss(&mut rng, sa), gauss(&mut rng, sa)) * 0.2,
        };
        truth = uwb_tag::step(&truth, &u, dt);
        // The filter does not know the centripetal part: it is in its process noise.
        ekf.predict(&uwb_tag::Step, &Vector2::zeros(), &params, &noise)?;
        for a in &anchors {
            let z = Vector1::new((truth.p - a).norm() + gauss(&mut rng, r_std));
            ekf.update_default(&uwb_tag::Range, &z, &uwb_tag::RangeParams { anchor: *a })?;
        }
        let e = ekf.state().fixed_rows::<2>(0) - truth.p;
        out.push((
            k as f64 * dt,
            e,
            ekf.covariance().fixed_view::<2, 2>(0, 0).into_owned(),
        ));
    }
    Ok(out)
}
// ANCHOR_END: radio_uwb_run

/// The UWB EKF figure: x and y errors and ±3σ, seed 5, 30 s.
pub fn uwb_figure() -> Result<String> {
    let run = uwb_run(300, 5)?;
    let panels = (0..2)
        .map(|c| {
            let e = run.iter().map(|(t, e, _)| (*t, e[c])).collect();
            let s: Vec<(f64, f64)> = run
                .iter()
                .map(|(t, _, P)| (*t, 3.0 * P[(c, c)].sqrt()))
                .collect();
            panel(
                &format!("UWB EKF, {} error and ±3σ", ["x", "y"][c]),
                "t (s)",
                &format!("{} error (m)", ["x", "y"][c]),
                vec![series("error", e), plus_minus("±3σ", s)],
            )
        })
        .collect::<Vec<_>>();
    Ok(svg(&panels))
}

/// The UWB EKF over seeded runs: the mean position NEES (2 degrees of freedom) over every step
/// of every run, and the share of the x and y errors inside their ±3σ.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct UwbConsistency {
    /// The seeds run (first, count) and the steps of each run.
    pub runs: (u64, u64, usize),
    /// Mean position NEES over all steps of all runs.
    pub mean_nees: f64,
    /// Share of the x and y errors inside ±3σ.
    pub inside_3sigma: f64,
}

/// Runs [`uwb_run`] for `count` seeds from `first`, `steps` steps each.
///
/// # Errors
///
/// What [`uwb_run`] returns.
pub fn uwb_consistency(first: u64, count: u64, steps: usize) -> Result<UwbConsistency> {
    let (mut nees, mut inside, mut n) = (0.0, 0usize, 0usize);
    for seed in first..first + count {
        for (_, e, P) in uwb_run(steps, seed)? {
            nees += P
                .try_inverse()
                .map_or(f64::INFINITY, |Pi| (e.transpose() * Pi * e)[(0, 0)]);
            inside += (0..2)
                .filter(|&c| e[c].abs() <= 3.0 * P[(c, c)].sqrt())
                .count();
            n += 1;
        }
    }
    Ok(UwbConsistency {
        runs: (first, count, steps),
        mean_nees: nees / n as f64,
        inside_3sigma: inside as f64 / (2 * n) as f64,
    })
}

/// The consistency of the UWB EKF as the chapter prints it.
pub fn uwb_consistency_report(c: &UwbConsistency) -> String {
    format!(
        "UWB EKF, {} seeded runs of {} steps (10 Hz, seeds {}..{}):\n\
         mean position NEES {:.3} (2 states; a consistent filter averages 2)\n\
         x and y errors inside ±3σ: {:.2} %\n",
        c.runs.1,
        c.runs.2,
        c.runs.0,
        c.runs.0 + c.runs.1 - 1,
        c.mean_nees,
        100.0 * c.inside_3sigma
    )
}

// ---------------------------------------------------------------------------------------------
// Delaunay triangulation: interpolating a sparse fingerprint map

// ANCHOR: radio_delaunay
/// A triangulation of a set of points: triangles as index triples, counter-clockwise.
#[derive(Debug, Clone, PartialEq)]
pub struct Triangulation {
    /// The points.
    pub points: Vec<Vector2<f64>>,
    /// The triangles, counter-clockwise, by index into `points`.
    pub triangles: Vec<[usize; 3]>,
}

/// Twice the signed area of the triangle (a, b, c): positive when counter-clockwise.
fn orient(a: &Vector2<f64>, b: &Vector2<f64>, c: &Vector2<f64>) -> f64 {
    (b - a).perp(&(c - a))
}

/// Whether d lies strictly inside the circumcircle of the counter-clockwise triangle (a, b, c):
/// the sign of the classical in-circle determinant.
pub fn in_circumcircle(
    a: &Vector2<f64>,
    b: &Vector2<f64>,
    c: &Vector2<f64>,
    d: &Vector2<f64>,
) -> bool {
    let (ad, bd, cd) = (a - d, b - d, c - d);
    let det = (ad.norm_squared()) * bd.perp(&cd) - (bd.norm_squared()) * ad.perp(&cd)
        + (cd.norm_squared()) * ad.perp(&bd);
    det > 0.0
}

/// The Delaunay triangulation of `points` (at least three, not all on a line) by the
/// Bowyer–Watson algorithm: start from a triangle that encloses every point; insert the points
/// one at a time, each time removing the triangles whose circumcircle contains the new point
/// and joining the point to the edges of the hole; finally drop the triangles that use a corner
/// of the enclosing triangle. No point then lies inside any triangle's circumcircle.
pub fn delaunay(points: &[Vector2<f64>]) -> Triangulation {
    let n = points.len();
    let (mut lo, mut hi) = (points[0], points[0]);
    for p in points {
        lo = lo.inf(p);
        hi = hi.sup(p);
    }
    let (c, s) = ((lo + hi) / 2.0, (hi - lo).max() + 1.0);
    let mut pts = points.to_vec();
    pts.push(c + Vector2::new(-20.0 * s, -10.0 * s));
    pts.push(c + Vector2::new(20.0 * s, -10.0 * s));
    pts.push(c + Vector2::new(0.0, 20.0 * s));
    let mut tris: Vec<[usize; 3]> = vec![[n, n + 1, n + 2]];
    for i in 0..n {
        let p = pts[i];
        let (bad, keep): (Vec<_>, Vec<_>) = tris
            .into_iter()
            .partition(|t| in_circumcircle(&pts[t[0]], &pts[t[1]], &pts[t[2]], &p));
        // The hole's boundary: the edges of exactly one bad triangle.
        let mut edges: Vec<(usize, usize)> = Vec::new();
        for t in &bad {
            for e in [(t[0], t[1]), (t[1], t[2]), (t[2], t[0])] {
                let shared = bad.iter().any(|u| {
                    u != t && [(u[0], u[1]), (u[1], u[2]), (u[2], u[0])].contains(&(e.1, e.0))
                });
                if !shared {
                    edges.push(e);
                }
            }
        }
        tris = keep;
        // Each boundary edge (a, b) is counter-clockwise about the hole, so (a, b, p) is too.
        tris.extend(edges.into_iter().map(|(a, b)| [a, b, i]));
    }
    tris.retain(|t| t.iter().all(|&v| v < n));
    Triangulation {
        points: points.to_vec(),
        triangles: tris,
    }
}

impl Triangulation {
    /// The triangle containing p and p's barycentric weights in it, or `None` outside the hull.
    pub fn locate(&self, p: &Vector2<f64>) -> Option<([usize; 3], [f64; 3])> {
        self.triangles.iter().find_map(|t| {
            let [a, b, c] = t.map(|i| self.points[i]);
            let area = orient(&a, &b, &c);
            let l = [
                orient(p, &b, &c) / area,
                orient(&a, p, &c) / area,
                orient(&a, &b, p) / area,
            ];
            l.iter().all(|&w| w >= -1e-12).then_some((*t, l))
        })
    }

    /// The barycentric interpolation at p of values given at the points: exact for a field
    /// linear over each triangle. `None` outside the hull.
    pub fn interpolate(&self, values: &[f64], p: &Vector2<f64>) -> Option<f64> {
        self.locate(p)
            .map(|(t, l)| (0..3).map(|k| l[k] * values[t[k]]).sum())
    }
}

impl FingerprintMap {
    /// The map densified onto a grid of `spacing` by barycentric interpolation in the Delaunay
    /// triangles of its reference points (grid points outside their hull are left out).
    pub fn densified(&self, size: Vector2<f64>, spacing: f64) -> Self {
        let tri = delaunay(&self.points);
        let aps = self.rssi[0].len();
        let per_ap: Vec<Vec<f64>> = (0..aps)
            .map(|a| self.rssi.iter().map(|r| r[a]).collect())
            .collect();
        let (mut points, mut rssi) = (Vec::new(), Vec::new());
        let (nx, ny) = ((size.x / spacing) as usize, (size.y / spacing) as usize);
        for j in 0..=ny {
            for i in 0..=nx {
                let p = Vector2::new(i as f64 * spacing, j as f64 * spacing);
                if let Some((t, l)) = tri.locate(&p) {
                    points.push(p);
                    rssi.push(
                        per_ap
                            .iter()
                            .map(|v| (0..3).map(|k| l[k] * v[t[k]]).sum())
                            .collect(),
                    );
                }
            }
        }
        Self { points, rssi }
    }
}
// ANCHOR_END: radio_delaunay

/// The sparse-survey experiment: 40 reference points at random on the floor of seed 7 plus its
/// four corners (10 scans each, seed 9); kNN (k = 3) on the 44 points as surveyed, and on the map
/// densified to a 1 m grid by Delaunay interpolation; 400 test points, one scan each. Returns
/// the triangulation and the errors.
pub fn sparse_survey_experiment(tests: usize) -> (Triangulation, FingerprintErrors) {
    let b = Building::new(7);
    let mut rng = ChaCha8Rng::seed_from_u64(9);
    let mut points: Vec<Vector2<f64>> = (0..40)
        .map(|_| Vector2::new(rng.gen_range(0.0..b.size.x), rng.gen_range(0.0..b.size.y)))
        .collect();
    points.extend([
        Vector2::new(0.0, 0.0),
        Vector2::new(b.size.x, 0.0),
        Vector2::new(b.size.x, b.size.y),
        Vector2::new(0.0, b.size.y),
    ]);
    let sparse = FingerprintMap::survey_at(&b, points, 10, &mut rng);
    let dense = sparse.densified(b.size, 1.0);
    let tri = delaunay(&sparse.points);
    let mut errors = vec![Vec::new(), Vec::new()];
    for _ in 0..tests {
        let p = Vector2::new(rng.gen_range(0.0..b.size.x), rng.gen_range(0.0..b.size.y));
        let scan = b.scan(&p, &mut rng);
        errors[0].push((sparse.knn(&scan, 3) - p).norm());
        errors[1].push((dense.knn(&scan, 3) - p).norm());
    }
    for e in &mut errors {
        e.sort_by(f64::total_cmp);
    }
    let names = [
        "kNN, k = 3, 44 surveyed points",
        "kNN, k = 3, Delaunay-interpolated 1 m map",
    ];
    (
        tri,
        FingerprintErrors {
            methods: names.iter().map(|n| n.to_string()).zip(errors).collect(),
        },
    )
}

/// The figure of the sparse survey's Delaunay triangles (each triangle drawn as a closed line).
pub fn delaunay_figure(tri: &Triangulation) -> String {
    let edges = tri
        .triangles
        .iter()
        .enumerate()
        .map(|(k, t)| {
            let mut pts: Vec<(f64, f64)> = t
                .iter()
                .map(|&i| (tri.points[i].x, tri.points[i].y))
                .collect();
            pts.push(pts[0]);
            let name = if k == 0 { "Delaunay triangles" } else { "" };
            series(name, pts)
        })
        .collect();
    let mut p = panel(
        "The Delaunay triangulation of the 44 surveyed reference points",
        "x (m)",
        "y (m)",
        edges,
    );
    p.equal_axes = true;
    svg(&[p])
}
