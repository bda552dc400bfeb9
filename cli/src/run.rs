//! `estimator run MODEL -i data.csv`: the model's filter over a CSV log.
//!
//! # The input log
//!
//! `t` (s) first, then the model's inputs and measurements by name (see `estimator list`); an
//! empty cell is "no sample at this time". An input reading holds until the next one (zero-order
//! hold); a sensor with several components (the car's ranges `d1`…`d4`) has all of them or none
//! in a row. Optional `true_<state>` columns (all of them) give the truth: `run` then prints the
//! RMS and maximum error of each state (of an angle, a state in rad, wrapped to (−π, π]) and
//! the NEES against χ² bounds.
//!
//! # The output log, and what round-trips
//!
//! The output has, row for row of the rows used, the input's `t`, input, measurement and
//! `true_*` cells unchanged (as read: the same numbers, the same empty cells), then the
//! estimate: each state by name, `sigma_<state>`, `nis_<sensor>` and `rejected_<sensor>`
//! (1 when the gate rejected the sample, 0 when fused, empty without a sample), and `nees` when
//! the truth is known. `run` reads its own output as input — it ignores the estimate columns —
//! and, with the same tuning, writes the same file again, byte for byte: numbers are written
//! in the shortest form that reads back to the same `f64`. Rows skipped with `--skip-bad-rows`
//! are not in the output, so the output is a clean log of the rows that were used.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use clap::Args;
use estimator_core::consistency::{bounds, mean_bounds};

use crate::entry::Entry;
use crate::plot::{Panel, Series};
use crate::registry::{Estimate, Info, Log, Model, Var};
use crate::table::{self, Table};
use crate::tuning::print_defaults;
use crate::CliError;

/// Arguments of `estimator run`.
#[derive(Debug, Clone, Args)]
pub struct RunArgs {
    /// The model (see `estimator list`).
    pub model: String,
    /// Input CSV log (`-`: standard input).
    #[arg(short, long, required_unless_present = "print_config")]
    pub input: Option<PathBuf>,
    /// Output CSV of the estimates (`-`: standard output).
    #[arg(short, long)]
    pub output: Option<PathBuf>,
    /// SVG plot of the estimates (and the errors against `true_*` columns with their 3σ).
    #[arg(long)]
    pub plot: Option<PathBuf>,
    /// Tuning TOML file (Q, R, initial P, gate).
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Override one tuning key, e.g. `--set r.range=0.1`; may repeat (after --config).
    #[arg(long, value_name = "KEY=VALUE")]
    pub set: Vec<String>,
    /// Probability of the χ² gate on every update (1: no gating); overrides the tuning.
    #[arg(long, value_name = "P")]
    pub gate: Option<f64>,
    /// Print the model's tuning keys with their defaults, as TOML, and exit.
    #[arg(long)]
    pub print_config: bool,
    /// Skip malformed rows, counting them in the summary, instead of stopping at the first.
    #[arg(long)]
    pub skip_bad_rows: bool,
}

/// Probability of the χ² bounds printed in the summary.
const BOUNDS_PROBABILITY: f64 = 0.95;

/// Where each of the model's columns is in a table.
struct Columns {
    inputs: Vec<usize>,
    sensors: Vec<Vec<usize>>,
    truth: Option<Vec<usize>>,
    /// Columns copied to the output: t, inputs, measurements, truth, in the input's order.
    carried: Vec<usize>,
    /// `true_*` columns of states this model does not have (ignored, with a note).
    ignored: Vec<String>,
}

/// The estimate columns `run` writes for `info` (ignored when read back).
fn estimate_columns(info: &Info, truth: bool) -> Vec<String> {
    let mut c: Vec<String> = info.states.iter().map(|s| s.name.clone()).collect();
    c.extend(info.states.iter().map(|s| format!("sigma_{}", s.name)));
    c.extend(info.sensors.iter().map(|s| format!("nis_{}", s.function)));
    c.extend(
        info.sensors
            .iter()
            .map(|s| format!("rejected_{}", s.function)),
    );
    if truth {
        c.push("nees".into());
    }
    c
}

/// Matches the table's header against the model.
fn columns(info: &Info, table: &Table) -> Result<Columns, CliError> {
    let file = &table.file;
    let need = |name: &str| {
        table.column(name).ok_or_else(|| {
            CliError::input(
                file,
                1,
                0,
                format!(
                    "missing column `{name}`: model `{}` reads {}",
                    info.name,
                    info.data_columns().join(", ")
                ),
            )
        })
    };
    let inputs = info
        .inputs
        .iter()
        .map(|v| need(&v.name))
        .collect::<Result<Vec<_>, _>>()?;
    let sensors = info
        .sensors
        .iter()
        .map(|s| {
            s.columns
                .iter()
                .chain(&s.extra)
                .map(|v| need(&v.name))
                .collect()
        })
        .collect::<Result<Vec<Vec<usize>>, _>>()?;
    let true_cols: Vec<Option<usize>> = info
        .states
        .iter()
        .map(|s| table.column(&format!("true_{}", s.name)))
        .collect();
    let truth = if true_cols.iter().all(Option::is_none) {
        None
    } else if let Some(i) = true_cols.iter().position(Option::is_none) {
        return Err(CliError::input(
            file,
            1,
            0,
            format!(
                "missing column `true_{}`: the truth needs every state's `true_` column",
                info.states[i].name
            ),
        ));
    } else {
        Some(true_cols.into_iter().flatten().collect::<Vec<_>>())
    };
    let mut carried = vec![0];
    for &c in inputs
        .iter()
        .chain(sensors.iter().flatten())
        .chain(truth.iter().flatten())
    {
        if !carried.contains(&c) {
            carried.push(c);
        }
    }
    // In the input's order, so the output starts with the input's own header.
    carried.sort_unstable();
    let estimates = estimate_columns(info, true);
    let mut ignored = Vec::new();
    for (i, c) in table.columns.iter().enumerate() {
        if carried.contains(&i) || estimates.contains(c) {
            continue;
        }
        if c.starts_with("true_") {
            ignored.push(c.clone());
            continue;
        }
        return Err(CliError::input(
            file,
            1,
            i + 1,
            format!(
                "unknown column `{c}`: model `{}` reads {}",
                info.name,
                info.data_columns().join(", ")
            ),
        ));
    }
    Ok(Columns {
        inputs,
        sensors,
        truth,
        carried,
        ignored,
    })
}

/// The log of the rows that are usable; the others are errors, or skipped with `skip`.
fn build_log(info: &Info, table: &mut Table, cols: &Columns, skip: bool) -> Result<Log, CliError> {
    let file = table.file.clone();
    let mut log = Log {
        t: Vec::new(),
        u: Vec::new(),
        z: Vec::new(),
        truth: cols.truth.as_ref().map(|_| Vec::new()),
    };
    let mut held: Vec<Option<f64>> = vec![None; cols.inputs.len()];
    let mut kept = Vec::with_capacity(table.rows.len());
    for row in std::mem::take(&mut table.rows) {
        let result = (|| -> Result<_, CliError> {
            let mut u = Vec::with_capacity(cols.inputs.len());
            let mut h = held.clone();
            for (j, &c) in cols.inputs.iter().enumerate() {
                if let Some(v) = row.cells[c] {
                    h[j] = Some(v);
                }
                u.push(h[j].ok_or_else(|| {
                    CliError::input(
                        &file,
                        row.line,
                        c + 1,
                        format!(
                            "input `{}` has no reading yet (an empty input cell holds the \
                             previous reading)",
                            info.inputs[j].name
                        ),
                    )
                })?);
            }
            let mut z = Vec::with_capacity(cols.sensors.len());
            for (j, cs) in cols.sensors.iter().enumerate() {
                let sensor = &info.sensors[j];
                let nz = sensor.columns.len();
                let cells: Vec<Option<f64>> = cs.iter().map(|&c| row.cells[c]).collect();
                let name = |k: usize| {
                    sensor
                        .columns
                        .iter()
                        .chain(&sensor.extra)
                        .nth(k)
                        .map_or("", |v| v.name.as_str())
                };
                if cells[..nz].iter().all(Option::is_none) {
                    z.push(None);
                } else if let Some(k) = cells.iter().position(Option::is_none) {
                    return Err(CliError::input(
                        &file,
                        row.line,
                        cs[k] + 1,
                        format!(
                            "sensor `{}` has a sample in this row but no `{}`",
                            sensor.function,
                            name(k)
                        ),
                    ));
                } else {
                    z.push(Some(cells.into_iter().flatten().collect::<Vec<f64>>()));
                }
            }
            let truth = match &cols.truth {
                None => None,
                Some(tc) => {
                    let mut x = Vec::with_capacity(tc.len());
                    for &c in tc {
                        x.push(row.cells[c].ok_or_else(|| {
                            CliError::input(
                                &file,
                                row.line,
                                c + 1,
                                format!("`{}` is empty", table.columns[c]),
                            )
                        })?);
                    }
                    Some(x)
                }
            };
            Ok((u, z, truth, h))
        })();
        match result {
            Ok((u, z, truth, h)) => {
                held = h;
                log.t.push(row.cells[0].unwrap_or(0.0));
                log.u.push(u);
                log.z.push(z);
                if let (Some(all), Some(x)) = (log.truth.as_mut(), truth) {
                    all.push(x);
                }
                kept.push(row);
            }
            Err(e) if skip => table.skipped.push((row.line, e.to_string())),
            Err(e) => return Err(e),
        }
    }
    table.rows = kept;
    if log.t.is_empty() {
        return Err(CliError::input(
            &file,
            0,
            0,
            "no data rows to run the filter on",
        ));
    }
    Ok(log)
}

/// Runs a model's filter over a log.
pub fn run(models: &[Entry], args: &RunArgs) -> Result<(), CliError> {
    let model = crate::entry::find(models, &args.model)?;
    let defaults = model.tuning();
    if args.print_config {
        return table::write_text(Path::new("-"), &print_defaults(&args.model, &defaults));
    }
    let tuning = defaults.load(args.config.as_deref(), &args.set, args.gate)?;
    let input = args
        .input
        .as_deref()
        .ok_or_else(|| CliError::Usage("run: --input is required".into()))?;
    let mut table = table::read(input, args.skip_bad_rows)?;
    let info = model.info();
    let cols = columns(info, &table)?;
    let log = build_log(info, &mut table, &cols, args.skip_bad_rows)?;
    let bar = crate::progress::bar(log.t.len() as u64, &format!("run {}", info.name));
    let estimates = model.run(&log, &tuning, &mut |k| {
        if k % 256 == 0 {
            bar.set_position(k as u64);
        }
    })?;
    bar.finish_and_clear();
    if let Some(out) = &args.output {
        write_output(out, info, &table, &cols, &estimates)?;
    }
    if let Some(svg) = &args.plot {
        crate::plot::write_svg(svg, &panels(info, &log, &estimates))?;
    }
    let summary = summary(model, &table, &cols, &log, &estimates)?;
    // The summary goes to standard error when the estimates go to standard output.
    if args.output.as_deref().is_some_and(crate::is_stdout) {
        eprint!("{summary}");
        Ok(())
    } else {
        table::write_text(Path::new("-"), &summary)
    }
}

fn write_output(
    out: &Path,
    info: &Info,
    table: &Table,
    cols: &Columns,
    estimates: &[Estimate],
) -> Result<(), CliError> {
    let mut header: Vec<String> = cols
        .carried
        .iter()
        .map(|&c| table.columns[c].clone())
        .collect();
    header.extend(estimate_columns(info, cols.truth.is_some()));
    let rows: Vec<Vec<Option<f64>>> = table
        .rows
        .iter()
        .zip(estimates)
        .map(|(row, e)| {
            let mut r: Vec<Option<f64>> = cols.carried.iter().map(|&c| row.cells[c]).collect();
            r.extend(e.x.iter().map(|&v| Some(v)));
            r.extend(e.sigma.iter().map(|&v| Some(v)));
            r.extend(e.nis.iter().map(|n| n.map(|n| n.0)));
            r.extend(e.nis.iter().map(|n| n.map(|n| f64::from(u8::from(n.1)))));
            if cols.truth.is_some() {
                r.push(e.nees);
            }
            r
        })
        .collect();
    table::write(out, &header, &rows)
}

/// The error estimate − truth; for an angle (unit `rad`) wrapped to (−π, π], so a yaw of
/// 179° against a true −179° is 2° off, not 358°.
fn error(state: &Var, estimate: f64, truth: f64) -> f64 {
    let e = estimate - truth;
    if state.unit != "rad" {
        return e;
    }
    let tau = std::f64::consts::TAU;
    let w = e - tau * (e / tau).round();
    if w <= -std::f64::consts::PI {
        w + tau
    } else {
        w
    }
}

/// The plot: one panel per state, the error with ±3σ when the truth is known, otherwise the
/// estimate with ±3σ.
fn panels(info: &Info, log: &Log, estimates: &[Estimate]) -> Vec<Panel> {
    info.states
        .iter()
        .enumerate()
        .map(|(i, s)| {
            let pts = |f: &dyn Fn(usize, &Estimate) -> f64| -> Vec<(f64, f64)> {
                estimates
                    .iter()
                    .enumerate()
                    .map(|(k, e)| (log.t[k], f(k, e)))
                    .collect()
            };
            match &log.truth {
                Some(truth) => Panel::new(
                    &format!("{}: error (estimate − truth) and ±3σ", s.name),
                    "t (s)",
                    &format!("{} ({})", s.name, s.unit),
                    vec![
                        Series::line("error", pts(&|k, e| error(s, e.x[i], truth[k][i]))),
                        Series::plus_minus("±3σ", pts(&|_, e| 3.0 * e.sigma[i])),
                    ],
                ),
                None => Panel::new(
                    &format!("{}: estimate and ±3σ", s.name),
                    "t (s)",
                    &format!("{} ({})", s.name, s.unit),
                    vec![
                        Series::line("estimate", pts(&|_, e| e.x[i])),
                        Series::band(
                            "±3σ",
                            pts(&|_, e| e.x[i] + 3.0 * e.sigma[i]),
                            pts(&|_, e| e.x[i] - 3.0 * e.sigma[i]),
                        ),
                    ],
                ),
            }
        })
        .collect()
}

/// The summary: rows, skipped rows, NIS per sensor, and with the truth the errors and NEES.
fn summary(
    model: &dyn Model,
    table: &Table,
    cols: &Columns,
    log: &Log,
    estimates: &[Estimate],
) -> Result<String, CliError> {
    let info = model.info();
    let mut s = String::new();
    let (t0, t1) = (log.t[0], log.t[log.t.len() - 1]);
    let _ = writeln!(
        s,
        "{}: {} rows used, t = {t0:.3} … {t1:.3} s, {} rows skipped",
        info.name,
        estimates.len(),
        table.skipped.len()
    );
    for (line, reason) in table.skipped.iter().take(5) {
        let _ = writeln!(s, "  skipped line {line}: {reason}");
    }
    if table.skipped.len() > 5 {
        let _ = writeln!(s, "  … and {} more", table.skipped.len() - 5);
    }
    if !cols.ignored.is_empty() {
        let _ = writeln!(
            s,
            "ignored columns (no such state): {}",
            cols.ignored.join(", ")
        );
    }
    let p = BOUNDS_PROBABILITY;
    let _ = writeln!(
        s,
        "NIS per sensor (mean over the fused samples, {:.0}% χ² bounds of that mean):",
        p * 100.0
    );
    // ANCHOR: cli_nis_summary
    for (j, sensor) in info.sensors.iter().enumerate() {
        let dof = sensor.columns.len();
        let all: Vec<(f64, bool)> = estimates.iter().filter_map(|e| e.nis[j]).collect();
        let fused: Vec<f64> = all.iter().filter(|n| !n.1).map(|n| n.0).collect();
        let rejected = all.len() - fused.len();
        if fused.is_empty() {
            let _ = writeln!(
                s,
                "  {:<14} {} samples, {rejected} rejected, none fused",
                sensor.function,
                all.len()
            );
            continue;
        }
        let mean = fused.iter().sum::<f64>() / fused.len() as f64;
        let b = mean_bounds(dof, fused.len(), p)?;
        let _ = writeln!(
            s,
            "  {:<14} {} samples, {rejected} rejected, mean NIS {mean:.3} (dof {dof}), bounds [{:.3}, {:.3}]: {}",
            sensor.function,
            all.len(),
            b.lower,
            b.upper,
            if b.contains(mean) { "inside" } else { "OUTSIDE" }
        );
    }
    // ANCHOR_END: cli_nis_summary
    if let Some(line) = estimates.last().and_then(|e| model.report(e)) {
        let _ = writeln!(s, "{line}");
    }
    let Some(truth) = &log.truth else {
        return Ok(s);
    };
    let _ = writeln!(
        s,
        "errors against the true_* columns (estimate − truth):\n  {:<8} {:>12} {:>12} {:>12} {:>9}",
        "state", "RMS", "max |e|", "RMS σ", "|e|≤3σ"
    );
    let n = estimates.len() as f64;
    for (i, st) in info.states.iter().enumerate() {
        let e: Vec<f64> = estimates
            .iter()
            .zip(truth)
            .map(|(e, x)| error(st, e.x[i], x[i]))
            .collect();
        let rms = (e.iter().map(|v| v * v).sum::<f64>() / n).sqrt();
        let max = e.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        let rms_sigma = (estimates.iter().map(|e| e.sigma[i].powi(2)).sum::<f64>() / n).sqrt();
        let within = estimates
            .iter()
            .zip(&e)
            .filter(|(est, err)| err.abs() <= 3.0 * est.sigma[i])
            .count() as f64
            / n;
        let _ = writeln!(
            s,
            "  {:<8} {rms:>12.6} {max:>12.6} {rms_sigma:>12.6} {:>8.2}%  ({})",
            st.name,
            within * 100.0,
            st.unit
        );
    }
    // ANCHOR: cli_nees_summary
    let nees: Vec<f64> = estimates.iter().filter_map(|e| e.nees).collect();
    let dof = info.states.len();
    let mean = nees.iter().sum::<f64>() / nees.len() as f64;
    let single = bounds(dof, p)?;
    let inside = nees.iter().filter(|&&v| single.contains(v)).count();
    // Successive steps are strongly correlated, so a bound on one run's time average would
    // claim far more than it knows; the per-step fraction and the mean are what one run shows.
    // Monte Carlo over seeds (`simulate --seed`) gives the averages their χ² bounds.
    let _ = writeln!(
        s,
        "NEES (dof {dof}): mean {mean:.3} (a consistent filter: {dof}); {:.1}% of the steps \
         inside the {:.0}% χ² bounds [{:.3}, {:.3}] (a consistent filter: {:.0}%)",
        100.0 * inside as f64 / nees.len() as f64,
        p * 100.0,
        single.lower,
        single.upper,
        p * 100.0,
    );
    // ANCHOR_END: cli_nees_summary
    Ok(s)
}
