//! `estimator gnss-ins --imu IMU.csv --gnss GNSS.pos [--config run.toml]`: the loosely coupled
//! GNSS/INS of `estimator_models::gnss_ins` over a user's own logs, configured by a TOML file
//! (`examples/gnss-ins.toml` documents every key; `--print-config` prints it), scored against
//! the GNSS withheld in the configured outages and against a reference trajectory if one is
//! given, with the warnings of the run (a wrong mounting, inconsistent innovations, …) at the
//! end, and `--json` for scripts.

use std::fmt::Write as _;
use std::io::Write;
use std::path::{Path, PathBuf};

use clap::Args;
use estimator_core::nalgebra::Vector3;
use estimator_models::gnss_ins::settings::{Resolved, Settings, TEMPLATE};
use estimator_models::gnss_ins::{
    evaluate, parse_imu, parse_pos, percentile, run, Evaluation, GnssEpoch, LocalNed, Output,
    ReadError, Run,
};
use serde_json::{json, Value};

use crate::plot::{self, Panel, Series};
use crate::CliError;

/// Arguments of `estimator gnss-ins`.
#[derive(Debug, Clone, Args)]
pub struct GnssInsArgs {
    /// IMU log: `t_gps_s,acc_x,acc_y,acc_z,gyr_x,gyr_y,gyr_z` (GPS seconds, m/s², rad/s).
    #[arg(long, required_unless_present = "print_config")]
    pub imu: Option<PathBuf>,
    /// GNSS solution in RTKLIB `.pos` format (latitude/longitude/height, with velocity).
    #[arg(long, required_unless_present = "print_config")]
    pub gnss: Option<PathBuf>,
    /// Settings (TOML; see `--print-config`).
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// A reference trajectory (RTKLIB `.pos`) to score against; overrides the settings'.
    #[arg(long)]
    pub reference: Option<PathBuf>,
    /// Write the trajectory (antenna position, velocity, attitude and their σ) as CSV.
    #[arg(short, long)]
    pub output: Option<PathBuf>,
    /// Write an SVG plot: the track, and the horizontal error with its 3σ bound.
    #[arg(long)]
    pub plot: Option<PathBuf>,
    /// Print the result as one JSON object instead of text.
    #[arg(long)]
    pub json: bool,
    /// Print the settings template (every key, its default and what it does) and exit.
    #[arg(long)]
    pub print_config: bool,
}

fn read_error(e: ReadError) -> CliError {
    CliError::input(Path::new(&e.file), e.line, e.column, e.message)
}

fn read_text(path: &Path) -> Result<String, CliError> {
    let bytes = std::fs::read(path).map_err(|e| CliError::io(path, e))?;
    String::from_utf8(bytes).map_err(|e| {
        let at = e.utf8_error().valid_up_to();
        let text = &e.as_bytes()[..at];
        let line = text.iter().filter(|&&b| b == b'\n').count() + 1;
        let column = at - text.iter().rposition(|&b| b == b'\n').map_or(0, |i| i + 1) + 1;
        CliError::input(path, line, column, "not valid UTF-8 text")
    })
}

/// Reads the settings file (defaults without one).
pub fn read_settings(path: Option<&Path>) -> Result<Settings, CliError> {
    let Some(path) = path else {
        return Ok(Settings::default());
    };
    let text = read_text(path)?;
    Settings::parse(&text).map_err(|(line, column, m)| CliError::input(path, line, column, m))
}

/// The errors against a truth trajectory: (time, NED error) at every output epoch inside it.
fn errors_against(output: &[Output], truth: &[GnssEpoch]) -> Vec<(f64, Vector3<f64>)> {
    let Some(first) = truth.first() else {
        return Vec::new();
    };
    let frame = LocalNed::new(&first.lla);
    let ned: Vec<Vector3<f64>> = truth.iter().map(|g| frame.ned(&g.lla)).collect();
    output
        .iter()
        .filter_map(|o| {
            let i = truth.partition_point(|g| g.t <= o.t);
            if i == 0 || i == truth.len() {
                return None;
            }
            let s = (o.t - truth[i - 1].t) / (truth[i].t - truth[i - 1].t);
            let x = ned[i - 1] + (ned[i] - ned[i - 1]) * s;
            Some((o.t, frame.ned(&o.lla) - x))
        })
        .collect()
}

fn ned_json(v: &Vector3<f64>) -> Value {
    json!([v.x, v.y, v.z])
}

/// The evaluation as JSON, times in seconds after `t0`.
fn evaluation_json(e: &Evaluation, t0: f64) -> Value {
    let max = e.max_end_horizontal();
    json!({
        "end_of_outage_horizontal_mean_m": e.mean_end_horizontal,
        "end_of_outage_horizontal_max_m": max,
        "end_of_outage_vertical_mean_m": e.mean_end_vertical,
        "outages": e.outages.iter().map(|o| json!({
            "start_s": o.outage.t_a - t0,
            "end_s": o.outage.t_b - t0,
            "withheld": o.outage.withheld,
            "end_epoch_s": o.end_t - t0,
            "end_error_ned_m": ned_json(&o.end),
            "end_horizontal_m": o.end_horizontal,
            "max_horizontal_m": o.max_horizontal,
            "max_vertical_m": o.max_vertical,
        })).collect::<Vec<_>>(),
        "tracking_p95_ned_m": ned_json(&e.p95_rest),
        "outage_p95_ned_m": ned_json(&e.p95_outage),
        "all_p95_ned_m": ned_json(&e.p95_all),
        "epochs": e.epochs,
    })
}

/// The statistics of errors against a reference trajectory.
fn reference_json(errors: &[(f64, Vector3<f64>)]) -> Value {
    let h: Vec<f64> = errors.iter().map(|(_, e)| e.xy().norm()).collect();
    let n = errors.len().max(1) as f64;
    let rms = |f: &dyn Fn(&Vector3<f64>) -> f64| {
        (errors.iter().map(|(_, e)| f(e).powi(2)).sum::<f64>() / n).sqrt()
    };
    let p95 = Vector3::from_fn(|a, _| {
        percentile(
            &errors.iter().map(|(_, e)| e[a].abs()).collect::<Vec<_>>(),
            95.0,
        )
    });
    json!({
        "epochs": errors.len(),
        "horizontal_rms_m": rms(&|e| e.xy().norm()),
        "vertical_rms_m": rms(&|e| e.z),
        "horizontal_max_m": h.iter().copied().fold(f64::NAN, f64::max),
        "p95_ned_m": ned_json(&p95),
    })
}

/// The trajectory as CSV.
fn write_trajectory(path: &Path, out: &[Output]) -> Result<(), CliError> {
    let mut s = String::from(
        "t_gps_s,lat_deg,lon_deg,h_m,vn_mps,ve_mps,vd_mps,roll_deg,pitch_deg,yaw_deg,\
         sigma_n_m,sigma_e_m,sigma_d_m,sigma_vn_mps,sigma_ve_mps,sigma_vd_mps,\
         sigma_roll_deg,sigma_pitch_deg,sigma_yaw_deg\n",
    );
    for o in out {
        let a = o.attitude.map(f64::to_degrees);
        let sa = o.sigma_attitude.map(f64::to_degrees);
        let _ = writeln!(
            s,
            "{:.4},{:.9},{:.9},{:.4},{:.4},{:.4},{:.4},{:.4},{:.4},{:.4},{:.4},{:.4},{:.4},\
             {:.5},{:.5},{:.5},{:.4},{:.4},{:.4}",
            o.t,
            o.lla.x.to_degrees(),
            o.lla.y.to_degrees(),
            o.lla.z,
            o.velocity.x,
            o.velocity.y,
            o.velocity.z,
            a.x,
            a.y,
            a.z,
            o.sigma_position.x,
            o.sigma_position.y,
            o.sigma_position.z,
            o.sigma_velocity.x,
            o.sigma_velocity.y,
            o.sigma_velocity.z,
            sa.x,
            sa.y,
            sa.z
        );
    }
    if crate::is_stdout(path) {
        std::io::stdout()
            .write_all(s.as_bytes())
            .map_err(|e| CliError::io(path, e))
    } else {
        std::fs::write(path, s).map_err(|e| CliError::io(path, e))
    }
}

/// The plot: the track (fused and GNSS, north against east) and the horizontal error against
/// the GNSS with the filter's 3σ, the outages shaded.
fn write_plot(
    path: &Path,
    r: &Run,
    gnss: &[GnssEpoch],
    resolved: &Resolved,
) -> Result<(), CliError> {
    let t0 = gnss[0].t;
    let frame = LocalNed::new(&gnss[0].lla);
    let step = (r.output.len() / 4000).max(1);
    let fused: Vec<(f64, f64)> = r
        .output
        .iter()
        .step_by(step)
        .map(|o| {
            let n = frame.ned(&o.lla);
            (n.y, n.x)
        })
        .collect();
    let fixes: Vec<(f64, f64)> = gnss
        .iter()
        .map(|g| {
            let n = frame.ned(&g.lla);
            (n.y, n.x)
        })
        .collect();
    let errors = errors_against(&r.output, gnss);
    let sigma: std::collections::HashMap<u64, f64> = r
        .output
        .iter()
        .map(|o| (o.t.to_bits(), o.sigma_position.xy().norm()))
        .collect();
    let err: Vec<(f64, f64)> = errors
        .iter()
        .step_by(step)
        .map(|(t, e)| (t - t0, e.xy().norm()))
        .collect();
    let bound: Vec<(f64, f64)> = errors
        .iter()
        .step_by(step)
        .map(|(t, _)| {
            (
                t - t0,
                3.0 * sigma.get(&t.to_bits()).copied().unwrap_or(f64::NAN),
            )
        })
        .collect();
    let spans: Vec<(f64, f64)> = resolved
        .config
        .outages
        .iter()
        .map(|o| (o.t_a - t0, o.t_b - t0))
        .collect();
    let mut track = Panel::new(
        "Track",
        "east (m)",
        "north (m)",
        vec![
            Series::dashed("GNSS", fixes),
            Series::line("GNSS/INS", fused),
        ],
    );
    track.equal_axes = true;
    let error = Panel::new(
        "Horizontal error against the GNSS",
        "time after the first GNSS epoch (s)",
        "m",
        vec![
            Series::line("|error|", err),
            Series::dashed("3σ (filter)", bound),
        ],
    )
    .with_shading("GNSS withheld", spans);
    plot::write_svg(path, &[track, error])
}

/// Runs `estimator gnss-ins`.
pub fn gnss_ins(args: &GnssInsArgs) -> Result<(), CliError> {
    if args.print_config {
        return crate::print_out(TEMPLATE);
    }
    let (Some(imu_path), Some(gnss_path)) = (&args.imu, &args.gnss) else {
        return Err(CliError::Usage("--imu and --gnss are required".into()));
    };
    let settings = read_settings(args.config.as_deref())?;
    let imu =
        parse_imu(&read_text(imu_path)?, &imu_path.display().to_string()).map_err(read_error)?;
    let gnss =
        parse_pos(&read_text(gnss_path)?, &gnss_path.display().to_string()).map_err(read_error)?;
    if gnss.is_empty() {
        return Err(CliError::input(gnss_path, 0, 0, "no GNSS epochs"));
    }
    let resolved = settings
        .resolve(&imu, &gnss)
        .map_err(|m| match &args.config {
            Some(c) => CliError::Run(format!("{}: {m}", c.display())),
            None => CliError::Run(m),
        })?;
    let reference_path = args.reference.clone().or_else(|| {
        settings.evaluation.reference.as_ref().map(|r| {
            let base = args
                .config
                .as_deref()
                .and_then(Path::parent)
                .unwrap_or(Path::new("."));
            base.join(r)
        })
    });
    let reference = reference_path
        .as_ref()
        .map(|p| parse_pos(&read_text(p)?, &p.display().to_string()).map_err(read_error))
        .transpose()?;
    let r = run(&imu, &gnss, &resolved.config).map_err(|e| CliError::Run(e.to_string()))?;
    let t0 = gnss[0].t;
    let cfg = &resolved.config;
    let e = evaluate(&r.output, &gnss, &cfg.outages);
    let smoothed = r
        .smoothed
        .as_ref()
        .map(|s| evaluate(s, &gnss, &cfg.outages));
    let against_reference = reference.as_ref().map(|g| errors_against(&r.output, g));
    let mut warnings = resolved.warnings.clone();
    warnings.extend(r.warnings.iter().cloned());
    if let (Some(errs), Some(p)) = (&against_reference, &reference_path) {
        if errs.is_empty() {
            warnings.push(format!(
                "the reference {} does not overlap the run in time: nothing scored against it",
                p.display()
            ));
        }
    }
    if let Some(path) = &args.output {
        write_trajectory(path, &r.output)?;
    }
    if let Some(path) = &args.plot {
        write_plot(path, &r, &gnss, &resolved)?;
    }
    let used = json!({
        "sample_interval_s": resolved.sample_interval,
        "sample_rate_hz": 1.0 / resolved.sample_interval,
        "time_offset_s": cfg.time_offset,
        "time_offset_estimated": resolved.time_offset_estimated.is_some(),
        "time_drift_s_per_s": cfg.time_drift,
        "time_drift_estimated": resolved.time_drift_estimated.is_some(),
        "velocity_lag_s": cfg.velocity_lag,
        "velocity_lag_estimated": resolved.velocity_lag_estimated.is_some(),
        "vrw_mps_per_sqrt_s": cfg.noise.vrw.coefficient(),
        "arw_rad_per_sqrt_s": cfg.noise.arw.coefficient(),
        "lever_arm_m": ned_json(&cfg.lever),
        "nhc": cfg.nhc.is_some(),
        "zupt": cfg.zupt.is_some(),
        "heading_aligned_s": r.aligned_at.map(|t| t - t0),
        "yaw_minus_course_median_deg": r.yaw_minus_course.0.to_degrees(),
        "lever_arm_from_data": r.lever_from_data.map(|l| json!({
            "lever_arm_m": ned_json(&l.lever),
            "sigma_m": ned_json(&l.sigma),
            "epochs": l.epochs,
        })),
    });
    let c = &r.counts;
    let counts = json!({
        "imu_samples": imu.len(),
        "gnss_epochs": gnss.len(),
        "output_epochs": r.output.len(),
        "position_fused": c.position,
        "position_rejected": c.position_rejected,
        "position_forced": c.position_forced,
        "velocity_fused": c.velocity,
        "velocity_rejected": c.velocity_rejected,
        "withheld": c.withheld,
        "nhc": c.nhc,
        "zupt": c.zupt,
    });
    if args.json {
        let mut v = evaluation_json(&e, t0);
        let obj = v.as_object_mut().expect("an object");
        obj.insert("settings_used".into(), used);
        obj.insert("counts".into(), counts);
        if let Some(s) = &smoothed {
            obj.insert("smoothed".into(), evaluation_json(s, t0));
        }
        if let Some(errs) = &against_reference {
            obj.insert("reference".into(), reference_json(errs));
        }
        obj.insert("warnings".into(), json!(warnings));
        return crate::print_out(&crate::json_text(&v)?);
    }
    let mut s = String::new();
    let _ = writeln!(
        s,
        "{} IMU samples ({:.1} Hz, median interval {:.4} s), {} GNSS epochs over {:.1} s",
        imu.len(),
        1.0 / resolved.sample_interval,
        resolved.sample_interval,
        gnss.len(),
        gnss[gnss.len() - 1].t - t0
    );
    let how = |est: bool| if est { "estimated" } else { "given" };
    let _ = writeln!(
        s,
        "IMU time offset {:+.4} s at the first sample, drift {:+.2e} s/s ({}), GNSS velocity \
         latency {:.4} s ({}), white noise VRW {:.4} m/s/√s, ARW {:.5} rad/√s",
        cfg.time_offset,
        cfg.time_drift,
        how(resolved.time_offset_estimated.is_some()),
        cfg.velocity_lag,
        how(resolved.velocity_lag_estimated.is_some()),
        cfg.noise.vrw.coefficient(),
        cfg.noise.arw.coefficient()
    );
    let _ = writeln!(
        s,
        "heading aligned at {}; median yaw − course in motion {:+.2}° over {} epochs",
        r.aligned_at
            .map_or("never".to_string(), |t| format!("{:.2} s", t - t0)),
        r.yaw_minus_course.0.to_degrees(),
        r.yaw_minus_course.1
    );
    if let Some(l) = &r.lever_from_data {
        let _ = writeln!(
            s,
            "lever arm from the accelerations ({} epochs): {l} forward/right/down; given \
             ({:+.3}, {:+.3}, {:+.3}) m",
            l.epochs, cfg.lever.x, cfg.lever.y, cfg.lever.z
        );
    }
    let _ = writeln!(
        s,
        "GNSS positions fused {}, rejected {} (forced {}), velocities fused {}, rejected {}, \
         withheld epochs {}, NHC updates {}, ZUPT epochs {}",
        c.position,
        c.position_rejected,
        c.position_forced,
        c.velocity,
        c.velocity_rejected,
        c.withheld,
        c.nhc,
        c.zupt
    );
    let print_eval = |s: &mut String, name: &str, e: &Evaluation| {
        if !e.outages.is_empty() {
            let _ = writeln!(
                s,
                "\n{name}: error at the end of each outage (fused − GNSS, m)"
            );
            s.push_str(&e.outage_table(t0));
        }
        let _ = writeln!(
            s,
            "{name}: 95th percentile of |fused − GNSS| N/E/D outside the outages {:.3} / {:.3} / \
             {:.3} m ({} epochs)",
            e.p95_rest.x, e.p95_rest.y, e.p95_rest.z, e.epochs
        );
    };
    print_eval(&mut s, "real time", &e);
    if let Some(sm) = &smoothed {
        print_eval(&mut s, "RTS smoothed", sm);
    }
    if let Some(errs) = &against_reference {
        let v = reference_json(errs);
        let _ = writeln!(
            s,
            "\nagainst the reference ({} epochs): horizontal RMS {:.3} m, max {:.3} m, vertical \
             RMS {:.3} m",
            v["epochs"],
            v["horizontal_rms_m"].as_f64().unwrap_or(f64::NAN),
            v["horizontal_max_m"].as_f64().unwrap_or(f64::NAN),
            v["vertical_rms_m"].as_f64().unwrap_or(f64::NAN)
        );
    }
    if let Some(p) = &args.output {
        let _ = writeln!(s, "wrote {} ({} rows)", p.display(), r.output.len());
    }
    if let Some(p) = &args.plot {
        let _ = writeln!(s, "wrote {}", p.display());
    }
    for w in &warnings {
        let _ = writeln!(s, "warning: {w}");
    }
    if args.output.as_deref().is_some_and(crate::is_stdout) {
        eprint!("{s}");
        Ok(())
    } else {
        crate::print_out(&s)
    }
}
