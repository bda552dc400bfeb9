//! Listings of the chapter "The lever arm and dual antennas": the 18-state INS calibrating the
//! lever arm on a figure-of-eight and failing to on a straight line, and the heading and pitch
//! from the baseline between two GNSS antennas with their σ.
//!
//! Every run is simulated and seeded; `tests/lever_arm.rs` checks the outputs and their claims
//! (the figure-of-eight estimate within 3σ of the truth, the straight line's σ staying near its
//! prior, the dual-antenna σ against a Monte Carlo).
#![allow(non_snake_case)]

use std::fmt::Write;

use estimator_core::nalgebra::{Matrix3, SMatrix, SVector, Vector3};
use estimator_core::Result;
use estimator_models::lever_arm::{simulate_straight, Ins};
use estimator_models::strapdown::{simulate, Ins as Ins15, Nominal, SimConfig, Switches};

use crate::figure::{panel, plus_minus, series, svg};

/// The drive of the chapter: 130 s at 50 Hz with the default tactical IMU, GNSS at 1 Hz and the
/// default lever arm (0.5, −0.2, −1.0) m: forward, left and up of the IMU.
pub fn calibration_config() -> SimConfig {
    SimConfig {
        duration: 130.0,
        imu_rate: 50.0,
        ..SimConfig::default()
    }
}

/// The vehicle motion of a calibration run.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Path {
    /// Figures of eight (the simulator's default motion).
    FigureOfEight,
    /// A straight line at a constant 10 m/s, the attitude held.
    Straight,
}

/// The lever arm estimate and σ at one instant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LeverRecord {
    /// Time (s).
    pub t: f64,
    /// The estimate l̂ (body frame, m).
    pub estimate: Vector3<f64>,
    /// Its σ (m).
    pub sigma: Vector3<f64>,
}

/// The prior σ of the lever arm (m): what a tape measure across a car roof leaves.
pub const LEVER_PRIOR: f64 = 0.3;

/// The initial guess: the true lever arm off by 0.3 m in each component (one prior σ).
pub fn initial_guess(truth: &Vector3<f64>) -> Vector3<f64> {
    truth + Vector3::new(0.3, -0.3, 0.3)
}

/// The start of this chapter's filters: the truth at t = 0 with zero bias estimates, and the
/// strapdown part of the prior σ (0.5 m, 0.05 m/s, 5 mrad of tilt, 10 mrad of heading, the IMU's
/// bias σ).
fn start_and_prior(cfg: &SimConfig, truth: &Nominal) -> (Nominal, SVector<f64, 15>) {
    let start = Nominal {
        ba: Vector3::zeros(),
        bg: Vector3::zeros(),
        ..*truth
    };
    let strapdown = Ins15::initial_sigmas(
        0.5,
        0.05,
        0.005,
        0.01,
        cfg.noise.accel_bias.sigma(),
        cfg.noise.gyro_bias.sigma(),
    );
    (start, strapdown)
}

// ANCHOR: lever_arm_calibration
/// A calibration run on `path` (seed `seed`): the 18-state INS starts at the truth with zero
/// bias estimates and the lever arm guessed by [`initial_guess`]; it fuses the GNSS antenna
/// position and velocity at every fix through its *estimated* lever arm. A record every second.
pub fn calibrate(path: Path, seed: u64) -> Result<Vec<LeverRecord>> {
    let cfg = calibration_config();
    let data = match path {
        Path::FigureOfEight => simulate(&cfg, seed)?,
        Path::Straight => simulate_straight(&cfg, 10.0, seed)?,
    };
    let (start, strapdown) = start_and_prior(&cfg, &data[0].truth);
    let sigmas = Ins::initial_sigmas(&strapdown, LEVER_PRIOR);
    let guess = initial_guess(&cfg.lever);
    let mut ins = Ins::new(start, guess, sigmas, cfg.noise, 1e-5, Switches::ALL)?;
    let mut out = Vec::new();
    let every = cfg.imu_rate as usize;
    for (k, e) in data[..data.len() - 1].iter().enumerate() {
        if let Some(fix) = &e.gnss {
            ins.update_position(&fix.lla, &fix.position_covariance(), None)?;
            ins.update_velocity(&fix.velocity, &fix.velocity_covariance(), None)?;
        }
        if k % every == 0 {
            out.push(LeverRecord {
                t: e.t,
                estimate: ins.lever(),
                sigma: ins.lever_sigma(),
            });
        }
        ins.predict(&e.f, &e.w, cfg.imu_dt())?;
    }
    Ok(out)
}
// ANCHOR_END: lever_arm_calibration

/// The table of the two calibration runs: the estimate ± σ every 20 s and at the end, against
/// the truth.
pub fn calibration_report(eight: &[LeverRecord], straight: &[LeverRecord]) -> String {
    let truth = calibration_config().lever;
    let mut s = String::new();
    let _ = writeln!(
        s,
        "True lever arm l = ({:+.3}, {:+.3}, {:+.3}) m; initial guess off by 0.3 m per axis, prior σ {:.1} m\n",
        truth.x, truth.y, truth.z, LEVER_PRIOR
    );
    for (name, run) in [("figure of eight", eight), ("straight line", straight)] {
        let _ = writeln!(s, "{name}:");
        let _ = writeln!(
            s,
            "    t      l_x ± σ (m)         l_y ± σ (m)         l_z ± σ (m)"
        );
        let last = run.len() - 1;
        for (i, r) in run.iter().enumerate() {
            if (r.t.round() as i64) % 20 == 0 || i == last {
                let _ = writeln!(
                    s,
                    "{:5.0}   {:+.3} ± {:.3}      {:+.3} ± {:.3}      {:+.3} ± {:.3}",
                    r.t, r.estimate.x, r.sigma.x, r.estimate.y, r.sigma.y, r.estimate.z, r.sigma.z
                );
            }
        }
        let end = &run[last];
        let e = end.estimate - truth;
        let _ = writeln!(
            s,
            "  end error ({:+.3}, {:+.3}, {:+.3}) m = ({:+.1}, {:+.1}, {:+.1}) σ\n",
            e.x,
            e.y,
            e.z,
            e.x / end.sigma.x,
            e.y / end.sigma.y,
            e.z / end.sigma.z
        );
    }
    s
}

/// The figure: the error of each lever arm component with ±3σ, on the figure-of-eight (top
/// three panels) and the straight line (bottom panel, σ only).
pub fn calibration_figure(eight: &[LeverRecord], straight: &[LeverRecord]) -> String {
    let truth = calibration_config().lever;
    let mut panels = Vec::new();
    for (i, name) in ["l_x", "l_y", "l_z"].iter().enumerate() {
        let err = eight
            .iter()
            .map(|r| (r.t, r.estimate[i] - truth[i]))
            .collect();
        let bound = eight.iter().map(|r| (r.t, 3.0 * r.sigma[i])).collect();
        panels.push(panel(
            &format!("figure of eight: error of {name}"),
            "t (s)",
            "error (m)",
            vec![series("error", err), plus_minus("±3σ", bound)],
        ));
    }
    let sig = |i: usize| straight.iter().map(|r| (r.t, r.sigma[i])).collect();
    panels.push(panel(
        "straight line: σ of the lever arm (the prior is 0.3 m)",
        "t (s)",
        "σ (m)",
        vec![
            series("σ l_x", sig(0)),
            series("σ l_y", sig(1)),
            series("σ l_z", sig(2)),
        ],
    ));
    svg(&panels)
}

// ANCHOR: lever_arm_dual_antenna
/// Heading and pitch from two GNSS antennas, and their σ.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Baseline {
    /// Heading ψ of the baseline from antenna 1 to antenna 2 (rad, from north towards east).
    pub heading: f64,
    /// Pitch θ of the baseline (rad, up positive).
    pub pitch: f64,
    /// The covariance of (ψ, θ) (rad²).
    pub covariance: SMatrix<f64, 2, 2>,
}

/// The heading and pitch of the baseline b = p₂ − p₁ between two antenna positions in NED (m),
/// ψ = atan2(b_E, b_N), θ = atan2(−b_D, √(b_N² + b_E²)), with their covariance J Σ_b Jᵀ to first
/// order, Σ_b = Σ₁ + Σ₂ (independent antenna errors) and J = ∂(ψ, θ)/∂b:
///
/// ∂ψ/∂b = (−b_E, b_N, 0)/b_h², ∂θ/∂b = (b_N b_D, b_E b_D, −b_h²)/(b_h |b|²),
///
/// with b_h the horizontal length. For a level baseline of length L and the same horizontal σ_h
/// and vertical σ_v at both antennas, σ_ψ = √2 σ_h / L and σ_θ = √2 σ_v / L: a longer baseline
/// gives a proportionally better heading. Returns `None` for a vertical (or zero) baseline.
pub fn dual_antenna(
    p1: &Vector3<f64>,
    p2: &Vector3<f64>,
    cov1: &Matrix3<f64>,
    cov2: &Matrix3<f64>,
) -> Option<Baseline> {
    let b = p2 - p1;
    let bh2 = b.x * b.x + b.y * b.y;
    let bh = bh2.sqrt();
    let n2 = bh2 + b.z * b.z;
    if !(bh > 0.0 && bh.is_finite()) {
        return None;
    }
    let J = SMatrix::<f64, 2, 3>::new(
        -b.y / bh2,
        b.x / bh2,
        0.0,
        b.x * b.z / (bh * n2),
        b.y * b.z / (bh * n2),
        -bh2 / (bh * n2),
    );
    let P = J * (cov1 + cov2) * J.transpose();
    Some(Baseline {
        heading: b.y.atan2(b.x),
        pitch: (-b.z).atan2(bh),
        covariance: (P + P.transpose()) * 0.5,
    })
}
// ANCHOR_END: lever_arm_dual_antenna

/// The dual-antenna σ of heading and pitch, first order, against a Monte Carlo of `runs` draws
/// of independent antenna errors (σ_h horizontal, σ_v vertical per antenna) for baselines of
/// several lengths at heading `heading` and pitch `pitch`: rows of (L, σ_ψ, MC σ_ψ, σ_θ, MC σ_θ).
pub fn dual_antenna_table(
    lengths: &[f64],
    heading: f64,
    pitch: f64,
    sigma_h: f64,
    sigma_v: f64,
    runs: usize,
    seed: u64,
) -> Vec<[f64; 5]> {
    use rand::{Rng, SeedableRng};
    use rand_distr::StandardNormal;
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let cov = Matrix3::from_diagonal(&Vector3::new(sigma_h, sigma_h, sigma_v).map(|s| s * s));
    let mut rows = Vec::new();
    for &L in lengths {
        let b = Vector3::new(
            L * pitch.cos() * heading.cos(),
            L * pitch.cos() * heading.sin(),
            -L * pitch.sin(),
        );
        let p1 = Vector3::new(100.0, -50.0, 3.0);
        let p2 = p1 + b;
        let first = dual_antenna(&p1, &p2, &cov, &cov).expect("a horizontal baseline");
        let (mut s_psi, mut s_theta) = (0.0, 0.0);
        for _ in 0..runs {
            let mut noise = || {
                Vector3::new(sigma_h, sigma_h, sigma_v)
                    .map(|s| s * rng.sample::<f64, _>(StandardNormal))
            };
            let (n1, n2) = (noise(), noise());
            let d = dual_antenna(&(p1 + n1), &(p2 + n2), &cov, &cov).expect("horizontal");
            let dpsi = (d.heading - first.heading + std::f64::consts::PI)
                .rem_euclid(2.0 * std::f64::consts::PI)
                - std::f64::consts::PI;
            s_psi += dpsi * dpsi;
            s_theta += (d.pitch - first.pitch).powi(2);
        }
        rows.push([
            L,
            first.covariance[(0, 0)].sqrt(),
            (s_psi / runs as f64).sqrt(),
            first.covariance[(1, 1)].sqrt(),
            (s_theta / runs as f64).sqrt(),
        ]);
    }
    rows
}

/// The dual-antenna table as text, with the heading σ from the GNSS velocity at a few speeds
/// for comparison (σ_v / speed, σ_v = 0.05 m/s).
pub fn dual_antenna_report(rows: &[[f64; 5]], sigma_h: f64, sigma_v: f64, runs: usize) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "Two RTK antennas, σ {:.0} mm horizontal and {:.0} mm vertical each, baseline at heading 30°, pitch 2°",
        1e3 * sigma_h,
        1e3 * sigma_v
    );
    let _ = writeln!(s, "first-order σ against a Monte Carlo of {runs} draws:\n");
    let _ = writeln!(
        s,
        "  L (m)   σ_ψ (mrad)  MC σ_ψ    σ_ψ (°)    σ_θ (mrad)  MC σ_θ"
    );
    for r in rows {
        let _ = writeln!(
            s,
            "{:6.2}    {:8.3}   {:8.3}   {:7.3}    {:8.3}   {:8.3}",
            r[0],
            1e3 * r[1],
            1e3 * r[2],
            r[1].to_degrees(),
            1e3 * r[3],
            1e3 * r[4]
        );
    }
    let _ = writeln!(
        s,
        "\nFor comparison, the heading from a GNSS velocity of σ 0.05 m/s per axis (σ_ψ = σ_v / speed):"
    );
    for speed in [0.0f64, 0.5, 2.0, 10.0] {
        let sigma = 0.05 / speed;
        if sigma.is_finite() {
            let _ = writeln!(
                s,
                "  {speed:5.1} m/s: σ_ψ {:8.2} mrad ({:.2}°)",
                1e3 * sigma,
                sigma.to_degrees()
            );
        } else {
            let _ = writeln!(s, "  {speed:5.1} m/s: no heading at all (standing still)");
        }
    }
    s
}

/// One row of [`known_ignored_estimated`]: the name, the RMS horizontal error (m), the mean NIS
/// of the position fixes and of the velocity fixes.
pub type LeverRow = (&'static str, f64, f64, f64);

/// The three ways to treat the lever arm on the same figure-of-eight drive: the 15-state INS
/// with the lever arm known exactly, the 15-state INS with it ignored (l = 0), and the 18-state
/// INS estimating it from the guess of [`initial_guess`]. Each row: the name, the RMS horizontal
/// error of the IMU position over the last 60 s (m), and the mean NIS of the position and of the
/// velocity fixes over the last 60 s (3 each for a consistent filter).
pub fn known_ignored_estimated(seed: u64) -> Result<Vec<LeverRow>> {
    let cfg = calibration_config();
    let data = simulate(&cfg, seed)?;
    let (start, strapdown) = start_and_prior(&cfg, &data[0].truth);
    let late = |t: f64| t >= cfg.duration - 60.0;
    let mut rows = Vec::new();
    for (name, lever) in [("known", cfg.lever), ("ignored (l = 0)", Vector3::zeros())] {
        let mut ins = Ins15::new(start, strapdown, cfg.noise, Switches::ALL)?;
        let (mut sq, mut n, mut nis, mut nis_v) = (0.0, 0, 0.0, 0.0);
        for e in &data[..data.len() - 1] {
            if let Some(fix) = &e.gnss {
                let p = ins.update_position(&fix.lla, &fix.position_covariance(), &lever, None)?;
                let v =
                    ins.update_velocity(&fix.velocity, &fix.velocity_covariance(), &lever, None)?;
                if late(e.t) {
                    nis += p.innovation().nis;
                    nis_v += v.innovation().nis;
                    sq += ins
                        .error_against(&e.truth)
                        .fixed_rows::<2>(0)
                        .norm_squared();
                    n += 1;
                }
            }
            ins.predict(&e.f, &e.w, cfg.imu_dt())?;
        }
        rows.push((
            name,
            (sq / n as f64).sqrt(),
            nis / n as f64,
            nis_v / n as f64,
        ));
    }
    let sigmas = Ins::initial_sigmas(&strapdown, LEVER_PRIOR);
    let mut ins = Ins::new(
        start,
        initial_guess(&cfg.lever),
        sigmas,
        cfg.noise,
        1e-5,
        Switches::ALL,
    )?;
    let (mut sq, mut n, mut nis, mut nis_v) = (0.0, 0, 0.0, 0.0);
    for e in &data[..data.len() - 1] {
        if let Some(fix) = &e.gnss {
            let p = ins.update_position(&fix.lla, &fix.position_covariance(), None)?;
            let v = ins.update_velocity(&fix.velocity, &fix.velocity_covariance(), None)?;
            if late(e.t) {
                nis += p.innovation().nis;
                nis_v += v.innovation().nis;
                let err = ins.error_against(&e.truth, &cfg.lever);
                sq += err.fixed_rows::<2>(0).norm_squared();
                n += 1;
            }
        }
        ins.predict(&e.f, &e.w, cfg.imu_dt())?;
    }
    rows.push((
        "estimated (18 states)",
        (sq / n as f64).sqrt(),
        nis / n as f64,
        nis_v / n as f64,
    ));
    Ok(rows)
}

/// The rows of [`known_ignored_estimated`] as a table.
pub fn known_ignored_estimated_report(rows: &[LeverRow]) -> String {
    let mut s = String::from(
        "Figure of eight, 130 s, lever arm (0.5, −0.2, −1.0) m; over the last 60 s:\n\n\
         lever arm                 RMS horizontal error    mean NIS of the fixes\n\
         \x20                         of the IMU (m)         position   velocity\n",
    );
    for (name, rms, nis, nis_v) in rows {
        let _ = writeln!(
            s,
            "{name:24}  {rms:10.3}              {nis:7.2}    {nis_v:7.2}"
        );
    }
    s
}
