//! `estimator gnss OBS NAV`: SPP and the EKF over RINEX files. (Owned by the demo/gnss/plot work.)
//!
//! Everything GNSS is `estimator_models::gnss`: the RINEX readers (plain, gzip, Unix compress,
//! CRINEX; RINEX 2, 3 and 4 navigation), single-point positioning
//! ([`solve_epoch`](estimator_models::gnss::positioning::solve_epoch)) and the pv EKF
//! ([`PvFilter`](estimator_models::gnss::positioning::PvFilter)) with [`SppOptions`] (15° mask,
//! elevation weights, Klobuchar ionosphere, Saastamoinen troposphere, GDOP limit 30 by default;
//! the flags change the mask, the two corrections and the GDOP limit). This file reads the
//! files, runs both over the epochs with the library's [`spp_and_ekf`] (one pass of
//! [the run loop](estimator_core::run_loop); the same solutions as its `spp` and `run_ekf`),
//! maps the files' errors to [`CliError`], and prints (as text or one JSON object) and writes
//! what they return.

use std::io::Write;
use std::path::{Path, PathBuf};

use clap::{Args, ValueEnum};
use estimator_core::nalgebra::Vector3;
use estimator_models::gnss::geodesy::ecef_to_enu;
use estimator_models::gnss::positioning::{
    enu_statistics, spp_and_ekf, EkfOptions, EnuStats, NoSolution, SppAndEkf, SppOptions,
};
use estimator_models::gnss::rinex::{self, NavFile, ObsFile, RinexError};
use serde_json::{json, Value};

use crate::CliError;

/// Arguments of `estimator gnss`.
#[derive(Debug, Clone, Args)]
pub struct GnssArgs {
    /// RINEX observation file.
    pub obs: PathBuf,
    /// RINEX navigation file.
    pub nav: PathBuf,
    /// Reference position as ECEF X,Y,Z (m): prints ENU error statistics against it.
    #[arg(long, value_name = "X,Y,Z", allow_hyphen_values = true)]
    pub reference: Option<String>,
    /// Output CSV of the epochs' solutions (`-` for standard output): one row per epoch.
    #[arg(short, long)]
    pub output: Option<PathBuf>,
    /// Elevation mask (degrees, 0 to 90): satellites lower than this are not used.
    #[arg(
        long,
        value_name = "DEG",
        default_value_t = 15.0,
        allow_negative_numbers = true
    )]
    pub elevation_mask: f64,
    /// Ionosphere correction: the broadcast Klobuchar model of the navigation file, or none.
    #[arg(long, value_enum, default_value_t = Iono::Klobuchar)]
    pub iono: Iono,
    /// Troposphere correction: the Saastamoinen model (standard atmosphere, 70 % humidity), or none.
    #[arg(long, value_enum, default_value_t = Tropo::Saastamoinen)]
    pub tropo: Tropo,
    /// Largest GDOP of a single-point fix: epochs with a larger GDOP are not used (and counted).
    #[arg(
        long,
        value_name = "X",
        default_value_t = 30.0,
        allow_negative_numbers = true
    )]
    pub gdop_max: f64,
    /// Print one JSON object (statistics, epoch counts, options) instead of the text report.
    #[arg(long)]
    pub json: bool,
}

/// `--iono`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum Iono {
    /// Klobuchar, with the α and β of the navigation file.
    Klobuchar,
    /// No ionosphere correction.
    None,
}

/// `--tropo`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum Tropo {
    /// Saastamoinen.
    Saastamoinen,
    /// No troposphere correction.
    None,
}

impl GnssArgs {
    /// The solver options of the flags; a value outside its range is a usage error.
    fn options(&self) -> Result<SppOptions, CliError> {
        if !(0.0..90.0).contains(&self.elevation_mask) {
            return Err(CliError::Usage(format!(
                "--elevation-mask {}: expected degrees in [0, 90)",
                self.elevation_mask
            )));
        }
        if !(self.gdop_max.is_finite() && self.gdop_max > 0.0) {
            return Err(CliError::Usage(format!(
                "--gdop-max {}: expected a positive number",
                self.gdop_max
            )));
        }
        Ok(SppOptions {
            elevation_mask: self.elevation_mask.to_radians(),
            ionosphere: self.iono == Iono::Klobuchar,
            troposphere: self.tropo == Tropo::Saastamoinen,
            max_gdop: self.gdop_max,
            ..SppOptions::default()
        })
    }
}

/// Runs the GNSS solutions.
pub fn gnss(args: &GnssArgs) -> Result<(), CliError> {
    let reference = args.reference.as_deref().map(parse_reference).transpose()?;
    let options = args.options()?;
    let obs = read(&args.obs, rinex::parse_obs_bytes)?;
    let nav = read(&args.nav, rinex::parse_nav_bytes)?;
    let iono_missing = options.ionosphere && nav.klobuchar().is_none();
    if iono_missing {
        eprintln!(
            "warning: {}: no Klobuchar parameters (ION ALPHA/BETA, IONOSPHERIC CORR GPSA/GPSB or \
             a RINEX 4 ION LNAV record); running without the ionosphere correction",
            args.nav.display()
        );
    }
    let run = solve(&obs, &nav, &options);
    let summary = Summary::new(&run, reference.as_ref());

    let out = std::io::stdout();
    let mut out = out.lock();
    let to_stdout = args.output.as_deref().is_some_and(crate::is_stdout);
    if to_stdout && args.json {
        return Err(CliError::Usage(
            "--json and -o - both write to standard output: give -o a file".into(),
        ));
    }
    if args.json {
        let value = json_report(args, &obs, &nav, &summary, iono_missing);
        writeln!(out, "{value:#}").map_err(|e| CliError::io(Path::new("<stdout>"), e))?;
    } else if !to_stdout {
        report(&mut out, args, &obs, &nav, &run, &summary, iono_missing)
            .map_err(|e| CliError::io(Path::new("<stdout>"), e))?;
    }
    if let Some(path) = &args.output {
        let mut text = Vec::new();
        write_csv(&mut text, &run, reference.as_ref()).map_err(|e| CliError::io(path, e))?;
        crate::write_out(path, &text)?;
        if !to_stdout {
            let mut out: Box<dyn Write> = if args.json {
                Box::new(std::io::stderr())
            } else {
                Box::new(&mut out)
            };
            writeln!(
                out,
                "wrote {} ({} rows, one per epoch)",
                path.display(),
                run.spp.len()
            )
            .map_err(|e| CliError::io(Path::new("<stdout>"), e))?;
        }
    }
    Ok(())
}

/// SPP on every epoch and the pv EKF over them, in one pass ([`spp_and_ekf`], on the run loop
/// of [`estimator_core::run_loop`]), with the EKF's options of the SPP options.
fn solve(obs: &ObsFile, nav: &NavFile, options: &SppOptions) -> SppAndEkf {
    let ekf_options = EkfOptions {
        spp: *options,
        ..EkfOptions::default()
    };
    spp_and_ekf(obs, nav, &ekf_options)
}

/// Why SPP epochs have no fix, counted.
#[derive(Debug, Default, Clone, Copy, PartialEq)]
struct Skips {
    too_few_satellites: usize,
    gdop: usize,
    chi2: usize,
    solver: usize,
    event: usize,
}

impl Skips {
    fn total(&self) -> usize {
        self.too_few_satellites + self.gdop + self.chi2 + self.solver + self.event
    }

    fn json(&self) -> Value {
        json!({
            "too_few_satellites": self.too_few_satellites,
            "gdop": self.gdop,
            "chi2": self.chi2,
            "solver": self.solver,
            "event": self.event,
        })
    }
}

/// What the report prints: per solution, its errors' statistics against the reference (or
/// about the mean position when there is none) and its epoch counts.
struct Summary {
    /// The point the errors are taken from.
    origin: Vector3<f64>,
    /// `true`: the given reference; `false`: the mean of the SPP fixes.
    against_reference: bool,
    spp_errors: Vec<Vector3<f64>>,
    ekf_errors: Vec<Vector3<f64>>,
    spp: Option<EnuStats>,
    ekf: Option<EnuStats>,
    skips: Skips,
    /// Mean number of satellites in the SPP fixes.
    mean_satellites: Option<f64>,
    spp_total: usize,
    ekf_predicted_only: usize,
    ekf_not_started: Option<NoSolution>,
}

impl Summary {
    fn new(run: &SppAndEkf, reference: Option<&Vector3<f64>>) -> Summary {
        let fixes: Vec<_> = run
            .spp
            .iter()
            .filter_map(|s| s.result.as_ref().ok())
            .collect();
        let mut skips = Skips::default();
        for s in &run.spp {
            match &s.result {
                Ok(_) => {}
                Err(NoSolution::TooFewSatellites { .. }) => skips.too_few_satellites += 1,
                Err(NoSolution::Gdop(_)) => skips.gdop += 1,
                Err(NoSolution::Chi2 { .. }) => skips.chi2 += 1,
                Err(NoSolution::Solver(_)) => skips.solver += 1,
                Err(NoSolution::Event(_)) => skips.event += 1,
            }
        }
        let (origin, against_reference) = match reference {
            Some(r) => (*r, true),
            None if !fixes.is_empty() => (
                fixes.iter().map(|f| f.position).sum::<Vector3<f64>>() / fixes.len() as f64,
                false,
            ),
            None => (Vector3::zeros(), false),
        };
        let spp_errors: Vec<_> = if fixes.is_empty() {
            Vec::new()
        } else {
            fixes.iter().map(|f| f.enu_error(&origin)).collect()
        };
        let ekf_errors: Vec<_> = if fixes.is_empty() {
            Vec::new()
        } else {
            run.ekf.iter().map(|e| e.enu_error(&origin)).collect()
        };
        let mean_satellites = (!fixes.is_empty()).then(|| {
            fixes.iter().map(|f| f.satellites.len()).sum::<usize>() as f64 / fixes.len() as f64
        });
        Summary {
            origin,
            against_reference,
            spp: enu_statistics(&spp_errors),
            ekf: enu_statistics(&ekf_errors),
            spp_errors,
            ekf_errors,
            skips,
            mean_satellites,
            spp_total: run.spp.len(),
            ekf_predicted_only: run.ekf.iter().filter(|e| e.predicted_only).count(),
            ekf_not_started: run.ekf_not_started.clone(),
        }
    }
}

/// The statistics of one solution as JSON members (null where there are no epochs).
fn stats_json(s: Option<&EnuStats>, errors: &[Vector3<f64>]) -> serde_json::Map<String, Value> {
    let v3 = |v: &Vector3<f64>| json!([v.x, v.y, v.z]);
    let mut m = serde_json::Map::new();
    match s {
        Some(s) => {
            m.insert("mean_enu_m".into(), v3(&s.mean));
            m.insert("std_enu_m".into(), v3(&s.std));
            m.insert("rms_enu_m".into(), v3(&s.rms));
            m.insert("max_abs_enu_m".into(), v3(&max_abs(errors)));
            m.insert("horizontal_rms_m".into(), json!(s.horizontal_rms));
            m.insert("rms_3d_m".into(), json!(s.rms_3d));
        }
        None => {
            for k in [
                "mean_enu_m",
                "std_enu_m",
                "rms_enu_m",
                "max_abs_enu_m",
                "horizontal_rms_m",
                "rms_3d_m",
            ] {
                m.insert(k.into(), Value::Null);
            }
        }
    }
    m
}

/// The `--json` object: the SPP solution's statistics and counts at the top level, the EKF's
/// in `ekf`, the options and files in `options`, `obs` and `nav`.
fn json_report(
    args: &GnssArgs,
    obs: &ObsFile,
    nav: &NavFile,
    s: &Summary,
    iono_missing: bool,
) -> Value {
    let mut top = serde_json::Map::new();
    top.insert("obs".into(), json!(args.obs.display().to_string()));
    top.insert("nav".into(), json!(args.nav.display().to_string()));
    top.insert("obs_epochs".into(), json!(obs.epochs.len()));
    top.insert("ephemerides".into(), json!(nav.ephemerides.len()));
    top.insert(
        "options".into(),
        json!({
            "elevation_mask_deg": args.elevation_mask,
            "iono": match args.iono { Iono::Klobuchar => "klobuchar", Iono::None => "none" },
            "iono_applied": args.iono == Iono::Klobuchar && !iono_missing,
            "tropo": match args.tropo { Tropo::Saastamoinen => "saastamoinen", Tropo::None => "none" },
            "gdop_max": args.gdop_max,
        }),
    );
    top.insert(
        "errors_relative_to".into(),
        json!(if s.against_reference {
            "reference"
        } else {
            "mean_position"
        }),
    );
    top.insert(
        "origin_ecef_m".into(),
        json!([s.origin.x, s.origin.y, s.origin.z]),
    );
    top.insert("solution".into(), json!("spp"));
    top.insert("epochs".into(), json!(s.spp_errors.len()));
    top.insert("epochs_total".into(), json!(s.spp_total));
    top.insert("epochs_skipped".into(), json!(s.skips.total()));
    top.insert("skipped".into(), s.skips.json());
    top.insert("mean_satellites".into(), json!(s.mean_satellites));
    top.extend(stats_json(s.spp.as_ref(), &s.spp_errors));
    let mut ekf = serde_json::Map::new();
    ekf.insert("epochs".into(), json!(s.ekf_errors.len()));
    ekf.insert("predicted_only".into(), json!(s.ekf_predicted_only));
    ekf.insert(
        "not_started".into(),
        json!(s
            .ekf_not_started
            .as_ref()
            .map(|e| format!("no epoch gives a first fix (the last: {e})"))),
    );
    ekf.extend(stats_json(s.ekf.as_ref(), &s.ekf_errors));
    top.insert("ekf".into(), Value::Object(ekf));
    Value::Object(top)
}

/// Parses `X,Y,Z` (m, ECEF); anything else is a usage error.
fn parse_reference(text: &str) -> Result<Vector3<f64>, CliError> {
    let bad = |why: &str| {
        CliError::Usage(format!(
            "--reference {text:?}: {why}; expected ECEF X,Y,Z in metres, e.g. \
             --reference=-3976219.1868,3382371.6036,3652511.1412"
        ))
    };
    let parts: Vec<&str> = text.split(',').map(str::trim).collect();
    if parts.len() != 3 {
        return Err(bad(&format!("{} values", parts.len())));
    }
    let mut v = Vector3::zeros();
    for (slot, p) in v.iter_mut().zip(&parts) {
        *slot = p
            .parse::<f64>()
            .ok()
            .filter(|x| x.is_finite())
            .ok_or_else(|| bad(&format!("{p:?} is not a finite number")))?;
    }
    // A point near the Earth's centre is no reference (and has no ENU frame to speak of).
    if v.norm() < 1.0e6 {
        return Err(bad(
            "the point is not near the Earth's surface (|r| < 1000 km)",
        ));
    }
    Ok(v)
}

/// Reads `path` (an I/O error names it) and parses it with `parse` (an error gives file, line
/// and column).
fn read<T>(path: &Path, parse: fn(&[u8], &str) -> Result<T, RinexError>) -> Result<T, CliError> {
    let bytes = std::fs::read(path).map_err(|e| CliError::io(path, e))?;
    parse(&bytes, &path.display().to_string()).map_err(|e| CliError::Input {
        file: PathBuf::from(e.file),
        line: e.line,
        column: e.column.unwrap_or(0),
        message: e.message,
    })
}

/// Per-axis maximum of |error|.
fn max_abs(errors: &[Vector3<f64>]) -> Vector3<f64> {
    errors.iter().fold(Vector3::zeros(), |m, e| m.sup(&e.abs()))
}

fn stats_row(
    out: &mut impl Write,
    name: &str,
    stats: Option<&EnuStats>,
    errors: &[Vector3<f64>],
) -> std::io::Result<()> {
    let Some(s) = stats else {
        return writeln!(out, "{name:<5} no epochs");
    };
    let m = max_abs(errors);
    writeln!(
        out,
        "{name:<5} {:>4}  {:>7.3} {:>7.3} {:>7.3}  {:>6.3} {:>6.3} {:>6.3}  {:>6.3} {:>6.3} {:>6.3}  {:>6.3} {:>6.3} {:>6.3}  {:>6.3} {:>6.3}",
        s.n,
        s.mean.x,
        s.mean.y,
        s.mean.z,
        s.std.x,
        s.std.y,
        s.std.z,
        s.rms.x,
        s.rms.y,
        s.rms.z,
        m.x,
        m.y,
        m.z,
        s.horizontal_rms,
        s.rms_3d
    )
}

fn report(
    out: &mut impl Write,
    args: &GnssArgs,
    obs: &ObsFile,
    nav: &NavFile,
    run: &SppAndEkf,
    summary: &Summary,
    iono_missing: bool,
) -> std::io::Result<()> {
    let n = obs.epochs.len();
    let span = match (obs.epochs.first(), obs.epochs.last()) {
        (Some(a), Some(b)) => format!(
            ", GPS week {} tow {:.0} to {:.0}",
            a.time.week, a.time.tow, b.time.tow
        ),
        _ => String::new(),
    };
    writeln!(
        out,
        "{}: {n} epochs{span}, marker {:?}; {}: {} GPS ephemerides",
        args.obs.display(),
        obs.header.marker.trim(),
        args.nav.display(),
        nav.ephemerides.len()
    )?;
    let iono = match (args.iono, iono_missing) {
        (Iono::Klobuchar, false) => "broadcast (Klobuchar) ionosphere",
        (Iono::Klobuchar, true) => {
            "no ionosphere (the navigation file has no Klobuchar parameters)"
        }
        (Iono::None, _) => "no ionosphere",
    };
    let tropo = match args.tropo {
        Tropo::Saastamoinen => "Saastamoinen troposphere",
        Tropo::None => "no troposphere",
    };
    writeln!(
        out,
        "Single-point positioning (least squares on the C1 pseudoranges, each epoch alone) and \
         the pv EKF (position, velocity, clock; constant-velocity model across epochs). Options: \
         {}° mask, elevation weights, {iono}, {tropo}, GDOP ≤ {}.",
        args.elevation_mask, args.gdop_max
    )?;
    let solved = summary.spp_errors.len();
    writeln!(out, "SPP: {solved} of {} epochs solved", run.spp.len())?;
    let k = &summary.skips;
    writeln!(
        out,
        "SPP epochs skipped: {} (too few satellites: {}, GDOP > {}: {}, χ² test: {}, solver: {}, events: {})",
        k.total(),
        k.too_few_satellites,
        args.gdop_max,
        k.gdop,
        k.chi2,
        k.solver,
        k.event
    )?;
    if let Some(m) = summary.mean_satellites {
        writeln!(out, "SPP satellites used per epoch: {m:.2} on average")?;
    }
    for s in run.spp.iter().filter(|s| s.result.is_err()) {
        if let Err(e) = &s.result {
            writeln!(out, "  tow {:.3}: no solution: {e}", s.time.tow)?;
        }
    }
    match &run.ekf_not_started {
        None => writeln!(
            out,
            "EKF: {} epochs ({} prediction only)",
            run.ekf.len(),
            summary.ekf_predicted_only
        )?,
        Some(e) => writeln!(
            out,
            "EKF: not started: no epoch gives a first fix (the last: {e})"
        )?,
    }
    let o = summary.origin;
    if summary.against_reference {
        writeln!(
            out,
            "\nENU error against the reference ({:.4}, {:.4}, {:.4}) m, in metres:",
            o.x, o.y, o.z
        )?;
    } else if summary.spp.is_some() {
        writeln!(
            out,
            "\nNo --reference: the spread around the mean SPP position ({:.4}, {:.4}, {:.4}) m, \
             in metres (the SPP mean is zero by construction; this is precision, not accuracy):",
            o.x, o.y, o.z
        )?;
    }
    if summary.spp.is_some() || summary.against_reference {
        writeln!(
            out,
            "{:<5} {:>4}  {:>7} {:>7} {:>7}  {:>6} {:>6} {:>6}  {:>6} {:>6} {:>6}  {:>6} {:>6} {:>6}  {:>6} {:>6}",
            "",
            "n",
            "mean E",
            "mean N",
            "mean U",
            "std E",
            "std N",
            "std U",
            "rms E",
            "rms N",
            "rms U",
            "max E",
            "max N",
            "max U",
            "hRMS",
            "3D"
        )?;
        stats_row(out, "SPP", summary.spp.as_ref(), &summary.spp_errors)?;
        stats_row(out, "EKF", summary.ekf.as_ref(), &summary.ekf_errors)?;
        writeln!(
            out,
            "(std is the population std; max is the largest |error| on the axis; \
             hRMS = √(rms E² + rms N²); 3D = √(rms E² + rms N² + rms U²))"
        )?;
    }
    if !summary.against_reference {
        writeln!(
            out,
            "(give --reference X,Y,Z to compare the solutions with a known position)"
        )?;
    }
    Ok(())
}

/// One row per observation epoch: the SPP fix (empty fields where there is none) and the EKF
/// estimate at the same time tag (empty before its first fix), and with a reference the ENU
/// errors of both.
#[allow(non_snake_case)]
fn write_csv(
    out: &mut impl Write,
    run: &SppAndEkf,
    reference: Option<&Vector3<f64>>,
) -> std::io::Result<()> {
    let mut w = csv::Writer::from_writer(out);
    let mut head = vec![
        "week",
        "tow",
        "spp_status",
        "spp_x",
        "spp_y",
        "spp_z",
        "spp_clock_m",
        "spp_sats",
        "gdop",
        "ekf_x",
        "ekf_y",
        "ekf_z",
        "ekf_sigma_e",
        "ekf_sigma_n",
        "ekf_sigma_u",
        "ekf_used",
        "ekf_predicted_only",
    ];
    if reference.is_some() {
        head.extend(["spp_e", "spp_n", "spp_u", "ekf_e", "ekf_n", "ekf_u"]);
    }
    w.write_record(&head)?;
    let f = |v: f64| format!("{v:.4}");
    let mut k = 0; // next EKF epoch
    for s in &run.spp {
        while k < run.ekf.len() && run.ekf[k].time.diff(&s.time) < -1e-6 {
            k += 1;
        }
        let e = run
            .ekf
            .get(k)
            .filter(|e| e.time.diff(&s.time).abs() <= 1e-6)
            .map(|e| (e, &run.P[k]));
        let mut row = vec![s.time.week.to_string(), format!("{:.3}", s.time.tow)];
        match &s.result {
            Ok(fix) => {
                row.push("ok".into());
                row.extend(fix.position.iter().map(|&v| f(v)));
                row.push(f(fix.clock_bias));
                row.push(fix.satellites.len().to_string());
                row.push(format!("{:.2}", fix.dop.gdop));
            }
            Err(err) => {
                row.push(format!("no solution: {err}"));
                row.extend(std::iter::repeat_n(String::new(), 6));
            }
        }
        match e {
            Some((e, P)) => {
                row.extend(e.position().iter().map(|&v| f(v)));
                row.extend(e.enu_sigma(P).iter().map(|&v| f(v)));
                row.push(e.used.to_string());
                row.push(e.predicted_only.to_string());
            }
            None => row.extend(std::iter::repeat_n(String::new(), 8)),
        }
        if let Some(r) = reference {
            match &s.result {
                Ok(fix) => row.extend(fix.enu_error(r).iter().map(|&v| f(v))),
                Err(_) => row.extend(std::iter::repeat_n(String::new(), 3)),
            }
            match e {
                Some((e, _)) => row.extend(ecef_to_enu(&e.position(), r).iter().map(|&v| f(v))),
                None => row.extend(std::iter::repeat_n(String::new(), 3)),
            }
        }
        w.write_record(&row)?;
    }
    w.flush()
}

#[cfg(test)]
mod tests {
    use super::*;
    use estimator_models::gnss::positioning::{run_ekf, spp};

    /// The program's one pass over the epochs gives what the library's two functions give with
    /// its options: the SPP solution of every epoch and the EKF's epochs and covariances, or
    /// why it did not start.
    #[test]
    #[allow(non_snake_case)]
    fn the_pass_is_spp_and_run_ekf() {
        let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../tests/data/gnss/rtklib-0759");
        let obs = read(&dir.join("07590920.05o"), rinex::parse_obs_bytes).unwrap();
        let nav = read(&dir.join("07590920.05n"), rinex::parse_nav_bytes).unwrap();
        let mut later = obs.clone();
        // Epochs without a fix before the first one with a fix.
        for e in &mut later.epochs[..5] {
            e.observations.truncate(3);
        }
        for (obs, mask) in [(&obs, 15.0), (&later, 15.0), (&obs, 89.0)] {
            let options = SppOptions {
                elevation_mask: f64::to_radians(mask),
                ..SppOptions::default()
            };
            let run = solve(obs, &nav, &options);
            assert_eq!(run.spp, spp(obs, &nav, &options));
            let ekf_options = EkfOptions {
                spp: options,
                ..EkfOptions::default()
            };
            match run_ekf(obs, &nav, &ekf_options) {
                Ok((ekf, P)) => {
                    assert!(run.ekf_not_started.is_none());
                    assert_eq!(run.ekf, ekf);
                    assert_eq!(run.P, P);
                }
                Err(e) => {
                    assert_eq!(mask, 89.0);
                    assert_eq!(run.ekf_not_started, Some(e));
                    assert!(run.ekf.is_empty() && run.P.is_empty());
                }
            }
        }
    }

    #[test]
    fn references_parse_or_are_usage_errors() {
        let r = parse_reference("-3976219.1868, 3382371.6036,3652511.1412").unwrap();
        assert_eq!(r, Vector3::new(-3976219.1868, 3382371.6036, 3652511.1412));
        for bad in [
            "",
            "1,2",
            "1,2,3,4",
            "a,b,c",
            "1e7,NaN,0",
            "inf,0,0",
            "0,0,0",
        ] {
            let e = parse_reference(bad).unwrap_err();
            assert_eq!(e.exit_code(), 2, "{bad}: {e}");
        }
    }
}
