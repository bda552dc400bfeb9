//! The crane of the course: a trolley moving along a rail, a laser measuring its distance to the
//! wall, an accelerometer on the trolley. Four cases, each a model of its own:
//!
//! | model | state | input | measurements |
//! |---|---|---|---|
//! | [`stationary`] | d | – | range |
//! | [`constant_velocity`] | d, v | – | range |
//! | [`crane`] (accelerating) | d, v, b | accelerometer f | range |
//! | [`four_state`] | d, v, a, b | – | range, accelerometer (different rates) |
//!
//! [`simulate`] produces truth and sensor data for all of them; [`accelerating_report`] runs the
//! accelerating crane's filter on it and returns what `cargo run --example crane` prints.
//!
//! # Example
//!
//! The typed filter each model gets:
//!
//! ```
//! use estimator_core::nalgebra::{Matrix1, Matrix3};
//! use estimator_models::crane::crane;
//!
//! let x0 = crane::State { d: 1.0, v: 0.0, b: 0.0 };
//! let mut f = crane::Filter::new(&x0, &Matrix3::identity()).unwrap();
//! f.predict(&crane::Input { f: 0.1 }, 0.1).unwrap();
//! let nu = f.update_range_with(1.002, &Matrix1::new(1e-4)).unwrap();
//! assert!(nu.nis >= 0.0 && f.sigma().d < 0.011);
//! ```
//!
//! The same on the generic filter, with vectors:
//!
//! ```
//! use estimator_core::{Ekf, Process, Measurement, ProcessNoise};
//! use estimator_core::nalgebra::{Matrix3, Vector1, Vector3};
//! use estimator_models::crane::crane;
//!
//! // The accelerating crane with the laser at 1 m, the accelerometer reading 0.1 m/s².
//! let mut ekf = Ekf::new(Vector3::new(1.0, 0.0, 0.0), Matrix3::identity()).unwrap();
//! let u = crane::Input { f: 0.1 }.to_vector();
//! let noise = ProcessNoise { input_variance: Vector1::new(0.01), random_walk: Vector3::new(0.0, 0.0, 1e-6) };
//! ekf.predict(&crane::Step, &u, &crane::StepParams { dt: 0.1 }, &noise).unwrap();
//! let nu = ekf.update(&crane::Range, &Vector1::new(1.002), &(), &Vector1::new(1e-4).into()).unwrap();
//! assert!(nu.nis >= 0.0);
//! // The Jacobians are data too.
//! assert_eq!(crane::Step.symbolic().jacobian("F").unwrap().nonzeros(), 5);
//! ```

use estimator_core::model;
use estimator_core::nalgebra::{Matrix1, Matrix3, Vector1, Vector3};
use estimator_core::{Process, ProcessNoise};
use rand::Rng;
use rand::SeedableRng;
use rand_distr::StandardNormal;

/// Case 1: the crane does not move; the filter averages the laser readings.
// ANCHOR: stationary
#[model]
pub mod stationary {
    /// Distance to the wall (m).
    pub struct State {
        /// Distance (m).
        pub d: f64,
    }

    /// The distance does not change.
    #[process]
    pub fn step(x: &State) -> State {
        State { d: x.d }
    }

    /// The laser distance sensor (σ = 5 cm).
    #[measurement(std = 0.05)]
    pub fn range(x: &State) -> f64 {
        x.d
    }
}
// ANCHOR_END: stationary

/// Case 2: the crane moves at a nearly constant velocity (a random walk on v).
// ANCHOR: constant_velocity
#[model]
pub mod constant_velocity {
    /// Distance and speed.
    pub struct State {
        /// Distance (m).
        pub d: f64,
        /// Speed (m/s), a random walk.
        #[random_walk(std = 0.01)]
        pub v: f64,
    }

    /// d' = d + v dt, v' = v.
    #[process]
    pub fn step(x: &State, dt: f64) -> State {
        State {
            d: x.d + x.v * dt,
            v: x.v,
        }
    }

    /// The laser distance sensor (σ = 5 cm).
    #[measurement(std = 0.05)]
    pub fn range(x: &State) -> f64 {
        x.d
    }
}
// ANCHOR_END: constant_velocity

/// Case 3: the accelerating crane, with the accelerometer as the control input and its bias as a
/// state — the model of the foundation issue, as written there.
#[allow(clippy::module_inception)]
// ANCHOR: accelerating
#[model]
pub mod crane {
    /// Trolley state: distance to the wall, speed, accelerometer bias.
    pub struct State {
        /// Distance to the wall.
        #[unit("m")]
        pub d: f64,
        /// Speed.
        #[unit("m/s")]
        pub v: f64,
        /// Accelerometer bias.
        #[unit("m/s²")]
        pub b: f64,
    }

    /// Accelerometer reading, used as a control input.
    pub struct Input {
        /// Measured acceleration.
        #[unit("m/s²")]
        pub f: f64,
    }

    /// x_k = f(x_{k-1}, u_{k-1}); `dt` is a runtime parameter.
    #[process]
    pub fn step(x: &State, u: &Input, dt: f64) -> State {
        State {
            d: x.d + x.v * dt,
            v: x.v + (u.f - x.b) * dt,
            b: x.b,
        }
    }

    /// The laser distance sensor.
    #[measurement]
    pub fn range(x: &State) -> f64 {
        x.d
    }
}
// ANCHOR_END: accelerating

/// Case 4: distance, velocity, true acceleration and accelerometer bias, with the distance
/// sensor and the accelerometer both as measurements, at different rates.
// ANCHOR: four_state
#[model]
pub mod four_state {
    /// Distance, speed, acceleration, accelerometer bias.
    pub struct State {
        /// Distance (m).
        pub d: f64,
        /// Speed (m/s).
        pub v: f64,
        /// True acceleration (m/s²), a random walk (jerk noise).
        #[random_walk(std = 0.05)]
        pub a: f64,
        /// Accelerometer bias (m/s²), a slow random walk.
        #[random_walk(std = 0.0005)]
        pub b: f64,
    }

    /// Constant acceleration over one step.
    #[process]
    pub fn step(x: &State, dt: f64) -> State {
        State {
            d: x.d + x.v * dt + 0.5 * x.a * dt * dt,
            v: x.v + x.a * dt,
            a: x.a,
            b: x.b,
        }
    }

    /// The laser distance sensor (σ = 5 cm).
    #[measurement(std = 0.05)]
    pub fn range(x: &State) -> f64 {
        x.d
    }

    /// The accelerometer reads the true acceleration plus its bias (σ = 0.02 m/s²).
    #[measurement(std = 0.02)]
    pub fn accelerometer(x: &State) -> f64 {
        x.a + x.b
    }
}
// ANCHOR_END: four_state

/// Settings of the crane simulator.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SimConfig {
    /// Time step of the truth and of the accelerometer (s).
    pub dt: f64,
    /// Number of steps.
    pub steps: usize,
    /// Initial distance (m).
    pub d0: f64,
    /// Initial speed (m/s).
    pub v0: f64,
    /// Amplitude of the sinusoidal acceleration (m/s²); 0 gives constant velocity.
    pub accel_amplitude: f64,
    /// Period of the acceleration (s).
    pub accel_period: f64,
    /// Accelerometer bias (m/s²), constant.
    pub accel_bias: f64,
    /// Accelerometer white noise σ (m/s²).
    pub accel_std: f64,
    /// Laser noise σ (m).
    pub range_std: f64,
    /// The laser gives a reading every this many steps (multi-rate).
    pub range_every: usize,
}

impl Default for SimConfig {
    fn default() -> Self {
        Self {
            dt: 0.01,
            steps: 3000,
            d0: 5.0,
            v0: 0.2,
            accel_amplitude: 0.3,
            accel_period: 8.0,
            accel_bias: 0.05,
            accel_std: 0.02,
            range_std: 0.05,
            range_every: 10,
        }
    }
}

/// One simulated instant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sample {
    /// Time (s).
    pub t: f64,
    /// True distance (m).
    pub d: f64,
    /// True speed (m/s).
    pub v: f64,
    /// True acceleration (m/s²).
    pub a: f64,
    /// Accelerometer reading: a + bias + noise (m/s²).
    pub accel: f64,
    /// Laser reading, when the laser has a sample at this instant.
    pub range: Option<f64>,
}

/// Simulate the crane. The true acceleration is a(t) = A sin(2πt/T); the truth follows the
/// accelerating crane's own process model [`crane::step`] driven by it (the same model the filter
/// uses, so a well-tuned filter is consistent); the accelerometer reads a + bias + white noise at
/// every step, the laser d + white noise every `range_every` steps. Seeded: the same seed gives
/// the same data.
pub fn simulate(cfg: &SimConfig, seed: u64) -> Vec<Sample> {
    let mut rng = rand::rngs::StdRng::seed_from_u64(seed);
    let mut gauss = |sigma: f64| sigma * rng.sample::<f64, _>(StandardNormal);
    let w = 2.0 * std::f64::consts::PI / cfg.accel_period;
    let every = cfg.range_every.max(1);
    let mut x = crane::State {
        d: cfg.d0,
        v: cfg.v0,
        b: 0.0,
    };
    let mut out = Vec::with_capacity(cfg.steps);
    for k in 0..cfg.steps {
        let t = k as f64 * cfg.dt;
        let a = cfg.accel_amplitude * (w * t).sin();
        out.push(Sample {
            t,
            d: x.d,
            v: x.v,
            a,
            accel: a + cfg.accel_bias + gauss(cfg.accel_std),
            range: (k % every == 0).then(|| x.d + gauss(cfg.range_std)),
        });
        x = crane::step(&x, &crane::Input { f: a }, cfg.dt);
    }
    out
}

/// Run the accelerating crane's EKF on [`simulate`]'s data and report, as text, what
/// `cargo run --example crane` prints: the configuration, the process model's symbolic
/// Jacobians, the estimation errors against the truth with their 3σ bounds every 5 s, the RMS
/// errors after the first 5 s and the share of steps inside the 3σ bounds. The filter starts 5 m
/// off, knowing neither the speed nor the bias. Seeded: the same `cfg` and `seed` give the same
/// text (the book includes it for `SimConfig::default()` and seed 42).
///
/// # Errors
///
/// A filter error (a non-finite input, a covariance that stops being positive definite).
///
/// # Example
///
/// ```
/// use estimator_models::crane::{accelerating_report, SimConfig};
///
/// let cfg = SimConfig { steps: 600, ..SimConfig::default() };
/// let text = accelerating_report(&cfg, 7).unwrap();
/// assert!(text.contains("Steps with every error inside its 3σ bound"));
/// assert_eq!(text, accelerating_report(&cfg, 7).unwrap());
/// ```
#[allow(non_snake_case)]
pub fn accelerating_report(cfg: &SimConfig, seed: u64) -> Result<String, estimator_core::Error> {
    use std::fmt::Write;
    // Writing to a String cannot fail; `out!` drops the always-Ok result.
    let mut s = String::new();
    macro_rules! out {
        ($($arg:tt)*) => {{
            let _ = write!(s, $($arg)*);
        }};
    }
    let data = simulate(cfg, seed);
    out!(
        "The accelerating crane: {} s of simulated data, accelerometer at {:.0} Hz (bias {} m/s², σ {} m/s²), laser at {:.0} Hz (σ {} m).\n\n",
        cfg.steps as f64 * cfg.dt,
        1.0 / cfg.dt,
        cfg.accel_bias,
        cfg.accel_std,
        1.0 / (cfg.dt * cfg.range_every as f64),
        cfg.range_std
    );
    out!("{}\n", crane::Step.symbolic());

    // ANCHOR: filter
    // Start 5 m off, not knowing the speed or the bias.
    let mut f = crane::Filter::new(
        &crane::State {
            d: data[0].d + 5.0,
            v: 0.0,
            b: 0.0,
        },
        &Matrix3::from_diagonal(&Vector3::new(25.0, 1.0, 0.1)),
    )?;
    // Q: the accelerometer's white noise enters through G; the bias is a slow random walk.
    f.set_noise(ProcessNoise {
        input_variance: Vector1::new(cfg.accel_std.powi(2)),
        random_walk: Vector3::new(0.0, 0.0, 1e-8),
    });
    // R: the laser's variance.
    let R = Matrix1::new(cfg.range_std.powi(2));
    // ANCHOR_END: filter

    out!(
        "{:>6} {:>10} {:>10} {:>12} {:>10} {:>10} {:>12}\n",
        "t (s)",
        "d err (m)",
        "3σ d (m)",
        "v err (m/s)",
        "3σ v",
        "b err",
        "3σ b"
    );
    let mut sq = [0.0f64; 3];
    let mut n = 0usize;
    let mut inside = 0usize;
    // ANCHOR: loop
    for (k, w) in data.windows(2).enumerate() {
        // Predict with the accelerometer reading as the input u …
        f.predict(&crane::Input { f: w[0].accel }, cfg.dt)?;
        // … and correct with the laser when it has a reading (every 10th step).
        if let Some(z) = w[1].range {
            f.update_range_with(z, &R)?;
        }
        // ANCHOR_END: loop
        let x = f.state();
        let sd = f.sigma().to_vector();
        let e = [x.d - w[1].d, x.v - w[1].v, x.b - cfg.accel_bias];
        if w[1].t >= 5.0 {
            for i in 0..3 {
                sq[i] += e[i] * e[i];
            }
            n += 1;
            inside += usize::from((0..3).all(|i| e[i].abs() <= 3.0 * sd[i]));
        }
        if (k + 1) % 500 == 0 {
            out!(
                "{:>6.1} {:>10.4} {:>10.4} {:>12.5} {:>10.5} {:>10.5} {:>12.5}\n",
                w[1].t,
                e[0],
                3.0 * sd[0],
                e[1],
                3.0 * sd[1],
                e[2],
                3.0 * sd[2]
            );
        }
    }
    let rms: Vec<f64> = sq.iter().map(|q| (q / n as f64).sqrt()).collect();
    out!(
        "\nRMS error after the first 5 s: distance {:.4} m, speed {:.5} m/s, bias {:.5} m/s²\n",
        rms[0],
        rms[1],
        rms[2]
    );
    out!(
        "Steps with every error inside its 3σ bound: {:.1}%\n",
        100.0 * inside as f64 / n as f64
    );
    Ok(s)
}
