//! Filter tuning: Q, R, the initial state and P, the gate, from a TOML file and flags.
//!
//! A model's tuning is one typed value, [`Tuning`]: the gate and six sections, each holding the
//! model's own names in its order with a value, a default and a doc line (the meaning and
//! unit). A file is read into the serde-derived [`Overrides`] (`deny_unknown_fields`), then
//! each name is checked against the model's; `--set key=value` flags go through the same path.
//! The keys are `section.name`:
//!
//! - `gate`: the probability of the χ² gate on every update (1 switches gating off);
//! - `x0.<state>`, `sigma0.<state>`: the initial state and its σ (P₀ = diag σ²);
//! - `q.<input>`: the σ of the white noise on an input (Q = G diag(σ²) Gᵀ + …);
//! - `random_walk.<state>`: the σ of a state's random walk per √s (… + diag(σ²) dt);
//! - `r.<measurement>`: the σ of a measurement component (R = diag(σ²));
//! - `params.<name>`: a model parameter (a number or an array of numbers).
//!
//! A key the model does not have, at the top or inside a section, is an error naming it, its
//! line and column in the file and the valid names; so is a value of the wrong type.

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::ops::Range;
use std::path::Path;

use serde::Deserialize;
use toml::Spanned;

use crate::CliError;

/// A tuning value: a number or an array of numbers.
#[derive(Debug, Clone, PartialEq)]
pub enum Value {
    /// A number.
    Num(f64),
    /// An array, flattened row by row.
    Array(Vec<f64>),
}

impl Value {
    fn to_toml(&self) -> String {
        match self {
            Value::Num(v) => fmt_num(*v),
            Value::Array(a) => {
                let items: Vec<String> = a.iter().map(|v| fmt_num(*v)).collect();
                format!("[{}]", items.join(", "))
            }
        }
    }
}

/// A number as TOML (always with a decimal point or exponent, so it reads back as a float).
fn fmt_num(v: f64) -> String {
    let s = format!("{v:?}");
    if s.contains('.') || s.contains('e') || s.contains("inf") || s.contains("NaN") {
        s
    } else {
        format!("{s}.0")
    }
}

/// A documented tuning key with its default, `section.name` (or `gate`): how a model written
/// by hand lists its tuning ([`Tuning::from_keys`]).
#[derive(Debug, Clone, PartialEq)]
pub struct Key {
    /// `section.name`, or `gate`.
    pub key: String,
    /// The default.
    pub default: Value,
    /// What it is, with its unit.
    pub doc: String,
}

impl Key {
    /// A number key.
    pub fn num(key: impl Into<String>, default: f64, doc: impl Into<String>) -> Key {
        Key {
            key: key.into(),
            default: Value::Num(default),
            doc: doc.into(),
        }
    }
}

/// One key of the tuning: its name, value and what it is.
#[derive(Debug, Clone, PartialEq)]
pub struct Item {
    /// The name in its section (a state, input, measurement or parameter name), or `gate`.
    pub name: String,
    /// The value: the default until a file or a flag sets it.
    pub value: Value,
    /// What it is, with its unit.
    pub doc: String,
}

/// A section of the tuning: the model's names in its order, each with its value.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Section {
    items: Vec<Item>,
}

impl Section {
    /// Adds the key `name` with its default and doc (a name already there keeps its first).
    pub fn push(&mut self, name: impl Into<String>, default: Value, doc: impl Into<String>) {
        let name = name.into();
        if self.get(&name).is_none() {
            self.items.push(Item {
                name,
                value: default,
                doc: doc.into(),
            });
        }
    }

    /// The keys, in order.
    pub fn items(&self) -> &[Item] {
        &self.items
    }

    /// The value of `name`.
    pub fn get(&self, name: &str) -> Option<&Value> {
        self.items.iter().find(|i| i.name == name).map(|i| &i.value)
    }

    /// The numbers of `names`, in their order.
    pub fn numbers<'a>(
        &self,
        section: &str,
        names: impl IntoIterator<Item = &'a str>,
    ) -> Result<Vec<f64>, CliError> {
        names
            .into_iter()
            .map(|n| match self.get(n) {
                Some(Value::Num(v)) => Ok(*v),
                _ => Err(CliError::Run(format!("tuning: no number `{section}.{n}`"))),
            })
            .collect()
    }

    /// The valid names, for an error message.
    fn names(&self) -> String {
        let names: Vec<&str> = self.items.iter().map(|i| i.name.as_str()).collect();
        if names.is_empty() {
            "(none in this model)".into()
        } else {
            names.join(", ")
        }
    }
}

/// The tuning of one run: the gate and every section of the model, each key with its value.
/// [`Model::tuning`](crate::Model::tuning) gives the defaults; [`Tuning::load`] overrides them.
#[derive(Debug, Clone, PartialEq)]
pub struct Tuning {
    /// The probability of the χ² gate (1: no gating).
    pub gate: Item,
    /// The initial state, by state name.
    pub x0: Section,
    /// The initial σ of each state (P₀ = diag σ²).
    pub sigma0: Section,
    /// The white-noise σ of each input.
    pub q: Section,
    /// The random-walk σ of each state per √s.
    pub random_walk: Section,
    /// The σ of each measurement component.
    pub r: Section,
    /// The model's parameters.
    pub params: Section,
}

/// A section's table as written in a file: each name and value with its place.
type Table = BTreeMap<Spanned<String>, Spanned<toml::Value>>;

/// A tuning file as written: every key optional, a top-level key that is not one of these an
/// error naming the valid ones (serde's `deny_unknown_fields`). The names inside a section are
/// the model's, checked when they are applied.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Overrides {
    /// The probability of the χ² gate on every update, in (0, 1].
    gate: Option<Spanned<toml::Value>>,
    /// `[x0]`: the initial state, by state name.
    #[serde(default)]
    x0: Table,
    /// `[sigma0]`: the initial σ of each state.
    #[serde(default)]
    sigma0: Table,
    /// `[q]`: the white-noise σ of each input.
    #[serde(default)]
    q: Table,
    /// `[random_walk]`: the random-walk σ of each state per √s.
    #[serde(default)]
    random_walk: Table,
    /// `[r]`: the σ of each measurement component.
    #[serde(default)]
    r: Table,
    /// `[params]`: the model's parameters.
    #[serde(default)]
    params: Table,
}

/// An error at a place in a tuning text (`None`: the whole text).
type Located = (Option<Range<usize>>, String);

impl Tuning {
    /// A tuning with only the gate; the sections are filled with [`Section::push`].
    pub fn new(gate: f64, doc: impl Into<String>) -> Tuning {
        Tuning {
            gate: Item {
                name: "gate".into(),
                value: Value::Num(gate),
                doc: doc.into(),
            },
            x0: Section::default(),
            sigma0: Section::default(),
            q: Section::default(),
            random_walk: Section::default(),
            r: Section::default(),
            params: Section::default(),
        }
    }

    /// The sections by name, in the order they are printed.
    pub fn sections(&self) -> [(&'static str, &Section); 6] {
        [
            ("x0", &self.x0),
            ("sigma0", &self.sigma0),
            ("q", &self.q),
            ("random_walk", &self.random_walk),
            ("r", &self.r),
            ("params", &self.params),
        ]
    }

    fn section_mut(&mut self, name: &str) -> Option<&mut Section> {
        Some(match name {
            "x0" => &mut self.x0,
            "sigma0" => &mut self.sigma0,
            "q" => &mut self.q,
            "random_walk" => &mut self.random_walk,
            "r" => &mut self.r,
            "params" => &mut self.params,
            _ => return None,
        })
    }

    /// The tuning of a model written by hand, from its keys in order (`gate` and
    /// `section.name`; a key of no section is left out, which the tests of every model catch).
    pub fn from_keys(keys: Vec<Key>) -> Tuning {
        let mut t = Tuning::new(1.0, "");
        for k in keys {
            if k.key == "gate" {
                t.gate.value = k.default;
                t.gate.doc = k.doc;
                continue;
            }
            let section = k.key.split_once('.');
            match section.and_then(|(s, n)| Some((t.section_mut(s)?, n))) {
                Some((s, n)) => s.push(n, k.default, k.doc),
                None => debug_assert!(false, "tuning key `{}` of no section", k.key),
            }
        }
        t
    }

    /// Every key in order as `section.name` (the gate first) with its value and doc.
    pub fn keys(&self) -> Vec<Key> {
        let mut k = vec![Key {
            key: "gate".into(),
            default: self.gate.value.clone(),
            doc: self.gate.doc.clone(),
        }];
        for (name, s) in self.sections() {
            k.extend(s.items.iter().map(|i| Key {
                key: format!("{name}.{}", i.name),
                default: i.value.clone(),
                doc: i.doc.clone(),
            }));
        }
        k
    }

    // ANCHOR: cli_tuning_load
    /// The defaults `self`, overridden by the file `config` (if any), then by `sets`
    /// (`key=value`), then by `gate`.
    pub fn load(
        mut self,
        config: Option<&Path>,
        sets: &[String],
        gate: Option<f64>,
    ) -> Result<Tuning, CliError> {
        if let Some(path) = config {
            let text = std::fs::read_to_string(path).map_err(|e| CliError::io(path, e))?;
            self.apply_toml(path, &text)?;
        }
        for s in sets {
            self.apply_set(s)
                .map_err(|m| CliError::Usage(format!("--set {s}: {m}")))?;
        }
        if let Some(g) = gate {
            self.gate.value = Value::Num(g);
        }
        self.gate()?;
        Ok(self)
    }
    // ANCHOR_END: cli_tuning_load

    /// Applies a TOML file's values; an error names the file, line and column.
    fn apply_toml(&mut self, path: &Path, text: &str) -> Result<(), CliError> {
        self.apply_text(text).map_err(|(span, m)| {
            let (line, column) = span.map_or((0, 0), |s| line_column(text, s.start));
            // The line leads, as in every error of a file; the column follows the message.
            let m = match (column, m.split_once("; ")) {
                (0, _) => m,
                (c, Some((what, valid))) => format!("{what} (column {c}); {valid}"),
                (c, None) => format!("{m} (column {c})"),
            };
            CliError::input(path, line, 0, m)
        })
    }

    /// Applies one `key=value` flag, through the same path as a file.
    fn apply_set(&mut self, s: &str) -> Result<(), String> {
        let Some((k, v)) = s.split_once('=') else {
            return Err("expected key=value, e.g. --set r.range=0.1".into());
        };
        let (k, v) = (k.trim(), v.trim());
        if toml::from_str::<toml::Table>(&format!("v = {v}")).is_err() {
            return Err(format!("`{v}` is not a number or an array"));
        }
        let quote = |s: &str| toml::Value::String(s.to_string()).to_string();
        let key = match k.split_once('.') {
            Some((section, name)) => format!("{}.{}", quote(section), quote(name)),
            None => quote(k),
        };
        self.apply_text(&format!("{key} = {v}\n"))
            .map_err(|(_, m)| m)
    }

    /// Applies a TOML text's values: the file's form checked by [`Overrides`], each name
    /// against the model's, each value against its default's shape.
    fn apply_text(&mut self, text: &str) -> Result<(), Located> {
        let o: Overrides = toml::from_str(text).map_err(|e| {
            let m = e.message().trim();
            let span = e.span();
            let m = match (unknown_field(m), &span) {
                (Some((key, expected)), _) => format!(
                    "unknown key `{key}`; the keys are: {}",
                    expected.replace('`', "")
                ),
                (None, Some(s)) => match key_at(text, s.start) {
                    Some(key) => format!("`{key}`: {m}"),
                    None => m.to_string(),
                },
                (None, None) => m.to_string(),
            };
            (span, m)
        })?;
        if let Some(g) = &o.gate {
            self.gate.value = value_like(&self.gate.value, "gate", g.get_ref(), false)
                .map_err(|m| (Some(g.span()), m))?;
        }
        let sections = [
            ("x0", o.x0),
            ("sigma0", o.sigma0),
            ("q", o.q),
            ("random_walk", o.random_walk),
            ("r", o.r),
            ("params", o.params),
        ];
        for (name, table) in sections {
            let sigma = !matches!(name, "x0" | "params");
            let Some(section) = self.section_mut(name) else {
                continue;
            };
            for (k, v) in table {
                let key = format!("{name}.{}", k.get_ref());
                let valid = section.names();
                let Some(item) = section.items.iter_mut().find(|i| i.name == *k.get_ref()) else {
                    return Err((
                        Some(k.span()),
                        format!("unknown key `{key}`; the keys of [{name}] are: {valid}"),
                    ));
                };
                item.value = value_like(&item.value, &key, v.get_ref(), sigma)
                    .map_err(|m| (Some(v.span()), m))?;
            }
        }
        Ok(())
    }

    /// The number at `section.name` or `gate` (a key the model declared).
    pub fn num(&self, key: &str) -> Result<f64, CliError> {
        match self.value(key) {
            Some(Value::Num(v)) => Ok(*v),
            _ => Err(CliError::Run(format!("tuning: no number `{key}`"))),
        }
    }

    /// The array at `section.name` (a key the model declared).
    pub fn array(&self, key: &str) -> Result<&[f64], CliError> {
        match self.value(key) {
            Some(Value::Array(a)) => Ok(a),
            _ => Err(CliError::Run(format!("tuning: no array `{key}`"))),
        }
    }

    fn value(&self, key: &str) -> Option<&Value> {
        if key == "gate" {
            return Some(&self.gate.value);
        }
        let (s, n) = key.split_once('.')?;
        self.sections()
            .into_iter()
            .find(|(name, _)| *name == s)
            .and_then(|(_, sec)| sec.get(n))
    }

    /// The gate probability, `None` when gating is off (1); a value outside (0, 1] is bad
    /// usage.
    pub fn gate(&self) -> Result<Option<estimator_core::Gate>, CliError> {
        let g = self.num("gate")?;
        if !(g > 0.0 && g <= 1.0) {
            return Err(CliError::Usage(format!(
                "gate = {g}: a probability in (0, 1], 1 switching gating off"
            )));
        }
        if g >= 1.0 {
            return Ok(None);
        }
        Ok(Some(estimator_core::Gate::new(g)?))
    }
}

/// A field type of a [`typed_tuning!`] struct: a number or an array of numbers.
pub(crate) trait TuningValue: Sized {
    /// As a tuning value.
    fn to_value(&self) -> Value;
    /// The value at `key` of `t`.
    fn from_tuning(t: &Tuning, key: &str) -> Result<Self, CliError>;
}

impl TuningValue for f64 {
    fn to_value(&self) -> Value {
        Value::Num(*self)
    }

    fn from_tuning(t: &Tuning, key: &str) -> Result<f64, CliError> {
        t.num(key)
    }
}

impl<const N: usize> TuningValue for [f64; N] {
    fn to_value(&self) -> Value {
        Value::Array(self.to_vec())
    }

    fn from_tuning(t: &Tuning, key: &str) -> Result<[f64; N], CliError> {
        t.array(key)?
            .try_into()
            .map_err(|_| CliError::Run(format!("tuning: `{key}` is not {N} numbers")))
    }
}

/// A model's tuning as a struct whose every field is one key, declared once: its doc (the
/// meaning and unit, printed by `--print-config`), its name and type, its key `section.name`
/// (or `gate`) and, after `=>`, its default. The `defaults` block runs before the defaults are
/// evaluated (the configuration they are read from) and its doc is the `Default` impl's. The
/// struct converts to its keys (`keys`, in the order declared, with the struct's values as
/// defaults; several structs' keys make one model's tuning), to a [`Tuning`] (`to_tuning`) and
/// back (`from_tuning`).
///
/// ```ignore
/// typed_tuning! {
///     /// The lever arm's keys.
///     #[derive(Debug, Clone, PartialEq)]
///     struct LeverArmTuning {
///         /// initial σ of each lever arm component (m)
///         sigma: f64 = "sigma0.lever" => 0.3,
///         /// the lever arm (m)
///         lever: [f64; 3] = "x0.lever" => sim.lever.into(),
///     }
///     /// The simulator's lever arm, known to 0.3 m.
///     defaults {
///         let sim = strapdown::SimConfig::default();
///     }
/// }
/// ```
macro_rules! typed_tuning {
    (
        $(#[$meta:meta])*
        $vis:vis struct $name:ident {
            $( $(#[doc = $doc:literal])+ $field:ident: $ty:ty = $key:literal => $default:expr, )*
        }
        $(#[doc = $ddoc:literal])*
        defaults { $($pre:tt)* }
    ) => {
        $(#[$meta])*
        $vis struct $name {
            $( $(#[doc = $doc])+ pub $field: $ty, )*
        }

        impl Default for $name {
            $(#[doc = $ddoc])*
            fn default() -> $name {
                $($pre)*
                $name {
                    $( $field: $default, )*
                }
            }
        }

        impl $name {
            /// The keys in the order declared, with these values as defaults.
            pub fn keys(&self) -> Vec<$crate::tuning::Key> {
                use $crate::tuning::TuningValue as _;
                vec![$(
                    $crate::tuning::Key {
                        key: $key.into(),
                        default: self.$field.to_value(),
                        doc: concat!($($doc),+).trim().into(),
                    },
                )*]
            }

            /// The tuning with these values, each key documented.
            #[allow(dead_code)]
            pub fn to_tuning(&self) -> $crate::tuning::Tuning {
                $crate::tuning::Tuning::from_keys(self.keys())
            }

            /// The values of `t`'s keys.
            pub fn from_tuning(
                t: &$crate::tuning::Tuning,
            ) -> Result<$name, $crate::CliError> {
                use $crate::tuning::TuningValue;
                Ok($name {
                    $( $field: <$ty as TuningValue>::from_tuning(t, $key)?, )*
                })
            }
        }
    };
}
pub(crate) use typed_tuning;

/// `v` as a value of the default's shape: a number, or an array of as many numbers (nested
/// arrays flattened row by row), finite, and not negative for a σ (`sigma`).
fn value_like(old: &Value, key: &str, v: &toml::Value, sigma: bool) -> Result<Value, String> {
    let num = |v: &toml::Value| match v {
        toml::Value::Float(f) => Some(*f),
        toml::Value::Integer(i) => Some(*i as f64),
        _ => None,
    };
    let new = match old {
        Value::Num(_) => {
            Value::Num(num(v).ok_or_else(|| format!("`{key}` must be a number, not `{v}`"))?)
        }
        Value::Array(a) => {
            let mut flat = Vec::new();
            flatten(v, &mut flat, &num)
                .ok_or_else(|| format!("`{key}` must be an array of numbers, not `{v}`"))?;
            if flat.len() != a.len() {
                return Err(format!(
                    "`{key}` must have {} numbers, not {}",
                    a.len(),
                    flat.len()
                ));
            }
            Value::Array(flat)
        }
    };
    let finite = match &new {
        Value::Num(v) => v.is_finite(),
        Value::Array(a) => a.iter().all(|v| v.is_finite()),
    };
    if !finite {
        return Err(format!("`{key}` must be finite"));
    }
    if sigma && matches!(new, Value::Num(s) if s < 0.0) {
        return Err(format!(
            "`{key}` is a standard deviation: it cannot be negative"
        ));
    }
    Ok(new)
}

/// Flattens a number or nested array of numbers.
fn flatten(
    v: &toml::Value,
    out: &mut Vec<f64>,
    num: &dyn Fn(&toml::Value) -> Option<f64>,
) -> Option<()> {
    match v {
        toml::Value::Array(a) => {
            for x in a {
                flatten(x, out, num)?;
            }
            Some(())
        }
        x => {
            out.push(num(x)?);
            Some(())
        }
    }
}

/// The key and the list of valid keys of serde's `unknown field `k`, expected one of …`.
fn unknown_field(message: &str) -> Option<(&str, &str)> {
    let rest = message.strip_prefix("unknown field `")?;
    let (key, rest) = rest.split_once('`')?;
    let expected = rest
        .trim_start_matches(',')
        .trim()
        .trim_start_matches("expected")
        .trim()
        .trim_start_matches("one of")
        .trim();
    Some((key, expected))
}

/// The line and column (from 1) of byte `offset` in `text`.
fn line_column(text: &str, offset: usize) -> (usize, usize) {
    let before = &text[..floor_char(text, offset)];
    let line = before.matches('\n').count() + 1;
    let column = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
    (line, column)
}

/// The largest char boundary at or below `offset`.
fn floor_char(text: &str, offset: usize) -> usize {
    let mut i = offset.min(text.len());
    while !text.is_char_boundary(i) {
        i -= 1;
    }
    i
}

/// The key (`section.name` under a `[section]` header) whose value is at byte `offset`.
fn key_at(text: &str, offset: usize) -> Option<String> {
    let offset = floor_char(text, offset);
    let start = text[..offset].rfind('\n').map_or(0, |i| i + 1);
    let (key, _) = text[start..offset].split_once('=')?;
    let key = key.trim().trim_matches('"');
    let header = text[..start].lines().rev().find_map(|l| {
        let l = l.trim();
        l.strip_prefix('[')
            .map(|h| h.trim_end_matches(']').trim().to_string())
    });
    Some(match header {
        Some(h) => format!("{h}.{key}"),
        None => key.to_string(),
    })
}

/// The tuning as a documented TOML file, one section per kind of key: the defaults when
/// `tuning` is a model's, and a file that reads back to `tuning` in any case.
pub fn print_defaults(model: &str, tuning: &Tuning) -> String {
    let mut s = format!(
        "# Tuning of `{model}` and its defaults. Pass a file like this one with --config,\n\
         # or single keys with --set section.key=value (and --gate P).\n\n"
    );
    let item = |s: &mut String, i: &Item| {
        let _ = writeln!(s, "# {}", i.doc);
        let bare = i
            .name
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-');
        let name = if bare {
            i.name.clone()
        } else {
            toml::Value::String(i.name.clone()).to_string()
        };
        let _ = writeln!(s, "{name} = {}", i.value.to_toml());
    };
    item(&mut s, &tuning.gate);
    for (name, section) in tuning.sections() {
        if section.items.is_empty() {
            continue;
        }
        let _ = writeln!(s, "\n[{name}]");
        for i in &section.items {
            item(&mut s, i);
        }
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    fn defaults() -> Tuning {
        Tuning::from_keys(vec![
            Key::num("gate", 0.999, "gate"),
            Key::num("r.range", 0.05, "laser σ (m)"),
            Key::num("q.f", 0.02, "accelerometer σ"),
            Key::num("x0.p[0]", 1.5, "a vector's component"),
            Key {
                key: "params.w".into(),
                default: Value::Array(vec![0.0; 4]),
                doc: "a 2×2 matrix".into(),
            },
        ])
    }

    fn apply(text: &str) -> Result<Tuning, String> {
        let mut t = defaults();
        t.apply_toml(Path::new("t.toml"), text)
            .map_err(|e| e.to_string())?;
        Ok(t)
    }

    #[test]
    fn file_overrides_defaults_and_flags_override_the_file() {
        let t = apply("gate = 0.99\n[r]\nrange = 0.1\n[params]\nw = [[1, 2], [3, 4]]\n").unwrap();
        assert_eq!(t.num("r.range").unwrap(), 0.1);
        assert_eq!(t.num("gate").unwrap(), 0.99);
        assert_eq!(t.num("q.f").unwrap(), 0.02);
        assert_eq!(t.array("params.w").unwrap(), [1.0, 2.0, 3.0, 4.0]);
        let t = t.load(None, &["r.range=0.3".into()], None).unwrap();
        assert_eq!(t.num("r.range").unwrap(), 0.3);
    }

    #[test]
    fn unknown_key_in_a_section_names_key_line_column_and_valid_names() {
        let e = apply("gate = 0.99\n\n[r]\n  rnage = 0.1\n").unwrap_err();
        assert_eq!(
            e,
            "t.toml:4: unknown key `r.rnage` (column 3); the keys of [r] are: range"
        );
    }

    #[test]
    fn unknown_top_level_key_names_the_valid_sections() {
        let e = apply("gate = 0.99\nsigma = 1\n").unwrap_err();
        assert!(
            e.starts_with("t.toml:2: unknown key `sigma` (column 1); the keys are: "),
            "{e}"
        );
        // serde's list of the file's keys is the list of sections `Tuning` prints.
        for (name, _) in defaults().sections() {
            assert!(
                e.contains(&format!(" {name},")) || e.ends_with(name),
                "{name}: {e}"
            );
        }
        assert!(e.contains("are: gate, "), "{e}");
    }

    #[test]
    fn wrong_types_name_the_key() {
        let e = apply("[q]\nf = \"loud\"\n").unwrap_err();
        assert!(e.starts_with("t.toml:2: `q.f` must be a number"), "{e}");
        let e = apply("r = 5\n").unwrap_err();
        assert!(e.starts_with("t.toml:1: `r`: invalid type"), "{e}");
        let e = apply("[params]\nw = [1, 2]\n").unwrap_err();
        assert!(e.contains("`params.w` must have 4 numbers, not 2"), "{e}");
        let e = apply("gate = [1]\n").unwrap_err();
        assert!(e.starts_with("t.toml:1: `gate` must be a number"), "{e}");
    }

    #[test]
    fn set_flags_go_through_the_same_checks() {
        let set = |s: &str| defaults().load(None, &[s.to_string()], None);
        assert_eq!(set("x0.p[0]=2").unwrap().num("x0.p[0]").unwrap(), 2.0);
        let e = set("r.rnage=1").unwrap_err().to_string();
        assert_eq!(
            e,
            "--set r.rnage=1: unknown key `r.rnage`; the keys of [r] are: range"
        );
        let e = set("sigma.d=1").unwrap_err().to_string();
        assert!(e.contains("unknown key `sigma`"), "{e}");
        let e = set("r.range=-1").unwrap_err().to_string();
        assert!(e.contains("cannot be negative"), "{e}");
    }

    #[test]
    fn every_model_s_tuning_is_in_its_sections_and_its_print_reads_back() {
        for e in crate::program::all_models() {
            let (name, t) = (e.info().name, e.model().tuning());
            let keys = t.keys();
            assert!(keys.len() > 1, "{name}");
            assert_eq!(Tuning::from_keys(keys), t, "{name}");
            let mut back = t.clone();
            back.gate.value = Value::Num(0.5);
            back.apply_toml(Path::new("p.toml"), &print_defaults(name, &t))
                .unwrap();
            assert_eq!(back, t, "{name}");
        }
    }

    #[test]
    fn printed_defaults_read_back_to_the_defaults() {
        let text = print_defaults("m", &defaults());
        let mut t = defaults();
        t.r.items[0].value = Value::Num(9.0);
        t.params.items[0].value = Value::Array(vec![1.0; 4]);
        t.apply_toml(Path::new("d.toml"), &text).unwrap();
        assert_eq!(t, defaults());
        assert_eq!(Tuning::from_keys(defaults().keys()), defaults());
    }
}
