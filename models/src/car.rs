//! The 2D car of the course: position, heading, accelerometer biases and velocity, with ranges to
//! fixed stations, a compass and a gyro.
//!
//! The state is the course's, in its order: x = [x y θ b1 b2 vx vy]ᵀ, with a gyro bias bg
//! appended when the car has a gyro (the course's "F: 7×7 / 8×8"). The 2-axis accelerometer is
//! the control input; its biases are subtracted in the body frame and the result is rotated
//! body → navigation by the heading:
//!
//! ```text
//! [x y]ₖ   = [x y]ₖ₋₁ + vₖ₋₁ Δt
//! vₖ       = vₖ₋₁ + R_b^n(θₖ₋₁) (aₖ₋₁ − bₖ₋₁) Δt        R_b^n(θ) = [cos θ  −sin θ]
//! bₖ       = bₖ₋₁ (+ a slow random walk)                          [sin θ   cos θ]
//! θₖ       = θₖ₋₁ + ε                    (compass case: heading "changes slowly")
//! θₖ       = θₖ₋₁ + (ωₖ₋₁ − bg,ₖ₋₁) Δt   (gyro cases: the heading integrates the rate)
//! dᵢ       = √((xᵢ − x)² + (yᵢ − y)²) + vᵢ,  i = 1…4     θ_compass = θ + v
//! ```
//!
//! θ is measured counter-clockwise from the navigation x axis and the gyro measures the
//! counter-clockwise rate, so θ̇ = ω. The course prints R_b^n = [cos θ  sin θ; −sin θ  cos θ]:
//! that matrix takes navigation coordinates to body ones (it is R_n^b for this θ); used as
//! R_b^n the car would slide sideways when it turns. [`simulate`] checks the convention: its
//! truth, propagated by the model itself, keeps the velocity along the car's heading.
//!
//! When the accelerometer's body frame is mounted at a known angle α to the car frame
//! ([`mounted`]), a_c = R_b^c a_b with R_b^c = R(α), and R_b^n = R_c^n R_b^c = R(θ) R(α): the
//! biases stay in the body frame, vₖ = vₖ₋₁ + R(θ) R(α) (aₖ₋₁ − bₖ₋₁) Δt, while θ and the
//! compass remain the car's heading.
//!
//! # The cases and their matrix sizes
//!
//! | model | state | input u | measurements z | z | H | F | G |
//! |---|---|---|---|---|---|---|---|
//! | [`compass`] (case 1) | x y θ b1 b2 vx vy | a1 a2 | 4 ranges + compass | 5×1 | 5×7 | 7×7 | 7×2 |
//! | [`gyro`] (case 2) | x y θ b1 b2 vx vy bg | a1 a2 ω | 4 ranges | 4×1 | 4×8 | 8×8 | 8×3 |
//! | [`both`] (case 3) | x y θ b1 b2 vx vy bg | a1 a2 ω | 4 ranges + compass | 5×1 | 5×8 | 8×8 | 8×3 |
//! | [`mounted`] | x y θ b1 b2 vx vy | a1 a2 (param α) | 4 ranges + compass | 5×1 | 5×7 | 7×7 | 7×2 |
//!
//! The sizes are those of the generated model, checked here so that this table cannot drift:
//!
//! ```
//! use estimator_core::{Layout, Measurement, Process};
//! use estimator_models::car::{both, compass, gyro, mounted};
//!
//! // (rows, cols) of a symbolic Jacobian.
//! fn size(j: &estimator_core::symbolic::Jacobian) -> (usize, usize) {
//!     (j.rows(), j.cols())
//! }
//! // Case 1: z = [d1 d2 d3 d4 θ]ᵀ.
//! assert_eq!((compass::State::DIM, compass::Input::DIM), (7, 2));
//! assert_eq!(size(compass::Step.symbolic().jacobian("F").unwrap()), (7, 7));
//! assert_eq!(size(compass::Step.symbolic().jacobian("G").unwrap()), (7, 2));
//! assert_eq!(size(compass::RangesAndHeading.symbolic().jacobian("H").unwrap()), (5, 7));
//! assert_eq!(compass::RangesAndHeading.symbolic().outputs.len(), 5);
//! // Case 2: z = [d1 d2 d3 d4]ᵀ; the gyro bias is the 8th state.
//! assert_eq!((gyro::State::DIM, gyro::Input::DIM), (8, 3));
//! assert_eq!(size(gyro::Step.symbolic().jacobian("F").unwrap()), (8, 8));
//! assert_eq!(size(gyro::Step.symbolic().jacobian("G").unwrap()), (8, 3));
//! assert_eq!(size(gyro::Ranges.symbolic().jacobian("H").unwrap()), (4, 8));
//! // Case 3: z = [d1 d2 d3 d4 θ]ᵀ.
//! assert_eq!((both::State::DIM, both::Input::DIM), (8, 3));
//! assert_eq!(size(both::Step.symbolic().jacobian("F").unwrap()), (8, 8));
//! assert_eq!(size(both::Step.symbolic().jacobian("G").unwrap()), (8, 3));
//! assert_eq!(size(both::RangesAndHeading.symbolic().jacobian("H").unwrap()), (5, 8));
//! // Mounted at an angle: the sizes of case 1, α a runtime parameter of the process.
//! assert_eq!(size(mounted::Step.symbolic().jacobian("F").unwrap()), (7, 7));
//! assert_eq!(size(mounted::Step.symbolic().jacobian("G").unwrap()), (7, 2));
//! assert_eq!(mounted::Step.symbolic().params, &["dt", "alpha"]);
//! assert_eq!(size(mounted::RangesAndHeading.symbolic().jacobian("H").unwrap()), (5, 7));
//! ```
//!
//! # Noise
//!
//! The values declared in the models, which [`SimConfig::default`] simulates:
//!
//! - accelerometer white noise σ = 0.05 m/s² per 100 Hz sample (a consumer MEMS part on a car,
//!   vibration included); biases of 0.08 and −0.05 m/s² at the start, a random walk of
//!   10⁻⁴ m/s²/√s (0.8 mm/s² in a minute: nearly constant);
//! - gyro white noise σ = 0.003 rad/s per sample (0.17°/s); bias 0.005 rad/s (0.3°/s) at the
//!   start, a random walk of 10⁻⁵ rad/s/√s;
//! - compass σ = 0.035 rad (2°), a calibrated magnetometer without interference (the course's
//!   assumption);
//! - ranges σ = 0.1 m (UWB ranging);
//! - case 1 heading random walk 0.1 rad/√s: without a gyro the filter does not know the turn
//!   rate (the course's ε, "depends on the driver"). The car of the simulation turns at an RMS
//!   rate of 0.27 rad/s, so its heading changes by 0.027 rad RMS between two compass readings
//!   0.1 s apart, which a random walk of σ √0.1 s matches for σ ≈ 0.085 rad/√s.
//!
//! # Example
//!
//! Case 3 (gyro and compass) on the simulated figure-of-eight: 60 s with the IMU at 100 Hz,
//! ranges and compass at 10 Hz; the filter finds the accelerometer and gyro biases.
//!
//! ```
//! use estimator_core::nalgebra::{SMatrix, SVector};
//! use estimator_core::{Ekf, Process};
//! use estimator_models::car::{both, simulate, SimConfig};
//!
//! let cfg = SimConfig { steps: 6000, ..SimConfig::default() };
//! let data = simulate(&cfg, 7);
//! let first = &data[0];
//! // Start 2 m and 0.05 rad off, the biases unknown.
//! let x0 = both::State {
//!     x: first.truth.x + 2.0,
//!     y: first.truth.y - 2.0,
//!     theta: first.truth.theta + 0.05,
//!     b1: 0.0,
//!     b2: 0.0,
//!     vx: first.truth.vx,
//!     vy: first.truth.vy,
//!     bg: 0.0,
//! };
//! let sd0 = SVector::<f64, 8>::from_column_slice(&[3.0, 3.0, 0.1, 0.2, 0.2, 0.5, 0.5, 0.01]);
//! let mut ekf = Ekf::new(x0.to_vector(), SMatrix::from_diagonal(&sd0.component_mul(&sd0))).unwrap();
//! let noise = both::Step.default_noise();
//! let step = both::StepParams { dt: cfg.dt };
//! let stations = both::RangesAndHeadingParams { stations: cfg.stations };
//! for w in data.windows(2) {
//!     let u = both::Input { a1: w[0].accel[0], a2: w[0].accel[1], w: w[0].gyro }.to_vector();
//!     ekf.predict(&both::Step, &u, &step, &noise).unwrap();
//!     if let (Some(d), Some(c)) = (w[1].ranges, w[1].compass) {
//!         // The compass reads in (−π, π]; θ is declared an angle, so its innovation is
//!         // wrapped and the reading is fused as it comes.
//!         let z = SVector::<f64, 5>::new(d[0], d[1], d[2], d[3], c);
//!         let nu = ekf.update_default(&both::RangesAndHeading, &z, &stations).unwrap();
//!         assert!(nu.nis < 40.0);
//!     }
//! }
//! let x = both::State::from_vector(ekf.state());
//! let truth = &data.last().unwrap().truth;
//! assert!((x.x - truth.x).hypot(x.y - truth.y) < 0.2);
//! assert!((x.theta - truth.theta).abs() < 0.02);
//! assert!((x.b1 - truth.b1).abs() < 0.02 && (x.b2 - truth.b2).abs() < 0.02);
//! assert!((x.bg - truth.bg).abs() < 1e-3);
//! ```
//!
//! Each model function is also a plain Rust function: `compass::step(&x, &u, dt)` is the
//! process as written, which [`simulate`] uses for the truth.
//!
//! # Simulated drives
//!
//! The figure-of-eight ([`Motion::FigureOfEight`], the default) is a car that does not slide:
//! its force is chosen from its turn. Cases 2 and 3 are consistent on it, their heading driven
//! by the gyro. Case 1 and [`mounted`] model the heading as a random walk that the force knows
//! nothing about, which a sliding-free car violates (its lateral force is its heading's
//! change); their consistency is shown on [`Motion::Model`], the heading a random walk and the
//! force an independent function of time, where the car slides a bit — exactly the process the
//! filter assumes, which is what a consistency test needs.

use estimator_core::model;
use estimator_core::nalgebra::{Matrix2, Matrix2x4, Vector2};
use rand::Rng;
use rand::SeedableRng;
use rand_distr::StandardNormal;

// ANCHOR: ekf_car_compass
/// Case 1: ranges to four stations and a compass; the heading is a random walk.
#[model]
pub mod compass {
    use estimator_core::nalgebra::{Matrix2, Matrix2x4, Vector2, Vector4, Vector5};

    /// x = [x y θ b1 b2 vx vy]ᵀ, the course's state vector.
    pub struct State {
        /// East position x (m).
        pub x: f64,
        /// North position y (m).
        pub y: f64,
        /// Heading θ (rad), counter-clockwise from the x axis; a random walk (the car turns).
        #[random_walk(std = 0.1)]
        pub theta: f64,
        /// Bias of accelerometer axis 1 (m/s²), a slow random walk.
        #[random_walk(std = 1e-4)]
        pub b1: f64,
        /// Bias of accelerometer axis 2 (m/s²), a slow random walk.
        #[random_walk(std = 1e-4)]
        pub b2: f64,
        /// East velocity (m/s).
        pub vx: f64,
        /// North velocity (m/s).
        pub vy: f64,
    }

    /// The 2-axis accelerometer, in the body frame: the control input.
    pub struct Input {
        /// Specific force along body axis 1, forward (m/s²).
        #[noise(std = 0.05)]
        pub a1: f64,
        /// Specific force along body axis 2, left (m/s²).
        #[noise(std = 0.05)]
        pub a2: f64,
    }

    // ANCHOR: sensors_car_rotation
    /// R_b^n(θ): body → navigation.
    pub fn rotation(theta: f64) -> Matrix2<f64> {
        Matrix2::new(theta.cos(), -theta.sin(), theta.sin(), theta.cos())
    }
    // ANCHOR_END: sensors_car_rotation

    /// The distance from (x, y) to the station (sx, sy).
    pub fn distance(x: f64, y: f64, sx: f64, sy: f64) -> f64 {
        ((sx - x) * (sx - x) + (sy - y) * (sy - y)).sqrt()
    }

    /// The distances d1…d4 from (x, y) to the stations, column i of `stations` being station i.
    pub fn distances(x: f64, y: f64, stations: &Matrix2x4<f64>) -> Vector4<f64> {
        Vector4::new(
            distance(x, y, stations[(0, 0)], stations[(1, 0)]),
            distance(x, y, stations[(0, 1)], stations[(1, 1)]),
            distance(x, y, stations[(0, 2)], stations[(1, 2)]),
            distance(x, y, stations[(0, 3)], stations[(1, 3)]),
        )
    }

    /// The course's process: position by the velocity, velocity by the rotated, bias-corrected
    /// accelerometer, heading and biases constant but for their random walks.
    #[process]
    pub fn step(x: &State, u: &Input, dt: f64) -> State {
        let a = rotation(x.theta) * Vector2::new(u.a1 - x.b1, u.a2 - x.b2);
        State {
            x: x.x + x.vx * dt,
            y: x.y + x.vy * dt,
            theta: x.theta,
            b1: x.b1,
            b2: x.b2,
            vx: x.vx + a.x * dt,
            vy: x.vy + a.y * dt,
        }
    }

    /// The ranges d1…d4 to the stations, column i of `stations` being station i (σ = 0.1 m).
    #[measurement(std = 0.1)]
    pub fn ranges(x: &State, stations: &Matrix2x4<f64>) -> Vector4<f64> {
        distances(x.x, x.y, stations)
    }

    /// The compass: the heading itself (σ = 0.035 rad, 2°), an angle: the filters wrap its
    /// innovation to (−π, π], so a reading in (−π, π] is fused as it comes.
    #[measurement(std = 0.035, angle)]
    pub fn heading(x: &State) -> f64 {
        x.theta
    }

    /// The course's z = [d1 d2 d3 d4 θ]ᵀ: the four ranges and the compass at once; θ (component
    /// 4) is an angle, its innovation wrapped.
    #[measurement(std = [0.1, 0.1, 0.1, 0.1, 0.035], angle = [4])]
    pub fn ranges_and_heading(x: &State, stations: &Matrix2x4<f64>) -> Vector5<f64> {
        let d = distances(x.x, x.y, stations);
        Vector5::new(d[0], d[1], d[2], d[3], x.theta)
    }
}
// ANCHOR_END: ekf_car_compass

/// Case 2: ranges to four stations and a single-axis gyro; the heading integrates the gyro rate,
/// corrected by the gyro bias bg (the 8th state).
#[model]
pub mod gyro {
    use estimator_core::nalgebra::{Matrix2x4, Vector2, Vector4};

    /// x = [x y θ b1 b2 vx vy bg]ᵀ.
    pub struct State {
        /// East position x (m).
        pub x: f64,
        /// North position y (m).
        pub y: f64,
        /// Heading θ (rad), counter-clockwise from the x axis.
        pub theta: f64,
        /// Bias of accelerometer axis 1 (m/s²), a slow random walk.
        #[random_walk(std = 1e-4)]
        pub b1: f64,
        /// Bias of accelerometer axis 2 (m/s²), a slow random walk.
        #[random_walk(std = 1e-4)]
        pub b2: f64,
        /// East velocity (m/s).
        pub vx: f64,
        /// North velocity (m/s).
        pub vy: f64,
        /// Gyro bias (rad/s), a slow random walk.
        #[random_walk(std = 1e-5)]
        pub bg: f64,
    }

    /// The IMU in the body frame: the 2-axis accelerometer and the single-axis (vertical) gyro.
    pub struct Input {
        /// Specific force along body axis 1, forward (m/s²).
        #[noise(std = 0.05)]
        pub a1: f64,
        /// Specific force along body axis 2, left (m/s²).
        #[noise(std = 0.05)]
        pub a2: f64,
        /// Turn rate about the vertical, counter-clockwise (rad/s).
        #[noise(std = 0.003)]
        pub w: f64,
    }

    /// R(θ) (a rotation by θ) and the distances to the stations, as in [`compass`](super::compass).
    #[helpers]
    pub use super::compass::{distance, distances, rotation};

    // ANCHOR: ekf_car_gyro_step
    /// The course's process with θₖ = θₖ₋₁ + (ω − bg) Δt.
    #[process]
    pub fn step(x: &State, u: &Input, dt: f64) -> State {
        let a = rotation(x.theta) * Vector2::new(u.a1 - x.b1, u.a2 - x.b2);
        State {
            x: x.x + x.vx * dt,
            y: x.y + x.vy * dt,
            theta: x.theta + (u.w - x.bg) * dt,
            b1: x.b1,
            b2: x.b2,
            vx: x.vx + a.x * dt,
            vy: x.vy + a.y * dt,
            bg: x.bg,
        }
    }
    // ANCHOR_END: ekf_car_gyro_step

    /// The ranges d1…d4 to the stations, column i of `stations` being station i (σ = 0.1 m).
    #[measurement(std = 0.1)]
    pub fn ranges(x: &State, stations: &Matrix2x4<f64>) -> Vector4<f64> {
        distances(x.x, x.y, stations)
    }
}

/// Case 3: ranges, gyro and compass.
#[model]
pub mod both {
    use estimator_core::nalgebra::{Matrix2x4, Vector4, Vector5};

    #[helpers]
    use super::gyro::step as gyro_step;
    /// The state x = [x y θ b1 b2 vx vy bg]ᵀ, the IMU input and the process of case 2
    /// ([`gyro`](super::gyro)).
    #[helpers]
    pub use super::gyro::{Input, State};

    /// The distances to the stations, as in [`compass`](super::compass).
    #[helpers]
    pub use super::compass::{distance, distances, rotation};

    /// The process of case 2.
    #[process]
    pub fn step(x: &State, u: &Input, dt: f64) -> State {
        gyro_step(x, u, dt)
    }

    /// The ranges d1…d4 to the stations, column i of `stations` being station i (σ = 0.1 m).
    #[measurement(std = 0.1)]
    pub fn ranges(x: &State, stations: &Matrix2x4<f64>) -> Vector4<f64> {
        distances(x.x, x.y, stations)
    }

    /// The compass: the heading itself (σ = 0.035 rad, 2°), an angle: the filters wrap its
    /// innovation to (−π, π], so a reading in (−π, π] is fused as it comes.
    #[measurement(std = 0.035, angle)]
    pub fn heading(x: &State) -> f64 {
        x.theta
    }

    /// z = [d1 d2 d3 d4 θ]ᵀ: the four ranges and the compass at once, θ an angle.
    #[measurement(std = [0.1, 0.1, 0.1, 0.1, 0.035], angle = [4])]
    pub fn ranges_and_heading(x: &State, stations: &Matrix2x4<f64>) -> Vector5<f64> {
        let d = distances(x.x, x.y, stations);
        Vector5::new(d[0], d[1], d[2], d[3], x.theta)
    }
}

/// Case 1 with the accelerometer's body frame mounted at a known angle α to the car frame
/// (a runtime parameter of the process): R_b^n = R_c^n(θ) R_b^c(α). The compass gives the car's
/// heading θ.
#[model]
pub mod mounted {
    use estimator_core::nalgebra::{Matrix2x4, Vector2, Vector5};

    /// The state x = [x y θ b1 b2 vx vy]ᵀ (θ the heading of the car frame) and the 2-axis
    /// accelerometer input (in its own, body, frame) of case 1 ([`compass`](super::compass)).
    #[helpers]
    pub use super::compass::{Input, State};

    /// R(θ) (a rotation by θ) and the distances to the stations, as in [`compass`](super::compass).
    #[helpers]
    pub use super::compass::{distance, distances, rotation};

    /// Case 1's process with R_b^n = R_c^n(θ) R_b^c(α).
    #[process]
    pub fn step(x: &State, u: &Input, dt: f64, alpha: f64) -> State {
        let a = rotation(x.theta) * rotation(alpha) * Vector2::new(u.a1 - x.b1, u.a2 - x.b2);
        State {
            x: x.x + x.vx * dt,
            y: x.y + x.vy * dt,
            theta: x.theta,
            b1: x.b1,
            b2: x.b2,
            vx: x.vx + a.x * dt,
            vy: x.vy + a.y * dt,
        }
    }

    /// z = [d1 d2 d3 d4 θ]ᵀ: the four ranges and the compass (the car's heading), θ an angle.
    #[measurement(std = [0.1, 0.1, 0.1, 0.1, 0.035], angle = [4])]
    pub fn ranges_and_heading(x: &State, stations: &Matrix2x4<f64>) -> Vector5<f64> {
        let d = distances(x.x, x.y, stations);
        Vector5::new(d[0], d[1], d[2], d[3], x.theta)
    }
}

/// The angle nearest `predicted` that equals `reading` modulo 2π: how a compass reading in
/// (−π, π] is compared with a heading estimate that may have turned past ±π.
///
/// The compass alone (`Heading`, `#[measurement(angle)]`) needs none of it: the filters wrap
/// its innovation. `RangesAndHeading` does: its z holds four ranges and the heading, and the
/// model language marks angles per measurement (or per field of a measurement struct), so the
/// heading is taken nearest the prediction before the update. So does dead reckoning, which
/// has no filter.
///
/// # Example
///
/// ```
/// use approx::assert_relative_eq;
/// use estimator_models::car::heading_near;
/// use std::f64::consts::PI;
///
/// assert_relative_eq!(heading_near(-3.1, 3.1), 2.0 * PI - 3.1);
/// assert_relative_eq!(heading_near(0.2, 0.1), 0.2);
/// assert_relative_eq!(heading_near(0.2, 4.0 * PI), 4.0 * PI + 0.2);
/// ```
pub fn heading_near(reading: f64, predicted: f64) -> f64 {
    let tau = std::f64::consts::TAU;
    reading + tau * ((predicted - reading) / tau).round()
}

/// An angle wrapped to (−π, π]: [`estimator_core::wrap_angle`]. It equals the former formula
/// here, θ − 2π ⌊(θ + π)/2π⌋, bit for bit for |θ| < 64 rad (every heading the simulator
/// makes); beyond, it is exact where that formula lost digits.
#[deprecated(since = "0.1.0", note = "use `estimator_core::wrap_angle`")]
pub fn wrap_angle(angle: f64) -> f64 {
    estimator_core::wrap_angle(angle)
}

/// R(angle) = [cos −sin; sin cos], as in the models.
fn rotation(angle: f64) -> Matrix2<f64> {
    let (s, c) = angle.sin_cos();
    Matrix2::new(c, -s, s, c)
}

/// How the simulated car moves: the source of its true specific force and turn rate.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Motion {
    /// The figure-of-eight of [`SimConfig`]'s `speed`, `speed_swing` and `period`, without
    /// sliding: the force of each step is the one that turns the velocity onto the next
    /// heading. A `heading_walk` is added to the turn rate.
    ///
    /// The force is then a function of the heading's change, so with a heading that the
    /// filter models as a random walk (case 1 and [`mounted`]) the input is correlated with
    /// the process noise, which the models exclude. Measured with the heading walk of case 1
    /// (0.1 rad/√s) on a straight 2 m/s drive: the filter's b₁ is off by 0.0096 m/s², about the
    /// mean along-track force s q/2 = 0.01 m/s² (q = 0.01 rad²/s) that keeps a car with a
    /// wandering heading from sliding, and the ANEES is 55 for 7 states — while the same filter
    /// on [`Motion::Model`] is consistent. (The lateral force s Δθ/Δt enters the EKF's F_vθ,
    /// and the next compass innovation holds the same Δθ: their product does not average out.)
    FigureOfEight,
    /// The models' own process: the heading a random walk of `heading_walk` (zero turn rate
    /// otherwise), the true car-frame specific force a smooth function of time independent of
    /// the heading, aᵢ(t) = `amplitude[i]` cos(2π t / `period[i]`). The car starts at `speed`
    /// along its heading and slides: its velocity is not along its heading. That is no car a
    /// driver would steer, but exactly the process the filters assume, which is what a
    /// consistency test needs.
    Model {
        /// Amplitudes of the two car-frame force components (m/s²).
        amplitude: [f64; 2],
        /// Their periods (s).
        period: [f64; 2],
    },
}

/// Settings of the car simulator.
///
/// With [`Motion::FigureOfEight`] (the default) the car drives a figure-of-eight: its turn
/// rate is ω(t) = ω₀ sin(Ωt) with Ω = 2π/`period` and ω₀ = j₀,₁ Ω (j₀,₁ = 2.4048 the first
/// zero of the Bessel function J₀, which closes the path), its speed
/// s(t) = `speed` + `speed_swing` sin(2Ωt) (also closing). With the defaults it laps a
/// 60 m × 62 m figure every 40 s at 3.5…6.5 m/s, turning at up to 0.38 rad/s with up to
/// 2.5 m/s² of lateral acceleration. [`Motion::Model`] is the models' own process instead.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SimConfig {
    /// Time step of the truth and of the IMU (s).
    pub dt: f64,
    /// Number of steps.
    pub steps: usize,
    /// How the car moves.
    pub motion: Motion,
    /// Mean speed (m/s); 0 with `speed_swing` 0 leaves the car standing. With
    /// [`Motion::Model`], the initial speed.
    pub speed: f64,
    /// Amplitude of the speed variation (m/s).
    pub speed_swing: f64,
    /// Period of one lap of the figure-of-eight (s).
    pub period: f64,
    /// Initial position (m).
    pub start: [f64; 2],
    /// Initial heading (rad).
    pub heading: f64,
    /// A random walk of the heading (rad/√s): white noise of σ/√dt on the turn rate of each
    /// step, which the gyro measures. With [`Motion::Model`] the heading is exactly the random
    /// walk of case 1's model.
    pub heading_walk: f64,
    /// Mounting angle α of the accelerometer's body frame to the car frame (rad).
    pub mounting: f64,
    /// Initial accelerometer biases, in the body frame (m/s²).
    pub accel_bias: [f64; 2],
    /// Random walk of the accelerometer biases (m/s²/√s); the models declare 10⁻⁴, 0 keeps the
    /// biases constant.
    pub accel_bias_walk: f64,
    /// Accelerometer white noise σ per sample (m/s²).
    pub accel_std: f64,
    /// Initial gyro bias (rad/s).
    pub gyro_bias: f64,
    /// Random walk of the gyro bias (rad/s/√s); the models declare 10⁻⁵, 0 keeps it constant.
    pub gyro_bias_walk: f64,
    /// Gyro white noise σ per sample (rad/s).
    pub gyro_std: f64,
    /// Compass noise σ (rad).
    pub compass_std: f64,
    /// Range noise σ (m).
    pub range_std: f64,
    /// The four stations, column i being station i (m).
    pub stations: Matrix2x4<f64>,
    /// Ranges every this many steps.
    pub range_every: usize,
    /// Compass every this many steps.
    pub compass_every: usize,
}

impl Default for SimConfig {
    fn default() -> Self {
        Self {
            dt: 0.01,
            steps: 6000,
            motion: Motion::FigureOfEight,
            speed: 5.0,
            speed_swing: 1.5,
            period: 40.0,
            start: [-6.4, -5.2],
            heading: 0.0,
            heading_walk: 0.0,
            mounting: 0.0,
            accel_bias: [0.08, -0.05],
            accel_bias_walk: 1e-4,
            accel_std: 0.05,
            gyro_bias: 0.005,
            gyro_bias_walk: 1e-5,
            gyro_std: 0.003,
            compass_std: 0.035,
            range_std: 0.1,
            stations: Matrix2x4::new(-40.0, 40.0, 40.0, -40.0, -40.0, -40.0, 40.0, 40.0),
            range_every: 10,
            compass_every: 10,
        }
    }
}

impl SimConfig {
    /// The turn rate ω(t) (rad/s).
    pub fn turn_rate(&self, t: f64) -> f64 {
        let omega = std::f64::consts::TAU / self.period;
        if self.speed == 0.0 && self.speed_swing == 0.0 {
            return 0.0;
        }
        BESSEL_J0_FIRST_ZERO * omega * (omega * t).sin()
    }

    /// The speed s(t) (m/s).
    pub fn speed_at(&self, t: f64) -> f64 {
        let omega = std::f64::consts::TAU / self.period;
        self.speed + self.speed_swing * (2.0 * omega * t).sin()
    }

    /// The initial speed (m/s).
    fn initial_speed(&self) -> f64 {
        match self.motion {
            Motion::FigureOfEight => self.speed_at(0.0),
            Motion::Model { .. } => self.speed,
        }
    }
}

/// The first zero of the Bessel function J₀.
const BESSEL_J0_FIRST_ZERO: f64 = 2.404_825_557_695_773;

/// The true kinematic state of the car.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Truth {
    /// East position (m).
    pub x: f64,
    /// North position (m).
    pub y: f64,
    /// Heading of the car (rad), continuous (not wrapped).
    pub theta: f64,
    /// East velocity (m/s).
    pub vx: f64,
    /// North velocity (m/s).
    pub vy: f64,
    /// Accelerometer bias, axis 1 (m/s²).
    pub b1: f64,
    /// Accelerometer bias, axis 2 (m/s²).
    pub b2: f64,
    /// Gyro bias (rad/s).
    pub bg: f64,
}

/// One simulated instant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sample {
    /// Time (s).
    pub t: f64,
    /// The truth at t.
    pub truth: Truth,
    /// The true specific force in the car frame over [t, t + dt] (m/s²).
    pub accel_car: [f64; 2],
    /// The true turn rate over [t, t + dt] (rad/s).
    pub turn_rate: f64,
    /// Accelerometer reading over [t, t + dt]: R(α)ᵀ a_car + bias + noise, body frame (m/s²).
    pub accel: [f64; 2],
    /// Gyro reading over [t, t + dt]: ω + bias + noise (rad/s).
    pub gyro: f64,
    /// Compass reading at t, wrapped to (−π, π], when it has one.
    pub compass: Option<f64>,
    /// Ranges to the four stations at t, when they have a reading.
    pub ranges: Option<[f64; 4]>,
}

impl Truth {
    /// The state of case 1 (and of the mounted case).
    pub fn compass_state(&self) -> compass::State {
        compass::State {
            x: self.x,
            y: self.y,
            theta: self.theta,
            b1: self.b1,
            b2: self.b2,
            vx: self.vx,
            vy: self.vy,
        }
    }

    /// The state of cases 2 and 3.
    pub fn gyro_state(&self) -> gyro::State {
        gyro::State {
            x: self.x,
            y: self.y,
            theta: self.theta,
            b1: self.b1,
            b2: self.b2,
            vx: self.vx,
            vy: self.vy,
            bg: self.bg,
        }
    }
}

/// Simulate the car.
///
/// With [`Motion::FigureOfEight`] the wanted motion is given by the speed s(t) and the turn
/// rate ω(t) of [`SimConfig`]; the true car-frame specific force of each step is the one that
/// takes the velocity sₖ(cos θₖ, sin θₖ) to sₖ₊₁(cos θₖ₊₁, sin θₖ₊₁) in one step,
/// a = R(θₖ)ᵀ (vₖ₊₁ − vₖ)/Δt. With [`Motion::Model`] the turn rate is the heading walk's white
/// noise alone and the force the given function of time, drawn independently of it.
///
/// Either way the truth is propagated by the gyro model's own process [`gyro::step`] (biases
/// zero, inputs noise-free), with the same Δt, so the filters' process is exact: the heading
/// by θₖ₊₁ = θₖ + ωₖ Δt, the position by vₖ Δt, the velocity by R(θₖ) aₖ Δt. The biases start
/// at the configured values and follow the random walks the models declare (by default, σ √Δt
/// per step); the accelerometer reads R(α)ᵀ a + bias + white noise and the gyro
/// ω + bias + white noise at every step, the compass θ + noise (wrapped) every
/// `compass_every` steps and the ranges every `range_every` steps. Seeded: the same seed gives
/// the same data.
pub fn simulate(cfg: &SimConfig, seed: u64) -> Vec<Sample> {
    let mut rng = rand::rngs::StdRng::seed_from_u64(seed);
    let mut gauss = |sigma: f64| sigma * rng.sample::<f64, _>(StandardNormal);
    let (range_every, compass_every) = (cfg.range_every.max(1), cfg.compass_every.max(1));
    let s0 = cfg.initial_speed();
    let mut x = gyro::State {
        x: cfg.start[0],
        y: cfg.start[1],
        theta: cfg.heading,
        b1: 0.0,
        b2: 0.0,
        vx: s0 * cfg.heading.cos(),
        vy: s0 * cfg.heading.sin(),
        bg: 0.0,
    };
    let mount = rotation(cfg.mounting).transpose();
    let (mut ba, mut bg) = (cfg.accel_bias, cfg.gyro_bias);
    let (walk_a, walk_g) = (
        cfg.accel_bias_walk * cfg.dt.sqrt(),
        cfg.gyro_bias_walk * cfg.dt.sqrt(),
    );
    let mut out = Vec::with_capacity(cfg.steps);
    for k in 0..cfg.steps {
        let t = k as f64 * cfg.dt;
        let walk = gauss(cfg.heading_walk / cfg.dt.sqrt());
        let (a, w) = match cfg.motion {
            Motion::FigureOfEight => {
                let w = cfg.turn_rate(t) + walk;
                // The velocity wanted at the next step, along the next heading.
                let (theta1, s1) = (x.theta + w * cfg.dt, cfg.speed_at(t + cfg.dt));
                let v1 = Vector2::new(s1 * theta1.cos(), s1 * theta1.sin());
                let a = rotation(x.theta).transpose() * (v1 - Vector2::new(x.vx, x.vy)) / cfg.dt;
                (a, w)
            }
            Motion::Model { amplitude, period } => {
                let phase = |i: usize| std::f64::consts::TAU * t / period[i];
                let a = Vector2::new(amplitude[0] * phase(0).cos(), amplitude[1] * phase(1).cos());
                (a, walk)
            }
        };
        let f = mount * a;
        let truth = Truth {
            x: x.x,
            y: x.y,
            theta: x.theta,
            vx: x.vx,
            vy: x.vy,
            b1: ba[0],
            b2: ba[1],
            bg,
        };
        let compass = (k % compass_every == 0)
            .then(|| estimator_core::wrap_angle(x.theta + gauss(cfg.compass_std)));
        let ranges = (k % range_every == 0).then(|| {
            let mut d = [0.0; 4];
            for (i, d) in d.iter_mut().enumerate() {
                let s = cfg.stations.column(i);
                *d = (x.x - s[0]).hypot(x.y - s[1]) + gauss(cfg.range_std);
            }
            d
        });
        out.push(Sample {
            t,
            truth,
            accel_car: [a.x, a.y],
            turn_rate: w,
            accel: [
                f.x + ba[0] + gauss(cfg.accel_std),
                f.y + ba[1] + gauss(cfg.accel_std),
            ],
            gyro: w + bg + gauss(cfg.gyro_std),
            compass,
            ranges,
        });
        let u = gyro::Input {
            a1: a.x,
            a2: a.y,
            w,
        };
        x = gyro::step(&x, &u, cfg.dt);
        ba = [ba[0] + gauss(walk_a), ba[1] + gauss(walk_a)];
        bg += gauss(walk_g);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The truth, propagated by the model's own process, keeps the car's velocity along its
    /// heading (the rotation convention), follows the wanted speed and closes the figure-of-eight
    /// after one lap.
    #[test]
    fn the_car_drives_forward_along_a_closed_figure_of_eight() {
        let cfg = SimConfig {
            steps: 4001,
            ..SimConfig::default()
        };
        let data = simulate(&cfg, 1);
        for s in &data {
            let v = s.truth.vx.hypot(s.truth.vy);
            let along = s.truth.vy.atan2(s.truth.vx);
            assert!(
                estimator_core::wrap_angle(along - s.truth.theta).abs() < 1e-9,
                "t = {}: velocity at {along}, heading {}",
                s.t,
                s.truth.theta
            );
            assert!((v - cfg.speed_at(s.t)).abs() < 1e-9, "t = {}", s.t);
        }
        // One lap of 40 s returns to the start (to the Euler step's accuracy).
        let lap = &data[4000].truth;
        assert!(
            (lap.x - cfg.start[0]).hypot(lap.y - cfg.start[1]) < 0.2,
            "{lap:?}"
        );
        assert!((lap.theta - cfg.heading).abs() < 1e-9);
        // The turn is to the left when ω > 0: the lateral (axis 2) force is positive.
        let s = &data[500];
        assert!(s.turn_rate > 0.0 && s.accel_car[1] > 0.0, "{s:?}");
    }

    /// With [`Motion::Model`] the truth is the models' own process: each step is
    /// [`gyro::step`] of the previous one with the recorded force and turn rate, the force is the
    /// configured function of time whatever the heading does, and the heading increments are
    /// the walk's σ √Δt.
    #[test]
    fn the_model_drive_is_the_models_process() {
        let cfg = SimConfig {
            motion: Motion::Model {
                amplitude: [1.0, 0.5],
                period: [7.0, 11.0],
            },
            speed: 1.0,
            heading_walk: 0.1,
            steps: 20_000,
            ..SimConfig::default()
        };
        let data = simulate(&cfg, 4);
        for w in data.windows(2) {
            let (s, next) = (&w[0], &w[1]);
            let x = gyro::State {
                b1: 0.0,
                b2: 0.0,
                bg: 0.0,
                ..s.truth.gyro_state()
            };
            let u = gyro::Input {
                a1: s.accel_car[0],
                a2: s.accel_car[1],
                w: s.turn_rate,
            };
            let x1 = gyro::step(&x, &u, cfg.dt);
            let e = [
                x1.x - next.truth.x,
                x1.y - next.truth.y,
                x1.theta - next.truth.theta,
            ];
            assert!(e.iter().all(|e| e.abs() < 1e-12), "t = {}: {e:?}", s.t);
            assert!((x1.vx - next.truth.vx).abs() < 1e-12 && (x1.vy - next.truth.vy).abs() < 1e-12);
            let phase = std::f64::consts::TAU * s.t;
            assert!((s.accel_car[0] - (phase / 7.0).cos()).abs() < 1e-12);
            assert!((s.accel_car[1] - 0.5 * (phase / 11.0).cos()).abs() < 1e-12);
        }
        // Heading increments: zero mean, σ = 0.1 √0.01 = 0.01 rad (σ of the estimate 5e-5).
        let n = (data.len() - 1) as f64;
        let d: Vec<f64> = data
            .windows(2)
            .map(|w| w[1].truth.theta - w[0].truth.theta)
            .collect();
        let mean = d.iter().sum::<f64>() / n;
        let sd = (d.iter().map(|d| (d - mean).powi(2)).sum::<f64>() / n).sqrt();
        assert!(mean.abs() < 3e-4 && (sd - 0.01).abs() < 3e-4, "{mean} {sd}");
        // The car slides: its velocity is not along its heading.
        let s = data.last().unwrap();
        let along = s.truth.vy.atan2(s.truth.vx);
        assert!(estimator_core::wrap_angle(along - s.truth.theta).abs() > 1e-3);
    }

    #[test]
    fn sensors_have_their_biases_and_rates() {
        let cfg = SimConfig {
            speed: 0.0,
            speed_swing: 0.0,
            accel_bias_walk: 0.0,
            gyro_bias_walk: 0.0,
            steps: 20_000,
            ..SimConfig::default()
        };
        let data = simulate(&cfg, 3);
        let n = data.len() as f64;
        let mean = |f: &dyn Fn(&Sample) -> f64| data.iter().map(f).sum::<f64>() / n;
        // Standing still: the accelerometer and gyro read their biases (σ/√n ≈ 4e-4, 2e-5).
        assert!((mean(&|s| s.accel[0]) - cfg.accel_bias[0]).abs() < 2e-3);
        assert!((mean(&|s| s.accel[1]) - cfg.accel_bias[1]).abs() < 2e-3);
        assert!((mean(&|s| s.gyro) - cfg.gyro_bias).abs() < 1e-4);
        assert_eq!(data.iter().filter(|s| s.ranges.is_some()).count(), 2000);
        assert_eq!(data.iter().filter(|s| s.compass.is_some()).count(), 2000);
        // The same seed gives the same data.
        assert_eq!(simulate(&cfg, 3), data);
    }

    #[test]
    #[allow(deprecated)] // the deprecated `car::wrap_angle` still works
    fn wrap_angle_is_in_the_half_open_interval() {
        use std::f64::consts::PI;
        assert_eq!(wrap_angle(PI), PI);
        assert_eq!(wrap_angle(-PI), PI);
        assert!((wrap_angle(3.0 * PI / 2.0) + PI / 2.0).abs() < 1e-15);
        assert!((wrap_angle(0.3) - 0.3).abs() < 1e-15);
    }
}
