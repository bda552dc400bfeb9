//! Listings of the chapter "Position, orientation and dead reckoning"
//! (`book/src/sensors-dead-reckoning.md`).

use std::f64::consts::{FRAC_PI_2, PI};
use std::fmt::Write;

use estimator_models::car;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use super::shared::{gauss, DEG};
use crate::figure::{dashed, panel, series, svg, with_headroom};

/// One leg of a dead-reckoning traverse: the distance the odometer counted over it and the
/// compass heading held along it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Leg {
    /// Distance travelled (m).
    pub distance: f64,
    /// Compass heading ψ (rad), clockwise from north.
    pub heading: f64,
}

// ANCHOR: sensors_odometer
/// The distance an odometer counts: `rotations` turns of a wheel of radius `radius` (m), each
/// 2πr when the wheel neither slips nor skids.
pub fn odometer_distance(rotations: f64, radius: f64) -> f64 {
    2.0 * PI * radius * rotations
}
// ANCHOR_END: sensors_odometer

// ANCHOR: sensors_dead_reckon
/// Dead reckoning in the local east–north plane: from `start` = (east, north) in metres, each
/// leg adds its change of position d (sin ψ, cos ψ) to the previous position. Returns the start
/// and every position after it.
pub fn dead_reckon(start: [f64; 2], legs: &[Leg]) -> Vec<[f64; 2]> {
    let mut p = start;
    let mut path = Vec::with_capacity(legs.len() + 1);
    path.push(p);
    for leg in legs {
        p[0] += leg.distance * leg.heading.sin();
        p[1] += leg.distance * leg.heading.cos();
        path.push(p);
    }
    path
}
// ANCHOR_END: sensors_dead_reckon

/// The course's worked traverse: 100 m at a heading of 30°, then 50 m east, then 40 m south.
pub fn worked_legs() -> [Leg; 3] {
    [
        Leg {
            distance: 100.0,
            heading: 30.0 * DEG,
        },
        Leg {
            distance: 50.0,
            heading: 90.0 * DEG,
        },
        Leg {
            distance: 40.0,
            heading: 180.0 * DEG,
        },
    ]
}

/// The course's worked traverse ([`worked_legs`]), reckoned from the origin, printed leg by leg.
pub fn dr_worked_example() -> String {
    let legs = worked_legs();
    let path = dead_reckon([0.0, 0.0], &legs);
    let mut s = String::from("leg   d (m)   heading (deg)   east (m)   north (m)\n");
    let _ = writeln!(s, "  0       -               -      0.000       0.000");
    for (i, (leg, p)) in legs.iter().zip(&path[1..]).enumerate() {
        let _ = writeln!(
            s,
            "{:>3} {:>7.1} {:>15.1} {:>10.3} {:>11.3}",
            i + 1,
            leg.distance,
            leg.heading / DEG,
            p[0],
            p[1]
        );
    }
    let back = dead_reckon(
        path[3],
        &legs
            .iter()
            .rev()
            .map(|l| Leg {
                distance: l.distance,
                heading: l.heading + PI,
            })
            .collect::<Vec<_>>(),
    );
    let home = back.last().copied().unwrap_or_default();
    let _ = writeln!(
        s,
        "Retracing the legs backwards (each heading + 180°) returns to ({:.3}, {:.3}).",
        home[0].abs(),
        home[1].abs()
    );
    s
}

/// The error sources of compass-and-odometer dead reckoning.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DrErrors {
    /// A constant compass bias δψ (rad), clockwise positive.
    pub compass_bias: f64,
    /// The odometer's scale-factor error k: it counts (1 + k) d for a distance d.
    pub odometer_scale: f64,
    /// White compass noise σ_ψ per leg (rad).
    pub compass_std: f64,
    /// White odometer noise σ_d per leg (m).
    pub odometer_std: f64,
}

impl DrErrors {
    /// No error at all.
    pub const NONE: DrErrors = DrErrors {
        compass_bias: 0.0,
        odometer_scale: 0.0,
        compass_std: 0.0,
        odometer_std: 0.0,
    };
}

/// A straight road: its length, the length of one leg (one odometer and compass reading) and its
/// true heading.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Road {
    /// Length of the road (m).
    pub length: f64,
    /// Length of one leg (m).
    pub leg: f64,
    /// True heading ψ₀ (rad, clockwise from north).
    pub heading: f64,
}

impl Road {
    /// The road of the chapter: 2 km at a heading of 60°, a reading every 2 m.
    pub const CHAPTER: Road = Road {
        length: 2000.0,
        leg: 2.0,
        heading: 60.0 * DEG,
    };

    /// The number of legs.
    pub fn legs(&self) -> usize {
        (self.length / self.leg).round() as usize
    }
}

// ANCHOR: sensors_dr_errors
/// Drives the straight `road` once with sensors of errors `e` and returns, after each leg, the
/// dead-reckoning error resolved along the track and across it (to the right), in metres.
pub fn drive_straight(road: &Road, e: &DrErrors, rng: &mut ChaCha8Rng) -> Vec<[f64; 2]> {
    let along = [road.heading.sin(), road.heading.cos()];
    let right = [road.heading.cos(), -road.heading.sin()];
    let legs: Vec<Leg> = (0..road.legs())
        .map(|_| Leg {
            distance: road.leg * (1.0 + e.odometer_scale) + e.odometer_std * gauss(rng),
            heading: road.heading + e.compass_bias + e.compass_std * gauss(rng),
        })
        .collect();
    let path = dead_reckon([0.0, 0.0], &legs);
    path[1..]
        .iter()
        .enumerate()
        .map(|(i, p)| {
            let d = (i + 1) as f64 * road.leg;
            let err = [p[0] - d * along[0], p[1] - d * along[1]];
            [
                err[0] * along[0] + err[1] * along[1],
                err[0] * right[0] + err[1] * right[1],
            ]
        })
        .collect()
}
// ANCHOR_END: sensors_dr_errors

// ANCHOR: sensors_dr_closed_forms
/// The closed forms of the dead-reckoning error after a distance `d` on a straight road with
/// legs of length `leg`: (along-track, cross-track) error of a constant compass bias δ,
/// along-track error of a scale error k, and the standard deviations of the random walks from
/// white compass noise (cross-track) and white odometer noise (along-track).
pub mod dr_closed {
    /// A compass bias δ: the whole track is turned by δ, so (d (cos δ − 1), d sin δ).
    pub fn compass_bias(d: f64, delta: f64) -> [f64; 2] {
        [d * (delta.cos() - 1.0), d * delta.sin()]
    }

    /// An odometer scale error k: k d along the track.
    pub fn odometer_scale(d: f64, k: f64) -> f64 {
        k * d
    }

    /// White compass noise σ per leg: n = d/leg independent steps of leg · sin ε across the
    /// track, Var sin ε = (1 − e^{−2σ²})/2, so σ_cross = leg √(n (1 − e^{−2σ²})/2)
    /// ≈ σ √(d · leg).
    pub fn compass_noise_std(d: f64, leg: f64, sigma: f64) -> f64 {
        let n = d / leg;
        leg * (n * (1.0 - (-2.0 * sigma * sigma).exp()) / 2.0).sqrt()
    }

    /// The mean along-track error that white compass noise leaves: each leg is shortened on
    /// average by leg (1 − E cos ε) = leg (1 − e^{−σ²/2}), so −d (1 − e^{−σ²/2}) ≈ −d σ²/2.
    pub fn compass_noise_along_mean(d: f64, sigma: f64) -> f64 {
        -d * (1.0 - (-sigma * sigma / 2.0).exp())
    }

    /// White odometer noise σ_d per leg: σ_d √(d / leg).
    pub fn odometer_noise_std(d: f64, leg: f64, sigma_d: f64) -> f64 {
        sigma_d * (d / leg).sqrt()
    }
}
// ANCHOR_END: sensors_dr_closed_forms

/// The four error sources of the chapter, one at a time: a 1° compass bias, a 0.5 % odometer
/// scale error, 2° of white compass noise per leg and 2 cm of white odometer noise per 2 m leg.
pub const DR_SOURCES: [(&str, DrErrors); 4] = [
    (
        "compass bias 1°",
        DrErrors {
            compass_bias: 1.0 * DEG,
            ..DrErrors::NONE
        },
    ),
    (
        "odometer scale 0.5 %",
        DrErrors {
            odometer_scale: 0.005,
            ..DrErrors::NONE
        },
    ),
    (
        "compass noise 2°/leg",
        DrErrors {
            compass_std: 2.0 * DEG,
            ..DrErrors::NONE
        },
    ),
    (
        "odometer noise 2 cm/leg",
        DrErrors {
            odometer_std: 0.02,
            ..DrErrors::NONE
        },
    ),
];

/// Runs of the Monte Carlo of the random dead-reckoning errors.
pub const DR_RUNS: usize = 2000;

/// The error growth on the chapter's road: for each source, after each leg, the simulated error
/// (for the random sources the RMS over [`DR_RUNS`] seeded runs, and for compass noise also the
/// mean along-track error) next to its closed form.
#[derive(Debug, Clone, PartialEq)]
pub struct DrGrowth {
    /// The distance after each leg (m).
    pub distance: Vec<f64>,
    /// Cross-track error of the compass bias: simulated, closed form.
    pub bias_cross: Vec<[f64; 2]>,
    /// Along-track error of the compass bias: simulated, closed form.
    pub bias_along: Vec<[f64; 2]>,
    /// Along-track error of the scale error: simulated, closed form.
    pub scale_along: Vec<[f64; 2]>,
    /// RMS cross-track error of compass noise: Monte Carlo, closed form.
    pub noise_cross_rms: Vec<[f64; 2]>,
    /// Mean along-track error of compass noise: Monte Carlo, closed form.
    pub noise_along_mean: Vec<[f64; 2]>,
    /// RMS along-track error of odometer noise: Monte Carlo, closed form.
    pub odometer_rms: Vec<[f64; 2]>,
    /// The number of Monte Carlo runs.
    pub runs: usize,
}

/// Computes [`DrGrowth`] on `road` with [`DR_SOURCES`], seeded by `seed`.
pub fn dr_growth(road: &Road, runs: usize, seed: u64) -> DrGrowth {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let n = road.legs();
    let distance: Vec<f64> = (1..=n).map(|i| i as f64 * road.leg).collect();
    let bias = DR_SOURCES[0].1;
    let scale = DR_SOURCES[1].1;
    let compass = DR_SOURCES[2].1;
    let odo = DR_SOURCES[3].1;
    let b = drive_straight(road, &bias, &mut rng);
    let k = drive_straight(road, &scale, &mut rng);
    let mut cross2 = vec![0.0; n];
    let mut along = vec![0.0; n];
    let mut odo2 = vec![0.0; n];
    for _ in 0..runs {
        for (i, e) in drive_straight(road, &compass, &mut rng).iter().enumerate() {
            cross2[i] += e[1] * e[1];
            along[i] += e[0];
        }
        for (i, e) in drive_straight(road, &odo, &mut rng).iter().enumerate() {
            odo2[i] += e[0] * e[0];
        }
    }
    let m = runs as f64;
    DrGrowth {
        bias_cross: (0..n)
            .map(|i| {
                [
                    b[i][1],
                    dr_closed::compass_bias(distance[i], bias.compass_bias)[1],
                ]
            })
            .collect(),
        bias_along: (0..n)
            .map(|i| {
                [
                    b[i][0],
                    dr_closed::compass_bias(distance[i], bias.compass_bias)[0],
                ]
            })
            .collect(),
        scale_along: (0..n)
            .map(|i| {
                [
                    k[i][0],
                    dr_closed::odometer_scale(distance[i], scale.odometer_scale),
                ]
            })
            .collect(),
        noise_cross_rms: (0..n)
            .map(|i| {
                [
                    (cross2[i] / m).sqrt(),
                    dr_closed::compass_noise_std(distance[i], road.leg, compass.compass_std),
                ]
            })
            .collect(),
        noise_along_mean: (0..n)
            .map(|i| {
                [
                    along[i] / m,
                    dr_closed::compass_noise_along_mean(distance[i], compass.compass_std),
                ]
            })
            .collect(),
        odometer_rms: (0..n)
            .map(|i| {
                [
                    (odo2[i] / m).sqrt(),
                    dr_closed::odometer_noise_std(distance[i], road.leg, odo.odometer_std),
                ]
            })
            .collect(),
        distance,
        runs,
    }
}

/// The distances (m) at which the chapter's table prints the growth.
pub const DR_MILESTONES: [f64; 5] = [100.0, 250.0, 500.0, 1000.0, 2000.0];

/// The table of [`DrGrowth`] at [`DR_MILESTONES`].
pub fn dr_growth_table(g: &DrGrowth) -> String {
    let mut s = format!(
        "Straight road at 60°, a reading every 2 m; random sources: {} seeded runs.\n\
         Each cell: simulated / closed form (m).\n\n",
        g.runs
    );
    let c = |v: [f64; 2]| format!("{:>7.3} / {:>7.3}", v[0], v[1]);
    let at = |d: f64| {
        g.distance
            .iter()
            .position(|&x| (x - d).abs() < 1e-9)
            .unwrap_or(g.distance.len() - 1)
    };
    s.push_str("Systematic:\n   d (m) | bias 1°: cross-track | scale 0.5 %: along-track\n");
    for &d in &DR_MILESTONES {
        let i = at(d);
        let _ = writeln!(
            s,
            "{:>8.0} | {:>20} | {:>25}",
            d,
            c(g.bias_cross[i]),
            c(g.scale_along[i])
        );
    }
    s.push_str(
        "\nRandom (white noise):\n   d (m) | compass: RMS cross | compass: mean along | \
         odometer: RMS along\n",
    );
    for &d in &DR_MILESTONES {
        let i = at(d);
        let _ = writeln!(
            s,
            "{:>8.0} | {:>18} | {:>19} | {:>19}",
            d,
            c(g.noise_cross_rms[i]),
            c(g.noise_along_mean[i]),
            c(g.odometer_rms[i]),
        );
    }
    let last = g.distance.len() - 1;
    let _ = writeln!(
        s,
        "\nThe compass bias also shortens the track: along-track {:.3} m after 2 km\n\
         (closed form {:.3} m).",
        g.bias_along[last][0], g.bias_along[last][1]
    );
    s
}

/// The compass heading ψ (clockwise from north) of the car simulator's angle θ
/// (counter-clockwise from east).
pub fn compass_heading_of(theta: f64) -> f64 {
    FRAC_PI_2 - theta
}

/// A dead-reckoned drive of the car simulator's figure-of-eight: the true path, the path
/// reckoned from its compass and an odometer, and the closed form of the systematic part.
#[derive(Debug, Clone, PartialEq)]
pub struct CarDrive {
    /// Time of each compass epoch (s).
    pub t: Vec<f64>,
    /// The true position (east, north) at each compass epoch (m).
    pub truth: Vec<[f64; 2]>,
    /// The dead-reckoned position (m).
    pub reckoned: Vec<[f64; 2]>,
    /// The closed form of the error of a compass bias δ and an odometer scale error k on any
    /// path: ((1 + k) R(δ) − I)(p − p₀), R(δ) turning clockwise by δ.
    pub closed: Vec<[f64; 2]>,
    /// The distance travelled (m).
    pub travelled: Vec<f64>,
}

/// Dead-reckons the car simulator's figure-of-eight (`laps` laps of 40 s) from a compass and an
/// odometer read at every 10 ms step: the compass is the simulator's (σ `compass_std` rad) plus
/// the bias of `e`, the odometer counts the distance of the step with the scale error and noise
/// of `e`. Each leg holds the heading read at its start, as the simulator's own steps do, so
/// with perfect sensors the reckoned path is the true one.
pub fn car_drive(laps: usize, compass_std: f64, e: &DrErrors, seed: u64) -> CarDrive {
    let cfg = car::SimConfig {
        steps: 4000 * laps + 1,
        compass_std,
        compass_every: 1,
        ..car::SimConfig::default()
    };
    let data = car::simulate(&cfg, seed);
    let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0x6f64_6f6d);
    let epochs: Vec<&car::Sample> = data.iter().filter(|s| s.compass.is_some()).collect();
    let heading = |s: &car::Sample| {
        let theta = car::heading_near(s.compass.unwrap_or(s.truth.theta), s.truth.theta);
        compass_heading_of(theta) + e.compass_bias
    };
    let mut legs = Vec::new();
    let mut travelled = vec![0.0];
    for w in epochs.windows(2) {
        let (a, b) = (&w[0].truth, &w[1].truth);
        let d = (b.x - a.x).hypot(b.y - a.y);
        travelled.push(travelled.last().copied().unwrap_or(0.0) + d);
        legs.push(Leg {
            distance: d * (1.0 + e.odometer_scale) + e.odometer_std * gauss(&mut rng),
            heading: heading(w[0]),
        });
    }
    let p0 = [epochs[0].truth.x, epochs[0].truth.y];
    let reckoned = dead_reckon(p0, &legs);
    let truth: Vec<[f64; 2]> = epochs.iter().map(|s| [s.truth.x, s.truth.y]).collect();
    let (sd, cd) = e.compass_bias.sin_cos();
    let g = 1.0 + e.odometer_scale;
    let closed = truth
        .iter()
        .map(|p| {
            let (x, y) = (p[0] - p0[0], p[1] - p0[1]);
            [g * (x * cd + y * sd) - x, g * (-x * sd + y * cd) - y]
        })
        .collect();
    CarDrive {
        t: epochs.iter().map(|s| s.t).collect(),
        truth,
        reckoned,
        closed,
        travelled,
    }
}

/// The compass bias (2°) and odometer errors (1 % scale, 1 mm of noise per 5 cm step) of the car
/// drive.
pub const CAR_ERRORS: DrErrors = DrErrors {
    compass_bias: 2.0 * DEG,
    odometer_scale: 0.01,
    compass_std: 0.0,
    odometer_std: 0.001,
};

/// The car's lap-by-lap dead-reckoning error, with its compass noise (σ 2°) and
/// [`CAR_ERRORS`], next to the closed form of the systematic part.
pub fn car_drive_report(drive: &CarDrive) -> String {
    let mut s = String::from(
        "Figure-of-eight of the car simulator, compass and odometer at 100 Hz: compass σ 2°\n\
         plus a 2° bias, odometer 1 % scale error and 1 mm of noise per 10 ms step.\n\n\
         \x20 t (s)   travelled (m)   |p - p0| (m)   error (m)   systematic closed form (m)\n",
    );
    for (i, &t) in drive.t.iter().enumerate() {
        if !(t.round() as usize).is_multiple_of(10) || (t - t.round()).abs() > 1e-6 {
            continue;
        }
        let p = drive.truth[i];
        let e = [drive.reckoned[i][0] - p[0], drive.reckoned[i][1] - p[1]];
        let _ = writeln!(
            s,
            "{:>7.0} {:>15.1} {:>14.2} {:>11.2} {:>28.2}",
            t,
            drive.travelled[i],
            (p[0] - drive.truth[0][0]).hypot(p[1] - drive.truth[0][1]),
            e[0].hypot(e[1]),
            drive.closed[i][0].hypot(drive.closed[i][1]),
        );
    }
    s
}

/// The figure of the dead-reckoning chapter: the error growth on the straight road (systematic
/// and random, simulation against closed form), and the car's reckoned figure-of-eight.
pub fn dr_figure(g: &DrGrowth, drive: &CarDrive) -> String {
    let pick = |v: &Vec<[f64; 2]>, j: usize| -> Vec<(f64, f64)> {
        let mut pts = vec![(0.0, 0.0)];
        pts.extend(
            g.distance
                .iter()
                .zip(v)
                .step_by(10)
                .map(|(&d, e)| (d, e[j])),
        );
        pts
    };
    let systematic = panel(
        "Systematic errors on a straight 2 km road: linear in distance",
        "distance travelled (m)",
        "error (m)",
        vec![
            series(
                "compass bias 1°: cross-track (simulated)",
                pick(&g.bias_cross, 0),
            ),
            dashed("d sin δ", pick(&g.bias_cross, 1)),
            series(
                "odometer scale 0.5 %: along-track (simulated)",
                pick(&g.scale_along, 0),
            ),
            dashed("k d", pick(&g.scale_along, 1)),
        ],
    );
    let random = panel(
        &format!(
            "Random errors: RMS over {} runs grows as the square root of distance",
            g.runs
        ),
        "distance travelled (m)",
        "RMS error (m)",
        vec![
            series(
                "compass noise 2°/leg: cross-track (Monte Carlo)",
                pick(&g.noise_cross_rms, 0),
            ),
            dashed("σ √(d · leg)", pick(&g.noise_cross_rms, 1)),
            series(
                "odometer noise 2 cm/leg: along-track (Monte Carlo)",
                pick(&g.odometer_rms, 0),
            ),
            dashed("σ_d √(d / leg)", pick(&g.odometer_rms, 1)),
        ],
    );
    let every = |v: &Vec<[f64; 2]>| v.iter().step_by(40).map(|p| (p[0], p[1])).collect();
    let mut car = panel(
        "The car's figure-of-eight, 3 laps, reckoned from compass and odometer",
        "east (m)",
        "north (m)",
        vec![
            series("truth", every(&drive.truth)),
            series("dead reckoning", every(&drive.reckoned)),
        ],
    );
    car.equal_axes = true;
    svg(&[
        with_headroom(systematic, 0.35),
        with_headroom(random, 0.35),
        car,
    ])
}
