//! Single-point positioning: weighted Gauss–Newton on (r, b) per epoch, with DOP.

#![allow(non_snake_case)]

use estimator_core::lsq::{gauss_newton, GaussNewtonOptions};
use estimator_core::{chi2, Measurement};
use nalgebra::{DMatrix, DVector, Matrix4, SVector, Vector3};

use crate::gnss::geodesy::ecef_to_enu;
use crate::gnss::pseudorange::pv;
use crate::gnss::rinex::{NavFile, ObsEpoch, ObsFile, SatId};
use crate::gnss::time::GpsTime;

use super::{
    iono_params, line_of_sight, prepare_epoch, LineOfSight, NoSolution, SatMeasurement, SppOptions,
};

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
pub(super) fn pv_state(r: &Vector3<f64>, b: f64) -> SVector<f64, 8> {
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
