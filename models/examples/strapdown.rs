//! The closed-loop strapdown INS on a simulated figure-of-eight drive with a GNSS outage:
//! aligned at rest (roll and pitch by coarse levelling, heading from the magnetometer), then
//! prints the alignment's errors against its σ and the position error and its 3σ through the
//! run.

use estimator_models::strapdown::{
    align, simulate, AlignmentConfig, Ins, Motion, Nominal, SimConfig, Switches,
};

/// The alignment averages the first 4.5 s, at rest in both motions.
const SPAN: usize = 450;

#[allow(non_snake_case)]
fn main() {
    let motion = match std::env::args().nth(1).as_deref() {
        Some("stationary") => Motion::Stationary,
        _ => Motion::FigureOfEight,
    };
    let cfg = SimConfig {
        duration: 120.0,
        motion,
        outages: vec![(60.0, 90.0)],
        ..SimConfig::default()
    };
    let data = simulate(&cfg, 7).expect("a valid configuration");
    let sensors = AlignmentConfig::new(&cfg.noise, cfg.imu_dt(), cfg.mag_std, cfg.declination())
        .expect("a valid IMU rate");
    let a = align(&data[..SPAN], &sensors).expect("a stationary span with a usable field");
    let (r, p, y) = data[0].truth.q.euler_angles();
    let s = a.sigmas();
    println!(
        "alignment over {} IMU samples, {} magnetometer readings: roll error {:+.2e} (σ {:.1e}), pitch {:+.2e} (σ {:.1e}), heading {:+.2e} (σ {:.1e}) rad",
        a.accel_samples,
        a.mag_samples,
        a.roll - r,
        s.x,
        a.pitch - p,
        s.y,
        a.heading - y,
        s.z
    );
    let truth = &data[SPAN].truth;
    let start = Nominal {
        q: a.attitude(),
        ..Nominal::at_rest(truth.lat, truth.lon, truth.h)
    };
    let P0 = a.initial_covariance(1.0, 0.1, cfg.noise.gyro_bias.sigma());
    let mut ins = Ins::with_covariance(start, P0, cfg.noise, Switches::ALL).unwrap();
    for (k, e) in data[..data.len() - 1].iter().enumerate().skip(SPAN) {
        if let Some(fix) = &e.gnss {
            ins.update_position(&fix.lla, &fix.position_covariance(), &cfg.lever, None)
                .unwrap();
            ins.update_velocity(&fix.velocity, &fix.velocity_covariance(), &cfg.lever, None)
                .unwrap();
        }
        if k % 500 == 0 {
            let err = ins.error_against(&e.truth);
            let sd = ins.covariance().diagonal().map(f64::sqrt);
            println!(
                "t {:6.1}  dp {:7.3} {:7.3} {:7.3} (3σ {:6.3})  dθ {:8.5} {:8.5} {:8.5} (3σ {:.5})  dbg {:.2e} {:.2e} (3σ {:.1e})",
                e.t, err[0], err[1], err[2], 3.0 * sd[0], err[6], err[7], err[8], 3.0 * sd[8], err[12], err[13], 3.0 * sd[12]
            );
        }
        ins.predict(&e.f, &e.w, cfg.imu_dt()).unwrap();
    }
}
