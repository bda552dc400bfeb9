//! The 18-state INS with the lever arm estimated: the symbolic Jacobians (snapshot), their
//! finite-difference checks and their agreement with the 15-state strapdown model; the course's
//! calibration claim (a figure-of-eight calibrates the lever arm, a straight line does not, and
//! the covariance says so); seeded Monte Carlo NEES/NIS inside their χ² bounds.
#![allow(non_snake_case)]

use crate::common;

use common::{
    assert_close, check_measurement, check_process, listing, proptest_config, rng, uniform,
};
use estimator_core::gating::Gated;
use estimator_core::monte_carlo::{ChaCha8Rng, MonteCarlo, RunRecord};
use estimator_core::nalgebra::{SVector, UnitQuaternion, Vector3};
use estimator_core::{Measurement, Process};
use estimator_models::lever_arm::{error_state, simulate_straight, Ins};
use estimator_models::strapdown::{self, simulate, Epoch, ImuNoise, Nominal, SimConfig, Switches};
use proptest::prelude::*;
use rand::Rng;
use rand_distr::StandardNormal;

#[test]
fn snapshot_error_state() {
    insta::assert_snapshot!(listing(error_state::SYMBOLIC));
}

fn random_params(r: &mut rand::rngs::StdRng) -> error_state::StepParams {
    crate::random_strapdown_params!(error_state::StepParams, r)
}

fn random_error(r: &mut rand::rngs::StdRng) -> SVector<f64, 18> {
    let mut x = uniform::<18>(r, -1.0, 1.0);
    for i in 0..3 {
        x[i] *= 10.0; // m
        x[6 + i] *= 0.1; // rad
        x[9 + i] *= 0.1; // m/s²
        x[12 + i] *= 0.01; // rad/s
        x[15 + i] *= 0.5; // m
    }
    x
}

/// The same point in the strapdown model's parameters.
fn strapdown_params(p: &error_state::StepParams) -> strapdown::error_state::StepParams {
    strapdown::error_state::StepParams { dt: p.dt, n: p.n }
}

proptest! {
    #![proptest_config(proptest_config(150))]

    /// The generated F, G and H (position and velocity through the estimated lever arm) against
    /// central finite differences of the user's functions at random errors and nominal points.
    #[test]
    fn error_state_against_finite_differences(seed in any::<u64>()) {
        let mut r = rng(seed);
        let p = random_params(&mut r);
        let x = random_error(&mut r);
        let u = uniform::<6>(&mut r, -0.1, 0.1);
        let user = |x: &SVector<f64, 18>, u: &SVector<f64, 6>| {
            error_state::step(
                &error_state::State::from_vector(x), &error_state::Input::from_vector(u),
                p.dt, &p.n,
            ).to_vector()
        };
        check_process(&error_state::Step, user, &x, &u, &p, seed);
        let lever: Vector3<f64> = uniform(&mut r, -2.0, 2.0);
        let h = |x: &SVector<f64, 18>| error_state::position(&error_state::State::from_vector(x), &p.n.c, &lever);
        check_measurement(&error_state::Position, h, &x, &error_state::PositionParams { c: p.n.c, lever }, seed);
        let w: Vector3<f64> = uniform(&mut r, -2.0, 2.0);
        let w_in: Vector3<f64> = uniform(&mut r, -1e-4, 1e-4);
        let h = |x: &SVector<f64, 18>| error_state::velocity(&error_state::State::from_vector(x), &p.n.c, &w, &w_in, &lever);
        check_measurement(&error_state::Velocity, h, &x, &error_state::VelocityParams { c: p.n.c, w, w_in, lever }, seed);
    }

    /// The 18-state model is the strapdown one plus δl: at δl = 0 its value, F and G restricted
    /// to the 15 states equal the strapdown model's, δl⁺ = δl, nothing else depends on δl; its
    /// H at δl = 0 is the strapdown H with the lever arm block ∂z/∂δl = ∂z/∂l.
    #[test]
    fn error_state_extends_the_strapdown_model(seed in any::<u64>()) {
        let mut r = rng(seed);
        let p = random_params(&mut r);
        let mut x = random_error(&mut r);
        x.fixed_rows_mut::<3>(15).fill(0.0);
        let x15 = x.fixed_rows::<15>(0).into_owned();
        let u = uniform::<6>(&mut r, -0.1, 0.1);
        let t = error_state::Step.transition(&x, &u, &p);
        let s = strapdown::error_state::Step.transition(&x15, &u, &strapdown_params(&p));
        assert_close(&t.x.fixed_rows::<15>(0).into_owned(), &s.x, 1e-12, 1e-12, "value");
        assert_close(&t.F.fixed_view::<15, 15>(0, 0).into_owned(), &s.F, 1e-12, 1e-12, "F");
        assert_close(&t.G.fixed_view::<15, 6>(0, 0).into_owned(), &s.G, 1e-12, 1e-12, "G");
        prop_assert!(t.F.fixed_view::<15, 3>(0, 15).iter().all(|&v| v == 0.0));
        prop_assert!(t.F.fixed_view::<3, 15>(15, 0).iter().all(|&v| v == 0.0));
        prop_assert!(t.F.fixed_view::<3, 3>(15, 15).into_owned() == estimator_core::nalgebra::Matrix3::identity());
        let lever: Vector3<f64> = uniform(&mut r, -2.0, 2.0);
        let o = error_state::Position.observe(&x, &error_state::PositionParams { c: p.n.c, lever });
        let s = strapdown::error_state::Position.observe(&x15, &strapdown::error_state::PositionParams { c: p.n.c, lever });
        assert_close(&o.z, &s.z, 1e-12, 1e-12, "position value");
        assert_close(&o.H.fixed_view::<3, 15>(0, 0).into_owned(), &s.H, 1e-12, 1e-12, "position H");
        let w: Vector3<f64> = uniform(&mut r, -2.0, 2.0);
        let w_in: Vector3<f64> = uniform(&mut r, -1e-4, 1e-4);
        let o = error_state::Velocity.observe(&x, &error_state::VelocityParams { c: p.n.c, w, w_in, lever });
        let s = strapdown::error_state::Velocity.observe(&x15, &strapdown::error_state::VelocityParams { c: p.n.c, w, w_in, lever });
        assert_close(&o.z, &s.z, 1e-12, 1e-12, "velocity value");
        assert_close(&o.H.fixed_view::<3, 15>(0, 0).into_owned(), &s.H, 1e-12, 1e-12, "velocity H");
    }
}

/// The prior of the 15 states: the tactical IMU's bias σ, 0.5 m, 0.05 m/s, 5 mrad of tilt,
/// 10 mrad of heading (as tests/tests/all/strapdown.rs); 0.3 m on each lever arm component.
const LEVER_SIGMA: f64 = 0.3;
/// The filter's lever arm random walk (m/√s): very small; the simulated lever arm is constant.
const LEVER_WALK: f64 = 1e-5;

fn prior(noise: &ImuNoise) -> SVector<f64, 18> {
    Ins::initial_sigmas(
        &strapdown::Ins::initial_sigmas(
            0.5,
            0.05,
            0.005,
            0.01,
            noise.accel_bias.sigma(),
            noise.gyro_bias.sigma(),
        ),
        LEVER_SIGMA,
    )
}

/// The start of a filter: the truth at t = 0 and the true lever arm displaced by an error drawn
/// from the prior; the bias estimates start at zero (the simulator draws the true biases from
/// the same prior).
fn perturbed_start(
    truth: &Nominal,
    lever: &Vector3<f64>,
    sd: &SVector<f64, 18>,
    rng: &mut ChaCha8Rng,
) -> (Nominal, Vector3<f64>) {
    let mut g = || rng.sample::<f64, _>(StandardNormal);
    let mut e = SVector::<f64, 18>::zeros();
    for i in 0..18 {
        e[i] = sd[i] * g();
    }
    let lla = truth.displaced(&-e.fixed_rows::<3>(0).into_owned());
    let start = Nominal {
        lat: lla.x,
        lon: lla.y,
        h: lla.z,
        v: truth.v - e.fixed_rows::<3>(3),
        q: UnitQuaternion::from_scaled_axis(-e.fixed_rows::<3>(6).into_owned()) * truth.q,
        ba: Vector3::zeros(),
        bg: Vector3::zeros(),
    };
    (start, lever - e.fixed_rows::<3>(15))
}

/// Position and velocity at a fix; the position's innovation.
fn fuse(ins: &mut Ins, e: &Epoch) -> Option<Gated<3>> {
    let fix = e.gnss.as_ref()?;
    let p = ins
        .update_position(&fix.lla, &fix.position_covariance(), None)
        .unwrap();
    ins.update_velocity(&fix.velocity, &fix.velocity_covariance(), None)
        .unwrap();
    Some(p)
}

/// Runs the filter over `data` from a start `dl` off the true lever arm; returns the final
/// lever arm error l − l̂ and σ.
fn calibrate(cfg: &SimConfig, data: &[Epoch], dl: Vector3<f64>) -> (Vector3<f64>, Vector3<f64>) {
    let start = Nominal {
        ba: Vector3::zeros(),
        bg: Vector3::zeros(),
        ..data[0].truth
    };
    let mut ins = Ins::new(
        start,
        cfg.lever + dl,
        prior(&cfg.noise),
        cfg.noise,
        LEVER_WALK,
        Switches::ALL,
    )
    .unwrap();
    for e in &data[..data.len() - 1] {
        fuse(&mut ins, e);
        ins.predict(&e.f, &e.w, cfg.imu_dt()).unwrap();
    }
    (cfg.lever - ins.lever(), ins.lever_sigma())
}

const START_ERROR: Vector3<f64> = Vector3::new(0.3, -0.3, 0.3);

/// The course's claim on a figure-of-eight (130 s: 10 s to start, then two figures, every
/// heading four times), starting 0.3 m off in each component: the horizontal lever
/// arm converges to the simulated one within 3σ, its σ well below a tenth of the prior. The
/// vertical component is turned only through the small roll and pitch (0.02, −0.03 rad), so
/// the same run determines it far less well: the filter says so (σ_z several times σ_x, σ_y)
/// and the error stays inside its 3σ.
#[test]
fn figure_of_eight_calibrates_the_horizontal_lever_arm() {
    let cfg = SimConfig {
        duration: 130.0,
        ..SimConfig::default()
    };
    for seed in [1, 2, 3] {
        let data = simulate(&cfg, seed).unwrap();
        let (err, sd) = calibrate(&cfg, &data, START_ERROR);
        println!("figure-of-eight seed {seed}: lever error {err:?} m, σ {sd:?} m");
        for i in 0..3 {
            assert!(
                err[i].abs() < 3.0 * sd[i],
                "axis {i}: {} vs 3σ {}",
                err[i],
                3.0 * sd[i]
            );
        }
        assert!(
            sd.x < 0.1 * LEVER_SIGMA && sd.y < 0.1 * LEVER_SIGMA,
            "{sd:?}"
        );
        assert!(sd.z > 3.0 * sd.x.max(sd.y), "{sd:?}");
    }
}

/// The same length of a straight line at 10 m/s (constant attitude, no rotation): the lever arm
/// is one with the position error, and its σ stays near the prior in every component, while
/// the estimate itself hardly moves from the start (the error stays near 0.3 m).
#[test]
fn straight_line_leaves_the_lever_arm_undetermined() {
    let cfg = SimConfig {
        duration: 100.0,
        ..SimConfig::default()
    };
    for seed in [1, 2, 3] {
        let data = simulate_straight(&cfg, 10.0, seed).unwrap();
        let (err, sd) = calibrate(&cfg, &data, START_ERROR);
        println!("straight seed {seed}: lever error {err:?} m, σ {sd:?} m");
        for i in 0..3 {
            assert!(sd[i] > 0.7 * LEVER_SIGMA, "axis {i}: σ {}", sd[i]);
            assert!(err[i].abs() < 3.0 * sd[i]);
        }
    }
}

/// One Monte Carlo run on the figure-of-eight: NEES (18 states) at every tenth IMU epoch,
/// NIS of every position fix.
fn consistency_run(cfg: &SimConfig, rng: &mut ChaCha8Rng) -> estimator_core::Result<RunRecord<18>> {
    let data = simulate(cfg, rng.gen()).unwrap();
    let sd = prior(&cfg.noise);
    let (start, lever) = perturbed_start(&data[0].truth, &cfg.lever, &sd, rng);
    let mut ins = Ins::new(start, lever, sd, cfg.noise, LEVER_WALK, Switches::ALL)?;
    let mut record = RunRecord::new();
    for (k, e) in data[..data.len() - 1].iter().enumerate() {
        if let Some(Gated::Accepted(nu)) = fuse(&mut ins, e) {
            record.record_innovation(&nu)?;
        }
        if k % 10 == 0 {
            record.record_state(
                &ins.error_against(&e.truth, &cfg.lever),
                &SVector::zeros(),
                ins.covariance(),
            )?;
        }
        ins.predict(&e.f, &e.w, cfg.imu_dt())?;
    }
    Ok(record)
}

/// Seeded Monte Carlo, 12 runs of 40 s on the figure-of-eight, the initial error (lever arm
/// included) drawn from the prior: the averaged NEES (18 dof) and the position NIS (3 dof)
/// inside their 95 % χ² bounds at ≥ 90 % of the epochs, and their time averages inside their
/// bounds.
#[test]
fn monte_carlo_nees_and_nis_inside_chi2_bounds() {
    let cfg = SimConfig {
        duration: 40.0,
        ..SimConfig::default()
    };
    let records = MonteCarlo::new(12, 2026)
        .unwrap()
        .run(|_, rng| consistency_run(&cfg, rng))
        .unwrap();
    common::assert_nees_and_nis_consistent(&records);
}
