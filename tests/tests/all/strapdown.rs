//! The 15-state error-state strapdown INS with GNSS: the symbolic Jacobians (snapshot) and their
//! finite-difference checks; the Earth rate not absorbed by the gyro bias standing still (and
//! absorbed when the filter leaves it out); seeded Monte Carlo NEES/NIS inside their χ²
//! bounds; outage bridging (covariance grows, error inside 3σ, the returning fix passes the
//! gate without a jump beyond it); the attitude through pitch ±90°; the real drive-0708 data.
#![allow(non_snake_case)]

use crate::common;

use common::{check_measurement, check_process, listing, proptest_config, rng, uniform};
use estimator_core::chi2;
use estimator_core::gating::{Gate, Gated};
use estimator_core::monte_carlo::{ChaCha8Rng, MonteCarlo, RunRecord};
use estimator_core::nalgebra::{Matrix3, SVector, UnitQuaternion, Vector3};
use estimator_core::Process;
use estimator_models::strapdown::{
    align, coarse_level, earth_field, error_state, heading_from_velocity,
    heading_sigma_from_velocity, level, radii, simulate, Alignment, AlignmentConfig, Epoch,
    ImuNoise, Ins, Motion, Nominal, SimConfig, Switches,
};
use proptest::prelude::*;
use rand::Rng;

#[test]
fn snapshot_error_state() {
    insta::assert_snapshot!(listing(error_state::SYMBOLIC));
}

/// The structure the error model must have: position from velocity, velocity from tilt and
/// accelerometer bias, attitude from gyro bias, biases decaying on their own.
#[test]
fn error_state_structure() {
    let n = Nominal::at_rest(0.7, 0.1, 100.0);
    let (rm, rn) = radii(n.lat);
    let params = error_state::StepParams {
        dt: 0.01,
        n: error_state::StepNominal {
            lat: n.lat,
            h: n.h,
            rm,
            rn,
            v: Vector3::new(10.0, 3.0, 0.0),
            c: Matrix3::identity(),
            f: Vector3::new(0.0, 0.0, -9.8),
            earth: 1.0,
            transport: 1.0,
            coriolis: 1.0,
            phi_a: 0.99,
            phi_g: 0.98,
        },
    };
    let t = error_state::Step.transition(&SVector::zeros(), &SVector::zeros(), &params);
    assert!(t.x.norm() < 1e-20, "f(0) = 0 up to rounding: {}", t.x);
    // δv from tilt: δv' = δv + δθ × (C f) dt, so with C f = (0, 0, −9.8) m/s²
    // dv_N/dθ_E = (C f)_D dt and dv_E/dθ_N = −(C f)_D dt.
    assert!((t.F[(3, 7)] + 9.8 * 0.01).abs() < 1e-12);
    assert!((t.F[(4, 6)] - 9.8 * 0.01).abs() < 1e-12);
    // δv from accelerometer bias: −C dt; δθ from gyro bias: −C dt.
    assert!((t.F[(3, 9)] + 0.01).abs() < 1e-15 && (t.F[(6, 12)] + 0.01).abs() < 1e-15);
    assert_eq!((t.F[(9, 9)], t.F[(12, 12)]), (0.99, 0.98));
    assert!((t.F[(2, 5)] - 0.01).abs() < 1e-15);
}

fn random_params(r: &mut rand::rngs::StdRng) -> error_state::StepParams {
    crate::random_strapdown_params!(error_state::StepParams, r)
}

fn random_error(r: &mut rand::rngs::StdRng) -> SVector<f64, 15> {
    let mut x = uniform::<15>(r, -1.0, 1.0);
    for i in 0..3 {
        x[i] *= 10.0; // m
        x[6 + i] *= 0.1; // rad
        x[9 + i] *= 0.1; // m/s²
        x[12 + i] *= 0.01; // rad/s
    }
    x
}

proptest! {
    #![proptest_config(proptest_config(150))]

    /// The generated F, G (process) and H (position and velocity with the lever arm) against
    /// central finite differences of the user's functions at random errors and nominal points.
    #[test]
    fn error_state_against_finite_differences(seed in any::<u64>()) {
        let mut r = rng(seed);
        let p = random_params(&mut r);
        let x = random_error(&mut r);
        let u = uniform::<6>(&mut r, -0.1, 0.1);
        let user = |x: &SVector<f64, 15>, u: &SVector<f64, 6>| {
            error_state::step(
                &error_state::State::from_vector(x), &error_state::Input::from_vector(u),
                p.dt, &p.n,
            ).to_vector()
        };
        check_process(&error_state::Step, user, &x, &u, &p, seed);
        let lever: Vector3<f64> = uniform(&mut r, -2.0, 2.0);
        let h = |x: &SVector<f64, 15>| error_state::position(&error_state::State::from_vector(x), &p.n.c, &lever);
        check_measurement(&error_state::Position, h, &x, &error_state::PositionParams { c: p.n.c, lever }, seed);
        let w: Vector3<f64> = uniform(&mut r, -2.0, 2.0);
        let w_in: Vector3<f64> = uniform(&mut r, -1e-4, 1e-4);
        let h = |x: &SVector<f64, 15>| error_state::velocity(&error_state::State::from_vector(x), &p.n.c, &w, &w_in, &lever);
        check_measurement(&error_state::Velocity, h, &x, &error_state::VelocityParams { c: p.n.c, w, w_in, lever }, seed);
    }
}

/// The prior: the tactical IMU's bias σ, 0.5 m, 0.05 m/s, 5 mrad of tilt, 10 mrad of heading.
fn prior(noise: &ImuNoise) -> SVector<f64, 15> {
    Ins::initial_sigmas(
        0.5,
        0.05,
        0.005,
        0.01,
        noise.accel_bias.sigma(),
        noise.gyro_bias.sigma(),
    )
}

/// What a run fuses: position and velocity at every fix, behind a gate if given.
fn fuse(ins: &mut Ins, e: &Epoch, cfg: &SimConfig, gate: Option<&Gate>) -> Option<Gated<3>> {
    let fix = e.gnss.as_ref()?;
    let p = ins
        .update_position(&fix.lla, &fix.position_covariance(), &cfg.lever, gate)
        .unwrap();
    ins.update_velocity(&fix.velocity, &fix.velocity_covariance(), &cfg.lever, gate)
        .unwrap();
    Some(p)
}

/// Standing still for 120 s, heading 0.5 rad, at 40° N: with the Earth rate in the filter the
/// horizontal gyro-bias estimate converges to the true bias within 3σ; with the Earth rate left
/// out it absorbs the Earth rate's north component Ω cos φ (11.2 deg/h) instead.
#[test]
fn stationary_gyro_bias_does_not_absorb_the_earth_rate() {
    let cfg = SimConfig {
        duration: 120.0,
        motion: Motion::Stationary,
        ..SimConfig::default()
    };
    let data = simulate(&cfg, 11).unwrap();
    let noise = ImuNoise::tactical();
    let mut sd = prior(&noise);
    for i in 12..15 {
        sd[i] = 1e-4; // 20 deg/h: room for the Earth rate to be absorbed
    }
    let run = |switches: Switches| {
        let start = Nominal {
            q: data[0].truth.q,
            ..data[0].truth
        };
        let start = Nominal {
            ba: Vector3::zeros(),
            bg: Vector3::zeros(),
            ..start
        };
        let mut ins = Ins::new(start, sd, noise, switches).unwrap();
        for e in &data[..data.len() - 1] {
            fuse(&mut ins, e, &cfg, None);
            ins.predict(&e.f, &e.w, cfg.imu_dt()).unwrap();
        }
        let truth = data.last().unwrap().truth;
        // The bias error rotated to NED: its north and east components.
        let c = truth.rotation();
        let err = c * (ins.nominal().bg - truth.bg);
        let P = ins.covariance().fixed_view::<3, 3>(12, 12).into_owned();
        let sd_ned = (c * P * c.transpose()).diagonal().map(f64::sqrt);
        (err, sd_ned)
    };
    let omega_n = error_state::OMEGA_IE * cfg.start.x.cos();
    let (err, sd) = run(Switches::ALL);
    println!(
        "Earth rate on: bias error N {:.2e} E {:.2e} rad/s, σ {:.1e} {:.1e}",
        err.x, err.y, sd.x, sd.y
    );
    assert!(err.x.abs() < 3.0 * sd.x && err.y.abs() < 3.0 * sd.y);
    assert!(
        err.x.abs() < 0.2 * omega_n,
        "{} vs Ω cos φ = {}",
        err.x,
        omega_n
    );
    let (err, sd) = run(Switches::NONE);
    println!(
        "Earth rate off: bias error N {:.2e} E {:.2e} rad/s (Ω cos φ = {omega_n:.2e})",
        err.x, err.y
    );
    assert!(
        (err.x - omega_n).abs() < 0.2 * omega_n,
        "{} vs Ω cos φ = {}",
        err.x,
        omega_n
    );
    assert!(err.x.abs() > 3.0 * sd.x);
}

/// One Monte Carlo run on the figure-of-eight: NEES at every tenth IMU epoch after the fix,
/// NIS of every position fix.
fn consistency_run(cfg: &SimConfig, rng: &mut ChaCha8Rng) -> estimator_core::Result<RunRecord<15>> {
    let data = simulate(cfg, rng.gen()).unwrap();
    let sd = prior(&cfg.noise);
    let start = data[0].truth.perturbed(&sd, rng);
    let mut ins = Ins::new(start, sd, cfg.noise, Switches::ALL)?;
    let mut record = RunRecord::new();
    for (k, e) in data[..data.len() - 1].iter().enumerate() {
        if let Some(Gated::Accepted(nu)) = fuse(&mut ins, e, cfg, None) {
            record.record_innovation(&nu)?;
        }
        if k % 10 == 0 {
            record.record_state(
                &ins.error_against(&e.truth),
                &SVector::zeros(),
                ins.covariance(),
            )?;
        }
        ins.predict(&e.f, &e.w, cfg.imu_dt())?;
    }
    Ok(record)
}

/// Seeded Monte Carlo, 12 runs of 40 s on the figure-of-eight (100 Hz IMU, 1 Hz GNSS): the
/// averaged NEES (15 dof) and the position NIS (3 dof) inside their 95 % χ² bounds at ≥ 90 %
/// of the epochs and their time averages inside their bounds.
#[test]
fn monte_carlo_nees_and_nis_inside_chi2_bounds() {
    let cfg = SimConfig {
        duration: 40.0,
        ..SimConfig::default()
    };
    let records = MonteCarlo::new(12, 2025)
        .unwrap()
        .run(|_, rng| consistency_run(&cfg, rng))
        .unwrap();
    common::assert_nees_and_nis_consistent(&records);
}

/// A 30 s outage on the figure-of-eight: the position σ grows monotonically, the error stays
/// inside 3σ; the first returning fix passes a 99.9 % gate and moves the position by no more
/// than the gate allows (the Mahalanobis length of the correction, in the prior's metric, is
/// at most √threshold).
#[test]
fn outage_bridging() {
    let cfg = SimConfig {
        duration: 100.0,
        outages: vec![(60.0, 90.0)],
        ..SimConfig::default()
    };
    let data = simulate(&cfg, 5).unwrap();
    let sd = prior(&cfg.noise);
    let start = data[0]
        .truth
        .perturbed(&sd, &mut MonteCarlo::new(1, 5).unwrap().rng(0));
    let mut ins = Ins::new(start, sd, cfg.noise, Switches::ALL).unwrap();
    let gate = Gate::new(0.999).unwrap();
    let mut last_sd = 0.0;
    let mut checked = false;
    for e in &data[..data.len() - 1] {
        let during = cfg.in_outage(e.t);
        if let Some(fix) = e.gnss.filter(|_| e.t >= 90.0 && !checked) {
            let P = ins.covariance().fixed_view::<3, 3>(0, 0).into_owned();
            let start = *ins.nominal();
            let outcome = ins
                .update_position(
                    &fix.lla,
                    &fix.position_covariance(),
                    &cfg.lever,
                    Some(&gate),
                )
                .unwrap();
            let Gated::Accepted(nu) = outcome else {
                panic!("the returning fix was rejected: {outcome:?}")
            };
            let after = *ins.nominal();
            let jump = start.ned_offset_of(&Vector3::new(after.lat, after.lon, after.h));
            let d2 = jump.dot(&(P.try_inverse().unwrap() * jump));
            println!(
                "returning fix: NIS {:.2} (gate {:.2}), jump {:.3} m, Mahalanobis² {:.2}",
                nu.nis,
                gate.threshold(3).unwrap(),
                jump.norm(),
                d2
            );
            assert!(d2 <= gate.threshold(3).unwrap());
            checked = true;
        } else {
            fuse(&mut ins, e, &cfg, Some(&gate));
        }
        if during {
            let err = ins.error_against(&e.truth);
            let s = ins.covariance().diagonal().map(f64::sqrt);
            let horizontal = (s[0] * s[0] + s[1] * s[1]).sqrt();
            assert!(horizontal >= last_sd, "σ shrank in the outage at {}", e.t);
            last_sd = horizontal;
            for i in 0..3 {
                assert!(
                    err[i].abs() < 3.0 * s[i],
                    "axis {i} at {}: {} vs 3σ {}",
                    e.t,
                    err[i],
                    3.0 * s[i]
                );
            }
        }
        ins.predict(&e.f, &e.w, cfg.imu_dt()).unwrap();
    }
    assert!(
        checked && last_sd > 1.0,
        "σ at the end of the outage {last_sd}"
    );
}

/// Pitching through +90° and over the top (a 0.3 rad/s loop for 20 s) with GNSS: the
/// quaternion attitude stays finite and its error stays small, where the Euler-angle model
/// divides by cos θ.
#[test]
fn attitude_through_pitch_90_degrees() {
    let cfg = SimConfig {
        duration: 20.0,
        motion: Motion::Tumble { rate: 0.3 },
        attitude: Vector3::new(0.0, 0.0, 0.3),
        ..SimConfig::default()
    };
    let data = simulate(&cfg, 3).unwrap();
    let sd = prior(&cfg.noise);
    let start = Nominal {
        ba: Vector3::zeros(),
        bg: Vector3::zeros(),
        ..data[0].truth
    };
    let mut ins = Ins::new(start, sd, cfg.noise, Switches::ALL).unwrap();
    let mut max_pitch: f64 = 0.0;
    let mut max_att_error: f64 = 0.0;
    for e in &data[..data.len() - 1] {
        fuse(&mut ins, e, &cfg, None);
        ins.predict(&e.f, &e.w, cfg.imu_dt()).unwrap();
        let err = ins.error_against(&e.truth);
        assert!(err.iter().all(|v| v.is_finite()));
        max_att_error = max_att_error.max(err.fixed_rows::<3>(6).norm());
        max_pitch = max_pitch.max(e.truth.q.euler_angles().1);
    }
    println!(
        "max pitch {:.4} rad, max attitude error {:.2e} rad",
        max_pitch, max_att_error
    );
    assert!(max_pitch > 0.999 * std::f64::consts::FRAC_PI_2);
    assert!(max_att_error < 0.01);
    // Near +90° the levelling formula still gives the pitch.
    let near = data.iter().min_by(|a, b| {
        let d = |e: &Epoch| (e.truth.q.euler_angles().1 - std::f64::consts::FRAC_PI_2).abs();
        d(a).total_cmp(&d(b))
    });
    let e = near.unwrap();
    let (_, pitch) = coarse_level(&e.f);
    assert!((pitch - e.truth.q.euler_angles().1).abs() < 0.01);
}

#[test]
fn chi2_gate_is_the_quantile() {
    assert!(
        (Gate::new(0.999).unwrap().threshold(3).unwrap() - chi2::quantile(3, 0.999).unwrap()).abs()
            < 1e-12
    );
}

/// A configuration the noise models refuse (an IMU rate of zero: an infinite step) is an error,
/// not a panic.
#[test]
fn a_bad_simulation_config_is_an_error() {
    for imu_rate in [0.0, -100.0, f64::NAN] {
        let cfg = SimConfig {
            imu_rate,
            ..SimConfig::default()
        };
        assert!(simulate(&cfg, 1).is_err(), "imu_rate {imu_rate}");
    }
    for (mag_rate, mag_std) in [(0.0, 0.1), (f64::NAN, 0.1), (10.0, -1.0), (10.0, f64::NAN)] {
        let cfg = SimConfig {
            mag_rate,
            mag_std,
            ..SimConfig::default()
        };
        assert!(
            simulate(&cfg, 1).is_err(),
            "magnetometer {mag_rate} Hz, σ {mag_std}"
        );
    }
}

/// The figure-of-eight stands still for its first 5 s: the alignment averages the first 4.5 s
/// (450 IMU samples, 45 magnetometer readings) and the filter starts at the end of them.
const SPAN: usize = 450;

/// The seeds of the alignment runs.
const ALIGNMENT_SEEDS: [u64; 8] = [101, 102, 103, 104, 105, 106, 107, 108];

/// The sensors as the alignment knows them: the simulator's IMU noise and magnetometer σ, the
/// declination of its field.
fn sensors(cfg: &SimConfig) -> AlignmentConfig {
    AlignmentConfig::new(&cfg.noise, cfg.imu_dt(), cfg.mag_std, cfg.declination()).unwrap()
}

/// The figure-of-eight from an attitude nobody knows: roll and pitch uniform in ±0.2 rad,
/// heading uniform in (−π, π].
fn unknown_attitude_run(seed: u64, duration: f64) -> (SimConfig, Vec<Epoch>) {
    let mut r = rng(seed);
    let cfg = SimConfig {
        duration,
        attitude: Vector3::new(
            r.gen_range(-0.2..0.2),
            r.gen_range(-0.2..0.2),
            r.gen_range(-std::f64::consts::PI..std::f64::consts::PI),
        ),
        ..SimConfig::default()
    };
    let data = simulate(&cfg, seed).unwrap();
    (cfg, data)
}

/// The angle `a` wrapped into (−π, π].
fn wrap(a: f64) -> f64 {
    a.sin().atan2(a.cos())
}

/// Alignment errors (estimate − truth) of roll, pitch and heading.
fn alignment_errors(a: &Alignment, truth: &Nominal) -> Vector3<f64> {
    let (r, p, y) = truth.q.euler_angles();
    Vector3::new(a.roll - r, a.pitch - p, wrap(a.heading - y))
}

/// The start of a filter after an alignment on the span: the IMU's position from the span's
/// last fix moved back through the lever arm at the aligned attitude, at rest.
fn start_after(a: &Alignment, data: &[Epoch], cfg: &SimConfig) -> Nominal {
    let fix = data[..SPAN].iter().rev().find_map(|e| e.gnss).unwrap();
    let antenna = Nominal {
        q: a.attitude(),
        ..Nominal::at_rest(fix.lla.x, fix.lla.y, fix.lla.z)
    };
    let imu = antenna.displaced(&-(antenna.rotation() * cfg.lever));
    Nominal {
        q: a.attitude(),
        ..Nominal::at_rest(imu.x, imu.y, imu.z)
    }
}

/// How often the position, velocity and attitude errors were inside 3σ.
#[derive(Default)]
struct Inside {
    checks: usize,
    inside: [usize; 9],
    worst: [f64; 9],
}

impl Inside {
    fn check(&mut self, ins: &Ins, truth: &Nominal) {
        let err = ins.error_against(truth);
        let s = ins.covariance().diagonal().map(f64::sqrt);
        self.checks += 1;
        for i in 0..9 {
            let ratio = err[i].abs() / s[i];
            self.inside[i] += usize::from(ratio < 3.0);
            self.worst[i] = self.worst[i].max(ratio);
        }
    }

    fn fraction(&self, i: usize) -> f64 {
        self.inside[i] as f64 / self.checks as f64
    }
}

/// The two-sided 98 % interval of a sum of `dof` squared standard normals.
fn chi2_interval(dof: usize) -> (f64, f64) {
    (
        chi2::quantile(dof, 0.01).unwrap(),
        chi2::quantile(dof, 0.99).unwrap(),
    )
}

/// (a) Stationary start at an unknown attitude, 8 seeds: roll and pitch by coarse levelling,
/// heading from the levelled magnetometer plus the declination. Each error is inside 3σ of
/// the σ the alignment reports, and over the seeds Σ (e/σ)² of each angle is inside the
/// 98 % χ²₈ interval (the σ neither too small nor too large). The filter started from the
/// alignment (its covariance correlating tilt and accelerometer bias) stays consistent on the
/// 60 s figure-of-eight with GNSS: every position, velocity and attitude error inside 3σ at
/// ≥ 99 % of the epochs checked (every tenth) over all seeds.
#[test]
fn alignment_at_rest_then_consistent_on_the_figure_of_eight() {
    let mut normalised = Vector3::<f64>::zeros();
    let mut inside = Inside::default();
    for seed in ALIGNMENT_SEEDS {
        let (cfg, data) = unknown_attitude_run(seed, 60.0);
        let a = align(&data[..SPAN], &sensors(&cfg)).unwrap();
        let (e, s) = (alignment_errors(&a, &data[0].truth), a.sigmas());
        println!(
            "seed {seed}: errors roll {:+.2e} pitch {:+.2e} heading {:+.2e} rad, σ {:.2e} {:.2e} {:.2e}",
            e.x, e.y, e.z, s.x, s.y, s.z
        );
        for i in 0..3 {
            assert!(
                e[i].abs() < 3.0 * s[i],
                "seed {seed} angle {i}: {} vs σ {}",
                e[i],
                s[i]
            );
            normalised[i] += (e[i] / s[i]).powi(2);
        }
        let P0 = a.initial_covariance(0.6, 0.02, cfg.noise.gyro_bias.sigma());
        let mut ins =
            Ins::with_covariance(start_after(&a, &data, &cfg), P0, cfg.noise, Switches::ALL)
                .unwrap();
        for (k, e) in data[..data.len() - 1].iter().enumerate().skip(SPAN) {
            fuse(&mut ins, e, &cfg, None);
            if k % 10 == 0 {
                inside.check(&ins, &e.truth);
            }
            ins.predict(&e.f, &e.w, cfg.imu_dt()).unwrap();
        }
    }
    let (lo, hi) = chi2_interval(ALIGNMENT_SEEDS.len());
    println!(
        "Σ (e/σ)² roll {:.2}, pitch {:.2}, heading {:.2} (98 % interval [{lo:.2}, {hi:.2}])",
        normalised.x, normalised.y, normalised.z
    );
    for i in 0..3 {
        assert!(
            lo < normalised[i] && normalised[i] < hi,
            "angle {i}: {}",
            normalised[i]
        );
    }
    for i in 0..9 {
        println!(
            "state {i}: inside 3σ at {:.4} of {} checks, worst |e|/σ {:.2}",
            inside.fraction(i),
            inside.checks,
            inside.worst[i]
        );
        assert!(
            inside.fraction(i) >= 0.99,
            "state {i}: {:.4}",
            inside.fraction(i)
        );
    }
}

/// The speed above which a GNSS velocity gives the heading (m/s): the figure-of-eight's first
/// fix above it is at 7 s, 4 m/s, where σ_ψ = 0.05/4 = 12.5 mrad.
const HEADING_SPEED: f64 = 3.0;

/// (b) Heading from the GNSS velocity once moving, 8 seeds: levelled at rest, then the filter
/// starts with the heading unknown (a guess of 0 with the σ of a uniform heading, π/√3) at
/// the first fix faster than 3 m/s, where the heading is set by `heading_from_velocity` with
/// σ_v/|v_h| (`Ins::set_heading`) and the position and velocity are taken from that fix
/// (`Ins::reset_to_fix`); every later fix is fused. The filter starts only then because an
/// INS propagated with its heading wrong by Δ compensates the horizontal Earth rate in the
/// wrong direction and tilts by up to 2Ω cos φ |sin(Δ/2)| ≈ 0.1 mrad/s, beyond what a
/// linearisation about the wrong heading describes (measured: a 2.5 s head start left a tilt
/// error of 0.4 mrad, 3.3σ, on a seed with Δ ≈ π); the levelled roll and pitch still hold at
/// the fix because the car drives straight, without rotating, until then.
///
/// Checked: the heading error just after is inside 3σ of the σ set for each seed and
/// Σ (e/σ)² over the seeds inside the 98 % χ²₈ interval; afterwards the attitude errors
/// (tilt and heading) stay inside 3σ at ≥ 99 % of the epochs checked (every tenth).
/// Position and velocity are printed, not asserted: on these seeds a filter started at the
/// truth with the standard prior keeps its down position inside 3σ at only 98.6 % of the
/// epochs as well (measured), a property of the loosely coupled filter on these seeds, not
/// of the alignment.
#[test]
fn heading_from_gnss_velocity_once_moving() {
    let unknown = std::f64::consts::PI / 3f64.sqrt();
    let mut normalised = 0.0;
    let mut inside = Inside::default();
    for seed in ALIGNMENT_SEEDS.map(|s| s + 100) {
        let (cfg, data) = unknown_attitude_run(seed, 60.0);
        let a = level(&data[..SPAN], &sensors(&cfg), 0.0, unknown).unwrap();
        let mut ins = None;
        for (k, e) in data[..data.len() - 1].iter().enumerate().skip(SPAN) {
            match &mut ins {
                None => {
                    let Some(fix) = e.gnss.filter(|f| f.velocity.xy().norm() > HEADING_SPEED)
                    else {
                        continue;
                    };
                    let start = Nominal {
                        q: a.attitude(),
                        ..Nominal::at_rest(fix.lla.x, fix.lla.y, fix.lla.z)
                    };
                    // Position and velocity σ are replaced by the fix's at the reset.
                    let P0 = a.initial_covariance(1.0, 1.0, cfg.noise.gyro_bias.sigma());
                    let mut filter =
                        Ins::with_covariance(start, P0, cfg.noise, Switches::ALL).unwrap();
                    let sigma = heading_sigma_from_velocity(&fix.velocity, fix.velocity_std);
                    filter
                        .set_heading(heading_from_velocity(&fix.velocity), sigma)
                        .unwrap();
                    filter.reset_to_fix(&fix, &cfg.lever).unwrap();
                    let err =
                        wrap(filter.nominal().q.euler_angles().2 - e.truth.q.euler_angles().2);
                    println!(
                        "seed {seed}: heading set at {:.1} s, {:.2} m/s: error {:+.2e} rad, σ {:.2e} (the guess was {:+.2} rad off)",
                        e.t,
                        fix.velocity.xy().norm(),
                        err,
                        sigma,
                        wrap(e.truth.q.euler_angles().2)
                    );
                    assert!(err.abs() < 3.0 * sigma, "seed {seed}: {err} vs σ {sigma}");
                    assert!(e.t < 10.0, "seed {seed}: heading only at {} s", e.t);
                    normalised += (err / sigma).powi(2);
                    filter.predict(&e.f, &e.w, cfg.imu_dt()).unwrap();
                    ins = Some(filter);
                }
                Some(filter) => {
                    fuse(filter, e, &cfg, None);
                    if k % 10 == 0 {
                        inside.check(filter, &e.truth);
                    }
                    filter.predict(&e.f, &e.w, cfg.imu_dt()).unwrap();
                }
            }
        }
        assert!(ins.is_some(), "seed {seed}: no heading");
    }
    let (lo, hi) = chi2_interval(ALIGNMENT_SEEDS.len());
    println!(
        "Σ (e/σ)² of the velocity heading: {normalised:.2} (98 % interval [{lo:.2}, {hi:.2}])"
    );
    assert!(lo < normalised && normalised < hi, "{normalised}");
    for i in 0..9 {
        println!(
            "state {i}: inside 3σ at {:.4} of {} checks, worst |e|/σ {:.2}",
            inside.fraction(i),
            inside.checks,
            inside.worst[i]
        );
    }
    for i in 6..9 {
        assert!(
            inside.fraction(i) >= 0.99,
            "state {i}: {:.4}",
            inside.fraction(i)
        );
    }
}

/// (c) A declination wrong by ΔD = 3° turns the aligned attitude by exactly ΔD about the NED
/// down axis (not the body's z axis: the body is tilted), so roll and pitch are unchanged and
/// the heading error grows by ΔD; against the truth the heading error is ΔD within 3σ of the
/// alignment's σ, and the error state sees it as δθ_D = −ΔD.
#[test]
fn a_wrong_declination_turns_the_heading_by_its_error() {
    let dD = 3f64.to_radians();
    for seed in [201, 202, 203] {
        let (cfg, data) = unknown_attitude_run(seed, 5.0);
        let right_cfg = sensors(&cfg);
        let wrong_cfg = AlignmentConfig {
            declination: right_cfg.declination + dD,
            ..right_cfg
        };
        let right = align(&data[..SPAN], &right_cfg).unwrap();
        let wrong = align(&data[..SPAN], &wrong_cfg).unwrap();
        let turn = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), dD);
        let angle = (wrong.attitude() * (turn * right.attitude()).inverse()).angle();
        assert!(angle < 1e-12, "seed {seed}: {angle}");
        assert_eq!((wrong.roll, wrong.pitch), (right.roll, right.pitch));
        let truth = &data[0].truth;
        let (er, ew) = (
            alignment_errors(&right, truth),
            alignment_errors(&wrong, truth),
        );
        assert!((wrap(ew.z - er.z) - dD).abs() < 1e-12);
        let s = right.sigmas().z;
        println!(
            "seed {seed}: heading error {:+.3e} rad with the right declination, {:+.3e} with ΔD = {dD:.3e} (σ {s:.1e})",
            er.z, ew.z
        );
        assert!((ew.z - dD).abs() < 3.0 * s);
        // In the error state's coordinates: the rotation vector of C_true Ĉᵀ.
        let dth = |q: UnitQuaternion<f64>| (truth.q * q.inverse()).scaled_axis();
        let (a, b) = (dth(right.attitude()), dth(wrong.attitude()));
        let second_order = a.norm() * dD;
        assert!(
            (b - a - Vector3::new(0.0, 0.0, -dD)).norm() < second_order,
            "seed {seed}: {b} vs {a}"
        );
    }
}

/// The alignment refuses, with an error and no panic, an empty span, a non-finite reading, a
/// span without magnetometer readings, a field too close to vertical and a bad σ; a steep
/// but usable field (80°) still aligns.
#[test]
fn alignment_refuses_what_gives_no_attitude() {
    let cfg = SimConfig {
        duration: 1.0,
        motion: Motion::Stationary,
        ..SimConfig::default()
    };
    let data = simulate(&cfg, 1).unwrap();
    let s = sensors(&cfg);
    assert!(align(&data, &s).is_ok());
    assert!(align(&[], &s).is_err());
    assert!(level(&[], &s, 0.0, 1.0).is_err());
    let mut bad = data.clone();
    bad[7].f.y = f64::NAN;
    assert!(matches!(
        align(&bad, &s),
        Err(estimator_core::Error::NonFinite { index: 7, .. })
    ));
    let mut bad = data.clone();
    bad[20].mag = Some(Vector3::new(f64::INFINITY, 0.0, 0.0));
    assert!(matches!(
        align(&bad, &s),
        Err(estimator_core::Error::NonFinite { index: 20, .. })
    ));
    let no_mag: Vec<Epoch> = data
        .iter()
        .map(|e| Epoch {
            mag: None,
            ..e.clone()
        })
        .collect();
    assert!(align(&no_mag, &s).is_err());
    assert!(level(&no_mag, &s, 0.0, 1.0).is_ok());
    for (inclination, ok) in [(80.0, true), (89.0, false), (90.0, false)] {
        let steep = SimConfig {
            mag_field: earth_field(52.0, f64::to_radians(inclination), 0.0),
            ..cfg.clone()
        };
        let data = simulate(&steep, 1).unwrap();
        assert_eq!(align(&data, &s).is_ok(), ok, "inclination {inclination}°");
    }
    for bad in [
        AlignmentConfig {
            accel_std: -1.0,
            ..s
        },
        AlignmentConfig {
            mag_std: f64::NAN,
            ..s
        },
        AlignmentConfig {
            declination: f64::INFINITY,
            ..s
        },
    ] {
        assert!(align(&data, &bad).is_err());
    }
    assert!(level(&data, &s, 0.0, -1.0).is_err());
}

/// The magnetometer reads the field in the body frame, C_trueᵀ B_n + b_m (exactly, without
/// noise), at its rate; with noise, Σ (r/σ)² of its residuals is inside the 99.8 % χ²
/// interval; and its settings leave every IMU, GNSS and truth value of a seed unchanged (its
/// noise is a stream of its own).
#[test]
fn magnetometer_reads_the_field_and_leaves_the_other_draws_alone() {
    let base = SimConfig {
        duration: 20.0,
        ..SimConfig::default()
    };
    let exact = SimConfig {
        mag_std: 0.0,
        mag_rate: 50.0,
        mag_bias: Vector3::new(3.0, -1.0, 2.0),
        ..base.clone()
    };
    let (a, b) = (simulate(&base, 9).unwrap(), simulate(&exact, 9).unwrap());
    assert_eq!(a.len(), b.len());
    for (x, y) in a.iter().zip(&b) {
        assert!(x.f == y.f && x.w == y.w && x.gnss == y.gnss && x.truth == y.truth);
    }
    let readings: Vec<_> = b.iter().filter_map(|e| e.mag.map(|m| (e, m))).collect();
    assert_eq!(readings.len(), 1000);
    for (e, m) in &readings {
        let expected = e.truth.rotation().transpose() * exact.mag_field + exact.mag_bias;
        assert!((m - expected).norm() < 1e-12);
    }
    let mut sum = 0.0;
    let mut n = 0;
    for e in &a {
        if let Some(m) = e.mag {
            let r = m - e.truth.rotation().transpose() * base.mag_field;
            sum += (r / base.mag_std).norm_squared();
            n += 3;
        }
    }
    assert_eq!(n, 3 * 200);
    let (lo, hi) = (
        chi2::quantile(n, 0.001).unwrap(),
        chi2::quantile(n, 0.999).unwrap(),
    );
    println!("magnetometer Σ (r/σ)² {sum:.1} over {n} (99.8 % interval [{lo:.1}, {hi:.1}])");
    assert!(lo < sum && sum < hi);
    // The default field: 52 µT, 66° down, 8° east.
    let f = base.mag_field;
    assert!((f.norm() - 52.0).abs() < 1e-12);
    assert!((f.z.atan2(f.xy().norm()) - 66f64.to_radians()).abs() < 1e-12);
    assert!((base.declination() - 8f64.to_radians()).abs() < 1e-12);
}

/// `Ins::set_heading` turns the tilt's covariance with the heading: a quarter turn swaps the
/// north and east tilt variances and carries the tilt's covariance with the accelerometer bias
/// along; the heading's own variance restarts at σ² with no covariances. `Ins::reset_to_fix`
/// puts the antenna (through the lever arm) exactly at the fix, with the fix's covariances.
#[test]
fn set_heading_turns_the_tilt_and_reset_to_fix_moves_to_the_fix() {
    let start = Nominal {
        q: UnitQuaternion::from_euler_angles(0.1, -0.05, 0.3),
        ..Nominal::at_rest(0.7, -1.8, 100.0)
    };
    let mut P = estimator_core::nalgebra::SMatrix::<f64, 15, 15>::identity();
    P[(6, 6)] = 4e-6;
    P[(7, 7)] = 1e-6;
    P[(6, 9)] = 1e-7;
    P[(9, 6)] = 1e-7;
    P[(8, 6)] = 1e-4;
    P[(6, 8)] = 1e-4;
    let mut ins = Ins::with_covariance(start, P, ImuNoise::tactical(), Switches::ALL).unwrap();
    ins.set_heading(0.3 + std::f64::consts::FRAC_PI_2, 0.01)
        .unwrap();
    let (roll, pitch, yaw) = ins.nominal().q.euler_angles();
    assert!((roll - 0.1).abs() < 1e-12 && (pitch + 0.05).abs() < 1e-12);
    assert!((yaw - 0.3 - std::f64::consts::FRAC_PI_2).abs() < 1e-12);
    let P = ins.covariance();
    // R_z(90°) takes north to east: δθ' = (−δθ_E, δθ_N).
    assert!((P[(6, 6)] - 1e-6).abs() < 1e-18 && (P[(7, 7)] - 4e-6).abs() < 1e-18);
    assert!(P[(6, 9)].abs() < 1e-18 && (P[(7, 9)] - 1e-7).abs() < 1e-18);
    assert!((P[(8, 8)] - 1e-4).abs() < 1e-18);
    assert!((0..15).filter(|&i| i != 8).all(|i| P[(8, i)] == 0.0));
    assert!(ins.set_heading(0.0, -0.01).is_err() && ins.set_heading(f64::NAN, 0.01).is_err());

    let cfg = SimConfig {
        duration: 12.0,
        ..SimConfig::default()
    };
    let data = simulate(&cfg, 4).unwrap();
    let e = data.iter().rev().find(|e| e.gnss.is_some()).unwrap();
    let fix = e.gnss.unwrap();
    ins.reset_to_fix(&fix, &cfg.lever).unwrap();
    let (lla, v) = ins
        .nominal()
        .antenna(&cfg.lever, &ins.body_rate(), ins.switches());
    let offset = ins.nominal().ned_offset_of(&fix.lla) - ins.nominal().ned_offset_of(&lla);
    assert!(offset.norm() < 1e-6, "{offset}");
    assert!((v - fix.velocity).norm() < 1e-9);
    let P = ins.covariance();
    assert_eq!(
        P.fixed_view::<3, 3>(0, 0).into_owned(),
        fix.position_covariance()
    );
    assert_eq!(
        P.fixed_view::<3, 3>(3, 3).into_owned(),
        fix.velocity_covariance()
    );
    assert!((0..6).all(|i| (6..15).all(|j| P[(i, j)] == 0.0)));
}
