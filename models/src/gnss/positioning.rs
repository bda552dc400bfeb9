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
//!   |… − r| + b is [`pv::pseudorange`], the generated model's own value and Jacobian.
//!
//! [`solve_epoch`] is single-point positioning (SPP): weighted Gauss–Newton on (r, b)
//! ([`gauss_newton`]) with the weights of [`Weighting`], the elevation mask, a χ² test on the
//! residuals and a GDOP limit, as RTKLIB's `pntpos` does with its default options. [`spp`] runs it
//! on every epoch of a file. [`run_ekf`] runs the [`pv`] filter over a file ([`PvFilter`], one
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

use estimator_core::gating::Gate;
use estimator_core::lsq::{gauss_newton, GaussNewtonOptions};
use estimator_core::run_loop::{self, Source, Step};
use estimator_core::{chi2, Ekf, Measurement, Update};
use nalgebra::{DMatrix, DVector, Matrix1, Matrix4, SMatrix, SVector, Vector1, Vector3};

use super::corrections::{
    earth_rotation, klobuchar, saastamoinen, Weighting, RTKLIB_RELATIVE_HUMIDITY,
};
use super::ephemeris::{select, GpsEphemeris};
use super::geodesy::{az_el, ecef_to_enu, ecef_to_geodetic, enu_rotation, SPEED_OF_LIGHT};
use super::pseudorange::{discrete_q, pv, ProcessNoiseDensities};
use super::rinex::{NavFile, ObsEpoch, ObsFile, SatId, System};
use super::time::GpsTime;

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

fn ura_variance(sv_accuracy: f64) -> f64 {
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
fn iono_params(nav: &NavFile) -> Option<([f64; 4], [f64; 4])> {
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

/// Dilution of precision of a geometry.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Dop {
    /// Geometric: √tr (GᵀG)⁻¹.
    pub gdop: f64,
    /// Position: √(q_E + q_N + q_U).
    pub pdop: f64,
    /// Horizontal: √(q_E + q_N).
    pub hdop: f64,
    /// Vertical: √q_U.
    pub vdop: f64,
}

/// DOP from the azimuths and elevations (rad) of the satellites used: G has the rows
/// (cos el sin az, cos el cos az, sin el, 1) in ENU plus the clock, Q = (GᵀG)⁻¹ unweighted.
/// `None` for fewer than 4 satellites or a singular geometry.
///
/// # Example
///
/// ```
/// use approx::assert_relative_eq;
/// use estimator_models::gnss::positioning;
///
/// // One satellite at the zenith and three at 0° elevation, 120° apart.
/// let d = positioning::dop(&[(0.0, 90f64.to_radians()), (0.0, 0.0), (2.0944, 0.0), (4.1888, 0.0)]).unwrap();
/// // GᵀG: 3/2 on E and N; [[1, 1], [1, 4]] on (U, clock). So HDOP = √(2·2/3), VDOP = √(4/3).
/// assert_relative_eq!(d.hdop, (4.0f64 / 3.0).sqrt(), epsilon = 1e-4);
/// assert_relative_eq!(d.vdop, (4.0f64 / 3.0).sqrt(), epsilon = 1e-4);
/// ```
pub fn dop(az_el: &[(f64, f64)]) -> Option<Dop> {
    if az_el.len() < 4 {
        return None;
    }
    let mut N = Matrix4::<f64>::zeros();
    for &(az, el) in az_el {
        let g = nalgebra::Vector4::new(el.cos() * az.sin(), el.cos() * az.cos(), el.sin(), 1.0);
        N += g * g.transpose();
    }
    let Q = N.try_inverse()?;
    let d = Q.diagonal();
    if d.iter().any(|v| !(v.is_finite() && *v >= 0.0)) {
        return None;
    }
    Some(Dop {
        gdop: d.sum().sqrt(),
        pdop: (d[0] + d[1] + d[2]).sqrt(),
        hdop: (d[0] + d[1]).sqrt(),
        vdop: d[2].sqrt(),
    })
}

/// One satellite as used in a fix.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SatelliteUse {
    /// The satellite.
    pub sat: SatId,
    /// Its line of sight at the fix.
    pub los: LineOfSight,
    /// The variance it was weighted with (m²).
    pub variance: f64,
    /// Its residual z − h(x̂) (m).
    pub residual: f64,
}

/// A single-point solution.
#[derive(Debug, Clone, PartialEq)]
pub struct Fix {
    /// The receive time (the epoch's time tag).
    pub time: GpsTime,
    /// ECEF position (m).
    pub position: Vector3<f64>,
    /// Receiver clock bias c δt (m).
    pub clock_bias: f64,
    /// Covariance of (x, y, z, b) from the weights.
    pub covariance: Matrix4<f64>,
    /// The DOP of the satellites used.
    pub dop: Dop,
    /// The satellites used.
    pub satellites: Vec<SatelliteUse>,
    /// Weighted sum of squared residuals.
    pub chi2: f64,
    /// Gauss–Newton iterations of the final solve.
    pub iterations: usize,
}

impl Fix {
    /// The ENU error of the position against a reference ECEF point, in the reference's frame.
    pub fn enu_error(&self, reference: &Vector3<f64>) -> Vector3<f64> {
        ecef_to_enu(&self.position, reference)
    }
}

/// The state vector of [`pv`] with position r, bias b and zero velocity and drift.
fn pv_state(r: &Vector3<f64>, b: f64) -> SVector<f64, 8> {
    let mut x = SVector::<f64, 8>::zeros();
    x.fixed_rows_mut::<3>(0).copy_from(r);
    x[pv::State::B] = b;
    x
}

/// Weighted Gauss–Newton on (r, b) over the satellites `sats`, corrections at each iterate.
fn solve(
    sats: &[SatMeasurement],
    x0: &DVector<f64>,
    t: GpsTime,
    iono: Option<&([f64; 4], [f64; 4])>,
    options: &SppOptions,
    corrections: bool,
    weights: &DVector<f64>,
) -> Result<estimator_core::GaussNewtonSolution, estimator_core::Error> {
    let m = sats.len();
    let z = DVector::from_iterator(m, sats.iter().map(|s| s.pseudorange));
    let model = |x: &DVector<f64>| {
        let r = Vector3::new(x[0], x[1], x[2]);
        let xs = pv_state(&r, x[3]);
        let mut h = DVector::zeros(m);
        let mut J = DMatrix::zeros(m, 4);
        for (i, s) in sats.iter().enumerate() {
            let los = line_of_sight(s, &r, t, iono, options, corrections);
            // ANCHOR: real_spp_predicted
            let o = pv::Pseudorange.observe(&xs, &pv::PseudorangeParams { sat: los.sat });
            h[i] = o.z[0] - s.clock + los.iono + los.tropo;
            for j in 0..3 {
                J[(i, j)] = o.H[(0, j)];
            }
            J[(i, 3)] = o.H[(0, pv::State::B)];
            // ANCHOR_END: real_spp_predicted
        }
        (h, J)
    };
    let gn = GaussNewtonOptions {
        max_iter: 20,
        tol: 1e-12,
    };
    gauss_newton(model, x0, &z, weights, &gn)
}

/// Single-point positioning of one epoch.
///
/// First a rough solve from the Earth's centre with every satellite, unit weights and no
/// atmospheric corrections (Gauss–Newton converges from there for GPS geometry); then, at that
/// position, the elevation mask and the weights are fixed and the weighted solve is repeated
/// with the corrections evaluated at each iterate. The fix is refused if the GDOP exceeds the
/// limit or the weighted residual sum fails the χ² test.
///
/// # Example
///
/// ```
/// use estimator_models::gnss::positioning::{solve_epoch, SppOptions};
/// use estimator_models::gnss::rinex;
/// use std::path::Path;
///
/// let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../tests/data/gnss/rtklib-0759");
/// let obs = rinex::read_obs(&dir.join("07590920.05o")).unwrap();
/// let nav = rinex::read_nav(&dir.join("07590920.05n")).unwrap();
/// let fix = solve_epoch(&obs.epochs[0], &nav, &SppOptions::default()).unwrap();
/// assert!(fix.dop.pdop < 5.0 && fix.satellites.len() >= 6);
/// ```
pub fn solve_epoch(
    epoch: &ObsEpoch,
    nav: &NavFile,
    options: &SppOptions,
) -> Result<Fix, NoSolution> {
    if epoch.flag > 1 {
        return Err(NoSolution::Event(epoch.flag));
    }
    let (sats, _) = prepare_epoch(epoch, &nav.ephemerides);
    if sats.len() < 4 {
        return Err(NoSolution::TooFewSatellites { usable: sats.len() });
    }
    let iono = iono_params(nav);
    let t = epoch.time;
    // ANCHOR: real_spp_solve
    // Rough position from the centre, all satellites, no corrections.
    let ones = DVector::from_element(sats.len(), 1.0);
    let rough = solve(&sats, &DVector::zeros(4), t, None, options, false, &ones)
        .map_err(NoSolution::Solver)?;
    let r0 = Vector3::new(rough.x[0], rough.x[1], rough.x[2]);
    // Mask and weights at the rough position.
    let mut kept = Vec::new();
    let mut variances = Vec::new();
    for s in &sats {
        let los = line_of_sight(s, &r0, t, iono.as_ref(), options, true);
        if los.el < options.elevation_mask {
            continue;
        }
        let mut var = options.weighting.variance(los.el, los.iono);
        if options.ephemeris_variance {
            var += s.ura_variance;
        }
        kept.push(*s);
        variances.push(var);
    }
    if kept.len() < 4 {
        return Err(NoSolution::TooFewSatellites { usable: kept.len() });
    }
    let weights = DVector::from_iterator(kept.len(), variances.iter().map(|v| 1.0 / v));
    let sol = solve(&kept, &rough.x, t, iono.as_ref(), options, true, &weights)
        .map_err(NoSolution::Solver)?;
    let r = Vector3::new(sol.x[0], sol.x[1], sol.x[2]);
    // ANCHOR_END: real_spp_solve
    let satellites: Vec<SatelliteUse> = kept
        .iter()
        .zip(&variances)
        .zip(sol.residuals.iter())
        .map(|((s, &variance), &residual)| SatelliteUse {
            sat: s.sat,
            los: line_of_sight(s, &r, t, iono.as_ref(), options, true),
            variance,
            residual,
        })
        .collect();
    let azel: Vec<(f64, f64)> = satellites.iter().map(|s| (s.los.az, s.los.el)).collect();
    let d = dop(&azel).ok_or(NoSolution::Gdop(f64::INFINITY))?;
    if d.gdop.is_nan() || d.gdop > options.max_gdop {
        return Err(NoSolution::Gdop(d.gdop));
    }
    if let Some(p) = options.chi2_probability {
        if kept.len() > 4 {
            let threshold = chi2::quantile(kept.len() - 4, p).map_err(NoSolution::Solver)?;
            if sol.chi2 > threshold {
                return Err(NoSolution::Chi2 {
                    value: sol.chi2,
                    threshold,
                });
            }
        }
    }
    let covariance = Matrix4::from_fn(|i, j| sol.covariance[(i, j)]);
    Ok(Fix {
        time: t,
        position: r,
        clock_bias: sol.x[3],
        covariance,
        dop: d,
        satellites,
        chi2: sol.chi2,
        iterations: sol.iterations,
    })
}

/// The solution (or the reason for none) of one epoch.
#[derive(Debug, Clone, PartialEq)]
pub struct EpochSolution {
    /// The epoch's time tag.
    pub time: GpsTime,
    /// The fix, or why there is none.
    pub result: Result<Fix, NoSolution>,
}

/// Single-point positioning of every epoch of an observation file.
pub fn spp(obs: &ObsFile, nav: &NavFile, options: &SppOptions) -> Vec<EpochSolution> {
    obs.epochs
        .iter()
        .map(|e| EpochSolution {
            time: e.time,
            result: solve_epoch(e, nav, options),
        })
        .collect()
}

/// Mean, standard deviation and RMS of a set of ENU errors.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EnuStats {
    /// Number of errors.
    pub n: usize,
    /// Mean per axis (E, N, U) (m).
    pub mean: Vector3<f64>,
    /// Population standard deviation per axis (ddof = 0) (m).
    pub std: Vector3<f64>,
    /// RMS per axis (m).
    pub rms: Vector3<f64>,
    /// Horizontal RMS √(rms_E² + rms_N²) (m).
    pub horizontal_rms: f64,
    /// 3D RMS (m).
    pub rms_3d: f64,
}

/// The statistics of a set of ENU errors; `None` if empty.
///
/// # Example
///
/// ```
/// use approx::assert_relative_eq;
/// use estimator_core::nalgebra::Vector3;
/// use estimator_models::gnss::positioning::enu_statistics;
///
/// let s = enu_statistics(&[Vector3::new(1.0, 0.0, 2.0), Vector3::new(-1.0, 0.0, 4.0)]).unwrap();
/// assert_relative_eq!(s.mean, Vector3::new(0.0, 0.0, 3.0));
/// assert_relative_eq!(s.std, Vector3::new(1.0, 0.0, 1.0));
/// assert_relative_eq!(s.horizontal_rms, 1.0);
/// ```
pub fn enu_statistics(errors: &[Vector3<f64>]) -> Option<EnuStats> {
    if errors.is_empty() {
        return None;
    }
    let n = errors.len() as f64;
    let mean = errors.iter().sum::<Vector3<f64>>() / n;
    let var = errors
        .iter()
        .map(|e| (e - mean).component_mul(&(e - mean)))
        .sum::<Vector3<f64>>()
        / n;
    let ms = errors
        .iter()
        .map(|e| e.component_mul(e))
        .sum::<Vector3<f64>>()
        / n;
    Some(EnuStats {
        n: errors.len(),
        mean,
        std: var.map(f64::sqrt),
        rms: ms.map(f64::sqrt),
        horizontal_rms: (ms.x + ms.y).sqrt(),
        rms_3d: ms.sum().sqrt(),
    })
}

/// Settings of [`run_ekf`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EkfOptions {
    /// The measurement side (mask, weights, corrections), shared with SPP.
    pub spp: SppOptions,
    /// Process noise densities; default: a nearly static receiver (q_v = 10⁻⁴ m²/s³) and the
    /// TCXO of [`pv`].
    pub noise: ProcessNoiseDensities,
    /// Initial velocity σ (m/s); default 1.
    pub initial_velocity_std: f64,
    /// Initial clock drift σ (m/s); default 1000 (a receiver's drift is unknown to a few ppm).
    pub initial_drift_std: f64,
    /// χ² gate probability of each scalar update; `None` fuses everything. Default 0.9999.
    pub gate: Option<f64>,
    /// A simulated outage: no measurement is fused from `start` for `duration` seconds.
    pub outage: Option<(GpsTime, f64)>,
}

impl Default for EkfOptions {
    fn default() -> Self {
        EkfOptions {
            spp: SppOptions::default(),
            noise: ProcessNoiseDensities::from_allan(1e-4, 2e-19, 2e-20),
            initial_velocity_std: 1.0,
            initial_drift_std: 1000.0,
            gate: Some(0.9999),
            outage: None,
        }
    }
}

/// The filter at one epoch, after its updates (or its prediction alone).
#[derive(Debug, Clone, PartialEq)]
pub struct EkfEpoch {
    /// The epoch's time tag.
    pub time: GpsTime,
    /// The state (p, v, b, d).
    pub x: SVector<f64, 8>,
    /// The standard deviations of the state.
    pub sigma: SVector<f64, 8>,
    /// Satellites fused.
    pub used: usize,
    /// Satellites refused by the gate.
    pub rejected: usize,
    /// No measurement was fused (outage, or nothing usable).
    pub predicted_only: bool,
}

impl EkfEpoch {
    /// The position.
    pub fn position(&self) -> Vector3<f64> {
        Vector3::new(self.x[0], self.x[1], self.x[2])
    }

    /// The ENU error of the position against a reference ECEF point.
    pub fn enu_error(&self, reference: &Vector3<f64>) -> Vector3<f64> {
        ecef_to_enu(&self.position(), reference)
    }

    /// The position σ in ENU at the estimate: √diag(R P_pp Rᵀ) (m), from the full P.
    pub fn enu_sigma(&self, P: &SMatrix<f64, 8, 8>) -> Vector3<f64> {
        let g = ecef_to_geodetic(&self.position());
        let R = enu_rotation(g.lat, g.lon);
        let Ppp = P.fixed_view::<3, 3>(0, 0).into_owned();
        (R * Ppp * R.transpose()).diagonal().map(f64::sqrt)
    }
}

/// The [`pv`] EKF over a whole file.
///
/// Started at the first epoch with a single-point fix: x = (r, 0, b, 0) with the fix's
/// covariance, velocity σ and drift σ from the options. Then at each epoch: predict over the
/// time since the previous one with the exact [`discrete_q`] (when it is positive: an epoch at
/// the previous one's time is fused without a prediction), and — outside the outage — fuse the
/// satellites above the mask one scalar pseudorange at a time (corrections and Sagnac at the
/// current estimate, R from the weights), each behind the χ² gate if one is set. An epoch with
/// nothing usable is a prediction only. Errors of the filter (a non-finite reading, a refused
/// update) leave it unchanged and skip that satellite. The epochs go through
/// [the run loop](estimator_core::run_loop) ([`spp_and_ekf`] is the same pass with the
/// single-point solution of every epoch).
///
/// Returns `Err` if no epoch gives a first fix (the last epoch's reason), or if the first fix
/// does not start the filter ([`PvFilter::start`]).
///
/// # Example
///
/// ```
/// use estimator_models::gnss::positioning::{run_ekf, EkfOptions};
/// use estimator_models::gnss::rinex;
/// use std::path::Path;
///
/// let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../tests/data/gnss/rtklib-0759");
/// let obs = rinex::read_obs(&dir.join("07590920.05o")).unwrap();
/// let nav = rinex::read_nav(&dir.join("07590920.05n")).unwrap();
/// let (epochs, _) = run_ekf(&obs, &nav, &EkfOptions::default()).unwrap();
/// assert_eq!(epochs.len(), obs.epochs.len());
/// ```
pub fn run_ekf(
    obs: &ObsFile,
    nav: &NavFile,
    options: &EkfOptions,
) -> Result<(Vec<EkfEpoch>, Vec<SMatrix<f64, 8, 8>>), NoSolution> {
    let run = pass(obs, nav, options, false);
    match run.ekf_not_started {
        Some(e) => Err(e),
        None => Ok((run.ekf, run.P)),
    }
}

/// Single-point positioning of every epoch ([`spp`]) and the pv EKF over them ([`run_ekf`]), in
/// one pass over the epochs on [the run loop](estimator_core::run_loop).
///
/// # Example
///
/// ```
/// use estimator_models::gnss::positioning::{run_ekf, spp, spp_and_ekf, EkfOptions};
/// use estimator_models::gnss::rinex;
/// use std::path::Path;
///
/// let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../tests/data/gnss/rtklib-0759");
/// let obs = rinex::read_obs(&dir.join("07590920.05o")).unwrap();
/// let nav = rinex::read_nav(&dir.join("07590920.05n")).unwrap();
/// let options = EkfOptions::default();
/// let run = spp_and_ekf(&obs, &nav, &options);
/// assert_eq!(run.spp, spp(&obs, &nav, &options.spp));
/// assert_eq!((run.ekf, run.P), run_ekf(&obs, &nav, &options).unwrap());
/// assert_eq!(run.ekf_not_started, None);
/// ```
pub fn spp_and_ekf(obs: &ObsFile, nav: &NavFile, options: &EkfOptions) -> SppAndEkf {
    pass(obs, nav, options, true)
}

/// What [`spp_and_ekf`] returns.
#[derive(Debug, Clone, PartialEq)]
pub struct SppAndEkf {
    /// The single-point solution of every epoch.
    pub spp: Vec<EpochSolution>,
    /// The EKF's epochs, from the first with a fix on (empty if it did not start).
    pub ekf: Vec<EkfEpoch>,
    /// The EKF's covariance at each of its epochs.
    pub P: Vec<SMatrix<f64, 8, 8>>,
    /// Why the EKF did not start: no epoch gives a first fix (the last epoch's reason), or the
    /// first fix did not start it ([`PvFilter::start`]).
    pub ekf_not_started: Option<NoSolution>,
}

/// The pass over the epochs: the EKF, and the single-point solution of every epoch if `spp`
/// (else [`SppAndEkf::spp`] is empty, and only the epochs until the EKF starts are solved).
fn pass(obs: &ObsFile, nav: &NavFile, options: &EkfOptions, spp: bool) -> SppAndEkf {
    let mut step = Epochs {
        obs,
        nav,
        options,
        spp,
        pv: Pv::Waiting(NoSolution::TooFewSatellites { usable: 0 }),
    };
    let Ok(run) = run_loop::run(obs, &mut step, &mut |_| {});
    let mut out = SppAndEkf {
        spp: Vec::with_capacity(if spp { run.out.len() } else { 0 }),
        ekf: Vec::with_capacity(run.out.len()),
        P: Vec::with_capacity(run.out.len()),
        ekf_not_started: match step.pv {
            Pv::Waiting(e) | Pv::Failed(e) => Some(e),
            Pv::Running(_) => None,
        },
    };
    for (fix, ekf) in run.out {
        out.spp.extend(fix);
        if let Some((e, P)) = ekf {
            out.ekf.push(e);
            out.P.push(P);
        }
    }
    out
}

impl Source for ObsFile {
    fn len(&self) -> usize {
        self.epochs.len()
    }

    /// Seconds since the GPS epoch.
    fn time(&self, k: usize) -> f64 {
        let t = &self.epochs[k].time;
        f64::from(t.week) * 604_800.0 + t.tow
    }

    /// [`GpsTime::diff`] of the two epochs' time tags.
    fn interval(&self, k: usize) -> f64 {
        self.epochs[k].time.diff(&self.epochs[k - 1].time)
    }
}

/// The pv EKF before, during and after its start.
enum Pv {
    /// No epoch has given a fix yet: the last epoch's reason.
    Waiting(NoSolution),
    Running(Box<PvFilter>),
    /// The first fix did not start it ([`PvFilter::start`]); it stays stopped.
    Failed(NoSolution),
}

/// The step over the epochs of an observation file: the single-point fix of each epoch
/// ([`solve_epoch`], as [`spp`] computes it; only until the EKF starts unless `spp`), and the
/// pv EKF: started at the first epoch with a fix, then predicted from epoch to epoch and
/// updated with each.
struct Epochs<'a> {
    obs: &'a ObsFile,
    nav: &'a NavFile,
    options: &'a EkfOptions,
    spp: bool,
    pv: Pv,
}

impl Step for Epochs<'_> {
    /// The epoch's fix (if computed), and the EKF's epoch with its covariance once it runs.
    type Out = (
        Option<EpochSolution>,
        Option<(EkfEpoch, SMatrix<f64, 8, 8>)>,
    );
    type Error = std::convert::Infallible;

    fn predict(&mut self, _: usize, dt: f64) -> Result<(), Self::Error> {
        if let Pv::Running(f) = &mut self.pv {
            f.predict(dt);
        }
        Ok(())
    }

    fn fuse(&mut self, k: usize) -> Result<Self::Out, Self::Error> {
        let epoch = &self.obs.epochs[k];
        let waiting = matches!(self.pv, Pv::Waiting(_));
        let result = (self.spp || waiting).then(|| solve_epoch(epoch, self.nav, &self.options.spp));
        if let (Pv::Waiting(last), Some(fix)) = (&mut self.pv, &result) {
            match fix {
                Ok(fix) => {
                    self.pv = match PvFilter::start(fix, self.nav, self.options) {
                        Ok(f) => Pv::Running(Box::new(f)),
                        Err(e) => Pv::Failed(e),
                    }
                }
                Err(e) => *last = e.clone(),
            }
        }
        let ekf = match &mut self.pv {
            Pv::Running(f) => Some((f.update(epoch, self.nav), *f.covariance())),
            _ => None,
        };
        let spp = result.filter(|_| self.spp).map(|result| EpochSolution {
            time: epoch.time,
            result,
        });
        Ok((spp, ekf))
    }
}

/// The [`pv`] EKF of [`run_ekf`], one epoch at a time: started from a first fix, predicted
/// over the time from one epoch to the next, updated with each epoch's pseudoranges.
#[derive(Debug, Clone)]
pub struct PvFilter {
    ekf: Ekf<8>,
    gate: Option<Gate>,
    iono: Option<([f64; 4], [f64; 4])>,
    options: EkfOptions,
}

impl PvFilter {
    /// The filter at the single-point fix `fix`: x = (r, 0, b, 0) with the fix's covariance,
    /// velocity σ and drift σ from the options; the ionosphere of `nav`.
    ///
    /// Fails (as [`NoSolution::Solver`]) if the fix's covariance is not one or the gate
    /// probability is out of range.
    pub fn start(fix: &Fix, nav: &NavFile, options: &EkfOptions) -> Result<PvFilter, NoSolution> {
        let mut P0 = SMatrix::<f64, 8, 8>::zeros();
        for i in 0..3 {
            for j in 0..3 {
                P0[(i, j)] = fix.covariance[(i, j)];
            }
            P0[(i, pv::State::B)] = fix.covariance[(i, 3)];
            P0[(pv::State::B, i)] = fix.covariance[(3, i)];
            P0[(i + 3, i + 3)] = options.initial_velocity_std.powi(2);
        }
        P0[(pv::State::B, pv::State::B)] = fix.covariance[(3, 3)];
        P0[(pv::State::D, pv::State::D)] = options.initial_drift_std.powi(2);
        let ekf =
            Ekf::new(pv_state(&fix.position, fix.clock_bias), P0).map_err(NoSolution::Solver)?;
        let gate = match options.gate {
            Some(p) => Some(Gate::new(p).map_err(NoSolution::Solver)?),
            None => None,
        };
        Ok(PvFilter {
            ekf,
            gate,
            iono: iono_params(nav),
            options: *options,
        })
    }

    /// Predicts over `dt` (s) with the exact [`discrete_q`]; a failing prediction (dt ≤ 0 or
    /// non-finite) leaves the filter where it was.
    pub fn predict(&mut self, dt: f64) {
        let Q = discrete_q(dt, &self.options.noise);
        let _ = self
            .ekf
            .predict_with_q(&pv::Step, &SVector::zeros(), &pv::StepParams { dt }, &Q);
    }

    /// Fuses `epoch` (unless it is in the outage or an event): each satellite above the mask
    /// one scalar pseudorange at a time, corrections and Sagnac at the current estimate, R from
    /// the weights, behind the gate if one is set; a satellite whose update fails is skipped.
    /// The filter after it.
    pub fn update(&mut self, epoch: &ObsEpoch, nav: &NavFile) -> EkfEpoch {
        let (ekf, options) = (&mut self.ekf, &self.options);
        let t = epoch.time;
        let in_outage = options
            .outage
            .is_some_and(|(s, d)| t.diff(&s) >= 0.0 && t.diff(&s) < d);
        let (mut used, mut rejected) = (0, 0);
        if !in_outage && epoch.flag <= 1 {
            // ANCHOR: ekf_gnss_positioning
            let (sats, _) = prepare_epoch(epoch, &nav.ephemerides);
            for s in &sats {
                // ANCHOR: real_spp_ekf_update
                let x = pv::State::from_vector(ekf.state());
                let los = line_of_sight(s, &x.p, t, self.iono.as_ref(), &options.spp, true);
                if los.el < options.spp.elevation_mask {
                    continue;
                }
                let mut var = options.spp.weighting.variance(los.el, los.iono);
                if options.spp.ephemeris_variance {
                    var += s.ura_variance;
                }
                let z = Vector1::new(s.pseudorange + s.clock - los.iono - los.tropo);
                let params = pv::PseudorangeParams { sat: los.sat };
                let R = Matrix1::new(var);
                // ANCHOR_END: ekf_gnss_positioning
                // ANCHOR_END: real_spp_ekf_update
                match &self.gate {
                    Some(g) => {
                        let update = Update::with_r(&R).gate(*g);
                        match ekf.fuse(&pv::Pseudorange, &z, &params, &update) {
                            Ok(report) if report.accepted => used += 1,
                            Ok(_) => rejected += 1,
                            Err(_) => {}
                        }
                    }
                    None => {
                        if ekf.update(&pv::Pseudorange, &z, &params, &R).is_ok() {
                            used += 1;
                        }
                    }
                }
            }
        }
        EkfEpoch {
            time: t,
            x: *ekf.state(),
            sigma: ekf.standard_deviations(),
            used,
            rejected,
            predicted_only: used == 0,
        }
    }

    /// The covariance P of the state.
    pub fn covariance(&self) -> &SMatrix<f64, 8, 8> {
        self.ekf.covariance()
    }
}

/// One row of an RTKLIB solution file in ECEF (`out-solformat = xyz`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RtklibRow {
    /// The solution time (GPST), as RTKLIB writes it: the receive time corrected by the
    /// receiver clock, rounded to the millisecond.
    pub time: GpsTime,
    /// ECEF position (m).
    pub position: Vector3<f64>,
    /// Solution quality (5: single).
    pub quality: u8,
    /// Number of satellites used.
    pub satellites: usize,
}

/// Reads the rows of an RTKLIB `.pos` file written with `out-solformat = xyz` (header lines
/// start with `%`). A line that does not parse is an error naming its line number (1-based).
///
/// # Example
///
/// ```
/// use estimator_models::gnss::positioning::read_rtklib_pos;
///
/// let text = "% header\n2005/04/02 00:00:30.000  -3976219.1109   3382373.0059   3652512.9807   5   7\n";
/// let rows = read_rtklib_pos(text).unwrap();
/// assert_eq!(rows[0].time.tow, 518_430.0);
/// assert_eq!(rows[0].satellites, 7);
/// ```
pub fn read_rtklib_pos(text: &str) -> Result<Vec<RtklibRow>, String> {
    let mut rows = Vec::new();
    for (i, line) in text.lines().enumerate() {
        let line = line.trim();
        if line.is_empty() || line.starts_with('%') {
            continue;
        }
        let bad = |what: &str| format!("line {}: {what}: {line:?}", i + 1);
        let f: Vec<&str> = line.split_whitespace().collect();
        if f.len() < 6 {
            return Err(bad("fewer than 6 columns"));
        }
        let date: Vec<i32> = f[0]
            .split('/')
            .map(|v| v.parse().map_err(|_| bad("bad date")))
            .collect::<Result<_, _>>()?;
        let clock: Vec<f64> = f[1]
            .split(':')
            .map(|v| v.parse().map_err(|_| bad("bad time")))
            .collect::<Result<_, _>>()?;
        if date.len() != 3 || clock.len() != 3 {
            return Err(bad("bad date or time"));
        }
        let (Ok(month), Ok(day), Ok(hour), Ok(minute)) = (
            u32::try_from(date[1]),
            u32::try_from(date[2]),
            u32::try_from(clock[0] as i64),
            u32::try_from(clock[1] as i64),
        ) else {
            return Err(bad("bad date or time"));
        };
        let time = GpsTime::from_calendar(date[0], month, day, hour, minute, clock[2])
            .ok_or_else(|| bad("date out of range"))?;
        let num = |k: usize| f[k].parse::<f64>().map_err(|_| bad("bad number"));
        rows.push(RtklibRow {
            time,
            position: Vector3::new(num(2)?, num(3)?, num(4)?),
            quality: f[5].parse().map_err(|_| bad("bad quality"))?,
            satellites: f.get(6).and_then(|v| v.parse().ok()).unwrap_or(0),
        });
    }
    Ok(rows)
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    /// [`run_ekf`] as it was written before it ran on the run loop: its own loop over the
    /// epochs from the first fix.
    fn run_ekf_before_the_run_loop(
        obs: &ObsFile,
        nav: &NavFile,
        options: &EkfOptions,
    ) -> Result<(Vec<EkfEpoch>, Vec<SMatrix<f64, 8, 8>>), NoSolution> {
        let mut last_error = NoSolution::TooFewSatellites { usable: 0 };
        let mut start = None;
        for (k, e) in obs.epochs.iter().enumerate() {
            match solve_epoch(e, nav, &options.spp) {
                Ok(fix) => {
                    start = Some((k, fix));
                    break;
                }
                Err(err) => last_error = err,
            }
        }
        let (k0, fix) = start.ok_or(last_error)?;
        let mut filter = PvFilter::start(&fix, nav, options)?;
        let mut out = Vec::with_capacity(obs.epochs.len());
        let mut covariances = Vec::with_capacity(obs.epochs.len());
        for (k, epoch) in obs.epochs.iter().enumerate().skip(k0) {
            if k > k0 {
                filter.predict(epoch.time.diff(&obs.epochs[k - 1].time));
            }
            out.push(filter.update(epoch, nav));
            covariances.push(*filter.covariance());
        }
        Ok((out, covariances))
    }

    /// The RTKLIB test file and variants of it: the first five epochs without a fix, and the
    /// first ten with an event flag.
    fn files() -> (Vec<ObsFile>, NavFile) {
        let dir =
            std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../tests/data/gnss/rtklib-0759");
        let obs = super::super::rinex::read_obs(&dir.join("07590920.05o")).unwrap();
        let nav = super::super::rinex::read_nav(&dir.join("07590920.05n")).unwrap();
        let mut later = obs.clone();
        for e in &mut later.epochs[..5] {
            e.observations.truncate(3);
        }
        let mut events = obs.clone();
        for e in &mut events.epochs[..10] {
            e.flag = 3;
        }
        (vec![obs, later, events], nav)
    }

    /// [`run_ekf`] on the run loop gives what its own loop gave, bit for bit: with and without
    /// a gate, with an outage, with epochs before the first fix, and the error when no epoch
    /// has one; [`spp_and_ekf`] gives the same with [`spp`]'s solutions.
    #[test]
    fn run_ekf_on_the_run_loop_is_the_loop_it_replaces() {
        let (files, nav) = files();
        let base = EkfOptions::default();
        let outage = (files[0].epochs[30].time, 20.0);
        let options = [
            base,
            EkfOptions { gate: None, ..base },
            EkfOptions {
                outage: Some(outage),
                ..base
            },
            EkfOptions {
                spp: SppOptions {
                    elevation_mask: 89f64.to_radians(),
                    ..base.spp
                },
                ..base
            },
        ];
        let mut failed = 0;
        for obs in &files {
            for o in &options {
                let new = run_ekf(obs, &nav, o);
                assert_eq!(new, run_ekf_before_the_run_loop(obs, &nav, o));
                let both = spp_and_ekf(obs, &nav, o);
                assert_eq!(both.spp, spp(obs, &nav, &o.spp));
                match new {
                    Ok((ekf, P)) => {
                        assert!(!ekf.is_empty());
                        assert_eq!((both.ekf, both.P, both.ekf_not_started), (ekf, P, None));
                    }
                    Err(e) => {
                        failed += 1;
                        assert!(both.ekf.is_empty() && both.P.is_empty());
                        assert_eq!(both.ekf_not_started, Some(e));
                    }
                }
            }
        }
        // The 89° mask leaves no fix in any file.
        assert_eq!(failed, files.len());
    }

    #[test]
    fn ura_rounds_up_to_the_table() {
        assert_eq!(ura_variance(2.0), 2.4 * 2.4);
        assert_eq!(ura_variance(2.4), 2.4 * 2.4);
        assert_eq!(ura_variance(5.0), 6.85 * 6.85);
        assert_eq!(ura_variance(1e9), 6144.0 * 6144.0);
    }

    /// Four satellites in a symmetric geometry: DOP against (GᵀG)⁻¹ computed by hand, and too
    /// few or coplanar satellites have none.
    #[test]
    fn dop_closed_forms() {
        let el = 30f64.to_radians();
        let four: Vec<(f64, f64)> = (0..4)
            .map(|k| (k as f64 * std::f64::consts::FRAC_PI_2, el))
            .collect();
        // With zenith: a regular tetrahedron-like set has finite DOP.
        let mut five = four.clone();
        five.push((0.0, std::f64::consts::FRAC_PI_2));
        let d = dop(&five).unwrap();
        // East and north are symmetric.
        let c = el.cos();
        // GᵀG: E and N get 2c² each; the (U, clock) block [[4s²+1, 4s+1], [4s+1, 5]].
        let s = el.sin();
        let qe = 1.0 / (2.0 * c * c);
        let (a, b, dd) = (4.0 * s * s + 1.0, 4.0 * s + 1.0, 5.0);
        let det = a * dd - b * b;
        let qu = dd / det;
        let qc = a / det;
        assert_relative_eq!(d.hdop, (2.0 * qe).sqrt(), epsilon = 1e-12);
        assert_relative_eq!(d.vdop, qu.sqrt(), epsilon = 1e-12);
        assert_relative_eq!(d.gdop, (2.0 * qe + qu + qc).sqrt(), epsilon = 1e-12);
        // Four satellites at the same elevation: U and the clock cannot be told apart.
        assert!(dop(&four).is_none_or(|d| d.vdop > 1e6));
        assert!(dop(&four[..3]).is_none());
    }
}
