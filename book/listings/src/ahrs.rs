//! Listings of the chapter "Attitude and heading: the AHRS problems": the course's quiz filter
//! (roll and pitch from the accelerometer alone, a linear KF), the error-state AHRS (gyro,
//! accelerometer and magnetometer) on a simulated tumble with its errors against ±3σ, and how
//! the magnetometer gate rejects a magnetic disturbance.
//!
//! Every run is simulated and seeded (`estimator_models::ahrs::simulate`); `tests/ahrs.rs`
//! checks the outputs and their claims.
#![allow(non_snake_case)]

use std::fmt::Write;

use estimator_core::nalgebra::{SVector, UnitQuaternion, Vector3};
use estimator_core::Result;
use estimator_models::ahrs::{
    broad, simulate, specific_force_at_rest, Ahrs, AhrsConfig, Disturbance, MagMode, SimConfig,
    TiltKf, GRAVITY,
};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;

use crate::figure::{panel, plus_minus, series, svg};

/// One row of [`quiz_tilt`]: the number of readings so far, the error of (roll, pitch) and its
/// σ (rad).
pub type TiltRow = (usize, [f64; 2], [f64; 2]);

/// The quiz's first problem: an accelerometer on a vehicle moving at constant velocity in a
/// straight line, held at roll `roll` and pitch `pitch` (rad), read at 100 Hz with white noise
/// σ `accel_std` (m/s²) for `steps` readings, filtered by [`TiltKf`] with a roll and pitch random
/// walk of σ `rate_std` rad/√s. Returns, every `every` readings, the reading count, the
/// estimate's error (rad) and its σ (rad).
pub fn quiz_tilt(
    roll: f64,
    pitch: f64,
    accel_std: f64,
    rate_std: f64,
    steps: usize,
    every: usize,
    seed: u64,
) -> Result<Vec<TiltRow>> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let f = specific_force_at_rest(roll, pitch, GRAVITY);
    let mut read = || f + Vector3::from_fn(|_, _| accel_std * rng.sample::<f64, _>(StandardNormal));
    // ANCHOR: ahrs_quiz_tilt
    let mut kf = TiltKf::new(&read(), rate_std, accel_std)?;
    let mut out = Vec::new();
    for n in 1..steps {
        kf.step(&read(), 0.01)?;
        if (n + 1) % every == 0 {
            let e = kf.roll_pitch() - estimator_core::nalgebra::Vector2::new(roll, pitch);
            let P = kf.covariance();
            out.push((n + 1, [e[0], e[1]], [P[(0, 0)].sqrt(), P[(1, 1)].sqrt()]));
        }
    }
    // ANCHOR_END: ahrs_quiz_tilt
    Ok(out)
}

/// The quiz filter's output as a table, with σ_f/(g√n), the σ of the mean of n level readings.
pub fn quiz_tilt_report(rows: &[TiltRow], accel_std: f64) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "Accelerometer at roll 0.10 rad, pitch −0.05 rad, σ_f = {accel_std} m/s², 100 Hz; roll and pitch random walks of 1e-4 rad/√s\n"
    );
    let _ = writeln!(
        s,
        "readings   roll error ± σ (mrad)    pitch error ± σ (mrad)    σ_f/(g√n) (mrad)"
    );
    for (n, e, sd) in rows {
        let _ = writeln!(
            s,
            "{n:8}   {:+8.3} ± {:6.3}        {:+8.3} ± {:6.3}           {:6.3}",
            1e3 * e[0],
            1e3 * sd[0],
            1e3 * e[1],
            1e3 * sd[1],
            1e3 * accel_std / (GRAVITY * (*n as f64).sqrt())
        );
    }
    s
}

/// One recorded instant of an AHRS run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AhrsRecord {
    /// Time (s).
    pub t: f64,
    /// The error (δθ in the body frame, rad; gyro-bias error, rad/s).
    pub error: SVector<f64, 6>,
    /// Its σ from P.
    pub sigma: SVector<f64, 6>,
    /// The NEES of the six error states.
    pub nees: f64,
    /// The heading error (rad), as the BROAD benchmark measures it (the rotation about the
    /// vertical of q̂ q⁻¹).
    pub heading: f64,
}

/// What an AHRS run returns.
#[derive(Debug, Clone, PartialEq)]
pub struct AhrsRun {
    /// Every record.
    pub records: Vec<AhrsRecord>,
    /// The NIS of every accelerometer update (3 degrees of freedom).
    pub accel_nis: Vec<f64>,
    /// The NIS of every magnetometer update, fused or not (3 degrees of freedom in vector mode).
    pub mag_nis: Vec<f64>,
    /// Magnetometer updates rejected by the gate, in all and while the disturbance was on.
    pub rejected: (usize, usize),
    /// Samples with the disturbance on.
    pub disturbed: usize,
}

/// Where the AHRS takes its reference field m_n from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Reference {
    /// The Earth field at the place, known (from a model such as the WMM): m_n = the
    /// simulator's field.
    Known,
    /// The first reading turned into the navigation frame by the first attitude, as the
    /// published Madgwick and Mahony filters do ([`Ahrs::from_first_sample`]): its noise and the
    /// first attitude's error stay in m_n for the whole run.
    FirstSample,
}

// ANCHOR: ahrs_run
/// Runs the error-state AHRS of `cfg` over the simulation `sim` of seed `seed`: the attitude
/// initialised from the first accelerometer and magnetometer sample (TRIAD), the reference
/// field as `reference` says; then at every sample a predict with the gyro, an accelerometer
/// update and a magnetometer update (behind the gate if `cfg` has one).
pub fn run(sim: &SimConfig, cfg: AhrsConfig, reference: Reference, seed: u64) -> Result<AhrsRun> {
    let data = simulate(sim, seed);
    let mut ahrs = Ahrs::from_first_sample(&data[0].acc, &data[0].mag, cfg)?;
    if reference == Reference::Known {
        ahrs = Ahrs::new(ahrs.attitude(), Vector3::zeros(), sim.field(), cfg)?;
    }
    let mut out = AhrsRun {
        records: Vec::new(),
        accel_nis: Vec::new(),
        mag_nis: Vec::new(),
        rejected: (0, 0),
        disturbed: 0,
    };
    for s in &data[1..] {
        ahrs.predict(&s.gyro_prev, sim.dt)?;
        out.accel_nis.push(ahrs.update_accelerometer(&s.acc)?.nis);
        let m = ahrs.update_magnetometer(&s.mag, s.t)?;
        out.mag_nis.push(m.nis);
        out.rejected.0 += usize::from(!m.accepted);
        out.rejected.1 += usize::from(!m.accepted && s.disturbed);
        out.disturbed += usize::from(s.disturbed);
        let error = ahrs.error_of(&s.q, &s.gyro_bias);
        let P = ahrs.covariance();
        out.records.push(AhrsRecord {
            t: s.t,
            error,
            sigma: P.diagonal().map(f64::sqrt),
            nees: estimator_core::consistency::nees(&error, &SVector::zeros(), P)?,
            heading: broad::errors(&ahrs.attitude(), &s.q)[1],
        });
    }
    Ok(out)
}
// ANCHOR_END: ahrs_run

/// The share of `records` whose error in state `i` is inside ±3σ.
pub fn share_inside(records: &[AhrsRecord], i: usize) -> f64 {
    let n = records
        .iter()
        .filter(|r| r.error[i].abs() <= 3.0 * r.sigma[i])
        .count();
    n as f64 / records.len() as f64
}

/// The mean of `v`.
pub fn mean(v: &[f64]) -> f64 {
    v.iter().sum::<f64>() / v.len() as f64
}

/// The simulated run's printed summary: the errors against 3σ, the NEES and NIS, the gyro bias.
pub fn run_report(sim: &SimConfig, run: &AhrsRun) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "{:.0} s at {:.0} Hz of a three-axis tumble (up to {:.1} rad/s), gyro bias ({:+.3}, {:+.3}, {:+.3}) rad/s at the start\n",
        sim.steps as f64 * sim.dt,
        1.0 / sim.dt,
        sim.rate_amplitude.max(),
        sim.gyro_bias.x,
        sim.gyro_bias.y,
        sim.gyro_bias.z
    );
    let _ = writeln!(
        s,
        "    t   δθ_x  δθ_y  δθ_z (mrad)   3σ_x  3σ_y  3σ_z      δb_x   δb_y   δb_z (mrad/s)  3σ_b"
    );
    for r in run
        .records
        .iter()
        .filter(|r| (r.t * 100.0).round() as i64 % 500 == 0)
    {
        let e = r.error * 1e3;
        let sd = r.sigma * 3e3;
        let _ = writeln!(
            s,
            "{:5.0}  {:+5.2} {:+5.2} {:+5.2}          {:5.2} {:5.2} {:5.2}     {:+6.3} {:+6.3} {:+6.3}       {:5.3}",
            r.t, e[0], e[1], e[2], sd[0], sd[1], sd[2], e[3], e[4], e[5], sd[3]
        );
    }
    let _ = writeln!(s);
    for (name, i) in [
        ("δθ_x", 0),
        ("δθ_y", 1),
        ("δθ_z", 2),
        ("δb_x", 3),
        ("δb_y", 4),
        ("δb_z", 5),
    ] {
        let _ = writeln!(
            s,
            "{name}: {:5.1} % of the samples inside ±3σ",
            100.0 * share_inside(&run.records, i)
        );
    }
    let late: Vec<f64> = run
        .records
        .iter()
        .filter(|r| r.t >= 5.0)
        .map(|r| r.nees)
        .collect();
    let _ = writeln!(
        s,
        "\nMean NEES (6 states) after 5 s: {:.2} (6 for a consistent filter)",
        mean(&late)
    );
    let _ = writeln!(
        s,
        "Mean NIS of {} accelerometer updates {:.2}, of the magnetometer updates {:.2} (3 each)",
        run.accel_nis.len(),
        mean(&run.accel_nis),
        mean(&run.mag_nis)
    );
    s
}

/// The figure of the simulated run: the three attitude errors and the bias error of one axis
/// with their ±3σ (every third sample: 1000 points a curve are more than the plot can show).
pub fn run_figure(run: &AhrsRun) -> String {
    let mut panels = Vec::new();
    let names = ["δθ_x", "δθ_y", "δθ_z", "δb_x"];
    let units = ["mrad", "mrad", "mrad", "mrad/s"];
    for (i, (name, unit)) in names.iter().zip(units).enumerate() {
        let pick = |f: &dyn Fn(&AhrsRecord) -> f64| -> Vec<(f64, f64)> {
            run.records
                .iter()
                .filter(|r| r.t >= 0.5)
                .step_by(3)
                .map(|r| (r.t, 1e3 * f(r)))
                .collect()
        };
        panels.push(panel(
            &format!("{name}: error and ±3σ"),
            "t (s)",
            unit,
            vec![
                series("error", pick(&|r| r.error[i])),
                plus_minus("±3σ", pick(&|r| 3.0 * r.sigma[i])),
            ],
        ));
    }
    svg(&panels)
}

/// One row of the disturbance table.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DisturbanceRow {
    /// The disturbing field's size (µT), added eastwards.
    pub size: f64,
    /// The magnetometer mode.
    pub mode: MagMode,
    /// Whether the gate is on.
    pub gated: bool,
    /// The largest heading error while the disturbance is on (rad).
    pub during: f64,
    /// The largest heading error in the last 5 s, long after it (rad).
    pub after: f64,
    /// Rejections while the disturbance is on, and the disturbed samples.
    pub rejected: (usize, usize),
    /// Rejections in the undisturbed samples.
    pub false_alarms: usize,
}

/// The disturbance: from 10 s to 20 s of the default run, a field of `size` µT added towards
/// east (a car's steel, a power line).
pub fn disturbed_sim(size: f64) -> SimConfig {
    SimConfig {
        disturbance: Some(Disturbance {
            start: 10.0,
            end: 20.0,
            field: Vector3::new(size, 0.0, 0.0),
            ramp: 0.0,
        }),
        ..SimConfig::default()
    }
}

/// The disturbance table: for each size, the vector magnetometer gated and ungated and the
/// heading-only magnetometer gated.
pub fn disturbance_table(sizes: &[f64], seed: u64) -> Result<Vec<DisturbanceRow>> {
    let mut rows = Vec::new();
    for &size in sizes {
        let sim = disturbed_sim(size);
        for (mode, gated) in [
            (MagMode::Vector, false),
            (MagMode::Vector, true),
            (MagMode::Heading, true),
        ] {
            let cfg = AhrsConfig {
                mag_mode: mode,
                mag_gate: gated.then_some(0.999),
                ..sim.filter_config()
            };
            let r = run(&sim, cfg, Reference::Known, seed)?;
            let max = |keep: &dyn Fn(f64) -> bool| {
                r.records
                    .iter()
                    .filter(|x| keep(x.t))
                    .map(|x| x.heading)
                    .fold(0.0, f64::max)
            };
            rows.push(DisturbanceRow {
                size,
                mode,
                gated,
                during: max(&|t| (10.0..20.0).contains(&t)),
                after: max(&|t| t >= 25.0),
                rejected: (r.rejected.1, r.disturbed),
                false_alarms: r.rejected.0 - r.rejected.1,
            });
        }
    }
    Ok(rows)
}

/// The disturbance table as text.
pub fn disturbance_report(rows: &[DisturbanceRow]) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "A field added towards east from 10 s to 20 s (the Earth's is 50 µT, 21 µT of it horizontal); gate at χ²(0.999)\n"
    );
    let _ = writeln!(
        s,
        "  added   magnetometer   gate   max heading error (°)    rejected while     rejected"
    );
    let _ = writeln!(
        s,
        "  (µT)                          during     after 25 s    disturbed          otherwise"
    );
    for r in rows {
        let _ = writeln!(
            s,
            "{:6.1}   {:12}   {:4}   {:7.2}    {:7.2}        {:4} / {:4}        {:4}",
            r.size,
            match r.mode {
                MagMode::Vector => "vector",
                MagMode::Heading => "heading only",
            },
            if r.gated { "on" } else { "off" },
            r.during.to_degrees(),
            r.after.to_degrees(),
            r.rejected.0,
            r.rejected.1,
            r.false_alarms
        );
    }
    s
}

/// The rotation that turns the heading of `q` by `angle` about the vertical (ENU z).
pub fn turned(q: &UnitQuaternion<f64>, angle: f64) -> UnitQuaternion<f64> {
    UnitQuaternion::from_axis_angle(&Vector3::z_axis(), angle) * q
}

/// One row of [`without_magnetometer`]: the sensors, σ of the tilt, σ of the heading, the heading
/// error (rad).
pub type SensorRow = (&'static str, f64, f64, f64);

/// The gyro-driven filter with the accelerometer alone (no magnetometer update), against the
/// full AHRS, on the same simulated tumble: at the end, the σ of the tilt (the attitude error's
/// horizontal part in the navigation frame, √(σ_E² + σ_N²)) and of the heading (its vertical
/// part), from R̂ P_θθ R̂ᵀ, and the heading error (rad). Rows: (name, σ tilt, σ heading, heading
/// error).
pub fn without_magnetometer(sim: &SimConfig, seed: u64) -> Result<Vec<SensorRow>> {
    let data = simulate(sim, seed);
    let cfg = sim.filter_config();
    let mut rows = Vec::new();
    for (name, use_mag) in [
        ("gyro + accelerometer", false),
        ("gyro + accelerometer + magnetometer", true),
    ] {
        let first = Ahrs::from_first_sample(&data[0].acc, &data[0].mag, cfg)?;
        let mut ahrs = Ahrs::new(first.attitude(), Vector3::zeros(), sim.field(), cfg)?;
        for s in &data[1..] {
            ahrs.predict(&s.gyro_prev, sim.dt)?;
            ahrs.update_accelerometer(&s.acc)?;
            if use_mag {
                ahrs.update_magnetometer(&s.mag, s.t)?;
            }
        }
        let last = data.last().expect("a simulation has samples");
        let r = ahrs.attitude().to_rotation_matrix().into_inner();
        let P = r * ahrs.covariance().fixed_view::<3, 3>(0, 0) * r.transpose();
        rows.push((
            name,
            (P[(0, 0)] + P[(1, 1)]).sqrt(),
            P[(2, 2)].sqrt(),
            broad::errors(&ahrs.attitude(), &last.q)[1],
        ));
    }
    Ok(rows)
}

/// The rows of [`without_magnetometer`] as text.
pub fn without_magnetometer_report(rows: &[SensorRow]) -> String {
    let mut s = String::from(
        "After 30 s of the tumble:\n\n\
         sensors                               σ tilt (mrad)   σ heading (mrad)   heading error (mrad)\n",
    );
    for (name, tilt, heading, err) in rows {
        let _ = writeln!(
            s,
            "{name:36}   {:10.2}      {:12.2}       {:12.2}",
            1e3 * tilt,
            1e3 * heading,
            1e3 * err
        );
    }
    s
}
