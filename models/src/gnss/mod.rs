//! GNSS pseudorange positioning: RINEX reading, broadcast ephemeris, corrections, single-point
//! positioning by least squares and the EKF.

pub mod compressed;
pub mod corrections;
pub mod ephemeris;
pub mod geodesy;
pub mod positioning;
pub mod pseudorange;
pub mod rinex;
pub mod time;
