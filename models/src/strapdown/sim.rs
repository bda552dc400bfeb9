//! The simulator: a truth trajectory through the mechanisation, a biased noisy IMU, GNSS fixes with outages and a magnetometer.

use super::*;

/// The seed offset of the simulator's magnetometer noise stream (`seed ^ MAG_STREAM`).
pub const MAG_STREAM: u64 = 0x6d61_676e_6574_6f6d; // "magnetom"

/// The motion of the simulated vehicle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Motion {
    /// At rest for the whole run.
    Stationary,
    /// A car: 5 s at rest, 5 s accelerating at 2 m/s² to 10 m/s, then figures of eight
    /// (a left circle and a right circle of 30 s each, about 48 m radius) with a speed that
    /// varies by ±1 m/s.
    FigureOfEight,
    /// At rest in position while pitching up at `rate` (rad/s): through +90°, over the top and
    /// round, to test the attitude near the Euler singularity.
    Tumble {
        /// Pitch rate (rad/s).
        rate: f64,
    },
}

/// Settings of the strapdown simulator.
#[derive(Debug, Clone, PartialEq)]
pub struct SimConfig {
    /// Length of the run (s).
    pub duration: f64,
    /// IMU rate (Hz); also the truth's integration rate.
    pub imu_rate: f64,
    /// GNSS rate (Hz); a whole divisor of the IMU rate.
    pub gnss_rate: f64,
    /// GNSS outages as (start, end) times (s): no fix with start ≤ t < end.
    pub outages: Vec<(f64, f64)>,
    /// Start latitude, longitude (rad) and height (m).
    pub start: Vector3<f64>,
    /// Initial roll, pitch, heading (rad).
    pub attitude: Vector3<f64>,
    /// The motion.
    pub motion: Motion,
    /// Lever arm from the IMU to the GNSS antenna, body frame (m).
    pub lever: Vector3<f64>,
    /// The IMU's noise; the true biases start from their stationary distribution.
    pub noise: ImuNoise,
    /// GNSS position noise σ in N, E, D (m).
    pub gnss_position_std: Vector3<f64>,
    /// GNSS velocity noise σ per axis (m/s).
    pub gnss_velocity_std: f64,
    /// The Earth's magnetic field in NED (µT), taken as constant over the run (see
    /// [`earth_field`]).
    pub mag_field: Vector3<f64>,
    /// Magnetometer rate (Hz); a whole divisor of the IMU rate.
    pub mag_rate: f64,
    /// Magnetometer white noise σ per reading, per axis (µT).
    pub mag_std: f64,
    /// Magnetometer hard-iron bias, body frame (µT), constant.
    pub mag_bias: Vector3<f64>,
}

impl Default for SimConfig {
    fn default() -> Self {
        SimConfig {
            duration: 60.0,
            imu_rate: 100.0,
            gnss_rate: 1.0,
            outages: Vec::new(),
            start: Vector3::new(40.0966f64.to_radians(), (-105.1474f64).to_radians(), 1601.5),
            attitude: Vector3::new(0.02, -0.03, 0.5),
            motion: Motion::FigureOfEight,
            lever: Vector3::new(0.5, -0.2, -1.0),
            noise: ImuNoise::tactical(),
            gnss_position_std: Vector3::new(0.3, 0.3, 0.6),
            gnss_velocity_std: 0.05,
            mag_field: earth_field(
                BOULDER_FIELD.0,
                BOULDER_FIELD.1.to_radians(),
                BOULDER_FIELD.2.to_radians(),
            ),
            mag_rate: 10.0,
            mag_std: 0.1,
            mag_bias: Vector3::zeros(),
        }
    }
}

/// The geomagnetic elements used by [`SimConfig::default`] for its start near Boulder, CO
/// (40.10° N, 105.15° W, 1.6 km): total intensity 52 µT, inclination 66° (down), declination
/// +8° (east). These are rounded figures of the size the World Magnetic Model (NOAA/BGS)
/// gives there for the 2020s (D ≈ 8° E, I ≈ 66°, F ≈ 52 µT), good enough for a simulation;
/// the course notes give no field figures (only ψ_true = ψ_magnetic ± declination). For real
/// data take the elements from the WMM at the place and date.
pub const BOULDER_FIELD: (f64, f64, f64) = (52.0, 66.0, 8.0);

impl SimConfig {
    /// The IMU sampling interval (s).
    pub fn imu_dt(&self) -> f64 {
        1.0 / self.imu_rate
    }

    /// Whether GNSS is out at time `t`.
    pub fn in_outage(&self, t: f64) -> bool {
        self.outages.iter().any(|&(a, b)| a <= t && t < b)
    }

    /// The declination of [`SimConfig::mag_field`] (rad, east positive): atan2(B_E, B_N).
    pub fn declination(&self) -> f64 {
        self.mag_field.y.atan2(self.mag_field.x)
    }

    /// Fails unless the magnetometer settings are usable: a finite positive rate, a finite
    /// nonnegative σ, a finite field and bias.
    fn check_magnetometer(&self) -> Result<()> {
        let bad = |reason| {
            Err(estimator_core::Error::InvalidArgument {
                what: "simulated magnetometer",
                reason,
            })
        };
        if !(self.mag_rate.is_finite() && self.mag_rate > 0.0) {
            return bad("the rate must be finite and positive");
        }
        if !(self.mag_std.is_finite() && self.mag_std >= 0.0) {
            return bad("the noise σ must be finite and nonnegative");
        }
        if !(self.mag_field.iter().chain(self.mag_bias.iter())).all(|v| v.is_finite()) {
            return bad("the field and the bias must be finite");
        }
        Ok(())
    }
}

/// A GNSS fix of the antenna.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Fix {
    /// Latitude, longitude (rad), height (m).
    pub lla: Vector3<f64>,
    /// NED velocity (m/s).
    pub velocity: Vector3<f64>,
    /// Position σ in N, E, D (m).
    pub position_std: Vector3<f64>,
    /// Velocity σ per axis (m/s).
    pub velocity_std: f64,
}

impl Fix {
    /// The position's NED covariance R (m²).
    pub fn position_covariance(&self) -> Matrix3<f64> {
        Matrix3::from_diagonal(&self.position_std.component_mul(&self.position_std))
    }

    /// The velocity's covariance R ((m/s)²).
    pub fn velocity_covariance(&self) -> Matrix3<f64> {
        Matrix3::identity() * self.velocity_std.powi(2)
    }
}

/// One simulated IMU epoch.
#[derive(Debug, Clone, PartialEq)]
pub struct Epoch {
    /// Time (s).
    pub t: f64,
    /// The true state at `t` (with the true biases).
    pub truth: Nominal,
    /// The accelerometer reading over [t, t + dt] (m/s²).
    pub f: Vector3<f64>,
    /// The gyro reading over [t, t + dt] (rad/s).
    pub w: Vector3<f64>,
    /// The GNSS fix at `t`, if there is one.
    pub gnss: Option<Fix>,
    /// The magnetometer reading at `t` (body frame, µT), if there is one.
    pub mag: Option<Vector3<f64>>,
}

/// The desired NED acceleration and body rate relative to NED at `t` for `motion`.
fn motion_at(motion: Motion, t: f64, truth: &Nominal) -> (Vector3<f64>, Vector3<f64>) {
    match motion {
        Motion::Stationary => (Vector3::zeros(), Vector3::zeros()),
        Motion::Tumble { rate } => (Vector3::zeros(), Vector3::new(0.0, rate, 0.0)),
        Motion::FigureOfEight => {
            let heading = truth.q.euler_angles().2;
            let along = Vector3::new(heading.cos(), heading.sin(), 0.0);
            let (accel, r) = if t < 5.0 {
                (0.0, 0.0)
            } else if t < 10.0 {
                (2.0, 0.0)
            } else {
                let tau = t - 10.0;
                let omega = 2.0 * std::f64::consts::PI / 30.0;
                let turn = omega * (5.0 * (std::f64::consts::PI * tau / 30.0).sin()).tanh();
                (0.5 * (2.0 * std::f64::consts::PI * tau / 20.0).cos(), turn)
            };
            let lateral = Vector3::new(-truth.v.y, truth.v.x, 0.0) * r;
            (along * accel + lateral, Vector3::new(0.0, 0.0, r))
        }
    }
}

/// Simulates a run: the truth is integrated by [`mechanise`] itself (full Earth rate, transport
/// rate and Coriolis) from the IMU's true readings, f = Cᵀ(a − γ + (2ω_ie + ω_en) × v) and
/// ω_ib = ω_nb + Cᵀ ω_in for the motion's NED acceleration a and body rate ω_nb. The IMU
/// reads them plus Gauss–Markov biases (drawn from their stationary distribution) and white
/// noise of the datasheet densities; the GNSS gives the antenna's position and velocity plus
/// white noise at its rate, except in the outages; the magnetometer reads the Earth field in
/// the body frame, m = Cᵀ B_n + b_m + white noise, at its rate. Seeded: the same seed gives
/// the same data. The magnetometer's noise comes from a stream of its own (seeded from
/// `seed ^ MAG_STREAM`), so its settings do not change the IMU and GNSS draws of a seed.
///
/// Fails if the IMU rate gives a step the noise models refuse (not finite and positive), or
/// the magnetometer's settings are unusable (rate not finite and positive, σ negative or
/// non-finite, a non-finite field or bias).
pub fn simulate(cfg: &SimConfig, seed: u64) -> estimator_core::Result<Vec<Epoch>> {
    simulate_with(cfg, seed, Vector3::zeros(), true, |t, truth| {
        motion_at(cfg.motion, t, truth)
    })
}

/// The simulation of [`simulate`] from the initial NED velocity `v0`, along the motion
/// `motion(t, truth)` (NED acceleration and body rate relative to NED), with the
/// magnetometer or without it (`mag`; its stream is not drawn from then).
pub(crate) fn simulate_with(
    cfg: &SimConfig,
    seed: u64,
    v0: Vector3<f64>,
    mag: bool,
    mut motion: impl FnMut(f64, &Nominal) -> (Vector3<f64>, Vector3<f64>),
) -> estimator_core::Result<Vec<Epoch>> {
    let mut rng = rand::rngs::StdRng::seed_from_u64(seed);
    let mut gauss3 = move |s: f64| -> Vector3<f64> {
        Vector3::from_fn(|_, _| s * rng.sample::<f64, _>(StandardNormal))
    };
    let mut mag_rng = rand::rngs::StdRng::seed_from_u64(seed ^ MAG_STREAM);
    let mut mag_noise = move |s: f64| -> Vector3<f64> {
        Vector3::from_fn(|_, _| s * mag_rng.sample::<f64, _>(StandardNormal))
    };
    let dt = cfg.imu_dt();
    let steps = (cfg.duration * cfg.imu_rate).round() as usize;
    let every = (cfg.imu_rate / cfg.gnss_rate).round().max(1.0) as usize;
    let noise = &cfg.noise;
    let ga = noise.accel_bias.discretise(dt)?;
    let gg = noise.gyro_bias.discretise(dt)?;
    let (sf, sw) = (
        noise.vrw.sample_variance(dt)?.sqrt(),
        noise.arw.sample_variance(dt)?.sqrt(),
    );
    let mag_every = if mag {
        cfg.check_magnetometer()?;
        (cfg.imu_rate / cfg.mag_rate).round().max(1.0) as usize
    } else {
        0
    };
    let mut truth = Nominal {
        q: UnitQuaternion::from_euler_angles(cfg.attitude.x, cfg.attitude.y, cfg.attitude.z),
        v: v0,
        ..Nominal::at_rest(cfg.start.x, cfg.start.y, cfg.start.z)
    };
    truth.ba = gauss3(noise.accel_bias.sigma());
    truth.bg = gauss3(noise.gyro_bias.sigma());
    let mut out = Vec::with_capacity(steps);
    for k in 0..steps {
        let t = k as f64 * dt;
        let (a, w_nb) = motion(t, &truth);
        let c = truth.rotation();
        let (wie, wen) = truth.rates(Switches::ALL);
        let f_true = c.transpose()
            * (a - Vector3::new(0.0, 0.0, gravity(truth.lat, truth.h))
                + (wie * 2.0 + wen).cross(&truth.v));
        let w_true = w_nb + c.transpose() * (wie + wen);
        let gnss = (k % every == 0 && !cfg.in_outage(t)).then(|| {
            let (lla, v) = truth.antenna(&cfg.lever, &w_true, Switches::ALL);
            let at = Nominal {
                lat: lla.x,
                lon: lla.y,
                h: lla.z,
                ..truth
            };
            let dp = gauss3(1.0).component_mul(&cfg.gnss_position_std);
            Fix {
                lla: at.displaced(&dp),
                velocity: v + gauss3(cfg.gnss_velocity_std),
                position_std: cfg.gnss_position_std,
                velocity_std: cfg.gnss_velocity_std,
            }
        });
        let mag = (mag && k % mag_every == 0)
            .then(|| c.transpose() * cfg.mag_field + cfg.mag_bias + mag_noise(cfg.mag_std));
        out.push(Epoch {
            t,
            truth,
            f: f_true + truth.ba + gauss3(sf),
            w: w_true + truth.bg + gauss3(sw),
            gnss,
            mag,
        });
        let bias_free = Nominal {
            ba: Vector3::zeros(),
            bg: Vector3::zeros(),
            ..truth
        };
        let mut next = mechanise(&bias_free, &f_true, &w_true, dt, Switches::ALL);
        next.ba = truth.ba * ga.phi + gauss3(ga.variance.sqrt());
        next.bg = truth.bg * gg.phi + gauss3(gg.variance.sqrt());
        truth = next;
    }
    Ok(out)
}
