//! Every generated model against outside answers: its value equals the user's own function, its
//! Jacobians equal central finite differences of that function, and its structured covariance
//! products equal the dense ones — at many seeded random points. And the runtime's Jacobian
//! self-check (`estimator_core::check`), called as a user calls it, on generated models.
#![allow(non_snake_case)]

use crate::common;

use common::{check_measurement, check_process, proptest_config as config, rng, uniform};
use estimator_core::check::{self, CheckOptions, Which};
use estimator_core::nalgebra::{SVector, Vector1, Vector3};
use estimator_core::{Measurement, Process};
use estimator_models::crane::{constant_velocity, crane, four_state, stationary};
use estimator_models::gnss::pseudorange::pv;
use estimator_models::ins::ins15;
use estimator_models::strapdown::error_state;
use proptest::prelude::*;
use rand::Rng;

proptest! {
    #![proptest_config(config(300))]

    #[test]
    fn crane_accelerating(x in prop::array::uniform3(-10.0..10.0f64), f in -5.0..5.0f64, dt in 0.001..1.0f64, seed in any::<u64>()) {
        let x = SVector::from(x);
        let u = Vector1::new(f);
        let user = |x: &SVector<f64, 3>, u: &SVector<f64, 1>| {
            crane::step(&crane::State::from_vector(x), &crane::Input::from_vector(u), dt).to_vector()
        };
        check_process(&crane::Step, user, &x, &u, &crane::StepParams { dt }, seed);
        let h = |x: &SVector<f64, 3>| Vector1::new(crane::range(&crane::State::from_vector(x)));
        check_measurement(&crane::Range, h, &x, &(), seed);
    }

    #[test]
    fn crane_stationary_and_constant_velocity(x in prop::array::uniform2(-10.0..10.0f64), dt in 0.001..1.0f64, seed in any::<u64>()) {
        let x2 = SVector::from(x);
        let x1 = Vector1::new(x[0]);
        let none = SVector::<f64, 0>::zeros();
        let user = |x: &SVector<f64, 1>, _: &SVector<f64, 0>| stationary::step(&stationary::State::from_vector(x)).to_vector();
        check_process(&stationary::Step, user, &x1, &none, &(), seed);
        let h = |x: &SVector<f64, 1>| Vector1::new(stationary::range(&stationary::State::from_vector(x)));
        check_measurement(&stationary::Range, h, &x1, &(), seed);
        let user = |x: &SVector<f64, 2>, _: &SVector<f64, 0>| {
            constant_velocity::step(&constant_velocity::State::from_vector(x), dt).to_vector()
        };
        check_process(&constant_velocity::Step, user, &x2, &none, &constant_velocity::StepParams { dt }, seed);
    }

    #[test]
    fn crane_four_state(x in prop::array::uniform4(-10.0..10.0f64), dt in 0.001..1.0f64, seed in any::<u64>()) {
        let x = SVector::from(x);
        let none = SVector::<f64, 0>::zeros();
        let user = |x: &SVector<f64, 4>, _: &SVector<f64, 0>| four_state::step(&four_state::State::from_vector(x), dt).to_vector();
        check_process(&four_state::Step, user, &x, &none, &four_state::StepParams { dt }, seed);
        let h = |x: &SVector<f64, 4>| Vector1::new(four_state::range(&four_state::State::from_vector(x)));
        check_measurement(&four_state::Range, h, &x, &(), seed);
        let h = |x: &SVector<f64, 4>| Vector1::new(four_state::accelerometer(&four_state::State::from_vector(x)));
        check_measurement(&four_state::Accelerometer, h, &x, &(), seed);
    }
}

fn ins_state(r: &mut rand::rngs::StdRng) -> SVector<f64, 15> {
    let mut x = uniform::<15>(r, -100.0, 100.0);
    for i in 3..6 {
        x[i] /= 5.0; // velocity, m/s
    }
    x[6] = uniform::<1>(r, -3.1, 3.1)[0]; // roll
    x[7] = uniform::<1>(r, -1.3, 1.3)[0]; // pitch, away from ±90°
    x[8] = uniform::<1>(r, -3.1, 3.1)[0]; // yaw
    for i in 9..15 {
        x[i] /= 1000.0; // biases
    }
    x
}

proptest! {
    #![proptest_config(config(300))]

    #[test]
    fn ins15_process_and_lever_arm(seed in any::<u64>(), dt in 0.001..0.1f64) {
        let mut r = rng(seed);
        let x = ins_state(&mut r);
        let mut u = uniform::<6>(&mut r, -3.0, 3.0);
        u[2] -= 9.8;
        let user = |x: &SVector<f64, 15>, u: &SVector<f64, 6>| {
            ins15::step(&ins15::State::from_vector(x), &ins15::Input::from_vector(u), dt).to_vector()
        };
        check_process(&ins15::Step, user, &x, &u, &ins15::StepParams { dt }, seed);
        let lever: Vector3<f64> = uniform::<3>(&mut r, -2.0, 2.0);
        let h = |x: &SVector<f64, 15>| ins15::gnss(&ins15::State::from_vector(x), &lever);
        check_measurement(&ins15::Gnss, h, &x, &ins15::GnssParams { lever }, seed);
    }
}

/// The structure of the INS Jacobians, against the counts of the design notes (46 of 225
/// nonzeros in F, 14 of them exactly one; 11 of 45 in H).
#[test]
fn ins15_structure() {
    let F = ins15::Step.symbolic().jacobian("F").unwrap();
    assert_eq!((F.rows(), F.cols()), (15, 15));
    assert_eq!(F.nonzeros(), 46);
    assert_eq!(F.entries.iter().filter(|e| e.expr.infix == "1").count(), 14);
    let H = ins15::Gnss.symbolic().jacobian("H").unwrap();
    assert_eq!((H.rows(), H.cols()), (3, 15));
    assert_eq!(H.nonzeros(), 11);
    // The structure is true of the numbers too: at random points the zeros are exact zeros.
    let mut r = rng(7);
    for _ in 0..50 {
        let x = ins_state(&mut r);
        let u = uniform::<6>(&mut r, -3.0, 3.0);
        let t = ins15::Step.transition(&x, &u, &ins15::StepParams { dt: 0.01 });
        let nz = t.F.iter().filter(|v| **v != 0.0).count();
        assert!(nz <= 46);
    }
}

/// The self-check on generated models, on their own values as a user calls it: clean on the
/// crane at a few points, on the strapdown error state (process, GNSS position and velocity
/// with a lever arm) at seeded random nominal points, and on the GNSS pseudorange at ECEF
/// points (receiver on the Earth's surface, satellite at GPS altitude); and an entry of the
/// strapdown F changed by hand is the worst, by its generated name.
#[test]
fn self_check_on_generated_models() {
    let step = CheckOptions::default().with_names(crane::Step.symbolic());
    let range = CheckOptions::default().with_names(crane::Range.symbolic());
    for (x, f, dt) in [
        ([0.0, 0.0, 0.0], 0.0, 0.1),
        ([12.0, -3.5, 0.2], 9.7, 0.01),
        ([-1e4, 40.0, -0.05], -2.0, 1.0),
    ] {
        let (x, u) = (SVector::from(x), Vector1::new(f));
        let params = crane::StepParams { dt };
        let report = check::process_jacobians(&crane::Step, &x, &u, &params, &step).unwrap();
        assert!(report.is_ok(), "{report}");
        assert_eq!(report.checked, 12);
        let report = check::measurement_jacobians(&crane::Range, &x, &(), &range).unwrap();
        assert!(report.is_ok(), "{report}");
    }

    let step = CheckOptions::default().with_names(error_state::Step.symbolic());
    let position = CheckOptions::default().with_names(error_state::Position.symbolic());
    let velocity = CheckOptions::default().with_names(error_state::Velocity.symbolic());
    let mut r = rng(11);
    for _ in 0..20 {
        let p = crate::random_strapdown_params!(error_state::StepParams, &mut r);
        let x = uniform::<15>(&mut r, -0.1, 0.1);
        let u = uniform::<6>(&mut r, -0.01, 0.01);
        let report = check::process_jacobians(&error_state::Step, &x, &u, &p, &step).unwrap();
        assert!(report.is_ok(), "{report}");
        assert_eq!(report.checked, 15 * 15 + 15 * 6);
        let lever = uniform::<3>(&mut r, -2.0, 2.0);
        let params = error_state::PositionParams { c: p.n.c, lever };
        let report = check::measurement_jacobians(&error_state::Position, &x, &params, &position);
        assert!(report.as_ref().unwrap().is_ok(), "{}", report.unwrap());
        let (w, w_in) = (uniform(&mut r, -2.0, 2.0), uniform(&mut r, -1e-4, 1e-4));
        let params = error_state::VelocityParams {
            c: p.n.c,
            w,
            w_in,
            lever,
        };
        let report = check::measurement_jacobians(&error_state::Velocity, &x, &params, &velocity);
        assert!(report.as_ref().unwrap().is_ok(), "{}", report.unwrap());

        // ∂dv[0]/∂dth[1] (the tilt coupling, dt (C f)_D) off by 10⁻³.
        let mut t = error_state::Step.transition(&x, &u, &p);
        t.F[(3, 7)] += 1e-3;
        let f = |x: &SVector<f64, 15>| error_state::Step.value(x, &u, &p);
        let report = check::jacobian(Which::F, &t.F, f, &x, &step).unwrap();
        assert_eq!(report.mismatches.len(), 1, "{report}");
        assert_eq!(report.worst().unwrap().name, "∂dv[0]/∂dth[1]");
    }

    let pseudorange = CheckOptions::default().with_names(pv::Pseudorange.symbolic());
    for _ in 0..20 {
        let surface = uniform::<3>(&mut r, -1.0, 1.0).normalize() * 6.371e6;
        let sat = uniform::<3>(&mut r, -1.0, 1.0).normalize() * 2.6561e7;
        let mut x = SVector::<f64, 8>::zeros();
        x.fixed_rows_mut::<3>(0).copy_from(&surface);
        x.fixed_rows_mut::<3>(3)
            .copy_from(&uniform::<3>(&mut r, -30.0, 30.0));
        x[6] = r.gen_range(-3e5..3e5); // clock bias, m (1 ms)
        x[7] = r.gen_range(-100.0..100.0);
        let params = pv::PseudorangeParams { sat };
        let report = check::measurement_jacobians(&pv::Pseudorange, &x, &params, &pseudorange);
        assert!(report.as_ref().unwrap().is_ok(), "{}", report.unwrap());
    }
}
