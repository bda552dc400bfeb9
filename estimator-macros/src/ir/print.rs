//! Readable printing of expressions, in infix and in LaTeX.
//!
//! The graph is binary; the printer flattens nested sums into signed terms and nested products
//! and quotients into one coefficient, a numerator and a denominator, merging equal bases into
//! powers, so `(2*(x*y))*x` prints as `2*x^2*y`.

use super::{Fun, Fun2, Graph, Id, Node};

/// Printable names of the symbols.
#[derive(Debug, Clone, Default)]
pub struct Names {
    /// Plain names (`p[0]`, `dt`, `phi`).
    pub infix: Vec<String>,
    /// LaTeX names (`p_{0}`, `\Delta t`, `\phi`).
    pub latex: Vec<String>,
}

impl Names {
    /// Add a symbol with a plain name; its LaTeX name is derived with [`latex_name`].
    pub fn push(&mut self, name: &str) {
        self.infix.push(name.to_owned());
        self.latex.push(latex_name(name));
    }
}

const GREEK: [&str; 24] = [
    "alpha", "beta", "gamma", "delta", "epsilon", "zeta", "eta", "theta", "iota", "kappa",
    "lambda", "mu", "nu", "xi", "pi", "rho", "sigma", "tau", "upsilon", "phi", "chi", "psi",
    "omega", "varphi",
];

/// The LaTeX form of a component name: Greek letters by name, `dt` as `\Delta t`, an index or a
/// suffix after `_` as a subscript, longer words upright.
pub fn latex_name(name: &str) -> String {
    let (base, index) = match name.find('[') {
        Some(i) => (&name[..i], Some(name[i + 1..].trim_end_matches(']'))),
        None => (name, None),
    };
    let (stem, sub) = match base.find('_') {
        Some(i) => (&base[..i], Some(&base[i + 1..])),
        None => (base, None),
    };
    let mut s = word(stem);
    let subs: Vec<String> = sub
        .map(word)
        .into_iter()
        .chain(index.map(str::to_owned))
        .collect();
    if !subs.is_empty() {
        s = format!("{s}_{{{}}}", subs.join(","));
    }
    s
}

fn word(w: &str) -> String {
    if w == "dt" {
        return "\\Delta t".into();
    }
    let lower = w.to_lowercase();
    if GREEK.contains(&lower.as_str()) {
        let mut cs = w.chars();
        let first_upper = cs.next().is_some_and(char::is_uppercase);
        if first_upper && lower != "varphi" {
            let mut up = lower.clone();
            up[..1].make_ascii_uppercase();
            return format!("\\{up}");
        }
        return format!("\\{lower}");
    }
    if w.chars().count() <= 1 {
        w.to_owned()
    } else {
        format!("\\mathrm{{{w}}}")
    }
}

/// A number as it reads best: integers without a fraction, others in shortest round-trip form.
pub fn number(v: f64) -> String {
    if v.fract() == 0.0 && v.abs() < 1e15 {
        format!("{v:.0}")
    } else {
        format!("{v}")
    }
}

/// Precedence levels, lowest first.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
enum Prec {
    Sum,
    Product,
    Power,
    Atom,
}

/// A product flattened: sign·coef · Π num^e / Π den^e.
struct Product {
    coef: f64,
    num: Vec<(Id, i32)>,
    den: Vec<(Id, i32)>,
}

/// Formats expressions of one graph.
pub struct Printer<'a> {
    g: &'a Graph,
    names: &'a Names,
    latex: bool,
}

impl<'a> Printer<'a> {
    /// A printer for plain infix.
    pub fn infix(g: &'a Graph, names: &'a Names) -> Self {
        Self {
            g,
            names,
            latex: false,
        }
    }

    /// A printer for LaTeX.
    pub fn latex(g: &'a Graph, names: &'a Names) -> Self {
        Self {
            g,
            names,
            latex: true,
        }
    }

    /// Print one expression.
    pub fn print(&self, id: Id) -> String {
        self.expr(id, Prec::Sum)
    }

    /// Print the quotient `num/den` as written, without interning it: what a rewrite rule was
    /// given (`(a - b)/(a - b)`).
    pub fn quotient(&self, num: Id, den: Id) -> String {
        if self.latex {
            format!("\\frac{{{}}}{{{}}}", self.print(num), self.print(den))
        } else {
            format!(
                "{}/{}",
                self.expr(num, Prec::Power),
                self.expr(den, Prec::Power)
            )
        }
    }

    fn terms(&self, id: Id, sign: bool, out: &mut Vec<(bool, Id)>) {
        match self.g.node(id) {
            Node::Add(a, b) => {
                self.terms(a, sign, out);
                self.terms(b, sign, out);
            }
            Node::Neg(a) => self.terms(a, !sign, out),
            _ => out.push((sign, id)),
        }
    }

    fn factors(&self, id: Id, exp: i32, p: &mut Product) {
        match self.g.node(id) {
            Node::Mul(a, b) => {
                self.factors(a, exp, p);
                self.factors(b, exp, p);
            }
            Node::Div(a, b) => {
                self.factors(a, exp, p);
                self.factors(b, -exp, p);
            }
            Node::Neg(a) => {
                p.coef = -p.coef;
                self.factors(a, exp, p);
            }
            Node::Powi(a, n) => self.factors(a, exp * n, p),
            Node::Const(bits) if exp == 1 => p.coef *= f64::from_bits(bits),
            _ => {
                let list = if exp > 0 { &mut p.num } else { &mut p.den };
                match list.iter_mut().find(|(b, _)| *b == id) {
                    Some(f) => f.1 += exp.abs(),
                    None => list.push((id, exp.abs())),
                }
            }
        }
    }

    fn product(&self, id: Id) -> Product {
        let mut p = Product {
            coef: 1.0,
            num: Vec::new(),
            den: Vec::new(),
        };
        self.factors(id, 1, &mut p);
        // Cancel bases that stand above and below the line.
        for i in 0..p.num.len() {
            if let Some(j) = p.den.iter().position(|d| d.0 == p.num[i].0) {
                let k = p.num[i].1.min(p.den[j].1);
                p.num[i].1 -= k;
                p.den[j].1 -= k;
            }
        }
        p.num.retain(|f| f.1 != 0);
        p.den.retain(|f| f.1 != 0);
        let key = |g: &Graph, id: Id| match g.node(id) {
            Node::Const(_) => (0, id),
            Node::Sym(_) => (1, id),
            Node::Fun(..) | Node::Fun2(..) => (2, id),
            _ => (3, id),
        };
        p.num.sort_by_key(|f| key(self.g, f.0));
        p.den.sort_by_key(|f| key(self.g, f.0));
        p
    }

    fn is_product(&self, id: Id) -> bool {
        matches!(
            self.g.node(id),
            Node::Mul(..) | Node::Div(..) | Node::Powi(..) | Node::Neg(..)
        ) || matches!(self.g.node(id), Node::Const(bits) if f64::from_bits(bits) < 0.0)
    }

    fn expr(&self, id: Id, ctx: Prec) -> String {
        let (s, prec) = self.expr_prec(id);
        if prec < ctx {
            if self.latex {
                format!("\\left({s}\\right)")
            } else {
                format!("({s})")
            }
        } else {
            s
        }
    }

    fn expr_prec(&self, id: Id) -> (String, Prec) {
        match self.g.node(id) {
            Node::Add(..) => {
                let mut ts = Vec::new();
                self.terms(id, false, &mut ts);
                let mut s = String::new();
                for (i, (neg, t)) in ts.iter().enumerate() {
                    let (body, negative) = self.signed_term(*t, *neg);
                    match (i, negative) {
                        (0, false) => {}
                        (0, true) => s.push('-'),
                        (_, false) => s.push_str(" + "),
                        (_, true) => s.push_str(" - "),
                    }
                    s.push_str(&body);
                }
                (s, Prec::Sum)
            }
            _ if self.is_product(id) => {
                let (body, negative) = self.signed_term(id, false);
                if negative {
                    (format!("-{body}"), Prec::Sum)
                } else {
                    let prec = self.product_prec(id);
                    (body, prec)
                }
            }
            Node::Const(bits) => (number(f64::from_bits(bits)), Prec::Atom),
            Node::Sym(i) => {
                let n = if self.latex {
                    &self.names.latex[i as usize]
                } else {
                    &self.names.infix[i as usize]
                };
                (n.clone(), Prec::Atom)
            }
            Node::Fun(f, a) => (self.function(f, a), Prec::Atom),
            Node::Fun2(f, a, b) => self.function2(f, a, b),
            Node::Mul(..) | Node::Div(..) | Node::Powi(..) | Node::Neg(..) => {
                unreachable!("products are handled above")
            }
        }
    }

    fn product_prec(&self, id: Id) -> Prec {
        let p = self.product(id);
        if p.coef == 1.0 && p.den.is_empty() && p.num.len() == 1 {
            if p.num[0].1 == 1 {
                Prec::Atom
            } else {
                Prec::Power
            }
        } else {
            Prec::Product
        }
    }

    /// A term without its sign, and whether it is negative overall.
    fn signed_term(&self, id: Id, negated: bool) -> (String, bool) {
        if !self.is_product(id) {
            if let Node::Const(bits) = self.g.node(id) {
                let v = f64::from_bits(bits);
                return (number(v.abs()), negated != (v < 0.0));
            }
            return (self.expr(id, Prec::Product), negated);
        }
        let p = self.product(id);
        let negative = negated != (p.coef < 0.0);
        let coef = p.coef.abs();
        let num = self.factor_list(&p.num);
        let body = if p.den.is_empty() {
            match (coef == 1.0, num.is_empty()) {
                (true, true) => "1".to_owned(),
                (true, false) => num,
                (false, true) => number(coef),
                (false, false) => {
                    if self.latex {
                        format!("{} {num}", number(coef))
                    } else {
                        format!("{}*{num}", number(coef))
                    }
                }
            }
        } else {
            let den = self.factor_list(&p.den);
            let top = match (coef == 1.0, num.is_empty()) {
                (_, true) => number(coef),
                (true, false) => num,
                (false, false) => {
                    if self.latex {
                        format!("{} {num}", number(coef))
                    } else {
                        format!("{}*{num}", number(coef))
                    }
                }
            };
            if self.latex {
                format!("\\frac{{{top}}}{{{den}}}")
            } else {
                // A product below the line is parenthesised; a single power binds tighter than '/'.
                let den = if p.den.len() > 1 {
                    format!("({den})")
                } else {
                    den
                };
                format!("{top}/{den}")
            }
        };
        (body, negative)
    }

    fn factor_list(&self, fs: &[(Id, i32)]) -> String {
        let parts: Vec<String> = fs
            .iter()
            .map(|&(b, e)| {
                if e == 1 {
                    self.expr(b, Prec::Power)
                } else if self.latex {
                    match self.g.node(b) {
                        Node::Fun(f, a) if self.simple_arg(a) && latex_fun(f).is_some() => {
                            let name = latex_fun(f).unwrap_or_default();
                            format!("{name}^{{{e}}}{}", self.latex_arg(a))
                        }
                        _ => format!("{}^{{{e}}}", self.expr(b, Prec::Atom)),
                    }
                } else {
                    format!("{}^{e}", self.expr(b, Prec::Atom))
                }
            })
            .collect();
        if self.latex {
            parts.join(" ")
        } else {
            parts.join("*")
        }
    }

    fn simple_arg(&self, a: Id) -> bool {
        matches!(self.g.node(a), Node::Sym(_))
    }

    fn latex_arg(&self, a: Id) -> String {
        if self.simple_arg(a) {
            format!(" {}", self.expr(a, Prec::Atom))
        } else {
            format!("\\left({}\\right)", self.print(a))
        }
    }

    fn function(&self, f: Fun, a: Id) -> String {
        if !self.latex {
            return format!("{}({})", f.name(), self.print(a));
        }
        match f {
            Fun::Sqrt => format!("\\sqrt{{{}}}", self.print(a)),
            Fun::Cbrt => format!("\\sqrt[3]{{{}}}", self.print(a)),
            Fun::Abs => format!("\\left|{}\\right|", self.print(a)),
            Fun::Exp => format!("e^{{{}}}", self.print(a)),
            _ => format!(
                "{}{}",
                latex_fun(f).unwrap_or("\\operatorname{?}"),
                self.latex_arg(a)
            ),
        }
    }

    fn function2(&self, f: Fun2, a: Id, b: Id) -> (String, Prec) {
        if f == Fun2::Powf {
            let s = if self.latex {
                format!("{}^{{{}}}", self.expr(a, Prec::Atom), self.print(b))
            } else {
                format!("{}^({})", self.expr(a, Prec::Atom), self.print(b))
            };
            return (s, Prec::Power);
        }
        let s = if self.latex {
            format!(
                "\\operatorname{{{}}}\\left({}, {}\\right)",
                f.name(),
                self.print(a),
                self.print(b)
            )
        } else {
            format!("{}({}, {})", f.name(), self.print(a), self.print(b))
        };
        (s, Prec::Atom)
    }
}

fn latex_fun(f: Fun) -> Option<&'static str> {
    Some(match f {
        Fun::Sin => "\\sin",
        Fun::Cos => "\\cos",
        Fun::Tan => "\\tan",
        Fun::Asin => "\\arcsin",
        Fun::Acos => "\\arccos",
        Fun::Atan => "\\arctan",
        Fun::Sinh => "\\sinh",
        Fun::Cosh => "\\cosh",
        Fun::Tanh => "\\tanh",
        Fun::Ln => "\\ln",
        Fun::Log10 => "\\log_{10}",
        Fun::Signum => "\\operatorname{sgn}",
        Fun::HalfCos => "\\operatorname{hcos}",
        Fun::HalfSinc => "\\operatorname{hsinc}",
        Fun::HalfSincD => "\\operatorname{hsinc}'",
        Fun::HalfSincDD => "\\operatorname{hsinc}''",
        Fun::Exp | Fun::Sqrt | Fun::Cbrt | Fun::Abs => return None,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn setup() -> (Graph, Names, Id, Id, Id) {
        let mut g = Graph::new();
        let mut n = Names::default();
        n.push("phi");
        n.push("v[0]");
        n.push("dt");
        let a = g.sym(0);
        let b = g.sym(1);
        let c = g.sym(2);
        (g, n, a, b, c)
    }

    #[test]
    fn a_quotient_prints_as_written_without_being_built() {
        let (mut g, n, a, b, c) = setup();
        let d = g.sub(a, b);
        let p = g.mul(b, c);
        let before = g.len();
        assert_eq!(
            Printer::infix(&g, &n).quotient(d, d),
            "(phi - v[0])/(phi - v[0])"
        );
        assert_eq!(Printer::infix(&g, &n).quotient(p, b), "(v[0]*dt)/v[0]");
        assert_eq!(Printer::infix(&g, &n).quotient(a, a), "phi/phi");
        assert_eq!(
            Printer::latex(&g, &n).quotient(a, d),
            "\\frac{\\phi}{\\phi - v_{0}}"
        );
        assert_eq!(g.len(), before);
    }

    #[test]
    fn names() {
        assert_eq!(latex_name("phi"), "\\phi");
        assert_eq!(latex_name("Psi"), "\\Psi");
        assert_eq!(latex_name("dt"), "\\Delta t");
        assert_eq!(latex_name("p[2]"), "p_{2}");
        assert_eq!(latex_name("b_a[0]"), "b_{a,0}");
        assert_eq!(latex_name("bias"), "\\mathrm{bias}");
    }

    #[test]
    fn sums_and_products_read_naturally() {
        let (mut g, n, phi, v, dt) = setup();
        let c = g.fun(Fun::Cos, phi);
        let p = g.mul(dt, c);
        let m = g.neg(p);
        assert_eq!(Printer::infix(&g, &n).print(m), "-dt*cos(phi)");
        assert_eq!(Printer::latex(&g, &n).print(m), "-\\Delta t \\cos \\phi");
        let s = g.sub(v, p);
        assert_eq!(Printer::infix(&g, &n).print(s), "v[0] - dt*cos(phi)");
        let two = g.constant(2.0);
        let q = g.mul(two, v);
        let q = g.mul(q, v);
        let q = g.mul(q, dt);
        assert_eq!(Printer::infix(&g, &n).print(q), "2*v[0]^2*dt");
    }

    #[test]
    fn fractions_and_powers() {
        let (mut g, n, phi, _, dt) = setup();
        let c = g.fun(Fun::Cos, phi);
        let c2 = g.powi(c, 2);
        let s = g.fun(Fun::Sin, phi);
        let q = g.mul(s, dt);
        let q = g.div(q, c2);
        assert_eq!(Printer::infix(&g, &n).print(q), "dt*sin(phi)/cos(phi)^2");
        assert_eq!(
            Printer::latex(&g, &n).print(q),
            "\\frac{\\Delta t \\sin \\phi}{\\cos^{2} \\phi}"
        );
        let one = g.constant(1.0);
        let sum = g.add(one, s);
        let p = g.mul(sum, dt);
        assert_eq!(Printer::infix(&g, &n).print(p), "dt*(sin(phi) + 1)");
    }
}
