//! `#[process(first_order)]`: F and G to first order in the step length, F ≈ F(0) + dt ∂F/∂dt at
//! dt = 0 (and G alike), the Euler form I + F_c dt the textbook error-state models write, from
//! the same (exact) step function. The value is left exact.

use std::collections::HashMap;

use crate::ir::{Graph, Id, Node};
use crate::passes::diff::Differentiator;
use crate::passes::JacobianIr;

/// `id` with symbol `sym` replaced by the constant `value`, rebuilt through the simplifying
/// constructors (so what becomes constant folds).
pub fn substitute(g: &mut Graph, id: Id, sym: u32, value: f64) -> Id {
    fn go(g: &mut Graph, id: Id, sym: u32, value: f64, memo: &mut HashMap<Id, Id>) -> Id {
        if let Some(&done) = memo.get(&id) {
            return done;
        }
        let out = match g.node(id) {
            Node::Const(_) => id,
            Node::Sym(s) if s == sym => g.constant(value),
            Node::Sym(_) => id,
            Node::Add(a, b) => {
                let (a, b) = (go(g, a, sym, value, memo), go(g, b, sym, value, memo));
                g.add(a, b)
            }
            Node::Mul(a, b) => {
                let (a, b) = (go(g, a, sym, value, memo), go(g, b, sym, value, memo));
                g.mul(a, b)
            }
            Node::Div(a, b) => {
                let (a, b) = (go(g, a, sym, value, memo), go(g, b, sym, value, memo));
                g.div(a, b)
            }
            Node::Neg(a) => {
                let a = go(g, a, sym, value, memo);
                g.neg(a)
            }
            Node::Powi(a, n) => {
                let a = go(g, a, sym, value, memo);
                g.powi(a, n)
            }
            Node::Fun(f, a) => {
                let a = go(g, a, sym, value, memo);
                g.fun(f, a)
            }
            Node::Fun2(f, a, b) => {
                let (a, b) = (go(g, a, sym, value, memo), go(g, b, sym, value, memo));
                g.fun2(f, a, b)
            }
        };
        memo.insert(id, out);
        out
    }
    go(g, id, sym, value, &mut HashMap::new())
}

/// Every entry e of the Jacobians replaced by e(0) + dt e′(0), `dt` the step length's symbol.
pub fn linearise(g: &mut Graph, dt: u32, jacobians: &mut [JacobianIr]) {
    let mut d = Differentiator::new();
    let t = g.sym(dt);
    for j in jacobians.iter_mut() {
        for row in j.rows.iter_mut() {
            for e in row.iter_mut() {
                let at0 = substitute(g, *e, dt, 0.0);
                let de = d.diff(g, *e, dt);
                let slope = substitute(g, de, dt, 0.0);
                let step = g.mul(t, slope);
                *e = g.add(at0, step);
            }
        }
    }
}
