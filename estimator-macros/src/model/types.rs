//! The types of the model language: f64, nalgebra's fixed-size aliases, `SVector`/`SMatrix`
//! with literal or `usize` const sizes, and the module's structs.

use syn::{Expr, Type};

use super::{Const, Shape, Ty};

/// Names of nalgebra's fixed-size aliases → shape. `None` for other names.
pub fn alias_shape(name: &str) -> Option<Shape> {
    let digit = |s: &str| s.parse::<usize>().ok().filter(|n| (1..=6).contains(n));
    if let Some(n) = name.strip_prefix("RowVector").and_then(digit) {
        return Some(Shape::Matrix(1, n));
    }
    if let Some(n) = name.strip_prefix("Vector").and_then(digit) {
        return Some(Shape::Matrix(n, 1));
    }
    if let Some(rest) = name.strip_prefix("Matrix") {
        if let Some(n) = digit(rest) {
            return Some(Shape::Matrix(n, n));
        }
        if let Some((r, c)) = rest.split_once('x') {
            if let (Some(r), Some(c)) = (digit(r), digit(c)) {
                return Some(Shape::Matrix(r, c));
            }
        }
    }
    None
}

const SUPPORTED_TYPES: &str = "supported types are f64, Vector1..Vector6<f64>, RowVector1..6<f64>, \
     Matrix1..Matrix6<f64>, MatrixRxC<f64>, SVector<f64, N>, SMatrix<f64, R, C>, UnitQuaternion<f64> \
     (a rotation) and structs of this module";

/// Resolve a dimension argument: a literal or a `usize` const of the module.
fn dimension(arg: &syn::GenericArgument, consts: &[Const]) -> Option<usize> {
    match arg {
        syn::GenericArgument::Const(Expr::Lit(l)) => match &l.lit {
            syn::Lit::Int(i) => i.base10_parse().ok(),
            _ => None,
        },
        syn::GenericArgument::Const(Expr::Path(p)) => p
            .path
            .get_ident()
            .and_then(|id| consts.iter().find(|c| c.ident == *id))
            .and_then(|c| c.int),
        syn::GenericArgument::Type(Type::Path(p)) => p
            .path
            .get_ident()
            .and_then(|id| consts.iter().find(|c| c.ident == *id))
            .and_then(|c| c.int),
        syn::GenericArgument::Const(Expr::Block(b)) => match b.block.stmts.as_slice() {
            [syn::Stmt::Expr(Expr::Lit(l), None)] => match &l.lit {
                syn::Lit::Int(i) => i.base10_parse().ok(),
                _ => None,
            },
            _ => None,
        },
        _ => None,
    }
}

fn is_f64(arg: &syn::GenericArgument) -> bool {
    matches!(arg, syn::GenericArgument::Type(Type::Path(p)) if p.path.is_ident("f64"))
}

/// The shape named by a path segment such as `Vector3<f64>` or `SMatrix<f64, 2, 3>`. Used for
/// types and for constructor paths (`Vector3::new`, `SVector::<f64, 4>::zeros`).
pub fn segment_shape(seg: &syn::PathSegment, consts: &[Const]) -> Option<Result<Shape, String>> {
    let name = seg.ident.to_string();
    let args: Vec<&syn::GenericArgument> = match &seg.arguments {
        syn::PathArguments::AngleBracketed(a) => a.args.iter().collect(),
        _ => Vec::new(),
    };
    if let Some(shape) = alias_shape(&name) {
        if args.len() > 1 || args.first().is_some_and(|a| !is_f64(a)) {
            return Some(Err(format!("`{name}` must hold f64: write `{name}<f64>`")));
        }
        return Some(Ok(shape));
    }
    match name.as_str() {
        "UnitQuaternion" => Some(match args.as_slice() {
            [t] if is_f64(t) => Ok(Shape::Rotation),
            // A constructor path: `UnitQuaternion::from_scaled_axis(v)`.
            [] => Ok(Shape::Rotation),
            _ => Err("a rotation holds f64: write `UnitQuaternion<f64>`".into()),
        }),
        "SVector" => Some(match args.as_slice() {
            [t, n] if is_f64(t) => dimension(n, consts)
                .map(|n| Shape::Matrix(n, 1))
                .ok_or_else(|| {
                    "the size of an SVector must be an integer literal or a usize const of this module"
                        .to_owned()
                }),
            [] => Err("write the size: `SVector<f64, N>`".into()),
            _ => Err("write `SVector<f64, N>`".into()),
        }),
        "SMatrix" => Some(match args.as_slice() {
            [t, r, c] if is_f64(t) => match (dimension(r, consts), dimension(c, consts)) {
                (Some(r), Some(c)) => Ok(Shape::Matrix(r, c)),
                _ => Err(
                    "the sizes of an SMatrix must be integer literals or usize consts of this module"
                        .into(),
                ),
            },
            [] => Err("write the sizes: `SMatrix<f64, R, C>`".into()),
            _ => Err("write `SMatrix<f64, R, C>`".into()),
        }),
        _ => None,
    }
}

/// A type as the user wrote it, without the spaces token printing puts in (`Vec<f64>`).
pub fn show(ty: &Type) -> String {
    let s = quote::quote!(#ty).to_string();
    s.replace(" < ", "<")
        .replace("< ", "<")
        .replace(" >", ">")
        .replace(" :: ", "::")
        .replace(" ,", ",")
        .replace("& ", "&")
        .replace(" ;", ";")
        .replace("[ ", "[")
        .replace(" ]", "]")
}

/// Parse a type; `structs` are the struct names of the module.
pub fn parse_type(ty: &Type, structs: &[String], consts: &[Const]) -> Result<Ty, syn::Error> {
    match ty {
        Type::Reference(r) => {
            if r.mutability.is_some() {
                return Err(syn::Error::new_spanned(
                    r,
                    "`&mut` arguments are not supported: model functions are pure; take `&T` or `T`",
                ));
            }
            parse_type(&r.elem, structs, consts)
        }
        Type::Paren(p) => parse_type(&p.elem, structs, consts),
        Type::Path(p) if p.qself.is_none() => {
            let Some(seg) = p.path.segments.last() else {
                return Err(syn::Error::new_spanned(ty, "empty type"));
            };
            if p.path.is_ident("f64") {
                return Ok(Ty::Shape(Shape::Scalar));
            }
            if p.path.is_ident("f32") {
                return Err(syn::Error::new_spanned(
                    ty,
                    "models compute in f64: write `f64` instead of `f32`",
                ));
            }
            if let Some(r) = segment_shape(seg, consts) {
                return r.map(Ty::Shape).map_err(|m| syn::Error::new_spanned(ty, m));
            }
            let name = seg.ident.to_string();
            if p.path.segments.len() == 1 && structs.contains(&name) {
                return Ok(Ty::Struct(name));
            }
            Err(syn::Error::new_spanned(
                ty,
                format!("unsupported type `{}`: {SUPPORTED_TYPES}", show(ty)),
            ))
        }
        _ => Err(syn::Error::new_spanned(
            ty,
            format!("unsupported type `{}`: {SUPPORTED_TYPES}", show(ty)),
        )),
    }
}

pub(super) fn strip_ref(ty: &Type) -> Type {
    match ty {
        Type::Reference(r) => strip_ref(&r.elem),
        t => t.clone(),
    }
}
