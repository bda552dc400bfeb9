//! The hash-consed expression arena.
//!
//! Every node is interned once: building the same expression twice returns the same [`Id`], so
//! identical subexpressions of a value and of its Jacobians are shared by construction. Children are
//! always created before their parents, so the arena order is a topological order.
//!
//! Nodes are built only through the smart constructors of [`Graph`], which apply the local rewrite
//! rules of [`crate::passes::simplify`] before interning; the graph counts the applications of
//! each rule ([`rule::Rule`]) and keeps those of the rules that can change a value at a finite
//! point ([`Graph::singular_rewrites`]).

pub mod print;
pub mod rule;

use std::collections::HashMap;

use rule::{Exactness, Rule};

/// Index of a node in a [`Graph`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct Id(pub u32);

impl Id {
    /// Position in the arena.
    pub fn index(self) -> usize {
        self.0 as usize
    }
}

/// Unary functions.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Fun {
    Sin,
    Cos,
    Tan,
    Asin,
    Acos,
    Atan,
    Sinh,
    Cosh,
    Tanh,
    Exp,
    Ln,
    Log10,
    Sqrt,
    Cbrt,
    Abs,
    Signum,
    /// cos(√t/2): the scalar part of a rotation's exponential map at t = |v|².
    HalfCos,
    /// sin(√t/2)/√t (½ at t = 0): the factor of v in the exponential map's vector part.
    HalfSinc,
    /// The derivative of [`Fun::HalfSinc`] in t (−1/48 at t = 0).
    HalfSincD,
    /// The derivative of [`Fun::HalfSincD`] in t.
    HalfSincDD,
}

impl Fun {
    /// The f64 method name.
    pub fn name(self) -> &'static str {
        match self {
            Fun::Sin => "sin",
            Fun::Cos => "cos",
            Fun::Tan => "tan",
            Fun::Asin => "asin",
            Fun::Acos => "acos",
            Fun::Atan => "atan",
            Fun::Sinh => "sinh",
            Fun::Cosh => "cosh",
            Fun::Tanh => "tanh",
            Fun::Exp => "exp",
            Fun::Ln => "ln",
            Fun::Log10 => "log10",
            Fun::Sqrt => "sqrt",
            Fun::Cbrt => "cbrt",
            Fun::Abs => "abs",
            Fun::Signum => "signum",
            Fun::HalfCos => "half_cos",
            Fun::HalfSinc => "half_sinc",
            Fun::HalfSincD => "half_sinc_derivative",
            Fun::HalfSincDD => "half_sinc_second_derivative",
        }
    }

    /// Evaluate on a number (used for constant folding and tests).
    pub fn apply(self, x: f64) -> f64 {
        match self {
            Fun::Sin => x.sin(),
            Fun::Cos => x.cos(),
            Fun::Tan => x.tan(),
            Fun::Asin => x.asin(),
            Fun::Acos => x.acos(),
            Fun::Atan => x.atan(),
            Fun::Sinh => x.sinh(),
            Fun::Cosh => x.cosh(),
            Fun::Tanh => x.tanh(),
            Fun::Exp => x.exp(),
            Fun::Ln => x.ln(),
            Fun::Log10 => x.log10(),
            Fun::Sqrt => x.sqrt(),
            Fun::Cbrt => x.cbrt(),
            Fun::Abs => x.abs(),
            Fun::Signum => x.signum(),
            Fun::HalfCos => (0.5 * x.sqrt()).cos(),
            Fun::HalfSinc => half_sinc(x),
            Fun::HalfSincD => half_sinc_derivative(x),
            Fun::HalfSincDD => half_sinc_second_derivative(x),
        }
    }

    /// Whether generated code calls the runtime's `rotation` module for it (an f64 method
    /// otherwise).
    pub fn is_rotation(self) -> bool {
        matches!(
            self,
            Fun::HalfCos | Fun::HalfSinc | Fun::HalfSincD | Fun::HalfSincDD
        )
    }
}

// The half-angle functions of a rotation's exponential map, as `estimator_core::rotation`
// evaluates them (the generated code calls those; these fold constants alike).
const SERIES_BELOW: f64 = 0.02;

fn half_sinc(t: f64) -> f64 {
    if t < SERIES_BELOW {
        0.5 + t * (-1.0 / 48.0 + t * (1.0 / 3840.0 - t / 645_120.0))
    } else {
        let x = t.sqrt();
        (0.5 * x).sin() / x
    }
}

fn half_sinc_derivative(t: f64) -> f64 {
    if t < SERIES_BELOW {
        -1.0 / 48.0 + t * (2.0 / 3840.0 + t * (-3.0 / 645_120.0 + t * 4.0 / 185_794_560.0))
    } else {
        (0.25 * (0.5 * t.sqrt()).cos() - 0.5 * half_sinc(t)) / t
    }
}

fn half_sinc_second_derivative(t: f64) -> f64 {
    if t < SERIES_BELOW {
        2.0 / 3840.0 + t * (-6.0 / 645_120.0 + t * 12.0 / 185_794_560.0)
    } else {
        -(half_sinc(t) / 16.0 + 1.5 * half_sinc_derivative(t)) / t
    }
}

/// Binary functions that are not arithmetic.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Fun2 {
    /// `y.atan2(x)`: the first operand is y.
    Atan2,
    /// `a.hypot(b)`.
    Hypot,
    /// `a.powf(b)`.
    Powf,
}

impl Fun2 {
    /// The f64 method name.
    pub fn name(self) -> &'static str {
        match self {
            Fun2::Atan2 => "atan2",
            Fun2::Hypot => "hypot",
            Fun2::Powf => "powf",
        }
    }

    /// Evaluate on numbers.
    pub fn apply(self, a: f64, b: f64) -> f64 {
        match self {
            Fun2::Atan2 => a.atan2(b),
            Fun2::Hypot => a.hypot(b),
            Fun2::Powf => a.powf(b),
        }
    }
}

/// One node. Commutative operands are stored in canonical order (smaller id first).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Node {
    /// A number, stored by its bits (never NaN: folding that would give NaN is not done).
    Const(u64),
    /// An input symbol: a state, input or parameter component.
    Sym(u32),
    /// a + b.
    Add(Id, Id),
    /// a · b.
    Mul(Id, Id),
    /// −a.
    Neg(Id),
    /// a / b.
    Div(Id, Id),
    /// aⁿ for an integer n ∉ {0, 1}.
    Powi(Id, i32),
    /// A unary function.
    Fun(Fun, Id),
    /// A binary function.
    Fun2(Fun2, Id, Id),
}

impl Node {
    /// The children of this node.
    pub fn children(&self) -> impl Iterator<Item = Id> {
        let (a, b) = match *self {
            Node::Const(_) | Node::Sym(_) => (None, None),
            Node::Neg(a) | Node::Powi(a, _) | Node::Fun(_, a) => (Some(a), None),
            Node::Add(a, b) | Node::Mul(a, b) | Node::Div(a, b) | Node::Fun2(_, a, b) => {
                (Some(a), Some(b))
            }
        };
        a.into_iter().chain(b)
    }
}

/// One application of a rule that can change a value at a finite point
/// ([`Exactness::Singular`]): the rule and the operands of the quotient it rewrote (that quotient
/// is never interned: `num/den` stands for what the user's arithmetic computes).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Rewrite {
    /// The rule.
    pub rule: Rule,
    /// The numerator of the quotient it rewrote.
    pub num: Id,
    /// Its denominator.
    pub den: Id,
}

/// The arena.
#[derive(Debug, Default, Clone)]
pub struct Graph {
    nodes: Vec<Node>,
    interned: HashMap<Node, Id>,
    /// Applications of each rule, by [`Rule::index`].
    applied: Vec<usize>,
    /// The applications of the rules that can change a value at a finite point, in order.
    singular: Vec<Rewrite>,
}

impl Graph {
    /// An empty graph.
    pub fn new() -> Self {
        Self::default()
    }

    /// Number of nodes.
    pub fn len(&self) -> usize {
        self.nodes.len()
    }

    /// The node behind an id.
    pub fn node(&self, id: Id) -> Node {
        self.nodes[id.index()]
    }

    /// All nodes in arena (topological) order.
    pub fn nodes(&self) -> &[Node] {
        &self.nodes
    }

    // ANCHOR: performance_intern
    /// Intern a node exactly as given (no rewriting). Use the smart constructors instead.
    pub(crate) fn intern(&mut self, node: Node) -> Id {
        if let Some(&id) = self.interned.get(&node) {
            return id;
        }
        let id =
            Id(u32::try_from(self.nodes.len()).expect("expression graph over 4 billion nodes"));
        self.nodes.push(node);
        self.interned.insert(node, id);
        id
    }
    // ANCHOR_END: performance_intern

    /// Count an application of `rule` at a rewrite site.
    pub(crate) fn record(&mut self, rule: Rule) {
        debug_assert!(
            rule.exactness() != Exactness::Singular,
            "{rule:?} is recorded with its operands"
        );
        self.count(rule);
    }

    /// Count an application of a rule that rewrites the quotient `num/den`; one that can change
    /// a value at a finite point is also kept, with the quotient's operands.
    pub(crate) fn record_quotient(&mut self, rule: Rule, num: Id, den: Id) {
        self.count(rule);
        if rule.exactness() == Exactness::Singular {
            self.singular.push(Rewrite { rule, num, den });
        }
    }

    fn count(&mut self, rule: Rule) {
        if self.applied.len() <= rule.index() {
            self.applied.resize(Rule::ALL.len(), 0);
        }
        self.applied[rule.index()] += 1;
    }

    /// How often `rule` was applied while the graph was built.
    pub fn applied(&self, rule: Rule) -> usize {
        self.applied.get(rule.index()).copied().unwrap_or(0)
    }

    /// The applications of rules that can change a value at a finite point, in the order they
    /// were made.
    pub fn singular_rewrites(&self) -> &[Rewrite] {
        &self.singular
    }

    /// The number `value`.
    pub fn constant(&mut self, value: f64) -> Id {
        // Normalise −0 to 0 so that both intern as one node.
        let value = if value == 0.0 { 0.0 } else { value };
        self.intern(Node::Const(value.to_bits()))
    }

    /// Symbol number `index`.
    pub fn sym(&mut self, index: u32) -> Id {
        self.intern(Node::Sym(index))
    }

    /// The value of a constant node.
    pub fn as_const(&self, id: Id) -> Option<f64> {
        match self.node(id) {
            Node::Const(bits) => Some(f64::from_bits(bits)),
            _ => None,
        }
    }

    /// Whether the node is the number `value`.
    pub fn is_const(&self, id: Id, value: f64) -> bool {
        self.as_const(id) == Some(value)
    }

    /// Evaluate a node with the given symbol values (for tests and checks).
    #[cfg(test)]
    pub fn eval(&self, id: Id, syms: &[f64]) -> f64 {
        let mut memo: HashMap<Id, f64> = HashMap::new();
        self.eval_memo(id, syms, &mut memo)
    }

    #[cfg(test)]
    fn eval_memo(&self, id: Id, syms: &[f64], memo: &mut HashMap<Id, f64>) -> f64 {
        if let Some(&v) = memo.get(&id) {
            return v;
        }
        let v = match self.node(id) {
            Node::Const(bits) => f64::from_bits(bits),
            Node::Sym(i) => syms[i as usize],
            Node::Add(a, b) => self.eval_memo(a, syms, memo) + self.eval_memo(b, syms, memo),
            Node::Mul(a, b) => self.eval_memo(a, syms, memo) * self.eval_memo(b, syms, memo),
            Node::Div(a, b) => self.eval_memo(a, syms, memo) / self.eval_memo(b, syms, memo),
            Node::Neg(a) => -self.eval_memo(a, syms, memo),
            Node::Powi(a, n) => self.eval_memo(a, syms, memo).powi(n),
            Node::Fun(f, a) => f.apply(self.eval_memo(a, syms, memo)),
            Node::Fun2(f, a, b) => {
                f.apply(self.eval_memo(a, syms, memo), self.eval_memo(b, syms, memo))
            }
        };
        memo.insert(id, v);
        v
    }

    /// For every node, whether it depends on each symbol: the set of symbols, as sorted vectors.
    /// Computed in one forward sweep over the arena.
    pub fn dependencies(&self) -> Vec<Vec<u32>> {
        let mut deps: Vec<Vec<u32>> = Vec::with_capacity(self.nodes.len());
        for node in &self.nodes {
            let mut d: Vec<u32> = match *node {
                Node::Sym(i) => vec![i],
                _ => Vec::new(),
            };
            for c in node.children() {
                d.extend_from_slice(&deps[c.index()]);
            }
            d.sort_unstable();
            d.dedup();
            deps.push(d);
        }
        deps
    }

    /// Check the arena's invariants: children precede parents, interning is a bijection,
    /// commutative operands are ordered, no rewrite-rule input survives. Returns the first
    /// violation found. Run after every pass in tests and debug builds.
    pub fn verify(&self) -> Result<(), String> {
        if self.interned.len() != self.nodes.len() {
            return Err(format!(
                "{} nodes but {} interned",
                self.nodes.len(),
                self.interned.len()
            ));
        }
        for (i, node) in self.nodes.iter().enumerate() {
            if self.interned.get(node) != Some(&Id(i as u32)) {
                return Err(format!("node {i} is not interned at its own id"));
            }
            for c in node.children() {
                if c.index() >= i {
                    return Err(format!("node {i} has a child {} after it", c.0));
                }
            }
            match *node {
                Node::Const(bits) if f64::from_bits(bits).is_nan() => {
                    return Err(format!("node {i} is a NaN constant"));
                }
                Node::Add(a, b) if a > b => {
                    return Err(format!("node {i}: commutative operands out of order"));
                }
                Node::Mul(a, b) if a > b && self.as_const(a).is_none() => {
                    return Err(format!("node {i}: commutative operands out of order"));
                }
                Node::Add(a, b) if self.is_const(a, 0.0) || self.is_const(b, 0.0) => {
                    return Err(format!("node {i}: x + 0 survived"));
                }
                Node::Mul(a, b)
                    if [a, b]
                        .iter()
                        .any(|&x| self.is_const(x, 0.0) || self.is_const(x, 1.0)) =>
                {
                    return Err(format!("node {i}: x*0 or x*1 survived"));
                }
                Node::Neg(a) if matches!(self.node(a), Node::Neg(_) | Node::Const(_)) => {
                    return Err(format!("node {i}: --x or -c survived"));
                }
                Node::Powi(_, n) if n == 0 || n == 1 => {
                    return Err(format!("node {i}: x^{n} survived"));
                }
                _ => {}
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn identical_expressions_share_one_id() {
        let mut g = Graph::new();
        let x = g.sym(0);
        let y = g.sym(1);
        let a = g.mul(x, y);
        let b = g.mul(y, x);
        assert_eq!(a, b);
        let s1 = g.fun(Fun::Sin, a);
        let s2 = g.fun(Fun::Sin, b);
        assert_eq!(s1, s2);
        g.verify().unwrap();
    }

    #[test]
    fn children_precede_parents() {
        let mut g = Graph::new();
        let x = g.sym(0);
        let c = g.constant(2.0);
        let e = g.mul(c, x);
        let e = g.fun(Fun::Cos, e);
        assert!(e.index() == g.len() - 1);
        g.verify().unwrap();
    }

    #[test]
    fn evaluates() {
        let mut g = Graph::new();
        let x = g.sym(0);
        let y = g.sym(1);
        let s = g.fun2(Fun2::Atan2, y, x);
        let h = g.fun2(Fun2::Hypot, x, y);
        let e = g.add(s, h);
        let v = g.eval(e, &[3.0, 4.0]);
        assert!((v - (4.0f64.atan2(3.0) + 5.0)).abs() < 1e-15);
    }

    #[test]
    fn dependencies_are_transitive() {
        let mut g = Graph::new();
        let x = g.sym(0);
        let y = g.sym(3);
        let e = g.mul(x, y);
        let e = g.fun(Fun::Exp, e);
        let deps = g.dependencies();
        assert_eq!(deps[e.index()], vec![0, 3]);
    }
}
