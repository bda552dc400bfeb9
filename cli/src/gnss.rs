//! `estimator gnss OBS NAV`: SPP and the EKF over RINEX files. (Owned by the demo/gnss/plot work.)
//!
//! Everything GNSS is `estimator_models::gnss`: the RINEX readers, single-point positioning
//! ([`spp`]) and the pv EKF ([`run_ekf`]) with their default options (15° mask, elevation
//! weights, Klobuchar ionosphere, Saastamoinen troposphere, GDOP limit 30). This file reads the
//! files, maps their errors to [`CliError`], and prints and writes what they return.

use std::io::Write;
use std::path::{Path, PathBuf};

use clap::Args;
use estimator_core::nalgebra::Vector3;
use estimator_models::gnss::geodesy::ecef_to_enu;
use estimator_models::gnss::positioning::{
    enu_statistics, run_ekf, spp, EkfEpoch, EkfOptions, EnuStats, EpochSolution, SppOptions,
};
use estimator_models::gnss::rinex::{self, NavFile, ObsFile, RinexError};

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
}

/// Runs the GNSS solutions.
pub fn gnss(args: &GnssArgs) -> Result<(), CliError> {
    let reference = args.reference.as_deref().map(parse_reference).transpose()?;
    let obs = read(&args.obs, rinex::parse_obs)?;
    let nav = read(&args.nav, rinex::parse_nav)?;
    let run = solve(&obs, &nav)?;

    let out = std::io::stdout();
    let mut out = out.lock();
    let to_stdout = args.output.as_deref().is_some_and(crate::is_stdout);
    if !to_stdout {
        report(&mut out, args, &obs, &nav, &run, reference.as_ref())
            .map_err(|e| CliError::io(Path::new("<stdout>"), e))?;
    }
    if let Some(path) = &args.output {
        let mut text = Vec::new();
        write_csv(&mut text, &run, reference.as_ref()).map_err(|e| CliError::io(path, e))?;
        if to_stdout {
            out.write_all(&text)
                .map_err(|e| CliError::io(Path::new("<stdout>"), e))?;
        } else {
            std::fs::write(path, text).map_err(|e| CliError::io(path, e))?;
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

/// The SPP solutions (one per observation epoch) and the EKF's epochs with their covariances.
#[allow(non_snake_case)]
struct Run {
    spp: Vec<EpochSolution>,
    ekf: Vec<EkfEpoch>,
    P: Vec<estimator_core::nalgebra::SMatrix<f64, 8, 8>>,
}

#[allow(non_snake_case)]
fn solve(obs: &ObsFile, nav: &NavFile) -> Result<Run, CliError> {
    let spp = spp(obs, nav, &SppOptions::default());
    let (ekf, P) = run_ekf(obs, nav, &EkfOptions::default())
        .map_err(|e| CliError::Run(format!("EKF: no epoch gives a first fix (last: {e})")))?;
    Ok(Run { spp, ekf, P })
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
fn read<T>(path: &Path, parse: fn(&str, &str) -> Result<T, RinexError>) -> Result<T, CliError> {
    let bytes = std::fs::read(path).map_err(|e| CliError::io(path, e))?;
    let text = String::from_utf8_lossy(&bytes);
    parse(&text, &path.display().to_string()).map_err(|e| CliError::Input {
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
    errors: &[Vector3<f64>],
) -> std::io::Result<Option<EnuStats>> {
    let Some(s) = enu_statistics(errors) else {
        writeln!(out, "{name:<5} no epochs")?;
        return Ok(None);
    };
    let m = max_abs(errors);
    writeln!(
        out,
        "{name:<5} {:>4}  {:>7.3} {:>7.3} {:>7.3}  {:>6.3} {:>6.3} {:>6.3}  {:>6.3} {:>6.3} {:>6.3}  {:>6.3}",
        s.n, s.mean.x, s.mean.y, s.mean.z, s.rms.x, s.rms.y, s.rms.z, m.x, m.y, m.z, s.horizontal_rms
    )?;
    Ok(Some(s))
}

fn report(
    out: &mut impl Write,
    args: &GnssArgs,
    obs: &ObsFile,
    nav: &NavFile,
    run: &Run,
    reference: Option<&Vector3<f64>>,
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
    writeln!(
        out,
        "Single-point positioning (least squares on the C1 pseudoranges, each epoch alone) and \
         the pv EKF (position, velocity, clock; constant-velocity model across epochs). Options: \
         15° mask, elevation weights, broadcast ionosphere, Saastamoinen troposphere, GDOP ≤ 30."
    )?;
    let solved = run.spp.iter().filter(|s| s.result.is_ok()).count();
    writeln!(out, "SPP: {solved} of {} epochs solved", run.spp.len())?;
    for s in run.spp.iter().filter(|s| s.result.is_err()) {
        if let Err(e) = &s.result {
            writeln!(out, "  tow {:.3}: no solution: {e}", s.time.tow)?;
        }
    }
    let predicted = run.ekf.iter().filter(|e| e.predicted_only).count();
    writeln!(
        out,
        "EKF: {} epochs ({} prediction only)",
        run.ekf.len(),
        predicted
    )?;
    if let Some(r) = reference {
        let spp_errors: Vec<_> = run
            .spp
            .iter()
            .filter_map(|s| s.result.as_ref().ok())
            .map(|f| f.enu_error(r))
            .collect();
        let ekf_errors: Vec<_> = run.ekf.iter().map(|e| e.enu_error(r)).collect();
        writeln!(
            out,
            "\nENU error against the reference ({:.4}, {:.4}, {:.4}) m, in metres:",
            r.x, r.y, r.z
        )?;
        writeln!(
            out,
            "{:<5} {:>4}  {:>7} {:>7} {:>7}  {:>6} {:>6} {:>6}  {:>6} {:>6} {:>6}  {:>6}",
            "",
            "n",
            "mean E",
            "mean N",
            "mean U",
            "rms E",
            "rms N",
            "rms U",
            "max E",
            "max N",
            "max U",
            "hRMS"
        )?;
        stats_row(out, "SPP", &spp_errors)?;
        stats_row(out, "EKF", &ekf_errors)?;
        writeln!(
            out,
            "(max is the largest |error| on the axis; hRMS = √(rms E² + rms N²))"
        )?;
    } else {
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
    run: &Run,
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
