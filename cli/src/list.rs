//! `estimator list`: the ready-made models with their states, inputs and measurements.

use std::fmt::Write as _;

use clap::Args;
use serde_json::json;

use crate::entry::Entry;
use crate::registry::{Info, Var};
use crate::CliError;

/// Arguments of `estimator list`.
#[derive(Debug, Clone, Args)]
pub struct ListArgs {
    /// Print JSON instead of a table.
    #[arg(long)]
    pub json: bool,
}

/// Lists the ready-made models.
pub fn list(models: &[Entry], args: &ListArgs) -> Result<(), CliError> {
    let infos: Vec<&Info> = models.iter().map(|m| m.info()).collect();
    let text = if args.json {
        let v: Vec<serde_json::Value> = infos.iter().map(|i| info_json(i)).collect();
        crate::json_text(&v)?
    } else {
        let mut s = String::new();
        for i in infos {
            let _ = writeln!(s, "{}: {}", i.name, i.description);
            let _ = writeln!(s, "  states:       {}", names(&i.states));
            let _ = writeln!(
                s,
                "  inputs:       {}",
                if i.inputs.is_empty() {
                    "(none)".to_string()
                } else {
                    names(&i.inputs)
                }
            );
            for sensor in &i.sensors {
                let _ = writeln!(
                    s,
                    "  measurement:  {} = {}",
                    sensor.function,
                    names(&sensor.columns)
                );
            }
            s.push('\n');
        }
        s
    };
    crate::table::write_text(std::path::Path::new("-"), &text)
}

/// `name [unit], …`.
pub fn names(vars: &[Var]) -> String {
    let v: Vec<String> = vars
        .iter()
        .map(|v| format!("{} [{}]", v.name, v.unit))
        .collect();
    v.join(", ")
}

/// Names and units as JSON objects.
pub fn vars_json(vars: &[Var]) -> serde_json::Value {
    vars.iter()
        .map(|v| json!({"name": v.name, "unit": v.unit}))
        .collect()
}

/// A model's description as JSON.
pub fn info_json(i: &Info) -> serde_json::Value {
    json!({
        "name": i.name,
        "description": i.description,
        "states": vars_json(&i.states),
        "inputs": vars_json(&i.inputs),
        "measurements": i.sensors.iter().map(|s| json!({
            "function": s.function,
            "columns": vars_json(&s.columns),
        })).collect::<Vec<_>>(),
    })
}
