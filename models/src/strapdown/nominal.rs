//! The nominal state: geodetic position, NED velocity, attitude and bias estimates, the WGS84 radii, the rotation switches and the mechanisation that propagates it.

use super::*;

/// Meridian and normal (prime vertical) radii of curvature (R_M, R_N) of the WGS84 ellipsoid at
/// latitude `lat` (rad).
pub fn radii(lat: f64) -> (f64, f64) {
    let w = 1.0 - E2 * lat.sin().powi(2);
    let rn = A / w.sqrt();
    let rm = A * (1.0 - E2) / (w * w.sqrt());
    (rm, rn)
}

/// Which rotation terms the mechanisation and the error model include.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Switches {
    /// The Earth rate ω_ie, in the attitude update and (with `coriolis`) in the velocity.
    pub earth: bool,
    /// The transport rate ω_en, in the attitude update and (with `coriolis`) in the velocity.
    pub transport: bool,
    /// The Coriolis and centripetal term −(2ω_ie + ω_en) × v of the velocity equation.
    pub coriolis: bool,
}

impl Switches {
    /// Every term on: the full NED mechanisation.
    pub const ALL: Switches = Switches {
        earth: true,
        transport: true,
        coriolis: true,
    };
    /// Every term off: a non-rotating flat Earth (gravity still from latitude and height).
    pub const NONE: Switches = Switches {
        earth: false,
        transport: false,
        coriolis: false,
    };

    pub(super) fn factors(&self) -> (f64, f64, f64) {
        let f = |b: bool| if b { 1.0 } else { 0.0 };
        (f(self.earth), f(self.transport), f(self.coriolis))
    }
}

/// The nominal (whole) navigation state of the strapdown INS.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Nominal {
    /// Geodetic latitude (rad).
    pub lat: f64,
    /// Longitude (rad).
    pub lon: f64,
    /// Ellipsoidal height (m).
    pub h: f64,
    /// Velocity in NED (m/s).
    pub v: Vector3<f64>,
    /// Attitude, body (forward-right-down) to NED.
    pub q: UnitQuaternion<f64>,
    /// Accelerometer bias (m/s²).
    pub ba: Vector3<f64>,
    /// Gyro bias (rad/s).
    pub bg: Vector3<f64>,
}

impl Nominal {
    /// At rest at (`lat`, `lon`, `h`), level and heading north, with zero biases.
    pub fn at_rest(lat: f64, lon: f64, h: f64) -> Nominal {
        Nominal {
            lat,
            lon,
            h,
            v: Vector3::zeros(),
            q: UnitQuaternion::identity(),
            ba: Vector3::zeros(),
            bg: Vector3::zeros(),
        }
    }

    /// The rotation matrix C (body to NED).
    pub fn rotation(&self) -> Matrix3<f64> {
        self.q.to_rotation_matrix().into_inner()
    }

    /// The Earth rate and the transport rate in NED, each zero where switched off.
    pub fn rates(&self, switches: Switches) -> (Vector3<f64>, Vector3<f64>) {
        let (earth, transport, _) = switches.factors();
        let (rm, rn) = radii(self.lat);
        (
            earth_rate(self.lat) * earth,
            transport_rate(self.lat, self.h, &self.v, rm, rn) * transport,
        )
    }

    /// The offset of `lla` = (latitude, longitude, height) from this position, in NED metres
    /// (first order, good to millimetres over kilometres).
    pub fn ned_offset_of(&self, lla: &Vector3<f64>) -> Vector3<f64> {
        let (rm, rn) = radii(self.lat);
        Vector3::new(
            (lla.x - self.lat) * (rm + self.h),
            (lla.y - self.lon) * (rn + self.h) * self.lat.cos(),
            -(lla.z - self.h),
        )
    }

    /// The state `other` minus this one in the error state's coordinates: position as the NED
    /// offset of `other` from this one, then velocity, attitude (the rotation vector of
    /// C_other Cᵀ), accelerometer and gyro biases, each `other` − `self`.
    pub fn error_to(&self, other: &Nominal) -> SVector<f64, 15> {
        State {
            dp: self.ned_offset_of(&Vector3::new(other.lat, other.lon, other.h)),
            dv: other.v - self.v,
            dth: (other.q * self.q.inverse()).scaled_axis(),
            dba: other.ba - self.ba,
            dbg: other.bg - self.bg,
        }
        .to_vector()
    }

    /// This (true) state displaced by an error drawn from the prior σ `sd` — its first nine
    /// entries, position (NED m), velocity (m/s) and attitude (rad), drawn in that order from
    /// `rng` — with zero bias estimates (the simulator draws the true biases from the same σ): a
    /// filter's start whose error is what P0 says it is. `sd` must have at least nine entries; a
    /// shorter one is a compile error, not a panic.
    pub fn perturbed<const N: usize, R: Rng + ?Sized>(
        &self,
        sd: &SVector<f64, N>,
        rng: &mut R,
    ) -> Nominal {
        const {
            assert!(
                N >= 9,
                "perturbed needs the nine σ of position, velocity and attitude"
            )
        };
        let mut g = || rng.sample::<f64, _>(StandardNormal);
        let dp = Vector3::new(sd[0] * g(), sd[1] * g(), sd[2] * g());
        let dv = Vector3::new(sd[3] * g(), sd[4] * g(), sd[5] * g());
        let dth = Vector3::new(sd[6] * g(), sd[7] * g(), sd[8] * g());
        let lla = self.displaced(&-dp);
        Nominal {
            lat: lla.x,
            lon: lla.y,
            h: lla.z,
            v: self.v - dv,
            q: UnitQuaternion::from_scaled_axis(-dth) * self.q,
            ba: Vector3::zeros(),
            bg: Vector3::zeros(),
        }
    }

    /// The geodetic position displaced by `d` in NED metres.
    pub fn displaced(&self, d: &Vector3<f64>) -> Vector3<f64> {
        let (rm, rn) = radii(self.lat);
        Vector3::new(
            self.lat + d.x / (rm + self.h),
            self.lon + d.y / ((rn + self.h) * self.lat.cos()),
            self.h - d.z,
        )
    }

    /// The GNSS antenna's position (latitude, longitude, height) and NED velocity for the lever
    /// arm `lever` (body frame) and the bias-corrected body rate `w`.
    pub fn antenna(
        &self,
        lever: &Vector3<f64>,
        w: &Vector3<f64>,
        switches: Switches,
    ) -> (Vector3<f64>, Vector3<f64>) {
        let c = self.rotation();
        let cl = c * lever;
        let (wie, wen) = self.rates(switches);
        let v = self.v + c * w.cross(lever) - (wie + wen).cross(&cl);
        (self.displaced(&cl), v)
    }
}

// ANCHOR: sensors_mechanise
/// One step of the strapdown mechanisation in NED from the IMU sample (`f_meas`, `w_meas`)
/// over `dt`: the biases are subtracted, then
///
/// - attitude: q' = exp(−ω_in dt) ⊗ q ⊗ exp(ω_ib dt) (quaternion, no singularity),
/// - velocity: v' = v + (C f − (2ω_ie + ω_en) × v + γ(φ, h)) dt,
/// - position: φ' = φ + v̄_N/(R_M+h) dt, λ' = λ + v̄_E/((R_N+h) cos φ) dt, h' = h − v̄_D dt with
///   v̄ = (v + v')/2,
///
/// with the terms of `switches`. The biases are carried over unchanged.
pub fn mechanise(
    n: &Nominal,
    f_meas: &Vector3<f64>,
    w_meas: &Vector3<f64>,
    dt: f64,
    switches: Switches,
) -> Nominal {
    let (_, _, coriolis) = switches.factors();
    let c = n.rotation();
    let f = f_meas - n.ba;
    let w = w_meas - n.bg;
    let (rm, rn) = radii(n.lat);
    let (wie, wen) = n.rates(switches);
    let a = error_state::acceleration(&(c * f), &wie, &wen, &n.v, gravity(n.lat, n.h), coriolis);
    let v = n.v + a * dt;
    let vm = (n.v + v) * 0.5;
    let q = UnitQuaternion::from_scaled_axis(-(wie + wen) * dt)
        * n.q
        * UnitQuaternion::from_scaled_axis(w * dt);
    Nominal {
        lat: n.lat + vm.x / (rm + n.h) * dt,
        lon: n.lon + vm.y / ((rn + n.h) * n.lat.cos()) * dt,
        h: n.h - vm.z * dt,
        v,
        q,
        ba: n.ba,
        bg: n.bg,
    }
}
// ANCHOR_END: sensors_mechanise
