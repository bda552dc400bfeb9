//! Listings of the chapter "Attitude on the BROAD benchmark": BROAD trial 02 (undisturbed,
//! slow rotation; Laidig et al., *Data* 6(7):72, 2021, CC BY 4.0), the checks of its frames
//! against the optical truth, the error-state AHRS of `estimator_models::ahrs` in its two
//! magnetometer modes and without a magnetometer, and the BROAD metric next to the published
//! Madgwick and Mahony figures; then the same default filter on all twelve BROAD trials given
//! ([`broad_trials`]).
//!
//! The data are read from `shared/data/ahrs/broad-NN/trial.csv` beside the checkout
//! ([`data_dir`], [`all_trials_dir`]); they are not in the repository.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use estimator_core::nalgebra::{UnitQuaternion, Vector3};
use estimator_models::ahrs::broad::{self, Row};
use estimator_models::ahrs::{broad_config, Ahrs, AhrsConfig, MagMode};

use crate::figure::{panel, series, svg};

/// The trial's sample interval (s): 1 / 285.714285714 Hz. The runs take their time steps from
/// the time column; this is used only to turn the rest phase's σ into an ARW.
pub const DT: f64 = 0.0035;

/// Published RMSE (deg) on this trial, total / heading / inclination: Madgwick with the
/// all-trial parameters (β = 0.12).
pub const MADGWICK_TAGP: [f64; 3] = [1.497, 1.264, 0.802];
/// … Madgwick's lowest on this trial over its β grid (per metric).
pub const MADGWICK_MIN: [f64; 3] = [1.484, 1.200, 0.770];
/// … Mahony with the all-trial parameters (Kp = 0.74, Ki = 0.0012).
pub const MAHONY_TAGP: [f64; 3] = [2.966, 2.891, 0.664];
/// … Mahony's lowest on this trial over its (Kp, Ki) grid (per metric).
pub const MAHONY_MIN: [f64; 3] = [1.825, 1.688, 0.584];

/// The folder `shared/data/ahrs/broad-02` of `trial.csv`, or `None` (with a notice) when absent.
pub fn data_dir() -> Option<PathBuf> {
    all_trials_dir().map(|d| d.join("broad-02"))
}

/// The folder `shared/data/ahrs` of the twelve trials (`broad-NN/trial.csv` and
/// `broad-NN/README.md`), or `None` (with a notice) when absent.
pub fn all_trials_dir() -> Option<PathBuf> {
    crate::generated::shared_data("ahrs")
}

/// Reads `trial.csv` of `dir`.
pub fn load(dir: &Path) -> Result<Vec<Row>, String> {
    let path = dir.join("trial.csv");
    let text = std::fs::read_to_string(&path).map_err(|e| format!("{}: {e}", path.display()))?;
    broad::parse(&text)
}

/// One scored sample: time and the BROAD errors (deg) total, heading, inclination.
pub type Scored = (f64, [f64; 3]);

/// A run over the trial: the metric, the magnetometer counts, and the scored samples.
#[derive(Debug, Clone)]
pub struct Trial {
    /// The name of the setting.
    pub name: &'static str,
    /// RMSE (deg) total, heading, inclination over the scored samples.
    pub rmse: [f64; 3],
    /// Samples scored (movement == 1 with a truth).
    pub samples: usize,
    /// Magnetometer readings fused, rejected (by the gate or the disturbance detector), skipped
    /// as held repeats.
    pub mag: [usize; 3],
    /// … of the rejected, those the disturbance detector flagged.
    pub mag_disturbed: usize,
    /// Zero-rate updates fused at rest.
    pub rest_updates: usize,
    /// The run's warnings ([`broad::Warning`]), as printed.
    pub warnings: Vec<String>,
    /// The final gyro-bias estimate (rad/s).
    pub gyro_bias: Vector3<f64>,
    /// Every scored sample.
    pub scored: Vec<Scored>,
}

fn degrees(e: [f64; 3]) -> [f64; 3] {
    e.map(f64::to_degrees)
}

/// The AHRS over the trial with the magnetometer in `mode` ([`broad::filter`]), every scored
/// sample kept.
pub fn with_magnetometer(rows: &[Row], name: &'static str, mode: MagMode) -> Trial {
    let mut scored = Vec::new();
    // ANCHOR: real_ahrs_run
    let run = broad::filter(rows, broad_config(mode), |row, ahrs| {
        if let (true, Some(truth)) = (row.movement, row.truth) {
            scored.push((row.t, degrees(broad::errors(&ahrs.attitude(), &truth))));
        }
    })
    .expect("the filter runs over the trial");
    // ANCHOR_END: real_ahrs_run
    let rmse = run.rmse.expect("the trial has scored samples");
    Trial {
        name,
        rmse: [rmse.total, rmse.heading, rmse.inclination],
        samples: rmse.samples,
        mag: [run.mag_accepted, run.mag_rejected, run.mag_repeats],
        mag_disturbed: run.mag_disturbed,
        rest_updates: run.rest_updates,
        warnings: run.warnings.iter().map(ToString::to_string).collect(),
        gyro_bias: run.gyro_bias,
        scored,
    }
}

/// The same filter with the gyro and the accelerometer alone, the accelerometer σ per reading
/// `accel_std` (m/s²), its corrections restricted to tilt or not (`tilt_only`): started from
/// the first acc/mag sample like the others, then no magnetometer at all, so nothing observes
/// the heading.
pub fn without_magnetometer(
    rows: &[Row],
    name: &'static str,
    accel_std: f64,
    tilt_only: bool,
) -> Trial {
    let cfg = AhrsConfig {
        accel_std,
        accel_tilt_only: tilt_only,
        ..broad_config(MagMode::Heading)
    };
    // ANCHOR: real_ahrs_no_mag
    let mut ahrs = Ahrs::from_first_sample(&rows[0].acc, &rows[0].mag, cfg).expect("a start");
    let mut scored = Vec::new();
    for w in rows.windows(2) {
        let row = &w[1];
        ahrs.predict(&row.gyr, row.t - w[0].t)
            .expect("a prediction");
        ahrs.update_accelerometer(&row.acc).expect("an update");
        ahrs.update_rest(&row.gyr).expect("a zero-rate update");
        if let (true, Some(truth)) = (row.movement, row.truth) {
            scored.push((row.t, degrees(broad::errors(&ahrs.attitude(), &truth))));
        }
    }
    // ANCHOR_END: real_ahrs_no_mag
    let rmse = [0, 1, 2].map(|i| {
        (scored.iter().map(|(_, e)| e[i] * e[i]).sum::<f64>() / scored.len() as f64).sqrt()
    });
    Trial {
        name,
        rmse,
        samples: scored.len(),
        mag: [0, 0, 0],
        mag_disturbed: 0,
        rest_updates: ahrs.stats().rest_updates,
        warnings: Vec::new(),
        gyro_bias: ahrs.gyro_bias(),
        scored,
    }
}

/// The four runs of the chapter: heading magnetometer (the default), vector magnetometer, and
/// no magnetometer, once with the textbook accelerometer update (σ 0.1 m/s², its corrections
/// free to turn the heading) and once with the default one (σ 0.4 m/s², tilt only).
/// The runs are independent and made side by side, one thread each.
pub fn trials(rows: &[Row]) -> [Trial; 4] {
    std::thread::scope(|s| {
        let runs = [
            s.spawn(|| with_magnetometer(rows, "heading magnetometer (default)", MagMode::Heading)),
            s.spawn(|| with_magnetometer(rows, "vector magnetometer", MagMode::Vector)),
            s.spawn(|| {
                let name = "no magnetometer, σ 0.1, accelerometer turns the heading";
                without_magnetometer(rows, name, 0.1, false)
            }),
            s.spawn(|| {
                let name = "no magnetometer, σ 0.4, accelerometer tilts only (default)";
                without_magnetometer(rows, name, 0.4, true)
            }),
        ];
        runs.map(|h| h.join().expect("a run does not panic"))
    })
}

fn sd(values: &[Vector3<f64>]) -> f64 {
    let n = values.len() as f64;
    let mean = values.iter().sum::<Vector3<f64>>() / n;
    let var = values
        .iter()
        .map(|v| (v - mean).map(|x| x * x))
        .sum::<Vector3<f64>>()
        / (n - 1.0);
    (var.sum() / 3.0).sqrt()
}

fn percentile(values: &[f64], p: f64) -> f64 {
    estimator_models::gnss_ins::percentile(values, p)
}

/// What the trial holds and the checks of its frames: sizes, the movement phase, the missing
/// truth; the accelerometer and the magnetometer rotated into the truth frame (up is +z; the
/// field's heading is magnetic north); the white noise at rest before the movement.
pub fn frames(rows: &[Row]) -> String {
    let mut s = String::new();
    let moving: Vec<&Row> = rows.iter().filter(|r| r.movement).collect();
    let missing = rows.iter().filter(|r| r.truth.is_none()).count();
    let _ = writeln!(
        s,
        "{} samples at {:.1} Hz ({:.2} s); movement == 1 from {:.4} to {:.4} s ({} samples); truth missing in {} samples, {} of them in the movement phase",
        rows.len(),
        1.0 / DT,
        rows[rows.len() - 1].t + DT,
        moving.first().map_or(f64::NAN, |r| r.t),
        moving.last().map_or(f64::NAN, |r| r.t),
        moving.len(),
        missing,
        moving.iter().filter(|r| r.truth.is_none()).count()
    );
    // ANCHOR: real_ahrs_frames
    let with_truth: Vec<(&Row, UnitQuaternion<f64>)> =
        rows.iter().filter_map(|r| Some((r, r.truth?))).collect();
    // Rotating the specific force into the truth frame: +g on the frame's z axis if z is up.
    let acc_enu = with_truth
        .iter()
        .map(|(r, q)| q * r.acc)
        .sum::<Vector3<f64>>()
        / with_truth.len() as f64;
    // The heading of the measured field in the truth frame (from +y towards +x, i.e. from
    // north towards east): 0 if the frame's north is magnetic north.
    let mut mag_heading: Vec<f64> = with_truth
        .iter()
        .map(|(r, q)| {
            let m = q * r.mag;
            m.x.atan2(m.y).to_degrees()
        })
        .collect();
    // ANCHOR_END: real_ahrs_frames
    mag_heading.sort_by(f64::total_cmp);
    let _ = writeln!(
        s,
        "mean specific force in the truth frame: ({:.3}, {:.3}, {:.3}) m/s², |f| {:.3}",
        acc_enu.x,
        acc_enu.y,
        acc_enu.z,
        acc_enu.norm()
    );
    let _ = writeln!(
        s,
        "heading of the magnetic field in the truth frame: median {:.2}°, 5th to 95th percentile {:.1}° to {:.1}°",
        percentile(&mag_heading, 50.0),
        percentile(&mag_heading, 5.0),
        percentile(&mag_heading, 95.0)
    );
    let m_enu: Vec<Vector3<f64>> = with_truth.iter().map(|(r, q)| q * r.mag).collect();
    let mean_m = m_enu.iter().sum::<Vector3<f64>>() / m_enu.len() as f64;
    let h = mean_m.xy().norm();
    let _ = writeln!(
        s,
        "mean field in the truth frame: ({:.2}, {:.2}, {:.2}) µT, |B| {:.2} µT, horizontal {:.2} µT, dip {:.1}°",
        mean_m.x,
        mean_m.y,
        mean_m.z,
        mean_m.norm(),
        h,
        (-mean_m.z).atan2(h).to_degrees()
    );
    let rest: Vec<&Row> = rows.iter().filter(|r| r.t < 40.0).collect();
    let g = sd(&rest.iter().map(|r| r.gyr).collect::<Vec<_>>());
    let a = sd(&rest.iter().map(|r| r.acc).collect::<Vec<_>>());
    let m = sd(&rest.iter().map(|r| r.mag).collect::<Vec<_>>());
    let _ = writeln!(
        s,
        "at rest (t < 40 s, {} samples): gyro σ {:.5} rad/s (ARW σ√dt = {:.2e} rad/√s), accelerometer σ {:.4} m/s², magnetometer σ {:.3} µT",
        rest.len(),
        g,
        g * DT.sqrt(),
        a,
        m
    );
    let repeats = rows.windows(2).filter(|w| w[0].mag == w[1].mag).count();
    let _ = writeln!(
        s,
        "magnetometer readings equal to the previous one (held by the logger): {repeats} of {}",
        rows.len() - 1
    );
    s
}

fn row3(name: &str, e: &[f64; 3]) -> String {
    format!("{name:<58} {:>7.3}  {:>7.3}  {:>11.3}\n", e[0], e[1], e[2])
}

/// The result table: our three settings next to the published Madgwick and Mahony figures, and
/// the magnetometer counts and final gyro bias of our runs.
pub fn table(trials: &[Trial; 4]) -> String {
    let mut s = format!(
        "{:<58} {:>7}  {:>7}  {:>11}\n",
        "RMSE over the movement phase (deg)", "total", "heading", "inclination"
    );
    for t in trials {
        s += &row3(t.name, &t.rmse);
    }
    s += &row3("published: Madgwick, all-trial β = 0.12", &MADGWICK_TAGP);
    s += &row3("published: Madgwick, best β on this trial", &MADGWICK_MIN);
    s += &row3(
        "published: Mahony, all-trial Kp 0.74, Ki 0.0012",
        &MAHONY_TAGP,
    );
    s += &row3(
        "published: Mahony, best (Kp, Ki) on this trial",
        &MAHONY_MIN,
    );
    s += "\n";
    for t in trials {
        let largest = |i: usize| {
            t.scored
                .iter()
                .map(|(x, e)| (*x, e[i]))
                .fold((f64::NAN, 0.0), |a, b| if b.1 > a.1 { b } else { a })
        };
        let (heading, inclination) = (largest(1), largest(2));
        let _ = writeln!(
            s,
            "{}: {} samples scored; largest heading error {:.2}° at {:.1} s, largest inclination error {:.2}° at {:.1} s; magnetometer fused {}, rejected {} ({} by the disturbance detector), held repeats {}; {} zero-rate updates at rest; final gyro bias ({:.5}, {:.5}, {:.5}) rad/s",
            t.name,
            t.samples,
            heading.1,
            heading.0,
            inclination.1,
            inclination.0,
            t.mag[0],
            t.mag[1],
            t.mag_disturbed,
            t.mag[2],
            t.rest_updates,
            t.gyro_bias.x,
            t.gyro_bias.y,
            t.gyro_bias.z
        );
        for w in &t.warnings {
            let _ = writeln!(s, "  warning: {w}");
        }
    }
    s
}

/// The errors against time over the movement phase (every 20th scored sample): the three
/// BROAD errors of the default run, and the heading error of the three settings.
pub fn figure(trials: &[Trial; 4]) -> String {
    let pick = |t: &Trial, i: usize| -> Vec<(f64, f64)> {
        t.scored
            .iter()
            .step_by(20)
            .map(|(x, e)| (*x, e[i]))
            .collect()
    };
    let top = panel(
        "BROAD trial 02: attitude error of the AHRS (heading magnetometer)",
        "time (s)",
        "error (deg)",
        vec![
            series("total", pick(&trials[0], 0)),
            series("heading", pick(&trials[0], 1)),
            series("inclination", pick(&trials[0], 2)),
        ],
    );
    let bottom = panel(
        "heading error with each way of using the magnetometer",
        "time (s)",
        "heading error (deg)",
        trials.iter().map(|t| series(t.name, pick(t, 1))).collect(),
    );
    svg(&[top, bottom])
}

/// The answers of the exercises: the metric on a pure 90° heading offset (the NWU-to-ENU
/// rotation a Madgwick output needs), the identity cos(total/2) = cos(heading/2)·cos(incl/2)
/// on the default run, and the heading σ of one magnetometer reading.
pub fn exercises(rows: &[Row], trials: &[Trial; 4]) -> String {
    let mut s = String::new();
    let truth = rows
        .iter()
        .find_map(|r| r.truth.filter(|_| r.movement))
        .expect("a scored sample");
    let nwu = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), 90f64.to_radians()) * truth;
    let e = degrees(broad::errors(&nwu, &truth));
    let _ = writeln!(
        s,
        "an estimate turned 90° about the vertical: total {:.3}°, heading {:.3}°, inclination {:.3}°",
        e[0], e[1], e[2]
    );
    let worst = trials[0]
        .scored
        .iter()
        .map(|(_, e)| {
            let [t, h, i] = e.map(|x| (x.to_radians() / 2.0).cos());
            (t - h * i).abs()
        })
        .fold(0.0, f64::max);
    let _ = writeln!(
        s,
        "largest |cos(total/2) − cos(heading/2)·cos(inclination/2)| over the default run: {worst:.1e}"
    );
    let cfg = broad_config(MagMode::Heading);
    // The mean horizontal field over the samples with a truth.
    let horizontal: Vec<f64> = rows
        .iter()
        .filter_map(|r| Some((r.truth? * r.mag).xy().norm()))
        .collect();
    let h = horizontal.iter().sum::<f64>() / horizontal.len() as f64;
    let from_noise = cfg.mag_std / h;
    let _ = writeln!(
        s,
        "heading σ of one magnetometer reading at the mean horizontal field: σ_m / B_h = {:.2} / {:.2} = {:.4} rad ({:.2}°); with the 0.05 rad floor √(σ² + 0.05²) = {:.4} rad ({:.2}°)",
        cfg.mag_std,
        h,
        from_noise,
        from_noise.to_degrees(),
        from_noise.hypot(cfg.heading_floor_std),
        from_noise.hypot(cfg.heading_floor_std).to_degrees()
    );
    let n = cfg.gyro_arw;
    let span: f64 = 153.048 - 40.0715;
    let _ = writeln!(
        s,
        "gyro alone over the {span:.1} s movement phase: ARW gives a heading σ of N √T = {:.2e} rad ({:.3}°); a bias left at 0.001 rad/s gives {:.1}°",
        n * span.sqrt(),
        (n * span.sqrt()).to_degrees(),
        (0.001 * span).to_degrees()
    );
    for t in &trials[2..] {
        let at = |time: f64| {
            t.scored
                .iter()
                .find(|(x, _)| *x >= time)
                .map_or(f64::NAN, |(_, e)| e[1])
        };
        let (worst_t, worst) = t
            .scored
            .iter()
            .map(|(x, e)| (*x, e[1]))
            .fold((f64::NAN, 0.0), |a, b| if b.1 > a.1 { b } else { a });
        let _ = writeln!(
            s,
            "{}: heading error {:.2}° at 40.5 s, {:.2}° at 42.5 s, largest {:.2}° at {:.1} s, {:.2}° at the end of the movement phase",
            t.name,
            at(40.5),
            at(42.5),
            worst,
            worst_t,
            t.scored.last().map_or(f64::NAN, |(_, e)| e[1])
        );
    }
    s
}

/// The BROAD trials given in `shared/data/ahrs/`, in order.
pub const BROAD_TRIALS: [&str; 12] = [
    "01", "02", "06", "10", "15", "21", "24", "26", "28", "29", "32", "35",
];

/// The trials the default settings were chosen on (README.md); the other six were run after.
pub const CHOSEN_ON: [&str; 6] = ["01", "06", "15", "24", "28", "32"];

/// One BROAD trial run with the defaults, next to its README's published figures.
#[derive(Debug, Clone)]
pub struct BroadTrial {
    /// The trial's number, "01" to "35".
    pub id: &'static str,
    /// Its name from the README's title, e.g. "undisturbed slow rotation B".
    pub name: String,
    /// Our RMSE (deg) total, heading, inclination.
    pub rmse: [f64; 3],
    /// Madgwick's published RMSE (deg) with the all-trial parameters, total, heading,
    /// inclination.
    pub madgwick: [f64; 3],
    /// … Mahony's.
    pub mahony: [f64; 3],
}

impl BroadTrial {
    /// Whether our total is below the better of the two published totals.
    pub fn beaten(&self) -> bool {
        self.rmse[0] < self.madgwick[0].min(self.mahony[0])
    }
}

/// The published RMSE of `algorithm` ("Madgwick" or "Mahony") with the all-trial (TAGP)
/// parameters, total, heading and inclination, from a trial README's results table (the rows
/// `| algorithm | metric | TAGP | … |`).
pub fn published(readme: &str, algorithm: &str) -> Result<[f64; 3], String> {
    let mut out = [f64::NAN; 3];
    for (i, metric) in ["total", "heading", "inclination"].iter().enumerate() {
        let prefix = format!("| {algorithm} | {metric} |");
        let row = readme
            .lines()
            .find(|l| l.starts_with(&prefix))
            .ok_or_else(|| format!("no {prefix:?} row in the README"))?;
        let cell = row.split('|').nth(3).unwrap_or("").trim();
        out[i] = cell
            .parse()
            .map_err(|e| format!("{prefix:?}: {cell:?}: {e}"))?;
    }
    Ok(out)
}

/// Every trial of [`BROAD_TRIALS`] in `dir` run with the one default setting
/// (`broad_config(MagMode::Heading)`, which is `AhrsConfig::default()` and the committed
/// `examples/ahrs.toml`), side by side on a few threads.
pub fn broad_trials(dir: &Path) -> Result<Vec<BroadTrial>, String> {
    let one = |id: &'static str| -> Result<BroadTrial, String> {
        let trial = dir.join(format!("broad-{id}"));
        let readme = trial.join("README.md");
        let readme =
            std::fs::read_to_string(&readme).map_err(|e| format!("{}: {e}", readme.display()))?;
        let name = readme
            .lines()
            .next()
            .and_then(|l| l.strip_prefix("# BROAD trial "))
            .and_then(|l| l.split_once('_'))
            .map_or(String::new(), |(_, rest)| rest.replace('_', " "));
        let rows = load(&trial)?;
        let run = broad::run(&rows, broad_config(MagMode::Heading)).map_err(|e| e.to_string())?;
        Ok(BroadTrial {
            id,
            name,
            rmse: [run.rmse.total, run.rmse.heading, run.rmse.inclination],
            madgwick: published(&readme, "Madgwick")?,
            mahony: published(&readme, "Mahony")?,
        })
    };
    let workers = std::thread::available_parallelism().map_or(2, |n| n.get().min(4));
    let next = std::sync::atomic::AtomicUsize::new(0);
    let mut done: Vec<(usize, Result<BroadTrial, String>)> = std::thread::scope(|s| {
        let handles: Vec<_> = (0..workers)
            .map(|_| {
                s.spawn(|| {
                    let mut mine = Vec::new();
                    loop {
                        let i = next.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                        let Some(id) = BROAD_TRIALS.get(i) else {
                            return mine;
                        };
                        mine.push((i, one(id)));
                    }
                })
            })
            .collect();
        handles
            .into_iter()
            .flat_map(|h| h.join().expect("a run does not panic"))
            .collect()
    });
    done.sort_by_key(|(i, _)| *i);
    done.into_iter().map(|(_, r)| r).collect()
}

/// The twelve-trial table: our total, heading and inclination RMSE, the published Madgwick
/// and Mahony figures (all-trial parameters), whether the better published total is beaten;
/// then the means, over all trials and over the trials the settings were chosen on and the
/// others.
pub fn broad_table(trials: &[BroadTrial]) -> String {
    let mut s = format!(
        "{:<38} {:>23}  {:>23}  {:>6}  {}\n{:<38} {:>7} {:>7} {:>7}  {:>7} {:>7} {:>7}  {:>6}\n",
        "total RMSE (deg), one setting",
        "this AHRS",
        "Madgwick (published)",
        "Mahony",
        "beaten",
        "trial",
        "total",
        "heading",
        "incl.",
        "total",
        "heading",
        "incl.",
        "total",
    );
    for t in trials {
        let _ = writeln!(
            s,
            "{:<38} {:>7.3} {:>7.3} {:>7.3}  {:>7.3} {:>7.3} {:>7.3}  {:>6.3}  {}",
            format!("{} {}", t.id, t.name),
            t.rmse[0],
            t.rmse[1],
            t.rmse[2],
            t.madgwick[0],
            t.madgwick[1],
            t.madgwick[2],
            t.mahony[0],
            if t.beaten() { "yes" } else { "no" }
        );
    }
    let summary = |label: &str, pick: &dyn Fn(&BroadTrial) -> bool| {
        let set: Vec<&BroadTrial> = trials.iter().filter(|t| pick(t)).collect();
        let n = set.len() as f64;
        let mean = |f: &dyn Fn(&BroadTrial) -> f64| set.iter().map(|t| f(t)).sum::<f64>() / n;
        format!(
            "{label}: mean total {:.3}° (Madgwick {:.3}°, Mahony {:.3}°), beaten on {} of {}\n",
            mean(&|t| t.rmse[0]),
            mean(&|t| t.madgwick[0]),
            mean(&|t| t.mahony[0]),
            set.iter().filter(|t| t.beaten()).count(),
            set.len()
        )
    };
    s += "\n";
    s += &summary("all trials", &|_| true);
    s += &summary(
        &format!("settings chosen on {}", CHOSEN_ON.join(" ")),
        &|t| CHOSEN_ON.contains(&t.id),
    );
    let others: Vec<&str> = BROAD_TRIALS
        .iter()
        .copied()
        .filter(|id| !CHOSEN_ON.contains(id))
        .collect();
    s += &summary(&format!("run after on {}", others.join(" ")), &|t| {
        !CHOSEN_ON.contains(&t.id)
    });
    s
}
