//! A model that uses none of its items compiles without a warning: the generated code makes the
//! user's functions, their helpers and consts live. Warnings are denied in this module, and a
//! private module of a test binary is, for dead code, what a user's binary crate is: an item
//! nothing uses is reported (in a library crate a `pub` item never is).
#![deny(warnings)]

use estimator_core::model;

#[model]
mod ins {
    use estimator_core::nalgebra::{Matrix3, Vector3};

    const G: f64 = 9.81;

    pub struct State {
        pub p: Vector3<f64>,
        pub v: Vector3<f64>,
    }

    pub struct Input {
        pub a: Vector3<f64>,
    }

    fn rot(yaw: f64) -> Matrix3<f64> {
        Matrix3::new(
            yaw.cos(),
            -yaw.sin(),
            0.0,
            yaw.sin(),
            yaw.cos(),
            0.0,
            0.0,
            0.0,
            1.0,
        )
    }

    #[process]
    pub fn step(x: &State, u: &Input, dt: f64) -> State {
        State {
            p: x.p + x.v * dt,
            v: x.v + (rot(0.1) * u.a + Vector3::new(0.0, 0.0, G)) * dt,
        }
    }

    #[measurement(std = 1.0)]
    pub fn gnss(x: &State) -> Vector3<f64> {
        x.p
    }
}
