use approx::assert_relative_eq;
use nalgebra::SMatrix;

use super::*;
use crate::gnss::rinex::{NavFile, ObsFile};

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
