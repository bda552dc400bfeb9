use super::*;
use nalgebra::{Matrix1, Vector1};

#[allow(dead_code)] // only the generated items are used
#[estimator_macros::model]
mod walk {
    pub struct State {
        #[random_walk(std = 0.1)]
        pub p: f64,
    }
    #[process]
    pub fn step(x: &State, dt: f64) -> State {
        State { p: x.p + 0.0 * dt }
    }
    #[measurement(std = 0.5)]
    pub fn position(x: &State) -> f64 {
        x.p
    }
}

#[allow(dead_code)] // only the generated items are used
#[estimator_macros::model]
mod plane {
    use nalgebra::Vector2;
    pub struct State {
        #[random_walk(std = 0.05)]
        pub p: Vector2<f64>,
    }
    #[process]
    pub fn step(x: &State, dt: f64) -> State {
        State {
            p: x.p + Vector2::zeros() * dt,
        }
    }
    /// Range to a beacon at `b`, different for each reading.
    #[measurement(std = 0.1)]
    pub fn range(x: &State, b: Vector2<f64>) -> f64 {
        (x.p - b).norm()
    }
}

#[test]
fn readings_carry_their_own_parameters() {
    use nalgebra::{Matrix2, Vector2};
    let ekf = Ekf::new(Vector2::new(1.0, 1.0), Matrix2::identity()).unwrap();
    let noise = plane::Step.default_noise();
    let mut fusion = Fusion::new(
        ekf.clone(),
        0.0,
        plane::Step,
        |dt| plane::StepParams { dt },
        noise.clone(),
    )
    .unwrap();
    let far = plane::RangeParams {
        b: Vector2::new(100.0, 100.0),
    };
    let R = Matrix1::new(0.01);
    let range = fusion
        .add_sensor("range", plane::Range, far, R, None)
        .unwrap();
    let truth = Vector2::new(2.0, 3.0);
    let beacons = [
        Vector2::new(0.0, 0.0),
        Vector2::new(10.0, 0.0),
        Vector2::new(0.0, 10.0),
    ];
    let mut hand = ekf;
    for k in 1..=30 {
        let t = k as f64 * 0.5;
        let b = beacons[k % 3];
        let z = (truth - b).norm();
        fusion
            .push_measurement_with(t, range, &[z], plane::RangeParams { b })
            .unwrap();
        hand.predict(
            &plane::Step,
            &SVector::zeros(),
            &plane::StepParams { dt: 0.5 },
            &noise,
        )
        .unwrap();
        hand.update(
            &plane::Range,
            &Vector1::new(z),
            &plane::RangeParams { b },
            &R,
        )
        .unwrap();
    }
    fusion.run().unwrap();
    assert_eq!(fusion.ekf(), &hand);
    assert!((fusion.ekf().state() - truth).norm() < 0.05);
    // Parameters of another type are refused at once, naming the sensor.
    assert_eq!(
        fusion.push_measurement_with(20.0, range, &[1.0], 3.0_f64),
        Err(Error::InvalidArgument {
            what: "range",
            reason: "the reading's parameters are not of the type of the sensor model's",
        })
    );
}

fn runner() -> Fusion<1, 0> {
    let ekf = Ekf::new(Vector1::new(0.0), Matrix1::new(1.0)).unwrap();
    let noise = walk::Step.default_noise();
    Fusion::new(ekf, 0.0, walk::Step, |dt| walk::StepParams { dt }, noise).unwrap()
}

#[test]
fn events_are_ordered_by_time_then_inputs_then_push_order() {
    let mut heap = BinaryHeap::new();
    let m = |sensor| Event::<1>::Measurement {
        sensor,
        z: vec![],
        params: None,
    };
    let events = [
        (2.0, m(0)),
        (1.0, m(1)),
        (1.0, Event::Input(SVector::zeros())),
        (1.0, m(2)),
        (-0.0, m(3)),
        (0.0, m(4)),
    ];
    for (seq, (t, event)) in events.into_iter().enumerate() {
        heap.push(Reverse(Queued {
            t,
            seq: seq as u64,
            event,
        }));
    }
    let order: Vec<u64> = std::iter::from_fn(|| heap.pop().map(|Reverse(q)| q.seq)).collect();
    // −0 sorts before +0 (total order); at t = 1 the input first, then push order.
    assert_eq!(order, vec![4, 5, 2, 1, 3, 0]);
}

#[test]
fn a_gap_of_whole_steps_is_not_split_further_by_rounding() {
    let mut f = runner();
    f.set_max_step(Some(0.1)).unwrap();
    let gap = 0.1 + 0.2; // 0.30000000000000004: gap / 0.1 rounds to just above 3
    assert!(gap / 0.1 > 3.0);
    f.predict_to(gap).unwrap();
    let steps: Vec<_> = f.records().iter().map(|r| r.kind.clone()).collect();
    assert_eq!(steps, vec![StepKind::Predict { dt: gap / 3.0 }; 3]);
    assert_eq!(f.time(), gap);
    // P grows by the random-walk intensity times the total length.
    let P = f.ekf().covariance()[(0, 0)];
    assert!((P - (1.0 + 0.01 * gap)).abs() < 1e-15);
}

#[test]
fn an_absurd_gap_is_an_error_not_a_hang() {
    let mut f = runner();
    f.set_max_step(Some(1e-6)).unwrap();
    let id = f
        .add_sensor("position", walk::Position, (), Matrix1::new(0.25), None)
        .unwrap();
    f.push_measurement(1e9, id, &[1.0]).unwrap();
    let e = f.run().unwrap_err();
    assert_eq!(e.source, Source::Sensor("position"));
    assert!(matches!(
        e.error,
        Error::InvalidArgument {
            what: "prediction gap",
            ..
        }
    ));
    assert_eq!(f.time(), 0.0);
    assert_eq!(f.ekf().state()[0], 0.0);
    assert_eq!(f.stats(id).unwrap().errors, 1);
}

#[allow(dead_code)] // only the generated items are used
#[estimator_macros::model]
mod drift {
    pub struct State {
        #[random_walk(std = 0.1)]
        pub p: f64,
    }
    /// The step length under another name, and a second parameter.
    #[process]
    pub fn step(x: &State, #[dt] h: f64, rate: f64) -> State {
        State { p: x.p + rate * h }
    }
}

/// A process whose only parameter is its step length runs without a closure and gives the same
/// run as one given the closure; a process with more parameters is refused.
#[test]
fn the_step_length_role_builds_the_parameters() {
    use crate::model::Process;
    assert_eq!(
        walk::Step.params_for_step(0.25),
        Some(walk::StepParams { dt: 0.25 })
    );
    assert_eq!(drift::Step.params_for_step(0.25), None);
    assert_eq!(
        drift::Step.step_length(&drift::StepParams { h: 0.5, rate: 2.0 }),
        Some(0.5)
    );
    let ekf = Ekf::new(Vector1::new(0.0), Matrix1::new(1.0)).unwrap();
    let noise = walk::Step.default_noise();
    let mut a = Fusion::for_step(ekf.clone(), 0.0, walk::Step, noise.clone()).unwrap();
    let mut b = Fusion::new(
        ekf.clone(),
        0.0,
        walk::Step,
        |dt| walk::StepParams { dt },
        noise,
    )
    .unwrap();
    let (sa, sb) = (
        a.add_sensor("position", walk::Position, (), Matrix1::new(0.25), None)
            .unwrap(),
        b.add_sensor("position", walk::Position, (), Matrix1::new(0.25), None)
            .unwrap(),
    );
    for k in 1..=20 {
        let t = 0.3 * k as f64;
        a.push_measurement(t, sa, &[0.1 * t]).unwrap();
        b.push_measurement(t, sb, &[0.1 * t]).unwrap();
    }
    a.run().unwrap();
    b.run().unwrap();
    assert_eq!(a.ekf(), b.ekf());
    assert_eq!(a.time(), b.time());
    assert!(matches!(
        Fusion::for_step(ekf, 0.0, drift::Step, drift::Step.default_noise()),
        Err(Error::InvalidArgument {
            what: "process",
            ..
        })
    ));
}
