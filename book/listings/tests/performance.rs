//! The performance chapter's tables (book/src/performance.md), computed from the models'
//! `SYMBOLIC` data: how many floating-point operations each model function's value and
//! Jacobians cost when every formula is evaluated on its own, and after the macro's
//! common-subexpression elimination; and what the structure of F saves in F P Fᵀ.
//!
//! The "one by one" count re-reads the printed formulas (`SYMBOLIC`'s infix strings) into an
//! expression tree built with the macro's own conventions (a − b is a + (−b), −(c·x) folds into
//! (−c)·x, xⁿ costs n − 1 multiplications up to n = 4), and sums each formula's tree. The
//! "after CSE" count is `SYMBOLIC.operations`, the macro's count of the straight-line code it
//! emits. A third count hash-conses the re-read formulas of one function into one graph: an
//! independent CSE, which must land close to the macro's.
//!
//! Regenerate with `ESTIMATOR_BLESS=1 cargo test -p estimator-book --test performance`.

use std::collections::HashMap;
use std::fmt::Write as _;

use estimator_book::generated::check_or_bless;
use estimator_core::symbolic::{Jacobian, Kind, SymbolicFunction};

// ANCHOR: performance_models
/// Every model of the workspace, by the name the chapter gives it, with its `SYMBOLIC`.
fn models() -> Vec<(&'static str, &'static [&'static SymbolicFunction])> {
    use estimator_models as m;
    vec![
        ("crane (stationary)", m::crane::stationary::SYMBOLIC),
        (
            "crane (constant velocity)",
            m::crane::constant_velocity::SYMBOLIC,
        ),
        ("crane (accelerating)", m::crane::crane::SYMBOLIC),
        ("crane (four states)", m::crane::four_state::SYMBOLIC),
        ("car, compass", m::car::compass::SYMBOLIC),
        ("car, gyro", m::car::gyro::SYMBOLIC),
        ("car, both", m::car::both::SYMBOLIC),
        ("car, mounted", m::car::mounted::SYMBOLIC),
        ("GNSS pv", m::gnss::pseudorange::pv::SYMBOLIC),
        ("INS15 (Euler angles)", m::ins::ins15::SYMBOLIC),
        ("strapdown error state", m::strapdown::error_state::SYMBOLIC),
        ("lever arm error state", m::lever_arm::error_state::SYMBOLIC),
        (
            "tight error state",
            m::lever_arm::tight::error_state::SYMBOLIC,
        ),
        ("GNSS/INS constraints", m::gnss_ins::constraints::SYMBOLIC),
        ("AHRS attitude", m::ahrs::attitude::SYMBOLIC),
        ("cooperative vehicle", m::coop::vehicle::SYMBOLIC),
        ("cooperative pair", m::coop::pair::SYMBOLIC),
    ]
}
// ANCHOR_END: performance_models

/// A node of the re-read expression graph.
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
enum Node {
    /// A number, by its bits.
    Const(u64),
    /// A named symbol (a state, input or parameter component).
    Sym(String),
    Add(usize, usize),
    Mul(usize, usize),
    Div(usize, usize),
    Neg(usize),
    /// xⁿ for an integer n.
    Powi(usize, i32),
    /// A function call with its arguments (`sin`, `atan2`, `powf`, …).
    Call(String, Vec<usize>),
}

/// A hash-consed arena with the few simplifications the printer's flattening undoes.
#[derive(Default)]
struct Graph {
    nodes: Vec<Node>,
    index: HashMap<Node, usize>,
}

impl Graph {
    fn intern(&mut self, n: Node) -> usize {
        if let Some(&i) = self.index.get(&n) {
            return i;
        }
        self.nodes.push(n.clone());
        self.index.insert(n, self.nodes.len() - 1);
        self.nodes.len() - 1
    }

    fn constant(&mut self, v: f64) -> usize {
        self.intern(Node::Const(v.to_bits()))
    }

    fn as_const(&self, i: usize) -> Option<f64> {
        match self.nodes[i] {
            Node::Const(b) => Some(f64::from_bits(b)),
            _ => None,
        }
    }

    fn neg(&mut self, a: usize) -> usize {
        if let Some(v) = self.as_const(a) {
            return self.constant(-v);
        }
        match self.nodes[a].clone() {
            Node::Neg(x) => x,
            Node::Mul(c, x) if self.as_const(c).is_some() => {
                let c = self.constant(-self.as_const(c).unwrap_or(1.0));
                self.intern(Node::Mul(c, x))
            }
            _ => self.intern(Node::Neg(a)),
        }
    }

    fn binary(&mut self, op: char, a: usize, b: usize) -> usize {
        match op {
            '+' => self.intern(Node::Add(a.min(b), a.max(b))),
            '-' => {
                let nb = self.neg(b);
                self.intern(Node::Add(a.min(nb), a.max(nb)))
            }
            '*' => {
                // A constant factor first, so −(c·x) can fold.
                let (a, b) = if self.as_const(b).is_some() {
                    (b, a)
                } else {
                    (a, b)
                };
                if self.as_const(a).is_some() {
                    self.intern(Node::Mul(a, b))
                } else {
                    self.intern(Node::Mul(a.min(b), a.max(b)))
                }
            }
            '/' => self.intern(Node::Div(a, b)),
            _ => unreachable!("operator {op}"),
        }
    }

    /// The operations of one node alone, counted as the macro counts (`cse::operations`).
    fn own_cost(&self, i: usize) -> usize {
        match &self.nodes[i] {
            Node::Const(_) | Node::Sym(_) => 0,
            Node::Powi(_, n) if n.unsigned_abs() <= 4 => (n.unsigned_abs() - 1) as usize,
            _ => 1,
        }
    }

    fn children(&self, i: usize) -> Vec<usize> {
        match &self.nodes[i] {
            Node::Const(_) | Node::Sym(_) => vec![],
            Node::Add(a, b) | Node::Mul(a, b) | Node::Div(a, b) => vec![*a, *b],
            Node::Neg(a) | Node::Powi(a, _) => vec![*a],
            Node::Call(_, args) => args.clone(),
        }
    }

    /// The operations of the tree below `i`, a repeated subexpression counted every time.
    fn tree_cost(&self, i: usize, memo: &mut HashMap<usize, usize>) -> usize {
        if let Some(&c) = memo.get(&i) {
            return c;
        }
        let c = self.own_cost(i)
            + self
                .children(i)
                .into_iter()
                .map(|k| self.tree_cost(k, memo))
                .sum::<usize>();
        memo.insert(i, c);
        c
    }

    /// The operations of everything `roots` need, each distinct node once.
    fn dag_cost(&self, roots: &[usize]) -> usize {
        let mut seen = vec![false; self.nodes.len()];
        let mut stack = roots.to_vec();
        let mut cost = 0;
        while let Some(i) = stack.pop() {
            if std::mem::replace(&mut seen[i], true) {
                continue;
            }
            cost += self.own_cost(i);
            stack.extend(self.children(i));
        }
        cost
    }
}

/// A recursive-descent reader of the printer's infix (sums, products, quotients, `^n`,
/// `^(expr)`, calls, indexed names such as `stations[0,1]`).
struct Reader<'a> {
    s: &'a [u8],
    at: usize,
    g: &'a mut Graph,
}

impl Reader<'_> {
    fn peek(&mut self) -> Option<u8> {
        while self.s.get(self.at) == Some(&b' ') {
            self.at += 1;
        }
        self.s.get(self.at).copied()
    }

    fn eat(&mut self, c: u8) {
        assert_eq!(
            self.peek(),
            Some(c),
            "expected {:?} at {}",
            c as char,
            self.at
        );
        self.at += 1;
    }

    fn expr(&mut self) -> usize {
        let mut a = self.term();
        while let Some(op @ (b'+' | b'-')) = self.peek() {
            self.at += 1;
            let b = self.term();
            a = self.g.binary(op as char, a, b);
        }
        a
    }

    fn term(&mut self) -> usize {
        let mut a = self.unary();
        while let Some(op @ (b'*' | b'/')) = self.peek() {
            self.at += 1;
            let b = self.unary();
            a = self.g.binary(op as char, a, b);
        }
        a
    }

    fn unary(&mut self) -> usize {
        if self.peek() == Some(b'-') {
            self.at += 1;
            let a = self.unary();
            return self.g.neg(a);
        }
        self.power()
    }

    fn power(&mut self) -> usize {
        let base = self.atom();
        if self.peek() != Some(b'^') {
            return base;
        }
        self.at += 1;
        if self.peek() == Some(b'(') {
            self.at += 1;
            let e = self.expr();
            self.eat(b')');
            return self.g.intern(Node::Call("powf".into(), vec![base, e]));
        }
        let start = self.at;
        while self.s.get(self.at).is_some_and(u8::is_ascii_digit) {
            self.at += 1;
        }
        let n: i32 = std::str::from_utf8(&self.s[start..self.at])
            .unwrap()
            .parse()
            .expect("an integer exponent");
        self.g.intern(Node::Powi(base, n))
    }

    fn atom(&mut self) -> usize {
        match self.peek() {
            Some(b'(') => {
                self.at += 1;
                let e = self.expr();
                self.eat(b')');
                e
            }
            Some(c) if c.is_ascii_digit() => {
                let start = self.at;
                while let Some(&c) = self.s.get(self.at) {
                    let exp_sign = (c == b'-' || c == b'+')
                        && matches!(self.s.get(self.at - 1), Some(b'e' | b'E'));
                    if c.is_ascii_digit() || c == b'.' || c == b'e' || c == b'E' || exp_sign {
                        self.at += 1;
                    } else {
                        break;
                    }
                }
                let v: f64 = std::str::from_utf8(&self.s[start..self.at])
                    .unwrap()
                    .parse()
                    .expect("a number");
                self.g.constant(v)
            }
            Some(_) => {
                let start = self.at;
                let mut depth = 0;
                while let Some(&c) = self.s.get(self.at) {
                    let name = c.is_ascii_alphanumeric() || c == b'_' || c == b'.';
                    if c == b'[' {
                        depth += 1;
                    } else if c == b']' {
                        depth -= 1;
                    } else if !(name || depth > 0) {
                        break;
                    }
                    self.at += 1;
                }
                let name = std::str::from_utf8(&self.s[start..self.at])
                    .unwrap()
                    .to_string();
                assert!(!name.is_empty(), "a name at {}", self.at);
                if self.peek() == Some(b'(') {
                    self.at += 1;
                    let mut args = vec![self.expr()];
                    while self.peek() == Some(b',') {
                        self.at += 1;
                        args.push(self.expr());
                    }
                    self.eat(b')');
                    self.g.intern(Node::Call(name, args))
                } else {
                    self.g.intern(Node::Sym(name))
                }
            }
            None => panic!("unexpected end of formula"),
        }
    }
}

/// Reads one printed formula into `g`.
fn read(g: &mut Graph, infix: &str) -> usize {
    let mut r = Reader {
        s: infix.as_bytes(),
        at: 0,
        g,
    };
    let id = r.expr();
    assert_eq!(r.peek(), None, "trailing text in {infix:?}");
    id
}

/// The counts of one model function.
#[derive(Debug, Clone, Copy)]
struct Counts {
    /// Values and nonzero Jacobian entries.
    formulas: usize,
    /// Each formula's tree, summed.
    one_by_one: usize,
    /// The re-read formulas hash-consed into one graph.
    shared: usize,
    /// The macro's own count (`SYMBOLIC.operations`).
    macro_cse: usize,
}

// ANCHOR: performance_counts
/// The operation counts of `f`: every formula alone, and shared.
fn counts(f: &SymbolicFunction) -> Counts {
    let mut g = Graph::default();
    let formulas: Vec<&str> = f
        .values
        .iter()
        .map(|v| v.infix)
        .chain(
            f.jacobians
                .iter()
                .flat_map(|j| j.entries.iter().map(|e| e.expr.infix)),
        )
        .collect();
    let roots: Vec<usize> = formulas.iter().map(|s| read(&mut g, s)).collect();
    let mut memo = HashMap::new();
    Counts {
        formulas: formulas.len(),
        one_by_one: roots.iter().map(|&r| g.tree_cost(r, &mut memo)).sum(),
        shared: g.dag_cost(&roots),
        macro_cse: f.operations,
    }
}
// ANCHOR_END: performance_counts

/// A Jacobian's size, nonzeros and entries that are exactly one, as `rows×cols: nz nonzeros,
/// k ones`.
fn structure(j: &Jacobian) -> String {
    let ones = j
        .entries
        .iter()
        .filter(|e| e.constant && e.expr.infix == "1")
        .count();
    let plural = |n: usize, what: &str| format!("{n} {what}{}", if n == 1 { "" } else { "s" });
    format!(
        "{}×{}: {}, {}",
        j.rows(),
        j.cols(),
        plural(j.nonzeros(), "nonzero"),
        plural(ones, "one")
    )
}

/// The operation-count table, in Markdown.
fn operations_table() -> String {
    let mut s = String::from(
        "| model | function | formulas | one by one | after CSE | saved | re-read, shared | Jacobians |\n\
         |---|---|---:|---:|---:|---:|---:|---|\n",
    );
    for (model, functions) in models() {
        for f in functions {
            let c = counts(f);
            let saved = if c.one_by_one == 0 {
                "–".to_string()
            } else {
                format!(
                    "{:.0} %",
                    100.0 * (c.one_by_one - c.macro_cse) as f64 / c.one_by_one as f64
                )
            };
            let jac: Vec<String> = f
                .jacobians
                .iter()
                .map(|j| format!("{} {}", j.name, structure(j)))
                .collect();
            let _ = writeln!(
                s,
                "| {model} | `{}` ({}) | {} | {} | {} | {saved} | {} | {} |",
                f.name,
                match f.kind {
                    Kind::Process => "process",
                    Kind::Measurement => "measurement",
                },
                c.formulas,
                c.one_by_one,
                c.macro_cse,
                c.shared,
                jac.join("; ")
            );
        }
    }
    s
}

// ANCHOR: performance_fpft_count
/// Floating-point operations of F P Fᵀ: (dense, as the generated `propagate_covariance` does it).
///
/// The generated code computes row i of F P for every column (skipping F's zeros and not
/// multiplying by its ones), then only the upper triangle of (F P) Fᵀ, and mirrors it.
fn fpft(f: &Jacobian) -> (usize, usize) {
    let n = f.rows();
    let dense = 2 * n * n * (2 * n - 1);
    let mut generated = 0;
    for i in 0..n {
        let row: Vec<_> = f.entries.iter().filter(|e| e.row == i).collect();
        if row.is_empty() {
            continue;
        }
        let ones = row
            .iter()
            .filter(|e| e.constant && e.expr.infix == "1")
            .count();
        // Per entry: a multiplication for each coefficient other than one, and the additions.
        let per_entry = (row.len() - ones) + (row.len() - 1);
        generated += (n + i + 1) * per_entry;
    }
    (dense, generated)
}
// ANCHOR_END: performance_fpft_count

/// The F P Fᵀ table of the process models, in Markdown.
fn fpft_table() -> String {
    let mut s = String::from(
        "| model | n | F | dense F P Fᵀ | generated | dense / generated |\n\
         |---|---:|---|---:|---:|---:|\n",
    );
    for (model, functions) in models() {
        let Some(f) = functions.iter().find_map(|f| f.jacobian("F")) else {
            continue;
        };
        let (dense, generated) = fpft(f);
        let _ = writeln!(
            s,
            "| {model} | {} | {} | {dense} | {generated} | {} |",
            f.rows(),
            structure(f).split(": ").nth(1).unwrap_or_default(),
            if generated == 0 {
                "–".to_string()
            } else {
                format!("{:.1}", dense as f64 / generated as f64)
            }
        );
    }
    s
}

// ANCHOR: performance_budget
/// Σ over H's rows of (2 s − o − 1): the flops of one column of a structured product with H,
/// s a row's nonzeros and o its ones.
fn h_column_cost(h: &Jacobian) -> usize {
    (0..h.rows())
        .map(|i| {
            let row: Vec<_> = h.entries.iter().filter(|e| e.row == i).collect();
            let ones = row
                .iter()
                .filter(|e| e.constant && e.expr.infix == "1")
                .count();
            if row.is_empty() {
                0
            } else {
                2 * row.len() - ones - 1
            }
        })
        .sum()
}

/// The flops of one `Ekf::predict_with_q` on `process`, stage by stage.
fn predict_budget(process: &SymbolicFunction) -> Vec<(&'static str, usize)> {
    let f = process.jacobian("F").expect("a process has F");
    let n = f.rows();
    vec![
        (
            "x⁻ = f(x, u), F and G (the generated `transition`)",
            process.operations,
        ),
        ("F P Fᵀ (the generated `propagate_covariance`)", fpft(f).1),
        ("+ Q", n * n),
        ("symmetrise P⁻: (P + Pᵀ)/2", n * (n - 1)),
    ]
}

/// The flops of one `Ekf::update` (vector Joseph form) on `measurement`, stage by stage.
fn update_budget(measurement: &SymbolicFunction) -> Vec<(&'static str, usize)> {
    let h = measurement.jacobian("H").expect("a measurement has H");
    let (m, n) = (h.rows(), h.cols());
    let ch = h_column_cost(h);
    vec![
        (
            "h(x⁻) and H (the generated `observe`), ν = z − h",
            measurement.operations + m,
        ),
        ("P Hᵀ (the generated `mul_ht`)", n * ch),
        (
            "S = H (P Hᵀ) + R, symmetrised",
            m * ch + m * m + m * (m - 1),
        ),
        (
            "Cholesky of S (≈ m³/3), Kᵀ = S⁻¹ (H P) (2 m² n)",
            m * m * m / 3 + 2 * m * m * n,
        ),
        ("x⁺ = x⁻ + K ν", 2 * m * n),
        ("A P = P − K (H P)", 2 * m * n * n),
        ("(A P) Aᵀ = A P − ((A P) Hᵀ) Kᵀ", n * ch + 2 * m * n * n),
        (
            "+ K R Kᵀ",
            n * m * (2 * m - 1) + n * n * (2 * m - 1) + n * n,
        ),
        ("symmetrise P⁺, NIS", n * (n - 1) + 2 * m * m + 2 * m),
    ]
}
// ANCHOR_END: performance_budget

/// The INS15 step's budget, in Markdown.
fn budget_table() -> String {
    let ins = estimator_models::ins::ins15::SYMBOLIC;
    let mut s = String::from("| stage | flops |\n|---|---:|\n");
    for (name, stages) in [
        ("predict (`predict_with_q`)", predict_budget(ins[0])),
        (
            "update (`update`, GNSS through the lever arm)",
            update_budget(ins[1]),
        ),
    ] {
        let _ = writeln!(s, "| **{name}** | |");
        for (stage, flops) in &stages {
            let _ = writeln!(s, "| {stage} | {flops} |");
        }
        let total: usize = stages.iter().map(|(_, f)| f).sum();
        let _ = writeln!(s, "| total | **{total}** |");
    }
    s
}

/// The budget's stages against direct counts: the dense products by their textbook sizes, the
/// structured ones by H's structure (INS15's H: rows of 4, 4 and 3 nonzeros, one one each).
#[test]
fn budget() {
    let ins = estimator_models::ins::ins15::SYMBOLIC;
    let h = ins[1].jacobian("H").unwrap();
    assert_eq!(structure(h), "3×15: 11 nonzeros, 3 ones");
    assert_eq!(h_column_cost(h), (2 * 4 - 2) + (2 * 4 - 2) + (2 * 3 - 2));
    let u = update_budget(ins[1]);
    // A P = P − K (H P): a 15×3 by 3×15 product (15·15·(3 + 2) flops) and a subtraction.
    assert_eq!(u[5].1, 15 * 15 * 5 + 15 * 15);
    let p = predict_budget(ins[0]);
    assert_eq!(p[0].1, 194);
    assert_eq!(p[1].1, fpft(ins[0].jacobian("F").unwrap()).1);
    check_or_bless("performance-budget.md", &budget_table());
}

#[test]
fn cse_never_increases_the_count_and_the_table_is_the_symbolic_data() {
    for (model, functions) in models() {
        for f in functions {
            let c = counts(f);
            assert!(
                c.macro_cse <= c.one_by_one,
                "{model} {}: {} after CSE > {} one by one",
                f.name,
                c.macro_cse,
                c.one_by_one
            );
            // An independent CSE of the same formulas lands near the macro's count: the macro
            // shares at least as much as a hash-consing of its printed output, give or take
            // the printer's flattening (a tenth, and a few operations on the smallest).
            assert!(
                c.macro_cse <= c.shared + c.shared / 10 + 4,
                "{model} {}: macro {} vs re-read {}",
                f.name,
                c.macro_cse,
                c.shared
            );
            assert!(c.shared <= c.one_by_one);
        }
    }
    let table = operations_table();
    // The after-CSE column is SYMBOLIC.operations, as `explain` and the snapshots print it.
    let ins = estimator_models::ins::ins15::SYMBOLIC;
    assert_eq!(
        ins[0].operations, 194,
        "tests/tests/all/snapshots/all__snapshots__ins15.snap"
    );
    assert!(table.contains(&format!(
        "| INS15 (Euler angles) | `step` (process) | {} | {} | 194 |",
        ins[0].values.len() + ins[0].jacobians.iter().map(|j| j.nonzeros()).sum::<usize>(),
        counts(ins[0]).one_by_one
    )));
    check_or_bless("performance-operations.md", &table);
}

/// The crane's step worked by hand: d + v·dt (2), v + dt·(f − b) (4: the IR's a − b is
/// a + (−b)), F's −dt (1), the rest symbols and ones; nothing to share.
#[test]
fn the_crane_step_counted_by_hand() {
    let c = counts(estimator_models::crane::crane::SYMBOLIC[0]);
    assert_eq!((c.one_by_one, c.macro_cse, c.shared), (7, 7, 7));
    assert_eq!(c.formulas, 3 + 5 + 1);
}

/// Dense F P Fᵀ is 2n²(2n − 1); the INS15's F has the DESIGN-NOTES structure (46 nonzeros, 14
/// of them ones), and the generated product is several times cheaper than dense.
#[test]
fn fpft_counts() {
    let f = estimator_models::ins::ins15::SYMBOLIC[0]
        .jacobian("F")
        .unwrap();
    assert_eq!(f.nonzeros(), 46);
    assert_eq!(structure(f), "15×15: 46 nonzeros, 14 ones");
    let (dense, generated) = fpft(f);
    assert_eq!(dense, 13_050);
    // Exercise 1: dense, but only the upper triangle of the second product.
    let (n, dot) = (15, 2 * 15 - 1);
    assert_eq!(n * n * dot + n * (n + 1) / 2 * dot, 10_005);
    assert!(generated * 4 < dense, "{generated}");
    // A direct count on a small case: F = [[1, dt], [0, 1]] (crane, constant velocity).
    // Row 0: two entries, one a one → 1 mult + 1 add per entry, (2 + 1) entries: 6;
    // row 1: one entry, a one → 0 per entry. Total 6.
    let cv = estimator_models::crane::constant_velocity::SYMBOLIC[0]
        .jacobian("F")
        .unwrap();
    assert_eq!(fpft(cv), (2 * 4 * 3, 6));
    check_or_bless("performance-fpft.md", &fpft_table());
}

/// Exercise: the saving of CSE on the INS15 step, from the table's two columns.
#[test]
fn exercise_ins15_saving() {
    let c = counts(estimator_models::ins::ins15::SYMBOLIC[0]);
    let saved = 1.0 - c.macro_cse as f64 / c.one_by_one as f64;
    assert!(saved > 0.5, "{c:?}");
    println!("INS15 step: {c:?}, saved {:.1} %", 100.0 * saved);
}

/// Exercise 4: the short form P⁺ = P − K (H P) on the upper triangle against the three
/// products of the Joseph form in the INS15's update budget.
#[test]
fn exercise_joseph_against_short_form() {
    let (n, m) = (15, 3);
    let short = n * (n + 1) / 2 * (2 * m - 1 + 1);
    assert_eq!(short, 720);
    let u = update_budget(estimator_models::ins::ins15::SYMBOLIC[1]);
    let joseph: usize = u[5].1 + u[6].1 + u[7].1;
    assert_eq!(joseph, 1350 + 1590 + 1575);
    let ratio = joseph as f64 / short as f64;
    assert!((6.0..7.0).contains(&ratio), "{ratio}");
}

/// Exercise 5: the dense hand-written update (tests/src/hand_ins.rs) counted the same way as
/// the generated one, without the evaluation of h and H, which both do their own way.
#[test]
fn exercise_hand_written_update() {
    let (n, m) = (15, 3);
    let dot = |len: usize| 2 * len - 1;
    let hand = n * m * dot(n) // P Hᵀ, dense
        + m * m * dot(n) + m * m // S = H (P Hᵀ) + R
        + m * m * m / 3 + 2 * m * m * n // Cholesky, Kᵀ
        + 2 * m * n // x + K ν
        + n * n * dot(m) + n * n // K H, I − K H
        + 2 * n * n * dot(n) // (I − KH) P (I − KH)ᵀ
        + n * m * dot(m) + n * n * dot(m) + n * n // + K R Kᵀ
        + 2 * n * n; // (P + Pᵀ) / 2
    let u = update_budget(estimator_models::ins::ins15::SYMBOLIC[1]);
    let generated: usize = u.iter().skip(1).map(|s| s.1).sum();
    let ratio = hand as f64 / generated as f64;
    println!("hand-written update {hand} flops, generated {generated} (without h, H): {ratio:.2}");
    assert_eq!(hand, 18_369);
    assert!((3.0..4.0).contains(&ratio), "{ratio}");
}
