//! The linear Kalman filter, with F, G and H given as matrices.
//!
//! x⁻ = F x + G u, P⁻ = F P Fᵀ + Q; then for a measurement z = H x + v, v ~ N(0, R):
//! nu = z − H x⁻, S = H P⁻ Hᵀ + R, K = P⁻ Hᵀ S⁻¹, x⁺ = x⁻ + K nu and the Joseph form
//! P⁺ = (I − KH) P⁻ (I − KH)ᵀ + K R Kᵀ. On error a call leaves the filter unchanged.
#![allow(non_snake_case)]

use nalgebra::{SMatrix, SVector};

use crate::ekf::{
    check_finite, check_noise_covariance, check_result, finish_prediction, joseph_update, DenseH,
    Estimate, Innovation,
};
use crate::error::Result;
use crate::smoother::Observer;

/// A linear Kalman filter: a state estimate x with its covariance P.
///
/// As with [`Ekf`](crate::Ekf), a step without a measurement is a [`predict`](Kf::predict)
/// alone; measurements of different sensors are [`update`](Kf::update)s with their own H and R.
///
/// # Example
///
/// Constant velocity in one dimension (state: position, velocity), observed in position.
///
/// ```
/// use approx::assert_relative_eq;
/// use estimator_core::nalgebra::{matrix, vector};
/// use estimator_core::Kf;
///
/// # fn main() -> estimator_core::Result<()> {
/// let dt = 1.0;
/// let F = matrix![1.0, dt; 0.0, 1.0];
/// let Q = matrix![0.0, 0.0; 0.0, 0.0];
/// let H = matrix![1.0, 0.0];
/// let R = matrix![0.01];
/// let mut kf = Kf::new(vector![0.0, 0.0], matrix![100.0, 0.0; 0.0, 100.0])?;
/// for k in 1..=20 {
///     kf.predict(&F, &Q)?;
///     let z = vector![2.0 * k as f64]; // moving at 2 m/s, noise-free for the example
///     let innovation = kf.update(&H, &z, &R)?;
///     assert!(innovation.S[(0, 0)] > 0.0);
/// }
/// assert_relative_eq!(kf.state()[0], 40.0, epsilon = 1e-4);
/// assert_relative_eq!(kf.state()[1], 2.0, epsilon = 1e-4);
/// # Ok(())
/// # }
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct Kf<const NX: usize, O = ()> {
    est: Estimate<NX>,
    observer: O,
}

crate::ekf::gaussian_estimate!(Kf);

impl<const NX: usize> Kf<NX> {
    /// The pure form of [`predict_with_input`](Kf::predict_with_input): (x, P) → (x⁻, P⁻),
    /// with the same checks and the same numbers; `prior` is left as it is.
    pub fn predicted<const NU: usize>(
        prior: &Estimate<NX>,
        F: &SMatrix<f64, NX, NX>,
        G: &SMatrix<f64, NX, NU>,
        u: &SVector<f64, NU>,
        Q: &SMatrix<f64, NX, NX>,
    ) -> Result<Estimate<NX>> {
        let mut kf = Kf {
            est: prior.clone(),
            observer: (),
        };
        kf.predict_with_input(F, G, u, Q)?;
        Ok(kf.est)
    }

    /// The pure form of [`update`](Kf::update): (x⁻, P⁻) → (x⁺, P⁺) and the innovation at the
    /// prior, with the same checks and the same numbers; `prior` is left as it is.
    pub fn updated<const NZ: usize>(
        prior: &Estimate<NX>,
        H: &SMatrix<f64, NZ, NX>,
        z: &SVector<f64, NZ>,
        R: &SMatrix<f64, NZ, NZ>,
    ) -> Result<(Estimate<NX>, Innovation<NZ>)> {
        let mut kf = Kf {
            est: prior.clone(),
            observer: (),
        };
        let innovation = kf.update(H, z, R)?;
        Ok((kf.est, innovation))
    }
}

impl<const NX: usize, O: Observer<NX>> Kf<NX, O> {
    /// Prediction without input: x⁻ = F x, P⁻ = F P Fᵀ + Q.
    ///
    /// Fails if F or Q is non-finite, Q is not symmetric, or the result overflows.
    pub fn predict(&mut self, F: &SMatrix<f64, NX, NX>, Q: &SMatrix<f64, NX, NX>) -> Result<()> {
        self.predict_with_input::<0>(F, &SMatrix::zeros(), &SVector::zeros(), Q)
    }

    /// Prediction with a known input u: x⁻ = F x + G u, P⁻ = F P Fᵀ + Q.
    ///
    /// Fails if F, G, u or Q is non-finite, Q is not symmetric, or the result overflows.
    pub fn predict_with_input<const NU: usize>(
        &mut self,
        F: &SMatrix<f64, NX, NX>,
        G: &SMatrix<f64, NX, NU>,
        u: &SVector<f64, NU>,
        Q: &SMatrix<f64, NX, NX>,
    ) -> Result<()> {
        check_finite(F, "transition matrix F")?;
        check_finite(G, "input matrix G")?;
        check_finite(u, "input u")?;
        check_noise_covariance(Q, "process noise Q")?;
        let x = F * self.est.x + G * u;
        let P = F * self.est.P * F.transpose() + Q;
        let (x, P) = finish_prediction(x, P)?;
        let prior = std::mem::replace(&mut self.est, Estimate { x, P });
        // Cov(x_{k+1}, x_k) = F P_k.
        let cross_t = O::CROSS.then(|| F * prior.P);
        self.observer.predicted(&prior, &self.est, cross_t.as_ref());
        Ok(())
    }

    /// Fuses the measurement z = H x + v with noise covariance R (Joseph form) and returns the
    /// innovation at the prior.
    ///
    /// Fails if H, z or R is non-finite, R is not symmetric, or S = H P Hᵀ + R is not positive
    /// definite ([`Error::NotPositiveDefinite`](crate::Error::NotPositiveDefinite)).
    pub fn update<const NZ: usize>(
        &mut self,
        H: &SMatrix<f64, NZ, NX>,
        z: &SVector<f64, NZ>,
        R: &SMatrix<f64, NZ, NZ>,
    ) -> Result<Innovation<NZ>> {
        check_finite(H, "measurement matrix H")?;
        check_finite(z, "measurement z")?;
        check_noise_covariance(R, "measurement noise R")?;
        let nu = z - H * self.est.x;
        check_result(&nu, "innovation nu")?;
        let (x, P, innovation) = joseph_update(&DenseH, &self.est.x, &self.est.P, nu, H, R)?;
        let prior = std::mem::replace(&mut self.est, Estimate { x, P });
        self.observer.updated(&prior, &self.est);
        Ok(innovation)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The pure forms give the in-place filter's numbers bit for bit and leave their prior as
    /// it was; an error leaves it too.
    #[test]
    fn pure_forms_equal_the_in_place_steps() {
        let F = nalgebra::matrix![1.0, 0.1; 0.0, 1.0];
        let G = nalgebra::matrix![0.005; 0.1];
        let Q = nalgebra::matrix![1e-4, 2e-5; 2e-5, 4e-4];
        let (H, R) = (nalgebra::matrix![1.0, 0.0], nalgebra::matrix![0.25]);
        let mut kf = Kf::new(
            nalgebra::vector![1.0, -0.5],
            nalgebra::matrix![2.0, 0.3; 0.3, 1.0],
        )
        .unwrap();
        let prior = kf.estimate().clone();
        let u = nalgebra::vector![0.7];
        let predicted = Kf::predicted(&prior, &F, &G, &u, &Q).unwrap();
        kf.predict_with_input(&F, &G, &u, &Q).unwrap();
        assert_eq!(&predicted, kf.estimate());
        let z = nalgebra::vector![1.3];
        let (updated, innovation) = Kf::updated(&predicted, &H, &z, &R).unwrap();
        assert_eq!(innovation, kf.update(&H, &z, &R).unwrap());
        assert_eq!(&updated, kf.estimate());
        assert_eq!(
            prior,
            Estimate {
                x: nalgebra::vector![1.0, -0.5],
                P: nalgebra::matrix![2.0, 0.3; 0.3, 1.0]
            }
        );
        let bad = nalgebra::matrix![f64::NAN];
        assert!(Kf::updated(&predicted, &H, &z, &bad).is_err());
    }
    use crate::error::Error;
    use crate::lsq::wls;
    use approx::assert_relative_eq;
    use nalgebra::{matrix, vector, DMatrix, DVector};
    use rand::rngs::StdRng;
    use rand::SeedableRng;
    use rand_distr::{Distribution, Normal};

    /// Scalar random walk x_k = x_{k−1} + w, z = x + v. In steady state the prior variance
    /// solves P⁻ = P⁻ r/(P⁻ + r) + q, i.e. P⁻² − q P⁻ − q r = 0, so
    /// P⁻ = (q + √(q² + 4 q r))/2, the gain is K = P⁻/(P⁻ + r) and P⁺ = (1 − K) P⁻.
    #[test]
    fn scalar_random_walk_gain_converges_to_closed_form() {
        let (q, r): (f64, f64) = (0.1, 2.0);
        let P_prior = (q + (q * q + 4.0 * q * r).sqrt()) / 2.0;
        let K_ss = P_prior / (P_prior + r);

        let mut rng = StdRng::seed_from_u64(42);
        let w = Normal::new(0.0, q.sqrt()).unwrap();
        let v = Normal::new(0.0, r.sqrt()).unwrap();
        let mut truth = 0.0;
        let mut kf = Kf::new(vector![3.0], matrix![10.0]).unwrap();
        let mut K = 0.0;
        for _ in 0..200 {
            truth += w.sample(&mut rng);
            kf.predict(&matrix![1.0], &matrix![q]).unwrap();
            let prior = kf.covariance()[(0, 0)];
            let innovation = kf
                .update(
                    &matrix![1.0],
                    &vector![truth + v.sample(&mut rng)],
                    &matrix![r],
                )
                .unwrap();
            assert_relative_eq!(innovation.S[(0, 0)], prior + r, max_relative = 1e-14);
            K = 1.0 - kf.covariance()[(0, 0)] / prior;
        }
        assert_relative_eq!(K, K_ss, max_relative = 1e-12);
        assert_relative_eq!(
            kf.covariance()[(0, 0)],
            (1.0 - K_ss) * P_prior,
            max_relative = 1e-12
        );
    }

    /// With Q = 0 the Kalman filter is least squares: after N position fixes of a constant
    /// velocity target, the estimate and covariance equal the batch WLS solution for the state
    /// at the last time, with the prior as two extra (pseudo-)observations (information form).
    #[test]
    fn constant_velocity_without_process_noise_equals_batch_wls() {
        let (dt, n, sigma) = (0.5, 30, 0.3);
        let F = matrix![1.0, dt; 0.0, 1.0];
        let H = matrix![1.0, 0.0];
        let R = matrix![sigma * sigma];
        let x0 = vector![0.0, 0.0];
        let P0 = matrix![4.0, 0.0; 0.0, 1.0];

        let mut rng = StdRng::seed_from_u64(9);
        let noise = Normal::new(0.0, sigma).unwrap();
        let z: Vec<f64> = (1..=n)
            .map(|k| 1.0 + 0.7 * dt * k as f64 + noise.sample(&mut rng))
            .collect();

        let mut kf = Kf::new(x0, P0).unwrap();
        for zk in &z {
            kf.predict(&F, &SMatrix::zeros()).unwrap();
            kf.update(&H, &vector![*zk], &R).unwrap();
        }

        // Unknown: the state at t_N. Fix k observes H F^(k−N) x_N = [1, (k−N) dt] x_N, and the
        // prior observes F^(−N) x_N = x0 with weights 1/P0.
        let rows = n + 2;
        let mut A = DMatrix::zeros(rows, 2);
        let mut b = DVector::zeros(rows);
        let mut w = DVector::zeros(rows);
        A[(0, 0)] = 1.0;
        A[(0, 1)] = -(n as f64) * dt;
        b[0] = x0[0];
        w[0] = 1.0 / P0[(0, 0)];
        A[(1, 1)] = 1.0;
        b[1] = x0[1];
        w[1] = 1.0 / P0[(1, 1)];
        for (i, zk) in z.iter().enumerate() {
            let k = (i + 1) as f64;
            A[(i + 2, 0)] = 1.0;
            A[(i + 2, 1)] = (k - n as f64) * dt;
            b[i + 2] = *zk;
            w[i + 2] = 1.0 / R[(0, 0)];
        }
        let batch = wls(&A, &b, &w).unwrap();
        assert_relative_eq!(kf.state()[0], batch.x[0], max_relative = 1e-9);
        assert_relative_eq!(kf.state()[1], batch.x[1], max_relative = 1e-9);
        for (i, j) in [(0, 0), (0, 1), (1, 0), (1, 1)] {
            assert_relative_eq!(
                kf.covariance()[(i, j)],
                batch.covariance[(i, j)],
                max_relative = 1e-9
            );
        }
    }

    #[test]
    fn predict_with_input_adds_g_u() {
        let mut kf = Kf::new(vector![1.0, 2.0], matrix![1.0, 0.0; 0.0, 1.0]).unwrap();
        let F = matrix![1.0, 0.1; 0.0, 1.0];
        let G = matrix![0.005; 0.1];
        let Q = G * G.transpose();
        kf.predict_with_input(&F, &G, &vector![3.0], &Q).unwrap();
        assert_relative_eq!(*kf.state(), vector![1.215, 2.3], epsilon = 1e-14);
        assert_relative_eq!(*kf.covariance(), F * F.transpose() + Q, epsilon = 1e-14);
    }

    #[test]
    fn errors_leave_the_filter_unchanged() {
        assert_eq!(
            Kf::new(vector![0.0, 0.0], matrix![1.0, 2.0; 2.0, 1.0]),
            Err(Error::NotPositiveDefinite {
                what: "initial covariance P0"
            })
        );
        let mut kf = Kf::new(vector![0.0, 1.0], matrix![2.0, 0.5; 0.5, 1.0]).unwrap();
        let before = kf.clone();
        let H = matrix![1.0, 0.0];
        assert_eq!(
            kf.update(&H, &vector![f64::NAN], &matrix![1.0]),
            Err(Error::NonFinite {
                what: "measurement z",
                index: 0
            })
        );
        assert_eq!(
            kf.update(&H, &vector![1.0], &matrix![-5.0]),
            Err(Error::InvalidArgument {
                what: "measurement noise R",
                reason: "has a negative variance on its diagonal"
            })
        );
        // An indefinite R with a nonnegative diagonal passes the check on R but makes S
        // indefinite: S = P + R = [2 10.5; 10.5 1].
        assert_eq!(
            kf.update(
                &SMatrix::<f64, 2, 2>::identity(),
                &vector![1.0, 1.0],
                &matrix![0.0, 10.0; 10.0, 0.0]
            ),
            Err(Error::NotPositiveDefinite {
                what: "innovation covariance S"
            })
        );
        assert_eq!(
            kf.predict(&matrix![1.0, 1.0; 0.0, 1.0], &matrix![1.0, 0.1; 0.0, 1.0]),
            Err(Error::NotSymmetric {
                what: "process noise Q"
            })
        );
        assert_eq!(
            kf.predict(&matrix![1e300, 0.0; 0.0, 1.0], &SMatrix::zeros()),
            Err(Error::NumericalFailure {
                what: "predicted covariance"
            })
        );
        assert!(kf.set_covariance(matrix![1.0, 0.0; 0.0, 0.0]).is_err());
        assert_eq!(kf, before);
    }
}
