//! The checks and the shared linear algebra of the filters: input and result checks, the
//! symmetrisation of covariances, and the Joseph-form update used by the EKF and the linear KF.
#![allow(non_snake_case)]

use nalgebra::{Cholesky, Dim, IsContiguous, Matrix, RawStorage, SMatrix, SVector};

use crate::error::{Error, Result};
use crate::model::{Measurement, Process, ProcessNoise};
use crate::Innovation;

/// Relative tolerance of the symmetry checks on covariance matrices given by the user.
const SYMMETRY_RTOL: f64 = 1e-9;

/// Checks the input and the diagonal process noise of a prediction, and returns the random-walk
/// share of Q, diag(`noise.random_walk`) · dt, if any random walk is nonzero. Shared by
/// [`Ekf::predict`] and the UKF's `predict`.
pub(crate) fn check_process_noise<M: Process<NX, NU>, const NX: usize, const NU: usize>(
    model: &M,
    u: &SVector<f64, NU>,
    params: &M::Params,
    noise: &ProcessNoise<NX, NU>,
) -> Result<Option<SMatrix<f64, NX, NX>>> {
    check_finite(u, "input u")?;
    check_variances(&noise.input_variance, "input noise variance")?;
    check_variances(&noise.random_walk, "random-walk intensity")?;
    if noise.random_walk.iter().all(|&q| q == 0.0) {
        return Ok(None);
    }
    let dt = model.step_length(params).ok_or(Error::InvalidArgument {
        what: "process noise",
        reason: "random walks need a step length `dt`, and the model has none",
    })?;
    if !(dt.is_finite() && dt >= 0.0) {
        return Err(Error::InvalidArgument {
            what: "step length dt",
            reason: "must be finite and nonnegative",
        });
    }
    Ok(Some(SMatrix::from_diagonal(&(noise.random_walk * dt))))
}

/// Multiplications by a measurement Jacobian H: dense, or through a model's structural zeros.
pub(crate) trait HProducts<const NX: usize, const NZ: usize> {
    /// H M.
    fn h_mul<const C: usize>(
        &self,
        H: &SMatrix<f64, NZ, NX>,
        M: &SMatrix<f64, NX, C>,
    ) -> SMatrix<f64, NZ, C>;
    /// M Hᵀ.
    fn mul_ht<const C: usize>(
        &self,
        M: &SMatrix<f64, C, NX>,
        H: &SMatrix<f64, NZ, NX>,
    ) -> SMatrix<f64, C, NZ>;
}

/// Dense products, for a Jacobian given as a plain matrix.
pub(crate) struct DenseH;

impl<const NX: usize, const NZ: usize> HProducts<NX, NZ> for DenseH {
    fn h_mul<const C: usize>(
        &self,
        H: &SMatrix<f64, NZ, NX>,
        M: &SMatrix<f64, NX, C>,
    ) -> SMatrix<f64, NZ, C> {
        H * M
    }
    fn mul_ht<const C: usize>(
        &self,
        M: &SMatrix<f64, C, NX>,
        H: &SMatrix<f64, NZ, NX>,
    ) -> SMatrix<f64, C, NZ> {
        M * H.transpose()
    }
}

/// The structured products of a measurement model.
pub(crate) struct StructuredH<'a, M>(pub(crate) &'a M);

impl<M: Measurement<NX, NZ>, const NX: usize, const NZ: usize> HProducts<NX, NZ>
    for StructuredH<'_, M>
{
    fn h_mul<const C: usize>(
        &self,
        H: &SMatrix<f64, NZ, NX>,
        M: &SMatrix<f64, NX, C>,
    ) -> SMatrix<f64, NZ, C> {
        self.0.h_mul(H, M)
    }
    fn mul_ht<const C: usize>(
        &self,
        M: &SMatrix<f64, C, NX>,
        H: &SMatrix<f64, NZ, NX>,
    ) -> SMatrix<f64, C, NZ> {
        self.0.mul_ht(M, H)
    }
}

/// The Kalman update with the Joseph form, shared by [`Ekf`] and [`crate::Kf`].
///
/// Returns the posterior (x⁺, P⁺) and the innovation; touches nothing, so a caller that stores
/// the result only on `Ok` is left unchanged on error.
pub(crate) fn joseph_update<O: HProducts<NX, NZ>, const NX: usize, const NZ: usize>(
    ops: &O,
    x: &SVector<f64, NX>,
    P: &SMatrix<f64, NX, NX>,
    nu: SVector<f64, NZ>,
    H: &SMatrix<f64, NZ, NX>,
    R: &SMatrix<f64, NZ, NZ>,
) -> Result<(SVector<f64, NX>, SMatrix<f64, NX, NX>, Innovation<NZ>)> {
    joseph_posterior(ops, x, P, nu, H, R)
}

/// [`joseph_update`] in place, for a caller that stores every successful update (no gate, no
/// observer): x and P are overwritten with the posterior on `Ok` and untouched on error. The
/// same arithmetic, bit for bit, with the posterior written where it is stored instead of
/// returned and copied.
pub(crate) fn joseph_update_in_place<O: HProducts<NX, NZ>, const NX: usize, const NZ: usize>(
    ops: &O,
    x: &mut SVector<f64, NX>,
    P: &mut SMatrix<f64, NX, NX>,
    nu: SVector<f64, NZ>,
    H: &SMatrix<f64, NZ, NX>,
    R: &SMatrix<f64, NZ, NZ>,
) -> Result<Innovation<NZ>> {
    let (x_new, P_new, innovation) = joseph_posterior(ops, x, P, nu, H, R)?;
    *x = x_new;
    *P = P_new;
    Ok(innovation)
}

/// The Joseph-form update itself, inlined into [`joseph_update`] and
/// [`joseph_update_in_place`].
#[inline(always)]
fn joseph_posterior<O: HProducts<NX, NZ>, const NX: usize, const NZ: usize>(
    ops: &O,
    x: &SVector<f64, NX>,
    P: &SMatrix<f64, NX, NX>,
    nu: SVector<f64, NZ>,
    H: &SMatrix<f64, NZ, NX>,
    R: &SMatrix<f64, NZ, NZ>,
) -> Result<(SVector<f64, NX>, SMatrix<f64, NX, NX>, Innovation<NZ>)> {
    let PHt = ops.mul_ht(P, H);
    let S = symmetrise(ops.h_mul(H, &PHt) + R);
    check_result(&S, "innovation covariance S")?;
    let cholS = Cholesky::new(S).ok_or(Error::NotPositiveDefinite {
        what: "innovation covariance S",
    })?;
    // Kᵀ = S⁻¹ H P (S and P symmetric, so H P = (P Hᵀ)ᵀ).
    let HP = PHt.transpose();
    let Kt = cholS.solve(&HP);
    let K = Kt.transpose();
    let x_new = x + K * nu;
    // Joseph form with A = I − K H, without forming A:
    // A P = P − K (H P), (A P) Aᵀ = A P − ((A P) Hᵀ) Kᵀ.
    let AP = P - K * HP;
    let APAt = AP - ops.mul_ht(&AP, H) * Kt;
    // Symmetrised in place (the arithmetic of `symmetrise`, without passing P⁺ by value).
    let mut P_new = APAt + K * R * Kt;
    symmetrise_mut(&mut P_new);
    let nis = nu.dot(&cholS.solve(&nu));
    check_result(&x_new, "updated state")?;
    check_result(&P_new, "updated covariance")?;
    check_result(&nis, "normalised innovation squared")?;
    Ok((x_new, P_new, Innovation { nu, S, nis }))
}

// ---------------------------------------------------------------------------------------------
// The checks, written once for both backends

/// A dense matrix of f64 — nalgebra (fixed or dynamic size, contiguous), faer, or a scalar as
/// a 1 × 1 matrix — as the checks see it. Every check of an input or a result below is written
/// once over it, so that the fixed-size filters and [`crate::dynamic`] refuse the same inputs
/// with the same errors.
pub(crate) trait Dense {
    /// (rows, columns).
    fn shape(&self) -> (usize, usize);
    /// The entry (i, j).
    fn at(&self, i: usize, j: usize) -> f64;
    /// Whether every entry is finite.
    fn all_finite(&self) -> bool;
    /// The column-major index of the first non-finite entry.
    fn first_non_finite(&self) -> Option<usize> {
        let (m, n) = self.shape();
        (0..n)
            .flat_map(|j| (0..m).map(move |i| (i, j)))
            .position(|(i, j)| !self.at(i, j).is_finite())
    }
}

/// A square covariance that a filter stores: symmetrised in place and tested for positive
/// definiteness, each in its own library.
pub(crate) trait Covariance: Dense + Clone {
    /// Sets the entry (i, j).
    fn set(&mut self, i: usize, j: usize, value: f64);
    /// Whether the Cholesky factorisation succeeds.
    fn is_positive_definite(&self) -> bool;
    /// M ← (M + Mᵀ)/2 in place, exactly symmetric (floating-point addition commutes). By
    /// default entry by entry through [`Dense::at`] and [`set`](Covariance::set).
    fn symmetrise_in_place(&mut self) {
        let n = self.shape().0;
        for j in 0..n {
            for i in (j + 1)..n {
                let m = 0.5 * (self.at(i, j) + self.at(j, i));
                self.set(i, j, m);
                self.set(j, i, m);
            }
        }
    }
}

impl<R: Dim, C: Dim, St: RawStorage<f64, R, C> + IsContiguous> Dense for Matrix<f64, R, C, St> {
    #[inline]
    fn shape(&self) -> (usize, usize) {
        (self.nrows(), self.ncols())
    }
    #[inline]
    fn at(&self, i: usize, j: usize) -> f64 {
        // Column-major: (i, j) is at j·rows + i. `get` rather than indexing: a select instead
        // of a panic branch, which lets the symmetry check's fast path vectorise (indexing
        // measured 15 % slower on the INS15 predict).
        self.as_slice()
            .get(j * self.nrows() + i)
            .copied()
            .unwrap_or(f64::NAN)
    }
    #[inline]
    fn all_finite(&self) -> bool {
        all_finite(self.as_slice())
    }
    #[inline]
    fn first_non_finite(&self) -> Option<usize> {
        self.as_slice().iter().position(|v| !v.is_finite())
    }
}

impl<const N: usize> Covariance for SMatrix<f64, N, N> {
    #[inline]
    fn set(&mut self, i: usize, j: usize, value: f64) {
        if let Some(entry) = self.as_mut_slice().get_mut(j * N + i) {
            *entry = value;
        }
    }
    fn is_positive_definite(&self) -> bool {
        Cholesky::new(*self).is_some()
    }
    /// On the column-major slice directly: the update's hot path (through `at`/`set` it cost
    /// the INS15 update about 4 % more instructions).
    #[inline]
    fn symmetrise_in_place(&mut self) {
        let s = self.as_mut_slice();
        for j in 0..N {
            for i in (j + 1)..N {
                // Column-major: (i, j) is at j·N + i.
                let m = 0.5 * (s[j * N + i] + s[i * N + j]);
                s[j * N + i] = m;
                s[i * N + j] = m;
            }
        }
    }
}

impl Dense for f64 {
    #[inline]
    fn shape(&self) -> (usize, usize) {
        (1, 1)
    }
    #[inline]
    fn at(&self, _: usize, _: usize) -> f64 {
        *self
    }
    #[inline]
    fn all_finite(&self) -> bool {
        self.is_finite()
    }
}

/// Whether every entry is finite, without a branch per entry (an OR of flags, which vectorises),
/// on the contiguous slice (nalgebra's strided matrix iterator costs several times more).
#[inline]
fn all_finite(s: &[f64]) -> bool {
    !s.iter().fold(false, |bad, v| bad | !v.is_finite())
}

/// Checks a predicted state and covariance and symmetrises the covariance.
#[inline(always)]
pub(crate) fn finish_prediction<const NX: usize>(
    x: SVector<f64, NX>,
    P: SMatrix<f64, NX, NX>,
) -> Result<(SVector<f64, NX>, SMatrix<f64, NX, NX>)> {
    check_result(&x, "predicted state")?;
    check_result(&P, "predicted covariance")?;
    Ok((x, symmetrise(P)))
}

/// (M + Mᵀ)/2, exactly symmetric.
pub(crate) fn symmetrise<const N: usize>(mut M: SMatrix<f64, N, N>) -> SMatrix<f64, N, N> {
    symmetrise_mut(&mut M);
    M
}

/// M ← (M + Mᵀ)/2 in place, exactly symmetric (floating-point addition commutes), for a
/// covariance symmetrised where it is stored. M must be square.
#[inline]
pub(crate) fn symmetrise_mut<M: Covariance>(M: &mut M) {
    M.symmetrise_in_place();
}

/// Fails with [`Error::NonFinite`] on the first NaN or infinite entry (column-major index).
#[inline]
pub(crate) fn check_finite<T: Dense + ?Sized>(m: &T, what: &'static str) -> Result<()> {
    if m.all_finite() {
        return Ok(());
    }
    match m.first_non_finite() {
        Some(index) => Err(Error::NonFinite { what, index }),
        None => Ok(()),
    }
}

/// Fails with [`Error::NumericalFailure`] if a computed quantity is not finite.
#[inline]
pub(crate) fn check_result<T: Dense + ?Sized>(value: &T, what: &'static str) -> Result<()> {
    if value.all_finite() {
        Ok(())
    } else {
        Err(Error::NumericalFailure { what })
    }
}

/// Fails with [`Error::DimensionMismatch`] unless M is rows × cols (a vector: rows × 1). A
/// fixed-size argument always passes; the check is for the dynamic-size filter.
#[inline]
pub(crate) fn check_shape<T: Dense + ?Sized>(
    M: &T,
    rows: usize,
    cols: usize,
    what: &'static str,
) -> Result<()> {
    let (found_rows, found_cols) = M.shape();
    check_length(found_rows, rows, what)?;
    check_length(found_cols, cols, what)
}

/// Fails with [`Error::DimensionMismatch`] unless `found` = `expected`.
pub(crate) fn check_length(found: usize, expected: usize, what: &'static str) -> Result<()> {
    if found != expected {
        return Err(Error::DimensionMismatch {
            what,
            expected,
            found,
        });
    }
    Ok(())
}

/// A noise covariance given by the user (Q or R), square: finite, symmetric, and with a
/// nonnegative diagonal (a negative variance is refused; the full positive-semidefinite test is
/// left to the Cholesky factorisation of S or P that follows).
pub(crate) fn check_noise_covariance<T: Dense + ?Sized>(M: &T, what: &'static str) -> Result<()> {
    check_finite(M, what)?;
    check_symmetric(M, what)?;
    if (0..M.shape().0).any(|i| M.at(i, i) < 0.0) {
        return Err(Error::InvalidArgument {
            what,
            reason: "has a negative variance on its diagonal",
        });
    }
    Ok(())
}

/// Variances (or intensities) must be finite and nonnegative.
pub(crate) fn check_variances<T: Dense + ?Sized>(v: &T, what: &'static str) -> Result<()> {
    check_finite(v, what)?;
    let (m, n) = v.shape();
    if (0..n).any(|j| (0..m).any(|i| v.at(i, j) < 0.0)) {
        return Err(Error::InvalidArgument {
            what,
            reason: "variances must be nonnegative",
        });
    }
    Ok(())
}

/// Fails with [`Error::NotSymmetric`] unless |M_ij − M_ji| ≤ 1e-9 · max(|M_ij|, |M_ji|, (|M_ii| + |M_jj|)/2).
/// (The mean of the diagonal entries bounds their geometric mean, the natural scale of an
/// off-diagonal covariance, without a square root per entry.) M must be square.
pub(crate) fn check_symmetric<T: Dense + ?Sized>(M: &T, what: &'static str) -> Result<()> {
    let n = M.shape().0;
    let at = |i: usize, j: usize| M.at(i, j);
    // Fast path: exactly symmetric, checked without a branch per entry.
    let mut differs = false;
    for j in 0..n {
        for i in (j + 1)..n {
            differs |= at(i, j) != at(j, i);
        }
    }
    if !differs {
        return Ok(());
    }
    for j in 0..n {
        for i in (j + 1)..n {
            let (a, b) = (at(i, j), at(j, i));
            if a == b {
                continue;
            }
            let scale = a
                .abs()
                .max(b.abs())
                .max(0.5 * (at(i, i).abs() + at(j, j).abs()));
            // NaN differences count as asymmetric.
            let within = (a - b).abs() <= SYMMETRY_RTOL * scale;
            if !within {
                return Err(Error::NotSymmetric { what });
            }
        }
    }
    Ok(())
}

/// A covariance given by the user: finite, symmetric, positive definite. Returns it symmetrised.
pub(crate) fn check_covariance<M: Covariance>(P: &M, what: &'static str) -> Result<M> {
    check_finite(P, what)?;
    check_symmetric(P, what)?;
    let mut P = P.clone();
    symmetrise_mut(&mut P);
    if !P.is_positive_definite() {
        return Err(Error::NotPositiveDefinite { what });
    }
    Ok(P)
}

/// The checks of a Gaussian estimate (x, P) of n = len(x) states, for [`Estimate`] and
/// [`crate::dynamic::DynEstimate`] alike: x finite (`what_x`); P n × n, finite, symmetric and
/// positive definite (`what_P`). Returns P exactly symmetrised.
///
/// [`Estimate`]: crate::Estimate
pub(crate) fn check_estimate<V: Dense + ?Sized, M: Covariance>(
    x: &V,
    P: &M,
    what_x: &'static str,
    what_P: &'static str,
) -> Result<M> {
    check_state(x, x.shape().0, what_x)?;
    check_sized_covariance(P, x.shape().0, what_P)
}

/// A state of n components: n × 1 and finite.
pub(crate) fn check_state<V: Dense + ?Sized>(x: &V, n: usize, what: &'static str) -> Result<()> {
    check_shape(x, n, 1, what)?;
    check_finite(x, what)
}

/// [`check_covariance`] of an n × n covariance.
pub(crate) fn check_sized_covariance<M: Covariance>(
    P: &M,
    n: usize,
    what: &'static str,
) -> Result<M> {
    check_shape(P, n, n, what)?;
    check_covariance(P, what)
}

/// [`check_noise_covariance`] of an n × n noise covariance.
pub(crate) fn check_sized_noise<T: Dense + ?Sized>(
    M: &T,
    n: usize,
    what: &'static str,
) -> Result<()> {
    check_shape(M, n, n, what)?;
    check_noise_covariance(M, what)
}
