//! UWB: two-way ranging with imperfect clocks, and an EKF on UWB ranges declared with `#[model]`.

use std::fmt::Write;

use estimator_core::nalgebra::{Matrix2, SMatrix, Vector1, Vector2};
use estimator_core::{model, Ekf, Process, Result};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use super::multilateration::hall_anchors;
use super::path_loss::gauss;
use crate::figure::{panel, plus_minus, series, svg};

/// The speed of light (m/s).
pub const SPEED_OF_LIGHT: f64 = 299_792_458.0;

// ANCHOR: radio_twr
/// Single-sided two-way ranging: A times the round trip on its clock, B times its reply on
/// its own; half the difference is the time of flight (s).
pub fn ss_twr(t_round: f64, t_reply: f64) -> f64 {
    0.5 * (t_round - t_reply)
}

/// Double-sided two-way ranging: A polls, B replies, A replies again. A times its round 1 and
/// reply 2, B its reply 1 and round 2, each on its own clock. The clocks' rate errors cancel to
/// first order, whatever the two reply times (s).
pub fn ds_twr(t_round1: f64, t_reply1: f64, t_round2: f64, t_reply2: f64) -> f64 {
    (t_round1 * t_round2 - t_reply1 * t_reply2) / (t_round1 + t_round2 + t_reply1 + t_reply2)
}
// ANCHOR_END: radio_twr

/// The time stamps of one double-sided exchange over a time of flight `tof` (s), with the
/// replies waiting `reply` (s, true time) and the clocks of A and B running fast by `ppm`
/// (parts per million): a clock that runs fast by e reads an interval T as (1 + e) T.
/// Returns (round 1 by A, reply 1 by B, round 2 by B, reply 2 by A).
pub fn twr_timestamps(tof: f64, reply: (f64, f64), ppm: (f64, f64)) -> (f64, f64, f64, f64) {
    let (ea, eb) = (ppm.0 * 1e-6, ppm.1 * 1e-6);
    (
        (1.0 + ea) * (2.0 * tof + reply.0),
        (1.0 + eb) * reply.0,
        (1.0 + eb) * (2.0 * tof + reply.1),
        (1.0 + ea) * reply.1,
    )
}

/// The clock pairs (ppm) of the chapter's TWR table.
pub const TWR_CLOCKS: [(f64, f64); 5] = [
    (0.0, 0.0),
    (2.0, -2.0),
    (10.0, -10.0),
    (20.0, 0.0),
    (-15.0, 5.0),
];

/// The replies of the chapter's TWR table: 300 µs and 500 µs (true time).
pub const TWR_REPLIES: (f64, f64) = (300e-6, 500e-6);

/// The range error of single- and double-sided TWR at 10 m for each clock pair of
/// [`TWR_CLOCKS`], as the chapter prints it.
pub fn twr_table() -> String {
    let d = 10.0;
    let tof = d / SPEED_OF_LIGHT;
    let mut s = format!(
        "UWB two-way ranging at d = {d} m (time of flight {:.3} ns), replies {:.0} µs and {:.0} µs\n",
        tof * 1e9,
        TWR_REPLIES.0 * 1e6,
        TWR_REPLIES.1 * 1e6
    );
    let _ = writeln!(
        s,
        "clock A, B (ppm)   single-sided error (m)  double-sided error (mm)"
    );
    for (ea, eb) in TWR_CLOCKS {
        let (r1, p1, r2, p2) = twr_timestamps(tof, TWR_REPLIES, (ea, eb));
        let ss = SPEED_OF_LIGHT * ss_twr(r1, p1) - d;
        let ds = SPEED_OF_LIGHT * ds_twr(r1, p1, r2, p2) - d;
        // In millimetres, rounded first so that a rounding residue does not print as −0.
        let ds_mm = (ds * 1e7).round() / 1e4 + 0.0;
        let _ = writeln!(
            s,
            "{:>7} {:>+5}   {:>22.4} {:>24.4}",
            format!("{ea:+}"),
            eb,
            ss,
            ds_mm
        );
    }
    s
}

// ANCHOR: radio_uwb_model
/// A UWB tag walking in the hall: constant velocity, ranges to anchors (two-way ranging) and
/// range differences (TDoA).
#[model]
pub mod uwb_tag {
    use estimator_core::nalgebra::Vector2;

    /// Position and velocity of the tag.
    pub struct State {
        /// Position (m).
        pub p: Vector2<f64>,
        /// Velocity (m/s).
        pub v: Vector2<f64>,
    }

    /// The unknown acceleration over a step (a walking person: σ = 0.5 m/s² per axis).
    pub struct Input {
        /// Acceleration (m/s²).
        #[noise(std = 0.5)]
        pub a: Vector2<f64>,
    }

    /// Constant velocity with the acceleration held over the step.
    #[process]
    pub fn step(x: &State, u: &Input, dt: f64) -> State {
        State {
            p: x.p + x.v * dt + u.a * (0.5 * dt * dt),
            v: x.v + u.a * dt,
        }
    }

    /// Two-way ranging to an anchor: the range (σ = 0.1 m).
    #[measurement(std = 0.1)]
    pub fn range(x: &State, anchor: &Vector2<f64>) -> f64 {
        (x.p - anchor).norm()
    }

    /// TDoA: the difference of the ranges to anchor `a` and to the reference anchor `b`.
    #[measurement(std = 0.15)]
    pub fn tdoa(x: &State, a: &Vector2<f64>, b: &Vector2<f64>) -> f64 {
        (x.p - a).norm() - (x.p - b).norm()
    }
}
// ANCHOR_END: radio_uwb_model

/// The Jacobian page of [`uwb_tag`], from its `SYMBOLIC`.
pub fn uwb_jacobians() -> String {
    let mut s = String::new();
    s.push_str(crate::jacobians::PATTERN_LEGEND);
    crate::jacobians::case_section(&mut s, "The UWB tag", "uwb_tag", uwb_tag::SYMBOLIC);
    s
}

/// One run of the UWB EKF: per step the time, the position error and the position covariance.
pub type UwbRun = Vec<(f64, Vector2<f64>, Matrix2<f64>)>;

// ANCHOR: radio_uwb_run
/// The tag walks a circle of radius 6 m about the hall's centre at 1 m/s, with a random
/// acceleration; the filter predicts at 10 Hz and fuses the range to each of the four anchors
/// (σ = 0.1 m) at every step, one after the other. `steps` steps, seeded.
pub fn uwb_run(steps: usize, seed: u64) -> Result<UwbRun> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let dt = 0.1;
    let anchors = hall_anchors();
    let noise = uwb_tag::Step.default_noise();
    let sa = noise.input_variance[0].sqrt();
    let params = uwb_tag::StepParams { dt };
    // The truth starts on the circle, moving along it.
    let mut truth = uwb_tag::State {
        p: Vector2::new(16.0, 10.0),
        v: Vector2::new(0.0, 1.0),
    };
    let x0 = truth.to_vector()
        + SMatrix::<f64, 4, 1>::from_fn(|i, _| gauss(&mut rng, if i < 2 { 1.0 } else { 0.3 }));
    let P0 = SMatrix::<f64, 4, 4>::from_diagonal(&SMatrix::<f64, 4, 1>::new(1.0, 1.0, 0.09, 0.09));
    let mut ekf = Ekf::new(x0, P0)?;
    let r_std = 0.1;
    let mut out = Vec::with_capacity(steps);
    for k in 1..=steps {
        // Truth: centripetal acceleration to keep to the circle, plus the random one.
        let centre = Vector2::new(10.0, 10.0);
        let a_c = (centre - truth.p).normalize() * (truth.v.norm_squared() / 6.0);
        let u = uwb_tag::Input {
            a: a_c + Vector2::new(gauss(&mut rng, sa), gauss(&mut rng, sa)) * 0.2,
        };
        truth = uwb_tag::step(&truth, &u, dt);
        // The filter does not know the centripetal part: it is in its process noise.
        ekf.predict(&uwb_tag::Step, &Vector2::zeros(), &params, &noise)?;
        for a in &anchors {
            let z = Vector1::new((truth.p - a).norm() + gauss(&mut rng, r_std));
            ekf.update_default(&uwb_tag::Range, &z, &uwb_tag::RangeParams { anchor: *a })?;
        }
        let e = ekf.state().fixed_rows::<2>(0) - truth.p;
        out.push((
            k as f64 * dt,
            e,
            ekf.covariance().fixed_view::<2, 2>(0, 0).into_owned(),
        ));
    }
    Ok(out)
}
// ANCHOR_END: radio_uwb_run

/// The UWB EKF figure: x and y errors and ±3σ, seed 5, 30 s.
pub fn uwb_figure() -> Result<String> {
    let run = uwb_run(300, 5)?;
    let panels = (0..2)
        .map(|c| {
            let e = run.iter().map(|(t, e, _)| (*t, e[c])).collect();
            let s: Vec<(f64, f64)> = run
                .iter()
                .map(|(t, _, P)| (*t, 3.0 * P[(c, c)].sqrt()))
                .collect();
            panel(
                &format!("UWB EKF, {} error and ±3σ", ["x", "y"][c]),
                "t (s)",
                &format!("{} error (m)", ["x", "y"][c]),
                vec![series("error", e), plus_minus("±3σ", s)],
            )
        })
        .collect::<Vec<_>>();
    Ok(svg(&panels))
}

/// The UWB EKF over seeded runs: the mean position NEES (2 degrees of freedom) over every step
/// of every run, and the share of the x and y errors inside their ±3σ.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct UwbConsistency {
    /// The seeds run (first, count) and the steps of each run.
    pub runs: (u64, u64, usize),
    /// Mean position NEES over all steps of all runs.
    pub mean_nees: f64,
    /// Share of the x and y errors inside ±3σ.
    pub inside_3sigma: f64,
}

/// Runs [`uwb_run`] for `count` seeds from `first`, `steps` steps each.
///
/// # Errors
///
/// What [`uwb_run`] returns.
pub fn uwb_consistency(first: u64, count: u64, steps: usize) -> Result<UwbConsistency> {
    let (mut nees, mut inside, mut n) = (0.0, 0usize, 0usize);
    for seed in first..first + count {
        for (_, e, P) in uwb_run(steps, seed)? {
            nees += P
                .try_inverse()
                .map_or(f64::INFINITY, |Pi| (e.transpose() * Pi * e)[(0, 0)]);
            inside += (0..2)
                .filter(|&c| e[c].abs() <= 3.0 * P[(c, c)].sqrt())
                .count();
            n += 1;
        }
    }
    Ok(UwbConsistency {
        runs: (first, count, steps),
        mean_nees: nees / n as f64,
        inside_3sigma: inside as f64 / (2 * n) as f64,
    })
}

/// The consistency of the UWB EKF as the chapter prints it.
pub fn uwb_consistency_report(c: &UwbConsistency) -> String {
    format!(
        "UWB EKF, {} seeded runs of {} steps (10 Hz, seeds {}..{}):\n\
         mean position NEES {:.3} (2 states; a consistent filter averages 2)\n\
         x and y errors inside ±3σ: {:.2} %\n",
        c.runs.1,
        c.runs.2,
        c.runs.0,
        c.runs.0 + c.runs.1 - 1,
        c.mean_nees,
        100.0 * c.inside_3sigma
    )
}
