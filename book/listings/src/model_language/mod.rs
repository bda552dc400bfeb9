//! Listings of the part "The model language": a model declared from scratch, its simulator, its
//! filter, its Jacobians against a derivation on paper, and the runtime errors of the filter.
//!
//! The model is [`rover`]: a small ground robot that dead-reckons with a wheel odometer (its
//! speed) and a yaw gyro (its turn rate, with a bias), tracked by a radar at a known position
//! that measures its range and bearing, and optionally by a compass. It uses the main parts of
//! the language: a state with a random walk, an input with white noise, a plain helper
//! function, consts, a runtime parameter `dt` and a vector parameter, a vector measurement with
//! one σ per component and a scalar one without parameters.
//!
//! - [`simulate`] makes truth and sensor data with the model's own process function;
//! - [`run`] and [`filter`] filter them and return what the chapter prints ([`report`]) and
//!   draws ([`figure`]); [`compass_check`] filters the same data with and without the compass;
//! - [`nees_monte_carlo`] checks the filter's consistency over many seeds;
//! - [`hand_F`], [`hand_G`] and [`hand_H`] are the Jacobians derived on paper;
//! - [`jacobian_page`] prints the macro's own Jacobians;
//! - [`runtime_errors`] provokes each error of the runtime and prints it.
#![allow(non_snake_case)]

mod diagnostics;
mod jacobians_and_noise;
mod model;
mod tracking;

pub use diagnostics::*;
pub use jacobians_and_noise::*;
pub use model::rover;
pub use tracking::*;
