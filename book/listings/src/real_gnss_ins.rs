//! Listings of the chapter "GNSS/INS through outages on a real drive": rtklibexplorer's
//! drive-0708 (100 Hz IMU, 4 Hz RTK GNSS; BSD 3-Clause) with upstream's eleven simulated 15 s
//! outages, the settings the data give about themselves, the loosely coupled filter with and
//! without non-holonomic constraints, the RTS-smoothed trajectory, and the figures of the data's
//! README for the outside runs A (velocity matching after the fact), B (real time) and C (no
//! outages).
//!
//! The data are read from `shared/data/ins/drive-0708/` beside the checkout ([`data_dir`]);
//! they are not in the repository. The three runs take about 40 s of CPU time in a debug build;
//! [`Runs::new`] makes them side by side on three threads, and a test file makes them once and
//! shares them.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use estimator_core::nalgebra::Vector3;
use estimator_models::gnss_ins::settings::{Resolved, Settings};
use estimator_models::gnss_ins::{
    datasheet_noise, evaluate, noise_at_rest, read_imu, read_pos, run, Evaluation, GnssEpoch,
    ImuSample, LocalNed, Nhc, Outage, Run, RunConfig,
};
use estimator_models::strapdown::ImuNoise;

use crate::figure::{panel, series, svg, Series};

/// The first GNSS epoch, t_gps_s (s): the README's times are seconds after it.
pub const T0: f64 = 1436038458.499;

/// Run B (upstream in real time, no velocity matching): end-of-outage horizontal error per
/// outage (m), from the README.
pub const B_END_HORIZONTAL: [f64; 11] = [
    8.69, 2.48, 5.12, 5.45, 13.35, 0.67, 10.41, 7.36, 7.02, 8.16, 3.76,
];
/// Run B: end-of-outage vertical error per outage (m).
pub const B_END_VERTICAL: [f64; 11] = [
    0.36, 0.49, 0.50, 1.43, 0.84, 1.22, 1.08, 0.07, 0.02, 0.39, 1.37,
];
/// Run A (velocity matching after the fact): end-of-outage horizontal error per outage (m).
pub const A_END_HORIZONTAL: [f64; 11] = [
    0.022, 0.019, 0.086, 0.048, 0.017, 0.105, 0.038, 0.019, 0.058, 0.100, 0.033,
];
/// Run A: the largest horizontal error inside each outage (m).
pub const A_MAX_HORIZONTAL: [f64; 11] = [
    0.69, 0.47, 0.27, 0.35, 0.54, 0.51, 0.47, 0.30, 0.35, 0.63, 0.25,
];
/// Run B's mean and RMS end-of-outage horizontal error and mean vertical error (m).
pub const B_SUMMARY: [f64; 3] = [6.59, 7.44, 0.71];
/// Run A's mean and RMS end-of-outage horizontal error and mean vertical error (m).
pub const A_SUMMARY: [f64; 3] = [0.050, 0.059, 0.002];
/// 95th percentiles of |error| N/E/D (m): run A over all, outage and other epochs.
pub const A_P95: [[f64; 3]; 3] = [
    [0.211, 0.375, 0.111],
    [0.329, 0.511, 0.193],
    [0.097, 0.095, 0.020],
];
/// … run B.
pub const B_P95: [[f64; 3]; 3] = [
    [2.764, 2.532, 0.518],
    [5.523, 4.492, 0.993],
    [0.097, 0.095, 0.020],
];
/// … run C (no outages), all epochs.
pub const C_P95: [f64; 3] = [0.087, 0.095, 0.022];

/// The folder `shared/data/ins/drive-0708`, or `None` (with a notice) when it is absent.
pub fn data_dir() -> Option<PathBuf> {
    crate::generated::shared_data("ins").map(|d| d.join("drive-0708"))
}

/// Upstream's IMU time offset (`drive_config.py`'s `imu_t_off`, as the README gives it; the
/// settings estimate the offset around it).
pub const UPSTREAM_TIME_OFFSET: f64 = -0.125;

/// The drive's settings file, `examples/drive-0708.toml` (what `estimator gnss-ins` reads).
pub const SETTINGS: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/../../examples/drive-0708.toml"
);

/// The drive: the IMU log, the GNSS solution and upstream's outages resolved to GNSS epochs.
#[derive(Debug, Clone)]
pub struct Drive {
    /// `imu.csv`.
    pub imu: Vec<ImuSample>,
    /// `gnss.pos`.
    pub gnss: Vec<GnssEpoch>,
    /// The eleven outages.
    pub outages: Vec<Outage>,
    /// The settings of [`SETTINGS`] resolved on the data (time offset and velocity latency
    /// estimated, white noise from the data).
    pub resolved: Resolved,
}

/// Reads the drive from `dir` and its settings; an error names the file, line and column.
pub fn load(dir: &Path) -> Result<Drive, String> {
    let path = |f: &str| dir.join(f).to_string_lossy().to_string();
    let imu = read_imu(&path("imu.csv")).map_err(|e| e.to_string())?;
    let gnss = read_pos(&path("gnss.pos")).map_err(|e| e.to_string())?;
    let text = std::fs::read_to_string(SETTINGS).map_err(|e| format!("{SETTINGS}: {e}"))?;
    let resolved = Settings::from_toml(&text, SETTINGS)?.resolve(&imu, &gnss)?;
    let outages = resolved.config.outages.clone();
    Ok(Drive {
        imu,
        gnss,
        outages,
        resolved,
    })
}

/// The three runs of the chapter and their evaluations.
#[derive(Debug, Clone)]
pub struct Runs {
    /// The settings of `examples/drive-0708.toml`, resolved on the data.
    pub config: RunConfig,
    /// Real time, GNSS position and velocity, no constraints.
    pub plain: Run,
    /// Real time with NHC, and (in [`Run::smoothed`]) its RTS-smoothed trajectory.
    pub nhc: Run,
    /// NHC without outages (run C's setting).
    pub no_outage: Run,
    /// Evaluations of `plain`, `nhc`, the smoothed `nhc` and `no_outage`, in that order.
    pub eval: [Evaluation; 4],
}

impl Runs {
    /// Makes the three runs.
    ///
    /// # Errors
    ///
    /// If the data give no settings or a run fails (with its message).
    pub fn new(d: &Drive) -> Result<Runs, String> {
        // ANCHOR: real_gnss_ins_runs
        let config = d.resolved.config.clone();
        let with_nhc = RunConfig {
            nhc: Some(Nhc::default()),
            smooth: true,
            ..config.clone()
        };
        let without_outages = RunConfig {
            outages: Vec::new(),
            smooth: false,
            ..with_nhc.clone()
        };
        // The three runs are independent: make them side by side, one thread each.
        let [plain, nhc, no_outage] = std::thread::scope(|s| {
            [&config, &with_nhc, &without_outages]
                .map(|c| s.spawn(move || run(&d.imu, &d.gnss, c).map_err(|e| e.to_string())))
                .map(|h| h.join().expect("a run does not panic"))
        });
        let (plain, nhc, no_outage) = (plain?, nhc?, no_outage?);
        let smoothed = nhc.smoothed.as_ref().ok_or("no smoothed output")?;
        let eval = [
            evaluate(&plain.output, &d.gnss, &d.outages),
            evaluate(&nhc.output, &d.gnss, &d.outages),
            evaluate(smoothed, &d.gnss, &d.outages),
            evaluate(&no_outage.output, &d.gnss, &[]),
        ];
        // ANCHOR_END: real_gnss_ins_runs
        Ok(Runs {
            config,
            plain,
            nhc,
            no_outage,
            eval,
        })
    }
}

/// The per-sample σ of a white noise of density `n` at the interval `dt`: n / √dt.
fn per_sample(psd: f64, dt: f64) -> f64 {
    (psd / dt).sqrt()
}

/// What the data say about themselves: sizes, the white noise of the IMU at rest and in motion
/// against the datasheet, the GNSS velocity's latency and the IMU time-offset correction; the
/// counts of each run.
pub fn settings(d: &Drive, r: &Runs) -> String {
    let mut s = String::new();
    let span = d.gnss[d.gnss.len() - 1].t - d.gnss[0].t;
    let _ = writeln!(
        s,
        "{} IMU samples ({:.2} s from the first GNSS epoch), {} GNSS epochs over {:.2} s, {} outages of {} withheld epochs each",
        d.imu.len(),
        d.imu[0].t - T0,
        d.gnss.len(),
        span,
        d.outages.len(),
        d.outages.first().map_or(0, |o| o.withheld)
    );
    let fixed = d.gnss.iter().filter(|g| g.q == 1).count();
    let _ = writeln!(
        s,
        "GNSS quality: {} fixed, {} float; position sd {:.4} m (N), velocity sd {:.4} m/s (N) at the first epoch",
        fixed,
        d.gnss.len() - fixed,
        d.gnss[0].sd.x,
        d.gnss[0].sdv.x
    );
    let dt = 0.01;
    let sheet = datasheet_noise();
    let rest = noise_at_rest(&d.imu[..3000], dt, sheet).expect("3000 samples");
    let line = |name: &str, n: &ImuNoise| {
        format!(
            "{name:<34} VRW {:.3e} m/s/√s ({:.4} m/s² per sample)   ARW {:.3e} rad/√s ({:.4} rad/s per sample)\n",
            n.vrw.psd().sqrt(),
            per_sample(n.vrw.psd(), dt),
            n.arw.psd().sqrt(),
            per_sample(n.arw.psd(), dt)
        )
    };
    s += "IMU white noise at 100 Hz:\n";
    s += &line("  datasheet (70 µg/√Hz, 0.0038°/s/√Hz)", &sheet);
    s += &line("  at rest, first 30 s (sample sd)", &rest);
    s += &line("  whole drive, first differences", &r.config.noise);
    let _ = writeln!(
        s,
        "  first differences / datasheet:  accelerometer {:.1}×, gyro {:.1}×",
        (r.config.noise.vrw.psd() / sheet.vrw.psd()).sqrt(),
        (r.config.noise.arw.psd() / sheet.arw.psd()).sqrt()
    );
    let _ = writeln!(
        s,
        "  at rest / datasheet:            accelerometer {:.1}×, gyro {:.1}×",
        (rest.vrw.psd() / sheet.vrw.psd()).sqrt(),
        (rest.arw.psd() / sheet.arw.psd()).sqrt()
    );
    let _ = writeln!(
        s,
        "  first differences / at rest:    accelerometer {:.1}×, gyro {:.1}×",
        (r.config.noise.vrw.psd() / rest.vrw.psd()).sqrt(),
        (r.config.noise.arw.psd() / rest.arw.psd()).sqrt()
    );
    let _ = writeln!(
        s,
        "GNSS velocity lag (from the GNSS solution alone): {:.4} s",
        r.config.velocity_lag
    );
    let span = d.imu[d.imu.len() - 1].t - d.imu[0].t;
    let _ = writeln!(
        s,
        "IMU time offset: upstream {UPSTREAM_TIME_OFFSET:+.3} s; fitted from the yaw rate with its drift {:+.3e} s/s: {:+.4} s at the first sample, {:+.4} s at the last",
        r.config.time_drift,
        r.config.time_offset,
        r.config.time_offset + r.config.time_drift * span
    );
    for (name, run) in [
        ("no constraints", &r.plain),
        ("NHC", &r.nhc),
        ("NHC, no outages", &r.no_outage),
    ] {
        let c = run.counts;
        let _ = writeln!(
            s,
            "run {name:<16}: heading aligned at {:.2} s; GNSS position fused {} (rejected {}, forced {}), velocity fused {} (rejected {}), withheld {}, NHC {}",
            run.aligned_at.map_or(f64::NAN, |t| t - T0),
            c.position,
            c.position_rejected,
            c.position_forced,
            c.velocity,
            c.velocity_rejected,
            c.withheld,
            c.nhc
        );
    }
    s
}

/// Per outage: the window, our end-of-outage horizontal error without and with NHC next to run
/// B's, the vertical error next to B's, and the smoothed end and largest error next to run A's.
pub fn per_outage(r: &Runs) -> String {
    let mut s = String::from(
        " #  t_a    t_b  | end horizontal (m)       | end vertical (m)  | smoothed (m)       | run A (m)\n\
        \x20                | plain    NHC    run B    | NHC     run B     | end     max        | end     max\n",
    );
    let [plain, nhc, smooth, _] = &r.eval;
    for (i, ((p, n), m)) in plain
        .outages
        .iter()
        .zip(&nhc.outages)
        .zip(&smooth.outages)
        .enumerate()
    {
        let _ = writeln!(
            s,
            "{:2} {:6.2} {:6.2} | {:6.2} {:6.2} {:6.2}    | {:5.2}   {:5.2}     | {:6.3}  {:6.3}     | {:6.3}  {:5.2}",
            i + 1,
            n.outage.t_a - T0,
            n.outage.t_b - T0,
            p.end_horizontal,
            n.end_horizontal,
            B_END_HORIZONTAL[i],
            n.end.z.abs(),
            B_END_VERTICAL[i],
            m.end_horizontal,
            m.max_horizontal,
            A_END_HORIZONTAL[i],
            A_MAX_HORIZONTAL[i]
        );
    }
    s
}

fn rms(v: &[f64]) -> f64 {
    (v.iter().map(|x| x * x).sum::<f64>() / v.len() as f64).sqrt()
}

fn p95(v: &Vector3<f64>) -> String {
    format!("{:.3} / {:.3} / {:.3}", v.x, v.y, v.z)
}

fn p95_ref(v: &[f64; 3]) -> String {
    format!("{:.3} / {:.3} / {:.3}", v[0], v[1], v[2])
}

/// The summary over the eleven outages and the 95th percentiles of |error| per axis (N/E/D),
/// ours next to the outside runs.
pub fn summary(r: &Runs) -> String {
    let mut s = String::from(
        "end-of-outage error over the 11 outages (m)   horiz mean   horiz max   horiz RMS   vert mean\n",
    );
    let names = [
        "this crate, real time, no constraints",
        "this crate, real time, NHC",
        "this crate, NHC, RTS smoothed",
    ];
    for (name, e) in names.iter().zip(&r.eval) {
        let h: Vec<f64> = e.outages.iter().map(|o| o.end_horizontal).collect();
        let _ = writeln!(
            s,
            "{name:<45} {:10.3}   {:9.3}   {:9.3}   {:9.3}",
            e.mean_end_horizontal,
            h.iter().copied().fold(0.0, f64::max),
            rms(&h),
            e.mean_end_vertical
        );
    }
    let _ = writeln!(
        s,
        "{:<45} {:10.3}   {:9.3}   {:9.3}   {:9.3}",
        "run B, upstream real time", B_SUMMARY[0], 13.35, B_SUMMARY[1], B_SUMMARY[2]
    );
    let _ = writeln!(
        s,
        "{:<45} {:10.3}   {:9.3}   {:9.3}   {:9.3}",
        "run A, upstream with velocity matching", A_SUMMARY[0], 0.105, A_SUMMARY[1], A_SUMMARY[2]
    );
    s += "\n95th percentile of |fused − GNSS| N / E / D (m)\n";
    let _ = writeln!(
        s,
        "{:<45} {:<23}  {:<23}  {:<23}",
        "", "all epochs", "outage epochs", "other epochs"
    );
    for (name, e) in names.iter().zip(&r.eval) {
        let _ = writeln!(
            s,
            "{name:<45} {:<23}  {:<23}  {:<23}",
            p95(&e.p95_all),
            p95(&e.p95_outage),
            p95(&e.p95_rest)
        );
    }
    let _ = writeln!(
        s,
        "{:<45} {:<23}  {:<23}  {:<23}",
        "run B",
        p95_ref(&B_P95[0]),
        p95_ref(&B_P95[1]),
        p95_ref(&B_P95[2])
    );
    let _ = writeln!(
        s,
        "{:<45} {:<23}  {:<23}  {:<23}",
        "run A",
        p95_ref(&A_P95[0]),
        p95_ref(&A_P95[1]),
        p95_ref(&A_P95[2])
    );
    let _ = writeln!(
        s,
        "{:<45} {:<23}",
        "this crate, NHC, no outages",
        p95(&r.eval[3].p95_all)
    );
    let _ = writeln!(
        s,
        "{:<45} {:<23}",
        "run C, upstream, no outages",
        p95_ref(&C_P95)
    );
    s
}

/// Every `k`-th point of a list.
fn every<T: Copy>(v: &[T], k: usize) -> impl Iterator<Item = T> + '_ {
    v.iter().step_by(k.max(1)).copied()
}

/// The points of `pts` with times inside an outage, one piece per outage (a gap between).
fn in_outages(pts: &[(f64, (f64, f64))], outages: &[Outage]) -> Vec<(f64, f64)> {
    let mut v = Vec::new();
    for o in outages {
        v.extend(
            pts.iter()
                .filter(|(t, _)| o.t_a < *t && *t < o.t_b)
                .map(|(_, p)| *p),
        );
        v.push((f64::NAN, f64::NAN));
    }
    v
}

/// The drive seen from above (east, north about the first GNSS epoch): the GNSS track with
/// the withheld stretches marked, then outages 1 and 5 close up with the GNSS epochs around
/// them, our real-time positions without and with NHC, and the smoothed ones.
pub fn trajectory_figure(d: &Drive, r: &Runs) -> String {
    let frame = LocalNed::new(&d.gnss[0].lla);
    let en = |lla: &Vector3<f64>| {
        let n = frame.ned(lla);
        (n.y, n.x)
    };
    let truth: Vec<(f64, (f64, f64))> = d.gnss.iter().map(|g| (g.t, en(&g.lla))).collect();
    let mut overview = panel(
        "drive-0708 from above: the GNSS track and the 11 outages (withheld epochs)",
        "east (m)",
        "north (m)",
        vec![
            series("GNSS (RTK fix)", truth.iter().map(|(_, p)| *p).collect()),
            series("withheld in an outage", in_outages(&truth, &d.outages)),
        ],
    );
    overview.equal_axes = true;
    let mut panels = vec![overview];
    for k in [0usize, 4] {
        let o = d.outages[k];
        let window = |out: &[estimator_models::gnss_ins::Output]| -> Vec<(f64, f64)> {
            out.iter()
                .filter(|x| o.t_a - 1.0 < x.t && x.t < o.t_b)
                .step_by(2)
                .map(|x| en(&x.lla))
                .collect()
        };
        let mut p = panel(
            &format!(
                "outage {}: {:.2} to {:.2} s after the first GNSS epoch",
                k + 1,
                o.t_a - T0,
                o.t_b - T0
            ),
            "east (m)",
            "north (m)",
            vec![
                series(
                    "GNSS (withheld inside the outage)",
                    truth
                        .iter()
                        .filter(|(t, _)| o.t_a - 1.0 < *t && *t <= o.t_b)
                        .map(|(_, p)| *p)
                        .collect(),
                ),
                series("real time, no constraints", window(&r.plain.output)),
                series("real time, NHC", window(&r.nhc.output)),
                series(
                    "NHC, RTS smoothed",
                    window(r.nhc.smoothed.as_deref().unwrap_or(&[])),
                ),
            ],
        );
        p.equal_axes = true;
        panels.push(p);
    }
    svg(&panels)
}

/// Horizontal error against time for a list of outputs (every `k`-th epoch).
fn horizontal_error(
    name: &str,
    out: &[estimator_models::gnss_ins::Output],
    d: &Drive,
    k: usize,
) -> Series {
    let frame = LocalNed::new(&d.gnss[0].lla);
    let truth: Vec<Vector3<f64>> = d.gnss.iter().map(|g| frame.ned(&g.lla)).collect();
    let mut pts = Vec::new();
    for o in every(out, k) {
        let i = d.gnss.partition_point(|g| g.t <= o.t);
        if i == 0 || i >= d.gnss.len() {
            continue;
        }
        let s = (o.t - d.gnss[i - 1].t) / (d.gnss[i].t - d.gnss[i - 1].t);
        let x = truth[i - 1] + (truth[i] - truth[i - 1]) * s;
        pts.push((o.t - T0, (frame.ned(&o.lla) - x).xy().norm()));
    }
    series(name, pts)
}

/// The horizontal error over the drive (real time with and without NHC, smoothed), and the
/// end-of-outage horizontal error of each outage next to runs B and A.
pub fn errors_figure(d: &Drive, r: &Runs) -> String {
    let smoothed = r.nhc.smoothed.as_deref().unwrap_or(&[]);
    let top = panel(
        "horizontal error against the GNSS solution (withheld epochs included)",
        "seconds after the first GNSS epoch",
        "horizontal error (m)",
        vec![
            horizontal_error("real time, no constraints", &r.plain.output, d, 10),
            horizontal_error("real time, NHC", &r.nhc.output, d, 10),
            horizontal_error("NHC, RTS smoothed", smoothed, d, 10),
        ],
    )
    .with_shading(
        "GNSS withheld",
        d.outages.iter().map(|o| (o.t_a - T0, o.t_b - T0)).collect(),
    );
    let per = |e: &Evaluation| -> Vec<(f64, f64)> {
        e.outages
            .iter()
            .enumerate()
            .map(|(i, o)| ((i + 1) as f64, o.end_horizontal))
            .collect()
    };
    let refs = |v: &[f64; 11]| -> Vec<(f64, f64)> {
        v.iter()
            .enumerate()
            .map(|(i, x)| ((i + 1) as f64, *x))
            .collect()
    };
    let bottom = panel(
        "end-of-outage horizontal error, outage by outage",
        "outage",
        "horizontal error at the end (m)",
        vec![
            series("real time, no constraints", per(&r.eval[0])),
            series("real time, NHC", per(&r.eval[1])),
            series("NHC, RTS smoothed", per(&r.eval[2])),
            crate::figure::dashed("run B (upstream, real time)", refs(&B_END_HORIZONTAL)),
            crate::figure::dashed(
                "run A (upstream, velocity matching)",
                refs(&A_END_HORIZONTAL),
            ),
        ],
    );
    svg(&[top, bottom])
}

/// The answers of the exercises, from the data and the runs: the free-inertial error of a
/// tilt and of a bias over 15 s, the speed statistics and what the time-offset correction and
/// the velocity lag are worth at them.
pub fn exercises(d: &Drive, r: &Runs) -> String {
    let g = 9.80665;
    let t: f64 = 15.0;
    let mut s = String::new();
    let _ = writeln!(
        s,
        "tilt 1 mrad for 15 s: ½ g δθ t² = {:.3} m; accelerometer bias 0.01 m/s²: ½ b t² = {:.3} m",
        0.5 * g * 1e-3 * t * t,
        0.5 * 0.01 * t * t
    );
    let mean_b = B_SUMMARY[0];
    let _ = writeln!(
        s,
        "run B's mean 6.59 m in 15 s is a constant acceleration error of 2·6.59/15² = {:.4} m/s² ({:.1} mrad of tilt)",
        2.0 * mean_b / (t * t),
        2.0 * mean_b / (t * t) / g * 1e3
    );
    let mut speeds: Vec<f64> = d.gnss.iter().map(|e| e.velocity.xy().norm()).collect();
    speeds.sort_by(f64::total_cmp);
    let median = estimator_models::gnss_ins::percentile(&speeds, 50.0);
    let p95 = estimator_models::gnss_ins::percentile(&speeds, 95.0);
    // The correction to upstream's offset at the middle of the log.
    let span = d.imu[d.imu.len() - 1].t - d.imu[0].t;
    let delta = r.config.time_offset + r.config.time_drift * 0.5 * span - UPSTREAM_TIME_OFFSET;
    let _ = writeln!(
        s,
        "speed over ground: median {median:.2} m/s, 95th percentile {p95:.2} m/s; the {:+.4} s time-offset correction (at the middle of the log) is {:.3} m at the median speed",
        delta,
        (delta * median).abs()
    );
    let lag = r.config.velocity_lag;
    let accel: Vec<f64> = d
        .gnss
        .windows(2)
        .map(|w| (w[1].velocity - w[0].velocity).xy().norm() / (w[1].t - w[0].t))
        .collect();
    let a95 = estimator_models::gnss_ins::percentile(&accel, 95.0);
    let _ = writeln!(
        s,
        "GNSS velocity lag {lag:.4} s; at the 95th-percentile horizontal acceleration {a95:.2} m/s² the lagged velocity is off by {:.3} m/s, {:.2} m after 15 s",
        a95 * lag,
        a95 * lag * t
    );
    let n = &r.config.noise;
    let _ = writeln!(
        s,
        "accelerometer white noise {:.4} m/s² per sample at 100 Hz: N = σ √dt = {:.3e} m/s/√s; after 15 s a velocity random walk of N √t = {:.3} m/s and a position error of N √(t³/3) = {:.3} m",
        per_sample(n.vrw.psd(), 0.01),
        n.vrw.psd().sqrt(),
        n.vrw.psd().sqrt() * t.sqrt(),
        n.vrw.psd().sqrt() * (t.powi(3) / 3.0).sqrt()
    );
    s
}

/// The Jacobian page of the non-holonomic constraint, from the model's own symbolic output
/// (`constraints::SYMBOLIC`): its H over the 15 error states, as the macro derived it.
pub fn nhc_jacobian() -> String {
    let nhc: Vec<_> = estimator_models::gnss_ins::constraints::SYMBOLIC
        .iter()
        .filter(|f| f.name == "nhc")
        .copied()
        .collect();
    let mut s = String::from(
        "<!-- Generated by book/listings/tests/real_gnss_ins.rs from \
         estimator_models::gnss_ins::constraints::SYMBOLIC; do not edit. -->\n\n",
    );
    crate::jacobians::case_section(
        &mut s,
        "The non-holonomic constraint",
        "estimator_models::gnss_ins::constraints::nhc",
        &nhc,
    );
    s += crate::jacobians::PATTERN_LEGEND;
    while s.ends_with("\n\n") {
        s.pop();
    }
    s
}
