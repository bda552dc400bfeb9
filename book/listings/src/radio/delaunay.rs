//! Delaunay triangulation: interpolating a sparse fingerprint map.

use estimator_core::nalgebra::Vector2;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::fingerprint::{Building, FingerprintErrors, FingerprintMap};
use crate::figure::{panel, series, svg};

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
