//! The chapter "Attitude on the BROAD benchmark": its outputs and figure are current (with the
//! table of all twelve trials given), the trial's frames are what its README says, and on
//! trial 02 the AHRS beats the published Mahony figure and trails Madgwick's in heading only,
//! with the bounds of `tests/tests/all/ahrs.rs`.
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
    let dir = real_ahrs::all_trials_dir().expect("beside broad-02");
    let all = real_ahrs::broad_trials(&dir).expect("the twelve trials run");
    check_or_bless("real-ahrs-broad.txt", &real_ahrs::broad_table(&all));
}

// ANCHOR: real_ahrs_bounds
/// The default AHRS (the one setting of all twelve trials) against the published figures with
/// the all-trial parameters, over the README's 32 280 scored samples.
///
/// The target here, a total below the better published figure (Madgwick's 1.497°), is
/// not met. This test asserted `total < 1.497°` for the filter before 938acde, whose settings
/// were tuned on this trial and which diverged on trials 15, 21, 28 and 29; with the one
/// setting the total is 1.583°. README.md ("Two undisturbed trials are not beaten") says
/// why: the gap is heading, and the heading error is the magnetometer's, the lab field not
/// being uniform; trusting it less fixes trial 06 but loses 15 and 28. Asserted now: the total
/// below Mahony's 2.966° and at most 0.1° above Madgwick's 1.497°, the heading's square more
/// than ten times the inclination's, the inclination below Madgwick's 0.802° and Mahony's
/// 0.664°.
#[test]
fn the_ahrs_beats_mahony_and_trails_madgwick_in_heading_only() {
    use real_ahrs::{MADGWICK_TAGP as MADGWICK, MAHONY_TAGP as MAHONY};
    let Some((rows, trials)) = shared() else {
        return;
    };
    assert_eq!(rows.len(), 53240);
    let t = &trials[0];
    assert_eq!(t.samples, 32280);
    assert_eq!(t.mag[0] + t.mag[1] + t.mag[2], rows.len() - 1);
    let [total, heading, inclination] = t.rmse;
    assert!(total < MAHONY[0], "total {total:.3}°");
    // Was `total < 1.497` (below Madgwick): see the doc comment.
    assert!(total < MADGWICK[0] + 0.1, "total {total:.3}°");
    assert!(heading > 10f64.sqrt() * inclination, "{:?}", t.rmse);
    assert!(inclination < MADGWICK[2].min(MAHONY[2]), "{:?}", t.rmse);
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
