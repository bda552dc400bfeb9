//! The loosely coupled GNSS/INS on the real drive-0708 data with upstream's 11 simulated
//! 15 s outages: per-outage end-of-outage errors, their mean, and the 95th percentiles per axis,
//! for the filter alone, with the RTS smoother, with NHC, with ZUPT, and without outages.
//!
//! `cargo run --release -p estimator-models --example gnss_ins [DATA_DIR]`
//! (default: `../shared/data/ins/drive-0708` relative to the workspace root).

use estimator_models::gnss_ins::{
    evaluate, outage_windows, read_imu, read_pos, run, Evaluation, Nhc, RunConfig, Zupt,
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
    // From the data alone: the white noise from the IMU's first differences (road and
    // engine vibration; the pure datasheet white noise makes the gate reject nearly every fix),
    // the GNSS velocity's latency from the GNSS solution, and upstream's IMU time offset
    // corrected by aligning the gyro's yaw rate with the GNSS course rate.
    let from_data = match RunConfig::from_data(&imu, &gnss, 0.01) {
        Ok(c) => c,
        Err(e) => {
            eprintln!("{e}");
            std::process::exit(1);
        }
    };
    println!(
        "noise: {:?}\nGNSS velocity lag {:.4} s; IMU time offset {IMU_TIME_OFFSET} {:+.4} s",
        from_data.noise,
        from_data.velocity_lag,
        from_data.time_offset - IMU_TIME_OFFSET
    );
    let base = RunConfig {
        outages: outages.clone(),
        ..from_data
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
