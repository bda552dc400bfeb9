//! Listings of the chapter "Radio positioning: UWB, WiFi, cellular and signals of opportunity":
//! the log-distance path-loss model with a seeded simulator, its least-squares fit, ranging from
//! RSSI and its lognormal error, multilateration by Gauss–Newton with its DOP, WiFi
//! fingerprinting by k nearest neighbours over a simulated building, and an EKF on UWB ranges
//! declared with `#[model]`.
#![allow(non_snake_case)]

mod delaunay;
mod fingerprint;
mod multilateration;
mod path_loss;
mod uwb;

pub use delaunay::*;
pub use fingerprint::*;
pub use multilateration::*;
pub use path_loss::*;
pub use uwb::*;
