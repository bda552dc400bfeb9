//! GNSS/INS integration on real data: the drive-0708 IMU and GNSS logs, loosely coupled with
//! simulated outages, and the RTS-smoothed trajectory.
//!
//! The data are rtklibexplorer's `GNSS_IMU` car drive of 2025-07-08 (BSD 3-Clause), as described
//! in `shared/data/ins/drive-0708/README.md`: a 100 Hz MEMS IMU (`imu.csv`) and a 4 Hz RTK
//! solution (`gnss.pos`, RTKLIB format). This module has
//!
//! - readers for both files ([`parse_imu`], [`parse_pos`]) whose errors name the file, the
//!   line and the column ([`ReadError`]); they never panic on malformed input;
//! - the run's settings as a user writes them ([`settings`]: a TOML file, every key in the
//!   template `examples/gnss-ins.toml`; drive-0708's are `examples/drive-0708.toml`): the
//!   IMU-to-body rotation ([`euler_to_ctm`]), the lever arm, the IMU time offset, outage
//!   windows ([`outages_from_windows`]) and the IMU's noise ([`datasheet_noise`]);
//! - what the data tell about themselves, without any truth: the IMU's white noise in motion
//!   from first differences ([`noise_from_differences`]), the latency of the GNSS velocity
//!   against the GNSS position ([`velocity_lag`], 0.13 s here) and the IMU time offset from the
//!   gyro's yaw rate against the GNSS course rate ([`imu_time_offset`]; with its drift over the
//!   log, [`imu_time_drift`]: −0.110 s at the first sample and −2.89·10⁻⁴ s/s here, within the
//!   README's own timing check: the log received the IMU data up to 0.15 s late);
//! - the vehicle constraints in the model language ([`constraints`]: non-holonomic
//!   constraints and a zero-rate update over the 15 error states of
//!   [`strapdown::error_state`](crate::strapdown::error_state));
//! - the loosely coupled run ([`run`]): coarse levelling from the first stationary samples,
//!   heading from the GNSS velocity once the car moves, GNSS position and velocity at the
//!   antenna behind a χ² gate, the outages, optional ZUPT and NHC, and optionally a record of
//!   the error-state steps for the closed-loop RTS smoother ([`Run::smoothed`]);
//! - the README's evaluation ([`evaluate`]): the antenna's NED error against the GNSS solution
//!   interpolated to the output epochs, end-of-outage errors, and 95th percentiles per axis.
//!
//! # The closed-loop RTS smoother
//!
//! The filter injects its error estimate into the nominal state after every update, so the
//! filtered error is zero at every epoch and the predicted error of every step is zero. The
//! smoother then works on the error relative to the recorded nominal states: with C_k =
//! P_k⁺ F_kᵀ (P_{k+1}⁻)⁻¹ and δx_{k+1} the correction injected at epoch k+1 (zero where
//! nothing was fused), the smoothed error e relative to the nominal state after injection is
//!
//! e_N = 0,  e_k = C_k (δx_{k+1} + e_{k+1}),
//!
//! the RTS recursion x_{k|N} = x_k⁺ + C_k (x_{k+1|N} − x_{k+1}⁻) written in the frame of the
//! nominal states (x_k⁺ = 0 and x_{k+1}⁻ = 0 about the nominal before the injection, where
//! x_{k+1|N} = δx_{k+1} + e_{k+1}; the reset Jacobian is taken as identity, as in the filter).
//! The [`estimator_core::smoother::Recording`] observer cannot be used directly: it records an
//! `Ekf` whose state is the whole state, while [`Ins`](crate::strapdown::Ins) owns its `Ekf` and
//! resets it after every injection.
//!
//! # Example
//!
//! The readers on two lines of each file:
//!
//! ```
//! use approx::assert_relative_eq;
//! use estimator_models::gnss_ins::{parse_imu, parse_pos};
//!
//! let imu = parse_imu(
//!     "t_gps_s,acc_x,acc_y,acc_z,gyr_x,gyr_y,gyr_z\n\
//!      1436038461.8540,1.137571,0.304006,9.659550,-0.0062657,0.0165108,0.0029322\n",
//!     "imu.csv",
//! )
//! .unwrap();
//! assert_relative_eq!(imu[0].f.z, 9.659550);
//! let pos = parse_pos(
//!     "% header\n2025/07/08 19:34:18.499 40.0966268 -105.1474483 1601.4740000 1.0000000 \
//!      21.0000000 0.0098995 0.0098995 0.0100000 0.0000000 0.0000000 0.0000000 0.0000000 \
//!      0.0000000 0.0100000 -0.0020000 0.0090000 0.0586899 0.0586899 0.0586899 0.0000000 \
//!      0.0000000 0.0000000\n",
//!     "gnss.pos",
//! )
//! .unwrap();
//! assert_relative_eq!(pos[0].t, 1436038458.499, epsilon = 1e-6);
//! assert_relative_eq!(pos[0].velocity.z, -0.009); // NED: down = −up
//! let bad = parse_pos("2025/07/08 19:34:18.499 40.09x 1 2 3\n", "gnss.pos").unwrap_err();
//! assert_eq!((bad.line, bad.column), (1, 3));
//! ```
#![allow(non_snake_case)]

pub mod settings;
pub mod sim;

mod config;
mod diagnostics;
mod evaluate;
mod filter;
mod frame;
mod noise;
mod outage;
mod read;
mod run;
#[cfg(test)]
mod testing;
mod timing;

pub use config::{Nhc, RunConfig, Zupt};
pub use diagnostics::{
    lever_arm_from_accelerations, velocity_origin, LeverFromData, VelocityOrigin,
};
pub use evaluate::{evaluate, Evaluation, OutageError};
pub use filter::{constraints, Counts, Output, RunError};
pub use frame::{euler_to_ctm, lla_to_ecef, percentile, LocalNed};
pub use noise::{datasheet_noise, median_interval, noise_at_rest, noise_from_differences};
pub use outage::{outages_from_windows, Outage};
pub use read::{
    parse_imu, parse_pos, read_imu, read_pos, GnssEpoch, ImuSample, ReadError, IMU_HEADER,
};
pub use run::{run, Run};
pub use timing::{imu_time_drift, imu_time_offset, velocity_lag};
