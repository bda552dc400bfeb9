//! Listings of the chapter "The gyroscope; IMU, AHRS and INS" (`book/src/sensors-gyroscope.md`).

use std::f64::consts::PI;
use std::fmt::Write;

use estimator_core::nalgebra::Vector3;
use estimator_models::strapdown::error_state::{earth_rate, OMEGA_IE};
use estimator_models::strapdown::{
    self, heading_from_magnetometer, mechanise, Motion, Nominal, SimConfig, Switches,
};

use super::accelerometer::{attitude, boulder, perfect_imu, specific_force};
use super::shared::{DEG, HOUR};

/// The sidereal day (s): one turn of the Earth relative to the stars, 2π/Ω.
pub const SIDEREAL_DAY: f64 = 2.0 * PI / OMEGA_IE;

// ANCHOR: sensors_gyro_on_a_table
/// What a perfect gyro triad on a level table reads (body forward-right-down, rad/s) at latitude
/// `lat` with its x axis at heading `heading`: the strapdown simulator's own reading, at rest,
/// with a perfect IMU. It is Cᵀ ω_ie, ω_ie = Ω (cos φ, 0, −sin φ) in NED.
pub fn gyro_on_a_table(lat: f64, heading: f64) -> Vector3<f64> {
    let cfg = SimConfig {
        duration: 0.02,
        motion: Motion::Stationary,
        start: Vector3::new(lat, 0.0, 0.0),
        attitude: Vector3::new(0.0, 0.0, heading),
        noise: perfect_imu(),
        ..SimConfig::default()
    };
    strapdown::simulate(&cfg, 0).expect("the simulator runs")[0].w
}
// ANCHOR_END: sensors_gyro_on_a_table

// ANCHOR: sensors_gyrocompass
/// Gyrocompassing: the heading of a body at rest from its gyro reading `w` (rad/s) and its roll
/// and pitch. Levelled, the Earth rate's horizontal part points north, just as the magnetic
/// field's does, so it is the magnetometer's formula with no declination:
/// ψ = atan2(−ω_y', ω_x') for the levelled reading ω'.
pub fn gyrocompass(w: &Vector3<f64>, roll: f64, pitch: f64) -> f64 {
    heading_from_magnetometer(w, roll, pitch, 0.0)
}
// ANCHOR_END: sensors_gyrocompass

/// The Earth-rate table: at a few latitudes, the north and down components of the Earth rate,
/// what a level gyro triad heading north and heading east reads (from the simulator), the
/// Foucault pendulum's period, and the heading error of gyrocompassing for gyro biases of three
/// grades.
pub fn earth_rate_table() -> String {
    let dph = |x: f64| x / DEG * HOUR;
    let mut s = format!(
        "Ω = {OMEGA_IE:.6e} rad/s = {:.4} °/h (one turn per sidereal day, {:.1} s).\n\
         Readings in °/h, body forward-right-down.\n\n",
        dph(OMEGA_IE),
        SIDEREAL_DAY
    );
    let _ = writeln!(
        s,
        "{:>8} | {:>26} | {:>26} | {:>12}",
        "lat", "heading north: (x, y, z)", "heading east: (x, y, z)", "Foucault (h)"
    );
    // Rounded to the printed digits, so that no −0.000 appears.
    let clean = |x: f64| if x.abs() < 5e-4 { 0.0 } else { x };
    for lat in [0.0, 30.0, 40.0966, 45.0, 60.0, 90.0] {
        let l = lat * DEG;
        let n = gyro_on_a_table(l, 0.0);
        let e = gyro_on_a_table(l, 90.0 * DEG);
        let foucault = if l.sin().abs() > 1e-12 {
            format!("{:.2}", SIDEREAL_DAY / l.sin() / HOUR)
        } else {
            "never".to_string()
        };
        let tri = |v: Vector3<f64>| {
            format!(
                "({:>6.3}, {:>7.3}, {:>7.3})",
                clean(dph(v.x)),
                clean(dph(v.y)),
                clean(dph(v.z))
            )
        };
        let _ = writeln!(
            s,
            "{:>7.4}° | {:>26} | {:>26} | {:>12}",
            lat,
            tri(n),
            tri(e),
            foucault
        );
    }
    s.push_str(
        "\nGyrocompassing at 40.1° N: heading error δψ = atan(b / (Ω cos φ)) for a gyro bias b\n\
         across north (≈ b / (Ω cos φ) when small).\n",
    );
    let horizontal = dph(OMEGA_IE) * (40.0966 * DEG).cos();
    for (grade, b) in [
        ("consumer MEMS, 10 °/h", 10.0),
        ("tactical, 2 °/h", 2.0),
        ("navigation, 0.01 °/h", 0.01),
    ] {
        let err = (b / horizontal).atan();
        let _ = writeln!(s, "  {grade:<24} δψ = {:.3}°", err / DEG);
    }
    s
}

/// The Sagnac effect and the MEMS Coriolis force, in numbers: the phase difference of a
/// fibre-optic gyro, the beat frequency of a ring-laser gyro and the Coriolis acceleration of a
/// vibrating MEMS proof mass, each at the Earth rate and at 1 °/s.
pub fn optical_gyro_numbers() -> String {
    let c = 299_792_458.0;
    let mut s = String::new();
    // A fibre-optic gyro: 1 km of fibre on a coil of 10 cm diameter, 1550 nm light.
    let (length, diameter, lambda_fog) = (1000.0, 0.1, 1550e-9);
    let fog = 2.0 * PI * length * diameter / (lambda_fog * c);
    // A ring-laser gyro: an equilateral triangle of 10 cm sides, helium–neon at 632.8 nm.
    let side: f64 = 0.1;
    let (area, perimeter, lambda_rlg) = (3f64.sqrt() / 4.0 * side * side, 3.0 * side, 632.8e-9);
    let rlg = 4.0 * area / (lambda_rlg * perimeter);
    // A MEMS tuning fork: proof mass driven at 10 kHz with 10 µm amplitude.
    let v = 2.0 * PI * 10e3 * 10e-6;
    let _ = writeln!(s, "{:<34} {:>15} {:>15}", "", "Earth rate", "1 °/s");
    for (name, what, k, unit) in [
        (
            "FOG: Δφ = 2π L D Ω / (λ c)",
            "1 km coil of 10 cm, 1550 nm",
            fog,
            "rad",
        ),
        (
            "RLG: Δf = 4 A Ω / (λ P)",
            "triangle of 10 cm sides, 632.8 nm",
            rlg,
            "Hz",
        ),
        (
            "MEMS: Coriolis 2 Ω v (peak)",
            "mass driven at 10 kHz, 10 µm",
            2.0 * v,
            "m/s²",
        ),
    ] {
        let _ = writeln!(
            s,
            "{:<34} {:>10.3e} {unit:<4} {:>10.3e} {unit}\n  ({what})",
            name,
            k * OMEGA_IE,
            k * DEG
        );
    }
    let _ = writeln!(
        s,
        "\nPeak proof-mass speed v = {v:.4} m/s. Sagnac time difference of a 1 m² loop\n\
         at the Earth rate: 4AΩ/c² = {:.3e} s.",
        4.0 * OMEGA_IE / (c * c)
    );
    s
}

// ANCHOR: sensors_forgetting
/// An INS that forgets the Earth turns: the mechanisation run at rest for an hour with the true
/// (Earth-rate) gyro readings, once with the Earth rate in the attitude update and once without
/// ([`Switches::NONE`]). Returns (t, attitude error in degrees of the run without) every 10 min.
pub fn forgetting_the_earth() -> Vec<(f64, f64, f64)> {
    let start = Nominal {
        q: attitude(0.0, 0.0, 30.0 * DEG),
        ..boulder()
    };
    let f = specific_force(&start, &Vector3::zeros());
    let w = start.rotation().transpose() * earth_rate(start.lat);
    let dt = 1.0;
    let (mut with, mut without) = (start, start);
    let mut out = Vec::new();
    for k in 1..=3600 {
        with = mechanise(&with, &f, &w, dt, Switches::ALL);
        without = Nominal {
            // Hold the position and velocity: only the attitude is compared here.
            q: mechanise(&without, &f, &w, dt, Switches::NONE).q,
            ..without
        };
        if k % 600 == 0 {
            out.push((
                k as f64,
                (with.q * start.q.inverse()).angle() / DEG,
                (without.q * start.q.inverse()).angle() / DEG,
            ));
        }
    }
    out
}
// ANCHOR_END: sensors_forgetting

/// [`forgetting_the_earth`] as text, with the closed form Ω t.
pub fn forgetting_the_earth_table() -> String {
    let mut s = String::from(
        "At rest near Boulder, true gyro readings (the Earth rate), 1 h of mechanisation\n\
         at 1 Hz. Attitude error (deg): with the Earth rate / without it / Ω t\n\n",
    );
    for (t, with, without) in forgetting_the_earth() {
        let _ = writeln!(
            s,
            "t = {:>4.0} s: {:>10.2e} / {:>7.3} / {:>7.3}",
            t,
            with,
            without,
            OMEGA_IE * t / DEG
        );
    }
    s
}
