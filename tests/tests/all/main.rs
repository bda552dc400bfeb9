//! The integration tests of the runtime and the models: one test binary, a module per model or
//! concern (`cargo test -p estimator-tests --test all car::` runs one module). The trybuild ui
//! cases are a binary of their own (`--test ui`). The insta snapshots are in `snapshots/` beside
//! this file, named after the module (`all__car__snapshot_compass.snap`).

mod ahrs;
mod book_generated;
mod car;
mod common;
mod coop;
mod crane;
mod gnss;
mod gnss_ephemeris;
mod gnss_ins;
mod gnss_rinex;
mod jacobians;
mod lever_arm;
mod shared_helpers;
mod snapshots;
mod strapdown;
mod tight;
mod toolkit_consistency;
mod toolkit_dynamic;
mod toolkit_fusion;
mod toolkit_iterated;
mod toolkit_monte_carlo;
mod toolkit_noise;
mod toolkit_smoother;
mod toolkit_ukf;
mod valid_models;
mod value_changing;
