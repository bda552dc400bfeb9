//! `estimator explain MODEL`: states, inputs, equations and the symbolic Jacobians (F, G, each
//! H) with their sizes and structural zero patterns; `--latex` and `--json` forms; `--at` to
//! evaluate the values and Jacobians at a point given in JSON.
//!
//! Every rewrite of the macro that changes a value at a finite point (`x/x ⇒ 1` gives 1 where
//! the function as written gives NaN) is listed with the function and the place — the value, or
//! a Jacobian entry such as `H[0,2]` — after that function's Jacobians in the text, and as each
//! function's `value_changing_rules` in the JSON, which also gives `rules_applied`: how often
//! each rewrite rule was applied to the function.
//!
//! The point file has exactly three objects: `state` (every state component by name), `input`
//! (every input component; `{}` when the model has none) and `params` (every parameter of the
//! model's functions, e.g. `dt`; a number, or an array of numbers for a vector or matrix
//! parameter, matrices row by row). A missing or extra key is an error naming it.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use clap::Args;
use estimator_core::symbolic::{Jacobian, Kind, Place, RuleUse, SymbolicFunction};
use serde_json::{json, Map, Value};

use crate::entry::Entry;
use crate::list::{info_json, names};
use crate::registry::{Model, Params};
use crate::tuning::print_defaults;
use crate::CliError;

/// Arguments of `estimator explain`.
#[derive(Debug, Clone, Args)]
pub struct ExplainArgs {
    /// The model (see `estimator list`).
    pub model: String,
    /// Print the Jacobians in LaTeX.
    #[arg(long, conflicts_with = "json")]
    pub latex: bool,
    /// Print JSON.
    #[arg(long)]
    pub json: bool,
    /// Evaluate the functions and Jacobians at the state, input and parameters in this JSON
    /// file and print JSON.
    #[arg(long, value_name = "POINT.json", conflicts_with = "latex")]
    pub at: Option<PathBuf>,
}

/// Explains a model.
pub fn explain(models: &[Entry], args: &ExplainArgs) -> Result<(), CliError> {
    let model = crate::entry::find(models, &args.model)?;
    let text = if let Some(point) = &args.at {
        let v = evaluate_at(model, point)?;
        crate::json_text(&v)?
    } else if args.json {
        crate::json_text(&explain_json(model))?
    } else if args.latex {
        explain_latex(model)
    } else {
        explain_text(model)
    };
    crate::table::write_text(Path::new("-"), &text)
}

fn explain_text(model: &dyn Model) -> String {
    let i = model.info();
    let mut s = String::new();
    let _ = writeln!(s, "{}: {}\n", i.name, i.description);
    let _ = writeln!(s, "state x:  {}", names(&i.states));
    let _ = writeln!(
        s,
        "input u:  {}",
        if i.inputs.is_empty() {
            "(none)".into()
        } else {
            names(&i.inputs)
        }
    );
    for sensor in &i.sensors {
        let _ = writeln!(
            s,
            "sensor:   {} → columns {}",
            sensor.function,
            names(&sensor.columns)
        );
    }
    // The parameters a point gives (a model with rotations takes its nominal state and input
    // as the point's state and input).
    let params = model.point_params();
    let _ = writeln!(
        s,
        "params:   {}\n",
        if params.is_empty() {
            "(none)".into()
        } else {
            params.join(", ")
        }
    );
    for f in &i.symbolic {
        let _ = writeln!(s, "{f}");
    }
    s.push_str(&print_defaults(i.name, &model.tuning()));
    s
}

fn explain_latex(model: &dyn Model) -> String {
    let i = model.info();
    let mut s = format!("% {}: {}\n", i.name, i.description);
    for f in &i.symbolic {
        let prime = if f.kind == Kind::Process { "^+" } else { "" };
        let _ = writeln!(s, "% {}({})", f.name, f.params.join(", "));
        s.push_str("\\begin{aligned}\n");
        for (name, v) in f.outputs.iter().zip(f.values) {
            let _ = writeln!(s, "{}{prime} &= {} \\\\", latex_name(name), v.latex);
        }
        s.push_str("\\end{aligned}\n");
        for j in f.jacobians {
            let _ = writeln!(
                s,
                "% {}: {}×{}, {} nonzeros\n{} = {}",
                j.name,
                j.rows(),
                j.cols(),
                j.nonzeros(),
                j.name,
                j.to_latex()
            );
        }
        s.push('\n');
    }
    s
}

/// A component name as LaTeX: `p[0]` → `p_{0}`, `theta` → `\theta`.
fn latex_name(name: &str) -> String {
    const GREEK: [&str; 8] = [
        "theta", "phi", "psi", "omega", "alpha", "beta", "gamma", "rho",
    ];
    let (base, index) = match name.split_once('[') {
        Some((b, rest)) => (b, Some(rest.trim_end_matches(']'))),
        None => (name, None),
    };
    let base = if GREEK.contains(&base) {
        format!("\\{base}")
    } else if base.chars().count() > 1 {
        format!("\\mathrm{{{base}}}")
    } else {
        base.to_string()
    };
    match index {
        Some(i) => format!("{base}_{{{i}}}"),
        None => base,
    }
}

fn jacobian_json(j: &Jacobian) -> Value {
    json!({
        "name": j.name,
        "of": j.of,
        "wrt": j.wrt,
        "rows": j.rows(),
        "cols": j.cols(),
        "row_names": j.row_names,
        "col_names": j.col_names,
        "nonzeros": j.nonzeros(),
        "pattern": j.pattern().lines().collect::<Vec<_>>(),
        "latex": j.to_latex(),
        "entries": j.entries.iter().map(|e| json!({
            "row": e.row,
            "col": e.col,
            "infix": e.expr.infix,
            "latex": e.expr.latex,
            "constant": e.constant,
            "state_independent": e.state_independent,
        })).collect::<Vec<_>>(),
    })
}

/// A value-changing rewrite and where it was applied: `place` is `value` or an entry such as
/// `H[0,2]`, with the Jacobian, row and column (and their names) for an entry.
fn rule_use_json(f: &SymbolicFunction, u: &RuleUse) -> Value {
    let mut v = json!({
        "rule": u.rule,
        "rewrite": u.rewrite,
        "changes": u.changes,
        "input": u.input,
        "place": u.place.to_string(),
    });
    if let Place::Entry { jacobian, row, col } = u.place {
        v["jacobian"] = json!(jacobian);
        v["row"] = json!(row);
        v["col"] = json!(col);
        if let Some(j) = f.jacobian(jacobian) {
            v["row_name"] = json!(j.row_names.get(row));
            v["col_name"] = json!(j.col_names.get(col));
        }
    }
    v
}

fn function_json(f: &SymbolicFunction) -> Value {
    json!({
        "name": f.name,
        "kind": match f.kind { Kind::Process => "process", Kind::Measurement => "measurement" },
        "params": f.params,
        "outputs": f.outputs,
        "values": f.values.iter().map(|v| json!({"infix": v.infix, "latex": v.latex})).collect::<Vec<_>>(),
        "operations": f.operations,
        "jacobians": f.jacobians.iter().map(jacobian_json).collect::<Vec<_>>(),
        "value_changing_rules": f.value_changing_rules.iter().map(|u| rule_use_json(f, u)).collect::<Vec<_>>(),
        "rules_applied": f.rules_applied.iter().map(|&(r, n)| (r.to_string(), json!(n))).collect::<Map<String, Value>>(),
    })
}

fn explain_json(model: &dyn Model) -> Value {
    let i = model.info();
    let mut v = info_json(i);
    v["params"] = json!(model.point_params());
    let (xs, us) = model.point_names();
    v["point"] = json!({"state": xs, "input": us});
    v["param_sizes"] = model
        .point_params()
        .iter()
        .map(|p| (p.to_string(), json!(model.param_len(p))))
        .collect::<Map<String, Value>>()
        .into();
    v["functions"] = i.symbolic.iter().map(|f| function_json(f)).collect();
    v["tuning"] = model
        .tuning()
        .keys()
        .iter()
        .map(|k| {
            let default = match &k.default {
                crate::tuning::Value::Num(x) => json!(x),
                crate::tuning::Value::Array(a) => json!(a),
            };
            json!({"key": k.key, "default": default, "doc": k.doc})
        })
        .collect();
    v
}

/// The line (from 1) of the first `"key"` in `text`, 0 if absent.
fn line_of_key(text: &str, key: &str) -> usize {
    let quoted = format!("\"{key}\"");
    text.lines()
        .position(|l| l.contains(&quoted))
        .map_or(0, |i| i + 1)
}

/// Reads a JSON object's numbers for exactly the `names` given.
fn numbers(
    path: &Path,
    text: &str,
    obj: &Map<String, Value>,
    what: &str,
    names: &[(String, usize)],
) -> Result<Vec<Vec<f64>>, CliError> {
    for k in obj.keys() {
        if !names.iter().any(|(n, _)| n == k) {
            let known: Vec<&str> = names.iter().map(|(n, _)| n.as_str()).collect();
            return Err(CliError::input(
                path,
                line_of_key(text, k),
                0,
                format!(
                    "unknown key `{k}` in `{what}` (the keys are: {})",
                    known.join(", ")
                ),
            ));
        }
    }
    let mut out = Vec::with_capacity(names.len());
    for (n, len) in names {
        let Some(v) = obj.get(n) else {
            return Err(CliError::input(
                path,
                0,
                0,
                format!("missing key `{n}` in `{what}`"),
            ));
        };
        let mut flat = Vec::new();
        let ok = flatten(v, &mut flat);
        if !ok || flat.len() != *len || flat.iter().any(|x| !x.is_finite()) {
            return Err(CliError::input(
                path,
                line_of_key(text, n),
                0,
                format!(
                    "`{what}.{n}` must be {}, not `{v}`",
                    if *len == 1 {
                        "a number".to_string()
                    } else {
                        format!("an array of {len} numbers")
                    }
                ),
            ));
        }
        out.push(flat);
    }
    Ok(out)
}

fn flatten(v: &Value, out: &mut Vec<f64>) -> bool {
    match v {
        Value::Number(n) => n.as_f64().map(|x| out.push(x)).is_some(),
        Value::Array(a) => a.iter().all(|x| flatten(x, out)),
        _ => false,
    }
}

fn single(names: &[String]) -> Vec<(String, usize)> {
    names.iter().map(|n| (n.clone(), 1)).collect()
}

/// Evaluates every function of `model` at the point in `path`.
pub fn evaluate_at(model: &dyn Model, path: &Path) -> Result<Value, CliError> {
    let text = std::fs::read_to_string(path).map_err(|e| CliError::io(path, e))?;
    let root: Value = serde_json::from_str(&text)
        .map_err(|e| CliError::input(path, e.line(), e.column(), format!("JSON: {e}")))?;
    let Value::Object(root) = root else {
        return Err(CliError::input(path, 1, 1, "expected a JSON object"));
    };
    let i = model.info();
    let (state_names, input_names) = model.point_names();
    let sections = ["state", "input", "params"];
    let empty = Map::new();
    let mut objs = Vec::new();
    for k in root.keys() {
        if !sections.contains(&k.as_str()) {
            return Err(CliError::input(
                path,
                line_of_key(&text, k),
                0,
                format!("unknown key `{k}` (the keys are: state, input, params)"),
            ));
        }
    }
    for s in sections {
        match root.get(s) {
            Some(Value::Object(o)) => objs.push(o),
            Some(_) => {
                return Err(CliError::input(
                    path,
                    line_of_key(&text, s),
                    0,
                    format!("`{s}` must be an object"),
                ))
            }
            None if s == "input" && input_names.is_empty() => objs.push(&empty),
            None => return Err(CliError::input(path, 0, 0, format!("missing key `{s}`"))),
        }
    }
    let flat = |v: Vec<Vec<f64>>| v.into_iter().flatten().collect::<Vec<f64>>();
    let x = flat(numbers(
        path,
        &text,
        objs[0],
        "state",
        &single(&state_names),
    )?);
    let u = flat(numbers(
        path,
        &text,
        objs[1],
        "input",
        &single(&input_names),
    )?);
    let pnames: Vec<(String, usize)> = model
        .point_params()
        .iter()
        .map(|p| (p.to_string(), model.param_len(p)))
        .collect();
    let pvals = numbers(path, &text, objs[2], "params", &pnames)?;
    let params: Params = pnames.into_iter().map(|(n, _)| n).zip(pvals).collect();
    let evals = model.evaluate(&x, &u, &params)?;
    let functions: Vec<Value> = evals
        .iter()
        .zip(&i.symbolic)
        .map(|(e, f)| {
            let mut o = json!({
                "name": e.function,
                "outputs": f.outputs,
                "values": e.values,
            });
            for (name, m) in &e.jacobians {
                o[*name] = json!(m);
            }
            o
        })
        .collect();
    Ok(json!({
        "model": i.name,
        "state": state_names,
        "input": input_names,
        "functions": functions,
    }))
}

#[cfg(test)]
mod tests {
    use super::*;
    use estimator_core::symbolic::{Entry, Expr};

    static RATIO: SymbolicFunction = SymbolicFunction {
        name: "ratio",
        kind: Kind::Measurement,
        params: &[],
        outputs: &["ratio"],
        values: &[Expr {
            infix: "1 + c",
            latex: "1 + c",
        }],
        jacobians: &[Jacobian {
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
        }],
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
                rule: "div_cancel",
                rewrite: "(x*y)/x ⇒ y, x^n/x ⇒ x^(n-1)",
                changes: "x = 0 (or ±∞, NaN): NaN becomes y or x^(n-1)",
                input: "(a*b)/a",
                place: Place::Entry {
                    jacobian: "H",
                    row: 0,
                    col: 1,
                },
            },
        ],
        rules_applied: &[("add_zero", 2), ("div_self", 1), ("div_cancel", 1)],
    };

    #[test]
    fn json_lists_each_value_changing_rewrite_with_its_place() {
        let v = function_json(&RATIO);
        assert_eq!(
            v["value_changing_rules"],
            json!([
                {
                    "rule": "div_self",
                    "rewrite": "x/x ⇒ 1",
                    "changes": "x = 0, ±∞ or NaN: NaN becomes 1",
                    "input": "(a - b)/(a - b)",
                    "place": "value",
                },
                {
                    "rule": "div_cancel",
                    "rewrite": "(x*y)/x ⇒ y, x^n/x ⇒ x^(n-1)",
                    "changes": "x = 0 (or ±∞, NaN): NaN becomes y or x^(n-1)",
                    "input": "(a*b)/a",
                    "place": "H[0,1]",
                    "jacobian": "H",
                    "row": 0,
                    "col": 1,
                    "row_name": "ratio",
                    "col_name": "b",
                },
            ])
        );
        assert_eq!(
            v["rules_applied"],
            json!({"add_zero": 2, "div_self": 1, "div_cancel": 1})
        );
    }

    #[test]
    fn text_lists_each_value_changing_rewrite_after_the_jacobians() {
        let text = RATIO.to_string();
        let h = text.find("H = ∂ratio(x)/∂x").unwrap();
        let rules = text.find("value-changing rewrites").unwrap();
        assert!(h < rules, "{text}");
        assert!(
            text.contains(
                "  div_cancel ((x*y)/x ⇒ y, x^n/x ⇒ x^(n-1)) on (a*b)/a in H[0,1] = ∂ratio/∂b"
            ),
            "{text}"
        );
    }
}
