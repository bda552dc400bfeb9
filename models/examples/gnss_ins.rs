//! The loosely coupled GNSS/INS on the real drive-0708 data with upstream's 11 simulated
//! 15 s outages: per-outage end-of-outage errors, their mean, and the 95th percentiles per axis,
//! for the filter alone, with the RTS smoother, with NHC, with ZUPT, and without outages.
//!
//! `cargo run --release -p estimator-models --example gnss_ins [DATA_DIR]`
//! (default: `../shared/data/ins/drive-0708` relative to the workspace root).

use estimator_models::gnss_ins::{
    datasheet_noise, evaluate, imu_time_offset, imu_to_body, noise_from_differences,
    outage_windows, read_imu, read_pos, run, velocity_lag, Evaluation, Nhc, RunConfig, Zupt,
    IMU_TIME_OFFSET,
};

fn print_eval(name: &str, e: &Evaluation, per_outage: bool) {
    println!("== {name}");
    if per_outage {
        println!("  #   t_a-t0  t_b-t0  end-t0     dN      dE      dD   horiz  max-h  max-v");
    }
    for (i, o) in e.outages.iter().enumerate().filter(|_| per_outage) {
        println!(
            "  {:2} {:7.2} {:7.2} {:7.3} {:7.2} {:7.2} {:7.2} {:7.2} {:6.2} {:6.2}",
            i + 1,
            o.outage.t_a - T0,
            o.outage.t_b - T0,
            o.end_t - T0,
            o.end.x,
            o.end.y,
            o.end.z,
            o.end_horizontal,
            o.max_horizontal,
            o.max_vertical
        );
    }
    println!(
        "  end-of-outage horizontal mean {:.3} m (max {:.3}), vertical mean {:.3} m",
        e.mean_end_horizontal,
        e.outages
            .iter()
            .map(|o| o.end_horizontal)
            .fold(f64::NAN, f64::max),
        e.mean_end_vertical
    );
    let p = |v: &estimator_core::nalgebra::Vector3<f64>| {
        format!("{:.3} / {:.3} / {:.3}", v.x, v.y, v.z)
    };
    println!(
        "  p95 |err| N/E/D: all {}  outage {}  rest {}  ({} epochs)",
        p(&e.p95_all),
        p(&e.p95_outage),
        p(&e.p95_rest),
        e.epochs
    );
}

const T0: f64 = 1436038458.499;

fn main() {
    let dir = std::env::args().nth(1).unwrap_or_else(|| {
        concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../../shared/data/ins/drive-0708"
        )
        .to_string()
    });
    let imu = match read_imu(&format!("{dir}/imu.csv")) {
        Ok(v) => v,
        Err(e) => {
            eprintln!("{e}");
            std::process::exit(1);
        }
    };
    let gnss = match read_pos(&format!("{dir}/gnss.pos")) {
        Ok(v) => v,
        Err(e) => {
            eprintln!("{e}");
            std::process::exit(1);
        }
    };
    let outages = outage_windows(&imu, &gnss);
    println!(
        "{} IMU samples, {} GNSS epochs, {} outages",
        imu.len(),
        gnss.len(),
        outages.len()
    );
    // White noise from the first differences of the whole log (road and engine vibration);
    // bias figures from the README. The pure datasheet white noise makes the gate reject
    // nearly every fix. The GNSS velocity's latency from the GNSS solution alone.
    let noise = noise_from_differences(&imu, 0.01, datasheet_noise()).expect("samples");
    // And the IMU's time offset: upstream's, corrected by aligning the gyro's yaw rate with
    // the GNSS course rate.
    let lag = velocity_lag(&gnss, 0.5, 0.01).unwrap_or(0.0);
    let delta = imu_time_offset(
        &imu,
        &gnss,
        &imu_to_body(),
        IMU_TIME_OFFSET,
        3.0,
        0.4,
        0.005,
    )
    .unwrap_or(0.0);
    println!(
        "noise: {noise:?}\nGNSS velocity lag {lag:.4} s; IMU time offset {IMU_TIME_OFFSET} {delta:+.4} s"
    );
    let base = RunConfig {
        noise,
        velocity_lag: lag,
        time_offset: IMU_TIME_OFFSET + delta,
        outages: outages.clone(),
        ..RunConfig::default()
    };
    let cases: Vec<(&str, RunConfig)> = vec![
        (
            "filter, GNSS pos+vel, no constraints (smoothed too)",
            RunConfig {
                smooth: true,
                ..base.clone()
            },
        ),
        (
            "filter + NHC",
            RunConfig {
                nhc: Some(Nhc::default()),
                ..base.clone()
            },
        ),
        (
            "filter + ZUPT",
            RunConfig {
                zupt: Some(Zupt::default()),
                ..base.clone()
            },
        ),
        (
            "filter + NHC + ZUPT (smoothed too)",
            RunConfig {
                nhc: Some(Nhc::default()),
                zupt: Some(Zupt::default()),
                smooth: true,
                ..base.clone()
            },
        ),
        (
            "no outages (run C's setting)",
            RunConfig {
                outages: Vec::new(),
                ..base.clone()
            },
        ),
        (
            "no outages + NHC",
            RunConfig {
                outages: Vec::new(),
                nhc: Some(Nhc::default()),
                ..base.clone()
            },
        ),
    ];
    for (name, cfg) in &cases {
        let start = std::time::Instant::now();
        let r = match run(&imu, &gnss, cfg) {
            Ok(r) => r,
            Err(e) => {
                eprintln!("{name}: {e}");
                continue;
            }
        };
        let secs = start.elapsed().as_secs_f64();
        let e = evaluate(&r.output, &gnss, &outages);
        println!(
            "\n[{secs:.1} s] counts {:?}, heading aligned at {:?} s after t0, final ba {:.3?} bg {:.4?}",
            r.counts,
            r.aligned_at.map(|t| t - T0),
            r.last.ba.as_slice(),
            r.last.bg.as_slice()
        );
        print_eval(name, &e, !cfg.outages.is_empty());
        if let Some(s) = &r.smoothed {
            print_eval(
                &format!("{name}: RTS smoothed"),
                &evaluate(s, &gnss, &outages),
                true,
            );
        }
    }
}
