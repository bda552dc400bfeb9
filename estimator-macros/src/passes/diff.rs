//! Symbolic differentiation, memoised per (node, symbol): linear in the size of the graph for each
//! symbol. Derivatives are built with the simplifying constructors, so a derivative that is
//! identically zero is the constant 0 node — which is how structural zeros are found.
//!
//! A term of the product, quotient or chain rule whose derivative factor is that zero is left
//! out (`∂(a·b) = a·∂b` when `a` does not depend on the symbol) rather than handed to `0*x ⇒ 0`
//! or `0/x ⇒ 0`: a structural zero is the derivative of what does not depend on the symbol, not
//! a value of the user's arithmetic. The rules that can change a value at a finite point
//! ([`Graph::singular_rewrites`]) are traced to every derivative they went into, through the memo.

use std::collections::HashMap;

use crate::ir::{Fun, Fun2, Graph, Id, Node};

/// Differentiates nodes of one graph; keeps its memo between calls.
#[derive(Default)]
pub struct Differentiator {
    memo: HashMap<(Id, u32), Id>,
    deps: Vec<Vec<u32>>,
    /// For a memoised derivative, the singular rewrites (indices into
    /// [`Graph::singular_rewrites`]) made while it and the derivatives it used were built.
    rewrites: HashMap<(Id, u32), Vec<usize>>,
    /// The rewrites collected for each derivative being built, innermost last.
    open: Vec<Vec<usize>>,
}

/// a·b, or the zero `a` or `b` is when one is (a term with a zero derivative factor).
fn times(g: &mut Graph, a: Id, b: Id) -> Id {
    if g.is_const(a, 0.0) {
        a
    } else if g.is_const(b, 0.0) {
        b
    } else {
        g.mul(a, b)
    }
}

/// a/b, or the zero `a` is when it is (a term whose derivative factor is zero).
fn over(g: &mut Graph, a: Id, b: Id) -> Id {
    if g.is_const(a, 0.0) {
        a
    } else {
        g.div(a, b)
    }
}

impl Differentiator {
    /// A differentiator with an empty memo.
    pub fn new() -> Self {
        Self::default()
    }

    fn depends(&mut self, g: &Graph, id: Id, sym: u32) -> bool {
        if self.deps.len() < g.len() {
            // Extend the dependency table to nodes created since the last call.
            let start = self.deps.len();
            for i in start..g.len() {
                let node = g.nodes()[i];
                let mut d: Vec<u32> = match node {
                    Node::Sym(s) => vec![s],
                    _ => Vec::new(),
                };
                for c in node.children() {
                    d.extend_from_slice(&self.deps[c.index()]);
                }
                d.sort_unstable();
                d.dedup();
                self.deps.push(d);
            }
        }
        self.deps[id.index()].binary_search(&sym).is_ok()
    }

    /// The singular rewrites (indices into [`Graph::singular_rewrites`]) that went into
    /// ∂id/∂sym, once it has been built: those made while building it, and those of the
    /// memoised derivatives it reused.
    pub fn rewrites(&self, id: Id, sym: u32) -> &[usize] {
        self.rewrites.get(&(id, sym)).map_or(&[], Vec::as_slice)
    }

    // ANCHOR: performance_diff
    /// ∂id/∂sym, and the rewrites that went into it passed on to the derivative being built.
    pub fn diff(&mut self, g: &mut Graph, id: Id, sym: u32) -> Id {
        if !self.depends(g, id, sym) {
            return g.constant(0.0);
        }
        if let Some(&d) = self.memo.get(&(id, sym)) {
            if let (Some(used), Some(open)) = (self.rewrites.get(&(id, sym)), self.open.last_mut())
            {
                open.extend_from_slice(used);
            }
            return d;
        }
        let start = g.singular_rewrites().len();
        self.open.push(Vec::new());
        let d = self.rule(g, id, sym);
        let mut used = self.open.pop().unwrap_or_default();
        used.extend(start..g.singular_rewrites().len());
        used.sort_unstable();
        used.dedup();
        if let Some(open) = self.open.last_mut() {
            open.extend_from_slice(&used);
        }
        if !used.is_empty() {
            self.rewrites.insert((id, sym), used);
        }
        self.memo.insert((id, sym), d);
        d
    }

    /// ∂id/∂sym by the rule for the node's kind, from its children's memoised derivatives.
    fn rule(&mut self, g: &mut Graph, id: Id, sym: u32) -> Id {
        match g.node(id) {
            Node::Const(_) => g.constant(0.0),
            Node::Sym(s) => g.constant(if s == sym { 1.0 } else { 0.0 }),
            Node::Add(a, b) => {
                let da = self.diff(g, a, sym);
                let db = self.diff(g, b, sym);
                g.add(da, db)
            }
            Node::Neg(a) => {
                let da = self.diff(g, a, sym);
                g.neg(da)
            }
            Node::Mul(a, b) => {
                let da = self.diff(g, a, sym);
                let db = self.diff(g, b, sym);
                let l = times(g, da, b);
                let r = times(g, a, db);
                g.add(l, r)
            }
            // ANCHOR_END: performance_diff
            Node::Div(a, b) => {
                // (a/b)' = a'/b − a b'/b²
                let da = self.diff(g, a, sym);
                let db = self.diff(g, b, sym);
                let l = over(g, da, b);
                let n = times(g, a, db);
                let b2 = g.powi(b, 2);
                let r = over(g, n, b2);
                g.sub(l, r)
            }
            Node::Powi(a, n) => {
                let da = self.diff(g, a, sym);
                let c = g.constant(f64::from(n));
                let p = g.powi(a, n - 1);
                let cp = g.mul(c, p);
                times(g, cp, da)
            }
            Node::Fun(f, a) => {
                let da = self.diff(g, a, sym);
                let outer = Self::outer(g, f, a, id);
                times(g, outer, da)
            }
            Node::Fun2(f, a, b) => {
                let da = self.diff(g, a, sym);
                let db = self.diff(g, b, sym);
                match f {
                    Fun2::Atan2 => {
                        // atan2(y, x)' = (x y' − y x') / (x² + y²)
                        let l = times(g, b, da);
                        let r = times(g, a, db);
                        let n = g.sub(l, r);
                        let a2 = g.powi(a, 2);
                        let b2 = g.powi(b, 2);
                        let d = g.add(b2, a2);
                        over(g, n, d)
                    }
                    Fun2::Hypot => {
                        // hypot(a, b)' = (a a' + b b') / hypot(a, b)
                        let l = times(g, a, da);
                        let r = times(g, b, db);
                        let n = g.add(l, r);
                        over(g, n, id)
                    }
                    Fun2::Powf => {
                        // (a^b)' = a^b (b' ln a + b a'/a)
                        let ln = g.fun(Fun::Ln, a);
                        let l = times(g, db, ln);
                        let q = over(g, da, a);
                        let r = times(g, b, q);
                        let s = g.add(l, r);
                        times(g, id, s)
                    }
                }
            }
        }
    }

    /// f'(a), where `fa` is the node f(a).
    fn outer(g: &mut Graph, f: Fun, a: Id, fa: Id) -> Id {
        let one = g.constant(1.0);
        match f {
            Fun::Sin => g.fun(Fun::Cos, a),
            Fun::Cos => {
                let s = g.fun(Fun::Sin, a);
                g.neg(s)
            }
            Fun::Tan => {
                // 1/cos²a (sec²a)
                let c = g.fun(Fun::Cos, a);
                let c2 = g.powi(c, 2);
                g.div(one, c2)
            }
            Fun::Asin | Fun::Acos => {
                let a2 = g.powi(a, 2);
                let r = g.sub(one, a2);
                let s = g.fun(Fun::Sqrt, r);
                let d = g.div(one, s);
                if f == Fun::Acos {
                    g.neg(d)
                } else {
                    d
                }
            }
            Fun::Atan => {
                let a2 = g.powi(a, 2);
                let d = g.add(one, a2);
                g.div(one, d)
            }
            Fun::Sinh => g.fun(Fun::Cosh, a),
            Fun::Cosh => g.fun(Fun::Sinh, a),
            Fun::Tanh => {
                let t2 = g.powi(fa, 2);
                g.sub(one, t2)
            }
            Fun::Exp => fa,
            Fun::Ln => g.div(one, a),
            Fun::Log10 => {
                let c = g.constant(std::f64::consts::LN_10);
                let d = g.mul(c, a);
                g.div(one, d)
            }
            Fun::Sqrt => {
                let two = g.constant(2.0);
                let d = g.mul(two, fa);
                g.div(one, d)
            }
            Fun::Cbrt => {
                let three = g.constant(3.0);
                let c2 = g.powi(fa, 2);
                let d = g.mul(three, c2);
                g.div(one, d)
            }
            Fun::Abs => g.fun(Fun::Signum, a),
            Fun::Signum => g.constant(0.0),
            // d cos(√t/2)/dt = −S(t)/4.
            Fun::HalfCos => {
                let s = g.fun(Fun::HalfSinc, a);
                let q = g.constant(-0.25);
                g.mul(q, s)
            }
            Fun::HalfSinc => g.fun(Fun::HalfSincD, a),
            Fun::HalfSincD => g.fun(Fun::HalfSincDD, a),
            // Never needed by a Jacobian (a third derivative): d/dt of −(S/16 + 3/2 S′)/t is
            // −(S′/16 + 5/2 S″)/t.
            Fun::HalfSincDD => {
                let s1 = g.fun(Fun::HalfSincD, a);
                let k1 = g.constant(-1.0 / 16.0);
                let k2 = g.constant(-2.5);
                let t1 = g.mul(k1, s1);
                let t2 = g.mul(k2, fa);
                let num = g.add(t1, t2);
                g.div(num, a)
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Check ∂e/∂x₀ against a central difference at a few points.
    fn check(build: impl Fn(&mut Graph, Id, Id) -> Id, points: &[[f64; 2]]) {
        let mut g = Graph::new();
        let x = g.sym(0);
        let y = g.sym(1);
        let e = build(&mut g, x, y);
        let mut d = Differentiator::new();
        for sym in 0..2u32 {
            let de = d.diff(&mut g, e, sym);
            g.verify().unwrap();
            for p in points {
                let h = 1e-6;
                let mut hi = *p;
                let mut lo = *p;
                hi[sym as usize] += h;
                lo[sym as usize] -= h;
                let fd = (g.eval(e, &hi) - g.eval(e, &lo)) / (2.0 * h);
                let an = g.eval(de, p);
                assert!(
                    (fd - an).abs() <= 1e-6 * (1.0 + an.abs()),
                    "sym {sym} at {p:?}: analytic {an}, finite difference {fd}"
                );
            }
        }
    }

    const PTS: [[f64; 2]; 3] = [[0.3, 0.7], [-0.4, 0.2], [0.55, -0.35]];

    #[test]
    fn arithmetic() {
        check(
            |g, x, y| {
                let p = g.mul(x, y);
                let q = g.div(p, y);
                let q2 = g.div(x, y);
                let s = g.add(q, q2);
                let n = g.neg(s);
                let c = g.powi(n, 3);
                let r = g.powi(y, -2);
                g.add(c, r)
            },
            &PTS,
        );
    }

    #[test]
    fn every_function() {
        for f in [
            Fun::Sin,
            Fun::Cos,
            Fun::Tan,
            Fun::Asin,
            Fun::Acos,
            Fun::Atan,
            Fun::Sinh,
            Fun::Cosh,
            Fun::Tanh,
            Fun::Exp,
            Fun::Sqrt,
            Fun::Cbrt,
            Fun::Abs,
        ] {
            // Points where x*y lies in (0, 1): inside every function's domain.
            check(
                |g, x, y| {
                    let p = g.mul(x, y);
                    g.fun(f, p)
                },
                &[[0.3, 0.7], [-0.4, -0.2], [0.55, 0.35]],
            );
        }
        for f in [Fun::Ln, Fun::Log10, Fun::Sqrt] {
            check(
                |g, x, y| {
                    let s = g.mul(x, x);
                    let t = g.mul(y, y);
                    let u = g.add(s, t);
                    g.fun(f, u)
                },
                &PTS,
            );
        }
    }

    #[test]
    fn binary_functions() {
        for f in [Fun2::Atan2, Fun2::Hypot] {
            check(|g, x, y| g.fun2(f, y, x), &PTS);
        }
        check(
            |g, x, y| {
                let b = g.mul(x, x);
                let one = g.constant(1.0);
                let b = g.add(b, one);
                g.fun2(Fun2::Powf, b, y)
            },
            &PTS,
        );
    }

    #[test]
    fn independent_is_exact_zero() {
        let mut g = Graph::new();
        let x = g.sym(0);
        let y = g.sym(1);
        let e = g.fun(Fun::Sin, x);
        let mut d = Differentiator::new();
        let de = d.diff(&mut g, e, 1);
        assert!(g.is_const(de, 0.0));
        let e = g.add(x, y);
        let de = d.diff(&mut g, e, 0);
        assert!(g.is_const(de, 1.0));
    }
}
