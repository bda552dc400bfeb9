//! WiFi fingerprinting: a simulated building, the fingerprint map and its k nearest neighbours,
//! against multilateration on the ranges from RSSI.

use std::fmt::Write;

use estimator_core::nalgebra::Vector2;
use estimator_core::Result;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::multilateration::multilaterate;
use super::path_loss::{fit_path_loss, gauss, PathLoss, SHADOWING_STD, WIFI};
use crate::figure::{panel, series, svg};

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
