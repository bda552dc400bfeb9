//! The multi-rate fusion runner (`estimator_core::fusion`) on the crane of the course, checked
//! against outside answers: a hand-written loop of `Ekf::predict`/`update` calls in the right
//! order (an independent implementation of the same schedule), the same events given in order
//! and shuffled, the closed-form NIS of a scalar innovation, and the truth of simulated data.
//!
//! Tests that compare with a hand-written loop bit for bit use a time step of 1/128 s, so that
//! every time stamp k·dt and every gap between two of them is exact in binary floating point and
//! the runner's step lengths (differences of time stamps) equal the loop's dt exactly.
#![allow(non_snake_case)]

use estimator_core::chi2;
use estimator_core::fusion::{EventError, Fusion, OnError, Source, StepKind, StepNoise};
use estimator_core::gating::Gate;
use estimator_core::model;
use estimator_core::nalgebra::{
    Matrix1, Matrix3, Matrix4, SMatrix, SVector, Vector1, Vector2, Vector3, Vector4,
};
use estimator_core::{Ekf, Error, Measurement, Process, ProcessNoise};
use estimator_models::crane::{crane, four_state, simulate, Sample, SimConfig};
use rand::rngs::StdRng;
use rand::seq::SliceRandom;
use rand::{Rng, SeedableRng};
use rand_distr::StandardNormal;

/// A 1 Hz fix of distance and speed (e.g. a GNSS receiver on the trolley), on the state layout
/// of [`four_state`] (d, v, a, b): a sensor with NZ = 2 next to the scalar ones.
#[allow(dead_code)] // the fields a and b are there for the layout only
#[model]
mod fix {
    use estimator_core::nalgebra::Vector2;

    /// The state of the four-state crane, in its order.
    pub struct State {
        pub d: f64,
        pub v: f64,
        pub a: f64,
        pub b: f64,
    }

    /// Distance and speed.
    #[measurement(std = [0.2, 0.02])]
    pub fn gnss(x: &State) -> Vector2<f64> {
        Vector2::new(x.d, x.v)
    }
}

/// Exactly representable step: 128 Hz.
const DT: f64 = 1.0 / 128.0;

fn declared_R<M: Measurement<4, NZ>, const NZ: usize>(m: &M) -> SMatrix<f64, NZ, NZ> {
    SMatrix::from_diagonal(&m.default_variance().unwrap())
}

fn four_state_prior() -> Ekf<4> {
    Ekf::new(
        Vector4::zeros(),
        Matrix4::from_diagonal(&Vector4::new(100.0, 1.0, 1.0, 0.1)),
    )
    .unwrap()
}

/// The four-state crane runner with the accelerometer, the laser and the fix registered.
fn four_state_runner(gate: Option<Gate>) -> Fusion<4, 0> {
    let mut fusion = Fusion::new(
        four_state_prior(),
        0.0,
        four_state::Step,
        |dt| four_state::StepParams { dt },
        four_state::Step.default_noise(),
    )
    .unwrap();
    let accel = four_state::Accelerometer;
    fusion
        .add_sensor("accel", accel, (), declared_R(&accel), None)
        .unwrap();
    fusion
        .add_sensor(
            "range",
            four_state::Range,
            (),
            declared_R(&four_state::Range),
            gate,
        )
        .unwrap();
    fusion
        .add_sensor("gnss", fix::Gnss, (), declared_R(&fix::Gnss), gate)
        .unwrap();
    fusion
}

/// A time-stamped event as a log would hold it.
#[derive(Debug, Clone, PartialEq)]
enum Event {
    Input(f64, Vec<f64>),
    Reading(f64, &'static str, Vec<f64>),
}

fn push_all<const NX: usize, const NU: usize>(fusion: &mut Fusion<NX, NU>, events: &[Event]) {
    for e in events {
        match e {
            Event::Input(t, u) => fusion.push_input(*t, u).unwrap(),
            Event::Reading(t, name, z) => {
                let id = fusion.sensor_id(name).unwrap();
                fusion.push_measurement(*t, id, z).unwrap();
            }
        }
    }
}

/// Accelerometer readings at every sample, laser readings when the simulator has one, and a
/// fix (true d and v plus seeded noise of the fix's declared σ) every `fix_every` samples.
fn four_state_events(data: &[Sample], fix_every: usize, seed: u64) -> Vec<Event> {
    let mut rng = StdRng::seed_from_u64(seed);
    let mut gauss = |sigma: f64| sigma * rng.sample::<f64, _>(StandardNormal);
    let mut events = Vec::new();
    for (k, s) in data.iter().enumerate() {
        events.push(Event::Reading(s.t, "accel", vec![s.accel]));
        if let Some(z) = s.range {
            events.push(Event::Reading(s.t, "range", vec![z]));
        }
        if k % fix_every == 0 {
            events.push(Event::Reading(
                s.t,
                "gnss",
                vec![s.d + gauss(0.2), s.v + gauss(0.02)],
            ));
        }
    }
    events
}

fn records_of<const NX: usize>(fusion: &Fusion<NX, 0>, name: &str) -> usize {
    fusion
        .records()
        .iter()
        .filter(|r| r.source.sensor() == Some(name))
        .count()
}

/// (1) The four-state crane with the accelerometer (128 Hz), the laser (8 Hz) and the fix
/// (1 Hz): the runner's estimates are bit for bit those of a hand-written loop that predicts one
/// step and then fuses the readings of that instant in the order they were given.
#[test]
fn four_state_runner_equals_a_hand_written_loop() {
    let cfg = SimConfig {
        dt: DT,
        steps: 10 * 128 + 1,
        range_every: 16,
        ..SimConfig::default()
    };
    let data = simulate(&cfg, 21);
    let events = four_state_events(&data, 128, 22);

    let mut fusion = four_state_runner(None);
    push_all(&mut fusion, &events);
    fusion.run().unwrap();

    // The independent implementation: the schedule written out by hand.
    let mut ekf = four_state_prior();
    let none = SVector::<f64, 0>::zeros();
    let noise = four_state::Step.default_noise();
    let params = four_state::StepParams { dt: DT };
    let mut after_updates = Vec::new();
    for (k, s) in data.iter().enumerate() {
        if k > 0 {
            ekf.predict(&four_state::Step, &none, &params, &noise)
                .unwrap();
        }
        let i = ekf
            .update_default(&four_state::Accelerometer, &Vector1::new(s.accel), &())
            .unwrap();
        after_updates.push((s.t, "accel", *ekf.state(), i.nis));
        if let Some(z) = s.range {
            let i = ekf
                .update_default(&four_state::Range, &Vector1::new(z), &())
                .unwrap();
            after_updates.push((s.t, "range", *ekf.state(), i.nis));
        }
        if k % 128 == 0 {
            let Some(Event::Reading(_, "gnss", z)) = events
                .iter()
                .find(|e| matches!(e, Event::Reading(t, "gnss", _) if *t == s.t))
            else {
                panic!("no fix at {}", s.t)
            };
            let i = ekf
                .update_default(&fix::Gnss, &Vector2::new(z[0], z[1]), &())
                .unwrap();
            after_updates.push((s.t, "gnss", *ekf.state(), i.nis));
        }
    }

    assert_eq!(fusion.ekf(), &ekf, "final estimate");
    assert_eq!(fusion.time(), data.last().unwrap().t);
    let updates: Vec<_> = fusion
        .records()
        .iter()
        .filter(|r| r.kind == StepKind::Accepted)
        .map(|r| {
            (
                r.t,
                r.source.sensor().unwrap(),
                r.x,
                r.innovation.as_ref().unwrap().nis,
            )
        })
        .collect();
    assert_eq!(updates, after_updates);
    // One prediction record per sample after the first, each of one step.
    let predictions: Vec<_> = fusion
        .records()
        .iter()
        .filter_map(|r| match r.kind {
            StepKind::Predict { dt } => Some(dt),
            _ => None,
        })
        .collect();
    assert_eq!(predictions, vec![DT; data.len() - 1]);
}

/// The accelerating crane with the accelerometer as its input (128 Hz, held between samples),
/// the laser at 8 Hz, a full Q(dt) and a maximum step of dt/2: the runner equals a hand-written
/// loop that predicts each gap in two half steps with the input of the gap's start.
#[test]
fn input_driven_runner_with_substeps_equals_a_hand_written_loop() {
    let cfg = SimConfig {
        dt: DT,
        steps: 8 * 128 + 1,
        range_every: 16,
        ..SimConfig::default()
    };
    let data = simulate(&cfg, 31);
    let q_input = cfg.accel_std.powi(2);
    // Q(dt) = G G' σ² + diag(0, 0, 1e-8) dt with G = (0, dt, 0)' of the crane.
    let Q = move |dt: f64| Matrix3::from_diagonal(&Vector3::new(0.0, dt * dt * q_input, 1e-8 * dt));
    let R = Matrix1::new(cfg.range_std.powi(2));
    let prior = Ekf::new(
        Vector3::new(0.0, 0.0, 0.0),
        Matrix3::from_diagonal(&Vector3::new(100.0, 1.0, 0.1)),
    )
    .unwrap();

    let mut fusion = Fusion::new(
        prior.clone(),
        0.0,
        crane::Step,
        |dt| crane::StepParams { dt },
        StepNoise::full(Q),
    )
    .unwrap();
    fusion.set_max_step(Some(DT / 2.0)).unwrap();
    let range = fusion
        .add_sensor("range", crane::Range, (), R, None)
        .unwrap();
    for s in &data {
        fusion.push_input(s.t, &[s.accel]).unwrap();
        if let Some(z) = s.range {
            fusion.push_measurement(s.t, range, &[z]).unwrap();
        }
    }
    fusion.run().unwrap();

    let mut ekf = prior;
    let half = crane::StepParams { dt: DT / 2.0 };
    let mut nis = Vec::new();
    for (k, s) in data.iter().enumerate() {
        if k > 0 {
            let u = crane::Input {
                f: data[k - 1].accel,
            }
            .to_vector();
            ekf.predict_with_q(&crane::Step, &u, &half, &Q(DT / 2.0))
                .unwrap();
            ekf.predict_with_q(&crane::Step, &u, &half, &Q(DT / 2.0))
                .unwrap();
        }
        if let Some(z) = s.range {
            nis.push(
                ekf.update(&crane::Range, &Vector1::new(z), &(), &R)
                    .unwrap()
                    .nis,
            );
        }
    }
    assert_eq!(fusion.ekf(), &ekf);
    let runner_nis: Vec<f64> = fusion
        .records()
        .iter()
        .filter_map(|r| r.innovation.as_ref().map(|i| i.nis))
        .collect();
    assert_eq!(runner_nis, nis);
    let steps = fusion
        .records()
        .iter()
        .filter(|r| r.kind == StepKind::Predict { dt: DT / 2.0 })
        .count();
    assert_eq!(steps, 2 * (data.len() - 1));
    assert_eq!(fusion.input_stats().accepted, data.len());
    // The filter works: the bias is found.
    assert!((ekf.state()[2] - cfg.accel_bias).abs() < 0.02);
}

/// (2) The same events pushed in a seeded random order give the same records, bit for bit, as
/// pushed in time order — for three sensors, and for inputs tied in time with measurements.
#[test]
fn shuffled_events_give_the_same_result_as_ordered_events() {
    // Three sensors; the laser and the fix at their own instants between accelerometer samples,
    // so that the order is fixed by time alone.
    let cfg = SimConfig {
        dt: DT,
        steps: 4 * 128 + 1,
        range_every: 16,
        ..SimConfig::default()
    };
    let data = simulate(&cfg, 41);
    let mut events = Vec::new();
    for e in four_state_events(&data, 64, 42) {
        events.push(match e {
            Event::Reading(t, "range", z) => Event::Reading(t + DT / 4.0, "range", z),
            Event::Reading(t, "gnss", z) => Event::Reading(t + DT / 2.0, "gnss", z),
            e => e,
        });
    }
    let mut ordered = four_state_runner(None);
    push_all(&mut ordered, &events);
    ordered.run().unwrap();

    for seed in 0..3 {
        let mut shuffled_events = events.clone();
        shuffled_events.shuffle(&mut StdRng::seed_from_u64(seed));
        assert_ne!(shuffled_events, events);
        let mut shuffled = four_state_runner(None);
        push_all(&mut shuffled, &shuffled_events);
        shuffled.run().unwrap();
        assert_eq!(shuffled.records(), ordered.records(), "seed {seed}");
        assert_eq!(shuffled.ekf(), ordered.ekf());
    }

    // Inputs and laser readings at the same instants: inputs first, whatever the push order.
    let data = simulate(
        &SimConfig {
            dt: DT,
            steps: 2 * 128 + 1,
            range_every: 8,
            ..SimConfig::default()
        },
        43,
    );
    let mut events = Vec::new();
    for s in &data {
        events.push(Event::Input(s.t, vec![s.accel]));
        if let Some(z) = s.range {
            events.push(Event::Reading(s.t, "range", vec![z]));
        }
    }
    let crane_runner = |events: &[Event]| {
        let prior = Ekf::new(Vector3::zeros(), Matrix3::identity()).unwrap();
        let noise = ProcessNoise {
            input_variance: Vector1::new(4e-4),
            random_walk: Vector3::new(0.0, 0.0, 1e-8),
        };
        let mut f = Fusion::new(
            prior,
            0.0,
            crane::Step,
            |dt| crane::StepParams { dt },
            noise,
        )
        .unwrap();
        f.add_sensor("range", crane::Range, (), Matrix1::new(0.0025), None)
            .unwrap();
        push_all(&mut f, events);
        f.run().unwrap();
        f
    };
    let ordered = crane_runner(&events);
    let mut reversed = events.clone();
    reversed.reverse(); // every laser reading now comes before its instant's input
    let mut shuffled = events.clone();
    shuffled.shuffle(&mut StdRng::seed_from_u64(44));
    for other in [reversed, shuffled] {
        let f = crane_runner(&other);
        assert_eq!(f.records(), ordered.records());
        assert_eq!(f.ekf(), ordered.ekf());
    }
}

/// (3) A reading older than the filter is rejected as stale, with both times, and changes
/// nothing; so is a late input.
#[test]
fn a_late_measurement_is_rejected_as_stale_and_changes_nothing() {
    let cfg = SimConfig {
        dt: DT,
        steps: 5 * 128 + 1,
        ..SimConfig::default()
    };
    let data = simulate(&cfg, 51);
    let mut fusion = four_state_runner(None);
    push_all(&mut fusion, &four_state_events(&data, 128, 52));
    fusion.run().unwrap();
    assert_eq!(fusion.time(), 5.0);
    let before = fusion.ekf().clone();
    let records_before = fusion.records().len();
    let range = fusion.sensor_id("range").unwrap();

    fusion.push_measurement(4.0, range, &[data[512].d]).unwrap();
    fusion.run().unwrap();
    assert_eq!(fusion.ekf(), &before);
    assert_eq!(fusion.time(), 5.0);
    let r = &fusion.records()[records_before];
    assert_eq!(
        r.kind,
        StepKind::Stale {
            t_event: 4.0,
            t_filter: 5.0
        }
    );
    assert_eq!(r.source, Source::Sensor("range"));
    assert_eq!(r.t, 5.0);
    assert_eq!(&r.x, before.state());
    assert!(r.innovation.is_none());
    assert_eq!(fusion.stats(range).unwrap().stale, 1);

    // Mixed with current events: the late one is stale, the current ones are fused.
    fusion.push_measurement(5.5, range, &[data[640].d]).unwrap();
    fusion.push_measurement(4.5, range, &[data[576].d]).unwrap();
    fusion.run().unwrap();
    let kinds: Vec<_> = fusion.records()[records_before + 1..]
        .iter()
        .map(|r| r.kind.clone())
        .collect();
    assert_eq!(
        kinds,
        vec![
            StepKind::Stale {
                t_event: 4.5,
                t_filter: 5.0
            },
            StepKind::Predict { dt: 0.5 },
            StepKind::Accepted,
        ]
    );
    assert_eq!(fusion.stats(range).unwrap().stale, 2);

    // A late input is not taken either.
    let mut f = Fusion::new(
        Ekf::new(Vector3::zeros(), Matrix3::identity()).unwrap(),
        0.0,
        crane::Step,
        |dt| crane::StepParams { dt },
        ProcessNoise::zeros(),
    )
    .unwrap();
    f.push_input(1.0, &[0.5]).unwrap();
    f.set_input(Vector1::new(0.0)).unwrap();
    f.run().unwrap();
    f.push_input(0.5, &[9.0]).unwrap();
    f.run().unwrap();
    assert_eq!(f.input(), Some(&Vector1::new(0.5)));
    assert_eq!(
        f.records().last().unwrap().kind,
        StepKind::Stale {
            t_event: 0.5,
            t_filter: 1.0
        }
    );
    assert_eq!(f.records().last().unwrap().source, Source::Input);
    assert_eq!(f.input_stats().stale, 1);
}

/// (4) Three sensors at 100 Hz, 10 Hz and 1 Hz on 30 s of simulated data, pushed in a shuffled
/// order: the filter converges to the truth within 3σ, and every reading is accounted for in
/// the records and the counts of its sensor.
#[test]
fn three_sensors_at_different_rates_converge_and_every_reading_is_counted() {
    let cfg = SimConfig {
        dt: 0.01,
        steps: 3001,
        range_every: 10,
        ..SimConfig::default()
    };
    let data = simulate(&cfg, 61);
    let mut events = four_state_events(&data, 100, 62);
    let given = |name: &str| {
        events
            .iter()
            .filter(|e| matches!(e, Event::Reading(_, n, _) if *n == name))
            .count()
    };
    let (n_accel, n_range, n_gnss) = (given("accel"), given("range"), given("gnss"));
    assert_eq!((n_accel, n_range, n_gnss), (3001, 301, 31));
    events.shuffle(&mut StdRng::seed_from_u64(63));

    let mut fusion = four_state_runner(Some(Gate::new(0.9999).unwrap()));
    push_all(&mut fusion, &events);
    assert_eq!(fusion.pending(), events.len());
    fusion.run().unwrap();
    assert_eq!(fusion.pending(), 0);

    for (name, n) in [("accel", n_accel), ("range", n_range), ("gnss", n_gnss)] {
        assert_eq!(records_of(&fusion, name), n, "records of {name}");
        let stats = fusion.stats(fusion.sensor_id(name).unwrap()).unwrap();
        assert_eq!(stats.total(), n, "{name}: {stats:?}");
        assert_eq!((stats.stale, stats.errors), (0, 0), "{name}");
    }
    // The gate log sees the gated sensors only.
    assert_eq!(fusion.gate_log().total(), n_range + n_gnss);

    let last = data.last().unwrap();
    let x = fusion.ekf().state();
    let sd = fusion.ekf().standard_deviations();
    let err = [
        x[0] - last.d,
        x[1] - last.v,
        x[2] - last.a,
        x[3] - cfg.accel_bias,
    ];
    for (i, e) in err.iter().enumerate() {
        assert!(
            e.abs() < 3.0 * sd[i],
            "state {}: error {e}, σ {}",
            four_state::State::NAMES[i],
            sd[i]
        );
    }
    assert!(err[0].abs() < 0.05, "distance error {}", err[0]);
    assert!(err[1].abs() < 0.02, "speed error {}", err[1]);
    // Converged from σ = 10 m and 1 m/s.
    assert!(sd[0] < 0.05 && sd[1] < 0.02, "σ {sd:?}");
}

/// (5) A gated laser inside the runner rejects an injected 2 m outlier, reports its NIS (the
/// closed form ν²/(P_dd + R) at the prior) and threshold (the χ²(1) quantile at 0.999), keeps it
/// in the gate log, and leaves the filter unchanged by it.
#[test]
fn the_gate_rejects_an_injected_outlier_and_reports_its_nis() {
    let cfg = SimConfig {
        dt: 0.01,
        steps: 1001,
        range_every: 10,
        ..SimConfig::default()
    };
    let data = simulate(&cfg, 71);
    let mut events = four_state_events(&data, 100, 72);
    let t_outlier = data[700].t;
    for e in &mut events {
        if let Event::Reading(t, "range", z) = e {
            if *t == t_outlier {
                z[0] += 2.0;
            }
        }
    }
    let gate = Gate::new(0.999).unwrap();
    let mut fusion = four_state_runner(Some(gate));
    push_all(&mut fusion, &events);
    fusion.run().unwrap();

    let rejected: Vec<_> = fusion
        .records()
        .iter()
        .enumerate()
        .filter(|(_, r)| matches!(r.kind, StepKind::RejectedGate { .. }))
        .collect();
    assert_eq!(rejected.len(), 1, "{rejected:?}");
    let (i, r) = rejected[0];
    assert_eq!((r.t, r.source), (t_outlier, Source::Sensor("range")));
    let threshold = chi2::quantile(1, 0.999).unwrap();
    assert_eq!(r.kind, StepKind::RejectedGate { threshold });

    // The prior is the estimate of the record before it (the accelerometer at the same instant).
    let prior = &fusion.records()[i - 1];
    assert_eq!(prior.t, t_outlier);
    let z = data[700].range.unwrap() + 2.0;
    let nu = z - prior.x[0];
    let P_dd = prior.sigma[0].powi(2);
    let R = cfg.range_std.powi(2);
    let innovation = r.innovation.as_ref().unwrap();
    assert!((innovation.nu[0] - nu).abs() < 1e-12);
    assert!((innovation.S[(0, 0)] - (P_dd + R)).abs() < 1e-12 * (P_dd + R));
    assert!((innovation.nis - nu * nu / (P_dd + R)).abs() < 1e-9 * innovation.nis);
    assert!(innovation.nis > threshold);
    // Not fused: the estimate is the prior's.
    assert_eq!(r.x, prior.x);
    assert_eq!(r.sigma, prior.sigma);

    let log = fusion.gate_log();
    assert_eq!(log.rejected(), 1);
    assert_eq!(log.rejections[0].sensor, "range");
    assert_eq!(log.rejections[0].t, t_outlier);
    assert_eq!(log.rejections[0].nis, innovation.nis);
    assert_eq!(log.rejections[0].threshold, threshold);
    let range = fusion.stats(fusion.sensor_id("range").unwrap()).unwrap();
    assert_eq!((range.rejected_gate, range.accepted), (1, 100));
}

/// (6) A reading of the wrong length is refused when pushed, by an error naming the sensor, and
/// nothing is queued.
#[test]
fn a_reading_of_the_wrong_length_is_an_error_naming_the_sensor() {
    let mut fusion = four_state_runner(None);
    let gnss = fusion.sensor_id("gnss").unwrap();
    let e = fusion.push_measurement(1.0, gnss, &[3.0]).unwrap_err();
    assert_eq!(
        e,
        Error::DimensionMismatch {
            what: "gnss",
            expected: 2,
            found: 1
        }
    );
    assert_eq!(e.to_string(), "gnss has size 1, expected 2");
    let range = fusion.sensor_id("range").unwrap();
    assert!(matches!(
        fusion.push_measurement(1.0, range, &[1.0, 2.0]),
        Err(Error::DimensionMismatch {
            what: "range",
            expected: 1,
            found: 2
        })
    ));
    assert!(matches!(
        fusion.push_input(1.0, &[1.0]),
        Err(Error::DimensionMismatch {
            what: "input u",
            expected: 0,
            found: 1
        })
    ));
    assert!(matches!(
        fusion.push_measurement(f64::NAN, range, &[1.0]),
        Err(Error::NonFinite { .. })
    ));
    assert_eq!(fusion.pending(), 0);
    // A name is registered once.
    assert!(fusion
        .add_sensor("range", four_state::Range, (), Matrix1::new(1.0), None)
        .is_err());
}

/// A NaN reading is a filter error of its event: recorded with the sensor and time, the filter
/// unchanged by it; under `OnError::Stop` the run stops there with the later events queued,
/// under `OnError::Record` it goes on. Both give the estimate of a run without the bad reading.
#[test]
fn a_bad_reading_is_recorded_and_stops_or_skips() {
    let cfg = SimConfig {
        dt: DT,
        steps: 3 * 128 + 1,
        range_every: 16,
        ..SimConfig::default()
    };
    let data = simulate(&cfg, 81);
    let good = four_state_events(&data, 128, 82);
    let t_bad = data[200].t;
    let mut bad = good.clone();
    bad.push(Event::Reading(t_bad, "range", vec![f64::NAN]));

    let mut clean = four_state_runner(None);
    push_all(&mut clean, &good);
    clean.run().unwrap();

    // Stop: the error comes back with its event; run again to go on.
    let mut f = four_state_runner(None);
    push_all(&mut f, &bad);
    let e = f.run().unwrap_err();
    assert_eq!(
        e,
        EventError {
            t: t_bad,
            source: Source::Sensor("range"),
            error: Error::NonFinite {
                what: "measurement z",
                index: 0
            }
        }
    );
    assert!(e.to_string().contains("range"), "{e}");
    assert!(f.pending() > 0);
    let last = f.records().last().unwrap();
    assert_eq!(last.kind, StepKind::Error(e.error.clone()));
    assert_eq!(last.t, t_bad);
    f.run().unwrap();
    assert_eq!(f.ekf(), clean.ekf());

    // Record: one run, the error in the records and the counts.
    let mut f = four_state_runner(None);
    f.set_on_error(OnError::Record);
    push_all(&mut f, &bad);
    f.run().unwrap();
    assert_eq!(f.ekf(), clean.ekf());
    let range = f.stats(f.sensor_id("range").unwrap()).unwrap();
    assert_eq!(range.errors, 1);
    let errors: Vec<_> = f
        .records()
        .iter()
        .filter(|r| matches!(r.kind, StepKind::Error(_)))
        .collect();
    assert_eq!(errors.len(), 1);
    assert_eq!(
        (errors[0].t, errors[0].source),
        (t_bad, Source::Sensor("range"))
    );
}

/// A 1 Hz fix alone with a maximum step of 0.125 s: each gap is eight predict-only steps, and
/// the runner equals eight hand-written predictions before each update.
#[test]
fn long_gaps_are_split_into_predict_only_steps() {
    let mut fusion = Fusion::new(
        four_state_prior(),
        0.0,
        four_state::Step,
        |dt| four_state::StepParams { dt },
        four_state::Step.default_noise(),
    )
    .unwrap();
    fusion.set_max_step(Some(0.125)).unwrap();
    fusion.set_keep_covariance(true);
    let gnss = fusion
        .add_sensor("gnss", fix::Gnss, (), declared_R(&fix::Gnss), None)
        .unwrap();
    let mut ekf = four_state_prior();
    let noise = four_state::Step.default_noise();
    let none = SVector::<f64, 0>::zeros();
    for k in 0..=5 {
        let t = k as f64;
        let z = fix::gnss(&fix::State {
            d: 2.0 + 0.3 * t,
            v: 0.3,
            a: 0.0,
            b: 0.0,
        });
        fusion.push_measurement(t, gnss, z.as_slice()).unwrap();
        if k > 0 {
            for _ in 0..8 {
                ekf.predict(
                    &four_state::Step,
                    &none,
                    &four_state::StepParams { dt: 0.125 },
                    &noise,
                )
                .unwrap();
            }
        }
        ekf.update_default(&fix::Gnss, &z, &()).unwrap();
    }
    fusion.run().unwrap();
    assert_eq!(fusion.ekf(), &ekf);
    let kinds: Vec<_> = fusion.records().iter().map(|r| r.kind.clone()).collect();
    let mut expected = vec![StepKind::Accepted];
    for _ in 1..=5 {
        expected.extend(std::iter::repeat_n(StepKind::Predict { dt: 0.125 }, 8));
        expected.push(StepKind::Accepted);
    }
    assert_eq!(kinds, expected);
    let times: Vec<f64> = fusion.records()[1..9].iter().map(|r| r.t).collect();
    assert_eq!(times, (1..=8).map(|i| i as f64 * 0.125).collect::<Vec<_>>());
    let last = fusion.records().last().unwrap();
    assert_eq!(last.P.as_ref(), Some(ekf.covariance()));

    // predict_to goes on predict-only, and refuses to go back.
    fusion.predict_to(5.25).unwrap();
    assert_eq!(fusion.time(), 5.25);
    assert_eq!(
        fusion.records().last().unwrap().kind,
        StepKind::Predict { dt: 0.125 }
    );
    assert!(fusion.predict_to(5.0).is_err());
}

/// Mistakes in setting up the process are errors, not silent wrong predictions: params that do
/// not carry the step length, a model with inputs run before any input.
#[test]
fn process_setup_mistakes_are_errors() {
    // A closure that ignores the step length.
    let mut f = Fusion::new(
        four_state_prior(),
        0.0,
        four_state::Step,
        |_dt| four_state::StepParams { dt: 0.01 },
        four_state::Step.default_noise(),
    )
    .unwrap();
    let range = f
        .add_sensor("range", four_state::Range, (), Matrix1::new(0.0025), None)
        .unwrap();
    f.push_measurement(1.0, range, &[1.0]).unwrap();
    let e = f.run().unwrap_err();
    assert!(matches!(
        e.error,
        Error::InvalidArgument {
            what: "process params",
            ..
        }
    ));
    assert_eq!(f.ekf(), &four_state_prior());
    assert_eq!(f.time(), 0.0);

    // No input yet.
    let prior = Ekf::new(Vector3::zeros(), Matrix3::identity()).unwrap();
    let mut f = Fusion::new(
        prior.clone(),
        0.0,
        crane::Step,
        |dt| crane::StepParams { dt },
        ProcessNoise::zeros(),
    )
    .unwrap();
    let range = f
        .add_sensor("range", crane::Range, (), Matrix1::new(0.0025), None)
        .unwrap();
    assert_eq!(f.input(), None);
    f.push_measurement(0.5, range, &[0.0]).unwrap();
    let e = f.run().unwrap_err();
    assert!(matches!(
        e.error,
        Error::InvalidArgument {
            what: "input u",
            ..
        }
    ));
    assert_eq!(f.ekf(), &prior);
    assert!(f.set_max_step(Some(0.0)).is_err());
    assert!(Fusion::new(
        prior,
        f64::NAN,
        crane::Step,
        |dt| crane::StepParams { dt },
        ProcessNoise::zeros()
    )
    .is_err());
}
