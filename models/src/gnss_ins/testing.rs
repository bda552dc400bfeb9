//! Simulated GNSS epochs the unit tests of the estimators share.

use estimator_core::nalgebra::Vector3;

use super::read::GnssEpoch;
use crate::strapdown::Nominal;

/// A car on a circle of radius `r` at speed `u` (clockwise seen from above, i.e. turning
/// right), from north: NED position and velocity at t, and the yaw rate u / r.
pub(super) fn circle(t: f64, r: f64, u: f64) -> (Vector3<f64>, Vector3<f64>) {
    let a = u / r * t;
    (
        Vector3::new(r * a.sin(), r * (1.0 - a.cos()), 0.0),
        Vector3::new(u * a.cos(), u * a.sin(), 0.0),
    )
}

pub(super) fn epoch(origin: &Nominal, t: f64, ned: Vector3<f64>, v: Vector3<f64>) -> GnssEpoch {
    GnssEpoch {
        t,
        lla: origin.displaced(&ned),
        q: 1,
        ns: 20,
        sd: Vector3::repeat(0.01),
        velocity: v,
        sdv: Vector3::repeat(0.05),
    }
}
