//! The chapter "GNSS/INS integration": its outputs are current, and what it says of them holds.
//!
//! - the tunnel: the position errors inside ±3σ through the outage, the σ growing in it, the
//!   NIS of the GNSS updates inside its χ² bounds;
//! - loose against tight with three satellites: both inside their 3σ, the tight filter's
//!   error a fraction of dead reckoning's;
//! - open against closed loop: the same while the carried error is small, the open loop
//!   inconsistent once it is not;
//! - the 15-state error model's F: its blocks against the textbook closed forms (Groves,
//!   ch. 14): ∂δṗ/∂δv = I, ∂δv/∂δb_a = −Ĉ, ∂δθ/∂δb_g = −Ĉ, times Δt.
#![allow(non_snake_case)]

use estimator_book::generated::check_or_bless;
use estimator_book::gnss_ins::*;
use estimator_core::consistency::mean_bounds;
use estimator_core::nalgebra::{Matrix3, SVector, UnitQuaternion, Vector3};
use estimator_core::Process;
use estimator_models::strapdown::{error_state, radii};

fn mean(v: &[f64]) -> f64 {
    v.iter().sum::<f64>() / v.len() as f64
}

#[test]
fn tunnel_errors_stay_inside_three_sigma_and_the_outputs_are_current() {
    let run = tunnel_run(7).unwrap();
    for i in 0..3 {
        let share = share_inside(&run.records, i, |_| true);
        assert!(share >= 0.98, "state {i}: {share}");
        let out = share_inside(&run.records, i, |r| r.outage);
        assert!(out >= 0.98, "state {i} in the outage: {out}");
    }
    // The outage: the σ grows several times over, then the first fixes pull it back.
    let at = |t: f64| run.records.iter().find(|r| r.t >= t).unwrap();
    let (before, end, after) = (at(59.0), at(89.8), at(100.0));
    assert!(
        end.sigma[0] > 4.0 * before.sigma[0],
        "{} {}",
        end.sigma[0],
        before.sigma[0]
    );
    assert!(after.sigma[0] < 1.5 * before.sigma[0]);
    // The NIS of the updates (white for a consistent filter): its mean inside the 99 % bounds
    // of χ²(3K)/K.
    for nis in [&run.position_nis, &run.velocity_nis] {
        let b = mean_bounds(3, nis.len(), 0.99).unwrap();
        assert!(b.contains(mean(nis)), "mean NIS {} not in {b:?}", mean(nis));
    }
    let report = tunnel_report(&run);
    assert!(report.contains("At the end of the outage"));
    check_or_bless("gnss-ins-tunnel.txt", &report);
    check_or_bless("gnss-ins-tunnel.svg", &tunnel_figure(&run));
}

#[test]
fn three_satellites_tight_beats_loose_dead_reckoning() {
    let (rows, kept, in_view) = few_satellites(240.0, 60.0, 11).unwrap();
    assert_eq!(kept.len(), 3);
    assert!(in_view >= 5, "{in_view} in view");
    for r in &rows {
        assert!(
            r.loose.0 < 3.0 * r.loose.1,
            "loose at {}: {:?}",
            r.t,
            r.loose
        );
        assert!(
            r.tight3.0 < 3.0 * r.tight3.1,
            "tight at {}: {:?}",
            r.t,
            r.tight3
        );
    }
    let end = rows.last().unwrap();
    assert!(end.tight3.0 < 0.3 * end.loose.0, "{end:?}");
    assert!(end.tight3.1 < end.loose.1 / 3.0, "{end:?}");
    // Two satellites: the σ still says "better than dead reckoning"; the error does not.
    assert!(end.tight2.1 < end.loose.1);
    assert!(end.tight2.0 > 0.8 * end.loose.0, "{end:?}");
    check_or_bless(
        "gnss-ins-few-satellites.txt",
        &few_satellites_report(&rows, &kept, in_view, 60.0),
    );
    check_or_bless("gnss-ins-few-satellites.svg", &few_satellites_figure(&rows));
}

#[test]
fn open_loop_breaks_down_when_the_carried_error_is_large() {
    let biases = [100.0, 1000.0, 3000.0];
    let mut rows = Vec::new();
    for b in biases {
        let (closed, open) = open_vs_closed(300.0, b, 3).unwrap();
        rows.push((b, closed, open));
    }
    for (b, closed, _) in &rows {
        assert!(
            closed.inside >= 0.98,
            "closed loop, {b} °/h: {}",
            closed.inside
        );
        assert_eq!(closed.carried, (0.0, 0.0));
    }
    let (_, closed, open) = &rows[0];
    assert!(open.inside >= 0.98 && (open.rms_horizontal - closed.rms_horizontal).abs() < 0.05);
    let (_, closed, open) = &rows[2];
    assert!(open.carried.1 > 0.5, "δθ̂ carried {}", open.carried.1);
    assert!(open.inside < 0.6, "{}", open.inside);
    assert!(open.rms_horizontal > 3.0 * closed.rms_horizontal);
    check_or_bless("gnss-ins-loops.txt", &open_vs_closed_report(300.0, &rows));
}

#[test]
fn the_error_models_f_has_the_textbook_blocks() {
    let (lat, h, dt) = (0.7, 300.0, 0.02);
    let (rm, rn) = radii(lat);
    let c = UnitQuaternion::from_euler_angles(0.1, -0.2, 1.1)
        .to_rotation_matrix()
        .into_inner();
    let params = error_state::StepParams {
        dt,
        n: error_state::StepNominal {
            lat,
            h,
            rm,
            rn,
            v: Vector3::new(8.0, -3.0, 0.1),
            c,
            f: Vector3::new(0.3, 0.2, -9.8),
            earth: 1.0,
            transport: 1.0,
            coriolis: 1.0,
            phi_a: 1.0,
            phi_g: 1.0,
        },
    };
    let t = error_state::Step.transition(&SVector::zeros(), &SVector::zeros(), &params);
    let block = |r: usize, c: usize| t.F.fixed_view::<3, 3>(r, c).into_owned();
    let close = |a: Matrix3<f64>, b: Matrix3<f64>, tol: f64| (a - b).abs().max() < tol;
    // ∂δp/∂δv: Δt on the diagonal (the radii ratio is 1 at δp = 0).
    assert!(close(block(0, 3), Matrix3::identity() * dt, 1e-12));
    // ∂δv/∂δb_a = −Ĉ Δt and ∂δθ/∂δb_g = −Ĉ Δt.
    assert!(close(block(3, 9), -c * dt, 1e-12));
    assert!(close(block(6, 12), -c * dt, 1e-12));
    // ∂δv/∂δθ = −[(Ĉ f)×] Δt: the tilt turns the specific force.
    let cf = c * params.n.f;
    assert!(close(block(3, 6), -cf.cross_matrix() * dt, 1e-12));
    let page = jacobians_page();
    assert!(page.contains("F_{\\delta\\theta\\,\\delta b_g}"));
    assert_eq!(page.matches("$$\nH = ").count(), 1);
    check_or_bless("gnss-ins-jacobians.md", &page);
}

/// Exercise 1: a 30 s outage with the tactical IMU: ½ b_a t² = 0.44 m from the 100 µg
/// accelerometer bias, g b_g t³/6 = 0.43 m from the 2 °/h gyro bias.
#[test]
fn exercise_free_inertial_drift() {
    let g = 9.80665;
    let ba = 100e-6 * g;
    let bg = (2.0f64 / 3600.0).to_radians();
    let t: f64 = 30.0;
    assert!(
        (0.5 * ba * t * t - 0.44).abs() < 0.005,
        "{}",
        0.5 * ba * t * t
    );
    assert!((g * bg * t.powi(3) / 6.0 - 0.43).abs() < 0.005);
    assert!((bg - 9.70e-6).abs() < 0.01e-6);
}

/// Exercise 3: a 10 mrad heading error moves the predicted antenna by δθ × l = (2, 5, 0) mm,
/// through H's third attitude column (−l_y, l_x, 0) = (0.2, 0.5, 0).
#[test]
fn exercise_lever_arm_in_h() {
    use estimator_core::Measurement;
    let lever = Vector3::new(0.5, -0.2, -1.0);
    let params = error_state::PositionParams {
        c: Matrix3::identity(),
        lever,
    };
    let o = error_state::Position.observe(&SVector::zeros(), &params);
    assert!((o.H.fixed_view::<3, 3>(0, 0).into_owned() - Matrix3::identity()).norm() < 1e-15);
    let col = o.H.column(8).into_owned();
    assert!((col - Vector3::new(0.2, 0.5, 0.0)).norm() < 1e-15, "{col}");
    let mut dx = SVector::<f64, 15>::zeros();
    dx[8] = 0.01;
    let dz = error_state::Position.value(&dx, &params) - o.z;
    assert!(
        (dz - Vector3::new(0.002, 0.005, 0.0)).norm() < 1e-12,
        "{dz}"
    );
}

/// Exercise 4: at rest and level, a 1 mrad roll error makes the east velocity error grow at
/// g · 10⁻³ = 9.8 mm/s per second (read from the model's own F).
#[test]
fn exercise_tilt_from_f() {
    let (lat, h, dt) = (0.7, 0.0, 0.01);
    let (rm, rn) = radii(lat);
    let params = error_state::StepParams {
        dt,
        n: error_state::StepNominal {
            lat,
            h,
            rm,
            rn,
            v: Vector3::zeros(),
            c: Matrix3::identity(),
            f: Vector3::new(0.0, 0.0, -error_state::gravity(lat, h)),
            earth: 0.0,
            transport: 0.0,
            coriolis: 0.0,
            phi_a: 1.0,
            phi_g: 1.0,
        },
    };
    let t = error_state::Step.transition(&SVector::zeros(), &SVector::zeros(), &params);
    let rate = t.F.fixed_view::<3, 3>(3, 6) * Vector3::new(1e-3, 0.0, 0.0) / dt;
    assert!(
        (rate - Vector3::new(0.0, 9.80e-3, 0.0)).norm() < 0.01e-3,
        "{rate}"
    );
    assert!((0.5 * rate.y * 100.0 - 0.49).abs() < 0.005);
}

/// 16 short tunnels: the NEES of the position at the end of the outage, averaged over the runs,
/// inside the 99 % bounds of χ²(3·16)/16.
#[test]
fn monte_carlo_nees_at_the_end_of_the_outage() {
    let nees = outage_nees(0..16).unwrap();
    let b = mean_bounds(3, nees.len(), 0.99).unwrap();
    assert!(
        b.contains(mean(&nees)),
        "mean NEES {} not in {b:?}",
        mean(&nees)
    );
    let text = format!(
        "Position NEES at the end of a 15 s outage, {} runs: mean {:.2} (3 for a consistent filter; 99 % bounds of the mean {:.2} to {:.2})\n",
        nees.len(),
        mean(&nees),
        b.lower,
        b.upper
    );
    check_or_bless("gnss-ins-nees.txt", &text);
}
