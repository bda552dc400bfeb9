//! Listings of the chapter "Sensor errors and sensor grades" (`book/src/sensors-errors.md`).

use std::f64::consts::PI;
use std::fmt::Write;

use estimator_core::nalgebra::{Matrix3, Vector3};
use estimator_core::noise::{AngleRandomWalk, VelocityRandomWalk};
use estimator_models::strapdown::error_state::gravity;
use estimator_models::strapdown::{mechanise, radii, ImuNoise, Nominal, Switches};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use super::shared::{gauss, DEG, HOUR};
use crate::figure::{dashed, panel, series, svg, with_headroom};

// ANCHOR: sensors_error_model
/// The course's error model of an accelerometer (or gyro) triad: the reading is the true value
/// through the combined scale-factor and cross-coupling matrix, plus the bias, plus white noise,
/// f_m = (I + M) f + b + ε. The diagonal of M holds the scale-factor errors, its off-diagonal
/// entries the cross-coupling (non-orthogonal or misaligned axes).
pub fn imu_reading(
    truth: &Vector3<f64>,
    M: &Matrix3<f64>,
    bias: &Vector3<f64>,
    noise: &Vector3<f64>,
) -> Vector3<f64> {
    (Matrix3::identity() + M) * truth + bias + noise
}
// ANCHOR_END: sensors_error_model

/// The cross-coupling case of the notes, worked: a triad whose z axis leans 0.05° towards x
/// (89.95° between them) at rest, level, and what biases or tilts the notes' reading
/// (0.012, 0.053, 9.83) m/s² would stand for.
pub fn cross_coupling_demo() -> String {
    let g = estimator_core::noise::STANDARD_GRAVITY;
    let up = Vector3::new(0.0, 0.0, g);
    let lean = 0.05 * DEG;
    // The x axis is 89.95° from z: it picks up sin(0.05°) of what z sees.
    let mut M = Matrix3::zeros();
    M[(0, 2)] = lean.sin();
    let f = imu_reading(&up, &M, &Vector3::zeros(), &Vector3::zeros());
    let mut s = format!(
        "A level triad at rest (z up, reading +g = {g:.5} m/s²) whose x axis is 89.95° from z:\n\
         \x20 reads f = ({:.5}, {:.5}, {:.5}) m/s²:\n\
         \x20 sin(0.05°) g = {:.5} m/s² on x, {:.2} mg.\n",
        f.x,
        f.y,
        f.z,
        lean.sin() * g,
        lean.sin() * 1e3
    );
    let r: Vector3<f64> = Vector3::new(0.012, 0.053, 9.83);
    let _ = writeln!(
        s,
        "The notes' reading ({:.3}, {:.3}, {:.3}) m/s², |f| = {:.4} m/s², is, at rest,\n\
         any mix of:",
        r.x,
        r.y,
        r.z,
        r.norm()
    );
    let _ = writeln!(
        s,
        "  a tilt (pitch {:.3}°, roll {:.3}°), axes leaning by that much,\n  \
         or biases of {:.2} and {:.2} mg:",
        (r.x / r.norm()).asin() / DEG,
        (r.y / r.z).atan() / DEG,
        r.x / g * 1e3,
        r.y / g * 1e3
    );
    s.push_str("  one reading at rest cannot tell them apart.\n");
    s
}

/// Turn-on bias and in-run instability: for three switch-ons of the same tactical accelerometer,
/// the bias at a few times of the run. The turn-on bias is drawn once per switch-on (σ 1 mg);
/// the in-run part wanders as the tactical preset's Gauss–Markov process (σ 100 µg, τ = 1 h).
pub fn bias_turn_on_table(seed: u64) -> String {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let g0 = estimator_core::noise::STANDARD_GRAVITY;
    let turn_on_sigma = 1e-3 * g0;
    let gm = ImuNoise::tactical().accel_bias;
    let dt = 60.0;
    let step = gm.discretise(dt).expect("a valid step");
    let times = [0.0, 600.0, 1800.0, 3600.0];
    let mut s = String::from(
        "Accelerometer bias (mg) of three switch-ons: turn-on part (σ 1 mg) + in-run\n\
         Gauss–Markov part (σ 0.1 mg, τ = 1 h), at t = 0, 10, 30, 60 min.\n\n",
    );
    for run in 1..=3 {
        let fixed = turn_on_sigma * gauss(&mut rng);
        let mut b = gm.sigma() * gauss(&mut rng);
        let mut at = Vec::new();
        for k in 0..=60 {
            if times.contains(&(k as f64 * dt)) {
                at.push((fixed + b) / g0 * 1e3);
            }
            b = step.phi * b + step.variance.sqrt() * gauss(&mut rng);
        }
        let _ = writeln!(
            s,
            "switch-on {run}: {}",
            at.iter()
                .map(|b| format!("{b:>7.3}"))
                .collect::<Vec<_>>()
                .join("  ")
        );
    }
    s
}

/// One error of the IMU, switched on alone in [`free_inertial`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ErrorSource {
    /// A constant bias (m/s²) on the forward (north) accelerometer.
    AccelBias(f64),
    /// A constant bias (rad/s) on the right (east) gyro: a pitch drift.
    GyroBias(f64),
    /// White accelerometer noise on all three axes of this velocity random walk.
    Vrw(VelocityRandomWalk),
    /// White gyro noise on all three axes of this angle random walk.
    Arw(AngleRandomWalk),
}

/// The switches of the free-inertial runs: a non-rotating Earth (no Earth rate; the IMU does not
/// read one either) but with the transport rate, whose feedback is the Schuler loop.
pub const NON_ROTATING: Switches = Switches {
    earth: false,
    transport: true,
    coriolis: true,
};

/// The latitude of the free-inertial runs (rad): 45°.
pub const FREE_LAT: f64 = 45.0 * DEG;

// ANCHOR: sensors_free_inertial
/// The horizontal errors of a free-inertial run at one instant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FreeError {
    /// Time (s).
    pub t: f64,
    /// North and east position errors (m).
    pub position: [f64; 2],
    /// North and east velocity errors (m/s).
    pub velocity: [f64; 2],
}

/// A free-inertial run: an IMU at rest, level and heading north at 45° latitude, its true readings
/// f = (0, 0, −γ), ω = 0 corrupted by `source` alone, integrated by the strapdown mechanisation
/// every `dt` for `duration` seconds. The vertical channel is held at the true height and zero
/// vertical speed (as a barometer would), so that its instability does not blur the horizontal
/// picture. Returns the horizontal errors after every step.
pub fn free_inertial(
    source: ErrorSource,
    duration: f64,
    dt: f64,
    rng: &mut ChaCha8Rng,
) -> Vec<FreeError> {
    let start = Nominal::at_rest(FREE_LAT, 0.0, 0.0);
    let f_true = Vector3::new(0.0, 0.0, -gravity(start.lat, start.h));
    let w_true = Vector3::zeros();
    let white = |rng: &mut ChaCha8Rng, s: f64| Vector3::from_fn(|_, _| s * gauss(rng));
    let mut n = start;
    let mut out = Vec::new();
    let steps = (duration / dt).round() as usize;
    for k in 1..=steps {
        let (f, w) = match source {
            ErrorSource::AccelBias(b) => (f_true + Vector3::new(b, 0.0, 0.0), w_true),
            ErrorSource::GyroBias(b) => (f_true, w_true + Vector3::new(0.0, b, 0.0)),
            ErrorSource::Vrw(vrw) => {
                let s = vrw.sample_variance(dt).expect("dt > 0").sqrt();
                (f_true + white(rng, s), w_true)
            }
            ErrorSource::Arw(arw) => {
                let s = arw.sample_variance(dt).expect("dt > 0").sqrt();
                (f_true, w_true + white(rng, s))
            }
        };
        n = mechanise(&n, &f, &w, dt, NON_ROTATING);
        n.h = start.h;
        n.v.z = 0.0;
        let e = start.ned_offset_of(&Vector3::new(n.lat, n.lon, n.h));
        out.push(FreeError {
            t: k as f64 * dt,
            position: [e.x, e.y],
            velocity: [n.v.x, n.v.y],
        });
    }
    out
}
// ANCHOR_END: sensors_free_inertial

// ANCHOR: sensors_error_closed_forms
/// Closed forms of the horizontal position error of a free-inertial IMU at rest, each from one
/// error source: the short-time (open-loop) forms the course uses, and the forms with the
/// Schuler feedback, ω_s = √(g/R) (period 2π/ω_s ≈ 84 min).
pub mod error_closed {
    /// Accelerometer bias b, short time: ½ b t².
    pub fn accel_bias(b: f64, t: f64) -> f64 {
        0.5 * b * t * t
    }

    /// Accelerometer bias b with the Schuler loop: (b/ω_s²)(1 − cos ω_s t), bounded by 2b/ω_s².
    pub fn accel_bias_schuler(b: f64, t: f64, ws: f64) -> f64 {
        b / (ws * ws) * (1.0 - (ws * t).cos())
    }

    /// Gyro bias b (rad/s) about a horizontal axis, short time: the tilt b t leaks g b t into
    /// the horizontal acceleration, so g b t³/6.
    pub fn gyro_bias(b: f64, t: f64, g: f64) -> f64 {
        g * b * t.powi(3) / 6.0
    }

    /// Gyro bias b with the Schuler loop: R b (t − sin(ω_s t)/ω_s), R = g/ω_s²: the tilt stays
    /// bounded but the velocity error settles at about R b, so the position drifts linearly.
    pub fn gyro_bias_schuler(b: f64, t: f64, ws: f64, g: f64) -> f64 {
        g / (ws * ws) * b * (t - (ws * t).sin() / ws)
    }

    /// Velocity random walk N (m/s/√s): σ of the velocity error N √t.
    pub fn vrw_velocity(n: f64, t: f64) -> f64 {
        n * t.sqrt()
    }

    /// Velocity random walk N, short time: σ of the position error N t^{3/2}/√3.
    pub fn vrw(n: f64, t: f64) -> f64 {
        n * t.powf(1.5) / 3f64.sqrt()
    }

    /// Velocity random walk N with the Schuler loop: σ² = (N²/ω_s²)(t/2 − sin(2ω_s t)/(4ω_s)).
    pub fn vrw_schuler(n: f64, t: f64, ws: f64) -> f64 {
        (n * n / (ws * ws) * (t / 2.0 - (2.0 * ws * t).sin() / (4.0 * ws))).sqrt()
    }

    /// Angle random walk N (rad/√s): σ of the tilt N √t.
    pub fn arw_angle(n: f64, t: f64) -> f64 {
        n * t.sqrt()
    }

    /// Angle random walk N, short time: σ of the position error g N t^{5/2}/√20.
    pub fn arw(n: f64, t: f64, g: f64) -> f64 {
        g * n * t.powf(2.5) / 20f64.sqrt()
    }

    /// Angle random walk N with the Schuler loop:
    /// σ² = N² R² (3t/2 − 2 sin(ω_s t)/ω_s + sin(2ω_s t)/(4ω_s)), R = g/ω_s².
    pub fn arw_schuler(n: f64, t: f64, ws: f64, g: f64) -> f64 {
        let r = g / (ws * ws);
        let w = ws * t;
        n * r * (1.5 * t - 2.0 * w.sin() / ws + (2.0 * w).sin() / (4.0 * ws)).sqrt()
    }
}
// ANCHOR_END: sensors_error_closed_forms

/// The Schuler frequencies (rad/s) of the north and east channels at the free-inertial start:
/// √(γ/R_M) and √(γ/R_N).
pub fn schuler_frequencies() -> (f64, f64) {
    let g = gravity(FREE_LAT, 0.0);
    let (rm, rn) = radii(FREE_LAT);
    ((g / rm).sqrt(), (g / rn).sqrt())
}

/// The times (s) at which the error-growth table prints.
pub const ERROR_TIMES: [f64; 6] = [60.0, 300.0, 600.0, 1200.0, 1800.0, 3600.0];

/// The Monte Carlo runs of the random walks in the error-growth simulation.
pub const ERROR_RUNS: usize = 300;

/// The step of the deterministic free-inertial runs (s).
pub const FREE_DT: f64 = 1.0;

/// The steps of the Monte Carlo free-inertial runs (s): 1 s over the first [`MC_SHORT`] seconds,
/// 5 s over the hour. A random walk's variance does not depend on the step (each sample's
/// variance is N²/dt), but the mechanisation's Euler step lags the tilt by one step, which costs
/// a few dt/t of the position error: 5 s is fine from 10 minutes on, not at 1 minute.
pub const MC_DT: [f64; 2] = [1.0, 5.0];

/// The length of the short Monte Carlo runs (s).
pub const MC_SHORT: f64 = 300.0;

/// The position-error growth of the tactical IMU's four error sources over an hour: for each,
/// every 30 s, the simulated error (the RMS over [`ERROR_RUNS`] runs and both horizontal axes for
/// the random walks), the Schuler closed form and the short-time form.
#[derive(Debug, Clone, PartialEq)]
pub struct ErrorGrowth {
    /// The times (s), every 30 s from 30 s.
    pub t: Vec<f64>,
    /// Accelerometer bias: (simulated north error, Schuler form, short-time form).
    pub accel_bias: Vec<[f64; 3]>,
    /// Gyro bias: (simulated north error, sign turned, Schuler form, short-time form).
    pub gyro_bias: Vec<[f64; 3]>,
    /// VRW: (Monte Carlo RMS, Schuler σ, short-time σ).
    pub vrw: Vec<[f64; 3]>,
    /// ARW: (Monte Carlo RMS, Schuler σ, short-time σ).
    pub arw: Vec<[f64; 3]>,
    /// VRW: the Monte Carlo RMS of the horizontal velocity error and N √t, every 30 s up to
    /// [`MC_SHORT`].
    pub vrw_velocity: Vec<[f64; 2]>,
    /// The number of Monte Carlo runs.
    pub runs: usize,
}

/// The tactical preset's figures as error sources: accelerometer bias 100 µg, gyro bias 2 °/h,
/// VRW 0.05 m/s/√h, ARW 0.1 °/√h.
pub fn tactical_sources() -> [ErrorSource; 4] {
    let t = ImuNoise::tactical();
    [
        ErrorSource::AccelBias(t.accel_bias.sigma()),
        ErrorSource::GyroBias(t.gyro_bias.sigma()),
        ErrorSource::Vrw(t.vrw),
        ErrorSource::Arw(t.arw),
    ]
}

/// The samples of a run every 30 s.
fn every_30_s(run: Vec<FreeError>, dt: f64) -> Vec<FreeError> {
    let every = (30.0 / dt).round() as usize;
    run.into_iter().skip(every - 1).step_by(every).collect()
}

/// Runs the error-growth simulation of [`ErrorGrowth`] for `duration` seconds with `runs`
/// Monte Carlo runs, seeded by `seed`.
pub fn error_growth(duration: f64, runs: usize, seed: u64) -> ErrorGrowth {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let t = ImuNoise::tactical();
    let (b_a, b_g) = (t.accel_bias.sigma(), t.gyro_bias.sigma());
    let (n_v, n_a) = (t.vrw.coefficient(), t.arw.coefficient());
    let (ws_n, ws_e) = schuler_frequencies();
    let g = gravity(FREE_LAT, 0.0);
    let a = every_30_s(
        free_inertial(ErrorSource::AccelBias(b_a), duration, FREE_DT, &mut rng),
        FREE_DT,
    );
    let gy = every_30_s(
        free_inertial(ErrorSource::GyroBias(b_g), duration, FREE_DT, &mut rng),
        FREE_DT,
    );
    let times: Vec<f64> = a.iter().map(|e| e.t).collect();
    let short = times.iter().filter(|&&t| t <= MC_SHORT).count();
    let mut v2 = vec![0.0; times.len()];
    let mut w2 = vec![0.0; times.len()];
    let mut vel2 = vec![0.0; short];
    let sq = |x: [f64; 2]| (x[0] * x[0] + x[1] * x[1]) / 2.0;
    for _ in 0..runs {
        for (src, acc) in [
            (ErrorSource::Vrw(t.vrw), &mut v2),
            (ErrorSource::Arw(t.arw), &mut w2),
        ] {
            let s = every_30_s(free_inertial(src, MC_SHORT, MC_DT[0], &mut rng), MC_DT[0]);
            let l = every_30_s(free_inertial(src, duration, MC_DT[1], &mut rng), MC_DT[1]);
            for (i, e) in s.iter().chain(&l[short..]).enumerate() {
                acc[i] += sq(e.position);
            }
            if matches!(src, ErrorSource::Vrw(_)) {
                for (i, e) in s.iter().enumerate() {
                    vel2[i] += sq(e.velocity);
                }
            }
        }
    }
    let m = runs as f64;
    let two = |f: &dyn Fn(f64) -> f64, t: f64, h: &dyn Fn(f64) -> f64| {
        ((f(t).powi(2) + h(t).powi(2)) / 2.0).sqrt()
    };
    ErrorGrowth {
        accel_bias: a
            .iter()
            .map(|e| {
                [
                    e.position[0],
                    error_closed::accel_bias_schuler(b_a, e.t, ws_n),
                    error_closed::accel_bias(b_a, e.t),
                ]
            })
            .collect(),
        gyro_bias: gy
            .iter()
            .map(|e| {
                [
                    -e.position[0],
                    error_closed::gyro_bias_schuler(b_g, e.t, ws_n, g),
                    error_closed::gyro_bias(b_g, e.t, g),
                ]
            })
            .collect(),
        vrw: times
            .iter()
            .enumerate()
            .map(|(i, &t)| {
                [
                    (v2[i] / m).sqrt(),
                    two(&|t| error_closed::vrw_schuler(n_v, t, ws_n), t, &|t| {
                        error_closed::vrw_schuler(n_v, t, ws_e)
                    }),
                    error_closed::vrw(n_v, t),
                ]
            })
            .collect(),
        arw: times
            .iter()
            .enumerate()
            .map(|(i, &t)| {
                [
                    (w2[i] / m).sqrt(),
                    two(&|t| error_closed::arw_schuler(n_a, t, ws_n, g), t, &|t| {
                        error_closed::arw_schuler(n_a, t, ws_e, g)
                    }),
                    error_closed::arw(n_a, t, g),
                ]
            })
            .collect(),
        vrw_velocity: (0..short)
            .map(|i| {
                [
                    (vel2[i] / m).sqrt(),
                    error_closed::vrw_velocity(n_v, times[i]),
                ]
            })
            .collect(),
        t: times,
        runs,
    }
}

/// The table of [`ErrorGrowth`] at [`ERROR_TIMES`].
pub fn error_growth_table(g: &ErrorGrowth) -> String {
    let mut s = format!(
        "Tactical IMU at rest at 45° N, one error at a time, vertical channel held.\n\
         Horizontal position error (m): simulated / Schuler closed form / short-time form.\n\
         Random walks: RMS over {} runs and both axes (steps of 1 s up to 300 s, then 5 s).\n\n",
        g.runs
    );
    let cell = |v: [f64; 3]| format!("{:>10.2} / {:>10.2} / {:>10.2}", v[0], v[1], v[2]);
    for (block, (h1, h2)) in [
        ("accel bias 100 µg", "gyro bias 2 °/h"),
        ("VRW 0.05 m/s/√h", "ARW 0.1 °/√h"),
    ]
    .into_iter()
    .enumerate()
    {
        if block > 0 {
            s.push('\n');
        }
        let _ = writeln!(s, "{:>6} | {:>36} | {:>36}", "t (s)", h1, h2);
        for &t in &ERROR_TIMES {
            if let Some(i) = g.t.iter().position(|&x| (x - t).abs() < 1e-9) {
                let (a, b) = if block == 0 {
                    (g.accel_bias[i], g.gyro_bias[i])
                } else {
                    (g.vrw[i], g.arw[i])
                };
                let _ = writeln!(s, "{:>6.0} | {:>36} | {:>36}", t, cell(a), cell(b));
            }
        }
    }
    s.push_str(&format!(
        "\nThe √t law of the velocity random walk ({} runs, both axes):\n\
         RMS velocity error / N √t (m/s)\n",
        g.runs
    ));
    for (i, v) in g.vrw_velocity.iter().enumerate() {
        let t = g.t[i];
        if [60.0, 120.0, 300.0].contains(&t) {
            let _ = writeln!(s, "  t = {t:>3.0} s: {:.5} / {:.5}", v[0], v[1]);
        }
    }
    s
}

/// The log–log figure of [`ErrorGrowth`]: each source's simulated error against its Schuler
/// closed form and its short-time form (both dashed), the biases in one panel and the random
/// walks in the other.
pub fn error_growth_figure(g: &ErrorGrowth) -> String {
    let log = |v: &Vec<[f64; 3]>, j: usize| -> Vec<(f64, f64)> {
        g.t.iter()
            .zip(v)
            .map(|(&t, e)| (t.log10(), e[j].abs().max(1e-6).log10()))
            .collect()
    };
    let biases = panel(
        "Biases of the tactical IMU: position error (log10 m against log10 s)",
        "log10 t (s)",
        "log10 error (m)",
        vec![
            series("accel bias 100 µg (simulated)", log(&g.accel_bias, 0)),
            dashed("(b/ω²)(1 - cos ωt)", log(&g.accel_bias, 1)),
            dashed("½ b t²", log(&g.accel_bias, 2)),
            series("gyro bias 2 °/h (simulated)", log(&g.gyro_bias, 0)),
            dashed("R b (t - sin(ωt)/ω)", log(&g.gyro_bias, 1)),
            dashed("g b t³/6", log(&g.gyro_bias, 2)),
        ],
    );
    let walks = panel(
        &format!(
            "Random walks of the tactical IMU: RMS over {} runs (log10 m against log10 s)",
            g.runs
        ),
        "log10 t (s)",
        "log10 RMS error (m)",
        vec![
            series("VRW 0.05 m/s/√h (Monte Carlo)", log(&g.vrw, 0)),
            dashed("σ with Schuler", log(&g.vrw, 1)),
            dashed("N t^1.5/√3", log(&g.vrw, 2)),
            series("ARW 0.1 °/√h (Monte Carlo)", log(&g.arw, 0)),
            dashed("σ with Schuler ", log(&g.arw, 1)),
            dashed("g N t^2.5/√20", log(&g.arw, 2)),
        ],
    );
    svg(&[with_headroom(biases, 0.55), with_headroom(walks, 0.55)])
}

/// The course's one-hour example: the largest accelerometer and gyro biases for which the
/// position error after an hour stays under 1 km, from the short-time forms the notes use and
/// from the Schuler forms, each checked by a free-inertial simulation with that bias.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HourBound {
    /// The budget (m).
    pub budget: f64,
    /// The time (s).
    pub t: f64,
    /// Accelerometer bias bound (m/s²): short-time, Schuler.
    pub accel: [f64; 2],
    /// Gyro bias bound (rad/s): short-time, Schuler.
    pub gyro: [f64; 2],
    /// The simulated error after `t` with each bound (m): accel short-time, accel Schuler,
    /// gyro short-time, gyro Schuler.
    pub simulated: [f64; 4],
}

/// Computes [`HourBound`] for a budget of `budget` metres after `t` seconds.
pub fn hour_bound(budget: f64, t: f64) -> HourBound {
    let (ws, _) = schuler_frequencies();
    let g = gravity(FREE_LAT, 0.0);
    let accel = [
        budget / error_closed::accel_bias(1.0, t),
        budget / error_closed::accel_bias_schuler(1.0, t, ws),
    ];
    let gyro = [
        budget / error_closed::gyro_bias(1.0, t, g),
        budget / error_closed::gyro_bias_schuler(1.0, t, ws, g),
    ];
    let mut rng = ChaCha8Rng::seed_from_u64(0);
    let mut last = |s: ErrorSource| {
        let e = free_inertial(s, t, FREE_DT, &mut rng);
        e.last().map_or(0.0, |l| l.position[0].hypot(l.position[1]))
    };
    let simulated = [
        last(ErrorSource::AccelBias(accel[0])),
        last(ErrorSource::AccelBias(accel[1])),
        last(ErrorSource::GyroBias(gyro[0])),
        last(ErrorSource::GyroBias(gyro[1])),
    ];
    HourBound {
        budget,
        t,
        accel,
        gyro,
        simulated,
    }
}

/// The one-hour example as text: the bounds in the units of a datasheet and the simulated error
/// each bound gives; and the split of the budget between the two.
pub fn hour_bound_table(h: &HourBound) -> String {
    let g0 = estimator_core::noise::STANDARD_GRAVITY;
    let ug = |b: f64| b / g0 * 1e6;
    let dph = |b: f64| b / DEG * HOUR;
    let (ws, _) = schuler_frequencies();
    let mut s = format!(
        "Budget {:.0} m after t = {:.0} s (Schuler period {:.1} min, ω_s t = {:.3} rad).\n\n",
        h.budget,
        h.t,
        2.0 * PI / ws / 60.0,
        ws * h.t
    );
    let _ = writeln!(
        s,
        "{:<44} {:>16} {:>24}",
        "bound from", "bias", "simulated error at t"
    );
    let _ = writeln!(
        s,
        "{:<44} {:>10.2e} m/s² {:>22.1} m",
        "½ b t² < budget (accelerometer alone)", h.accel[0], h.simulated[0]
    );
    let _ = writeln!(s, "{:<44} {:>13.2} µg", "", ug(h.accel[0]));
    let _ = writeln!(
        s,
        "{:<44} {:>10.2e} m/s² {:>22.1} m",
        "(b/ω_s²)(1 - cos ω_s t) < budget", h.accel[1], h.simulated[1]
    );
    let _ = writeln!(s, "{:<44} {:>13.2} µg", "", ug(h.accel[1]));
    let _ = writeln!(
        s,
        "{:<44} {:>10.2e} rad/s {:>21.1} m",
        "g b t³/6 < budget (gyro alone)", h.gyro[0], h.simulated[2]
    );
    let _ = writeln!(s, "{:<44} {:>12.5} °/h", "", dph(h.gyro[0]));
    let _ = writeln!(
        s,
        "{:<44} {:>10.2e} rad/s {:>21.1} m",
        "R b (t - sin(ω_s t)/ω_s) < budget", h.gyro[1], h.simulated[3]
    );
    let _ = writeln!(s, "{:<44} {:>12.5} °/h", "", dph(h.gyro[1]));
    let _ = writeln!(
        s,
        "\nHalf the budget to each (the notes' ½ b_a t² + g b_g t³/6 < 1 km):\n  \
         b_a < {:.2} µg and b_g < {:.5} °/h;",
        ug(h.accel[0] / 2.0),
        dph(h.gyro[0] / 2.0)
    );
    let _ = writeln!(
        s,
        "with the Schuler forms:\n  b_a < {:.2} µg and b_g < {:.5} °/h.",
        ug(h.accel[1] / 2.0),
        dph(h.gyro[1] / 2.0)
    );
    s
}

/// The sensor grades of El-Sheimy and Youssef (2020, Table 1), with the position error after an
/// hour that the Schuler closed forms give for the upper end of each bias range (at 45° N).
pub fn grades_table() -> String {
    let (ws, _) = schuler_frequencies();
    let g = gravity(FREE_LAT, 0.0);
    let g0 = estimator_core::noise::STANDARD_GRAVITY;
    let mut s = String::from(
        "Grades after El-Sheimy & Youssef (2020), Table 1; last two columns: the Schuler closed\n\
         forms after 1 h for the upper end of each bias range, at 45° N.\n\n",
    );
    let _ = writeln!(
        s,
        "{:<11} {:>16} {:>12} {:>12} {:>10} {:>10}",
        "grade", "gyro drift", "accel bias", "quoted error", "gyro: 1 h", "accel: 1 h"
    );
    for (grade, drift, drift_max, bias, bias_max, quoted) in [
        (
            "strategic",
            "0.0001-0.001 °/h",
            0.001,
            "0.1-1 µg",
            1.0,
            "30-100 m/h",
        ),
        (
            "navigation",
            "< 0.01 °/h",
            0.01,
            "< 100 µg",
            100.0,
            "1 nmi/h",
        ),
        (
            "tactical",
            "1-10 °/h",
            10.0,
            "1-5 mg",
            5000.0,
            "10-20 nmi/h",
        ),
        (
            "commercial",
            "0.1 °/s",
            360.0,
            "100-1000 µg",
            1000.0,
            "large",
        ),
    ] {
        let eg = error_closed::gyro_bias_schuler(drift_max * DEG / HOUR, HOUR, ws, g);
        let ea = error_closed::accel_bias_schuler(bias_max * 1e-6 * g0, HOUR, ws);
        let km = |x: f64| {
            if x > 100e3 {
                "> 100 km".to_string()
            } else if x >= 1000.0 {
                format!("{:.1} km", x / 1000.0)
            } else {
                format!("{x:.0} m")
            }
        };
        let _ = writeln!(
            s,
            "{:<11} {:>16} {:>12} {:>12} {:>10} {:>10}",
            grade,
            drift,
            bias,
            quoted,
            km(eg),
            km(ea)
        );
    }
    s
}
