//! Large and dynamic-size problems on faer: batch least squares and a dynamic-size Kalman
//! filter.
//!
//! The fixed-size path of this crate ([`Ekf`](crate::Ekf), [`Kf`](crate::Kf), generated models)
//! is nalgebra with sizes known at compile time. When the size is known only at run time or is
//! large — hundreds of states, e.g. many vehicles positioning each other with inter-vehicle
//! ranges — use this module: [`DynEkf`] and [`dyn_wls`] work on faer's `Mat`/`Col`, whose
//! blocked, vectorised kernels pay off from a few dozen states on.
//!
//! The notation and the contract are those of the fixed-size filters: nu = z − h(x⁻),
//! S = H P⁻ Hᵀ + R, K = P⁻ Hᵀ S⁻¹ by a Cholesky solve, the Joseph form for P⁺, every input
//! checked (dimensions with [`Error::DimensionMismatch`]), errors returned as values, and the
//! filter unchanged on error. So are its types, each the fixed-size one by a `Dyn` name:
//!
//! | fixed size | dynamic size |
//! |---|---|
//! | [`Estimate`](crate::Estimate): x, P and their checks | [`DynEstimate`] |
//! | [`Observer`](crate::Observer), [`Recording`](crate::Recording) for the RTS smoother | [`DynObserver`], [`DynRecording`] |
//! | [`Update`](crate::Update) with [`RNoise`](crate::RNoise), [`Method`], [`Gate`] | [`DynUpdate`] with [`DynRNoise`], the same `Method` and `Gate` |
//! | [`Ekf::fuse`](crate::Ekf::fuse) → [`UpdateReport`](crate::UpdateReport) | [`DynEkf::fuse`] → [`DynUpdateReport`] |
//!
//! The checks of an estimate and of the noise are one set of functions for both sizes, so the
//! two refuse the same input with the same [`Error`].
//!
//! faer is re-exported as [`dynamic::faer`](faer) so that callers use the same version; the
//! `*_from_nalgebra` / `*_to_nalgebra` functions convert from and to nalgebra matrices.
#![allow(non_snake_case)]

pub use faer;

use faer::linalg::solvers::{Solve, SolveLstsq};
use faer::{Col, ColRef, Mat, MatRef, Scale, Side};
use nalgebra::{DMatrix, DVector, Dim, Matrix, RawStorage, U1};

use crate::ekf::{
    check_estimate, check_finite, check_result, check_shape, check_sized_covariance,
    check_sized_noise, check_state, check_variances, symmetrise_mut, Covariance, Dense, Method,
};
use crate::error::{Error, Result};
use crate::gating::Gate;
use crate::iterated::IteratedOptions;
use crate::smoother::{sealed, Smoothable};
pub use crate::smoother::{DynObserver, DynRecording};

// ---------------------------------------------------------------------------------------------
// Conversions

/// A faer matrix with the entries of a nalgebra matrix (fixed or dynamic size).
///
/// # Example
///
/// ```
/// use estimator_core::dynamic::{mat_from_nalgebra, mat_to_nalgebra};
/// use estimator_core::nalgebra::dmatrix;
///
/// let A = dmatrix![1.0, 2.0; 3.0, 4.0; 5.0, 6.0];
/// let M = mat_from_nalgebra(&A);
/// assert_eq!((M.nrows(), M.ncols()), (3, 2));
/// assert_eq!(M[(1, 0)], 3.0);
/// assert_eq!(mat_to_nalgebra(M.as_ref()), A);
/// ```
pub fn mat_from_nalgebra<R: Dim, C: Dim, S: RawStorage<f64, R, C>>(
    M: &Matrix<f64, R, C, S>,
) -> Mat<f64> {
    Mat::from_fn(M.nrows(), M.ncols(), |i, j| M[(i, j)])
}

/// A nalgebra `DMatrix` with the entries of a faer matrix.
pub fn mat_to_nalgebra(M: MatRef<'_, f64>) -> DMatrix<f64> {
    DMatrix::from_fn(M.nrows(), M.ncols(), |i, j| M[(i, j)])
}

/// A faer column with the entries of a nalgebra column vector (fixed or dynamic size).
///
/// # Example
///
/// ```
/// use estimator_core::dynamic::{col_from_nalgebra, col_to_nalgebra};
/// use estimator_core::nalgebra::dvector;
///
/// let v = dvector![1.0, 2.0, 3.0];
/// let c = col_from_nalgebra(&v);
/// assert_eq!(c[2], 3.0);
/// assert_eq!(col_to_nalgebra(c.as_ref()), v);
/// ```
pub fn col_from_nalgebra<R: Dim, S: RawStorage<f64, R, U1>>(v: &Matrix<f64, R, U1, S>) -> Col<f64> {
    Col::from_fn(v.nrows(), |i| v[i])
}

/// A nalgebra `DVector` with the entries of a faer column.
pub fn col_to_nalgebra(v: ColRef<'_, f64>) -> DVector<f64> {
    DVector::from_fn(v.nrows(), |i, _| v[i])
}

// ---------------------------------------------------------------------------------------------
// Checks: those of the fixed-size filters ([`crate::ekf`]), on faer's matrices

impl Dense for MatRef<'_, f64> {
    fn shape(&self) -> (usize, usize) {
        (self.nrows(), self.ncols())
    }
    fn at(&self, i: usize, j: usize) -> f64 {
        self[(i, j)]
    }
    fn all_finite(&self) -> bool {
        self.is_all_finite()
    }
}

/// A column is the n × 1 matrix it views.
impl Dense for ColRef<'_, f64> {
    fn shape(&self) -> (usize, usize) {
        (self.nrows(), 1)
    }
    fn at(&self, i: usize, _: usize) -> f64 {
        self[i]
    }
    fn all_finite(&self) -> bool {
        self.is_all_finite()
    }
}

/// Owned matrices and columns are checked through their views.
macro_rules! dense_through_view {
    ($($owned:ty),*) => {$(
        impl Dense for $owned {
            fn shape(&self) -> (usize, usize) {
                self.as_ref().shape()
            }
            fn at(&self, i: usize, j: usize) -> f64 {
                self.as_ref().at(i, j)
            }
            fn all_finite(&self) -> bool {
                self.as_ref().all_finite()
            }
        }
    )*};
}
dense_through_view!(Mat<f64>, Col<f64>);

impl Covariance for Mat<f64> {
    fn set(&mut self, i: usize, j: usize, value: f64) {
        self[(i, j)] = value;
    }
    fn is_positive_definite(&self) -> bool {
        self.llt(Side::Lower).is_ok()
    }
}

// ---------------------------------------------------------------------------------------------
// Batch least squares

/// The solution of a weighted least-squares problem min Σ wᵢ (bᵢ − Aᵢ x)², on faer.
#[derive(Debug, Clone, PartialEq)]
pub struct DynWlsSolution {
    /// The estimate x̂ = (AᵀWA)⁻¹ AᵀW b.
    pub x: Col<f64>,
    /// Its covariance (AᵀWA)⁻¹, when the weights are the inverse variances of the observations.
    pub covariance: Mat<f64>,
    /// The residuals b − A x̂.
    pub residuals: Col<f64>,
    /// The weighted sum of squared residuals Σ wᵢ rᵢ² (χ²-distributed with `dof` degrees of
    /// freedom when the weights are the inverse variances).
    pub chi2: f64,
    /// Degrees of freedom: equations minus unknowns.
    pub dof: usize,
}

/// Weighted least squares with diagonal weights on faer: minimises Σ wᵢ (bᵢ − Aᵢ x)², the
/// counterpart of [`crate::lsq::wls`] for large problems.
///
/// The problem is whitened (row i scaled by √wᵢ) and solved by a Householder QR factorisation
/// with column pivoting, A_w Π = Q R. The numerical rank is the number of |R_kk| above
/// |R_00| · max(m, n) · ε; below full rank the problem is refused. The covariance is
/// Π R⁻¹ R⁻ᵀ Πᵀ.
///
/// Fails with [`Error::DimensionMismatch`] if b or the weights do not have one entry per row of
/// A, [`Error::NonFinite`] on a NaN or infinite input, [`Error::InvalidArgument`] if a weight is
/// not positive or A has no columns, and [`Error::Underdetermined`] if A has fewer rows than
/// columns or is rank deficient (then `equations` is the numerical rank).
///
/// # Example
///
/// A straight line b = x₀ + x₁ t through three points:
///
/// ```
/// use approx::assert_relative_eq;
/// use estimator_core::dynamic::dyn_wls;
/// use estimator_core::dynamic::faer::{col, mat};
///
/// # fn main() -> estimator_core::Result<()> {
/// let A = mat![[1.0, 0.0], [1.0, 1.0], [1.0, 2.0]];
/// let b = col![1.0, 3.0, 5.0];
/// let sol = dyn_wls(A.as_ref(), b.as_ref(), col![1.0, 1.0, 1.0].as_ref())?;
/// assert_relative_eq!(sol.x[0], 1.0, epsilon = 1e-12);
/// assert_relative_eq!(sol.x[1], 2.0, epsilon = 1e-12);
/// assert_relative_eq!(sol.chi2, 0.0, epsilon = 1e-20);
/// assert_eq!(sol.dof, 1);
/// // Var x₁ = 1 / Σ (tᵢ − t̄)² = 1/2 for unit weights.
/// assert_relative_eq!(sol.covariance[(1, 1)], 0.5, epsilon = 1e-12);
/// # Ok(())
/// # }
/// ```
pub fn dyn_wls(
    A: MatRef<'_, f64>,
    b: ColRef<'_, f64>,
    weights: ColRef<'_, f64>,
) -> Result<DynWlsSolution> {
    let (m, n) = A.shape();
    check_shape(&b, m, 1, "observations b")?;
    check_shape(&weights, m, 1, "weights")?;
    check_finite(&A, "design matrix A")?;
    check_finite(&b, "observations b")?;
    check_finite(&weights, "weights")?;
    if weights.iter().any(|&w| w <= 0.0) {
        return Err(Error::InvalidArgument {
            what: "weights",
            reason: "must be positive",
        });
    }
    if n == 0 {
        return Err(Error::InvalidArgument {
            what: "design matrix A",
            reason: "has no columns (no unknowns)",
        });
    }
    if m < n {
        return Err(Error::Underdetermined {
            equations: m,
            unknowns: n,
        });
    }

    let sqrt_w = Col::<f64>::from_fn(m, |i| weights[i].sqrt());
    let Aw = Mat::<f64>::from_fn(m, n, |i, j| sqrt_w[i] * A[(i, j)]);
    let bw = Col::<f64>::from_fn(m, |i| sqrt_w[i] * b[i]);
    check_result(&Aw, "whitened design matrix")?;

    let qr = Aw.col_piv_qr();
    let R = qr.thin_R();
    let r00 = R[(0, 0)].abs();
    let tol = r00 * m.max(n) as f64 * f64::EPSILON;
    let rank = (0..n).filter(|&k| R[(k, k)].abs() > tol).count();
    if rank < n {
        return Err(Error::Underdetermined {
            equations: rank,
            unknowns: n,
        });
    }

    let x = qr.solve_lstsq(&bw);

    // (A_wᵀ A_w)⁻¹ = Π R⁻¹ R⁻ᵀ Πᵀ. faer's solve maps the pivoted unknowns y back by
    // x_i = y_{bwd[i]}, so the covariance is C_ij = (R⁻¹R⁻ᵀ)_{bwd[i], bwd[j]}.
    let mut Rinv = Mat::<f64>::identity(n, n);
    R.solve_upper_triangular_in_place(&mut Rinv);
    let Cp = &Rinv * Rinv.transpose();
    let (_, bwd) = qr.P().arrays();
    let mut covariance = Mat::<f64>::from_fn(n, n, |i, j| Cp[(bwd[i], bwd[j])]);
    symmetrise_mut(&mut covariance);

    let residuals = Col::<f64>::from_fn(m, |i| b[i]) - A * &x;
    let chi2 = (0..m)
        .map(|i| weights[i] * residuals[i] * residuals[i])
        .sum();
    check_result(&x, "estimate x")?;
    check_result(&covariance, "covariance of the estimate")?;
    check_result(&residuals, "residuals")?;
    if !f64::is_finite(chi2) {
        return Err(Error::NumericalFailure {
            what: "weighted sum of squared residuals",
        });
    }
    Ok(DynWlsSolution {
        x,
        covariance,
        residuals,
        chi2,
        dof: m - n,
    })
}

// ---------------------------------------------------------------------------------------------
// The dynamic-size filter

/// A Gaussian estimate of a size chosen at run time: the state x and its covariance P, on
/// faer. The dynamic-size counterpart of [`Estimate`](crate::Estimate), with the same methods
/// and the same invariants (x finite; P finite, symmetric — stored exactly so — and positive
/// definite), checked by the same function, so both refuse the same inputs with the same
/// errors; a wrong size is [`Error::DimensionMismatch`].
///
/// # Example
///
/// ```
/// use estimator_core::dynamic::faer::{col, mat};
/// use estimator_core::dynamic::DynEstimate;
/// use estimator_core::Error;
///
/// let est = DynEstimate::new(col![1.0, 2.0], mat![[4.0, 0.0], [0.0, 9.0]]).unwrap();
/// assert_eq!(est.standard_deviations(), col![2.0, 3.0]);
/// assert_eq!(
///     DynEstimate::new(col![0.0, 0.0], mat![[1.0, 2.0], [2.0, 1.0]]),
///     Err(Error::NotPositiveDefinite { what: "initial covariance P0" })
/// );
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct DynEstimate {
    /// The state estimate.
    pub x: Col<f64>,
    /// Its covariance (symmetric).
    pub P: Mat<f64>,
}

impl DynEstimate {
    /// The estimate x0, P0, checked as a filter's initial estimate: as
    /// [`Estimate::new`](crate::Estimate::new), and P0 must be `x0.nrows()` square.
    pub fn new(x0: Col<f64>, P0: Mat<f64>) -> Result<Self> {
        let P = check_estimate(&x0, &P0, "initial state x0", "initial covariance P0")?;
        Ok(Self { x: x0, P })
    }

    /// The number of states.
    pub fn dim(&self) -> usize {
        self.x.nrows()
    }

    /// The standard deviations of the state components, √diag(P).
    pub fn standard_deviations(&self) -> Col<f64> {
        Col::from_fn(self.dim(), |i| self.P[(i, i)].sqrt())
    }

    /// Replaces the state. Fails on a wrong size or a non-finite entry.
    pub fn set_state(&mut self, x: Col<f64>) -> Result<()> {
        check_state(&x, self.dim(), "state x")?;
        self.x = x;
        Ok(())
    }

    /// Replaces the covariance, with the checks of [`new`](DynEstimate::new) (`what` =
    /// `"covariance P"`).
    pub fn set_covariance(&mut self, P: Mat<f64>) -> Result<()> {
        self.P = check_sized_covariance(&P, self.dim(), "covariance P")?;
        Ok(())
    }
}

impl sealed::Sealed for DynEstimate {}

/// One epoch of the RTS backward pass on faer: the arithmetic of the fixed-size one
/// ([`crate::smoother`]), with the same checks and errors.
impl Smoothable for DynEstimate {
    type Cross = Mat<f64>;

    fn smoothed(
        filtered: &Self,
        cross_t: &Mat<f64>,
        predicted: &Self,
        next: &Self,
    ) -> Result<Self> {
        let llt = predicted
            .P
            .llt(Side::Lower)
            .map_err(|_| Error::NotPositiveDefinite {
                what: "predicted covariance P⁻",
            })?;
        // Cᵀ = (P⁻)⁻¹ Dᵀ.
        let Ct = llt.solve(cross_t);
        let C = Ct.transpose();
        let x = &filtered.x + C * (&next.x - &predicted.x);
        let mut P = &filtered.P + C * (&next.P - &predicted.P) * &Ct;
        symmetrise_mut(&mut P);
        check_result(&x, "smoothed state")?;
        check_result(&P, "smoothed covariance")?;
        Ok(Self { x, P })
    }
}

/// The value and Jacobian of a process model at one point, for [`DynEkf::predict_with`]:
/// x⁻ = f(x), F = ∂f/∂x.
#[derive(Debug, Clone, PartialEq)]
pub struct DynTransition {
    /// Predicted state f(x).
    pub x: Col<f64>,
    /// State Jacobian F = ∂f/∂x.
    pub F: Mat<f64>,
}

/// The value and Jacobian of a measurement model at one point, for [`DynEkf::fuse`] and
/// [`DynEkf::update_with`]: ẑ = h(x), H = ∂h/∂x.
#[derive(Debug, Clone, PartialEq)]
pub struct DynObservation {
    /// Predicted measurement h(x).
    pub z: Col<f64>,
    /// Measurement Jacobian H = ∂h/∂x.
    pub H: Mat<f64>,
}

/// The innovation of one update of a [`DynEkf`], at the prior.
#[derive(Debug, Clone, PartialEq)]
pub struct DynInnovation {
    /// Innovation nu = z − h(x⁻).
    pub nu: Col<f64>,
    /// Innovation covariance S = H P⁻ Hᵀ + R (exactly symmetric).
    pub S: Mat<f64>,
    /// Normalised innovation squared, NIS = nuᵀ S⁻¹ nu; χ²-distributed with `nu.nrows()` degrees
    /// of freedom for a consistent filter.
    pub nis: f64,
}

/// The measurement noise of a [`DynUpdate`], as a value: [`RNoise`](crate::RNoise) on faer
/// (there is no declared noise: the filter holds no model).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum DynRNoise<'a> {
    /// R = diag(variances).
    Diagonal(ColRef<'a, f64>),
    /// A full measurement noise covariance R.
    Full(MatRef<'a, f64>),
}

/// The choices of one [`DynEkf::fuse`]: [`Update`](crate::Update) on faer, with the same
/// [`Method`] (Joseph, sequential, iterated) and the same optional [`Gate`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DynUpdate<'a> {
    /// The measurement noise R.
    pub noise: DynRNoise<'a>,
    /// How the measurement is fused.
    pub method: Method,
    /// Reject the measurement when its NIS at the prior exceeds the gate's χ² quantile.
    pub gate: Option<Gate>,
}

impl<'a> DynUpdate<'a> {
    /// A full R, the Joseph update, no gate.
    pub fn with_r(R: MatRef<'a, f64>) -> Self {
        Self {
            noise: DynRNoise::Full(R),
            method: Method::Joseph,
            gate: None,
        }
    }

    /// R = diag(variances), the Joseph update, no gate.
    pub fn with_variances(variances: ColRef<'a, f64>) -> Self {
        Self {
            noise: DynRNoise::Diagonal(variances),
            method: Method::Joseph,
            gate: None,
        }
    }

    crate::ekf::kernel::update_builders!();
}

/// What a [`DynEkf::fuse`] did: [`UpdateReport`](crate::UpdateReport) on faer.
#[derive(Debug, Clone, PartialEq)]
pub struct DynUpdateReport {
    /// The innovation at the prior: ν = z − h(x⁻), S = H P⁻ Hᵀ + R and the NIS.
    pub innovation: DynInnovation,
    /// Whether the measurement was fused (always, without a gate).
    pub accepted: bool,
    /// The gate's threshold on the NIS, if there was a gate.
    pub threshold: Option<f64>,
    /// Linearisations made: 1 except for the iterated method.
    pub iterations: usize,
    /// Whether the iterated method met its tolerance (always true for the others).
    pub converged: bool,
    /// The iterated method's last step ‖x_{i+1} − x_i‖; `None` for the others.
    pub last_step: Option<f64>,
}

/// A Kalman filter (linear or extended) whose size is chosen at run time, on faer: a
/// [`DynEstimate`] and an observer.
///
/// The state x has `dim()` components; each update may have its own number of measurements. As
/// with the fixed-size filters, the filter holds no model: [`predict`](DynEkf::predict) takes F
/// and Q, [`predict_with`](DynEkf::predict_with) a closure giving f(x) and F;
/// [`update`](DynEkf::update) takes H, z and R, and [`fuse`](DynEkf::fuse) a closure giving
/// h(x) and H with the choices of a [`DynUpdate`] (noise, [`Method`], gate), as
/// [`Ekf::fuse`](crate::Ekf::fuse) does. A step without a measurement is a predict alone.
///
/// The second type parameter is a [`DynObserver`] told of every prediction and accepted
/// update; the default `()` does nothing. [`DynRecording`]
/// records a run for the RTS smoother: `DynEkf::with_observer(x0, P0, DynRecording::new())?`,
/// then `ekf.observer().smooth(ekf.estimate())`.
///
/// An update with m measurements costs O(n² m) (it never forms the n × n matrix I − KH); a
/// prediction with a dense F costs O(n³).
///
/// # Example
///
/// Three independent constant-velocity axes (six states), observed in position:
///
/// ```
/// use approx::assert_relative_eq;
/// use estimator_core::dynamic::DynEkf;
/// use estimator_core::dynamic::faer::{Col, Mat, Scale};
///
/// # fn main() -> estimator_core::Result<()> {
/// let (axes, dt) = (3, 1.0);
/// let n = 2 * axes;
/// // State order (p0, v0, p1, v1, p2, v2).
/// let F = Mat::<f64>::from_fn(n, n, |i, j| {
///     if i == j { 1.0 } else if j == i + 1 && i % 2 == 0 { dt } else { 0.0 }
/// });
/// let H = Mat::<f64>::from_fn(axes, n, |i, j| if j == 2 * i { 1.0 } else { 0.0 });
/// let Q = Mat::<f64>::zeros(n, n);
/// let R = Mat::<f64>::from_fn(axes, axes, |i, j| if i == j { 0.01 } else { 0.0 });
/// let mut kf = DynEkf::new(Col::zeros(n), Mat::<f64>::identity(n, n) * Scale(100.0))?;
/// let speed = [1.0, -2.0, 0.5];
/// for k in 1..=20 {
///     kf.predict(F.as_ref(), Q.as_ref())?;
///     // Noise-free fixes, for the example.
///     let z = Col::<f64>::from_fn(axes, |i| speed[i] * k as f64 * dt);
///     let innovation = kf.update(H.as_ref(), z.as_ref(), R.as_ref())?;
///     assert!(innovation.nis >= 0.0);
/// }
/// for i in 0..axes {
///     assert_relative_eq!(kf.state()[2 * i + 1], speed[i], epsilon = 1e-4);
/// }
/// # Ok(())
/// # }
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct DynEkf<O = ()> {
    est: DynEstimate,
    observer: O,
}

crate::ekf::gaussian_estimate!([] DynEkf [], DynEstimate, Col<f64>, Mat<f64>);

impl<O: DynObserver> DynEkf<O> {
    /// Linear prediction: x⁻ = F x, P⁻ = F P Fᵀ + Q.
    ///
    /// Fails if F or Q is not n × n, is non-finite, if Q is not symmetric or has a negative
    /// variance, or if the result overflows.
    pub fn predict(&mut self, F: MatRef<'_, f64>, Q: MatRef<'_, f64>) -> Result<()> {
        let n = self.dim();
        check_shape(&F, n, n, "transition matrix F")?;
        check_finite(&F, "transition matrix F")?;
        check_sized_noise(&Q, n, "process noise Q")?;
        let x = F * &self.est.x;
        self.propagate(x, F, Q)
    }

    /// Extended prediction: `f` is given the current estimate x and returns f(x) and
    /// F = ∂f/∂x at x; then x⁻ = f(x), P⁻ = F P Fᵀ + Q.
    ///
    /// Fails if f(x) or F have the wrong size or are non-finite, if Q is not n × n, non-finite,
    /// not symmetric or has a negative variance, or if the result overflows.
    ///
    /// # Example
    ///
    /// A pendulum (angle, rate) integrated by an Euler step:
    ///
    /// ```
    /// use estimator_core::dynamic::{DynEkf, DynTransition};
    /// use estimator_core::dynamic::faer::{col, mat, Mat};
    ///
    /// # fn main() -> estimator_core::Result<()> {
    /// let (dt, g_l) = (0.01, 9.81);
    /// let mut ekf = DynEkf::new(col![0.3, 0.0], Mat::<f64>::identity(2, 2))?;
    /// let Q = mat![[0.0, 0.0], [0.0, 1e-6]];
    /// ekf.predict_with(
    ///     |x| DynTransition {
    ///         x: col![x[0] + x[1] * dt, x[1] - g_l * x[0].sin() * dt],
    ///         F: mat![[1.0, dt], [-g_l * x[0].cos() * dt, 1.0]],
    ///     },
    ///     Q.as_ref(),
    /// )?;
    /// assert!(ekf.state()[1] < 0.0);
    /// # Ok(())
    /// # }
    /// ```
    pub fn predict_with(
        &mut self,
        f: impl FnOnce(ColRef<'_, f64>) -> DynTransition,
        Q: MatRef<'_, f64>,
    ) -> Result<()> {
        let n = self.dim();
        // Q is checked before the model runs, so a bad Q costs no model evaluation.
        check_sized_noise(&Q, n, "process noise Q")?;
        let t = f(self.est.x.as_ref());
        check_shape(&t.x, n, 1, "predicted state f(x)")?;
        check_shape(&t.F, n, n, "process Jacobian F")?;
        check_result(&t.x, "predicted state f(x)")?;
        check_result(&t.F, "process Jacobian F")?;
        self.propagate(t.x, t.F.as_ref(), Q)
    }

    /// x⁻ = x, P⁻ = F P Fᵀ + Q with F and Q already checked; the result is checked and stored
    /// only on success, and the observer told (with Dᵀ = F P if it asks for it).
    fn propagate(&mut self, x: Col<f64>, F: MatRef<'_, f64>, Q: MatRef<'_, f64>) -> Result<()> {
        let mut P = F * (&self.est.P * F.transpose()) + Q;
        check_result(&x, "predicted state")?;
        check_result(&P, "predicted covariance")?;
        symmetrise_mut(&mut P);
        let predicted = DynEstimate { x, P };
        if O::OBSERVES {
            // Cov(x_{k+1}, x_k) = F P_k.
            let cross_t = O::CROSS.then(|| F * &self.est.P);
            self.observer
                .predicted(&self.est, &predicted, cross_t.as_ref());
        }
        self.est = predicted;
        Ok(())
    }

    /// Linear update with the measurement z = H x + v, v ~ N(0, R): nu = z − H x⁻.
    ///
    /// Fails if H is not m × n (m = `z.nrows()`), R not m × m, an input is non-finite, R is not
    /// symmetric or has a negative variance, or S is not positive definite
    /// ([`Error::NotPositiveDefinite`] with `what` = `"innovation covariance S"`).
    pub fn update(
        &mut self,
        H: MatRef<'_, f64>,
        z: ColRef<'_, f64>,
        R: MatRef<'_, f64>,
    ) -> Result<DynInnovation> {
        let (n, m) = (self.dim(), z.nrows());
        check_shape(&H, m, n, "measurement matrix H")?;
        check_finite(&H, "measurement matrix H")?;
        let hx = H * &self.est.x;
        self.update_linearised(z, hx.as_ref(), H, R)
    }

    /// Extended update with a full R, the Joseph form and no gate: `h` is given the prior
    /// estimate x⁻ and returns h(x⁻) and H = ∂h/∂x at x⁻; then nu = z − h(x⁻) and the update
    /// of [`update_linearised`](DynEkf::update_linearised). It is [`fuse`](DynEkf::fuse) with
    /// [`DynUpdate::with_r`], bit for bit, as [`Ekf::update`](crate::Ekf::update) is
    /// [`Ekf::fuse`](crate::Ekf::fuse) with [`Update::with_r`](crate::Update::with_r).
    ///
    /// Fails as `update_linearised` does; h(x) and H of the wrong size are
    /// [`Error::DimensionMismatch`], non-finite ones [`Error::NumericalFailure`].
    ///
    /// # Example
    ///
    /// A range from a beacon at the origin to a point in the plane:
    ///
    /// ```
    /// use estimator_core::dynamic::{DynEkf, DynObservation};
    /// use estimator_core::dynamic::faer::{col, mat, Mat};
    ///
    /// # fn main() -> estimator_core::Result<()> {
    /// let mut ekf = DynEkf::new(col![3.0, 4.5], Mat::<f64>::identity(2, 2))?;
    /// let innovation = ekf.update_with(
    ///     col![5.0].as_ref(),
    ///     |x| {
    ///         let r = x[0].hypot(x[1]);
    ///         DynObservation { z: col![r], H: mat![[x[0] / r, x[1] / r]] }
    ///     },
    ///     mat![[0.01]].as_ref(),
    /// )?;
    /// assert!(innovation.nu[0] < 0.0); // the prior is too far out
    /// assert!(ekf.state()[0].hypot(ekf.state()[1]) < 3.0f64.hypot(4.5));
    /// # Ok(())
    /// # }
    /// ```
    pub fn update_with(
        &mut self,
        z: ColRef<'_, f64>,
        h: impl FnOnce(ColRef<'_, f64>) -> DynObservation,
        R: MatRef<'_, f64>,
    ) -> Result<DynInnovation> {
        // The Joseph update evaluates h once, so a `FnOnce` is enough.
        let mut h = Some(h);
        let h = |x: ColRef<'_, f64>| (h.take().expect("the Joseph update evaluates h once"))(x);
        Ok(self.fuse(z, h, &DynUpdate::with_r(R))?.innovation)
    }

    /// The update with a measurement model already evaluated at the prior: predicted
    /// measurement `hx` = h(x⁻) and Jacobian H.
    ///
    /// nu = z − hx, S = H P⁻ Hᵀ + R, Kᵀ = S⁻¹ H P⁻ by a Cholesky solve, x⁺ = x⁻ + K nu, and the
    /// Joseph form P⁺ = (I − KH) P⁻ (I − KH)ᵀ + K R Kᵀ, computed without forming I − KH.
    ///
    /// Fails with [`Error::DimensionMismatch`] if hx does not match z, H is not m × n or R not
    /// m × m; [`Error::NonFinite`] on a non-finite input; [`Error::NotSymmetric`] if R is not
    /// symmetric; [`Error::InvalidArgument`] if R has a negative variance;
    /// [`Error::NotPositiveDefinite`] if S is not positive definite; and
    /// [`Error::NumericalFailure`] if the result overflows. On error the filter is unchanged.
    pub fn update_linearised(
        &mut self,
        z: ColRef<'_, f64>,
        hx: ColRef<'_, f64>,
        H: MatRef<'_, f64>,
        R: MatRef<'_, f64>,
    ) -> Result<DynInnovation> {
        let (n, m) = (self.dim(), z.nrows());
        check_shape(&hx, m, 1, "predicted measurement h(x)")?;
        check_shape(&H, m, n, "measurement matrix H")?;
        check_finite(&z, "measurement z")?;
        check_finite(&hx, "predicted measurement h(x)")?;
        check_finite(&H, "measurement matrix H")?;
        check_sized_noise(&R, m, "measurement noise R")?;
        let nu = z - hx;
        let (x, P, innovation) = joseph(&self.est, nu, H, R)?;
        self.commit(DynEstimate { x, P });
        Ok(innovation)
    }

    /// Fuses the measurement z with the choices of `update` (noise, [`Method`], gate): the
    /// step kernel of [`Ekf::fuse`](crate::Ekf::fuse) on faer. `h` is given an estimate and
    /// returns h(x) and H = ∂h/∂x there — at the prior, and for [`Method::Iterated`] at each
    /// iterate. The innovation is nu = z − h(x⁻) (no angle wrapping: the filter knows no
    /// model).
    ///
    /// Fails as [`update_linearised`](DynEkf::update_linearised) does, and also: with
    /// [`Error::InvalidArgument`] if [`Method::Sequential`] is given a non-diagonal R, a
    /// variance of [`DynRNoise::Diagonal`] is negative or the iterated options are invalid;
    /// with [`Error::NotConverged`] if the iterated update must converge and does not. On
    /// error, or when the gate rejects z, the filter is unchanged.
    ///
    /// # Example
    ///
    /// A range to a beacon, fused by the iterated update and gated at 99 %:
    ///
    /// ```
    /// use estimator_core::dynamic::faer::{col, mat, Mat};
    /// use estimator_core::dynamic::{DynEkf, DynObservation, DynUpdate};
    /// use estimator_core::{Gate, IteratedOptions, Method};
    ///
    /// # fn main() -> estimator_core::Result<()> {
    /// let mut ekf = DynEkf::new(col![3.0, 4.5], Mat::<f64>::identity(2, 2))?;
    /// let range = |x: estimator_core::dynamic::faer::ColRef<'_, f64>| {
    ///     let r = x[0].hypot(x[1]);
    ///     DynObservation { z: col![r], H: mat![[x[0] / r, x[1] / r]] }
    /// };
    /// let R = mat![[0.01]];
    /// let update = DynUpdate::with_r(R.as_ref())
    ///     .method(Method::Iterated(IteratedOptions::default()))
    ///     .gate(Gate::new(0.99)?);
    /// let report = ekf.fuse(col![5.0].as_ref(), range, &update)?;
    /// assert!(report.accepted && report.converged && report.iterations > 1);
    /// # Ok(())
    /// # }
    /// ```
    pub fn fuse(
        &mut self,
        z: ColRef<'_, f64>,
        mut h: impl FnMut(ColRef<'_, f64>) -> DynObservation,
        update: &DynUpdate<'_>,
    ) -> Result<DynUpdateReport> {
        let (n, m) = (self.dim(), z.nrows());
        // Linearise.
        check_finite(&z, "measurement z")?;
        let (R, r_diag) = resolve_r(update.noise, m)?;
        let threshold = update.gate.map(|g| g.threshold(m)).transpose()?;
        let o = observe(&mut h, self.est.x.as_ref(), n, m)?;
        let nu = z - &o.z;
        // Method.
        let (x, P, innovation, iterations, converged, last_step) = match update.method {
            Method::Joseph => {
                let (x, P, innovation) = joseph(&self.est, nu, o.H.as_ref(), R.as_ref())?;
                (x, P, innovation, 1, true, None)
            }
            Method::Sequential => {
                let r = r_diag.ok_or(Error::InvalidArgument {
                    what: "measurement noise R",
                    reason: "sequential fusion needs a diagonal R",
                })?;
                let (x, P, innovation) = sequential(&self.est, nu, o.H.as_ref(), &r)?;
                (x, P, innovation, 1, true, None)
            }
            Method::Iterated(options) => {
                let it = iterate(&mut h, z, &self.est, o, nu, R.as_ref(), &options)?;
                let (x, P) = (it.posterior.x, it.posterior.P);
                let last_step = Some(it.last_step);
                (x, P, it.innovation, it.iterations, it.converged, last_step)
            }
        };
        // Gate and commit.
        let accepted = threshold.is_none_or(|t| innovation.nis <= t);
        if accepted {
            self.commit(DynEstimate { x, P });
        }
        Ok(DynUpdateReport {
            innovation,
            accepted,
            threshold,
            iterations,
            converged,
            last_step,
        })
    }

    /// Stores an accepted posterior and tells the observer.
    fn commit(&mut self, posterior: DynEstimate) {
        if O::OBSERVES {
            self.observer.updated(&self.est, &posterior);
        }
        self.est = posterior;
    }
}

/// R resolved from a [`DynRNoise`] and checked against m measurements: the full R, and its
/// diagonal if R is diagonal (for the sequential update).
fn resolve_r(noise: DynRNoise<'_>, m: usize) -> Result<(Mat<f64>, Option<Col<f64>>)> {
    match noise {
        DynRNoise::Full(R) => {
            check_sized_noise(&R, m, "measurement noise R")?;
            let diagonal = (0..m).all(|j| (0..m).all(|i| i == j || R[(i, j)] == 0.0));
            let r = diagonal.then(|| Col::from_fn(m, |i| R[(i, i)]));
            Ok((R.to_owned(), r))
        }
        DynRNoise::Diagonal(r) => {
            check_shape(&r, m, 1, "measurement noise variance")?;
            check_variances(&r, "measurement noise variance")?;
            let R = Mat::from_fn(m, m, |i, j| if i == j { r[i] } else { 0.0 });
            Ok((R, Some(r.to_owned())))
        }
    }
}

/// h(x), checked: m × 1 and m × n, finite.
fn observe(
    h: &mut impl FnMut(ColRef<'_, f64>) -> DynObservation,
    x: ColRef<'_, f64>,
    n: usize,
    m: usize,
) -> Result<DynObservation> {
    let o = h(x);
    check_shape(&o.z, m, 1, "predicted measurement h(x)")?;
    check_shape(&o.H, m, n, "measurement Jacobian H")?;
    check_result(&o.z, "predicted measurement h(x)")?;
    check_result(&o.H, "measurement Jacobian H")?;
    Ok(o)
}

/// The Joseph-form update of the prior by the innovation nu (pure): the arithmetic of the
/// fixed-size filters' Joseph update, with the same checks and errors.
fn joseph(
    prior: &DynEstimate,
    nu: Col<f64>,
    H: MatRef<'_, f64>,
    R: MatRef<'_, f64>,
) -> Result<(Col<f64>, Mat<f64>, DynInnovation)> {
    check_result(&nu, "innovation nu")?;
    let PHt = &prior.P * H.transpose();
    let mut S = H * &PHt + R;
    symmetrise_mut(&mut S);
    check_result(&S, "innovation covariance S")?;
    let llt = S.llt(Side::Lower).map_err(|_| Error::NotPositiveDefinite {
        what: "innovation covariance S",
    })?;
    // Kᵀ = S⁻¹ H P (S and P symmetric, so H P = (P Hᵀ)ᵀ).
    let HP = PHt.transpose().to_owned();
    let Kt = llt.solve(&HP);
    let K = Kt.transpose();
    let x = &prior.x + K * &nu;
    // Joseph form with A = I − K H: A P = P − K (H P), (A P) Aᵀ = A P − ((A P) Hᵀ) Kᵀ.
    let AP = &prior.P - K * &HP;
    let APAt = &AP - (&AP * H.transpose()) * &Kt;
    let mut P = APAt + (K * R) * &Kt;
    symmetrise_mut(&mut P);
    let nis = nu.transpose() * llt.solve(&nu);
    check_result(&x, "updated state")?;
    check_result(&P, "updated covariance")?;
    check_result(&nis, "normalised innovation squared")?;
    Ok((x, P, DynInnovation { nu, S, nis }))
}

/// Sequential scalar fusion with R = diag(`r`), linearised once at the prior: the arithmetic
/// of [`Method::Sequential`] in the fixed-size kernel ([`crate::ekf::kernel`]).
fn sequential(
    prior: &DynEstimate,
    nu: Col<f64>,
    H: MatRef<'_, f64>,
    r_diag: &Col<f64>,
) -> Result<(Col<f64>, Mat<f64>, DynInnovation)> {
    check_result(&nu, "innovation nu")?;
    let m = nu.nrows();
    // The innovation of the whole measurement at the prior, as the matrix update reports it.
    let mut S = H * (&prior.P * H.transpose());
    for i in 0..m {
        S[(i, i)] += r_diag[i];
    }
    symmetrise_mut(&mut S);
    check_result(&S, "innovation covariance S")?;
    let llt = S.llt(Side::Lower).map_err(|_| Error::NotPositiveDefinite {
        what: "innovation covariance S",
    })?;
    let nis = nu.transpose() * llt.solve(&nu);

    let (mut x, mut P) = (prior.x.clone(), prior.P.clone());
    for i in 0..m {
        let h = H.row(i);
        let r = r_diag[i];
        let PHt = &P * h.transpose();
        let s = h * &PHt + r;
        if s.is_nan() || s <= 0.0 {
            return Err(Error::NotPositiveDefinite {
                what: "innovation covariance S",
            });
        }
        let K = &PHt * Scale(1.0 / s);
        let nu_i = nu[i] - h * (&x - &prior.x);
        x += &K * Scale(nu_i);
        // Joseph form with A = I − K h: A P = P − K (h P), (A P) Aᵀ = A P − (A P hᵀ) Kᵀ.
        let AP = &P - &K * PHt.transpose();
        let APAt = &AP - (&AP * h.transpose()) * K.transpose();
        P = APAt + (&K * K.transpose()) * Scale(r);
        symmetrise_mut(&mut P);
    }
    check_result(&x, "updated state")?;
    check_result(&P, "updated covariance")?;
    check_result(&nis, "normalised innovation squared")?;
    Ok((x, P, DynInnovation { nu, S, nis }))
}

/// What [`iterate`] found.
struct Iterated {
    posterior: DynEstimate,
    innovation: DynInnovation,
    iterations: usize,
    converged: bool,
    last_step: f64,
}

/// The iterated update of [`Method::Iterated`] on faer, from the first linearisation `o` at the
/// prior and its innovation `nu0`: the loop of [`crate::iterated`], with the same stopping rule,
/// checks and errors. Pure: the prior is not touched.
fn iterate(
    h: &mut impl FnMut(ColRef<'_, f64>) -> DynObservation,
    z: ColRef<'_, f64>,
    prior: &DynEstimate,
    o: DynObservation,
    nu0: Col<f64>,
    R: MatRef<'_, f64>,
    options: &IteratedOptions,
) -> Result<Iterated> {
    options.validate()?;
    let (n, m) = (prior.dim(), z.nrows());
    let (x_prior, P) = (&prior.x, &prior.P);
    let mut x_i = x_prior.clone();
    let mut first: Option<DynInnovation> = None;
    let mut iterations = 0;
    let mut converged = false;
    let mut last_step = f64::INFINITY;
    let (mut H, mut nu) = (o.H, nu0);
    while iterations < options.max_iter {
        iterations += 1;
        if iterations > 1 {
            let o = observe(h, x_i.as_ref(), n, m)?;
            // nu_i = z − h(x_i) − H_i (x⁻ − x_i); at x_0 = x⁻ it is z − h(x⁻), given.
            nu = z - &o.z - &o.H * (x_prior - &x_i);
            H = o.H;
        }
        check_result(&nu, "innovation nu")?;
        // The gain step alone; the covariance is formed once, after the last step.
        let PHt = P * H.transpose();
        let mut S = &H * &PHt + R;
        symmetrise_mut(&mut S);
        check_result(&S, "innovation covariance S")?;
        let llt = S.llt(Side::Lower).map_err(|_| Error::NotPositiveDefinite {
            what: "innovation covariance S",
        })?;
        let x_next = x_prior + &PHt * llt.solve(&nu);
        check_result(&x_next, "iterated state")?;
        if first.is_none() {
            let nis = nu.transpose() * llt.solve(&nu);
            check_result(&nis, "normalised innovation squared")?;
            first = Some(DynInnovation {
                nu: nu.clone(),
                S,
                nis,
            });
        }
        last_step = (&x_next - &x_i).norm_l2();
        x_i = x_next;
        if options.settled(last_step, x_i.norm_l2()) {
            converged = true;
            break;
        }
    }
    options.accept(converged, iterations, last_step)?;
    // The posterior of the last linearisation: x⁻ + K nu (= x_i) and its Joseph covariance.
    let (x, P, _) = joseph(prior, nu, H.as_ref(), R)?;
    let innovation = first.ok_or(Error::NumericalFailure {
        what: "iterated update",
    })?;
    Ok(Iterated {
        posterior: DynEstimate { x, P },
        innovation,
        iterations,
        converged,
        last_step,
    })
}

#[cfg(test)]
mod tests;
