//! Polynomial normal form of the Jacobian entries of a model with rotations.
//!
//! The tangent contraction multiplies the Jacobians in the quaternion's stored components by
//! the tangent maps, which leaves sums whose terms cancel only in pairs far apart
//! (`q.w*q.k + q.i*q.j - q.w*q.k - q.i*q.j`) and the norm `q.w² + q.i² + q.j² + q.k²` of a
//! quaternion that is a unit one. An entry is expanded into a polynomial over its non-polynomial
//! parts (symbols, functions, quotients), reduced modulo w² = 1 − i² − j² − k² for each rotation
//! (the norm of a rotation is one), and rebuilt: what cancels is gone, and the entries read as
//! on paper (`1 - 2*(q.j^2 + q.k^2)` rather than a product of sums). An entry whose expansion
//! would exceed [`MAX_TERMS`] terms, or whose normal form is no smaller, is left as it was.

use std::collections::{BTreeMap, HashMap};

use crate::ir::{Graph, Id, Node};

/// Terms of an expansion beyond which an entry is kept in its factored form.
const MAX_TERMS: usize = 128;

/// A monomial: its factors (atoms, sorted, with repetition).
type Monomial = Vec<Id>;
/// A polynomial: coefficient of each monomial.
type Poly = BTreeMap<Monomial, f64>;

fn add_into(p: &mut Poly, m: Monomial, c: f64) {
    let e = p.entry(m).or_insert(0.0);
    *e += c;
}

fn product(a: &Poly, b: &Poly) -> Option<Poly> {
    if a.len() * b.len() > MAX_TERMS * 4 {
        return None;
    }
    let mut out = Poly::new();
    for (ma, ca) in a {
        for (mb, cb) in b {
            let mut m = ma.clone();
            m.extend_from_slice(mb);
            m.sort();
            add_into(&mut out, m, ca * cb);
        }
    }
    out.retain(|_, c| *c != 0.0);
    (out.len() <= MAX_TERMS).then_some(out)
}

fn expand(g: &Graph, id: Id, memo: &mut HashMap<Id, Option<Poly>>) -> Option<Poly> {
    if let Some(p) = memo.get(&id) {
        return p.clone();
    }
    let atom = || Some(Poly::from([(vec![id], 1.0)]));
    let out = match g.node(id) {
        Node::Const(_) => Some(Poly::from([(Vec::new(), g.as_const(id).unwrap_or(0.0))])),
        Node::Add(a, b) => {
            let (pa, pb) = (expand(g, a, memo), expand(g, b, memo));
            pa.zip(pb).and_then(|(mut pa, pb)| {
                for (m, c) in pb {
                    add_into(&mut pa, m, c);
                }
                pa.retain(|_, c| *c != 0.0);
                (pa.len() <= MAX_TERMS).then_some(pa)
            })
        }
        Node::Neg(a) => expand(g, a, memo).map(|p| p.into_iter().map(|(m, c)| (m, -c)).collect()),
        Node::Mul(a, b) => {
            let (pa, pb) = (expand(g, a, memo), expand(g, b, memo));
            pa.zip(pb).and_then(|(pa, pb)| product(&pa, &pb))
        }
        Node::Powi(a, n) if (1..=4).contains(&n) => {
            let pa = expand(g, a, memo);
            pa.and_then(|pa| {
                let mut acc = pa.clone();
                for _ in 1..n {
                    acc = product(&acc, &pa)?;
                }
                Some(acc)
            })
        }
        _ => atom(),
    };
    memo.insert(id, out.clone());
    out
}

/// Reduce modulo w² = 1 − i² − j² − k² for every unit quaternion (w, i, j, k) of `units`.
fn reduce(p: Poly, units: &[[Id; 4]]) -> Option<Poly> {
    let mut todo: Vec<(Monomial, f64)> = p.into_iter().collect();
    let mut out = Poly::new();
    while let Some((m, c)) = todo.pop() {
        let hit = units.iter().find_map(|u| {
            let first = m.iter().position(|&a| a == u[0])?;
            let second = m[first + 1..].iter().position(|&a| a == u[0])? + first + 1;
            Some((u, first, second))
        });
        match hit {
            None => add_into(&mut out, m, c),
            Some((u, first, second)) => {
                let mut rest = m.clone();
                rest.remove(second);
                rest.remove(first);
                todo.push((rest.clone(), c));
                for &v in &u[1..] {
                    let mut t = rest.clone();
                    t.extend([v, v]);
                    t.sort();
                    todo.push((t, -c));
                }
            }
        }
        if out.len() + todo.len() > MAX_TERMS * 4 {
            return None;
        }
    }
    out.retain(|_, c| *c != 0.0);
    Some(out)
}

/// The polynomial as a graph, factored Horner-wise: the factor in the most monomials (the last
/// one on ties, so a parameter before the state's components) is taken out of those,
/// a·(their quotient) + (the others), recursively; a monomial alone is its coefficient times its
/// factors in sorted order.
fn rebuild(g: &mut Graph, p: &Poly) -> Id {
    if p.len() <= 1 {
        let Some((m, &c)) = p.iter().next() else {
            return g.constant(0.0);
        };
        let mut term: Option<Id> = None;
        let mut k = 0;
        while k < m.len() {
            let n = m[k..].iter().take_while(|&&a| a == m[k]).count();
            let f = if n == 1 { m[k] } else { g.powi(m[k], n as i32) };
            term = Some(match term {
                None => f,
                Some(t) => g.mul(t, f),
            });
            k += n;
        }
        let coef = g.constant(c);
        return match term {
            None => coef,
            Some(t) => g.mul(coef, t),
        };
    }
    // The most frequent factor (counted once per monomial).
    let mut count: BTreeMap<Id, usize> = BTreeMap::new();
    for m in p.keys() {
        let mut last = None;
        for &a in m {
            if last != Some(a) {
                *count.entry(a).or_insert(0) += 1;
            }
            last = Some(a);
        }
    }
    let best = count
        .iter()
        .max_by(|x, y| x.1.cmp(y.1).then(x.0.cmp(y.0)))
        .map(|(&a, &n)| (a, n));
    let Some((a, n)) = best.filter(|&(_, n)| n >= 2) else {
        // No factor shared: the sum of the monomials.
        let mut acc = g.constant(0.0);
        for (m, &c) in p {
            let one = Poly::from([(m.clone(), c)]);
            let t = rebuild(g, &one);
            acc = g.add(acc, t);
        }
        return acc;
    };
    let _ = n;
    let (mut with, mut without) = (Poly::new(), Poly::new());
    for (m, &c) in p {
        match m.iter().position(|&x| x == a) {
            Some(k) => {
                let mut q = m.clone();
                q.remove(k);
                with.insert(q, c);
            }
            None => {
                without.insert(m.clone(), c);
            }
        }
    }
    let inner = rebuild(g, &with);
    let factored = g.mul(a, inner);
    if without.is_empty() {
        factored
    } else {
        let rest = rebuild(g, &without);
        g.add(factored, rest)
    }
}

/// The number of distinct nodes `id` is computed from.
fn size(g: &Graph, id: Id) -> usize {
    let mut seen = std::collections::HashSet::new();
    let mut todo = vec![id];
    while let Some(n) = todo.pop() {
        if seen.insert(n) {
            todo.extend(g.node(n).children());
        }
    }
    seen.len()
}

/// The entry in normal form, or unchanged where the expansion is too large or the normal form
/// is not smaller.
pub fn normalize(
    g: &mut Graph,
    id: Id,
    units: &[[Id; 4]],
    memo: &mut HashMap<Id, Option<Poly>>,
) -> Id {
    let Some(p) = expand(g, id, memo) else {
        return id;
    };
    let Some(p) = reduce(p, units) else {
        return id;
    };
    let out = rebuild(g, &p);
    if size(g, out) <= size(g, id) {
        out
    } else {
        id
    }
}
