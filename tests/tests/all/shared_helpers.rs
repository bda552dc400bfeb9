//! Helpers shared between models with `#[helpers] use`: a model of this crate inlining the
//! strapdown helpers of `estimator-models`, and one inlining helpers of a model in this file.
//! Each is checked against central finite differences of the user's own functions, and against
//! the same model with the helpers copied in (the symbolic forms and the generated values and
//! Jacobians must be identical).
#![allow(non_snake_case)]

use crate::common;

use common::{check_measurement, check_process, rng, uniform};
use estimator_core::nalgebra::{SVector, Vector3};
use estimator_core::{model, Measurement, Process};
use estimator_models::strapdown::radii;

// ANCHOR: shared
/// The nominal NED mechanisation of latitude, height and velocity, written with the strapdown
/// error-state model's helpers (normal gravity, Earth and transport rates, the NED acceleration).
#[model]
pub mod mechanisation {
    use estimator_core::nalgebra::Vector3;

    #[helpers]
    use estimator_models::strapdown::error_state::{
        acceleration, earth_rate, gravity, transport_rate, OMEGA_IE,
    };

    /// The nominal navigation state.
    pub struct State {
        /// Latitude (rad).
        pub lat: f64,
        /// Ellipsoidal height (m).
        pub h: f64,
        /// NED velocity (m/s).
        pub v: Vector3<f64>,
    }

    /// The specific force.
    pub struct Input {
        /// In NED (m/s²).
        #[noise(std = 0.01)]
        pub f: Vector3<f64>,
    }

    /// One Euler step with the radii of curvature `rm`, `rn` held over the step.
    #[process]
    pub fn step(x: &State, u: &Input, dt: f64, rm: f64, rn: f64) -> State {
        let wie = earth_rate(x.lat);
        let wen = transport_rate(x.lat, x.h, &x.v, rm, rn);
        let a = acceleration(&u.f, &wie, &wen, &x.v, gravity(x.lat, x.h), 1.0);
        State {
            lat: x.lat + x.v.x / (rm + x.h) * dt,
            h: x.h - x.v.z * dt,
            v: x.v + a * dt,
        }
    }

    /// What a gravimeter reads at rest: gravity less the centripetal acceleration of the Earth
    /// rate (its vertical part, to first order).
    #[measurement(std = 1e-5)]
    pub fn gravimeter(x: &State, rn: f64) -> f64 {
        gravity(x.lat, x.h) - OMEGA_IE * OMEGA_IE * (rn + x.h) * x.lat.cos() * x.lat.cos()
    }
}
// ANCHOR_END: shared

/// The same model with the helpers and consts copied in from `strapdown::error_state` (the
/// copies are undocumented: they are the originals' word for word).
#[model]
#[allow(missing_docs)]
pub mod mechanisation_copied {
    use estimator_core::nalgebra::Vector3;

    pub const OMEGA_IE: f64 = 7.292115e-5;
    pub const A: f64 = 6378137.0;
    pub const FLAT: f64 = 1.0 / 298.257223563;
    pub const E2: f64 = 0.00669437999014;
    pub const GAMMA_E: f64 = 9.7803253359;
    pub const SOMIGLIANA_K: f64 = 0.00193185265241;
    pub const M_RATIO: f64 = 0.00344978650684;

    pub struct State {
        pub lat: f64,
        pub h: f64,
        pub v: Vector3<f64>,
    }

    pub struct Input {
        #[noise(std = 0.01)]
        pub f: Vector3<f64>,
    }

    pub fn gravity(lat: f64, h: f64) -> f64 {
        let s2 = lat.sin() * lat.sin();
        let g0 = GAMMA_E * (1.0 + SOMIGLIANA_K * s2) / (1.0 - E2 * s2).sqrt();
        g0 * (1.0 - 2.0 / A * (1.0 + FLAT + M_RATIO - 2.0 * FLAT * s2) * h + 3.0 * h * h / (A * A))
    }

    pub fn earth_rate(lat: f64) -> Vector3<f64> {
        Vector3::new(OMEGA_IE * lat.cos(), 0.0, -OMEGA_IE * lat.sin())
    }

    pub fn transport_rate(lat: f64, h: f64, v: &Vector3<f64>, rm: f64, rn: f64) -> Vector3<f64> {
        Vector3::new(v.y / (rn + h), -v.x / (rm + h), -v.y * lat.tan() / (rn + h))
    }

    pub fn acceleration(
        c_f: &Vector3<f64>,
        wie: &Vector3<f64>,
        wen: &Vector3<f64>,
        v: &Vector3<f64>,
        g: f64,
        coriolis: f64,
    ) -> Vector3<f64> {
        c_f - (wie * 2.0 + wen).cross(v) * coriolis + Vector3::new(0.0, 0.0, g)
    }

    #[process]
    pub fn step(x: &State, u: &Input, dt: f64, rm: f64, rn: f64) -> State {
        let wie = earth_rate(x.lat);
        let wen = transport_rate(x.lat, x.h, &x.v, rm, rn);
        let a = acceleration(&u.f, &wie, &wen, &x.v, gravity(x.lat, x.h), 1.0);
        State {
            lat: x.lat + x.v.x / (rm + x.h) * dt,
            h: x.h - x.v.z * dt,
            v: x.v + a * dt,
        }
    }

    #[measurement(std = 1e-5)]
    pub fn gravimeter(x: &State, rn: f64) -> f64 {
        gravity(x.lat, x.h) - OMEGA_IE * OMEGA_IE * (rn + x.h) * x.lat.cos() * x.lat.cos()
    }
}

/// A model of this file whose helpers the next one uses.
#[model]
pub mod drag {
    use estimator_core::nalgebra::Vector2;

    /// Air density at sea level (kg/m³).
    pub const RHO0: f64 = 1.225;
    /// Scale height of the atmosphere (m).
    pub const SCALE: f64 = 8500.0;

    /// A point mass in a vertical plane.
    pub struct State {
        /// Position: downrange and height (m).
        pub p: Vector2<f64>,
        /// Velocity (m/s).
        pub v: Vector2<f64>,
    }

    /// The exponential atmosphere.
    pub fn density(height: f64) -> f64 {
        RHO0 * (-height / SCALE).exp()
    }

    /// Quadratic drag per unit mass, −½ ρ c |v| v.
    pub fn drag(v: &Vector2<f64>, height: f64, c: f64) -> Vector2<f64> {
        -v * (0.5 * density(height) * c * v.norm())
    }

    /// One Euler step with the drag coefficient per unit mass `c` (m²/kg).
    #[process]
    pub fn step(x: &State, dt: f64, c: f64) -> State {
        State {
            p: x.p + x.v * dt,
            v: x.v + drag(&x.v, x.p.y, c) * dt,
        }
    }
}

/// A ballistic model with a mass-dependent drag, using `drag`'s helpers by glob and by a
/// renamed import; its own `density` (a different atmosphere) shadows the glob-imported one.
#[model]
pub mod ballistic {
    use estimator_core::nalgebra::Vector2;

    #[helpers]
    use super::drag::drag as air_drag;
    #[helpers]
    use super::drag::*;

    /// A point mass in a vertical plane, of unknown mass.
    pub struct State {
        /// Position: downrange and height (m).
        pub p: Vector2<f64>,
        /// Velocity (m/s).
        pub v: Vector2<f64>,
        /// Mass (kg).
        pub m: f64,
    }

    /// A linear atmosphere (used by `thin_air`; the imported `drag` keeps its own).
    pub fn density(height: f64) -> f64 {
        RHO0 * (1.0 - height / (2.0 * SCALE))
    }

    /// The drag force of the thinner air, for the measurement.
    pub fn thin_air(v: &Vector2<f64>, height: f64, c: f64) -> Vector2<f64> {
        -v * (0.5 * density(height) * c * v.norm())
    }

    /// One Euler step with the drag coefficient `c` (m²) and gravity `g` (m/s²).
    #[process]
    pub fn step(x: &State, dt: f64, c: f64, g: f64) -> State {
        State {
            p: x.p + x.v * dt,
            v: x.v + (air_drag(&x.v, x.p.y, c) / x.m + Vector2::new(0.0, -g)) * dt,
            m: x.m,
        }
    }

    /// An accelerometer along the velocity: the drag deceleration in the thinner air.
    #[measurement(std = 0.01)]
    pub fn deceleration(x: &State, c: f64) -> f64 {
        thin_air(&x.v, x.p.y, c).norm() / x.m
    }
}

/// `ballistic` with `drag`'s helpers copied in (the renamed one under its new name).
#[model]
#[allow(missing_docs)]
pub mod ballistic_copied {
    use estimator_core::nalgebra::Vector2;

    pub const RHO0: f64 = 1.225;
    pub const SCALE: f64 = 8500.0;

    pub struct State {
        pub p: Vector2<f64>,
        pub v: Vector2<f64>,
        pub m: f64,
    }

    pub fn exponential_density(height: f64) -> f64 {
        RHO0 * (-height / SCALE).exp()
    }

    pub fn air_drag(v: &Vector2<f64>, height: f64, c: f64) -> Vector2<f64> {
        -v * (0.5 * exponential_density(height) * c * v.norm())
    }

    pub fn density(height: f64) -> f64 {
        RHO0 * (1.0 - height / (2.0 * SCALE))
    }

    pub fn thin_air(v: &Vector2<f64>, height: f64, c: f64) -> Vector2<f64> {
        -v * (0.5 * density(height) * c * v.norm())
    }

    #[process]
    pub fn step(x: &State, dt: f64, c: f64, g: f64) -> State {
        State {
            p: x.p + x.v * dt,
            v: x.v + (air_drag(&x.v, x.p.y, c) / x.m + Vector2::new(0.0, -g)) * dt,
            m: x.m,
        }
    }

    #[measurement(std = 0.01)]
    pub fn deceleration(x: &State, c: f64) -> f64 {
        thin_air(&x.v, x.p.y, c).norm() / x.m
    }
}

/// A random nominal state: latitude within ±80°, height up to 10 km, speed up to 300 m/s.
fn random_state(r: &mut rand::rngs::StdRng) -> SVector<f64, 5> {
    let mut x = uniform::<5>(r, -1.0, 1.0);
    x[0] *= 80f64.to_radians();
    x[1] = 5000.0 + 5000.0 * x[1];
    for i in 2..5 {
        x[i] *= 300.0;
    }
    x
}

#[test]
fn strapdown_helpers_against_finite_differences() {
    use mechanisation::{Gravimeter, GravimeterParams, Input, State, Step, StepParams};
    for seed in 0..100 {
        let mut r = rng(seed);
        let x = random_state(&mut r);
        let u = uniform::<3>(&mut r, -10.0, 10.0);
        let (rm, rn) = radii(x[0]);
        let p = StepParams { dt: 0.01, rm, rn };
        let user = |x: &SVector<f64, 5>, u: &SVector<f64, 3>| {
            let next =
                mechanisation::step(&State::from_vector(x), &Input::from_vector(u), p.dt, rm, rn);
            next.to_vector()
        };
        check_process(&Step, user, &x, &u, &p, seed);
        let h = |x: &SVector<f64, 5>| {
            SVector::<f64, 1>::new(mechanisation::gravimeter(&State::from_vector(x), rn))
        };
        check_measurement(&Gravimeter, h, &x, &GravimeterParams { rn }, seed);
    }
}

#[test]
fn strapdown_helpers_give_the_model_with_them_copied_in() {
    assert_eq!(mechanisation::SYMBOLIC, mechanisation_copied::SYMBOLIC);
    for seed in 0..20 {
        let mut r = rng(seed);
        let x = random_state(&mut r);
        let u = uniform::<3>(&mut r, -10.0, 10.0);
        let (rm, rn) = radii(x[0]);
        let shared =
            mechanisation::Step.transition(&x, &u, &mechanisation::StepParams { dt: 0.01, rm, rn });
        let copied = mechanisation_copied::Step.transition(
            &x,
            &u,
            &mechanisation_copied::StepParams { dt: 0.01, rm, rn },
        );
        assert_eq!(
            (shared.x, shared.F, shared.G),
            (copied.x, copied.F, copied.G)
        );
        let shared = mechanisation::Gravimeter.observe(&x, &mechanisation::GravimeterParams { rn });
        let copied = mechanisation_copied::Gravimeter
            .observe(&x, &mechanisation_copied::GravimeterParams { rn });
        assert_eq!((shared.z, shared.H), (copied.z, copied.H));
    }
    // The declared noise is the model's own.
    assert_eq!(
        mechanisation::Step.default_noise(),
        mechanisation_copied::Step.default_noise()
    );
}

#[test]
fn gravimeter_reads_normal_gravity_less_the_centripetal_term() {
    // At the equator at sea level: γ_e − Ω² a.
    let x = mechanisation::State {
        lat: 0.0,
        h: 0.0,
        v: Vector3::zeros(),
    };
    let a = estimator_models::strapdown::error_state::A;
    let expect = 9.7803253359 - 7.292115e-5_f64.powi(2) * a;
    let got =
        mechanisation::Gravimeter.value(&x.to_vector(), &mechanisation::GravimeterParams { rn: a });
    approx::assert_relative_eq!(got[0], expect, max_relative = 1e-15);
}

/// A random ballistic state: position up to 10 km, speed up to 300 m/s, mass 1 to 10 kg.
fn random_ballistic(r: &mut rand::rngs::StdRng) -> SVector<f64, 5> {
    let mut x = uniform::<5>(r, -1.0, 1.0);
    x[0] *= 10_000.0;
    x[1] = 5000.0 + 5000.0 * x[1];
    x[2] *= 300.0;
    x[3] *= 300.0;
    x[4] = 5.5 + 4.5 * x[4];
    x
}

#[test]
fn helpers_of_a_model_in_this_file_against_finite_differences() {
    use ballistic::{Deceleration, DecelerationParams, State, Step, StepParams};
    for seed in 0..100 {
        let mut r = rng(seed);
        let x = random_ballistic(&mut r);
        let p = StepParams {
            dt: 0.1,
            c: 0.02,
            g: 9.81,
        };
        let user = |x: &SVector<f64, 5>, _: &SVector<f64, 0>| {
            ballistic::step(&State::from_vector(x), p.dt, p.c, p.g).to_vector()
        };
        check_process(&Step, user, &x, &SVector::<f64, 0>::zeros(), &p, seed);
        let h = |x: &SVector<f64, 5>| {
            SVector::<f64, 1>::new(ballistic::deceleration(&State::from_vector(x), 0.02))
        };
        check_measurement(&Deceleration, h, &x, &DecelerationParams { c: 0.02 }, seed);
    }
}

#[test]
fn helpers_of_a_model_in_this_file_give_the_model_with_them_copied_in() {
    assert_eq!(ballistic::SYMBOLIC, ballistic_copied::SYMBOLIC);
    for seed in 0..20 {
        let mut r = rng(seed);
        let x = random_ballistic(&mut r);
        let shared = ballistic::Step.transition(
            &x,
            &SVector::zeros(),
            &ballistic::StepParams {
                dt: 0.1,
                c: 0.02,
                g: 9.81,
            },
        );
        let copied = ballistic_copied::Step.transition(
            &x,
            &SVector::zeros(),
            &ballistic_copied::StepParams {
                dt: 0.1,
                c: 0.02,
                g: 9.81,
            },
        );
        assert_eq!((shared.x, shared.F), (copied.x, copied.F));
    }
    // The imported `drag` kept its own (exponential) atmosphere; the measurement used the
    // module's (linear) one, which differs from it above sea level.
    assert!((drag::density(5000.0) - ballistic::density(5000.0)).abs() > 0.1);
}
