//! A user's model whose state holds a rotation, through `entry!`: the program keeps the nominal
//! attitude and filters its error, and gives the same estimates as the module's typed `Filter`
//! (an `Eskf`) on the same log; its errors stay inside the σ it prints.

use std::process::ExitCode;

use estimator_cli::{CliError, Entry, Sim, SimOptions};
use estimator_core::nalgebra::{UnitQuaternion, Vector3};
use rand::SeedableRng;
use rand_distr::{Distribution, Normal};

use crate::common::{read_csv, s};

/// A gyro-driven attitude with the gyro's bias, observed through the directions of gravity and
/// of north in the body frame.
#[estimator_core::model]
pub mod spinner {
    use estimator_core::nalgebra::{UnitQuaternion, Vector3};

    /// The attitude q (body to reference) and the gyro bias.
    #[derive(Debug, Clone, PartialEq)]
    pub struct State {
        /// Attitude, body to reference.
        pub q: UnitQuaternion<f64>,
        /// Gyro bias (rad/s).
        #[random_walk(std = 1e-4)]
        pub b: Vector3<f64>,
    }

    /// The gyro reading.
    #[derive(Debug, Clone, PartialEq)]
    pub struct Input {
        /// Body rate (rad/s).
        #[noise(std = 0.01)]
        pub w: Vector3<f64>,
    }

    /// q ⊗ Exp((ω − b) dt).
    #[process]
    pub fn step(x: &State, u: &Input, dt: f64) -> State {
        State {
            q: x.q * UnitQuaternion::from_scaled_axis((u.w - x.b) * dt),
            b: x.b,
        }
    }

    /// The reference frame's up in the body frame.
    #[measurement(std = 0.05)]
    pub fn up(x: &State) -> Vector3<f64> {
        x.q.inverse_transform_vector(&Vector3::new(0.0, 0.0, 1.0))
    }

    /// The reference frame's north in the body frame.
    #[measurement(std = 0.05)]
    pub fn north(x: &State) -> Vector3<f64> {
        x.q.inverse_transform_vector(&Vector3::new(1.0, 0.0, 0.0))
    }
}

const DT: f64 = 0.01;
/// The sensors give a reading every this many steps.
const EVERY: usize = 10;

fn entry() -> Entry {
    estimator_cli::entry!(spinner, simulate = simulate)
}

/// The true body rate.
fn rate(t: f64) -> Vector3<f64> {
    Vector3::new(0.3 * t.sin(), 0.2 * (0.7 * t).cos(), 0.1)
}

/// A log: the gyro with the bias and noise, the two directions every `EVERY` steps, the truth
/// (the attitude as roll, pitch, yaw), in the columns the entry names.
fn simulate(opts: &SimOptions) -> Result<Sim, CliError> {
    let e = entry();
    let info = e.info();
    let mut columns = vec!["t".to_string()];
    columns.extend(info.inputs.iter().map(|v| v.name.clone()));
    for sensor in &info.sensors {
        columns.extend(sensor.columns.iter().map(|v| v.name.clone()));
    }
    columns.extend(info.states.iter().map(|v| format!("true_{}", v.name)));
    let mut rng = rand::rngs::StdRng::seed_from_u64(opts.seed);
    let (gyro, dir) = (
        Normal::new(0.0, 0.01).unwrap(),
        Normal::new(0.0, 0.05).unwrap(),
    );
    let mut q = UnitQuaternion::from_euler_angles(0.1, -0.2, 0.3);
    let b = Vector3::new(0.01, -0.02, 0.015);
    let steps = (opts.duration / DT).round() as usize;
    let mut rows = Vec::with_capacity(steps + 1);
    for k in 0..=steps {
        let t = k as f64 * DT;
        let w = rate(t);
        let mut row = vec![Some(t)];
        row.extend((w + b).iter().map(|&v| Some(v + gyro.sample(&mut rng))));
        for axis in [Vector3::z(), Vector3::x()] {
            let z = q.inverse_transform_vector(&axis);
            row.extend(
                z.iter()
                    .map(|&v| (k > 0 && k % EVERY == 0).then(|| v + dir.sample(&mut rng))),
            );
        }
        let (roll, pitch, yaw) = q.euler_angles();
        row.extend([roll, pitch, yaw, b.x, b.y, b.z].map(Some));
        rows.push(row);
        q *= UnitQuaternion::from_scaled_axis(w * DT);
    }
    Ok(Sim { columns, rows })
}

/// The spinner's entry as a program.
fn cli(args: &[&str]) -> ExitCode {
    let mut all = vec!["spinner"];
    all.extend_from_slice(args);
    estimator_cli::run_with(&[entry()], all)
}

#[test]
fn the_rotation_is_logged_as_roll_pitch_yaw() {
    let e = entry();
    let names: Vec<&str> = e.info().states.iter().map(|v| v.name.as_str()).collect();
    assert_eq!(
        names,
        ["q_roll", "q_pitch", "q_yaw", "b[0]", "b[1]", "b[2]"]
    );
    // The nominal state and input are the run's, not tuning keys.
    let tuning = e.model().tuning();
    assert!(tuning.params.get("x").is_none() && tuning.params.get("u").is_none());
    assert_eq!(cli(&["list"]), ExitCode::SUCCESS);
    assert_eq!(cli(&["explain", "spinner"]), ExitCode::SUCCESS);
}

#[test]
fn the_program_runs_the_models_error_state_filter() {
    let dir = tempfile::tempdir().unwrap();
    let (data, out) = (dir.path().join("data.csv"), dir.path().join("out.csv"));
    assert_eq!(
        cli(&["simulate", "spinner", "--duration", "60", "-o", s(&data)]),
        ExitCode::SUCCESS
    );
    assert_eq!(
        cli(&[
            "run",
            "spinner",
            "-i",
            s(&data),
            "-o",
            s(&out),
            "--gate",
            "1"
        ]),
        ExitCode::SUCCESS
    );
    let (header, rows) = read_csv(&data);
    let col = |h: &[String], name: &str| h.iter().position(|c| c == name).unwrap();
    // The typed filter on the same rows, from the program's default prior (x₀ = 0, σ₀ = 1).
    let x0 = spinner::State {
        q: UnitQuaternion::identity(),
        b: Vector3::zeros(),
    };
    let mut f = spinner::Filter::new(&x0, &estimator_core::nalgebra::SMatrix::identity()).unwrap();
    let cells = |r: &[Option<f64>], names: &[String; 3]| -> Option<Vector3<f64>> {
        let v: Vec<f64> = names
            .iter()
            .map(|n| r[col(&header, n)])
            .collect::<Option<_>>()?;
        Some(Vector3::from_column_slice(&v))
    };
    let info = entry();
    let (inputs, up, north) = {
        let i = info.info();
        let n = |v: &estimator_cli::Var| v.name.clone();
        let three = |v: &[estimator_cli::Var]| -> [String; 3] { [n(&v[0]), n(&v[1]), n(&v[2])] };
        (
            three(&i.inputs),
            three(&i.sensors[0].columns),
            three(&i.sensors[1].columns),
        )
    };
    for w in rows.windows(2) {
        let u = spinner::Input {
            w: cells(&w[0], &inputs).unwrap(),
        };
        f.predict(&u, w[1][0].unwrap() - w[0][0].unwrap()).unwrap();
        if let Some(z) = cells(&w[1], &up) {
            f.update_up(&z).unwrap();
        }
        if let Some(z) = cells(&w[1], &north) {
            f.update_north(&z).unwrap();
        }
    }
    let (oh, orows) = read_csv(&out);
    let last = orows.last().unwrap();
    let got = |name: &str| last[col(&oh, name)].unwrap();
    let (roll, pitch, yaw) = f.state().q.euler_angles();
    let typed = [
        roll,
        pitch,
        yaw,
        f.state().b.x,
        f.state().b.y,
        f.state().b.z,
    ];
    let names = ["q_roll", "q_pitch", "q_yaw", "b[0]", "b[1]", "b[2]"];
    for (name, v) in names.iter().zip(typed) {
        assert!(
            (got(name) - v).abs() <= 1e-12,
            "{name}: the program {} against the typed filter {v}",
            got(name)
        );
    }
    // Both are right: the final errors inside 3σ, the NEES finite.
    for name in names {
        let e = got(name) - last[col(&oh, &format!("true_{name}"))].unwrap();
        let sigma = got(&format!("sigma_{name}"));
        assert!(e.abs() <= 3.0 * sigma, "{name}: error {e}, σ {sigma}");
    }
    assert!(got("nees").is_finite());
}

/// `explain --at` of a model with rotations: at a nominal point (the log's form) and input, F
/// and H are the error-state model's, each column a central difference of the typed model
/// through ⊕ and ⊖: (f(x̂ ⊕ δ) ⊖ f(x̂)) and h(x̂ ⊕ δ).
#[test]
fn at_a_point_the_jacobians_are_the_error_states() {
    use estimator_core::nalgebra::SVector;
    let e = entry();
    let (x_log, w) = ([0.3, -0.4, 1.2, 0.01, 0.02, -0.03], [0.2, -0.1, 0.05]);
    let mut params = estimator_cli::Params::new();
    params.insert("dt".into(), vec![0.1]);
    let ev = e.model().evaluate(&x_log, &w, &params).unwrap();
    let x = spinner::State {
        q: UnitQuaternion::from_euler_angles(0.3, -0.4, 1.2),
        b: Vector3::new(0.01, 0.02, -0.03),
    };
    let u = spinner::Input {
        w: Vector3::from(w),
    };
    let sp = spinner::StepParams { dt: 0.1 };
    let next = |x: &spinner::State| spinner::Step.next(x, &u, &sp);
    let (f0, eps) = (next(&x), 1e-6);
    let jacobian = |name: &str, k: usize| -> Vec<Vec<f64>> {
        ev[k]
            .jacobians
            .iter()
            .find(|j| j.0 == name)
            .unwrap()
            .1
            .clone()
    };
    let (f, h_up) = (jacobian("F", 0), jacobian("H", 1));
    for j in 0..6 {
        let mut d = SVector::<f64, 6>::zeros();
        d[j] = eps;
        let f_col =
            (f0.local(&next(&x.retract(&d))) - f0.local(&next(&x.retract(&-d)))) / (2.0 * eps);
        let h_col = (spinner::Up.predict(&x.retract(&d), &())
            - spinner::Up.predict(&x.retract(&-d), &()))
            / (2.0 * eps);
        for i in 0..6 {
            assert!((f[i][j] - f_col[i]).abs() < 1e-7, "F[{i}][{j}]");
        }
        for i in 0..3 {
            assert!((h_up[i][j] - h_col[i]).abs() < 1e-7, "H[{i}][{j}]");
        }
    }
    let h = spinner::Up.predict(&x, &());
    assert!(ev[1]
        .values
        .iter()
        .zip(h.iter())
        .all(|(a, b)| (a - b).abs() < 1e-12));
    assert!(ev[0].values.iter().all(|v| *v == 0.0));
}

/// `explain --at` through the program: the point's parameters are the step's `dt` alone (the
/// nominal state and input are the point's state and input, not parameters); a point in the
/// log's form (the rotation as `q_roll`, `q_pitch`, `q_yaw`) is read and evaluated; a point in
/// the stored form (`q[0]` …) or without `dt` is refused as bad input (exit code 1).
#[test]
fn the_program_explains_a_rotation_model_at_a_point() {
    let e = entry();
    assert_eq!(e.model().point_params(), ["dt"]);
    assert!(
        e.info().params().contains(&"x"),
        "the functions' own params hold x"
    );
    let dir = tempfile::tempdir().unwrap();
    let write = |name: &str, text: &str| {
        let path = dir.path().join(name);
        std::fs::write(&path, text).unwrap();
        path.to_str().unwrap().to_string()
    };
    let good = write(
        "good.json",
        r#"{"state": {"q_roll": 0.3, "q_pitch": -0.4, "q_yaw": 1.2,
                      "b[0]": 0.01, "b[1]": 0.02, "b[2]": -0.03},
            "input": {"w[0]": 0.2, "w[1]": -0.1, "w[2]": 0.05},
            "params": {"dt": 0.1}}"#,
    );
    assert_eq!(
        cli(&["explain", "spinner", "--at", &good]),
        ExitCode::SUCCESS
    );
    assert_eq!(
        cli(&["explain", "spinner", "--at", &good, "--json"]),
        ExitCode::SUCCESS
    );
    let stored = write(
        "stored.json",
        r#"{"state": {"q[0]": 1.0, "q[1]": 0.0, "q[2]": 0.0, "q[3]": 0.0,
                      "b[0]": 0.0, "b[1]": 0.0, "b[2]": 0.0},
            "input": {"w[0]": 0.0, "w[1]": 0.0, "w[2]": 0.0},
            "params": {"dt": 0.1}}"#,
    );
    assert_eq!(
        cli(&["explain", "spinner", "--at", &stored]),
        ExitCode::from(1)
    );
    let no_dt = write(
        "no_dt.json",
        r#"{"state": {"q_roll": 0.3, "q_pitch": -0.4, "q_yaw": 1.2,
                      "b[0]": 0.01, "b[1]": 0.02, "b[2]": -0.03},
            "input": {"w[0]": 0.2, "w[1]": -0.1, "w[2]": 0.05},
            "params": {}}"#,
    );
    assert_eq!(
        cli(&["explain", "spinner", "--at", &no_dt]),
        ExitCode::from(1)
    );
}
