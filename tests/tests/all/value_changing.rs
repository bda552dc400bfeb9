//! Rewrites that change a value at a finite point, as a generated model reports them. A model
//! whose functions divide an expression by itself, or cancel a factor, gets from the macro a
//! number where its own f64 code gives NaN (`(a - b)/(a - b)` is 1, not NaN, at `a = b`); the
//! symbolic form lists every such rewrite with where it was made — the value, or a Jacobian
//! entry — and a quotient by the constant 0 is kept as the user wrote it. Elsewhere the
//! generated values and Jacobians are the user's function and its central differences.
#![allow(non_snake_case)]
// The model below divides expressions by themselves and by zero on purpose.
#![allow(clippy::eq_op, clippy::zero_divided_by_zero)]

use crate::common;

use common::{check_measurement, rng, uniform};
use estimator_core::model;
use estimator_core::nalgebra::{SVector, Vector1, Vector2};
use estimator_core::symbolic::{Place, RuleUse, SymbolicFunction};
use estimator_core::Measurement;
use estimator_models as models;

/// A model written to need the value-changing rules.
#[model]
pub mod singular {
    use estimator_core::nalgebra::Vector2;

    /// Three numbers.
    pub struct State {
        /// a.
        pub a: f64,
        /// b.
        pub b: f64,
        /// c.
        pub c: f64,
    }

    /// b integrates c.
    #[process]
    pub fn step(x: &State, dt: f64) -> State {
        State {
            a: x.a,
            b: x.b + dt * x.c,
            c: x.c,
        }
    }

    /// NaN where a = b for f64; `1 + c` for the macro.
    #[measurement(std = 0.1)]
    pub fn ratio(x: &State) -> f64 {
        (x.a - x.b) / (x.a - x.b) + x.c
    }

    /// NaN where a = 0 for f64; `b` for the macro.
    #[measurement(std = 0.1)]
    pub fn share(x: &State) -> f64 {
        x.a / x.a * x.b
    }

    /// `a²/2 / a` is kept as written, but its derivative by a is `a/a - (a²/2)/a²`, which the
    /// macro makes `1 - 1/2`: the rewrites are in H, in both rows (the second reuses the first's
    /// derivative).
    #[measurement(std = [0.1, 0.1])]
    pub fn halves(x: &State) -> Vector2<f64> {
        let h = 0.5 * x.a * x.a / x.a;
        Vector2::new(h, h + x.b)
    }

    /// A quotient by the constant 0: NaN everywhere, for f64 and for the macro.
    #[measurement(std = 0.1)]
    pub fn nothing(x: &State) -> f64 {
        (x.a - x.a) / (x.b - x.b) + 0.0 / 0.0 * x.c
    }
}

fn uses(f: &SymbolicFunction) -> Vec<(&str, &str, String)> {
    f.value_changing_rules()
        .iter()
        .map(|u: &RuleUse| (u.rule, u.input, u.place.to_string()))
        .collect()
}

#[test]
fn the_symbolic_form_lists_each_value_changing_rewrite_and_where() {
    let [step, ratio, share, halves, nothing] = singular::SYMBOLIC else {
        panic!("five functions")
    };
    assert!(uses(step).is_empty());
    assert_eq!(
        uses(ratio),
        [("div_self", "(a - b)/(a - b)", "value".to_string())]
    );
    assert_eq!(uses(share), [("div_self", "a/a", "value".to_string())]);
    assert_eq!(ratio.values[0].infix, "c + 1");
    assert_eq!(share.values[0].infix, "b");
    // In H, traced to both rows.
    let h = uses(halves);
    for place in ["H[0,0]", "H[1,0]"] {
        assert!(h.contains(&("div_self", "a/a", place.to_string())), "{h:?}");
        assert!(
            h.contains(&("div_cancel", "(0.5*a^2)/a^2", place.to_string())),
            "{h:?}"
        );
    }
    assert_eq!(h.len(), 4, "{h:?}");
    assert_eq!(
        halves.describe_place(Place::Entry {
            jacobian: "H",
            row: 1,
            col: 0
        }),
        "H[1,0] = ∂halves[1]/∂a"
    );
    let d = halves.value_changing_rules()[0];
    assert_eq!(
        (d.rewrite, d.changes),
        ("x/x ⇒ 1", "x = 0, ±∞ or NaN: NaN becomes 1")
    );
    // A division by the constant 0 is kept: no rule, and the value says so.
    assert!(uses(nothing).is_empty());
    assert_eq!(nothing.rule_applied("div_self"), 0);
    assert_eq!(nothing.rule_applied("div_zero"), 0);
    assert!(
        nothing.values[0].infix.contains("0/0"),
        "{}",
        nothing.values[0].infix
    );
    // The counts: each rewrite counted where it was applied.
    assert_eq!(ratio.rule_applied("div_self"), 1);
    assert_eq!(ratio.rule_applied("add_inverse"), 0);
    assert!(nothing.rule_applied("add_inverse") >= 2);
    // The listing a person reads (and `estimator explain` prints) ends with them.
    let text = ratio.to_string();
    assert!(
        text.contains("value-changing rewrites") && text.contains(
            "  div_self (x/x ⇒ 1) on (a - b)/(a - b) in the value — differs at x = 0, ±∞ or NaN: NaN becomes 1\n"
        ),
        "{text}"
    );
    assert!(halves.to_string().contains("in H[1,0] = ∂halves[1]/∂a"));
}

/// Where a rewrite applies, the generated value is a number and the user's is NaN; everywhere
/// else the generated values and Jacobians are the user's function and its differences.
#[test]
fn the_generated_model_differs_from_the_users_function_only_at_the_singular_points() {
    use singular::{halves, nothing, ratio, share, Halves, Nothing, Ratio, Share, State};
    let at = |a: f64, b: f64, c: f64| SVector::from([a, b, c]);
    let s = |x: &SVector<f64, 3>| State::from_vector(x);
    let x = at(2.0, 2.0, 0.5);
    assert!(ratio(&s(&x)).is_nan());
    assert_eq!(Ratio.value(&x, &())[0], 1.5);
    let x = at(0.0, 3.0, 0.5);
    assert!(share(&s(&x)).is_nan());
    assert_eq!(Share.value(&x, &())[0], 3.0);
    assert!(halves(&s(&x))[0].is_nan());
    let o = Halves.observe(&x, &());
    assert!(o.z[0].is_nan(), "the value of halves is kept as written");
    assert_eq!(o.H[(0, 0)], 0.5, "but its derivative by a is rewritten");
    // The quotient by the constant 0 is NaN for both, everywhere.
    let x = at(1.0, 2.0, 3.0);
    assert!(nothing(&s(&x)).is_nan());
    assert!(Nothing.value(&x, &())[0].is_nan());

    let mut r = rng(61);
    for k in 0..200 {
        let x = uniform::<3>(&mut r, -5.0, 5.0);
        if (x[0] - x[1]).abs() < 1e-3 || x[0].abs() < 1e-3 {
            continue;
        }
        check_measurement(&Ratio, |x| Vector1::new(ratio(&s(x))), &x, &(), k);
        check_measurement(&Share, |x| Vector1::new(share(&s(x))), &x, &(), k);
        check_measurement(
            &Halves,
            |x| {
                let h: Vector2<f64> = halves(&s(x));
                h
            },
            &x,
            &(),
            k,
        );
    }
}

/// The ready-made models need no value-changing rewrite; each prints how often each rule was
/// applied to it (`cargo test -p estimator-tests --test all value_changing:: -- --nocapture`).
#[test]
fn the_ready_made_models_have_no_value_changing_rewrite() {
    use models::{ahrs, car, coop, crane, gnss, gnss_ins, ins, lever_arm, strapdown};
    let all: [(&str, &[&SymbolicFunction]); 17] = [
        ("ahrs::attitude", ahrs::attitude::SYMBOLIC),
        ("car::compass", car::compass::SYMBOLIC),
        ("car::gyro", car::gyro::SYMBOLIC),
        ("car::both", car::both::SYMBOLIC),
        ("car::mounted", car::mounted::SYMBOLIC),
        ("coop::vehicle", coop::vehicle::SYMBOLIC),
        ("coop::pair", coop::pair::SYMBOLIC),
        ("crane::stationary", crane::stationary::SYMBOLIC),
        (
            "crane::constant_velocity",
            crane::constant_velocity::SYMBOLIC,
        ),
        ("crane::crane", crane::crane::SYMBOLIC),
        ("crane::four_state", crane::four_state::SYMBOLIC),
        ("gnss::pseudorange::pv", gnss::pseudorange::pv::SYMBOLIC),
        ("gnss_ins::constraints", gnss_ins::constraints::SYMBOLIC),
        ("ins::ins15", ins::ins15::SYMBOLIC),
        ("lever_arm::error_state", lever_arm::error_state::SYMBOLIC),
        (
            "lever_arm::tight::error_state",
            lever_arm::tight::error_state::SYMBOLIC,
        ),
        ("strapdown::error_state", strapdown::error_state::SYMBOLIC),
    ];
    for (model, functions) in all {
        for f in functions {
            let counts: Vec<String> = f
                .rules_applied
                .iter()
                .map(|(r, n)| format!("{r} {n}"))
                .collect();
            println!("{model}::{}: {}", f.name, counts.join(", "));
            assert!(
                f.value_changing_rules().is_empty(),
                "{model}::{}: {:?}",
                f.name,
                f.value_changing_rules()
            );
            for singular_rule in ["div_self", "div_zero", "div_cancel"] {
                assert_eq!(f.rule_applied(singular_rule), 0, "{model}::{}", f.name);
            }
            assert!(f.rules_applied.iter().all(|&(_, n)| n > 0));
        }
    }
    // The counts are a model's: the crane's step folds, drops zeros and ones, and nothing else.
    let step = crane::crane::SYMBOLIC[0];
    assert_eq!(
        step.rules_applied,
        [
            ("fold", 5),
            ("add_zero", 6),
            ("mul_one", 2),
            ("mul_minus_one", 1)
        ]
    );
}
