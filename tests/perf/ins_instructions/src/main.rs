//! Runs N calls of one INS15 EKF operation on the inputs of `tests/benches/ins_step.rs`
//! (the filter stepped in place from the scenario's estimate), for counting instructions:
//!
//! `ins-instructions OP N` with OP one of predict_with_q, predict, update, update_sequential.
//! Instructions per call = (Ir(N) − Ir(0)) / N, e.g. with
//! `valgrind --tool=callgrind --callgrind-out-file=/dev/null target/release/ins-instructions OP N`
//! (the "Collected" total) or `perf stat -e instructions:u`.
#![allow(non_snake_case)]
#![allow(deprecated)]

use std::hint::black_box;

use estimator_core::nalgebra::{SVector, Vector3};
use estimator_core::{Ekf, ProcessNoise};
use estimator_models::ins::ins15;
use estimator_tests::hand_ins::scenario;

fn main() {
    let mut args = std::env::args().skip(1);
    let op = args.next().expect("OP");
    let n: u64 = args.next().expect("N").parse().expect("N is a count");
    let s = scenario();
    let mut ekf = Ekf::new(s.x, s.P).expect("the scenario's P is SPD");
    let step = ins15::StepParams { dt: s.dt };
    let gnss = ins15::GnssParams { lever: s.l };
    let sigma_u = SVector::<f64, 6>::from_column_slice(&[0.05, 0.05, 0.05, 1e-3, 1e-3, 1e-3]);
    let mut random_walk = SVector::<f64, 15>::zeros();
    random_walk
        .fixed_rows_mut::<3>(9)
        .copy_from(&Vector3::repeat(1e-6));
    random_walk
        .fixed_rows_mut::<3>(12)
        .copy_from(&Vector3::repeat(1e-10));
    let noise = ProcessNoise {
        input_variance: sigma_u.component_mul(&sigma_u),
        random_walk,
    };
    let r_diag = s.R.diagonal();
    match op.as_str() {
        "predict_with_q" => {
            for _ in 0..n {
                black_box(&mut ekf)
                    .predict_with_q(
                        &ins15::Step,
                        black_box(&s.u),
                        black_box(&step),
                        black_box(&s.Q),
                    )
                    .expect("finite");
            }
        }
        "predict" => {
            for _ in 0..n {
                black_box(&mut ekf)
                    .predict(
                        &ins15::Step,
                        black_box(&s.u),
                        black_box(&step),
                        black_box(&noise),
                    )
                    .expect("finite");
            }
        }
        "update" => {
            for _ in 0..n {
                black_box(black_box(&mut ekf).update(
                    &ins15::Gnss,
                    black_box(&s.z),
                    black_box(&gnss),
                    black_box(&s.R),
                ))
                .expect("S is SPD at the scenario");
            }
        }
        "update_sequential" => {
            for _ in 0..n {
                black_box(black_box(&mut ekf).update_sequential(
                    &ins15::Gnss,
                    black_box(&s.z),
                    black_box(&gnss),
                    black_box(&r_diag),
                ))
                .expect("S is SPD at the scenario");
            }
        }
        other => panic!("unknown OP {other}"),
    }
    black_box(&ekf);
    // A digest of the final estimate, to compare implementations bit for bit.
    let mut h: u64 = 0xcbf29ce484222325;
    for v in ekf.state().iter().chain(ekf.covariance().iter()) {
        h = (h ^ v.to_bits()).wrapping_mul(0x100000001b3);
    }
    println!("{op} {n} digest {h:016x}");
}
