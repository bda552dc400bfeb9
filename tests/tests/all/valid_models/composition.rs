//! Models that compose: `kinematics` declares a state, an input with white noise, a struct of
//! step parameters and a process; `biased` imports them with `#[helpers] use`, embeds the state
//! with `#[flatten]`, adds a component and calls the imported step. The embedded components
//! keep their names, offsets, units and random walks; the composed Jacobians are the imported
//! ones with the new component's block, and match central differences of the user's functions.
//! `biased` also imports a helper of a third model (`ranging`): imports from several models;
//! `reuse` takes `biased`'s state and step, which use `kinematics`' in turn.

use estimator_core::check::{self, CheckOptions};
use estimator_core::model;
use estimator_core::nalgebra::{SVector, Vector2};
use estimator_core::spec::ParamSet;
use estimator_core::{Layout, Measurement, Process};

#[model]
pub mod kinematics {
    use estimator_core::nalgebra::Vector2;

    pub struct State {
        #[unit("m")]
        pub p: Vector2<f64>,
        #[unit("m/s")]
        #[random_walk(std = 0.5)]
        pub v: Vector2<f64>,
    }

    pub struct Input {
        #[noise(std = 0.2)]
        pub a: Vector2<f64>,
    }

    /// Drag and a constant acceleration, grouped.
    #[derive(Debug, Clone, Copy, PartialEq)]
    pub struct Drag {
        pub k: f64,
        pub g: Vector2<f64>,
    }

    #[process]
    pub fn step(x: &State, u: &Input, dt: f64, d: &Drag) -> State {
        let acc = u.a + d.g - x.v * (x.v.norm() * d.k);
        State {
            p: x.p + x.v * dt,
            v: x.v + acc * dt,
        }
    }

    #[measurement]
    pub fn position(x: &State) -> Vector2<f64> {
        x.p
    }
}

/// A model with a helper only, imported next to `kinematics`: a module may import from
/// several models.
#[model]
pub mod ranging {
    use estimator_core::nalgebra::Vector2;

    pub struct State {
        pub p: Vector2<f64>,
    }

    pub fn range_to(p: &Vector2<f64>, beacon: &Vector2<f64>) -> f64 {
        (p - beacon).norm()
    }

    #[measurement]
    pub fn range(x: &State, beacon: &Vector2<f64>) -> f64 {
        range_to(&x.p, beacon)
    }
}

#[model]
pub mod biased {
    use estimator_core::nalgebra::Vector2;

    #[helpers]
    use super::kinematics::{step as kinematic_step, State as Kinematics};
    #[helpers]
    pub use super::kinematics::{Drag, Input};
    #[helpers]
    use super::ranging::range_to;

    pub struct State {
        #[flatten]
        pub k: Kinematics,
        #[unit("m")]
        #[random_walk(std = 0.01)]
        pub bias: f64,
    }

    #[process]
    pub fn step(x: &State, u: &Input, dt: f64, d: &Drag) -> State {
        State {
            k: kinematic_step(&x.k, u, dt, d),
            bias: x.bias,
        }
    }

    #[measurement]
    pub fn range(x: &State, beacon: &Vector2<f64>) -> f64 {
        range_to(&x.k.p, beacon) + x.bias
    }
}

/// A fourth model reuses `biased`'s state (which embeds `kinematics`') and its step (which
/// calls `kinematics`' step): a model's imports carry what the imported model imports itself.
#[model]
pub mod reuse {
    #[helpers]
    use super::biased::step as biased_step;
    #[helpers]
    pub use super::biased::{Drag, Input, State};

    #[process]
    pub fn step(x: &State, u: &Input, dt: f64, d: &Drag) -> State {
        biased_step(x, u, dt, d)
    }
}

#[test]
fn composition() {
    // Names, offsets and units carry over; the embedding field has its offset too.
    assert_eq!(
        biased::State::NAMES,
        ["p[0]", "p[1]", "v[0]", "v[1]", "bias"]
    );
    assert_eq!(
        <biased::State as Layout>::UNITS,
        ["m", "m", "m/s", "m/s", "m"]
    );
    assert_eq!(
        (
            biased::State::K,
            biased::State::P,
            biased::State::V,
            biased::State::BIAS
        ),
        (0, 0, 2, 4)
    );
    // The vector form round-trips through the nested struct.
    let x = biased::State {
        k: kinematics::State {
            p: Vector2::new(3.0, -1.0),
            v: Vector2::new(0.5, 2.0),
        },
        bias: 0.25,
    };
    let xv = x.to_vector();
    assert_eq!(
        xv,
        SVector::<f64, 5>::from_column_slice(&[3.0, -1.0, 0.5, 2.0, 0.25])
    );
    assert_eq!(biased::State::from_vector(&xv).to_vector(), xv);

    // A struct of parameters is given field by field.
    assert_eq!(
        <biased::StepParams as ParamSet>::FIELDS,
        [("dt", 1), ("k", 1), ("g", 2)]
    );
    let params = biased::StepParams {
        dt: 0.1,
        d: kinematics::Drag {
            k: 0.3,
            g: Vector2::new(0.0, -9.8),
        },
    };
    assert_eq!(
        <biased::StepParams as ParamSet>::from_values(&[0.1, 0.3, 0.0, -9.8]),
        Some(params)
    );

    // The composed step is the imported one on the embedded block, and 1 on the bias.
    let u = Vector2::new(0.4, -0.2);
    let t = biased::Step.transition(&xv, &u, &params);
    let kp = kinematics::StepParams {
        dt: params.dt,
        d: params.d,
    };
    let s = kinematics::Step.transition(&xv.fixed_rows::<4>(0).into_owned(), &u, &kp);
    assert_eq!(t.x.fixed_rows::<4>(0).into_owned(), s.x);
    assert_eq!(t.F.fixed_view::<4, 4>(0, 0).into_owned(), s.F);
    assert_eq!(t.G.fixed_view::<4, 2>(0, 0).into_owned(), s.G);
    assert_eq!(t.x[4], 0.25);
    assert_eq!(
        t.F.row(4).iter().copied().collect::<Vec<_>>(),
        [0.0, 0.0, 0.0, 0.0, 1.0]
    );
    assert!(t.F.fixed_view::<4, 1>(0, 4).iter().all(|&v| v == 0.0));

    // The reused step is the composed one, bit for bit.
    let r = reuse::Step.transition(
        &xv,
        &u,
        &reuse::StepParams {
            dt: params.dt,
            d: params.d,
        },
    );
    assert_eq!((r.x, r.F, r.G), (t.x, t.F, t.G));

    // F, G and H against central differences of the value.
    let report =
        check::process_jacobians(&biased::Step, &xv, &u, &params, &CheckOptions::default())
            .expect("finite");
    assert!(report.is_ok(), "{report}");
    let beacon = Vector2::new(10.0, 4.0);
    let rp = biased::RangeParams { beacon };
    let report = check::measurement_jacobians(&biased::Range, &xv, &rp, &CheckOptions::default())
        .expect("finite");
    assert!(report.is_ok(), "{report}");
    let h = biased::Range.observe(&xv, &rp);
    assert!((h.z[0] - ((x.k.p - beacon).norm() + 0.25)).abs() < 1e-15);

    // The random walks of the embedded state and the new component, and the imported input's
    // white noise.
    let noise = biased::Step.default_noise();
    assert_eq!(noise.random_walk.as_slice(), [0.0, 0.0, 0.25, 0.25, 0.0001]);
    assert!(noise
        .input_variance
        .iter()
        .all(|&v| (v - 0.04).abs() < 1e-15));
}
