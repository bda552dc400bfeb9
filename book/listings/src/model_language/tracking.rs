//! Listings of the chapter "Declaring a model" (`book/src/model-language.md`): the rover's
//! simulator, its filter, what the chapter prints and draws, the filter's consistency over many
//! seeds, and the compass.

use std::f64::consts::PI;
use std::fmt::Write;

// ANCHOR: model_language_uses
// The filter, its error, and the traits that the generated `Step`, `Radar` and
// `Compass` implement: their methods (`default_noise`, `value`, …) are found only
// with the traits in scope.
use estimator_core::nalgebra::{Matrix4, Vector1, Vector2, Vector4};
use estimator_core::{Ekf, Error, Measurement, Process};
// ANCHOR_END: model_language_uses

use estimator_core::consistency::{nees, ChiSquareSeries};
use estimator_core::MonteCarlo;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;

use super::model::rover::{self, State};
use crate::figure::{dashed, panel, series, svg};

/// The wrapped angle in (−π, π].
pub fn wrap(angle: f64) -> f64 {
    let a = angle.rem_euclid(2.0 * PI);
    if a > PI {
        a - 2.0 * PI
    } else {
        a
    }
}

/// Settings of the rover simulation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SimConfig {
    /// Step of the odometer and gyro (s).
    pub dt: f64,
    /// Number of steps.
    pub steps: usize,
    /// The radar gives a reading every this many steps.
    pub radar_every: usize,
    /// The radar's position (m).
    pub station: [f64; 2],
    /// The gyro bias at the start (rad/s).
    pub bias0: f64,
    /// The radar's true noise as a multiple of the declared σ (1: the model is right).
    pub radar_noise_scale: f64,
    /// The compass gives a reading every this many steps; 0: no compass.
    pub compass_every: usize,
}

impl Default for SimConfig {
    fn default() -> Self {
        Self {
            dt: 0.1,
            steps: 1800,
            radar_every: 10,
            station: [0.0, 0.0],
            bias0: 0.02,
            radar_noise_scale: 1.0,
            compass_every: 0,
        }
    }
}

/// One simulated instant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sample {
    /// Time (s).
    pub t: f64,
    /// The true state.
    pub truth: rover::State,
    /// The odometer and gyro readings over the step that starts here.
    pub input: rover::Input,
    /// The radar reading (range, bearing), when there is one at this instant.
    pub radar: Option<[f64; 2]>,
    /// The compass reading (heading in (−π, π]), when there is one at this instant.
    pub compass: Option<f64>,
}

/// The robot's true speed (m/s) and turn rate (rad/s) at time `t`: a slow weave.
fn true_motion(t: f64) -> (f64, f64) {
    let v = 1.5 + 0.5 * (2.0 * PI * t / 60.0).sin();
    let omega = 0.12 * (2.0 * PI * t / 45.0).sin() + 0.03;
    (v, omega)
}

// ANCHOR: model_language_simulate
/// Simulate the rover, seeded. The truth follows the model's own `rover::step`,
/// driven by the true speed and by the gyro reading the true rate plus the bias,
/// so that it turns at the true rate; the bias walks as declared; the odometer and
/// gyro readings add white noise of the declared σ, the radar reads the model's
/// own `rover::radar` plus white noise, and so does the compass, if there is one.
pub fn simulate(cfg: &SimConfig, rng: &mut impl Rng) -> Vec<Sample> {
    let mut gauss = |sigma: f64| sigma * rng.sample::<f64, _>(StandardNormal);
    let station = Vector2::from(cfg.station);
    let mut x = rover::State {
        px: 60.0,
        py: -20.0,
        psi: 0.5 * PI,
        bg: cfg.bias0,
    };
    let mut out = Vec::with_capacity(cfg.steps);
    for k in 0..cfg.steps {
        let t = k as f64 * cfg.dt;
        let (v, omega) = true_motion(t);
        // The readings the robot's sensors give: the truth, the bias, white noise.
        let input = rover::Input {
            v: v + gauss(rover::SPEED_STD),
            omega: omega + x.bg + gauss(rover::RATE_STD),
        };
        let radar = k.is_multiple_of(cfg.radar_every.max(1)).then(|| {
            let z = rover::radar(&x, &station);
            let k = cfg.radar_noise_scale;
            [
                z.x + gauss(k * rover::RANGE_STD),
                wrap(z.y + gauss(k * rover::BEARING_STD)),
            ]
        });
        let compass = (cfg.compass_every > 0 && k.is_multiple_of(cfg.compass_every))
            .then(|| wrap(rover::compass(&x) + gauss(rover::COMPASS_STD)));
        out.push(Sample {
            t,
            truth: x,
            input,
            radar,
            compass,
        });
        // The truth: the gyro without noise reads omega + bg, so the robot turns
        // at omega.
        let exact = rover::Input {
            v,
            omega: omega + x.bg,
        };
        x = rover::step(&x, &exact, cfg.dt);
        x.bg += gauss(rover::BIAS_WALK * cfg.dt.sqrt());
    }
    out
}
// ANCHOR_END: model_language_simulate

/// The standard deviations of the initial estimate: 5 m, 5 m, 0.1 rad (6°), 0.03 rad/s.
pub const SIGMA0: [f64; 4] = [5.0, 5.0, 0.1, 0.03];

/// What one filter run records, at each radar instant.
#[derive(Debug, Clone, PartialEq)]
pub struct Record {
    /// Time (s).
    pub t: f64,
    /// The truth.
    pub truth: Vector4<f64>,
    /// The estimate after the radar update.
    pub x: Vector4<f64>,
    /// Its covariance.
    pub P: Matrix4<f64>,
    /// The radar's NIS.
    pub nis: f64,
}

/// The simulated data of one run of `rng` and the error of the filter's initial estimate, drawn
/// from the initial covariance (estimate = truth + this).
pub fn start(cfg: &SimConfig, rng: &mut impl Rng) -> (Vec<Sample>, Vector4<f64>) {
    let data = simulate(cfg, rng);
    let sd0 = Vector4::from(SIGMA0);
    let e0 = Vector4::from_fn(|i, _| sd0[i] * rng.sample::<f64, _>(StandardNormal));
    (data, e0)
}

/// What one filter run gives: a record at every radar instant, and the NIS of every compass
/// update.
#[derive(Debug, Clone, PartialEq)]
pub struct Run {
    /// The estimate at each radar instant, after its update(s).
    pub records: Vec<Record>,
    /// The compass's NIS, one per compass update (empty without a compass).
    pub compass_nis: Vec<f64>,
}

/// Run the rover's EKF on one simulated run of `rng`, starting from an estimate drawn from the
/// initial covariance around the truth (so that its initial error is what P0 says), and record
/// every radar instant. The compass is used if the data has it.
///
/// # Errors
///
/// A filter error (none is expected on this data).
pub fn run(cfg: &SimConfig, rng: &mut impl Rng) -> Result<Vec<Record>, Error> {
    let (data, e0) = start(cfg, rng);
    Ok(filter(cfg, &data, &e0, true)?.records)
}

/// Run the rover's EKF on `data` from the estimate truth + `e0`, with the radar and, if
/// `use_compass`, the compass readings the data holds.
///
/// # Errors
///
/// A filter error (none is expected on this data).
pub fn filter(
    cfg: &SimConfig,
    data: &[Sample],
    e0: &Vector4<f64>,
    use_compass: bool,
) -> Result<Run, Error> {
    let truth0 = data[0].truth.to_vector();
    let sd0 = Vector4::from(SIGMA0);
    // ANCHOR: model_language_filter
    // x̂0 and P0: the initial guess and how wrong it may be.
    let P0 = Matrix4::from_diagonal(&sd0.component_mul(&sd0));
    let mut ekf = Ekf::new(truth0 + e0, P0)?;
    // Q from the declarations: G diag(σv², σω²) Gᵀ + diag(0, 0, 0, σb²) dt.
    let noise = rover::Step.default_noise();
    let step = rover::StepParams { dt: cfg.dt };
    let radar = rover::RadarParams {
        station: Vector2::from(cfg.station),
    };
    // ANCHOR_END: model_language_filter
    let mut records = Vec::new();
    let mut compass_nis = Vec::new();
    // ANCHOR: model_language_loop
    for w in data.windows(2) {
        // Predict with the odometer and the gyro as the input …
        ekf.predict(&rover::Step, &w[0].input.to_vector(), &step, &noise)?;
        // … then correct with each sensor that has a reading at the new instant.
        // The compass reads the heading in (−π, π], the filter's ψ is not wrapped:
        // take the reading nearest the predicted one, so that the innovation is
        // small and not off by whole turns.
        if let Some(heading) = w[1].compass.filter(|_| use_compass) {
            let predicted = rover::Compass.value(ekf.state(), &());
            let z = Vector1::new(predicted.x + wrap(heading - predicted.x));
            let nu = ekf.update_default(&rover::Compass, &z, &())?;
            compass_nis.push(nu.nis);
        }
        if let Some([range, bearing]) = w[1].radar {
            // The bearing is an angle too.
            let predicted = rover::Radar.value(ekf.state(), &radar);
            let z = Vector2::new(range, predicted.y + wrap(bearing - predicted.y));
            let nu = ekf.update_default(&rover::Radar, &z, &radar)?;
            records.push(Record {
                t: w[1].t,
                truth: w[1].truth.to_vector(),
                x: *ekf.state(),
                P: *ekf.covariance(),
                nis: nu.nis,
            });
        }
    }
    // ANCHOR_END: model_language_loop
    Ok(Run {
        records,
        compass_nis,
    })
}

/// The error of an estimate, truth minus estimate, with the heading error wrapped.
fn error(r: &Record) -> Vector4<f64> {
    let mut e = r.truth - r.x;
    e[2] = wrap(e[2]);
    e
}

/// The printed run of the chapter: the declared noise, then every 20 s the errors against the
/// truth with their 3σ bounds, the RMS errors after the first 30 s and the share of radar
/// instants with every error inside its 3σ bound.
///
/// # Errors
///
/// A filter error (none is expected).
pub fn report(cfg: &SimConfig, seed: u64) -> Result<String, Error> {
    let records = run(cfg, &mut ChaCha8Rng::seed_from_u64(seed))?;
    let mut s = String::new();
    let noise = rover::Step.default_noise();
    let r = rover::Radar.default_variance().unwrap_or_default();
    let _ = writeln!(
        s,
        "The rover: {:.0} s, odometer and gyro at {:.0} Hz, radar at {:.0} Hz; seed {seed}.",
        cfg.steps as f64 * cfg.dt,
        1.0 / cfg.dt,
        1.0 / (cfg.dt * cfg.radar_every as f64)
    );
    let _ = writeln!(
        s,
        "Declared noise: input variances {:.2e} (m/s)², {:.2e} (rad/s)²;\n  random-walk \
         intensities ({}) per s; radar R = diag({:.2e} m², {:.2e} rad²).\n",
        noise.input_variance[0],
        noise.input_variance[1],
        noise
            .random_walk
            .iter()
            .map(|&q| if q == 0.0 {
                "0".to_string()
            } else {
                format!("{q:.2e}")
            })
            .collect::<Vec<_>>()
            .join(", "),
        r[0],
        r[1]
    );
    let (data, e0) = start(cfg, &mut ChaCha8Rng::seed_from_u64(seed));
    let _ = writeln!(
        s,
        "True gyro bias at the start {:.3} rad/s. Initial estimate (drawn from P0) off by\n  \
         ({:.2} m, {:.2} m), {:.2}° in heading and {:.4} rad/s in bias.\n",
        data[0].truth.bg,
        e0[0],
        e0[1],
        e0[2].to_degrees(),
        e0[3]
    );
    let _ = writeln!(
        s,
        "{:>6} {:>9} {:>9} {:>11} {:>9} {:>12} {:>11}",
        "t (s)", "pos err", "3σ pos", "ψ err (°)", "3σ ψ (°)", "bg err", "3σ bg"
    );
    let mut sq = [0.0f64; 3];
    let (mut n, mut inside) = (0usize, 0usize);
    for rec in &records {
        let e = error(rec);
        let sd = rec.P.diagonal().map(f64::sqrt);
        let pos = e[0].hypot(e[1]);
        // The 3σ bound of the horizontal error: three times the root of the trace of P's block.
        let pos_sd = (rec.P[(0, 0)] + rec.P[(1, 1)]).sqrt();
        if rec.t >= 30.0 {
            sq[0] += pos * pos;
            sq[1] += e[2] * e[2];
            sq[2] += e[3] * e[3];
            n += 1;
            inside += usize::from((0..4).all(|i| e[i].abs() <= 3.0 * sd[i]));
        }
        let k = (rec.t / cfg.dt).round() as usize;
        if k.is_multiple_of(200) {
            let _ = writeln!(
                s,
                "{:>6.0} {:>9.3} {:>9.3} {:>11.3} {:>9.3} {:>12.5} {:>11.5}",
                rec.t,
                pos,
                3.0 * pos_sd,
                e[2].to_degrees(),
                3.0 * sd[2].to_degrees(),
                e[3],
                3.0 * sd[3]
            );
        }
    }
    // The first radar fixes, which the 20 s table skips.
    let _ = writeln!(
        s,
        "\nThe first radar fixes: position error against its 3σ bound"
    );
    for rec in records.iter().take(3) {
        let e = error(rec);
        let _ = writeln!(
            s,
            "  t = {:.0} s: {:.3} m against {:.3} m",
            rec.t,
            e[0].hypot(e[1]),
            3.0 * (rec.P[(0, 0)] + rec.P[(1, 1)]).sqrt()
        );
    }
    let rms = sq.map(|q| (q / n as f64).sqrt());
    let _ = writeln!(
        s,
        "\nRMS error after the first 30 s: position {:.3} m, heading {:.3}°,\n  gyro bias {:.5} rad/s",
        rms[0],
        rms[1].to_degrees(),
        rms[2]
    );
    let _ = writeln!(
        s,
        "Radar instants with every error inside its 3σ bound: {:.1}% of {n}",
        100.0 * inside as f64 / n as f64
    );
    Ok(s)
}

/// The figure of the run: the true and estimated tracks with the radar, and the position error
/// with its 3σ bound.
///
/// # Errors
///
/// A filter error (none is expected).
pub fn figure(cfg: &SimConfig, seed: u64) -> Result<String, Error> {
    let records = run(cfg, &mut ChaCha8Rng::seed_from_u64(seed))?;
    let track = |f: fn(&Record) -> (f64, f64)| records.iter().map(f).collect::<Vec<_>>();
    let mut map = panel(
        "The rover's track: truth, EKF estimate (one point a second), radar at the origin",
        "east (m)",
        "north (m)",
        vec![
            series("truth", track(|r| (r.truth[0], r.truth[1]))),
            series("estimate", track(|r| (r.x[0], r.x[1]))),
            // A cross 4 m wide at the radar.
            series("radar", {
                let [sx, sy] = cfg.station;
                vec![
                    (sx - 2.0, sy),
                    (sx + 2.0, sy),
                    (sx, sy),
                    (sx, sy + 2.0),
                    (sx, sy - 2.0),
                ]
            }),
        ],
    );
    map.equal_axes = true;
    let errors = panel(
        "Horizontal position error and its 3σ bound",
        "t (s)",
        "m",
        vec![
            series(
                "|error|",
                records
                    .iter()
                    .map(|r| {
                        let e = error(r);
                        (r.t, e[0].hypot(e[1]))
                    })
                    .collect(),
            ),
            dashed(
                "3√(Pxx + Pyy)",
                track(|r| (r.t, 3.0 * (r.P[(0, 0)] + r.P[(1, 1)]).sqrt())),
            ),
        ],
    );
    Ok(svg(&[map, errors]))
}

/// The NEES over Monte Carlo runs, at each radar instant, averaged over the runs.
#[derive(Debug, Clone, PartialEq)]
pub struct NeesCheck {
    /// The averaged NEES, one value per radar instant, with its χ² bounds.
    pub nees: ChiSquareSeries,
    /// The averaged NIS of the radar, one value per radar instant.
    pub nis: ChiSquareSeries,
}

/// Run the filter `runs` times (seeded, on all cores, identical for any thread count) and average
/// its NEES (4 degrees of freedom) and the radar's NIS (2) over the runs at each radar instant.
///
/// # Errors
///
/// A filter error in any run, or a NEES that cannot be computed.
pub fn nees_monte_carlo(cfg: &SimConfig, runs: usize, seed: u64) -> Result<NeesCheck, Error> {
    let mc = MonteCarlo::new(runs, seed)?;
    let per_run = mc
        .run(|_, rng| {
            let records = run(cfg, rng)?;
            let nees: Result<Vec<f64>, Error> = records
                .iter()
                .map(|r| nees(&error(r), &Vector4::zeros(), &r.P))
                .collect();
            let nis: Vec<f64> = records.iter().map(|r| r.nis).collect();
            Ok::<_, Error>((nees?, nis))
        })
        .map_err(|f| f.failures[0].error.clone())?;
    let (nees, nis): (Vec<_>, Vec<_>) = per_run.into_iter().unzip();
    Ok(NeesCheck {
        nees: ChiSquareSeries::monte_carlo(&nees, 4)?,
        nis: ChiSquareSeries::monte_carlo(&nis, 2)?,
    })
}

/// The consistency check as the chapter prints it: the time-averaged NEES and NIS with their 95 %
/// bounds, and the share of instants whose run-averaged value is inside its 95 % bounds.
///
/// # Errors
///
/// As [`nees_monte_carlo`].
pub fn consistency_report(cfg: &SimConfig, runs: usize, seed: u64) -> Result<String, Error> {
    let c = nees_monte_carlo(cfg, runs, seed)?;
    let mut s = String::new();
    let _ = writeln!(
        s,
        "{runs} Monte Carlo runs of {:.0} s (seed {seed}), {} radar instants each.\n",
        cfg.steps as f64 * cfg.dt,
        c.nees.len()
    );
    for (name, series) in [("NEES (4 states)", &c.nees), ("NIS (radar, 2)", &c.nis)] {
        let sum = series.summary(0.95)?;
        let _ = writeln!(
            s,
            "{name}: time average {:.3} (the χ² mean is {});\n    run average inside its 95% \
             bounds [{:.3}, {:.3}] at {:.1}% of the instants",
            sum.time_average,
            series.dof(),
            sum.bounds.lower,
            sum.bounds.upper,
            100.0 * sum.fraction_inside
        );
        // The instants are one a second from t = 1 s: the first 30 are the first 30 s.
        let v = series.values();
        let (early, late) = v.split_at(30.min(v.len()));
        let mean = |x: &[f64]| x.iter().sum::<f64>() / x.len().max(1) as f64;
        let _ = writeln!(
            s,
            "    time average over the first 30 s {:.3}, over the rest {:.3}",
            mean(early),
            mean(late)
        );
    }
    Ok(s)
}

/// The heading with and without the compass, on the same data (`cfg.compass_every` must be
/// nonzero): at every radar instant the 3σ bound of the heading of each filter, and the heading
/// errors.
#[derive(Debug, Clone, PartialEq)]
pub struct CompassCheck {
    /// Time of each radar instant (s).
    pub t: Vec<f64>,
    /// σψ of the radar-only filter (rad).
    pub sd_radar: Vec<f64>,
    /// σψ of the filter with the compass (rad).
    pub sd_compass: Vec<f64>,
    /// The heading errors (truth − estimate, wrapped) of the two filters (rad).
    pub err: Vec<(f64, f64)>,
    /// The compass's NIS at each of its updates.
    pub compass_nis: Vec<f64>,
}

/// Run the radar-only filter and the radar-and-compass filter on the same seeded data.
///
/// # Errors
///
/// A filter error (none is expected).
pub fn compass_check(cfg: &SimConfig, seed: u64) -> Result<CompassCheck, Error> {
    let (data, e0) = start(cfg, &mut ChaCha8Rng::seed_from_u64(seed));
    let without = filter(cfg, &data, &e0, false)?;
    let with = filter(cfg, &data, &e0, true)?;
    let sd = |r: &Record| r.P[(State::PSI, State::PSI)].sqrt();
    Ok(CompassCheck {
        t: with.records.iter().map(|r| r.t).collect(),
        sd_radar: without.records.iter().map(sd).collect(),
        sd_compass: with.records.iter().map(sd).collect(),
        err: without
            .records
            .iter()
            .zip(&with.records)
            .map(|(a, b)| (error(a)[State::PSI], error(b)[State::PSI]))
            .collect(),
        compass_nis: with.compass_nis,
    })
}

/// The comparison as the chapter prints it: every 20 s the heading's 3σ bound and error of the
/// two filters, then the compass's mean NIS and the RMS heading errors after the first 30 s.
///
/// # Errors
///
/// A filter error (none is expected).
pub fn compass_report(cfg: &SimConfig, seed: u64) -> Result<String, Error> {
    let c = compass_check(cfg, seed)?;
    let hz = |every: usize| 1.0 / (cfg.dt * every as f64);
    let mut s = String::new();
    let _ = writeln!(
        s,
        "Odometer and gyro at {:.0} Hz, radar at {:.0} Hz, compass (σ {:.2}°) at {:.0} Hz; seed \
         {seed}.\nThe same data, filtered without and with the compass.\n",
        hz(1),
        hz(cfg.radar_every),
        rover::COMPASS_STD.to_degrees(),
        hz(cfg.compass_every)
    );
    let _ = writeln!(
        s,
        "{:>6} {:>14} {:>14} {:>14} {:>14}",
        "t (s)", "3σ ψ radar (°)", "3σ ψ +comp (°)", "ψ err radar", "ψ err +comp"
    );
    let (mut sq, mut n) = ((0.0f64, 0.0f64), 0usize);
    for (k, &t) in c.t.iter().enumerate() {
        let (a, b) = c.err[k];
        if t >= 30.0 {
            sq.0 += a * a;
            sq.1 += b * b;
            n += 1;
        }
        if ((t / cfg.dt).round() as usize).is_multiple_of(200) {
            let _ = writeln!(
                s,
                "{:>6.0} {:>14.3} {:>14.3} {:>14.3} {:>14.3}",
                t,
                3.0 * c.sd_radar[k].to_degrees(),
                3.0 * c.sd_compass[k].to_degrees(),
                a.to_degrees(),
                b.to_degrees()
            );
        }
    }
    // The compass alone: a heading that walks with the gyro's density N² = σω² · 0.1 s between
    // readings T apart, each of variance R, settles at the scalar Kalman filter's steady state.
    let (q, T, R) = (
        rover::RATE_STD.powi(2) * 0.1,
        cfg.dt * cfg.compass_every as f64,
        rover::COMPASS_STD.powi(2),
    );
    let prior = (q * T + (q * q * T * T + 4.0 * q * T * R).sqrt()) / 2.0;
    let steady = (prior * R / (prior + R)).sqrt();
    let _ = writeln!(
        s,
        "\nSteady state of the compass and gyro alone (scalar Kalman filter): 3σ ψ {:.3}°.",
        3.0 * steady.to_degrees()
    );
    let nis = c.compass_nis.iter().sum::<f64>() / c.compass_nis.len().max(1) as f64;
    let rms = |q: f64| (q / n.max(1) as f64).sqrt().to_degrees();
    let _ = writeln!(
        s,
        "Compass updates: {}, their mean NIS {:.3} (the χ² mean is 1).\nRMS heading error \
         after the first 30 s: {:.3}° radar only, {:.3}° with the compass.",
        c.compass_nis.len(),
        nis,
        rms(sq.0),
        rms(sq.1)
    );
    Ok(s)
}
