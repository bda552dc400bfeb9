//! The unscented transform and the unscented Kalman filter.
//!
//! Instead of linearising f or h, the unscented transform (UT) pushes a few deterministic
//! *sigma points* through the function itself and takes the weighted mean and covariance of the
//! results. It uses the same model functions as the [`Ekf`](crate::Ekf) — [`Process::value`]
//! and [`Measurement::value`] — and no Jacobian.
//!
//! # The scaled unscented transform
//!
//! For an n-dimensional Gaussian with mean m and covariance P = L Lᵀ (Cholesky), the scaled UT
//! of Wan and van der Merwe ("The unscented Kalman filter for nonlinear estimation", 2000) takes
//! the 2n + 1 points
//!
//! χ₀ = m, χ_{±j} = m ± √(n + λ) L_j (L_j the j-th column of L), λ = α² (n + κ) − n,
//!
//! with mean weights W₀ᵐ = λ/(n + λ), covariance weights W₀ᶜ = W₀ᵐ + 1 − α² + β, and
//! W_{±j} = 1/(2(n + λ)) for all the others. Then for y = f(x),
//!
//! ȳ = Σ Wᵢᵐ f(χᵢ), P_yy = Σ Wᵢᶜ (f(χᵢ) − ȳ)(f(χᵢ) − ȳ)ᵀ, P_xy = Σ Wᵢᶜ (χᵢ − m)(f(χᵢ) − ȳ)ᵀ.
//!
//! The three parameters ([`UnscentedParameters`]):
//!
//! - **α** sets the spread of the points, √(n + λ) = α √(n + κ) standard deviations from the
//!   mean. Small α (the paper suggests 1e-3) samples f close to the mean, capturing its local
//!   curvature, at the price of a large negative W₀ᶜ; α = 1 spreads the points over the bulk
//!   of the distribution.
//! - **β** carries prior knowledge of the distribution's higher moments into W₀ᶜ; β = 2 is
//!   optimal for a Gaussian.
//! - **κ** is a secondary scaling; κ = 3 − n makes the points match the fourth moment of a
//!   Gaussian along each axis (Julier and Uhlmann's choice), κ = 0 is the common default.
//!
//! The default, α = 1, β = 2, κ = 0, gives λ = 0: points at ±√n σ, W₀ᵐ = 0, W₀ᶜ = 2 and all
//! weights nonnegative, so every covariance the UT forms is positive semidefinite by
//! construction. The UT is exact (mean, covariance and cross-covariance) for any affine f, and
//! for any parameters.
//!
//! # Allocation-free
//!
//! The sigma points are never stored: the transform walks the columns of the Cholesky factor,
//! evaluates f at m + c L_j and m − c L_j and accumulates the moments in one pass, about the
//! image of the mean (for y_i = f(χᵢ) − f(m) and their weighted mean d̄,
//! P_yy = Σ_{i≠0} Wᵢ d_i d_iᵀ + (β − α²) d̄ d̄ᵀ and P_xy = Σ_{i≠0} Wᵢ (χᵢ − m) d_iᵀ). Everything is a
//! fixed-size nalgebra matrix on the stack, so no const-generic 2n + 1 is needed.
//!
//! # The filter
//!
//! [`Ukf`] keeps x, P and the Cholesky factor of P (every predict and update checks that the
//! new P is positive definite, and on failure leaves the filter unchanged). Process noise:
//!
//! - [`Ukf::predict`] takes the [`ProcessNoise`] of the EKF. White noise on the inputs enters
//!   *through f*, by augmenting the state with the noisy inputs: the sigma points are taken in
//!   n = NX + n_u dimensions (n_u = the number of inputs with nonzero variance), the extra
//!   points moving one input by ±√(n + λ) σ with the state at its mean. No Jacobian G is
//!   needed, and the nonlinearity of f in u is honoured. Random walks add diag(q) · dt to P⁻.
//! - [`Ukf::predict_with_q`] adds a full Q after the transform (n = NX).
//!
//! Measurement noise R is additive: S = P_zz + R.
#![allow(non_snake_case)]

use nalgebra::{Cholesky, SMatrix, SVector};

use crate::ekf::{
    check_covariance, check_finite, check_noise_covariance, check_process_noise, check_result,
    symmetrise, Estimate, Innovation,
};
use crate::error::{Error, Result};
use crate::model::{wrap_angle, Measurement, Process, ProcessNoise};
use crate::smoother::Observer;

/// The parameters α, β, κ of the scaled unscented transform (see the
/// [module documentation](self) for their meaning).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct UnscentedParameters {
    /// Spread of the sigma points: they lie α √(n + κ) standard deviations from the mean.
    /// Positive.
    pub alpha: f64,
    /// Prior knowledge of the distribution in the central covariance weight; 2 for a Gaussian.
    pub beta: f64,
    /// Secondary scaling; n + κ must be positive for the dimension n transformed.
    pub kappa: f64,
}

impl Default for UnscentedParameters {
    /// α = 1, β = 2, κ = 0: all weights nonnegative (W₀ᵐ = 0, W₀ᶜ = 2, Wᵢ = 1/(2n)).
    fn default() -> Self {
        Self {
            alpha: 1.0,
            beta: 2.0,
            kappa: 0.0,
        }
    }
}

/// The sigma-point weights of the scaled unscented transform in n dimensions.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SigmaWeights {
    /// The dimension n transformed.
    pub n: usize,
    /// λ = α² (n + κ) − n.
    pub lambda: f64,
    /// √(n + λ): the points are m ± `spread` · L_j.
    pub spread: f64,
    /// W₀ᵐ = λ/(n + λ), the mean weight of the central point.
    pub mean0: f64,
    /// W₀ᶜ = W₀ᵐ + 1 − α² + β, the covariance weight of the central point.
    pub cov0: f64,
    /// Wᵢ = 1/(2(n + λ)), the mean and covariance weight of each of the 2n other points.
    pub other: f64,
}

impl UnscentedParameters {
    /// The weights for an n-dimensional transform.
    ///
    /// Fails with [`Error::InvalidArgument`] unless α is positive and finite, β and κ are
    /// finite, n ≥ 1 and n + κ > 0.
    ///
    /// # Example
    ///
    /// ```
    /// use approx::assert_relative_eq;
    /// use estimator_core::ukf::UnscentedParameters;
    ///
    /// # fn main() -> estimator_core::Result<()> {
    /// // The default in 2 dimensions: λ = 0, points at ±√2 σ, W₀ᵐ = 0, W₀ᶜ = 2, Wᵢ = 1/4.
    /// let w = UnscentedParameters::default().weights(2)?;
    /// assert_relative_eq!(w.spread, 2f64.sqrt());
    /// assert_eq!((w.mean0, w.cov0, w.other), (0.0, 2.0, 0.25));
    /// // The mean weights sum to 1.
    /// let w = UnscentedParameters { alpha: 1e-3, beta: 2.0, kappa: 0.0 }.weights(3)?;
    /// assert_relative_eq!(w.mean0 + 6.0 * w.other, 1.0, epsilon = 1e-9);
    /// # Ok(())
    /// # }
    /// ```
    pub fn weights(&self, n: usize) -> Result<SigmaWeights> {
        let Self { alpha, beta, kappa } = *self;
        if !(alpha.is_finite() && alpha > 0.0) {
            return Err(Error::InvalidArgument {
                what: "unscented parameter alpha",
                reason: "must be positive and finite",
            });
        }
        if !(beta.is_finite() && kappa.is_finite()) {
            return Err(Error::InvalidArgument {
                what: "unscented parameters beta and kappa",
                reason: "must be finite",
            });
        }
        if n == 0 {
            return Err(Error::InvalidArgument {
                what: "unscented transform dimension",
                reason: "must be at least 1",
            });
        }
        let nf = n as f64;
        if nf + kappa <= 0.0 {
            return Err(Error::InvalidArgument {
                what: "unscented parameter kappa",
                reason: "n + kappa must be positive",
            });
        }
        let scale = alpha * alpha * (nf + kappa); // n + λ
        let lambda = scale - nf;
        let mean0 = lambda / scale;
        Ok(SigmaWeights {
            n,
            lambda,
            spread: scale.sqrt(),
            mean0,
            cov0: mean0 + 1.0 - alpha * alpha + beta,
            other: 0.5 / scale,
        })
    }
}

/// The result of an unscented transform of x ~ (m, P) through y = f(x).
#[derive(Debug, Clone, PartialEq)]
pub struct Transformed<const N: usize, const M: usize> {
    /// The mean ȳ of y.
    pub mean: SVector<f64, M>,
    /// The covariance P_yy of y (exactly symmetric).
    pub covariance: SMatrix<f64, M, M>,
    /// The cross-covariance P_xy of x and y.
    pub cross_covariance: SMatrix<f64, N, M>,
}

/// The unscented transform of x ~ (m, P) through y = f(x) (see the [module
/// documentation](self)). Allocation-free; f is called 2N + 1 times.
///
/// Fails with [`Error::NonFinite`] if m or P holds NaN or infinity, [`Error::NotSymmetric`] or
/// [`Error::NotPositiveDefinite`] if P is not symmetric positive definite,
/// [`Error::InvalidArgument`] on bad parameters, and [`Error::NumericalFailure`] if f returns a
/// non-finite value.
///
/// # Example
///
/// Polar to Cartesian, (r, θ) ↦ (r cos θ, r sin θ), with θ uncertain by σ = 0.5 rad. For a
/// Gaussian θ, E[cos θ] = cos θ̄ e^(−σ²/2): the mean is pulled towards the origin. The UT sees
/// most of that pull; the linearisation (the EKF's mean f(m)) sees none.
///
/// ```
/// use estimator_core::nalgebra::{matrix, vector, SVector};
/// use estimator_core::ukf::{unscented_transform, UnscentedParameters};
///
/// # fn main() -> estimator_core::Result<()> {
/// let (m, P) = (vector![1.0, 0.0], matrix![0.0001, 0.0; 0.0, 0.25]);
/// let polar = |x: &SVector<f64, 2>| vector![x[0] * x[1].cos(), x[0] * x[1].sin()];
/// let ut = unscented_transform(&m, &P, &UnscentedParameters::default(), polar)?;
/// let exact = (-0.25f64 / 2.0).exp(); // E[x] = r̄ cos θ̄ e^(−σ²/2) = 0.8825
/// let linearised = polar(&m)[0]; // 1
/// assert!((ut.mean[0] - exact).abs() < 0.1 * (linearised - exact).abs());
/// assert!(ut.mean[1].abs() < 1e-15);
/// # Ok(())
/// # }
/// ```
pub fn unscented_transform<const N: usize, const M: usize>(
    m: &SVector<f64, N>,
    P: &SMatrix<f64, N, N>,
    params: &UnscentedParameters,
    mut f: impl FnMut(&SVector<f64, N>) -> SVector<f64, M>,
) -> Result<Transformed<N, M>> {
    check_finite(m, "mean m")?;
    let P = check_covariance(P, "covariance P")?;
    let L = cholesky_factor(&P, "covariance P")?;
    let w = params.weights(N)?;
    let mut acc = Moments::new(f(m))?;
    for j in 0..N {
        let dx = L.column(j) * w.spread;
        acc.add_pair(Some(&dx), f(&(m + dx)), f(&(m - dx)))?;
    }
    acc.finish(&w, params)
}

/// The lower-triangular Cholesky factor L of a covariance, P = L Lᵀ.
/// The most angle components a vector may have (the UKF keeps their sums on the stack).
const MAX_ANGLES: usize = 16;

fn cholesky_factor<const N: usize>(
    P: &SMatrix<f64, N, N>,
    what: &'static str,
) -> Result<SMatrix<f64, N, N>> {
    Cholesky::new(*P)
        .map(|c| c.unpack())
        .ok_or(Error::NotPositiveDefinite { what })
}

/// Running sums of an unscented transform about the image y₀ of the mean: Σ d, Σ d dᵀ and
/// Σ δ dᵀ over the non-central points, d = y − y₀ and δ = χ − m.
struct Moments<const N: usize, const M: usize> {
    /// Components of y that are angles: their deviations are wrapped and their mean is the
    /// circular mean.
    angles: &'static [usize],
    /// Σ sin dᵢ and Σ cos dᵢ of the angle components (same order as `angles`), over the 2n
    /// outer points.
    sum_sin: [f64; MAX_ANGLES],
    sum_cos: [f64; MAX_ANGLES],
    y0: SVector<f64, M>,
    sum_d: SVector<f64, M>,
    sum_dd: SMatrix<f64, M, M>,
    sum_xd: SMatrix<f64, N, M>,
}

impl<const N: usize, const M: usize> Moments<N, M> {
    fn new(y0: SVector<f64, M>) -> Result<Self> {
        Self::with_angles(y0, &[])
    }

    fn with_angles(y0: SVector<f64, M>, angles: &'static [usize]) -> Result<Self> {
        check_result(&y0, "transformed sigma point")?;
        if angles.len() > MAX_ANGLES || angles.iter().any(|&i| i >= M) {
            return Err(Error::InvalidArgument {
                what: "angle components",
                reason: "more than 16, or an index past the end of the vector",
            });
        }
        Ok(Self {
            angles,
            sum_sin: [0.0; MAX_ANGLES],
            sum_cos: [0.0; MAX_ANGLES],
            y0,
            sum_d: SVector::zeros(),
            sum_dd: SMatrix::zeros(),
            sum_xd: SMatrix::zeros(),
        })
    }

    /// The images of the pair of points m ± δ; δ = `None` for a direction outside x (an
    /// augmented noise component), which has no cross-covariance with x.
    fn add_pair(
        &mut self,
        dx: Option<&SVector<f64, N>>,
        y_plus: SVector<f64, M>,
        y_minus: SVector<f64, M>,
    ) -> Result<()> {
        check_result(&y_plus, "transformed sigma point")?;
        check_result(&y_minus, "transformed sigma point")?;
        let (mut dp, mut dm) = (y_plus - self.y0, y_minus - self.y0);
        for (k, &i) in self.angles.iter().enumerate() {
            dp[i] = wrap_angle(dp[i]);
            dm[i] = wrap_angle(dm[i]);
            self.sum_sin[k] += dp[i].sin() + dm[i].sin();
            self.sum_cos[k] += dp[i].cos() + dm[i].cos();
        }
        self.sum_d += dp + dm;
        self.sum_dd += dp * dp.transpose() + dm * dm.transpose();
        if let Some(dx) = dx {
            self.sum_xd += dx * (dp - dm).transpose();
        }
        Ok(())
    }

    fn finish(self, w: &SigmaWeights, params: &UnscentedParameters) -> Result<Transformed<N, M>> {
        // ȳ = W₀ᵐ y₀ + W Σ yᵢ = y₀ + W Σ dᵢ, as W₀ᵐ + 2n W = 1.
        let mut d_mean = self.sum_d * w.other;
        let central = params.beta - params.alpha * params.alpha;
        let covariance = if self.angles.is_empty() {
            symmetrise(self.sum_dd * w.other + d_mean * d_mean.transpose() * central)
        } else {
            // The circular mean of an angle: δ = atan2(Σ wᵢ sin dᵢ, Σ wᵢ cos dᵢ), d₀ = 0. With
            // any δ, Σ wᶜᵢ (dᵢ − δ)(dᵢ − δ)ᵀ = W Σ ddᵀ − W (Σd δᵀ + δ Σdᵀ) + (W₀ᶜ + 2nW) δδᵀ
            // (which for δ = W Σ d is the formula above).
            for (k, &i) in self.angles.iter().enumerate() {
                let (s, c) = (self.sum_sin[k], self.sum_cos[k]);
                d_mean[i] = (w.other * s).atan2(w.mean0 + w.other * c);
            }
            let sd = self.sum_d * d_mean.transpose();
            symmetrise(
                self.sum_dd * w.other - (sd + sd.transpose()) * w.other
                    + d_mean * d_mean.transpose() * (w.cov0 + 2.0 * w.n as f64 * w.other),
            )
        };
        let mut mean = self.y0 + d_mean;
        for &i in self.angles {
            mean[i] = wrap_angle(mean[i]);
        }
        let cross_covariance = self.sum_xd * w.other;
        check_result(&mean, "unscented mean")?;
        check_result(&covariance, "unscented covariance")?;
        check_result(&cross_covariance, "unscented cross-covariance")?;
        Ok(Transformed {
            mean,
            covariance,
            cross_covariance,
        })
    }
}

/// An unscented Kalman filter: a state estimate x, its covariance P (kept positive definite,
/// with its Cholesky factor) and the parameters of its unscented transforms.
///
/// Used like the [`Ekf`](crate::Ekf), with the same models: [`predict`](Ukf::predict) through
/// [`Process::value`], [`update`](Ukf::update) through [`Measurement::value`]; no Jacobian is
/// evaluated. See the [module documentation](self) for how the noise enters.
///
/// # Example
///
/// A cart (position, velocity) observed by the range to a beacon 2 m beside its track.
///
/// ```
/// use approx::assert_relative_eq;
/// use estimator_core::nalgebra::{matrix, vector, SMatrix, SVector};
/// use estimator_core::ukf::Ukf;
/// use estimator_core::{Measurement, Observation, Process, ProcessNoise, Transition};
/// # use estimator_core::symbolic::SymbolicFunction;
///
/// /// p' = p + v dt, v' = v + a dt; the parameter is dt.
/// struct Cart;
/// impl Process<2, 1> for Cart {
///     type Params = f64;
///     const NAME: &'static str = "cart";
///     fn value(&self, x: &SVector<f64, 2>, u: &SVector<f64, 1>, dt: &f64) -> SVector<f64, 2> {
///         vector![x[0] + x[1] * dt, x[1] + u[0] * dt]
///     }
///     fn step_length(&self, dt: &f64) -> Option<f64> {
///         Some(*dt)
///     }
/// #   fn transition(&self, x: &SVector<f64, 2>, u: &SVector<f64, 1>, dt: &f64) -> Transition<2, 1> { unimplemented!() }
/// #   fn propagate_covariance(&self, F: &SMatrix<f64, 2, 2>, P: &SMatrix<f64, 2, 2>) -> SMatrix<f64, 2, 2> { unimplemented!() }
/// #   fn input_noise_covariance(&self, G: &SMatrix<f64, 2, 1>, var: &SVector<f64, 1>) -> SMatrix<f64, 2, 2> { unimplemented!() }
/// #   fn default_noise(&self) -> ProcessNoise<2, 1> { ProcessNoise::zeros() }
/// #   fn symbolic(&self) -> &'static SymbolicFunction { unimplemented!() }
/// }
///
/// /// The range to a beacon at (0, 2).
/// struct Range;
/// impl Measurement<2, 1> for Range {
///     type Params = ();
///     const NAME: &'static str = "range";
///     fn value(&self, x: &SVector<f64, 2>, _: &()) -> SVector<f64, 1> {
///         vector![(x[0] * x[0] + 4.0).sqrt()]
///     }
///     fn default_variance(&self) -> Option<SVector<f64, 1>> {
///         Some(vector![1e-4]) // σ = 1 cm
///     }
/// #   fn observe(&self, x: &SVector<f64, 2>, _: &()) -> Observation<2, 1> { unimplemented!() }
/// #   fn h_mul<const C: usize>(&self, H: &SMatrix<f64, 1, 2>, M: &SMatrix<f64, 2, C>) -> SMatrix<f64, 1, C> { unimplemented!() }
/// #   fn mul_ht<const C: usize>(&self, M: &SMatrix<f64, C, 2>, H: &SMatrix<f64, 1, 2>) -> SMatrix<f64, C, 1> { unimplemented!() }
/// #   fn symbolic(&self) -> &'static SymbolicFunction { unimplemented!() }
/// }
///
/// # fn main() -> estimator_core::Result<()> {
/// let mut ukf = Ukf::new(vector![1.0, 0.0], matrix![0.25, 0.0; 0.0, 1.0])?;
/// let noise = ProcessNoise { input_variance: vector![0.01], random_walk: vector![0.0, 0.0] };
/// let dt = 0.1;
/// // The cart starts at 1.5 m and moves at 1 m/s, unaccelerated.
/// for k in 1..=100 {
///     ukf.predict(&Cart, &vector![0.0], &dt, &noise)?;
///     let p = 1.5 + k as f64 * dt;
///     let innovation = ukf.update_default(&Range, &vector![(p * p + 4.0).sqrt()], &())?;
///     assert!(innovation.nis >= 0.0);
/// }
/// assert_relative_eq!(ukf.state()[0], 11.5, epsilon = 0.01);
/// assert_relative_eq!(ukf.state()[1], 1.0, epsilon = 0.01);
/// # Ok(())
/// # }
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct Ukf<const NX: usize, O = ()> {
    est: Estimate<NX>,
    /// Lower-triangular Cholesky factor of P.
    L: SMatrix<f64, NX, NX>,
    params: UnscentedParameters,
    observer: O,
}

crate::ekf::gaussian_estimate!(@read Ukf);

impl<const NX: usize> Ukf<NX> {
    /// A filter at x0 with covariance P0 and the default [`UnscentedParameters`].
    ///
    /// Fails if x0 or P0 holds a non-finite entry, or P0 is not symmetric (to a relative
    /// tolerance of 1e-9) or not positive definite.
    pub fn new(x0: SVector<f64, NX>, P0: SMatrix<f64, NX, NX>) -> Result<Self> {
        Self::with_parameters(x0, P0, UnscentedParameters::default())
    }

    /// A filter at x0 with covariance P0 and the given sigma-point parameters.
    ///
    /// Fails as [`new`](Ukf::new) does, and with [`Error::InvalidArgument`] if the parameters
    /// are invalid for an NX-dimensional transform ([`UnscentedParameters::weights`]).
    pub fn with_parameters(
        x0: SVector<f64, NX>,
        P0: SMatrix<f64, NX, NX>,
        params: UnscentedParameters,
    ) -> Result<Self> {
        Self::with_observer(x0, P0, params, ())
    }
}

impl<const NX: usize> Ukf<NX> {
    /// The pure form of [`predict`](Ukf::predict): (x, P) → (x⁻, P⁻) with the sigma-point
    /// `parameters`, the same checks and the same numbers as a filter at `prior`; `prior` is
    /// left as it is. Also fails as [`with_parameters`](Ukf::with_parameters) does on `prior`.
    pub fn predicted<M: Process<NX, NU>, const NU: usize>(
        prior: &Estimate<NX>,
        parameters: &UnscentedParameters,
        model: &M,
        u: &SVector<f64, NU>,
        params: &M::Params,
        noise: &ProcessNoise<NX, NU>,
    ) -> Result<Estimate<NX>> {
        let mut ukf = Ukf::with_parameters(prior.x, prior.P, *parameters)?;
        ukf.predict(model, u, params, noise)?;
        Ok(ukf.est)
    }

    /// The pure form of [`update`](Ukf::update): (x⁻, P⁻) → (x⁺, P⁺) and the innovation, with
    /// the same checks and the same numbers as a filter at `prior`; `prior` is left as it is.
    pub fn updated<M: Measurement<NX, NZ>, const NZ: usize>(
        prior: &Estimate<NX>,
        parameters: &UnscentedParameters,
        model: &M,
        z: &SVector<f64, NZ>,
        params: &M::Params,
        R: &SMatrix<f64, NZ, NZ>,
    ) -> Result<(Estimate<NX>, Innovation<NZ>)> {
        let mut ukf = Ukf::with_parameters(prior.x, prior.P, *parameters)?;
        let innovation = ukf.update(model, z, params, R)?;
        Ok((ukf.est, innovation))
    }
}

impl<const NX: usize, O: Observer<NX>> Ukf<NX, O> {
    /// A filter at x0 with covariance P0 and the given sigma-point parameters, telling
    /// `observer` of every step (e.g. a [`Recording`](crate::smoother::Recording) for the
    /// unscented RTS smoother). Fails as [`with_parameters`](Ukf::with_parameters) does.
    pub fn with_observer(
        x0: SVector<f64, NX>,
        P0: SMatrix<f64, NX, NX>,
        params: UnscentedParameters,
        observer: O,
    ) -> Result<Self> {
        let est = Estimate::new(x0, P0)?;
        let L = cholesky_factor(&est.P, "initial covariance P0")?;
        params.weights(NX)?;
        Ok(Self {
            est,
            L,
            params,
            observer,
        })
    }

    /// The sigma-point parameters.
    pub fn parameters(&self) -> &UnscentedParameters {
        &self.params
    }

    /// Replaces the covariance, with the checks of [`new`](Ukf::new).
    pub fn set_covariance(&mut self, P: SMatrix<f64, NX, NX>) -> Result<()> {
        let P = check_covariance(&P, "covariance P")?;
        self.L = cholesky_factor(&P, "covariance P")?;
        self.est.P = P;
        Ok(())
    }

    /// Propagates the estimate through the process model with diagonal process noise, the
    /// input noise through f by augmentation (see the [module documentation](self)):
    /// x⁻ and P⁻ are the UT mean and covariance of f(x, u + w), w ~ N(0, diag(
    /// `noise.input_variance`)), plus diag(`noise.random_walk`) · dt.
    ///
    /// For an f linear in x and u this is exactly [`Ekf::predict`](crate::Ekf::predict).
    ///
    /// Fails as `Ekf::predict` does (non-finite or negative noise, a random walk without a step
    /// length, f non-finite at a sigma point), with [`Error::InvalidArgument`] if the
    /// parameters are invalid for the augmented dimension, and with
    /// [`Error::NotPositiveDefinite`] (`what` = `"predicted covariance"`) if P⁻ is not positive
    /// definite. On error the filter is unchanged.
    pub fn predict<M: Process<NX, NU>, const NU: usize>(
        &mut self,
        model: &M,
        u: &SVector<f64, NU>,
        params: &M::Params,
        noise: &ProcessNoise<NX, NU>,
    ) -> Result<()> {
        let random_walk = check_process_noise(model, u, params, noise)?;
        let noisy_inputs = noise.input_variance.iter().filter(|&&q| q > 0.0).count();
        let w = self.params.weights(NX + noisy_inputs)?;
        let y0 = model.value(&self.est.x, u, params);
        let mut acc = Moments::<NX, NX>::with_angles(y0, model.angles())?;
        for j in 0..NX {
            let dx = self.L.column(j) * w.spread;
            let plus = model.value(&(self.est.x + dx), u, params);
            let minus = model.value(&(self.est.x - dx), u, params);
            acc.add_pair(O::CROSS.then_some(&dx), plus, minus)?;
        }
        for (k, &q) in noise.input_variance.iter().enumerate() {
            if q > 0.0 {
                let mut du = SVector::<f64, NU>::zeros();
                du[k] = w.spread * q.sqrt();
                let plus = model.value(&self.est.x, &(u + du), params);
                let minus = model.value(&self.est.x, &(u - du), params);
                acc.add_pair(None, plus, minus)?;
            }
        }
        let t = acc.finish(&w, &self.params)?;
        let mut P = t.covariance;
        if let Some(Qrw) = random_walk {
            P += Qrw;
        }
        self.commit_prediction(t.mean, P, &t.cross_covariance)
    }

    /// Propagates the estimate with a full, additive process noise covariance Q: x⁻ and P⁻ are
    /// the UT mean and covariance of f(x, u), plus Q.
    ///
    /// Fails if u or Q is non-finite, Q is not symmetric, f is non-finite at a sigma point, or
    /// P⁻ is not positive definite. On error the filter is unchanged.
    pub fn predict_with_q<M: Process<NX, NU>, const NU: usize>(
        &mut self,
        model: &M,
        u: &SVector<f64, NU>,
        params: &M::Params,
        Q: &SMatrix<f64, NX, NX>,
    ) -> Result<()> {
        check_finite(u, "input u")?;
        check_noise_covariance(Q, "process noise Q")?;
        let t = self.transform(|x| model.value(x, u, params), model.angles(), O::CROSS)?;
        self.commit_prediction(t.mean, t.covariance + Q, &t.cross_covariance)
    }

    /// Fuses the measurement z with additive noise covariance R:
    ///
    /// ẑ, P_zz, P_xz from the UT of h; nu = z − ẑ, S = P_zz + R, K = P_xz S⁻¹ (by a Cholesky
    /// solve), x⁺ = x⁻ + K nu, P⁺ = P⁻ − K S Kᵀ.
    ///
    /// Returns the innovation as [`Ekf::update`](crate::Ekf::update) does (nu, S and the NIS,
    /// with ẑ the UT mean instead of h(x⁻)). For a linear h it equals the Kalman update.
    ///
    /// Fails if z or R is non-finite, R is not symmetric, h is non-finite at a sigma point, S
    /// is not positive definite (`what` = `"innovation covariance S"`), or P⁺ is not (`what` =
    /// `"updated covariance"`). On error the filter is unchanged.
    pub fn update<M: Measurement<NX, NZ>, const NZ: usize>(
        &mut self,
        model: &M,
        z: &SVector<f64, NZ>,
        params: &M::Params,
        R: &SMatrix<f64, NZ, NZ>,
    ) -> Result<Innovation<NZ>> {
        check_finite(z, "measurement z")?;
        check_noise_covariance(R, "measurement noise R")?;
        // ANCHOR: toolkit_ukf_update
        let t = self.transform(|x| model.value(x, params), model.angles(), true)?;
        let nu = model.residual(z, &t.mean);
        let S = symmetrise(t.covariance + R);
        check_result(&S, "innovation covariance S")?;
        let cholS = Cholesky::new(S).ok_or(Error::NotPositiveDefinite {
            what: "innovation covariance S",
        })?;
        let Kt = cholS.solve(&t.cross_covariance.transpose());
        let K = Kt.transpose();
        let x = self.est.x + K * nu;
        // K S Kᵀ = P_xz S⁻¹ P_xzᵀ = K P_xzᵀ.
        let P = self.est.P - K * t.cross_covariance.transpose();
        // ANCHOR_END: toolkit_ukf_update
        let nis = nu.dot(&cholS.solve(&nu));
        check_result(&nis, "normalised innovation squared")?;
        let prior = self.commit(x, P, "updated covariance")?;
        self.observer.updated(&prior, &self.est);
        Ok(Innovation { nu, S, nis })
    }

    /// [`update`](Ukf::update) with R = diag of the variances the model declares.
    ///
    /// Fails with [`Error::InvalidArgument`] if the model declares none.
    pub fn update_default<M: Measurement<NX, NZ>, const NZ: usize>(
        &mut self,
        model: &M,
        z: &SVector<f64, NZ>,
        params: &M::Params,
    ) -> Result<Innovation<NZ>> {
        let r = model.default_variance().ok_or(Error::InvalidArgument {
            what: "measurement noise",
            reason: "the model declares no default variance; pass R to `update`",
        })?;
        self.update(model, z, params, &SMatrix::from_diagonal(&r))
    }

    /// The UT of the current estimate through f, using the stored factor.
    fn transform<const M: usize>(
        &self,
        mut f: impl FnMut(&SVector<f64, NX>) -> SVector<f64, M>,
        angles: &'static [usize],
        cross: bool,
    ) -> Result<Transformed<NX, M>> {
        let w = self.params.weights(NX)?;
        let mut acc = Moments::with_angles(f(&self.est.x), angles)?;
        for j in 0..NX {
            let dx = self.L.column(j) * w.spread;
            let (plus, minus) = (f(&(self.est.x + dx)), f(&(self.est.x - dx)));
            acc.add_pair(cross.then_some(&dx), plus, minus)?;
        }
        acc.finish(&w, &self.params)
    }

    /// Checks and stores a new estimate, with the Cholesky factor of its covariance.
    fn commit(
        &mut self,
        x: SVector<f64, NX>,
        P: SMatrix<f64, NX, NX>,
        what: &'static str,
    ) -> Result<Estimate<NX>> {
        check_result(&x, "new state")?;
        check_result(&P, what)?;
        let P = symmetrise(P);
        let L = cholesky_factor(&P, what)?;
        self.L = L;
        Ok(std::mem::replace(&mut self.est, Estimate { x, P }))
    }

    /// Commits a prediction and tells the observer, with Dᵀ = Cov(x_{k+1}, x_k) from the
    /// sigma points' cross covariance (computed only when the observer asks for it).
    fn commit_prediction(
        &mut self,
        x: SVector<f64, NX>,
        P: SMatrix<f64, NX, NX>,
        cross: &SMatrix<f64, NX, NX>,
    ) -> Result<()> {
        let prior = self.commit(x, P, "predicted covariance")?;
        let cross_t = O::CROSS.then(|| cross.transpose());
        self.observer.predicted(&prior, &self.est, cross_t.as_ref());
        Ok(())
    }
}

#[cfg(test)]
mod tests;
