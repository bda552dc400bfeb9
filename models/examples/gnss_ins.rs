//! The loosely coupled GNSS/INS on an IMU log and a GNSS solution with the settings of a TOML
//! file: per-outage end-of-outage errors, their mean, and the 95th percentiles per axis, for
//! the filter alone, with the RTS smoother, with NHC, with ZUPT, and without outages. (The
//! command `estimator gnss-ins` runs one configuration; this example compares several.)
//!
//! `cargo run --release -p estimator-models --example gnss_ins [IMU.csv GNSS.pos SETTINGS.toml]`
//! (default: drive-0708 from `../shared/data/ins/drive-0708` with `examples/drive-0708.toml`).

use estimator_models::gnss_ins::settings::Settings;
use estimator_models::gnss_ins::{
    evaluate, read_imu, read_pos, run, Evaluation, Nhc, RunConfig, Zupt,
};

fn print_eval(name: &str, e: &Evaluation, t0: f64, per_outage: bool) {
    println!("== {name}");
    if per_outage {
        print!("{}", e.outage_table(t0));
    } else {
        println!(
            "  end-of-outage horizontal mean {:.3} m (max {:.3}), vertical mean {:.3} m",
            e.mean_end_horizontal,
            e.max_end_horizontal(),
            e.mean_end_vertical
        );
    }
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

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let root = concat!(env!("CARGO_MANIFEST_DIR"), "/..");
    let (imu_path, pos_path, settings_path) = match args.as_slice() {
        [] => (
            format!("{root}/../shared/data/ins/drive-0708/imu.csv"),
            format!("{root}/../shared/data/ins/drive-0708/gnss.pos"),
            format!("{root}/examples/drive-0708.toml"),
        ),
        [a, b, c] => (a.clone(), b.clone(), c.clone()),
        _ => {
            eprintln!("usage: gnss_ins [IMU.csv GNSS.pos SETTINGS.toml]");
            std::process::exit(2);
        }
    };
    let fail = |e: String| -> ! {
        eprintln!("{e}");
        std::process::exit(1);
    };
    let imu = read_imu(&imu_path).unwrap_or_else(|e| fail(e.to_string()));
    let gnss = read_pos(&pos_path).unwrap_or_else(|e| fail(e.to_string()));
    let text = std::fs::read_to_string(&settings_path)
        .unwrap_or_else(|e| fail(format!("{settings_path}: {e}")));
    let resolved = Settings::from_toml(&text, &settings_path)
        .and_then(|s| s.resolve(&imu, &gnss))
        .unwrap_or_else(|e| fail(e));
    let t0 = gnss[0].t;
    let base = resolved.config;
    let outages = base.outages.clone();
    println!(
        "{} IMU samples, {} GNSS epochs, {} outages\nnoise: {:?}\nGNSS velocity {} (lag {:.4} s); IMU time offset {:+.4} s, drift {:+.3e} s/s",
        imu.len(),
        gnss.len(),
        outages.len(),
        base.noise,
        if base.velocity { "fused" } else { "not fused" },
        base.velocity_lag,
        base.time_offset,
        base.time_drift
    );
    for w in &resolved.warnings {
        println!("warning: {w}");
    }
    let cases: Vec<(&str, RunConfig)> = vec![
        (
            "filter as the settings give it, no constraints (smoothed too)",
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
            r.aligned_at.map(|t| t - t0),
            r.last.ba.as_slice(),
            r.last.bg.as_slice()
        );
        print_eval(name, &e, t0, !cfg.outages.is_empty());
        if let Some(s) = &r.smoothed {
            print_eval(
                &format!("{name}: RTS smoothed"),
                &evaluate(s, &gnss, &outages),
                t0,
                true,
            );
        }
    }
}
