//! The rover, declared in the model language.

/// The rover: odometer and gyro as the input, a radar's range and bearing as the measurement.
// ANCHOR: model_language_whole
#[estimator_core::model]
pub mod rover {
    // ANCHOR: model_language_imports
    use estimator_core::nalgebra::Vector2;
    // ANCHOR_END: model_language_imports

    // ANCHOR: model_language_consts
    /// White noise of one odometer speed reading (m/s).
    pub const SPEED_STD: f64 = 0.05;
    /// White noise of one gyro rate reading (rad/s).
    pub const RATE_STD: f64 = 0.01;
    /// Random walk of the gyro bias (rad/s/√s).
    pub const BIAS_WALK: f64 = 5e-5;
    /// Radar range noise (m).
    pub const RANGE_STD: f64 = 0.5;
    /// Radar bearing noise (rad), about 0.3°.
    pub const BEARING_STD: f64 = 0.005;
    // ANCHOR_END: model_language_consts

    // ANCHOR: model_language_state
    /// x = [px py ψ bg]ᵀ: position, heading and the gyro's bias.
    #[derive(Debug, Clone, Copy, PartialEq)]
    pub struct State {
        /// East position (m).
        pub px: f64,
        /// North position (m).
        pub py: f64,
        /// Heading ψ (rad), counter-clockwise from east.
        pub psi: f64,
        /// Gyro bias (rad/s), a slow random walk.
        #[random_walk(std = BIAS_WALK)]
        pub bg: f64,
    }
    // ANCHOR_END: model_language_state

    // ANCHOR: model_language_input
    /// u = [v ω]ᵀ: what the robot's own sensors read, used as the control input.
    #[derive(Debug, Clone, Copy, PartialEq)]
    pub struct Input {
        /// Wheel odometer speed (m/s).
        #[noise(std = SPEED_STD)]
        pub v: f64,
        /// Yaw gyro rate (rad/s), counter-clockwise, with the bias bg in it.
        #[noise(std = RATE_STD)]
        pub omega: f64,
    }
    // ANCHOR_END: model_language_input

    // ANCHOR: model_language_helper
    /// The heading at the middle of a step of length dt, turning at `rate`.
    pub fn mid_heading(psi: f64, rate: f64, dt: f64) -> f64 {
        psi + 0.5 * rate * dt
    }
    // ANCHOR_END: model_language_helper

    // ANCHOR: model_language_process
    /// One step of dead reckoning: drive `v dt` along the heading at mid-step,
    /// turn by the bias-corrected rate. The bias stays (its random walk is
    /// declared on the state).
    #[process]
    pub fn step(x: &State, u: &Input, dt: f64) -> State {
        let rate = u.omega - x.bg;
        let heading = mid_heading(x.psi, rate, dt);
        State {
            px: x.px + u.v * dt * heading.cos(),
            py: x.py + u.v * dt * heading.sin(),
            psi: x.psi + rate * dt,
            bg: x.bg,
        }
    }
    // ANCHOR_END: model_language_process

    // ANCHOR: model_language_measurement
    /// The radar at `station`: range and bearing (counter-clockwise from east)
    /// to the robot.
    #[measurement(std = [RANGE_STD, BEARING_STD])]
    pub fn radar(x: &State, station: &Vector2<f64>) -> Vector2<f64> {
        let dx = x.px - station.x;
        let dy = x.py - station.y;
        Vector2::new(dx.hypot(dy), dy.atan2(dx))
    }
    // ANCHOR_END: model_language_measurement

    // ANCHOR: model_language_compass
    /// Compass heading noise (rad), about 1.15°.
    pub const COMPASS_STD: f64 = 0.02;

    /// A compass: the heading itself, counter-clockwise from east. No
    /// parameters, so its parameters are `()`.
    #[measurement(std = COMPASS_STD)]
    pub fn compass(x: &State) -> f64 {
        x.psi
    }
    // ANCHOR_END: model_language_compass
}
// ANCHOR_END: model_language_whole
