//! Local rewrite rules, applied by the smart constructors of [`Graph`] before a node is interned.
//!
//! Each rule is named ([`Rule`]), goes one way, and never gives a larger expression than its
//! input. Together they keep a graph free of `0*x`, `x*1`, `x+0`, `--x`, foldable constants and
//! `x*x` (collected as `x^2`), so structural zeros of a Jacobian are exactly its `0` nodes. The
//! graph counts every application of each rule ([`Graph::applied`]).
//!
//! Whether a rule can change a value, compared with the user's own f64 arithmetic, is part of its
//! data ([`crate::ir::rule`]). An *exact* rule never does, for any input, finite or not (apart
//! from rounding in the last places and the sign of a zero). A rule *value-changing at ±∞, NaN,
//! overflow* differs only where an operand is infinite or NaN or an intermediate overflows or
//! underflows — where the user's arithmetic has lost the value already. The three rules
//! *value-changing at finite points* give a number where the user's arithmetic is `0/0`: every
//! application of those is kept with its operands ([`Graph::singular_rewrites`]), and the
//! generated model lists each, with where it was applied (the value, or a Jacobian entry such as
//! `H[0,2]`), in its symbolic form; `estimator explain` prints them.
//!
//! A quotient by the constant 0 is kept as written, and no rule takes it apart: `0.0 / 0.0` and
//! `(x.p - x.p) / (x.v - x.v)` are NaN in the generated code, as in the user's.
//!
//! The table is checked against [`Rule::ALL`] by a unit test, so the two cannot drift apart.
//!
// ANCHOR: performance_rules
//! | rule | input ⇒ output | exact? | where the value changes |
//! |---|---|---|---|
//! | fold | `c1 ∘ c2` ⇒ `c` (when finite) | exact | — |
//! | add_zero | `x + 0` ⇒ `x` | exact | — |
//! | add_inverse | `x + -x` ⇒ `0`, `c*x + -c*x` ⇒ `0` | value-changing at ±∞, NaN, overflow | x = ±∞ or NaN: NaN becomes 0 |
//! | add_negations | `-a + -b` ⇒ `-(a + b)` | exact | — |
//! | add_same | `x + x` ⇒ `2*x` | exact | — |
//! | collect_terms | `c1*x + c2*x` ⇒ `(c1+c2)*x` | value-changing at ±∞, NaN, overflow | c1*x or c2*x overflows, or x = ±∞: ∞ or NaN becomes a number or ±∞ |
//! | neg_neg | `--x` ⇒ `x` | exact | — |
//! | neg_scaled | `-(c*x)` ⇒ `(-c)*x` | exact | — |
//! | mul_zero | `0*x` ⇒ `0` | value-changing at ±∞, NaN, overflow | x = ±∞ or NaN: NaN becomes 0 |
//! | mul_one | `1*x` ⇒ `x` | exact | — |
//! | mul_minus_one | `-1*x` ⇒ `-x` | exact | — |
//! | mul_pull_negation | `(-a)*b` ⇒ `-(a*b)` | exact | — |
//! | mul_merge_constants | `c1*(c2*x)` ⇒ `(c1c2)*x`, `(c*x)*y` ⇒ `c*(x*y)` | value-changing at ±∞, NaN, overflow | one grouping overflows or underflows and the other does not |
//! | mul_into_fraction | `a*(b/c)` ⇒ `(a*b)/c` | value-changing at ±∞, NaN, overflow | b/c or a*b overflows or underflows and the other does not |
//! | collect_powers | `x*x` ⇒ `x^2`, `x^m*x^n` ⇒ `x^(m+n)` | exact | — |
//! | div_one | `x/1` ⇒ `x` | exact | — |
//! | div_minus_one | `x/-1` ⇒ `-x` | exact | — |
//! | div_zero | `0/x` ⇒ `0` | value-changing at finite points | x = 0 or NaN: NaN becomes 0 |
//! | div_self | `x/x` ⇒ `1` | value-changing at finite points | x = 0, ±∞ or NaN: NaN becomes 1 |
//! | div_pull_negation | `(-a)/b` ⇒ `-(a/b)`, `a/(-b)` ⇒ `-(a/b)` | exact | — |
//! | div_scaled_by_constant | `(c1*x)/c2` ⇒ `(c1/c2)*x` | value-changing at ±∞, NaN, overflow | c1*x or c1/c2 overflows or underflows and the other does not |
//! | div_coefficients | `(c1*x)/(c2*y)` ⇒ `(c1/c2)*(x/y)` | value-changing at ±∞, NaN, overflow | one grouping overflows or underflows and the other does not |
//! | div_nested | `(a/b)/c` ⇒ `a/(b*c)`, `a/(b/c)` ⇒ `(a*c)/b` | value-changing at ±∞, NaN, overflow | b*c or a*c overflows or underflows where the quotients do not |
//! | div_cancel | `(x*y)/x` ⇒ `y`, `x^n/x` ⇒ `x^(n-1)` | value-changing at finite points | x = 0 (or ±∞, NaN): NaN becomes y or x^(n-1) |
//! | powi_trivial | `x^0` ⇒ `1`, `x^1` ⇒ `x`, `x^-n` ⇒ `1/x^n` | exact | — |
//! | powi_nested | `(x^m)^n` ⇒ `x^(mn)` | exact | — |
//! | powi_neg | `(-x)^n` ⇒ `x^n` (n even) or `-(x^n)` (n odd) | exact | — |
//! | powf_integer | `x.powf(n)` ⇒ `x^n` (n an integer from -64 to 64) | exact | — |
//! | fun_parity | `sin(-x)` ⇒ `-sin(x)`, `cos(-x)` ⇒ `cos(x)`, … | exact | — |
//! | abs_abs | `abs(abs(x))` ⇒ `abs(x)` | exact | — |
// ANCHOR_END: performance_rules

use crate::ir::rule::Rule;
use crate::ir::{Fun, Fun2, Graph, Id, Node};

fn finite(v: f64) -> Option<f64> {
    v.is_finite().then_some(v)
}

impl Graph {
    /// Split `x` into a coefficient and a term: `c*t` ⇒ (c, t), `-t` ⇒ (−1, t), `t` ⇒ (1, t).
    fn split_coefficient(&self, x: Id) -> (f64, Id) {
        match self.node(x) {
            Node::Mul(a, b) => match (self.as_const(a), self.as_const(b)) {
                (Some(c), _) => (c, b),
                (_, Some(c)) => (c, a),
                _ => (1.0, x),
            },
            Node::Neg(t) => {
                let (c, t) = self.split_coefficient(t);
                (-c, t)
            }
            _ => (1.0, x),
        }
    }

    /// Split `x` into base and integer exponent: `b^n` ⇒ (b, n), else (x, 1).
    fn split_power(&self, x: Id) -> (Id, i32) {
        match self.node(x) {
            Node::Powi(b, n) => (b, n),
            _ => (x, 1),
        }
    }

    /// Whether `x` is a quotient by the constant 0, which no rule takes apart.
    fn divides_by_zero(&self, x: Id) -> bool {
        matches!(self.node(x), Node::Div(_, d) if self.is_const(d, 0.0))
    }

    /// a + b.
    pub fn add(&mut self, a: Id, b: Id) -> Id {
        if let (Some(x), Some(y)) = (self.as_const(a), self.as_const(b)) {
            if let Some(v) = finite(x + y) {
                self.record(Rule::Fold);
                return self.constant(v);
            }
        }
        if self.is_const(a, 0.0) {
            self.record(Rule::AddZero);
            return b;
        }
        if self.is_const(b, 0.0) {
            self.record(Rule::AddZero);
            return a;
        }
        if let (Node::Neg(x), Node::Neg(y)) = (self.node(a), self.node(b)) {
            self.record(Rule::AddNegations);
            let s = self.add(x, y);
            return self.neg(s);
        }
        let (ca, ta) = self.split_coefficient(a);
        let (cb, tb) = self.split_coefficient(b);
        if ta == tb && self.as_const(ta).is_none() {
            let c = self.constant(ca + cb);
            if self.is_const(c, 0.0) {
                self.record(Rule::AddInverse);
                return c;
            }
            self.record(if a == b {
                Rule::AddSame
            } else {
                Rule::CollectTerms
            });
            return self.mul(c, ta);
        }
        let (a, b) = if a <= b { (a, b) } else { (b, a) };
        self.intern(Node::Add(a, b))
    }

    /// a − b.
    pub fn sub(&mut self, a: Id, b: Id) -> Id {
        let nb = self.neg(b);
        self.add(a, nb)
    }

    /// −a.
    pub fn neg(&mut self, a: Id) -> Id {
        if let Some(x) = self.as_const(a) {
            self.record(Rule::Fold);
            return self.constant(-x);
        }
        match self.node(a) {
            Node::Neg(x) => {
                self.record(Rule::NegNeg);
                x
            }
            Node::Mul(x, y) if self.as_const(x).is_some() => {
                self.record(Rule::NegScaled);
                let c = self.constant(-self.as_const(x).unwrap_or(1.0));
                self.mul(c, y)
            }
            _ => self.intern(Node::Neg(a)),
        }
    }

    /// a · b.
    pub fn mul(&mut self, a: Id, b: Id) -> Id {
        let (ka, kb) = (self.as_const(a), self.as_const(b));
        if let (Some(x), Some(y)) = (ka, kb) {
            if let Some(v) = finite(x * y) {
                self.record(Rule::Fold);
                return self.constant(v);
            }
        }
        // Constants first (the canonical order, not a rule).
        if kb.is_some() && ka.is_none() {
            return self.mul(b, a);
        }
        if let Some(c) = ka {
            if c == 0.0 {
                self.record(Rule::MulZero);
                return a;
            }
            if c == 1.0 {
                self.record(Rule::MulOne);
                return b;
            }
            if c == -1.0 {
                self.record(Rule::MulMinusOne);
                return self.neg(b);
            }
        }
        if let Node::Neg(x) = self.node(a) {
            self.record(Rule::MulPullNegation);
            let p = self.mul(x, b);
            return self.neg(p);
        }
        if let Node::Neg(y) = self.node(b) {
            self.record(Rule::MulPullNegation);
            let p = self.mul(a, y);
            return self.neg(p);
        }
        if let Some(c1) = ka {
            if let Node::Mul(x, y) = self.node(b) {
                if let Some(c2) = self.as_const(x) {
                    self.record(Rule::MulMergeConstants);
                    let c = self.constant(c1 * c2);
                    return self.mul(c, y);
                }
            }
        } else {
            let (ca, ta) = self.split_coefficient(a);
            let (cb, tb) = self.split_coefficient(b);
            if (ca != 1.0 || cb != 1.0) && (ta != a || tb != b) {
                self.record(Rule::MulMergeConstants);
                let c = self.constant(ca * cb);
                let p = self.mul(ta, tb);
                return self.mul(c, p);
            }
        }
        if ka.is_none() {
            if let Node::Div(n, d) = self.node(b) {
                if !self.is_const(d, 0.0) {
                    self.record(Rule::MulIntoFraction);
                    let p = self.mul(a, n);
                    return self.div(p, d);
                }
            }
            if let Node::Div(n, d) = self.node(a) {
                if !self.is_const(d, 0.0) {
                    self.record(Rule::MulIntoFraction);
                    let p = self.mul(n, b);
                    return self.div(p, d);
                }
            }
        }
        let (ba, na) = self.split_power(a);
        let (bb, nb) = self.split_power(b);
        if ba == bb {
            if let Some(n) = na.checked_add(nb) {
                self.record(Rule::CollectPowers);
                return self.powi(ba, n);
            }
        }
        let (a, b) = if ka.is_some() {
            (a, b)
        } else {
            (a.min(b), a.max(b))
        };
        self.intern(Node::Mul(a, b))
    }

    /// a / b. A quotient by the constant 0 is kept as written: the user's arithmetic gives ±∞
    /// or NaN there, and so does the generated code.
    pub fn div(&mut self, a: Id, b: Id) -> Id {
        let (ka, kb) = (self.as_const(a), self.as_const(b));
        if let (Some(x), Some(y)) = (ka, kb) {
            if let Some(v) = finite(x / y) {
                self.record(Rule::Fold);
                return self.constant(v);
            }
        }
        if kb == Some(0.0) {
            return self.intern(Node::Div(a, b));
        }
        if kb == Some(1.0) {
            self.record(Rule::DivOne);
            return a;
        }
        if kb == Some(-1.0) {
            self.record(Rule::DivMinusOne);
            return self.neg(a);
        }
        if ka == Some(0.0) {
            self.record_quotient(Rule::DivZero, a, b);
            return a;
        }
        if a == b {
            self.record_quotient(Rule::DivSelf, a, b);
            return self.constant(1.0);
        }
        if let Node::Neg(x) = self.node(a) {
            self.record(Rule::DivPullNegation);
            let q = self.div(x, b);
            return self.neg(q);
        }
        if let Node::Neg(y) = self.node(b) {
            self.record(Rule::DivPullNegation);
            let q = self.div(a, y);
            return self.neg(q);
        }
        if let Some(c2) = kb {
            let (c1, t) = self.split_coefficient(a);
            if c1 != 1.0 {
                self.record(Rule::DivScaledByConstant);
                let c = self.constant(c1 / c2);
                return self.mul(c, t);
            }
        }
        if kb.is_none() {
            let (c2, tb) = self.split_coefficient(b);
            if c2 != 1.0 && c2 != 0.0 {
                self.record(Rule::DivCoefficients);
                let (c1, ta) = self.split_coefficient(a);
                let c = self.constant(c1 / c2);
                let q = self.div(ta, tb);
                return self.mul(c, q);
            }
        }
        if !self.divides_by_zero(a) {
            if let Node::Div(x, y) = self.node(a) {
                self.record(Rule::DivNested);
                let d = self.mul(y, b);
                return self.div(x, d);
            }
        }
        if !self.divides_by_zero(b) {
            if let Node::Div(x, y) = self.node(b) {
                self.record(Rule::DivNested);
                let n = self.mul(a, y);
                return self.div(n, x);
            }
        }
        if let Node::Mul(x, y) = self.node(a) {
            if x == b {
                self.record_quotient(Rule::DivCancel, a, b);
                return y;
            }
            if y == b {
                self.record_quotient(Rule::DivCancel, a, b);
                return x;
            }
        }
        let (base, n) = self.split_power(a);
        if base == b && n > 1 {
            self.record_quotient(Rule::DivCancel, a, b);
            return self.powi(base, n - 1);
        }
        self.intern(Node::Div(a, b))
    }

    /// aⁿ.
    pub fn powi(&mut self, a: Id, n: i32) -> Id {
        if n == 0 {
            self.record(Rule::PowiTrivial);
            return self.constant(1.0);
        }
        if n == 1 {
            self.record(Rule::PowiTrivial);
            return a;
        }
        if let Some(x) = self.as_const(a) {
            if let Some(v) = finite(x.powi(n)) {
                self.record(Rule::Fold);
                return self.constant(v);
            }
        }
        if n < 0 {
            let Some(m) = n.checked_neg() else {
                return self.intern(Node::Powi(a, n));
            };
            self.record(Rule::PowiTrivial);
            let one = self.constant(1.0);
            let p = self.powi(a, m);
            return self.div(one, p);
        }
        match self.node(a) {
            Node::Powi(x, m) => match m.checked_mul(n) {
                Some(k) => {
                    self.record(Rule::PowiNested);
                    self.powi(x, k)
                }
                None => self.intern(Node::Powi(a, n)),
            },
            Node::Neg(x) => {
                self.record(Rule::PowiNeg);
                let p = self.powi(x, n);
                if n % 2 == 0 {
                    p
                } else {
                    self.neg(p)
                }
            }
            _ => self.intern(Node::Powi(a, n)),
        }
    }

    /// f(a).
    pub fn fun(&mut self, f: Fun, a: Id) -> Id {
        if let Some(x) = self.as_const(a) {
            if let Some(v) = finite(f.apply(x)) {
                self.record(Rule::Fold);
                return self.constant(v);
            }
        }
        if let Node::Neg(x) = self.node(a) {
            match f {
                Fun::Sin
                | Fun::Tan
                | Fun::Asin
                | Fun::Atan
                | Fun::Sinh
                | Fun::Tanh
                | Fun::Cbrt
                | Fun::Signum => {
                    self.record(Rule::FunParity);
                    let v = self.fun(f, x);
                    return self.neg(v);
                }
                Fun::Cos | Fun::Cosh | Fun::Abs => {
                    self.record(Rule::FunParity);
                    return self.fun(f, x);
                }
                _ => {}
            }
        }
        if f == Fun::Abs {
            if let Node::Fun(Fun::Abs, _) = self.node(a) {
                self.record(Rule::AbsAbs);
                return a;
            }
        }
        self.intern(Node::Fun(f, a))
    }

    /// f(a, b).
    pub fn fun2(&mut self, f: Fun2, a: Id, b: Id) -> Id {
        if let (Some(x), Some(y)) = (self.as_const(a), self.as_const(b)) {
            if let Some(v) = finite(f.apply(x, y)) {
                self.record(Rule::Fold);
                return self.constant(v);
            }
        }
        if f == Fun2::Powf {
            if let Some(n) = self.as_const(b) {
                if n.fract() == 0.0 && n.abs() <= 64.0 {
                    self.record(Rule::PowfInteger);
                    return self.powi(a, n as i32);
                }
            }
        }
        self.intern(Node::Fun2(f, a, b))
    }
}

#[cfg(test)]
mod tests;
