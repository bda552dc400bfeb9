//! The symbolic Jacobians of a generated model, as data: what a student compares with a derivation
//! on paper, and what the book and the command-line program print.

use std::fmt;

/// One scalar expression, in readable infix and in LaTeX.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Expr {
    /// Readable infix, e.g. `-dt*cos(phi)`.
    pub infix: &'static str,
    /// LaTeX, e.g. `-\Delta t \cos\phi`.
    pub latex: &'static str,
}

/// A structurally nonzero entry of a Jacobian.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Entry {
    /// Row index.
    pub row: usize,
    /// Column index.
    pub col: usize,
    /// The simplified derivative.
    pub expr: Expr,
    /// True when the entry depends on no state, input or parameter (a number).
    pub constant: bool,
    /// True when the entry depends on no state or input (numbers and parameters only, e.g. `dt`).
    pub state_independent: bool,
}

/// A symbolic Jacobian: its name (`F`, `G`, `H`), size, row and column names and nonzero entries.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Jacobian {
    /// `F`, `G` or `H`.
    pub name: &'static str,
    /// What the derivative is taken of, e.g. `f(x, u)`.
    pub of: &'static str,
    /// What the derivative is taken with respect to: `x` or `u`.
    pub wrt: &'static str,
    /// Row names (the outputs).
    pub row_names: &'static [&'static str],
    /// Column names (the components of `wrt`).
    pub col_names: &'static [&'static str],
    /// The structurally nonzero entries, row-major.
    pub entries: &'static [Entry],
}

impl Jacobian {
    /// Number of rows.
    pub fn rows(&self) -> usize {
        self.row_names.len()
    }
    /// Number of columns.
    pub fn cols(&self) -> usize {
        self.col_names.len()
    }
    /// Number of structurally nonzero entries.
    pub fn nonzeros(&self) -> usize {
        self.entries.len()
    }
    /// The entry at (row, col), if structurally nonzero.
    pub fn get(&self, row: usize, col: usize) -> Option<&Entry> {
        self.entries.iter().find(|e| e.row == row && e.col == col)
    }
    /// The structural pattern, one line a row: `1` an entry equal to one, `c` another entry
    /// without state or input, `x` an entry depending on the state or input, `.` a structural zero.
    pub fn pattern(&self) -> String {
        let mut s = String::new();
        for r in 0..self.rows() {
            for c in 0..self.cols() {
                s.push(match self.get(r, c) {
                    None => '.',
                    Some(e) if e.expr.infix == "1" => '1',
                    Some(e) if e.state_independent => 'c',
                    Some(_) => 'x',
                });
            }
            s.push('\n');
        }
        s
    }
    /// The whole matrix as a LaTeX `bmatrix`.
    pub fn to_latex(&self) -> String {
        let mut s = String::from("\\begin{bmatrix}\n");
        for r in 0..self.rows() {
            let row: Vec<&str> = (0..self.cols())
                .map(|c| self.get(r, c).map_or("0", |e| e.expr.latex))
                .collect();
            s.push_str(&row.join(" & "));
            s.push_str(if r + 1 < self.rows() { " \\\\\n" } else { "\n" });
        }
        s.push_str("\\end{bmatrix}");
        s
    }
}

impl fmt::Display for Jacobian {
    /// A listing a person can review: size, pattern and every nonzero entry by name.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(
            f,
            "{} = ∂{}/∂{}: {}×{}, {} nonzeros",
            self.name,
            self.of,
            self.wrt,
            self.rows(),
            self.cols(),
            self.nonzeros()
        )?;
        for line in self.pattern().lines() {
            writeln!(f, "  {line}")?;
        }
        for e in self.entries {
            writeln!(
                f,
                "  ∂{}/∂{} = {}",
                self.row_names[e.row], self.col_names[e.col], e.expr.infix
            )?;
        }
        Ok(())
    }
}

/// Where the macro applied a rewrite rule.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Place {
    /// While building the function's value from its body: the value, and so every Jacobian
    /// derived from it.
    Value,
    /// While differentiating: one entry of a Jacobian.
    Entry {
        /// `F`, `G` or `H`.
        jacobian: &'static str,
        /// Row (the output).
        row: usize,
        /// Column (the component differentiated by).
        col: usize,
    },
}

impl fmt::Display for Place {
    /// `value` or `H[0,2]`.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Place::Value => f.write_str("value"),
            Place::Entry { jacobian, row, col } => write!(f, "{jacobian}[{row},{col}]"),
        }
    }
}

/// One application of a rewrite rule that changes a value at a finite point: there, the
/// generated code gives a number where the function as written (in f64) gives NaN — `x/x ⇒ 1`
/// at `x = 0`, `0/x ⇒ 0`, `(x*y)/x ⇒ y`. The macro lists every such application of a model
/// function in its symbolic form, with where it was made.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct RuleUse {
    /// The rule's name, e.g. `div_self`.
    pub rule: &'static str,
    /// The rewrite, e.g. `x/x ⇒ 1`.
    pub rewrite: &'static str,
    /// Where the values differ, e.g. `x = 0, ±∞ or NaN: NaN becomes 1`.
    pub changes: &'static str,
    /// The expression the rule rewrote, in infix, e.g. `(a - b)/(a - b)`.
    pub input: &'static str,
    /// Where it was applied.
    pub place: Place,
}

/// Whether a function is the process model or a measurement model.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kind {
    /// `#[process]`.
    Process,
    /// `#[measurement]`.
    Measurement,
}

/// A model function in symbolic form: its outputs and their Jacobians.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct SymbolicFunction {
    /// Name of the user's function.
    pub name: &'static str,
    /// Process or measurement.
    pub kind: Kind,
    /// Names of the runtime parameters, in order of the function's arguments.
    pub params: &'static [&'static str],
    /// Output names (flattened).
    pub outputs: &'static [&'static str],
    /// Output expressions, one per output.
    pub values: &'static [Expr],
    /// `[F, G]` for the process, `[H]` for a measurement.
    pub jacobians: &'static [Jacobian],
    /// Floating-point operations of the generated value-and-Jacobian function, after CSE.
    pub operations: usize,
    /// Every application of a rewrite rule that changes a value at a finite point, once per
    /// place (empty for most models).
    pub value_changing_rules: &'static [RuleUse],
    /// How often each rewrite rule was applied while the value and its Jacobians were built,
    /// by rule name, for the rules applied at least once (in the order of the macro's rule
    /// table).
    pub rules_applied: &'static [(&'static str, usize)],
}

impl SymbolicFunction {
    /// The Jacobian with this name (`"F"`, `"G"`, `"H"`).
    pub fn jacobian(&self, name: &str) -> Option<&Jacobian> {
        self.jacobians.iter().find(|j| j.name == name)
    }

    /// The applications of rewrite rules that change a value at a finite point
    /// ([`RuleUse`]), once per place.
    pub fn value_changing_rules(&self) -> &'static [RuleUse] {
        self.value_changing_rules
    }

    /// How often the rule named `rule` was applied (0 for a rule not applied, or unknown).
    pub fn rule_applied(&self, rule: &str) -> usize {
        self.rules_applied
            .iter()
            .find(|(name, _)| *name == rule)
            .map_or(0, |&(_, n)| n)
    }

    /// A place as a reader names it: `value`, or `H[0,2] = ∂r/∂b`.
    pub fn describe_place(&self, place: Place) -> String {
        match place {
            Place::Value => "the value".to_owned(),
            Place::Entry { jacobian, row, col } => match self.jacobian(jacobian) {
                Some(j) if row < j.rows() && col < j.cols() => {
                    format!("{place} = ∂{}/∂{}", j.row_names[row], j.col_names[col])
                }
                _ => place.to_string(),
            },
        }
    }
}

impl fmt::Display for SymbolicFunction {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let kind = match self.kind {
            Kind::Process => "process",
            Kind::Measurement => "measurement",
        };
        writeln!(
            f,
            "{kind} {}({}): {} floating-point operations for the value and its Jacobians, after CSE",
            self.name,
            self.params.join(", "),
            self.operations
        )?;
        let prime = if self.kind == Kind::Process { "'" } else { "" };
        for (name, v) in self.outputs.iter().zip(self.values) {
            writeln!(f, "  {name}{prime} = {}", v.infix)?;
        }
        for j in self.jacobians {
            write!(f, "{j}")?;
        }
        if !self.value_changing_rules.is_empty() {
            writeln!(
                f,
                "value-changing rewrites (the generated code gives a number where the function as written gives NaN):"
            )?;
            for u in self.value_changing_rules {
                writeln!(
                    f,
                    "  {} ({}) on {} in {} — differs at {}",
                    u.rule,
                    u.rewrite,
                    u.input,
                    self.describe_place(u.place),
                    u.changes
                )?;
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    static H: Jacobian = Jacobian {
        name: "H",
        of: "ratio(x)",
        wrt: "x",
        row_names: &["ratio"],
        col_names: &["a", "b", "c"],
        entries: &[Entry {
            row: 0,
            col: 2,
            expr: Expr {
                infix: "1",
                latex: "1",
            },
            constant: true,
            state_independent: true,
        }],
    };

    static RATIO: SymbolicFunction = SymbolicFunction {
        name: "ratio",
        kind: Kind::Measurement,
        params: &[],
        outputs: &["ratio"],
        values: &[Expr {
            infix: "1 + c",
            latex: "1 + c",
        }],
        jacobians: &[H],
        operations: 1,
        value_changing_rules: &[
            RuleUse {
                rule: "div_self",
                rewrite: "x/x ⇒ 1",
                changes: "x = 0, ±∞ or NaN: NaN becomes 1",
                input: "(a - b)/(a - b)",
                place: Place::Value,
            },
            RuleUse {
                rule: "div_zero",
                rewrite: "0/x ⇒ 0",
                changes: "x = 0 or NaN: NaN becomes 0",
                input: "0/a",
                place: Place::Entry {
                    jacobian: "H",
                    row: 0,
                    col: 1,
                },
            },
        ],
        rules_applied: &[("add_zero", 2), ("div_self", 1), ("div_zero", 1)],
    };

    #[test]
    fn places_are_named_by_jacobian_entry_and_component() {
        assert_eq!(Place::Value.to_string(), "value");
        let entry = RATIO.value_changing_rules()[1].place;
        assert_eq!(entry.to_string(), "H[0,1]");
        assert_eq!(RATIO.describe_place(entry), "H[0,1] = ∂ratio/∂b");
        assert_eq!(RATIO.describe_place(Place::Value), "the value");
        // A place outside the Jacobian is shown as it is.
        let outside = Place::Entry {
            jacobian: "H",
            row: 3,
            col: 0,
        };
        assert_eq!(RATIO.describe_place(outside), "H[3,0]");
    }

    #[test]
    fn the_listing_ends_with_every_value_changing_rewrite() {
        let text = RATIO.to_string();
        let tail = "value-changing rewrites (the generated code gives a number where the function as written gives NaN):\n  \
             div_self (x/x ⇒ 1) on (a - b)/(a - b) in the value — differs at x = 0, ±∞ or NaN: NaN becomes 1\n  \
             div_zero (0/x ⇒ 0) on 0/a in H[0,1] = ∂ratio/∂b — differs at x = 0 or NaN: NaN becomes 0\n";
        assert!(text.ends_with(tail), "{text}");
        assert_eq!(RATIO.rule_applied("div_self"), 1);
        assert_eq!(RATIO.rule_applied("mul_zero"), 0);
        // Without any, the listing has no such section.
        let none = SymbolicFunction {
            value_changing_rules: &[],
            ..RATIO
        };
        assert!(!none.to_string().contains("value-changing"), "{none}");
    }
}
