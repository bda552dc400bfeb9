//! The frames of a run (the IMU-to-body rotation, ECEF, the local NED of the evaluation) and
//! numpy's percentile, which the evaluation, the diagnostics and the run share.

use estimator_core::nalgebra::{Matrix3, Vector3};

use super::read::GnssEpoch;
use crate::strapdown::error_state;

/// Groves' `Euler_to_CTM(roll, pitch, yaw)`, angles in rad: the rotation matrix C with
/// v_b = C v_a for a frame b reached from a by yaw about z, then pitch about y, then roll about
/// x. As an IMU-to-body rotation ([`RunConfig::c_bi`](super::RunConfig::c_bi)), f_body = C f_imu.
pub fn euler_to_ctm(roll: f64, pitch: f64, yaw: f64) -> Matrix3<f64> {
    let (sr, cr) = roll.sin_cos();
    let (sp, cp) = pitch.sin_cos();
    let (sy, cy) = yaw.sin_cos();
    Matrix3::new(
        cp * cy,
        cp * sy,
        -sp,
        -cr * sy + sr * sp * cy,
        cr * cy + sr * sp * sy,
        sr * cp,
        sr * sy + cr * sp * cy,
        -sr * cy + cr * sp * sy,
        cr * cp,
    )
}

/// WGS84 geodetic (rad, rad, m) to ECEF (m).
pub fn lla_to_ecef(lla: &Vector3<f64>) -> Vector3<f64> {
    let (a, e2) = (error_state::A, error_state::E2);
    let (sl, cl) = lla.x.sin_cos();
    let (so, co) = lla.y.sin_cos();
    let rn = a / (1.0 - e2 * sl * sl).sqrt();
    Vector3::new(
        (rn + lla.z) * cl * co,
        (rn + lla.z) * cl * so,
        (rn * (1.0 - e2) + lla.z) * sl,
    )
}

/// Local NED coordinates about a fixed origin (the README's evaluation frame: ECEF offsets
/// rotated at the origin's latitude and longitude).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LocalNed {
    origin: Vector3<f64>,
    R: Matrix3<f64>,
}

impl LocalNed {
    /// The frame about `lla`.
    pub fn new(lla: &Vector3<f64>) -> LocalNed {
        let (sl, cl) = lla.x.sin_cos();
        let (so, co) = lla.y.sin_cos();
        LocalNed {
            origin: lla_to_ecef(lla),
            R: Matrix3::new(
                -sl * co,
                -sl * so,
                cl,
                -so,
                co,
                0.0,
                -cl * co,
                -cl * so,
                -sl,
            ),
        }
    }

    /// The NED coordinates (m) of `lla`.
    pub fn ned(&self, lla: &Vector3<f64>) -> Vector3<f64> {
        self.R * (lla_to_ecef(lla) - self.origin)
    }
}

/// numpy's default (linear) percentile `p` (0–100) of `values`; NaN if empty.
pub fn percentile(values: &[f64], p: f64) -> f64 {
    if values.is_empty() {
        return f64::NAN;
    }
    let mut v = values.to_vec();
    v.sort_by(f64::total_cmp);
    let pos = p / 100.0 * (v.len() - 1) as f64;
    let lo = pos.floor() as usize;
    let hi = (lo + 1).min(v.len() - 1);
    v[lo] + (v[hi] - v[lo]) * (pos - lo as f64)
}

/// The GNSS positions in NED about the first epoch (m); empty for no epochs.
pub(super) fn ned_positions(gnss: &[GnssEpoch]) -> Vec<Vector3<f64>> {
    let Some(first) = gnss.first() else {
        return Vec::new();
    };
    let frame = LocalNed::new(&first.lla);
    gnss.iter().map(|g| frame.ned(&g.lla)).collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::strapdown::Nominal;
    use approx::assert_relative_eq;

    #[test]
    fn euler_to_ctm_gives_the_readme_matrix() {
        // drive-0708's README: Euler_to_CTM(180°, −6.79°, 185.35°).
        let c = euler_to_ctm(
            180f64.to_radians(),
            (-6.79f64).to_radians(),
            185.35f64.to_radians(),
        );
        let readme = Matrix3::new(
            -0.988660, -0.092586, 0.118231, -0.093239, 0.995644, 0.000000, -0.117716, -0.011024,
            -0.992986,
        );
        assert!((c - readme).abs().max() < 1e-6, "{c}");
        assert_relative_eq!(
            euler_to_ctm(std::f64::consts::PI, 0.0, std::f64::consts::PI),
            Matrix3::from_diagonal(&Vector3::new(-1.0, 1.0, -1.0)),
            epsilon = 1e-15
        );
    }

    #[test]
    fn percentile_is_numpys_linear() {
        // numpy.percentile([1, 2, 3, 4], 95) = 3.85.
        assert_relative_eq!(
            percentile(&[4.0, 1.0, 3.0, 2.0], 95.0),
            3.85,
            epsilon = 1e-12
        );
        assert_relative_eq!(percentile(&[7.0], 95.0), 7.0);
    }

    #[test]
    fn local_ned_of_a_displaced_point() {
        let o = Vector3::new(0.7, -1.8, 1600.0);
        let frame = LocalNed::new(&o);
        let n = Nominal::at_rest(o.x, o.y, o.z);
        let d = Vector3::new(30.0, -20.0, 5.0);
        assert!((frame.ned(&n.displaced(&d)) - d).norm() < 1e-3);
    }
}
