//! What the sensor chapters share: degrees, hours and a standard normal draw.

use std::f64::consts::PI;

use rand::Rng;
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;

/// Degrees to radians.
pub(super) const DEG: f64 = PI / 180.0;
/// Seconds in an hour.
pub(super) const HOUR: f64 = 3600.0;

/// One standard normal draw.
pub(super) fn gauss(rng: &mut ChaCha8Rng) -> f64 {
    rng.sample::<f64, _>(StandardNormal)
}
