//! The rewrite rules as data: each rule's name, its `input ⇒ output` form and whether it can
//! change a value. The rules themselves are the smart constructors of [`super::Graph`] in
//! [`crate::passes::simplify`], whose documentation table is checked against [`Rule::ALL`].
//!
//! A rewrite replaces an expression of the user's function (or of a derivative built from it) by
//! another before the node is interned. Compared with what the user's own f64 code computes, a
//! rule is one of three kinds ([`Exactness`]):
//!
//! - **exact**: the output evaluates to the same f64 as the input for every input, finite,
//!   infinite or NaN — apart from rounding in the last places and the sign of a zero result;
//! - **value-changing at the edges of the f64 range** ([`Exactness::Range`]): the same, except
//!   where an operand is ±∞ or NaN, or an intermediate of one side overflows or underflows while
//!   the other's does not (`0*x ⇒ 0` gives 0 where `0*∞` is NaN; `c1*x + c2*x ⇒ (c1+c2)*x`
//!   is finite where `c1*x` overflows);
//! - **value-changing at finite points** ([`Exactness::Singular`]): there are ordinary finite
//!   inputs where the input is `0/0` (NaN) and the output is a number (`x/x ⇒ 1` at `x = 0`).
//!   Every application of such a rule is recorded with the place it was applied
//!   ([`super::Graph::singular_rewrites`]); the generated model lists them in its symbolic form.

/// How far a rule can change a value, compared with the user's f64 arithmetic.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Exactness {
    /// The same value for every input, finite or not (up to last-place rounding and the sign of
    /// a zero result).
    Exact,
    /// Differs only where an operand is ±∞ or NaN, or an intermediate overflows or underflows.
    Range,
    /// Differs at finite inputs: gives a number where the input is `0/0`.
    Singular,
}

#[cfg(test)]
impl Exactness {
    /// The word the rule table uses.
    pub fn word(self) -> &'static str {
        match self {
            Exactness::Exact => "exact",
            Exactness::Range => "value-changing at ±∞, NaN, overflow",
            Exactness::Singular => "value-changing at finite points",
        }
    }
}

/// A rewrite rule of the smart constructors.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Rule {
    /// Constant folding.
    Fold,
    /// `x + 0 ⇒ x`.
    AddZero,
    /// `x + -x ⇒ 0`, `c*x + -c*x ⇒ 0`.
    AddInverse,
    /// `-a + -b ⇒ -(a + b)`.
    AddNegations,
    /// `x + x ⇒ 2*x`.
    AddSame,
    /// `c1*x + c2*x ⇒ (c1+c2)*x`.
    CollectTerms,
    /// `--x ⇒ x`.
    NegNeg,
    /// `-(c*x) ⇒ (-c)*x`.
    NegScaled,
    /// `0*x ⇒ 0`.
    MulZero,
    /// `1*x ⇒ x`.
    MulOne,
    /// `-1*x ⇒ -x`.
    MulMinusOne,
    /// `(-a)*b ⇒ -(a*b)`.
    MulPullNegation,
    /// `c1*(c2*x) ⇒ (c1c2)*x`, `(c*x)*y ⇒ c*(x*y)`.
    MulMergeConstants,
    /// `a*(b/c) ⇒ (a*b)/c`.
    MulIntoFraction,
    /// `x*x ⇒ x^2`, `x^m*x^n ⇒ x^(m+n)`.
    CollectPowers,
    /// `x/1 ⇒ x`.
    DivOne,
    /// `x/-1 ⇒ -x`.
    DivMinusOne,
    /// `0/x ⇒ 0`.
    DivZero,
    /// `x/x ⇒ 1`.
    DivSelf,
    /// `(-a)/b ⇒ -(a/b)`, `a/(-b) ⇒ -(a/b)`.
    DivPullNegation,
    /// `(c1*x)/c2 ⇒ (c1/c2)*x`.
    DivScaledByConstant,
    /// `(c1*x)/(c2*y) ⇒ (c1/c2)*(x/y)`.
    DivCoefficients,
    /// `(a/b)/c ⇒ a/(b*c)`, `a/(b/c) ⇒ (a*c)/b`.
    DivNested,
    /// `(x*y)/x ⇒ y`, `x^n/x ⇒ x^(n-1)`.
    DivCancel,
    /// `x^0 ⇒ 1`, `x^1 ⇒ x`, `x^-n ⇒ 1/x^n`.
    PowiTrivial,
    /// `(x^m)^n ⇒ x^(mn)`.
    PowiNested,
    /// `(-x)^n ⇒ x^n` or `-(x^n)`.
    PowiNeg,
    /// `x.powf(n) ⇒ x^n` for an integer n.
    PowfInteger,
    /// `sin(-x) ⇒ -sin(x)`, `cos(-x) ⇒ cos(x)`, ….
    FunParity,
    /// `abs(abs(x)) ⇒ abs(x)`.
    AbsAbs,
}

impl Rule {
    /// Every rule, in the order of the documentation table.
    pub const ALL: [Rule; 30] = [
        Rule::Fold,
        Rule::AddZero,
        Rule::AddInverse,
        Rule::AddNegations,
        Rule::AddSame,
        Rule::CollectTerms,
        Rule::NegNeg,
        Rule::NegScaled,
        Rule::MulZero,
        Rule::MulOne,
        Rule::MulMinusOne,
        Rule::MulPullNegation,
        Rule::MulMergeConstants,
        Rule::MulIntoFraction,
        Rule::CollectPowers,
        Rule::DivOne,
        Rule::DivMinusOne,
        Rule::DivZero,
        Rule::DivSelf,
        Rule::DivPullNegation,
        Rule::DivScaledByConstant,
        Rule::DivCoefficients,
        Rule::DivNested,
        Rule::DivCancel,
        Rule::PowiTrivial,
        Rule::PowiNested,
        Rule::PowiNeg,
        Rule::PowfInteger,
        Rule::FunParity,
        Rule::AbsAbs,
    ];

    /// Position in [`Rule::ALL`].
    pub fn index(self) -> usize {
        self as usize
    }

    /// The rule's name, as the table and the generated symbolic form give it.
    pub fn name(self) -> &'static str {
        self.spec().0
    }

    /// The rewrite, `input ⇒ output`.
    pub fn rewrite(self) -> &'static str {
        self.spec().1
    }

    /// Whether and where the rule can change a value.
    pub fn exactness(self) -> Exactness {
        self.spec().2
    }

    /// Whether the rule never changes a value.
    #[cfg(test)]
    pub fn is_exact(self) -> bool {
        self.exactness() == Exactness::Exact
    }

    /// Where the output's value differs from the input's (empty for an exact rule).
    pub fn changes(self) -> &'static str {
        self.spec().3
    }

    fn spec(self) -> (&'static str, &'static str, Exactness, &'static str) {
        use Exactness::{Exact, Range, Singular};
        match self {
            Rule::Fold => ("fold", "`c1 ∘ c2` ⇒ `c` (when finite)", Exact, ""),
            Rule::AddZero => ("add_zero", "`x + 0` ⇒ `x`", Exact, ""),
            Rule::AddInverse => (
                "add_inverse",
                "`x + -x` ⇒ `0`, `c*x + -c*x` ⇒ `0`",
                Range,
                "x = ±∞ or NaN: NaN becomes 0",
            ),
            Rule::AddNegations => ("add_negations", "`-a + -b` ⇒ `-(a + b)`", Exact, ""),
            Rule::AddSame => ("add_same", "`x + x` ⇒ `2*x`", Exact, ""),
            Rule::CollectTerms => (
                "collect_terms",
                "`c1*x + c2*x` ⇒ `(c1+c2)*x`",
                Range,
                "c1*x or c2*x overflows, or x = ±∞: ∞ or NaN becomes a number or ±∞",
            ),
            Rule::NegNeg => ("neg_neg", "`--x` ⇒ `x`", Exact, ""),
            Rule::NegScaled => ("neg_scaled", "`-(c*x)` ⇒ `(-c)*x`", Exact, ""),
            Rule::MulZero => (
                "mul_zero",
                "`0*x` ⇒ `0`",
                Range,
                "x = ±∞ or NaN: NaN becomes 0",
            ),
            Rule::MulOne => ("mul_one", "`1*x` ⇒ `x`", Exact, ""),
            Rule::MulMinusOne => ("mul_minus_one", "`-1*x` ⇒ `-x`", Exact, ""),
            Rule::MulPullNegation => ("mul_pull_negation", "`(-a)*b` ⇒ `-(a*b)`", Exact, ""),
            Rule::MulMergeConstants => (
                "mul_merge_constants",
                "`c1*(c2*x)` ⇒ `(c1c2)*x`, `(c*x)*y` ⇒ `c*(x*y)`",
                Range,
                "one grouping overflows or underflows and the other does not",
            ),
            Rule::MulIntoFraction => (
                "mul_into_fraction",
                "`a*(b/c)` ⇒ `(a*b)/c`",
                Range,
                "b/c or a*b overflows or underflows and the other does not",
            ),
            Rule::CollectPowers => (
                "collect_powers",
                "`x*x` ⇒ `x^2`, `x^m*x^n` ⇒ `x^(m+n)`",
                Exact,
                "",
            ),
            Rule::DivOne => ("div_one", "`x/1` ⇒ `x`", Exact, ""),
            Rule::DivMinusOne => ("div_minus_one", "`x/-1` ⇒ `-x`", Exact, ""),
            Rule::DivZero => (
                "div_zero",
                "`0/x` ⇒ `0`",
                Singular,
                "x = 0 or NaN: NaN becomes 0",
            ),
            Rule::DivSelf => (
                "div_self",
                "`x/x` ⇒ `1`",
                Singular,
                "x = 0, ±∞ or NaN: NaN becomes 1",
            ),
            Rule::DivPullNegation => (
                "div_pull_negation",
                "`(-a)/b` ⇒ `-(a/b)`, `a/(-b)` ⇒ `-(a/b)`",
                Exact,
                "",
            ),
            Rule::DivScaledByConstant => (
                "div_scaled_by_constant",
                "`(c1*x)/c2` ⇒ `(c1/c2)*x`",
                Range,
                "c1*x or c1/c2 overflows or underflows and the other does not",
            ),
            Rule::DivCoefficients => (
                "div_coefficients",
                "`(c1*x)/(c2*y)` ⇒ `(c1/c2)*(x/y)`",
                Range,
                "one grouping overflows or underflows and the other does not",
            ),
            Rule::DivNested => (
                "div_nested",
                "`(a/b)/c` ⇒ `a/(b*c)`, `a/(b/c)` ⇒ `(a*c)/b`",
                Range,
                "b*c or a*c overflows or underflows where the quotients do not",
            ),
            Rule::DivCancel => (
                "div_cancel",
                "`(x*y)/x` ⇒ `y`, `x^n/x` ⇒ `x^(n-1)`",
                Singular,
                "x = 0 (or ±∞, NaN): NaN becomes y or x^(n-1)",
            ),
            Rule::PowiTrivial => (
                "powi_trivial",
                "`x^0` ⇒ `1`, `x^1` ⇒ `x`, `x^-n` ⇒ `1/x^n`",
                Exact,
                "",
            ),
            Rule::PowiNested => ("powi_nested", "`(x^m)^n` ⇒ `x^(mn)`", Exact, ""),
            Rule::PowiNeg => (
                "powi_neg",
                "`(-x)^n` ⇒ `x^n` (n even) or `-(x^n)` (n odd)",
                Exact,
                "",
            ),
            Rule::PowfInteger => (
                "powf_integer",
                "`x.powf(n)` ⇒ `x^n` (n an integer from -64 to 64)",
                Exact,
                "",
            ),
            Rule::FunParity => (
                "fun_parity",
                "`sin(-x)` ⇒ `-sin(x)`, `cos(-x)` ⇒ `cos(x)`, …",
                Exact,
                "",
            ),
            Rule::AbsAbs => ("abs_abs", "`abs(abs(x))` ⇒ `abs(x)`", Exact, ""),
        }
    }
}

/// The rule table as the documentation of [`crate::passes::simplify`] shows it: one Markdown
/// row per rule, as `//!` lines.
#[cfg(test)]
pub fn doc_table() -> String {
    let mut s = String::from(
        "//! | rule | input ⇒ output | exact? | where the value changes |\n//! |---|---|---|---|\n",
    );
    for r in Rule::ALL {
        let changes = if r.changes().is_empty() {
            "—"
        } else {
            r.changes()
        };
        s.push_str(&format!(
            "//! | {} | {} | {} | {changes} |\n",
            r.name(),
            r.rewrite(),
            r.exactness().word()
        ));
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn all_lists_every_rule_once_in_index_order() {
        for (i, r) in Rule::ALL.iter().enumerate() {
            assert_eq!(r.index(), i, "{r:?}");
        }
        let mut names: Vec<&str> = Rule::ALL.iter().map(|r| r.name()).collect();
        names.sort_unstable();
        names.dedup();
        assert_eq!(names.len(), Rule::ALL.len(), "rule names are distinct");
    }

    #[test]
    fn a_value_changing_rule_says_where() {
        for r in Rule::ALL {
            assert_eq!(r.is_exact(), r.changes().is_empty(), "{}", r.name());
            assert!(r.rewrite().contains('⇒'), "{}", r.name());
        }
    }
}
