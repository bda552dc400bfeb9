//! The BROAD benchmark (Laidig et al., *Data* 6(7):72, 2021, CC BY 4.0): reading a trial
//! converted to CSV (or a log of one's own in the same columns, without the truth) and its
//! orientation-error metric.

use super::{Ahrs, AhrsConfig};
use estimator_core::nalgebra::{Quaternion, UnitQuaternion, Vector3};
use estimator_core::run_loop::{self, Source, Step, Times};
use std::fmt;

/// The IMU columns, in order; the header may go on with [`TRUTH_COLUMNS`].
pub const IMU_COLUMNS: [&str; 10] = [
    "t", "gyr_x", "gyr_y", "gyr_z", "acc_x", "acc_y", "acc_z", "mag_x", "mag_y", "mag_z",
];
/// The optional truth columns after the IMU ones.
pub const TRUTH_COLUMNS: [&str; 5] = ["q_w", "q_x", "q_y", "q_z", "movement"];

/// The largest plausible |reading|: gyro (rad/s), accelerometer (m/s²), magnetometer (µT).
/// Anything beyond is not a sensor reading (a unit error, a corrupt cell).
pub const PLAUSIBLE: [f64; 3] = [1e3, 1e4, 1e5];

/// One row of a trial: IMU readings and the optical truth.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Row {
    /// Time (s).
    pub t: f64,
    /// Gyro (rad/s).
    pub gyr: Vector3<f64>,
    /// Accelerometer (m/s²).
    pub acc: Vector3<f64>,
    /// Magnetometer (µT).
    pub mag: Vector3<f64>,
    /// Truth q_ENU←IMU (magnetic-north ENU), `None` where the optical tracking is missing
    /// or the file has no truth columns.
    pub truth: Option<UnitQuaternion<f64>>,
    /// Whether the sample counts for the metric (`movement == 1`; false without truth
    /// columns).
    pub movement: bool,
}

/// A malformed trial file: what is wrong and where (line and column from 1; column 0: the
/// whole line).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ParseError {
    /// Line, from 1.
    pub line: usize,
    /// Column (character), from 1; 0 for the whole line.
    pub column: usize,
    /// What is wrong.
    pub message: String,
}

impl fmt::Display for ParseError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.column {
            0 => write!(f, "line {}: {}", self.line, self.message),
            c => write!(f, "line {}, column {c}: {}", self.line, self.message),
        }
    }
}

impl std::error::Error for ParseError {}

/// A parsed trial: its rows and whether it carries the truth columns.
#[derive(Debug, Clone, PartialEq)]
pub struct Trial {
    /// The rows, in time order.
    pub rows: Vec<Row>,
    /// Whether the header had the truth columns.
    pub has_truth: bool,
}

/// Parses a trial CSV with the header `t,gyr_x,gyr_y,gyr_z,acc_x,acc_y,acc_z,mag_x,mag_y,mag_z`
/// optionally followed by `q_w,q_x,q_y,q_z,movement` (the BROAD truth; `NaN` where missing).
///
/// Fails with the line, the column and the field on a wrong header, a wrong number of
/// fields, a cell that is not a number, a non-finite or implausible IMU value
/// ([`PLAUSIBLE`]), a `movement` other than 0 or 1, or a time not after the previous row's
/// (equal times are accepted; [`filter`] warns about them).
pub fn parse_trial(text: &str) -> Result<Trial, ParseError> {
    let err = |line, column, message: String| ParseError {
        line,
        column,
        message,
    };
    let mut lines = text.lines();
    let header = lines
        .next()
        .ok_or_else(|| err(1, 0, "empty file: expected a header".into()))?;
    let names: Vec<&str> = header.trim_end_matches('\r').split(',').collect();
    let expected: Vec<&str> = IMU_COLUMNS.iter().chain(&TRUTH_COLUMNS).copied().collect();
    let mut column = 1;
    for (j, name) in names.iter().enumerate() {
        if j >= expected.len() || name.trim() != expected[j] {
            return Err(err(
                1,
                column,
                format!(
                    "header field {} is {name:?}, expected {}; the header is {:?}, \
                     optionally followed by {:?}",
                    j + 1,
                    expected
                        .get(j)
                        .map_or("the end of the line".to_string(), |e| format!("{e:?}")),
                    IMU_COLUMNS.join(","),
                    TRUTH_COLUMNS.join(",")
                ),
            ));
        }
        column += name.chars().count() + 1;
    }
    let width = names.len();
    if width != IMU_COLUMNS.len() && width != expected.len() {
        return Err(err(
            1,
            0,
            format!(
                "the header has {width} columns: expected the 10 IMU columns, or those and \
                 the 5 truth columns"
            ),
        ));
    }
    let has_truth = width == expected.len();
    let mut rows: Vec<Row> = Vec::new();
    let mut v = [0.0f64; 15];
    for (i, line) in lines.enumerate() {
        let n = i + 2;
        let line = line.trim_end_matches('\r');
        if line.trim().is_empty() {
            continue;
        }
        let mut count = 0;
        let mut column = 1;
        for (j, field) in line.split(',').enumerate() {
            if j >= width {
                return Err(err(
                    n,
                    column,
                    format!("more than the header's {width} fields"),
                ));
            }
            let x = field.trim().parse::<f64>().map_err(|_| {
                err(
                    n,
                    column,
                    format!("{}: {field:?} is not a number", expected[j]),
                )
            })?;
            let limit = match j {
                0 => f64::INFINITY,
                1..=3 => PLAUSIBLE[0],
                4..=6 => PLAUSIBLE[1],
                7..=9 => PLAUSIBLE[2],
                _ => f64::NAN,
            };
            if j < 10 && !(x.is_finite() && x.abs() <= limit) {
                return Err(err(
                    n,
                    column,
                    format!(
                        "{} = {field}: {}",
                        expected[j],
                        if x.is_finite() {
                            format!("not a plausible reading (|value| > {limit:e})")
                        } else {
                            "not a finite number".to_string()
                        }
                    ),
                ));
            }
            if j == 14 && x != 0.0 && x != 1.0 {
                return Err(err(
                    n,
                    column,
                    format!("movement = {field}: expected 0 or 1"),
                ));
            }
            v[j] = x;
            count += 1;
            column += field.chars().count() + 1;
        }
        if count != width {
            return Err(err(
                n,
                0,
                format!("{count} fields, expected the header's {width}"),
            ));
        }
        if let Some(prev) = rows.last() {
            if v[0] < prev.t {
                return Err(err(
                    n,
                    1,
                    format!(
                        "t = {} goes back in time from the previous row's {}",
                        v[0], prev.t
                    ),
                ));
            }
        }
        let (truth, movement) = if has_truth {
            let q = Quaternion::new(v[10], v[11], v[12], v[13]);
            let truth = (q.coords.iter().all(|c| c.is_finite()) && q.norm() > 0.5)
                .then(|| UnitQuaternion::from_quaternion(q));
            (truth, v[14] == 1.0)
        } else {
            (None, false)
        };
        rows.push(Row {
            t: v[0],
            gyr: Vector3::new(v[1], v[2], v[3]),
            acc: Vector3::new(v[4], v[5], v[6]),
            mag: Vector3::new(v[7], v[8], v[9]),
            truth,
            movement,
        });
    }
    if rows.is_empty() {
        return Err(err(1, 0, "no data rows after the header".into()));
    }
    Ok(Trial { rows, has_truth })
}

/// [`parse_trial`]'s rows, the error as text (`line L, column C: …`).
pub fn parse(text: &str) -> Result<Vec<Row>, String> {
    parse_trial(text).map(|t| t.rows).map_err(|e| e.to_string())
}

/// The BROAD error of one sample (rad): (total, heading, inclination) of
/// q_err = q_est ⊗ conj(q_truth), as `broad_utils.py` computes them: total 2 acos|w|,
/// heading 2 atan|z/w|, inclination 2 acos √(w² + z²).
pub fn errors(est: &UnitQuaternion<f64>, truth: &UnitQuaternion<f64>) -> [f64; 3] {
    // ANCHOR: real_ahrs_metric
    let e = est.quaternion() * truth.quaternion().conjugate();
    let e = e.normalize();
    let (w, z) = (e.w, e.k);
    let total = 2.0 * w.abs().clamp(0.0, 1.0).acos();
    let heading = 2.0 * (z / w).abs().atan();
    let inclination = 2.0 * (w * w + z * z).sqrt().clamp(0.0, 1.0).acos();
    [total, heading, inclination]
    // ANCHOR_END: real_ahrs_metric
}

/// The RMSE (degrees) of total, heading and inclination error.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Rmse {
    /// Total rotation error.
    pub total: f64,
    /// Heading (rotation about the global vertical).
    pub heading: f64,
    /// Inclination (the remaining tilt).
    pub inclination: f64,
    /// Samples counted (movement == 1 and truth present).
    pub samples: usize,
}

/// Legal but suspicious things seen in a run, each with its count and first place.
#[derive(Debug, Clone, PartialEq)]
pub enum Warning {
    /// Rows with the same time as the previous row (not propagated, only fused).
    DuplicateTimes {
        /// How many.
        count: usize,
        /// The first one's time (s) and row (from 0).
        first: (f64, usize),
    },
    /// Steps longer than 5 times the median step (the gyro reading held over the gap).
    TimeJumps {
        /// How many.
        count: usize,
        /// The longest (s) and the time it starts at (s).
        longest: (f64, f64),
    },
    /// The longest run of consecutive magnetometer readings not fused (rejected by the
    /// gate or flagged as disturbed), if it lasted 1 s or more.
    MagRejectionRun {
        /// Readings in the run.
        readings: usize,
        /// First and last time (s).
        from: f64,
        /// Last time (s).
        to: f64,
    },
    /// Readings whose field magnitude or dip was far from the reference.
    MagDisturbed {
        /// How many.
        count: usize,
        /// Fraction of the readings that were not held repeats.
        fraction: f64,
    },
    /// Heading re-acquisitions after a run of gate rejections.
    Reacquisitions {
        /// How many.
        count: usize,
        /// The first one's time (s).
        first: f64,
    },
    /// Gyro-bias estimates that hit the bound `max_gyro_bias`.
    BiasClamped {
        /// How many updates clamped it.
        count: usize,
    },
}

impl fmt::Display for Warning {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Warning::DuplicateTimes { count, first } => write!(
                f,
                "{count} rows repeat the previous row's time (first at t = {} s, data row {})",
                first.0, first.1
            ),
            Warning::TimeJumps { count, longest } => write!(
                f,
                "{count} time steps longer than 5 times the median step (longest {:.4} s \
                 from t = {} s)",
                longest.0, longest.1
            ),
            Warning::MagRejectionRun { readings, from, to } => write!(
                f,
                "a run of {readings} magnetometer readings not fused from t = {from:.3} s \
                 to t = {to:.3} s ({:.1} s)",
                to - from
            ),
            Warning::MagDisturbed { count, fraction } => write!(
                f,
                "{count} magnetometer readings ({:.1} %) had a magnitude or dip far from \
                 the reference (a magnetic disturbance) and were not fused",
                100.0 * fraction
            ),
            Warning::Reacquisitions { count, first } => write!(
                f,
                "the heading was re-acquired {count} times after runs of gate rejections \
                 (first at t = {first:.3} s)"
            ),
            Warning::BiasClamped { count } => write!(
                f,
                "the gyro-bias estimate hit its bound (max_gyro_bias) on {count} updates"
            ),
        }
    }
}

/// The result of filtering a log.
#[derive(Debug, Clone)]
pub struct Filtered {
    /// The metric, when the log has truth to score (`movement == 1` with a truth).
    pub rmse: Option<Rmse>,
    /// Rows processed.
    pub rows: usize,
    /// Magnetometer updates accepted.
    pub mag_accepted: usize,
    /// Magnetometer updates rejected (by the gate or the disturbance detector).
    pub mag_rejected: usize,
    /// … of which the disturbance detector flagged.
    pub mag_disturbed: usize,
    /// Magnetometer readings not fused because they repeat the previous one (the logger
    /// holds the last value between magnetometer samples).
    pub mag_repeats: usize,
    /// Zero-rate updates at rest.
    pub rest_updates: usize,
    /// Final gyro-bias estimate (rad/s).
    pub gyro_bias: Vector3<f64>,
    /// Suspicious things seen, with evidence.
    pub warnings: Vec<Warning>,
}

/// The rows of a trial as the events of [the run loop](estimator_core::run_loop), at their
/// time column.
#[derive(Debug, Clone, Copy)]
pub struct Rows<'a>(pub &'a [Row]);

impl Source for Rows<'_> {
    fn len(&self) -> usize {
        self.0.len()
    }

    fn time(&self, k: usize) -> f64 {
        self.0[k].t
    }
}

/// The AHRS's step over the rows of a trial on [the run loop](estimator_core::run_loop), the
/// run [`filter`] makes: started from the first row's accelerometer and magnetometer
/// ([`Ahrs::from_first_sample`]); at each later row, predict with that row's gyro over the
/// step from the time column (the loop skips the prediction for a repeated time), fuse its
/// accelerometer, the zero-rate update if at rest, then its magnetometer unless the reading
/// repeats the previous one (the logger holds values). The estimate after each row is scored
/// by [`errors`] over the `movement == 1` rows with a truth; [`Broad::finish`] gives the
/// counts, the metric and the warnings.
///
/// Each event's row is `()`: the filter after event `k` is [`Broad::ahrs`], for a caller that
/// records more (a wrapping [`Step`] that calls this one).
///
/// # Example
///
/// ```
/// use estimator_core::run_loop;
/// use estimator_models::ahrs::broad::{self, Broad};
/// use estimator_models::ahrs::{simulate, AhrsConfig, SimConfig};
///
/// let rows: Vec<broad::Row> = simulate(&SimConfig { steps: 500, ..SimConfig::default() }, 1)
///     .iter()
///     .map(|s| broad::Row {
///         t: s.t,
///         gyr: s.gyro_prev,
///         acc: s.acc,
///         mag: s.mag,
///         truth: Some(s.q),
///         movement: true,
///     })
///     .collect();
/// let mut step = Broad::start(&rows, AhrsConfig::default()).unwrap();
/// let run = run_loop::run(&broad::Rows(&rows), &mut step, &mut |_| {}).unwrap();
/// let f = step.finish(&run.times);
/// assert_eq!(f.rows, rows.len());
/// assert_eq!(f.rmse.unwrap().samples, rows.len());
/// ```
#[derive(Debug, Clone)]
pub struct Broad<'a> {
    rows: &'a [Row],
    ahrs: Ahrs,
    /// Σ e² of total, heading and inclination error over the scored rows, and their number.
    sums: [f64; 3],
    scored: usize,
    mag_repeats: usize,
    /// The current and the longest run of magnetometer readings not fused: (readings, first
    /// time, last time).
    rejected: (usize, f64, f64),
    longest: (usize, f64, f64),
}

impl<'a> Broad<'a> {
    /// The filter at the first row's accelerometer and magnetometer
    /// ([`Ahrs::from_first_sample`]).
    ///
    /// Fails if there are no rows or the first row does not start the filter.
    pub fn start(rows: &'a [Row], cfg: AhrsConfig) -> estimator_core::Result<Self> {
        let first = rows.first().ok_or(estimator_core::Error::InvalidArgument {
            what: "trial",
            reason: "has no rows",
        })?;
        let ahrs = Ahrs::from_first_sample(&first.acc, &first.mag, cfg)?;
        Ok(Broad {
            rows,
            ahrs,
            sums: [0.0; 3],
            scored: 0,
            mag_repeats: 0,
            rejected: (0, 0.0, 0.0),
            longest: (0, 0.0, 0.0),
        })
    }

    /// The filter (after the last event fused).
    pub fn ahrs(&self) -> &Ahrs {
        &self.ahrs
    }

    /// What the run counted, with the warnings about the time stamps (`times`, what the run
    /// loop saw of them).
    pub fn finish(self, times: &Times) -> Filtered {
        let scored = self.scored;
        let rmse = (scored > 0).then(|| {
            let rms = |s: f64| (s / scored as f64).sqrt().to_degrees();
            Rmse {
                total: rms(self.sums[0]),
                heading: rms(self.sums[1]),
                inclination: rms(self.sums[2]),
                samples: scored,
            }
        });
        let stats = *self.ahrs.stats();
        let log = self.ahrs.gate_log();
        let mut warnings = Vec::new();
        if let Some(first) = times.first_repeat {
            warnings.push(Warning::DuplicateTimes {
                count: times.repeats,
                first,
            });
        }
        if let Some((count, longest)) = run_loop::long_steps(&Rows(self.rows), 5.0) {
            warnings.push(Warning::TimeJumps { count, longest });
        }
        let (readings, from, to) = self.longest;
        if to - from >= 1.0 {
            warnings.push(Warning::MagRejectionRun { readings, from, to });
        }
        if stats.mag_disturbed > 0 {
            let fused_or_not = log.total() + stats.mag_disturbed;
            warnings.push(Warning::MagDisturbed {
                count: stats.mag_disturbed,
                fraction: stats.mag_disturbed as f64 / fused_or_not.max(1) as f64,
            });
        }
        if let Some(first) = stats.first_reacquisition {
            warnings.push(Warning::Reacquisitions {
                count: stats.mag_reacquisitions,
                first,
            });
        }
        if stats.bias_clamps > 0 {
            warnings.push(Warning::BiasClamped {
                count: stats.bias_clamps,
            });
        }
        Filtered {
            rmse,
            rows: self.rows.len(),
            mag_accepted: log.accepted,
            mag_rejected: log.rejected() + stats.mag_disturbed,
            mag_disturbed: stats.mag_disturbed,
            mag_repeats: self.mag_repeats,
            rest_updates: stats.rest_updates,
            gyro_bias: self.ahrs.gyro_bias(),
            warnings,
        }
    }
}

impl Step for Broad<'_> {
    type Out = ();
    type Error = estimator_core::Error;

    fn predict(&mut self, k: usize, dt: f64) -> estimator_core::Result<()> {
        self.ahrs.predict(&self.rows[k].gyr, dt)
    }

    fn fuse(&mut self, k: usize) -> estimator_core::Result<()> {
        let row = &self.rows[k];
        if k > 0 {
            self.ahrs.update_accelerometer(&row.acc)?;
            self.ahrs.update_rest(&row.gyr)?;
            if row.mag != self.rows[k - 1].mag {
                let o = self.ahrs.update_magnetometer(&row.mag, row.t)?;
                let run = &mut self.rejected;
                if o.accepted {
                    run.0 = 0;
                } else {
                    if run.0 == 0 {
                        run.1 = row.t;
                    }
                    run.0 += 1;
                    run.2 = row.t;
                    if run.2 - run.1 > self.longest.2 - self.longest.1 {
                        self.longest = *run;
                    }
                }
            } else {
                self.mag_repeats += 1;
            }
        }
        if let (true, Some(truth)) = (row.movement, row.truth) {
            let e = errors(&self.ahrs.attitude(), &truth);
            for (s, e) in self.sums.iter_mut().zip(e) {
                *s += e * e;
            }
            self.scored += 1;
        }
        Ok(())
    }
}

/// [`Broad`] calling `inspect` with each row and the filter after it.
struct Inspected<'a, F> {
    step: Broad<'a>,
    inspect: F,
}

impl<F: FnMut(&Row, &Ahrs)> Step for Inspected<'_, F> {
    type Out = ();
    type Error = estimator_core::Error;

    fn predict(&mut self, k: usize, dt: f64) -> estimator_core::Result<()> {
        self.step.predict(k, dt)
    }

    fn fuse(&mut self, k: usize) -> estimator_core::Result<()> {
        self.step.fuse(k)?;
        (self.inspect)(&self.step.rows[k], &self.step.ahrs);
        Ok(())
    }
}

/// Runs the AHRS over the rows, initialised from the first acc/mag sample
/// ([`Ahrs::from_first_sample`]); at each later row: predict over the time step from the
/// time column with that row's gyro (no prediction for a repeated time), fuse its
/// accelerometer, the zero-rate update if at rest, then its magnetometer unless the
/// reading is a repeat of the previous one (the logger holds values). `inspect` sees each
/// row and the filter after it. The estimate after each row is scored against the truth by
/// [`errors`] over the `movement == 1` rows with a truth.
///
/// This is [`Broad`] on [the run loop](estimator_core::run_loop).
///
/// Fails if there are no rows or a filter step fails.
pub fn filter(
    rows: &[Row],
    cfg: AhrsConfig,
    inspect: impl FnMut(&Row, &Ahrs),
) -> estimator_core::Result<Filtered> {
    let mut step = Inspected {
        step: Broad::start(rows, cfg)?,
        inspect,
    };
    let run = run_loop::run(&Rows(rows), &mut step, &mut |_| {})?;
    Ok(step.step.finish(&run.times))
}

/// The result of running the AHRS over a trial with truth.
#[derive(Debug, Clone)]
pub struct Run {
    /// The metric.
    pub rmse: Rmse,
    /// Magnetometer updates accepted and rejected.
    pub mag_accepted: usize,
    /// Rejected magnetometer updates (by the gate or the disturbance detector).
    pub mag_rejected: usize,
    /// Magnetometer readings not fused because they repeat the previous one (the logger
    /// holds the last value between magnetometer samples).
    pub mag_repeats: usize,
    /// Final gyro-bias estimate (rad/s).
    pub gyro_bias: Vector3<f64>,
}

/// [`filter`] over a trial with truth, the metric required.
///
/// Fails if the trial is empty, if no sample counts for the metric (`movement == 1` with a
/// truth), or if a filter step fails.
pub fn run(rows: &[Row], cfg: AhrsConfig) -> estimator_core::Result<Run> {
    run_with(rows, cfg, |_, _| {})
}

/// [`run`], calling `inspect` with each row and the filter after that row.
pub fn run_with(
    rows: &[Row],
    cfg: AhrsConfig,
    inspect: impl FnMut(&Row, &Ahrs),
) -> estimator_core::Result<Run> {
    let f = filter(rows, cfg, inspect)?;
    let rmse = f.rmse.ok_or(estimator_core::Error::InvalidArgument {
        what: "BROAD trial",
        reason: "has no sample with movement == 1 and a truth quaternion to score",
    })?;
    Ok(Run {
        rmse,
        mag_accepted: f.mag_accepted,
        mag_rejected: f.mag_rejected,
        mag_repeats: f.mag_repeats,
        gyro_bias: f.gyro_bias,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ahrs::{simulate, Disturbance, SimConfig};

    /// A simulated trial with what the warnings are about: a repeated time, a gap, held
    /// magnetometer readings and a magnetic disturbance.
    fn trial() -> Vec<Row> {
        let cfg = SimConfig {
            steps: 3000,
            disturbance: Some(Disturbance {
                start: 12.0,
                end: 16.0,
                field: Vector3::new(30.0, -20.0, 10.0),
                ramp: 0.5,
            }),
            ..SimConfig::default()
        };
        let mut rows: Vec<Row> = simulate(&cfg, 7)
            .iter()
            .map(|s| Row {
                t: s.t,
                gyr: s.gyro_prev,
                acc: s.acc,
                mag: s.mag,
                truth: Some(s.q),
                movement: s.t > 1.0,
            })
            .collect();
        rows[500].t = rows[499].t;
        rows[501].t = rows[499].t;
        for r in &mut rows[1000..] {
            r.t += 0.5;
        }
        for k in (1..rows.len()).step_by(3) {
            rows[k].mag = rows[k - 1].mag;
        }
        rows
    }

    /// The filter sees every row once, in order; the counts and warnings name what the trial
    /// holds: the repeated time at row 500 (two rows), one jump of 0.5 s, the held
    /// magnetometer readings (every third) and the disturbance.
    #[test]
    fn the_warnings_name_what_the_trial_holds() {
        let rows = trial();
        let mut seen = Vec::new();
        let out = filter(&rows, AhrsConfig::default(), |r, _| seen.push(r.t)).unwrap();
        assert_eq!(seen, rows.iter().map(|r| r.t).collect::<Vec<_>>());
        assert_eq!(out.rows, rows.len());
        assert!(out.rmse.is_some_and(|r| r.samples < rows.len()));
        assert!(matches!(
            out.warnings[..2],
            [
                Warning::DuplicateTimes {
                    count: 2,
                    first: (_, 500)
                },
                Warning::TimeJumps { count: 1, .. }
            ]
        ));
        let held = (1..rows.len()).step_by(3).count();
        assert_eq!(out.mag_repeats, held);
        assert!(out.mag_disturbed > 0, "{:?}", out.warnings);
    }

    /// An empty trial cannot start.
    #[test]
    fn an_empty_trial_is_an_error() {
        let e = filter(&[], AhrsConfig::default(), |_, _| {}).unwrap_err();
        assert!(e.to_string().contains("has no rows"), "{e}");
    }
}
