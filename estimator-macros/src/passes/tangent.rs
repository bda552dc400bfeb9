//! The Jacobians of a model whose state has rotation fields, in the coordinates of its error
//! (tangent) space: a rotation's error is the 3-vector δθ of q ⊗ Exp(δθ).
//!
//! The Jacobians are first taken in the stored components (a rotation's w, i, j, k), then
//! contracted with the tangent maps at the nominal point (see `estimator_core::rotation`):
//! columns with E(q) = ∂(q ⊗ Exp(δθ))/∂δθ (4×3) at the state's rotation, rows of a process with
//! M(q′) = ∂ Log(q′⁻¹ ⊗ q)/∂q (3×4) at the predicted rotation. So F = M ∂f/∂q E, G = M ∂f/∂u,
//! H = ∂h/∂q E; every other block passes through.

use crate::ir::{Graph, Id};
use crate::model::{FnKind, Shape, Struct};
use crate::passes::lower::rotation::{local_jacobian, retract_jacobian};
use crate::passes::JacobianIr;

/// Σ_m a_m b_m.
fn dot(g: &mut Graph, a: &[Id], b: &[Id]) -> Id {
    let mut acc = g.constant(0.0);
    for (&x, &y) in a.iter().zip(b) {
        let p = g.mul(x, y);
        acc = g.add(acc, p);
    }
    acc
}

/// One row (over the stored state components) in tangent columns.
fn columns(g: &mut Graph, state: &Struct, row: &[Id]) -> Vec<Id> {
    let mut out = Vec::with_capacity(state.tangent_dim());
    let mut s = 0;
    for l in &state.leaves {
        let len = l.field.shape.len();
        if l.field.shape == Shape::Rotation {
            let q = [
                g.sym(s as u32),
                g.sym(s as u32 + 1),
                g.sym(s as u32 + 2),
                g.sym(s as u32 + 3),
            ];
            let e = retract_jacobian(g, q);
            for j in 0..3 {
                let col: Vec<Id> = e.iter().map(|r| r[j]).collect();
                out.push(dot(g, &row[s..s + 4], &col));
            }
        } else {
            out.extend_from_slice(&row[s..s + len]);
        }
        s += len;
    }
    out
}

/// The rows of a process Jacobian (one per stored output) as rows of the tangent outputs.
fn rows(g: &mut Graph, state: &Struct, outputs: &[Id], rows: &[Vec<Id>]) -> Vec<Vec<Id>> {
    let mut out = Vec::with_capacity(state.tangent_dim());
    let mut s = 0;
    for l in &state.leaves {
        let len = l.field.shape.len();
        if l.field.shape == Shape::Rotation {
            let y = [outputs[s], outputs[s + 1], outputs[s + 2], outputs[s + 3]];
            let m = local_jacobian(g, y);
            let width = rows.first().map_or(0, Vec::len);
            for mk in &m {
                let row: Vec<Id> = (0..width)
                    .map(|c| {
                        let col: Vec<Id> = rows[s..s + 4].iter().map(|r| r[c]).collect();
                        dot(g, mk, &col)
                    })
                    .collect();
                out.push(row);
            }
        } else {
            out.extend(rows[s..s + len].iter().cloned());
        }
        s += len;
    }
    out
}

/// Contract the Jacobians of one function in place (`[F, G]` of a process, `[H]` of a
/// measurement), their names to the tangent's.
pub fn contract(
    g: &mut Graph,
    state: &Struct,
    outputs: &[Id],
    kind: FnKind,
    jacobians: &mut [JacobianIr],
) {
    let names = state.tangent_names();
    for (k, j) in jacobians.iter_mut().enumerate() {
        let by_state = k == 0;
        if by_state {
            j.rows = j.rows.iter().map(|r| columns(g, state, r)).collect();
            j.col_names = names.clone();
        }
        if kind == FnKind::Process {
            j.rows = rows(g, state, outputs, &j.rows);
            j.row_names = names.clone();
        }
    }
}
