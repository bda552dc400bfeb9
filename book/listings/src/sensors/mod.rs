//! Listings of the part *Sensors*: dead reckoning with a compass and an odometer and how its error
//! grows; what an accelerometer reads (specific force) and the frames it reads in; what a gyro on
//! a table reads (the Earth rate); and how each error of an inertial sensor grows into a position
//! error, simulated with the strapdown mechanisation of [`estimator_models::strapdown`] and
//! checked against the closed forms.
//!
//! Every function that returns a `String` renders an output or a figure of the chapters
//! `sensors-*.md`; `tests/sensors.rs` checks them against the closed forms and against the
//! committed copies in `book/src/generated/`.
#![allow(non_snake_case)]

mod accelerometer;
mod dead_reckoning;
mod errors;
mod gyroscope;
mod shared;

pub use accelerometer::*;
pub use dead_reckoning::*;
pub use errors::*;
pub use gyroscope::*;
