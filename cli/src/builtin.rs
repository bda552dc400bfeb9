//! The ready-made `#[model]` models of the `estimator` program, each registered with
//! [`entry!`](crate::entry!) as a user's own model would be, with its simulator, default x₀,
//! P₀ and tuning: the crane (four models), the car (four) and the GNSS receiver `gnss-pv`.

use estimator_core::nalgebra::SMatrix;
use estimator_core::{Layout, Process};
use estimator_models::gnss::pseudorange::{self as pr, pv};
use estimator_models::{car, crane};

use crate::entry;
use crate::entry::{Entry, Param, SensorSpec};
use crate::registry::{columns, steps, Sim, SimOptions};
use crate::CliError;

/// The ready-made `#[model]` models, in the order `list` shows them.
pub fn all() -> Vec<Entry> {
    vec![
        crane_stationary(),
        crane_constant_velocity(),
        crane_accelerating(),
        crane_four_state(),
        car_compass(),
        car_mounted(),
        car_gyro(),
        car_both(),
        gnss_pv(),
    ]
}

// ---------------------------------------------------------------------------------------------
// The crane.

fn range() -> SensorSpec {
    SensorSpec::new("range").columns(&["range"], &["m"])
}

/// The accelerating crane: d, v, accelerometer bias b; the accelerometer as input.
fn crane_accelerating() -> Entry {
    let cfg = crane::SimConfig::default();
    entry!(
        crane::crane,
        name = "crane",
        description = "the accelerating crane: distance, speed and accelerometer bias; \
                       the accelerometer as the input, the laser range at 10 Hz",
        sensor = range().sigma(&[cfg.range_std]),
        sigma0 = [10.0, 1.0, 0.2],
        q = [cfg.accel_std],
        random_walk = [0.0; 3],
        simulate = sim_crane_accelerating,
    )
}

/// The four-state crane: d, v, a, b with the laser and the accelerometer as measurements.
fn crane_four_state() -> Entry {
    entry!(
        crane::four_state,
        name = "crane-four-state",
        description = "the crane with distance, speed, acceleration and accelerometer bias; \
                       the laser (10 Hz) and the accelerometer (100 Hz) both as measurements",
        state_units = &["m", "m/s", "m/s²", "m/s²"],
        sensor = range(),
        sensor = SensorSpec::new("accelerometer").columns(&["f"], &["m/s²"]),
        sigma0 = [10.0, 1.0, 0.5, 0.2],
        simulate = sim_crane_four_state,
    )
}

/// The stationary crane: the distance alone, constant; the laser at 10 Hz.
fn crane_stationary() -> Entry {
    entry!(
        crane::stationary,
        name = "crane-stationary",
        description = "the crane standing still: the distance alone, constant; the laser \
                       range at 10 Hz (the filter averages the readings)",
        state_units = &["m"],
        sensor = range(),
        sigma0 = [10.0],
        simulate = sim_crane_stationary,
    )
}

/// The constant-velocity crane: distance and speed, the speed a random walk; the laser at 10 Hz.
fn crane_constant_velocity() -> Entry {
    entry!(
        crane::constant_velocity,
        name = "crane-constant-velocity",
        description = "the crane at a nearly constant speed: distance and speed (a random \
                       walk); the laser range at 10 Hz; simulated on the model's own process",
        state_units = &["m", "m/s"],
        sensor = range(),
        sigma0 = [10.0, 1.0],
        simulate = sim_crane_constant_velocity,
    )
}

// ---------------------------------------------------------------------------------------------
// The car.

const CAR7_UNITS: &[&str] = &["m", "m", "rad", "m/s²", "m/s²", "m/s", "m/s"];
const CAR8_UNITS: &[&str] = &["m", "m", "rad", "m/s²", "m/s²", "m/s", "m/s", "rad/s"];
const ACCEL_UNITS: &[&str] = &["m/s²", "m/s²"];
const ACCEL_GYRO_UNITS: &[&str] = &["m/s²", "m/s²", "rad/s"];

fn ranges() -> SensorSpec {
    SensorSpec::new("ranges").columns(&["d1", "d2", "d3", "d4"], &["m"; 4])
}

fn heading() -> SensorSpec {
    SensorSpec::new("heading").columns(&["heading"], &["rad"])
}

fn stations() -> Param {
    Param::tuning("stations", stations_default(), STATIONS_DOC)
}

/// The car's initial state: the simulator's start (at (−6.4, −5.2) m heading east at 5 m/s,
/// biases unknown); its σ.
const CAR_X0: [f64; 8] = [-6.4, -5.2, 0.0, 0.0, 0.0, 5.0, 0.0, 0.0];
const CAR_SIGMA0: [f64; 8] = [1.0, 1.0, 0.1, 0.2, 0.2, 0.5, 0.5, 0.02];

/// The first seven components of a car vector (case 1 has no gyro bias).
fn first7(v: [f64; 8]) -> [f64; 7] {
    let mut w = [0.0; 7];
    w.copy_from_slice(&v[..7]);
    w
}

/// Case 1: ranges and compass, the accelerometer as input.
fn car_compass() -> Entry {
    entry!(
        car::compass,
        name = "car-compass",
        description = "the car, case 1: position, heading, accelerometer biases, velocity; \
                       the 2-axis accelerometer as input, ranges to four stations and a \
                       compass (10 Hz each)",
        state_units = CAR7_UNITS,
        input_units = ACCEL_UNITS,
        sensors = &["ranges", "heading"],
        sensor = ranges(),
        sensor = heading(),
        param = stations(),
        x0 = first7(CAR_X0),
        sigma0 = first7(CAR_SIGMA0),
        simulate = sim_car_compass,
    )
}

/// Case 1 with the accelerometer mounted at a known angle α to the car frame.
fn car_mounted() -> Entry {
    let mut x0 = first7(CAR_X0);
    // The simulated car starts at its `speed`, 1 m/s along the heading.
    x0[5] = 1.0;
    entry!(
        car::mounted,
        name = "car-mounted",
        description = "the car, case 1 with the accelerometer mounted at a known angle \
                       (params.alpha) to the car frame; ranges to four stations and the \
                       compass as one 10 Hz sample; simulated on the model's own process \
                       (heading a random walk, the car sliding)",
        state_units = CAR7_UNITS,
        input_units = ACCEL_UNITS,
        sensor = SensorSpec::new("ranges_and_heading").columns(
            &["d1", "d2", "d3", "d4", "heading"],
            &["m", "m", "m", "m", "rad"]
        ),
        param = Param::tuning(
            "alpha",
            [MOUNTING],
            "mounting angle α of the accelerometer's axes to the car frame (rad)",
        ),
        param = stations(),
        x0 = x0,
        sigma0 = first7(CAR_SIGMA0),
        simulate = sim_car_mounted,
    )
}

/// Case 2: ranges, the accelerometer and the gyro as inputs.
fn car_gyro() -> Entry {
    entry!(
        car::gyro,
        name = "car-gyro",
        description = "the car, case 2: case 1's states and the gyro bias; the accelerometer \
                       and the gyro as inputs, ranges to four stations (10 Hz)",
        state_units = CAR8_UNITS,
        input_units = ACCEL_GYRO_UNITS,
        sensor = ranges(),
        param = stations(),
        x0 = CAR_X0,
        sigma0 = CAR_SIGMA0,
        simulate = sim_car_gyro,
    )
}

/// Case 3: ranges, gyro and compass.
fn car_both() -> Entry {
    entry!(
        car::both,
        name = "car-both",
        description = "the car, case 3: case 2 with the compass as well",
        state_units = CAR8_UNITS,
        input_units = ACCEL_GYRO_UNITS,
        sensors = &["ranges", "heading"],
        sensor = ranges(),
        sensor = heading(),
        param = stations(),
        x0 = CAR_X0,
        sigma0 = CAR_SIGMA0,
        simulate = sim_car_both,
    )
}

// ---------------------------------------------------------------------------------------------
// GNSS: the constant-velocity receiver with pseudoranges and range rates.

/// The receiver of `gnss::pseudorange`: ECEF position and velocity, clock bias and drift; one
/// row per satellite and epoch, the satellite's position and velocity in the row.
fn gnss_pv() -> Entry {
    let cfg = pr::SimConfig::default();
    let n = pr::ProcessNoiseDensities::default();
    let mut x0 = [0.0; 8];
    x0.copy_from_slice(cfg.x0.as_slice());
    entry!(
        pv,
        name = "gnss-pv",
        description = "GNSS receiver, constant velocity: ECEF position and velocity, clock \
                       bias and drift (as lengths); one row per satellite and epoch with its \
                       pseudorange, range rate and ECEF position and velocity; exact \
                       discrete Q from the random-walk densities",
        state_units = &["m", "m", "m", "m/s", "m/s", "m/s", "m", "m/s"],
        sensor = SensorSpec::new("pseudorange")
            .columns(&["pseudorange"], &["m"])
            .sigma(&[cfg.pseudorange_std]),
        sensor = SensorSpec::new("range_rate")
            .columns(&["range_rate"], &["m/s"])
            .sigma(&[cfg.range_rate_std]),
        param = Param::row("sat", &["sat_x", "sat_y", "sat_z"], &["m"; 3]),
        param = Param::row("sat_vel", &["sat_vx", "sat_vy", "sat_vz"], &["m/s"; 3]),
        x0 = x0,
        sigma0 = [30.0, 30.0, 30.0, 1.0, 1.0, 1.0, 100.0, 5.0],
        random_walk = [
            0.0,
            0.0,
            0.0,
            n.q_v.sqrt(),
            n.q_v.sqrt(),
            n.q_v.sqrt(),
            n.s_b.sqrt(),
            n.s_d.sqrt(),
        ],
        exact_q = gnss_pv_q,
        simulate = sim_gnss_pv,
    )
}

/// The exact discrete Q of `gnss-pv` over dt from every random-walk σ: per axis i the
/// velocity's density σ(v[i])² in [`pr::discrete_q`]'s closed form, plus the position's own
/// random walk σ(p[i])² dt, and the clock's (b, d) block as there.
#[allow(non_snake_case)]
fn gnss_pv_q(dt: f64, rw: &[f64]) -> SMatrix<f64, 8, 8> {
    let s2 = |i: usize| rw.get(i).map_or(0.0, |s| s * s);
    let clock = pr::ProcessNoiseDensities {
        q_v: 0.0,
        s_b: s2(6),
        s_d: s2(7),
    };
    let mut Q = pr::discrete_q(dt, &clock);
    let (dt2, dt3) = (dt * dt, dt * dt * dt);
    for i in 0..3 {
        let q = s2(i + 3);
        Q[(i, i)] = q * dt3 / 3.0 + s2(i) * dt;
        Q[(i, i + 3)] = q * dt2 / 2.0;
        Q[(i + 3, i)] = q * dt2 / 2.0;
        Q[(i + 3, i + 3)] = q * dt;
    }
    Q
}

// ---------------------------------------------------------------------------------------------
// The simulators.

/// Steps of the crane simulator for `duration` at its dt.
fn crane_sim(opts: &SimOptions) -> Result<Vec<crane::Sample>, CliError> {
    let mut cfg = crane::SimConfig::default();
    cfg.steps = steps(opts.duration, cfg.dt)?;
    Ok(crane::simulate(&cfg, opts.seed))
}

/// The crane simulator's samples for `duration`, standing still.
fn crane_sim_stationary(opts: &SimOptions) -> Result<Vec<crane::Sample>, CliError> {
    let mut cfg = crane::SimConfig {
        accel_amplitude: 0.0,
        v0: 0.0,
        ..crane::SimConfig::default()
    };
    cfg.steps = steps(opts.duration, cfg.dt)?;
    Ok(crane::simulate(&cfg, opts.seed))
}

/// The car's station coordinates, row by row (x of stations 1–4, then y).
fn stations_default() -> Vec<f64> {
    let s = car::SimConfig::default().stations;
    (0..2)
        .flat_map(|r| (0..4).map(move |c| s[(r, c)]))
        .collect()
}

const STATIONS_DOC: &str = "the four range stations (m): x of stations 1–4, then y of stations 1–4";

/// The car simulator's samples for `duration`.
fn car_sim(opts: &SimOptions) -> Result<Vec<car::Sample>, CliError> {
    let mut cfg = car::SimConfig::default();
    cfg.steps = steps(opts.duration, cfg.dt)?;
    Ok(car::simulate(&cfg, opts.seed))
}

/// A car log: inputs a1, a2 (and w), sensors ranges (and heading), truth of `states`.
fn car_rows(
    opts: &SimOptions,
    gyro: bool,
    compass: bool,
    truth: fn(&car::Truth) -> Vec<f64>,
) -> Result<Vec<Vec<Option<f64>>>, CliError> {
    Ok(car_sim(opts)?
        .iter()
        .map(|s| {
            let mut r = vec![Some(s.t), Some(s.accel[0]), Some(s.accel[1])];
            if gyro {
                r.push(Some(s.gyro));
            }
            let ranges = s.ranges.filter(|_| !opts.out(s.t));
            for i in 0..4 {
                r.push(ranges.map(|d| d[i]));
            }
            if compass {
                r.push(s.compass);
            }
            r.extend(truth(&s.truth).into_iter().map(Some));
            r
        })
        .collect())
}

/// The mounting angle α of `car-mounted`'s simulated accelerometer (rad), the default of
/// `params.alpha`.
const MOUNTING: f64 = 0.3;

/// The simulator of `car-mounted`: the models' own process ([`car::Motion::Model`], the
/// heading a random walk of the model's declared σ, the force independent of it) with the
/// accelerometer mounted at [`MOUNTING`]; the figure-of-eight's force is correlated with a
/// heading the filter takes for a random walk (see [`car::Motion::FigureOfEight`]).
fn car_mounted_config(opts: &SimOptions) -> Result<car::SimConfig, CliError> {
    let mut cfg = car::SimConfig {
        motion: car::Motion::Model {
            amplitude: [1.0, 0.5],
            period: [7.0, 11.0],
        },
        speed: 1.0,
        heading_walk: 0.1,
        mounting: MOUNTING,
        ..car::SimConfig::default()
    };
    cfg.steps = steps(opts.duration, cfg.dt)?;
    Ok(cfg)
}

fn car_truth8(t: &car::Truth) -> Vec<f64> {
    vec![t.x, t.y, t.theta, t.b1, t.b2, t.vx, t.vy, t.bg]
}

/// A crane log of the simulator `sim`: of each sample the data `cells` with its range (none in
/// an outage), then the `truth` of the model's state `S`.
fn crane_log<S: Layout>(
    opts: &SimOptions,
    sim: fn(&SimOptions) -> Result<Vec<crane::Sample>, CliError>,
    data: &[&str],
    cells: impl Fn(&crane::Sample, Option<f64>) -> Vec<Option<f64>>,
    truth: impl Fn(&crane::Sample) -> Vec<f64>,
) -> Result<Sim, CliError> {
    let row = |s: &crane::Sample| {
        let mut r = cells(s, s.range.filter(|_| !opts.out(s.t)));
        r.extend(truth(s).into_iter().map(Some));
        r
    };
    Ok(Sim {
        columns: columns(data, S::NAMES),
        rows: sim(opts)?.iter().map(row).collect(),
    })
}

fn sim_crane_accelerating(opts: &SimOptions) -> Result<Sim, CliError> {
    use crane::crane as m;
    let b = crane::SimConfig::default().accel_bias;
    let cells = |s: &crane::Sample, range| vec![Some(s.t), Some(s.accel), range];
    let truth = |s: &crane::Sample| vec![s.d, s.v, b];
    crane_log::<m::State>(opts, crane_sim, &["t", "f", "range"], cells, truth)
}

fn sim_crane_four_state(opts: &SimOptions) -> Result<Sim, CliError> {
    use crane::four_state as m;
    let b = crane::SimConfig::default().accel_bias;
    let cells = |s: &crane::Sample, range| vec![Some(s.t), range, Some(s.accel)];
    let truth = |s: &crane::Sample| vec![s.d, s.v, s.a, b];
    crane_log::<m::State>(opts, crane_sim, &["t", "range", "f"], cells, truth)
}

fn sim_crane_stationary(opts: &SimOptions) -> Result<Sim, CliError> {
    use crane::stationary as m;
    let cells = |s: &crane::Sample, range| vec![Some(s.t), range];
    let truth = |s: &crane::Sample| vec![s.d];
    crane_log::<m::State>(opts, crane_sim_stationary, &["t", "range"], cells, truth)
}

fn sim_crane_constant_velocity(opts: &SimOptions) -> Result<Sim, CliError> {
    #[allow(unused_imports)]
    use crane::constant_velocity as m;
    use rand::{Rng, SeedableRng};
    use rand_distr::StandardNormal;
    // The model's own process: the speed a random walk of the declared σ, which a
    // truth of exactly constant speed would leave the filter overcautious about.
    let cfg = crane::SimConfig::default();
    let walk = m::Step.default_noise().random_walk[1].sqrt();
    let mut rng = rand::rngs::StdRng::seed_from_u64(opts.seed);
    let mut gauss = |sigma: f64| sigma * rng.sample::<f64, _>(StandardNormal);
    let every = cfg.range_every.max(1);
    let mut x = m::State {
        d: cfg.d0,
        v: cfg.v0,
    };
    let n = steps(opts.duration, cfg.dt)?;
    let mut rows = Vec::with_capacity(n);
    for k in 0..n {
        let t = k as f64 * cfg.dt;
        let range = (k % every == 0).then(|| x.d + gauss(cfg.range_std));
        rows.push(vec![
            Some(t),
            range.filter(|_| !opts.out(t)),
            Some(x.d),
            Some(x.v),
        ]);
        x = m::step(&x, cfg.dt);
        x.v += gauss(walk * cfg.dt.sqrt());
    }
    Ok(Sim {
        columns: columns(&["t", "range"], <m::State as Layout>::NAMES),
        rows,
    })
}

/// The data columns of a car log: `t`, `a1`, `a2` (and `w`), the ranges (and `heading`).
fn car_columns(gyro: bool, compass: bool) -> Vec<&'static str> {
    let mut c = vec!["t", "a1", "a2"];
    if gyro {
        c.push("w");
    }
    c.extend(["d1", "d2", "d3", "d4"]);
    if compass {
        c.push("heading");
    }
    c
}

/// A car log of the model state `S`: the rows of [`car_rows`] under [`car_columns`].
fn car_log<S: Layout>(
    opts: &SimOptions,
    gyro: bool,
    compass: bool,
    truth: fn(&car::Truth) -> Vec<f64>,
) -> Result<Sim, CliError> {
    Ok(Sim {
        columns: columns(&car_columns(gyro, compass), S::NAMES),
        rows: car_rows(opts, gyro, compass, truth)?,
    })
}

fn car_truth7(t: &car::Truth) -> Vec<f64> {
    vec![t.x, t.y, t.theta, t.b1, t.b2, t.vx, t.vy]
}

fn sim_car_compass(opts: &SimOptions) -> Result<Sim, CliError> {
    car_log::<car::compass::State>(opts, false, true, car_truth7)
}

fn sim_car_mounted(opts: &SimOptions) -> Result<Sim, CliError> {
    use car::mounted as m;
    let cfg = car_mounted_config(opts)?;
    let rows = car::simulate(&cfg, opts.seed)
        .iter()
        .map(|s| {
            let z = s.ranges.zip(s.compass).filter(|_| !opts.out(s.t));
            let mut r = vec![Some(s.t), Some(s.accel[0]), Some(s.accel[1])];
            for i in 0..4 {
                r.push(z.map(|(d, _)| d[i]));
            }
            r.push(z.map(|(_, h)| h));
            r.extend(car_truth7(&s.truth).into_iter().map(Some));
            r
        })
        .collect();
    Ok(Sim {
        columns: columns(&car_columns(false, true), <m::State as Layout>::NAMES),
        rows,
    })
}

fn sim_car_gyro(opts: &SimOptions) -> Result<Sim, CliError> {
    car_log::<car::gyro::State>(opts, true, false, car_truth8)
}

fn sim_car_both(opts: &SimOptions) -> Result<Sim, CliError> {
    car_log::<car::both::State>(opts, true, true, car_truth8)
}

fn sim_gnss_pv(opts: &SimOptions) -> Result<Sim, CliError> {
    #[allow(unused_imports)]
    use pv as m;
    use rand::SeedableRng;
    let mut cfg = pr::SimConfig::default();
    cfg.steps = steps(opts.duration, cfg.dt)?;
    let mut rng = rand::rngs::StdRng::seed_from_u64(opts.seed);
    let mut rows = Vec::new();
    for e in pr::simulate(&cfg, &mut rng) {
        let truth = e.x.iter().map(|&v| Some(v));
        if opts.out(e.t) || e.observations.is_empty() {
            let mut r = vec![Some(e.t)];
            r.extend(std::iter::repeat_n(None, 8));
            r.extend(truth);
            rows.push(r);
            continue;
        }
        for o in &e.observations {
            let mut r = vec![Some(e.t), Some(o.pseudorange), Some(o.range_rate)];
            r.extend(o.position.iter().chain(o.velocity.iter()).map(|&v| Some(v)));
            r.extend(truth.clone());
            rows.push(r);
        }
    }
    Ok(Sim {
        columns: columns(
            &[
                "t",
                "pseudorange",
                "range_rate",
                "sat_x",
                "sat_y",
                "sat_z",
                "sat_vx",
                "sat_vy",
                "sat_vz",
            ],
            <pv::State as Layout>::NAMES,
        ),
        rows,
    })
}
