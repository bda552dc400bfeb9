//! A hand-written, dense nalgebra implementation of the 15-state INS EKF step: the baseline that
//! the generated model is benchmarked against.
//!
//! Everything here is written the way an engineer writing a hand-coded filter would: the partial
//! derivatives of the rotation matrix R and of the Euler-rate matrix E are worked out by hand and
//! typed in, the Jacobians are filled as dense matrices, and the covariance products are dense
//! 15×15 products that do not know about F's structural zeros. The tests at the bottom check every
//! hand Jacobian against central finite differences.
//!
//! # Model
//!
//! State x (15): `p0 p1 p2 v0 v1 v2 phi theta psi ba0 ba1 ba2 bg0 bg1 bg2`, NED position p (m),
//! NED velocity v (m/s), roll φ, pitch θ, yaw ψ (rad), accelerometer bias b_a (m/s²) and gyro bias
//! b_g (rad/s). Input u (6): `f0 f1 f2 w0 w1 w2`, body specific force f (m/s²) and body angular
//! rate w (rad/s). Process, for a step dt:
//!
//! ```text
//! p'          = p + v dt
//! v'          = v + (R(φ,θ,ψ) (f − b_a) + [0, 0, g]) dt
//! [φ,θ,ψ]'    = [φ,θ,ψ] + E(φ,θ) (w − b_g) dt
//! b_a', b_g'  = b_a, b_g
//! ```
//!
//! with R = Rz(ψ) Ry(θ) Rx(φ) the body-to-NED rotation and g = [`GRAVITY`]. Measurement: the GNSS
//! antenna position z = p + R(φ,θ,ψ) l, with the lever arm l (body frame) a runtime parameter.
//!
//! # Singular points
//!
//! E has 1/cos θ and tan θ entries: at θ = ±π/2 (gimbal lock) the Euler parametrisation is
//! singular. No guard is applied here, as in a typical hand-written filter: near the singularity
//! the entries of E, F and G grow like 1/cos θ and 1/cos² θ, and at cos θ = 0 they are infinite.
#![allow(non_snake_case)]

use estimator_core::{Error, Result};
use nalgebra::{Cholesky, Matrix3, SMatrix, SVector, Vector3};

/// Standard gravity (m/s²), the magnitude of the NED gravity vector [0, 0, g].
pub const GRAVITY: f64 = 9.80665;

/// Number of states.
pub const NX: usize = 15;

/// Number of inputs.
pub const NU: usize = 6;

/// Number of measurement components (GNSS antenna position).
pub const NZ: usize = 3;

// Offsets of the 3-vector blocks in the state and the input.
const I_P: usize = 0;
const I_V: usize = 3;
const I_ANG: usize = 6;
const I_BA: usize = 9;
const I_BG: usize = 12;
const I_F: usize = 0;
const I_W: usize = 3;

/// Body-to-NED rotation R = Rz(ψ) Ry(θ) Rx(φ) for roll φ, pitch θ and yaw ψ.
///
/// # Example
///
/// ```
/// use approx::assert_relative_eq;
/// use estimator_tests::hand_ins::rotation;
/// use nalgebra::Vector3;
///
/// // A yaw of 90° takes the body x axis (forward) to NED east.
/// let R = rotation(0.0, 0.0, std::f64::consts::FRAC_PI_2);
/// assert_relative_eq!(R * Vector3::x(), Vector3::y(), epsilon = 1e-15);
/// ```
pub fn rotation(phi: f64, theta: f64, psi: f64) -> Matrix3<f64> {
    let (sf, cf) = phi.sin_cos();
    let (st, ct) = theta.sin_cos();
    let (ss, cs) = psi.sin_cos();
    #[rustfmt::skip]
    let R = Matrix3::new(
        ct * cs, sf * st * cs - cf * ss, cf * st * cs + sf * ss,
        ct * ss, sf * st * ss + cf * cs, cf * st * ss - sf * cs,
        -st,     sf * ct,                cf * ct,
    );
    R
}

/// The partial derivatives ∂R/∂φ, ∂R/∂θ, ∂R/∂ψ of [`rotation`], written out entry by entry.
fn rotation_partials(phi: f64, theta: f64, psi: f64) -> [Matrix3<f64>; 3] {
    let (sf, cf) = phi.sin_cos();
    let (st, ct) = theta.sin_cos();
    let (ss, cs) = psi.sin_cos();
    #[rustfmt::skip]
    let dR_dphi = Matrix3::new(
        0.0, cf * st * cs + sf * ss, -sf * st * cs + cf * ss,
        0.0, cf * st * ss - sf * cs, -sf * st * ss - cf * cs,
        0.0, cf * ct,                -sf * ct,
    );
    #[rustfmt::skip]
    let dR_dtheta = Matrix3::new(
        -st * cs, sf * ct * cs, cf * ct * cs,
        -st * ss, sf * ct * ss, cf * ct * ss,
        -ct,      -sf * st,     -cf * st,
    );
    #[rustfmt::skip]
    let dR_dpsi = Matrix3::new(
        -ct * ss, -sf * st * ss - cf * cs, -cf * st * ss + sf * cs,
        ct * cs,  sf * st * cs - cf * ss,  cf * st * cs + sf * ss,
        0.0,      0.0,                     0.0,
    );
    [dR_dphi, dR_dtheta, dR_dpsi]
}

/// Euler-rate matrix E(φ, θ), mapping the body angular rate to [φ̇, θ̇, ψ̇].
///
/// Singular at cos θ = 0 (see the [module documentation](self#singular-points)).
pub fn euler_rate_matrix(phi: f64, theta: f64) -> Matrix3<f64> {
    let (sf, cf) = phi.sin_cos();
    let (st, ct) = theta.sin_cos();
    let tt = st / ct;
    #[rustfmt::skip]
    let E = Matrix3::new(
        1.0, sf * tt, cf * tt,
        0.0, cf,      -sf,
        0.0, sf / ct, cf / ct,
    );
    E
}

/// The partial derivatives ∂E/∂φ and ∂E/∂θ of [`euler_rate_matrix`] (E does not depend on ψ).
fn euler_rate_partials(phi: f64, theta: f64) -> [Matrix3<f64>; 2] {
    let (sf, cf) = phi.sin_cos();
    let (st, ct) = theta.sin_cos();
    let tt = st / ct;
    let sec = 1.0 / ct;
    let sec2 = sec * sec;
    #[rustfmt::skip]
    let dE_dphi = Matrix3::new(
        0.0, cf * tt,  -sf * tt,
        0.0, -sf,      -cf,
        0.0, cf * sec, -sf * sec,
    );
    #[rustfmt::skip]
    let dE_dtheta = Matrix3::new(
        0.0, sf * sec2,      cf * sec2,
        0.0, 0.0,            0.0,
        0.0, sf * st * sec2, cf * st * sec2,
    );
    [dE_dphi, dE_dtheta]
}

/// The 3-vector block of `v` starting at `i`.
fn block3<const N: usize>(v: &SVector<f64, N>, i: usize) -> Vector3<f64> {
    v.fixed_rows::<3>(i).into_owned()
}

/// Process function x' = f(x, u) for a step of length `dt` (s).
pub fn f(x: &SVector<f64, NX>, u: &SVector<f64, NU>, dt: f64) -> SVector<f64, NX> {
    let p = block3(x, I_P);
    let v = block3(x, I_V);
    let ang = block3(x, I_ANG);
    let a = block3(u, I_F) - block3(x, I_BA);
    let omega = block3(u, I_W) - block3(x, I_BG);
    let R = rotation(ang[0], ang[1], ang[2]);
    let E = euler_rate_matrix(ang[0], ang[1]);

    let mut x_next = *x;
    x_next.fixed_rows_mut::<3>(I_P).copy_from(&(p + v * dt));
    x_next
        .fixed_rows_mut::<3>(I_V)
        .copy_from(&(v + (R * a + Vector3::new(0.0, 0.0, GRAVITY)) * dt));
    x_next
        .fixed_rows_mut::<3>(I_ANG)
        .copy_from(&(ang + E * omega * dt));
    x_next
}

/// State Jacobian F = ∂f/∂x (15×15, dense), derived by hand.
///
/// The nonzero blocks are ∂p'/∂p = I, ∂p'/∂v = I dt, ∂v'/∂v = I, ∂v'/∂\[φ,θ,ψ\] =
/// [∂R/∂φ a, ∂R/∂θ a, ∂R/∂ψ a] dt with a = f − b_a, ∂v'/∂b_a = −R dt, ∂\[φ,θ,ψ\]'/∂\[φ,θ,ψ\] =
/// I + [∂E/∂φ ω, ∂E/∂θ ω, 0] dt with ω = w − b_g, ∂\[φ,θ,ψ\]'/∂b_g = −E dt, and I on the biases.
pub fn jacobian_f(x: &SVector<f64, NX>, u: &SVector<f64, NU>, dt: f64) -> SMatrix<f64, NX, NX> {
    let ang = block3(x, I_ANG);
    let a = block3(u, I_F) - block3(x, I_BA);
    let omega = block3(u, I_W) - block3(x, I_BG);
    let R = rotation(ang[0], ang[1], ang[2]);
    let [dR_dphi, dR_dtheta, dR_dpsi] = rotation_partials(ang[0], ang[1], ang[2]);
    let E = euler_rate_matrix(ang[0], ang[1]);
    let [dE_dphi, dE_dtheta] = euler_rate_partials(ang[0], ang[1]);

    let mut F = SMatrix::<f64, NX, NX>::identity();
    F.fixed_view_mut::<3, 3>(I_P, I_V)
        .copy_from(&(Matrix3::identity() * dt));

    let mut dv_dang = Matrix3::zeros();
    dv_dang.set_column(0, &(dR_dphi * a * dt));
    dv_dang.set_column(1, &(dR_dtheta * a * dt));
    dv_dang.set_column(2, &(dR_dpsi * a * dt));
    F.fixed_view_mut::<3, 3>(I_V, I_ANG).copy_from(&dv_dang);
    F.fixed_view_mut::<3, 3>(I_V, I_BA).copy_from(&(-R * dt));

    let mut dang_dang = Matrix3::identity();
    dang_dang.set_column(0, &(Vector3::x() + dE_dphi * omega * dt));
    dang_dang.set_column(1, &(Vector3::y() + dE_dtheta * omega * dt));
    F.fixed_view_mut::<3, 3>(I_ANG, I_ANG).copy_from(&dang_dang);
    F.fixed_view_mut::<3, 3>(I_ANG, I_BG).copy_from(&(-E * dt));
    F
}

/// Input Jacobian G = ∂f/∂u (15×6, dense): ∂v'/∂f = R dt and ∂\[φ,θ,ψ\]'/∂w = E dt.
pub fn jacobian_g(x: &SVector<f64, NX>, _u: &SVector<f64, NU>, dt: f64) -> SMatrix<f64, NX, NU> {
    let ang = block3(x, I_ANG);
    let R = rotation(ang[0], ang[1], ang[2]);
    let E = euler_rate_matrix(ang[0], ang[1]);
    let mut G = SMatrix::<f64, NX, NU>::zeros();
    G.fixed_view_mut::<3, 3>(I_V, I_F).copy_from(&(R * dt));
    G.fixed_view_mut::<3, 3>(I_ANG, I_W).copy_from(&(E * dt));
    G
}

/// GNSS measurement function: antenna position z = p + R(φ,θ,ψ) l for the lever arm `l` (body).
pub fn h(x: &SVector<f64, NX>, l: &Vector3<f64>) -> Vector3<f64> {
    let ang = block3(x, I_ANG);
    block3(x, I_P) + rotation(ang[0], ang[1], ang[2]) * l
}

/// Measurement Jacobian H = ∂h/∂x (3×15, dense): ∂z/∂p = I and ∂z/∂\[φ,θ,ψ\] =
/// [∂R/∂φ l, ∂R/∂θ l, ∂R/∂ψ l].
pub fn jacobian_h(x: &SVector<f64, NX>, l: &Vector3<f64>) -> SMatrix<f64, NZ, NX> {
    let ang = block3(x, I_ANG);
    let [dR_dphi, dR_dtheta, dR_dpsi] = rotation_partials(ang[0], ang[1], ang[2]);
    let mut H = SMatrix::<f64, NZ, NX>::zeros();
    H.fixed_view_mut::<3, 3>(0, I_P)
        .copy_from(&Matrix3::identity());
    H.set_column(I_ANG, &(dR_dphi * l));
    H.set_column(I_ANG + 1, &(dR_dtheta * l));
    H.set_column(I_ANG + 2, &(dR_dpsi * l));
    H
}

/// Random-walk intensities of the bias states, for [`process_noise`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BiasWalk {
    /// Accelerometer-bias random walk, standard deviation per √s of each axis (m/s² /√s).
    pub sigma_ba: Vector3<f64>,
    /// Gyro-bias random walk, standard deviation per √s of each axis (rad/s /√s).
    pub sigma_bg: Vector3<f64>,
    /// Step length (s): the bias variances grow by σ² dt per step.
    pub dt: f64,
}

/// Process noise Q = G diag(σ_u²) Gᵀ (dense), plus diag(σ_ba² dt, σ_bg² dt) on the bias states
/// when `bias_walk` is given.
///
/// `sigma_u` is the standard deviation of the white noise on each input sample, in input units
/// (`f0 f1 f2` in m/s², `w0 w1 w2` in rad/s); `G` is [`jacobian_g`], which already carries dt.
pub fn process_noise(
    G: &SMatrix<f64, NX, NU>,
    sigma_u: &SVector<f64, NU>,
    bias_walk: Option<&BiasWalk>,
) -> SMatrix<f64, NX, NX> {
    let var_u = SMatrix::<f64, NU, NU>::from_diagonal(&sigma_u.component_mul(sigma_u));
    let mut Q = G * var_u * G.transpose();
    if let Some(walk) = bias_walk {
        for i in 0..3 {
            Q[(I_BA + i, I_BA + i)] += walk.sigma_ba[i] * walk.sigma_ba[i] * walk.dt;
            Q[(I_BG + i, I_BG + i)] += walk.sigma_bg[i] * walk.sigma_bg[i] * walk.dt;
        }
    }
    Q
}

/// A dense extended Kalman filter of the INS model: state estimate and its covariance.
///
/// # Example
///
/// ```
/// use approx::assert_relative_eq;
/// use estimator_tests::hand_ins::{h, jacobian_g, process_noise, HandEkf, GRAVITY};
/// use nalgebra::{Matrix3, SMatrix, SVector, Vector3};
///
/// // At rest, level, with a diagonal prior.
/// let x = SVector::<f64, 15>::zeros();
/// let P = SMatrix::<f64, 15, 15>::from_diagonal_element(0.01);
/// let mut ekf = HandEkf::new(x, P);
///
/// let dt = 0.01;
/// let mut u = SVector::<f64, 6>::zeros();
/// u[2] = -GRAVITY; // a level accelerometer at rest reads −g along down
/// let Q = process_noise(&jacobian_g(&ekf.x, &u, dt), &SVector::repeat(1e-3), None);
/// ekf.predict(&u, dt, &Q);
/// assert_relative_eq!(ekf.x, x, epsilon = 1e-12);
///
/// // A GNSS fix at the expected antenna position leaves the state where it is.
/// let l = Vector3::new(0.5, 0.0, -0.2);
/// let trace_before = ekf.P.trace();
/// let nis = ekf.update(&h(&ekf.x, &l), &l, &Matrix3::from_diagonal_element(0.25)).unwrap();
/// assert_relative_eq!(nis, 0.0, epsilon = 1e-12);
/// assert!(ekf.P.trace() < trace_before);
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct HandEkf {
    /// State estimate, in the order of the [module documentation](self#model).
    pub x: SVector<f64, NX>,
    /// State covariance (symmetric positive definite).
    pub P: SMatrix<f64, NX, NX>,
}

impl HandEkf {
    /// A filter at estimate `x` with covariance `P`.
    pub fn new(x: SVector<f64, NX>, P: SMatrix<f64, NX, NX>) -> Self {
        Self { x, P }
    }

    /// Prediction step: F at the current estimate, x ← f(x, u, dt), P ← F P Fᵀ + Q (dense).
    ///
    /// P is not re-symmetrised here (the dense product is symmetric up to rounding);
    /// [`update`](Self::update) symmetrises.
    pub fn predict(&mut self, u: &SVector<f64, NU>, dt: f64, Q: &SMatrix<f64, NX, NX>) {
        let F = jacobian_f(&self.x, u, dt);
        self.x = f(&self.x, u, dt);
        self.P = F * self.P * F.transpose() + Q;
    }

    /// Update step with a GNSS antenna position `z`, lever arm `l` and measurement noise
    /// covariance `R`; returns the normalised innovation squared νᵀ S⁻¹ ν.
    ///
    /// S = H P Hᵀ + R, K = P Hᵀ S⁻¹ by a Cholesky solve, x ← x + K ν, and the Joseph form
    /// P ← (I − K H) P (I − K H)ᵀ + K R Kᵀ, then P ← (P + Pᵀ)/2.
    ///
    /// # Errors
    ///
    /// [`Error::NonFinite`] if `z` holds NaN or infinity, [`Error::NotPositiveDefinite`] if S
    /// has no Cholesky factor. On error the filter is left exactly as it was.
    pub fn update(&mut self, z: &Vector3<f64>, l: &Vector3<f64>, R: &Matrix3<f64>) -> Result<f64> {
        if let Some(index) = z.iter().position(|zi| !zi.is_finite()) {
            return Err(Error::NonFinite {
                what: "measurement z",
                index,
            });
        }
        let H = jacobian_h(&self.x, l);
        let nu = z - h(&self.x, l);
        let PHt = self.P * H.transpose();
        let S = H * PHt + R;
        let chol = Cholesky::new(S).ok_or(Error::NotPositiveDefinite {
            what: "innovation covariance S",
        })?;
        // K = P Hᵀ S⁻¹, i.e. Kᵀ = S⁻¹ (P Hᵀ)ᵀ with S symmetric.
        let K = chol.solve(&PHt.transpose()).transpose();
        let nis = nu.dot(&chol.solve(&nu));

        self.x += K * nu;
        let IKH = SMatrix::<f64, NX, NX>::identity() - K * H;
        let P = IKH * self.P * IKH.transpose() + K * R * K.transpose();
        self.P = (P + P.transpose()) * 0.5;
        Ok(nis)
    }
}

/// A realistic operating point of the INS filter, shared by the benchmarks so that every
/// implementation is timed on the same numbers.
#[derive(Debug, Clone, PartialEq)]
pub struct Scenario {
    /// State estimate: moving at about 12 m/s, small roll and pitch, nonzero biases.
    pub x: SVector<f64, NX>,
    /// A realistic, correlated SPD covariance (from 5 s of filtering at 100 Hz with 10 Hz GNSS).
    pub P: SMatrix<f64, NX, NX>,
    /// IMU reading: the specific force of unaccelerated flight plus bias, a yaw rate plus bias.
    pub u: SVector<f64, NU>,
    /// Step length (s).
    pub dt: f64,
    /// Process noise from [`process_noise`] at `x`, `u`, `dt`, with bias random walk.
    pub Q: SMatrix<f64, NX, NX>,
    /// A GNSS fix: the antenna position predicted at `x`, offset by a few decimetres.
    pub z: Vector3<f64>,
    /// Lever arm of the GNSS antenna (body, m).
    pub l: Vector3<f64>,
    /// GNSS measurement noise covariance (m²).
    pub R: Matrix3<f64>,
}

/// The benchmark operating point; deterministic.
pub fn scenario() -> Scenario {
    let dt = 0.01;
    #[rustfmt::skip]
    let x = SVector::<f64, NX>::from_column_slice(&[
        120.0, -45.0, -30.0,
        12.0, 3.0, -0.5,
        0.02, -0.015, 1.1,
        0.05, -0.03, 0.08,
        1e-3, -2e-3, 5e-4,
    ]);
    let R_nb = rotation(x[I_ANG], x[I_ANG + 1], x[I_ANG + 2]);
    let f_body = R_nb.transpose() * Vector3::new(0.0, 0.0, -GRAVITY) + block3(&x, I_BA);
    let w_body = Vector3::new(0.0, 0.0, 0.01) + block3(&x, I_BG);
    let mut u = SVector::<f64, NU>::zeros();
    u.fixed_rows_mut::<3>(I_F).copy_from(&f_body);
    u.fixed_rows_mut::<3>(I_W).copy_from(&w_body);

    let l = Vector3::new(0.8, -0.2, -0.5);
    let R = Matrix3::from_diagonal(&Vector3::new(0.25, 0.25, 1.0));
    let sigma_u = SVector::<f64, NU>::from_column_slice(&[0.05, 0.05, 0.05, 1e-3, 1e-3, 1e-3]);
    let walk = BiasWalk {
        sigma_ba: Vector3::repeat(1e-3),
        sigma_bg: Vector3::repeat(1e-5),
        dt,
    };
    let Q = process_noise(&jacobian_g(&x, &u, dt), &sigma_u, Some(&walk));

    // Correlations as they are in a running filter: 5 s at 100 Hz from a diagonal prior, with a
    // consistent GNSS fix every 10 steps. The estimate is put back afterwards.
    #[rustfmt::skip]
    let sigma0 = SVector::<f64, NX>::from_column_slice(&[
        1.0, 1.0, 2.0,
        0.1, 0.1, 0.1,
        0.01, 0.01, 0.05,
        0.05, 0.05, 0.05,
        1e-3, 1e-3, 1e-3,
    ]);
    let mut ekf = HandEkf::new(x, SMatrix::from_diagonal(&sigma0.component_mul(&sigma0)));
    for k in 1..=500 {
        ekf.predict(&u, dt, &Q);
        if k % 10 == 0 {
            let z = h(&ekf.x, &l);
            ekf.update(&z, &l, &R)
                .expect("the scenario's innovation covariance is SPD");
        }
    }
    let P = ekf.P;
    let z = h(&x, &l) + Vector3::new(0.3, -0.2, 0.4);
    Scenario {
        x,
        P,
        u,
        dt,
        Q,
        z,
        l,
        R,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;
    use estimator_core::check::{self, CheckOptions, Which};
    use nalgebra::Rotation3;
    use rand::rngs::StdRng;
    use rand::{Rng, SeedableRng};
    use std::f64::consts::PI;

    /// A random state, input, step and lever arm; |θ| < 1.3 rad.
    fn random_point(rng: &mut StdRng) -> (SVector<f64, NX>, SVector<f64, NU>, f64, Vector3<f64>) {
        let mut x = SVector::<f64, NX>::zeros();
        let mut u = SVector::<f64, NU>::zeros();
        for i in 0..3 {
            x[I_P + i] = rng.gen_range(-200.0..200.0);
            x[I_V + i] = rng.gen_range(-20.0..20.0);
            x[I_BA + i] = rng.gen_range(-0.5..0.5);
            x[I_BG + i] = rng.gen_range(-0.05..0.05);
            u[I_F + i] = rng.gen_range(-20.0..20.0);
            u[I_W + i] = rng.gen_range(-2.0..2.0);
        }
        x[I_ANG] = rng.gen_range(-PI..PI);
        x[I_ANG + 1] = rng.gen_range(-1.3..1.3);
        x[I_ANG + 2] = rng.gen_range(-PI..PI);
        let dt = rng.gen_range(0.001..0.5);
        let l = Vector3::from_fn(|_, _| rng.gen_range(-2.0..2.0));
        (x, u, dt, l)
    }

    #[test]
    fn jacobians_match_central_differences() {
        let mut rng = StdRng::seed_from_u64(0x1_5eed);
        for _ in 0..200 {
            let (x, u, dt, l) = random_point(&mut rng);
            let opts = CheckOptions::default()
                .with_state_names(&[
                    "p0", "p1", "p2", "v0", "v1", "v2", "phi", "theta", "psi", "ba0", "ba1", "ba2",
                    "bg0", "bg1", "bg2",
                ])
                .with_input_names(&["f0", "f1", "f2", "w0", "w1", "w2"])
                .with_output_names(&["z0", "z1", "z2"]);
            let F = check::jacobian(
                Which::F,
                &jacobian_f(&x, &u, dt),
                |x| f(x, &u, dt),
                &x,
                &opts,
            );
            assert!(F.as_ref().unwrap().is_ok(), "{}", F.unwrap());
            let G = check::jacobian(
                Which::G,
                &jacobian_g(&x, &u, dt),
                |u| f(&x, u, dt),
                &u,
                &opts,
            );
            assert!(G.as_ref().unwrap().is_ok(), "{}", G.unwrap());
            let H = check::jacobian(Which::H, &jacobian_h(&x, &l), |x| h(x, &l), &x, &opts);
            assert!(H.as_ref().unwrap().is_ok(), "{}", H.unwrap());
        }
    }

    #[test]
    fn rotation_is_proper_and_is_rz_ry_rx() {
        let mut rng = StdRng::seed_from_u64(2);
        for _ in 0..200 {
            let phi = rng.gen_range(-PI..PI);
            let theta = rng.gen_range(-PI / 2.0..PI / 2.0);
            let psi = rng.gen_range(-PI..PI);
            let R = rotation(phi, theta, psi);
            assert_relative_eq!(R.transpose() * R, Matrix3::identity(), epsilon = 1e-14);
            assert_relative_eq!(R.determinant(), 1.0, epsilon = 1e-14);

            let Rx = Rotation3::from_axis_angle(&Vector3::x_axis(), phi);
            let Ry = Rotation3::from_axis_angle(&Vector3::y_axis(), theta);
            let Rz = Rotation3::from_axis_angle(&Vector3::z_axis(), psi);
            assert_relative_eq!(R, (Rz * Ry * Rx).into_inner(), epsilon = 1e-14);
            let euler = Rotation3::from_euler_angles(phi, theta, psi);
            assert_relative_eq!(R, euler.into_inner(), epsilon = 1e-14);
        }
    }

    #[test]
    fn rotation_partials_match_rotation_about_body_axes() {
        // Independent closed forms: ∂R/∂φ = R [e_x]×, ∂R/∂ψ = [e_z]× R.
        let skew = |a: Vector3<f64>| a.cross_matrix();
        let mut rng = StdRng::seed_from_u64(3);
        for _ in 0..50 {
            let (phi, theta, psi) = (
                rng.gen_range(-PI..PI),
                rng.gen_range(-1.3..1.3),
                rng.gen_range(-PI..PI),
            );
            let R = rotation(phi, theta, psi);
            let [dR_dphi, _, dR_dpsi] = rotation_partials(phi, theta, psi);
            assert_relative_eq!(dR_dphi, R * skew(Vector3::x()), epsilon = 1e-14);
            assert_relative_eq!(dR_dpsi, skew(Vector3::z()) * R, epsilon = 1e-14);
        }
    }

    #[test]
    fn stationary_level_imu_keeps_velocity_zero() {
        let mut rng = StdRng::seed_from_u64(4);
        for _ in 0..20 {
            // Level (φ = θ = 0), any yaw and position, known biases; the IMU reads −g along down
            // plus its biases and no rotation plus its biases.
            let mut x = SVector::<f64, NX>::zeros();
            x[I_ANG + 2] = rng.gen_range(-PI..PI);
            for i in 0..3 {
                x[I_P + i] = rng.gen_range(-100.0..100.0);
                x[I_BA + i] = rng.gen_range(-0.2..0.2);
                x[I_BG + i] = rng.gen_range(-0.01..0.01);
            }
            let mut u = SVector::<f64, NU>::zeros();
            u.fixed_rows_mut::<3>(I_F)
                .copy_from(&(Vector3::new(0.0, 0.0, -GRAVITY) + block3(&x, I_BA)));
            u.fixed_rows_mut::<3>(I_W).copy_from(&block3(&x, I_BG));

            let mut xk = x;
            for _ in 0..1000 {
                xk = f(&xk, &u, 0.01);
            }
            assert_relative_eq!(block3(&xk, I_V), Vector3::zeros(), epsilon = 1e-12);
            assert_relative_eq!(xk, x, epsilon = 1e-10);
        }
    }

    #[test]
    fn update_reduces_the_trace_of_P() {
        let s = scenario();
        let mut ekf = HandEkf::new(s.x, s.P);
        ekf.predict(&s.u, s.dt, &s.Q);
        let before = ekf.clone();
        let nis = ekf.update(&s.z, &s.l, &s.R).unwrap();
        assert!(ekf.x.iter().chain(ekf.P.iter()).all(|v| v.is_finite()));
        assert!(ekf.P.trace() < before.P.trace());
        assert_eq!(ekf.P, ekf.P.transpose());
        assert!(ekf.P.cholesky().is_some(), "P after update is SPD");

        // Against an independent form: explicit inverse of S and the short form (I − K H) P,
        // which equals the Joseph form for the optimal gain.
        let H = jacobian_h(&before.x, &s.l);
        let S = H * before.P * H.transpose() + s.R;
        let S_inv = S.try_inverse().unwrap();
        let K = before.P * H.transpose() * S_inv;
        let nu = s.z - h(&before.x, &s.l);
        assert_relative_eq!(nis, (nu.transpose() * S_inv * nu)[0], max_relative = 1e-10);
        assert_relative_eq!(ekf.x, before.x + K * nu, max_relative = 1e-10);
        let P_short = (SMatrix::<f64, NX, NX>::identity() - K * H) * before.P;
        assert_relative_eq!(ekf.P, P_short, epsilon = 1e-12, max_relative = 1e-8);
    }

    #[test]
    fn update_refuses_non_pd_innovation_and_non_finite_measurement() {
        let s = scenario();
        let mut ekf = HandEkf::new(s.x, s.P);
        let before = ekf.clone();
        let R_bad = Matrix3::from_diagonal_element(-1e6);
        assert_eq!(
            ekf.update(&s.z, &s.l, &R_bad),
            Err(Error::NotPositiveDefinite {
                what: "innovation covariance S"
            })
        );
        assert_eq!(ekf, before);

        let z_nan = Vector3::new(s.z[0], f64::NAN, s.z[2]);
        assert_eq!(
            ekf.update(&z_nan, &s.l, &s.R),
            Err(Error::NonFinite {
                what: "measurement z",
                index: 1
            })
        );
        assert_eq!(ekf, before);
    }

    #[test]
    fn process_noise_is_g_diag_gt_plus_bias_walk() {
        let s = scenario();
        let G = jacobian_g(&s.x, &s.u, s.dt);
        let sigma_u = SVector::<f64, NU>::from_column_slice(&[0.1, 0.2, 0.3, 0.01, 0.02, 0.03]);
        let Q0 = process_noise(&G, &sigma_u, None);
        // Σ_k σ_k² g_k g_kᵀ over the columns of G.
        let mut expected = SMatrix::<f64, NX, NX>::zeros();
        for k in 0..NU {
            expected += G.column(k) * G.column(k).transpose() * sigma_u[k].powi(2);
        }
        assert_relative_eq!(Q0, expected, epsilon = 1e-18, max_relative = 1e-12);
        let walk = BiasWalk {
            sigma_ba: Vector3::new(1.0, 2.0, 3.0),
            sigma_bg: Vector3::new(0.1, 0.2, 0.3),
            dt: 0.5,
        };
        let dQ = process_noise(&G, &sigma_u, Some(&walk)) - Q0;
        #[rustfmt::skip]
        let diag = SVector::<f64, NX>::from_column_slice(&[
            0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0,
            0.5, 2.0, 4.5, 0.005, 0.02, 0.045,
        ]);
        assert_relative_eq!(dQ, SMatrix::from_diagonal(&diag), epsilon = 1e-15);
    }

    /// Entries that are nonzero at any of `samples`.
    fn structural_nonzeros<const M: usize, const N: usize>(
        samples: &[SMatrix<f64, M, N>],
    ) -> usize {
        (0..M * N)
            .filter(|&k| samples.iter().any(|A| A[k] != 0.0))
            .count()
    }

    #[test]
    fn structural_nonzeros_of_F_and_H() {
        let mut rng = StdRng::seed_from_u64(5);
        let mut Fs = Vec::new();
        let mut Hs = Vec::new();
        let mut dts = Vec::new();
        for _ in 0..10 {
            let (x, u, dt, l) = random_point(&mut rng);
            Fs.push(jacobian_f(&x, &u, dt));
            Hs.push(jacobian_h(&x, &l));
            dts.push(dt);
        }
        assert_eq!(structural_nonzeros(&Fs), 46);
        assert_eq!(structural_nonzeros(&Hs), 11);

        // Of F's nonzeros, 14 are exactly 1 and one is exactly −dt at every point.
        let ones = (0..NX * NX)
            .filter(|&k| Fs.iter().all(|F| F[k] == 1.0))
            .count();
        assert_eq!(ones, 14);
        let minus_dt = (0..NX * NX)
            .filter(|&k| Fs.iter().zip(&dts).all(|(F, &dt)| F[k] == -dt))
            .count();
        assert_eq!(minus_dt, 1);
    }
}
