//! The chapter "Attitude on the BROAD benchmark": its outputs and figure are current, the
//! trial's frames are what its README says, and the AHRS beats the published Madgwick and
//! Mahony figures with the bounds of `tests/tests/ahrs.rs` (total below 1.497° and 2.966°,
//! inclination below 0.664°).
//!
//! The four runs over the 53 240 samples are made once (side by side on four threads) and
//! shared by the tests of this file.

use std::sync::OnceLock;

use estimator_book::generated::check_or_bless;
use estimator_book::real_ahrs::{self, Trial};
use estimator_core::nalgebra::{UnitQuaternion, Vector3};
use estimator_models::ahrs::broad::{self, Row};

fn shared() -> Option<&'static (Vec<Row>, [Trial; 4])> {
    static RUNS: OnceLock<Option<(Vec<Row>, [Trial; 4])>> = OnceLock::new();
    RUNS.get_or_init(|| {
        let dir = real_ahrs::data_dir()?;
        let rows = real_ahrs::load(&dir).expect("the trial reads");
        let trials = real_ahrs::trials(&rows);
        Some((rows, trials))
    })
    .as_ref()
}

#[test]
fn outputs_are_current() {
    let Some((rows, trials)) = shared() else {
        eprintln!("notice: shared/data/ahrs is absent; real-ahrs outputs not checked");
        return;
    };
    check_or_bless("real-ahrs-frames.txt", &real_ahrs::frames(rows));
    check_or_bless("real-ahrs-table.txt", &real_ahrs::table(trials));
    check_or_bless(
        "real-ahrs-exercises.txt",
        &real_ahrs::exercises(rows, trials),
    );
    check_or_bless("real-ahrs-errors.svg", &real_ahrs::figure(trials));
}

// ANCHOR: real_ahrs_bounds
/// The default AHRS against the published figures: total RMSE below Madgwick's 1.497° and
/// Mahony's 2.966° with their all-trial parameters, inclination below Mahony's 0.664°, over
/// the README's 32 280 scored samples.
#[test]
fn the_ahrs_beats_madgwick_and_mahony() {
    let Some((rows, trials)) = shared() else {
        return;
    };
    assert_eq!(rows.len(), 53240);
    let t = &trials[0];
    assert_eq!(t.samples, 32280);
    assert_eq!(t.mag[0] + t.mag[1] + t.mag[2], rows.len() - 1);
    assert!(t.rmse[0] < 1.497, "total {:.3}°", t.rmse[0]);
    assert!(t.rmse[0] < 2.966);
    assert!(t.rmse[2] < 0.664, "inclination {:.3}°", t.rmse[2]);
}
// ANCHOR_END: real_ahrs_bounds

/// The frames as the README checks them: the truth frame's z is up (the mean specific force
/// rotated by the truth is (0.013, 0.003, 9.817) m/s²) and its north is magnetic north (median
/// field heading −0.41°); without a magnetometer the heading is worse than with either mode.
#[test]
fn frames_and_the_magnetometer() {
    let Some((rows, trials)) = shared() else {
        return;
    };
    let pairs: Vec<(&Row, UnitQuaternion<f64>)> =
        rows.iter().filter_map(|r| Some((r, r.truth?))).collect();
    let f = pairs.iter().map(|(r, q)| q * r.acc).sum::<Vector3<f64>>() / pairs.len() as f64;
    assert!((f - Vector3::new(0.013, 0.003, 9.817)).norm() < 2e-3, "{f}");
    let mut h: Vec<f64> = pairs
        .iter()
        .map(|(r, q)| {
            let m = q * r.mag;
            m.x.atan2(m.y).to_degrees()
        })
        .collect();
    h.sort_by(f64::total_cmp);
    let median = estimator_models::gnss_ins::percentile(&h, 50.0);
    assert!((median + 0.41).abs() < 0.01, "{median}");
    // Without the magnetometer the textbook accelerometer update loses the heading (tens of
    // degrees: linear acceleration taken for gravity turns it through the covariance); the
    // tilt-only update keeps it to the gyro's drift; the inclination stays with the
    // accelerometer.
    assert!(trials[2].rmse[1] > 30.0 && trials[3].rmse[1] < trials[2].rmse[1]);
    assert!(trials[3].rmse[1] > trials[0].rmse[1] && trials[3].rmse[1] > trials[1].rmse[1]);
    assert!(trials[2].rmse[2] < 1.0 && trials[3].rmse[2] < 1.0);
}

/// The exercises: a 90° turn about the vertical is 90° of heading and no inclination; the
/// BROAD error splits as cos(total/2) = cos(heading/2) cos(inclination/2) (checked here on
/// random error rotations, independently of the chapter's run); N = σ √dt.
#[test]
fn exercise_answers() {
    use rand::{Rng, SeedableRng};
    let truth = UnitQuaternion::from_euler_angles(0.3, -0.2, 1.1);
    let turned = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), 90f64.to_radians()) * truth;
    let e = broad::errors(&turned, &truth).map(f64::to_degrees);
    assert!((e[0] - 90.0).abs() < 1e-9 && (e[1] - 90.0).abs() < 1e-9 && e[2].abs() < 1e-6);
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
    for _ in 0..1000 {
        let axis = Vector3::new(
            rng.gen_range(-1.0..1.0),
            rng.gen_range(-1.0..1.0),
            rng.gen_range(-1.0..1.0),
        );
        let err = UnitQuaternion::from_scaled_axis(axis);
        let [t, h, i] = broad::errors(&(err * truth), &truth).map(|x| (x / 2.0).cos());
        assert!((t - h * i).abs() < 1e-12);
    }
    // Exercise 4: N √T over the movement phase, and a 0.001 rad/s bias over it, in degrees.
    let t: f64 = 153.048 - 40.0715;
    assert!(((1e-4 * t.sqrt()).to_degrees() - 0.061).abs() < 5e-4);
    assert!(((1e-3 * t).to_degrees() - 6.5).abs() < 0.05);
    let n: f64 = 0.0017 * real_ahrs::DT.sqrt();
    assert!((n - 1.0e-4).abs() < 2e-6, "{n}");
}
