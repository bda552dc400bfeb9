//! The error-state AHRS over a BROAD trial (or a log of one's own in the same columns), run
//! from the workspace root:
//! `cargo run --release -p estimator-models --example ahrs -- TRIAL.csv [quaternions.csv]`.
//!
//! The time step comes from the file's time column and the settings are
//! [`AhrsConfig::default`]. Prints the BROAD total, heading and inclination RMSE when the file
//! has truth columns, the magnetometer counts and the warnings; with a second path, writes
//! `t,q_w,q_x,q_y,q_z` per sample. No published figure is printed: they belong to one trial
//! each (its README); `estimator ahrs` and the tests compare with them.

use std::io::Write;
use std::process::ExitCode;

use estimator_models::ahrs::{broad, AhrsConfig};

fn main() -> ExitCode {
    let mut args = std::env::args().skip(1);
    let Some(path) = args.next() else {
        eprintln!("usage: ahrs TRIAL.csv [quaternions.csv]");
        return ExitCode::from(2);
    };
    let out = args.next();
    match run(&path, out.as_deref()) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}

fn run(path: &str, out: Option<&str>) -> Result<(), String> {
    let text = std::fs::read_to_string(path).map_err(|e| format!("{path}: {e}"))?;
    let trial = broad::parse_trial(&text).map_err(|e| format!("{path}: {e}"))?;
    let mut quaternions = Vec::new();
    let f = broad::filter(&trial.rows, AhrsConfig::default(), |row, ahrs| {
        if out.is_some() {
            let q = ahrs.attitude();
            quaternions.push((row.t, [q.w, q.i, q.j, q.k]));
        }
    })
    .map_err(|e| format!("{path}: filter: {e}"))?;
    if let Some(r) = f.rmse {
        println!(
            "total {:.3}°, heading {:.3}°, inclination {:.3}° over {} scored samples",
            r.total, r.heading, r.inclination, r.samples
        );
    }
    println!(
        "{} samples; magnetometer {} accepted, {} rejected ({} as disturbed), {} held repeats \
         not fused; {} zero-rate updates at rest; final gyro bias {:.5?} rad/s",
        f.rows,
        f.mag_accepted,
        f.mag_rejected,
        f.mag_disturbed,
        f.mag_repeats,
        f.rest_updates,
        f.gyro_bias.as_slice()
    );
    for w in &f.warnings {
        println!("warning: {w}");
    }
    if let Some(out) = out {
        let mut file =
            std::io::BufWriter::new(std::fs::File::create(out).map_err(|e| format!("{out}: {e}"))?);
        let mut write = || -> std::io::Result<()> {
            writeln!(file, "t,q_w,q_x,q_y,q_z")?;
            for (t, q) in &quaternions {
                writeln!(file, "{t},{},{},{},{}", q[0], q[1], q[2], q[3])?;
            }
            file.flush()
        };
        write().map_err(|e| format!("{out}: {e}"))?;
        println!("wrote {out} ({} rows)", quaternions.len());
    }
    Ok(())
}
