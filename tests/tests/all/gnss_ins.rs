//! GNSS/INS on the real drive-0708 data (rtklibexplorer GNSS_IMU, BSD 3-Clause; not committed:
//! read from `../shared/data/ins/drive-0708/` relative to the workspace root, skipped with a
//! notice when absent): upstream's outage schedule resolved to the README's windows, and the
//! figures of the README's evaluation against its outside runs B (real time, mean
//! end-of-outage horizontal 6.59 m), C (no outages, 95th percentiles 0.087 / 0.095 / 0.022 m)
//! and A (velocity matching after the fact, 0.211 / 0.375 / 0.111 m).

use estimator_models::gnss_ins::settings::Settings;
use estimator_models::gnss_ins::{evaluate, read_imu, read_pos, run, Nhc, RunConfig};

const DIR: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/../../shared/data/ins/drive-0708"
);
const SETTINGS: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../examples/drive-0708.toml");
const T0: f64 = 1436038458.499;

#[test]
fn drive_0708_outages_and_targets() {
    let (imu_path, pos_path) = (format!("{DIR}/imu.csv"), format!("{DIR}/gnss.pos"));
    if !std::path::Path::new(&imu_path).exists() || !std::path::Path::new(&pos_path).exists() {
        eprintln!("SKIPPED: {DIR} not found; the drive-0708 real-data case did not run");
        return;
    }
    let imu = read_imu(&imu_path).unwrap();
    let gnss = read_pos(&pos_path).unwrap();
    assert_eq!((imu.len(), gnss.len()), (54858, 2197));
    assert!((gnss[0].t - T0).abs() < 1e-6);

    // The settings file's windows resolve to the README's 11 outages: t_a = 39.75 + 45 k,
    // t_b = 55 + 45 k, 60 epochs withheld each.
    let text = std::fs::read_to_string(SETTINGS).unwrap();
    let resolved = Settings::from_toml(&text, SETTINGS)
        .unwrap()
        .resolve(&imu, &gnss)
        .unwrap();
    let outages = resolved.config.outages.clone();
    assert_eq!(outages.len(), 11);
    for (k, o) in outages.iter().enumerate() {
        let k = k as f64;
        assert!((o.t_a - T0 - (39.75 + 45.0 * k)).abs() < 1e-6, "{o:?}");
        assert!((o.t_b - T0 - (55.0 + 45.0 * k)).abs() < 1e-6, "{o:?}");
        assert_eq!(o.withheld, 60);
    }
    assert!(resolved.warnings.is_empty(), "{:?}", resolved.warnings);
    // From the data alone (no truth): the sample interval, the GNSS velocity's latency from
    // the GNSS positions, and the IMU time offset from the gyro's yaw rate against the GNSS
    // course rate.
    let (lag, offset, drift) = (
        resolved.config.velocity_lag,
        resolved.config.time_offset,
        resolved.config.time_drift,
    );
    eprintln!("GNSS velocity lag {lag:.4} s, IMU time offset {offset:+.4} s, drift {drift:.3e}");
    assert!((resolved.sample_interval - 0.01).abs() < 1e-4);
    // Both lie where the README's own checks put them: the velocity about half the 0.25 s
    // epoch behind the position; the IMU log received up to 0.15 s late (median 0.069 s)
    // on top of upstream's −0.125 s, here at the middle of the log; the offset grows later
    // over the log (−0.139 s fitted on the first 100 s, −0.274 s on the last).
    assert!((0.05..0.2).contains(&lag), "{lag}");
    let middle = offset + drift * 0.5 * (imu[imu.len() - 1].t - imu[0].t);
    assert!((-0.125 - 0.15..-0.125).contains(&middle), "{middle}");
    assert!((-4e-4..-2e-4).contains(&drift), "{drift}");
    let base = resolved.config;

    // Real time with NHC, and the RTS-smoothed trajectory of the same run.
    let cfg = RunConfig {
        nhc: Some(Nhc::default()),
        smooth: true,
        ..base.clone()
    };
    let r = run(&imu, &gnss, &cfg).unwrap();
    assert_eq!(r.counts.withheld, 660);
    let e = evaluate(&r.output, &gnss, &outages);
    assert_eq!(e.outages.len(), 11);
    eprintln!(
        "NHC: end-of-outage horizontal mean {:.3} m, per outage {:.2?}; p95 all {:.3?}",
        e.mean_end_horizontal,
        e.outages
            .iter()
            .map(|o| o.end_horizontal)
            .collect::<Vec<_>>(),
        e.p95_all.as_slice()
    );
    assert!(
        e.mean_end_horizontal < 6.59,
        "mean end-of-outage horizontal {:.3} m not below run B's 6.59 m",
        e.mean_end_horizontal
    );
    let s = evaluate(r.smoothed.as_ref().unwrap(), &gnss, &outages);
    eprintln!(
        "RTS: end-of-outage horizontal mean {:.3} m; p95 all {:.3?}, outage {:.3?}",
        s.mean_end_horizontal,
        s.p95_all.as_slice(),
        s.p95_outage.as_slice()
    );
    // Run A (velocity matching after the fact): mean 0.050 m, p95 0.211 / 0.375 / 0.111 m.
    assert!(s.mean_end_horizontal < 0.050, "{}", s.mean_end_horizontal);
    for (a, lim) in s.p95_all.iter().zip([0.211, 0.375, 0.111]) {
        assert!(
            *a < lim,
            "smoothed p95 {:.3?} vs run A",
            s.p95_all.as_slice()
        );
    }

    // The same filter without outages (run C's setting): the tracking with GNSS present.
    let c = run(
        &imu,
        &gnss,
        &RunConfig {
            outages: Vec::new(),
            smooth: false,
            ..cfg
        },
    )
    .unwrap();
    let ec = evaluate(&c.output, &gnss, &[]);
    eprintln!(
        "no outages: p95 N/E/D {:.4?} (run C 0.087 / 0.095 / 0.022); positions rejected {}, forced {}",
        ec.p95_all.as_slice(),
        c.counts.position_rejected,
        c.counts.position_forced
    );
    for (c, lim) in ec.p95_all.iter().zip([0.087, 0.095, 0.022]) {
        assert!(
            *c <= lim,
            "p95 N/E/D {:.4?} vs run C",
            ec.p95_all.as_slice()
        );
    }
}
