//! The chapter "GNSS/INS through outages on a real drive": its outputs and figures are current,
//! and the figures they show meet the outside runs of the data's README with the bounds of
//! `tests/tests/all/gnss_ins.rs` (run B real time: mean end-of-outage horizontal 6.59 m; run A:
//! smoothed mean 0.050 m and 95th percentiles 0.211 / 0.375 / 0.111 m; run C:
//! 0.087 / 0.095 / 0.022 m).
//!
//! The three runs over the drive take about 40 s of CPU time in a debug build: they are made
//! once, side by side on three threads, and shared by the tests of this file.

use std::sync::OnceLock;

use estimator_book::generated::check_or_bless;
use estimator_book::real_gnss_ins::UPSTREAM_TIME_OFFSET;
use estimator_book::real_gnss_ins::{self, Drive, Runs, B_END_HORIZONTAL, T0};
use estimator_core::nalgebra::Vector3;
use estimator_models::gnss_ins::{datasheet_noise, noise_at_rest};

/// The drive and its runs, made once; `None` when the data are absent.
fn shared() -> Option<&'static (Drive, Runs)> {
    static RUNS: OnceLock<Option<(Drive, Runs)>> = OnceLock::new();
    RUNS.get_or_init(|| {
        let dir = real_gnss_ins::data_dir()?;
        let drive = real_gnss_ins::load(&dir).expect("the drive reads");
        let runs = Runs::new(&drive).expect("the runs succeed");
        Some((drive, runs))
    })
    .as_ref()
}

/// The NHC Jacobian page needs no data: it is the model's symbolic output. Its H is 2×15 and
/// leaves the position and the biases alone.
#[test]
fn nhc_jacobian_page_is_current() {
    let page = real_gnss_ins::nhc_jacobian();
    assert!(page.contains("2×15"), "{page}");
    check_or_bless("real-gnss-ins-nhc-jacobian.md", &page);
}

#[test]
fn outputs_are_current() {
    let Some((d, r)) = shared() else {
        eprintln!("notice: shared/data/ins is absent; real-gnss-ins outputs not checked");
        return;
    };
    check_or_bless("real-gnss-ins-settings.txt", &real_gnss_ins::settings(d, r));
    check_or_bless("real-gnss-ins-outages.txt", &real_gnss_ins::per_outage(r));
    check_or_bless("real-gnss-ins-summary.txt", &real_gnss_ins::summary(r));
    check_or_bless(
        "real-gnss-ins-exercises.txt",
        &real_gnss_ins::exercises(d, r),
    );
    check_or_bless(
        "real-gnss-ins-trajectory.svg",
        &real_gnss_ins::trajectory_figure(d, r),
    );
    check_or_bless(
        "real-gnss-ins-errors.svg",
        &real_gnss_ins::errors_figure(d, r),
    );
}

/// The README's outage windows (t_a = 39.75 + 45 k, t_b = 55 + 45 k, 60 epochs withheld) and
/// the data-derived settings where the README's own checks put them.
#[test]
fn windows_and_settings_are_the_readmes() {
    let Some((d, r)) = shared() else { return };
    assert_eq!((d.imu.len(), d.gnss.len()), (54858, 2197));
    assert_eq!(d.outages.len(), 11);
    for (k, o) in d.outages.iter().enumerate() {
        let k = k as f64;
        assert!((o.t_a - T0 - (39.75 + 45.0 * k)).abs() < 1e-6, "{o:?}");
        assert!((o.t_b - T0 - (55.0 + 45.0 * k)).abs() < 1e-6, "{o:?}");
        assert_eq!(o.withheld, 60);
    }
    let lag = r.config.velocity_lag;
    // The correction to upstream's offset at the middle of the log (the offset drifts over
    // it: −0.139 s fitted on the first 100 s, −0.274 s on the last), inside the README's
    // check of the time tags (the IMU data received up to 0.15 s late).
    let span = d.imu[d.imu.len() - 1].t - d.imu[0].t;
    let delta = r.config.time_offset + r.config.time_drift * 0.5 * span - UPSTREAM_TIME_OFFSET;
    assert!((0.05..0.2).contains(&lag), "{lag}");
    assert!((-0.15..0.0).contains(&delta), "{delta}");
    assert!(
        (-4e-4..-2e-4).contains(&r.config.time_drift),
        "{}",
        r.config.time_drift
    );
    assert_eq!(r.nhc.counts.withheld, 660);
    assert_eq!(r.no_outage.counts.withheld, 0);
    // The noise the runs use (first differences over the drive) is above the noise of the car
    // at rest (first 30 s), which is above the datasheet's: the chapter's 60×/92× (against the
    // datasheet) and 3.9×/2.5× (against the car at rest).
    let sheet = datasheet_noise();
    let rest = noise_at_rest(&d.imu[..3000], 0.01, sheet).expect("3000 samples");
    let n = r.config.noise;
    let ratio = |a: f64, b: f64| (a / b).sqrt();
    assert!((ratio(n.vrw.psd(), sheet.vrw.psd()) - 60.5).abs() < 0.5);
    assert!((ratio(n.arw.psd(), sheet.arw.psd()) - 92.0).abs() < 0.5);
    assert!((ratio(n.vrw.psd(), rest.vrw.psd()) - 3.9).abs() < 0.1);
    assert!((ratio(n.arw.psd(), rest.arw.psd()) - 2.5).abs() < 0.1);
}

// ANCHOR: real_gnss_ins_bounds
/// Against the outside runs: NHC in real time beats run B's mean end-of-outage horizontal
/// error; the smoothed trajectory beats run A's mean and its 95th percentiles; without outages
/// the filter meets run C's 95th percentiles.
#[test]
fn figures_beat_the_outside_runs() {
    let Some((_, r)) = shared() else { return };
    let [_, nhc, smoothed, no_outage] = &r.eval;
    assert_eq!(nhc.outages.len(), 11);
    assert!(
        nhc.mean_end_horizontal < 6.59,
        "{}",
        nhc.mean_end_horizontal
    );
    assert!(
        smoothed.mean_end_horizontal < 0.050,
        "{}",
        smoothed.mean_end_horizontal
    );
    for (ours, a) in smoothed.p95_all.iter().zip([0.211, 0.375, 0.111]) {
        assert!(*ours < a, "smoothed p95 {:?} vs run A", smoothed.p95_all);
    }
    for (ours, c) in no_outage.p95_all.iter().zip([0.087, 0.095, 0.022]) {
        assert!(*ours <= c, "p95 {:?} vs run C", no_outage.p95_all);
    }
}
// ANCHOR_END: real_gnss_ins_bounds

/// NHC helps: the real-time mean end-of-outage error with NHC is below the one without, and the
/// table's run-B column sums to the README's mean 6.59 m.
#[test]
fn nhc_helps_and_the_reference_column_is_the_readmes() {
    let Some((_, r)) = shared() else { return };
    assert!(r.eval[1].mean_end_horizontal < r.eval[0].mean_end_horizontal);
    let mean_b = B_END_HORIZONTAL.iter().sum::<f64>() / 11.0;
    assert!((mean_b - 6.59).abs() < 0.005, "{mean_b}");
}

/// The exercises' numbers by their closed forms.
#[test]
fn exercise_answers() {
    let g: f64 = 9.80665;
    // ½ g δθ t² for 1 mrad over 15 s, and ½ b t² for 0.01 m/s².
    assert!((0.5 * g * 1e-3 * 225.0 - 1.103).abs() < 1e-3);
    assert!((0.5 * 0.01 * 225.0f64 - 1.125).abs() < 1e-12);
    // Run B's 6.59 m as a constant acceleration error over 15 s: 2 · 6.59 / 225.
    let a: f64 = 2.0 * 6.59 / 225.0;
    assert!((a - 0.0586).abs() < 1e-4 && (a / g * 1e3 - 5.97).abs() < 0.01);
    // White acceleration of density N: σ_v = N √t, σ_p = N √(t³/3) (the double integral of
    // white noise), here by summing 1500 steps of 10 ms numerically.
    let (n, dt) = (0.0415f64, 0.01f64);
    let var_p: f64 = (0..1500)
        .map(|k| ((1500 - k) as f64 * dt).powi(2) * n * n * dt)
        .sum();
    assert!(
        (var_p.sqrt() - n * (15f64.powi(3) / 3.0).sqrt()).abs() < 0.01,
        "{}",
        var_p.sqrt()
    );
    let Some((d, r)) = shared() else { return };
    // Exercise 2 uses the speed over ground: the README gives a median of 7.4 m/s and a 95th
    // percentile of 14.5 m/s.
    let speeds: Vec<f64> = d.gnss.iter().map(|g| g.velocity.xy().norm()).collect();
    let median = estimator_models::gnss_ins::percentile(&speeds, 50.0);
    let p95 = estimator_models::gnss_ins::percentile(&speeds, 95.0);
    assert!(
        (median - 7.4).abs() < 0.05 && (p95 - 14.5).abs() < 0.05,
        "{median} {p95}"
    );
    // Exercise 4's per-sample σ, by hand from the raw samples: sd(f_{k+1} − f_k)/√2, RMS over
    // the three axes (the trace of the covariance, so the IMU-to-body rotation does not matter),
    // against the noise the run uses, N = σ √dt.
    let diffs: Vec<Vector3<f64>> = d.imu.windows(2).map(|w| w[1].f - w[0].f).collect();
    let m = diffs.len() as f64;
    let mean = diffs.iter().sum::<Vector3<f64>>() / m;
    let var = diffs.iter().map(|x| (x - mean).norm_squared()).sum::<f64>() / (m - 1.0);
    let sigma = (var / 3.0).sqrt() / 2f64.sqrt();
    assert!((sigma - 0.4154).abs() < 5e-4, "{sigma}");
    let n = r.config.noise.vrw.psd().sqrt();
    assert!(
        (n / 0.01f64.sqrt() - sigma).abs() < 1e-3 * sigma,
        "{n} {sigma}"
    );
}

/// The datasheet's noise as Q, with and without the gate's lockout rule: the gate rejects most
/// GNSS positions, and without the lockout the outages end kilometres off. Two more runs of the
/// drive (about 25 s of CPU in a debug build), so not run by default; the chapter quotes the
/// counts it prints:
/// `cargo test -p estimator-book --test real_gnss_ins datasheet -- --ignored --nocapture`.
#[test]
#[ignore = "two more runs of the drive; run on demand"]
fn datasheet_noise_makes_the_gate_reject_the_gnss() {
    use estimator_models::gnss_ins::{evaluate, run, RunConfig};
    let Some(dir) = real_gnss_ins::data_dir() else {
        eprintln!("notice: shared/data/ins is absent; the datasheet run did not run");
        return;
    };
    let d = real_gnss_ins::load(&dir).expect("the drive reads");
    let from_data = d.resolved.config.clone();
    for lockout in [4, usize::MAX] {
        let cfg = RunConfig {
            outages: d.outages.clone(),
            noise: datasheet_noise(),
            gate_lockout: lockout,
            ..from_data.clone()
        };
        let r = run(&d.imu, &d.gnss, &cfg).expect("the run");
        let e = evaluate(&r.output, &d.gnss, &d.outages);
        let c = r.counts;
        let given = c.position + c.position_rejected;
        let rule = if lockout == usize::MAX {
            "no lockout".to_string()
        } else {
            format!("lockout after {lockout} rejections")
        };
        eprintln!(
            "datasheet Q, {rule}: positions given {given}, rejected {}, forced {}; velocities rejected {}; mean end-of-outage horizontal {:.2} m",
            c.position_rejected, c.position_forced, c.velocity_rejected, e.mean_end_horizontal
        );
        assert!(2 * c.position_rejected > given, "{c:?}");
        if lockout == usize::MAX {
            assert!(e.mean_end_horizontal > 100.0, "{}", e.mean_end_horizontal);
        }
    }
}
