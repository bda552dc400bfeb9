//! Your own model on the command line: a binary crate of a few lines gets `list`, `explain`,
//! `simulate`, `run` and `run --plot` for its own `#[model]` module.
//!
//! The model: a cart on a straight track, its position and speed (a random walk), with a range
//! sensor on the cart measuring the distance to a wall at a known position (a runtime
//! parameter, the tuning key `params.wall`).
//!
//! ```text
//! cargo run -p estimator-cli --example my_model -- list
//! cargo run -p estimator-cli --example my_model -- simulate cart -o cart.csv
//! cargo run -p estimator-cli --example my_model -- run cart -i cart.csv --plot cart.svg
//! ```

use std::process::ExitCode;

use estimator_cli::{entry, CliError, Entry, Param, Sim, SimOptions};

// ANCHOR: my_model
/// The cart on its track, with the range sensor.
#[estimator_core::model]
pub mod cart {
    /// The cart.
    pub struct State {
        /// Position along the track.
        #[unit("m")]
        pub p: f64,
        /// Speed, a random walk.
        #[unit("m/s")]
        #[random_walk(std = 0.05)]
        pub v: f64,
    }

    /// Constant speed over a step.
    #[process]
    pub fn step(x: &State, dt: f64) -> State {
        State {
            p: x.p + x.v * dt,
            v: x.v,
        }
    }

    /// The distance from the cart to the wall at `wall` (σ = 10 cm).
    #[measurement(std = 0.1)]
    pub fn range(x: &State, wall: f64) -> f64 {
        wall - x.p
    }
}

/// The program's models: the cart, with a simulator and its initial state.
pub fn models() -> [Entry; 1] {
    [entry!(
        cart,
        description = "a cart on a track, with a range sensor to a wall",
        param = Param::tuning("wall", [WALL], "position of the wall (m)"),
        x0 = [0.0, 1.0],
        sigma0 = [1.0, 0.5],
        simulate = simulate,
    )]
}

fn main() -> ExitCode {
    estimator_cli::main(&models())
}
// ANCHOR_END: my_model

/// The wall's position (m).
const WALL: f64 = 50.0;

/// The cart at 1 m/s with its speed a random walk of the model's σ; a range at 10 Hz.
fn simulate(opts: &SimOptions) -> Result<Sim, CliError> {
    use rand::{Rng, SeedableRng};
    use rand_distr::StandardNormal;
    let dt = 0.1;
    let n = (opts.duration / dt).round() as usize;
    if !(1..=10_000_000).contains(&n) {
        return Err(CliError::Usage(format!(
            "--duration {}: at least one step of {dt} s, at most 10⁷",
            opts.duration
        )));
    }
    let mut rng = rand::rngs::StdRng::seed_from_u64(opts.seed);
    let mut gauss = |sigma: f64| sigma * rng.sample::<f64, _>(StandardNormal);
    let (mut p, mut v) = (0.0, 1.0);
    let mut rows = Vec::with_capacity(n);
    for k in 0..n {
        let t = k as f64 * dt;
        let range = (!opts.out(t)).then(|| WALL - p + gauss(0.1));
        rows.push(vec![Some(t), range, Some(p), Some(v)]);
        p += v * dt;
        v += gauss(0.05 * dt.sqrt());
    }
    Ok(Sim {
        columns: ["t", "range", "true_p", "true_v"]
            .map(String::from)
            .to_vec(),
        rows,
    })
}
