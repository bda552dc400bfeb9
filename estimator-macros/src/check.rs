//! Cross-cutting checks over the parsed model: which struct is the state and which the input,
//! argument and return types of the model functions, noise declarations, name clashes. All
//! errors are collected; the checked model is only produced when there are none.

use proc_macro2::Span;
use quote::format_ident;
use syn::Ident;

use crate::diag::{Errors, Site};
use crate::model::{Field, FnKind, Function, Model, Shape, Struct, Ty};

/// A model that passed every check.
pub struct Checked<'m> {
    /// The parsed model.
    pub model: &'m Model,
    /// The state struct.
    pub state: &'m Struct,
    /// The input struct of the process, if it takes one.
    pub input: Option<&'m Struct>,
    /// The `#[process]` function.
    pub process: Option<&'m Function>,
    /// The `#[measurement]` functions.
    pub measurements: Vec<&'m Function>,
}

/// CamelCase of a snake_case name: `gnss_position` → `GnssPosition`.
pub fn camel(name: &str) -> String {
    name.split('_')
        .filter(|s| !s.is_empty())
        .map(|s| {
            let mut c = s.chars();
            c.next()
                .map(|f| f.to_uppercase().chain(c).collect::<String>())
                .unwrap_or_default()
        })
        .collect()
}

/// The unit struct generated for a model function.
pub fn type_ident(f: &Function) -> Ident {
    format_ident!("{}", camel(&f.ident.to_string()), span = f.ident.span())
}

/// The parameter struct generated for a model function.
pub fn params_ident(f: &Function) -> Ident {
    format_ident!(
        "{}Params",
        camel(&f.ident.to_string()),
        span = f.ident.span()
    )
}

/// Index of the first runtime parameter among a function's arguments.
/// A process whose second argument is a struct takes it as its input (whether or not that
/// struct is a valid input; that is checked separately).
pub fn first_param(f: &Function) -> usize {
    match (f.kind, f.args.get(1).map(|a| &a.ty)) {
        (FnKind::Process, Some(Ty::Struct(_))) => 2,
        _ => 1,
    }
}

fn noise_len_ok(spec: &crate::model::NoiseSpec, shape: Shape, errors: &mut Errors, what: &str) {
    let n = spec.stds.len();
    if n != 1 && n != shape.tangent_len() {
        errors.at(
            spec.site,
            format!(
                "{what} gives {n} standard deviations for a field of {} components{}: give one for all, or one per component",
                shape.tangent_len(),
                if shape == Shape::Rotation { " (a rotation's error has three)" } else { "" }
            ),
        );
    }
}

/// Run every check.
pub fn check<'m>(model: &'m Model, errors: &mut Errors) -> Option<Checked<'m>> {
    let process: Vec<&Function> = model
        .functions
        .iter()
        .filter(|f| f.kind == FnKind::Process)
        .collect();
    let measurements: Vec<&Function> = model.measurements().collect();
    if process.len() > 1 {
        for p in &process[1..] {
            errors.at(
                p.ident.span(),
                "a model has one #[process] function; this is a second one",
            );
        }
    }
    let process = process.first().copied();
    if process.is_none() && measurements.is_empty() {
        if model.rejected > 0 {
            // The model functions were rejected with their own errors.
            return None;
        }
        errors.at(
            model.module.ident.span(),
            "a model needs a #[process] function or at least one #[measurement] function",
        );
        return None;
    }

    // The state type: the first argument of every model function.
    let mut state: Option<&Struct> = None;
    for f in process.iter().copied().chain(measurements.iter().copied()) {
        let first = f.args.first();
        match first.map(|a| &a.ty) {
            Some(Ty::Struct(name)) => match model.struct_named(name) {
                Some(s) => match state {
                    None => state = Some(s),
                    Some(prev) if prev.ident == s.ident => {}
                    Some(prev) => errors.at(
                        first.map_or(Site::from(f.ident.span()), |a| a.site),
                        format!(
                            "every model function takes the same state type first; this one takes `{}` but others take `{}`",
                            s.ident, prev.ident
                        ),
                    ),
                },
                None => errors.at(f.ident.span(), "unknown state struct"),
            },
            _ => errors.at(
                first.map_or(Site::from(f.ident.span()), |a| a.site),
                "the first argument of a model function is the state: `x: &State`, with `State` a struct of this module",
            ),
        }
    }
    let state = state?;
    let mut used: Vec<&Struct> = vec![state];

    // The process: (x: &State, u: &Input, params…) -> State.
    let mut input = None;
    if let Some(p) = process {
        if let Some(a) = p.args.get(1) {
            if let Ty::Struct(name) = &a.ty {
                if state.ident == name {
                    errors.at(a.site, "the second argument of the process is the input, a struct other than the state");
                } else if let Some(s) = model.struct_named(name) {
                    input = Some(s);
                    used.push(s);
                }
            }
        }
        match &p.ret {
            Ty::Struct(n) if state.ident == n => {}
            _ => errors.at(
                p.ret_site,
                format!("the process returns the next state: `-> {}`", state.ident),
            ),
        }
    }
    for f in process.iter().copied().chain(measurements.iter().copied()) {
        let start = first_param(f);
        for a in f.args.iter().skip(start) {
            if let Ty::Struct(n) = &a.ty {
                // A struct of parameters groups them; the state is not one.
                match model.struct_named(n) {
                    Some(s) if s.ident != state.ident => {
                        if !used.iter().any(|u| u.ident == s.ident) {
                            used.push(s);
                        }
                    }
                    _ => errors.at(
                        a.site,
                        format!("runtime parameters are f64, fixed-size nalgebra types or a struct of them; `{n}` is the state (the state comes first{})",
                            if f.kind == FnKind::Process { ", then the input" } else { "" }),
                    ),
                }
            }
        }
        if f.kind == FnKind::Measurement {
            match &f.ret {
                Ty::Shape(Shape::Matrix(_, c)) if *c != 1 => errors.at(
                    f.ret_site,
                    "a measurement returns f64, a column vector or a struct of this module",
                ),
                Ty::Shape(Shape::Rotation) => errors.at(
                    f.ret_site,
                    "a measurement returns f64, a column vector or a struct of this module, not a rotation: return the vector it rotates, or the components you measure",
                ),
                Ty::Struct(n) => {
                    if let Some(s) = model.struct_named(n) {
                        if s.has_rotation() {
                            errors.at(
                                f.ret_site,
                                format!("a measurement's value is a vector of numbers, but `{n}` holds a rotation: return the components you measure"),
                            );
                        }
                        used.push(s);
                    }
                }
                _ => {}
            }
            let len = match &f.ret {
                Ty::Shape(s) => s.len(),
                Ty::Struct(n) => model.struct_named(n).map_or(1, Struct::dim),
            };
            if let crate::model::Angle::Components(c) = &f.angle {
                for &(i, span) in c.iter().filter(|(i, _)| *i >= len) {
                    errors.at(
                        span,
                        format!(
                            "`{}` has no component {i}: its z has {len} components, 0 to {}",
                            f.ident,
                            len.saturating_sub(1)
                        ),
                    );
                }
            }
            if let Some(spec) = &f.noise {
                let n = spec.stds.len();
                if n != 1 && n != len {
                    errors.at(
                        spec.site,
                        format!("#[measurement(std = …)] gives {n} standard deviations for a measurement of {len} components: give one for all, or one per component"),
                    );
                }
            }
        }
    }
    // The structs these embed are used too (their errors are reported).
    let mut k = 0;
    while k < used.len() {
        for e in model.embedded(&used[k].ident.to_string()) {
            if !used.iter().any(|u| u.ident == e.ident) {
                used.push(e);
            }
        }
        k += 1;
    }
    // Another model's struct whose fields this model cannot read cannot be used.
    for s in used.iter().filter(|s| s.origin.is_some()) {
        if let (Some((k, own)), Some(first)) = (&s.origin, s.errors.first()) {
            let path = model
                .origin(crate::model::Ns::Imported(*k))
                .unwrap_or_default();
            errors.at(
                s.ident.span(),
                format!("`{own}` of model `{path}` cannot be used here: {first}"),
            );
        }
    }
    for s in used.iter().filter(|s| s.origin.is_none()) {
        for e in &s.errors {
            errors.list.push(e.clone());
        }
        if !s.bad_fields.is_empty() {
            errors.stubs.push(s.ident.to_string());
        }
        if s.fields.is_empty() && s.errors.is_empty() {
            errors.at(s.ident.span(), format!("`{}` has no fields", s.ident));
        }
    }

    // A state with rotations is filtered as a nominal state copied into the parameters of each
    // step (`At`): it and the input derive Clone.
    if state.has_rotation() {
        for s in std::iter::once(state).chain(input) {
            if !s.clone && s.origin.is_none() {
                errors.at(
                    s.ident.span(),
                    format!("`{}` is copied into every step of a state with rotations (`estimator_core::rotation::At`): add `#[derive(Debug, Clone, Copy, PartialEq)]`", s.ident),
                );
            }
        }
    }
    // Noise declarations: white noise on inputs, random walks on states.
    // A random walk on a component of the state, declared on the state or on a struct it
    // embeds or is, needs the step length.
    // (Another model's state used as this one's is checked only when this model has a process
    // of its own.)
    let no_dt = process.is_none_or(|p| p.dt_arg().is_none());
    if no_dt && (state.origin.is_none() || process.is_some()) {
        let own: Vec<&Field> = if state.origin.is_some() {
            state.leaves.iter().map(|l| &l.field).collect()
        } else {
            state
                .leaves
                .iter()
                .filter(|l| !l.path.is_empty())
                .map(|l| &l.field)
                .collect()
        };
        for spec in own.iter().filter_map(|f| f.random_walk.as_ref()) {
            errors.at(spec.site, "a random walk grows with the step length: the #[process] function needs a runtime parameter `dt: f64` (or another f64 argument marked `#[dt]`)");
        }
    }
    // Each struct's own declarations; an imported struct's were checked in its model.
    for s in model.structs.iter().filter(|s| s.origin.is_none()) {
        // A struct the state embeds declares random walks of the state too.
        let is_state = s.ident == state.ident
            || model
                .embedded(&state.ident.to_string())
                .iter()
                .any(|e| e.ident == s.ident);
        let is_input = input.is_some_and(|i| i.ident == s.ident);
        for f in &s.fields {
            if f.shape == Shape::Rotation && f.angle {
                errors.at(
                    f.ident.span(),
                    format!("`{}` is a rotation: #[angle] marks f64 angles (a rotation's error is a rotation vector, never wrapped)", f.ident),
                );
            }
            if is_input && f.shape == Shape::Rotation {
                errors.at(
                    f.ident.span(),
                    format!("`{}` is a rotation in the process input `{}`: an input is a vector of readings with white noise; pass a rotation as a runtime parameter", f.ident, s.ident),
                );
            }
            if let Some(spec) = &f.noise {
                if !is_input {
                    errors.at(spec.site, format!("#[noise] declares white noise on an input field, but `{}` is not the process input{}", s.ident,
                        if is_state { "; for noise driving a state use #[random_walk(std = σ)]" } else { "" }));
                }
                noise_len_ok(spec, f.shape, errors, "#[noise(std = …)]");
            }
            if let Some(spec) = &f.random_walk {
                if !is_state {
                    errors.at(spec.site, format!("#[random_walk] declares noise driving a state, but `{}` is not the state{}", s.ident,
                        if is_input { "; for white noise on an input use #[noise(std = σ)]" } else { "" }));
                } else if process.is_none_or(|p| p.dt_arg().is_none()) {
                    errors.at(spec.site, "a random walk grows with the step length: the #[process] function needs a runtime parameter `dt: f64` (or another f64 argument marked `#[dt]`)");
                }
                noise_len_ok(spec, f.shape, errors, "#[random_walk(std = …)]");
            }
        }
        // Field names become offset constants (upper case): they must not clash with DIM, NAMES
        // or each other.
        // The fields of embedded structs get their own constants, under their own names.
        if used.iter().any(|u| u.ident == s.ident) {
            // Each name, with the field embedding it (if it comes from an embedded struct).
            let mut named: Vec<(&Ident, Option<&Ident>)> = Vec::new();
            for f in &s.fields {
                named.push((&f.ident, None));
                if f.embed.is_some() {
                    named.extend(
                        s.leaves
                            .iter()
                            .filter(|l| l.path.first() == Some(&f.ident))
                            .map(|l| (&l.field.ident, Some(&f.ident))),
                    );
                }
            }
            let show = |id: &Ident, by: Option<&Ident>| match by {
                Some(e) => format!("`{id}` (of the #[flatten] field `{e}`)"),
                None => format!("`{id}`"),
            };
            for (k, &(id, by)) in named.iter().enumerate() {
                let up = id.to_string().to_uppercase();
                if up == "DIM" || up == "NAMES" || up == "UNITS" {
                    errors.at(id.span(), format!("field `{id}` would clash with the generated constant `{}::{up}`; rename it", s.ident));
                }
                if let Some(&(g, other)) = named[..k]
                    .iter()
                    .find(|(g, _)| g.to_string().to_uppercase() == up)
                {
                    let note = if by.is_some() || other.is_some() {
                        " (the fields of a #[flatten] struct keep their names)"
                    } else {
                        ""
                    };
                    errors.at(id.span(), format!("fields {} and {} would both generate the offset constant `{}::{up}`; rename one{note}", show(g, other), show(id, by), s.ident));
                }
            }
        }
    }
    if let Some(p) = process {
        if let Some(dt) = p.dt_arg() {
            if dt.ty != Ty::Shape(Shape::Scalar) {
                errors.at(
                    dt.site,
                    format!("`{}` is the step length: it must be `f64`", dt.ident),
                );
            }
        }
    }

    // Generated names must not clash with the module's items.
    let mut generated: Vec<(String, Span)> = Vec::new();
    for f in process.iter().copied().chain(measurements.iter().copied()) {
        let mut ids = vec![type_ident(f)];
        if f.args.len() > first_param(f) {
            ids.push(params_ident(f));
        }
        for id in ids {
            let name = id.to_string();
            if model.item_names.iter().any(|i| *i == name) {
                errors.at(
                    f.ident.span(),
                    format!("`#[model]` generates `{name}` for `{}`, but the module already has an item of that name; rename one", f.ident),
                );
            }
            if let Some((_, _)) = generated.iter().find(|(n, _)| *n == name) {
                errors.at(
                    f.ident.span(),
                    format!("two model functions would generate `{name}`; rename one"),
                );
            }
            generated.push((name, f.ident.span()));
        }
    }
    if let Some(clash) = model.item_names.iter().find(|i| *i == "SYMBOLIC") {
        errors.at(
            clash.span(),
            "`#[model]` generates `SYMBOLIC`; the module already has an item of that name",
        );
    }

    // Returned even when there are errors, so that lowering reports the errors of the bodies in
    // the same round; nothing is emitted unless there are none.
    Some(Checked {
        model,
        state,
        input,
        process,
        measurements,
    })
}

#[cfg(test)]
mod tests {
    use super::camel;

    #[test]
    fn camel_case() {
        assert_eq!(camel("step"), "Step");
        assert_eq!(camel("gnss_position"), "GnssPosition");
        assert_eq!(camel("range2"), "Range2");
    }
}
