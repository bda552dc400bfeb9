//! Epoch-by-epoch positioning from RINEX: single-point least squares with DOP, and the EKF through outages.
//!
//! Both solvers build the same measurement for every GPS satellite of an epoch that has an L1
//! C/A pseudorange P and a healthy broadcast ephemeris ([`prepare_epoch`]):
//!
//! - the transmit time t_tx = t_rx − P/c − δt_s (GPS time; the pseudorange *is* the clock
//!   difference, so no iteration on the geometry is needed), the satellite position s and clock
//!   δt_s (relativistic term included) at t_tx, minus the group delay TGD (L1 C/A);
//! - at a receiver position r: the travel time τ = |s − r|/c and s turned by the Earth's rotation
//!   during it ([`earth_rotation`]); azimuth, elevation, the Klobuchar delay I and the
//!   Saastamoinen delay T at r;
//! - the predicted pseudorange |R(−ω_e τ) s − r| + b − c (δt_s − TGD) + I + T, where
//!   |… − r| + b is [`pv::pseudorange`](crate::gnss::pseudorange::pv::pseudorange), the generated model's own value and Jacobian.
//!
//! [`solve_epoch`] is single-point positioning (SPP): weighted Gauss–Newton on (r, b)
//! ([`gauss_newton`](estimator_core::lsq::gauss_newton)) with the weights of [`Weighting`], the elevation mask, a χ² test on the
//! residuals and a GDOP limit, as RTKLIB's `pntpos` does with its default options. [`spp`] runs it
//! on every epoch of a file. [`run_ekf`] runs the [`pv`](crate::gnss::pseudorange::pv) filter over a file ([`PvFilter`], one
//! epoch at a time): one scalar update per satellite, an optional χ² gate, and prediction alone where an epoch gives nothing (or inside a
//! simulated outage), the covariance growing.
//!
//! No epoch panics: an epoch without a solution says why ([`NoSolution`]).
//!
//! # Example
//!
//! ```
//! use estimator_models::gnss::positioning::{enu_statistics, spp, SppOptions};
//! use estimator_models::gnss::rinex;
//! use estimator_core::nalgebra::Vector3;
//! use std::path::Path;
//!
//! let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../tests/data/gnss/rtklib-0759");
//! let obs = rinex::read_obs(&dir.join("07590920.05o")).unwrap();
//! let nav = rinex::read_nav(&dir.join("07590920.05n")).unwrap();
//! let solutions = spp(&obs, &nav, &SppOptions::default());
//! let reference = Vector3::new(-3976219.1868, 3382371.6036, 3652511.1412);
//! let errors: Vec<_> = solutions.iter().filter_map(|s| s.result.as_ref().ok())
//!     .map(|fix| fix.enu_error(&reference)).collect();
//! let stats = enu_statistics(&errors).unwrap();
//! assert!(stats.horizontal_rms < 1.5);
//! ```
#![allow(non_snake_case)]

use std::fmt;

use nalgebra::Vector3;

use super::corrections::{
    earth_rotation, klobuchar, saastamoinen, Weighting, RTKLIB_RELATIVE_HUMIDITY,
};
use super::ephemeris::{select, GpsEphemeris};
use super::geodesy::{az_el, ecef_to_geodetic, SPEED_OF_LIGHT};
use super::rinex::{NavFile, ObsEpoch, SatId, System};
use super::time::GpsTime;

mod compare;
mod ekf;
mod spp;
#[cfg(test)]
mod tests;

pub use compare::{enu_statistics, read_rtklib_pos, EnuStats, RtklibRow};
pub use ekf::{run_ekf, spp_and_ekf, EkfEpoch, EkfOptions, PvFilter, SppAndEkf};
pub use spp::{dop, solve_epoch, spp, Dop, EpochSolution, Fix, SatelliteUse};

/// Settings of the single-point solution. The defaults are RTKLIB 2.4.3's with the options of
/// the test data's README (broadcast ephemeris, Klobuchar, Saastamoinen, 15° mask, GPS only).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SppOptions {
    /// Elevation mask (rad); default 15°.
    pub elevation_mask: f64,
    /// Pseudorange variances; default [`Weighting::default`] (RTKLIB's).
    pub weighting: Weighting,
    /// Add the variance of the broadcast URA (rounded up to the ICD's table, as RTKLIB) of each
    /// satellite; default true.
    pub ephemeris_variance: bool,
    /// Apply the Klobuchar model (when the navigation header has α and β); default true.
    pub ionosphere: bool,
    /// Apply the Saastamoinen model; default true.
    pub troposphere: bool,
    /// Relative humidity of the Saastamoinen model; default 0.7 (RTKLIB's).
    pub humidity: f64,
    /// Largest GDOP accepted; default 30 (RTKLIB's `maxgdop`).
    pub max_gdop: f64,
    /// Probability of the χ² test on the weighted residual sum (RTKLIB: 0.999); `None` skips it.
    pub chi2_probability: Option<f64>,
}

impl Default for SppOptions {
    fn default() -> Self {
        SppOptions {
            elevation_mask: 15f64.to_radians(),
            weighting: Weighting::default(),
            ephemeris_variance: true,
            ionosphere: true,
            troposphere: true,
            humidity: RTKLIB_RELATIVE_HUMIDITY,
            max_gdop: 30.0,
            chi2_probability: Some(0.999),
        }
    }
}

/// Why an epoch has no solution.
#[derive(Debug, Clone, PartialEq)]
pub enum NoSolution {
    /// The epoch flag marks an event (flag > 1), not observations.
    Event(u8),
    /// Fewer usable satellites than unknowns (4) — without pseudorange, ephemeris, or above the
    /// mask.
    TooFewSatellites {
        /// Satellites that could be used.
        usable: usize,
    },
    /// The geometry is too weak: GDOP above the limit.
    Gdop(f64),
    /// The weighted residual sum fails the χ² test (an outlier or a bad model).
    Chi2 {
        /// Weighted sum of squared residuals.
        value: f64,
        /// The χ² quantile it exceeds.
        threshold: f64,
    },
    /// The least-squares solver failed (rank-deficient geometry, no convergence).
    Solver(estimator_core::Error),
}

impl fmt::Display for NoSolution {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            NoSolution::Event(flag) => write!(f, "epoch flag {flag} is an event, not observations"),
            NoSolution::TooFewSatellites { usable } => {
                write!(f, "{usable} usable satellites, at least 4 needed")
            }
            NoSolution::Gdop(g) => write!(f, "GDOP {g:.1} above the limit"),
            NoSolution::Chi2 { value, threshold } => write!(
                f,
                "weighted residual sum {value:.1} exceeds the χ² quantile {threshold:.1}"
            ),
            NoSolution::Solver(e) => write!(f, "least squares failed: {e}"),
        }
    }
}

impl std::error::Error for NoSolution {}

/// Why a satellite of an epoch is not used before any geometry enters.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Skipped {
    /// Not a GPS satellite.
    NotGps,
    /// No L1 C/A pseudorange.
    NoPseudorange,
    /// No healthy ephemeris within its validity.
    NoEphemeris,
}

/// One satellite of an epoch with everything that does not depend on the receiver position.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SatMeasurement {
    /// The satellite.
    pub sat: SatId,
    /// The L1 C/A pseudorange as read (m).
    pub pseudorange: f64,
    /// Transmit time (GPS time).
    pub transmit_time: GpsTime,
    /// Satellite position at the transmit time, ECEF of the transmit time (m).
    pub position: Vector3<f64>,
    /// Satellite velocity (m/s), ECEF.
    pub velocity: Vector3<f64>,
    /// c (δt_s − TGD) (m): the satellite clock correction of an L1 C/A pseudorange, with the
    /// relativistic term.
    pub clock: f64,
    /// Variance of the broadcast orbit and clock (m²): the URA rounded up to the ICD's table.
    pub ura_variance: f64,
}

/// The URA values of IS-GPS-200's table (m), index 0…14.
const URA_TABLE: [f64; 15] = [
    2.4, 3.4, 4.85, 6.85, 9.65, 13.65, 24.0, 48.0, 96.0, 192.0, 384.0, 768.0, 1536.0, 3072.0,
    6144.0,
];

pub(super) fn ura_variance(sv_accuracy: f64) -> f64 {
    let u = URA_TABLE
        .iter()
        .copied()
        .find(|&u| u >= sv_accuracy)
        .unwrap_or(6144.0);
    u * u
}

/// The satellites of an epoch with their transmit time, position and clock from the broadcast
/// ephemeris ([`SatMeasurement`]), and those that cannot be used, with the reason.
///
/// The transmit time is t_rx − P/c, corrected by the satellite clock (RTKLIB's `satposs`).
pub fn prepare_epoch(
    epoch: &ObsEpoch,
    ephemerides: &[GpsEphemeris],
) -> (Vec<SatMeasurement>, Vec<(SatId, Skipped)>) {
    let mut used = Vec::new();
    let mut skipped = Vec::new();
    for o in &epoch.observations {
        if o.sat.system != System::Gps {
            skipped.push((o.sat, Skipped::NotGps));
            continue;
        }
        let Some(pseudorange) = o.pseudorange_l1_ca().filter(|p| p.is_finite() && *p > 0.0) else {
            skipped.push((o.sat, Skipped::NoPseudorange));
            continue;
        };
        // ANCHOR: real_spp_prepare
        let t0 = epoch.time.add_seconds(-pseudorange / SPEED_OF_LIGHT);
        let Some(eph) = select(ephemerides, o.sat, t0) else {
            skipped.push((o.sat, Skipped::NoEphemeris));
            continue;
        };
        let dts = eph.state_at(t0).clock_bias;
        let transmit_time = t0.add_seconds(-dts);
        let s = eph.state_at(transmit_time);
        if !(s.position.iter().all(|v| v.is_finite()) && s.clock_bias.is_finite()) {
            skipped.push((o.sat, Skipped::NoEphemeris));
            continue;
        }
        used.push(SatMeasurement {
            sat: o.sat,
            pseudorange,
            transmit_time,
            position: s.position,
            velocity: s.velocity,
            clock: SPEED_OF_LIGHT * (s.clock_bias - s.tgd),
            ura_variance: ura_variance(eph.sv_accuracy),
        });
        // ANCHOR_END: real_spp_prepare
    }
    (used, skipped)
}

/// A satellite's geometry and corrections seen from a receiver position.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LineOfSight {
    /// The satellite position in the ECEF frame of the receive time (Sagnac applied) (m).
    pub sat: Vector3<f64>,
    /// Azimuth (rad).
    pub az: f64,
    /// Elevation (rad).
    pub el: f64,
    /// Klobuchar L1 delay (m), 0 when not applied.
    pub iono: f64,
    /// Saastamoinen delay (m), 0 when not applied.
    pub tropo: f64,
}

/// The Klobuchar coefficients of a navigation file, if it has both.
pub(super) fn iono_params(nav: &NavFile) -> Option<([f64; 4], [f64; 4])> {
    nav.klobuchar()
}

/// Geometry and corrections of `m` seen from `r` at receive time `t` (corrections only when
/// `corrections` and r is near the Earth's surface, as RTKLIB).
pub fn line_of_sight(
    m: &SatMeasurement,
    r: &Vector3<f64>,
    t: GpsTime,
    iono: Option<&([f64; 4], [f64; 4])>,
    options: &SppOptions,
    corrections: bool,
) -> LineOfSight {
    // ANCHOR: real_spp_los_geometry
    let tau = (m.position - r).norm() / SPEED_OF_LIGHT;
    let sat = earth_rotation(&m.position, tau);
    let ae = az_el(r, &sat);
    let g = ecef_to_geodetic(r);
    let near_surface = (-1000.0..=1e5).contains(&g.h);
    let iono_delay = match iono {
        Some((a, b)) if corrections && options.ionosphere && near_surface => {
            klobuchar(a, b, g.lat, g.lon, ae.az, ae.el, t.tow)
        }
        _ => 0.0,
    };
    let tropo = if corrections && options.troposphere {
        saastamoinen(g.lat, g.h, ae.el, options.humidity)
    } else {
        0.0
    };
    // ANCHOR_END: real_spp_los_geometry
    LineOfSight {
        sat,
        az: ae.az,
        el: ae.el,
        iono: iono_delay,
        tropo,
    }
}
