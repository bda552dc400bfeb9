//! GNSS pseudorange positioning on a RINEX observation and navigation file pair: single-point
//! positioning epoch by epoch, optionally compared with an RTKLIB `.pos` solution, and the
//! pseudorange EKF over the same file, without and with a 60 s outage in the middle.
//!
//! ```text
//! cargo run --release -p estimator-models --example gnss -- [OBS NAV] [--reference X,Y,Z] [--rtklib FILE.pos]
//! ```
//!
//! Without `OBS NAV` it runs on the bundled RTKLIB test data (GSI station 0759, 2005-04-02, one
//! hour at 30 s) with that station's reference position and RTKLIB's solution, and prints the
//! figure RTKLIB's README gives for it. With `OBS NAV` (plain or compressed, RINEX 2 to 4),
//! errors are relative to `--reference` (ECEF, m) or, without it, to the mean SPP position, and
//! an RTKLIB comparison is made only from the `--rtklib` file given.

use std::path::{Path, PathBuf};

use estimator_core::nalgebra::Vector3;
use estimator_models::gnss::positioning::{
    enu_statistics, read_rtklib_pos, run_ekf, spp, EkfOptions, EnuStats, SppOptions,
};
use estimator_models::gnss::rinex;

/// The bundled 0759 README's reference position (RTK-fixed against GSI 3040), ECEF (m).
const REFERENCE_0759: [f64; 3] = [-3976219.1868, 3382371.6036, 3652511.1412];
fn row(name: &str, s: &EnuStats) {
    println!(
        "{name:<26} {:>4}  {:>7.3} {:>7.3} {:>7.3}   {:>6.3} {:>6.3} {:>6.3}   {:>6.3} {:>6.3} {:>6.3}   {:>6.3} {:>6.3}",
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
        s.horizontal_rms,
        s.rms_3d
    );
}

/// What the command line asks for.
struct Args {
    obs: PathBuf,
    nav: PathBuf,
    reference: Option<Vector3<f64>>,
    rtklib: Option<PathBuf>,
    /// The bundled 0759 files: their README's figures apply.
    bundled: bool,
}

const USAGE: &str = "usage: gnss [OBS NAV] [--reference X,Y,Z] [--rtklib FILE.pos]";

fn parse_args() -> Result<Args, String> {
    let mut files = Vec::new();
    let mut reference = None;
    let mut rtklib = None;
    let mut it = std::env::args().skip(1);
    while let Some(a) = it.next() {
        match a.as_str() {
            "--reference" => {
                let v = it.next().ok_or(USAGE)?;
                let xyz: Vec<f64> = v
                    .split(',')
                    .map(|t| t.trim().parse::<f64>())
                    .collect::<Result<_, _>>()
                    .map_err(|e| format!("--reference {v}: {e}"))?;
                if xyz.len() != 3 || xyz.iter().any(|x| !x.is_finite()) {
                    return Err(format!(
                        "--reference {v}: three finite numbers X,Y,Z expected"
                    ));
                }
                reference = Some(Vector3::new(xyz[0], xyz[1], xyz[2]));
            }
            "--rtklib" => rtklib = Some(PathBuf::from(it.next().ok_or(USAGE)?)),
            "-h" | "--help" => return Err(USAGE.to_string()),
            _ if a.starts_with('-') => return Err(format!("unknown option {a}\n{USAGE}")),
            _ => files.push(PathBuf::from(a)),
        }
    }
    match files.len() {
        0 => {
            if reference.is_some() || rtklib.is_some() {
                return Err(format!(
                    "--reference and --rtklib go with OBS NAV (the bundled files have their own)\n{USAGE}"
                ));
            }
            let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../tests/data/gnss/rtklib-0759");
            Ok(Args {
                obs: dir.join("07590920.05o"),
                nav: dir.join("07590920.05n"),
                reference: Some(Vector3::from(REFERENCE_0759)),
                rtklib: Some(dir.join("rtklib_spp.pos")),
                bundled: true,
            })
        }
        2 => {
            let nav = files.pop().unwrap_or_default();
            let obs = files.pop().unwrap_or_default();
            Ok(Args {
                obs,
                nav,
                reference,
                rtklib,
                bundled: false,
            })
        }
        _ => Err(USAGE.to_string()),
    }
}

fn main() -> std::process::ExitCode {
    match run() {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("gnss: {e}");
            std::process::ExitCode::FAILURE
        }
    }
}

fn run() -> Result<(), Box<dyn std::error::Error>> {
    let args = parse_args()?;
    let obs = rinex::read_obs(&args.obs)?;
    let nav = rinex::read_nav(&args.nav)?;
    println!("{} with {}", args.obs.display(), args.nav.display());

    let solutions = spp(&obs, &nav, &SppOptions::default());
    let fixes: Vec<_> = solutions
        .iter()
        .filter_map(|s| s.result.as_ref().ok())
        .collect();
    if fixes.is_empty() {
        return Err("no epoch has an SPP fix".into());
    }
    let (reference, against) = match args.reference {
        Some(r) => (r, "the reference position"),
        None => (
            fixes.iter().map(|f| f.position).sum::<Vector3<f64>>() / fixes.len() as f64,
            "the mean SPP position (no --reference)",
        ),
    };
    let enu = |p: &Vector3<f64>| estimator_models::gnss::geodesy::ecef_to_enu(p, &reference);
    let spp_errors: Vec<_> = fixes.iter().map(|f| f.enu_error(&reference)).collect();

    let (ekf, _) = run_ekf(&obs, &nav, &EkfOptions::default())?;
    let ekf_errors: Vec<_> = ekf.iter().map(|e| e.enu_error(&reference)).collect();
    let middle = obs.epochs.len() / 2;
    let outage_start = obs.epochs[middle].time;
    let (ekf_out, _) = run_ekf(
        &obs,
        &nav,
        &EkfOptions {
            outage: Some((outage_start, 60.0)),
            ..EkfOptions::default()
        },
    )?;
    let out_errors: Vec<_> = ekf_out.iter().map(|e| e.enu_error(&reference)).collect();

    println!("ENU error against {against} (m); std is the population std (ddof = 0)");
    println!(
        "{:<26} {:>4}  {:>7} {:>7} {:>7}   {:>6} {:>6} {:>6}   {:>6} {:>6} {:>6}   {:>6} {:>6}",
        "solution",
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
        "hRMS",
        "3D"
    );
    let none = "no epochs";
    row(
        "SPP (this crate)",
        &enu_statistics(&spp_errors).ok_or(none)?,
    );
    if let Some(path) = &args.rtklib {
        let rtklib = read_rtklib_pos(&std::fs::read_to_string(path)?)?;
        let rtklib_errors: Vec<_> = rtklib.iter().map(|r| enu(&r.position)).collect();
        // Epoch by epoch against RTKLIB: its time column is the receive time corrected by the
        // clock, so match on the nearest whole second.
        let diffs: Vec<_> = fixes
            .iter()
            .filter_map(|f| {
                rtklib
                    .iter()
                    .find(|r| r.time.diff(&f.time).abs() < 0.5)
                    .map(|r| enu(&f.position) - enu(&r.position))
            })
            .collect();
        row(
            "SPP (RTKLIB file)",
            &enu_statistics(&rtklib_errors).ok_or(none)?,
        );
        row(
            "SPP − RTKLIB, per epoch",
            &enu_statistics(&diffs).ok_or("no common epoch")?,
        );
    }
    row("EKF", &enu_statistics(&ekf_errors).ok_or(none)?);
    row(
        "EKF, 60 s outage",
        &enu_statistics(&out_errors).ok_or(none)?,
    );
    if args.bundled {
        println!(
            "RTKLIB 2.4.3 on these files (their README): mean (-0.656, 0.844, 1.633), \
             std (0.303, 0.561, 1.470), hRMS 1.244, 3D 2.525"
        );
    }

    let refused: Vec<_> = solutions
        .iter()
        .filter_map(|s| s.result.as_ref().err().map(|e| (s.time, e)))
        .collect();
    println!(
        "\nSPP: {} of {} epochs solved",
        fixes.len(),
        solutions.len()
    );
    for (t, e) in &refused {
        println!("  tow {:.3}: {e}", t.tow);
    }
    let mean = |v: &mut dyn Iterator<Item = f64>| {
        let (sum, n) = v.fold((0.0, 0usize), |(s, n), x| (s + x, n + 1));
        sum / n as f64
    };
    println!(
        "  mean GDOP {:.2}, PDOP {:.2}, HDOP {:.2}, VDOP {:.2}",
        mean(&mut fixes.iter().map(|f| f.dop.gdop)),
        mean(&mut fixes.iter().map(|f| f.dop.pdop)),
        mean(&mut fixes.iter().map(|f| f.dop.hdop)),
        mean(&mut fixes.iter().map(|f| f.dop.vdop)),
    );

    println!(
        "\nEKF with a 60 s outage from tow {:.0}: position σ (m, 3D) and 3D error",
        outage_start.tow
    );
    let first = ekf_out
        .iter()
        .position(|e| e.time.diff(&outage_start) >= -90.0)
        .unwrap_or(0);
    for e in ekf_out.iter().skip(first).take(8) {
        let s = (e.sigma[0].powi(2) + e.sigma[1].powi(2) + e.sigma[2].powi(2)).sqrt();
        println!(
            "  tow {:>9.3}  used {:>2}  σ {:>6.3}  error {:>6.3}{}",
            e.time.tow,
            e.used,
            s,
            e.enu_error(&reference).norm(),
            if e.predicted_only {
                "  (prediction only)"
            } else {
                ""
            }
        );
    }
    Ok(())
}
