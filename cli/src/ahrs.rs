//! `estimator ahrs TRIAL.csv`: the error-state AHRS of `estimator_models::ahrs` over a
//! gyro/accelerometer/magnetometer log.
//!
//! The log is a CSV with the BROAD header `t,gyr_x,gyr_y,gyr_z,acc_x,acc_y,acc_z,mag_x,mag_y,mag_z`
//! (s, rad/s, m/s², µT), optionally followed by the truth `q_w,q_x,q_y,q_z,movement`
//! (q_ENU←IMU, `NaN` where missing; `movement` 1 on the samples that count). The time step
//! comes from the time column (irregular sampling is fine; a time going backwards is an error
//! at its line; repeated times and long gaps are warned about). With truth the BROAD metric is
//! printed: the RMSE of the total, heading and inclination error of q̂ ⊗ conj(q_truth) over the
//! `movement == 1` samples with a truth. Without truth the run's summary alone. The run is
//! [`broad::filter`]'s: the library's step ([`broad::Broad`]) on
//! [the run loop](estimator_core::run_loop), recording the estimate after every row, so the
//! figures are the library's.
//!
//! The settings are [`AhrsConfig::default`] unless `--config FILE.toml` gives some of them
//! (`examples/ahrs.toml` documents every key; `--print-config` prints the defaults).

use std::io::Write;
use std::path::{Path, PathBuf};

use clap::Args;
use estimator_models::ahrs::broad;
use estimator_models::ahrs::{AhrsConfig, MagMode};
use serde::{Deserialize, Serialize};
use serde_json::json;

use estimator_core::run_loop::{self, Step};

use crate::CliError;

/// Arguments of `estimator ahrs`.
#[derive(Debug, Clone, Args)]
pub struct AhrsArgs {
    /// The log: a CSV with the BROAD columns (truth columns optional).
    #[arg(required_unless_present = "print_config")]
    pub trial: Option<PathBuf>,
    /// Output CSV (`-`: standard output): t, the attitude q_w..q_z, the gyro bias and the σ of
    /// the attitude error, per sample.
    #[arg(short, long)]
    pub output: Option<PathBuf>,
    /// Print the summary as JSON (`total_rmse_deg`, `heading_rmse_deg`,
    /// `inclination_rmse_deg` with truth; the counts and warnings always).
    #[arg(long)]
    pub json: bool,
    /// Settings TOML (any subset of the keys; the rest keep their defaults).
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Print the default settings as TOML and exit.
    #[arg(long)]
    pub print_config: bool,
}

/// The settings file: every field of [`AhrsConfig`], angles in rad, with its defaults.
/// `mag_gate = 0` turns the gate off; `inf` turns a tolerance or a time off.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct AhrsToml {
    /// Gyro angle random walk (rad/√s).
    pub gyro_arw: f64,
    /// Gyro-bias random walk (rad/s/√s).
    pub gyro_bias_rw: f64,
    /// Relative gyro rate error.
    pub gyro_scale_std: f64,
    /// Bound on each gyro-bias axis (rad/s).
    pub max_gyro_bias: f64,
    /// Accelerometer σ (m/s²).
    pub accel_std: f64,
    /// Linear-acceleration allowance gain.
    pub accel_motion_gain: f64,
    /// Its time constant (s).
    pub accel_motion_time: f64,
    /// Accelerometer corrections tilt only.
    pub accel_tilt_only: bool,
    /// Magnetometer σ per axis (µT).
    pub mag_std: f64,
    /// Heading σ floor (rad).
    pub heading_floor_std: f64,
    /// Gravity (m/s²).
    pub gravity: f64,
    /// Declination (rad, east positive).
    pub declination: f64,
    /// `"heading"` or `"vector"`.
    pub mag_mode: String,
    /// Gate probability (0: no gate).
    pub mag_gate: f64,
    /// Disturbance detector: relative magnitude tolerance.
    pub mag_norm_tolerance: f64,
    /// Disturbance detector: dip tolerance (rad).
    pub mag_dip_tolerance: f64,
    /// Reference time constant (s).
    pub mag_reference_time: f64,
    /// Re-acquisition after (s).
    pub mag_reacquire_after: f64,
    /// Heading σ at re-acquisition (rad).
    pub mag_reacquire_std: f64,
    /// Largest spread of the rejected innovations for a re-acquisition (rad).
    pub mag_reacquire_spread: f64,
    /// Rest detector: rate threshold (rad/s; 0: off).
    pub rest_rate: f64,
    /// Rest detector: ||f| − g| threshold (m/s²).
    pub rest_accel: f64,
    /// Rest detector: time (s).
    pub rest_time: f64,
    /// Zero-rate update σ (rad/s).
    pub rest_rate_std: f64,
    /// Initial attitude σ (rad).
    pub initial_attitude_std: f64,
    /// Initial gyro-bias σ (rad/s).
    pub initial_bias_std: f64,
}

impl Default for AhrsToml {
    fn default() -> Self {
        AhrsToml::from(&AhrsConfig::default())
    }
}

impl From<&AhrsConfig> for AhrsToml {
    fn from(c: &AhrsConfig) -> Self {
        AhrsToml {
            gyro_arw: c.gyro_arw,
            gyro_bias_rw: c.gyro_bias_rw,
            gyro_scale_std: c.gyro_scale_std,
            max_gyro_bias: c.max_gyro_bias,
            accel_std: c.accel_std,
            accel_motion_gain: c.accel_motion_gain,
            accel_motion_time: c.accel_motion_time,
            accel_tilt_only: c.accel_tilt_only,
            mag_std: c.mag_std,
            heading_floor_std: c.heading_floor_std,
            gravity: c.gravity,
            declination: c.declination,
            mag_mode: match c.mag_mode {
                MagMode::Heading => "heading".into(),
                MagMode::Vector => "vector".into(),
            },
            mag_gate: c.mag_gate.unwrap_or(0.0),
            mag_norm_tolerance: c.mag_norm_tolerance,
            mag_dip_tolerance: c.mag_dip_tolerance,
            mag_reference_time: c.mag_reference_time,
            mag_reacquire_after: c.mag_reacquire_after,
            mag_reacquire_std: c.mag_reacquire_std,
            mag_reacquire_spread: c.mag_reacquire_spread,
            rest_rate: c.rest_rate,
            rest_accel: c.rest_accel,
            rest_time: c.rest_time,
            rest_rate_std: c.rest_rate_std,
            initial_attitude_std: c.initial_attitude_std,
            initial_bias_std: c.initial_bias_std,
        }
    }
}

impl AhrsToml {
    /// The library's settings, checked ([`AhrsConfig::validate`]).
    pub fn to_config(&self) -> Result<AhrsConfig, String> {
        let mag_mode = match self.mag_mode.as_str() {
            "heading" => MagMode::Heading,
            "vector" => MagMode::Vector,
            other => {
                return Err(format!(
                    "mag_mode = {other:?}: expected \"heading\" or \"vector\""
                ))
            }
        };
        let c = AhrsConfig {
            gyro_arw: self.gyro_arw,
            gyro_bias_rw: self.gyro_bias_rw,
            gyro_scale_std: self.gyro_scale_std,
            max_gyro_bias: self.max_gyro_bias,
            accel_std: self.accel_std,
            accel_motion_gain: self.accel_motion_gain,
            accel_motion_time: self.accel_motion_time,
            accel_tilt_only: self.accel_tilt_only,
            mag_std: self.mag_std,
            heading_floor_std: self.heading_floor_std,
            gravity: self.gravity,
            declination: self.declination,
            mag_mode,
            mag_gate: (self.mag_gate != 0.0).then_some(self.mag_gate),
            mag_norm_tolerance: self.mag_norm_tolerance,
            mag_dip_tolerance: self.mag_dip_tolerance,
            mag_reference_time: self.mag_reference_time,
            mag_reacquire_after: self.mag_reacquire_after,
            mag_reacquire_std: self.mag_reacquire_std,
            mag_reacquire_spread: self.mag_reacquire_spread,
            rest_rate: self.rest_rate,
            rest_accel: self.rest_accel,
            rest_time: self.rest_time,
            rest_rate_std: self.rest_rate_std,
            initial_attitude_std: self.initial_attitude_std,
            initial_bias_std: self.initial_bias_std,
        };
        c.validate().map_err(|e| e.to_string())?;
        Ok(c)
    }

    /// Reads a settings file: unknown keys are an error naming the key and the valid ones.
    pub fn read(path: &Path) -> Result<AhrsConfig, CliError> {
        let text = std::fs::read_to_string(path).map_err(|e| CliError::io(path, e))?;
        let parsed: AhrsToml = toml::from_str(&text).map_err(|e| {
            let (line, column) = e
                .span()
                .map(|s| line_column(&text, s.start))
                .unwrap_or((0, 0));
            CliError::input(path, line, column, e.message().to_string())
        })?;
        parsed
            .to_config()
            .map_err(|m| CliError::input(path, 0, 0, m))
    }
}

/// Line and column (from 1) of a byte offset.
fn line_column(text: &str, offset: usize) -> (usize, usize) {
    let before = &text[..offset.min(text.len())];
    let line = before.matches('\n').count() + 1;
    let column = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
    (line, column)
}

/// One output row: t, q, bias, σ of δθ.
struct OutRow {
    t: f64,
    q: [f64; 4],
    bias: [f64; 3],
    sigma: [f64; 3],
}

/// [`broad::Broad`], the library's step over the rows of a trial, recording the output row of
/// each and naming the row a failing step stopped at.
struct Recorded<'a> {
    step: broad::Broad<'a>,
    rows: &'a [broad::Row],
    trial: &'a Path,
}

impl<'a> Recorded<'a> {
    /// The filter started from the first row ([`broad::Broad::start`]).
    fn start(rows: &'a [broad::Row], trial: &'a Path, cfg: AhrsConfig) -> Result<Self, CliError> {
        let step = broad::Broad::start(rows, cfg)
            .map_err(|e| stopped(trial, rows.first().map(|r| (0, r.t)), e))?;
        Ok(Recorded { step, rows, trial })
    }

    /// The error `e` of the filter at row `k`.
    fn at(&self, k: usize) -> impl Fn(estimator_core::Error) -> CliError + '_ {
        move |e| stopped(self.trial, Some((k, self.rows[k].t)), e)
    }
}

impl Step for Recorded<'_> {
    type Out = OutRow;
    type Error = CliError;

    fn predict(&mut self, k: usize, dt: f64) -> Result<(), CliError> {
        let r = self.step.predict(k, dt);
        r.map_err(self.at(k))
    }

    #[allow(non_snake_case)]
    fn fuse(&mut self, k: usize) -> Result<OutRow, CliError> {
        let r = self.step.fuse(k);
        r.map_err(self.at(k))?;
        let ahrs = self.step.ahrs();
        let q = ahrs.attitude();
        let b = ahrs.gyro_bias();
        let P = ahrs.covariance();
        Ok(OutRow {
            t: self.rows[k].t,
            q: [q.w, q.i, q.j, q.k],
            bias: [b.x, b.y, b.z],
            sigma: [0, 1, 2].map(|i| P[(i, i)].sqrt()),
        })
    }
}

/// The filter's error `e` at data row `k` (from 0) of the trial at `path`, `t` s.
fn stopped(path: &Path, at: Option<(usize, f64)>, e: estimator_core::Error) -> CliError {
    let at = at.map_or(String::new(), |(k, t)| {
        format!(" at data row {} (t = {t} s)", k + 1)
    });
    CliError::Run(format!("{}: the filter stopped{at}: {e}", path.display()))
}

/// Runs `estimator ahrs`.
pub fn ahrs(args: &AhrsArgs) -> Result<(), CliError> {
    if args.print_config {
        let text = toml::to_string(&AhrsToml::default())
            .map_err(|e| CliError::Run(format!("TOML: {e}")))?;
        return crate::print_out(&text);
    }
    let path = args
        .trial
        .as_deref()
        .ok_or_else(|| CliError::Usage("a trial CSV is required".into()))?;
    let cfg = match &args.config {
        Some(c) => AhrsToml::read(c)?,
        None => AhrsConfig::default(),
    };
    let text = std::fs::read_to_string(path).map_err(|e| CliError::io(path, e))?;
    let trial = broad::parse_trial(&text)
        .map_err(|e| CliError::input(path, e.line, e.column, e.message))?;
    let mut step = Recorded::start(&trial.rows, path, cfg)?;
    let run = run_loop::run(&broad::Rows(&trial.rows), &mut step, &mut |_| {})?;
    let f = step.step.finish(&run.times);
    let rows = run.out;

    if let Some(o) = &args.output {
        let mut buf = Vec::with_capacity(rows.len() * 120);
        write_csv(&mut buf, &rows).map_err(|e| CliError::io(o, e))?;
        crate::write_out(o, &buf)?;
        if crate::is_stdout(o) {
            return Ok(());
        }
    }
    let summary = if args.json {
        let mut v = json!({
            "trial": path.display().to_string(),
            "samples": f.rows,
            "mag_accepted": f.mag_accepted,
            "mag_rejected": f.mag_rejected,
            "mag_disturbed": f.mag_disturbed,
            "mag_repeats": f.mag_repeats,
            "rest_updates": f.rest_updates,
            "gyro_bias": f.gyro_bias.as_slice(),
            "warnings": f.warnings.iter().map(|w| w.to_string()).collect::<Vec<_>>(),
        });
        if let Some(r) = f.rmse {
            v["total_rmse_deg"] = json!(r.total);
            v["heading_rmse_deg"] = json!(r.heading);
            v["inclination_rmse_deg"] = json!(r.inclination);
            v["scored_samples"] = json!(r.samples);
        }
        crate::json_text(&v)?
    } else {
        let mut s = String::new();
        s += &format!("{}: {} samples", path.display(), f.rows);
        match f.rmse {
            Some(r) => {
                s += &format!(
                    "\nBROAD error over {} scored samples (movement == 1, truth present): \
                     total {:.3}°, heading {:.3}°, inclination {:.3}° RMSE",
                    r.samples, r.total, r.heading, r.inclination
                )
            }
            None if trial.has_truth => {
                s += "\nno sample has movement == 1 and a truth: no error to report"
            }
            None => s += " (no truth columns: no error to report)",
        }
        s += &format!(
            "\nmagnetometer: {} fused, {} rejected ({} as disturbed), {} held repeats not \
             fused; {} zero-rate updates at rest; final gyro bias ({:.5}, {:.5}, {:.5}) rad/s",
            f.mag_accepted,
            f.mag_rejected,
            f.mag_disturbed,
            f.mag_repeats,
            f.rest_updates,
            f.gyro_bias.x,
            f.gyro_bias.y,
            f.gyro_bias.z
        );
        for w in &f.warnings {
            s += &format!("\nwarning: {w}");
        }
        if let Some(o) = &args.output {
            s += &format!("\nwrote {} ({} rows)", o.display(), rows.len());
        }
        s.push('\n');
        s
    };
    crate::print_out(&summary)
}

fn write_csv(w: &mut impl Write, rows: &[OutRow]) -> std::io::Result<()> {
    writeln!(
        w,
        "t,q_w,q_x,q_y,q_z,bias_x,bias_y,bias_z,sigma_x,sigma_y,sigma_z"
    )?;
    for r in rows {
        writeln!(
            w,
            "{},{},{},{},{},{},{},{},{},{},{}",
            r.t,
            r.q[0],
            r.q[1],
            r.q[2],
            r.q[3],
            r.bias[0],
            r.bias[1],
            r.bias[2],
            r.sigma[0],
            r.sigma[1],
            r.sigma[2]
        )?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use broad::Warning;
    use estimator_core::nalgebra::Vector3;
    use estimator_models::ahrs::{simulate, SimConfig};

    /// A simulated trial with what the warnings are about: a repeated time, a gap, held
    /// magnetometer readings.
    fn trial() -> Vec<broad::Row> {
        let cfg = SimConfig {
            steps: 3000,
            ..SimConfig::default()
        };
        let mut rows: Vec<broad::Row> = simulate(&cfg, 7)
            .iter()
            .map(|s| broad::Row {
                t: s.t,
                gyr: s.gyro_prev,
                acc: s.acc,
                mag: s.mag,
                truth: Some(s.q),
                movement: true,
            })
            .collect();
        rows[500].t = rows[499].t;
        for r in &mut rows[1000..] {
            r.t += 0.5;
        }
        for k in (1..rows.len()).step_by(3) {
            rows[k].mag = rows[k - 1].mag;
        }
        rows
    }

    /// The program's run is [`broad::filter`]'s: the same estimate after every row, the same
    /// counts, metric and warnings.
    #[test]
    fn the_run_is_broad_filter() {
        let rows = trial();
        let cfg = AhrsConfig::default();
        let mut attitudes = Vec::new();
        let f = broad::filter(&rows, cfg, |_, a| attitudes.push(a.attitude())).unwrap();
        let mut step = Recorded::start(&rows, Path::new("trial.csv"), cfg).unwrap();
        let run = run_loop::run(&broad::Rows(&rows), &mut step, &mut |_| {}).unwrap();
        let g = step.step.finish(&run.times);
        assert_eq!(run.out.len(), attitudes.len());
        for ((o, q), r) in run.out.iter().zip(&attitudes).zip(&rows) {
            assert_eq!(o.q, [q.w, q.i, q.j, q.k]);
            assert_eq!(o.t, r.t);
        }
        assert_eq!(g.rmse, f.rmse);
        assert!(f.rmse.is_some());
        assert_eq!(
            (g.rows, g.mag_accepted, g.mag_rejected, g.mag_disturbed),
            (f.rows, f.mag_accepted, f.mag_rejected, f.mag_disturbed)
        );
        assert_eq!(
            (g.mag_repeats, g.rest_updates, g.gyro_bias),
            (f.mag_repeats, f.rest_updates, f.gyro_bias)
        );
        assert_eq!(g.warnings, f.warnings);
        let kinds = |w: &[Warning]| w.iter().map(std::mem::discriminant).collect::<Vec<_>>();
        let expected = [
            Warning::DuplicateTimes {
                count: 0,
                first: (0.0, 0),
            },
            Warning::TimeJumps {
                count: 0,
                longest: (0.0, 0.0),
            },
        ];
        assert_eq!(kinds(&g.warnings)[..2], kinds(&expected));
    }

    /// A filter that cannot start or stops says at which data row and time.
    #[test]
    fn a_failing_step_names_its_row() {
        let mut rows = trial();
        rows[0].mag = Vector3::zeros();
        let e = Recorded::start(&rows, Path::new("t.csv"), AhrsConfig::default())
            .err()
            .unwrap();
        let expected = format!(
            "t.csv: the filter stopped at data row 1 (t = {} s): ",
            rows[0].t
        );
        assert!(e.to_string().starts_with(&expected), "{e}");
    }
}
