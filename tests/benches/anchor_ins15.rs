//! Our row of the outside speed harness (`../shared/perf`, `MODEL.md`): the 15-state INS EKF of
//! [`estimator_models::ins::ins15`] (the harness's model: NED position and velocity, ZYX Euler
//! angles, accelerometer and gyro biases; GNSS antenna position through a lever arm) run as the
//! harness runs its C++ implementations (`cpp/bench.cpp`), so that the numbers sit in one
//! table:
//!
//! - the same fixed inputs, read from the harness's `build/inputs.txt`: x(15), P(225,
//!   column-major), u(6), dt, q(15), z(3), l(3), r(3);
//! - predict(x, P, u, dt, q) → x⁻ = f(x, u), P⁻ = F P Fᵀ + diag(q) (the diagonal Q as its
//!   vector, [`QNoise::Variances`]); update(x⁻, P⁻, z, l, r) →
//!   the Joseph-form update with R = diag(r); both the library's pure step kernel
//!   ([`estimator_core::ekf::kernel`]), every check included;
//! - the same timing: 5,000 warm-up calls, the batch length calibrated to about `batch_us`, the
//!   median ns per call over `batches` batches; "step chained" feeds x, P back (reset every
//!   1,000 steps);
//! - the same output: `OUTDIR/out_estimator.txt` (x_pred, P_pred, x_step, P_step) and a line
//!   `RESULT estimator <predict_ns> <update_ns> <step_ns> <step_chained_ns> <sink>`.
//!
//! `tests/perf/compare.sh` runs it next to the harness; by hand:
//! `anchor_ins15 INPUTS OUTDIR [batches=101] [batch_us=2000]` (the binary `cargo bench -p
//! estimator-tests --bench anchor_ins15 --no-run` builds). Run with no arguments (as a plain
//! `cargo bench` does) it says how to use it and exits.
#![allow(non_snake_case)]

use std::hint::black_box;
use std::time::Instant;

use estimator_core::ekf::kernel::{self, Estimate, QNoise, Update};
use estimator_core::nalgebra::{SMatrix, SVector, Vector3};
use estimator_models::ins::ins15;

type Vec15 = SVector<f64, 15>;
type Mat15 = SMatrix<f64, 15, 15>;

/// The harness's fixed inputs.
struct Inputs {
    x: Vec15,
    P: Mat15,
    u: SVector<f64, 6>,
    dt: f64,
    q: Vec15,
    z: Vector3<f64>,
    l: Vector3<f64>,
    r: Vector3<f64>,
}

fn read_inputs(path: &str) -> Result<Inputs, String> {
    let text = std::fs::read_to_string(path).map_err(|e| format!("{path}: {e}"))?;
    let v = text
        .split_whitespace()
        .enumerate()
        .map(|(i, t)| {
            t.parse::<f64>()
                .map_err(|e| format!("{path}: value {}: `{t}`: {e}", i + 1))
        })
        .collect::<Result<Vec<f64>, String>>()?;
    if v.len() != 15 + 225 + 6 + 1 + 15 + 9 {
        return Err(format!(
            "{path}: {} values, the harness writes 271 (x 15, P 225, u 6, dt, q 15, z 3, l 3, r 3)",
            v.len()
        ));
    }
    let mut at = 0;
    let mut take = |n: usize| {
        let s = &v[at..at + n];
        at += n;
        s
    };
    Ok(Inputs {
        x: Vec15::from_column_slice(take(15)),
        P: Mat15::from_column_slice(take(225)),
        u: SVector::<f64, 6>::from_column_slice(take(6)),
        dt: take(1)[0],
        q: Vec15::from_column_slice(take(15)),
        z: Vector3::from_column_slice(take(3)),
        l: Vector3::from_column_slice(take(3)),
        r: Vector3::from_column_slice(take(3)),
    })
}

/// predict(x, P, u, dt, q): x⁻ = f(x, u), P⁻ = F P Fᵀ + diag(q), the diagonal Q as its vector.
#[inline(never)]
fn predict(x: &Vec15, P: &Mat15, u: &SVector<f64, 6>, dt: f64, q: &Vec15) -> Estimate<15> {
    predict_with(x, P, u, dt, QNoise::Variances(q))
}

/// [`predict`] with the diagonal Q given as the full matrix ([`QNoise::Full`]), built each
/// call: what `Q_FORM=full` times, for the cost of the matrix form.
#[inline(never)]
fn predict_full(x: &Vec15, P: &Mat15, u: &SVector<f64, 6>, dt: f64, q: &Vec15) -> Estimate<15> {
    predict_with(x, P, u, dt, QNoise::Full(&Mat15::from_diagonal(q)))
}

#[inline(always)]
fn predict_with(
    x: &Vec15,
    P: &Mat15,
    u: &SVector<f64, 6>,
    dt: f64,
    noise: QNoise<'_, 15, 6>,
) -> Estimate<15> {
    let prior = Estimate { x: *x, P: *P };
    kernel::predict(&prior, &ins15::Step, u, &ins15::StepParams { dt }, noise)
        .expect("the harness's inputs are valid")
        .estimate
}

/// update(x⁻, P⁻, z, l, r): the Joseph-form update with R = diag(r).
#[inline(never)]
fn update(
    prior: &Estimate<15>,
    z: &Vector3<f64>,
    l: &Vector3<f64>,
    r: &Vector3<f64>,
) -> Estimate<15> {
    kernel::update(
        prior,
        &ins15::Gnss,
        z,
        &ins15::GnssParams { lever: *l },
        &Update::with_variances(r),
    )
    .expect("the harness's inputs are valid")
    .0
}

/// The harness's `median_ns`: warm-up, a batch length calibrated to about `batch_ns`, the
/// median per-call time over `batches` batches.
fn median_ns(mut f: impl FnMut(), batches: usize, batch_ns: f64) -> f64 {
    for _ in 0..5000 {
        f();
    }
    let mut n: u64 = 64;
    loop {
        let t0 = Instant::now();
        for _ in 0..n {
            f();
        }
        let el = t0.elapsed().as_nanos() as f64;
        if el > batch_ns / 4.0 || n > (1 << 26) {
            n = 16.max((n as f64 * batch_ns / el) as u64);
            break;
        }
        n *= 2;
    }
    let mut per: Vec<f64> = (0..batches)
        .map(|_| {
            let t0 = Instant::now();
            for _ in 0..n {
                f();
            }
            t0.elapsed().as_nanos() as f64 / n as f64
        })
        .collect();
    per.sort_by(f64::total_cmp);
    per[batches / 2]
}

fn dump(path: &str, pred: &Estimate<15>, step: &Estimate<15>) -> Result<(), String> {
    let mut s = String::new();
    for v in pred
        .x
        .iter()
        .chain(pred.P.iter())
        .chain(step.x.iter())
        .chain(step.P.iter())
    {
        // Shortest text that reads back to the same f64.
        s.push_str(&format!("{v:e} "));
    }
    s.push('\n');
    std::fs::write(path, s).map_err(|e| format!("{path}: {e}"))
}

fn main() -> Result<(), String> {
    let args: Vec<String> = std::env::args()
        .skip(1)
        .filter(|a| !a.starts_with("--"))
        .collect();
    let [inputs, outdir, rest @ ..] = args.as_slice() else {
        eprintln!(
            "anchor_ins15 INPUTS OUTDIR [batches] [batch_us]: the INS15 EKF timed as the outside \
             harness times its anchors; tests/perf/compare.sh runs it"
        );
        return Ok(());
    };
    let batches: usize = rest
        .first()
        .map_or(Ok(101), |s| s.parse())
        .map_err(|e| format!("batches: {e}"))?;
    let batch_us: f64 = rest
        .get(1)
        .map_or(Ok(2000.0), |s| s.parse())
        .map_err(|e| format!("batch_us: {e}"))?;
    if batches == 0 || batch_us.is_nan() || batch_us <= 0.0 {
        return Err("batches and batch_us must be positive".into());
    }
    let batch_ns = batch_us * 1e3;
    let i = read_inputs(inputs)?;
    // `Q_FORM=full`: the same with Q as a full matrix (the row is still named `estimator`).
    match std::env::var("Q_FORM").as_deref() {
        Ok("full") => time(&i, outdir, batches, batch_ns, predict_full),
        _ => time(&i, outdir, batches, batch_ns, predict),
    }
}

/// The harness's dump and its four timings, with `predict` as the prediction.
fn time(
    i: &Inputs,
    outdir: &str,
    batches: usize,
    batch_ns: f64,
    predict: impl Fn(&Vec15, &Mat15, &SVector<f64, 6>, f64, &Vec15) -> Estimate<15>,
) -> Result<(), String> {
    // The correctness dump: one predict, and one predict + update, from the fixed inputs.
    let pred = predict(&i.x, &i.P, &i.u, i.dt, &i.q);
    let step = update(&pred, &i.z, &i.l, &i.r);
    dump(&format!("{outdir}/out_estimator.txt"), &pred, &step)?;

    // One call on the fixed inputs, each hidden from the optimiser.
    let fixed_predict = || {
        predict(
            black_box(&i.x),
            black_box(&i.P),
            black_box(&i.u),
            black_box(i.dt),
            black_box(&i.q),
        )
    };
    let fixed_update = |p: &Estimate<15>| {
        update(
            black_box(p),
            black_box(&i.z),
            black_box(&i.l),
            black_box(&i.r),
        )
    };
    let mut sink = 0.0;
    let tp = median_ns(
        || {
            let p = fixed_predict();
            sink += p.x[0] + p.P[(14, 14)];
        },
        batches,
        batch_ns,
    );
    let tu = median_ns(
        || {
            let s = fixed_update(&pred);
            sink += s.x[0] + s.P[(14, 14)];
        },
        batches,
        batch_ns,
    );
    let ts = median_ns(
        || {
            let s = fixed_update(&fixed_predict());
            sink += s.x[0] + s.P[(14, 14)];
        },
        batches,
        batch_ns,
    );
    let mut chained = Estimate { x: i.x, P: i.P };
    let mut count: u64 = 0;
    let tc = median_ns(
        || {
            count += 1;
            if count.is_multiple_of(1000) {
                chained = Estimate { x: i.x, P: i.P };
            }
            let p = predict(
                &chained.x,
                &chained.P,
                black_box(&i.u),
                black_box(i.dt),
                black_box(&i.q),
            );
            chained = fixed_update(&p);
            sink += chained.x[0];
        },
        batches,
        batch_ns,
    );
    println!(
        "RESULT estimator {tp:.2} {tu:.2} {ts:.2} {tc:.2} {:.6e}",
        sink / 1e9
    );
    Ok(())
}
