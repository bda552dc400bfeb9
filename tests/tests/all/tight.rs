//! Tightly coupled GNSS/INS (17 states: the strapdown 15 and the receiver clock): the symbolic
//! Jacobians (snapshot), their finite-difference checks, their agreement with the strapdown
//! model and with the closed-form line-of-sight row; on a simulated figure-of-eight with
//! pseudoranges to a GPS-like constellation (signal travel time and the Earth's rotation during
//! it in the simulator and the filter alike, by models I's `travel_time`), convergence inside
//! 3σ, and with only three satellites for a minute a position error well below dead
//! reckoning's; the size of the travel-time and Sagnac correction (tens of metres) and the
//! inconsistency of a filter that ignores it; seeded Monte Carlo NEES/NIS inside their χ²
//! bounds.
#![allow(non_snake_case)]

use crate::common;

use common::{
    assert_close, check_measurement, check_process, listing, proptest_config, random_rotation, rng,
    uniform,
};
use estimator_core::consistency::ChiSquareSeries;
use estimator_core::gating::Gated;
use estimator_core::monte_carlo::{ChaCha8Rng, MonteCarlo, RunRecord};
use estimator_core::nalgebra::{Matrix2, SVector, UnitQuaternion, Vector3};
use estimator_core::{Measurement, Process};
use estimator_models::gnss::corrections::{earth_rotation, sagnac_range};
use estimator_models::gnss::geodesy::{az_el, geodetic_to_ecef, Geodetic, SPEED_OF_LIGHT};
use estimator_models::gnss::pseudorange::CircularOrbit;
use estimator_models::lever_arm::tight::{
    error_state, ned_to_ecef, simulate_pseudoranges, Observations, PseudorangeSim, SatObs, TightIns,
};
use estimator_models::strapdown::{self, simulate, Epoch, Ins, Nominal, SimConfig, Switches};
use proptest::prelude::*;
use rand::rngs::StdRng;
use rand::Rng;
use rand_distr::StandardNormal;

#[test]
fn snapshot_error_state() {
    insta::assert_snapshot!(listing(error_state::SYMBOLIC));
}

fn random_params(r: &mut StdRng) -> error_state::StepParams {
    crate::random_strapdown_params!(error_state::StepParams, r)
}

fn random_error(r: &mut StdRng) -> SVector<f64, 17> {
    let mut x = uniform::<17>(r, -1.0, 1.0);
    for i in 0..3 {
        x[i] *= 10.0; // m
        x[6 + i] *= 0.1; // rad
        x[9 + i] *= 0.1; // m/s²
        x[12 + i] *= 0.01; // rad/s
    }
    x[15] *= 100.0; // m
    x[16] *= 5.0; // m/s
    x
}

proptest! {
    #![proptest_config(proptest_config(150))]

    /// The generated F, G and H against central finite differences of the user's functions.
    /// The pseudorange is checked on a small geometry (satellite within a kilometre): at GPS
    /// distances (2·10⁷ m) the difference quotient's rounding (~10⁻³) would swamp the check;
    /// the realistic geometry is checked against the closed form below.
    #[test]
    fn error_state_against_finite_differences(seed in any::<u64>()) {
        let mut r = rng(seed);
        let p = random_params(&mut r);
        let x = random_error(&mut r);
        let u = uniform::<6>(&mut r, -0.1, 0.1);
        let user = |x: &SVector<f64, 17>, u: &SVector<f64, 6>| {
            error_state::step(
                &error_state::State::from_vector(x), &error_state::Input::from_vector(u),
                p.dt, &p.n,
            ).to_vector()
        };
        check_process(&error_state::Step, user, &x, &u, &p, seed);
        let r_ant: Vector3<f64> = uniform(&mut r, -100.0, 100.0);
        let dir: Vector3<f64> = uniform(&mut r, -1.0, 1.0);
        let sat = r_ant + dir.normalize() * r.gen_range(200.0..1000.0);
        let q = error_state::PseudorangeParams {
            r_ant,
            c_en: random_rotation(&mut r),
            c: random_rotation(&mut r),
            lever: uniform(&mut r, -2.0, 2.0),
            sat,
            b: r.gen_range(-1e3..1e3),
        };
        let h = |x: &SVector<f64, 17>| {
            SVector::<f64, 1>::new(error_state::pseudorange(
                &error_state::State::from_vector(x), &q.r_ant, &q.c_en, &q.c, &q.lever, &q.sat, q.b,
            ))
        };
        check_measurement(&error_state::Pseudorange, h, &x, &q, seed);
    }

    /// The 17-state model is the strapdown one plus the clock: its value, F and G restricted to
    /// the 15 states equal the strapdown model's; the clock block is [[1, dt], [0, 1]] and
    /// couples to nothing else.
    #[test]
    fn error_state_extends_the_strapdown_model(seed in any::<u64>()) {
        let mut r = rng(seed);
        let p = random_params(&mut r);
        let x = random_error(&mut r);
        let x15 = x.fixed_rows::<15>(0).into_owned();
        let u = uniform::<6>(&mut r, -0.1, 0.1);
        let t = error_state::Step.transition(&x, &u, &p);
        let sp = strapdown::error_state::StepParams { dt: p.dt, n: p.n };
        let s = strapdown::error_state::Step.transition(&x15, &u, &sp);
        assert_close(&t.x.fixed_rows::<15>(0).into_owned(), &s.x, 1e-12, 1e-12, "value");
        assert_close(&t.F.fixed_view::<15, 15>(0, 0).into_owned(), &s.F, 1e-12, 1e-12, "F");
        assert_close(&t.G.fixed_view::<15, 6>(0, 0).into_owned(), &s.G, 1e-12, 1e-12, "G");
        prop_assert!(t.F.fixed_view::<15, 2>(0, 15).iter().all(|&v| v == 0.0));
        prop_assert!(t.F.fixed_view::<2, 15>(15, 0).iter().all(|&v| v == 0.0));
        prop_assert!(t.G.fixed_view::<2, 6>(15, 0).iter().all(|&v| v == 0.0));
        let clock = t.F.fixed_view::<2, 2>(15, 15).into_owned();
        assert_close(&clock, &Matrix2::new(1.0, p.dt, 0.0, 1.0), 0.0, 1e-15, "clock block");
    }

    /// At a real geometry (receiver on the ellipsoid, a satellite of the GPS-like constellation
    /// in view) H at δx = 0 is the closed form: uᵀ C_en on δp, −uᵀ C_en [Ĉl×] on δθ, 1 on δb
    /// and 0 elsewhere, with u the unit vector from the satellite to the antenna; the value is
    /// the geometric range plus b̂.
    #[test]
    fn pseudorange_row_is_the_line_of_sight(seed in any::<u64>()) {
        let mut r = rng(seed);
        let g = Geodetic { lat: r.gen_range(-1.3..1.3), lon: r.gen_range(-3.1..3.1), h: r.gen_range(-100.0..3000.0) };
        let r_ant = geodetic_to_ecef(&g);
        let t = r.gen_range(0.0..86400.0);
        let sat = CircularOrbit::gps_like()
            .iter()
            .map(|o| o.state(t).0)
            .find(|s| az_el(&r_ant, s).el > 0.1);
        prop_assume!(sat.is_some());
        let sat = sat.unwrap();
        let q = error_state::PseudorangeParams {
            r_ant,
            c_en: ned_to_ecef(g.lat, g.lon),
            c: random_rotation(&mut r),
            lever: uniform(&mut r, -2.0, 2.0),
            sat,
            b: r.gen_range(-1e5..1e5),
        };
        let o = error_state::Pseudorange.observe(&SVector::zeros(), &q);
        let uvec = (r_ant - sat).normalize();
        let row_p = uvec.transpose() * q.c_en;
        let row_th = -(uvec.transpose() * q.c_en * (q.c * q.lever).cross_matrix());
        let mut H = SVector::<f64, 17>::zeros().transpose();
        H.fixed_columns_mut::<3>(0).copy_from(&row_p);
        H.fixed_columns_mut::<3>(6).copy_from(&row_th);
        H[15] = 1.0;
        assert_close(&o.H, &H, 1e-12, 1e-9, "H");
        prop_assert!((o.z[0] - ((r_ant - sat).norm() + q.b)).abs() < 1e-6);
    }
}

/// NED→ECEF: down is minus the ECEF position's normal, north has a positive z at the equator.
#[test]
fn ned_to_ecef_axes() {
    let C = ned_to_ecef(0.0, 0.0);
    assert_close(&(C * Vector3::z()), &-Vector3::x(), 1e-15, 0.0, "down");
    assert_close(&(C * Vector3::x()), &Vector3::z(), 1e-15, 0.0, "north");
    assert_close(&(C * Vector3::y()), &Vector3::y(), 1e-15, 0.0, "east");
}

/// Runs of the Monte Carlo test.
const MC_RUNS: usize = 20;
/// Length of each Monte Carlo run (s).
const MC_DURATION: f64 = 60.0;
/// Pseudorange σ (m).
const RHO_STD: f64 = 2.0;
/// Elevation mask (rad).
const MASK: f64 = 0.17;
/// The true receiver clock at t = 0: bias (m) and drift (m/s).
const CLOCK0: (f64, f64) = (50.0, 0.3);

/// The true clock and the pseudoranges of a simulated run ([`simulate_pseudoranges`]), σ
/// [`RHO_STD`], mask [`MASK`], the clock starting at [`CLOCK0`].
fn observe(
    cfg: &SimConfig,
    data: &[Epoch],
    r: &mut impl Rng,
) -> (Vec<(f64, f64)>, Vec<Observations>) {
    let sim = PseudorangeSim {
        sigma: RHO_STD,
        mask: MASK,
        clock0: CLOCK0,
        ..PseudorangeSim::default()
    };
    let run = simulate_pseudoranges(cfg, data, &sim, r).unwrap();
    (run.clock, run.epochs)
}

/// How the filter places the satellite.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Physics {
    /// At the transmit time, in the receive-time ECEF frame, from the filter's own antenna
    /// estimate ([`TightIns::update_pseudorange_from`]): what the simulator does.
    TravelTime,
    /// At the receive time, in its ECEF frame: travel time and Sagnac ignored.
    Ignored,
}

/// Fuses one pseudorange with the satellite placed as `physics` says.
fn fuse(
    ins: &mut TightIns,
    cfg: &SimConfig,
    t: f64,
    s: &SatObs,
    physics: Physics,
) -> estimator_core::Result<Gated<1>> {
    match physics {
        Physics::TravelTime => ins.update_pseudorange_from(
            |tau| Some(s.orbit.state(t - tau).0),
            s.rho,
            RHO_STD,
            &cfg.lever,
            None,
        ),
        Physics::Ignored => {
            ins.update_pseudorange(&s.orbit.state(t).0, s.rho, RHO_STD, &cfg.lever, None)
        }
    }
}

/// The prior σ of the filters here: 3 m, 0.1 m/s, 10 mrad of tilt, 50 mrad of heading, the
/// IMU's bias σ, and the clock unknown to 100 m and 1 m/s.
fn prior(cfg: &SimConfig) -> SVector<f64, 17> {
    let noise = &cfg.noise;
    TightIns::initial_sigmas(
        &Ins::initial_sigmas(
            3.0,
            0.1,
            0.01,
            0.05,
            noise.accel_bias.sigma(),
            noise.gyro_bias.sigma(),
        ),
        100.0,
        1.0,
    )
}

/// A filter started off the truth: 3 m in position, 0.02 rad in heading, zero bias estimates,
/// the clock unknown (b̂ = d̂ = 0 against the truth's [`CLOCK0`]).
fn start(cfg: &SimConfig, truth: &Nominal) -> TightIns {
    let n = Nominal {
        ba: Vector3::zeros(),
        bg: Vector3::zeros(),
        q: UnitQuaternion::from_axis_angle(&Vector3::z_axis(), 0.02) * truth.q,
        ..*truth
    };
    let lla = n.displaced(&Vector3::new(2.0, -2.0, 1.0));
    let n = Nominal {
        lat: lla.x,
        lon: lla.y,
        h: lla.z,
        ..n
    };
    TightIns::new(n, (0.0, 0.0), prior(cfg), cfg.noise, Switches::ALL).unwrap()
}

/// A filter started at the truth displaced by an error drawn from the prior `sd` (position,
/// velocity, attitude, clock bias and drift); the bias estimates start at zero, the truth's
/// biases being drawn from the same prior by the simulator. So the NEES is χ² from t = 0.
fn perturbed_start(
    cfg: &SimConfig,
    truth: &Nominal,
    clock: (f64, f64),
    sd: &SVector<f64, 17>,
    rng: &mut ChaCha8Rng,
) -> estimator_core::Result<TightIns> {
    let n = truth.perturbed(sd, rng);
    let mut g = || rng.sample::<f64, _>(StandardNormal);
    let (db, dd) = (sd[15] * g(), sd[16] * g());
    TightIns::new(
        n,
        (clock.0 - db, clock.1 - dd),
        *sd,
        cfg.noise,
        Switches::ALL,
    )
}

/// Runs the filter over `data` (whose first epoch is the `first` of the simulation), fusing
/// every satellite that `keep` lets through at each GNSS epoch, and records the error and σ at
/// each GNSS epoch.
fn run(
    ins: &mut TightIns,
    cfg: &SimConfig,
    data: &[Epoch],
    obs: &[Observations],
    first: usize,
    keep: impl Fn(f64, usize) -> bool,
) -> Vec<(f64, SVector<f64, 17>, SVector<f64, 17>, usize)> {
    let mut log = Vec::new();
    let mut next = obs.iter().peekable();
    for (k, e) in data.iter().enumerate().take(data.len() - 1) {
        if let Some(o) = next.next_if(|o| o.k == first + k) {
            let mut used = 0;
            for s in &o.sats {
                if keep(e.t, s.index) {
                    fuse(ins, cfg, o.t, s, Physics::TravelTime).unwrap();
                    used += 1;
                }
            }
            let err = ins.error_against(&e.truth, o.clock);
            let sigma = ins.covariance().diagonal().map(f64::sqrt);
            log.push((e.t, err, sigma, used));
        }
        ins.predict(&e.f, &e.w, cfg.imu_dt()).unwrap();
    }
    log
}

fn config() -> SimConfig {
    SimConfig {
        duration: 200.0,
        imu_rate: 50.0,
        ..SimConfig::default()
    }
}

/// With all satellites above the mask the filter converges from metres of position error and an
/// unknown clock: over the last 100 s at least 98 % of the position, velocity and clock errors
/// are inside their 3σ (99.7 % for a consistent Gaussian filter; the errors are correlated in
/// time, so a single run's count scatters), and at the end every error, attitude and biases
/// included, is inside its 3σ.
#[test]
fn converges_inside_three_sigma() {
    let cfg = config();
    let data = simulate(&cfg, 11).unwrap();
    let (_, obs) = observe(&cfg, &data, &mut rng(12));
    let mut ins = start(&cfg, &data[0].truth);
    let log = run(&mut ins, &cfg, &data, &obs, 0, |_, _| true);
    let (mut inside, mut total, mut worst) = (0, 0, 0.0f64);
    for (t, e, s, used) in log.iter().filter(|l| l.0 >= 100.0) {
        assert!(*used >= 5, "t = {t}: only {used} satellites");
        for i in (0..6).chain(15..17) {
            inside += usize::from(e[i].abs() < 3.0 * s[i]);
            total += 1;
        }
        worst = worst.max(e.fixed_rows::<3>(0).norm());
    }
    let fraction = inside as f64 / total as f64;
    let (_, e, s, _) = log.last().unwrap();
    eprintln!(
        "inside 3σ {:.2} %, worst position error {worst:.3} m\nend error {:.3?}\nend σ     {:.3?}",
        100.0 * fraction,
        e.as_slice(),
        s.as_slice()
    );
    assert!(fraction >= 0.98, "only {fraction} inside 3σ");
    // The worst position error is printed, not bounded: a fixed limit here would be a number
    // picked after seeing the result; the errors are judged against the filter's own σ above.
    for i in 0..17 {
        assert!(
            e[i].abs() < 3.0 * s[i],
            "end: state {i} error {} σ {}",
            e[i],
            s[i]
        );
    }
}
/// From 120 s to 299 s only three, then only two, satellites (the lowest indices in view at
/// 120 s) are fused; dead reckoning is the same filter with no updates. The tightly coupled
/// filter still uses them and its horizontal error stays inside its 3σ. With three, the error
/// stays, over the whole stretch, below a quarter of dead reckoning's at its end, and the σ ends
/// below a third of dead reckoning's. With two (and the TCXO clock's drift noise, which leaves
/// the clock free within seconds) only the σ is smaller: here the error grows like dead
/// reckoning's.
#[test]
fn few_satellites_bound_the_drift() {
    let cfg = SimConfig {
        duration: 300.0,
        ..config()
    };
    let data = simulate(&cfg, 21).unwrap();
    let (_, obs) = observe(&cfg, &data, &mut rng(22));
    let (t0, t1) = (120.0, 299.0);
    let (k0, k1) = ((t0 * cfg.imu_rate) as usize, (t1 * cfg.imu_rate) as usize);
    let split = obs.iter().position(|o| o.k >= k0).unwrap();
    let mut ins = start(&cfg, &data[0].truth);
    run(&mut ins, &cfg, &data[..=k0], &obs[..split], 0, |_, _| true);
    let horizontal = |v: &SVector<f64, 17>| v.fixed_rows::<2>(0).norm();
    let mut dead = ins.clone();
    let dr = run(
        &mut dead,
        &cfg,
        &data[k0..=k1],
        &obs[split..],
        k0,
        |_, _| false,
    );
    let (dr_end, dr_sigma) = (
        horizontal(&dr.last().unwrap().1),
        horizontal(&dr.last().unwrap().2),
    );
    for n in [3, 2] {
        let few: Vec<usize> = obs[split].sats.iter().take(n).map(|s| s.index).collect();
        let mut tight = ins.clone();
        let log = run(
            &mut tight,
            &cfg,
            &data[k0..=k1],
            &obs[split..],
            k0,
            |_, i| few.contains(&i),
        );
        let worst = log.iter().map(|l| horizontal(&l.1)).fold(0.0, f64::max);
        let (end, sigma) = (
            horizontal(&log.last().unwrap().1),
            horizontal(&log.last().unwrap().2),
        );
        eprintln!(
            "{n} satellites {few:?}: horizontal error max {worst:.2} end {end:.2} m, σ {sigma:.2} m; \
             dead reckoning end {dr_end:.2} m, σ {dr_sigma:.2} m"
        );
        assert!(log.iter().all(|l| l.3 == n));
        for (t, e, s, _) in &log {
            for i in 0..2 {
                assert!(
                    e[i].abs() < 3.0 * s[i],
                    "{n} satellites, t = {t}: state {i} error {} σ {}",
                    e[i],
                    s[i]
                );
            }
        }
        if n == 3 {
            assert!(
                worst < 0.25 * dr_end,
                "worst {worst} m, dead reckoning {dr_end} m"
            );
            assert!(
                sigma < dr_sigma / 3.0,
                "σ {sigma} m, dead reckoning {dr_sigma} m"
            );
        } else {
            assert!(
                sigma < 0.8 * dr_sigma,
                "σ {sigma} m, dead reckoning {dr_sigma} m"
            );
        }
    }
}

/// The size of what the filter would leave out without the travel time: on the simulated
/// figure-of-eight, the range to the transmit-time satellite in the receive-time frame differs
/// from the range to the satellite at the receive time by tens of metres. Its two parts are
/// checked against first-order closed forms: the satellite's motion during τ changes the range
/// by −τ ρ̇ (ρ̇ = uᵀ ṡ the range rate, u from the receiver to the satellite), and the Earth's
/// rotation adds RTKLIB's Sagnac term ω_e (x_s y_r − y_s x_r)/c.
#[test]
fn travel_time_and_sagnac_change_the_range_by_tens_of_metres() {
    let cfg = config();
    let data = simulate(&cfg, 11).unwrap();
    let (_, obs) = observe(&cfg, &data, &mut rng(12));
    let (mut worst, mut worst_sagnac, mut count) = (0.0f64, 0.0f64, 0);
    for o in &obs {
        for s in &o.sats {
            let r = s.antenna;
            let tau = s.range / SPEED_OF_LIGHT;
            let (now, velocity) = s.orbit.state(o.t);
            let then = s.orbit.state(o.t - tau).0;
            // The fixed point: the range is c τ to the rotated transmit-time position.
            let rotated = earth_rotation(&then, tau);
            assert!(((rotated - r).norm() - s.range).abs() < 1e-3);
            let motion = (then - r).norm() - (now - r).norm();
            let rate = (now - r).normalize().dot(&velocity);
            assert!(
                (motion + tau * rate).abs() < 0.05,
                "motion {motion} m vs −τ ρ̇ {} m",
                -tau * rate
            );
            let sagnac = (rotated - r).norm() - (then - r).norm();
            assert!(
                (sagnac - sagnac_range(&then, &r)).abs() < 0.01,
                "Sagnac {sagnac} m vs {}",
                sagnac_range(&then, &r)
            );
            worst = worst.max((s.range - (now - r).norm()).abs());
            worst_sagnac = worst_sagnac.max(sagnac.abs());
            count += 1;
        }
    }
    eprintln!(
        "{count} ranges: travel time and Sagnac up to {worst:.1} m, Sagnac alone up to {worst_sagnac:.1} m"
    );
    assert!(worst > 20.0, "the correction is only {worst} m");
    assert!(worst_sagnac > 10.0, "Sagnac only {worst_sagnac} m");
}

/// The same data fused with the satellites at their receive-time positions (travel time and
/// Sagnac ignored) and as the simulator made them: ignored, the satellite-dependent range
/// errors of tens of metres are far beyond σ_ρ = 2 m: the pseudorange NIS averages more than
/// three times its 95 % upper bound and most position errors are outside their 3σ; with the
/// correction the NIS average is inside its bound and the position errors inside their 3σ.
#[test]
fn ignoring_travel_time_and_sagnac_is_inconsistent() {
    let cfg = SimConfig {
        duration: 100.0,
        ..config()
    };
    let data = simulate(&cfg, 31).unwrap();
    let (_, obs) = observe(&cfg, &data, &mut rng(32));
    let mut outcome = Vec::new();
    for physics in [Physics::TravelTime, Physics::Ignored] {
        let mut ins = start(&cfg, &data[0].truth);
        let mut record = RunRecord::<17>::new();
        let mut outside = 0;
        let mut next = obs.iter().peekable();
        for (k, e) in data[..data.len() - 1].iter().enumerate() {
            if let Some(o) = next.next_if(|o| o.k == k) {
                for s in &o.sats {
                    if let Gated::Accepted(nu) = fuse(&mut ins, &cfg, o.t, s, physics).unwrap() {
                        record.record_innovation(&nu).unwrap();
                    }
                }
                let err = ins.error_against(&e.truth, o.clock);
                let sigma = ins.covariance().diagonal().map(f64::sqrt);
                outside += (0..3).filter(|&i| err[i].abs() > 3.0 * sigma[i]).count();
            }
            ins.predict(&e.f, &e.w, cfg.imu_dt()).unwrap();
        }
        let nis = ChiSquareSeries::new(record.nis().to_vec(), 1, 1).unwrap();
        let bounds = nis.time_average_bounds(0.95).unwrap();
        let average = nis.time_average();
        eprintln!(
            "{physics:?}: NIS average {average:.2} in {bounds:?}? {} position components outside 3σ",
            outside
        );
        outcome.push((average, bounds, outside));
    }
    let (with, without) = (outcome[0], outcome[1]);
    assert!(
        with.1.contains(with.0),
        "with the correction: NIS {} not in {:?}",
        with.0,
        with.1
    );
    assert!(
        without.0 > 3.0 * without.1.upper,
        "ignored: NIS {} only, bound {:?}",
        without.0,
        without.1
    );
    // Position components judged: three at each GNSS epoch. With the correction at most 2 %
    // outside 3σ (0.3 % for a consistent filter, the errors correlated in time); ignored, most.
    let total = 3 * obs.len();
    assert!(
        50 * with.2 <= total,
        "with: {} of {total} outside 3σ",
        with.2
    );
    assert!(
        2 * without.2 > total,
        "ignored: {} of {total} outside 3σ",
        without.2
    );
}

/// One Monte Carlo run on the figure-of-eight: the filter started from a draw of its prior,
/// the pseudoranges simulated with travel time and Sagnac and fused with them; NEES (17
/// dof) at every tenth IMU epoch after that epoch's updates, NIS (1 dof) of every pseudorange.
fn consistency_run(cfg: &SimConfig, rng: &mut ChaCha8Rng) -> estimator_core::Result<RunRecord<17>> {
    let data = simulate(cfg, rng.gen())?;
    let (clock, obs) = observe(cfg, &data, rng);
    let sd = prior(cfg);
    let mut ins = perturbed_start(cfg, &data[0].truth, clock[0], &sd, rng)?;
    let mut record = RunRecord::new();
    let mut next = obs.iter().peekable();
    for (k, e) in data[..data.len() - 1].iter().enumerate() {
        if let Some(o) = next.next_if(|o| o.k == k) {
            for s in &o.sats {
                if let Gated::Accepted(nu) = fuse(&mut ins, cfg, o.t, s, Physics::TravelTime)? {
                    record.record_innovation(&nu)?;
                }
            }
        }
        if k % 10 == 0 {
            record.record_state(
                &ins.error_against(&e.truth, clock[k]),
                &SVector::zeros(),
                ins.covariance(),
            )?;
        }
        ins.predict(&e.f, &e.w, cfg.imu_dt())?;
    }
    Ok(record)
}

/// Seeded Monte Carlo of the tightly coupled filter, [`MC_RUNS`] runs of [`MC_DURATION`] s on
/// the figure-of-eight (50 Hz IMU, 1 Hz pseudoranges to the GPS-like constellation, travel time
/// and Sagnac in both simulator and filter), each run started from a draw of its prior (so the
/// weakly observed heading, 50 mrad, is in the NEES from t = 0): the averaged NEES (17 dof)
/// and the pseudorange NIS (1 dof) inside their 95 % χ² bounds at ≥ 90 % of the epochs, and
/// their time averages inside their bounds.
#[test]
fn monte_carlo_nees_and_nis_inside_chi2_bounds() {
    let cfg = SimConfig {
        duration: MC_DURATION,
        ..config()
    };
    let records = MonteCarlo::new(MC_RUNS, 2027)
        .unwrap()
        .run(|_, rng| consistency_run(&cfg, rng))
        .unwrap();
    common::assert_nees_and_nis_consistent(&records);
}
