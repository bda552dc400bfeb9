//! Helpers shared by the chapters' checks: central finite differences, against which the
//! listings' and the generated Jacobians are compared.
#![allow(non_snake_case)]

use estimator_core::check::{self, CheckOptions};
use estimator_core::nalgebra::{SMatrix, SVector};

/// Central finite-difference Jacobian of `f` at `x`, step h = ε^(1/3) · max(1, |x_j|): the
/// runtime's [`check::central_jacobian`] at its default step, the one the Jacobian self-check
/// uses.
pub fn central_jacobian<const N: usize, const M: usize>(
    f: impl Fn(&SVector<f64, N>) -> SVector<f64, M>,
    x: &SVector<f64, N>,
) -> SMatrix<f64, M, N> {
    check::central_jacobian(f, x, CheckOptions::default().relative_step)
}
