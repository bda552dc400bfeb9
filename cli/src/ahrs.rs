//! `estimator ahrs TRIAL.csv`: the error-state AHRS of `estimator_models::ahrs` over a
//! gyro/accelerometer/magnetometer log.
//!
//! The log is a CSV with the BROAD header `t,gyr_x,gyr_y,gyr_z,acc_x,acc_y,acc_z,mag_x,mag_y,mag_z`
//! (s, rad/s, m/s², µT), optionally followed by the truth `q_w,q_x,q_y,q_z,movement`
//! (q_ENU←IMU, `NaN` where missing; `movement` 1 on the samples that count). The time step
//! comes from the time column (irregular sampling is fine; a time going backwards is an error
//! at its line; repeated times and long gaps are warned about). With truth the BROAD metric is
//! printed: the RMSE of the total, heading and inclination error of q̂ ⊗ conj(q_truth) over the
//! `movement == 1` samples with a truth. Without truth the run's summary alone.
//!
//! The settings are [`AhrsConfig::default`] unless `--config FILE.toml` gives some of them
//! (`examples/ahrs.toml` documents every key; `--print-config` prints the defaults).

use std::io::Write;
use std::path::{Path, PathBuf};

use clap::Args;
use estimator_models::ahrs::{broad, AhrsConfig, MagMode};
use serde::{Deserialize, Serialize};
use serde_json::json;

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

/// Runs `estimator ahrs`.
#[allow(non_snake_case)]
pub fn ahrs(args: &AhrsArgs) -> Result<(), CliError> {
    let stdout = Path::new("<stdout>");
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
    let keep = args.output.is_some();
    let mut rows = Vec::new();
    // Rows the filter got through, to say where it stopped if a step fails.
    let mut done = 0usize;
    let f = broad::filter(&trial.rows, cfg, |row, ahrs| {
        done += 1;
        if keep {
            let q = ahrs.attitude();
            let b = ahrs.gyro_bias();
            let P = ahrs.covariance();
            rows.push(OutRow {
                t: row.t,
                q: [q.w, q.i, q.j, q.k],
                bias: [b.x, b.y, b.z],
                sigma: [0, 1, 2].map(|i| P[(i, i)].sqrt()),
            });
        }
    })
    .map_err(|e| {
        let at = trial.rows.get(done).map_or(String::new(), |r| {
            format!(" at data row {} (t = {} s)", done + 1, r.t)
        });
        CliError::Run(format!("{}: the filter stopped{at}: {e}", path.display()))
    })?;

    let to_stdout = args.output.as_deref().is_some_and(crate::is_stdout);
    let out = std::io::stdout();
    let mut out = out.lock();
    if let Some(o) = &args.output {
        let mut buf = Vec::with_capacity(rows.len() * 120);
        write_csv(&mut buf, &rows).map_err(|e| CliError::io(o, e))?;
        if to_stdout {
            out.write_all(&buf).map_err(|e| CliError::io(stdout, e))?;
            return Ok(());
        }
        std::fs::write(o, buf).map_err(|e| CliError::io(o, e))?;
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
        let mut s =
            serde_json::to_string_pretty(&v).map_err(|e| CliError::Run(format!("JSON: {e}")))?;
        s.push('\n');
        s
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
    out.write_all(summary.as_bytes())
        .map_err(|e| CliError::io(stdout, e))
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
