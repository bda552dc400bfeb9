//! `estimator demo`: the course's tunnel scenario. (Owned by the demo/gnss/plot work.)
//!
//! "Sensors which we use when GPS doesn't work … suppose if inside a tunnel": a simulated car
//! ([`Motion::FigureOfEight`], [`simulate`]) with a tactical-grade IMU at 100 Hz and GNSS fixes
//! at 1 Hz loses GNSS for 30 s. Three ways of knowing where it is, all from the same start:
//!
//! - **dead reckoning**: the strapdown [`Ins`] propagated from the IMU alone, never corrected;
//! - **GNSS alone**: each fix as it comes (no fix, no position: in the tunnel it has nothing);
//! - **GNSS/INS fusion**: the same [`Ins`] corrected by each fix's position and velocity (the
//!   loosely coupled updates), which also estimates the IMU's biases.
//!
//! The start is the initial alignment of the strapdown module ([`align`]: roll and pitch from
//! gravity, heading from the magnetometer) over the first 4.5 s at rest, and the mean of the
//! GNSS fixes of that span moved from the antenna to the IMU. Errors are horizontal distances
//! to the truth, scored once a second.

use std::path::PathBuf;

use clap::Args;
use estimator_core::nalgebra::{Matrix3, Vector3};
use estimator_models::strapdown::{
    align, simulate, AlignmentConfig, Epoch, Ins, Motion, Nominal, SimConfig, Switches,
};

use crate::plot::{write_svg, Panel, Series};
use crate::CliError;

/// Arguments of `estimator demo`.
#[derive(Debug, Clone, Args)]
pub struct DemoArgs {
    /// Where to write the SVG plot of the trajectories and of the error with its 3σ bound.
    #[arg(long, default_value = "tunnel.svg")]
    pub plot: PathBuf,
    /// Seed of the simulation.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
}

impl Default for DemoArgs {
    fn default() -> Self {
        DemoArgs {
            plot: PathBuf::from("tunnel.svg"),
            seed: 1,
        }
    }
}

/// Length of the drive (s).
const DURATION: f64 = 120.0;
/// The tunnel: no GNSS from `TUNNEL.0` to `TUNNEL.1` (s).
const TUNNEL: (f64, f64) = (60.0, 90.0);
/// The alignment averages the first 4.5 s (the car stands still for 5 s).
const ALIGN_SECONDS: f64 = 4.5;

/// Runs the demo.
pub fn demo(args: &DemoArgs) -> Result<(), CliError> {
    let cfg = SimConfig {
        duration: DURATION,
        motion: Motion::FigureOfEight,
        outages: vec![TUNNEL],
        ..SimConfig::default()
    };
    let data = simulate(&cfg, args.seed)?;
    let run = run(&cfg, &data)?;
    let table = Table::new(&run);
    print!("{}", explanation(&cfg, args.seed));
    print!("{}", table.render());
    write_svg(&args.plot, &panels(&run))?;
    print!(
        "\n{}",
        wrap(&format!(
            "Plot: {} (top: the paths, north against east; middle: each method's horizontal \
         error; bottom: the fusion's north and east errors with its ±3σ bounds; the tunnel \
         shaded).",
            args.plot.display()
        ))
    );
    Ok(())
}

/// What the demo does, in words, wrapped at 96 columns.
fn explanation(cfg: &SimConfig, seed: u64) -> String {
    let text = format!(
        "The tunnel scenario of the course. A simulated car (seed {seed}) stands still for 5 s, \
         then drives figures of eight at about 10 m/s. It has an IMU ({imu:.0} readings a \
         second) and a GNSS receiver (a fix every {gnss_dt:.0} s, {sn:.1} m noise north and \
         {se:.1} m east); from {t0:.0} s to {t1:.0} s it is in a tunnel, without GNSS. Three \
         methods start at {al:.1} s from the same alignment made at rest (roll and pitch from \
         gravity, heading from the magnetometer). Dead reckoning integrates the IMU alone, so \
         its errors pile up. GNSS alone uses each fix as it comes: good outside, nothing in \
         the tunnel. The fusion, a Kalman filter, integrates the IMU and corrects it with each \
         fix, learning the IMU's biases on the way, so in the tunnel it drifts far less. \
         Errors are horizontal distances to the truth, scored once a second; 3σ is each \
         filter's own bound on its error.",
        imu = cfg.imu_rate,
        gnss_dt = 1.0 / cfg.gnss_rate,
        sn = cfg.gnss_position_std.x,
        se = cfg.gnss_position_std.y,
        t0 = TUNNEL.0,
        t1 = TUNNEL.1,
        al = ALIGN_SECONDS,
    );
    wrap(&text) + "\n"
}

/// `text` wrapped at 96 columns, ending with a newline.
fn wrap(text: &str) -> String {
    let mut out = String::new();
    let mut width = 0;
    for word in text.split_whitespace() {
        let n = word.chars().count();
        if width > 0 && width + 1 + n > 96 {
            out.push('\n');
            width = 0;
        } else if width > 0 {
            out.push(' ');
            width += 1;
        }
        out.push_str(word);
        width += n;
    }
    out.push('\n');
    out
}

/// One scored second.
#[derive(Debug, Clone, Copy)]
struct Score {
    /// Time (s).
    t: f64,
    /// Horizontal error of dead reckoning (m) and its 3σ.
    dr: (f64, f64),
    /// Horizontal error of the GNSS fix against the true antenna (m), if there is a fix.
    gnss: Option<f64>,
    /// Horizontal error of the fusion (m) and its 3σ, after fusing this second's fix.
    fusion: (f64, f64),
    /// The same before fusing this second's fix (the INS prediction).
    fusion_prior: (f64, f64),
    /// The fusion's north and east errors and their σ, after the fix.
    fusion_ne: [f64; 4],
}

/// The paths (NED offsets from the start, m) sampled at 10 Hz, and the scores.
struct Run {
    truth: Vec<Vector3<f64>>,
    dr: Vec<Vector3<f64>>,
    fusion: Vec<Vector3<f64>>,
    /// GNSS antenna fixes, `None` in the tunnel.
    gnss: Vec<Option<Vector3<f64>>>,
    scores: Vec<Score>,
}

/// The horizontal error of `ins` against `truth` and its 3σ.
fn horizontal(ins: &Ins, truth: &Nominal) -> (f64, f64) {
    let e = ins.error_against(truth);
    let p = ins.covariance();
    (e[0].hypot(e[1]), 3.0 * (p[(0, 0)] + p[(1, 1)]).sqrt())
}

/// The true antenna position (latitude, longitude, height).
fn true_antenna(truth: &Nominal, lever: &Vector3<f64>) -> Vector3<f64> {
    truth.displaced(&(truth.rotation() * lever))
}

#[allow(non_snake_case)]
fn run(cfg: &SimConfig, data: &[Epoch]) -> Result<Run, CliError> {
    let dt = cfg.imu_dt();
    let per_second = (cfg.imu_rate / cfg.gnss_rate).round() as usize;
    let span = (ALIGN_SECONDS * cfg.imu_rate).round() as usize;
    if data.len() <= span + 1 {
        return Err(CliError::Run("demo: the simulation is too short".into()));
    }
    let sensors = AlignmentConfig::new(&cfg.noise, dt, cfg.mag_std, cfg.declination())?;
    let a = align(&data[..span], &sensors)?;

    // The start position: the mean of the fixes at rest, moved from the antenna to the IMU.
    let fixes: Vec<_> = data[..span].iter().filter_map(|e| e.gnss).collect();
    if fixes.is_empty() {
        return Err(CliError::Run(
            "demo: no GNSS fix while at rest to start from".into(),
        ));
    }
    let mean = fixes.iter().map(|f| f.lla).sum::<Vector3<f64>>() / fixes.len() as f64;
    let at_antenna = Nominal::at_rest(mean.x, mean.y, mean.z);
    let C: Matrix3<f64> = a.attitude().to_rotation_matrix().into_inner();
    let imu = at_antenna.displaced(&-(C * cfg.lever));
    let start = Nominal {
        q: a.attitude(),
        ..Nominal::at_rest(imu.x, imu.y, imu.z)
    };
    let position_std = cfg.gnss_position_std.max() / (fixes.len() as f64).sqrt();
    let P0 = a.initial_covariance(position_std, 0.1, cfg.noise.gyro_bias.sigma());
    let mut dr = Ins::with_covariance(start, P0, cfg.noise, Switches::ALL)?;
    let mut fusion = Ins::with_covariance(start, P0, cfg.noise, Switches::ALL)?;

    let origin = data[0].truth;
    let offset = |n: &Nominal| origin.ned_offset_of(&Vector3::new(n.lat, n.lon, n.h));
    let mut out = Run {
        truth: Vec::new(),
        dr: Vec::new(),
        fusion: Vec::new(),
        gnss: Vec::new(),
        scores: Vec::new(),
    };
    let bar = crate::progress::bar((data.len() - span) as u64, "tunnel demo");
    for (k, e) in data[..data.len() - 1].iter().enumerate().skip(span) {
        let scored = k % per_second == 0;
        let fusion_prior = horizontal(&fusion, &e.truth);
        if let Some(fix) = &e.gnss {
            fusion.update_position(&fix.lla, &fix.position_covariance(), &cfg.lever, None)?;
            fusion.update_velocity(&fix.velocity, &fix.velocity_covariance(), &cfg.lever, None)?;
        }
        if scored {
            let f = fusion.error_against(&e.truth);
            let p = fusion.covariance();
            let antenna = true_antenna(&e.truth, &cfg.lever);
            let gnss = e.gnss.map(|fix| {
                let d = Nominal::at_rest(antenna.x, antenna.y, antenna.z).ned_offset_of(&fix.lla);
                d.x.hypot(d.y)
            });
            out.scores.push(Score {
                t: e.t,
                dr: horizontal(&dr, &e.truth),
                gnss,
                fusion: horizontal(&fusion, &e.truth),
                fusion_prior,
                fusion_ne: [f[0], f[1], p[(0, 0)].sqrt(), p[(1, 1)].sqrt()],
            });
            out.gnss
                .push(e.gnss.map(|fix| origin.ned_offset_of(&fix.lla)));
        }
        if k % (per_second / 10).max(1) == 0 {
            out.truth.push(offset(&e.truth));
            out.dr.push(offset(dr.nominal()));
            out.fusion.push(offset(fusion.nominal()));
        }
        dr.predict(&e.f, &e.w, dt)?;
        fusion.predict(&e.f, &e.w, dt)?;
        bar.inc(1);
    }
    bar.finish_and_clear();
    Ok(out)
}

/// RMS and maximum of `v` (`None` if empty).
fn rms_max(v: &[f64]) -> Option<(f64, f64)> {
    if v.is_empty() {
        return None;
    }
    let rms = (v.iter().map(|x| x * x).sum::<f64>() / v.len() as f64).sqrt();
    Some((rms, v.iter().copied().fold(0.0, f64::max)))
}

/// The figures of one method.
struct Row {
    name: &'static str,
    /// RMS and max outside the tunnel, and the number of seconds scored.
    outside: (Option<(f64, f64)>, usize),
    /// RMS and max inside the tunnel, and the seconds with a position.
    inside: (Option<(f64, f64)>, usize),
    /// Error and 3σ as GNSS returns, before it is used.
    end: Option<(f64, f64)>,
}

/// The error table: outside the tunnel, inside it, and at its end.
struct Table {
    rows: Vec<Row>,
    /// Seconds inside the tunnel (scored).
    inside_seconds: usize,
}

impl Table {
    fn new(run: &Run) -> Table {
        // Inside: TUNNEL.0 ≤ t ≤ TUNNEL.1, where at TUNNEL.1 (GNSS is back) the score is the
        // prediction before the returning fix is used: the error on leaving the tunnel.
        let inside = |s: &Score| s.t >= TUNNEL.0 - 1e-9 && s.t <= TUNNEL.1 + 1e-9;
        let is_end = |s: &Score| (s.t - TUNNEL.1).abs() < 1e-9;
        let end = run.scores.iter().find(|s| is_end(s));
        let (ins, outs): (Vec<&Score>, Vec<&Score>) = run.scores.iter().partition(|s| inside(s));
        let inside_seconds = ins.len();
        let stats = |v: Vec<f64>| (rms_max(&v), v.len());
        let dr = Row {
            name: "dead reckoning (IMU only)",
            outside: stats(outs.iter().map(|s| s.dr.0).collect()),
            inside: stats(ins.iter().map(|s| s.dr.0).collect()),
            end: end.map(|s| s.dr),
        };
        let gnss = Row {
            name: "GNSS alone (the fixes)",
            outside: stats(outs.iter().filter_map(|s| s.gnss).collect()),
            inside: stats(
                ins.iter()
                    .filter(|s| !is_end(s))
                    .filter_map(|s| s.gnss)
                    .collect(),
            ),
            end: None,
        };
        let fusion = Row {
            name: "GNSS/INS fusion",
            outside: stats(outs.iter().map(|s| s.fusion.0).collect()),
            inside: stats(ins.iter().map(|s| s.fusion_prior.0).collect()),
            end: end.map(|s| s.fusion_prior),
        };
        Table {
            rows: vec![dr, gnss, fusion],
            inside_seconds,
        }
    }

    fn render(&self) -> String {
        let mut s = String::new();
        let cell = |v: Option<(f64, f64)>| match v {
            Some((a, b)) => format!("{a:>8.2} {b:>8.2}"),
            None => format!("{:>17}", "no position"),
        };
        s.push_str(&format!(
            "Horizontal position error (m)   outside the tunnel   inside the tunnel    leaving the tunnel (t = {:.0} s)\n",
            TUNNEL.1
        ));
        s.push_str(&format!(
            "{:<30} {:>8} {:>8}    {:>8} {:>8}    {:>8} {:>8}\n",
            "method", "RMS", "max", "RMS", "max", "error", "3σ"
        ));
        for r in &self.rows {
            let end = match r.end {
                Some((e, b)) => format!("{e:>8.2} {b:>8.2}"),
                None => format!("{:>17}", "no position"),
            };
            s.push_str(&format!(
                "{:<30} {}    {}    {}\n",
                r.name,
                cell(r.outside.0),
                cell(r.inside.0),
                end
            ));
        }
        let gnss_inside = self
            .rows
            .iter()
            .find(|r| r.name.starts_with("GNSS alone"))
            .map_or(0, |r| r.inside.1);
        s.push_str(&wrap(&format!(
            "(scored once a second: {} s outside, {} s inside from {:.0} s to {:.0} s; GNSS alone \
             had a position in {} of the {} s in the tunnel and is scored only where it has one; \
             “leaving the tunnel” is the error just before the first fix after it is used)\n",
            self.rows[0].outside.1,
            self.inside_seconds,
            TUNNEL.0,
            TUNNEL.1,
            gnss_inside,
            (TUNNEL.1 - TUNNEL.0).round()
        )));
        s
    }
}

/// The plot: the paths, the horizontal errors, and the fusion's N/E errors with ±3σ, the
/// tunnel shaded.
fn panels(run: &Run) -> Vec<Panel> {
    let ne = |v: &[Vector3<f64>]| v.iter().map(|p| (p.y, p.x)).collect::<Vec<_>>();
    let gap = (f64::NAN, f64::NAN);
    let gnss_path = run
        .gnss
        .iter()
        .map(|p| p.map_or(gap, |p| (p.y, p.x)))
        .collect();
    let series = |f: &dyn Fn(&Score) -> f64| -> Vec<(f64, f64)> {
        run.scores.iter().map(|s| (s.t, f(s))).collect()
    };
    let tunnel = vec![TUNNEL];
    let mut paths = Panel::new(
        "Paths (the car drives figures of eight)",
        "east (m)",
        "north (m)",
        vec![
            // In the colours of the error panel (by position), the truth last, on top.
            Series::line("dead reckoning", ne(&run.dr)),
            Series::line("GNSS fixes", gnss_path),
            Series::line("fusion", ne(&run.fusion)),
            Series::line("truth", ne(&run.truth)),
        ],
    );
    paths.equal_axes = true;
    vec![
        paths,
        Panel::new(
            "Horizontal position error",
            "time (s)",
            "error (m)",
            vec![
                Series::line("dead reckoning", series(&|s| s.dr.0)),
                Series::line("GNSS alone", series(&|s| s.gnss.unwrap_or(f64::NAN))),
                Series::line("fusion", series(&|s| s.fusion.0)),
            ],
        )
        .with_shading("tunnel (no GNSS)", tunnel.clone()),
        Panel::new(
            "Fusion: north and east error with ±3σ",
            "time (s)",
            "error (m)",
            vec![
                Series::line("north error", series(&|s| s.fusion_ne[0])),
                Series::line("east error", series(&|s| s.fusion_ne[1])),
                Series::plus_minus("±3σ north", series(&|s| 3.0 * s.fusion_ne[2])),
                Series::plus_minus("±3σ east", series(&|s| 3.0 * s.fusion_ne[3])),
            ],
        )
        .with_shading("tunnel (no GNSS)", tunnel),
    ]
}
