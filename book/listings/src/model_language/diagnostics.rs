//! Listings of the chapter "Diagnostics" (`book/src/diagnostics.md`): each runtime error of the
//! filter, provoked and printed.

use std::f64::consts::PI;
use std::fmt::Write;

use estimator_core::nalgebra::{Matrix2, Matrix3, Matrix4, Vector1, Vector2, Vector3, Vector4};
use estimator_core::{Ekf, Error, Process};

use super::model::rover;

/// One line of the runtime-error listing: what was done and what came back.
fn outcome<T>(s: &mut String, what: &str, result: Result<T, Error>) {
    match result {
        Ok(_) => {
            let _ = writeln!(s, "{what}\n  → Ok\n");
        }
        Err(e) => {
            let _ = writeln!(s, "{what}\n  → Err({e:?})\n  → \"{e}\"\n");
        }
    }
}

/// Provoke each error of the runtime on the rover (and the crane, for a model without declared
/// noise) and print, for each, the call and the error it returns, in `Debug` and `Display` form;
/// then check that a failed update left the filter as it was.
///
/// # Panics
///
/// If a call that should fail succeeds, or a failed update changed the filter (a bug the test
/// finds).
pub fn runtime_errors() -> String {
    let mut s = String::new();
    let x0 = Vector4::new(60.0, -20.0, 0.5 * PI, 0.0);
    let P0 = Matrix4::from_diagonal(&Vector4::new(25.0, 25.0, 0.01, 1e-3));
    let station = rover::RadarParams {
        station: Vector2::zeros(),
    };
    let step = rover::StepParams { dt: 0.1 };
    let u = rover::Input { v: 1.0, omega: 0.0 }.to_vector();
    let noise = rover::Step.default_noise();

    // ANCHOR: diagnostics_p0
    let mut bad = P0;
    bad[(2, 2)] = -0.01; // a negative variance
    let not_pd = Ekf::new(x0, bad);
    let mut bad = P0;
    bad[(0, 1)] = 1.0; // (0, 1) set, (1, 0) forgotten
    let not_symmetric = Ekf::new(x0, bad);
    // ANCHOR_END: diagnostics_p0
    assert!(not_pd.is_err() && not_symmetric.is_err());
    outcome(&mut s, "Ekf::new(x0, P0 with a negative variance)", not_pd);
    outcome(
        &mut s,
        "Ekf::new(x0, P0 with P[(0, 1)] ≠ P[(1, 0)])",
        not_symmetric,
    );

    let mut ekf = Ekf::new(x0, P0).expect("a valid start");
    let before = ekf.clone();
    // ANCHOR: diagnostics_nan
    let z = Vector2::new(f64::NAN, 0.3); // a dropped reading stored as NaN
    let nan = ekf.update_default(&rover::Radar, &z, &station);
    // ANCHOR_END: diagnostics_nan
    assert!(nan.is_err());
    outcome(
        &mut s,
        "ekf.update_default(&rover::Radar, [NaN, 0.3], …)",
        nan,
    );

    // ANCHOR: diagnostics_r
    let z = Vector2::new(63.0, -0.32);
    // R[(1, 0)] set, R[(0, 1)] forgotten:
    let R = Matrix2::new(0.25, 0.0, 1e-3, 2.5e-5);
    let r_not_symmetric = ekf.update(&rover::Radar, &z, &station, &R);
    let R = Matrix2::new(0.25, 1.0, 1.0, 2.5e-5); // symmetric, but not a covariance
    let s_not_pd = ekf.update(&rover::Radar, &z, &station, &R);
    // ANCHOR_END: diagnostics_r
    assert!(r_not_symmetric.is_err() && s_not_pd.is_err());
    outcome(
        &mut s,
        "ekf.update(&rover::Radar, z, …, R with R[(1, 0)] ≠ R[(0, 1)])",
        r_not_symmetric,
    );
    outcome(
        &mut s,
        "ekf.update(&rover::Radar, z, …, R = [[0.25, 1.0], [1.0, 2.5e-5]])",
        s_not_pd,
    );

    // ANCHOR: diagnostics_singular
    // The robot exactly on the radar: the range's gradient (Δx/r, Δy/r) is 0/0.
    let mut at_station = Ekf::new(Vector4::zeros(), P0).expect("a valid start");
    let z = Vector2::new(1.0, 0.0);
    let singular = at_station.update_default(&rover::Radar, &z, &station);
    // ANCHOR_END: diagnostics_singular
    assert!(singular.is_err());
    outcome(
        &mut s,
        "update_default(&rover::Radar, …) with the estimate on the radar",
        singular,
    );

    // ANCHOR: diagnostics_noise
    let mut negative = noise.clone();
    negative.input_variance[1] = -1e-4; // a variance typed as "−σ²"
    let bad_noise = ekf.predict(&rover::Step, &u, &step, &negative);
    let bad_input = ekf.predict(
        &rover::Step,
        &Vector2::new(1.0, f64::INFINITY),
        &step,
        &noise,
    );
    // ANCHOR_END: diagnostics_noise
    assert!(bad_noise.is_err() && bad_input.is_err());
    outcome(
        &mut s,
        "ekf.predict(&rover::Step, u, …, noise with a negative input variance)",
        bad_noise,
    );
    outcome(
        &mut s,
        "ekf.predict(&rover::Step, [1.0, inf], …, noise)",
        bad_input,
    );

    // ANCHOR: diagnostics_default
    // The crane's laser declares no σ: there is no default R to use.
    use estimator_models::crane::crane;
    let P0_crane = Matrix3::identity();
    let mut laser = Ekf::new(Vector3::zeros(), P0_crane).expect("a valid start");
    let no_default = laser.update_default(&crane::Range, &Vector1::new(1.0), &());
    // ANCHOR_END: diagnostics_default
    assert!(no_default.is_err());
    outcome(
        &mut s,
        "ekf.update_default(&crane::Range, …) (the laser declares no std)",
        no_default,
    );

    assert_eq!(ekf, before, "every failed call leaves the filter as it was");
    let _ = writeln!(
        s,
        "After all of these the filter holds exactly the x and P it held before them: {}.",
        ekf == before
    );
    s
}
