//! The rewrite rules one by one: a case per rule, the value kept at random and at special
//! points, a witness for each value-changing rule, and the doc table against the rule table.

use super::*;

fn g2() -> (Graph, Id, Id) {
    let mut g = Graph::new();
    let x = g.sym(0);
    let y = g.sym(1);
    (g, x, y)
}

#[test]
fn fold() {
    let mut g = Graph::new();
    let a = g.constant(2.0);
    let b = g.constant(3.0);
    let s = g.add(a, b);
    assert_eq!(g.as_const(s), Some(5.0));
    let p = g.mul(a, b);
    assert_eq!(g.as_const(p), Some(6.0));
    let s = g.fun(Fun::Sqrt, a);
    assert_eq!(g.as_const(s), Some(2f64.sqrt()));
    // Not folded when the result would not be finite.
    let z = g.constant(0.0);
    let q = g.div(a, z);
    assert!(g.as_const(q).is_none());
    g.verify().unwrap();
}

#[test]
fn add_zero_and_mul_one_and_zero() {
    let (mut g, x, _) = g2();
    let z = g.constant(0.0);
    let o = g.constant(1.0);
    assert_eq!(g.add(x, z), x);
    assert_eq!(g.add(z, x), x);
    assert_eq!(g.mul(o, x), x);
    assert_eq!(g.mul(x, o), x);
    assert_eq!(g.mul(x, z), z);
}

#[test]
fn add_inverse_and_negations() {
    let (mut g, x, y) = g2();
    let nx = g.neg(x);
    let s = g.add(x, nx);
    assert!(g.is_const(s, 0.0));
    let ny = g.neg(y);
    let s = g.add(nx, ny);
    let xy = g.add(x, y);
    assert_eq!(g.node(s), Node::Neg(xy));
}

#[test]
fn collect_terms() {
    let (mut g, x, _) = g2();
    let s = g.add(x, x);
    let two = g.constant(2.0);
    assert_eq!(g.node(s), Node::Mul(two, x));
    let t = g.constant(3.0);
    let tx = g.mul(t, x);
    let s = g.add(tx, x);
    let four = g.constant(4.0);
    assert_eq!(g.node(s), Node::Mul(four, x));
}

#[test]
fn neg_rules() {
    let (mut g, x, _) = g2();
    let n = g.neg(x);
    assert_eq!(g.neg(n), x);
    let c = g.constant(2.0);
    let cx = g.mul(c, x);
    let n = g.neg(cx);
    let m2 = g.constant(-2.0);
    assert_eq!(g.node(n), Node::Mul(m2, x));
}

#[test]
fn mul_minus_one_and_pull_negation() {
    let (mut g, x, y) = g2();
    let m = g.constant(-1.0);
    let p = g.mul(m, x);
    assert_eq!(g.node(p), Node::Neg(x));
    let nx = g.neg(x);
    let p = g.mul(nx, y);
    let xy = g.mul(x, y);
    assert_eq!(g.node(p), Node::Neg(xy));
}

#[test]
fn merge_constants() {
    let (mut g, x, y) = g2();
    let two = g.constant(2.0);
    let three = g.constant(3.0);
    let tx = g.mul(two, x);
    let p = g.mul(three, tx);
    let six = g.constant(6.0);
    assert_eq!(g.node(p), Node::Mul(six, x));
    let p = g.mul(tx, y);
    let xy = g.mul(x, y);
    assert_eq!(g.node(p), Node::Mul(two, xy));
}

#[test]
fn collect_powers() {
    let (mut g, x, _) = g2();
    let p = g.mul(x, x);
    assert_eq!(g.node(p), Node::Powi(x, 2));
    let p3 = g.mul(p, x);
    assert_eq!(g.node(p3), Node::Powi(x, 3));
    let p5 = g.mul(p, p3);
    assert_eq!(g.node(p5), Node::Powi(x, 5));
}

#[test]
fn mul_into_fraction() {
    let (mut g, x, y) = g2();
    let one = g.constant(1.0);
    let r = g.div(one, y);
    let p = g.mul(x, r);
    assert_eq!(g.node(p), Node::Div(x, y));
}

#[test]
fn div_rules() {
    let (mut g, x, y) = g2();
    let one = g.constant(1.0);
    assert_eq!(g.div(x, one), x);
    let d = g.div(x, x);
    assert!(g.is_const(d, 1.0));
    let xy = g.mul(x, y);
    assert_eq!(g.div(xy, x), y);
    let x3 = g.powi(x, 3);
    let q = g.div(x3, x);
    assert_eq!(g.node(q), Node::Powi(x, 2));
    let two = g.constant(2.0);
    let six = g.constant(6.0);
    let sx = g.mul(six, x);
    let q = g.div(sx, two);
    let three = g.constant(3.0);
    assert_eq!(g.node(q), Node::Mul(three, x));
    let nx = g.neg(x);
    let q = g.div(nx, y);
    let xy = g.div(x, y);
    assert_eq!(g.node(q), Node::Neg(xy));
    // (x/y)/x ⇒ x/(y*x)
    let q = g.div(xy, x);
    assert!(matches!(g.node(q), Node::Div(_, _)));
}

#[test]
fn div_coefficients() {
    let (mut g, x, y) = g2();
    let two = g.constant(2.0);
    let tx = g.mul(two, x);
    let ty = g.mul(two, y);
    let q = g.div(tx, ty);
    assert_eq!(g.node(q), Node::Div(x, y));
    let three = g.constant(3.0);
    let t3 = g.mul(three, y);
    let q = g.div(x, t3);
    let xy = g.div(x, y);
    let c = g.constant(1.0 / 3.0);
    assert_eq!(g.node(q), Node::Mul(c, xy));
}

#[test]
fn powi_rules() {
    let (mut g, x, _) = g2();
    let p0 = g.powi(x, 0);
    assert!(g.is_const(p0, 1.0));
    assert_eq!(g.powi(x, 1), x);
    let x2 = g.powi(x, 2);
    let x6 = g.powi(x2, 3);
    assert_eq!(g.node(x6), Node::Powi(x, 6));
    let nx = g.neg(x);
    let p = g.powi(nx, 2);
    assert_eq!(p, x2);
    let p = g.powi(nx, 3);
    let x3 = g.powi(x, 3);
    assert_eq!(g.node(p), Node::Neg(x3));
    let r = g.powi(x, -2);
    let one = g.constant(1.0);
    assert_eq!(g.node(r), Node::Div(one, x2));
}

#[test]
fn fun_parity() {
    let (mut g, x, _) = g2();
    let nx = g.neg(x);
    let s = g.fun(Fun::Sin, nx);
    let sx = g.fun(Fun::Sin, x);
    assert_eq!(g.node(s), Node::Neg(sx));
    let c = g.fun(Fun::Cos, nx);
    let cx = g.fun(Fun::Cos, x);
    assert_eq!(c, cx);
}

/// A small seeded generator (SplitMix64), for points in a range.
struct Points(u64);

impl Points {
    fn next(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^= z >> 31;
        (z >> 11) as f64 / (1u64 << 53) as f64
    }

    /// A number in ±[0.1, 10], either sign.
    fn ordinary(&mut self) -> f64 {
        let m = 0.1 + 9.9 * self.next();
        if self.next() < 0.5 {
            -m
        } else {
            m
        }
    }
}

/// The constructor a case applies to its two operands.
#[derive(Clone, Copy)]
enum Op {
    Add,
    Neg,
    Mul,
    Div,
    Powi(i32),
    Fun(Fun),
    Fun2(Fun2),
}

impl Op {
    fn build(self, g: &mut Graph, a: Id, b: Id) -> Id {
        match self {
            Op::Add => g.add(a, b),
            Op::Neg => g.neg(a),
            Op::Mul => g.mul(a, b),
            Op::Div => g.div(a, b),
            Op::Powi(n) => g.powi(a, n),
            Op::Fun(f) => g.fun(f, a),
            Op::Fun2(f) => g.fun2(f, a, b),
        }
    }

    /// What the user's f64 arithmetic computes.
    fn eval(self, a: f64, b: f64) -> f64 {
        match self {
            Op::Add => a + b,
            Op::Neg => -a,
            Op::Mul => a * b,
            Op::Div => a / b,
            Op::Powi(n) => a.powi(n),
            Op::Fun(f) => f.apply(a),
            Op::Fun2(f) => f.apply(a, b),
        }
    }
}

/// One rule applied once: the operands (built from the symbols x and y), the constructor,
/// the expected result, and for a value-changing rule a point (x, y) where the result's
/// value differs from what the user's arithmetic gives.
struct Case {
    rule: Rule,
    operands: fn(&mut Graph, Id, Id) -> (Id, Id),
    op: Op,
    expect: fn(&mut Graph, Id, Id) -> Id,
    witness: Option<[f64; 2]>,
}

fn c(g: &mut Graph, v: f64) -> Id {
    g.constant(v)
}

fn cx(g: &mut Graph, k: f64, x: Id) -> Id {
    let k = g.constant(k);
    g.mul(k, x)
}

/// At least one case per rule (checked by `every_rule_has_a_case_and_fires`).
fn cases() -> Vec<Case> {
    vec![
        Case {
            rule: Rule::Fold,
            operands: |g, _, _| (c(g, 2.0), c(g, 3.0)),
            op: Op::Mul,
            expect: |g, _, _| c(g, 6.0),
            witness: None,
        },
        Case {
            rule: Rule::Fold,
            operands: |g, _, _| (c(g, 2.0), c(g, 0.0)),
            op: Op::Fun2(Fun2::Atan2),
            expect: |g, _, _| c(g, std::f64::consts::FRAC_PI_2),
            witness: None,
        },
        Case {
            rule: Rule::AddZero,
            operands: |g, x, _| (x, c(g, 0.0)),
            op: Op::Add,
            expect: |_, x, _| x,
            witness: None,
        },
        Case {
            rule: Rule::AddInverse,
            operands: |g, x, _| (x, g.neg(x)),
            op: Op::Add,
            expect: |g, _, _| c(g, 0.0),
            witness: Some([f64::INFINITY, 0.0]),
        },
        Case {
            rule: Rule::AddInverse,
            operands: |g, x, _| (cx(g, 3.0, x), cx(g, -3.0, x)),
            op: Op::Add,
            expect: |g, _, _| c(g, 0.0),
            witness: Some([f64::NAN, 0.0]),
        },
        Case {
            rule: Rule::AddNegations,
            operands: |g, x, y| (g.neg(x), g.neg(y)),
            op: Op::Add,
            expect: |g, x, y| {
                let s = g.add(x, y);
                g.neg(s)
            },
            witness: None,
        },
        Case {
            rule: Rule::AddSame,
            operands: |_, x, _| (x, x),
            op: Op::Add,
            expect: |g, x, _| cx(g, 2.0, x),
            witness: None,
        },
        Case {
            rule: Rule::CollectTerms,
            operands: |g, x, _| (cx(g, 2.0, x), g.neg(x)),
            op: Op::Add,
            expect: |_, x, _| x,
            // 2x overflows, x does not.
            witness: Some([1e308, 0.0]),
        },
        Case {
            rule: Rule::NegNeg,
            operands: |g, x, _| (g.neg(x), x),
            op: Op::Neg,
            expect: |_, x, _| x,
            witness: None,
        },
        Case {
            rule: Rule::NegScaled,
            operands: |g, x, _| (cx(g, 2.0, x), x),
            op: Op::Neg,
            expect: |g, x, _| cx(g, -2.0, x),
            witness: None,
        },
        Case {
            rule: Rule::MulZero,
            operands: |g, x, _| (c(g, 0.0), x),
            op: Op::Mul,
            expect: |g, _, _| c(g, 0.0),
            witness: Some([f64::INFINITY, 0.0]),
        },
        Case {
            rule: Rule::MulOne,
            operands: |g, x, _| (x, c(g, 1.0)),
            op: Op::Mul,
            expect: |_, x, _| x,
            witness: None,
        },
        Case {
            rule: Rule::MulMinusOne,
            operands: |g, x, _| (c(g, -1.0), x),
            op: Op::Mul,
            expect: |g, x, _| g.neg(x),
            witness: None,
        },
        Case {
            rule: Rule::MulPullNegation,
            operands: |g, x, y| (g.neg(x), y),
            op: Op::Mul,
            expect: |g, x, y| {
                let p = g.mul(x, y);
                g.neg(p)
            },
            witness: None,
        },
        Case {
            rule: Rule::MulMergeConstants,
            operands: |g, x, _| (c(g, 3.0), cx(g, 2.0, x)),
            op: Op::Mul,
            expect: |g, x, _| cx(g, 6.0, x),
            witness: None,
        },
        Case {
            rule: Rule::MulMergeConstants,
            operands: |g, x, y| (cx(g, 2.0, x), y),
            op: Op::Mul,
            expect: |g, x, y| {
                let p = g.mul(x, y);
                cx(g, 2.0, p)
            },
            // (2x)y overflows at 2x; 2(xy) does not.
            witness: Some([1e308, 0.25]),
        },
        Case {
            rule: Rule::MulIntoFraction,
            operands: |g, x, y| {
                let one = c(g, 1.0);
                (x, g.div(one, y))
            },
            op: Op::Mul,
            expect: |g, x, y| g.div(x, y),
            // 1/y overflows, x/y does not.
            witness: Some([1e-10, 1e-310]),
        },
        Case {
            rule: Rule::CollectPowers,
            operands: |g, x, _| (g.powi(x, 2), g.powi(x, 3)),
            op: Op::Mul,
            expect: |g, x, _| g.powi(x, 5),
            witness: None,
        },
        Case {
            rule: Rule::CollectPowers,
            operands: |_, x, _| (x, x),
            op: Op::Mul,
            expect: |g, x, _| g.powi(x, 2),
            witness: None,
        },
        Case {
            rule: Rule::DivOne,
            operands: |g, x, _| (x, c(g, 1.0)),
            op: Op::Div,
            expect: |_, x, _| x,
            witness: None,
        },
        Case {
            rule: Rule::DivMinusOne,
            operands: |g, x, _| (x, c(g, -1.0)),
            op: Op::Div,
            expect: |g, x, _| g.neg(x),
            witness: None,
        },
        Case {
            rule: Rule::DivZero,
            operands: |g, x, _| (c(g, 0.0), x),
            op: Op::Div,
            expect: |g, _, _| c(g, 0.0),
            witness: Some([0.0, 0.0]),
        },
        Case {
            rule: Rule::DivSelf,
            operands: |g, x, y| {
                let d = g.sub(x, y);
                (d, d)
            },
            op: Op::Div,
            expect: |g, _, _| c(g, 1.0),
            witness: Some([0.5, 0.5]),
        },
        Case {
            rule: Rule::DivPullNegation,
            operands: |g, x, y| (g.neg(x), y),
            op: Op::Div,
            expect: |g, x, y| {
                let q = g.div(x, y);
                g.neg(q)
            },
            witness: None,
        },
        Case {
            rule: Rule::DivPullNegation,
            operands: |g, x, y| (x, g.neg(y)),
            op: Op::Div,
            expect: |g, x, y| {
                let q = g.div(x, y);
                g.neg(q)
            },
            witness: None,
        },
        Case {
            rule: Rule::DivScaledByConstant,
            operands: |g, x, _| (cx(g, 4.0, x), c(g, 8.0)),
            op: Op::Div,
            expect: |g, x, _| cx(g, 0.5, x),
            // 4x overflows, x/2 does not.
            witness: Some([1e308, 0.0]),
        },
        Case {
            rule: Rule::DivCoefficients,
            operands: |g, x, y| (cx(g, 2.0, x), cx(g, 2.0, y)),
            op: Op::Div,
            expect: |g, x, y| g.div(x, y),
            // ∞/∞ against 1.
            witness: Some([1e308, 1e308]),
        },
        Case {
            rule: Rule::DivNested,
            operands: |g, x, y| (g.div(x, y), y),
            op: Op::Div,
            expect: |g, x, y| {
                let y2 = g.powi(y, 2);
                g.div(x, y2)
            },
            // y² underflows to 0, x/y does not.
            witness: Some([1e-300, 1e-200]),
        },
        Case {
            rule: Rule::DivNested,
            operands: |g, x, y| {
                let one = c(g, 1.0);
                (x, g.div(one, y))
            },
            op: Op::Div,
            expect: |g, x, y| g.mul(x, y),
            // 1/y overflows (x/∞ = 0), x*y does not.
            witness: Some([1e10, 1e-310]),
        },
        Case {
            rule: Rule::DivCancel,
            operands: |g, x, y| (g.mul(x, y), x),
            op: Op::Div,
            expect: |_, _, y| y,
            witness: Some([0.0, 2.0]),
        },
        Case {
            rule: Rule::DivCancel,
            operands: |g, x, _| (g.powi(x, 3), x),
            op: Op::Div,
            expect: |g, x, _| g.powi(x, 2),
            witness: Some([0.0, 0.0]),
        },
        Case {
            rule: Rule::PowiTrivial,
            operands: |_, x, _| (x, x),
            op: Op::Powi(0),
            expect: |g, _, _| c(g, 1.0),
            witness: None,
        },
        Case {
            rule: Rule::PowiTrivial,
            operands: |_, x, _| (x, x),
            op: Op::Powi(1),
            expect: |_, x, _| x,
            witness: None,
        },
        Case {
            rule: Rule::PowiTrivial,
            operands: |_, x, _| (x, x),
            op: Op::Powi(-2),
            expect: |g, x, _| {
                let one = c(g, 1.0);
                let x2 = g.powi(x, 2);
                g.div(one, x2)
            },
            witness: None,
        },
        Case {
            rule: Rule::PowiNested,
            operands: |g, x, _| (g.powi(x, 2), x),
            op: Op::Powi(3),
            expect: |g, x, _| g.powi(x, 6),
            witness: None,
        },
        Case {
            rule: Rule::PowiNeg,
            operands: |g, x, _| (g.neg(x), x),
            op: Op::Powi(3),
            expect: |g, x, _| {
                let p = g.powi(x, 3);
                g.neg(p)
            },
            witness: None,
        },
        Case {
            rule: Rule::PowiNeg,
            operands: |g, x, _| (g.neg(x), x),
            op: Op::Powi(2),
            expect: |g, x, _| g.powi(x, 2),
            witness: None,
        },
        Case {
            rule: Rule::PowfInteger,
            operands: |g, x, _| (x, c(g, 3.0)),
            op: Op::Fun2(Fun2::Powf),
            expect: |g, x, _| g.powi(x, 3),
            witness: None,
        },
        Case {
            rule: Rule::FunParity,
            operands: |g, x, _| (g.neg(x), x),
            op: Op::Fun(Fun::Sin),
            expect: |g, x, _| {
                let s = g.fun(Fun::Sin, x);
                g.neg(s)
            },
            witness: None,
        },
        Case {
            rule: Rule::FunParity,
            operands: |g, x, _| (g.neg(x), x),
            op: Op::Fun(Fun::Cos),
            expect: |g, x, _| g.fun(Fun::Cos, x),
            witness: None,
        },
        Case {
            rule: Rule::FunParity,
            operands: |g, x, _| (g.neg(x), x),
            op: Op::Fun(Fun::Signum),
            expect: |g, x, _| {
                let s = g.fun(Fun::Signum, x);
                g.neg(s)
            },
            witness: None,
        },
        Case {
            rule: Rule::AbsAbs,
            operands: |g, x, _| (g.fun(Fun::Abs, x), x),
            op: Op::Fun(Fun::Abs),
            expect: |g, x, _| g.fun(Fun::Abs, x),
            witness: None,
        },
    ]
}

/// A case's operands, its result and the user's value at (x, y) as the case computes it.
struct Applied {
    g: Graph,
    a: Id,
    b: Id,
    result: Id,
}

fn apply(case: &Case) -> Applied {
    let (mut g, x, y) = g2();
    let (a, b) = (case.operands)(&mut g, x, y);
    let before = g.applied(case.rule);
    let result = case.op.build(&mut g, a, b);
    assert!(
        g.applied(case.rule) > before,
        "{}: the rule did not fire",
        case.rule.name()
    );
    g.verify().unwrap();
    Applied { g, a, b, result }
}

impl Applied {
    /// (the user's value, the rewritten value) at (x, y).
    fn values(&self, op: Op, p: [f64; 2]) -> (f64, f64) {
        let user = op.eval(self.g.eval(self.a, &p), self.g.eval(self.b, &p));
        (user, self.g.eval(self.result, &p))
    }
}

/// The same value, up to rounding in the last places and the sign of a zero.
fn same(a: f64, b: f64) -> bool {
    if a.is_nan() || b.is_nan() || a.is_infinite() || b.is_infinite() {
        return (a.is_nan() && b.is_nan()) || a == b;
    }
    (a - b).abs() <= 1e-13 * a.abs().max(b.abs())
}

#[test]
fn the_doc_table_is_the_rule_table() {
    let src = include_str!("../simplify.rs");
    let start = src
        .find("// ANCHOR: performance_rules\n")
        .expect("the anchor")
        + "// ANCHOR: performance_rules\n".len();
    let end = src
        .find("// ANCHOR_END: performance_rules")
        .expect("the end anchor");
    let expected = crate::ir::rule::doc_table();
    assert_eq!(
        &src[start..end],
        expected,
        "the table in simplify.rs should read:\n{expected}"
    );
}

#[test]
fn every_rule_has_a_case_and_fires() {
    let cases = cases();
    for rule in Rule::ALL {
        assert!(
            cases.iter().any(|c| c.rule == rule),
            "no case for {}",
            rule.name()
        );
    }
    for case in &cases {
        let mut a = apply(case);
        let (_, x, y) = g2();
        let expected = (case.expect)(&mut a.g, x, y);
        assert_eq!(
            a.g.node(a.result),
            a.g.node(expected),
            "{}: {}",
            case.rule.name(),
            case.rule.rewrite()
        );
    }
}

/// Every rule, exact or not, keeps the value at ordinary finite points: seeded random
/// x, y with 0.1 ≤ |x|, |y| ≤ 10.
#[test]
fn every_rule_keeps_the_value_at_random_finite_points() {
    let mut pts = Points(14);
    for case in &cases() {
        let a = apply(case);
        for _ in 0..200 {
            let p = [pts.ordinary(), pts.ordinary()];
            let (user, ours) = a.values(case.op, p);
            assert!(
                same(user, ours),
                "{} at {p:?}: {user} became {ours}",
                case.rule.name()
            );
        }
    }
}

/// An exact rule keeps the value at every pair of special points too: zeros of both
/// signs, ±∞, NaN, the largest and smallest magnitudes.
#[test]
fn exact_rules_keep_the_value_at_zeros_infinities_and_nan() {
    let special = [
        0.0,
        -0.0,
        1.0,
        -1.0,
        2.5,
        -0.3,
        1e300,
        -1e300,
        1e-300,
        5e-324,
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::NAN,
    ];
    for case in cases().iter().filter(|c| c.rule.is_exact()) {
        assert!(case.witness.is_none(), "{}", case.rule.name());
        let a = apply(case);
        for x in special {
            for y in special {
                let (user, ours) = a.values(case.op, [x, y]);
                assert!(
                    same(user, ours),
                    "{} at ({x}, {y}): {user} became {ours}",
                    case.rule.name()
                );
            }
        }
    }
}

/// A rule marked value-changing is one: each such rule has a case with a point where
/// the value changes, at a finite point for the singular ones.
#[test]
fn a_value_changing_rule_changes_the_value_at_its_witness() {
    let cases = cases();
    for rule in Rule::ALL.into_iter().filter(|r| !r.is_exact()) {
        assert!(
            cases.iter().any(|c| c.rule == rule && c.witness.is_some()),
            "{}: no witness",
            rule.name()
        );
    }
    for case in &cases {
        let Some(p) = case.witness else { continue };
        assert!(!case.rule.is_exact(), "{}", case.rule.name());
        let (user, ours) = apply(case).values(case.op, p);
        assert!(
            !same(user, ours),
            "{} at {p:?}: {user} and {ours} agree",
            case.rule.name()
        );
        if case.rule.exactness() == crate::ir::rule::Exactness::Singular {
            assert!(p.iter().all(|v| v.is_finite()), "{}", case.rule.name());
            assert!(user.is_nan() && !ours.is_nan(), "{}", case.rule.name());
        }
    }
}

#[test]
fn singular_rewrites_are_kept_with_their_operands() {
    let (mut g, x, y) = g2();
    let d = g.sub(x, y);
    let one = g.div(d, d);
    let zero = g.constant(0.0);
    let z = g.div(zero, y);
    let xy = g.mul(x, y);
    let q = g.div(xy, x);
    assert!(g.is_const(one, 1.0) && g.is_const(z, 0.0) && q == y);
    let kept: Vec<(Rule, Id, Id)> = g
        .singular_rewrites()
        .iter()
        .map(|r| (r.rule, r.num, r.den))
        .collect();
    assert_eq!(
        kept,
        [
            (Rule::DivSelf, d, d),
            (Rule::DivZero, zero, y),
            (Rule::DivCancel, xy, x)
        ]
    );
    // Exact and edge-of-range rules are counted, not kept.
    let before = g.singular_rewrites().len();
    let s = g.add(x, zero);
    let p = g.mul(zero, y);
    assert!(s == x && p == zero);
    assert_eq!(g.singular_rewrites().len(), before);
    assert_eq!(g.applied(Rule::AddZero), 1);
    assert_eq!(g.applied(Rule::MulZero), 1);
    assert_eq!(g.applied(Rule::DivSelf), 1);
}

/// A quotient by the constant 0 stays: `0.0 / 0.0` and `(x - x)/(y - y)` are NaN, not 1,
/// `x / 0.0` is ∞, and no rule takes such a quotient apart.
#[test]
fn a_division_by_constant_zero_is_kept() {
    let (mut g, x, y) = g2();
    let zero = g.constant(0.0);
    let q = g.div(zero, zero);
    assert_eq!(g.node(q), Node::Div(zero, zero));
    let dx = g.sub(x, x);
    let dy = g.sub(y, y);
    assert_eq!(g.div(dx, dy), q);
    assert!(g.eval(q, &[1.0, 2.0]).is_nan());
    let r = g.div(x, zero);
    assert_eq!(g.node(r), Node::Div(x, zero));
    assert_eq!(g.eval(r, &[1.0, 2.0]), f64::INFINITY);
    let nx = g.neg(x);
    let r = g.div(nx, zero);
    assert_eq!(g.node(r), Node::Div(nx, zero));
    // Neither (x/0)/y nor y/(x/0) nor y*(x/0) is taken apart.
    let x0 = g.div(x, zero);
    let r = g.div(x0, y);
    assert_eq!(g.node(r), Node::Div(x0, y));
    let r = g.div(y, x0);
    assert_eq!(g.node(r), Node::Div(y, x0));
    let r = g.mul(y, x0);
    assert_eq!(g.node(r), Node::Mul(y.min(x0), y.max(x0)));
    for rule in [
        Rule::DivSelf,
        Rule::DivZero,
        Rule::DivNested,
        Rule::MulIntoFraction,
    ] {
        assert_eq!(g.applied(rule), 0, "{}", rule.name());
    }
    assert!(g.singular_rewrites().is_empty());
    g.verify().unwrap();
}

#[test]
fn rules_preserve_value() {
    // Every constructor's result evaluates as the plain arithmetic it stands for, at seeded
    // random points.
    let (mut g, x, y) = g2();
    let c = g.constant(2.5);
    let nx = g.neg(x);
    let e1 = g.mul(nx, y);
    let e2 = g.div(e1, c);
    let e3 = g.add(e2, e1);
    let e4 = g.mul(e3, e3);
    let e5 = g.div(e4, x);
    let e6 = g.fun(Fun::Sin, e5);
    let two = g.constant(2.0);
    let e7 = g.mul(two, e6);
    let e8 = g.powi(e7, -3);
    let e9 = g.mul(y, e8);
    let e10 = g.sub(e9, e6);
    g.verify().unwrap();
    let mut pts = Points(7);
    for _ in 0..500 {
        let (vx, vy) = (pts.ordinary(), pts.ordinary());
        let r1 = -vx * vy;
        let r3 = r1 / 2.5 + r1;
        let r6 = ((r3 * r3) / vx).sin();
        let expect = vy * (2.0 * r6).powi(-3) - r6;
        let got = g.eval(e10, &[vx, vy]);
        assert!(
            same(got, expect) || (got - expect).abs() < 1e-9 * (1.0 + expect.abs()),
            "at ({vx}, {vy}): {got} vs {expect}"
        );
    }
}
