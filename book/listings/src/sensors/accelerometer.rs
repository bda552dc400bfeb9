//! Listings of the chapter "The accelerometer and the navigation frames"
//! (`book/src/sensors-accelerometer.md`).

use std::fmt::Write;

use estimator_core::nalgebra::{Matrix2, Matrix3, UnitQuaternion, Vector2, Vector3};
use estimator_core::noise::{AngleRandomWalk, GaussMarkov, VelocityRandomWalk};
use estimator_models::car;
use estimator_models::strapdown::error_state::gravity;
use estimator_models::strapdown::{
    self, coarse_level, level, AlignmentConfig, ImuNoise, Motion, Nominal, SimConfig, Switches,
};

use super::shared::{DEG, HOUR};

// ANCHOR: sensors_specific_force
/// What an ideal accelerometer triad reads, in the body frame (forward-right-down), on a body
/// at `n` (position, NED velocity, attitude) whose acceleration relative to the Earth is `a`
/// (NED): the specific force f = Cᵀ (a − γ + (2ω_ie + ω_en) × v), γ = (0, 0, γ(φ, h)) the
/// normal gravity (down), the last term the Coriolis and transport-rate acceleration of a
/// moving body. It is the inverse of the mechanisation's velocity equation
/// v̇ = C f − (2ω_ie + ω_en) × v + γ.
pub fn specific_force(n: &Nominal, a: &Vector3<f64>) -> Vector3<f64> {
    let c = n.rotation();
    let (wie, wen) = n.rates(Switches::ALL);
    let gamma = Vector3::new(0.0, 0.0, gravity(n.lat, n.h));
    c.transpose() * (a - gamma + (wie * 2.0 + wen).cross(&n.v))
}
// ANCHOR_END: sensors_specific_force

/// The start of the strapdown simulator (near Boulder: 40.0966° N, 105.1474° W, 1601.5 m).
pub fn boulder() -> Nominal {
    let s = SimConfig::default().start;
    Nominal::at_rest(s.x, s.y, s.z)
}

/// An IMU without any error: every noise figure zero.
pub fn perfect_imu() -> ImuNoise {
    ImuNoise {
        vrw: VelocityRandomWalk::mps_per_sqrt_second(0.0).expect("zero is a valid figure"),
        arw: AngleRandomWalk::rad_per_sqrt_second(0.0).expect("zero is a valid figure"),
        accel_bias: GaussMarkov::new(0.0, HOUR).expect("zero is a valid figure"),
        gyro_bias: GaussMarkov::new(0.0, HOUR).expect("zero is a valid figure"),
    }
}

/// The attitude (body to NED) of roll, pitch and yaw (rad), ZYX.
pub fn attitude(roll: f64, pitch: f64, yaw: f64) -> UnitQuaternion<f64> {
    UnitQuaternion::from_euler_angles(roll, pitch, yaw)
}

/// A case of the accelerometer table: a name, the body's state and its acceleration (NED).
#[derive(Debug, Clone, PartialEq)]
pub struct AccelCase {
    /// What the body does.
    pub name: &'static str,
    /// Its state (position, velocity, attitude).
    pub state: Nominal,
    /// Its acceleration relative to the Earth, NED (m/s²).
    pub a: Vector3<f64>,
}

/// The cases of the accelerometer table, all at the simulator's start near Boulder.
pub fn accel_cases() -> Vec<AccelCase> {
    let here = boulder();
    let g = gravity(here.lat, here.h);
    let tilted = Nominal {
        q: attitude(10.0 * DEG, -20.0 * DEG, 0.0),
        ..here
    };
    // An airliner in level flight at a steady speed: its NED velocity is constant (a = 0); the
    // curvature of its path over the Earth is in the transport-rate term of the reading.
    let airliner = Nominal {
        h: 10_000.0,
        v: Vector3::new(0.0, 800.0 / 3.6, 0.0),
        q: attitude(0.0, 0.0, 90.0 * DEG),
        ..here
    };
    vec![
        AccelCase {
            name: "at rest, level, heading north",
            state: here,
            a: Vector3::zeros(),
        },
        AccelCase {
            name: "at rest, roll 10°, pitch -20°",
            state: tilted,
            a: Vector3::zeros(),
        },
        AccelCase {
            name: "at rest, roll 10°, pitch -20°, yaw 90°",
            state: Nominal {
                q: attitude(10.0 * DEG, -20.0 * DEG, 90.0 * DEG),
                ..here
            },
            a: Vector3::zeros(),
        },
        AccelCase {
            name: "free fall (a = γ, down)",
            state: here,
            a: Vector3::new(0.0, 0.0, g),
        },
        AccelCase {
            name: "lift accelerating up at 1 m/s²",
            state: here,
            a: Vector3::new(0.0, 0.0, -1.0),
        },
        AccelCase {
            name: "lift accelerating down at 1 m/s²",
            state: here,
            a: Vector3::new(0.0, 0.0, 1.0),
        },
        AccelCase {
            name: "lift rising at a steady 2 m/s",
            state: Nominal {
                v: Vector3::new(0.0, 0.0, -2.0),
                ..here
            },
            a: Vector3::zeros(),
        },
        AccelCase {
            name: "car accelerating north at 2 m/s²",
            state: here,
            a: Vector3::new(2.0, 0.0, 0.0),
        },
        AccelCase {
            name: "airliner, 800 km/h east, level, 10 km",
            state: airliner,
            a: Vector3::zeros(),
        },
    ]
}

/// The table of what the accelerometer reads in each of [`accel_cases`], with the normal
/// gravity there.
pub fn accel_readings_table() -> String {
    let here = boulder();
    let mut s = format!(
        "Near Boulder (40.0966° N, 1601.5 m): normal gravity γ = {:.5} m/s².\n\
         Body axes forward-right-down; f in m/s².\n\n",
        gravity(here.lat, here.h)
    );
    let _ = writeln!(
        s,
        "{:<39} {:>8} {:>8} {:>9} {:>8} {:>9}",
        "case", "f_x", "f_y", "f_z", "|f|", "γ there"
    );
    for c in accel_cases() {
        let f = specific_force(&c.state, &c.a);
        let _ = writeln!(
            s,
            "{:<39} {:>8.4} {:>8.4} {:>9.4} {:>8.4} {:>9.4}",
            c.name,
            f.x,
            f.y,
            f.z,
            f.norm(),
            gravity(c.state.lat, c.state.h)
        );
    }
    s
}

/// Normal gravity (Somigliana, WGS84) at a few latitudes and heights, and its difference from
/// standard gravity g₀ = 9.80665 m/s².
pub fn gravity_table() -> String {
    let mut s =
        String::from("lat (deg)   γ(h = 0)   γ(h = 1 km)   γ(h = 10 km)   γ(0) - g0 (mg)\n");
    for lat in [0.0, 15.0, 30.0, 45.0, 60.0, 75.0, 90.0] {
        let l = lat * DEG;
        let g0 = gravity(l, 0.0);
        let _ = writeln!(
            s,
            "{:>9.0} {:>10.5} {:>13.5} {:>14.5} {:>16.2}",
            lat,
            g0,
            gravity(l, 1000.0),
            gravity(l, 10_000.0),
            (g0 - estimator_core::noise::STANDARD_GRAVITY)
                / estimator_core::noise::STANDARD_GRAVITY
                * 1e3
        );
    }
    s
}

// ANCHOR: sensors_dcm
/// The direction cosine matrix C_b^n (body to navigation) of the Euler angles roll φ, pitch θ,
/// yaw ψ in the aerospace order: C = R_z(ψ) R_y(θ) R_x(φ), written out.
pub fn dcm(roll: f64, pitch: f64, yaw: f64) -> Matrix3<f64> {
    let (sf, cf) = roll.sin_cos();
    let (st, ct) = pitch.sin_cos();
    let (sp, cp) = yaw.sin_cos();
    Matrix3::new(
        ct * cp,
        -cf * sp + sf * st * cp,
        sf * sp + cf * st * cp,
        ct * sp,
        cf * cp + sf * st * sp,
        -sf * cp + cf * st * sp,
        -st,
        sf * ct,
        cf * ct,
    )
}

/// The Euler angles (roll, pitch, yaw) of a DCM: φ = atan2(C₃₂, C₃₃), θ = −asin C₃₁,
/// ψ = atan2(C₂₁, C₁₁). Undefined at pitch ±90°, where roll and yaw turn about the same axis.
pub fn euler_of(c: &Matrix3<f64>) -> Vector3<f64> {
    Vector3::new(
        c[(2, 1)].atan2(c[(2, 2)]),
        -c[(2, 0)].clamp(-1.0, 1.0).asin(),
        c[(1, 0)].atan2(c[(0, 0)]),
    )
}
// ANCHOR_END: sensors_dcm

/// The 2D rotation R_b^n(θ) of the car model (θ counter-clockwise from the navigation x axis).
pub fn rotation_2d(theta: f64) -> Matrix2<f64> {
    car::compass::rotation(theta)
}

/// A demonstration of the frames: a forward acceleration of the car seen in the navigation frame
/// through R_b^n, the course's printed matrix (its transpose) beside it, and R_b^n = R_v^n R_b^v
/// for a body mounted at 5° in the vehicle.
pub fn frames_demo() -> String {
    let mut s = String::new();
    let theta = 30.0 * DEG;
    let a_b = Vector2::new(2.0, 0.0);
    let right = rotation_2d(theta) * a_b;
    let transposed = rotation_2d(theta).transpose() * a_b;
    let _ = writeln!(
        s,
        "2D: a car heading θ = 30° (counter-clockwise from east) accelerates forward,\n\
         a_b = (2, 0) m/s²."
    );
    let _ = writeln!(
        s,
        "  R_b^n a_b      = ({:.4}, {:.4})   along the car, at 30°",
        right.x, right.y
    );
    let _ = writeln!(
        s,
        "  (R_b^n)^T a_b  = ({:.4}, {:.4})   at -30°: the transpose turns the wrong way",
        transposed.x, transposed.y
    );
    let alpha = 5.0 * DEG;
    let composed = rotation_2d(theta) * rotation_2d(alpha);
    let direct = rotation_2d(theta + alpha);
    let _ = writeln!(
        s,
        "  body mounted at α = 5° in the vehicle: R_v^n R_b^v = R(35°) to {:.1e}",
        (composed - direct).abs().max()
    );
    let c = dcm(10.0 * DEG, -20.0 * DEG, 135.0 * DEG);
    let e = euler_of(&c);
    let _ = writeln!(s, "3D: C_b^n for roll 10°, pitch -20°, yaw 135°:");
    for i in 0..3 {
        let _ = writeln!(
            s,
            "  [{:>8.4} {:>8.4} {:>8.4}]",
            c[(i, 0)],
            c[(i, 1)],
            c[(i, 2)]
        );
    }
    let _ = writeln!(
        s,
        "  C^T C = I to {:.1e}; det C = {:.6};\n  back to Euler angles: ({:.4}°, {:.4}°, {:.4}°)",
        (c.transpose() * c - Matrix3::identity()).abs().max(),
        c.determinant(),
        e.x / DEG,
        e.y / DEG,
        e.z / DEG
    );
    let g1 = dcm(10.0 * DEG, 90.0 * DEG, 0.0);
    let g2 = dcm(40.0 * DEG, 90.0 * DEG, 30.0 * DEG);
    let _ = writeln!(
        s,
        "  at pitch 90°, (roll 10°, yaw 0°) and (roll 40°, yaw 30°) give the same C\n  \
         to {:.1e}: gimbal lock",
        (g1 - g2).abs().max()
    );
    s
}

// ANCHOR: sensors_levelling
/// Roll and pitch from one specific-force reading `f` of a body at rest (forward-right-down):
/// the strapdown model's coarse levelling, φ = atan2(−f_y, −f_z), θ = atan2(f_x, √(f_y² + f_z²)).
pub fn roll_pitch_frd(f: &Vector3<f64>) -> (f64, f64) {
    coarse_level(f)
}

/// The same for a phone-style body (x right or forward, z up, reading +g on z when flat), with
/// the AHRS model's formulas θ = atan2(f_y, f_z), α = atan2(−f_x, √(f_y² + f_z²)).
pub fn roll_pitch_z_up(f: &Vector3<f64>) -> (f64, f64) {
    let t = estimator_models::ahrs::tilt_from_specific_force(f);
    (t.x, t.y)
}
// ANCHOR_END: sensors_levelling

/// The "important question" of the notes, worked: specific-force readings of a phone lying at a
/// few tilts (z up, reading +g flat), the roll and pitch recovered from each, and the proof that
/// yaw is not in the reading (the same reading for four yaws).
pub fn levelling_cases() -> String {
    use estimator_models::ahrs::{specific_force_at_rest, GRAVITY};
    let mut s = String::from(
        "A phone at rest, z up (g = 9.80665 m/s²): reading, then roll and pitch recovered.\n\n\
         roll  pitch |     f_x      f_y      f_z | roll back  pitch back\n",
    );
    for (r, p) in [
        (0.0, 0.0),
        (30.0, 0.0),
        (0.0, 30.0),
        (30.0, 20.0),
        (-60.0, 45.0),
    ] {
        let f = specific_force_at_rest(r * DEG, p * DEG, GRAVITY);
        let (rb, pb) = roll_pitch_z_up(&f);
        let _ = writeln!(
            s,
            "{:>4.0}° {:>5.0}° | {:>8.4} {:>8.4} {:>8.4} | {:>8.3}° {:>9.3}°",
            r,
            p,
            f.x,
            f.y,
            f.z,
            rb / DEG,
            pb / DEG
        );
    }
    s.push_str(
        "\nThe strapdown body (forward-right-down) at roll 10°, pitch -20° and four yaws:\n",
    );
    let here = boulder();
    for yaw in [0.0, 90.0, 180.0, 270.0] {
        let n = Nominal {
            q: attitude(10.0 * DEG, -20.0 * DEG, yaw * DEG),
            ..here
        };
        let f = specific_force(&n, &Vector3::zeros());
        let (r, p) = roll_pitch_frd(&f);
        let _ = writeln!(
            s,
            "  yaw {:>3.0}°: f = ({:>8.4}, {:>8.4}, {:>8.4}) -> roll {:.3}°, pitch {:.3}°",
            yaw,
            f.x,
            f.y,
            f.z,
            r / DEG,
            p / DEG
        );
    }
    s
}

/// A Monte Carlo of coarse levelling with the strapdown simulator: `runs` stationary spans of
/// `seconds` at 100 Hz, each with its own seed (so its own accelerometer biases, drawn from the
/// IMU's bias σ, and its own noise), levelled by [`strapdown::level`]. Returns, per run, the
/// roll and pitch errors (rad), and the σ that `level` reports (the same for all runs to a
/// fraction of a per cent: it is the first-order σ at the run's mean force).
pub fn levelling_monte_carlo(
    noise: ImuNoise,
    roll: f64,
    pitch: f64,
    seconds: f64,
    runs: usize,
) -> (Vec<[f64; 2]>, [f64; 2]) {
    let mut errors = Vec::with_capacity(runs);
    let mut sigma = [0.0, 0.0];
    for seed in 0..runs as u64 {
        let cfg = SimConfig {
            duration: seconds,
            motion: Motion::Stationary,
            attitude: Vector3::new(roll, pitch, 0.7),
            noise,
            ..SimConfig::default()
        };
        let data = strapdown::simulate(&cfg, seed).expect("the simulator runs");
        let sensors = AlignmentConfig::new(&cfg.noise, cfg.imu_dt(), cfg.mag_std, 0.0)
            .expect("a valid configuration");
        let a = level(&data, &sensors, 0.0, 1.0).expect("the body is not vertical");
        errors.push([a.roll - roll, a.pitch - pitch]);
        let s = a.sigmas();
        sigma = [s.x, s.y];
    }
    (errors, sigma)
}

/// The sample standard deviation of column `j` of `v` about zero (the errors have zero mean).
pub fn rms(v: &[[f64; 2]], j: usize) -> f64 {
    (v.iter().map(|e| e[j] * e[j]).sum::<f64>() / v.len() as f64).sqrt()
}

/// Runs of the levelling Monte Carlo.
pub const LEVEL_RUNS: usize = 400;

/// The levelling table: for the tactical IMU (and with its bias switched off), the σ of roll
/// and pitch that `level` reports, the RMS error over [`LEVEL_RUNS`] simulated runs, and the
/// closed form √(σ_f²/N + σ_b²)/g.
pub fn levelling_table() -> String {
    let (roll, pitch) = (10.0 * DEG, -20.0 * DEG);
    let seconds = 2.0;
    let tactical = ImuNoise::tactical();
    let no_bias = ImuNoise {
        accel_bias: GaussMarkov::new(0.0, HOUR).expect("valid"),
        ..tactical
    };
    let mut s = format!(
        "Roll 10°, pitch -20°, {seconds:.0} s at rest at 100 Hz (N = 200 samples), {LEVEL_RUNS} seeded runs.\n\
         σ in mrad: reported by strapdown::level / RMS over the runs / closed form.\n\n"
    );
    let here = boulder();
    let g = gravity(here.lat, here.h);
    for (name, noise) in [
        ("tactical IMU (VRW 0.05 m/s/√h, bias 100 µg)", tactical),
        ("the same without its bias (noise only)", no_bias),
    ] {
        let (err, sigma) = levelling_monte_carlo(noise, roll, pitch, seconds, LEVEL_RUNS);
        let sf2 = noise.vrw.sample_variance(0.01).expect("valid") / 200.0;
        let sb2 = noise.accel_bias.sigma().powi(2);
        let pitch_closed = (sf2 + sb2).sqrt() / g;
        let roll_closed = pitch_closed / pitch.cos();
        let _ = writeln!(s, "{name}:");
        let _ = writeln!(
            s,
            "  roll : {:.4} / {:.4} / {:.4}   (over cos θ: the roll axis is tilted)",
            sigma[0] * 1e3,
            rms(&err, 0) * 1e3,
            roll_closed * 1e3
        );
        let _ = writeln!(
            s,
            "  pitch: {:.4} / {:.4} / {:.4}",
            sigma[1] * 1e3,
            rms(&err, 1) * 1e3,
            pitch_closed * 1e3
        );
    }
    s
}
